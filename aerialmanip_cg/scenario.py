"""Scenario files (TOML): plant, gains, limits, reference, wind, initial state, simulation.

Every table is checked strictly: a missing key, an unknown key (a typo), a wrong type or an
out-of-range value raises ScenarioError naming the file, the table and the key.
"""

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from aerialmanip_cg.core import LAYOUTS

# Sinusoids per axis of the end-effector reference, as generated (derive/layout.py).
N_SINES = sum(name.startswith("amp_x") for name in LAYOUTS["reference_params"])

AXES = ("x", "y", "z")


class ScenarioError(ValueError):
    """A scenario file or value that cannot be used, with the reason."""


class _Table:
    """Reads one TOML table and records which keys were used, to reject unknown ones."""

    def __init__(self, data: Any, where: str, top: bool = False):
        if not isinstance(data, dict):
            raise ScenarioError(f"{where} must be a table")
        self.data, self.where, self.used, self.top = data, where, set(), top

    def _get(self, key: str, default: Any):
        self.used.add(key)
        if key not in self.data:
            if default is _REQUIRED:
                raise ScenarioError(f"{self.where}: missing key '{key}'")
            return default
        return self.data[key]

    def number(self, key: str, default: Any = None, *, positive=False, nonnegative=False) -> float:
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{self.where}: '{key}' must be a number, got {type(value).__name__} {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"{self.where}: '{key}' must be finite, got {value}")
        if positive and value <= 0:
            raise ScenarioError(f"{self.where}: '{key}' must be positive, got {value}")
        if nonnegative and value < 0:
            raise ScenarioError(f"{self.where}: '{key}' must be non-negative, got {value}")
        return value

    def integer(self, key: str, default: Any = None, *, minimum: int = 0) -> int:
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{self.where}: '{key}' must be an integer, got {value!r}")
        if value < minimum:
            raise ScenarioError(f"{self.where}: '{key}' must be at least {minimum}, got {value}")
        return value

    def vector(self, key: str, size: int, default: Any = None, *, positive=False) -> np.ndarray:
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise ScenarioError(f"{self.where}: '{key}' must be a list of {size} numbers, got {value!r}")
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise ScenarioError(f"{self.where}: '{key}' must hold numbers only, got {value!r}")
        out = np.array(value, dtype=float)
        if not np.all(np.isfinite(out)):
            raise ScenarioError(f"{self.where}: '{key}' must be finite, got {value!r}")
        if positive and np.any(out <= 0):
            raise ScenarioError(f"{self.where}: every entry of '{key}' must be positive, got {value!r}")
        return out

    def matrix(self, key: str, default: Any = None) -> np.ndarray:
        value = self._get(key, _REQUIRED if default is None else np.asarray(default).tolist())
        rows = value if isinstance(value, list) and len(value) == 3 else None
        if rows is None or any(not isinstance(r, list) or len(r) != 3 for r in rows):
            raise ScenarioError(f"{self.where}: '{key}' must be a 3x3 list of lists, got {value!r}")
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for r in rows for v in r):
            raise ScenarioError(f"{self.where}: '{key}' must hold numbers only")
        return np.array(rows, dtype=float)

    def string(self, key: str, choices: tuple[str, ...], default: Any = None) -> str:
        value = self._get(key, _REQUIRED if default is None else default)
        if value not in choices:
            raise ScenarioError(f"{self.where}: '{key}' must be one of {', '.join(choices)}, got {value!r}")
        return value

    def table(self, key: str, default: Any = None) -> "_Table":
        where = f"[{key}]" if self.top else f"{self.where[:-1]}.{key}]"
        return _Table(self._get(key, _REQUIRED if default is None else default), where)

    def tables(self, key: str) -> list["_Table"]:
        value = self._get(key, [])
        if not isinstance(value, list):
            raise ScenarioError(f"{self.where}: '{key}' must be an array of tables")
        return [_Table(v, f"{self.where[:-1]}.{key}[{i}]]") for i, v in enumerate(value)]

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise ScenarioError(f"{self.where}: unknown key(s) {', '.join(repr(k) for k in unknown)}")


_REQUIRED = object()


