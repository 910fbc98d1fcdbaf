"""Output files written whole or not at all, and JSON without NaN or Infinity.

Every file goes to a temporary name in its own folder and is renamed into place, so an
interrupted writer (Ctrl-C, a full disk) leaves the complete earlier file or none.
"""

import io
import json
import math
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def regular_file(path: Path, what: str) -> Path:
    """path, if it names a regular file: ValueError names a missing one, a FIFO, a device or a
    folder (whose reading would block or make no sense) and a name with a null byte."""
    try:
        mode = os.stat(path).st_mode
    except ValueError:
        raise ValueError(f"{str(path)!r}: not a valid file name (it holds a null byte)") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror})") from None
    if not stat.S_ISREG(mode):
        kinds = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"))
        kind = next((name for test, name in kinds if test(mode)), "a special file")
        raise ValueError(f"{path}: the {what} is {kind}, not a regular file")
    return Path(path)


def atomic_write(path: Path, data: bytes) -> None:
    atomic_write_with(path, lambda f: f.write(data))


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _umask()


def atomic_write_with(path: Path, write: Callable) -> None:
    """write(file object) into a temporary file beside path, then rename it to path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        # mkstemp makes the file 0600; an output gets what open() would give it under the umask.
        os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_figure(fig: "Figure", path: Path, **savefig: Any) -> Path:
    """A matplotlib figure as a file, atomically (the format from the suffix)."""
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", **savefig)
    atomic_write(path, buf.getvalue())
    return Path(path)


def strict(value: Any) -> Any:
    """value with each non-finite float replaced by None, and a "<key>_note" beside it saying why."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            out[k] = strict(v)
            if isinstance(v, float) and not math.isfinite(v):
                out[f"{k}_note"] = f"not finite ({v}): the run diverged or the figure is undefined"
        return out
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    return value


def write_json(path: Path, value: Any) -> None:
    atomic_write(path, (json.dumps(strict(value), indent=2, allow_nan=False) + "\n").encode())
