"""The uncertainty a verdict covers and what each run must meet: [uncertainty] and [requirements].

A scenario's [uncertainty] table and a campaign's [dispersions] are one grammar (docs/campaigns.md):
a dotted path into the scenario ("plant.m", "reference.sines[0].phase", "plant.J_uav" with a
relative factor) and a distribution. A drawn value is put into its table, which is rebuilt by its
constructor and so checked as a value typed into a file is. [requirements] and a campaign's
[failure] bound the run metrics (docs/gain_conditions.md):

    a run fails  iff  a guard stopped it  or  a metric crosses its bound.

The robustness margin of a run is the smallest of its guards' margins (computed in C at every
step, simulate.h) and its requirements' margins, each normalized by its own threshold; it is
negative iff the run fails.
"""

import copy
import math
import re
from dataclasses import dataclass, replace
from statistics import NormalDist
from typing import Any

import numpy as np

from aerialmanip_cg.core import CONTROLLERS
from aerialmanip_cg.scenario import (
    Drag,
    Limits,
    Links,
    Plant,
    Rotors,
    Scenario,
    ScenarioError,
    Wind,
)
from aerialmanip_cg.simulation import METRICS

# The streams of run i's random numbers: SeedSequence(seed, spawn_key=(i, stream)).
INITIAL_STREAM, DESIGN_STREAM, NOISE_STREAM, AIR_STREAM = 0, 1, 2, 3
DISTRIBUTIONS = ("uniform", "normal", "truncnormal", "loguniform", "choice")
# Requirements bound each metric from above, except these, bounded from below.
LOWER_BOUNDED = ("v_c_min", "guard_margin")
# A normal distribution is checked at mean +- this many standard deviations at load time.
NORMAL_REACH = 6.0

# Dispersible keys of each scenario table. plant.* changes the true plant only; controller_model.*
# the controller's model; vectors and matrices take a component index or a relative factor.
PLANT_KEYS = tuple(Plant.__dataclass_fields__)
_KEYS = {
    "plant": PLANT_KEYS,
    "controller_model": PLANT_KEYS,
    # Every controller's gains; a scenario disperses its own controller's (dispersion).
    "gains": tuple(dict.fromkeys(g["name"] for c in CONTROLLERS.values() for g in c["gains"])),
    "limits": tuple(Limits.__dataclass_fields__),
    "wind": tuple(k for k in Wind.__dataclass_fields__ if k not in ("model", "seed")),
    "drag": tuple(Drag.__dataclass_fields__),
    "reference": ("p_e0", "p", "psi", "sines"),
    "links": tuple(Links.__dataclass_fields__),
    "rotors": tuple(k for k in Rotors.__dataclass_fields__ if k != "layout"),
    "sensing": ("noise_std", "delay"),
    # The nominal initial state (a component, x = (p, theta, q, p_dot, theta_dot, q_dot)); the
    # spread's uniform draw is added to it as always.
    "initial": ("nominal",),
}
# The unit of each dispersible key (docs/reference.md, which tests/test_reference.py holds to this).
_PLANT_UNITS = {"M": "kg", "J_uav": "kg m^2", "m": "kg", "p_b": "m", "l": "m", "g": "m/s^2"}
_STATE_UNITS = ("m",) * 3 + ("rad",) * 6 + ("m/s",) * 3 + ("rad/s",) * 6
UNITS = {
    "plant": _PLANT_UNITS,
    "controller_model": _PLANT_UNITS,
    "gains": {g["name"]: g["unit"] for c in CONTROLLERS.values() for g in c["gains"]},
    "limits": {"T_max": "N", "K_Q": "1", "v_c_min": "N", "max_pitch": "rad"},
    "wind": {
        "s0": "1",
        "s1": "1",
        "f_s": "Hz",
        "chi0": "rad",
        "chi1": "rad",
        "f_chi": "Hz",
        "force_uav": "N",
        "force_ee": "N",
        "torque": "N m",
        "mean_speed": "m/s",
        "mean_direction": "rad",
        "w20": "m/s",
        "altitude": "m",
        "sigma": "m/s",
        "length": "m",
        "start": "s",
        "duration": "s",
        "amplitude": "m/s",
        "direction": "rad",
    },
    "drag": {"rotor": "1/(m/s) per N", "body": "N s^2/m^2", "ee": "N s^2/m^2", "links": "N s^2/m^2"},
    "reference": {"p_e0": "m", "p": "m", "psi": "rad", "amplitude": "m", "frequency": "Hz", "phase": "rad"},
    "links": {"mass": "kg", "com": "1", "inertia": "kg m^2"},
    "rotors": {"arm_length": "m", "torque_per_thrust": "m", "f_min": "N", "f_max": "N", "time_constant": "s"},
    "sensing": {"delay": "control periods"},
}


