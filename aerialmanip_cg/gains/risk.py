"""The failure probability over the declared uncertainty, down to 1e-7, with an honest error.

A certificate bounds P(fail) from above (gains/certificate.py); it cannot tell 1e-5 from 1e-7,
and plain Monte Carlo needs about 10 / P runs for a coefficient of variation (CoV) of 0.3. The
rare-event methods of OpenTURNS (the `risk` extra) need thousands:

- subset: subset simulation (Au and Beck 2001, ot.SubsetSampling). P is a product of conditional
  probabilities P0 of nested events {margin < t_k}; each level's threshold t_k is a quantile of
  Markov chains started from the previous level's failures, until t_k reaches 0. Its CoV counts
  the chains' correlation (the gamma factors).
- ce: cross-entropy importance sampling (ot.PhysicalSpaceCrossEntropyImportanceSampling). The
  standard normal density is shifted, step by step, towards the failure set; P is the
  importance-weighted mean of the failures on the last step. Only its mean moves: a density whose
  spread also shrinks (OpenTURNS's standard-space variant) gives importance weights that grow
  without bound into a failure set that reaches to infinity, so estimates with no finite variance
  (measured on benchmarks/bench_risk.py's wind threshold at 1e-6: a mean 0.43 times the truth,
  and 2 of 7 intervals holding it; shifted only, the estimates are unbiased).
- mc: plain Monte Carlo with the exact (Clopper-Pearson) interval, the baseline.

The space is the falsifier's unit cube (packing.UnitCube), reached from the standard normal
space these methods work in by u = Phi(z) on each axis, so a standard normal z is a draw of the
declared uncertainty. The limit state is the run's robustness margin (uncertainty.margins),
negative iff the run fails. It is the smallest of the guards' and requirements' margins, each
scaled by its own threshold, so no guard is masked in it.

The error. One run of a method gives an estimate and the method's own CoV, which assumes what
does not quite hold: subset simulation treats its levels as independent, and cross-entropy its
last step as plain importance sampling. Both understate the spread: on the linear limit state of
tests/test_risk.py at 1e-6, subset simulation's 0.355 against a spread of 0.397 (200 repetitions)
and cross-entropy's 0.113 against 0.118 (100). So the methods run
at least MIN_REPETITIONS times with independent seeds, each of LEVEL_RUNS runs a level. The
estimate is the mean of the runs. Its CoV is the larger of two: the methods' own CoVs combined,
and the spread of the runs' estimates, s / (sqrt(R) P). The runs repeat until that CoV reaches
the target or the budget is spent. The interval is lognormal at 95 %, P exp(+-1.96 sqrt(ln(1 +
CoV^2))): positive and skewed, as the estimates are. tests/test_risk.py holds the CoV and the
intervals to the spread of 20 estimates on problems whose answer is known.
"""

import math
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aerialmanip_cg.core import LAYOUTS
from aerialmanip_cg.files import save_figure
from aerialmanip_cg.gains.certificate import MAX_RUNS, binomial_cdf, upper_bound
from aerialmanip_cg.packing import UnitCube
from aerialmanip_cg.runs import Interrupted, run_outcomes, widest_lanes
from aerialmanip_cg.scenario import Scenario, ScenarioError
from aerialmanip_cg.simulation import Stop
from aerialmanip_cg.uncertainty import std_normal_cdf, uncertainty_of, value_matrix

