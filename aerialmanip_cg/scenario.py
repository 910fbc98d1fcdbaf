"""Scenarios: plant, gains, limits, reference, wind, initial state, simulation (docs/reference.md).

Each table is a frozen dataclass that checks its own fields when it is built, whether from a
TOML file, from Python or by dataclasses.replace: a wrong type, a non-finite or out-of-range
value raises ScenarioError naming the table and the key. Arrays are stored as read-only copies.
The TOML reader adds what only a file can get wrong: a missing key, an unknown key (a typo),
a file too large or nested too deeply.
"""

import copy
import math
import re
import tomllib
from dataclasses import dataclass, field, fields, make_dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from aerialmanip_cg import _core, pairs
from aerialmanip_cg.air import LOW_ALTITUDE_M, SEVERITY_W20, Gust, forming_filters, low_altitude
from aerialmanip_cg.air import rows as air_rows
from aerialmanip_cg.core import ARMS, CONTROLLERS, DEFAULT_ARM, DEFAULT_CONTROLLER, FUNCTIONS, LAYOUTS, qualified

# Written once in derive/ and the driver, read here from the compiled core: the sinusoids per
# axis of the reference, the default controller's gain names, the saturations generated, the
# integrators.
N_SINES = sum(name.startswith("amp_x") for name in LAYOUTS["reference_params"])
GAIN_NAMES: tuple[str, ...] = tuple(g["name"] for g in CONTROLLERS[DEFAULT_CONTROLLER]["gains"])
SATURATIONS = tuple(
    name.removeprefix(qualified("control_")) for name in FUNCTIONS if name.startswith(qualified("control_"))
)
INTEGRATORS: tuple[str, ...] = _core.methods()

AXES = ("x", "y", "z")
# The default arm's link directions (the paper's: z, x and x of their frames, arms/paper.toml).
DEFAULT_DIRECTIONS = ARMS[DEFAULT_ARM]["directions"]
CONTROLS = ("continuous", "sampled")
STATE_BLOCKS = ("p", "theta", "q", "p_dot", "theta_dot", "q_dot")
G_DEFAULT = 9.81

# The largest scenario file read (a scenario is a few kB); deeper TOML than Python's parser can
# take is refused by name too.
MAX_FILE_BYTES = 1 << 20
# Names become output folders: letters, digits, '.', '_' and '-', not starting with '.'.
NAME_PATTERN = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9._-]{0,99}$")


class ScenarioError(ValueError):
    """A scenario file or value that cannot be used, with the reason."""


# --- field checks, shared by every table -------------------------------------------------------


# The largest magnitude of a scenario's number: beyond it the model's products (m l^2, J^-1, ...)
# overflow or lose every digit. No physical value of an aerial manipulator comes near it.
MAX_MAGNITUDE = 1e12