def unit_of(d: "Dispersion") -> str:
    """The unit of a dispersion's drawn value ("x nominal" for a relative factor)."""
    if d.relative:
        return "x nominal"
    if d.key in ("nominal", "noise_std"):  # a component of a state vector
        return _STATE_UNITS[d.index]
    return UNITS[d.table][d.sub if d.key in _LISTS else d.key]


# The truth plant's tables (docs/truth_plant.md): a path names the links as in the file.
_TABLE_PATHS = {"plant.links.": "links.", "plant.drag.": "drag."}
# Keys that take whole numbers, dispersed by a choice of them.
_INTEGER_KEYS = {("sensing", "delay")}
_SINE_KEYS = ("amplitude", "frequency", "phase")
# The keys that are lists of tables, a dispersion naming one table's field: reference.sines[k].phase.
_LISTS = {"sines": ("reference", _SINE_KEYS), "gusts": ("wind", ("start", "duration", "amplitude", "direction"))}
_PATH = re.compile(r"^(?P<table>\w+)\.(?P<key>\w+)(?:\[(?P<index>\d+)\])?(?:\.(?P<sub>\w+))?$")


class UncertaintyError(ScenarioError):
    """An [uncertainty], [dispersions], [requirements] or [failure] table that cannot be used."""


_NORMAL = NormalDist()
_std_normal_ppf = np.vectorize(_NORMAL.inv_cdf, otypes=[float])


def std_normal_cdf(x: float) -> float:
    """Phi(x) through erfc, which keeps its relative digits in the lower tail (erf does not)."""
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def _truncated_ppf(u: np.ndarray, a: float, b: float) -> np.ndarray:
    """The inverse CDF of the standard normal truncated to [a, b]: Phi^-1(Phi(a) + u (Phi(b) -
    Phi(a))), computed on the side of zero where Phi keeps its digits (the mirror image when
    a > 0, where Phi(a) is close to 1)."""
    if a > 0:
        return -_truncated_ppf(1.0 - u, -b, -a)
    low, high = std_normal_cdf(a), std_normal_cdf(b)
    q = np.clip(low + u * (high - low), np.nextafter(0.0, 1.0), np.nextafter(1.0, 0.0))
    return np.clip(_std_normal_ppf(q), a, b)


