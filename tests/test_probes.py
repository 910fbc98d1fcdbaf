"""The hostile probes of the issue tracker, each as a user types it: exit 2 with one line that names
the problem, files complete or absent, nothing deleted that the toolkit did not write."""

import json
import os
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from aerialmanip_cg import cli

CAMPAIGN = """scenario = "{scenario}"
runs = {runs}
seed = 1
{extra}
[dispersions]
"wind.chi0" = {{ distribution = "uniform", low = -3.0, high = 3.0 }}
{dispersions}
[failure]
ee_error_max = 0.02
"""


def _refused(args, capsys, message):
    code, _, err = run_cli(args, capsys)
    assert code == 2, err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


def _campaign(tmp_path, root, runs=16, extra="", dispersions="", name="c.toml", scenario=None):
    path = tmp_path / name
    scenario = scenario or (root / "scenarios" / "default.toml")
    path.write_text(CAMPAIGN.format(scenario=scenario, runs=runs, extra=extra, dispersions=dispersions))
    return path


@pytest.fixture(scope="module")
def finished(tmp_path_factory, root):
    """A finished 16-run campaign folder."""
    tmp = tmp_path_factory.mktemp("done")
    spec = _campaign(tmp, root)
    out = tmp / "out"
    assert cli.main(["campaign", str(spec), "--out", str(out), "--quiet", "--no-plots", "--chunk-size", "8"]) == 0
    return spec, out


def test_replay_from_the_command_line(finished, tmp_path, capsys):
    """It crashed on every call: the positional 'run' overwrote the subcommand's handler."""
    _, out = finished
    code, text, err = run_cli(["replay", out, "3", "--out", tmp_path / "r", "--no-plots"], capsys)
    assert code in (0, 1) and "Traceback" not in err and "-run3" in text
    _refused(["replay", out, "3", "--output-every", "0"], capsys, "must be at least 1")


def test_fifos_are_refused_not_read(root, tmp_path, capsys):
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    for args in (["simulate", fifo], ["verify-gains", fifo], ["campaign", fifo], ["tune", fifo, "--out", "x.toml"]):
        _refused(args, capsys, "is a FIFO, not a regular file")
    spec = _campaign(tmp_path, root, scenario=fifo, name="f.toml")
    _refused(["campaign", spec, "--out", tmp_path / "o"], capsys, "is a FIFO, not a regular file")
    folder = tmp_path / "run"
    folder.mkdir()
    os.mkfifo(folder / "results.npz")
    _refused(["animate", folder, "--out", tmp_path / "a.gif"], capsys, "is a FIFO, not a regular file")
    resume = tmp_path / "resume"
    resume.mkdir()
    os.mkfifo(resume / "campaign.json")
    _refused(["campaign", _campaign(tmp_path, root), "--out", resume, "--resume"], capsys, "a FIFO")


@pytest.mark.parametrize("target", ["local:0", "local:-3", "local:abc", "local:1:2", "tls://h:1", "ucx://h:1", ""])
def test_dask_targets_are_parsed(root, tmp_path, capsys, target):
    _refused(["campaign", _campaign(tmp_path, root), "--dask", target, "--out", tmp_path / "o"], capsys, "--dask")


@pytest.mark.parametrize(
    "record, message",
    [
        ("[]", "not a campaign record"),
        ("null", "not a campaign record"),
        ('{"campaign": {}}', "'campaign_file' is missing"),
        ("CHUNK_1e400", "'chunk_size' is missing or not a int"),
        ("NO_CHUNK", "'chunk_size' is missing"),
        ("FILE_NUMBER", "'campaign_file' is missing or not a str"),
    ],
)
def test_damaged_state_files_are_named(finished, tmp_path, capsys, record, message):
    spec, out = finished
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    meta = json.loads((out / "campaign.json").read_text())
    if record == "CHUNK_1e400":
        text = json.dumps(meta).replace(f'"chunk_size": {meta["chunk_size"]}', '"chunk_size": 1e400')
    elif record == "NO_CHUNK":
        text = json.dumps({k: v for k, v in meta.items() if k != "chunk_size"})
    elif record == "FILE_NUMBER":
        text = json.dumps({**meta, "campaign_file": 7})
    else:
        text = record
    (damaged / "campaign.json").write_text(text)
    _refused(["replay", damaged, "0"], capsys, message)
    _refused(["campaign", spec, "--out", damaged, "--resume"], capsys, message)


