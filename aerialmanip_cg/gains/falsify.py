"""A falsifier: a search of the declared uncertainty for the run with the smallest robustness margin.

The search space is the unit cube of the [uncertainty] dispersions (a point u maps to each
value through its inverse CDF, so the box is each distribution's support, or mean +- 6 std for a
normal) and of the initial state's components with a spread (u maps to nominal + (2u - 1) spread).
The objective is the run's robustness margin (uncertainty.margins), negative iff the run fails:
the smallest of its parts, each guard's and each requirement's margin, each normalized by its own
threshold. A part that stays small everywhere (a guard the design keeps close but never crosses)
would still flatten that minimum and hide a part that can be driven below zero in a corner, so
the search minimizes every part too: a CMA-ES on the margin and one on each part that can fire,
the parts taking turns beside the margin's generations in one call of the cores (_search), until
any run fails.

Method: CMA-ES (the `cma` package) and IPOP restarts, searching R^n through the reflection
z = 1 - |(x mod 2) - 1|, which folds every point onto the cube and is continuous, so the search
needs no bound handling of its own. The margin is a
minimum over time and over guards, continuous but not smooth, and it has no gradient a solver
could use; CMA-ES needs none, adapts to the correlated, badly scaled directions such a margin has,
and asks for a whole population at a time, which is one call of the lane core. SciPy's
differential evolution would do as well on the first two counts but needs more runs for the same
progress at this dimension (10 to 30).

A run the search finds with a negative margin is a counterexample: a pinned scenario (every
drawn value and the initial state written in) that `simulate` reproduces.
"""

import math
import os
import shlex
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from aerialmanip_cg.files import atomic_write
from aerialmanip_cg.gains.certificate import MAX_RUNS
from aerialmanip_cg.packing import UnitCube
from aerialmanip_cg.runs import Outcomes, run_outcomes, widest_lanes
from aerialmanip_cg.scenario import InitialState, Scenario, ScenarioError, scenario_toml
from aerialmanip_cg.simulation import Stop
from aerialmanip_cg.uncertainty import uncertainty_of

BUDGET = 2000
# The smallest population of the search on the margin: CMA-ES's own default (4 + 3 ln n) is
# smaller than a lane call needs. One search on a part shares each call, with PART_SHARE of it.
MIN_POPULATION = 32
PART_SHARE = 0.5
# Counterexamples kept: the most negative margins of the generation that found them.
KEEP = 3


@dataclass(frozen=True)
class Counterexample:
    margin: float
    status: str
    t_stop: float
    values: dict[str, float]
    x0: np.ndarray
    scenario: Scenario  # pinned: its initial state has no spread and every drawn value is written in
    nearest: str  # the guard or requirement whose margin is the run's ("guard left_q", "requirement ee_error_max")

    @property
    def note(self) -> str:
        return f"margin {self.margin:+.4g} ({self.nearest}): {self.status} at t = {self.t_stop:.4g} s"


@dataclass(frozen=True)
class Falsification:
    runs: int
    budget: int
    worst_margin: float
    generations: int  # populations evaluated, each one call of the cores
    restarts: int
    wall_time: float
    counterexamples: list[Counterexample] = field(default_factory=list)
    worst: Counterexample | None = None  # the run with the smallest margin, failed or not

    @property
    def found(self) -> bool:
        return bool(self.counterexamples)

    def claim(self) -> str:
        nearest = f" ({self.worst.nearest})" if self.worst is not None else ""
        if self.found:
            return (
                f"falsifier: {len(self.counterexamples)} counterexample(s) in {self.runs:,} runs, "
                f"worst margin {self.worst_margin:+.3g}{nearest}"
            )
        return f"falsifier: {self.runs:,} runs, worst margin {self.worst_margin:+.3g}{nearest}"


def pinned(scenario: Scenario, x0: np.ndarray) -> Scenario:
    """scenario from exactly x0, with no uncertainty left to draw: a counterexample file's scenario."""
    name = f"{scenario.name[:85]}-counterexample"
    return replace(scenario, name=name, initial=InitialState(nominal=x0, spread=np.zeros(18), seed=0), uncertainty={})


