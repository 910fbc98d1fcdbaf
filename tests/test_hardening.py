"""Hostile input: output paths, huge requests, Ctrl-C, atomic and strict outputs, checked objects,
and a few hundred randomly mutated scenario files through the command line."""

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
from dataclasses import replace

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am

CLI = [sys.executable, "-m", "aerialmanip_cg.cli"]


def _scenario(root, tmp_path, pattern=None, replacement=None, name="s.toml"):
    text = (root / "scenarios" / "default.toml").read_text()
    if pattern:
        text, n = re.subn(pattern, replacement, text, count=1, flags=re.M)
        assert n == 1, pattern
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", ['"../../escape"', '"/tmp/abs"', "5", '""', '".hidden"', '"a/b"'])
def test_names_cannot_leave_out(root, tmp_path, capsys, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    path = _scenario(root, tmp_path, r'^name = "default"$', f"name = {name}")
    code, _, err = run_cli(["simulate", path, "--no-plots"], capsys)
    assert code == 2 and "'name' must be" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists() and not (tmp_path.parent / "escape").exists()


def test_default_name_from_an_odd_file_name_is_made_safe(root, tmp_path):
    path = _scenario(root, tmp_path, r'^name = "default"\n', "", name="my run (v2).toml")
    assert am.load_scenario(path).name == "my_run__v2_"


@pytest.mark.parametrize(
    "args, message",
    [
        (["--duration", "1e9"], "at most 1e+08 steps"),
        (["--duration", "0.01"], "not a whole number of steps of 0.004 s (use 0.008 s or 0.012 s)"),
        (["--output-every", str(2**70)], "output_every must be an integer from 1 to 2^62"),
        (["--duration", "300000", "--output-every", "1"], "GiB, more than the 2 GiB allowed"),
    ],
)
def test_requests_that_cannot_fit_are_refused_before_work(root, tmp_path, capsys, args, message):
    start = time.perf_counter()
    code, _, err = run_cli(["simulate", root / "scenarios/default.toml", "--out", tmp_path / "o", *args], capsys)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert time.perf_counter() - start < 2.0


def test_huge_and_deep_files(tmp_path, capsys):
    code, _, err = run_cli(["simulate", "/dev/zero"], capsys)
    assert code == 2 and "is a device, not a regular file" in err
    huge = tmp_path / "huge.toml"
    huge.write_bytes(b"# " + b"x" * (2 << 20) + b"\n")
    code, _, err = run_cli(["simulate", huge], capsys)
    assert code == 2 and "larger than 1024 KiB" in err
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 50_000 + "]" * 50_000 + "\n")
    code, _, err = run_cli(["simulate", deep], capsys)
    assert code == 2 and ("nested too deeply" in err or "not valid TOML" in err), err
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    code, _, err = run_cli(["verify-gains", binary], capsys)
    assert code == 2 and "not UTF-8" in err


