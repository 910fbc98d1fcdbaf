"""The build cache: a folder of entries, each a piece of a pair built once (aerialmanip_cg/pairs.py).

The folder is AERIALMANIP_CG_CACHE when set, else the platform's user cache folder (platformdirs).
It holds what the cache writes and nothing else: entries, ARM-CONTROLLER-PIECE-DIGEST/ with the
record pair.json, the library pair.so and its C in src/; each entry's lock, NAME.lock; builds in
progress, .build-NAME-XXXXXXXX/; and CACHEDIR.TAG, which tells backup tools what the folder is.

The cache deletes and trusts only what it wrote. An entry is loaded only when damage() finds
nothing wrong with it and its record's key is the one asked for. `clear` removes an entry only
when it is a folder (never a symbolic link) named as an entry and holding only an entry's files,
and only while holding the entry's lock, so an entry being built is left alone; it refuses a
folder that holds anything else, before it removes anything.
"""

import hashlib
import json
import os
import re
import shutil
from contextlib import contextmanager
from pathlib import Path

ENV_CACHE = "AERIALMANIP_CG_CACHE"
LIBRARY = "pair.so"
RECORD = "pair.json"
SOURCE_FOLDER = "src"
TAG = "CACHEDIR.TAG"
# https://bford.info/cachedir/: the first line is what marks the folder.
TAG_TEXT = "Signature: 8a477f597d28d172789f06886806bc55\n# the build cache of aerialmanip-cg (aerialmanip-cg cache)\n"
ENTRY = re.compile(r"^([A-Za-z][A-Za-z0-9_]{0,47})-([A-Za-z][A-Za-z0-9_]{0,47})-(core|truth)-([0-9a-f]{16})$")
BUILD = re.compile(r"^\.build-(.+)-[A-Za-z0-9_]{8}$")
RECORD_KEYS = ("key", "library_sha256", "arm", "controller", "piece", "arm_source", "controller_source")
MAX_RECORD_BYTES = 1 << 20


class CacheError(ValueError):
    """The cache folder cannot be used or cleared as asked, with the reason."""


def folder() -> Path:
    """AERIALMANIP_CG_CACHE, or the platform's user cache folder; CacheError when it is not a folder."""
    env = os.environ.get(ENV_CACHE)
    if env and not env.strip():
        raise CacheError(f"{ENV_CACHE} is blank: name a folder, or unset it for the platform's cache folder")
    if env:
        path = Path(env).expanduser().absolute()
    else:
        import platformdirs

        path = Path(platformdirs.user_cache_dir("aerialmanip-cg")) / "pairs"
    if path.exists() and not path.is_dir():
        raise CacheError(f"the build cache {path} is not a folder ({ENV_CACHE} names a file?)")
    return path


def made() -> Path:
    """The cache folder, made (with its tag) if need be; CacheError when it cannot be."""
    path = folder()
    try:
        path.mkdir(parents=True, exist_ok=True)
        tag = path / TAG
        if not tag.exists():
            tag.write_text(TAG_TEXT)
    except OSError as exc:
        raise CacheError(f"cannot use the build cache {path}: {exc.strerror}") from None
    return path


def entry_path(arm: str, controller: str, piece: str, digest: str) -> Path:
    return folder() / f"{arm}-{controller}-{piece}-{digest[:16]}"


def lock_path(entry: Path) -> Path:
    return entry.with_name(entry.name + ".lock")


@contextmanager
def locked(entry: Path, timeout: float = -1):
    """The entry's lock, held: a build writes the entry under it and clear removes it under it. When
    what runs under it fails, the lock file goes too, so a refused build leaves nothing behind."""
    from filelock import FileLock, Timeout

    path = lock_path(entry)
    try:
        lock = FileLock(str(path), timeout=timeout)
        lock.acquire()
    except Timeout:
        raise
    except OSError as exc:
        raise CacheError(f"cannot lock {path}: {exc.strerror}") from None
    try:
        yield
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    finally:
        lock.release()


