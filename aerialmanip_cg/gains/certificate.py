"""A statistical certificate over the declared uncertainty (docs/gain_conditions.md).

N runs, each from an independent draw of the scenario's [uncertainty] and of its initial state in
[initial.spread]. Every run is a Bernoulli trial: it fails when a guard fires or a requirement
fails (uncertainty.failed). If the failure probability were above eps, N runs would all pass with
probability (1 - eps)^N <= beta for

    N = ceil(ln(1 / beta) / -ln(1 - eps)),

so "no run failed" certifies P(fail) <= eps at confidence 1 - beta: the zero-failure case of the
one-sided Clopper-Pearson bound, which is also reported for any number of failures. The claim is
about the declared distribution only: a draw the declaration cannot produce is not covered.

The draws go to the cores as arrays (aerialmanip_cg.packing), the same numbers as a Scenario per
draw gives. Asked for the verdict alone (first_failure), the certificate stops at the block of runs
where the first one fails and names that run: the verdict is the same, the failure count is not
known.
"""

import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from aerialmanip_cg.packing import Packing, draws
from aerialmanip_cg.runs import LANE_BATCH, Outcomes, run_outcomes, widest_lanes
from aerialmanip_cg.scenario import Scenario, ScenarioError
from aerialmanip_cg.simulation import Stop
from aerialmanip_cg.uncertainty import uncertainty_of

RISK, BETA = 0.01, 1e-6
# The most runs a certificate may ask for (eps = 1e-4 at beta = 1e-9 needs 207,223).
MAX_RUNS = 1_000_000
# Runs drawn and packed at a time (about 10 MB of arrays).
BLOCK = 16_384


def sample_size(risk: float, beta: float) -> int:
    """N = ceil(ln(1/beta) / -ln(1 - risk)): the runs that certify P(fail) <= risk at 1 - beta."""
    if not 0 < risk < 1 or not 0 < beta < 1:
        raise ScenarioError(f"the risk and 1 - confidence must be in (0, 1), got {risk} and {beta}")
    # -log(beta), not log(1 / beta): 1 / beta overflows for the smallest beta; the quotient is
    # checked before ceil, which cannot take the inf that a risk of 1e-320 gives.
    runs = -math.log(beta) / -math.log1p(-risk)
    if not runs <= MAX_RUNS:
        raise ScenarioError(
            f"risk {risk:g} at confidence 1 - {beta:g} needs {runs:,.0f} runs, more than {MAX_RUNS:,}: ask for less"
        )
    return math.ceil(runs)


_lgamma = np.vectorize(math.lgamma, otypes=[float])


def binomial_cdf(k: int, n: int, p: float) -> float:
    """P(Binomial(n, p) <= k), summed in logarithms (exact to rounding for any n)."""
    if p <= 0.0:
        return 1.0
    if p >= 1.0:
        return 1.0 if k >= n else 0.0
    j = np.arange(k + 1, dtype=float)
    log_pmf = math.lgamma(n + 1) - _lgamma(j + 1) - _lgamma(n - j + 1) + j * math.log(p) + (n - j) * math.log1p(-p)
    return float(min(1.0, np.exp(log_pmf).sum()))


def upper_bound(failures: int, runs: int, beta: float) -> float:
    """The one-sided Clopper-Pearson upper bound of P(fail) at confidence 1 - beta: the p at which
    P(Binomial(runs, p) <= failures) = beta, by bisection (P falls as p grows); 1 - beta^(1/N)
    with no failure."""
    if failures >= runs:
        return 1.0
    if failures == 0:
        return -math.expm1(math.log(beta) / runs)
    low, high = failures / runs, 1.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if binomial_cdf(failures, runs, mid) > beta:
            low = mid
        else:
            high = mid
        if high - low <= 1e-15 * high:
            break
    return high


