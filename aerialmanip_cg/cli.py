"""Command line: aerialmanip-cg simulate | verify-gains | campaign | replay.

Exit status: 0 when all is well, 1 when a check fails or a run stops early (or a campaign's
acceptance fails), 2 on bad input (a message on stderr, no traceback), 130 when interrupted.
"""

import argparse
import math
import shlex
import sys
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def load_scenario(source: str | Path):
    """The scenario a command line names: a file or a shipped name, never TOML text (which
    load_scenario takes a string with a newline for; a file's name may hold one)."""
    from aerialmanip_cg.scenario import load_scenario as load

    return load(Path(source) if "\n" in str(source) else source)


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


# The most threads or local Dask workers a command starts: far beyond a machine's cores, and far
# below what makes a process fail to start threads.
MAX_WORKERS = 256


def _workers(text: str) -> int:
    value = _positive_int(text)
    if value > MAX_WORKERS:
        raise argparse.ArgumentTypeError(
            f"at most {MAX_WORKERS} workers, got {value} (this machine has {_cores()} cores)"
        )
    return value


def _cores() -> int:
    import os

    return os.cpu_count() or 1


def _nonnegative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be non-negative, got {value}")
    return value


def _confidence(text: str) -> float:
    """1 - beta, written as 0.999999 or 1-1e-6; returns beta."""
    compact = text.replace(" ", "")
    try:
        beta = float(compact[2:]) if compact.startswith("1-") else 1.0 - float(compact)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a confidence such as 0.999999 or 1-1e-6: {text!r}") from None
    if not 0 < beta < 1:
        raise argparse.ArgumentTypeError(f"the confidence must be strictly between 0 and 1, got {text}")
    return beta


def _risk(text: str) -> float:
    value = _positive_float(text)
    if not value < 1:
        raise argparse.ArgumentTypeError(f"the risk is a probability below 1, got {text}")
    return value


def _drawn(scenario, run: int, seed: int):
    """Run `run` of the scenario's declared uncertainty drawn with `seed`, pinned (--draw)."""
    from dataclasses import replace

    from aerialmanip_cg.gains.falsify import pinned
    from aerialmanip_cg.uncertainty import uncertainty_of

    drawn, x0, _ = uncertainty_of(scenario).draw(seed, run)
    return replace(pinned(drawn, x0), name=f"{scenario.name[:80]}-draw{run}")


def _simulate(args) -> int:
    from aerialmanip_cg.simulation import plan, simulate

    scenario = load_scenario(args.scenario)
    if args.draw is not None:
        scenario = _drawn(scenario, args.draw, args.seed or 0)
    out = _output_folder(_named_folder(args.out) if args.out is not None else Path("out") / scenario.name)
    plan(scenario, args.duration, args.output_every)  # bad requests fail before any warning
    required = _requirements(scenario)
    if not args.quiet:
        _warn(scenario, args.duration)
    result = simulate(
        scenario,
        seed=args.seed if args.draw is None else None,
        duration=args.duration,
        output_every=args.output_every,
        progress=None if args.quiet else _ProgressLine("simulating"),
    )
    code = _report_run(result, out, args.no_plots, args.format, args.dpi)
    if code == EXIT_OK:
        code = _judge_requirements(result, required)
    if args.animate:
        from aerialmanip_cg.animation import Frames, animate

        print(f"  wrote {animate(Frames.of(result), out / 'animation.gif')}")
    return code


def _animate(args) -> int:
    from aerialmanip_cg.animation import Frames, animate, frame_count
    from aerialmanip_cg.simulation import simulate

    source = Path(args.source)
    if source.is_dir():
        frames = Frames.load(source)
    else:
        scenario = load_scenario(args.source)
        frame_count(scenario.simulation.duration, args.fps, args.speed)  # before the run, not after
        frames = Frames.of(simulate(scenario))
    progress = _ProgressLine("animating")
    print(f"wrote {animate(frames, _named_file(args.out, '--out'), fps=args.fps, speed=args.speed, progress=progress)}")
    return EXIT_OK


class _ProgressLine:
    """A line on stderr for a task that takes more than a second, when stderr is a terminal."""

    def __init__(self, what: str):
        import time

        self.what, self.start, self.clock = what, time.monotonic(), time.monotonic

    def __call__(self, fraction: float) -> None:
        if not sys.stderr.isatty() or self.clock() - self.start < 1.0:
            return
        end = "\n" if fraction >= 1.0 else ""
        print(f"\r{self.what}: {100 * min(fraction, 1.0):5.1f} %", end=end, file=sys.stderr, flush=True)


def _warn(scenario, duration: float | None) -> None:
    """Warnings that do not stop a run: a step beyond RK4's stability at hover, a run shorter
    than its transient."""
    from aerialmanip_cg.gains.stability import hover_jacobians, rk4_max_step

    sim = scenario.simulation
    duration = sim.duration if duration is None else duration
    if duration <= sim.transient:
        print(
            f"warning: the run ({duration:g} s) ends before its transient ({sim.transient:g} s): "
            "the after-transient figures will be empty",
            file=sys.stderr,
        )
    if sim.integrator != "rk4":
        return
    import numpy as np

    q = scenario.initial.nominal[6:9][None]
    try:
        (A,) = hover_jacobians(scenario, q, scenario.reference.p_e0[None])
        h_max = rk4_max_step(np.linalg.eigvals(A))
    except ValueError:
        return  # a singular nominal pose: the run itself will say so
    if sim.step > h_max:
        print(
            f"warning: step {sim.step:g} s exceeds the largest stable RK4 step {h_max:.3g} s at hover "
            "(verify-gains checks it along the reference)",
            file=sys.stderr,
        )


