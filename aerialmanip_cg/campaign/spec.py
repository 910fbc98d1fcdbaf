"""Campaign files: a scenario, how many runs, the sampling design, the dispersed parameters with
their distributions, the failure thresholds and the acceptance (docs/campaigns.md).

Every run's scenario is the base scenario with the run's values in the tables their dotted paths
name, each changed table rebuilt by its constructor: a drawn value is checked exactly as a value
typed into a file is (the constructors hold the checks of the scenario parser).
"""

import copy
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aerialmanip_cg import uncertainty
from aerialmanip_cg.scenario import Scenario, ScenarioError, parse_scenario, read_toml
from aerialmanip_cg.uncertainty import Dispersion, Reader, UncertaintyError

SAMPLINGS = ("random", "sobol", "lhs")


class CampaignError(UncertaintyError):
    """A campaign file or request that cannot be used, with the reason."""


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
        """The base scenario with the dispersed values in their tables (uncertainty.apply);
        CampaignError names a bad draw."""
        where = f"{self.path}: {f'run {run}' if run is not None else 'a draw'}"
        try:
            return uncertainty.apply(self.scenario, self.dispersions, values, where)
        except UncertaintyError as exc:
            raise CampaignError(str(exc)) from None

    def failed(self, status: str, metrics: dict[str, float]) -> bool:
        """A run fails when it stopped early (a guard) or a metric crosses its [failure] bound."""
        return uncertainty.failed(status, metrics, self.failure)

    def resolved(self) -> dict:
        """The campaign as run: every choice explicit, the scenario document included."""
        return {
            "scenario": self.scenario_ref,
            # TOML, which keeps what JSON cannot (an infinite T_max): campaign.json is JSON.
            "scenario_toml": _toml(self.document),
            "runs": self.runs,
            "seed": self.seed,
            "sampling": self.sampling,
            "transient": self.transient,  # as the file gave it (None: the scenario's own)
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


def _toml(document: dict) -> str:
    import tomli_w

    return tomli_w.dumps(document)


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


# The largest campaign one file may ask for: the run table of 10 million runs is about 2 GB.
MAX_RUNS = 10_000_000


def parse_campaign(data: dict, path: str, document: dict | None = None) -> Campaign:
    """A Campaign from the parsed TOML document; document, when given, stands for the scenario
    file (a recorded campaign is rebuilt from campaign.json alone). CampaignError names what is
    wrong, in the campaign or in the dispersions' grammar."""
    try:
        return _parse_campaign(data, path, document)
    except UncertaintyError as exc:
        if isinstance(exc, CampaignError):
            raise
        raise CampaignError(str(exc)) from None


def _scenario_file(ref: str, path: str) -> Path:
    """The campaign's scenario: a file relative to the campaign file, or else, for a bare name, a
    shipped scenario of that name (as `simulate NAME` finds it)."""
    from aerialmanip_cg.builtin import resolve

    candidate = Path(path).parent / ref
    if candidate.exists() or Path(ref).suffix or len(Path(ref).parts) > 1:
        return candidate
    try:
        return resolve(ref, "scenarios")
    except ScenarioError as exc:
        raise CampaignError(f"{path}: 'scenario' {exc}") from None


def _parse_campaign(data: dict, path: str, document: dict | None) -> Campaign:
    top = Reader(data, path)
    scenario_rel = top.get("scenario")
    if not isinstance(scenario_rel, str) or not scenario_rel:
        raise CampaignError(f"{path}: 'scenario' must be the path of a scenario file, got {scenario_rel!r}")
    scenario_path = _scenario_file(scenario_rel, path)
    if document is None:
        document = read_toml(scenario_path)
    try:
        base = parse_scenario(document, str(scenario_path))
    except ScenarioError as exc:
        raise CampaignError(f"{path}: scenario {scenario_path}: {exc}") from None
    document = copy.deepcopy(document)
    model = base.controller_model
    document["controller_model"] = {k: np.asarray(getattr(model, k)).tolist() for k in uncertainty.PLANT_KEYS}
    runs = top.integer("runs", minimum=1, maximum=MAX_RUNS)
    seed = top.integer("seed", 0)
    sampling = top.get("sampling", "random")
    if sampling not in SAMPLINGS:
        raise CampaignError(f"{path}: 'sampling' must be one of {', '.join(SAMPLINGS)}, got {sampling!r}")
    transient = top.number("transient", None)
    if transient is not None:
        if transient < 0:
            raise CampaignError(f"{path}: 'transient' must be non-negative, got {transient}")
        document.setdefault("simulation", {"duration": base.simulation.duration})["transient"] = transient
        base = parse_scenario(document, str(scenario_path))
    if base.simulation.transient >= base.simulation.duration:
        raise CampaignError(
            f"{path}: the transient ({base.simulation.transient:g} s) is not shorter than the run "
            f"({base.simulation.duration:g} s): every metric would be empty"
        )
    dispersions = uncertainty.parse_dispersions(top.get("dispersions", {}), base, f"{path}: [dispersions]")
    failure = uncertainty.parse_requirements(top.get("failure", {}), f"{path}: [failure]")
    acceptance = Reader(top.get("acceptance", {}), f"{path}: [acceptance]")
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
        failure=failure,
        max_failure_probability=max_p,
    )
    return campaign


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign TOML file, or a shipped campaign by name (docs/campaigns.md)."""
    from aerialmanip_cg.builtin import resolve

    path = resolve(path, "campaigns")
    return parse_campaign(read_toml(path, "campaign"), str(path))
