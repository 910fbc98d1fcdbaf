"""The certificate, the falsifier and verify-gains, each beside a baseline measured in the same run.

    python benchmarks/bench_certificate.py

- The certificate of the default scenario (1,375 runs) against a 1,375-run campaign of the same
  draws (sampling = "random", the same seed, 2 threads, no files): the target is at most 1.3x.
- A 2,000-run falsification of the certified scenario, which spends its whole budget (on the
  default the falsifier stops at its first failing generation), beside the certificate's time
  per run: the target is at most 4 s.
- verify-gains from start to verdict (theory, certificate, falsifier) of the default scenario
  (whose falsifier stops early) and of the certified one (whose does not): the target is 5 s.
- A certificate at a risk a flight needs, eps = 1e-4 at beta = 1e-6 (138,000 runs of
  certified.toml, with its progress), beside the lane core's own time for the same runs (drawn
  and packed before the clock starts): the target is at most 1.2x. And what building a Scenario
  per draw, the path before packing, costs, measured on 5,000 draws. Skip with --quick.
- Short runs: runs that mostly leave Q early (the retired certified gains with K_Q = 2.2), on
  the lane core against the scalar core, 1 thread.
"""

import statistics
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def best_of(f, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def flight_grade(certified) -> None:
    from aerialmanip_cg.gains.certificate import certify, sample_size
    from aerialmanip_cg.packing import Packing, draws
    from aerialmanip_cg.runs import run_outcomes, widest_lanes
    from aerialmanip_cg.uncertainty import uncertainty_of

    u = uncertainty_of(certified)
    n = sample_size(1e-4, 1e-6)
    lanes = widest_lanes(certified)
    start = time.perf_counter()
    packed = draws(u, 0, range(n), Packing(u))
    t_pack = time.perf_counter() - start
    start = time.perf_counter()
    run_outcomes(packed, u.requirements, lanes=lanes, workers=2)
    t_core = time.perf_counter() - start
    shown = [0.0]

    def progress(f: float) -> None:
        if f >= shown[0] + 0.25:
            shown[0] = f
            print(f"    certificate: {100 * f:.0f} % of {n:,} runs")

    start = time.perf_counter()
    cert = certify(certified, risk=1e-4, workers=2, progress=progress)
    t_cert = time.perf_counter() - start
    start = time.perf_counter()
    for k in range(5000):
        u.draw(0, k)
    t_scenarios = (time.perf_counter() - start) / 5000 * n
    print(
        f"certificate at eps = 1e-4, beta = 1e-6 ({n:,} runs of certified): {t_cert:.1f} s against the lane core's "
        f"{t_core:.1f} s for the same runs: {t_cert / t_core:.2f}x (target <= 1.2x); {cert.claim()}. Drawing and "
        f"packing them: {t_pack:.1f} s; a Scenario per draw would take {t_scenarios:.0f} s"
    )


def main() -> None:
    import sys

    import aerialmanip_cg as am
    from aerialmanip_cg.campaign import run_campaign
    from aerialmanip_cg.campaign.spec import parse_campaign
    from aerialmanip_cg.gains.certificate import certify
    from aerialmanip_cg.gains.falsify import falsify
    from aerialmanip_cg.runs import lane_cores

    default = am.load_scenario("default")
    spec = {
        "scenario": str(ROOT / "scenarios" / "default.toml"),
        "runs": 1375,
        "seed": 0,
        "dispersions": default.uncertainty,
        "failure": default.requirements,
    }
    campaign = parse_campaign(spec, str(ROOT / "campaigns" / "bench.toml"))
    t_campaign = best_of(lambda: run_campaign(campaign, workers=2, figures=False))
    t_cert = best_of(lambda: certify(default, workers=2))
    print(
        f"certificate of default, 1,375 runs:   {t_cert:.2f} s  (campaign of the same runs {t_campaign:.2f} s: "
        f"{t_cert / t_campaign:.2f}x, target <= 1.3x)"
    )
    certified = am.load_scenario("certified")
    falsified = falsify(certified, budget=2000, workers=2)
    start = time.perf_counter()
    falsify(certified, budget=2000, workers=2)
    t_fals = time.perf_counter() - start
    print(
        f"falsifier on certified, budget 2,000: {t_fals:.2f} s for {falsified.runs} runs "
        f"({1e3 * t_fals / falsified.runs:.2f} ms a run; the certificate {1e3 * t_cert / 1375:.2f} ms a run; "
        f"target <= 4 s); found: {falsified.found}"
    )
    for name, s in (("default", default), ("certified", certified)):
        t_verify = best_of(lambda s=s: am.verify_gains(s, maps=False, workers=2), repeat=2)
        print(f"verify-gains {name} (everything): {t_verify:.2f} s  (target <= 5 s)")
    if "--quick" not in sys.argv:
        flight_grade(certified)
    retired = am.load_scenario(ROOT / "tests" / "data" / "retired_certified.toml")
    short = replace(retired, limits=replace(retired.limits, K_Q=2.2))
    cert = certify(short, runs=400, lanes=1, workers=1)
    median_stop = statistics.median(cert.outcomes.t_stop)
    t_scalar = best_of(lambda: certify(short, runs=400, lanes=1, workers=1), repeat=2)
    for lanes, isa in lane_cores().items():
        t_lanes = best_of(lambda lanes=lanes: certify(short, runs=400, lanes=lanes, workers=1), repeat=2)
        print(
            f"short runs (median stop {median_stop:.2f} s), 400 runs, 1 thread: {isa} {lanes} lanes "
            f"{1e3 * t_lanes / 400:.3f} ms a run, scalar {1e3 * t_scalar / 400:.3f} ms: {t_scalar / t_lanes:.2f}x"
        )


if __name__ == "__main__":
    main()