@dataclass(frozen=True)
class Distribution:
    """A distribution of one number: the value is ppf(u) for u uniform in (0, 1)."""

    kind: str
    params: tuple[tuple[str, Any], ...]

    def get(self, name: str) -> Any:
        return dict(self.params)[name]

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The inverse CDF, so that every sampling design (random, Sobol, LHS) maps the same way."""
        u = np.clip(np.asarray(u, dtype=float), 2.0**-53, 1.0 - 2.0**-53)  # ppf(0) of a normal is -inf
        p = dict(self.params)
        if self.kind == "uniform":
            return p["low"] + u * (p["high"] - p["low"])
        if self.kind == "normal":
            return p["mean"] + p["std"] * _std_normal_ppf(u)
        if self.kind == "truncnormal":
            a, b = (p["low"] - p["mean"]) / p["std"], (p["high"] - p["mean"]) / p["std"]
            return np.clip(p["mean"] + p["std"] * _truncated_ppf(u, a, b), p["low"], p["high"])
        if self.kind == "loguniform":
            return np.exp(math.log(p["low"]) + u * (math.log(p["high"]) - math.log(p["low"])))
        values = np.asarray(p["values"], dtype=float)
        return values[np.minimum((u * len(values)).astype(int), len(values) - 1)]

    def reach(self) -> tuple[float, ...]:
        """Values that bound every draw (both ends; mean +- NORMAL_REACH std for a normal)."""
        p = dict(self.params)
        if self.kind == "normal":
            return p["mean"] - NORMAL_REACH * p["std"], p["mean"] + NORMAL_REACH * p["std"]
        if self.kind == "choice":
            return tuple(p["values"])
        return p["low"], p["high"]


@dataclass(frozen=True)
class Dispersion:
    """One dispersed scenario parameter: its dotted path, distribution and form.

    relative: the drawn number multiplies the nominal value (a scalar, a whole vector or the
    inertia matrix); otherwise it replaces the value (a scalar or one component).
    """

    name: str
    table: str
    key: str
    index: int | None
    sub: str | None
    distribution: Distribution
    relative: bool

    def nominal(self, scenario: Scenario) -> Any:
        table = getattr(scenario, self.table)
        if self.key in _LISTS:
            return getattr(getattr(table, self.key)[self.index], self.sub)
        value = getattr(table, self.key)
        return value if self.index is None else value[self.index]

    def changes(self, value: float, base: Scenario, pending: dict) -> None:
        """Record in pending (field values by table) what the drawn value changes in base's table."""
        nominal = self.nominal(base)
        new = np.asarray(nominal, dtype=float) * value if self.relative else value
        fields = pending.setdefault(self.table, {})
        if self.key in _LISTS:
            items = fields.setdefault(self.key, list(getattr(getattr(base, self.table), self.key)))
            items[self.index] = replace(items[self.index], **{self.sub: float(new)})
        elif self.index is not None:
            vector = np.array(fields.get(self.key, getattr(getattr(base, self.table), self.key)), dtype=float)
            vector[self.index] = float(new)
            fields[self.key] = vector
        else:
            fields[self.key] = new if np.ndim(new) else float(new)


