"""tune: robust gains. The design that tracks best over draws of the declared uncertainty, with
none of them failing, then certified on fresh draws (docs/gain_conditions.md).

The search runs over the logarithms of the controller's gains (less the ones held fixed), in a
box from 1/100 of the smaller to 100 times the larger of the scenario's value and the declared
default, inside each gain's declared range (eps and eps_bar at most 1). Every candidate flies
the same N_design draws of [uncertainty] and [initial.spread] (common random numbers, so
candidates differ by their gains alone), half of them with the initial state at a random vertex
of its box, where the falsifier finds failures first. Its score is the objective,
the p95 of ee_error_max over those runs, when none fails and every run keeps a robustness margin
of at least MARGIN_BUFFER (room for the draws the design set does not hold, which the falsifier
looks for); 0.5 m plus the shortfall when one comes closer; otherwise 1 m plus the fraction that
failed and the depth of the worst margin, so that the search is led back to zero failures.
Candidates that are not locally stable, or whose RK4 step exceeds RK4_FRACTION of the largest
stable one, score above every candidate that flies. CMA-ES searches the box from the scenario's
gains and, in the first round, from the declared defaults too (half the candidates each).

The best design is then put to verify_gains (a certificate on fresh draws and the falsifier).
When that fails, the failing draws and the falsifier's counterexamples join the design draws,
their number doubles, and the search runs again (at most ROUNDS times): the repetitive scenario
design of Campi and Garatti. Each round certifies on a seed of its own (certificate_seed), which
no design step has used: the failures of round k join the design, so round k + 1 may not certify
on them. Each round's certificate holds at 1 - beta / rounds, so that the one that passes holds
at 1 - beta whichever round it was (the union bound). The written file records the seeds
(gains/provenance.py), and verify-gains refuses to certify it on its design's.
"""

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from aerialmanip_cg.files import atomic_write
from aerialmanip_cg.gains import provenance
from aerialmanip_cg.gains.bounds import arm_poses, reference_bounds
from aerialmanip_cg.gains.certificate import BETA
from aerialmanip_cg.gains.falsify import BUDGET
from aerialmanip_cg.gains.report import Report
from aerialmanip_cg.gains.stability import local_stability, sample_indices
from aerialmanip_cg.gains.verify import verify_gains
from aerialmanip_cg.packing import pack_runs, with_gains
from aerialmanip_cg.runs import run_outcomes, widest_lanes
from aerialmanip_cg.scenario import Gains, Scenario, ScenarioError
from aerialmanip_cg.uncertainty import uncertainty_of

RK4_FRACTION = 0.8
BOX = 100.0
OBJECTIVE = "ee_error_max"
MARGIN_BUFFER = 0.02
N_DESIGN = 64
ROUNDS = 4
EVALUATIONS = 200  # candidates per round
# The seed streams (gains/provenance.py): the design draws', and each round's certificate's, apart
# from each other and from verify-gains' default seeds (0, 1, ...).
_DESIGN_SEED = 10**9
_CERTIFICATE_SEED = 2 * 10**9
MAX_ROUNDS = 100


@dataclass
class TuneResult:
    passed: bool
    scenario: Scenario  # the input with the tuned gains (or the input when none was found)
    gains: Gains
    objective: float  # p95 of ee_error_max over the design draws (m)
    reason: str  # why no certified design was found, when passed is False
    evaluations: int
    report: Report | None = None
    kept: tuple[str, ...] = ()
    paper_ordering: bool = False
    design_draws: int = 0
    rounds: int = 0
    baseline: float = math.nan  # the input gains' objective on the same draws
    baseline_failures: int = 0
    baseline_draws: int = 0
    design_failures: int = 0  # of the tuned gains, on every design draw (the added ones too)
    tradeoff: list[tuple[str, float]] = field(default_factory=list)  # (where a candidate stood, best p95 there)
    notes: list[str] = field(default_factory=list)
    design_seeds: list[int] = field(default_factory=list)  # every draw the design saw is of these seeds
    certificate_seed: int = 0  # the last round's certificate's: no design step saw its draws
    rounds_allowed: int = ROUNDS  # beta is split over them


