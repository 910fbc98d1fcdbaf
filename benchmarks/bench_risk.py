"""Risk estimates (gains/risk.py) against Monte Carlo, and their honesty, in one run.

    python benchmarks/bench_risk.py [--repetitions 20] [--skip-known]

1. A problem with a known answer: the certified design flown 1 s, nothing uncertain but the wind's
   strength s0 (uniform on [0, b]), failing when the UAV strays more than 5 cm; its failure set
   is s0 > s*, s* found by bisection on the margin, so P(fail) = (b - s*) / b is set to 1e-6 and
   1e-3. Each method is repeated with independent seeds: the spread of the estimates against
   their mean reported CoV, how many intervals hold the truth, and the runs. Monte Carlo is run
   at 1e-3; at 1e-6 its cost for the same CoV is computed from its measured time per run.
   Then a cliff: the default vehicle flown 8 s, nothing uncertain but its wind force (normal, mean
   0.2 N), whose margin is nearly flat over both tails and then falls where the arm is pushed out
   of Q (a guard fires); the force past which it fails is found by bisection and the normal's
   std set so that P(fail) = 1e-5. Estimates that are not estimates (below a level, not
   estimated) are counted apart.
2. The shipped designs over their declared uncertainty, 20 s flights: default.toml and
   certified.toml by subset simulation and cross-entropy, beside Monte Carlo on the same problem
   (as far as Monte Carlo reaches in its budget).
"""

import argparse
import math
import time
from dataclasses import replace

import numpy as np


def known_problem(am, truth: float):
    from aerialmanip_cg.runs import run_outcomes, widest_lanes

    base = am.load_scenario("certified")
    base = replace(
        base,
        simulation=replace(base.simulation, duration=1.0, transient=0.0),
        initial=replace(base.initial, spread=np.zeros(18)),
        uncertainty={},
        requirements={"uav_error_max": 0.05},
    )
    lanes = widest_lanes(base)

    def margin(v: float) -> float:
        runs = [(replace(base, wind=replace(base.wind, s0=float(v))), base.initial.nominal)]
        return float(run_outcomes(runs, dict(base.requirements), lanes=lanes).margin[0])

    low, high = 0.0, 8.0
    while high - low > 1e-12 * high:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if margin(mid) > 0 else (low, mid)
    b = high / (1.0 - truth)
    return replace(base, uncertainty={"wind.s0": {"distribution": "uniform", "low": 0.0, "high": b}})


def cliff_problem(am, truth: float):
    from statistics import NormalDist

    from aerialmanip_cg.runs import run_outcomes, widest_lanes

    base = am.load_scenario("default")
    base = replace(
        base,
        simulation=replace(base.simulation, duration=8.0),
        initial=replace(base.initial, spread=np.zeros(18)),
        uncertainty={},
        requirements={},
    )
    lanes = widest_lanes(base)

    def margin(v: float) -> float:
        runs = [(replace(base, wind=replace(base.wind, force_uav=float(v))), base.initial.nominal)]
        return float(run_outcomes(runs, {}, lanes=lanes).margin[0])

    low, high, mean = 0.25, 0.5, 0.2
    while high - low > 1e-12:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if margin(mid) > 0 else (low, mid)
    std = (high - mean) / -NormalDist().inv_cdf(truth)
    return replace(base, uncertainty={"wind.force_uav": {"distribution": "normal", "mean": mean, "std": std}})


def repeat(estimate, scenario, truth: float, method: str, repetitions: int, **kwargs) -> str:
    start = time.perf_counter()
    results = [estimate(scenario, method=method, seed=seed, workers=2, **kwargs) for seed in range(repetitions)]
    wall = time.perf_counter() - start
    estimated = [r for r in results if r.estimated]
    others = {}
    for r in results:
        if not r.estimated:
            others[r.kind] = others.get(r.kind, 0) + 1
    apart = "; " + ", ".join(f"{n} {kind.replace('_', ' ')}" for kind, n in others.items()) if others else ""
    runs = np.mean([r.runs for r in results])
    if len(estimated) < 2:
        return f"  {method:6s}: {len(estimated)} estimates of {repetitions}{apart}; {runs:,.0f} runs each"
    p = np.array([r.probability for r in estimated])
    covered = sum(r.interval[0] <= truth <= r.interval[1] for r in estimated)
    return (
        f"  {method:6s}: mean {p.mean():.3g} (truth {truth:.3g}); spread of the estimates {p.std(ddof=1) / truth:.3f} "
        f"against the mean reported CoV {np.mean([r.cov for r in estimated]):.3f}; {covered} of {len(estimated)} "
        f"intervals hold the truth{apart}; {runs:,.0f} runs an estimate ({wall / repetitions:.1f} s)"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repetitions", type=int, default=20)
    parser.add_argument("--skip-known", action="store_true")
    parser.add_argument("--cliff-repetitions", type=int, default=10, help="repetitions on the cliff (45 s each)")
    args = parser.parse_args()
    import aerialmanip_cg as am
    from aerialmanip_cg.gains.risk import estimate

    if not args.skip_known:
        for truth in (1e-3, 1e-6):
            scenario = known_problem(am, truth)
            print(f"known answer P(fail) = {truth:g} (wind strength past its threshold, 1 s flights):")
            for method in ("subset", "ce"):
                print(repeat(estimate, scenario, truth, method, args.repetitions, target_cov=10.0))
            if truth >= 1e-3:
                print(repeat(estimate, scenario, truth, "mc", args.repetitions, target_cov=0.3))
            else:
                start = time.perf_counter()
                mc = estimate(scenario, method="mc", budget=20_000, target_cov=1e-9, workers=2)
                per_run = (time.perf_counter() - start) / mc.runs
                needed = (1 - truth) / (truth * 0.3**2)
                print(
                    f"  mc    : {mc.runs:,} runs, {mc.claim()}; a CoV of 0.3 at {truth:g} needs {needed:,.0f} runs, "
                    f"{needed * per_run / 3600:.1f} h at its {1e3 * per_run:.2f} ms a run"
                )
        truth = 1e-5
        scenario = cliff_problem(am, truth)
        print(f"known answer P(fail) = {truth:g} on a cliff (default vehicle, wind force normal, 8 s flights):")
        for method in ("subset", "ce"):
            print(repeat(estimate, scenario, truth, method, args.cliff_repetitions))
    for name in ("default", "certified"):
        scenario = am.load_scenario(name)
        print(f"{name}.toml over its declared uncertainty (20 s flights):")
        for method, options in (("subset", {}), ("ce", {}), ("mc", {"target_cov": 0.1, "budget": 40_000})):
            start = time.perf_counter()
            e = estimate(scenario, method=method, workers=2, **options)
            cov = f"CoV {e.cov:.2f}, " if math.isfinite(e.cov) else ""
            print(f"  {method:6s}: {e.claim()} ({cov}{time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