class Reader:
    """One table of the campaign file: typed reads, and unknown keys reported by name."""

    def __init__(self, data: Any, where: str):
        if not isinstance(data, dict):
            raise UncertaintyError(f"{where} must be a table")
        self.data, self.where, self.used = data, where, set()

    def get(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                raise UncertaintyError(f"{self.where}: missing key '{key}'")
            return default
        return self.data[key]

    def number(self, key: str, default: Any = ..., *, positive: bool = False) -> float:
        value = self.get(key, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise UncertaintyError(f"{self.where}: '{key}' must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise UncertaintyError(f"{self.where}: '{key}' must be positive, got {value!r}")
        return float(value)

    def integer(self, key: str, default: Any = ..., *, minimum: int = 0, maximum: int | None = None) -> int:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise UncertaintyError(f"{self.where}: '{key}' must be an integer >= {minimum}, got {value!r}")
        if maximum is not None and value > maximum:
            raise UncertaintyError(f"{self.where}: '{key}' must be at most {maximum}, got {value}")
        return value

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise UncertaintyError(f"{self.where}: unknown key(s) {', '.join(repr(k) for k in unknown)}")


def distribution_of(r: Reader) -> tuple[Distribution, bool]:
    kind = r.get("distribution")
    if kind not in DISTRIBUTIONS:
        raise UncertaintyError(f"{r.where}: 'distribution' must be one of {', '.join(DISTRIBUTIONS)}, got {kind!r}")
    relative = r.get("relative", False)
    if not isinstance(relative, bool):
        raise UncertaintyError(f"{r.where}: 'relative' must be true or false, got {relative!r}")
    scale = r.get("scale", None)
    if scale is not None:
        # scale = [a, b]: a uniform factor in [a, b] of the nominal value.
        ok = isinstance(scale, list) and len(scale) == 2
        ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in scale)
        if kind != "uniform" or not ok or "low" in r.data or "high" in r.data:
            raise UncertaintyError(f"{r.where}: 'scale' is [low, high] of a uniform factor, alone, got {scale!r}")
        params = {"low": float(scale[0]), "high": float(scale[1])}
        relative = True
    elif kind == "uniform":
        params = {"low": r.number("low"), "high": r.number("high")}
    elif kind == "normal":
        params = {"mean": r.number("mean"), "std": r.number("std", positive=True)}
    elif kind == "truncnormal":
        params = {
            "mean": r.number("mean"),
            "std": r.number("std", positive=True),
            "low": r.number("low"),
            "high": r.number("high"),
        }
    elif kind == "loguniform":
        params = {"low": r.number("low", positive=True), "high": r.number("high", positive=True)}
    else:
        values = r.get("values")
        if (
            not isinstance(values, list)
            or not values
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in values)
        ):
            raise UncertaintyError(f"{r.where}: 'values' must be a non-empty list of finite numbers, got {values!r}")
        params = {"values": [float(v) for v in values]}
    if "low" in params and not params["low"] < params["high"]:
        raise UncertaintyError(f"{r.where}: 'low' must be below 'high', got {params['low']} and {params['high']}")
    r.done()
    return Distribution(kind, tuple(params.items())), relative


def dispersion(name: str, value: Any, base: Scenario, where: str) -> Dispersion:
    path = name
    for written, table_path in _TABLE_PATHS.items():
        if isinstance(name, str) and name.startswith(written):
            path = table_path + name[len(written) :]
    m = _PATH.fullmatch(path) if isinstance(path, str) else None
    if m is None:
        raise UncertaintyError(f'{where}: {name!r} is not a dotted path such as "plant.m" or "reference.p_e0[2]"')
    table, key, sub = m["table"], m["key"], m["sub"]
    index = int(m["index"]) if m["index"] is not None else None
    if table not in _KEYS:
        raise UncertaintyError(f"{where}: '{name}': table '{table}' cannot be dispersed (one of {', '.join(_KEYS)})")
    shown = "plant.links" if table == "links" else table
    keys = type(base.gains).names() if table == "gains" else _KEYS[table]
    if key not in keys:
        owner = f" of controller '{base.controller}'" if table == "gains" else ""
        raise UncertaintyError(f"{where}: '{name}': [{shown}]{owner} has no key '{key}' (one of {', '.join(keys)})")
    if getattr(base, table) is None:
        raise UncertaintyError(f"{where}: '{name}': the scenario has no [{shown}] table to disperse; add one")
    if key not in _LISTS and getattr(getattr(base, table), key) is None:
        raise UncertaintyError(
            f"{where}: '{name}': the scenario leaves '{key}' to its default; write it out to disperse"
        )
    if key in _LISTS:
        n, subs = len(getattr(getattr(base, table), key)), _LISTS[key][1]
        if index is None or index >= n or sub not in subs:
            raise UncertaintyError(
                f"{where}: '{name}': one of {table}.{key}[k].{'|'.join(subs)} with k < {n} "
                f"(the scenario's [[{table}.{key}]])"
            )
    elif sub is not None:
        raise UncertaintyError(f"{where}: '{name}': '{key}' has no fields")
    distribution, relative = distribution_of(Reader(value, f"{where} '{name}'"))
    if (table, key) in _INTEGER_KEYS and (
        distribution.kind != "choice" or relative or not all(float(v).is_integer() for v in distribution.get("values"))
    ):
        raise UncertaintyError(f"{where}: '{name}' takes whole numbers: disperse it with a choice of integer values")
    d = Dispersion(name, table, key, index, sub, distribution, relative)
    shape = np.shape(getattr(getattr(base, table), key)) if key not in _LISTS else ()
    if index is not None and key not in _LISTS and (len(shape) != 1 or index >= shape[0]):
        raise UncertaintyError(f"{where}: '{name}': '{key}' has no component {index} (shape {shape})")
    if index is None and shape and not relative:
        raise UncertaintyError(
            f"{where}: '{name}' is a {'x'.join(map(str, shape))} array: disperse one component "
            f"('{table}.{key}[0]') or give a relative factor (scale = [0.8, 1.2])"
        )
    return d


def run_rng(seed: int, run: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(run, stream)))


