"""Runs in the air (docs/air.md), each beside a baseline measured in the same run.

    python benchmarks/bench_air.py

- A 20 s run of scenarios/turbulence.toml (Dryden turbulence, gusts, drag) against the same
  vehicle's 20 s run in the paper's wind (scenarios/default.toml), on the scalar core and, for
  a batch of runs, on the lane core: the target is <= 1.3x.
- A certificate (1,375 runs) in the air against today's of default.toml: the target is <= 1.3x.
  Each run in the air draws its own turbulence and builds its Scenario (the air is not packed).
  Runs that fail stop early and cost less, so the air here is calm enough for every run to fly
  its 20 s (turbulence.toml's drag and gusts, a 0.5 to 1 m/s mean wind, sigma a fifth of light's),
  and the steps flown are printed beside the times.
"""

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def best_of(f, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    import aerialmanip_cg as am
    from aerialmanip_cg.gains.certificate import certify
    from aerialmanip_cg.runs import run_states, widest_lanes
    from aerialmanip_cg.uncertainty import with_noise_seed

    paper = am.load_scenario("default")
    air = am.load_scenario(ROOT / "scenarios" / "turbulence.toml")
    assert am.simulate(air).status.ok and am.simulate(paper).status.ok  # both fly their 20 s
    t_paper = best_of(lambda: am.simulate(paper), 20) * 1e3
    t_air = best_of(lambda: am.simulate(air), 20) * 1e3
    print(f"20 s run, scalar core: in the air {t_air:.2f} ms, in the paper's wind {t_paper:.2f} ms: "
          f"{t_air / t_paper:.2f}x (target <= 1.3x)")  # fmt: skip
    t_rows = best_of(lambda: air.wind.rows(air.simulation.step, 5001), 20) * 1e3
    print(f"  of which the air's rows (5,001 steps: turbulence, mean, gusts): {t_rows:.2f} ms")

    lanes = widest_lanes(paper)
    batch = 64 * lanes
    paper_runs = [(paper, paper.initial.draw(k)) for k in range(batch)]
    air_runs = [(s, s.initial.draw(k)) for k, s in ((k, with_noise_seed(air, 3, k)) for k in range(batch))]
    t_lp = best_of(lambda: run_states(paper_runs, lanes), 3) / batch * 1e3
    t_la = best_of(lambda: run_states(air_runs, lanes), 3) / batch * 1e3
    print(f"20 s run, {lanes}-lane core ({batch} runs a batch): in the air {t_la:.2f} ms a run, in the paper's "
          f"wind {t_lp:.2f} ms: {t_la / t_lp:.2f}x (target <= 1.3x)")  # fmt: skip

    calm_wind = replace(air.wind, w20=None, altitude=None, sigma=np.array([0.3, 0.3, 0.15]),
                        length=np.array([67.4, 67.4, 10.0]))  # fmt: skip
    uncertainty = {**air.uncertainty, "wind.mean_speed": {"distribution": "uniform", "low": 0.5, "high": 1.0}}
    calm = replace(air, wind=calm_wind, uncertainty=uncertainty)
    t_cp = best_of(lambda: certify(paper), 3)
    t_ca = best_of(lambda: certify(calm), 3)
    for name, s in (("in the air", calm), ("default.toml", paper)):
        cert = certify(s)
        print(f"  {name}: {cert.claim()}")
    print(
        f"certificate, 1,375 runs: in the air {t_ca:.2f} s, default.toml's {t_cp:.2f} s: {t_ca / t_cp:.2f}x "
        "(target <= 1.3x)"
    )


if __name__ == "__main__":
    main()
