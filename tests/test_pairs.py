"""A user's own pair, as a user with the installed package works: an arm file and a controller
module in a folder outside the source tree, a scenario that names them, a fresh build cache.

The user's arm is the paper's geometry and the user's law is the paper's, written through the
public API (aerialmanip_cg.controllers): the pair built from them in the cache must fly, certify,
campaign (on Dask workers), compare and write firmware units exactly as the pair compiled into
the package, which tests/test_model.py and the others hold to independent models."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg import cache, pairs

EXE = str(Path(sys.executable).parent / "aerialmanip-cg")
BUILDING = "building arm 'wrist' x controller 'my_law'"
LAW = '''"""The paper's law, from the installed package's API."""
from aerialmanip_cg.controllers import PAPER_GAINS, Controller, LawInputs, LawOutput, paper_law


def law(inputs: LawInputs) -> LawOutput:
    return paper_law(inputs)


CONTROLLER = Controller(
    name="my_law", description="the paper's law, as a user module", gains=PAPER_GAINS, states=(), law=law
)
'''


def user_scenario(root: Path, arm: str | None, controller: str | None, duration: float = 6.0) -> str:
    """scenarios/certified.toml, shorter, naming its arm and controller."""
    text = (root / "scenarios" / "certified.toml").read_text()
    keys = "".join(f'{k} = "{v}"\n' for k, v in (("arm", arm), ("controller", controller)) if v)
    text = text.replace("[plant]\n", f"{keys}\n[plant]\n", 1)
    return re.sub(r"(?m)^duration = .*$", f"duration = {duration}", text, count=1)


def cli(args, folder: Path, env: dict, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([EXE, *map(str, args)], cwd=folder, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def user(root, tmp_path_factory):
    """The user's folder (outside the source tree), its files, and an environment with a fresh
    cache and nothing of the checkout on the path; the pair built by two processes at once."""
    folder = tmp_path_factory.mktemp("user_folder")
    assert root not in folder.parents
    (folder / "wrist.toml").write_text((root / "arms" / "paper.toml").read_text())
    (folder / "my_law.py").write_text(LAW)
    (folder / "mine.toml").write_text(
        user_scenario(root, "wrist.toml", "my_law.py").replace('"certified"', '"mine"', 1)
    )
    (folder / "compiled.toml").write_text(user_scenario(root, None, None).replace('"certified"', '"compiled"', 1))
    for name in ("mine", "compiled"):
        (folder / f"{name}-campaign.toml").write_text(
            f'scenario = "{name}.toml"\nruns = 500\nseed = 3\n\n[dispersions]\n'
            '"wind.s0" = { distribution = "uniform", low = 0.5, high = 2.0 }\n\n[failure]\nee_error_max = 0.02\n'
        )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["AERIALMANIP_CG_CACHE"] = str(folder / "cache")
    start = time.perf_counter()
    procs = [
        subprocess.Popen(
            [EXE, "build", "mine.toml"], cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for _ in range(2)
    ]
    done = [p.communicate(timeout=900) for p in procs]
    seconds = time.perf_counter() - start
    assert all(p.returncode == 0 for p in procs), done
    assert sum(err.count(BUILDING) for _, err in done) == 1, done  # one build, under the lock
    assert all("arm 'wrist' x controller 'my_law', in the build cache" in out for out, _ in done)
    return {"folder": folder, "env": env, "cold_seconds": seconds}


@pytest.fixture()
def served(user, monkeypatch):
    """This process serving the user's pair from the same cache."""
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(user["folder"] / "cache"))
    return am.load_scenario(user["folder"] / "mine.toml")


def test_the_users_pair_flies_bitwise_as_the_compiled_pair(user):
    folder, env = user["folder"], user["env"]
    for name in ("mine", "compiled"):
        res = cli(["simulate", f"{name}.toml", "--out", name, "--no-plots"], folder, env)
        assert res.returncode == 0, res.stderr
        assert BUILDING not in res.stderr  # cached: nothing to say
    a, b = np.load(folder / "mine" / "results.npz"), np.load(folder / "compiled" / "results.npz")
    assert sorted(a.files) == sorted(b.files)
    numeric = [k for k in a.files if a[k].dtype.kind in "fiub"]
    assert {"t", "x", "u"} <= set(numeric)
    for key in numeric:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert str(a["arm"]) == str(folder / "wrist.toml") and str(b["arm"]) == "paper"
    res = cli(["animate", "mine", "--out", "mine.gif", "--fps", "2"], folder, env)  # redrawn from the folder alone
    assert res.returncode == 0 and (folder / "mine.gif").stat().st_size > 0, res.stderr