def falsify(
    scenario: Scenario,
    *,
    budget: int = BUDGET,
    seed: int = 0,
    workers: int | None = None,
    lanes: int | None = None,
    stop: Stop | None = None,
    progress=None,
) -> Falsification:
    """Search the declared uncertainty for failing runs with at most `budget` runs; the search
    stops after the generation that finds one."""
    if isinstance(budget, bool) or not isinstance(budget, int) or not 1 <= budget <= MAX_RUNS:
        raise ScenarioError(f"the falsifier's budget must be a number of runs from 1 to {MAX_RUNS:,}, got {budget!r}")
    u = uncertainty_of(scenario)
    space = UnitCube(u, seed)
    lanes = widest_lanes(scenario) if lanes is None else lanes
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2**32 - 2,)))
    start = time.perf_counter()
    evaluated = restarts = calls = 0
    best: tuple[float, tuple] | None = None
    found: list[tuple[float, tuple]] = []

    pool = ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1, thread_name_prefix="amcg-falsify")

    def evaluate(points: np.ndarray) -> Outcomes:
        nonlocal evaluated, best, calls
        calls += 1
        runs = space.runs(points, evaluated)
        out = run_outcomes(runs, u.requirements, lanes=lanes, workers=workers, stop=stop, pool=pool)
        for i in range(len(points)):
            where = (points[i], evaluated + i)
            entry = (float(out.margin[i]), (where, str(out.status[i]), float(out.t_stop[i]), out.nearest(i)))
            if best is None or entry[0] < best[0]:
                best = entry
            if out.failed[i]:
                found.append(entry)
        evaluated += len(points)
        if progress is not None:
            progress(evaluated / budget)
        return out

    try:
        if space.dim == 0:
            evaluate(np.zeros((1, 0)))  # nothing is uncertain: the one run there is
        elif space.dim == 1:
            evaluate(np.linspace(0.0, 1.0, min(budget, 257))[:, None])
        else:
            restarts = _search(space.dim, budget, rng, evaluate, lambda: evaluated, lambda: bool(found))
    finally:
        pool.shutdown(wait=True)
    wall = time.perf_counter() - start
    examples = [_example(space, entry) for entry in sorted(found, key=lambda e: e[0])[:KEEP]]
    return Falsification(
        runs=evaluated,
        budget=budget,
        worst_margin=best[0],
        generations=calls,
        restarts=restarts,
        wall_time=wall,
        counterexamples=examples,
        worst=_example(space, best),
    )


def reflect(x: np.ndarray) -> np.ndarray:
    """R^n onto the unit cube, continuously: 1 - |(x mod 2) - 1| (the identity on [0, 1])."""
    return 1.0 - np.abs(np.mod(x, 2.0) - 1.0)


class _Objective:
    """One CMA-ES with IPOP restarts on one objective: the margin, or one of its parts."""

    def __init__(self, part: str | None, dim: int, population: int, rng: np.random.Generator):
        self.part, self.dim, self.population, self.rng = part, dim, population, rng
        self.restarts = -1
        self.restart()

    def restart(self) -> None:
        import cma

        if self.restarts >= 0:
            self.population *= 2  # IPOP: a larger population explores more of the box
        x0 = 0.5 * np.ones(self.dim) if self.restarts < 0 else self.rng.uniform(0.2, 0.8, self.dim)
        options = {"popsize": self.population, "seed": int(self.rng.integers(1, 2**31 - 1)), "verbose": -9}
        self.es = cma.CMAEvolutionStrategy(x0, 0.3, options)
        self.restarts += 1

    def values(self, out: Outcomes, rows: slice) -> np.ndarray:
        return (out.margin if self.part is None else out.parts[self.part])[rows]