def test_ctrl_c_stops_a_long_run_within_a_second_and_leaves_no_files(root, tmp_path):
    out = tmp_path / "long"
    proc = subprocess.Popen(
        [
            *CLI,
            "simulate",
            str(root / "scenarios/default.toml"),
            "--duration",
            "40000",
            "--output-every",
            "1000",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(2.0)  # imports, then well inside the run
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 1.0
    assert proc.returncode == 130 and "Traceback" not in err and "interrupted" in err
    assert list(out.iterdir()) == []  # no file, and no temporary left behind


def test_summary_is_strict_json_after_a_divergence(root, tmp_path, capsys):
    # An absurd attitude gain (as large as a scenario takes): the first step throws the pitch to
    # 1e39 rad, and the guard stops the run there. (A run whose state overflows, by a law whose
    # output is NaN: tests/test_user_files.py.)
    path = _scenario(root, tmp_path, r"^k_P = .*$", "k_P = 1e12")
    code, _, _ = run_cli(["simulate", path, "--out", tmp_path / "o", "--no-plots", "--duration", "5"], capsys)
    assert code == 1
    text = (tmp_path / "o" / "summary.json").read_text()
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert data["status"]["ok"] is False and "beyond max_pitch" in data["status"]["reason"]
    assert "NaN" not in text and "Infinity" not in text


def test_output_folder_keeps_only_the_latest_run(root, tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    run_cli(["simulate", root / "scenarios/default.toml", "--out", out, "--duration", "1"], capsys)
    assert (out / "fig5_end_effector_tracking.png").exists()
    run_cli(["simulate", root / "scenarios/default.toml", "--out", out, "--duration", "1", "--no-plots"], capsys)
    assert sorted(p.name for p in out.iterdir()) == ["mine.txt", "results.csv", "results.npz", "summary.json"]
    a_file = tmp_path / "file"
    a_file.write_text("x")
    start = time.perf_counter()
    code, _, err = run_cli(["simulate", root / "scenarios/default.toml", "--out", a_file], capsys)
    assert code == 2 and "is not a folder" in err and time.perf_counter() - start < 1.0


def test_objects_built_in_python_are_checked(default):
    p = default.plant
    with pytest.raises(am.ScenarioError, match="positive definite"):
        replace(p, J_uav=np.diag([0.01, -0.01, 0.01]))
    with pytest.raises(am.ScenarioError, match="'T_max' must be positive"):
        am.Limits(T_max=-5.0)
    with pytest.raises(am.ScenarioError, match="'K_Q' must be finite"):
        am.Limits(K_Q=math.nan)
    with pytest.raises(am.ScenarioError, match="'v_c_min' must be finite"):
        am.Limits(v_c_min=math.nan)
    with pytest.raises(am.ScenarioError, match="'eps' must be finite"):
        replace(default.gains, eps=math.nan)
    with pytest.raises(am.ScenarioError, match="'k_P' must be finite"):
        replace(default.gains, k_P=math.inf)
    with pytest.raises(am.ScenarioError, match="'k1_star' must be positive"):
        replace(default.gains, k1_star=-1.0)
    with pytest.raises(am.ScenarioError, match="'saturation' must be one of quadratic, quintic"):
        replace(default.gains, saturation="tanh")
    with pytest.raises(am.ScenarioError, match="'name' must be"):
        replace(default, name="../x")
    with pytest.raises(am.ScenarioError, match="'duration' must be positive"):
        replace(default.simulation, duration=-1.0)
    with pytest.raises(ValueError, match="read-only"):
        p.J_uav[0, 0] = 5.0  # a cached packed vector can no longer go stale
    assert am.Limits(T_max=math.inf).T_max == math.inf  # +inf: no limit


# --- randomly mutated scenario files -----------------------------------------------------------


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else ("-inf" if v == -math.inf else repr(v)))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _toml(doc: dict) -> str:
    """A TOML document: top-level scalars, then one table per dict (nested as inline tables)."""
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


REPLACEMENTS = [
    "text",
    True,
    -1.0,
    0.0,
    1e308,
    -1e308,
    math.nan,
    math.inf,
    [],
    [1.0],
    [1.0, 2.0, 3.0, 4.0],
    {"x": 1},
    [[1.0, 2.0], [3.0]],
    2**63 - 1,
    -7,
    1e-300,
    ["a", "b", "c"],
    [math.nan, 0.0, 0.0],
]


def _mutate(doc: dict, rng: np.random.Generator) -> dict:
    doc = json.loads(json.dumps(doc))
    tables = [v for v in doc.values() if isinstance(v, dict)]
    tables += [v for t in tables for v in t.values() if isinstance(v, dict)]  # [plant.links]
    table = tables[rng.integers(len(tables))]
    keys = list(table)
    kind = rng.integers(4)
    if kind == 0 or not keys:
        table[f"unknown_{rng.integers(100)}"] = 1.0
    elif kind == 1:
        del table[keys[rng.integers(len(keys))]]
    else:
        value = REPLACEMENTS[rng.integers(len(REPLACEMENTS))]
        table[keys[rng.integers(len(keys))]] = value
    return doc


@pytest.mark.parametrize("name, count", [("default", 300), ("truth", 200)])
def test_mutated_scenarios_fail_cleanly_or_run(root, tmp_path, capsys, name, count):
    base = tomllib.loads((root / f"scenarios/{name}.toml").read_text())
    base["simulation"]["duration"] = 0.2
    base["reference"].pop("sines")  # arrays of tables are exercised by test_scenario.py
    rng = np.random.default_rng(2026)
    outcomes = {0: 0, 1: 0, 2: 0}
    for k in range(count):
        path = tmp_path / f"m{k}.toml"
        path.write_text(_toml(_mutate(base, rng)))
        command = ["simulate", path, "--out", tmp_path / "out", "--no-plots"] if k % 15 else ["verify-gains", path]
        try:
            code, out, err = run_cli(command, capsys)
        except Exception as exc:  # noqa: BLE001 - any escape is the failure this test looks for
            pytest.fail(f"{path.read_text()}\n{type(exc).__name__}: {exc}")
        assert code in outcomes, (code, err)
        outcomes[code] += 1
        if code == 2:
            assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
        else:
            assert out  # a run or a report was printed
    assert outcomes[2] >= count // 2 and outcomes[0] + outcomes[1] >= 10, outcomes
    assert not any(p.name.endswith(".tmp") for p in (tmp_path / "out").iterdir())
    os.sync()