@dataclass(frozen=True)
class Plant:
    """Table 2 of the paper: UAV mass M and inertia J_uav, end-effector mass m, arm base p_b, links l."""

    M: float
    J_uav: np.ndarray
    m: float
    p_b: np.ndarray
    l: np.ndarray  # noqa: E741
    g: float = 9.81

    def __post_init__(self):
        _check_plant(self)

    def values(self) -> dict[str, float]:
        J = self.J_uav
        return {
            "M": self.M,
            "J_xx": J[0, 0],
            "J_xy": J[0, 1],
            "J_xz": J[0, 2],
            "J_yy": J[1, 1],
            "J_yz": J[1, 2],
            "J_zz": J[2, 2],
            "m": self.m,
            "p_b_x": self.p_b[0],
            "p_b_y": self.p_b[1],
            "p_b_z": self.p_b[2],
            "l1": self.l[0],
            "l2": self.l[1],
            "l3": self.l[2],
            "g": self.g,
        }


def _check_plant(p: Plant) -> None:
    for name in ("M", "m", "g"):
        if not getattr(p, name) > 0:
            raise ScenarioError(f"[plant]: '{name}' must be positive, got {getattr(p, name)}")
    if np.shape(p.l) != (3,) or not np.all(np.asarray(p.l) > 0):
        raise ScenarioError(f"[plant]: link lengths 'l' must be three positive numbers, got {p.l!r}")
    J = np.asarray(p.J_uav, dtype=float)
    if J.shape != (3, 3) or not np.all(np.isfinite(J)):
        raise ScenarioError("[plant]: 'J_uav' must be a finite 3x3 matrix")
    if not np.allclose(J, J.T, rtol=0, atol=1e-12 * np.abs(J).max()):
        raise ScenarioError(f"[plant]: 'J_uav' must be symmetric, got {J.tolist()}")
    eig = np.linalg.eigvalsh(J)
    if eig.min() <= 0:
        raise ScenarioError(f"[plant]: 'J_uav' must be positive definite (eigenvalues {eig.tolist()})")


@dataclass(frozen=True)
class Gains:
    """Table 3 of the paper: the starred gains of (9), eps_bar (8), eps (20), k_P and k_D (25)."""

    k1_star: float
    k2_star: float
    lambda1_star: float
    lambda2_star: float
    eps_bar: float
    eps: float
    k_P: float
    k_D: float
    saturation: str = "quadratic"

    def values(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in GAIN_NAMES}


GAIN_NAMES = ("k1_star", "k2_star", "lambda1_star", "lambda2_star", "eps_bar", "eps", "k_P", "k_D")
SATURATIONS = ("quadratic", "quintic")


@dataclass(frozen=True)
class Limits:
    """Thrust range [0, T_max]; set Q (5) by K_Q; bound (17) on |v_c|; the pitch guard."""

    T_max: float = math.inf
    K_Q: float = math.inf
    v_c_min: float = 0.0
    max_pitch: float = 1.4

    def values(self) -> dict[str, float]:
        return {"T_max": self.T_max, "K_Q": self.K_Q, "v_c_min": self.v_c_min}


@dataclass(frozen=True)
class Sine:
    axis: str
    amplitude: float
    frequency: float
    phase: float = 0.0


@dataclass(frozen=True)
class Reference:
    """p_e*(t) = p_e0 + sum of sinusoids per axis; UAV reference p* and yaw psi*."""

    p_e0: np.ndarray
    p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    psi: float = 0.0
    sines: tuple[Sine, ...] = ()

    def values(self) -> dict[str, float]:
        out = {f"p_e0_{a}": self.p_e0[i] for i, a in enumerate(AXES)}
        for axis in AXES:
            terms = [s for s in self.sines if s.axis == axis]
            for k in range(N_SINES):
                s = terms[k] if k < len(terms) else Sine(axis, 0.0, 0.0, 0.0)
                out.update({f"amp_{axis}{k}": s.amplitude, f"freq_{axis}{k}": s.frequency, f"phase_{axis}{k}": s.phase})
        out.update({f"p_ref_{a}": self.p[i] for i, a in enumerate(AXES)})
        out["psi_ref"] = self.psi
        return out

    def at_rest(self) -> np.ndarray:
        """r = (p_e0, 0, 0, p*, psi*): the reference vector of docs/paper_notes.md with the sinusoids off."""
        return np.concatenate([self.p_e0, np.zeros(6), self.p, [self.psi]])

    def derivative_bounds(self) -> tuple[float, float, float]:
        """Upper bounds of |p_e*'|, |p_e*''|, |p_e*'''| from the amplitudes (per-axis sums)."""
        out = []
        for order in (1, 2, 3):
            per_axis = [
                sum(abs(s.amplitude) * (2 * math.pi * s.frequency) ** order for s in self.sines if s.axis == a)
                for a in AXES
            ]
            out.append(math.sqrt(sum(v * v for v in per_axis)))
        return tuple(out)