def _output_folder(out: Path) -> Path:
    """out, checked before any work: a folder or nothing yet, and writable."""
    try:
        if out.exists() and not out.is_dir():
            raise ValueError(f"{out}: --out exists and is not a folder")
        out.mkdir(parents=True, exist_ok=True)
    except ValueError as exc:
        if "null" in str(exc):
            raise ValueError(f"{str(out)!r}: not a valid folder name (it holds a null byte)") from None
        raise
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename and str(exc.filename) != str(out) else ""
        raise ValueError(f"{out}: cannot create the output folder: {exc.strerror}{where}") from None
    return out


def _named_folder(text: str) -> Path:
    """--out as given; an empty or blank one names no folder (Path('') would be the working folder)."""
    if not text.strip():
        raise ValueError(f"--out {text!r} names no folder")
    return Path(text)


def _named_file(text: str, option: str) -> Path:
    """A file option as given; an empty or blank one names no file."""
    if not text.strip():
        raise ValueError(f"{option} {text!r} names no file")
    return Path(text)


def _check_plot(path: Path, scenario) -> None:
    """--plot checked before any run: a PNG file name whose folder exists or can be made, and a
    scenario of the paper's controller (the maps are of its gains)."""
    from aerialmanip_cg.core import DEFAULT_CONTROLLER

    if scenario.controller != DEFAULT_CONTROLLER:
        raise ValueError(
            f"--plot: the admissible-gain maps are of the '{DEFAULT_CONTROLLER}' controller's gains, and "
            f"{scenario.name} uses '{scenario.controller}'"
        )
    _check_png(path, "--plot")


def _check_png(path: Path, option: str) -> None:
    """option's PNG file name, checked before any run: a .png whose folder exists or can be made."""
    if path.suffix.lower() != ".png" or path.is_dir():
        raise ValueError(f"{option} {path}: must name a .png file")
    _check_writable(path, option)


def _check_writable(path: Path, option: str) -> None:
    """A file can be written at path (its folders made as needed), tried with a temporary file in
    the nearest folder that exists: permissions alone do not tell (root, read-only mounts, /proc)."""
    import tempfile

    folder = next(p for p in path.absolute().parents if p.exists())
    if not folder.is_dir():
        raise ValueError(f"{option} {path}: {folder} is a file, not a folder")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot write in {folder}: {exc.strerror}") from None


def _report_run(result, out: Path, no_plots: bool, fmt: str = "png", dpi: int = 110) -> int:
    """Write a run's files and print what it did. The folder keeps only this run's outputs: the
    files an earlier run wrote there (and only those) are removed first."""
    from aerialmanip_cg.export import RESULT_FILES, write_results
    from aerialmanip_cg.figures import FIGURE_FILES, write_figures
    from aerialmanip_cg.summary import summarize

    scenario = result.scenario
    summary = summarize(result)
    for name in RESULT_FILES + FIGURE_FILES:
        (out / name).unlink(missing_ok=True)
    files = write_results(result, summary, out)
    if not no_plots:
        files += write_figures(result, out, fmt, dpi)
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
    if "truth_plant" in summary:
        tables = {"links": "[plant.links]", "rotors": "[rotors]", "sensing": "[sensing]"}
        effects = ", ".join(tables[k] for k, on in summary["truth_plant"].items() if on)
        line = f"  truth plant: {effects}"
        if "rotor_thrust_N" in summary:
            line += f"; the mixer limited a rotor at {summary['rotor_saturated_steps']} steps"
        print(line)
    for j in summary.get("joint_limits", []):
        where = "within them" if j["first_outside_s"] is None else f"outside them from t = {j['first_outside_s']:.3f} s"
        print(
            f"  joint {j['joint']} ('{j['name']}'): q in [{j['q_min']:.4g}, {j['q_max']:.4g}] rad, the file's limits "
            f"[{j['limits'][0]:.4g}, {j['limits'][1]:.4g}] rad: {where}"
        )
    print(f"  wrote {len(files)} files to {out}/")
    return EXIT_OK if result.status.ok else EXIT_FAILED


def _requirements(scenario) -> dict[str, float]:
    """The scenario's [requirements], checked (before any run)."""
    from aerialmanip_cg.uncertainty import parse_requirements

    return parse_requirements(dict(scenario.requirements), f"{scenario.source or scenario.name}: [requirements]")


def _judge_requirements(result, required: dict[str, float]) -> int:
    """A completed run against its scenario's [requirements], as a certificate judges it: exit 1
    naming each one it fails, so that a replayed failure (--draw, a counterexample) fails again."""
    from aerialmanip_cg.uncertainty import violated

    scenario = result.scenario
    if required and result.t[-1] < scenario.simulation.transient:
        print("  [requirements] not judged: the run ended before its transient")
        return EXIT_OK
    failures = violated(result.metrics, required)
    if failures:
        print(f"  FAILED [requirements]: {'; '.join(failures)}")
        return EXIT_FAILED
    if required:
        print(f"  met [requirements]: {', '.join(required)}")
    return EXIT_OK


