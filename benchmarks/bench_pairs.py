"""Every (arm, controller) pair's speed, and the paper pair's beside a baseline build.

For each pair: the closed-loop right-hand side cl_rhs_quadratic per row of a 20,000-row batch
(the compiled core's batched call, its outputs allocated once),
and simulate() of its scenario (20 s of RK4 at 4 ms), each the best of many rounds. With
--baseline DIR (an older tree installed there with `pip install --target DIR .`), the paper
pair's two figures are also measured on that build: each round runs one subprocess per build, the
two interleaved, so that both see the same machine. The target: the paper pair within 5 % of the
baseline's.

    python benchmarks/bench_pairs.py [--baseline DIR] [--rounds N]
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROWS = 20_000


def measure(pairs: bool) -> dict[str, dict[str, float]]:
    """In this process: the figures of the paper pair (pairs False) or of every pair."""
    import numpy as np

    import aerialmanip_cg as am
    from aerialmanip_cg import _core
    from aerialmanip_cg.core import FUNCTIONS, qualified
    from aerialmanip_cg.simulation import closed_loop_params, initial_state

    default = am.load_scenario(ROOT / "scenarios" / "default.toml")
    cases = {"paper/paper": default}
    if pairs:
        hanging = am.load_scenario(ROOT / "scenarios" / "hanging.toml")
        cases |= {
            "paper/integral": default.with_controller("integral"),
            "hanging/paper": hanging,
            "hanging/integral": hanging.with_controller("integral"),
        }
    out = {}
    for name, s in cases.items():
        rng = np.random.default_rng(1)
        x = np.array([initial_state(s, s.initial.draw_with(rng)) for _ in range(ROWS)])
        t = np.zeros((ROWS, 1))
        params = closed_loop_params(s)
        # The function's index as either build names it (qualified takes the arm, and here the
        # controller); the outputs are allocated once, so that page faults are not timed.
        index, _, sizes = FUNCTIONS[qualified("cl_rhs_quadratic", *((s.arm, s.controller) if pairs else ()))]
        outputs = tuple(np.empty((ROWS, size)) for size in sizes)
        _core.call(index, ROWS, (t, x, params), outputs)
        rhs = []
        for _ in range(5):
            start = time.perf_counter()
            _core.call(index, ROWS, (t, x, params), outputs)
            rhs.append((time.perf_counter() - start) / ROWS)
        am.simulate(s)
        runs = []
        for _ in range(5):
            start = time.perf_counter()
            am.simulate(s)
            runs.append(time.perf_counter() - start)
        out[name] = {"cl_rhs": min(rhs), "simulate": min(runs)}
    return out


def subprocess_figures(pythonpath: str | None, pairs: bool) -> dict:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    cmd = [sys.executable, __file__, "--worker"] + (["--pairs"] if pairs else [])
    return json.loads(subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="a folder holding an older build (pip install --target)")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--pairs", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(measure(args.pairs)))
        return
    best: dict[str, dict[str, dict[str, float]]] = {}
    for _ in range(args.rounds):
        builds = {"now": subprocess_figures(None, True)}
        if args.baseline:
            builds["baseline"] = subprocess_figures(str(Path(args.baseline).resolve()), False)
        for build, figures in builds.items():
            for pair, values in figures.items():
                slot = best.setdefault(build, {}).setdefault(pair, dict(values))
                for key, value in values.items():
                    slot[key] = min(slot[key], value)
    now = best["now"]
    ref = now["paper/paper"]
    print(f"every pair, best of {args.rounds} rounds of 5: cl_rhs_quadratic per row of {ROWS:,}, simulate 20 s")
    for pair, v in now.items():
        print(
            f"  {pair:18s} cl_rhs {v['cl_rhs'] * 1e9:7.1f} ns ({v['cl_rhs'] / ref['cl_rhs']:4.2f}x)   "
            f"simulate {v['simulate'] * 1e3:6.2f} ms ({v['simulate'] / ref['simulate']:4.2f}x the paper pair)"
        )
    if "baseline" in best:
        base = best["baseline"]["paper/paper"]
        print(f"the paper pair against the baseline build ({args.baseline}), the same rounds, interleaved:")
        for key, unit, scale in (("cl_rhs", "ns", 1e9), ("simulate", "ms", 1e3)):
            ratio = ref[key] / base[key]
            verdict = "met" if ratio <= 1.05 else "MISSED"
            print(
                f"  {key:9s} baseline {base[key] * scale:7.2f} {unit}, now {ref[key] * scale:7.2f} {unit}: "
                f"{ratio:4.2f}x (target <= 1.05: {verdict})"
            )


if __name__ == "__main__":
    main()
