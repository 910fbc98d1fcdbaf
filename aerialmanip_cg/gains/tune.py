"""tune: gains that pass every sufficient condition and the evidence, with the largest margin.

The search runs over the logarithms of the starred gains, eps_bar, eps, k_P and k_D (less the
ones held fixed), in a box from 1/100 to 100 times the scenario's values (eps and eps_bar at
most 1). It maximizes the smallest normalized margin of the sufficient conditions that depend on the
gains (row 5 does not: it must hold, and does or not whatever the gains), where a
row's normalized margin is (rhs - lhs) / max(|lhs|, |rhs|): scale-free, at most 1, positive
when the row holds. Subject to local stability with a margin (spectral abscissa at most
-1 / duration) and the scenario's RK4 step at most RK4_FRACTION of the largest stable step.
SciPy's differential evolution searches the box, started from the scenario's gains, and
Nelder-Mead polishes the best point. The result is then checked by verify_gains with its runs.
"""

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy import optimize

from aerialmanip_cg.files import atomic_write
from aerialmanip_cg.gains.bounds import arm_poses, disturbances, reference_bounds
from aerialmanip_cg.gains.conditions import sufficient_conditions
from aerialmanip_cg.gains.feasibility import infeasibility
from aerialmanip_cg.gains.report import Report
from aerialmanip_cg.gains.stability import local_stability, sample_indices
from aerialmanip_cg.gains.verify import verify_gains
from aerialmanip_cg.scenario import GAIN_NAMES, Gains, Scenario, ScenarioError

# The slowest mode must decay within the run: abscissa <= -1 / duration. Slower loops pass the
# conditions and can still let the arm drift out of Q while they converge (the conditions
# assume q stays in Q); the runs of the candidates decide.
RK4_FRACTION = 0.8
RUN_CANDIDATES = 30  # feasible gain sets whose runs are checked, best first
BOX = 100.0
UNIT_GAINS = ("eps", "eps_bar")  # at most 1: (8) and (20) scale the starred gains down
# Rows the gains cannot move: they must pass, but they do not enter the margin that is maximized.
GAIN_FREE_ROWS = ("5",)
# Infeasible points score below every feasible one, ordered by how far they are from feasible.
_PENALTY = -10.0


@dataclass
class TuneResult:
    passed: bool
    scenario: Scenario  # the input with the tuned gains (or the input when none was found)
    gains: Gains
    margin: float  # the smallest normalized margin of the sufficient conditions
    margins: dict[str, float]  # every row's normalized margin
    reason: str  # why no gain set passes, when passed is False
    evaluations: int
    report: Report | None = None
    kept: tuple[str, ...] = ()
    paper_ordering: bool = False
    notes: list[str] = field(default_factory=list)


def _trial(s: Scenario, free: tuple[str, ...], z: np.ndarray) -> Scenario:
    return replace(s, gains=replace(s.gains, **{n: float(math.exp(v)) for n, v in zip(free, z, strict=True)}))


