"""The lean core: simulate, verify-gains, falsify and animate run without the campaign extra (SciPy,
pandas, pyarrow, dask, tqdm), and the commands that need it say how to install it."""

import subprocess
import sys

import pytest

# Runs the command line in a fresh interpreter in which the campaign extra cannot be imported.
BLOCKED = """
import sys
from importlib.abc import MetaPathFinder

class Blocked(MetaPathFinder):
    names = ("scipy", "pandas", "pyarrow", "dask", "distributed", "tqdm")
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in self.names:
            raise ModuleNotFoundError(f"No module named {name!r} (blocked by the test)", name=name)
        return None

sys.meta_path.insert(0, Blocked())
from aerialmanip_cg import cli
code = cli.main(sys.argv[1:])
leaked = sorted(n for n in sys.modules if n.split(".")[0] in Blocked.names)
print("LEAKED", leaked, file=sys.stderr)
raise SystemExit(code)
"""


def _lean(*args, cwd):
    run = subprocess.run([sys.executable, "-c", BLOCKED, *map(str, args)], capture_output=True, text=True, cwd=cwd)
    return run.returncode, run.stdout, run.stderr


@pytest.mark.parametrize(
    "args, code",
    [
        (["simulate", "default", "--duration", "2", "--out", "run"], 0),
        (["verify-gains", "certified", "--risk", "0.1", "--confidence", "0.99", "--budget", "64", "--quiet"], 0),
        (["falsify", "default", "--out", "cx", "--budget", "200", "--quiet"], 1),
        (["animate", "default", "--out", "a.gif", "--fps", "2", "--speed", "4"], 0),
    ],
)
def test_core_commands_run_without_the_campaign_extra(tmp_path, args, code):
    got, out, err = _lean(*args, cwd=tmp_path)
    assert got == code, err
    assert "LEAKED []" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "command",
    [
        ["campaign", "wind_and_model_error"],
        ["replay", "x", "0"],
        ["compare", "default", "certified", "--campaign", "wind_and_model_error"],
    ],
)
def test_campaign_commands_name_the_extra(tmp_path, command):
    got, _, err = _lean(*command, cwd=tmp_path)
    assert got == 2 and "pip install 'aerialmanip-cg[campaign]'" in err and "Traceback" not in err
