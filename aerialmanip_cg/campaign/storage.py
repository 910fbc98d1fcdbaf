"""A campaign's folder: campaign.json, runs/part-NNNNN.parquet (one per chunk), summary.json.

Every file is written under a temporary name in its folder and renamed, so a file is either
complete or absent, whatever interrupts the writer.
"""

import fcntl
import json
import os
import re
from contextlib import contextmanager
from pathlib import Path

import pandas as pd

from aerialmanip_cg.files import atomic_write_with, regular_file, write_json

__all__ = [
    "PARTS",
    "StateError",
    "finished_chunks",
    "lock",
    "part_path",
    "read_json",
    "read_parts",
    "remove_parts",
    "write_json",
    "write_part",
]

PARTS = "runs"
_PART = re.compile(r"part-(\d{5})\.parquet")
# The key of a part's own record in its Parquet metadata: which campaign and chunk it holds.
_IDENTITY = b"aerialmanip_cg"


class StateError(ValueError):
    """A campaign folder whose files are not what this campaign wrote."""


def read_json(path: Path) -> dict:
    return json.loads(regular_file(path, "state file").read_text())


def part_path(out: Path, chunk: int) -> Path:
    return out / PARTS / f"part-{chunk:05d}.parquet"


def write_part(out: Path, chunk: int, table: pd.DataFrame, identity: dict) -> None:
    """The chunk's rows, with identity (the campaign's spec hash, the chunk and its runs) in the
    file's metadata, so that --resume can tell a part of this campaign from any other file."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow = pa.Table.from_pandas(table, preserve_index=False)
    arrow = arrow.replace_schema_metadata({**(arrow.schema.metadata or {}), _IDENTITY: json.dumps(identity)})
    atomic_write_with(part_path(out, chunk), lambda f: pq.write_table(arrow, f))


def _parts_folder(out: Path) -> Path:
    folder = out / PARTS
    if folder.is_symlink():
        raise StateError(f"{folder} is a symbolic link: the campaign writes its parts only inside {out}")
    return folder


def finished_chunks(out: Path, identity_of) -> set[int]:
    """The chunks whose parts are there and are this campaign's: identity_of(chunk) is the identity
    a part of that chunk must carry. Anything else in runs/ is refused by name."""
    import pyarrow.parquet as pq

    done = set()
    folder = _parts_folder(out)
    for path in sorted(folder.glob("part-*.parquet")) if folder.is_dir() else ():
        m = _PART.fullmatch(path.name)
        if m is None:
            raise StateError(f"{path}: not a part this campaign writes (part-NNNNN.parquet)")
        chunk = int(m[1])
        try:
            meta = pq.read_schema(regular_file(path, "part")).metadata or {}
            identity = json.loads(meta.get(_IDENTITY, b"null"))
        except (OSError, ValueError) as exc:
            raise StateError(f"{path}: not a readable part ({exc})") from None
        if identity != identity_of(chunk):
            raise StateError(f"{path}: this part was not written by this campaign (other runs, chunks or spec)")
        done.add(chunk)
    return done


def remove_parts(out: Path) -> None:
    """Delete the parts an earlier campaign wrote (part-NNNNN.parquet), and nothing else."""
    folder = _parts_folder(out)
    if folder.is_dir():
        for path in folder.iterdir():
            if _PART.fullmatch(path.name) and path.is_file():
                path.unlink()


@contextmanager
def lock(out: Path):
    """Hold out/.lock for the campaign's life: a second campaign into the same folder is refused."""
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise StateError(f"{out}: another campaign is writing there; wait for it or choose another --out") from None
        yield
    finally:
        os.close(fd)


def read_parts(out: Path) -> pd.DataFrame:
    paths = sorted((out / PARTS).glob("part-*.parquet"))
    table = pd.concat([pd.read_parquet(p, engine="pyarrow") for p in paths], ignore_index=True)
    return table.sort_values("run", kind="stable").reset_index(drop=True)
