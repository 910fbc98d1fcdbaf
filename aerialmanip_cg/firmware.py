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


def defaults(scenario: Scenario, path: Path) -> dict:
    """What the units' params_default holds, for the child that writes them (aerialmanip_cg/
    generation.py): the values of the scenario read from path, by field name (its controller model,
    the plant the controller is computed with; its gains; its limits), its saturation, and where
    they come from."""
    model = scenario.controller_model if scenario.controller_model is not None else scenario.plant
    values = {**model.values(), **scenario.gains.values(), **scenario.limits.values()}
    return {
        "source": path.name,
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "saturation": scenario.gains.saturation,
        "values": {name: float(v) for name, v in values.items()},
    }


def write(scenario: Scenario, path: Path, out: Path) -> list[Path]:
    """Both units of the scenario's pair into out, complete files or none; returns their paths."""
    from aerialmanip_cg import generation

    pairs.require_codegen()
    arm_source, controller_source = pairs.sources_of(scenario.arm, scenario.controller)
    sources = tuple(pairs.label_with_hash(s) for s in (arm_source, controller_source))
    first = (scenario.arm == DEFAULT_ARM, scenario.controller == DEFAULT_CONTROLLER)
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".firmware-", dir=out))
    try:
        units = staging / "units"
        generation.generate(
            "firmware", arm_source, controller_source, units, first=first, sources=sources,
            defaults=defaults(scenario, path),
        )  # fmt: skip
        written = sorted(units.iterdir())
        for f in written:
            target = out / f.name
            if target.exists() and not target.is_file() or target.is_symlink():
                raise ValueError(f"{target}: in the place of a unit's file, and not a file: nothing was written")
        for f in written:
            os.replace(f, out / f.name)
        return [out / f.name for f in written]
    finally:
        shutil.rmtree(staging, ignore_errors=True)
