"""The firmware units of any pair: `aerialmanip-cg firmware SCENARIO --out DIR`.

The units are those `make codegen` writes for the shipped pairs (generated/amcg_controller.{h,c}
and amcg32_controller.{h,c}; docs/firmware.md), with the same API, for the scenario's arm and
controller and with the scenario's values as params_default: its controller model (the plant the
controller is computed with), its gains, its limits and its saturation. A pair's units carry the
names derive/codegen.py's Target gives it: amcg_ and amcg32_ for the default pair, amcg_<arm>_ with
the default controller, amcg_<arm>_<controller>_ otherwise. Each unit records the SHA-256 of the
scenario file (<PREFIX>_SCENARIO_SHA256), so that a unit written before the file was edited can be
told from a current one. Writing them derives the pair (the codegen extra).
"""

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

from aerialmanip_cg import pairs
from aerialmanip_cg.core import DEFAULT_ARM, DEFAULT_CONTROLLER
from aerialmanip_cg.scenario import Scenario


def defaults(scenario: Scenario, path: Path):
    """The scenario's controller (derive.controllers.Controller) and the units' defaults
    (derive.firmware.UnitDefaults) of the scenario read from path."""
    from derive.firmware import UnitDefaults, params_fields

    model = scenario.controller_model if scenario.controller_model is not None else scenario.plant
    values = {**model.values(), **scenario.gains.values(), **scenario.limits.values()}
    controller = pairs.controller_of(pairs.sources_of(scenario.arm, scenario.controller)[1])
    return controller, UnitDefaults(
        path.name,
        hashlib.sha256(path.read_bytes()).hexdigest(),
        scenario.gains.saturation,
        {name: float(values[name]) for name in params_fields(controller)},
    )


def write(scenario: Scenario, path: Path, out: Path) -> list[Path]:
    """Both units of the scenario's pair into out (complete files or none); returns their paths."""
    codegen = pairs.require_codegen()
    arm_source, controller_source = pairs.sources_of(scenario.arm, scenario.controller)
    description = pairs.arm_description(arm_source)[0]
    controller, unit_defaults = defaults(scenario, path)
    sources = tuple(pairs.label_with_hash(s) for s in (arm_source, controller_source))
    first = (scenario.arm == DEFAULT_ARM, scenario.controller == DEFAULT_CONTROLLER)
    target = codegen.Target(description, controller, *first, user_sources=sources)
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".firmware-", dir=out))
    try:
        codegen.write_pair_units(target, unit_defaults, staging)
        written = []
        for f in sorted(staging.iterdir()):
            os.replace(f, out / f.name)
            written.append(out / f.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return written
