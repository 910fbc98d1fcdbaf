"""The compiled core: function lookup, parameter vectors, batched calls.

Parameter vectors are assembled by name from the layouts the generated C exports, so the
Python side cannot drift from the generated order.
"""

import struct
from collections.abc import Mapping, Sequence

import numpy as np

from aerialmanip_cg import _core

# Every (arm, controller) pair's functions by "arm/controller/name" (amcg_registry.h), numbered as
# _core.call takes them. An arm's own functions (no controller in them) are its first pair's.
FUNCTIONS: dict[str, tuple[int, tuple, tuple]] = {}
# Each arm's own functions (plant_rhs, arm, drawing, ...) by (arm, name): the first pair of the arm
# that holds them (a pair from the build cache holds its arm's).
ARM_FUNCTIONS: dict[tuple[str, str], str] = {}


def _index_functions() -> None:
    """FUNCTIONS and ARM_FUNCTIONS from the functions the core serves (numbers already given out
    stay valid: a loaded pair's come after)."""
    FUNCTIONS.update({name: (i, ins, outs) for i, (name, ins, outs) in enumerate(_core.functions())})
    for name in FUNCTIONS:
        arm, _, function_name = name.split("/")
        ARM_FUNCTIONS.setdefault((arm, function_name), name)


_index_functions()
# The (arm, controller) pairs compiled into the package, in the core's order (the build cache's
# pairs join FUNCTIONS later, not this).
COMPILED_PAIRS: tuple[tuple[str, str], ...] = tuple(dict.fromkeys(tuple(n.split("/")[:2]) for n in FUNCTIONS))
# The arms and controllers the core serves, by name: the arms' descriptions (derive/arms.py), the
# controllers' gains and states (derive/controllers/). The first of each is every scenario's default.
ARMS: dict[str, dict] = {a["name"]: a for a in _core.arms()}
CONTROLLERS: dict[str, dict] = {c["name"]: c for c in _core.controllers()}
DEFAULT_ARM = next(iter(ARMS))
DEFAULT_CONTROLLER = next(iter(CONTROLLERS))
LAYOUTS: dict[str, tuple[str, ...]] = _core.layouts()
# The closed-loop parameter vector by dotted name, "block.entry", in the generated order, but for
# the gains, which close it and are each controller's (closed_loop_names).
CLOSED_LOOP_PARAMS = tuple(tuple(name.split(".", 1)) for name in LAYOUTS["closed_loop_params"])


# Called with (name, arm, controller) when a function of that pair is asked for and not served:
# aerialmanip_cg/pairs.py serves a cached pair's truth plant there, on its first use.
ON_MISSING: list = []


def function(name: str, arm: str = DEFAULT_ARM, controller: str = DEFAULT_CONTROLLER) -> tuple[int, tuple, tuple]:
    """FUNCTIONS' entry (index, input sizes, output sizes) of the pair's function `name`."""
    key = qualified(name, arm, controller)
    if key not in FUNCTIONS:
        for hook in ON_MISSING:
            hook(name, arm, controller)
        key = qualified(name, arm, controller)
    return FUNCTIONS[key]


def register(arm: dict, controller: dict) -> None:
    """Serve a pair the core has just loaded (aerialmanip_cg/pairs.py): its functions join FUNCTIONS
    (the numbers given out stay valid), its arm and controller ARMS and CONTROLLERS."""
    _index_functions()
    ARMS.setdefault(arm["name"], arm)
    CONTROLLERS.setdefault(controller["name"], controller)


def gain_names(controller: str = DEFAULT_CONTROLLER) -> tuple[str, ...]:
    """The controller's gains, in its order."""
    return tuple(g["name"] for g in CONTROLLERS[controller]["gains"])


def controller_states(controller: str = DEFAULT_CONTROLLER) -> tuple[str, ...]:
    """The names of the controller's own states, in the order they follow the plant's."""
    return tuple(st["name"] for st in CONTROLLERS[controller]["states"])


