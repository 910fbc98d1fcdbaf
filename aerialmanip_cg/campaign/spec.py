"""Campaign files: a scenario, how many runs, the sampling design, the dispersed parameters with
their distributions, the failure thresholds and the acceptance (docs/campaigns.md).

Every run's scenario is the base scenario with the run's values in the tables their dotted paths
name, each changed table rebuilt by its constructor: a drawn value is checked exactly as a value
typed into a file is (the constructors hold the checks of the scenario parser).
"""

import copy
import hashlib
import json
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from aerialmanip_cg.scenario import (
    GAIN_NAMES,
    Limits,
    Links,
    Plant,
    Rotors,
    Scenario,
    ScenarioError,
    Wind,
    parse_scenario,
    read_toml,
)
from aerialmanip_cg.simulation import METRICS

SAMPLINGS = ("random", "sobol", "lhs")
DISTRIBUTIONS = ("uniform", "normal", "truncnormal", "loguniform", "choice")
# [failure] bounds each metric from above, except v_c_min, bounded from below.
LOWER_BOUNDED = ("v_c_min",)
# A normal distribution is checked at mean +- this many standard deviations at load time.
NORMAL_REACH = 6.0

# Dispersible keys of each scenario table. plant.* changes the true plant only; controller_model.*
# the controller's model; vectors and matrices take a component index or a relative factor.
_PLANT_KEYS = tuple(Plant.__dataclass_fields__)
_KEYS = {
    "plant": _PLANT_KEYS,
    "controller_model": _PLANT_KEYS,
    "gains": GAIN_NAMES,
    "limits": tuple(Limits.__dataclass_fields__),
    "wind": tuple(Wind.__dataclass_fields__),
    "reference": ("p_e0", "p", "psi", "sines"),
    "links": tuple(Links.__dataclass_fields__),
    "rotors": tuple(k for k in Rotors.__dataclass_fields__ if k != "layout"),
    "sensing": ("noise_std", "delay"),
}
# The truth plant's tables (docs/truth_plant.md): a campaign names the links as in the file.
_TABLE_PATHS = {"plant.links.": "links."}
# Keys that take whole numbers, dispersed by a choice of them.
_INTEGER_KEYS = {("sensing", "delay")}
_SINE_KEYS = ("amplitude", "frequency", "phase")
_PATH = re.compile(r"^(?P<table>\w+)\.(?P<key>\w+)(?:\[(?P<index>\d+)\])?(?:\.(?P<sub>\w+))?$")


class CampaignError(ScenarioError):
    """A campaign file or request that cannot be used, with the reason."""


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
            return stats.norm.ppf(u, loc=p["mean"], scale=p["std"])
        if self.kind == "truncnormal":
            a, b = (p["low"] - p["mean"]) / p["std"], (p["high"] - p["mean"]) / p["std"]
            return stats.truncnorm.ppf(u, a, b, loc=p["mean"], scale=p["std"])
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
        if self.key == "sines":
            return getattr(table.sines[self.index], self.sub)
        value = getattr(table, self.key)
        return value if self.index is None else value[self.index]

    def changes(self, value: float, base: Scenario, pending: dict) -> None:
        """Record in pending (field values by table) what the drawn value changes in base's table."""
        nominal = self.nominal(base)
        new = np.asarray(nominal, dtype=float) * value if self.relative else value
        fields = pending.setdefault(self.table, {})
        if self.key == "sines":
            sines = fields.setdefault("sines", list(base.reference.sines))
            sines[self.index] = replace(sines[self.index], **{self.sub: float(new)})
        elif self.index is not None:
            vector = np.array(fields.get(self.key, getattr(getattr(base, self.table), self.key)), dtype=float)
            vector[self.index] = float(new)
            fields[self.key] = vector
        else:
            fields[self.key] = new if np.ndim(new) else float(new)


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file. scenario is the base; document its TOML, with the controller's
    model written out in full so that plant.* dispersions leave the controller as it was."""

    path: str
    scenario_ref: str  # as written in the campaign file, relative to it
    scenario_path: str
    document: dict
    scenario: Scenario
    runs: int
    seed: int
    sampling: str
    transient: float | None
    dispersions: tuple[Dispersion, ...]
    failure: dict[str, float]
    max_failure_probability: float | None

    @property
    def parameters(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dispersions)

    def scenario_for(self, values: dict[str, float], run: int | None = None) -> Scenario:
        """The base scenario with the dispersed values in their tables. Each changed table is
        rebuilt by its constructor, which checks it as the scenario parser does; CampaignError
        names a bad draw. plant.* changes leave the controller's model as it was."""
        pending: dict[str, dict] = {}
        for d in self.dispersions:
            d.changes(values[d.name], self.scenario, pending)
        try:
            tables = {}
            for table, fields in pending.items():
                if "sines" in fields:
                    fields["sines"] = tuple(fields["sines"])
                tables[table] = replace(getattr(self.scenario, table), **fields)
            return replace(self.scenario, **tables)
        except ScenarioError as exc:
            where = f"run {run}" if run is not None else "a draw"
            drawn = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
            raise CampaignError(f"{self.path}: {where} ({drawn}) makes an invalid scenario: {exc}") from None

    def failed(self, status: str, metrics: dict[str, float]) -> bool:
        """A run fails when it stopped early (a guard) or a metric crosses its [failure] bound."""
        if status != "completed":
            return True
        for key, bound in self.failure.items():
            value = metrics[key]
            if not math.isfinite(value) or (value < bound if key in LOWER_BOUNDED else value > bound):
                return True
        return False

    def resolved(self) -> dict:
        """The campaign as run: every choice explicit, the scenario document included."""
        return {
            "scenario": self.scenario_ref,
            "scenario_document": self.document,
            "runs": self.runs,
            "seed": self.seed,
            "sampling": self.sampling,
            "transient": self.scenario.simulation.transient,
            "dispersions": {
                d.name: {"distribution": d.distribution.kind, **dict(d.distribution.params), "relative": d.relative}
                for d in self.dispersions
            },
            "failure": self.failure,
            "acceptance": {"max_failure_probability": self.max_failure_probability},
        }

    def spec_hash(self) -> str:
        """SHA-256 of the resolved campaign: equal hashes, equal runs."""
        text = json.dumps(self.resolved(), sort_keys=True, default=_jsonable)
        return hashlib.sha256(text.encode()).hexdigest()


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


