"""The default scenario (20 s) through simulate(), against a NumPy+SciPy closed loop in the same run.

Prints wall time, real-time factor, memory, and the ratio to the baseline (solve_ivp RK23 with
max_step 0.01 s, like the paper's ode23). simulate() is shown twice: with the scenario's RK4 and
with the Bogacki-Shampine 3(2) pair at max_step 0.01 s, the baseline's own algorithm.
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


if __name__ == "__main__":
    main()
