"""Your own arm and controller: a pair built once into the build cache and loaded at run time.

A scenario's `arm` is a shipped arm's name, an arm file (.toml, the format of arms/*.toml) or a
URDF (.urdf); its `controller` is a shipped controller's name or a module (.py) that defines
CONTROLLER. Paths are relative to the scenario file. A pair (arm, controller) that the compiled
core does not hold is generated from derive/ (the `codegen` extra) and compiled into a shared
library in the cache folder the first time it is used, then loaded into the core, which serves it
like a compiled pair: simulate, the lane core, campaigns, verdicts, compare, animate.

A cache entry is keyed by the SHA-256 of everything its C depends on (KEY_PARTS): the toolkit's
version and derive/ sources, the types the core and a library share, the pinned CasADi and SymPy,
the compiler and its flags, and the text of the arm and controller files. An entry is loaded only
when its key and the library's own SHA-256, both recorded beside it, match; anything else is
rebuilt. Builds take a lock per entry and move the finished entry into place in one rename, so
two processes build a pair once and an interrupted build leaves nothing behind.

A controller module is Python that this toolkit imports to build the pair: run only modules you
trust, as with any Python you import.
"""

import functools
import hashlib
import importlib.metadata
import importlib.util
import json
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from aerialmanip_cg import _core, cache, core

SUFFIXES = {"arm": (".toml", ".urdf"), "controller": (".py",)}
# Names become C strings and file names: what the shipped ones use.
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,47}$")
MAX_SOURCE_BYTES = 1 << 20
# Flags of every translation unit of a pair library: those setup.py compiles the core with (-O1:
# the straight-line model compiles a third faster than at -O2 and runs as fast), position-
# independent, every symbol hidden but the export. C99 with GNU's dialect, which reads no
# trigraphs: a user's text reaches the C escaped (derive.c_emitter.c_text), and a trigraph that ever
# slipped through is an error, not a backslash. GNU's dialect would also fuse a * b + c into one
# FMA where the lane units' target has it; -ffp-contract=off keeps ISO C's rounding, so a pair from
# the cache computes bitwise what the compiled pairs do.
FLAGS = (
    "-O1", "-std=gnu99", "-Werror=trigraphs", "-ffp-contract=off", "-fno-math-errno", "-fPIC", "-fvisibility=hidden"
)  # fmt: skip
# The lane units: what aerialmanip_cg/_native/lanes_<isa>.c set (tests/test_pairs.py holds the two equal).
LANE_ISAS = {
    "avx512": ('#pragma GCC optimize("O3", "no-trapping-math")', '#pragma GCC target("avx512f,avx512dq")', 8),
    "avx2": ('#pragma GCC optimize("O3", "no-trapping-math")', '#pragma GCC target("avx2,fma")', 4),
}


class PairError(ValueError):
    """An arm or controller that cannot be built or loaded, with the file and the reason."""


# The keys of a scenario's arm table: the URDF and how its chain is read (derive/urdf_import.py).
ARM_TABLE = {"urdf": "the URDF file", "base": "the link the arm is mounted on", "tip": "the end-effector's link",
             "tip_offset": "the end-effector in the tip link's frame (m)",
             "active": "the three joints the controller drives", "hold": "every other joint's angle (rad)"}  # fmt: skip


@dataclass(frozen=True)
class Source:
    """One side of a pair: a shipped arm or controller (path None), or a user's file and its text;
    for a URDF arm given as a table, how its chain is read (options: ARM_TABLE's keys but urdf)."""

    kind: str
    name: str
    path: Path | None = None
    text: str = ""
    options: tuple[tuple[str, object], ...] = ()

    @property
    def shipped(self) -> bool:
        return self.path is None

    @property
    def label(self) -> str:
        return self.name if self.shipped else str(self.path)

    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()


# --- the sources a scenario names ----------------------------------------------------------------


def is_path(kind: str, value: str) -> bool:
    """Whether a scenario's value names a file (by its suffix or a folder in it), not a shipped name."""
    return value.endswith(SUFFIXES[kind]) or "/" in value or os.sep in value


