"""Controllers as code: each module here declares one control law (derive/controllers/paper.py
holds the paper's, (6)-(25)).

A controller declares its gains (name, unit, default, admissible range), its own states (the
integrators of a law with memory, each clamped to |c_i| <= a gain, the anti-windup bound), and its
law: u, the diagnostics of layout.DIAGNOSTICS and the states' derivative c_dot, as CasADi
expressions of the controller's inputs. derive/closed_loop.py appends the states to the plant's
and integrates them (continuous control) or updates them once a step (sampled control, as the
firmware units do); derive/codegen.py generates every (arm, controller) pair of arms.SHIPPED x
SHIPPED, and the runtime reads these declarations from the compiled core, not from here.
"""

import importlib
import keyword
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from numbers import Real

import casadi as ca

from derive import layout
from derive.plant import BoundModel

# Every controller make codegen generates, in order; the first is every scenario's default.
SHIPPED = ("paper", "integral")
# Gain and state names are fields of the firmware units' params struct and of the Python Gains
# class: identifiers of both languages, none of the struct's other fields, of C's keywords or of
# the Gains class's own names.
IDENTIFIER = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,47}$")
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary".split()
)
RESERVED = frozenset(layout.PLANT + layout.LIMITS + ("saturation", "controller", "declared", "names", "values"))


@dataclass(frozen=True)
class Gain:
    """A gain: its value must lie in (low, high] (or [low, high] when low_closed)."""

    name: str
    unit: str
    default: float
    low: float = 0.0
    high: float = math.inf
    doc: str = ""
    low_closed: bool = False


@dataclass(frozen=True)
class State:
    """A controller state, kept in [-limit, limit] by anti-windup; limit names one of its gains."""

    name: str
    unit: str
    limit: str
    doc: str = ""


@dataclass(frozen=True)
class LawInputs:
    """What a law is evaluated on: the controller's model bound to the state it measures (bm.x),
    its own states c (already clamped to their limits), the reference r (layout.REFERENCE), its
    gains and the limits (layout.LIMITS) by name, and the saturation function sigma."""

    bm: BoundModel
    c: ca.SX
    r: ca.SX
    gains: Mapping[str, ca.SX]
    limits: Mapping[str, ca.SX]
    sigma: Callable[[ca.SX], ca.SX]


@dataclass(frozen=True)
class LawOutput:
    """u (layout.INPUT), the diagnostics (layout.DIAGNOSTICS) and c_dot (one per state)."""

    u: ca.SX
    diagnostics: ca.SX
    c_dot: ca.SX


@dataclass(frozen=True)
class Controller:
    name: str
    description: str
    gains: tuple[Gain, ...]
    states: tuple[State, ...]
    law: Callable[[LawInputs], LawOutput]

    @property
    def gain_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gains)

    @property
    def n_states(self) -> int:
        return len(self.states)

    def evaluate(self, bm: BoundModel, c: ca.SX, r: ca.SX, gains: ca.SX, limits: ca.SX, sigma) -> LawOutput:
        """The law on the gain and limit vectors (this controller's gain order, layout.LIMITS),
        with c clamped to its anti-windup bounds first."""
        named = {name: gains[i] for i, name in enumerate(self.gain_names)}
        bounded = clamp(c, self.state_limits(gains))
        inputs = LawInputs(bm, bounded, r, named, {n: limits[i] for i, n in enumerate(layout.LIMITS)}, sigma)
        try:
            out = self.law(inputs)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 - the law is the user's code: name what it raised
            raise ValueError(f"controller '{self.name}': its law raised {type(exc).__name__}: {exc}") from None
        return self._checked(out)

    def _checked(self, out) -> LawOutput:
        """The law's output, if it has the sizes of layout.INPUT, layout.DIAGNOSTICS and the states."""
        if not isinstance(out, LawOutput):
            raise ValueError(f"controller '{self.name}': the law must return a LawOutput, got {type(out).__name__}")
        for what, value, size in (
            ("u", out.u, len(layout.INPUT)),
            ("diagnostics", out.diagnostics, len(layout.DIAGNOSTICS)),
            ("c_dot", out.c_dot, self.n_states),
        ):
            shape = getattr(value, "shape", None)
            column = isinstance(value, (ca.SX, ca.DM)) and value.numel() == size and (size == 0 or shape == (size, 1))
            if not column:
                raise ValueError(
                    f"controller '{self.name}': the law's {what} must be a CasADi column of {size}, got "
                    f"{type(value).__name__} of shape {shape}"
                )
        return out

    def state_limits(self, gains: ca.SX) -> ca.SX:
        """The anti-windup bound of each state, from the gain vector (this controller's order)."""
        if not self.states:
            return ca.SX(0, 1)
        return ca.vertcat(*(gains[self.gain_names.index(s.limit)] for s in self.states))


