"""Each subcommand as a user types it, through cli.main([...]), on its path that succeeds."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import aerialmanip_cg as am
from aerialmanip_cg import cli
from aerialmanip_cg.scenario import GAIN_NAMES


def test_scenarios(capsys):
    assert cli.main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("certified", "default", "model_error", "paper", "truth", "wind_and_model_error"):
        assert f"  {name} " in out


def test_animate(tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "a.gif"
    assert cli.main(["animate", "default", "--out", str(gif), "--fps", "2", "--speed", "4"]) == 0
    with Image.open(gif) as im:
        assert im.n_frames == 11  # 20 s at 4x and 2 frames a second, both ends
    assert str(gif) in capsys.readouterr().out


def test_falsify(root, tmp_path, capsys):
    out = tmp_path / "cx"
    assert cli.main(["falsify", str(root / "tests/data/retired_certified.toml"), "--out", str(out), "--quiet"]) == 1
    files = sorted(out.glob("counterexample-*.toml"))
    assert files and not am.simulate(am.load_scenario(files[0])).status.ok
    clean = tmp_path / "none"
    assert cli.main(["falsify", "certified", "--out", str(clean), "--budget", "64", "--quiet"]) == 0
    assert list(clean.iterdir()) == [] and "falsifier: 64 runs" in capsys.readouterr().out


def test_tune(root, tmp_path, capsys):
    """A short search of k_D alone from the certified design: a certified file, only its gains and
    header changed."""
    out = tmp_path / "tuned.toml"
    keep = [n for n in GAIN_NAMES if n != "k_D"]
    args = ["--evaluations", "6", "--design-draws", "8", "--rounds", "1", "--budget", "64", "--quiet"]
    code = cli.main(["tune", str(root / "scenarios/certified.toml"), "--out", str(out), "--keep", *keep, *args])
    text = capsys.readouterr().out
    assert code == 0, text
    tuned, before = am.load_scenario(out), am.load_scenario("certified")
    assert all(getattr(tuned.gains, n) == getattr(before.gains, n) for n in keep)
    header = [line for line in out.read_text().splitlines() if line.startswith("#:")]
    assert any(line.startswith("#: verify-gains: PASS") for line in header) and "wrote" in text
    assert any(line.startswith("#: design seeds: ") for line in header)


def test_compare(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = cli.main(
        ["compare", "default", "certified", "--campaign", "wind_and_model_error", "--runs", "32", "--out", str(out)]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 32 and "McNemar" in capsys.readouterr().out


def test_compare_console_script_names_a_missing_campaign(tmp_path):
    """`aerialmanip-cg compare` as typed in a shell: a campaign that does not exist is one line and
    exit status 2, and nothing is written."""
    exe = Path(sys.executable).with_name("aerialmanip-cg")
    out = tmp_path / "cmp"
    res = subprocess.run(
        [str(exe), "compare", "default", "certified", "--campaign", "no_such_campaign", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and "no_such_campaign" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


def test_replay(root, tmp_path):
    """A campaign's run replayed with every step recorded: the metrics its row has (the row ran on
    the lane core, the replay on the scalar core: 1e-9)."""
    spec, out = root / "campaigns" / "wind_and_model_error.toml", tmp_path / "camp"
    assert cli.main(["campaign", str(spec), "--runs", "8", "--out", str(out), "--no-plots", "--quiet"]) in (0, 1)
    row = pd.read_parquet(out / "runs").set_index("run").loc[3]
    code = cli.main(["replay", str(out), "3", "--out", str(tmp_path / "r"), "--no-plots"])
    assert code == (0 if row.status == "completed" else 1)
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["simulated_time_s"] == pytest.approx(row.t_stop)
    if row.status == "completed":
        after = summary["end_effector_error_m"]["after_transient"]
        assert after["max"] == pytest.approx(row.ee_error_max, rel=1e-9)


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_build_cache_firmware_and_arm_as_typed(root, tmp_path, capsys, monkeypatch):
    """build, cache list, cache clear, firmware and arm through main(), each as a user types it."""
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path / "cache"))
    assert cli.main(["build", "default"]) == 0
    assert "arm 'paper' x controller 'paper', compiled into the package" in capsys.readouterr().out
    assert cli.main(["cache", "list"]) == 0
    assert "0 entries" in capsys.readouterr().out
    assert cli.main(["cache", "clear"]) == 0
    assert "removed 0 entries" in capsys.readouterr().out
    # firmware: the scenario's units, and the printed host compile line compiles the double one.
    assert cli.main(["firmware", "default", "--out", str(tmp_path / "fw")]) == 0
    text = capsys.readouterr().out
    names = sorted(p.name for p in (tmp_path / "fw").iterdir())
    assert names == ["amcg32_controller.c", "amcg32_controller.h", "amcg_controller.c", "amcg_controller.h"]
    line = next(line for line in text.splitlines() if "(double)" in line).split(": ", 1)[1]
    assert subprocess.run(line.split() + ["-o", str(tmp_path / "u.o")], cwd=tmp_path).returncode == 0
    # arm: the pose it suggests and its tip, against this test's own chain of the hanging arm
    # (roll about x, then two pitches about y; links along -z, x, x).
    args = ["arm", str(root / "arms" / "hanging.toml"), "--lengths", "0.1", "0.2", "0.2", "--p-b", "0", "0", "-0.05"]
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    vector = lambda key: np.array(json.loads(re.search(rf"^\s*{key} = (\[[^\]]*\])", text, re.M).group(1)))  # noqa: E731
    q, p_e0 = vector("q"), vector("p_e0")
    e1, e3 = np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
    tip = np.array([0, 0, -0.05]) + _rx(q[0]) @ (-0.1 * e3 + _ry(q[1]) @ (0.2 * e1 + _ry(q[2]) @ (0.2 * e1)))
    np.testing.assert_allclose(p_e0, tip, atol=2e-6)
