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
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import casadi as ca

from derive import layout
from derive.plant import BoundModel

# Every controller make codegen generates, in order; the first is every scenario's default.
SHIPPED = ("paper", "integral")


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
        out = self.law(LawInputs(bm, bounded, r, named, {n: limits[i] for i, n in enumerate(layout.LIMITS)}, sigma))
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
    derive/controllers/<name>.py): named so, distinct gains whose defaults lie in their ranges,
    each state bounded by one of its gains, within what the core can load (layout.MAX_GAINS and
    MAX_CONTROLLER_STATES)."""
    where = where or f"derive/controllers/{name}.py"
    if not isinstance(controller, Controller):
        raise ValueError(
            f"{where}: CONTROLLER must be an aerialmanip_cg.controllers.Controller, got {type(controller).__name__}"
        )
    if controller.name != name:
        raise ValueError(f"{where}: CONTROLLER must be named {name!r} after its file, got {controller.name!r}")
    if not isinstance(controller.description, str) or not callable(controller.law):
        raise ValueError(f"{where}: CONTROLLER needs a description (text) and a law (a function of LawInputs)")
    if not all(isinstance(g, Gain) for g in controller.gains) or not all(
        isinstance(s, State) for s in controller.states
    ):
        raise ValueError(f"{where}: CONTROLLER's gains must be Gain and its states State")
    if len(controller.gains) > layout.MAX_GAINS or controller.n_states > layout.MAX_CONTROLLER_STATES:
        raise ValueError(
            f"{where}: {len(controller.gains)} gains and {controller.n_states} states; the core takes at most "
            f"{layout.MAX_GAINS} and {layout.MAX_CONTROLLER_STATES}"
        )
    names = controller.gain_names
    if len(set(names)) != len(names):
        raise ValueError(f"{where}: the gains must have distinct names, got {list(names)}")
    for g in controller.gains:
        above = g.default >= g.low if g.low_closed else g.default > g.low
        if not (above and g.default <= g.high):
            raise ValueError(f"{where}: gain {g.name}'s default {g.default} lies outside its range")
    for s in controller.states:
        if s.limit not in names:
            raise ValueError(f"{where}: state {s.name}'s limit {s.limit!r} is not one of its gains")
    return controller


def load(name: str) -> Controller:
    """derive/controllers/<name>.py's CONTROLLER, checked."""
    if name not in SHIPPED:
        raise ValueError(f"no controller {name!r}: derive.controllers.SHIPPED lists {list(SHIPPED)}")
    return check(importlib.import_module(f"derive.controllers.{name}").CONTROLLER, name)


def shipped() -> list[Controller]:
    return [load(name) for name in SHIPPED]