def test_damaged_results_for_animate(root, tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    t = np.linspace(0, 1, 5)
    good = {"x": np.zeros((5, 18)), "r": np.zeros((5, 13)), "w": np.zeros((5, 9)), "params": np.zeros(3)}
    np.savez(folder / "results.npz", t=t[:0], **{k: v[:0] if v.ndim == 2 else v for k, v in good.items()})
    _refused(["animate", folder, "--out", tmp_path / "a.gif"], capsys, "non-empty vector of times")
    np.savez(folder / "results.npz", t=t[::-1], **good)
    _refused(["animate", folder, "--out", tmp_path / "a.gif"], capsys, "must be finite and increase")
    np.savez(folder / "results.npz", t=t, **good)
    _refused(["animate", folder, "--out", tmp_path / "a.gif"], capsys, "closed-loop parameters")
    np.savez(folder / "results.npz", t=t, **{**good, "x": np.zeros((5, 17))})
    _refused(["animate", folder, "--out", tmp_path / "a.gif"], capsys, "'x' must be 5 x 18")


def test_sizes_are_bounded_up_front(root, tmp_path, capsys):
    start = time.perf_counter()
    _refused(["animate", "default", "--out", tmp_path / "a.gif", "--speed", "1e-9"], capsys, "use --speed")
    _refused(["animate", "default", "--out", tmp_path / "a.gif", "--fps", "1e9"], capsys, "or --fps")
    _refused(["animate", "default", "--out", tmp_path / "a.gif", "--speed", "0.001"], capsys, "more than 12,000")
    spec = _campaign(tmp_path, root)
    _refused(["campaign", spec, "--runs", "20000000"], capsys, "at most 10,000,000 runs")
    _refused(["campaign", spec, "--workers", "100000"], capsys, "at most 256 workers")
    _refused(["campaign", spec, "--dask", "local:100000"], capsys, "from 1 to 256")
    assert time.perf_counter() - start < 10.0  # refused, not attempted
    assert not (tmp_path / "a.gif").exists()


def test_replay_of_a_long_campaign_says_what_fits(root, tmp_path, capsys):
    long = tmp_path / "long.toml"
    long.write_text(
        (root / "scenarios" / "default.toml").read_text().replace("duration = 20.0 ", "duration = 10000.0 ")
    )
    spec = _campaign(tmp_path, root, runs=1, scenario=long)
    out = tmp_path / "out"
    # One 10,000 s run (a few seconds on the lane core); the replay is refused before it runs.
    assert cli.main(["campaign", str(spec), "--out", str(out), "--quiet", "--no-plots", "--runs", "1"]) in (0, 1)
    err = _refused(["replay", out, "0"], capsys, "use --output-every")
    assert "MiB" in err


def test_resume_checks_each_part(root, tmp_path, capsys):
    """A part copied from another campaign, or a changed chunk size, is refused by name."""
    spec = _campaign(tmp_path, root)
    other = _campaign(
        tmp_path, root, name="other.toml", dispersions='"wind.s0" = { distribution = "uniform", low = 0.5, high = 1.5 }'
    )
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["campaign", str(spec), "--out", str(a), "--quiet", "--no-plots", "--chunk-size", "8"]) == 0
    assert cli.main(["campaign", str(other), "--out", str(b), "--quiet", "--no-plots", "--chunk-size", "8"]) == 0
    (a / "runs" / "part-00001.parquet").unlink()
    (a / "runs" / "part-00001.parquet").write_bytes((b / "runs" / "part-00001.parquet").read_bytes())
    _refused(["campaign", spec, "--out", a, "--resume"], capsys, "was not written by this campaign")
    (a / "runs" / "part-00001.parquet").unlink()
    meta = json.loads((a / "campaign.json").read_text())
    (a / "campaign.json").write_text(json.dumps({**meta, "chunk_size": 4}))
    _refused(["campaign", spec, "--out", a, "--resume"], capsys, "was not written by this campaign")


def test_two_campaigns_into_one_folder(root, tmp_path, capsys):
    from aerialmanip_cg.campaign import storage

    out = tmp_path / "out"
    entered = threading.Event()
    release = threading.Event()

    def hold():
        with storage.lock(out):
            entered.set()
            release.wait(30)

    holder = threading.Thread(target=hold)
    holder.start()
    entered.wait(10)
    try:
        _refused(["campaign", _campaign(tmp_path, root), "--out", out], capsys, "another campaign is writing there")
    finally:
        release.set()
        holder.join()