METHODS = ("subset", "ce", "mc")
NAMES = {"subset": "subset simulation", "ce": "cross-entropy importance sampling", "mc": "Monte Carlo"}
TARGET_COV, BUDGET = 0.3, 100_000
# Runs per level (subset), per step (ce) or per block (mc), in calls of BLOCK_RUNS: OpenTURNS's
# subset simulation with one block of a whole level estimates its CoV wrongly (measured: 0.39
# reported for a spread of 0.92 over 40 repetitions); with blocks of 100 it is its documented method.
LEVEL_RUNS, BLOCK_RUNS = 1000, 100
MIN_REPETITIONS = 4
# Repetitions of subset simulation once one of them did not reach the failure set (_repeat): where
# the others did, their spread is the only honest CoV, and two estimates of a spread that large say
# little; where none did, a failure mode each one's chains lost is still likely after two (64 % of
# runs lose it on tests/test_risk.py's cliff at 1e-5) and unlikely after eight (3 %).
MIN_REPETITIONS_UNREACHED = 8
# Cross-entropy steps a run may take: where the margin's low region does not lead to the failure
# set (the tail of a wind that never fails, beside one that does), its density settles there;
# such a run is dropped for one with the next seed.
MAX_CE_STEPS = 25
MAX_STALLS = 2
P0 = 0.1  # subset simulation's conditional probability per level
# The quantile each cross-entropy step moves its threshold to: Rubinstein's 0.1. OpenTURNS's
# default, 0.25, stalled 17 of 20 runs on the wind threshold of benchmarks/bench_risk.py (a margin
# flat in the standard space), and 0.1 none: 7,000 runs an estimate.
CE_QUANTILE = 0.1
# How far from the origin of the standard space a cross-entropy density's mean may move: P = 1e-33.
CE_REACH = 12.0
# Below this, subset simulation stops: the estimate says only that P(fail) is smaller.
MIN_PROBABILITY = 1e-9
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile
# The margin of a run whose state went non-finite (-inf) or that no guard or requirement bounds
# (+inf), as the methods take it: finite.
MARGIN_CAP = 1e6
RISK_EXTRA = "pip install 'aerialmanip-cg[risk]'"
_cdf = np.vectorize(std_normal_cdf, otypes=[float])


# Kinds of result (Estimate.kind): what the evidence allows the toolkit to say.
ESTIMATE = "estimate"  # P(fail) with a defined CoV and a 95 % interval
UPPER_BOUND = "upper_bound"  # Monte Carlo with no failing run: P(fail) <= the Clopper-Pearson bound
BELOW_LEVEL = "below_level"  # subset simulation, no failing run seen: P(fail) below its deepest level
NOT_ESTIMATED = "not_estimated"  # the method could not estimate it (the claim says why)


@dataclass(frozen=True)
class Repetition:
    """One run of subset simulation or cross-entropy with its own seed."""

    probability: float  # its estimate; 0 when its levels stopped short of the failure set
    cov: float  # the method's own CoV, nan where undefined (OpenTURNS reports -1 there)
    runs: int
    reached: bool  # its levels reached the margin 0
    first_level: bool  # it ended on its first level: plain Monte Carlo of LEVEL_RUNS runs
    deepest: tuple[float, float]  # its deepest level (t, P(margin < t))

    def to_list(self) -> list:
        return [self.probability, _finite(self.cov), self.runs, self.reached]