def _verify_gains(args) -> int:
    from aerialmanip_cg.gains import format_report, verify_gains
    from aerialmanip_cg.gains.falsify import counterexample_folder

    if args.theory_only:
        for option, given in (("--estimate", args.estimate), ("--first-failure", args.first_failure)):
            if given:
                raise ValueError(f"{option} asks for runs, and --theory-only makes none: give one or the other")
    scenario = load_scenario(args.scenario)
    out = counterexample_folder(_output_folder(_named_folder(args.out))) if args.out is not None else None
    if args.plot is not None:
        _check_plot(_named_file(args.plot, "--plot"), scenario)
    progress = None if args.quiet else _ProgressLine("verifying gains")
    report = verify_gains(
        scenario,
        maps=args.plot is not None,
        runs=not args.theory_only,
        strict=args.strict,
        risk=args.risk,
        beta=args.confidence,
        seed=args.seed,
        budget=args.budget,
        workers=args.workers,
        progress=progress,
        first_failure=args.first_failure,
        estimate=args.estimate,
    )
    if progress is not None:
        progress(1.0)
    if args.plot is not None:
        from aerialmanip_cg.gains.maps import write_gain_maps

        for path in write_gain_maps(report, Path(args.plot)):
            print(f"wrote {path}", file=sys.stderr)
    if out is not None and report.falsification is not None:
        from aerialmanip_cg.gains.falsify import write_counterexamples

        for path in write_counterexamples(report.falsification, out, scenario):
            print(f"wrote {path}", file=sys.stderr)
    print(report.to_json() if args.json else format_report(report))
    return EXIT_OK if report.passed else EXIT_FAILED


def _risk_estimate(args) -> int:
    import json

    from aerialmanip_cg.gains.risk import estimate, plot_levels

    scenario = load_scenario(args.scenario)
    if args.plot is not None:
        _check_png(_named_file(args.plot, "--plot"), "--plot")
    progress = None if args.quiet else _ProgressLine(f"estimating P(fail) by {args.method}")
    result = estimate(
        scenario,
        method=args.method,
        target_cov=args.target_cov,
        budget=args.budget,
        seed=args.seed,
        workers=args.workers,
        progress=progress,
    )
    if progress is not None:
        progress(1.0)
    if args.plot is not None:
        plot_levels(result, Path(args.plot))
        print(f"wrote {args.plot}", file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2, allow_nan=False))
        return EXIT_OK
    print(f"{scenario.name}: {result.claim()}")
    if result.estimated and result.cov > result.target_cov:
        print(f"  the target CoV {result.target_cov:g} was not reached within the budget of {args.budget:,} runs")
    if len(result.repetitions) > 1:
        print(f"  {len(result.repetitions)} independent repetitions, combined by their runs")
    if result.design_point:
        drawn = ", ".join(f"{k} = {v:.5g}" for k, v in result.design_point.items())
        print(f"  most likely failure seen (margin {result.design_margin:+.3g}): {drawn}")
    print(f"  {result.wall_time:.1f} s, seed {result.seed}")
    return EXIT_OK


def _falsify(args) -> int:
    from aerialmanip_cg.gains.falsify import counterexample_folder, falsify, write_counterexamples

    scenario = load_scenario(args.scenario)
    out = counterexample_folder(_output_folder(_named_folder(args.out)))
    result = falsify(
        scenario,
        budget=args.budget,
        seed=args.seed,
        workers=args.workers,
        progress=None if args.quiet else _ProgressLine("falsifying"),
    )
    print(f"scenario {scenario.name}: {result.claim()} ({result.generations} generations, {result.wall_time:.2f} s)")
    if result.worst is not None:
        drawn = ", ".join(f"{k} = {v:.5g}" for k, v in result.worst.values.items())
        print(f"  smallest margin: {result.worst.note}" + (f"; {drawn}" if drawn else ""))
    for path in write_counterexamples(result, out, scenario):
        print(f"  wrote {path} (aerialmanip-cg simulate {shlex.quote(str(path))})")
    return EXIT_FAILED if result.found else EXIT_OK


def _tune(args) -> int:
    from aerialmanip_cg.gains.tune import OBJECTIVE, tune, write_tuned

    scenario = load_scenario(args.scenario)
    out = _named_file(args.out, "--out")
    if out.exists() and out.is_dir():
        raise ValueError(f"{out}: --out must be a file, not a folder")
    _check_writable(out, "--out")
    if out.exists() and out.resolve() == Path(scenario.source).resolve():
        raise ValueError(f"{out}: --out is the input scenario; write the tuned design to another file")
    result = tune(
        scenario,
        paper_ordering=args.paper_ordering,
        keep=tuple(args.keep or ()),
        seed=args.seed,
        design_draws=args.design_draws,
        evaluations=args.evaluations,
        rounds=args.rounds,
        budget=args.budget,
        workers=args.workers,
        progress=None if args.quiet else _ProgressLine("tuning"),
    )
    g = result.gains
    print(
        f"tune {scenario.name}: p95 {OBJECTIVE} {result.objective * 1e3:.4g} mm over {result.design_draws} design "
        f"draws, {result.design_failures} failed (the input gains on the first {result.baseline_draws}: "
        f"{result.baseline * 1e3:.4g} mm, {result.baseline_failures} failed); {result.evaluations} candidates in "
        f"{result.rounds} round(s)"
    )
    print("  " + ", ".join(f"{n} = {getattr(g, n):.4g}" for n in type(g).names()))
    if not result.passed:
        print(f"aerialmanip-cg tune: no certified design: {result.reason}")
        return EXIT_FAILED
    write_tuned(Path(scenario.source), result, out)
    print(f"wrote {out}: {result.report.verdict()}")
    return EXIT_OK