def _number(where: str, key: str, value: Any, *, positive=False, nonnegative=False, infinite=False) -> float:
    """A real number of magnitude at most MAX_MAGNITUDE; finite unless infinite (then +inf is
    allowed: no limit)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ScenarioError(f"{where}: '{key}' must be a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not (infinite and value > 0)):
        raise ScenarioError(f"{where}: '{key}' must be finite, got {value}")
    if math.isfinite(value) and abs(value) > MAX_MAGNITUDE:
        raise ScenarioError(f"{where}: '{key}' = {value:g} is beyond {MAX_MAGNITUDE:g} in magnitude")
    if positive and not value > 0:
        raise ScenarioError(f"{where}: '{key}' must be positive, got {value}")
    if nonnegative and value < 0:
        raise ScenarioError(f"{where}: '{key}' must be non-negative, got {value}")
    return value


def _array(where: str, key: str, value: Any, shape: tuple[int, ...], *, positive=False, nonnegative=False):
    """A finite float array of the given shape, as a read-only copy."""
    what = "a list of 3 numbers" if shape == (3,) else ("a 3x3 list of lists" if shape == (3, 3) else f"{shape}")
    if not (isinstance(value, np.ndarray) and value.dtype.kind in "fiu"):
        # numpy would read True as 1.0 and "2" as 2.0: refuse them first (two levels: 3x3 at most)
        if isinstance(value, np.ndarray):
            items = value.ravel().tolist()
        elif isinstance(value, (list, tuple)):
            items = [v for row in value for v in (row if isinstance(row, (list, tuple)) else (row,))]
        else:
            items = [value]
        if any(isinstance(v, (bool, str, np.bool_)) for v in items):
            raise ScenarioError(f"{where}: '{key}' must hold numbers only, got {value!r}")
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where}: '{key}' must be {what}, got {value!r}") from None
    if a.shape != shape:
        raise ScenarioError(f"{where}: '{key}' must be {what}, got {value!r}")
    if not np.isfinite(a).all():
        raise ScenarioError(f"{where}: '{key}' must be finite, got {a.tolist()}")
    if (np.abs(a) > MAX_MAGNITUDE).any():
        raise ScenarioError(f"{where}: an entry of '{key}' is beyond {MAX_MAGNITUDE:g} in magnitude, got {a.tolist()}")
    if positive and (a <= 0).any():
        raise ScenarioError(f"{where}: every entry of '{key}' must be positive, got {a.tolist()}")
    if nonnegative and (a < 0).any():
        raise ScenarioError(f"{where}: every entry of '{key}' must be non-negative, got {a.tolist()}")
    a.flags.writeable = False
    return a


def _choice(where: str, key: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ScenarioError(f"{where}: '{key}' must be one of {', '.join(choices)}, got {value!r}")
    return value


def _integer(where: str, key: str, value: Any, minimum: int, maximum: int = 2**62) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ScenarioError(f"{where}: '{key}' must be an integer, got {value!r}")
    if value < minimum:
        raise ScenarioError(f"{where}: '{key}' must be at least {minimum}, got {value}")
    if value > maximum:
        raise ScenarioError(f"{where}: '{key}' must be at most {maximum}, got {value}")
    return int(value)


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


# --- tables -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Plant:
    """Table 2 of the paper: UAV mass M and inertia J_uav, end-effector mass m, arm base p_b, links l."""

    M: float
    J_uav: np.ndarray
    m: float
    p_b: np.ndarray
    l: np.ndarray  # noqa: E741
    g: float = G_DEFAULT

    TABLE = "[plant]"

    def __post_init__(self):
        w = self.TABLE
        for name in ("M", "m", "g"):
            _set(self, name, _number(w, name, getattr(self, name), positive=True))
        _set(self, "p_b", _array(w, "p_b", self.p_b, (3,)))
        _set(self, "l", _array(w, "l", self.l, (3,), positive=True))
        J = _array(w, "J_uav", self.J_uav, (3, 3))
        if np.abs(J - J.T).max() > 1e-12 * np.abs(J).max():
            raise ScenarioError(f"{w}: 'J_uav' must be symmetric, got {J.tolist()}")
        # Sylvester's criterion, the determinant written out (a campaign builds a plant per run);
        # the eigenvalues only for the message.
        det = (
            J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] ** 2)
            - J[0, 1] * (J[0, 1] * J[2, 2] - J[1, 2] * J[0, 2])
            + J[0, 2] * (J[0, 1] * J[1, 2] - J[1, 1] * J[0, 2])
        )
        if not (J[0, 0] > 0 and J[0, 0] * J[1, 1] - J[0, 1] ** 2 > 0 and det > 0):
            eig = np.linalg.eigvalsh(J)
            raise ScenarioError(f"{w}: 'J_uav' must be positive definite (eigenvalues {eig.tolist()})")
        _set(self, "J_uav", J)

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


@dataclass(frozen=True)
class Links:
    """[plant.links]: the arm's links as rigid bodies, in the simulated plant only (the controller
    keeps the paper's massless links, docs/truth_plant.md). mass (kg) per link; com, each link's
    centre of mass: the fraction of its length from its proximal joint along it (3 numbers), or
    anywhere, a 3-vector in its frame (m, from that joint; 3x3); inertia about the centre in the
    link's frame (kg m^2): None for uniform thin rods (m l^2 / 12 about the axes across each link),
    principal moments (xx, yy, zz; 3x3, a row per link) or full tensors (3x3x3)."""

    mass: np.ndarray
    com: np.ndarray = field(default_factory=lambda: np.full(3, 0.5))
    inertia: np.ndarray | None = None

    TABLE = "[plant.links]"

    def __post_init__(self):
        w = self.TABLE
        _set(self, "mass", _array(w, "mass", self.mass, (3,), nonnegative=True))
        shape = np.shape(self.com)
        if shape == (3, 3):
            _set(self, "com", _array(w, "com", self.com, (3, 3)))
        else:
            com = _array(w, "com", self.com, (3,), nonnegative=True)
            if (com > 1).any():
                raise ScenarioError(
                    f"{w}: 'com' holds fractions of each link's length, in [0, 1] (or a 3-vector per link, m, in "
                    f"its frame), got {com.tolist()}"
                )
            _set(self, "com", com)
        if self.inertia is None:
            return
        if np.shape(self.inertia) == (3, 3, 3):
            tensors = _array(w, "inertia", self.inertia, (3, 3, 3))
            for i, t in enumerate(tensors):
                if not np.allclose(t, t.T, rtol=0, atol=1e-12 * max(np.abs(t).max(), 1e-300)):
                    raise ScenarioError(f"{w}: 'inertia' of link {i + 1} is not symmetric, got {t.tolist()}")
                _rigid(w, i, np.linalg.eigvalsh(t), t.tolist())
            _set(self, "inertia", tensors)
            return
        inertia = _array(w, "inertia", self.inertia, (3, 3), nonnegative=True)
        for i, moments in enumerate(inertia):
            _rigid(w, i, moments, moments.tolist())
        _set(self, "inertia", inertia)

    @property
    def vectors(self) -> bool:
        """Whether the centres are 3-vectors (else fractions of the links' lengths)."""
        return self.com.ndim == 2

    def centres(self, lengths: np.ndarray, directions=None) -> np.ndarray:
        """Each link's centre of mass in its frame (m, from its proximal joint), rows per link: as
        given, or the fractions along the links' directions (the arm's; by default the default
        arm's). ScenarioError for a centre farther from its link than the link is long."""
        d = np.asarray(DEFAULT_DIRECTIONS if directions is None else directions, dtype=float)
        lengths = np.asarray(lengths, dtype=float)
        if not self.vectors:
            return self.com[:, None] * lengths[:, None] * d
        for i in range(3):
            along = np.clip(self.com[i] @ d[i], 0.0, lengths[i])
            if np.linalg.norm(self.com[i] - along * d[i]) > lengths[i] and self.mass[i] > 0:
                raise ScenarioError(
                    f"{self.TABLE}: link {i + 1}'s centre of mass {self.com[i].tolist()} m lies farther from the link "
                    f"than its length, {lengths[i]:g} m: a centre outside its link"
                )
        return self.com

    def tensors(self, lengths: np.ndarray, directions=None) -> np.ndarray:
        """Each link's inertia tensor about its centre, in its frame (3, 3, 3)."""
        if self.inertia is not None and self.inertia.ndim == 3:
            return self.inertia
        return np.array([np.diag(row) for row in self.moments(lengths, directions)])

    def moments(self, lengths: np.ndarray, directions=DEFAULT_DIRECTIONS) -> np.ndarray:
        """The principal moments in each link's frame, rows per link: as given, or those of uniform
        rods of these lengths along the links' directions (the arm's; by default the default
        arm's). A rod's moments are principal in the link's frame only along a coordinate axis:
        another direction needs 'inertia' given. Full tensors have no such rows: tensors()."""
        if self.inertia is not None and self.inertia.ndim == 3:
            raise ScenarioError(f"{self.TABLE}: 'inertia' holds full tensors, not principal moments")
        if self.inertia is not None:
            return self.inertia
        d = np.asarray(directions, dtype=float)
        massive = self.mass != 0
        if np.any((np.count_nonzero(d, axis=1) != 1) & massive):
            raise ScenarioError(
                "[plant.links]: the arm has a link off its frame's axes, where a uniform rod's inertia is not "
                "diagonal: give 'inertia' (principal moments or tensors in each link's frame)"
            )
        # A massless link has no inertia, whatever its direction and length (0 * inf is not 0).
        with np.errstate(over="ignore", invalid="ignore"):
            across = np.where(massive, self.mass * np.asarray(lengths, dtype=float) ** 2 / 12, 0.0)
            return np.where(massive[:, None], across[:, None] * (1.0 - d**2), 0.0)

    def values(self, lengths: np.ndarray, directions=DEFAULT_DIRECTIONS) -> dict[str, float]:
        """The entries of the core's links layout by name: m_i, c_i_a (the centre's a component)
        and I_i_ab (the tensor's entry ab), i the link."""
        centres, tensors = self.centres(lengths, directions), self.tensors(lengths, directions)
        out = {}
        for name in LAYOUTS["links"]:
            kind, link, *entry = name.split("_")
            i, axes = int(link) - 1, [_AXIS[a] for a in "".join(entry)]
            if kind == "m":
                out[name] = self.mass[i]
            else:
                out[name] = centres[i, axes[0]] if kind == "c" else tensors[i, axes[0], axes[1]]
        return out


_AXIS = {"x": 0, "y": 1, "z": 2}


def _rigid(where: str, i: int, moments, given) -> None:
    """Principal moments of a rigid body: non-negative, each at most the sum of the other two."""
    a, b, c = (float(v) for v in moments)
    tol = 1e-12 * max(abs(a), abs(b), abs(c), 1e-300)
    if min(a, b, c) < -tol or a + b < c - tol or b + c < a - tol or c + a < b - tol:
        raise ScenarioError(
            f"{where}: 'inertia' of link {i + 1} is not a rigid body's (its principal moments must be non-negative, "
            f"each at most the sum of the other two), got {given}"
        )


# Rotor layouts: the azimuth of rotor 1 from the body's x axis.
ROTOR_LAYOUTS = {"+": 0.0, "x": math.pi / 4}


@dataclass(frozen=True)
class Rotors:
    """[rotors]: four rotors in an "x" or "+" layout, the mixer's limits and first-order motors
    (docs/truth_plant.md). The controller's (T, tau) go through the mixer; it does not know."""

    arm_length: float
    torque_per_thrust: float
    f_max: float
    time_constant: float
    f_min: float = 0.0
    layout: str = "x"

    def __post_init__(self):
        w = "[rotors]"
        _choice(w, "layout", self.layout, tuple(ROTOR_LAYOUTS))
        for name in ("arm_length", "torque_per_thrust", "f_max", "time_constant"):
            _set(self, name, _number(w, name, getattr(self, name), positive=True))
        _set(self, "f_min", _number(w, "f_min", self.f_min, nonnegative=True))
        if not self.f_min < self.f_max:
            raise ScenarioError(f"{w}: 'f_min' ({self.f_min}) must be below 'f_max' ({self.f_max})")

    def values(self) -> dict[str, float]:
        return {
            "enabled": 1.0,
            "azimuth": ROTOR_LAYOUTS[self.layout],
            "arm_length": self.arm_length,
            "torque_per_thrust": self.torque_per_thrust,
            "f_min": self.f_min,
            "f_max": self.f_max,
            "time_constant": self.time_constant,
        }

    @staticmethod
    def absent() -> dict[str, float]:
        """The rotor block without rotors: the plant takes (T, tau) as commanded (finite placeholders)."""
        return {
            "enabled": 0.0,
            "azimuth": 0.0,
            "arm_length": 1.0,
            "torque_per_thrust": 1.0,
            "f_min": 0.0,
            "f_max": 1.0,
            "time_constant": 1.0,
        }


# The longest measurement delay, in control periods (the driver keeps delay + 1 past measurements).
MAX_DELAY = 10_000


@dataclass(frozen=True)
class Sensing:
    """[sensing]: with control = "sampled", the controller sees the state plus zero-mean Gaussian
    noise of standard deviation noise_std (the state's layout and units), delay control periods
    late. The noise comes from numpy's default generator seeded with seed (docs/truth_plant.md)."""

    noise_std: np.ndarray = field(default_factory=lambda: np.zeros(18))
    delay: int = 0
    seed: int = 0

    def __post_init__(self):
        w = "[sensing]"
        _set(self, "noise_std", _array(w, "noise_std", self.noise_std, (18,), nonnegative=True))
        delay = self.delay
        if isinstance(delay, (float, np.floating)) and float(delay).is_integer():
            delay = int(delay)  # a campaign's drawn value
        _set(self, "delay", _integer(w, "delay", delay, 0, MAX_DELAY))
        _set(self, "seed", _integer(w, "seed", self.seed, 0, 2**63 - 1))


def _interval(g: dict) -> str:
    return f"{'[' if g['low_closed'] else '('}{g['low']:g}, {g['high']:g}]"


@dataclass(frozen=True)
class Gains:
    """A controller's gains, one field per gain it declares (derive/controllers/<name>.py, read
    from the compiled core: GAINS has a subclass per controller), and the saturation function.
    Every gain defaults to its declared value and must lie in its declared range."""

    controller: ClassVar[str] = ""
    declared: ClassVar[tuple] = ()

    def __post_init__(self):
        for g in self.declared:
            positive = g["low"] == 0 and not g["low_closed"]
            nonnegative = g["low"] == 0 and g["low_closed"]
            value = _number("[gains]", g["name"], getattr(self, g["name"]), positive=positive, nonnegative=nonnegative)
            low_ok = value >= g["low"] if g["low_closed"] else value > g["low"]
            if not (low_ok and value <= g["high"]):
                raise ScenarioError(
                    f"[gains]: '{g['name']}' must lie in {_interval(g)} ({g['unit']}) for controller "
                    f"'{self.controller}', got {value:g}"
                )
            _set(self, g["name"], value)
        _choice("[gains]", "saturation", self.saturation, SATURATIONS)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(g["name"] for g in cls.declared)

    def values(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in self.names()}


def _gains_class_name(info: dict) -> str:
    return "".join(part.title() for part in info["name"].split("_")) + "Gains"


def _gains_class(info: dict) -> type[Gains]:
    """The Gains of one controller: its gains as fields, in its order, with their defaults."""
    name = _gains_class_name(info)
    specs = [(g["name"], float, field(default=g["default"])) for g in info["gains"]]
    doc = f"The gains of controller '{info['name']}' ({info['description']}), and the saturation."
    cls = make_dataclass(
        name,
        specs + [("saturation", str, field(default="quadratic"))],
        bases=(Gains,),
        frozen=True,
        namespace={"controller": info["name"], "declared": tuple(info["gains"]), "__doc__": doc},
    )
    cls.__module__ = __name__
    return cls


class _GainsByController(dict):
    """Each controller's Gains, by controller name, made when first asked for (a pair loaded from
    the build cache brings its controller); module attributes too, so that pickle finds them."""

    def __missing__(self, name: str) -> type[Gains]:
        cls = self[name] = _gains_class(CONTROLLERS[name])
        globals()[cls.__name__] = cls
        return cls


GAINS: dict[str, type[Gains]] = _GainsByController()
for _name in CONTROLLERS:
    GAINS[_name]


def __getattr__(name: str):
    """A loaded controller's Gains class by its name, for pickle (PEP 562)."""
    for controller, info in CONTROLLERS.items():
        if _gains_class_name(info) == name:
            return GAINS[controller]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Limits:
    """Thrust range [0, T_max]; set Q (5) by K_Q; bound (17) on |v_c|; the pitch guard.

    T_max and K_Q may be +inf (no limit), the defaults of an object built in Python."""

    T_max: float = math.inf
    K_Q: float = math.inf
    v_c_min: float = 0.0
    max_pitch: float = 1.4

    def __post_init__(self):
        w = "[limits]"
        _set(self, "T_max", _number(w, "T_max", self.T_max, positive=True, infinite=True))
        _set(self, "K_Q", _number(w, "K_Q", self.K_Q, positive=True, infinite=True))
        _set(self, "v_c_min", _number(w, "v_c_min", self.v_c_min, nonnegative=True))
        _set(self, "max_pitch", _number(w, "max_pitch", self.max_pitch, positive=True))
        if self.K_Q < 1:
            raise ScenarioError(f"{w}: 'K_Q' bounds a ratio of singular values and must be >= 1, got {self.K_Q}")
        if self.max_pitch >= math.pi / 2:
            raise ScenarioError(f"{w}: 'max_pitch' must be below pi/2 (the ZYX singularity), got {self.max_pitch}")

    def values(self) -> dict[str, float]:
        return {"T_max": self.T_max, "K_Q": self.K_Q, "v_c_min": self.v_c_min}


@dataclass(frozen=True)
class Sine:
    axis: str
    amplitude: float
    frequency: float
    phase: float = 0.0
    where: str = field(default="[reference.sines]", compare=False, repr=False)

    def __post_init__(self):
        _choice(self.where, "axis", self.axis, AXES)
        _set(self, "amplitude", _number(self.where, "amplitude", self.amplitude))
        _set(self, "frequency", _number(self.where, "frequency", self.frequency, nonnegative=True))
        _set(self, "phase", _number(self.where, "phase", self.phase))
        # The controller uses p_e* up to its third derivative (Assumption 3.1): each must be finite.
        omega = 2 * math.pi * self.frequency
        if omega > 1e100 or not math.isfinite(abs(self.amplitude) * omega**3):
            raise ScenarioError(
                f"{self.where}: 'frequency' {self.frequency:g} Hz is too large: the reference's derivatives "
                "overflow (Assumption 3.1 needs them bounded)"
            )


@dataclass(frozen=True)
class Reference:
    """p_e*(t) = p_e0 + sum of sinusoids per axis; UAV reference p* and yaw psi*."""

    p_e0: np.ndarray
    p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    psi: float = 0.0
    sines: tuple[Sine, ...] = ()

    def __post_init__(self):
        w = "[reference]"
        _set(self, "p_e0", _array(w, "p_e0", self.p_e0, (3,)))
        _set(self, "p", _array(w, "p", self.p, (3,)))
        _set(self, "psi", _number(w, "psi", self.psi))
        sines = tuple(self.sines)
        if not all(isinstance(s, Sine) for s in sines):
            raise ScenarioError(f"{w}: 'sines' must hold Sine objects")
        for axis in AXES:
            if sum(s.axis == axis for s in sines) > N_SINES:
                raise ScenarioError(f"{w}: at most {N_SINES} sines per axis (axis {axis})")
        _set(self, "sines", sines)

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
        """r = (p_e0, 0, 0, p*, psi*): the reference vector with the sinusoids off."""
        return np.concatenate([self.p_e0, np.zeros(6), self.p, [self.psi]])


WIND_MODELS = ("paper", "dryden")
MAX_GUSTS = 64
# The generated wind block (derive/layout.py WIND): the paper's wind's keys ([wind] model =
# "paper"), the air flag, then the air the driver holds over each step.
_AIR_FLAG = LAYOUTS["wind"].index("air")
PAPER_WIND_KEYS, HELD_AIR = LAYOUTS["wind"][:_AIR_FLAG], LAYOUTS["wind"][_AIR_FLAG + 1 :]
# The air's keys (model = "dryden").
AIR_KEYS = ("mean_speed", "mean_direction", "w20", "altitude", "sigma", "length", "seed", "gusts")


@dataclass(frozen=True)
class Wind:
    """[wind]. model "paper": the paper's force, intensity s(t) = s0 + s1 sin(2 pi f_s t) along the
    direction chi(t) = chi0 + chi1 sin(2 pi f_chi t), scaled by force_uav, force_ee and torque.
    model "dryden": the air as a velocity field (docs/air.md, aerialmanip_cg/air.py), felt through
    [plant.drag]: a mean wind of mean_speed (m/s) toward mean_direction (rad), Dryden turbulence of
    MIL-HDBK-1797's low-altitude model at altitude (m) for w20 (m/s, the wind at 20 ft: severity) or
    of sigma (m/s) and length (m) given, drawn from seed, and 1-cosine gusts."""

    s0: float = 0.0
    s1: float = 0.0
    f_s: float = 0.0
    chi0: float = 0.0
    chi1: float = 0.0
    f_chi: float = 0.0
    force_uav: float = 0.0
    force_ee: float = 0.0
    torque: float = 0.0
    model: str = "paper"
    mean_speed: float = 0.0
    mean_direction: float = 0.0
    w20: float | None = None
    altitude: float | None = None
    sigma: np.ndarray | None = None
    length: np.ndarray | None = None
    seed: int = 0
    gusts: tuple[Gust, ...] = ()

    def __post_init__(self):
        w = "[wind]"
        for name in PAPER_WIND_KEYS + ("mean_speed", "mean_direction"):
            nonnegative = name in ("f_s", "f_chi", "mean_speed")
            _set(self, name, _number(w, name, getattr(self, name), nonnegative=nonnegative))
        _choice(w, "model", self.model, WIND_MODELS)
        for name in ("w20", "altitude"):
            if getattr(self, name) is not None:
                _set(self, name, _number(w, name, getattr(self, name), nonnegative=True))
        for name in ("sigma", "length"):
            if getattr(self, name) is not None:
                _set(self, name, _array(w, name, getattr(self, name), (3,), nonnegative=True))
        _set(self, "seed", _integer(w, "seed", self.seed, 0, 2**63 - 1))
        self._check_gusts(w)
        if self.model == "paper":
            given = [k for k in AIR_KEYS if getattr(self, k) != getattr(Wind, k, None) and k not in ("sigma", "length")]
            given += [k for k in ("sigma", "length") if getattr(self, k) is not None]
            if given:
                raise ScenarioError(f'{w}: {", ".join(repr(k) for k in given)} need model = "dryden" (the air)')
            return
        paper = [k for k in PAPER_WIND_KEYS if getattr(self, k) != 0.0]
        if paper:
            raise ScenarioError(
                f'{w}: model = "dryden" replaces the paper\'s force by the air\'s drag: remove '
                + ", ".join(repr(k) for k in paper)
            )
        self._check_turbulence(w)

    def _check_gusts(self, w: str) -> None:
        gusts = tuple(self.gusts)
        if len(gusts) > MAX_GUSTS or not all(isinstance(g, Gust) for g in gusts):
            raise ScenarioError(f"{w}: 'gusts' must hold at most {MAX_GUSTS} Gust objects")
        checked = []
        for i, g in enumerate(gusts):
            where = f"[wind.gusts[{i}]]"
            checked.append(
                Gust(
                    _number(where, "start", g.start, nonnegative=True),
                    _number(where, "duration", g.duration, positive=True),
                    _number(where, "amplitude", g.amplitude),
                    _number(where, "direction", g.direction),
                )
            )
        _set(self, "gusts", tuple(checked))

    def _check_turbulence(self, w: str) -> None:
        if self.w20 is not None and (self.sigma is not None or self.length is not None):
            raise ScenarioError(f"{w}: give severity (or w20) or sigma and length, not both")
        if (self.sigma is None) != (self.length is None):
            raise ScenarioError(f"{w}: 'sigma' and 'length' go together (m/s and m, [u, v, w])")
        if self.w20 is not None and self.altitude is None:
            lo, hi = LOW_ALTITUDE_M
            raise ScenarioError(
                f"{w}: a severity needs 'altitude' (m, {lo:.2f} to {hi:.1f}: MIL-HDBK-1797's low altitudes)"
            )
        if self.altitude is not None and self.w20 is None:
            raise ScenarioError(f"{w}: 'altitude' sets the turbulence of a severity: give 'severity' (or 'w20') too")
        if self.w20 is not None:
            try:
                low_altitude(self.w20, self.altitude)
            except ValueError as exc:
                raise ScenarioError(f"{w}: {exc}") from None
        if self.length is not None and not np.all(self.length > 0):
            raise ScenarioError(f"{w}: 'length' must be positive (m)")
        scales = self.turbulence_scales()
        if scales is not None and np.any(scales[0] > 0) and not self.mean_speed > 0:
            raise ScenarioError(
                f"{w}: Dryden turbulence needs mean_speed > 0 (Taylor's frozen turbulence carries it past the vehicle)"
            )

    @property
    def air(self) -> bool:
        """Whether the disturbance is the air's drag (model "dryden")."""
        return self.model == "dryden"

    @property
    def severity(self) -> str | None:
        """The name of w20 when it is one of MIL-HDBK-1797's three."""
        return next((k for k, v in SEVERITY_W20.items() if self.w20 is not None and abs(v - self.w20) < 1e-9), None)

    def turbulence_scales(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(sigma, length) of the turbulence, m/s and m, [u, v, w]; None when there is none."""
        if self.w20 is not None:
            return low_altitude(self.w20, self.altitude)
        if self.sigma is not None and np.any(self.sigma > 0):
            return self.sigma, self.length
        return None

    def check_step(self, h: float) -> None:
        """ScenarioError unless the turbulence's filters on the step h are finite numbers."""
        scales = self.turbulence_scales()
        if scales is not None:
            try:
                forming_filters(*scales, self.mean_speed, h)
            except ValueError as exc:
                raise ScenarioError(f"[wind]: {exc}") from None

    def rows(self, h: float, n: int, seed: int | None = None) -> np.ndarray:
        """The air at the vehicle at steps 0..n-1 of h (aerialmanip_cg/air.rows), drawn with seed (the
        table's by default)."""
        rng = np.random.default_rng(self.seed if seed is None else seed)
        return air_rows(self.mean_speed, self.mean_direction, self.turbulence_scales(), self.gusts, h, n, rng)

    def values(self) -> dict[str, float]:
        """The generated wind block: the paper's entries, the air flag; the held air is the driver's."""
        out = {name: getattr(self, name) for name in PAPER_WIND_KEYS}
        return {**out, "air": 1.0 if self.air else 0.0, **dict.fromkeys(HELD_AIR, 0.0)}

    def bounds(self) -> tuple[float, float, float]:
        """sup |d|, sup |d_e|, sup |d_omega| over time (exact: s(t) reaches |s0| + |s1|). The air's
        drag has none: it grows with the vehicle's motion through the air, and Gaussian turbulence
        is unbounded (inf: the gain conditions cannot hold)."""
        if self.air:
            return math.inf, math.inf, math.inf
        s = abs(self.s0) + abs(self.s1)
        return abs(self.force_uav) * s, abs(self.force_ee) * s, abs(self.torque) * s


@dataclass(frozen=True)
class Drag:
    """[plant.drag]: the vehicle's rotor drag per newton of thrust (1/(m/s)) and body drag
    (N s^2/m^2), per body axis, the end-effector's and each link's at its centre of mass
    (N s^2/m^2, isotropic; the links' on the truth plant with [plant.links]): derive/drag.py,
    derive/plant.py link_drag."""

    rotor: np.ndarray = field(default_factory=lambda: np.zeros(3))
    body: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ee: float = 0.0
    links: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        w = "[plant.drag]"
        _set(self, "rotor", _array(w, "rotor", self.rotor, (3,), nonnegative=True))
        _set(self, "body", _array(w, "body", self.body, (3,), nonnegative=True))
        _set(self, "ee", _number(w, "ee", self.ee, nonnegative=True))
        _set(self, "links", _array(w, "links", self.links, (3,), nonnegative=True))

    def values(self) -> dict[str, float]:
        out = {f"rotor_{a}": self.rotor[i] for i, a in enumerate(AXES)}
        out.update({f"body_{a}": self.body[i] for i, a in enumerate(AXES)})
        out.update({f"link_{i + 1}": c for i, c in enumerate(self.links)})
        return {**out, "ee": self.ee}


@dataclass(frozen=True)
class InitialState:
    """Nominal state plus a uniform perturbation in [-spread, spread], drawn with seed."""

    nominal: np.ndarray
    spread: np.ndarray = field(default_factory=lambda: np.zeros(18))
    seed: int = 0

    def __post_init__(self):
        w = "[initial]"
        _set(self, "nominal", _array(w, "nominal state", self.nominal, (18,)))
        _set(self, "spread", _array(w, "spread", self.spread, (18,), nonnegative=True))
        _set(self, "seed", _integer(w, "seed", self.seed, 0))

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

    def __post_init__(self):
        w = "[simulation]"
        for name in ("duration", "step", "max_step", "rtol", "atol"):
            _set(self, name, _number(w, name, getattr(self, name), positive=True))
        _set(self, "transient", _number(w, "transient", self.transient, nonnegative=True))
        _choice(w, "integrator", self.integrator, INTEGRATORS)
        _choice(w, "control", self.control, CONTROLS)
        _set(self, "output_every", _integer(w, "output_every", self.output_every, 1))
        if self.control == "sampled" and self.integrator != "rk4":
            raise ScenarioError(f'{w}: \'control = "sampled"\' needs integrator = "rk4" (fixed rate)')
        if self.step > self.duration:
            raise ScenarioError(f"{w}: 'step' ({self.step}) is longer than 'duration' ({self.duration})")


def check_name(name: Any) -> str:
    """A scenario name, which names its output folder: refused unless it is a plain file name."""
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ScenarioError(
            f"'name' must be 1 to 100 letters, digits, '.', '_' or '-' (not starting with '.'), got {name!r}: "
            "it names the output folder"
        )
    return name


def check_controller(controller: Any) -> str:
    """controller, if the core serves it; ScenarioError naming the ones it does."""
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise ScenarioError(
            f"'controller' must be one of {list(CONTROLLERS)} or, in a scenario file, a controller module (.py), "
            f"got {controller!r}"
        )
    return controller


@dataclass(frozen=True)
class Scenario:
    """A closed-loop run: the true plant, the controller (its gains, limits and its model of the
    plant), the reference, the wind, the initial state and the integration.

    controller_model is the plant the controller is computed with ([controller_model]); None
    (the default) means the controller knows the true plant. It is kept as given when the plant
    is replaced: a changed plant with the same controller is a model mismatch.

    uncertainty and requirements are the [uncertainty] and [requirements] tables as written: what
    a verdict on the design covers and what each run must meet. aerialmanip_cg.uncertainty reads
    them (uncertainty_of), against this scenario.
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
    arm: str = DEFAULT_ARM
    controller: str = DEFAULT_CONTROLLER
    controller_model: Plant | None = None
    links: Links | None = None
    rotors: Rotors | None = None
    sensing: Sensing | None = None
    drag: Drag | None = None
    uncertainty: dict = field(default_factory=dict, hash=False)
    requirements: dict = field(default_factory=dict, hash=False)

    def __post_init__(self):
        check_name(self.name)
        if not isinstance(self.arm, str) or self.arm not in ARMS:
            raise ScenarioError(
                f"'arm' must be one of {list(ARMS)} or, in a scenario file, an arm file (.toml or .urdf), "
                f"got {self.arm!r}"
            )
        check_controller(self.controller)
        if isinstance(self.gains, Gains) and type(self.gains).controller != self.controller:
            raise ScenarioError(
                f"the gains are controller '{type(self.gains).controller}''s, the scenario's controller is "
                f"'{self.controller}' (Scenario.with_controller converts them)"
            )
        for f in ("uncertainty", "requirements"):
            if not isinstance(getattr(self, f), dict):
                raise ScenarioError(f"[{f}] must be a table, got {type(getattr(self, f)).__name__}")
        for f, kind in (
            ("plant", Plant),
            ("gains", Gains),
            ("limits", Limits),
            ("reference", Reference),
            ("wind", Wind),
            ("initial", InitialState),
            ("simulation", Simulation),
        ):
            if not isinstance(getattr(self, f), kind):
                raise ScenarioError(f"{f} must be a {kind.__name__}, got {type(getattr(self, f)).__name__}")
        if self.controller_model is None:
            _set(self, "controller_model", self.plant)
        elif not isinstance(self.controller_model, Plant):
            raise ScenarioError(f"controller_model must be a Plant, got {type(self.controller_model).__name__}")
        for f, kind in (("links", Links), ("rotors", Rotors), ("sensing", Sensing), ("drag", Drag)):
            if not isinstance(getattr(self, f), (kind, type(None))):
                raise ScenarioError(f"{f} must be a {kind.__name__} or None, got {type(getattr(self, f)).__name__}")
        if self.links is not None:
            self.links.values(self.link_lengths, self.link_directions)  # rods need axis-aligned links
        sim = self.simulation
        if self.truth_plant and sim.integrator != "rk4":
            raise ScenarioError('[plant.links], [rotors] and [sensing] need [simulation] integrator = "rk4"')
        if self.wind.air and sim.integrator != "rk4":
            raise ScenarioError(
                '[wind] model = "dryden" needs [simulation] integrator = "rk4": the air is held over each step'
            )
        if self.wind.air and self.drag is None:
            raise ScenarioError(
                '[wind] model = "dryden" needs [plant.drag]: the air acts through the drag coefficients'
            )
        if self.drag is not None and np.any(self.drag.links > 0) and self.links is None:
            raise ScenarioError(
                "[plant.drag] 'links' is the drag of the truth plant's massive links: it needs [plant.links]"
            )
        if self.drag is not None and not self.wind.air:
            raise ScenarioError(
                '[plant.drag] acts through the air: set [wind] model = "dryden" (mean_speed = 0 for still air)'
            )
        if self.sensing is not None and sim.control != "sampled":
            raise ScenarioError('[sensing] needs [simulation] control = "sampled": the controller measures once a step')
        if self.rotors is not None and self.rotors.time_constant < sim.step:
            raise ScenarioError(
                f"[rotors]: 'time_constant' ({self.rotors.time_constant} s) is shorter than the step "
                f"({sim.step} s): RK4 cannot follow the motors; use step <= {self.rotors.time_constant}"
            )

    @property
    def link_lengths(self) -> np.ndarray:
        """Each link's length (m), in the arm's order: the plant's l entry its description names."""
        return np.array([self.plant.l[int(n[1]) - 1] for n in ARMS[self.arm]["lengths"]])

    @property
    def link_directions(self) -> tuple:
        """Each link's direction in its own frame (the arm's description)."""
        return ARMS[self.arm]["directions"]

    @property
    def truth_plant(self) -> bool:
        """Whether the simulated plant has effects beyond the paper's model (docs/truth_plant.md)."""
        return self.links is not None or self.rotors is not None or self.sensing is not None

    def with_changes(self, **tables) -> "Scenario":
        """A copy with some tables replaced (e.g. gains=replace(s.gains, eps=0.05))."""
        return replace(self, **tables)

    def with_controller(self, controller: str) -> "Scenario":
        """A copy under another controller: the gains it shares with this one keep their values,
        the others take their declared defaults."""
        cls = GAINS[check_controller(controller)]
        shared = {k: v for k, v in self.gains.values().items() if k in cls.names()}
        return replace(self, controller=controller, gains=cls(**shared, saturation=self.gains.saturation))


# --- the TOML file ------------------------------------------------------------------------------

_REQUIRED = object()


class _Table:
    """One TOML table: its keys by name, with defaults, and the unknown ones reported."""

    def __init__(self, data: Any, where: str, top: bool = False):
        if not isinstance(data, dict):
            raise ScenarioError(f"{where} must be a table")
        self.data, self.where, self.used, self.top = data, where, set(), top

    def get(self, key: str, default: Any = _REQUIRED) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is _REQUIRED:
                raise ScenarioError(f"{self.where}: missing key '{key}'")
            return default
        return self.data[key]

    def table(self, key: str, default: Any = _REQUIRED) -> "_Table":
        where = f"[{key}]" if self.top else f"{self.where[:-1]}.{key}]"
        return _Table(self.get(key, default), where)

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise ScenarioError(f"{self.where}: unknown key(s) {', '.join(repr(k) for k in unknown)}")


def _built(t: _Table, make):
    """make() with the table's name in place of the dataclass's own in its messages."""
    try:
        return make()
    except ScenarioError as exc:
        msg = str(exc)
        for own in ("[plant]", "[reference.sines]"):
            if msg.startswith(own) and t.where != own:
                msg = t.where + msg[len(own) :]
        raise ScenarioError(msg) from None


def _plant(t: _Table, base: Plant | None = None, described: tuple[dict, str] | None = None) -> Plant:
    """[plant], or with base the [controller_model] table: any subset of the [plant] keys, the
    others taken from base. described: what the arm's URDF describes of the plant, and the file
    (pairs.described): those values come from it (_described)."""
    keys = [f.name for f in fields(Plant)]
    defaults = {k: getattr(base, k) for k in keys} if base is not None else {"g": G_DEFAULT}
    file, where = described if described is not None else ({}, "")

    def value(k: str):
        return _described(t, k, file[k], where) if k in file else t.get(k, defaults.get(k, _REQUIRED))

    plant = _built(t, lambda: Plant(**{k: value(k) for k in keys}))
    t.done()
    return plant


def _links(t: _Table, described: tuple[dict, str] | None) -> "_Table | None":
    """[plant.links], or the inertials of the arm's URDF: a table that gives the same is taken,
    one that gives others is refused unless it is [plant.links_override] (_described)."""
    file = described[0].get("links") if described is not None else None
    if "links_override" in t.data:
        if file is None or "links" in t.data:
            raise ScenarioError(
                f"{t.where[:-1]}.links_override] overrides a URDF's link inertials, and "
                + ("this arm's file gives none: write [plant.links]" if file is None else "[plant.links] is given too")
            )
        return t.table("links_override")
    if file is None:
        return t.table("links", None) if "links" in t.data else None
    from_file = _Table(file, f"{described[1]} (its links' inertials)")
    if "links" in t.data:
        given = t.table("links")
        if not _same_table(given.data, file):
            raise ScenarioError(
                f"{given.where}: {given.data} but {described[1]} gives {file} (the URDF describes the links): leave "
                "the table out to take the file's, or name it [plant.links_override] to fly others"
            )
    return from_file


def _same(a: Any, b: Any) -> bool:
    """Whether two values of a table are equal numbers to rounding (of the same shape)."""
    try:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=1e-9, atol=1e-12))