def _search(dim: int, budget: int, rng: np.random.Generator, evaluate, spent, found) -> int:
    """CMA-ES on the margin, and on each of its parts that can fire (finite in the first
    generation), until the budget is spent or a run fails; returns the restarts.

    Every generation asks the margin's search for its population and, in turn, one part's search
    for PART_SHARE of that: where the margin is not masked it is the fastest way to a failure, and
    no part goes unsearched. A part that is the smallest in most of the margin search's last runs
    is what that search already minimizes, and waits for its next turn."""
    margin = _Objective(None, dim, max(MIN_POPULATION, 4 + int(3 * math.log(dim))), rng)
    parts: list[_Objective] = []
    turn, led, first = 0, None, True
    while spent() < budget and not found():
        chosen = [margin]
        for _ in range(len(parts)):
            candidate = parts[turn % len(parts)]
            turn += 1
            if candidate.part != led:
                chosen.append(candidate)
                break
        asked = []
        for search in chosen:
            take = min(search.population, budget - spent() - sum(len(x) for _, x in asked))
            if take > 0:
                asked.append((search, np.array(search.es.ask(number=take))))
        out = evaluate(reflect(np.concatenate([x for _, x in asked])))
        start = 0
        for search, x in asked:
            rows = slice(start, start + len(x))
            start += len(x)
            if len(x) == search.population:  # the budget's last runs: evaluated, not told
                # A non-finite run has margin -inf; CMA-ES takes finite values (and the search stops there).
                search.es.tell(list(x), list(np.maximum(search.values(out, rows), -1e6)))
            if search.es.stop():
                search.restart()
        if first:
            # A part that is +inf in every run is a guard that cannot fire (no limit) or a
            # requirement no run reaches: nothing to search. With one part left it is the margin.
            population = int(PART_SHARE * margin.population)
            live = [name for name, m in out.parts.items() if np.isfinite(m).any()]
            parts = [_Objective(name, dim, population, rng) for name in live] if len(live) > 1 else []
            first = False
        # The part most of the margin search's runs came closest to (ties: the first part listed,
        # so the search does not depend on the hash seed).
        leaders = Counter(out.nearest(k) for k in range(len(asked[0][1])))
        led = leaders.most_common(1)[0][0] if leaders else None
    return sum(search.restarts for search in [margin, *parts])


def _example(space: UnitCube, entry: tuple[float, tuple]) -> Counterexample:
    margin, ((z, k), status, t_stop, nearest) = entry
    scenario, x0, values = space.run(z, k)
    return Counterexample(margin, status, t_stop, values, x0, pinned(scenario, x0), nearest)


def counterexample_folder(out: Path) -> Path:
    """out made ready for write_counterexamples before any run: the files it will write are not
    folders, and the counterexample files an earlier search left there (and only those) are
    removed, so that the folder holds this search's counterexamples or none."""
    for k in range(1, KEEP + 1):
        if (out / f"counterexample-{k}.toml").is_dir():
            raise ScenarioError(f"{out / f'counterexample-{k}.toml'}: is a folder, where a counterexample is written")
    for old in out.glob("counterexample-*.toml"):
        if old.stem.removeprefix("counterexample-").isdigit() and old.is_file():
            old.unlink()
    return out


def write_counterexamples(result: Falsification, out: Path, source: Scenario) -> list[Path]:
    """Each counterexample as a scenario file in out (counterexample-K.toml) that `aerialmanip-cg
    simulate` reproduces: its initial state and every drawn value written in."""
    paths = []
    for k, ex in enumerate(result.counterexamples, start=1):
        path = out / f"counterexample-{k}.toml"
        drawn = ", ".join(f"{name} = {v:.10g}" for name, v in ex.values.items()) or "no dispersed values"
        header = (
            f"A counterexample to '{source.name}' found by aerialmanip-cg falsify ({result.runs} runs): "
            f"{ex.note}.\nDrawn: {drawn}.\nThe initial state is pinned (no spread). Generated by aerialmanip-cg "
            f"{_version()}; reproduce with: aerialmanip-cg simulate {shlex.quote(str(path))}"
        )
        atomic_write(path, scenario_toml(ex.scenario, header, description=f"counterexample: {ex.note}").encode())
        paths.append(path)
    return paths


def _version() -> str:
    from aerialmanip_cg import __version__

    return __version__