@dataclass(frozen=True)
class Estimate:
    """What the runs say of P(fail) over the declared uncertainty, and what they took. Nothing
    here contradicts the runs: where a failing run was seen, `kind` is never BELOW_LEVEL or
    UPPER_BOUND, and where the CoV is undefined, `kind` is not ESTIMATE."""

    method: str
    kind: str
    probability: float  # nan unless ESTIMATE (or UPPER_BOUND: Monte Carlo's 0 of N)
    cov: float  # the estimate's combined coefficient of variation, nan unless ESTIMATE
    interval: tuple[float, float] | None  # 95 %, within [0, 1]; None unless ESTIMATE or UPPER_BOUND
    bound: float  # UPPER_BOUND's bound, or BELOW_LEVEL's deepest level probability; else nan
    runs: int
    target_cov: float
    failures: int  # failing runs seen, in every repetition
    levels: list[tuple[float, float]]  # (margin level t, P(margin < t)), the first repetition's
    design_point: dict[str, float]  # the most likely failing run seen, in the uncertainty's units
    design_margin: float
    seed: int
    wall_time: float
    repetitions: list[Repetition] = field(default_factory=list)
    dropped: int = 0  # repetitions OpenTURNS could not finish, replaced (_repeat)
    lowest: float = math.nan  # the smallest margin of any run
    why: str = ""  # NOT_ESTIMATED: the reason

    @property
    def estimated(self) -> bool:
        return self.kind == ESTIMATE

    @property
    def lost(self) -> int:
        """Repetitions whose levels never reached the failure set."""
        return sum(not r.reached for r in self.repetitions)

    def claim(self) -> str:
        runs = f"{self.runs:,} runs of {NAMES[self.method]}"
        if self.kind == UPPER_BOUND:
            return (
                f"no failing run in {runs}: P(fail) <= {self.bound:.2g} at confidence 97.5 % over the declared "
                "uncertainty"
            )
        if self.kind == BELOW_LEVEL:
            deepest = f", margin < {self.levels[-1][0]:+.3g}," if self.levels else ""
            return (
                f"no failing run in {runs}; its deepest level{deepest} has estimated probability {self.bound:.2g}: "
                "P(fail) is estimated below it over the declared uncertainty"
            )
        if self.kind == NOT_ESTIMATED:
            seen = (
                f"{self.failures:,} failing run{'s' if self.failures > 1 else ''} seen (the most likely at margin "
                f"{self.design_margin:+.3g})"
                if self.failures
                else f"no failing run (smallest margin seen {self.lowest:+.3g})"
            )
            return f"P(fail) is not estimated: {seen} in {runs}; {self.why}"
        low, high = self.interval
        if self.probability == 1.0:
            return (
                f"every one of the {self.runs:,} runs failed: P(fail) = 1 (95 % interval [{low:.4g}, 1]) over the "
                "declared uncertainty"
            )
        lost = (
            f"; {self.lost} of {len(self.repetitions)} repetitions' levels never reached the failure set, each "
            "counted as 0 (a failure mode its chains lost)"
            if self.lost
            else ""
        )
        return (
            f"P(fail) = {self.probability:.3g} (CoV {self.cov:.2f}; 95 % interval [{low:.3g}, {high:.3g}]) over the "
            f"declared uncertainty, by {NAMES[self.method]} in {self.runs:,} runs{lost}"
        )

    def to_dict(self) -> dict:
        finite = _finite
        return {
            "method": self.method,
            "kind": self.kind,
            "p_f": finite(self.probability),
            "cov": finite(self.cov),
            "interval": list(self.interval) if self.interval is not None else None,
            "bound": finite(self.bound),
            "runs": self.runs,
            "repetitions": len(self.repetitions),
            "estimates": [r.to_list() for r in self.repetitions],
            "dropped_repetitions": self.dropped,
            "target_cov": self.target_cov,
            "failures_seen": self.failures,
            "levels": [[finite(t), finite(p)] for t, p in self.levels],
            "design_point": self.design_point,
            "design_margin": finite(self.design_margin),
            "lowest_margin": finite(self.lowest),
            "seed": self.seed,
            "wall_time": self.wall_time,
            "claim": self.claim(),
        }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


class _BudgetSpent(Exception):
    """The next call would pass the budget."""


class _Stalled(Exception):
    """A cross-entropy run reached MAX_CE_STEPS."""


