"""Campaign throughput and memory, against a Python loop of simulate() calls in the same run.

    python benchmarks/bench_campaign.py [--runs N] [--memory-runs N]

Runs the example campaign campaigns/wind_and_model_error.toml (the default 20 s scenario,
dispersed) on 2 local threads and on a Dask LocalCluster of 2 worker processes, and prints the
time per run beside the baseline: the same dispersed scenarios, one simulate() call after
another in one thread. Memory: the peak RSS of a fresh process running N and 10 N runs to disk.

The lane core (issue 13): the same campaign on the scalar core (lanes=1) and on every lane core
this CPU has, each beside the scalar core; and the cores alone, without the campaign's Python,
on the same runs in one thread.
"""

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "campaigns" / "wind_and_model_error.toml"

_MEMORY_CHILD = """
import resource, sys
from dataclasses import replace
from aerialmanip_cg.campaign import load_campaign, run_campaign
c = replace(load_campaign(sys.argv[1]), runs=int(sys.argv[2]))
run_campaign(c, workers=2, out=sys.argv[3], figures=False)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def baseline_per_run(campaign, n: int) -> float:
    """simulate() in a Python loop on the campaign's own dispersed scenarios."""
    from aerialmanip_cg.campaign.design import unit_design, values_of
    from aerialmanip_cg.campaign.engine import run_setup
    from aerialmanip_cg.scenario import InitialState
    from aerialmanip_cg.simulation import simulate

    scenarios = []
    for i, values in enumerate(values_of(campaign, unit_design(campaign, 0, n))):
        s, x0 = run_setup(campaign, i, values)
        scenarios.append(replace(s, initial=InitialState(nominal=x0)))
    start = time.perf_counter()
    for s in scenarios:
        simulate(s)
    return (time.perf_counter() - start) / n


def cores_alone(campaign, n: int) -> None:
    """The C of n of the campaign's runs, one thread: run_metrics one run after another, and
    simulate_lanes on all of them, with the scenarios and initial states made beforehand."""
    import numpy as np

    from aerialmanip_cg import _core
    from aerialmanip_cg.campaign.design import unit_design, values_of
    from aerialmanip_cg.campaign.engine import lane_cores, run_setup
    from aerialmanip_cg.simulation import plan, run_metrics

    plans, states = [], []
    for i, values in enumerate(values_of(campaign, unit_design(campaign, 0, n))):
        s, x0 = run_setup(campaign, i, values)
        plans.append(plan(s))
        states.append(x0)
    scalar = min(timed(lambda: [run_metrics(p, x) for p, x in zip(plans, states, strict=True)]) for _ in range(2))
    print(f"scalar core alone, 1 thread: {scalar / n * 1e3:.3f} ms per run ({n} runs)")
    params, x0 = np.array([p.params for p in plans]), np.array(states)
    last = np.empty_like(x0)
    for lanes, isa in lane_cores().items():
        t = min(
            timed(lambda lanes=lanes: _core.simulate_lanes(lanes, plans[0].step, plans[0].config, params, x0, last))
            for _ in range(2)
        )
        print(
            f"{lanes}-lane {isa} core alone, 1 thread: {t / n * 1e3:.3f} ms per run, {scalar / t:.2f} x the scalar core"
        )


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def peak_rss_mb(runs: int) -> float:
    with tempfile.TemporaryDirectory() as out:
        text = subprocess.run(
            [sys.executable, "-c", _MEMORY_CHILD, str(SPEC), str(runs), out],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    return int(text.split()[-1]) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--baseline-runs", type=int, default=500)
    parser.add_argument("--memory-runs", type=int, default=10_000, help="N: peak RSS at N and 10 N runs (0: skip)")
    args = parser.parse_args()

    from distributed import Client, LocalCluster

    from aerialmanip_cg.campaign import load_campaign, run_campaign
    from aerialmanip_cg.campaign.engine import lane_cores

    campaign = replace(load_campaign(SPEC), runs=args.runs)
    base = baseline_per_run(campaign, args.baseline_runs)
    print(f"baseline: simulate() in a loop, {args.baseline_runs} dispersed runs: {base * 1e3:.2f} ms per run")

    cores_alone(campaign, min(args.runs, 512))
    t_threads = timed(lambda: run_campaign(campaign, workers=2, lanes=1))
    per = t_threads / args.runs
    print(
        f"campaign, 2 threads, scalar core: {args.runs} runs in {t_threads:.1f} s (target <= 40 s for 10,000): "
        f"{per * 1e3:.2f} ms per run, {per / base:.2f} x the baseline (target <= 0.6)"
    )
    targets = {8: 5.0, 4: 2.5}
    for lanes, isa in lane_cores().items():
        t = timed(lambda lanes=lanes: run_campaign(campaign, workers=2, lanes=lanes))
        print(
            f"campaign, 2 threads, {lanes}-lane {isa} core: {args.runs} runs in {t:.1f} s (target <= 8 s for 10,000 "
            f"with the widest core): {t / args.runs * 1e3:.3f} ms per run, {t_threads / t:.2f} x faster than the "
            f"scalar core (target >= {targets.get(lanes, 1):g})"
        )
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        t_dask = timed(lambda: run_campaign(campaign, client=client, lanes=1))
    print(
        f"campaign, Dask LocalCluster (2 worker processes): {t_dask:.1f} s, "
        f"{t_dask / t_threads:.2f} x the thread backend (target <= 1.25)"
    )
    if args.memory_runs:
        small, large = peak_rss_mb(args.memory_runs), peak_rss_mb(10 * args.memory_runs)
        print(
            f"peak RSS: {small:.0f} MB at {args.memory_runs} runs, {large:.0f} MB at {10 * args.memory_runs} runs: "
            f"{large / small:.2f} x (target <= 1.2)"
        )
    print(f"this process: peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