def test_the_truth_plant_of_the_users_pair_is_built_on_first_use(user):
    """A scenario with [plant.links] and [rotors] flies the truth plant: its piece of the pair is
    built on that first use (once), and the run is the compiled pair's, bit for bit."""
    folder, env = user["folder"], user["env"]
    truth = (
        "\n[plant.links]\nmass = [0.02, 0.03, 0.01]\n\n"
        "[rotors]\narm_length = 0.17\ntorque_per_thrust = 0.016\nf_max = 8.0\ntime_constant = 0.03\n"
    )
    for name in ("mine", "compiled"):
        (folder / f"{name}-truth.toml").write_text((folder / f"{name}.toml").read_text() + truth)
    res = cli(["simulate", "mine-truth.toml", "--out", "mt", "--no-plots"], folder, env)
    assert res.returncode == 0, res.stderr
    assert res.stderr.count("building the truth plant of arm 'wrist' x controller 'my_law'") == 1, res.stderr
    res = cli(["simulate", "compiled-truth.toml", "--out", "ct", "--no-plots"], folder, env)
    assert res.returncode == 0 and "building" not in res.stderr, res.stderr
    a, b = np.load(folder / "mt" / "results.npz"), np.load(folder / "ct" / "results.npz")
    assert "rotors" in a.files
    for key in (k for k in a.files if a[k].dtype.kind == "f"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    res = cli(["simulate", "mine-truth.toml", "--out", "mt", "--no-plots"], folder, env)
    assert res.returncode == 0 and "building" not in res.stderr, res.stderr


def test_verify_gains_on_the_users_pair_is_the_compiled_pairs(user):
    folder, env = user["folder"], user["env"]
    reports = []
    for name in ("mine", "compiled"):
        res = cli(
            ["verify-gains", f"{name}.toml", "--risk", "0.05", "--budget", "300", "--json", "--quiet"], folder, env
        )
        assert res.returncode in (0, 1), res.stderr
        report = json.loads(res.stdout)
        reports.append(report)
    for part in ("certificate", "falsifier"):
        assert reports[0][part] == reports[1][part]
    assert reports[0]["certificate"]["runs"] > 0 and reports[0]["certificate"]["holds"]
    # The paper's sufficient conditions are the paper's law's: a user's law is not assumed to be it.
    assert "not applicable to controller 'my_law'" in reports[0]["verdict"]


def test_a_campaign_on_two_dask_workers_and_compare(user):
    """500 runs of the user's pair on a local Dask cluster of two worker processes (each serves the
    pair from the cache after checking its key), run for run the compiled pair's on threads; and
    compare of the two designs finds them identical."""
    import pandas as pd

    folder, env = user["folder"], user["env"]
    res = cli(
        ["campaign", "mine-campaign.toml", "--dask", "local:2", "--out", "c-mine", "--no-plots", "--quiet"], folder, env
    )
    assert res.returncode in (0, 1), res.stderr
    res = cli(["campaign", "compiled-campaign.toml", "--out", "c-compiled", "--no-plots", "--quiet"], folder, env)
    assert res.returncode in (0, 1), res.stderr
    from aerialmanip_cg.campaign.storage import read_parts

    tables = [read_parts(folder / f"c-{n}").sort_values("run").reset_index(drop=True) for n in ("mine", "compiled")]
    assert len(tables[0]) == 500
    pd.testing.assert_frame_equal(tables[0], tables[1])
    res = cli(
        ["compare", "mine.toml", "compiled.toml", "--campaign", "mine-campaign.toml", "--runs", "200", "--out", "k"],
        folder,
        env,
    )
    assert res.returncode in (0, 1), res.stderr
    summary = json.loads((folder / "k" / "summary.json").read_text())
    assert (
        summary["mcnemar_p"] == summary["mcnemar"]["p_value"] == 1.0
        and summary["mcnemar"]["a_only"] == summary["mcnemar"]["b_only"] == 0
    )


def test_firmware_units_of_the_users_pair(root, user, served, tmp_path):
    """`firmware` writes the pair's double and float units with the scenario's values and its hash;
    they compile strictly on the host and for the Cortex-M4F, the float one with no double math,
    and compute the pair's controller along its run (double to 1e-12, float to 1e-4)."""
    from test_firmware import ARM, DOUBLE_SYMBOLS, STRICT

    folder, env = user["folder"], user["env"]
    res = cli(["firmware", "mine.toml", "--out", "fw"], folder, env)
    assert res.returncode == 0, res.stderr
    units = ("amcg_wrist_my_law", "amcg32_wrist_my_law")
    fw = folder / "fw"
    header = (fw / f"{units[0]}_controller.h").read_text()
    digest = re.search(r'AMCG_WRIST_MY_LAW_SCENARIO_SHA256 "([0-9a-f]{64})"', header).group(1)
    assert digest == __import__("hashlib").sha256((folder / "mine.toml").read_bytes()).hexdigest()
    assert "compile for a Cortex-M4F" in res.stdout
    exe = tmp_path / "eval"
    macros = [f"-DUNIT_{k}={u}" for k, u in zip("DF", units, strict=True)]
    macros += [f'-DUNIT_HEADER_{k}="{u}_controller.h"' for k, u in zip("DF", units, strict=True)]
    subprocess.run(
        ["gcc", *STRICT, "-O2", *macros, f"-I{fw}", str(root / "tests/firmware/eval_states.c"),
         *(str(fw / f"{u}_controller.c") for u in units), "-lm", "-o", str(exe)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    if shutil.which("arm-none-eabi-gcc"):
        obj = tmp_path / "f32.o"
        subprocess.run(
            ["arm-none-eabi-gcc", *STRICT, *ARM, f"-I{fw}", "-c", str(fw / f"{units[1]}_controller.c"), "-o", str(obj)],
            check=True,
        )
        undefined = set(
            subprocess.run(["arm-none-eabi-nm", "-u", str(obj)], capture_output=True, text=True).stdout.split()
        )
        assert not undefined & DOUBLE_SYMBOLS and not any(s.startswith("__aeabi_d") for s in undefined), undefined
    result = am.simulate(served, output_every=25)
    rows = "\n".join(" ".join(repr(float(v)) for v in [*x, *r]) for x, r in zip(result.x, result.r, strict=True))
    out = subprocess.run(
        [str(exe)], input=f"{len(result.x)}\n{rows}\n", capture_output=True, text=True, check=True
    ).stdout
    table = np.array([[float(v) for v in line.split()] for line in out.splitlines()])
    expected = am.control(result.x, result.r, served.gains, served.plant, served.limits, arm="wrist")
    assert (table[:, 0] == 0).all() and (table[:, 8] == 0).all()
    assert np.abs(table[:, 1:8] - expected).max() <= 1e-12 * np.abs(expected).max()
    span = expected.max(axis=0) - expected.min(axis=0)
    assert (np.abs(table[:, 9:16] - expected).max(axis=0) / span).max() <= 1e-4


ARM_FILE = "description = 'x'\n" + "".join(
    f"[[joints]]\naxis = {a}\ndirection = [1, 0, 0]\nlength = 'l{i}'\n"
    for i, a in enumerate(("[0, 0, 1]", "[0, 1, 0]", "[0, 1, 0]"), 1)
)


@pytest.mark.parametrize(
    "files, arm, controller, message",
    [
        ({"bent.toml": ARM_FILE.replace("[0, 0, 1]", "[0, 0, 2]", 1)}, "bent.toml", None, "must be a unit vector"),
        ({"two.toml": ARM_FILE.rsplit("[[joints]]", 1)[0]}, "two.toml", None, "needs exactly three [[joints]] tables"),
        ({}, "nowhere.toml", None, "no such arm file"),
        ({"paper.toml": ARM_FILE}, "paper.toml", None, "is a shipped arm's name"),
        (
            {"chain.urdf": "<robot name='r'><link name='a'/></robot>"},
            "chain.urdf",
            None,
            "three revolute joints",
        ),  # no joints
        ({"law.py": "X = 1\n"}, None, "law.py", "defines no CONTROLLER"),
        ({"law.py": "raise RuntimeError('boom')\n"}, None, "law.py", "raised RuntimeError: boom"),
        ({"law.py": LAW.replace("my_law", "other")}, None, "law.py", "must be named 'law' after its file"),
    ],
)
def test_bad_arm_and_controller_files_name_the_file(
    root, tmp_path, capsys, monkeypatch, files, arm, controller, message
):
    """Through main: one line naming the file and the problem, exit 2, nothing in the cache."""
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path / "cache"))
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "s.toml").write_text(user_scenario(root, arm, controller, 1.0))
    code, _, err = run_cli(["simulate", tmp_path / "s.toml", "--out", tmp_path / "o"], capsys)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    named = next(iter(files), arm or controller)
    assert str(tmp_path / named) in err  # the user's file, by its path
    cache = tmp_path / "cache"
    assert not [p for p in cache.iterdir() if p.is_dir()] if cache.exists() else True