class LimitState:
    """g(z), the margin of the run at standard normal points z (n, dim), on the cores; it counts
    the runs, refuses to go past the budget and keeps the failing point nearest the origin (the
    most likely failure seen: the density of z falls with |z|).

    It never raises into OpenTURNS: an exception unwinding through its C++ frames crashes the
    process. What would be raised (the budget, a stall, Ctrl-C, an error) is kept in `error`, the
    points still asked for get a harmless margin, OpenTURNS's stop callback (stopping) ends its
    run, and _run raises it. Ctrl-C: OpenTURNS's bindings put a C handler of their own on SIGINT
    at every call into them, which throws a C++ exception wherever the signal lands (their issue
    3135) and so kills the process when it lands in Python or in the cores. Each call of the limit
    state, and of the stop callback, puts back `sigint` (the handler of _ctrl_c_sets, which only
    sets the stop) once OpenTURNS's sample is read."""

    def __init__(self, g: Callable[[np.ndarray, int], np.ndarray], budget: int, stop: Stop, progress=None):
        self.g, self.budget, self.stop, self.progress = g, budget, stop, progress
        self.runs = 0
        self.limit = budget  # the runs the current repetition may reach (MAX_CE_STEPS)
        self.lowest = math.inf
        self.failures = 0  # failing runs seen
        self.nearest: tuple[float, np.ndarray, float] | None = None  # (|z|^2, z, margin)
        self.error: BaseException | None = None
        self.sigint = None  # the SIGINT handler to put back (class docstring), in the main thread

    def stopping(self) -> bool:
        """OpenTURNS's stop callback: whether the run must end."""
        self._own_sigint()
        if self.stop.is_set() and self.error is None:
            self.error = KeyboardInterrupt()
        return self.error is not None

    def _own_sigint(self) -> None:
        if self.sigint is not None:
            signal.signal(signal.SIGINT, self.sigint)

    def __call__(self, z) -> np.ndarray:
        z = np.asarray(z, dtype=float)  # a call into OpenTURNS: it puts its SIGINT handler back
        if not self.stopping():
            if self.runs + z.shape[0] > self.budget:
                self.error = _BudgetSpent()
            elif self.runs + z.shape[0] > self.limit:
                self.error = _Stalled()
            else:
                try:
                    return self._evaluate(z)
                except BaseException as exc:  # kept, never raised into OpenTURNS (class docstring)
                    self.error = KeyboardInterrupt() if isinstance(exc, Interrupted) else exc
        return np.full((z.shape[0], 1), MARGIN_CAP)

    def _evaluate(self, z: np.ndarray) -> np.ndarray:
        margin = np.clip(self.g(z, self.runs), -MARGIN_CAP, MARGIN_CAP)
        self.runs += z.shape[0]
        self.lowest = min(self.lowest, float(margin.min()))
        failing = np.flatnonzero(margin < 0)
        self.failures += failing.size
        if failing.size:
            r2 = np.einsum("ij,ij->i", z[failing], z[failing])
            k = int(np.argmin(r2))
            if self.nearest is None or r2[k] < self.nearest[0]:
                self.nearest = (float(r2[k]), z[failing[k]].copy(), float(margin[failing[k]]))
        if self.progress is not None:
            self.progress(min(1.0, self.runs / self.budget))
        return margin[:, None]

    def check(self) -> None:
        """Raise what the limit state kept, if anything."""
        if self.error is not None:
            raise self.error


@contextmanager
def _ctrl_c_sets(ls: "LimitState"):
    """Ctrl-C sets the limit state's stop instead of raising where it lands, which may be inside
    OpenTURNS (LimitState); in the main thread only, where Python runs signal handlers. Python's
    handler is back at the end, whatever OpenTURNS put there."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    ls.sigint = lambda *_: ls.stop.set()
    previous = signal.signal(signal.SIGINT, ls.sigint)
    try:
        yield
    finally:
        ls.sigint = None
        signal.signal(signal.SIGINT, previous)


def _openturns():
    try:
        import openturns
    except ImportError:
        raise ValueError(f"risk needs OpenTURNS, in the risk extra: {RISK_EXTRA}") from None
    return openturns


def _event(ot, ls: LimitState, dim: int):
    f = ot.PythonFunction(dim, 1, func_sample=ls)
    return ot.ThresholdEvent(ot.CompositeRandomVector(f, ot.RandomVector(ot.Normal(dim))), ot.Less(), 0.0)


def _run(ot, ls: LimitState, algo) -> None:
    """algo.run(), ended by the limit state's stop callback, with what the limit state kept (the
    budget, a stall, Ctrl-C, an error) raised as itself."""
    ls.error = None
    algo.setStopCallback(ls.stopping)
    try:
        algo.run()
    except BaseException:
        ls.check()
        raise
    ls.check()


def _own_cov(cov: float) -> float:
    """OpenTURNS's CoV, nan where it is undefined (it reports -1 there)."""
    return float(cov) if cov >= 0 and math.isfinite(cov) else math.nan