def _trial(s: Scenario, free: tuple[str, ...], z: np.ndarray) -> Scenario:
    return replace(s, gains=replace(s.gains, **{n: float(math.exp(v)) for n, v in zip(free, z, strict=True)}))


def certificate_seed(seed: int, round_: int) -> int:
    """The seed of round round_'s certificate (1, 2, ...): a stream of its own for every round."""
    return _CERTIFICATE_SEED + seed * MAX_ROUNDS + round_ - 1


def _design_draws(u, seed: int, start: int, stop: int) -> list[tuple[Scenario, np.ndarray]]:
    """Design draws start..stop-1: the odd ones with the initial state moved to a vertex of its box
    (each spread component at +-spread, the signs from the draw's own generator)."""
    out = []
    for k in range(start, stop):
        scenario, x0, _ = u.draw(_DESIGN_SEED + seed, k)
        if k % 2:
            rng = np.random.default_rng(np.random.SeedSequence(_DESIGN_SEED + seed, spawn_key=(k, 3)))
            x0 = scenario.initial.nominal + rng.choice((-1, 1), 18) * scenario.initial.spread
        out.append((scenario, x0))
    return out


def _box(x0: np.ndarray, defaults: np.ndarray, declared: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """The search box over the gains' logarithms: from 1/BOX of the smaller to BOX times the
    larger of the input and the declared default, inside each gain's declared range."""
    low = np.minimum(x0, defaults) - math.log(BOX)
    high = np.maximum(x0, defaults) + math.log(BOX)
    for i, g in enumerate(declared):
        if g["low"] > 0:
            low[i] = max(low[i], math.log(g["low"]))
        high[i] = min(high[i], math.log(g["high"]))
    return low, high


def _score(outcomes) -> tuple[float, str, float]:
    """(score, class, p95 objective over the runs that have it) of a candidate's design runs
    (module docstring); the class names where the candidate stands for the trade-off record."""
    failures = int(outcomes.failed.sum())
    values = outcomes.metrics[OBJECTIVE]
    finite = values[np.isfinite(values)]
    p95 = float(np.percentile(finite, 95)) if finite.size else math.inf
    if failures == 0:
        shortfall = MARGIN_BUFFER - float(outcomes.margin.min())
        if shortfall <= 0:
            return p95, "0 failed", p95
        return 0.5 + shortfall, f"0 failed, margin < {MARGIN_BUFFER:g}", p95
    depth = float(-np.clip(outcomes.margin, -1.0, 0.0).min())
    return 1.0 + failures / len(outcomes) + depth, f"{failures} failed", p95


def tune(
    scenario: Scenario,
    *,
    paper_ordering: bool = False,
    keep: tuple[str, ...] = (),
    seed: int = 0,
    design_draws: int = N_DESIGN,
    evaluations: int = EVALUATIONS,
    rounds: int = ROUNDS,
    budget: int = BUDGET,
    workers: int | None = None,
    progress=None,
) -> TuneResult:
    """Search the gains; see the module docstring for the objective, the constraints and the
    certificate. budget is the falsifier's."""
    import cma

    names = type(scenario.gains).names()
    unknown = sorted(set(keep) - set(names))
    if unknown:
        raise ScenarioError(f"--keep: no gain named {', '.join(unknown)} (one of {', '.join(names)})")
    if isinstance(rounds, bool) or not isinstance(rounds, int) or not 1 <= rounds <= MAX_ROUNDS:
        raise ScenarioError(f"--rounds must be from 1 to {MAX_ROUNDS}, got {rounds!r}")
    seen = provenance.seen_seeds(scenario)
    for k in range(1, rounds + 1):
        # A tuned input records what its own design saw: no round of this one may certify on it.
        provenance.check_independent(scenario, certificate_seed(seed, k), seen)
    free = tuple(n for n in names if n not in keep)
    if not free:
        raise ScenarioError("--keep holds every gain: there is nothing to tune")
    zero = [n for n in free if getattr(scenario.gains, n) <= 0]
    if zero:
        raise ScenarioError(
            f"tune searches the logarithm of each gain: {', '.join(zero)} = 0 cannot move; "
            "give it a positive value or --keep it"
        )
    declared = {g["name"]: g for g in type(scenario.gains).declared}
    u = uncertainty_of(scenario)
    bounds, t, pos = reference_bounds(scenario)
    poses = arm_poses(scenario, t, pos)
    if not poses["reachable"]:
        return TuneResult(False, scenario, scenario.gains, math.inf, poses["reason"], 0)
    idx = sample_indices(scenario, poses, 4)
    lanes = widest_lanes(scenario)
    x0 = np.log([getattr(scenario.gains, n) for n in free])
    defaults = np.log([declared[n]["default"] for n in free])
    low, high = _box(x0, defaults, [declared[n] for n in free])
    x0 = np.clip(x0, low, high)
    draws = _design_draws(u, seed, 0, design_draws)
    # The design draws planned once per round; each candidate writes only its gains (packing).
    flown = {"packed": pack_runs(draws)}
    count = 0
    seen: dict[str, float] = {}
    total = rounds * evaluations

    def evaluate(z: np.ndarray) -> float:
        nonlocal count
        count += 1
        if progress is not None:
            progress(min(count / total, 1.0))
        trial = _trial(scenario, free, z)
        g = trial.gains
        if paper_ordering and not g.eps_bar > g.eps:
            return 3.0 + math.log(g.eps / g.eps_bar + 1.0)
        local = local_stability(trial, poses, pos, idx)
        if local.spectral_abscissa >= 0:
            return 2.5 + min(local.spectral_abscissa, 1.0)
        if trial.simulation.integrator == "rk4" and trial.simulation.step > RK4_FRACTION * local.max_stable_rk4_step:
            return 2.0 + min(trial.simulation.step / local.max_stable_rk4_step, 1.0)
        packed = flown["packed"]
        runs = with_gains(packed, g) if packed is not None else [(replace(s, gains=g), x) for s, x in draws]
        score, where, p95 = _score(run_outcomes(runs, u.requirements, lanes=lanes, workers=workers))
        seen[where] = min(seen.get(where, math.inf), p95)
        return score

    base_runs = [(replace(s, gains=scenario.gains), x) for s, x in draws]
    baseline = run_outcomes(base_runs, u.requirements, lanes=lanes, workers=workers)
    base_failures, base_p95 = int(baseline.failed.sum()), _score(baseline)[2]
    best, report, tried, cert_seed = x0, None, 0, 0
    design_seeds = [_DESIGN_SEED + seed]
    for tried in range(1, rounds + 1):
        # CMA-ES takes seeds 1 .. 2^32 - 1 (0 is its clock); seed + tried for every seed below that.
        es_seed = 1 + (seed + tried - 1) % (2**32 - 1)
        options = {"bounds": [list(low), list(high)], "popsize": 12, "seed": es_seed, "verbose": -9}
        # The first round starts from the input and from the declared defaults, half the
        # candidates each, and keeps the better: an input far from good gains is repaired from
        # the defaults' side of the box. Later rounds start from the best so far.
        starts = [best] if tried > 1 or np.allclose(best, np.clip(defaults, low, high)) else [best, defaults]
        found = []
        for start in starts:
            es = cma.CMAEvolutionStrategy(np.clip(start, low, high), 0.5, options)
            es.optimize(evaluate, maxfun=max(evaluations // len(starts), 1))
            found.append((es.result.fbest, np.clip(es.result.xbest, low, high)))
        best = min(found, key=lambda f: f[0])[1]
        tuned = _trial(scenario, free, best)
        # Each round certifies on draws no design step has seen, at beta / rounds (module docstring).
        cert_seed = certificate_seed(seed, tried)
        report = verify_gains(tuned, maps=False, seed=cert_seed, beta=BETA / rounds, workers=workers, budget=budget)
        if report.passed:
            break
        # Repetitive scenario design: what failed joins the design draws, which double; this
        # round's certificate seed is then the design's, and the next round certifies on another.
        more = _design_draws(u, seed, len(draws), 2 * len(draws))
        failed = [u.draw(cert_seed, f.run)[:2] for f in report.certificate.failed[:16]]
        if tried < rounds:  # the next round's search sees them
            design_seeds.append(cert_seed)
        examples = [(ex.scenario, ex.x0) for ex in report.falsification.counterexamples]
        examples.append((report.falsification.worst.scenario, report.falsification.worst.x0))
        draws = draws + more + failed + examples
        flown["packed"] = pack_runs(draws)
    final = run_outcomes([(replace(s, gains=tuned.gains), x) for s, x in draws], u.requirements, lanes=lanes)
    failures, p95 = int(final.failed.sum()), _score(final)[2]
    result = TuneResult(
        passed=report.passed,
        scenario=tuned,
        gains=tuned.gains,
        objective=p95,
        reason="" if report.passed else f"after {tried} rounds the best design still fails: {report.verdict()}",
        evaluations=count,
        report=report,
        kept=tuple(keep),
        paper_ordering=paper_ordering,
        design_draws=len(draws),
        rounds=tried,
        baseline=base_p95,
        baseline_failures=base_failures,
        baseline_draws=len(base_runs),
        tradeoff=sorted(seen.items(), key=lambda kv: (int(kv[0].split()[0]), kv[0])),
        design_failures=failures,
        design_seeds=design_seeds,
        certificate_seed=cert_seed,
        rounds_allowed=rounds,
    )
    result.notes.append(f"{failures} of {len(draws)} design draws fail with the tuned gains")
    return result


def tuned_text(source: str, result: TuneResult) -> str:
    """The scenario file's text with only its [gains] values replaced (or a [gains] table added),
    edited as TOML with tomlkit, which keeps every comment and the layout of the rest; and a header
    that records the search, the certificate and the trade-off (an earlier tune's is replaced)."""
    import tomlkit

    lines = source.splitlines()
    while lines and lines[0].startswith(provenance.MARK):
        lines.pop(0)
    doc = tomlkit.parse("\n".join(lines) + "\n")
    if "gains" not in doc:
        doc["gains"] = tomlkit.table()
    table = doc["gains"]
    g = result.gains
    names = type(g).names()
    for key in [k for k in table if k not in (*names, "saturation")]:
        del table[key]  # a gain of another controller cannot be in a valid file; nothing else is
    for n in names:
        table[n] = float(getattr(g, n))
    table["saturation"] = g.saturation
    searched = ", ".join(n for n in names if n not in result.kept)
    tradeoff = "; ".join(f"{where}: {p * 1e3:.3g} mm" for where, p in result.tradeoff[:6] if math.isfinite(p))
    header = [
        f"{provenance.MARK} [gains] by `aerialmanip-cg tune`: CMA-ES over the log of {searched}",
        f"{provenance.MARK} (kept: {', '.join(result.kept) or 'none'}; eps_bar > eps required: "
        f"{'yes' if result.paper_ordering else 'no'}), {result.evaluations} candidates, {result.rounds} round(s),",
        f"{provenance.MARK} each on the same {result.design_draws} draws of [uncertainty] and [initial.spread].",
        f"{provenance.MARK} Objective, p95 of {OBJECTIVE} over them: {result.objective * 1e3:.4g} mm, "
        f"{result.design_failures} failed (the input gains on the first {result.baseline_draws}: "
        f"{result.baseline * 1e3:.4g} mm, {result.baseline_failures} failed).",
        f"{provenance.MARK} Trade-off seen (the best p95 of the candidates in each class): {tradeoff or 'none'}.",
    ]
    if result.report is not None:
        header += provenance.record_lines(result.design_seeds, result.certificate_seed, BETA, result.rounds_allowed)
        header.append(f"{provenance.MARK} verify-gains: {result.report.verdict()}")
    return "\n".join(header) + "\n" + tomlkit.dumps(doc)


def write_tuned(source_path: Path, result: TuneResult, out: Path) -> None:
    atomic_write(Path(out), tuned_text(Path(source_path).read_text(), result).encode())