def test_a_law_with_wrong_output_sizes_is_refused(root, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path / "cache"))
    bad = LAW.replace(
        "return paper_law(inputs)",
        "out = paper_law(inputs)\n    return LawOutput(out.u[0:6], out.diagnostics, out.c_dot)",
    )
    (tmp_path / "short.py").write_text(bad.replace("my_law", "short"))
    (tmp_path / "s.toml").write_text(user_scenario(root, None, "short.py", 1.0))
    code, _, err = run_cli(["simulate", tmp_path / "s.toml", "--out", tmp_path / "o"], capsys)
    assert code == 2 and "short.py" in err and "u must be a CasADi column of 7" in err, err
    assert not [p for p in (tmp_path / "cache").iterdir() if p.is_dir()]


def test_an_interrupted_build_leaves_no_entry(root, tmp_path):
    """Ctrl-C during a build: exit 130, no entry and no unfinished build left in the cache."""
    (tmp_path / "wrist.toml").write_text((root / "arms" / "paper.toml").read_text())
    (tmp_path / "s.toml").write_text(user_scenario(root, "wrist.toml", "integral", 1.0))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"AERIALMANIP_CG_CACHE": str(tmp_path / "cache")}
    proc = subprocess.Popen([EXE, "build", "s.toml"], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True)
    assert "building arm 'wrist' x controller 'integral'" in proc.stderr.readline()
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 130, proc.stderr.read()
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == ["CACHEDIR.TAG"]  # no lock either