def _subset(ot, event, ls: LimitState, n: int) -> tuple[Repetition, list]:
    algo = ot.SubsetSampling(event)
    algo.setMaximumOuterSampling(n // BLOCK_RUNS)
    algo.setBlockSize(BLOCK_RUNS)
    algo.setConditionalProbability(P0)
    algo.setMinimumProbability(MIN_PROBABILITY)
    before = ls.runs
    try:
        _run(ot, ls, algo)
    except RuntimeError as exc:
        if "too small" not in str(exc):
            raise
        # The levels went below MIN_PROBABILITY without reaching the margin 0: this run found no
        # failure set, and counts as 0 beside the runs that did (_repeat).
        levels = list(zip(algo.getThresholdPerStep(), algo.getProbabilityEstimatePerStep(), strict=True))
        return Repetition(0.0, math.nan, ls.runs - before, False, False, levels[-1]), levels
    r = algo.getResult()
    levels = list(zip(algo.getThresholdPerStep(), algo.getProbabilityEstimatePerStep(), strict=True))
    p = r.getProbabilityEstimate()
    first = len(levels) == 1
    # On its first level subset simulation is Monte Carlo: the binomial CoV, defined unless no run fails.
    cov = math.sqrt((1.0 - p) / (n * p)) if first and p > 0 else _own_cov(r.getCoefficientOfVariation())
    return Repetition(p, cov, ls.runs - before, True, first, levels[-1]), levels


def _ce(ot, event, ls: LimitState, n: int) -> tuple[Repetition, list]:
    dim = event.getAntecedent().getDimension()
    means = [2 * i for i in range(dim)]  # ot.Normal's parameters are (mu_i, sigma_i)..., then R
    bounds = ot.Interval([-CE_REACH] * dim, [CE_REACH] * dim)
    start = [0.0] * dim
    algo = ot.PhysicalSpaceCrossEntropyImportanceSampling(event, ot.Normal(dim), means, start, bounds, CE_QUANTILE)
    algo.setMaximumOuterSampling(n // BLOCK_RUNS)
    algo.setBlockSize(BLOCK_RUNS)
    before = ls.runs
    _run(ot, ls, algo)
    r = algo.getResult()
    # Each step's threshold is the CE_QUANTILE quantile of the margin under that step's density.
    levels = [(t, math.nan) for t in algo.getThresholdPerStep()]
    p = r.getProbabilityEstimate()
    first = len(levels) == 1  # the nominal density: Monte Carlo
    cov = math.sqrt((1.0 - p) / (n * p)) if first and p > 0 else _own_cov(r.getCoefficientOfVariation())
    return Repetition(p, cov, ls.runs - before, p > 0, first, levels[-1]), levels


def combine(repetitions: list[Repetition]) -> tuple[float, float]:
    """Independent estimates of one method as one (module docstring): their mean, those that never
    reached the failure set counted as 0, and the larger of the CoV their own CoVs give it and the
    CoV their spread gives it (nan when the mean is 0)."""
    p = np.array([r.probability for r in repetitions])
    mean = float(p.mean())
    if not mean > 0:
        return mean, math.nan
    own_cov = np.array([r.cov if r.probability > 0 else 0.0 for r in repetitions])
    own = math.sqrt(float(np.nansum((own_cov * p) ** 2))) / p.size / mean
    spread = float(p.std(ddof=1)) / math.sqrt(p.size) / mean if p.size > 1 else 0.0
    return mean, max(own, spread)


def lognormal_interval(p: float, cov: float) -> tuple[float, float]:
    """The 95 % interval P exp(+-1.96 sqrt(ln(1 + CoV^2))) (module docstring), within [0, 1]."""
    s = Z95 * math.sqrt(math.log1p(cov * cov))
    return p * math.exp(-s), min(1.0, p * math.exp(s))


def binomial_interval(failures: int, runs: int) -> tuple[float, float]:
    """The exact (Clopper-Pearson) 95 % interval of P(fail) from failures of runs."""
    return lower_bound(failures, runs, 0.025), upper_bound(failures, runs, 0.025)


def lower_bound(failures: int, runs: int, beta: float) -> float:
    """The one-sided Clopper-Pearson lower bound of P(fail) at confidence 1 - beta: the p at which
    P(Binomial(runs, p) >= failures) = beta (0 with no failure), by bisection."""
    if failures == 0:
        return 0.0
    low, high = 0.0, failures / runs
    for _ in range(200):
        mid = 0.5 * (low + high)
        if 1.0 - binomial_cdf(failures - 1, runs, mid) < beta:
            low = mid
        else:
            high = mid
        if high - low <= 1e-15 * high:
            break
    return low


def _seed(seed: int, repetition: int) -> int:
    """OpenTURNS's generator seed for one repetition (32 bits, from the scenario's seed)."""
    return int(np.random.SeedSequence(seed, spawn_key=(2**32 - 3, repetition)).generate_state(1)[0])


def _monte_carlo(ls: LimitState, dim: int, target: float, seed: int) -> tuple[int, list]:
    """Plain Monte Carlo in blocks until the CoV sqrt((1 - P) / (N P)) reaches the target or the
    budget is spent: (failures, levels)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2**32 - 3,)))
    margins, failures = [], 0
    while ls.runs + LEVEL_RUNS <= ls.budget:
        margins.append(ls(rng.standard_normal((LEVEL_RUNS, dim)))[:, 0])
        ls.check()
        failures += int((margins[-1] < 0).sum())
        n = ls.runs
        if failures and math.sqrt((1 - failures / n) / failures) <= target:
            break
    if not margins:
        raise _BudgetSpent
    m = np.sort(np.concatenate(margins))
    n = m.size
    # The margin's lower tail: the level below which a fraction 10^-k of the runs lie.
    levels = [(float(m[math.ceil(n * 10.0**-k) - 1]), 10.0**-k) for k in range(1, 10) if n * 10.0**-k >= 1]
    return failures, levels


def estimate(
    scenario: Scenario | None,
    *,
    method: str = "subset",
    target_cov: float = TARGET_COV,
    budget: int = BUDGET,
    seed: int = 0,
    workers: int | None = None,
    lanes: int | None = None,
    stop: Stop | None = None,
    progress=None,
    limit_state: Callable[[np.ndarray, int], np.ndarray] | None = None,
    dim: int | None = None,
) -> Estimate:
    """P(fail) of the scenario's design over its declared uncertainty (module docstring), with at
    most `budget` runs. limit_state and dim replace the scenario's runs by a function of standard
    normal points (n, dim) and the index of the first: a problem with a known answer."""
    if method not in METHODS:
        raise ScenarioError(f"the method must be one of {', '.join(METHODS)}, got {method!r}")
    if not (isinstance(target_cov, float | int) and 0 < target_cov < math.inf):
        raise ScenarioError(f"the target CoV must be a positive number, got {target_cov!r}")
    if isinstance(budget, bool) or not isinstance(budget, int) or not LEVEL_RUNS <= budget <= MAX_RUNS:
        raise ScenarioError(f"the budget must be a number of runs from {LEVEL_RUNS:,} to {MAX_RUNS:,}, got {budget!r}")
    ot = _openturns() if method != "mc" else None
    stop = stop or Stop()
    space = pool = None
    if limit_state is None:
        u = uncertainty_of(scenario)
        space = UnitCube(u, seed)
        dim = space.dim
        lanes = widest_lanes(scenario) if lanes is None else lanes
        pool = ThreadPoolExecutor(max_workers=workers or None, thread_name_prefix="amcg-risk")

        def limit_state(z: np.ndarray, first: int) -> np.ndarray:
            points = np.clip(_cdf(z), 2.0**-53, 1.0 - 2.0**-53)
            runs = space.runs(points, first)
            return run_outcomes(runs, u.requirements, lanes=lanes, workers=workers, stop=stop, pool=pool).margin

    if dim == 0:
        raise ScenarioError(
            f"{scenario.name if scenario else 'the limit state'}: nothing is uncertain (no [uncertainty] and no "
            "[initial.spread]): one run decides"
        )
    ls = LimitState(limit_state, budget, stop, progress)
    start = time.perf_counter()
    with _ctrl_c_sets(ls):
        try:
            if method == "mc":
                failures, levels = _monte_carlo(ls, dim, target_cov, seed)
                verdict, repetitions, dropped = _binomial(failures, ls.runs), [], 0
            else:
                verdict, levels, repetitions, dropped = _repeat(ot, ls, dim, method, target_cov, seed)
        except _BudgetSpent:
            raise ScenarioError(
                f"the budget of {budget:,} runs was spent before a first estimate ({NAMES[method]} takes "
                f"{LEVEL_RUNS:,} runs a level): raise --budget"
            ) from None
        finally:
            if pool is not None:
                pool.shutdown(wait=True)
    point, margin = _design_point(ls, space)
    return Estimate(
        method=method,
        **verdict,
        runs=ls.runs,
        target_cov=float(target_cov),
        failures=ls.failures,
        levels=[(float(t), float(q)) for t, q in levels],
        design_point=point,
        design_margin=margin,
        seed=seed,
        wall_time=time.perf_counter() - start,
        repetitions=repetitions,
        dropped=dropped,
        lowest=ls.lowest,
    )


def _binomial(failures: int, runs: int) -> dict:
    """The verdict of Monte Carlo's failures of runs: an estimate with the exact interval, or, with
    no failure, the exact upper bound."""
    interval = binomial_interval(failures, runs)
    if not failures:
        return {"kind": UPPER_BOUND, "probability": 0.0, "cov": math.nan, "interval": interval, "bound": interval[1]}
    p = failures / runs
    return {"kind": ESTIMATE, "probability": p, "cov": math.sqrt((1 - p) / failures), "interval": interval,
            "bound": math.nan}  # fmt: skip


def _repeat(ot, ls: LimitState, dim: int, method: str, target: float, seed: int):
    """Independent runs of subset or ce until the combined CoV reaches the target (at least
    MIN_REPETITIONS, and MIN_REPETITIONS_UNREACHED once one did not reach the failure set) or the
    next run would pass the budget; returns (verdict, the first run's levels, the runs, how many were dropped).

    Every finished run counts. A subset run whose levels never reach the margin 0 counts as 0:
    where the margin has more than one low region (both tails of a wind, a cliff where a guard
    fires), a run's Markov chains can all land in a region that never fails and lose the one that
    does. Each run's estimate is then 0 or a value that makes up for the runs that lost it, so
    their mean is right and their spread, not OpenTURNS's CoV, says how far it is to be trusted
    (measured on tests/test_risk.py's cliff at 1e-5: 36 % of runs reach it; the spread of one run's
    estimate is 2.3 times P where OpenTURNS reports 0.42). Dropping those runs, as a first version
    did, or letting one stand for all, both gave answers the other runs denied.

    A run OpenTURNS cannot finish (its variance estimate of a level came out negative: about 1 in
    100 at 1e-6) or a cross-entropy run past MAX_CE_STEPS is dropped for one with the next seed,
    and counted. Cross-entropy runs that stall MAX_STALLS times in a row before any estimate
    never reached the failure set: P is not estimated."""
    event = _event(ot, ls, dim)
    run = _subset if method == "subset" else _ce
    repetitions, first_levels, dropped, stalls = [], None, 0, 0
    while True:
        ot.RandomGenerator.SetSeed(_seed(seed, len(repetitions) + dropped))
        before = ls.runs
        ls.limit = before + MAX_CE_STEPS * LEVEL_RUNS if method == "ce" else ls.budget
        try:
            repetition, levels = run(ot, event, ls, LEVEL_RUNS)
        except _BudgetSpent:
            if not repetitions:
                raise
            break
        except _Stalled:
            dropped, stalls = dropped + 1, stalls + 1
            if stalls >= MAX_STALLS and not repetitions:
                why = (
                    f"its density settled where the margin is low but no run fails, in {stalls} runs in a row "
                    "(--method subset follows more than one low region)"
                )
                return _not_estimated(why), [], [], dropped
            continue
        except (RuntimeError, TypeError) as exc:  # OpenTURNS's InvalidArgumentException is a TypeError
            if "variance estimate must be" not in str(exc):
                raise
            dropped += 1
            continue
        stalls = 0
        first_levels = first_levels or levels
        repetitions.append(repetition)
        reached = [r.reached for r in repetitions]
        if len(repetitions) < (MIN_REPETITIONS if all(reached) else MIN_REPETITIONS_UNREACHED):
            continue
        if not any(reached) and not ls.failures:
            break  # no run failed: subset simulation says how far its levels went
        if combine(repetitions)[1] <= target or ls.runs + max(r.runs for r in repetitions) > ls.budget:
            break
    return _verdict(repetitions, ls.failures), first_levels, repetitions, dropped


def _not_estimated(why: str) -> dict:
    return {"kind": NOT_ESTIMATED, "probability": math.nan, "cov": math.nan, "interval": None, "bound": math.nan,
            "why": why}  # fmt: skip


def _verdict(repetitions: list[Repetition], failures: int) -> dict:
    """What the runs of subset or ce say together: an estimate when one of them reached the
    failure set; below the deepest level when none did and no run failed; else not estimated."""
    if not any(r.reached for r in repetitions):
        if failures:
            return _not_estimated(
                f"none of the {len(repetitions)} repetitions' levels reached the failing runs (--method mc "
                "counts them)"
            )
        bound = max(r.deepest[1] for r in repetitions)
        return {"kind": BELOW_LEVEL, "probability": math.nan, "cov": math.nan, "interval": None, "bound": bound}
    p, cov = combine(repetitions)
    if all(r.first_level for r in repetitions):
        # Every run ended on its first level: together, Monte Carlo of their runs.
        return _binomial(round(sum(r.probability * r.runs for r in repetitions)), sum(r.runs for r in repetitions))
    if not math.isfinite(cov):
        return _not_estimated("the repetitions' CoV is undefined")
    return {"kind": ESTIMATE, "probability": p, "cov": cov, "interval": lognormal_interval(p, cov), "bound": math.nan}


def _design_point(ls: LimitState, space: UnitCube | None) -> tuple[dict[str, float], float]:
    """The failing run nearest the origin of the standard space, in the uncertainty's units:
    each dispersed value, and each initial-state component with a spread."""
    if ls.nearest is None:
        return {}, math.nan
    _, z, margin = ls.nearest
    if space is None:
        return {f"z[{i}]": float(v) for i, v in enumerate(z)}, margin
    unit = np.clip(_cdf(z[None]), 2.0**-53, 1.0 - 2.0**-53)
    values = value_matrix(space.u.dispersions, unit[:, : space.d])[0]
    point = dict(zip(space.u.parameters, map(float, values), strict=True))
    initial = space.u.scenario.initial
    for j, axis in enumerate(space.axes):
        x = initial.nominal[axis] + (2.0 * unit[0, space.d + j] - 1.0) * initial.spread[axis]
        point[f"initial.{LAYOUTS['state'][axis]}"] = float(x)
    return point, margin


def plot_levels(e: Estimate, path: Path) -> None:
    """The margin's levels: P(margin < t) against t, down to the estimate at t = 0 with its
    interval (subset and mc); a cross-entropy run's step thresholds as vertical lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    curve = [(t, p) for t, p in e.levels if math.isfinite(p) and p > 0]
    if curve:
        ax.plot(*zip(*curve, strict=True), "o-", label="P(margin < t), the first repetition's levels")
    else:
        for t, _ in e.levels:
            ax.axvline(t, color="0.7", lw=0.8)
        ax.plot([], [], color="0.7", lw=0.8, label="cross-entropy steps' thresholds")
    if e.estimated and e.probability > 0:
        low, high = e.interval
        ax.errorbar([0.0], [e.probability], yerr=[[e.probability - low], [high - e.probability]], fmt="s",
                    color="C3", capsize=4, label=f"P(fail) = {e.probability:.3g}, 95 % interval")  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlabel("robustness margin level t (each part scaled by its own threshold)")
    ax.set_ylabel("probability")
    ax.set_title(f"{NAMES[e.method]}: {e.runs:,} runs")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)