def _campaign(args) -> int:
    from dataclasses import replace

    _campaign_stack("campaign", dask=args.dask is not None)
    from aerialmanip_cg.campaign import load_campaign, run_campaign

    campaign = load_campaign(args.spec)
    if args.runs is not None:
        campaign = replace(campaign, runs=_runs(args.runs))
    out = _named_folder(args.out) if args.out is not None else Path("out") / ("campaign-" + Path(args.spec).stem)
    client, cluster = _dask_client(args.dask) if args.dask is not None else (None, None)
    try:
        result = run_campaign(
            campaign,
            workers=args.workers,
            client=client,
            out=out,
            progress=not args.quiet,
            resume=args.resume,
            figures=not args.no_plots,
            chunk_size=args.chunk_size,
            lanes=args.lanes,
        )
    except KeyboardInterrupt:
        kept = len(list((out / "runs").glob("part-*.parquet")))
        print(
            f"aerialmanip-cg: interrupted; {kept} finished chunks kept in {out}/ (--resume runs the rest)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        if client is not None:
            client.close()
            cluster and cluster.close()
    s = result.summary
    low, high = s["failure_ci"]
    print(
        f"campaign {args.spec}: {s['runs']} runs, {s['failures']} failed "
        f"(p = {s['failure_probability']:.4f}, 95 % interval [{low:.4f}, {high:.4f}])"
    )
    core = "the scalar core" if result.lanes == 1 else f"the {result.lanes}-lane {result.instruction_set} core"
    print(f"  ran on {core}")
    for status, why in s["why"].items():
        if status == "completed_but_failed_a_bound":
            if why["runs"]:
                print(f"  {why['runs']} runs completed but crossed a [failure] bound")
            continue
        when = (
            ""
            if status == "completed"
            else (
                f", stopped at t = {why['t_stop_median']:.3g} s median "
                f"({why['t_stop_min']:.3g} .. {why['t_stop_max']:.3g} s)"
            )
        )
        print(f"  {status}: {why['runs']} runs{when}")
    for key in ("ee_error_max", "uav_error_max"):
        p = s["percentiles"][key]
        if p["max"] is not None:
            print(f"  {key}: p50 {p['p50'] * 1e3:.3f} mm, p95 {p['p95'] * 1e3:.3f} mm, max {p['max'] * 1e3:.3f} mm")
    ranked = [e for e in s["influences"] if (e["sobol_failed"] if e["by"] == "sobol" else e["spearman_failed"])]
    if ranked and s["failures"]:

        def shown(e):
            sobol = f"Sobol' {e['sobol_failed']:.2f}, " if e["by"] == "sobol" else ""
            return f"{e['parameter']} ({sobol}rho {e['spearman_failed'] or 0:+.2f})"

        print("  failure depends most on: " + ", ".join(shown(e) for e in ranked[:3]))
    print(f"  wrote {out}/")
    acceptance = s.get("acceptance")
    if acceptance is not None:
        verdict = "holds" if acceptance["passed"] else "fails"
        print(
            f"  acceptance {verdict}: upper end {high:.4f} vs max_failure_probability "
            f"{acceptance['max_failure_probability']:g}"
        )
        return EXIT_OK if acceptance["passed"] else EXIT_FAILED
    return EXIT_OK


def _compare(args) -> int:
    from dataclasses import replace

    _campaign_stack("compare")
    from aerialmanip_cg.campaign import load_campaign
    from aerialmanip_cg.campaign.compare import compare

    campaign = load_campaign(args.campaign)
    if args.runs is not None:
        campaign = replace(campaign, runs=_runs(args.runs))
    a, b = load_scenario(args.a), load_scenario(args.b)
    default = Path("out") / f"compare-{a.name}-{b.name}"
    out = _output_folder(_named_folder(args.out) if args.out is not None else default)
    result = compare(a, b, campaign, workers=args.workers, out=out)
    s = result.summary
    m = s["mcnemar"]
    print(f"compare {a.name} (A) and {b.name} (B) on {s['runs']} paired runs of {args.campaign}")
    print(
        f"  failures: A {s['failures']['a']}, B {s['failures']['b']} (A only {m['a_only']}, B only {m['b_only']}, "
        f"both {m['both']}); McNemar's exact p = {m['p_value']:.3g}"
    )
    for key in ("ee_error_max", "uav_error_max"):
        d = s["paired_difference_b_minus_a"][key]
        if d["mean"] is not None:
            low, high = d["ci"]
            print(
                f"  {key} B - A: mean {d['mean'] * 1e3:+.3f} mm (95 % [{low * 1e3:+.3f}, {high * 1e3:+.3f}]), "
                f"median {d['median'] * 1e3:+.3f} mm over {d['runs']} runs"
            )
    print(f"  wrote {out}/")
    return EXIT_OK


CAMPAIGN_EXTRA = "pip install 'aerialmanip-cg[campaign]'"


def _campaign_stack(command: str, dask: bool = False) -> None:
    """The campaign extra's packages, or a ValueError that says how to install them."""
    import importlib

    def missing_module(name: str) -> bool:
        try:
            importlib.import_module(name)
        except ImportError:
            return True
        return False

    needed = ["scipy", "pandas", "pyarrow", "tqdm"] + (["distributed"] if dask else [])
    missing = [name for name in needed if missing_module(name)]
    if missing:
        raise ValueError(f"{command} needs {', '.join(missing)}, in the campaign extra: {CAMPAIGN_EXTRA}")


def _runs(n: int) -> int:
    """--runs, within the limit a campaign file has."""
    from aerialmanip_cg.campaign.spec import MAX_RUNS

    if n > MAX_RUNS:
        raise ValueError(f"--runs {n:,}: at most {MAX_RUNS:,} runs (the run table of 10 million runs is about 2 GB)")
    return n


def _dask_target(target: str) -> tuple[str, int | str]:
    """("local", N) for local[:N] (N worker processes, 2 by default), or ("address", ADDRESS) for a
    scheduler at tcp://HOST:PORT or HOST:PORT."""
    if target == "local" or target.startswith("local:"):
        count = target.partition(":")[2] or "2"
        if not count.isdigit() or not 1 <= int(count) <= MAX_WORKERS:
            raise ValueError(
                f"--dask {target!r}: local:N takes a number of worker processes from 1 to {MAX_WORKERS}, got {count!r}"
            )
        return "local", int(count)
    scheme, sep, rest = target.partition("://")
    if not sep:
        scheme, rest = "tcp", target
    if scheme != "tcp" or not rest or ":" not in rest or not rest.rpartition(":")[2].isdigit():
        raise ValueError(
            f"--dask {target!r}: give local[:N] or a scheduler's tcp://HOST:PORT (tls:// and ucx:// need a "
            "security or transport setup this command does not make: connect a distributed.Client from Python)"
        )
    return "address", f"tcp://{rest}"


def _dask_client(target: str):
    """--dask local[:N] starts a LocalCluster of N worker processes; anything else is an address."""
    import signal

    from distributed import Client, LocalCluster

    kind, value = _dask_target(target)
    if kind == "local":
        # The workers inherit an ignored SIGINT: a Ctrl-C stops this process, which closes them,
        # instead of printing a traceback from each.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            cluster = LocalCluster(n_workers=value, threads_per_worker=1, processes=True, dashboard_address=None)
        finally:
            signal.signal(signal.SIGINT, previous)
        return Client(cluster), cluster
    try:
        return Client(value, timeout=10), None
    except OSError as exc:
        raise ValueError(f"cannot reach the Dask scheduler at {value!r}: {exc}") from None


def _replay(args) -> int:
    _campaign_stack("replay")
    from aerialmanip_cg.campaign import replay

    result = replay(args.campaign_out, args.run, output_every=args.output_every)
    default = Path(args.campaign_out) / f"replay-{args.run}"
    out = _output_folder(_named_folder(args.out) if args.out is not None else default)
    return _report_run(result, out, args.no_plots)


def _scenarios(args) -> int:
    from aerialmanip_cg.builtin import describe

    for kind in ("scenarios", "campaigns"):
        print(f"{kind}:")
        for name, summary, _ in describe(kind):
            print(f"  {name:<24} {summary}")
        print()
    print("Use a name where a file is expected: aerialmanip-cg simulate default")
    return EXIT_OK


EPILOG = (
    "exit status: 0 all is well; 1 a check fails, a run stops early or an acceptance fails; 2 bad input; "
    "130 interrupted"
)


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Shows a default where there is one (not for flags, nor for options that default to the
    scenario's own value)."""

    def _get_help_string(self, action):
        if action.default in (None, False) or action.default is argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """Bad arguments get one line, the rule of every other bad input (--help shows the usage)."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _with_defaults(add_parser):
    """Subcommands whose --help shows each default and the exit statuses."""

    def add(name, **kw):
        return add_parser(name, formatter_class=_Help, epilog=EPILOG, **kw)

    return add


def _build(args) -> int:
    from aerialmanip_cg import pairs

    for name in args.scenario:
        s = load_scenario(name)
        served = pairs.SERVED.get((s.arm, s.controller, "core"))
        if served is None:
            print(f"{s.name}: arm '{s.arm}' x controller '{s.controller}', compiled into the package")
            continue
        if s.truth_plant:  # its truth plant's piece too, which a run would build on first use
            pairs.serve(served.arm, served.controller, "truth")
        entries = ", ".join(str(v.entry) for k, v in pairs.SERVED.items() if k[:2] == (s.arm, s.controller))
        print(f"{s.name}: arm '{s.arm}' x controller '{s.controller}', in the build cache: {entries}")
    return EXIT_OK


def _cache(args) -> int:
    from aerialmanip_cg import cache

    folder = cache.folder()
    if args.action == "clear":
        removed, skipped = cache.clear()
        busy = f"; left {len(skipped)} being built ({', '.join(skipped)})" if skipped else ""
        print(f"removed {len(removed)} entr{'y' if len(removed) == 1 else 'ies'} from {folder}{busy}")
        return EXIT_OK
    listed = cache.entries()
    for entry, record, size, damage in listed:
        what = (
            f"{record['arm_source']} x {record['controller_source']} ({record['piece']})"
            if damage is None
            else f"damaged: {damage}"
        )
        print(f"{entry.name}  {size / 1e6:.1f} MB  {what}")
    whole = sum(damage is None for *_, damage in listed)
    bad = len(listed) - whole
    damaged = f" ({bad} damaged: rebuilt on next use, or removed by cache clear)" if bad else ""
    there = "" if folder.exists() else " (no cache folder yet)"
    print(f"{whole} entr{'y' if whole == 1 else 'ies'} in {folder}{there}{damaged}")
    return EXIT_OK


def _firmware(args) -> int:
    from aerialmanip_cg import firmware
    from aerialmanip_cg.builtin import resolve

    path = resolve(args.scenario, "scenarios")
    scenario = load_scenario(path)
    out = _named_folder(args.out)
    _check_writable(out / "unit.c", "--out")
    written = firmware.write(scenario, path, out)
    for f in written:
        print(f"wrote {f}")
    single, double = sorted(shlex.quote(str(f)) for f in written if f.suffix == ".c")  # amcg32_* sorts first
    print(f"compile on the host (double): cc -std=c99 -O2 -c {double}")
    print(
        "compile for a Cortex-M4F (float): arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 "
        f"-mfloat-abi=hard -O2 -std=c99 -c {single}"
    )
    return EXIT_OK


def _fraction(text: str) -> float:
    value = _positive_float(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"must be a fraction of the period, in (0, 1], got {text}")
    return value


def _pil(args) -> int:
    import json

    from aerialmanip_cg.builtin import resolve
    from aerialmanip_cg.pil import report, run

    path = resolve(args.scenario, "scenarios")
    scenario = load_scenario(path)
    out = _named_folder(args.out) if args.out is not None else None
    if out is not None:
        _check_writable(out / "pil.json", "--out")
    rep, flight = run.run(
        scenario, path, duration=args.duration, seed=args.seed, double=args.double, toolchain=args.toolchain,
        libm=args.libm, clock_mhz=args.clock, budget=args.budget,
    )  # fmt: skip
    written = run.write(rep, flight, out, args.double) if out is not None else []
    if args.json:
        from aerialmanip_cg.files import strict

        print(json.dumps(strict(rep.summary), indent=2, allow_nan=False))
    else:
        print(report.text(rep.summary))
        for f in written:
            print(f"  wrote {f}")
    target = rep.summary["verdict"]["target"]
    ok = target["completed"] and not target["requirements"] and rep.summary["same_verdict"]
    return EXIT_OK if ok else EXIT_FAILED


def _arm(args) -> int:
    import json

    from aerialmanip_cg import arms

    path = Path(args.file)
    if path.suffix not in arms.SUFFIXES:
        raise ValueError(f"{path}: an arm is an arm file (.toml) or a URDF (.urdf)")
    hold = dict(_held(item) for item in args.hold) if args.hold else None
    arm = arms.report(path, args.base, args.tip, args.tip_offset, args.lengths, args.p_b, args.active, hold)
    print(json.dumps(arm, indent=2, allow_nan=False) if args.json else arms.text(arm))
    return EXIT_OK


def _held(text: str) -> tuple[str, float]:
    """--hold J=ANGLE (rad)."""
    name, sep, angle = text.partition("=")
    try:
        value = float(angle)
    except ValueError:
        value = math.nan
    if not sep or not name or not math.isfinite(value):
        raise ValueError(f"--hold {text!r}: give a joint and its finite angle (rad) as J=ANGLE")
    return name, value


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value != value or abs(value) == float("inf"):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def parser() -> argparse.ArgumentParser:
    from aerialmanip_cg import __version__
    from aerialmanip_cg.gains.certificate import BETA, RISK
    from aerialmanip_cg.gains.falsify import BUDGET
    from aerialmanip_cg.gains.risk import BUDGET as RISK_BUDGET
    from aerialmanip_cg.gains.risk import METHODS as RISK_METHODS
    from aerialmanip_cg.gains.risk import TARGET_COV
    from aerialmanip_cg.gains.tune import EVALUATIONS, N_DESIGN, ROUNDS
    from aerialmanip_cg.pil.image import CPUS as PIL_CPUS
    from aerialmanip_cg.pil.image import DEFAULT_BUDGET as PIL_BUDGET
    from aerialmanip_cg.pil.image import DEFAULT_CLOCK_MHZ as PIL_CLOCK_MHZ
    from aerialmanip_cg.pil.image import LIBMS
    from aerialmanip_cg.pil.image import TOOLCHAINS as PIL_TOOLCHAINS

    p = _Parser(prog="aerialmanip-cg", description="Aerial manipulator of Mimmo et al. (2020).", epilog=EPILOG)
    p.add_argument("--version", action="version", version=f"aerialmanip-cg {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser = _with_defaults(sub.add_parser)
    lst = sub.add_parser("scenarios", help="list the scenarios and campaigns that ship with the package")
    lst.set_defaults(handler=_scenarios)
    s = sub.add_parser("simulate", help="closed-loop run of a scenario: data, summary and figures")
    s.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name (default, paper, ...)")
    s.add_argument("--out", help="output folder (default out/<scenario name>)")
    s.add_argument(
        "--seed", type=_nonnegative_int, help="seed of the random initial state (with --draw: the certificate's seed)"
    )
    s.add_argument(
        "--draw",
        type=_nonnegative_int,
        metavar="RUN",
        help="run RUN of the declared [uncertainty], as verify-gains --seed SEED drew it (its failures' replay)",
    )
    s.add_argument("--duration", type=_positive_float, help="simulated time [s] (default: the scenario's)")
    s.add_argument("--output-every", type=_positive_int, help="record every N-th step (1: every step)")
    s.add_argument("--no-plots", action="store_true", help="skip the figures")
    s.add_argument("--format", choices=("png", "pdf", "svg"), default="png", help="figure format")
    s.add_argument("--dpi", type=_positive_int, default=110, help="figure resolution (png)")
    s.add_argument("--quiet", action="store_true", help="no progress line and no warnings on stderr")
    s.add_argument("--animate", action="store_true", help="also write animation.gif (aerialmanip-cg animate)")
    s.set_defaults(handler=_simulate)
    a = sub.add_parser("animate", help="a 3-D animation of a run: the vehicle, the arm, the target, the wind")
    a.add_argument("source", help="a scenario (file or shipped name), or a folder `simulate` wrote")
    a.add_argument("--out", required=True, help="FILE.gif (Pillow) or FILE.mp4 (needs ffmpeg)")
    a.add_argument("--speed", type=_positive_float, default=1.0, help="playback speed, 1 = real time")
    a.add_argument("--fps", type=_positive_float, default=20.0, help="frames per second")
    a.set_defaults(handler=_animate)
    v = sub.add_parser(
        "verify-gains",
        help="a certificate over the declared uncertainty, a falsifier, the paper's conditions, local stability",
    )
    v.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name")
    v.add_argument("--risk", type=_risk, default=RISK, help="eps: the certificate bounds P(fail) by it")
    v.add_argument(
        "--confidence",
        type=_confidence,
        default=BETA,
        metavar="1-BETA",
        help="the certificate's confidence, as 0.999999 or 1-1e-6 (default: 1-%(default)g)",
    )
    v.add_argument("--seed", type=_nonnegative_int, default=0, help="seed of the certificate's and falsifier's draws")
    v.add_argument("--budget", type=_positive_int, default=BUDGET, help="runs of the falsifier")
    v.add_argument("--strict", action="store_true", help="also require the paper's sufficient conditions")
    v.add_argument("--theory-only", action="store_true", help="no runs: the conditions and local stability alone")
    v.add_argument(
        "--first-failure",
        action="store_true",
        help="the verdict alone: the certificate stops at its first failing run (and then the falsifier is not run)",
    )
    v.add_argument(
        "--estimate",
        choices=RISK_METHODS,
        help="also estimate P(fail) with this method of `risk` (reported beside the verdict, not part of it)",
    )
    v.add_argument("--out", help="folder for the falsifier's counterexamples (scenario files)")
    v.add_argument("--workers", type=_workers, help="threads for the runs (default: one per core)")
    v.add_argument("--json", action="store_true", help="machine-readable output")
    v.add_argument("--plot", help="PNG file for the admissible-gain maps (a second one is written beside it)")
    v.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    v.set_defaults(handler=_verify_gains)
    f = sub.add_parser("falsify", help="search the declared uncertainty for failing runs; write them as scenarios")
    f.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name")
    f.add_argument("--out", required=True, help="folder for the counterexamples (counterexample-K.toml)")
    f.add_argument("--budget", type=_positive_int, default=BUDGET, help="runs of the search")
    f.add_argument("--seed", type=_nonnegative_int, default=0, help="seed of the search")
    f.add_argument("--workers", type=_workers, help="threads for the runs (default: one per core)")
    f.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    f.set_defaults(handler=_falsify)
    r = sub.add_parser("risk", help="P(fail) over the declared uncertainty, down to 1e-7, with its CoV and interval")
    r.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name")
    r.add_argument(
        "--method", choices=RISK_METHODS, default="subset", help="subset simulation, cross-entropy, Monte Carlo"
    )
    r.add_argument("--target-cov", type=_positive_float, default=TARGET_COV, help="repeat until the CoV is this small")
    r.add_argument("--budget", type=_positive_int, default=RISK_BUDGET, help="the most runs to spend")
    r.add_argument("--seed", type=_nonnegative_int, default=0, help="seed of the estimate")
    r.add_argument("--workers", type=_workers, help="threads for the runs (default: one per core)")
    r.add_argument("--json", action="store_true", help="machine-readable output")
    r.add_argument("--plot", help="PNG file for the margin's levels")
    r.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    r.set_defaults(handler=_risk_estimate)
    t = sub.add_parser("tune", help="robust gains: best tracking with no failing draw, then certified")
    t.add_argument("scenario", help="scenario TOML file")
    t.add_argument("--out", required=True, help="the scenario file to write (the input with new [gains])")
    t.add_argument("--paper-ordering", action="store_true", help="require eps_bar > eps (Section 4)")
    t.add_argument("--keep", nargs="+", metavar="NAME", help="gains held at the scenario's values")
    t.add_argument("--seed", type=_nonnegative_int, default=0, help="seed of the design draws and the certificate")
    t.add_argument("--design-draws", type=_positive_int, default=N_DESIGN, help="draws every candidate flies")
    t.add_argument("--evaluations", type=_positive_int, default=EVALUATIONS, help="candidates per round")
    t.add_argument("--rounds", type=_positive_int, default=ROUNDS, help="rounds of search and certification")
    t.add_argument("--budget", type=_positive_int, default=BUDGET, help="runs of the certifying falsifier")
    t.add_argument("--workers", type=_workers, help="threads for the runs (default: one per core)")
    t.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    t.set_defaults(handler=_tune)
    c = sub.add_parser("campaign", help="dispersed runs of a scenario: failure probability, sensitivities")
    c.add_argument("spec", help="campaign TOML file (docs/campaigns.md), or a shipped campaign's name")
    c.add_argument("--out", help="output folder (default out/campaign-<file name>)")
    c.add_argument("--runs", type=_positive_int, help="number of runs (overrides the file)")
    c.add_argument("--workers", type=_workers, help="local threads (default: one per core)")
    c.add_argument("--dask", metavar="local[:N]|ADDRESS", help="run on a Dask cluster instead of local threads")
    c.add_argument("--chunk-size", type=_positive_int, help="runs per task (default: about a second of work)")
    c.add_argument(
        "--lanes",
        type=_positive_int,
        help="runs per instruction stream on the lane core (default: the widest this CPU has; 1: the scalar core)",
    )
    c.add_argument("--resume", action="store_true", help="run only the chunks an interrupted campaign left")
    c.add_argument("--no-plots", action="store_true", help="skip the figures")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(handler=_campaign)
    k = sub.add_parser("compare", help="two designs on the same draws of a campaign: paired statistics")
    k.add_argument("a", help="design A: a scenario file or a shipped scenario's name")
    k.add_argument("b", help="design B: a scenario file or a shipped scenario's name")
    k.add_argument("--campaign", required=True, help="the campaign whose draws both designs fly")
    k.add_argument("--out", help="output folder (default out/compare-A-B)")
    k.add_argument("--runs", type=_positive_int, help="number of runs (overrides the campaign file)")
    k.add_argument("--workers", type=_workers, help="local threads (default: one per core)")
    k.set_defaults(handler=_compare)
    r = sub.add_parser("replay", help="rerun one run of a campaign with every step recorded")
    r.add_argument("campaign_out", metavar="OUT", help="the campaign's output folder")
    r.add_argument("run", type=_nonnegative_int, help="run index")
    r.add_argument("--out", help="output folder (default OUT/replay-RUN)")
    r.add_argument("--output-every", type=_positive_int, default=1, help="record every N-th step")
    r.add_argument("--no-plots", action="store_true", help="skip the figures")
    r.set_defaults(handler=_replay)
    b = sub.add_parser("build", help="build the pairs of scenarios into the build cache ahead of their first use")
    b.add_argument("scenario", nargs="+", help="scenario TOML files, or shipped scenarios' names")
    b.set_defaults(handler=_build)
    h = sub.add_parser("cache", help="show or empty the build cache of pairs (AERIALMANIP_CG_CACHE)")
    h.add_argument("action", choices=("list", "clear"), help="list the entries, or remove them all")
    h.set_defaults(handler=_cache)
    w = sub.add_parser("firmware", help="the firmware controller units of a scenario's pair, its values as defaults")
    w.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name")
    w.add_argument("--out", required=True, help="folder for the units (<prefix>_controller.{h,c}, double and float)")
    w.set_defaults(handler=_firmware)
    i = sub.add_parser(
        "pil", help="processor-in-the-loop: the scenario's firmware unit on an emulated Cortex-M4F, in closed loop"
    )
    i.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name")
    i.add_argument("--duration", type=_positive_float, help="seconds to fly (default: the scenario's)")
    i.add_argument("--seed", type=_nonnegative_int, help="seed of the random initial state")
    i.add_argument("--out", help="folder for results.npz, pil.json and pil_instructions.png")
    i.add_argument("--cpu", choices=PIL_CPUS, default=PIL_CPUS[0], help="the emulated core")
    i.add_argument("--clock", type=_positive_float, default=PIL_CLOCK_MHZ, metavar="MHZ", help="the core's clock")
    i.add_argument(
        "--budget", type=_fraction, default=PIL_BUDGET, metavar="FRACTION",
        help="the share of the control period the step may take, for the largest rate",
    )  # fmt: skip
    i.add_argument("--double", action="store_true", help="the double-precision unit (software double on the M4F)")
    i.add_argument(
        "--toolchain", choices=PIL_TOOLCHAINS, default=PIL_TOOLCHAINS[0],
        help="zig: the ziglang wheel's clang (pip); gcc: arm-none-eabi-gcc with newlib (the system's)",
    )  # fmt: skip
    libms = sorted({m for ms in LIBMS.values() for m in ms})
    i.add_argument("--libm", choices=libms, help="the math library (zig: compiler-rt or newlib; gcc: newlib)")
    i.add_argument("--json", action="store_true", help="machine-readable output")
    i.set_defaults(handler=_pil)
    m = sub.add_parser("arm", help="what the toolkit makes of an arm file or a URDF: chain, plant values, a pose in Q")
    m.add_argument("file", help="an arm file (.toml) or a URDF (.urdf)")
    m.add_argument("--base", metavar="LINK", help="the URDF link the arm is mounted on (default: the root)")
    m.add_argument("--tip", metavar="LINK", help="the URDF link of the end-effector (default: the chain's leaf)")
    m.add_argument(
        "--tip-offset", type=_finite_float, nargs=3, metavar=("X", "Y", "Z"),
        help="the end-effector in the tip link's frame (m), for a tip link with no fixed joint after it",
    )  # fmt: skip
    m.add_argument("--lengths", type=_finite_float, nargs=3, metavar="L", help="an arm file's l1 l2 l3 (m)")
    m.add_argument("--p-b", type=_finite_float, nargs=3, metavar="P", help="an arm file's joint 1, body frame (m)")
    m.add_argument("--active", nargs=3, metavar="J", help="the three joints the controller drives, in chain order")
    m.add_argument("--hold", nargs="+", metavar="J=ANGLE", help="every other joint, locked at an angle (rad)")
    m.add_argument("--json", action="store_true", help="machine-readable output")
    m.set_defaults(handler=_arm)
    return p


class Terminated(KeyboardInterrupt):
    """SIGTERM, taken as a Ctrl-C is: what is half written is removed on the way out."""


EXIT_TERMINATED = 143  # 128 + SIGTERM, as a shell reports a process it ended


def _terminate(signum, frame):
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    """The command line; a Ctrl-C anywhere, the package's imports included, exits 130, and a
    SIGTERM 143, both after removing what they left half written."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _main(argv)
    except Terminated:
        print("aerialmanip-cg: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("aerialmanip-cg: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except RuntimeError as exc:
        # Python wraps what a class-creation hook raises (the Gains classes are made at import):
        # a Ctrl-C there arrives as a RuntimeError caused by KeyboardInterrupt.
        if isinstance(exc.__cause__, KeyboardInterrupt):
            print("aerialmanip-cg: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        raise
    finally:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None) -> int:
    from aerialmanip_cg.scenario import ScenarioError

    args = parser().parse_args(argv)
    try:
        return args.handler(args)
    except BrokenPipeError:  # the reader of stdout went away (| head): nothing left to say
        sys.stderr.close()
        return EXIT_OK
    except ScenarioError as exc:
        print(f"aerialmanip-cg: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (ValueError, OSError) as exc:
        print(f"aerialmanip-cg: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated:
        raise
    except KeyboardInterrupt:
        print("aerialmanip-cg: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