def run_seed(seed: int, run: int, stream: int) -> int:
    """A non-negative 63-bit integer seed for run `run`'s stream (the sensing noise's [sensing] seed)."""
    return int(np.random.SeedSequence(seed, spawn_key=(run, stream)).generate_state(1, np.uint64)[0] >> np.uint64(1))


def with_noise_seed(scenario: Scenario, seed: int, run: int) -> Scenario:
    """scenario with run `run`'s own sensing noise seed (when it has [sensing]) and turbulence seed
    (in the air, from SeedSequence(seed, (run, AIR_STREAM)))."""
    if scenario.sensing is None and not scenario.wind.air:
        return scenario
    # Only a seed changes, and run_seed's is valid: the copies keep their checked (and packed)
    # tables rather than build and check every table again, a third of a verdict run's Python.
    out = copy.copy(scenario)
    if scenario.sensing is not None:
        object.__setattr__(out, "sensing", _reseeded(scenario.sensing, run_seed(seed, run, NOISE_STREAM)))
    if scenario.wind.air:
        object.__setattr__(out, "wind", _reseeded(scenario.wind, run_seed(seed, run, AIR_STREAM)))
    return out


def _reseeded(table, seed: int):
    """A copy of a checked table with another seed (a non-negative 63-bit integer, run_seed's)."""
    out = copy.copy(table)
    object.__setattr__(out, "seed", seed)
    return out


def seeded(scenario: Scenario, seed: int, run: int) -> tuple[Scenario, np.ndarray]:
    """Run `run` of `seed` from its scenario (the drawn values already in): its noise seed and its
    initial state, drawn in the scenario's [initial.spread] from SeedSequence(seed, (run, 0))."""
    scenario = with_noise_seed(scenario, seed, run)
    return scenario, scenario.initial.draw_with(run_rng(seed, run, INITIAL_STREAM))


def value_matrix(dispersions: tuple["Dispersion", ...], unit: np.ndarray) -> np.ndarray:
    """Dispersed values of points of the unit cube (n, d): each column through its inverse CDF."""
    out = np.empty(unit.shape, dtype=float)
    for j, d in enumerate(dispersions):
        out[:, j] = d.distribution.ppf(unit[:, j])
    return out


def values_at(dispersions: tuple["Dispersion", ...], unit: np.ndarray) -> list[dict[str, float]]:
    """Dispersed values of points of the unit cube (one row each, one column per dispersion), by name."""
    names = [d.name for d in dispersions]
    return [dict(zip(names, map(float, row), strict=True)) for row in value_matrix(dispersions, unit)]


def _canonical(d: Dispersion) -> tuple:
    return (d.table, d.key, d.index, d.sub)