@dataclass(frozen=True)
class Wind:
    """Intensity s(t) = s0 + s1 sin(2 pi f_s t) along the direction chi(t) = chi0 + chi1 sin(2 pi f_chi t)."""

    s0: float = 0.0
    s1: float = 0.0
    f_s: float = 0.0
    chi0: float = 0.0
    chi1: float = 0.0
    f_chi: float = 0.0
    force_uav: float = 0.0
    force_ee: float = 0.0
    torque: float = 0.0

    def values(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def bounds(self) -> tuple[float, float, float]:
        """sup |d|, sup |d_e|, sup |d_omega| over time."""
        s = abs(self.s0) + abs(self.s1)
        return abs(self.force_uav) * s, abs(self.force_ee) * s, abs(self.torque) * s


STATE_BLOCKS = ("p", "theta", "q", "p_dot", "theta_dot", "q_dot")


@dataclass(frozen=True)
class InitialState:
    """Nominal state plus a uniform perturbation in [-spread, spread], drawn with seed."""

    nominal: np.ndarray
    spread: np.ndarray = field(default_factory=lambda: np.zeros(18))
    seed: int = 0

    def draw(self, seed: int | None = None) -> np.ndarray:
        return self.draw_with(np.random.default_rng(self.seed if seed is None else seed))

    def draw_with(self, rng: np.random.Generator) -> np.ndarray:
        """nominal + U(-1, 1) * spread, the 18 uniforms taken from rng."""
        return self.nominal + rng.uniform(-1.0, 1.0, 18) * self.spread


@dataclass(frozen=True)
class Simulation:
    """Duration, integrator (rk4 or bs23), step, output decimation and the summary's transient.

    control = "continuous" evaluates the controller inside every integrator stage; "sampled"
    evaluates it once per RK4 step and holds it (a digital controller at rate 1 / step).
    """

    duration: float
    integrator: str = "rk4"
    control: str = "continuous"
    step: float = 1e-3
    max_step: float = 0.01
    rtol: float = 1e-3
    atol: float = 1e-6
    output_every: int = 1
    transient: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A closed-loop run: the true plant, the controller (its gains, limits and its model of the
    plant), the reference, the wind, the initial state and the integration.

    controller_model is the plant the controller is computed with ([controller_model]); None
    (the default) means the controller knows the true plant. It is kept as given when the plant
    is replaced: a changed plant with the same controller is a model mismatch.
    """

    name: str
    plant: Plant
    gains: Gains
    limits: Limits
    reference: Reference
    wind: Wind
    initial: InitialState
    simulation: Simulation
    source: str = ""
    controller_model: Plant | None = None

    def __post_init__(self):
        if self.controller_model is None:
            object.__setattr__(self, "controller_model", self.plant)
        elif not isinstance(self.controller_model, Plant):
            raise ScenarioError(f"controller_model must be a Plant, got {type(self.controller_model).__name__}")

    def with_changes(self, **tables) -> "Scenario":
        """A copy with some tables replaced (e.g. gains=replace(s.gains, eps=0.05))."""
        return replace(self, **tables)


def _plant(t: _Table, base: Plant | None = None) -> Plant:
    """[plant], or with base the [controller_model] table: any subset of the [plant] keys, the
    others taken from base."""
    d = (lambda key: getattr(base, key)) if base is not None else (lambda key: None)  # noqa: E731
    plant = Plant(
        M=t.number("M", d("M"), positive=True),
        J_uav=t.matrix("J_uav", d("J_uav")),
        m=t.number("m", d("m"), positive=True),
        p_b=t.vector("p_b", 3, d("p_b")),
        l=t.vector("l", 3, d("l"), positive=True),
        g=t.number("g", 9.81 if base is None else base.g, positive=True),
    )
    t.done()
    return plant


def _gains(t: _Table) -> Gains:
    values = {k: t.number(k, positive=True) for k in GAIN_NAMES}
    gains = Gains(**values, saturation=t.string("saturation", SATURATIONS, "quadratic"))
    t.done()
    return gains


def _limits(t: _Table) -> Limits:
    limits = Limits(
        T_max=t.number("T_max", positive=True),
        K_Q=t.number("K_Q", positive=True),
        v_c_min=t.number("v_c_min", 0.0, nonnegative=True),
        max_pitch=t.number("max_pitch", 1.4, positive=True),
    )
    t.done()
    if limits.K_Q < 1:
        raise ScenarioError(f"[limits]: 'K_Q' bounds a ratio of singular values and must be >= 1, got {limits.K_Q}")
    if limits.max_pitch >= math.pi / 2:
        raise ScenarioError(f"[limits]: 'max_pitch' must be below pi/2 (the ZYX singularity), got {limits.max_pitch}")
    return limits


def _reference(t: _Table) -> Reference:
    sines = []
    for s in t.tables("sines"):
        sine = Sine(
            axis=s.string("axis", AXES),
            amplitude=s.number("amplitude"),
            frequency=s.number("frequency", nonnegative=True),
            phase=s.number("phase", 0.0),
        )
        s.done()
        sines.append(sine)
    for axis in AXES:
        if sum(s.axis == axis for s in sines) > N_SINES:
            raise ScenarioError(f"{t.where}: at most {N_SINES} sines per axis (axis {axis})")
    ref = Reference(
        p_e0=t.vector("p_e0", 3), p=t.vector("p", 3, [0.0, 0.0, 0.0]), psi=t.number("psi", 0.0), sines=tuple(sines)
    )
    t.done()
    return ref


def _wind(t: _Table) -> Wind:
    kw = {k: t.number(k, 0.0, nonnegative=k in ("f_s", "f_chi")) for k in Wind.__dataclass_fields__}
    t.done()
    return Wind(**kw)


def _initial(t: _Table) -> InitialState:
    nominal = np.concatenate([t.vector(k, 3, [0.0, 0.0, 0.0]) for k in STATE_BLOCKS])
    spread_table = t.table("spread", {})
    spread = np.concatenate([spread_table.vector(k, 3, [0.0, 0.0, 0.0]) for k in STATE_BLOCKS])
    spread_table.done()
    if np.any(spread < 0):
        raise ScenarioError(f"{spread_table.where}: spreads must be non-negative")
    init = InitialState(nominal=nominal, spread=spread, seed=t.integer("seed", 0))
    t.done()
    return init


def _simulation(t: _Table) -> Simulation:
    sim = Simulation(
        duration=t.number("duration", positive=True),
        integrator=t.string("integrator", ("rk4", "bs23"), "rk4"),
        control=t.string("control", ("continuous", "sampled"), "continuous"),
        step=t.number("step", 1e-3, positive=True),
        max_step=t.number("max_step", 0.01, positive=True),
        rtol=t.number("rtol", 1e-3, positive=True),
        atol=t.number("atol", 1e-6, positive=True),
        output_every=t.integer("output_every", 1, minimum=1),
        transient=t.number("transient", 0.0, nonnegative=True),
    )
    t.done()
    if sim.control == "sampled" and sim.integrator != "rk4":
        raise ScenarioError(f'{t.where}: \'control = "sampled"\' needs integrator = "rk4" (fixed rate)')
    if sim.step > sim.duration:
        raise ScenarioError(f"{t.where}: 'step' ({sim.step}) is longer than 'duration' ({sim.duration})")
    return sim


def parse_scenario(data: dict, source: str = "<scenario>") -> Scenario:
    """A Scenario from the parsed TOML document."""
    top = _Table(data, source, top=True)
    name = top._get("name", Path(source).stem)
    top._get("description", "")
    sections = {key: top.table(key) for key in ("plant", "gains", "limits", "reference")}
    model = top.table("controller_model", {})
    wind = top.table("wind", {})
    initial = top.table("initial", {})
    simulation = top.table("simulation", {"duration": 20.0})
    top.done()
    plant = _plant(sections["plant"])
    return Scenario(
        name=str(name),
        plant=plant,
        controller_model=_plant(model, base=plant) if "controller_model" in data else None,
        gains=_gains(sections["gains"]),
        limits=_limits(sections["limits"]),
        reference=_reference(sections["reference"]),
        wind=_wind(wind),
        initial=_initial(initial),
        simulation=_simulation(simulation),
        source=source,
    )


def read_toml(path: str | Path, what: str = "scenario") -> dict:
    """The parsed TOML document at path; ScenarioError naming the file otherwise."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise ScenarioError(f"{path}: cannot read the {what} file ({reason})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    data = read_toml(path)
    try:
        return parse_scenario(data, str(path))
    except ScenarioError as exc:
        msg = str(exc)
        raise ScenarioError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None
