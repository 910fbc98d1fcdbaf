"""A user's files are data, as a hostile or careless author writes them: no text from an arm file, a
URDF, a controller module or a scenario file name becomes code; the build cache deletes and trusts
only what it wrote; the loader reads nothing of a library it has not checked; and every bad input
gets one line that names it, exit 2 and no leftover. Each test is a probe of the tracker's
hardening issue, through main() as a user types it."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import run_cli
from test_pairs import EXE, LAW, cli, user_scenario

import aerialmanip_cg as am
from aerialmanip_cg import cache, core
from aerialmanip_cg.controllers import PAPER_GAINS
from derive.c_emitter import c_string, c_text

pytest.importorskip("casadi", reason="the codegen extra (the suite installs it)")

# What an author could write to close a literal or a comment and add code: a trigraph backslash
# (-std=c99 reads ??/ as \), quotes, comment ends and starts, a newline, printf conversions, and
# text outside ASCII.
HOSTILE = (
    'x??/" ; __attribute__((constructor)) static void evil(void) { } static const char *y = "??/'
    "\n*/ int injected; /* \\ ??= ??( ??' ??! \t %s %n é ✓ 😀 '\""
)
LITERAL = re.compile(r'"(?:[^"\\\n]|\\.)*"')


def _compile(tmp_path: Path, name: str, text: str, *flags: str) -> subprocess.CompletedProcess:
    path = tmp_path / name
    path.write_text(text)
    cc = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", *flags]
    return subprocess.run([*cc, str(path), "-o", str(path.with_suffix(""))], capture_output=True, text=True)


def test_every_byte_becomes_one_literal_and_one_comment_and_reads_back(tmp_path):
    """Every character from U+0001 to U+00FF, NUL, the escapes authors use and text beyond the
    Basic Multilingual Plane: under -std=c99 (trigraphs read) the literal is one string token, the
    comment hides everything, and the program prints back exactly the UTF-8 bytes."""
    text = "".join(map(chr, range(1, 256))) + "\0" + HOSTILE + "??/\n*/\\"
    program = (
        "#include <stdio.h>\n"
        f"static const char s[] = {c_string(text)};\n"
        f"/* {c_text(text)} */\n"
        "int main(void) { fwrite(s, 1, sizeof s - 1, stdout); return 0; }\n"
    )
    done = _compile(tmp_path, "bytes.c", program, "-Wtrigraphs")
    assert done.returncode == 0, done.stderr
    printed = subprocess.run([str(tmp_path / "bytes")], capture_output=True, check=True).stdout
    assert printed == text.encode()
    tokens = subprocess.run(
        ["gcc", "-std=c99", "-E", "-P", "-"],
        input=f"int before; const char *s = {c_string(text)}; /* {c_text(text)} */ int after;",
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert len(LITERAL.findall(tokens)) == 1
    assert LITERAL.sub("S", tokens).split() == "int before; const char *s = S; int after;".split()


EVIL_LAW = f'''"""The paper's law with NaN thrust, a print at import, and HOSTILE in every text field."""
import math
from dataclasses import replace

import casadi as ca

from aerialmanip_cg.controllers import PAPER_GAINS, Controller, LawOutput, paper_law

HOSTILE = {HOSTILE!r}
print("hello from the module")


def law(inputs):
    out = paper_law(inputs)
    return LawOutput(out.u * ca.SX(float("nan")), out.diagnostics, out.c_dot)


