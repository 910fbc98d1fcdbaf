import signal
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))  # derive/ is not installed: it is the build-time source

import aerialmanip_cg as am  # noqa: E402

# The tests that press Ctrl-C on a child process need the child to take SIGINT. A suite started
# with SIGINT ignored (a background job of a non-interactive shell, nohup) would pass SIG_IGN on
# to every child, whose Python then ignores it too; a handled signal is reset to its default in a
# child, so handling it here gives every child Python's own handler.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


# The files that build pairs or fly long campaigns, longest first. The suite runs a file to a
# worker (pyproject.toml): started first, they end before the short files do, not after.
LONGEST_FIRST = (
    "test_real_urdfs.py", "test_user_files.py", "test_pairs.py", "test_risk.py", "test_firmware.py", "test_pil.py",
    "test_lanes.py", "test_codegen.py", "test_urdf_arms.py", "test_extending.py", "test_campaign.py",
    "test_margins.py", "test_gain_conditions.py",
)  # fmt: skip


def pytest_collection_modifyitems(items) -> None:
    """The longest files first (LONGEST_FIRST), each file's tests in their own order."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


def run_cli(args, capsys) -> tuple[int, str, str]:
    """The command line in this process, as a user types it: (exit status, stdout, stderr)."""
    from aerialmanip_cg import cli

    try:
        code = cli.main([str(a) for a in args])
    except SystemExit as exc:  # --help, --version
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def paper():
    return am.load_scenario(ROOT / "scenarios" / "paper.toml")


@pytest.fixture(scope="session")
def default():
    return am.load_scenario(ROOT / "scenarios" / "default.toml")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def derived_model():
    """The SymPy derivation (about 8 s), shared by the tests that need the symbolic side."""
    from derive.dynamics import derive_model

    return derive_model()


_FIRMWARE_REPORT: dict[str, str] = {}


@pytest.fixture(scope="session")
def firmware_report():
    """Figures the firmware tests measure; printed at the end of the run."""
    return _FIRMWARE_REPORT


def pytest_terminal_summary(terminalreporter):
    if _FIRMWARE_REPORT:
        terminalreporter.section("firmware figures")
        for key, value in _FIRMWARE_REPORT.items():
            terminalreporter.write_line(f"{key}: {value}")
