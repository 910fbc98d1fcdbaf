"""The scenarios and campaigns that ship with the package, by name.

A wheel carries them under aerialmanip_cg/data/ (setup.py copies scenarios/ and campaigns/
there, keeping their relative layout); a source checkout reads them in place.
"""

import tomllib
from pathlib import Path

KINDS = ("scenarios", "campaigns")


def data_dir(kind: str) -> Path:
    packaged = Path(__file__).resolve().parent / "data" / kind
    return packaged if packaged.is_dir() else Path(__file__).resolve().parent.parent / kind


def builtin(kind: str) -> dict[str, Path]:
    """name -> file of every shipped scenario or campaign."""
    folder = data_dir(kind)
    return {p.stem: p for p in sorted(folder.glob("*.toml"))} if folder.is_dir() else {}


def resolve(name_or_path: str | Path, kind: str) -> Path:
    """A file path as given, or the shipped file of that name when no such file exists; a name that
    is neither raises ScenarioError naming the nearest shipped names."""
    import difflib

    from aerialmanip_cg.scenario import ScenarioError

    path = Path(name_or_path)
    if path.exists() or path.suffix == ".toml" or len(path.parts) > 1:
        return path
    shipped = builtin(kind)
    if str(name_or_path) in shipped:
        return shipped[str(name_or_path)]
    near = difflib.get_close_matches(str(name_or_path), list(shipped), n=3, cutoff=0.6)
    hint = f"did you mean {' or '.join(repr(n) for n in near)}?" if near else f"shipped: {', '.join(shipped)}"
    raise ScenarioError(f"{name_or_path!r} is neither a file nor a shipped {kind[:-1]} ({hint})")


def describe(kind: str) -> list[tuple[str, str, Path]]:
    """(name, first line of its description or comment, path) of every shipped file."""
    out = []
    for name, path in builtin(kind).items():
        text = path.read_text()
        try:
            summary = tomllib.loads(text).get("description", "")
        except tomllib.TOMLDecodeError:
            summary = ""
        if not summary:
            summary = next((line.lstrip("# ").strip() for line in text.splitlines() if line.startswith("#")), "")
        out.append((name, summary, path))
    return out
