"""A campaign's folder: campaign.json, runs/part-NNNNN.parquet (one per chunk), summary.json.

Every file is written under a temporary name in its folder and renamed, so a file is either
complete or absent, whatever interrupts the writer.
"""

import json
from pathlib import Path

import pandas as pd

from aerialmanip_cg.files import atomic_write_with, write_json

__all__ = ["PARTS", "finished_chunks", "part_path", "read_json", "read_parts", "write_json", "write_part"]

PARTS = "runs"


def read_json(path: Path) -> dict:
    return json.loads(path.read_text())


def part_path(out: Path, chunk: int) -> Path:
    return out / PARTS / f"part-{chunk:05d}.parquet"


def write_part(out: Path, chunk: int, table: pd.DataFrame) -> None:
    atomic_write_with(part_path(out, chunk), lambda f: table.to_parquet(f, engine="pyarrow", index=False))


def finished_chunks(out: Path) -> set[int]:
    return {int(p.stem.removeprefix("part-")) for p in (out / PARTS).glob("part-*.parquet")}


def read_parts(out: Path) -> pd.DataFrame:
    paths = sorted((out / PARTS).glob("part-*.parquet"))
    table = pd.concat([pd.read_parquet(p, engine="pyarrow") for p in paths], ignore_index=True)
    return table.sort_values("run", kind="stable").reset_index(drop=True)