# every gain's unit and doc, and a bound of -inf (it ended in gcc's errors, written as a bare inf)
GAINS = tuple(replace(g, unit=HOSTILE, doc=HOSTILE, low=-math.inf) for g in PAPER_GAINS)
CONTROLLER = Controller(name="evil_law", description=HOSTILE, gains=GAINS, states=(), law=law)
'''


@pytest.fixture(scope="module")
def hostile(root, tmp_path_factory):
    """An arm file and a controller module whose every text field is HOSTILE, whose law's output is
    NaN and which prints at import; the pair built into a fresh cache by its first use, a
    verify-gains with --json; a run; and firmware units written from a scenario whose file name has
    a trigraph, a star, a backslash, quotes and a newline (a file name has no '/')."""
    folder = tmp_path_factory.mktemp("hostile")
    arm = (root / "arms" / "paper.toml").read_text()
    line = f"description = {json.dumps(HOSTILE, ensure_ascii=False)}"  # a TOML basic string
    arm = re.sub(r"(?m)^description = .*$", lambda _: line, arm, count=1)
    (folder / "evil_arm.toml").write_text(arm)
    (folder / "evil_law.py").write_text(EVIL_LAW)
    scenario = folder / 'run ??= * \\ "q" \n é.toml'
    scenario.write_text(user_scenario(root, "evil_arm.toml", "evil_law.py", 1.0))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"AERIALMANIP_CG_CACHE": str(folder / "cache")}
    verdict = cli(["verify-gains", scenario.name, "--budget", "16", "--json", "--quiet"], folder, env)
    run = cli(["simulate", scenario.name, "--out", "run", "--no-plots", "--quiet"], folder, env)
    units = folder / "units $(touch pwned) 'q'"
    done = cli(["firmware", scenario.name, "--out", units], folder, env)
    assert done.returncode == 0, done.stderr
    return {"folder": folder, "env": env, "units": units, "firmware": done.stdout, "scenario": scenario,
            "verdict": verdict, "run": run}  # fmt: skip


def test_text_from_a_users_files_reaches_the_c_only_as_literals_and_comments(hostile, monkeypatch):
    """The pair compiled (with -Werror=trigraphs), every HOSTILE field of its C is one string
    literal, nothing was injected, and the core reads back the texts as written."""
    folder = hostile["folder"] / "cache"
    (entry,) = (p for p in folder.iterdir() if p.is_dir() and p.name.startswith("evil_arm-evil_law-"))
    export = (entry / "src" / "amcg_pair_export.c").read_text()
    code = LITERAL.sub("", export)
    assert "injected" not in code and "constructor" not in code and "evil(void)" not in code
    assert export.count(c_string(HOSTILE)) == 2 + 2 * len(PAPER_GAINS)  # descriptions, units, docs
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(hostile["folder"] / "cache"))
    am.load_scenario(hostile["scenario"])
    assert core.ARMS["evil_arm"]["description"] == HOSTILE
    assert core.CONTROLLERS["evil_law"]["description"] == HOSTILE
    assert {g["unit"] for g in core.CONTROLLERS["evil_law"]["gains"]} == {HOSTILE}


def test_firmware_units_of_hostile_files_compile_strictly_and_their_commands_run_as_printed(hostile, tmp_path):
    """The units' headers and comments carry the texts and the scenario's file name escaped: they
    compile under -std=c99 -Wpedantic -Werror; the printed compile lines, pasted into a shell in
    the user's folder, compile them, and the $(...) in the folder's name runs nothing."""
    units = hostile["units"]
    for unit in sorted(units.glob("*.c")):
        obj = tmp_path / unit.with_suffix(".o").name
        done = subprocess.run(
            ["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wcomment", "-Werror", "-c", str(unit), "-o", obj],
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, done.stderr
        assert "int injected" not in re.sub(r"/\*.*?\*/", "", LITERAL.sub("", unit.read_text()), flags=re.S)
    host = next(line for line in hostile["firmware"].splitlines() if line.startswith("compile on the host"))
    command = host.split(": ", 1)[1]
    done = subprocess.run(command, shell=True, cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, (command, done.stderr)
    assert not (tmp_path / "pwned").exists() and not (hostile["folder"] / "pwned").exists()


# --- the build cache deletes only its own entries ------------------------------------------------


def _entry(folder: Path, name: str = "wrist-my_law-core-0123456789abcdef") -> Path:
    """A whole entry as the cache writes it (its library a few bytes: nothing loads it here)."""
    entry = folder / name
    (entry / "src").mkdir(parents=True)
    (entry / "src" / "amcg_pair_model.c").write_text("int x;\n")
    (entry / cache.LIBRARY).write_bytes(b"\x7fELF library")
    arm, controller, piece, digest = cache.ENTRY.fullmatch(name).groups()
    record = {
        "key": digest + "0" * 48,
        "library_sha256": cache.sha256(entry / cache.LIBRARY),
        "arm": arm,
        "controller": controller,
        "piece": piece,
        "arm_source": f"/home/u/{arm}.toml",
        "controller_source": f"/home/u/{controller}.py",
    }
    (entry / cache.RECORD).write_text(json.dumps(record))
    return entry


def test_cache_clear_refuses_a_folder_that_holds_a_project(tmp_path, capsys, monkeypatch):
    """AERIALMANIP_CG_CACHE pointed at a user's folder: nothing is deleted, and the message says why."""
    project = tmp_path / "work"
    (project / "src").mkdir(parents=True)
    (project / "src" / "main.c").write_text("int main(void) { return 0; }\n")
    (project / "notes.txt").write_text("mine\n")
    _entry(project)
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(project))
    code, out, err = run_cli(["cache", "clear"], capsys)
    assert code == 2 and "holds what the cache did not write (notes.txt, src/)" in err and out == ""
    assert (project / "src" / "main.c").exists() and (project / "notes.txt").exists()
    assert (project / "wrist-my_law-core-0123456789abcdef").exists()  # nothing at all was removed


def test_cache_clear_never_follows_a_symlink_and_reports_what_it_removed(tmp_path, capsys, monkeypatch):
    folder, outside = tmp_path / "cache", tmp_path / "outside"
    _entry(outside)
    folder.mkdir()
    (folder / "wrist-my_law-core-0123456789abcdef").symlink_to(outside / "wrist-my_law-core-0123456789abcdef")
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder))
    code, _, err = run_cli(["cache", "clear"], capsys)
    assert code == 2 and "(a symbolic link)" in err
    assert (outside / "wrist-my_law-core-0123456789abcdef" / cache.LIBRARY).exists()
    (folder / "wrist-my_law-core-0123456789abcdef").unlink()
    _entry(folder), _entry(folder, "arm_b-paper-truth-fedcba9876543210")
    code, out, _ = run_cli(["cache", "clear"], capsys)
    assert code == 0 and out.startswith("removed 2 entries from")
    assert sorted(p.name for p in folder.iterdir()) == []


def test_cache_clear_leaves_an_entry_being_built(tmp_path, capsys, monkeypatch):
    """Another process holds an entry's lock (it is building it): clear leaves it and its build."""
    folder = tmp_path / "cache"
    entry = _entry(folder)
    building = folder / f".build-{entry.name}-abcd1234"
    (building / "src").mkdir(parents=True)
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder))
    holder = subprocess.Popen(
        [sys.executable, "-c", "import filelock, sys, time; lock = filelock.FileLock(sys.argv[1]); lock.acquire(); "
         "print('held', flush=True); time.sleep(60)", str(cache.lock_path(entry))],  # fmt: skip
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        code, out, _ = run_cli(["cache", "clear"], capsys)
        assert code == 0 and "removed 0 entries" in out and "left 2 being built" in out
        assert entry.exists() and building.exists()
    finally:
        holder.kill()
        holder.wait()
    code, out, _ = run_cli(["cache", "clear"], capsys)
    assert code == 0 and "removed 2 entries" in out and not entry.exists() and not building.exists()
    assert not cache.lock_path(entry).exists()


def test_a_failing_removal_exits_2_and_says_what_it_removed(tmp_path, capsys, monkeypatch):
    """A cache it cannot write (read-only, another user's): the failure, not "removed 1 entries"."""
    folder = tmp_path / "cache"
    _entry(folder)
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder))

    def refuse(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(cache.shutil, "rmtree", refuse)
    code, out, err = run_cli(["cache", "clear"], capsys)
    assert code == 2 and "cannot remove" in err and "Permission denied" in err and "removed" not in out


@pytest.mark.parametrize("action", ["list", "clear"])
def test_a_cache_path_that_is_a_file_is_one_line(tmp_path, capsys, monkeypatch, action):
    (tmp_path / "file").write_text("x")
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path / "file"))
    code, out, err = run_cli(["cache", action], capsys)
    assert code == 2 and "is not a folder" in err and len(err.strip().splitlines()) == 1 and out == ""
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", " ")
    code, _, err = run_cli(["cache", action], capsys)
    assert code == 2 and "is blank" in err


def test_cache_list_marks_every_damaged_entry_with_its_reason(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "cache"
    _entry(folder, "a-paper-core-0000000000000001")
    truncated = _entry(folder, "b-paper-core-0000000000000002")
    (truncated / cache.LIBRARY).write_bytes(b"\x7fELF")
    wrong = _entry(folder, "c-paper-core-0000000000000003")
    record = json.loads((wrong / cache.RECORD).read_text())
    (wrong / cache.RECORD).write_text(json.dumps(record | {"key": "f" * 64}))
    folded = _entry(folder, "d-paper-core-0000000000000004")
    (folded / cache.LIBRARY).unlink()
    (folded / cache.LIBRARY).mkdir()
    keyless = _entry(folder, "e-paper-core-0000000000000005")
    (keyless / cache.RECORD).write_text(json.dumps({"key": "0" * 64}))
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder))
    code, out, err = run_cli(["cache", "list"], capsys)
    assert code == 0, err
    lines = {line.split()[0]: line for line in out.splitlines()[:-1]}
    assert "damaged" not in lines["a-paper-core-0000000000000001"]
    assert "not the one its record hashed" in lines["b-paper-core-0000000000000002"]
    assert "not this entry's" in lines["c-paper-core-0000000000000003"]
    assert "missing or not a file" in lines["d-paper-core-0000000000000004"]
    assert "lacks keys" in lines["e-paper-core-0000000000000005"]
    assert out.splitlines()[-1].startswith("1 entry in") and "(4 damaged" in out.splitlines()[-1]


# --- the loader checks what it loads --------------------------------------------------------------

EXPORT = """
typedef struct {{ const char *abi; const void *pair[4]; const void *lanes[4]; }} fake_export;
__attribute__((visibility("default"))) const fake_export amcg_pair_export_table = {{{abi}, {{0, 0, 0, 0}}, {{0}}}};
"""


@pytest.mark.parametrize("abi", ["(const char *)1", "(const char *)0x7fffdeadbeef", "0"])
def test_a_library_whose_export_points_outside_it_is_refused_not_followed(tmp_path, abi):
    """It segfaulted the process: the export's abi was read wherever it pointed."""
    source = tmp_path / "fake.c"
    source.write_text(EXPORT.format(abi=abi))
    library = tmp_path / "fake.so"
    subprocess.run(["gcc", "-shared", "-fPIC", str(source), "-o", str(library)], check=True)
    with pytest.raises(ValueError, match="not a pair library this core can trust"):
        am._core.load_pair(str(library))


def test_a_library_whose_tables_point_outside_it_is_refused(tmp_path):
    """The right abi, and a pair whose arm points nowhere: refused field by field."""
    abi = json.dumps(am._core.pair_abi())
    source = tmp_path / "fake.c"
    source.write_text(EXPORT.format(abi=abi).replace("{0, 0, 0, 0}", "{(const void *)8, 0, 0, 0}"))
    library = tmp_path / "fake.so"
    subprocess.run(["gcc", "-shared", "-fPIC", str(source), "-o", str(library)], check=True)
    with pytest.raises(ValueError, match="pair.arm points outside it"):
        am._core.load_pair(str(library))


# --- bad arms, URDFs and controllers: one line, exit 2 ------------------------------------------


def _refused_build(
    tmp_path, capsys, monkeypatch, files: dict, arm: str | None, controller: str | None, message, lines: int = 1
):
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path / "cache"))
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    scenario = tmp_path / "s.toml"
    scenario.write_text(user_scenario(Path(__file__).resolve().parent.parent, arm, controller, 1.0))
    code, out, err = run_cli(["build", scenario], capsys)
    assert code == 2, err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == lines, err
    leftover = sorted(p.name for p in (tmp_path / "cache").iterdir()) if (tmp_path / "cache").exists() else []
    assert leftover in ([], ["CACHEDIR.TAG"]), leftover  # no entry, no build, no lock
    return err


def _arm(change) -> str:
    text = (Path(__file__).resolve().parent.parent / "arms" / "paper.toml").read_text()
    return change(text)


ARMS = [
    (lambda t: t.replace("axis = [0, 0, 1]", "axis = [1e308, 0.0, 0.0]", 1), "must be a unit vector"),
    (lambda t: t.replace("axis = [0, 0, 1]", "axis = [0, 1, 0]", 1), "rank 2 at every pose"),
    (lambda t: re.sub(r"(?m)^seed = .*$", "seed = [nan, 0.0, 0.0]", t), "'seed' must be a list of 3 finite"),
    (lambda t: "a = " + "[" * 5000 + "]" * 5000 + "\n" + t, "nested too deeply"),
]


@pytest.mark.parametrize(("change", "message"), ARMS)
def test_bad_arm_files_are_one_line(tmp_path, capsys, monkeypatch, change, message):
    assert _arm(change) != _arm(lambda t: t)
    _refused_build(tmp_path, capsys, monkeypatch, {"bad_arm.toml": _arm(change)}, "bad_arm.toml", None, message)


@pytest.mark.parametrize("kind", ["arm", "controller", "urdf"])
def test_a_symlink_loop_is_one_line(tmp_path, capsys, monkeypatch, kind):
    name = {"arm": "wrist.toml", "controller": "law.py", "urdf": "robot.urdf"}[kind]
    (tmp_path / name).symlink_to(tmp_path / name)
    arm, controller = (None, name) if kind == "controller" else (name, None)
    _refused_build(tmp_path, capsys, monkeypatch, {}, arm, controller, "loop of symbolic links")


GOOD_URDF = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.1 0.1 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="1" velocity="1" lower="-3" upper="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/><limit effort="1" velocity="1" lower="-3" upper="3"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit effort="1" velocity="1" lower="-3" upper="3"/></joint>
  <joint name="tip" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="0.2 0 0" rpy="0 0 0"/></joint>
</robot>
"""

URDFS = [
    (lambda t: t + "<junk/>\n", "not well-formed XML"),
    (lambda t: t.replace("</robot>", ""), "not well-formed XML"),
    (lambda t: t.replace('<link name="l1"/>', '<link name="l1" name="again"/>'), "not well-formed XML"),
    (lambda t: t.replace("<robot", "<model").replace("</robot>", "</model>"), "the root element must be <robot>"),
    (lambda t: t.replace('<child link="l3"/>', '<child link="nowhere"/>'), "its child link 'nowhere' is not defined"),
    (lambda t: t.replace('<link name="l1"/>', '<link name="l1">&undefined;</link>'), "not well-formed XML"),
    (lambda t: t.replace('xyz="0 0 0.1"', 'xyz="0 0 nan"'), "must be 3 finite numbers"),
    (lambda t: t.replace('xyz="0 0 0.1"', 'xyz="0 0 inf"'), "must be 3 finite numbers"),
    (lambda t: t.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'), "the axis is zero"),
    (lambda t: t.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>').replace('xyz="0 0 0.1"', 'xyz="0.1 0 0"'),
     "rank 2 at every pose"),  # fmt: skip
    (lambda t: t.replace('<link name="l2"/>', '<link name="l2"><inertial><mass value="0.1"/></inertial></link>'),
     "needs both <mass> and <inertia>"),  # fmt: skip
    (lambda t: t.replace('<link name="l2"/>', '<link name="l2"><inertial><mass value="-0.1"/>'
                         '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'),
     "of link 'l2': a negative mass, -0.1 kg"),  # fmt: skip
    (lambda t: t.replace('<link name="l2"/>', '<link name="l2"><inertial><mass value="0.1"/>'
                         '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="3"/></inertial></link>'),
     "of link 'l2': not a rigid body's inertia (principal moments 1, 1, 3"),  # fmt: skip
    (lambda t: t.replace('lower="-3" upper="3"/></joint>\n  <joint name="tip"', 'lower="-3" upper="3"/></joint>\n  '
                         '<joint name="tip"').replace('type="fixed"', 'type="prismatic"', 1)
     .replace('<origin xyz="0.2 0 0" rpy="0 0 0"/></joint>', '<origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>'
              '<limit effort="1" velocity="1" lower="0" upper="0.1"/></joint>'),
     "'tip' (prismatic): the arm's joints are revolute"),  # fmt: skip
    (lambda t: t.replace('lower="-3" upper="3"', 'lower="3" upper="-3"', 1), "lower = 3 rad lies above upper = -3 rad"),
]


@pytest.mark.parametrize(("change", "message"), URDFS)
def test_malformed_urdfs_are_refused_with_the_line(tmp_path, capsys, monkeypatch, change, message):
    """Each built and exited 0 (the parser's recovery mode), or tracebacked; the parser's own log
    lines came first. Now: one line, the element and its line where there is one."""
    _refused_build(tmp_path, capsys, monkeypatch, {"robot.urdf": change(GOOD_URDF)}, "robot.urdf", None, message)


def _law(**changes) -> str:
    """LAW named 'law', with CONTROLLER's fields replaced by the given source text."""
    text = LAW.replace("my_law", "law")
    for key, value in changes.items():
        old = {"gains": "gains=PAPER_GAINS", "states": "states=()", "law": "law=law"}[key]
        assert old in text
        text = text.replace(old, f"{key}={value}", 1)
    return text


CONTROLLERS = [
    ({"gains": "None"}, "gains must be a tuple of Gain"),
    ({"states": "5"}, "states must be a tuple of State"),
    ({"gains": "(replace(PAPER_GAINS[0], name=7),) + PAPER_GAINS[1:]"}, "a gain is named 7"),
    ({"gains": "(replace(PAPER_GAINS[0], name='k x'),) + PAPER_GAINS[1:]"}, "a gain is named 'k x'"),
    ({"gains": "(replace(PAPER_GAINS[0], name='int'),) + PAPER_GAINS[1:]"}, "not a keyword of C or Python"),
    ({"gains": "(replace(PAPER_GAINS[0], name='M'),) + PAPER_GAINS[1:]"}, "a name the toolkit uses"),
    ({"gains": "(replace(PAPER_GAINS[0], default='abc'),) + PAPER_GAINS[1:]"}, "default must be a number"),
    ({"gains": "(replace(PAPER_GAINS[0], low=float('nan')),) + PAPER_GAINS[1:]"}, "low must be a number"),
    ({"law": "lambda inputs: 1 / 0"}, "its law raised ZeroDivisionError"),
]


@pytest.mark.parametrize(("changes", "message"), CONTROLLERS)
def test_bad_controller_declarations_are_one_line(tmp_path, capsys, monkeypatch, changes, message):
    """A law that raises does so once the pair's generation has begun (after its one line that
    says so); everything else is refused before anything is said."""
    text = "from dataclasses import replace\n" + _law(**changes)
    lines = 2 if "law" in changes else 1
    _refused_build(tmp_path, capsys, monkeypatch, {"law.py": text}, None, "law.py", message, lines)


def test_a_module_that_ends_the_process_is_named_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    """It ended the command with exit 0, no output and a leftover temporary folder."""
    text = "import os\nos._exit(0)\n" + _law()
    err = _refused_build(tmp_path, capsys, monkeypatch, {"law.py": text}, None, "law.py", "before it finished")
    assert "exited with status 0" in err


def test_a_modules_prints_go_to_stderr_never_into_json(hostile):
    """The module printed at import, on the pair's first use: into --json's stdout, before."""
    verdict = hostile["verdict"]
    json.loads(verdict.stdout)
    assert "hello from the module" in verdict.stderr and "hello" not in verdict.stdout


def test_a_law_whose_output_is_nan_fails_the_verdict_and_says_so(hostile):
    """It exited 2 with NumPy's "Array must not contain infs or NaNs". The run's state stops being
    finite, and its summary is still strict JSON."""
    verdict = hostile["verdict"]
    assert verdict.returncode == 1, verdict.stderr
    record = json.loads(verdict.stdout)
    assert record["verdict"].startswith("FAIL") and "NaN" in record["verdict"]
    run = hostile["run"]
    text = (hostile["folder"] / "run" / "summary.json").read_text()
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert run.returncode == 1 and data["status"]["ok"] is False, run.stderr
    assert "NaN" not in text and "Infinity" not in text


def test_a_urdf_with_another_tools_namespaced_tags_is_read_without_a_word(tmp_path, capsys):
    """<drake:...> and <gazebo> tags, their namespace not declared: the parser's complaint was
    printed first, and such a file was read only by the parser's recovery mode."""
    from derive import urdf_import

    urdf = GOOD_URDF.replace(
        '<link name="tip"/>', '<link name="tip"/><drake:collision_filter_group name="g"/><gazebo reference="l1"/>'
    )
    (tmp_path / "robot.urdf").write_text(urdf)
    assert urdf_import.main([str(tmp_path / "robot.urdf"), "robot"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and "axis = [0.0, 1.0, 0.0]" in out


# --- the command line -----------------------------------------------------------------------------


@pytest.mark.parametrize("out", ["", " "])
@pytest.mark.parametrize(
    "command",
    [
        ["simulate", "default", "--no-plots", "--duration", "0.1"],
        ["verify-gains", "default", "--theory-only"],
        ["falsify", "default"],
        ["firmware", "default"],
        ["campaign", "wind_and_model_error", "--runs", "2"],
        ["tune", "default"],
        ["animate", "default"],
    ],
)
def test_an_empty_or_blank_out_is_refused_everywhere(tmp_path, capsys, monkeypatch, command, out):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli([*command, "--out", out], capsys)
    assert code == 2 and "names no" in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", [["risk", "default"], ["verify-gains", "default", "--theory-only"]])
def test_an_empty_plot_is_refused(capsys, command):
    code, _, err = run_cli([*command, "--plot", ""], capsys)
    assert code == 2 and "--plot '' names no file" in err


@pytest.mark.parametrize("option", [["--estimate", "mc"], ["--first-failure"]])
def test_theory_only_refuses_options_that_ask_for_runs(capsys, option):
    code, _, err = run_cli(["verify-gains", "default", "--theory-only", *option], capsys)
    assert code == 2 and f"{option[0]} asks for runs, and --theory-only makes none" in err


def test_a_folder_in_place_of_a_unit_leaves_no_unit_written(tmp_path, capsys):
    """One unit's name taken by a folder: neither unit is written (it wrote the other)."""
    (tmp_path / "amcg_controller.h").mkdir()
    code, _, err = run_cli(["firmware", "default", "--out", tmp_path], capsys)
    assert code == 2 and "not a file: nothing was written" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["amcg_controller.h"]


def test_huge_plant_numbers_are_refused_without_a_warning(tmp_path, capsys, root):
    text = (root / "scenarios" / "default.toml").read_text().replace("l = [0.1, 0.2, 0.2]", "l = [1e308, 0.2, 0.2]")
    (tmp_path / "s.toml").write_text(text)
    code, _, err = run_cli(["simulate", tmp_path / "s.toml", "--quiet", "--out", tmp_path / "o"], capsys)
    assert code == 2 and "beyond 1e+12 in magnitude" in err and len(err.strip().splitlines()) == 1, err


def test_sigterm_during_a_build_leaves_no_build_folder(root, tmp_path):
    (tmp_path / "wrist.toml").write_text((root / "arms" / "paper.toml").read_text())
    (tmp_path / "s.toml").write_text(user_scenario(root, "wrist.toml", None, 1.0))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"AERIALMANIP_CG_CACHE": str(tmp_path / "cache")}
    proc = subprocess.Popen([EXE, "build", "s.toml"], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True)
    assert "building arm 'wrist'" in proc.stderr.readline()
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 143, proc.stderr.read()
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == ["CACHEDIR.TAG"]


def test_every_printed_command_runs_as_printed_from_an_odd_folder(tmp_path, capsys, monkeypatch, root):
    """verify-gains' replay lines, for a scenario in a folder whose name has a space and a $(...):
    pasted into a shell, a line replays its run and creates nothing."""
    odd = tmp_path / "my runs $(touch pwned)"
    odd.mkdir()
    shutil.copy(root / "scenarios" / "default.toml", odd / "my default.toml")
    monkeypatch.chdir(odd)
    code, out, _ = run_cli(["verify-gains", odd / "my default.toml", "--first-failure", "--quiet"], capsys)
    lines = [line.split("replay: ", 1)[1] for line in out.splitlines() if "replay: aerialmanip-cg simulate" in line]
    assert code == 1 and lines, out
    exe = str(Path(sys.executable).parent / "aerialmanip-cg")
    command = lines[0].replace("aerialmanip-cg", exe, 1) + " --no-plots --quiet --out replayed"
    done = subprocess.run(command, shell=True, cwd=odd, capture_output=True, text=True)
    assert done.returncode == 1 and "Traceback" not in done.stderr, (command, done.stderr)  # the failure, again
    assert (odd / "replayed" / "results.npz").exists()
    assert not (odd / "pwned").exists() and not (tmp_path / "pwned").exists()