def clamp(c: ca.SX, limits: ca.SX) -> ca.SX:
    """c clipped to [-limits, limits], entry by entry."""
    return ca.fmin(ca.fmax(c, -limits), limits) if c.numel() else c


def check(controller: Controller, name: str, where: str = "") -> Controller:
    """The controller, if it is a valid declaration for the module `where` (by default
    derive/controllers/<name>.py): named so, a text description and a callable law, distinct gains
    with identifiers for names (IDENTIFIER, RESERVED), text units and docs, real bounds and a
    finite default inside them, each state bounded by one of its gains, within what the core can
    load (layout.MAX_GAINS and MAX_CONTROLLER_STATES). ValueError names the first thing wrong."""
    where = where or f"derive/controllers/{name}.py"
    if not isinstance(controller, Controller):
        raise ValueError(
            f"{where}: CONTROLLER must be an aerialmanip_cg.controllers.Controller, got {type(controller).__name__}"
        )
    if controller.name != name:
        raise ValueError(f"{where}: CONTROLLER must be named {name!r} after its file, got {controller.name!r}")
    if not isinstance(controller.description, str) or not callable(controller.law):
        raise ValueError(f"{where}: CONTROLLER needs a description (text) and a law (a function of LawInputs)")
    _text(where, "the description", controller.description)
    for what, items, kind in (("gains", controller.gains, Gain), ("states", controller.states, State)):
        if not isinstance(items, tuple | list) or not all(isinstance(x, kind) for x in items):
            raise ValueError(f"{where}: CONTROLLER's {what} must be a tuple of {kind.__name__}, got {items!r:.80}")
    if len(controller.gains) > layout.MAX_GAINS or controller.n_states > layout.MAX_CONTROLLER_STATES:
        raise ValueError(
            f"{where}: {len(controller.gains)} gains and {controller.n_states} states; the core takes at most "
            f"{layout.MAX_GAINS} and {layout.MAX_CONTROLLER_STATES}"
        )
    for g in controller.gains:
        _gain(where, g)
    names = controller.gain_names
    if len(set(names)) != len(names):
        raise ValueError(f"{where}: the gains must have distinct names, got {list(names)}")
    for st in controller.states:
        _identifier(where, "a state", st.name)
        _text(where, f"state {st.name}'s unit", st.unit)
        _text(where, f"state {st.name}'s doc", st.doc)
        if not isinstance(st.limit, str) or st.limit not in names:
            raise ValueError(f"{where}: state {st.name}'s limit {st.limit!r} is not one of its gains")
    if len({st.name for st in controller.states}) != controller.n_states:
        raise ValueError(f"{where}: the states must have distinct names")
    return controller


def _identifier(where: str, what: str, name) -> None:
    if not isinstance(name, str) or not IDENTIFIER.fullmatch(name) or keyword.iskeyword(name) or name in C_KEYWORDS:
        raise ValueError(
            f"{where}: {what} is named {name!r}: a name is a letter, then up to 47 letters, digits or '_', and not a "
            "keyword of C or Python"
        )
    if name in RESERVED:
        raise ValueError(f"{where}: {what} is named {name!r}, a name the toolkit uses (a plant parameter or limit)")


def _text(where: str, what: str, text) -> None:
    if not isinstance(text, str) or "\0" in text or len(text) > 1000:
        raise ValueError(f"{where}: {what} must be text of at most 1,000 characters without NUL, got {text!r:.80}")


def _gain(where: str, g: Gain) -> None:
    """One gain's declaration: an identifier, text, real bounds low < high (either may be
    infinite) and a finite default inside them."""
    _identifier(where, "a gain", g.name)
    _text(where, f"gain {g.name}'s unit", g.unit)
    _text(where, f"gain {g.name}'s doc", g.doc)
    for what, v in (("default", g.default), ("low", g.low), ("high", g.high)):
        if isinstance(v, bool) or not isinstance(v, Real) or math.isnan(v):
            raise ValueError(f"{where}: gain {g.name}'s {what} must be a number, got {v!r:.80}")
    if not math.isfinite(g.default) or not g.low < g.high:
        raise ValueError(
            f"{where}: gain {g.name} needs a finite default and low < high, got {g.default}, {g.low}, {g.high}"
        )
    if not isinstance(g.low_closed, bool):
        raise ValueError(f"{where}: gain {g.name}'s low_closed must be True or False, got {g.low_closed!r:.80}")
    above = g.default >= g.low if g.low_closed else g.default > g.low
    if not (above and g.default <= g.high):
        raise ValueError(f"{where}: gain {g.name}'s default {g.default} lies outside its range")


def load(name: str) -> Controller:
    """derive/controllers/<name>.py's CONTROLLER, checked."""
    if name not in SHIPPED:
        raise ValueError(f"no controller {name!r}: derive.controllers.SHIPPED lists {list(SHIPPED)}")
    return check(importlib.import_module(f"derive.controllers.{name}").CONTROLLER, name)


def shipped() -> list[Controller]:
    return [load(name) for name in SHIPPED]