def test_aliased_dispersions_are_refused(root, tmp_path, capsys):
    for first, second in (("plant.l[0]", "plant.l[00]"), ("plant.l[0]", "plant.l")):
        lines = (
            f'"{first}" = {{ distribution = "uniform", low = 0.09, high = 0.11 }}\n'
            f'"{second}" = {{ distribution = "uniform", scale = [0.9, 1.1] }}\n'
            if second == "plant.l"
            else f'"{first}" = {{ distribution = "uniform", low = 0.09, high = 0.11 }}\n'
            f'"{second}" = {{ distribution = "uniform", low = 0.09, high = 0.11 }}\n'
        )
        _refused(["campaign", _campaign(tmp_path, root, dispersions=lines)], capsys, "disperse the same value")
    truth = root / "scenarios" / "truth.toml"
    lines = (
        '"plant.links.mass" = { distribution = "uniform", scale = [0.9, 1.1] }\n'
        '"links.mass" = { distribution = "uniform", scale = [0.9, 1.1] }\n'
    )
    _refused(["campaign", _campaign(tmp_path, root, dispersions=lines, scenario=truth)], capsys, "the same value")


def test_transient_longer_than_the_runs(root, tmp_path, capsys):
    _refused(["campaign", _campaign(tmp_path, root, extra="transient = 30.0")], capsys, "is not shorter than the run")


def test_a_fresh_campaign_deletes_only_its_own_parts(root, tmp_path, capsys):
    spec = _campaign(tmp_path, root)
    out = tmp_path / "out"
    assert cli.main(["campaign", str(spec), "--out", str(out), "--quiet", "--no-plots", "--chunk-size", "8"]) == 0
    mine = out / "runs" / "notes.txt"
    mine.write_text("my notes")
    before = sorted(p.name for p in (out / "runs").iterdir())
    _refused(["campaign", spec, "--out", out, "--lanes", "3"], capsys, "no 3-lane core")
    assert sorted(p.name for p in (out / "runs").iterdir()) == before  # the refusal deleted nothing
    assert cli.main(["campaign", str(spec), "--out", str(out), "--quiet", "--no-plots", "--chunk-size", "16"]) == 0
    assert mine.read_text() == "my notes"
    assert sorted(p.name for p in (out / "runs").glob("part-*")) == ["part-00000.parquet"]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    linked = tmp_path / "linked"
    linked.mkdir()
    (linked / "runs").symlink_to(elsewhere)
    _refused(["campaign", spec, "--out", linked], capsys, "is a symbolic link")
    assert list(elsewhere.iterdir()) == []


def test_valid_input_that_was_refused(root, tmp_path, capsys):
    # No transient in the scenario, T_max = inf, a 100-character name: the campaign replays.
    text = (root / "scenarios" / "default.toml").read_text()
    text = text.replace("T_max = 30.0 ", "T_max = inf ").replace("transient = 5.0 ", "# no transient ")
    text = text.replace('name = "default"', f'name = "{"n" * 100}"')
    path = tmp_path / "s.toml"
    path.write_text(text)
    spec = _campaign(tmp_path, root, runs=2, scenario=path)
    out = tmp_path / "out"
    assert cli.main(["campaign", str(spec), "--out", str(out), "--quiet", "--no-plots"]) == 0
    code, text_out, err = run_cli(["replay", out, "1", "--out", tmp_path / "r", "--no-plots"], capsys)
    assert code == 0 and "-run1" in text_out, err
    # transient in the campaign file, with a scenario that has no [simulation] table.
    bare = tmp_path / "bare.toml"
    lines = (root / "scenarios" / "default.toml").read_text().split("[simulation]")[0]
    bare.write_text(lines)
    spec = _campaign(tmp_path, root, runs=2, extra="transient = 5.0", scenario=bare, name="bare-c.toml")
    assert cli.main(["campaign", str(spec), "--out", str(tmp_path / "bare"), "--quiet", "--no-plots"]) == 0


