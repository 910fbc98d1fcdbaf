"""The default scenario (20 s) through simulate(), against a NumPy+SciPy closed loop in the same run.

Prints wall time, real-time factor, memory, and the ratio to the baseline (solve_ivp RK23 with
max_step 0.01 s, like the paper's ode23). simulate() is shown twice: with the scenario's RK4 and
with the Bogacki-Shampine 3(2) pair at max_step 0.01 s, the baseline's own algorithm.

Then the truth plant (docs/truth_plant.md): the default run on the paper's model (the baseline),
with each effect of scenarios/truth.toml alone, and with all three. [sensing] needs the control
sampled, so those rows are also shown against the paper's model with the control sampled (the
like-for-like comparison, whose controller runs once a step instead of at every RK4 stage). The
target is all three under 3 times the default run.
"""

import resource
import sys
import time
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from numpy_closed_loop import NumpyClosedLoop  # noqa: E402

import aerialmanip_cg as am  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def best_of(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def main() -> None:
    s = am.load_scenario(ROOT / "scenarios" / "default.toml")
    duration = s.simulation.duration
    bs23 = replace(s, simulation=replace(s.simulation, integrator="bs23", max_step=0.01, rtol=1e-3, atol=1e-6))
    am.simulate(s)  # warm up
    t_rk4, res = best_of(lambda: am.simulate(s), 10)
    t_bs23, res23 = best_of(lambda: am.simulate(bs23), 10)
    tracemalloc.start()
    am.simulate(s)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()

    baseline = NumpyClosedLoop(s)
    x0 = s.initial.draw()
    t_np, sol = best_of(lambda: solve_ivp(baseline.rhs, (0, duration), x0, method="RK23", max_step=0.01), 1)
    diff = np.abs(sol.y[0:3, -1] - res.x[-1, 0:3]).max()

    print(f"default scenario, {duration:g} s simulated")
    print(
        f"  simulate() RK4 h = {s.simulation.step:g} s    : {t_rk4 * 1e3:8.2f} ms  ({duration / t_rk4:7.0f}x real time,"
        f" {res.steps} steps)"
    )
    print(
        f"  simulate() BS23 max_step 0.01 : {t_bs23 * 1e3:8.2f} ms  ({duration / t_bs23:7.0f}x real time,"
        f" {res23.steps} steps, {res23.rejected_steps} rejected)"
    )
    print(
        f"  NumPy+SciPy RK23 max_step 0.01: {t_np * 1e3:8.2f} ms  ({duration / t_np:7.1f}x real time,"
        f" {sol.t.size - 1} steps)"
    )
    print(f"  ratio baseline / simulate() : RK4 {t_np / t_rk4:.0f}x, BS23 {t_np / t_bs23:.0f}x (same algorithm)")
    print(f"  final UAV position, baseline vs simulate(): {diff:.2e} m apart")
    print(
        f"  memory: Python allocations during one run peak at {peak / 2**20:.2f} MiB; "
        f"process max RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB "
        "(interpreter, NumPy, SciPy and the core included)"
    )


def fastest_runs(cases: dict) -> dict[str, float]:
    """The fastest of 20 runs of each scenario, in two interleaved rounds of 10, so that a change
    of the machine's speed hits every case alike; every run must complete."""
    times = {}
    for _ in range(2):
        for name, scenario in cases.items():
            t, res = best_of(lambda scenario=scenario: am.simulate(scenario), 10)
            times[name] = min(times.get(name, t), t)
            assert res.status.ok, (name, res.status.reason)
    return times


def truth_plant() -> None:
    s = am.load_scenario(ROOT / "scenarios" / "default.toml")
    truth = am.load_scenario(ROOT / "scenarios" / "truth.toml")
    sampled = replace(s, simulation=replace(s.simulation, control="sampled"))
    # (scenario, its baseline): links and rotors work with either control; sensing needs it sampled.
    cases = {
        "default run, paper model": (s, None),
        "  + [plant.links]": (replace(s, links=truth.links), "default run, paper model"),
        "  + [rotors]": (replace(s, rotors=truth.rotors), "default run, paper model"),
        "control sampled, paper model": (sampled, "default run, paper model"),
        "  + [sensing]": (replace(sampled, sensing=truth.sensing), "control sampled, paper model"),
        "  all three (truth.toml)": (truth, "control sampled, paper model"),
    }
    times = fastest_runs({name: scenario for name, (scenario, _) in cases.items()})
    default = times["default run, paper model"]
    print(f"truth plant, default scenario (20 s), best of 20 runs; sampled control at {1 / s.simulation.step:g} Hz")
    for name, (_, base) in cases.items():
        against = f", {times[name] / times[base]:4.2f}x {base}" if base and base != "default run, paper model" else ""
        print(f"  {name:30s}: {times[name] * 1e3:7.2f} ms  ({times[name] / default:4.2f}x the default run{against})")
    ratio = times["  all three (truth.toml)"] / default
    verdict = "met" if ratio < 3 else "MISSED"
    print(f"  target, all three under 3x the default run on the paper model: {ratio:.2f}x, {verdict}")


if __name__ == "__main__":
    main()
    truth_plant()