def _same_table(a: dict, b: dict) -> bool:
    """Whether two tables have the same keys and equal values to rounding (_same)."""
    return set(a) == set(b) and all(_same(a[k], b[k]) for k in a)


def _described(t: _Table, key: str, value: Any, where: str) -> Any:
    """A value the arm's URDF (where) describes: taken from it where the table leaves it out or
    gives the same; the table's '<key>_override' where it has one; refused, with both values,
    where it gives another. A URDF's geometry is never replaced without a word."""
    override = f"{key}_override"
    if override in t.data:
        if key in t.data:
            raise ScenarioError(f"{t.where}: give '{key}' or '{override}', not both")
        return t.get(override)
    if key in t.data and not _same(t.get(key), value):
        raise ScenarioError(
            f"{t.where}: '{key}' = {t.get(key)!r} but {where} gives {value} (the URDF describes the arm): leave "
            f"'{key}' out to take the file's, or write '{override}' to fly another value"
        )
    return value


def _fields(t: _Table, cls, required: tuple[str, ...] = ()) -> dict:
    """The table's values of cls's fields: required ones must be there, others default."""
    out = {}
    for f in fields(cls):
        if f.name in required:
            out[f.name] = t.get(f.name)
        elif f.name in t.data:
            out[f.name] = t.get(f.name)
    return out