def source(kind: str, value, base: Path) -> Source:
    """The arm or controller a scenario names: a shipped name, a file relative to base, or for an
    arm a table (ARM_TABLE) that names a URDF and how to read its chain."""
    if kind == "arm" and isinstance(value, dict):
        return _arm_table(value, base)
    if not isinstance(value, str) or not is_path(kind, value):
        compiled = list(dict.fromkeys(pair[kind == "controller"] for pair in core.COMPILED_PAIRS))
        if value not in compiled:
            files = " or ".join(SUFFIXES[kind])
            raise PairError(f"'{kind}' must be one of {compiled} or a path to a {files} file, got {value!r}")
        return Source(kind, value)
    try:
        path = (base / value).resolve()
    except (RuntimeError, OSError):  # Python 3.11 raises RuntimeError on a loop of symbolic links
        raise PairError(f"{base / value}: a loop of symbolic links, not {_a(kind)} file") from None
    if path.suffix not in SUFFIXES[kind]:
        raise PairError(f"{path}: {_a(kind)} file ends with {' or '.join(SUFFIXES[kind])}")
    try:
        if not path.is_file():
            raise PairError(f"{path}: no such {kind} file (paths are relative to the scenario file)")
        if path.stat().st_size > MAX_SOURCE_BYTES:
            raise PairError(f"{path}: larger than {MAX_SOURCE_BYTES // 1024} KiB; {_a(kind)} file is a few kB")
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise PairError(f"{path}: not UTF-8 text") from None
    except OSError as exc:
        raise PairError(f"{path}: cannot read the {kind} file ({exc.strerror})") from None
    name = urdf_name(path.stem) if path.suffix == ".urdf" else path.stem
    if not NAME.fullmatch(name):
        raise PairError(f"{path}: the file's name '{name}' names the {kind}: a letter, then letters, digits or '_'")
    if name in {pair[kind == "controller"] for pair in core.COMPILED_PAIRS}:
        raise PairError(f"{path}: '{name}' is a shipped {kind}'s name; give the file another name")
    return Source(kind, name, path, text)