def test_a_damaged_or_foreign_library_is_never_loaded(user, served, tmp_path, monkeypatch, capsys):
    """An entry whose library does not hash to its record is not valid (get() rebuilds it), a
    library under another key is not either, and the core refuses a file that is not a pair's."""
    entry = pairs.SERVED[("wrist", "my_law", "core")].entry
    copy = tmp_path / entry.name
    shutil.copytree(entry, copy)
    record = cache.read_record(copy)
    assert cache.valid(copy, record["key"]) is not None
    assert cache.valid(copy, "0" * 64) is None
    library = copy / cache.LIBRARY
    library.write_bytes(library.read_bytes()[: library.stat().st_size // 2])
    assert cache.valid(copy, record["key"]) is None
    with pytest.raises(ValueError, match="is not a pair library"):
        am._core.load_pair(str(next(Path(np.__file__).parent.rglob("_multiarray_umath*.so"))))
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path))
    rebuilt = []
    monkeypatch.setattr(pairs, "build", lambda *a: rebuilt.append(a[4]) or cache.read_record(entry))
    arm, controller = pairs.sources_of("wrist", "my_law")
    monkeypatch.setattr(cache, "entry_path", lambda *a: copy)
    pairs.get(arm, controller)
    assert rebuilt == [copy] and "rebuilding" in capsys.readouterr().err


def test_cache_list_and_clear(user, capsys, monkeypatch, tmp_path):
    folder = tmp_path / "c"
    shutil.copytree(user["folder"] / "cache", folder)
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder))
    code, out, _ = run_cli(["cache", "list"], capsys)
    n = len([p for p in folder.iterdir() if p.is_dir()])
    assert code == 0 and "wrist.toml x " in out and out.strip().endswith(f"{n} entries in {folder}") and n >= 2
    code, out, _ = run_cli(["cache", "clear"], capsys)
    assert code == 0 and out.startswith(f"removed {n} entries")
    assert run_cli(["cache", "list"], capsys)[1].strip() == f"0 entries in {folder}"


def test_without_the_codegen_extra_a_cached_pair_runs_and_a_new_one_names_the_pip_command(root, user, tmp_path):
    blocked = tmp_path / "blocked"
    blocked.mkdir()
    (blocked / "casadi.py").write_text("raise ImportError('no casadi here', name='casadi')\n")
    env = user["env"] | {"PYTHONPATH": str(blocked)}
    res = cli(["simulate", "mine.toml", "--duration", "1", "--no-plots", "--out", tmp_path / "o"], user["folder"], env)
    assert res.returncode == 0, res.stderr
    (user["folder"] / "other.toml").write_text(user_scenario(root, "wrist.toml", "integral", 1.0))
    res = cli(["simulate", "other.toml", "--no-plots", "--out", tmp_path / "o2"], user["folder"], env)
    assert res.returncode == 2 and "pip install 'aerialmanip-cg[codegen]'" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_the_lane_units_build_as_the_core_does(root):
    """pairs.LANE_ISAS: the pragmas and widths of aerialmanip_cg/_native/lanes_<isa>.c."""
    for isa, (optimize, target, width) in pairs.LANE_ISAS.items():
        text = (root / "aerialmanip_cg" / "_native" / f"lanes_{isa}.c").read_text()
        assert optimize in text and target in text and f"#define AMCG_LANES {width}" in text