class _Reader:
    """One table of the campaign file: typed reads, and unknown keys reported by name."""

    def __init__(self, data: Any, where: str):
        if not isinstance(data, dict):
            raise CampaignError(f"{where} must be a table")
        self.data, self.where, self.used = data, where, set()

    def get(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                raise CampaignError(f"{self.where}: missing key '{key}'")
            return default
        return self.data[key]

    def number(self, key: str, default: Any = ..., *, positive: bool = False) -> float:
        value = self.get(key, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise CampaignError(f"{self.where}: '{key}' must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise CampaignError(f"{self.where}: '{key}' must be positive, got {value!r}")
        return float(value)

    def integer(self, key: str, default: Any = ..., *, minimum: int = 0, maximum: int | None = None) -> int:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise CampaignError(f"{self.where}: '{key}' must be an integer >= {minimum}, got {value!r}")
        if maximum is not None and value > maximum:
            raise CampaignError(f"{self.where}: '{key}' must be at most {maximum}, got {value}")
        return value

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise CampaignError(f"{self.where}: unknown key(s) {', '.join(repr(k) for k in unknown)}")


# The largest campaign one file may ask for: the run table of 10 million runs is about 2 GB.
MAX_RUNS = 10_000_000


def _distribution(r: _Reader) -> tuple[Distribution, bool]:
    kind = r.get("distribution")
    if kind not in DISTRIBUTIONS:
        raise CampaignError(f"{r.where}: 'distribution' must be one of {', '.join(DISTRIBUTIONS)}, got {kind!r}")
    relative = r.get("relative", False)
    if not isinstance(relative, bool):
        raise CampaignError(f"{r.where}: 'relative' must be true or false, got {relative!r}")
    scale = r.get("scale", None)
    if scale is not None:
        # scale = [a, b]: a uniform factor in [a, b] of the nominal value.
        ok = isinstance(scale, list) and len(scale) == 2 and all(isinstance(v, (int, float)) for v in scale)
        if kind != "uniform" or not ok or "low" in r.data or "high" in r.data:
            raise CampaignError(f"{r.where}: 'scale' is [low, high] of a uniform factor, alone, got {scale!r}")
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
            raise CampaignError(f"{r.where}: 'values' must be a non-empty list of finite numbers, got {values!r}")
        params = {"values": [float(v) for v in values]}
    if "low" in params and not params["low"] < params["high"]:
        raise CampaignError(f"{r.where}: 'low' must be below 'high', got {params['low']} and {params['high']}")
    r.done()
    return Distribution(kind, tuple(params.items())), relative


def _dispersion(name: str, value: Any, base: Scenario, where: str) -> Dispersion:
    path = name
    for written, table_path in _TABLE_PATHS.items():
        if isinstance(name, str) and name.startswith(written):
            path = table_path + name[len(written) :]
    m = _PATH.match(path) if isinstance(path, str) else None
    if m is None:
        raise CampaignError(f'{where}: \'{name}\' is not a dotted path such as "plant.m" or "reference.p_e0[2]"')
    table, key, sub = m["table"], m["key"], m["sub"]
    index = int(m["index"]) if m["index"] is not None else None
    if table not in _KEYS:
        raise CampaignError(f"{where}: '{name}': table '{table}' cannot be dispersed (one of {', '.join(_KEYS)})")
    shown = "plant.links" if table == "links" else table
    if key not in _KEYS[table]:
        raise CampaignError(f"{where}: '{name}': [{shown}] has no key '{key}' (one of {', '.join(_KEYS[table])})")
    if getattr(base, table) is None:
        raise CampaignError(f"{where}: '{name}': the scenario has no [{shown}] table to disperse; add one")
    if key != "sines" and getattr(getattr(base, table), key) is None:
        raise CampaignError(f"{where}: '{name}': the scenario leaves '{key}' to its default; write it out to disperse")
    if key == "sines":
        n = len(base.reference.sines)
        if index is None or index >= n or sub not in _SINE_KEYS:
            raise CampaignError(
                f"{where}: '{name}': a sine is reference.sines[k].{'|'.join(_SINE_KEYS)} with k < {n} "
                "(the scenario's [[reference.sines]])"
            )
    elif sub is not None:
        raise CampaignError(f"{where}: '{name}': '{key}' has no fields")
    distribution, relative = _distribution(_Reader(value, f"{where} '{name}'"))
    if (table, key) in _INTEGER_KEYS and (
        distribution.kind != "choice" or relative or not all(float(v).is_integer() for v in distribution.get("values"))
    ):
        raise CampaignError(f"{where}: '{name}' takes whole numbers: disperse it with a choice of integer values")
    d = Dispersion(name, table, key, index, sub, distribution, relative)
    shape = np.shape(getattr(getattr(base, table), key)) if key != "sines" else ()
    if index is not None and key != "sines" and (len(shape) != 1 or index >= shape[0]):
        raise CampaignError(f"{where}: '{name}': '{key}' has no component {index} (shape {shape})")
    if index is None and shape and not relative:
        raise CampaignError(
            f"{where}: '{name}' is a {'x'.join(map(str, shape))} array: disperse one component "
            f"('{table}.{key}[0]') or give a relative factor (scale = [0.8, 1.2])"
        )
    return d


def _check_reach(campaign: Campaign) -> None:
    """Each dispersion alone at the values that bound its draws must make a valid scenario."""
    nominal = {d.name: (1.0 if d.relative else float(d.nominal(campaign.scenario))) for d in campaign.dispersions}
    for d in campaign.dispersions:
        for value in d.distribution.reach():
            try:
                campaign.scenario_for({**nominal, d.name: value})
            except CampaignError as exc:
                hint = " (a truncnormal bounds the draws)" if d.distribution.kind == "normal" else ""
                raise CampaignError(
                    f"{campaign.path}: [dispersions] '{d.name}' can draw {value:.6g}, which makes an invalid "
                    f"scenario{hint}: {str(exc).split(': ', 2)[-1]}"
                ) from None


def parse_campaign(data: dict, path: str, document: dict | None = None) -> Campaign:
    """A Campaign from the parsed TOML document; document, when given, stands for the scenario
    file (a recorded campaign is rebuilt from campaign.json alone)."""
    top = _Reader(data, path)
    scenario_rel = top.get("scenario")
    if not isinstance(scenario_rel, str) or not scenario_rel:
        raise CampaignError(f"{path}: 'scenario' must be the path of a scenario file, got {scenario_rel!r}")
    scenario_path = Path(path).parent / scenario_rel
    if document is None:
        document = read_toml(scenario_path)
    try:
        base = parse_scenario(document, str(scenario_path))
    except ScenarioError as exc:
        raise CampaignError(f"{path}: scenario {scenario_path}: {exc}") from None
    document = copy.deepcopy(document)
    model = base.controller_model
    document["controller_model"] = {k: np.asarray(getattr(model, k)).tolist() for k in _PLANT_KEYS}
    runs = top.integer("runs", minimum=1, maximum=MAX_RUNS)
    seed = top.integer("seed", 0)
    sampling = top.get("sampling", "random")
    if sampling not in SAMPLINGS:
        raise CampaignError(f"{path}: 'sampling' must be one of {', '.join(SAMPLINGS)}, got {sampling!r}")
    transient = top.number("transient", None)
    if transient is not None:
        if transient < 0:
            raise CampaignError(f"{path}: 'transient' must be non-negative, got {transient}")
        document.setdefault("simulation", {})["transient"] = transient
        base = parse_scenario(document, str(scenario_path))
    disp = _Reader(top.get("dispersions", {}), "[dispersions]")
    dispersions = tuple(_dispersion(k, v, base, f"{path}: [dispersions]") for k, v in disp.data.items())
    disp.used.update(disp.data)
    failure_table = _Reader(top.get("failure", {}), f"{path}: [failure]")
    failure = {k: failure_table.number(k, None) for k in METRICS}
    failure_table.done()
    acceptance = _Reader(top.get("acceptance", {}), f"{path}: [acceptance]")
    max_p = acceptance.number("max_failure_probability", None)
    if max_p is not None and not 0 <= max_p <= 1:
        raise CampaignError(f"{path}: [acceptance] 'max_failure_probability' must be in [0, 1], got {max_p}")
    acceptance.done()
    top.done()
    campaign = Campaign(
        path=path,
        scenario_ref=scenario_rel,
        scenario_path=str(scenario_path),
        document=document,
        scenario=base,
        runs=runs,
        seed=seed,
        sampling=sampling,
        transient=transient,
        dispersions=dispersions,
        failure={k: v for k, v in failure.items() if v is not None},
        max_failure_probability=max_p,
    )
    _check_reach(campaign)
    return campaign


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign TOML file, or a shipped campaign by name (docs/campaigns.md)."""
    from aerialmanip_cg.builtin import resolve

    path = resolve(path, "campaigns")
    return parse_campaign(read_toml(path, "campaign"), str(path))
