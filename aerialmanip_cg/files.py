"""Output files written whole or not at all, and JSON without NaN or Infinity.

Every file goes to a temporary name in its own folder and is renamed into place, so an
interrupted writer (Ctrl-C, a full disk) leaves the complete earlier file or none.
"""

import io
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def atomic_write(path: Path, data: bytes) -> None:
    atomic_write_with(path, lambda f: f.write(data))


def atomic_write_with(path: Path, write: Callable) -> None:
    """write(file object) into a temporary file beside path, then rename it to path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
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