def test_bad_input_that_was_accepted(root, tmp_path, capsys):
    """A trailing newline passed the name and path patterns ($ matches before it)."""
    text = (root / "scenarios" / "default.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(text.replace('name = "default"', 'name = "x\\n"'))
    _refused(["simulate", path, "--no-plots"], capsys, "'name' must be")
    path.write_text(text.replace('"wind.s0"', '"plant.M\\n"'))
    _refused(["verify-gains", path, "--budget", "1"], capsys, "is not a dotted path")


def test_scale_takes_numbers_not_booleans(root, tmp_path, capsys):
    lines = '"plant.M" = { distribution = "uniform", scale = [true, 2] }\n'
    _refused(["campaign", _campaign(tmp_path, root, dispersions=lines)], capsys, "'scale' is [low, high]")


def test_lines_that_name_the_problem(root, tmp_path, capsys):
    _refused(["simulate", "bad\x00name.toml"], capsys, "null byte")
    blocker = tmp_path / "s.toml"
    blocker.write_text("x")
    err = _refused(
        ["simulate", "default", "--out", blocker / "sub", "--no-plots"], capsys, "cannot create the output folder"
    )
    assert str(blocker / "sub") in err


def test_outputs_follow_the_umask(root, tmp_path):
    out = tmp_path / "run"
    code = subprocess.run(
        [
            sys.executable,
            "-c",
            "import os, sys; os.umask(0o022); from aerialmanip_cg import cli; "
            "raise SystemExit(cli.main(['simulate', 'default', '--out', sys.argv[1], '--duration', '0.2', "
            "'--no-plots']))",
            str(out),
        ],
        capture_output=True,
    ).returncode
    assert code == 0
    modes = {stat.S_IMODE((out / name).stat().st_mode) for name in ("results.npz", "summary.json")}
    assert modes == {0o644}


def test_tune_refuses_to_overwrite_its_input(root, tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text((root / "scenarios" / "default.toml").read_text())
    _refused(["tune", path, "--out", path], capsys, "--out is the input scenario")
    assert path.read_text() == (root / "scenarios" / "default.toml").read_text()


def test_a_huge_frequency(root, tmp_path, capsys):
    path = tmp_path / "s.toml"
    text = (root / "scenarios" / "default.toml").read_text().replace("frequency = 0.8", "frequency = 1e308", 1)
    path.write_text(text)
    _refused(["verify-gains", path], capsys, "'frequency' = 1e+308 is beyond 1e+12 in magnitude")


def test_ctrl_c_while_the_package_imports(tmp_path):
    """A SIGINT while `aerialmanip-cg` is still importing its command line, and one just after:
    exit 130, one line, no traceback. The child's import-time lines (PYTHONPROFILEIMPORTTIME) say
    when it is there, so the interrupt lands at that moment however loaded the machine is (a fixed
    delay fell inside the interpreter's own start on a loaded CI machine)."""
    import signal

    script = Path(sys.executable).parent / "aerialmanip-cg"  # the console script a user runs
    env = {**os.environ, "PYTHONPROFILEIMPORTTIME": "1"}
    # argparse is imported by aerialmanip_cg.cli, inside entry.main's try; the cli line comes once
    # that import is done.
    for marker in ("argparse", "aerialmanip_cg.cli"):
        proc = subprocess.Popen(
            [str(script), "simulate", "default", "--out", str(tmp_path / "o")],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        seen = []
        for line in proc.stderr:
            seen.append(line)
            if line.startswith("import time:") and line.rsplit("|", 1)[-1].strip() == marker:
                break
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=30)
        err = [line for line in "".join(seen).splitlines() + rest.splitlines() if not line.startswith("import time:")]
        assert proc.returncode == 130 and not any("Traceback" in line for line in err), (marker, err)
        assert err == ["aerialmanip-cg: interrupted"], (marker, err)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ('["paper"]', "'arm' must be one of"),
        ('{ name = "paper" }', "the arm table needs 'urdf'"),
        ("3", "'arm' must be"),
    ],
)
def test_an_arm_that_is_not_a_name_is_refused(root, tmp_path, capsys, value, message):
    """arm = a list, a table without a URDF or a number: one line naming 'arm', not an unhashable type."""
    text = (root / "scenarios" / "default.toml").read_text()
    (tmp_path / "d.toml").write_text(text.replace('name = "default"', f'name = "d"\narm = {value}', 1))
    _refused(["simulate", tmp_path / "d.toml", "--duration", "0.1", "--no-plots"], capsys, message)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--risk", "1e-320"], "more than 1,000,000"),
        (["--budget", "1000000000"], "from 1 to 1,000,000"),
    ],
)
def test_verdict_sizes_beyond_reach_are_refused(capsys, args, message):
    """A risk so small that the run count is infinite, a falsifier budget beyond any certificate's:
    refused up front, with no OverflowError and no endless search."""
    _refused(["verify-gains", "certified", *args], capsys, message)