def tune(
    scenario: Scenario, *, paper_ordering: bool = False, keep: tuple[str, ...] = (), seed: int = 0, maxiter: int = 80
) -> TuneResult:
    """Search the gains; see the module docstring for the objective and the constraints."""
    unknown = sorted(set(keep) - set(GAIN_NAMES))
    if unknown:
        raise ScenarioError(f"--keep: no gain named {', '.join(unknown)} (one of {', '.join(GAIN_NAMES)})")
    free = tuple(n for n in GAIN_NAMES if n not in keep)
    bounds, t, pos = reference_bounds(scenario)
    poses = arm_poses(scenario, t, pos)
    dist = disturbances(scenario)
    reason = infeasibility(scenario, bounds, poses, dist, paper_ordering)
    if reason is not None or not free:
        return TuneResult(
            False,
            scenario,
            scenario.gains,
            -math.inf,
            {},
            reason or "every gain is kept",
            0,
            kept=tuple(keep),
            paper_ordering=paper_ordering,
        )
    idx = sample_indices(scenario, poses, 4)
    candidates: dict[tuple, tuple[float, np.ndarray]] = {}  # feasible points met by the search
    decay = 1.0 / scenario.simulation.duration
    count = [0]

    def score(z: np.ndarray) -> float:
        count[0] += 1
        trial = _trial(scenario, free, z)
        g = trial.gains
        rows, _ = sufficient_conditions(trial, bounds, poses, dist)
        worst = min(r.normalized_margin for r in rows if r.id not in GAIN_FREE_ROWS)
        if paper_ordering and not g.eps_bar > g.eps:
            return _PENALTY - math.log(g.eps / g.eps_bar + 1.0)
        if worst <= 0:
            return _PENALTY + max(worst, -5.0)
        local = local_stability(trial, poses, pos, idx)
        if local.spectral_abscissa > -decay:
            return _PENALTY / 2 - min(local.spectral_abscissa + decay, 5.0)
        if trial.simulation.integrator == "rk4" and trial.simulation.step > RK4_FRACTION * local.max_stable_rk4_step:
            return _PENALTY / 4 - min(trial.simulation.step / local.max_stable_rk4_step, 5.0)
        key = tuple(np.round(z, 2))  # points this close are one candidate
        if key not in candidates or candidates[key][0] < worst:
            candidates[key] = (worst, np.array(z))
        return worst

    x0 = np.log([getattr(scenario.gains, n) for n in free])
    box = [
        (v - math.log(BOX), min(v + math.log(BOX), 0.0) if n in UNIT_GAINS else v + math.log(BOX))
        for n, v in zip(free, x0, strict=True)
    ]
    x0 = np.clip(x0, [b[0] for b in box], [b[1] for b in box])
    found = optimize.differential_evolution(
        lambda z: -score(z), box, x0=x0, seed=seed, maxiter=maxiter, popsize=12, tol=1e-8, polish=False
    )
    polished = optimize.minimize(
        lambda z: -score(np.clip(z, *zip(*box, strict=True))),
        found.x,
        method="Nelder-Mead",
        options={"maxfev": 600, "xatol": 1e-4, "fatol": 1e-6},
    )
    best = np.clip(polished.x, *zip(*box, strict=True)) if polished.fun < found.fun else found.x
    score(best)
    ranked = [z for _, z in sorted(candidates.values(), key=lambda c: -c[0])]
    if not ranked:
        tuned = _trial(scenario, free, best)
        rows, _ = sufficient_conditions(tuned, bounds, poses, dist)
        margins = {r.id: r.normalized_margin for r in rows}
        failing = min((r for r in rows if r.id not in GAIN_FREE_ROWS), key=lambda r: r.normalized_margin)
        why = (
            f"the search found no gains that pass: the best point still fails {failing.id} ({failing.equation})"
            if failing.normalized_margin <= 0
            else "the sufficient conditions can pass, but not together with local stability (slowest mode "
            f"faster than 1/duration = {decay:.3g} 1/s) and the RK4 step"
        )
        return TuneResult(
            False,
            scenario,
            scenario.gains,
            failing.normalized_margin,
            margins,
            why,
            count[0],
            kept=tuple(keep),
            paper_ordering=paper_ordering,
        )
    # The best-scoring candidates, in order, until one passes the runs as well (the conditions
    # assume the arm stays in Q, which only a run shows).
    tried = 0
    for z in ranked[:RUN_CANDIDATES]:
        tried += 1
        tuned = _trial(scenario, free, z)
        report = verify_gains(tuned, maps=False)
        if report.passed:
            break
    rows = report.sufficient
    margins = {r.id: r.normalized_margin for r in rows}
    margin = min(v for k, v in margins.items() if k not in GAIN_FREE_ROWS)
    result = TuneResult(
        report.passed, tuned, tuned.gains, margin, margins, "", count[0], report, tuple(keep), paper_ordering
    )
    result.notes.append(f"{len(ranked)} feasible candidates; runs checked for {tried}")
    if not report.passed:
        failed = ", ".join(c.id for c in report.conditions if not c.passed)
        result.reason = (
            f"the {tried} best gain sets pass the conditions and local stability but not the evidence ({failed}): "
            f"{next(c.note for c in report.conditions if not c.passed)}"
        )
    return result


_TABLE = re.compile(r"^\s*\[")


def tuned_text(source: str, result: TuneResult) -> str:
    """The scenario file's text with only its [gains] table replaced, and a header that records
    the search."""
    lines = source.splitlines()
    start = next((i for i, line in enumerate(lines) if re.match(r"^\s*\[gains\]\s*(#.*)?$", line)), None)
    if start is None:
        raise ScenarioError("the scenario file has no [gains] table to replace")
    end = next((i for i in range(start + 1, len(lines)) if _TABLE.match(lines[i])), len(lines))
    while end > start + 1 and not lines[end - 1].strip():
        end -= 1
    g = result.gains
    block = ["[gains]"] + [f"{n} = {getattr(g, n)!r}" for n in GAIN_NAMES] + [f'saturation = "{g.saturation}"']
    worst = min((k for k in result.margins if k not in GAIN_FREE_ROWS), key=result.margins.get)
    searched = ", ".join(n for n in GAIN_NAMES if n not in result.kept)
    header = [
        "# [gains] written by `aerialmanip-cg tune`: differential evolution over the log of",
        f"# {searched} (kept: {', '.join(result.kept) or 'none'};",
        f"# paper ordering eps_bar > eps: {'yes' if result.paper_ordering else 'no'}), "
        f"{result.evaluations} evaluations of the",
        "# conditions.",
        f"# Smallest normalized margin (rhs - lhs) / max(|lhs|, |rhs|): {result.margin:.4g}, row {worst}; every row:",
        "#   " + ", ".join(f"{k} {v:.3g}" for k, v in result.margins.items()),
    ]
    if result.report is not None and result.report.local is not None:
        loc = result.report.local
        header.append(
            f"# Local stability: spectral abscissa {loc.spectral_abscissa:.4g} 1/s; largest stable RK4 step "
            f"{loc.max_stable_rk4_step:.4g} s."
        )
    return "\n".join(header + lines[:start] + block + lines[end:]) + "\n"


def write_tuned(source_path: Path, result: TuneResult, out: Path) -> None:
    atomic_write(Path(out), tuned_text(Path(source_path).read_text(), result).encode())