def _reference(t: _Table) -> Reference:
    raw = t.get("sines", [])
    if not isinstance(raw, list):
        raise ScenarioError(f"{t.where}: 'sines' must be an array of tables")
    sines = []
    for i, item in enumerate(raw):
        s = _Table(item, f"{t.where[:-1]}.sines[{i}]]")
        sines.append(
            Sine(
                axis=s.get("axis"),
                amplitude=s.get("amplitude"),
                frequency=s.get("frequency"),
                phase=s.get("phase", 0.0),
                where=s.where,
            )
        )
        s.done()
    ref = Reference(p_e0=t.get("p_e0"), p=t.get("p", [0.0, 0.0, 0.0]), psi=t.get("psi", 0.0), sines=tuple(sines))
    t.done()
    return ref


def _wind(t: _Table) -> Wind:
    """[wind], its severity ("light", "moderate", "severe") read as MIL-HDBK-1797's w20 and its
    [[wind.gusts]] as Gust objects."""
    values = _fields(t, Wind)
    values.pop("gusts", None)
    if "severity" in t.data:
        severity = _choice(t.where, "severity", t.get("severity"), tuple(SEVERITY_W20))
        if "w20" in t.data:
            raise ScenarioError(f"{t.where}: give 'severity' or 'w20', not both")
        values["w20"] = SEVERITY_W20[severity]
    raw = t.get("gusts", [])
    if not isinstance(raw, list):
        raise ScenarioError(f"{t.where}: 'gusts' must be an array of tables ([[wind.gusts]])")
    gusts = []
    for i, item in enumerate(raw[: MAX_GUSTS + 1]):
        g = _Table(item, f"[wind.gusts[{i}]]")
        gusts.append(Gust(*(g.get(k) for k in ("start", "duration", "amplitude")), g.get("direction", 0.0)))
        g.done()
    wind = Wind(**values, gusts=tuple(gusts))
    t.done()
    return wind


