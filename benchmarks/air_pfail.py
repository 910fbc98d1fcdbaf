"""P(fail) of the shipped designs in Dryden turbulence: the study behind docs/air.md's table.

    python benchmarks/air_pfail.py [--runs N]

The air of scenarios/turbulence.toml (its drag and its [uncertainty]: the mean wind from any
direction at 1.5 to 2.5 m/s here, the first gust's amplitude and start, the initial state, each
run's own turbulence), with the gains of scenarios/default.toml and of scenarios/certified.toml,
at each severity at 10 m. P(fail) by Monte Carlo (the exact Clopper-Pearson interval) and by
`risk`'s subset simulation, each from its own runs.
"""

import argparse
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def scenarios():
    import aerialmanip_cg as am
    from aerialmanip_cg.air import SEVERITY_W20

    air = am.load_scenario(ROOT / "scenarios" / "turbulence.toml")
    uncertainty = dict(air.uncertainty)
    for design in ("default", "certified"):
        gains = am.load_scenario(design).gains
        for severity, w20 in SEVERITY_W20.items():
            wind = replace(air.wind, w20=w20, altitude=10.0)
            yield design, severity, replace(air, name=f"{design}-{severity}", gains=gains, wind=wind,
                                            uncertainty=uncertainty)  # fmt: skip


def main() -> None:
    from aerialmanip_cg.gains.risk import estimate

    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=2000, help="Monte Carlo runs per case")
    args = parser.parse_args()
    columns = ("design", "severity", "Monte Carlo: P(fail), 95 % interval (runs)", "subset simulation: the same")
    print("| " + " | ".join(columns) + " |")
    print("|---|---|---|---|")
    for design, severity, s in scenarios():
        mc = estimate(s, method="mc", target_cov=1e-9, budget=args.runs, seed=1)
        subset = estimate(s, method="subset", budget=20_000, seed=2)
        row = [design, severity]
        for e in (mc, subset):
            lo, hi = e.interval if e.interval is not None else (float("nan"), float("nan"))
            row.append(f"{e.probability:.3f} [{lo:.3f}, {hi:.3f}] ({e.runs:,})")
        print("| " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
