"""Command line: aerialmanip-cg simulate | verify-gains (CONTRACT.md).

Exit status: 0 when all is well, 1 when a check fails or a run stops early, 2 on bad input
(a message on stderr, no traceback).
"""

import argparse
import sys
from pathlib import Path

from aerialmanip_cg.scenario import ScenarioError, load_scenario

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _nonnegative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be non-negative, got {value}")
    return value


def _simulate(args) -> int:
    from aerialmanip_cg.export import write_results
    from aerialmanip_cg.figures import write_figures
    from aerialmanip_cg.simulation import simulate
    from aerialmanip_cg.summary import summarize

    scenario = load_scenario(args.scenario)
    result = simulate(scenario, seed=args.seed, duration=args.duration, output_every=args.output_every)
    summary = summarize(result)
    out = Path(args.out) if args.out else Path("out") / scenario.name
    files = write_results(result, summary, out)
    if not args.no_plots:
        files += write_figures(result, out)
    ee, uav = summary["end_effector_error_m"], summary["uav_error_m"]
    print(f"scenario {scenario.name}: {result.status.reason}")
    print(
        f"  {summary['simulated_time_s']:.3f} s simulated in {summary['wall_time_s'] * 1e3:.1f} ms "
        f"({summary['real_time_factor']:.0f}x real time, {result.steps} {scenario.simulation.integrator} steps)"
    )
    for label, key in (("whole run", "whole_run"), (f"after {scenario.simulation.transient:g} s", "after_transient")):
        if ee[key]["max"] is None:
            print(f"  {label}: no samples (the run ended before)")
            continue
        print(
            f"  end-effector error {label}: max {ee[key]['max'] * 1e3:.3f} mm, rms {ee[key]['rms'] * 1e3:.3f} mm; "
            f"UAV error: max {uav[key]['max'] * 1e3:.3f} mm, rms {uav[key]['rms'] * 1e3:.3f} mm"
        )
    print(
        f"  thrust {summary['thrust_N']['min']:.3f} .. {summary['thrust_N']['max']:.3f} N, "
        f"saturated at {result.thrust_saturated_steps} steps; max cond J {summary['cond_J_max']:.3f}"
    )
    print(f"  wrote {len(files)} files to {out}/")
    return EXIT_OK if result.status.ok else EXIT_FAILED


def _verify_gains(args) -> int:
    from aerialmanip_cg.gain_conditions import format_report, verify_gains

    report = verify_gains(load_scenario(args.scenario))
    if args.plot:
        from aerialmanip_cg.gain_maps import write_gain_maps

        for path in write_gain_maps(report, Path(args.plot)):
            print(f"wrote {path}", file=sys.stderr)
    print(report.to_json() if args.json else format_report(report))
    return EXIT_OK if report.passed else EXIT_FAILED


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="aerialmanip-cg", description="Aerial manipulator of Mimmo et al. (2020).")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="closed-loop run of a scenario: data, summary and figures")
    s.add_argument("scenario", help="scenario TOML file")
    s.add_argument("--out", help="output folder (default out/<scenario name>)")
    s.add_argument("--seed", type=_nonnegative_int, help="seed of the random initial state")
    s.add_argument("--duration", type=_positive_float, help="simulated time [s]")
    s.add_argument("--output-every", type=_positive_int, help="record every N-th step (1: every step)")
    s.add_argument("--no-plots", action="store_true", help="skip the figures")
    s.set_defaults(run=_simulate)
    v = sub.add_parser("verify-gains", help="the paper's gain conditions and local stability")
    v.add_argument("scenario", help="scenario TOML file")
    v.add_argument("--json", action="store_true", help="machine-readable output")
    v.add_argument("--plot", help="PNG file for the admissible-gain maps (a second one is written beside it)")
    v.set_defaults(run=_verify_gains)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except ScenarioError as exc:
        print(f"aerialmanip-cg: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (ValueError, OSError) as exc:
        print(f"aerialmanip-cg: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
