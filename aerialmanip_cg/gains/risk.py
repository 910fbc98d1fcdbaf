"""The failure probability over the declared uncertainty, down to 1e-7, with an honest error.

A certificate bounds P(fail) from above (gains/certificate.py); it cannot tell 1e-5 from 1e-7,
and plain Monte Carlo needs about 10 / P runs for a coefficient of variation (CoV) of 0.3. The
rare-event methods of OpenTURNS (the `risk` extra) need thousands:

- subset: subset simulation (Au and Beck 2001, ot.SubsetSampling). P is a product of conditional
  probabilities P0 of nested events {margin < t_k}; each level's threshold t_k is a quantile of
  Markov chains started from the previous level's failures, until t_k reaches 0. Its CoV counts
  the chains' correlation (the gamma factors).
- ce: cross-entropy importance sampling (ot.StandardSpaceCrossEntropyImportanceSampling). A
  normal density is moved, step by step, towards the failure set; P is the importance-weighted
  mean of the failures on the last step.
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
MIN_REPETITIONS = 2
# Cross-entropy steps a run may take: with a flat margin its density can shrink faster than it
# moves (seen on a wind threshold: 30 steps at std 3e-4 short of the failure set); such a run is
# dropped for one with the next seed.
MAX_CE_STEPS = 25
MAX_STALLS = 2
P0 = 0.1  # subset simulation's conditional probability per level
# The quantile each cross-entropy step moves its threshold to: Rubinstein's 0.1. OpenTURNS's
# default, 0.25, stalled 17 of 20 runs on the wind threshold of benchmarks/bench_risk.py (a margin
# flat in the standard space), and 0.1 none: 7,000 runs an estimate.
CE_QUANTILE = 0.1
# Below this, subset simulation stops: the estimate says only that P(fail) is smaller.
MIN_PROBABILITY = 1e-9
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile
# The margin of a run whose state went non-finite (-inf) or that no guard or requirement bounds
# (+inf), as the methods take it: finite.
MARGIN_CAP = 1e6
RISK_EXTRA = "pip install 'aerialmanip-cg[risk]'"
_cdf = np.vectorize(std_normal_cdf, otypes=[float])


@dataclass(frozen=True)
class Estimate:
    """An estimate of P(fail) over the declared uncertainty, and what it took."""

    method: str
    probability: float
    cov: float  # the combined coefficient of variation of the estimate
    interval: tuple[float, float]  # 95 %
    runs: int
    repetitions: int
    target_cov: float
    reached: bool  # the failure set was reached (a failing run was seen); else P is below `probability`
    levels: list[tuple[float, float]]  # (margin level t, P(margin < t)), the first repetition's
    design_point: dict[str, float]  # the most likely failing run seen, in the uncertainty's units
    design_margin: float
    seed: int
    wall_time: float
    estimates: list[tuple[float, float, int]] = field(default_factory=list)  # (P, CoV, runs) per repetition
    dropped: int = 0  # repetitions OpenTURNS could not finish, replaced (_repeat)
    lowest: float = math.nan  # the smallest margin of any run

    def claim(self) -> str:
        if not self.reached and self.method == "mc":
            return (
                f"no failing run in {self.runs:,} runs of Monte Carlo: P(fail) <= {self.interval[1]:.2g} at "
                "confidence 97.5 % over the declared uncertainty"
            )
        if not self.reached and not math.isfinite(self.probability):
            return (
                f"no failing run in {self.runs:,} runs of {NAMES[self.method]}, whose density stalled above the "
                f"failure set (smallest margin seen {self.lowest:+.3g}): P(fail) is not estimated (--method subset "
                "estimates how small it is)"
            )
        if not self.reached:
            deepest = f"; its deepest level, margin < {self.levels[-1][0]:+.3g}, " if self.levels else ""
            return (
                f"no failing run in {self.runs:,} runs of {NAMES[self.method]}{deepest}has estimated probability "
                f"{self.probability:.2g}: P(fail) is estimated below it over the declared uncertainty"
            )
        low, high = self.interval
        return (
            f"P(fail) = {self.probability:.3g} (CoV {self.cov:.2f}; 95 % interval [{low:.3g}, {high:.3g}]) over the "
            f"declared uncertainty, by {NAMES[self.method]} in {self.runs:,} runs"
        )

    def to_dict(self) -> dict:
        finite = _finite
        return {
            "method": self.method,
            "probability": finite(self.probability),
            "cov": finite(self.cov),
            "interval": [finite(v) for v in self.interval],
            "runs": self.runs,
            "repetitions": self.repetitions,
            "estimates": [[p, finite(c), n] for p, c, n in self.estimates],
            "dropped_repetitions": self.dropped,
            "target_cov": self.target_cov,
            "reached": self.reached,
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


def _subset(ot, event, ls: LimitState, n: int) -> tuple[float, float, list, bool]:
    algo = ot.SubsetSampling(event)
    algo.setMaximumOuterSampling(n // BLOCK_RUNS)
    algo.setBlockSize(BLOCK_RUNS)
    algo.setConditionalProbability(P0)
    algo.setMinimumProbability(MIN_PROBABILITY)
    try:
        _run(ot, ls, algo)
    except RuntimeError as exc:
        if "too small" not in str(exc):
            raise
        # The levels went below MIN_PROBABILITY without a failure: P(fail) is below the last level's.
        p = list(algo.getProbabilityEstimatePerStep())
        return p[-1], math.nan, list(zip(algo.getThresholdPerStep(), p, strict=True)), False
    r = algo.getResult()
    levels = list(zip(algo.getThresholdPerStep(), algo.getProbabilityEstimatePerStep(), strict=True))
    return r.getProbabilityEstimate(), r.getCoefficientOfVariation(), levels, True


def _ce(ot, event, ls: LimitState, n: int) -> tuple[float, float, list, bool]:
    algo = ot.StandardSpaceCrossEntropyImportanceSampling(event, CE_QUANTILE)
    algo.setMaximumOuterSampling(n // BLOCK_RUNS)
    algo.setBlockSize(BLOCK_RUNS)
    _run(ot, ls, algo)
    r = algo.getResult()
    # Each step's threshold is the CE_QUANTILE quantile of the margin under that step's density.
    levels = [(t, math.nan) for t in algo.getThresholdPerStep()]
    p = r.getProbabilityEstimate()
    return p, r.getCoefficientOfVariation(), levels, p > 0


def combine(estimates: list[tuple[float, float, int]]) -> tuple[float, float]:
    """Independent estimates (P, CoV, runs) of one method as one (module docstring): their mean,
    and the larger of the CoV their own CoVs give it and the CoV their spread gives it."""
    p = np.array([e[0] for e in estimates])
    mean = float(p.mean())
    if not mean > 0:
        return mean, math.nan
    own = math.sqrt(float(np.sum((np.array([e[1] for e in estimates]) * p) ** 2))) / p.size / mean
    spread = float(p.std(ddof=1)) / math.sqrt(p.size) / mean if p.size > 1 else 0.0
    return mean, max(own, spread)


def lognormal_interval(p: float, cov: float) -> tuple[float, float]:
    """The 95 % interval P exp(+-1.96 sqrt(ln(1 + CoV^2))) (module docstring)."""
    if not (p > 0 and math.isfinite(cov)):
        return (0.0, p) if p > 0 else (0.0, 0.0)
    s = Z95 * math.sqrt(math.log1p(cov * cov))
    return p * math.exp(-s), p * math.exp(s)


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


def _monte_carlo(ls: LimitState, dim: int, target: float, seed: int) -> tuple[float, float, list, bool, int]:
    """Plain Monte Carlo in blocks until the CoV sqrt((1 - P) / (N P)) reaches the target or the
    budget is spent: (P, CoV, levels, reached, failures)."""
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
    p = failures / n
    cov = math.sqrt((1 - p) / failures) if failures else math.nan
    return p, cov, levels, failures > 0, failures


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
                p, cov, levels, reached, failures = _monte_carlo(ls, dim, target_cov, seed)
                estimates, dropped = [(p, cov, ls.runs)], 0
                interval = (lower_bound(failures, ls.runs, 0.025), upper_bound(failures, ls.runs, 0.025))
            else:
                p, cov, levels, reached, estimates, dropped = _repeat(ot, ls, dim, method, target_cov, seed)
                interval = lognormal_interval(p, cov)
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
        probability=p,
        cov=cov,
        interval=interval,
        runs=ls.runs,
        repetitions=len(estimates),
        target_cov=float(target_cov),
        reached=reached,
        levels=[(float(t), float(q)) for t, q in levels],
        design_point=point,
        design_margin=margin,
        seed=seed,
        wall_time=time.perf_counter() - start,
        estimates=estimates,
        dropped=dropped,
        lowest=ls.lowest,
    )


def _repeat(ot, ls: LimitState, dim: int, method: str, target: float, seed: int):
    """Independent runs of subset or ce, at least MIN_REPETITIONS, until the combined CoV reaches
    the target, the failure set is out of reach, or the next run would pass the budget.

    A run OpenTURNS cannot finish (its variance estimate of a level came out negative: about 1 in
    100 at 1e-6) or a cross-entropy run past MAX_CE_STEPS is dropped for one with the next seed,
    and counted. Cross-entropy runs that stall MAX_STALLS times in a row before any estimate
    never reached the failure set: the failure set is out of its reach (P is not estimated)."""
    event = _event(ot, ls, dim)
    run = _subset if method == "subset" else _ce
    estimates, first_levels, dropped, stalls = [], None, 0, 0
    while True:
        ot.RandomGenerator.SetSeed(_seed(seed, len(estimates) + dropped))
        before = ls.runs
        ls.limit = before + MAX_CE_STEPS * LEVEL_RUNS if method == "ce" else ls.budget
        try:
            p, cov, levels, reached = run(ot, event, ls, LEVEL_RUNS)
        except _BudgetSpent:
            if not estimates:
                raise
            break
        except _Stalled:
            dropped, stalls = dropped + 1, stalls + 1
            if stalls >= MAX_STALLS and not estimates:
                return math.nan, math.nan, [], False, [], dropped
            continue
        except (RuntimeError, TypeError) as exc:  # OpenTURNS's InvalidArgumentException is a TypeError
            if "variance estimate must be" not in str(exc):
                raise
            dropped += 1
            continue
        stalls = 0
        first_levels = first_levels or levels
        if not reached:
            return p, math.nan, first_levels, False, [(p, cov, ls.runs - before)], dropped
        estimates.append((p, cov, ls.runs - before))
        if len(estimates) < MIN_REPETITIONS:
            continue
        if combine(estimates)[1] <= target or ls.runs + estimates[-1][2] > ls.budget:
            break
    p, cov = combine(estimates)
    return p, cov, first_levels, True, estimates, dropped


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
    if e.reached and e.probability > 0:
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