def _initial(t: _Table) -> InitialState:
    nominal = [_array(t.where, k, t.get(k, [0.0, 0.0, 0.0]), (3,)) for k in STATE_BLOCKS]
    spread_table = t.table("spread", {})
    spread = [_array(spread_table.where, k, spread_table.get(k, [0.0, 0.0, 0.0]), (3,)) for k in STATE_BLOCKS]
    spread_table.done()
    if any(np.any(s < 0) for s in spread):
        raise ScenarioError(f"{spread_table.where}: spreads must be non-negative")
    init = InitialState(nominal=np.concatenate(nominal), spread=np.concatenate(spread), seed=t.get("seed", 0))
    t.done()
    return init


def _simple(t: _Table, cls, required: tuple[str, ...] = ()):
    obj = cls(**_fields(t, cls, required))
    t.done()
    return obj


def default_name(source: str) -> str:
    """The file's stem made into a valid name (characters outside the name pattern become '_')."""
    stem = re.sub(r"[^A-Za-z0-9._-]", "_", Path(source).stem).lstrip(".") or "scenario"
    return stem[:100]


def parse_scenario(data: dict, source: str = "<scenario>") -> Scenario:
    """A Scenario from the parsed TOML document."""
    top = _Table(data, source, top=True)
    name = top.get("name", default_name(source))
    top.get("description", "")
    # A file names its arm and controller relative to itself; a document from Python, relative to
    # the working folder.
    base = Path(source).parent if not source.startswith("<") else Path.cwd()
    try:
        arm, controller = pairs.resolve(top.get("arm", DEFAULT_ARM), top.get("controller", DEFAULT_CONTROLLER), base)
    except pairs.PairError as exc:
        raise ScenarioError(str(exc)) from None
    sections = {
        key: top.table(key, {} if key == "gains" else _REQUIRED) for key in ("plant", "gains", "limits", "reference")
    }
    described = pairs.described(arm)
    links = _links(sections["plant"], described)
    drag = sections["plant"].table("drag") if "drag" in sections["plant"].data else None
    rotors = top.table("rotors", None) if "rotors" in data else None
    sensing = top.table("sensing", None) if "sensing" in data else None
    model = top.table("controller_model", {})
    wind = top.table("wind", {})
    initial = top.table("initial", {})
    simulation = top.table("simulation", {"duration": 20.0})
    declared = {key: top.table(key, {}).data for key in ("uncertainty", "requirements")}
    top.done()
    plant = _plant(sections["plant"], described=described)
    return Scenario(
        name=check_name(name),
        plant=plant,
        controller_model=_plant(model, base=plant) if "controller_model" in data else None,
        gains=_simple(sections["gains"], GAINS[controller]),
        limits=_simple(sections["limits"], Limits, ("T_max", "K_Q")),
        reference=_reference(sections["reference"]),
        wind=_wind(wind),
        initial=_initial(initial),
        simulation=_simple(simulation, Simulation, ("duration",)),
        source=source,
        arm=arm,
        controller=controller,
        links=_simple(links, Links, ("mass",)) if links is not None else None,
        rotors=_simple(rotors, Rotors, ("arm_length", "torque_per_thrust", "f_max", "time_constant"))
        if rotors is not None
        else None,
        sensing=_simple(sensing, Sensing) if sensing is not None else None,
        drag=_simple(drag, Drag) if drag is not None else None,
        uncertainty=copy.deepcopy(declared["uncertainty"]),
        requirements=copy.deepcopy(declared["requirements"]),
    )