def urdf_name(stem: str) -> str:
    """The arm's name for a URDF's file stem: exporters name files freely ("Arm.SLDASM", "my-robot"),
    and the name is an identifier of the generated C, so every other character becomes '_' (and
    'urdf_' leads a stem that does not start with a letter)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", stem)
    return (name if re.match(r"[A-Za-z]", name) else f"urdf_{name}")[:48]


def _arm_table(table: dict, base: Path) -> Source:
    """arm = { urdf = "robot.urdf", base = "LINK", tip = "LINK", tip_offset = [x, y, z],
    active = ["J1", "J2", "J3"], hold = { J4 = 0.0 } }, checked as far as the table alone tells
    (the URDF's chain checks the rest when the pair is built)."""
    unknown = sorted(set(table) - set(ARM_TABLE))
    if unknown or "urdf" not in table:
        keys = ", ".join(f"{k} ({v})" for k, v in ARM_TABLE.items())
        raise PairError(f"the arm table needs 'urdf' and takes {keys}; got {sorted(table)}")
    if not isinstance(table["urdf"], str) or not table["urdf"].endswith(".urdf"):
        raise PairError(f"the arm table's 'urdf' must be the path of a .urdf file, got {table['urdf']!r}")
    options = []
    for key in ("base", "tip"):
        if key in table:
            if not isinstance(table[key], str) or not table[key]:
                raise PairError(f"the arm table's '{key}' must name a link of the URDF, got {table[key]!r}")
            options.append((key, table[key]))
    if "tip_offset" in table:
        offset = table["tip_offset"]
        if (
            not isinstance(offset, list)
            or len(offset) != 3
            or any(isinstance(c, bool) or not isinstance(c, int | float) or not math.isfinite(c) for c in offset)
        ):
            raise PairError(f"the arm table's 'tip_offset' must be 3 finite numbers (m), got {offset!r}")
        options.append(("tip_offset", tuple(float(c) for c in offset)))
    if "active" in table:
        active = table["active"]
        if not isinstance(active, list) or len(active) != 3 or not all(isinstance(j, str) and j for j in active):
            raise PairError(f"the arm table's 'active' must name three joints of the URDF, got {active!r}")
        options.append(("active", tuple(active)))
    if "hold" in table:
        hold = table["hold"]
        if not isinstance(hold, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in hold.values()
        ):
            raise PairError(f"the arm table's 'hold' must give joints finite angles (rad), got {hold!r}")
        options.append(("hold", tuple(sorted((str(k), float(v)) for k, v in hold.items()))))
    file = source("arm", table["urdf"], base)
    return Source(file.kind, file.name, file.path, file.text, tuple(options))


def _a(kind: str) -> str:
    return "an arm" if kind == "arm" else "a controller"


# --- the key -----------------------------------------------------------------------------------


@functools.cache
def _derive_digest() -> str:
    """SHA-256 of derive/'s sources, which write every pair's C."""
    import derive

    root = Path(derive.__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def pins() -> dict[str, str]:
    """The versions of the codegen extra the package pins exactly (pyproject.toml): the C depends on them."""
    from packaging.requirements import Requirement

    out = {}
    for text in importlib.metadata.requires("aerialmanip-cg") or ():
        req = Requirement(text)
        pinned = [s.version for s in req.specifier if s.operator == "=="]
        if req.marker is not None and req.marker.evaluate({"extra": "codegen"}) and pinned:
            out[req.name.lower()] = pinned[0]
    return out


@functools.cache
def compiler() -> tuple[str, ...]:
    """The C compiler the core was built with (sysconfig's CC), as argv."""
    return tuple(shlex.split(sysconfig.get_config_var("CC") or "cc"))


@functools.cache
def compiler_identity() -> str:
    """The compiler's first line of --version; PairError when there is none."""
    cc = compiler()
    try:
        out = subprocess.run([*cc, "--version"], capture_output=True, text=True, check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        raise PairError(
            f"building a pair needs a C compiler ({cc[0]} is not there): install one (Debian: apt-get install gcc)"
        ) from None
    return out.splitlines()[0] if out else cc[0]


def key(arm: Source, controller: Source, piece: str = "core") -> str:
    """The cache key of a piece of a pair: SHA-256 of key_parts."""
    digest = hashlib.sha256()
    for part in key_parts(arm, controller, piece).values():
        digest.update(part.encode() + b"\0")
    return digest.hexdigest()


def key_parts(arm: Source, controller: Source, piece: str = "core") -> dict[str, str]:
    """Everything a piece of a pair's library depends on, by name."""
    shipped_arm = json.dumps(core.ARMS.get(arm.name), sort_keys=True) if arm.shipped else ""
    return {
        "toolkit": importlib.metadata.version("aerialmanip-cg"),
        "derive": _derive_digest(),
        "abi": _core.pair_abi(),
        "pins": json.dumps(pins(), sort_keys=True),
        "compiler": compiler_identity(),
        "flags": " ".join(FLAGS) + (" lanes" if _core.lane_build() else ""),
        "arm": f"{arm.kind}:{arm.name}:{arm.path.suffix if arm.path else ''}:{arm.text}{shipped_arm}"
        + (json.dumps(arm.options) if arm.options else ""),
        "controller": f"{controller.name}:{controller.text}",
        "piece": piece,
    }


# --- building -----------------------------------------------------------------------------------


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def label_with_hash(s: Source) -> str:
    """How a generated file's header names one of its sources."""
    return f"{s.path.name} (sha256 {s.sha256()})" if not s.shipped else f"{s.kind} '{s.name}' (shipped)"


def require_codegen():
    """derive.codegen, with the pinned CasADi and SymPy; PairError naming the pip command otherwise."""
    try:
        import casadi
        import sympy

        from derive import codegen
    except ImportError as exc:
        raise PairError(
            f"building a pair needs the codegen extra ({exc.name} is missing): pip install 'aerialmanip-cg[codegen]'"
        ) from None
    have = {"casadi": casadi.__version__, "sympy": sympy.__version__}
    wrong = {n: v for n, v in have.items() if n in pins() and pins()[n] != v}
    if wrong:
        detail = ", ".join(f"{n} {v} (pinned {pins()[n]})" for n, v in wrong.items())
        raise PairError(
            f"building a pair needs the pinned codegen extra, found {detail}: pip install 'aerialmanip-cg[codegen]'"
        )
    return codegen


def arm_description(arm: Source):
    """The derive.arms.ArmDescription of the arm, and what a URDF describes of the plant (None for
    an arm file): p_b and l (m), and the links' inertials or None (derive.urdf_import.described).
    A user's file is read where the pair is generated (aerialmanip_cg/generation.py)."""
    from derive import arms

    if arm.shipped:
        a = core.ARMS[arm.name]
        description = arms.ArmDescription(
            arm.name, a["description"], tuple(a["axes"]), tuple(a["directions"]), tuple(a["lengths"]), tuple(a["seed"])
        )
        return description, None
    if arm.path.suffix == ".toml":
        try:
            return arms.parse(arm.name, tomllib.loads(arm.text), str(arm.path)), None
        except tomllib.TOMLDecodeError as exc:
            raise PairError(f"{arm.path}: not valid TOML ({exc})") from None
        except RecursionError:
            raise PairError(f"{arm.path}: nested too deeply for an arm file") from None
        except arms.ArmError as exc:
            raise PairError(str(exc)) from None
    from derive import urdf_import

    with tempfile.TemporaryDirectory() as tmp:
        copy = _copy(arm, Path(tmp))
        try:
            return urdf_import.described(copy, arm.name, **chain_options(arm))
        except arms.ArmError as exc:
            raise PairError(str(exc).replace(str(copy), str(arm.path))) from None


def chain_options(arm: Source) -> dict:
    """The keyword arguments of derive.urdf_import.described that the arm's table gives."""
    options = dict(arm.options)
    if "hold" in options:
        options["hold"] = dict(options["hold"])
    return options


def _copy(s: Source, folder: Path) -> Path:
    """The source's text as a file of its name in folder: a build reads the text its key was made
    of, not the file, which may have changed since or, on a cluster's worker, not exist."""
    path = folder / s.path.name
    path.write_text(s.text, encoding="utf-8")
    return path


def controller_of(controller: Source):
    """The derive.controllers.Controller: a shipped one, or the CONTROLLER of the user's module,
    imported where the pair is generated: in its child process (aerialmanip_cg/generation.py)."""
    from derive import controllers

    if controller.shipped:
        return controllers.load(controller.name)
    where = str(controller.path)
    with tempfile.TemporaryDirectory() as tmp:
        copy = _copy(controller, Path(tmp))
        spec = importlib.util.spec_from_file_location(f"aerialmanip_cg_controller_{controller.name}", copy)
        module = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(module)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 - the user's module may raise anything; name it
            raise PairError(f"{where}: importing the controller module raised {type(exc).__name__}: {exc}") from None
    if not hasattr(module, "CONTROLLER"):
        raise PairError(f"{where}: defines no CONTROLLER (an aerialmanip_cg.controllers.Controller)")
    try:
        return controllers.check(module.CONTROLLER, controller.name, where)
    except ValueError as exc:
        raise PairError(str(exc)) from None


def _compile(src: Path, out: Path, jobs: int) -> None:
    """Every translation unit of src, one compiler per core (the largest first), linked into out."""
    cc = compiler()
    units = [(p, FLAGS) for p in sorted(src.glob("amcg_pair_model*.c"))]
    lanes = _core.lane_build() and (src / "amcg_pair_lanes.c").exists()  # the core piece's only
    units.append((src / "amcg_pair_export.c", FLAGS + (("-DAMCG_LANE_BUILD",) if lanes else ())))
    if lanes:
        for isa, (optimize, target, width) in LANE_ISAS.items():
            unit = src / f"amcg_pair_lanes_{isa}.c"
            unit.write_text(
                f"{optimize}\n{target}\n#define AMCG_LANES {width}\n#define AMCG_LANE_ISA(name) name##_{isa}\n"
                '#include "amcg_pair_lanes.c"\n'
            )
            units.append((unit, FLAGS + ("-fopenmp-simd",)))
    units.sort(key=lambda u: -u[0].stat().st_size)

    def one(unit):
        path, flags = unit
        obj = path.with_suffix(".o")
        done = subprocess.run(
            [*cc, *flags, "-I", str(src), "-c", str(path), "-o", str(obj)], capture_output=True, text=True
        )
        if done.returncode:
            raise PairError(f"compiling {path.name} failed: {done.stderr.strip()[-2000:]}")
        return obj

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        objects = list(pool.map(one, units))
    libraries = ["-lmvec", "-lm"] if lanes else ["-lm"]
    done = subprocess.run(
        [*cc, "-shared", *map(str, objects), *libraries, "-o", str(out)], capture_output=True, text=True
    )
    if done.returncode:
        raise PairError(f"linking {out.name} failed: {done.stderr.strip()[-2000:]}")
    for obj in objects:  # the entry keeps the C, to read, not the objects
        obj.unlink()


def _jobs() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def build(arm: Source, controller: Source, piece: str, digest: str, entry: Path) -> dict:
    """Generate (in a child process: aerialmanip_cg/generation.py) and compile a piece of the pair
    (derive/layout.py's PIECES) into a new entry; returns its record. The entry appears whole (one
    rename of a finished folder) or not at all."""
    from aerialmanip_cg import generation

    require_codegen()
    compiler_identity()
    start = time.perf_counter()
    jobs = _jobs()
    what = "the truth plant of " if piece == "truth" else ""
    announce = f"building {what}arm '{arm.name}' x controller '{controller.name}' (first use; cached in {entry})"
    tmp = Path(tempfile.mkdtemp(prefix=f".build-{entry.name}-", dir=cache.made()))
    try:
        src = tmp / cache.SOURCE_FOLDER
        sources = (label_with_hash(arm), label_with_hash(controller))
        reply = generation.generate(
            "pair", arm, controller, src, announce, piece=piece, jobs=jobs, sources=sources, known=_read(arm)
        )  # fmt: skip
        generated = time.perf_counter() - start
        _say(f"  generated in {generated:.1f} s; compiling on {jobs} core{'s' if jobs > 1 else ''}")
        _compile(src, tmp / cache.LIBRARY, jobs)
        record = {
            "key": digest,
            "library_sha256": cache.sha256(tmp / cache.LIBRARY),
            "arm": arm.name,
            "controller": controller.name,
            "piece": piece,
            "arm_source": arm.label,
            "controller_source": controller.label,
            "described": reply["described"],
            "arm_description": reply["description"],
            "parts": key_parts(arm, controller, piece) | {"arm": arm.sha256(), "controller": controller.sha256()},
            "seconds": {"generate": round(generated, 2), "total": round(time.perf_counter() - start, 2)},
        }
        (tmp / cache.RECORD).write_text(json.dumps(record, indent=1) + "\n")
        if entry.exists() or entry.is_symlink():
            # A damaged entry of this key: removed only when the cache made it.
            if not cache._made_by_cache(entry):
                raise PairError(f"{entry}: in the place of this pair's entry, and not one the cache made: remove it")
            shutil.rmtree(entry)
        os.replace(tmp, entry)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _say(f"  built in {time.perf_counter() - start:.1f} s")
    return record


def _read(arm: Source) -> dict | None:
    """How a served piece's build read this arm's file (its description and what it describes),
    for the next piece's: reading a URDF imports yourdfpy and trimesh, a second or two a child."""
    for served in SERVED.values():
        if served.arm == arm and served.record.get("arm_description"):
            return {"description": served.record["arm_description"], "described": served.record.get("described")}
    return None


def get(arm: Source, controller: Source, piece: str = "core") -> tuple[Path, dict]:
    """The entry of a piece of the pair, built under the entry's lock when it is missing or damaged."""
    digest = key(arm, controller, piece)
    entry = cache.entry_path(arm.name, controller.name, piece, digest)
    record = cache.valid(entry, digest)
    if record is not None:
        return entry, record
    cache.made()
    with cache.locked(entry):
        record = cache.valid(entry, digest)  # another process may have built it while this one waited
        if record is None:
            if entry.exists():
                _say(f"rebuilding {entry}: {cache.damage(entry) or 'its key is not this build'}")
            record = build(arm, controller, piece, digest, entry)
    return entry, record


# --- serving --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Served:
    """A loaded piece of a pair: its sources, key and cache record."""

    arm: Source
    controller: Source
    piece: str
    key: str
    entry: Path
    record: dict


# The pieces this process loaded, by (arm, controller, piece); the sources of user arms and
# controllers by name.
SERVED: dict[tuple[str, str, str], Served] = {}
_SOURCES: dict[tuple[str, str], Source] = {}


def _claim(s: Source) -> None:
    """Refuse a second, different file under a name this process already serves."""
    known = _SOURCES.get((s.kind, s.name))
    if known is not None and known != s:
        raise PairError(
            f"{s.path}: {s.kind} '{s.name}' is already loaded from {known.path} in this process; "
            "give different files different names"
        )


def serve(arm: Source, controller: Source, piece: str = "core") -> tuple[str, str]:
    """Make a piece of the pair servable by the core (built and loaded once per process); returns
    the pair's names. The truth piece is served on the first call of one of its functions
    (core.ON_MISSING)."""
    pair = (arm.name, controller.name)
    served = SERVED.get((*pair, piece))
    if (arm.shipped and controller.shipped and pair in core.COMPILED_PAIRS) or (
        served is not None and served.arm == arm and served.controller == controller
    ):
        return pair
    _claim(arm)
    _claim(controller)
    entry, record = get(arm, controller, piece)
    try:
        arm_info, controller_info = _core.load_pair(str(entry / cache.LIBRARY))
    except (OSError, ValueError) as exc:
        raise PairError(f"{entry}: {exc}") from None
    core.register(arm_info, controller_info)
    for s in (arm, controller):
        if not s.shipped:
            _SOURCES[(s.kind, s.name)] = s
    SERVED[(*pair, piece)] = Served(arm, controller, piece, record["key"], entry, record)
    return pair


def _serve_truth(name: str, arm: str, controller: str) -> None:
    """core.ON_MISSING: a cached pair's truth plant function, not served yet, is served with its piece."""
    from derive.layout import piece_of

    served = (arm, controller, "core") in SERVED and (arm, controller, "truth") not in SERVED
    if served and piece_of(name) == "truth":
        serve(*sources_of(arm, controller), "truth")


core.ON_MISSING.append(_serve_truth)


def resolve(arm_value, controller_value, base: Path) -> tuple[str, str]:
    """The (arm, controller) names of a scenario's values, its pair served."""
    return serve(source("arm", arm_value, base), source("controller", controller_value, base))


def sources_of(arm: str, controller: str) -> tuple[Source, Source]:
    """The sources of a pair the core serves, by its names."""
    return (
        _SOURCES.get(("arm", arm), Source("arm", arm)),
        _SOURCES.get(("controller", controller), Source("controller", controller)),
    )


def reference(kind: str, name: str) -> str | dict:
    """What a scenario file says for this arm or controller: its name, its file's absolute path,
    or for a URDF arm read with options, the table (ARM_TABLE)."""
    s = _SOURCES.get((kind, name))
    if s is None:
        return name
    if s.options:
        table = {"urdf": str(s.path)}
        for k, v in chain_options(s).items():
            table[k] = list(v) if isinstance(v, tuple) else v
        return table
    return str(s.path)


def described(arm: str) -> tuple[dict, str] | None:
    """What a URDF arm's file describes of the plant, as its build read it (p_b, l, links), and the
    file; None for any other arm. A scenario takes these values from it (scenario.py)."""
    for served in SERVED.values():
        if served.arm.name == arm and served.record.get("described"):
            return served.record["described"], served.arm.label
    return None


def check_served(specs: list[tuple[Source, Source, str, str]]) -> None:
    """On a campaign worker: serve the pieces the client serves, from their sources, and refuse any
    whose key differs here (another toolkit, compiler or CasADi), as workers check the core's hash."""
    for arm, controller, piece, digest in specs:
        mine = key(arm, controller, piece)
        if mine != digest:
            raise PairError(
                f"this worker would build arm '{arm.name}' x controller '{controller.name}' from other inputs "
                f"(key {mine[:12]}, the client's {digest[:12]}): install the same toolkit, extras and compiler "
                "everywhere"
            )
        serve(arm, controller, piece)


def served_specs() -> list[tuple[Source, Source, str, str]]:
    """The sources, pieces and keys of everything this process loaded, for check_served on workers."""
    return [(s.arm, s.controller, s.piece, s.key) for s in SERVED.values()]