def sha256(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def read_record(entry: Path) -> dict | None:
    """An entry's record when it is a regular file of JSON with every key of RECORD_KEYS as text."""
    path = entry / RECORD
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > MAX_RECORD_BYTES:
            return None
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or not all(isinstance(record.get(k), str) for k in RECORD_KEYS):
        return None
    return record


def damage(entry: Path) -> str | None:
    """Why the core would not load the entry (None when nothing is wrong with it): what is not an
    entry, a record that is missing, unreadable or not the entry's, a library that is missing, not
    a file, or not the bytes its record hashed."""
    if entry.is_symlink():
        return "a symbolic link, not an entry the cache made"
    match = ENTRY.fullmatch(entry.name)
    if not entry.is_dir() or match is None:
        return "not an entry of the cache"
    record = read_record(entry)
    if record is None:
        return f"its record {RECORD} is missing, unreadable or lacks keys"
    if (record["arm"], record["controller"], record["piece"], record["key"][:16]) != match.groups():
        return "its record is not this entry's (its key or names differ from the folder's name)"
    library = entry / LIBRARY
    if library.is_symlink() or not library.is_file():
        return f"its library {LIBRARY} is missing or not a file"
    try:
        if sha256(library) != record["library_sha256"]:
            return f"its library {LIBRARY} is not the one its record hashed (truncated or changed)"
    except OSError as exc:
        return f"its library cannot be read ({exc.strerror})"
    return None


def valid(entry: Path, digest: str) -> dict | None:
    """The entry's record when the entry is whole and its key is digest."""
    if damage(entry) is not None:
        return None
    record = read_record(entry)
    return record if record is not None and record["key"] == digest else None


def _made_by_cache(entry: Path) -> bool:
    """Whether the folder is one the cache wrote, whole or damaged: a real folder named as an entry
    (or a build) holding nothing but an entry's files."""
    if entry.is_symlink() or not entry.is_dir():
        return False
    if ENTRY.fullmatch(entry.name) is None and BUILD.fullmatch(entry.name) is None:
        return False
    for item in entry.iterdir():
        if item.is_symlink():
            return False
        if item.name in (RECORD, LIBRARY) and item.is_file():
            continue
        if item.name == SOURCE_FOLDER and item.is_dir() and not item.is_symlink():
            if all(f.is_file() and not f.is_symlink() for f in item.iterdir()):
                continue
        return False
    return True


def _size(entry: Path) -> int:
    return sum(f.stat().st_size for f in entry.rglob("*") if f.is_file() and not f.is_symlink())


def entries() -> list[tuple[Path, dict | None, int, str | None]]:
    """Every folder of the cache folder: its path, record, size in bytes (0 for what the cache did
    not make) and what damage() finds wrong (None when nothing)."""
    path = folder()
    if not path.exists():
        return []
    try:
        items = sorted(p for p in path.iterdir() if not p.name.startswith(".") and (p.is_dir() or p.is_symlink()))
    except OSError as exc:
        raise CacheError(f"cannot read the build cache {path}: {exc.strerror}") from None
    return [(p, read_record(p), _size(p) if _made_by_cache(p) else 0, damage(p)) for p in items]


def foreign(path: Path) -> list[str]:
    """What the cache folder holds that the cache did not write."""
    out = []
    for item in sorted(path.iterdir()):
        if item.is_symlink():
            out.append(f"{item.name} (a symbolic link)")
        elif item.is_dir():
            if not _made_by_cache(item):
                out.append(f"{item.name}/")
        elif not (item.name == TAG or (item.suffix == ".lock" and ENTRY.fullmatch(item.stem))):
            out.append(item.name)
    return out


def clear() -> tuple[list[str], list[str]]:
    """Remove every entry and leftover build of the cache folder, each under its entry's lock;
    returns (removed, skipped: being built). CacheError, before anything is removed, when the folder
    holds anything the cache did not write, and when a removal fails (naming what was removed)."""
    from filelock import Timeout

    path = folder()
    if not path.exists():
        return [], []
    try:
        strangers = foreign(path)
    except OSError as exc:
        raise CacheError(f"cannot read the build cache {path}: {exc.strerror}") from None
    if strangers:
        shown = ", ".join(strangers[:5]) + (f" and {len(strangers) - 5} more" if len(strangers) > 5 else "")
        raise CacheError(
            f"the build cache {path} holds what the cache did not write ({shown}); it clears only its own entries: "
            f"point {ENV_CACHE} at a folder of its own"
        )
    removed, skipped = [], []
    folders = sorted(p for p in path.iterdir() if p.is_dir())
    for item in folders:
        match = BUILD.fullmatch(item.name)
        entry = path / match.group(1) if match else item
        try:
            with locked(entry, timeout=0):
                shutil.rmtree(item)
            removed.append(item.name)
        except Timeout:
            skipped.append(item.name)
        except OSError as exc:
            done = f" (removed {len(removed)} before it)" if removed else ""
            raise CacheError(f"cannot remove {item}: {exc.strerror}{done}") from None
    for lock in sorted(path.glob("*.lock")):
        if not (path / lock.stem).exists():
            try:
                with locked(path / lock.stem, timeout=0):
                    lock.unlink(missing_ok=True)
            except Timeout:
                pass
            except OSError as exc:
                raise CacheError(f"cannot remove {lock}: {exc.strerror}") from None
    return removed, skipped