def _plain(value: Any) -> Any:
    """A table field as TOML writes it: arrays as (nested) lists of floats, numbers as Python's."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _table_of(obj, skip: tuple[str, ...] = ()) -> dict:
    values = {f.name: getattr(obj, f.name) for f in fields(obj) if f.name not in skip}
    return {k: _plain(v) for k, v in values.items() if v is not None}


def scenario_document(s: Scenario, description: str = "") -> dict:
    """The TOML document of a scenario, every value written out: parse_scenario of it gives s back
    (tests/test_uncertainty.py holds the two to that)."""
    doc: dict[str, Any] = {"name": s.name}
    if description:
        doc["description"] = description
    doc["arm"] = pairs.reference("arm", s.arm)
    doc["controller"] = pairs.reference("controller", s.controller)
    doc["plant"] = _table_of(s.plant)
    if s.links is not None:
        doc["plant"]["links"] = _table_of(s.links)
    if s.drag is not None:
        doc["plant"]["drag"] = _table_of(s.drag)
    _as_described(doc["plant"], pairs.described(s.arm))
    if s.controller_model is not s.plant:
        doc["controller_model"] = _table_of(s.controller_model)
    doc["gains"] = _table_of(s.gains)
    doc["limits"] = _table_of(s.limits)
    ref = s.reference
    doc["reference"] = {"p_e0": _plain(ref.p_e0), "p": _plain(ref.p), "psi": ref.psi}
    if ref.sines:
        doc["reference"]["sines"] = [_table_of(sine, skip=("where",)) for sine in ref.sines]
    doc["wind"] = _wind_table(s.wind)
    init = s.initial
    doc["initial"] = {k: init.nominal[3 * i : 3 * i + 3].tolist() for i, k in enumerate(STATE_BLOCKS)}
    doc["initial"]["seed"] = init.seed
    doc["initial"]["spread"] = {k: init.spread[3 * i : 3 * i + 3].tolist() for i, k in enumerate(STATE_BLOCKS)}
    doc["simulation"] = _table_of(s.simulation)
    if s.rotors is not None:
        doc["rotors"] = _table_of(s.rotors)
    if s.sensing is not None:
        doc["sensing"] = _table_of(s.sensing)
    if s.uncertainty:
        doc["uncertainty"] = copy.deepcopy(s.uncertainty)
    if s.requirements:
        doc["requirements"] = copy.deepcopy(s.requirements)
    return doc


def _wind_table(wind: Wind) -> dict:
    """[wind] as a file writes it: the model's own keys, a severity by its name."""
    if not wind.air:
        return {k: getattr(wind, k) for k in PAPER_WIND_KEYS}
    out = {"model": wind.model, "mean_speed": wind.mean_speed, "mean_direction": wind.mean_direction}
    if wind.w20 is not None:
        out.update({"severity": wind.severity} if wind.severity else {"w20": wind.w20})
        out["altitude"] = wind.altitude
    for key in ("sigma", "length"):
        if getattr(wind, key) is not None:
            out[key] = _plain(getattr(wind, key))
    out["seed"] = wind.seed
    if wind.gusts:
        out["gusts"] = [{k: getattr(g, k) for k in ("start", "duration", "amplitude", "direction")} for g in wind.gusts]
    return out