def test_a_confidence_with_spaces_is_read(capsys):
    """--confidence "1 - 0.1" as 1-0.1: spaces are ignored (22 runs at risk 0.1 and beta 0.1)."""
    code, out, err = run_cli(["verify-gains", "certified", "--confidence", "1 - 0.1", "--risk", "0.1", "--json",
                              "--budget", "32", "--quiet"], capsys)  # fmt: skip
    assert code in (0, 1), err
    assert json.loads(out)["certificate"]["runs"] == 22


def test_simulate_judges_the_scenarios_requirements(root, tmp_path, capsys):
    """A run that completes but fails a [requirements] bound exits 1 and names it, as the
    certificate counts it: every replay line and counterexample of a requirement fails again."""
    text = (root / "scenarios" / "default.toml").read_text().replace("ee_error_max = 0.02 ", "ee_error_max = 0.001 ")
    (tmp_path / "tight.toml").write_text(text)
    code, out, _ = run_cli(["simulate", tmp_path / "tight.toml", "--duration", "6", "--no-plots", "--out",
                            tmp_path / "o"], capsys)  # fmt: skip
    assert code == 1 and "FAILED [requirements]: ee_error_max = " in out and "> 0.001" in out
    code, out, _ = run_cli(["simulate", "default", "--duration", "6", "--no-plots", "--out", tmp_path / "p"], capsys)
    assert code == 0 and "met [requirements]: ee_error_max" in out


def test_counterexample_folders_hold_this_search_only(tmp_path, capsys):
    """--out '' names no folder; a counterexample-1.toml that is a folder is refused before the
    search; counterexample files of an earlier search are removed (other files are kept), so a
    PASS never sits beside an old counterexample."""
    _refused(["falsify", "default", "--out", "", "--budget", "32"], capsys, "names no folder")
    (tmp_path / "a" / "counterexample-1.toml").mkdir(parents=True)
    _refused(["falsify", "default", "--out", tmp_path / "a", "--budget", "32"], capsys, "is a folder")
    folder = tmp_path / "b"
    folder.mkdir()
    (folder / "counterexample-2.toml").write_text("stale")
    (folder / "counterexample-notes.toml").write_text("the user's")
    code, out, _ = run_cli(["verify-gains", "certified", "--out", folder, "--budget", "64", "--quiet"], capsys)
    assert code == 0 and "PASS" in out
    assert sorted(p.name for p in folder.iterdir()) == ["counterexample-notes.toml"]


@pytest.mark.parametrize(
    "plot, message",
    [("maps.txt", "must name a .png file"), (".", "must name a .png file"), ("afile/x.png", "is a file, not a folder")],
)
def test_plot_paths_are_checked_before_the_runs(tmp_path, capsys, monkeypatch, plot, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("")
    _refused(["verify-gains", "certified", "--plot", plot], capsys, message)


def test_plot_of_another_controller_is_refused_for_its_reason(capsys):
    _refused(["verify-gains", "integral", "--plot", "x.png"], capsys, "maps are of the 'paper' controller's gains")


def test_tune_checks_its_output_first_and_takes_any_seed(tmp_path, capsys):
    """--out under a file is refused before minutes of search; a seed past CMA-ES's own range
    (2^32 - 1) is folded into it, not passed on to fail there."""
    (tmp_path / "afile").write_text("")
    _refused(["tune", "certified", "--out", tmp_path / "afile" / "t.toml"], capsys, "is a file, not a folder")
    code, out, err = run_cli(["tune", "certified", "--out", tmp_path / "t.toml", "--seed", "4294967295",
                              "--design-draws", "8", "--evaluations", "12", "--rounds", "1", "--budget", "32",
                              "--quiet"], capsys)  # fmt: skip
    assert code in (0, 1) and "Traceback" not in err and "Seed must be" not in err, err


def test_a_dispersed_sine_that_can_turn_negative_names_its_entry(root, tmp_path, capsys):
    """A sine's frequency dispersed by a normal can be drawn negative: the file and the
    [uncertainty] entry are named (the sine's own check used to speak alone)."""
    text = (root / "scenarios" / "default.toml").read_text()
    entry = '"reference.sines[0].frequency" = { distribution = "normal", mean = 0.8, std = 0.2 }'
    (tmp_path / "s.toml").write_text(text.replace("[requirements]", f"{entry}\n\n[requirements]", 1))
    err = _refused(["verify-gains", tmp_path / "s.toml"], capsys, "'reference.sines[0].frequency' can draw")
    assert "s.toml: [uncertainty]" in err and "a truncnormal bounds the draws" in err