@dataclass(frozen=True)
class Failure:
    """One failed run: replay it with `aerialmanip-cg simulate SCENARIO --draw RUN --seed SEED`."""

    run: int
    status: str
    t_stop: float
    margin: float
    values: dict[str, float]


@dataclass(frozen=True)
class Certificate:
    runs: int
    failures: int
    risk: float
    beta: float
    seed: int
    upper: float  # Clopper-Pearson upper bound of P(fail) at 1 - beta
    worst_margin: float
    lanes: int
    wall_time: float
    failed: list[Failure] = field(default_factory=list)
    outcomes: Outcomes | None = field(default=None, repr=False)
    # The runs flown when the certificate stopped at its first failure (first_failure), else runs.
    flown: int = 0

    @property
    def holds(self) -> bool:
        return self.failures == 0

    @property
    def stopped(self) -> bool:
        """Whether it stopped at its first failure, before all its runs."""
        return 0 < self.flown < self.runs

    def claim(self) -> str:
        if self.stopped:
            return (
                f"no certificate: run {self.failed[0].run} of the {self.runs:,} failed (stopped at the first "
                f"failure, {self.flown:,} runs flown)"
            )
        if self.holds:
            return (
                f"P(fail) <= {self.risk:g} at confidence 1 - {self.beta:g} over the declared uncertainty "
                f"({self.runs:,} runs, 0 failed)"
            )
        return (
            f"no certificate: {self.failures} of {self.runs:,} runs failed (P(fail) <= {self.upper:.3g} at "
            f"confidence 1 - {self.beta:g})"
        )


def _block_progress(progress, first: int, size: int, n: int):
    """progress of all n runs, from the fraction done of the block of size runs from first."""
    return lambda f: progress((first + f * size) / n)


def certify(
    scenario: Scenario,
    *,
    risk: float = RISK,
    beta: float = BETA,
    seed: int = 0,
    workers: int | None = None,
    lanes: int | None = None,
    stop: Stop | None = None,
    runs: int | None = None,
    progress=None,
    first_failure: bool = False,
) -> Certificate:
    """The certificate of the scenario's design over its declared uncertainty; runs overrides N
    (for a quick look: the claim is then at the confidence N gives). first_failure stops at the
    block of runs where one first fails (module docstring)."""
    u = uncertainty_of(scenario)
    n = sample_size(risk, beta) if runs is None else runs
    lanes = widest_lanes(scenario) if lanes is None else lanes
    start = time.perf_counter()
    packing = Packing(u)
    # Runs are drawn a block at a time, which bounds the memory of a large certificate; asked for
    # the verdict alone, a block fills every thread with a quarter of its lane batches.
    block = BLOCK if not first_failure else (workers or os.cpu_count() or 1) * lanes * LANE_BATCH // 4
    parts: list[Outcomes] = []
    for first in range(0, n, block):
        todo = range(first, min(n, first + block))
        block_runs = draws(u, seed, todo, packing)
        on_block = None if progress is None else _block_progress(progress, first, len(todo), n)
        out = run_outcomes(block_runs, u.requirements, lanes=lanes, workers=workers, stop=stop, progress=on_block)
        parts.append(out)
        if first_failure and parts[-1].failed.any():
            break
    out = Outcomes.concat(parts)
    wall = time.perf_counter() - start
    bad = np.flatnonzero(out.failed)
    failed = [
        Failure(int(k), str(out.status[k]), float(out.t_stop[k]), float(out.margin[k]), u.draw(seed, int(k))[2])
        for k in bad
    ]
    if runs is not None:
        beta = float((1.0 - risk) ** n)  # the confidence that N runs give at this risk
    return Certificate(
        runs=n,
        failures=int(bad.size),
        risk=risk,
        beta=beta,
        seed=seed,
        upper=upper_bound(int(bad.size), len(out), beta) if len(out) == n else 1.0,
        worst_margin=float(out.margin.min()),
        lanes=lanes,
        wall_time=wall,
        failed=failed,
        outcomes=out,
        flown=len(out),
    )
