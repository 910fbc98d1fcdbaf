"""A campaign's folder: campaign.json, runs/part-NNNNN.parquet (one per chunk), summary.json.

Every file is written under a temporary name in its folder and renamed, so a file is either
complete or absent, whatever interrupts the writer.
"""

import json
import math
import os
import tempfile
from pathlib import Path

import pandas as pd

PARTS = "runs"


def atomic_write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def strict(value):
    """value with every non-finite float replaced by None: JSON without NaN or Infinity."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    return value


def write_json(path: Path, value) -> None:
    atomic_write(path, (json.dumps(strict(value), indent=2, allow_nan=False) + "\n").encode())


def read_json(path: Path) -> dict:
    return json.loads(path.read_text())


def part_path(out: Path, chunk: int) -> Path:
    return out / PARTS / f"part-{chunk:05d}.parquet"


def write_part(out: Path, chunk: int, table: pd.DataFrame) -> None:
    path = part_path(out, chunk)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        table.to_parquet(tmp, engine="pyarrow", index=False)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def finished_chunks(out: Path) -> set[int]:
    return {int(p.stem.removeprefix("part-")) for p in (out / PARTS).glob("part-*.parquet")}


def read_parts(out: Path) -> pd.DataFrame:
    paths = sorted((out / PARTS).glob("part-*.parquet"))
    table = pd.concat([pd.read_parquet(p, engine="pyarrow") for p in paths], ignore_index=True)
    return table.sort_values("run", kind="stable").reset_index(drop=True)