def parse_dispersions(table: Any, base: Scenario, where: str) -> tuple[Dispersion, ...]:
    """The dispersions of a table of them (a scenario's [uncertainty], a campaign's [dispersions]),
    each checked against base, with no value dispersed twice under two spellings."""
    r = Reader(table, where)
    out = tuple(dispersion(k, v, base, where) for k, v in r.data.items())
    seen: dict[tuple, str] = {}
    for d in out:
        key = _canonical(d)
        whole = (d.table, d.key, None, None)
        clash = seen.get(key) or (seen.get(whole) if d.index is not None else None)
        if clash is None and d.index is None and d.key not in _LISTS:
            clash = next((n for k, n in seen.items() if k[:2] == key[:2]), None)
        if clash is not None:
            raise UncertaintyError(f"{where}: '{d.name}' and '{clash}' disperse the same value")
        seen[key] = d.name
    check_reach(base, out, where)
    return out


def apply(base: Scenario, dispersions: tuple[Dispersion, ...], values: dict[str, float], where: str) -> Scenario:
    """base with the drawn values in their tables, each changed table rebuilt by its constructor
    (the scenario parser's checks); UncertaintyError names a draw that makes an invalid scenario.
    plant.* changes leave the controller's model as it was."""
    pending: dict[str, dict] = {}
    try:
        for d in dispersions:
            d.changes(values[d.name], base, pending)  # a sine is rebuilt here, with its checks
        tables = {}
        for table, fields in pending.items():
            for key in _LISTS:
                if key in fields:
                    fields[key] = tuple(fields[key])
            tables[table] = replace(getattr(base, table), **fields)
        return replace(base, **tables)
    except ScenarioError as exc:
        drawn = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
        raise UncertaintyError(f"{where} ({drawn}) makes an invalid scenario: {exc}") from None


def nominal_values(base: Scenario, dispersions: tuple[Dispersion, ...]) -> dict[str, float]:
    """The values that leave base as it is: 1 for a relative factor, the nominal value otherwise."""
    return {d.name: (1.0 if d.relative else float(d.nominal(base))) for d in dispersions}


def check_reach(base: Scenario, dispersions: tuple[Dispersion, ...], where: str) -> None:
    """Each dispersion alone at the values that bound its draws must make a valid scenario."""
    nominal = nominal_values(base, dispersions)
    for d in dispersions:
        for value in d.distribution.reach():
            try:
                apply(base, dispersions, {**nominal, d.name: value}, "a draw")
            except UncertaintyError as exc:
                hint = " (a truncnormal bounds the draws)" if d.distribution.kind == "normal" else ""
                raise UncertaintyError(
                    f"{where} '{d.name}' can draw {value:.6g}, which makes an invalid "
                    f"scenario{hint}: {str(exc).split(': ', 2)[-1]}"
                ) from None


def parse_requirements(table: Any, where: str) -> dict[str, float]:
    """Bounds on the run metrics ([requirements], a campaign's [failure]): metric name -> bound."""
    r = Reader(table, where)
    bounds = {k: r.number(k, None) for k in METRICS}
    r.done()
    return {k: v for k, v in bounds.items() if v is not None}


def violated(metrics: dict[str, float], requirements: dict[str, float]) -> list[str]:
    """The requirements a run's metrics fail, each as 'metric = value > bound' (or < for a lower
    bound; a metric that is not finite fails its bound)."""
    out = []
    for key, bound in requirements.items():
        value = metrics[key]
        lower = key in LOWER_BOUNDED
        if not math.isfinite(value) or (value < bound if lower else value > bound):
            out.append(f"{key} = {value:.6g} {'<' if lower else '>'} {bound:g}")
    return out


def failed(status: str, metrics: dict[str, float], requirements: dict[str, float]) -> bool:
    """A run fails when it stopped early (a guard) or a metric crosses its bound."""
    return status != "completed" or bool(violated(metrics, requirements))