def closed_loop_names(controller: str = DEFAULT_CONTROLLER) -> tuple[tuple[str, str], ...]:
    """The controller's closed-loop parameter vector, (block, entry) in order."""
    return CLOSED_LOOP_PARAMS + tuple(("gains", n) for n in gain_names(controller))


def index(block: str, name: str) -> int:
    """Position of an entry in a generated layout."""
    return LAYOUTS[block].index(name)


def pack(block: str, values: Mapping[str, float], names: Sequence[str] | None = None) -> np.ndarray:
    """A parameter vector of the generated layout `block` (or of these names), from values by name."""
    names = LAYOUTS[block] if names is None else names
    missing = set(names) - set(values)
    if missing:
        raise KeyError(f"{block}: no value for {sorted(missing)}")
    return np.array([values[n] for n in names], dtype=np.float64)


def cached_pack(obj, block: str) -> np.ndarray:
    """pack(block, obj.values()), computed once per immutable object and kept on it; the gains
    in their controller's order (obj.values()'s)."""
    key = f"_packed_{block}"
    cached = obj.__dict__.get(key)
    if cached is None:
        values = obj.values()
        cached = pack(block, values, tuple(values) if block == "gains" else None)
        cached.flags.writeable = False
        object.__setattr__(obj, key, cached)
    return cached


def as_rows(name: str, value, size: int, layout: str) -> np.ndarray:
    """value as a C-contiguous (n, size) float64 array; ValueError naming the layout otherwise."""
    if np.iscomplexobj(value):
        raise ValueError(f"{name} must be real with layout {layout}, got complex values")
    try:
        a = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric with layout {layout}, got {type(value).__name__}") from None
    if a.ndim == 1 and a.shape[0] == size:
        return a.reshape(1, size)
    if a.ndim == 2 and a.shape[1] == size:
        return a
    raise ValueError(f"{name} must have shape ({size},) or (n, {size}) with layout {layout}; got shape {a.shape}")


def batch_size(named_rows: Sequence[tuple[str, np.ndarray]]) -> int:
    """The common row count; single rows broadcast."""
    sizes = {a.shape[0] for _, a in named_rows if a.shape[0] != 1}
    if len(sizes) > 1:
        detail = ", ".join(f"{n}: {a.shape[0]}" for n, a in named_rows)
        raise ValueError(f"batch sizes differ ({detail})")
    return sizes.pop() if sizes else 1


def pack_checks(checks: Sequence[tuple[int, int, float, float]]) -> bytes:
    """Bounds (output, entry, lower, upper) a row's outputs must meet, packed once for _core.call."""
    out = b"".join(struct.pack("=iidd", *c) for c in checks)
    if len(out) != len(checks) * _core.check_size():
        raise RuntimeError("the binding's check record layout differs from '=iidd'")
    return out


def qualified(name: str, arm: str = DEFAULT_ARM, controller: str = DEFAULT_CONTROLLER) -> str:
    """The key in FUNCTIONS of the pair's function `name`, "arm/controller/name"; the arm's own
    functions are found under the first pair of the arm that holds them (ARM_FUNCTIONS)."""
    key = f"{arm}/{controller}/{name}"
    return key if key in FUNCTIONS else ARM_FUNCTIONS.get((arm, name), key)


def call(
    name: str,
    n: int,
    inputs: Sequence[np.ndarray],
    checks: bytes = b"",
    n_checked: int = 99,
    arm: str = DEFAULT_ARM,
    controller: str = DEFAULT_CONTROLLER,
) -> tuple[list[np.ndarray], int]:
    """Evaluate the pair's generated function `name` on n rows.

    Returns the outputs and the first row whose first n_checked inputs or whose outputs are
    not finite, or whose outputs fail one of the checks (output, entry, lower, upper); or -1.
    """
    index, _, out_sizes = function(name, arm, controller)
    outputs = [np.empty((n, size)) for size in out_sizes]
    bad = _core.call(index, n, tuple(inputs), tuple(outputs), checks, n_checked)
    return outputs, bad