def test_a_urdf_arm_brings_its_link_inertials(tmp_path):
    """What a URDF arm's build reads for [plant.links] (derive/urdf_import.link_inertials), on the
    export of a scenario with massive links (aerialmanip_cg/urdf.py, another writer): the masses,
    each link's centre in its frame and its inertia tensor come back."""
    from dataclasses import replace

    from aerialmanip_cg.scenario import Links
    from aerialmanip_cg.urdf import to_urdf
    from derive.urdf_import import link_inertials

    base = am.load_scenario("truth")
    s = replace(base, links=Links(mass=np.array([0.02, 0.03, 0.01]), com=np.array([0.4, 0.5, 0.7])))
    (tmp_path / "robot.urdf").write_text(to_urdf(s))
    got = link_inertials(tmp_path / "robot.urdf")
    np.testing.assert_allclose(got["mass"], s.links.mass, rtol=1e-12)
    np.testing.assert_allclose(got["com"], s.links.centres(s.link_lengths, s.link_directions), atol=1e-12)
    np.testing.assert_allclose(
        got["inertia"], s.links.tensors(s.link_lengths, s.link_directions), rtol=1e-9, atol=1e-15
    )
    (tmp_path / "massless.urdf").write_text(to_urdf(replace(base, links=None)))
    assert link_inertials(tmp_path / "massless.urdf") is None


def test_two_files_under_one_name_are_refused_in_one_process(root, served, tmp_path):
    """This process serves the user's wrist.toml; another folder's wrist.toml (another arm) under
    the same name is refused before anything is built, naming both files."""
    (tmp_path / "wrist.toml").write_text(ARM_FILE)
    (tmp_path / "s.toml").write_text(user_scenario(root, "wrist.toml", None, 1.0))
    with pytest.raises(am.ScenarioError, match="is already loaded from .*user_folder.*wrist.toml in this process"):
        am.load_scenario(tmp_path / "s.toml")


def test_a_build_reads_the_text_its_key_was_made_of(root, tmp_path):
    """What a worker without the user's files builds from: the sources' text, as the client sent
    it, even where the files are gone (and the errors still name the user's paths)."""
    arm = pairs.Source("arm", "gone", tmp_path / "gone.toml", (root / "arms" / "hanging.toml").read_text())
    law = pairs.Source("controller", "my_law", tmp_path / "my_law.py", LAW)
    assert not arm.path.exists() and not law.path.exists()
    description, links = pairs.arm_description(arm)
    assert description.axes[0] == (1.0, 0.0, 0.0) and links is None
    assert pairs.controller_of(law).name == "my_law"
    bent = pairs.Source("arm", "gone", arm.path, ARM_FILE.replace("[0, 0, 1]", "[0, 0, 2]", 1))
    with pytest.raises(pairs.PairError, match=f"^{re.escape(str(arm.path))} joint 1: 'axis' must be a unit vector"):
        pairs.arm_description(bent)


def test_build_firmware_and_compare_through_main(root, user, served, tmp_path, capsys):
    """The commands as a user types them, in this process: build names where each pair lives;
    firmware of the default scenario writes the units make codegen wrote into generated/ (the
    same C after the banner, the header adding the scenario's hash); compare of the user's pair
    and the compiled one finds them identical."""
    import hashlib

    folder = user["folder"]
    code, out, _ = run_cli(["build", "default", folder / "mine.toml"], capsys)
    assert code == 0 and "default: arm 'paper' x controller 'paper', compiled into the package" in out
    assert "mine: arm 'wrist' x controller 'my_law', in the build cache: " in out
    code, out, err = run_cli(["firmware", "default", "--out", tmp_path / "fw"], capsys)
    assert code == 0, err
    after_banner = lambda p: p.read_text().split(" */\n", 1)[1]  # noqa: E731
    for unit in ("amcg_controller", "amcg32_controller"):
        assert after_banner(tmp_path / "fw" / f"{unit}.c") == after_banner(root / "generated" / f"{unit}.c")
    digest = hashlib.sha256((root / "scenarios" / "default.toml").read_bytes()).hexdigest()
    assert f'#define AMCG_SCENARIO_SHA256 "{digest}"' in (tmp_path / "fw" / "amcg_controller.h").read_text()
    args = ["compare", folder / "mine.toml", folder / "compiled.toml", "--campaign", folder / "mine-campaign.toml"]
    code, out, err = run_cli([*args, "--runs", "64", "--out", tmp_path / "k"], capsys)
    assert code in (0, 1), err
    assert json.loads((tmp_path / "k" / "summary.json").read_text())["mcnemar_p"] == 1.0
