"""tune from a broken start, beside the lane core's own time for the runs it flew.

    python benchmarks/bench_tune.py

The start is certified.toml's vehicle with k_P = 0.05, k_D = 40 (the paper's Table 3 values) and
lambda2* = 5, far from good gains (the verdict issue's case). The target is 120 s. The result is
judged on 4,000 fresh draws (seed 987654, which no design step or certificate of tune uses).
The baseline is the lane core's time for the candidates' runs alone: the design draws, packed
once, flown with the tuned gains, times the candidates that ran.
"""

import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    import tomlkit

    import aerialmanip_cg as am
    from aerialmanip_cg.gains.certificate import certify
    from aerialmanip_cg.gains.tune import _design_draws, tune
    from aerialmanip_cg.packing import pack_runs, with_gains
    from aerialmanip_cg.runs import run_outcomes, widest_lanes
    from aerialmanip_cg.uncertainty import uncertainty_of

    document = tomlkit.parse((ROOT / "scenarios" / "certified.toml").read_text())
    document["gains"]["k_P"], document["gains"]["k_D"], document["gains"]["lambda2_star"] = 0.05, 40.0, 5.0
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "broken.toml"
        path.write_text(tomlkit.dumps(document))
        broken = am.load_scenario(path)
        start = time.perf_counter()
        result = tune(broken, workers=2)
        wall = time.perf_counter() - start
    fresh = certify(result.scenario, runs=4000, seed=987654, workers=2)
    u = uncertainty_of(broken)
    packed = pack_runs(_design_draws(u, 0, 0, result.design_draws))
    start = time.perf_counter()
    run_outcomes(with_gains(packed, result.gains), u.requirements, lanes=widest_lanes(broken), workers=2)
    per_candidate = time.perf_counter() - start
    print(
        f"tune from the broken start: {'a design that passes' if result.passed else 'no design'} in {wall:.0f} s "
        f"(target <= 120 s), {result.rounds} round(s), {result.evaluations} candidates, {result.design_draws} design "
        f"draws at the end; fresh draws: {fresh.failures} of {fresh.runs:,} fail. The lane core alone: "
        f"{per_candidate:.2f} s a candidate on the final design draws, {per_candidate * result.evaluations:.0f} s "
        "for as many candidates (more than tune spent: its first round flies fewer draws)"
    )


if __name__ == "__main__":
    main()