def _as_described(plant: dict, described: tuple[dict, str] | None) -> None:
    """[plant] as a scenario of a URDF arm writes it (_described, _links): a value the file
    describes is left out where it is the file's, and is an override where it is not."""
    if described is None:
        return
    file = dict(described[0])
    for key in [k for k in plant if k in file and file[k] is not None]:
        value = plant.pop(key)
        if key == "links":
            if not _same_table(value, file[key]):
                plant["links_override"] = value
        elif not _same(value, file[key]):
            plant[f"{key}_override"] = value


def scenario_toml(s: Scenario, header: str = "", description: str = "") -> str:
    """The scenario as a TOML file, after header (each line written as a comment)."""
    import tomli_w

    comments = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    return comments + tomli_w.dumps(scenario_document(s, description))


def read_toml(path: str | Path, what: str = "scenario") -> dict:
    """The parsed TOML document at path; ScenarioError naming the file otherwise."""
    from aerialmanip_cg.files import regular_file

    try:
        path = regular_file(Path(path), f"{what} file")
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the {what} file ({exc.strerror})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(f"{path}: the {what} file is larger than {MAX_FILE_BYTES // 1024} KiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: the {what} file is not UTF-8 text") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ScenarioError(f"{path}: the {what} file is nested too deeply") from None


def load_scenario(source: str | Path | dict) -> Scenario:
    """A validated scenario from a TOML file, the name of a shipped scenario ("default", "paper",
    `aerialmanip-cg scenarios` lists them), a TOML document as a string, or a parsed dict."""
    if isinstance(source, dict):
        return parse_scenario(source, "<dict>")
    if isinstance(source, str) and "\n" in source:
        try:
            data = tomllib.loads(source)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"<string>: not valid TOML ({exc})") from None
        return parse_scenario(data, "<string>")
    from aerialmanip_cg.builtin import resolve

    path = resolve(source, "scenarios")
    data = read_toml(path)
    try:
        return parse_scenario(data, str(path))
    except ScenarioError as exc:
        msg = str(exc)
        raise ScenarioError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None