def requirement_margins(
    guard_margin: np.ndarray, metrics: dict[str, np.ndarray], requirements: dict[str, float]
) -> dict[str, np.ndarray]:
    """Each requirement's normalized margin over runs: (bound - value) / |bound| ((value - bound) /
    |bound| for a lower bound; |bound| = 1 when it is 0), each scaled by its own bound only;
    -inf where the metric of a run no guard stopped is not finite. Negative iff the run fails it
    (a value at its bound holds, as in failed())."""
    stopped = np.asarray(guard_margin, dtype=float) < 0
    out = {}
    for key, bound in requirements.items():
        value = np.asarray(metrics[key], dtype=float)
        scale = abs(bound) if bound != 0 else 1.0
        m = (value - bound) / scale if key in LOWER_BOUNDED else (bound - value) / scale
        # A metric that is not finite fails the run (-inf), unless a guard stopped it first: then
        # the guard's margin, already negative, says how far it went.
        out[key] = np.where(np.isfinite(value), m, np.where(stopped, np.inf, -np.inf))
    return out


def margins(guard_margin: np.ndarray, metrics: dict[str, np.ndarray], requirements: dict[str, float]) -> np.ndarray:
    """The robustness margin of runs: the smallest of the guard margin (itself the smallest of the
    guards' margins) and the requirements' margins. Negative iff the run fails."""
    out = np.array(guard_margin, dtype=float, copy=True)
    for m in requirement_margins(guard_margin, metrics, requirements).values():
        out = np.minimum(out, m)
    return out


def margin_of(metrics: dict[str, float], requirements: dict[str, float]) -> float:
    """The robustness margin of one run from its metrics (margins)."""
    arrays = {k: np.array([v], dtype=float) for k, v in metrics.items()}
    return float(margins(arrays["guard_margin"], arrays, requirements)[0])


@dataclass(frozen=True)
class Uncertainty:
    """What a verdict on a scenario covers: its [uncertainty] dispersions, its initial state drawn
    uniformly in [initial.spread], and the [requirements] each run must meet."""

    scenario: Scenario
    dispersions: tuple[Dispersion, ...]
    requirements: dict[str, float]

    @property
    def parameters(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dispersions)

    @property
    def initial_axes(self) -> np.ndarray:
        """The state components with a spread: the initial state's share of the search space."""
        return np.flatnonzero(self.scenario.initial.spread > 0)

    def scenario_for(self, values: dict[str, float]) -> Scenario:
        return apply(self.scenario, self.dispersions, values, f"{self.scenario.name}: [uncertainty] draw")

    def random_numbers(self, seed: int, runs: range) -> tuple[np.ndarray, np.ndarray]:
        """The random numbers draw() turns into runs `runs`: the dispersions' unit-cube points
        (n, d) and the initial state's offsets from its nominal, U(-1, 1) x spread (n, 18)."""
        d, spread = len(self.dispersions), self.scenario.initial.spread
        unit, offsets = np.empty((len(runs), d)), np.empty((len(runs), spread.size))
        for i, k in enumerate(runs):
            unit[i] = run_rng(seed, k, DESIGN_STREAM).random(d)
            offsets[i] = run_rng(seed, k, INITIAL_STREAM).uniform(-1.0, 1.0, spread.size) * spread
        return unit, offsets

    def draw(self, seed: int, run: int) -> tuple[Scenario, np.ndarray, dict[str, float]]:
        """Run `run` of the random draws with `seed`, as a certificate and a campaign with
        sampling = "random" draw it: (scenario, initial state, dispersed values)."""
        unit = run_rng(seed, run, DESIGN_STREAM).random(len(self.dispersions))
        values = values_at(self.dispersions, unit[None])[0]
        scenario, x0 = seeded(self.scenario_for(values), seed, run)
        return scenario, x0, values


def uncertainty_of(scenario: Scenario) -> Uncertainty:
    """The scenario's declared uncertainty and requirements, checked (UncertaintyError names a
    bad entry)."""
    source = scenario.source or scenario.name
    dispersions = parse_dispersions(dict(scenario.uncertainty), scenario, f"{source}: [uncertainty]")
    requirements = parse_requirements(dict(scenario.requirements), f"{source}: [requirements]")
    return Uncertainty(scenario, dispersions, requirements)
