"""`aerialmanip-cg pil SCENARIO`: write the scenario's units, build them for the target and for the
host, fly the scenario with each in the loop and with the model, and report (docs/pil.md)."""

import os
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from aerialmanip_cg import firmware
from aerialmanip_cg.core import controller_states
from aerialmanip_cg.pil import emulator, image, loop
from aerialmanip_cg.pil.report import Report, figure, longest_and_typical, report
from aerialmanip_cg.scenario import Scenario, ScenarioError
from aerialmanip_cg.simulation import simulate
from aerialmanip_cg.uncertainty import parse_requirements


def require() -> None:
    """The pil extra's packages, or one line naming the pip command."""
    missing = []
    for module in ("unicorn", "elftools", "capstone"):
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    if missing:
        names = ", ".join(missing)
        raise image.ToolchainError(f"processor-in-the-loop needs the pil extra ({names} missing): {image.PIP}")


def _units(scenario: Scenario, path: Path, folder: Path, double: bool) -> image.Unit:
    """The scenario's unit of the precision asked for, written into folder."""
    written = firmware.write(scenario, path, folder)
    headers = [f.name[: -len("_controller.h")] for f in written if f.name.endswith("_controller.h")]
    single = [p for p in headers if p.startswith("amcg32")]
    prefix = next(p for p in headers if p not in single) if double else single[0]
    return image.Unit(folder, prefix, bool(controller_states(scenario.controller)))


def _model(scenario: Scenario, duration: float | None, seed: int | None) -> loop.Flight:
    """The same flight with the compiled core's law (double precision), control sampled."""
    sampled = replace(scenario, simulation=replace(scenario.simulation, control="sampled"))
    result = simulate(sampled, duration=duration, seed=seed, output_every=1)
    return loop.Flight(result, np.zeros(len(result.t), dtype=np.int32))


def _trace(target: emulator.Target, flight: loop.Flight, k: int, built: image.Image) -> emulator.Trace:
    """Step k of the flight again on the target, its cost by the routine the unit called."""
    r = flight.result
    y = r.measured[k] if r.measured is not None else r.x[k]
    c = r.controller_states[k] if r.controller_states is not None else np.zeros(0)
    return target.trace(y, r.r[k], r.scenario.simulation.step, c, built.unit_functions)


def run(
    scenario: Scenario,
    path: Path,
    *,
    duration: float | None = None,
    seed: int | None = None,
    double: bool = False,
    toolchain: str = "zig",
    libm: str | None = None,
    clock_mhz: float = image.DEFAULT_CLOCK_MHZ,
    budget: float = image.DEFAULT_BUDGET,
) -> tuple[Report, loop.Flight]:
    """The processor-in-the-loop run of the scenario read from path: (its report, the target's flight)."""
    require()
    libm = image.chosen(toolchain, libm)
    if toolchain == "gcc" or libm == "newlib":
        image.newlib_archives()  # arm-none-eabi-gcc and its newlib, or one line naming the packages
    if scenario.simulation.integrator != "rk4":
        raise ScenarioError(
            'pil samples the controller at every RK4 step: the scenario needs [simulation] integrator = "rk4"'
        )
    if scenario.wind.air:
        raise ScenarioError(
            'pil flies the paper\'s wind: [wind] model = "dryden" (the air\'s drag, a function of the state) '
            "is not in its loop yet; fly it with simulate"
        )
    required = parse_requirements(dict(scenario.requirements), f"{scenario.source or scenario.name}: [requirements]")
    real = "double" if double else "float"
    with tempfile.TemporaryDirectory(prefix="aerialmanip-cg-pil-") as tmp:
        folder = Path(tmp)
        unit = _units(scenario, path, folder / "units", double)
        for sub in ("target", "host"):
            (folder / sub).mkdir()
        built = image.build(unit, folder / "target", toolchain, libm)
        n_c = len(controller_states(scenario.controller))
        target = emulator.Target(built.elf, real, n_c)
        host = emulator.Host(image.host_library(unit, folder / "host"), real, n_c)
        on_target = loop.fly(scenario, target, duration, seed)
        on_host = loop.fly(scenario, host, duration, seed)
        steps = longest_and_typical(target.costs)
        traces = tuple(_trace(target, on_target, k, built) for k in steps)
        rep = report(
            on_target, on_host, _model(scenario, duration, seed), target.costs, built, steps, traces, unit.source,
            target.static_stack(), clock_mhz, budget, required,
        )  # fmt: skip
    return rep, on_target


def write(rep: Report, flight: loop.Flight, out: Path, double: bool) -> list[Path]:
    """results.npz (simulate's arrays, and the step's instructions, cycle bounds, return code and stack),
    pil.json (the report) and pil_instructions.png into out; each file whole or not at all."""
    from aerialmanip_cg.export import result_arrays
    from aerialmanip_cg.files import atomic_write_with, write_json

    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".pil-", dir=out))
    try:
        arrays = {**result_arrays(flight.result), **rep.arrays}
        atomic_write_with(staging / "results.npz", lambda f: np.savez_compressed(f, **arrays))
        write_json(staging / "pil.json", rep.summary)
        title = f"The {'double' if double else 'float'} unit's step on the emulated Cortex-M4F"
        a = rep.arrays
        figure(flight.result.t, a["instructions"], a["cycles_upper"], rep.summary["clock_mhz"], title, staging)
        names = ("results.npz", "pil.json", "pil_instructions.png")
        for name in names:
            os.replace(staging / name, out / name)
        return [out / name for name in names]
    finally:
        shutil.rmtree(staging, ignore_errors=True)
