"""Many runs for their outcomes only (status, stop time, metrics, margin), nothing recorded.

The runs of the paper's model with RK4 go through the lane core (4 or 8 runs per instruction
stream, aerialmanip_cg/_native/lanes.h) where this build and CPU have one; the others, and
`lanes=1`, through the scalar core. Each run's outcome is the one it has in any lane, next to
any other runs. NumPy only: certificates and searches run here without the campaign stack.
"""

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from aerialmanip_cg import _core
from aerialmanip_cg.scenario import Scenario, ScenarioError
from aerialmanip_cg.simulation import (
    GUARDS,
    METRICS,
    PAUSED,
    STATUS_NAMES,
    Interrupted,
    Plan,
    Stop,
    guard_margins,
    initial_state,
    metrics,
    plan,
    run_metrics,
)
from aerialmanip_cg.uncertainty import failed, requirement_margins

# Runs handed to the lane core per call, in lane widths: between calls a stopping search is seen.
LANE_BATCH = 64

__all__ = [
    "Interrupted",
    "Outcomes",
    "PackedRuns",
    "Stop",
    "lane_cores",
    "lane_eligible",
    "run_outcomes",
    "run_states",
]


def lane_cores() -> dict[int, str]:
    """The lane cores this build and CPU run (lanes -> instruction set), widest first; empty
    without them (another CPU or C library), or when AMCG_NO_LANES is set in the environment."""
    if os.environ.get("AMCG_NO_LANES"):
        return {}
    return {lanes: isa for isa, lanes, _ in _core.lane_cores()}


def lane_eligible(scenario: Scenario) -> bool:
    """Whether runs of the scenario have a lane form: the paper's model with continuous RK4."""
    return not scenario.truth_plant and scenario.simulation.integrator == "rk4"


def widest_lanes(scenario: Scenario) -> int:
    """The lanes runs of the scenario take by default: the widest core, or 1 (the scalar core)."""
    return next(iter(lane_cores()), 1) if lane_eligible(scenario) else 1


@dataclass(frozen=True)
class PackedRuns:
    """Runs as the cores take them, without a Scenario each (aerialmanip_cg.packing): one plan's
    functions, and per run its configuration (an index into config), its closed-loop parameter
    vector and its driver initial state (simulation.initial_state's)."""

    plan: Plan
    config: tuple[dict, ...]
    group: np.ndarray
    params: np.ndarray
    x0: np.ndarray
    air: np.ndarray | None = None  # with the air (Plan.wind): each run's rows (runs, n_steps + 1, 3)

    def __len__(self) -> int:
        return self.params.shape[0]

    def __getitem__(self, rows: slice) -> "PackedRuns":
        air = self.air[rows] if self.air is not None else None
        return replace(self, group=self.group[rows], params=self.params[rows], x0=self.x0[rows], air=air)

    def plan_of(self, k: int) -> Plan:
        """Run k's plan, as the scalar core takes it."""
        return replace(self.plan, params=self.params[k], config=self.config[self.group[k]])


Runs = Sequence[tuple[Scenario, np.ndarray]] | PackedRuns


# Runs per lane call in the air, whose rows (24 bytes a step) are made for a call at a time.
AIR_CALL_RUNS = 256


def _lane_call(
    lanes: int, step: str, config: dict, params: np.ndarray, x0: np.ndarray, stop: Stop | None, air=None
) -> list:
    """The lane core's final states of runs (params, x0); air None, or each run's rows (an array,
    or a callable of the run indices that makes them, AIR_CALL_RUNS at a time)."""
    if air is None:
        done = _core.simulate_lanes(lanes, step, config, params, x0, np.empty_like(x0), getattr(stop, "flag", None))
        if any(state["code"] == PAUSED for state in done):
            raise Interrupted
        return done
    done = []
    for first in range(0, len(params), AIR_CALL_RUNS):
        part = slice(first, first + AIR_CALL_RUNS)
        rows = air(range(len(params))[part]) if callable(air) else air[part]
        x = np.ascontiguousarray(x0[part])
        got = _core.simulate_lanes(
            lanes, step, config, np.ascontiguousarray(params[part]), x, np.empty_like(x),
            getattr(stop, "flag", None), None if rows is None else np.ascontiguousarray(rows),
        )  # fmt: skip
        if any(state["code"] == PAUSED for state in got):
            raise Interrupted
        done += got
    return done


def stacked_air(plans: Sequence[Plan]) -> np.ndarray | None:
    """The plans' air rows stacked, (runs, n_steps + 1, 3), for plans of one run length: zeros
    for a run in the paper's wind (which ignores them); None when no run flies the air."""
    if all(p.wind is None for p in plans):
        return None
    still = np.zeros((plans[0].config["n_steps"] + 1, 3))
    return np.array([still if p.wind is None else p.air() for p in plans])


def run_states(runs: Runs, lanes: int, stop: Stop | None = None) -> list[dict]:
    """The driver's final state of each run ((scenario, x0) pairs or PackedRuns), in order; with
    lanes > 1 the runs are grouped by step function and configuration (a dispersed max_pitch
    changes it) per lane call. Interrupted once stop is set (within 256 steps on the lane core)."""
    packed = isinstance(runs, PackedRuns)
    if lanes == 1:
        if packed:
            air = runs.air if runs.air is not None else [None] * len(runs)
            return [run_metrics(runs.plan_of(k), runs.x0[k], stop, air[k]) for k in range(len(runs))]
        return [run_metrics(plan(s), initial_state(s, x0), stop) for s, x0 in runs]
    if lanes not in lane_cores():
        raise ScenarioError(f"no {lanes}-lane core on this machine (it has: {lane_cores() or 'none'})")
    states: list[dict | None] = [None] * len(runs)
    if packed:
        for g, config in enumerate(runs.config):
            rows = np.flatnonzero(runs.group == g)
            air = runs.air[rows] if runs.air is not None else None
            done = _lane_call(lanes, runs.plan.step, config, runs.params[rows], runs.x0[rows], stop, air)
            for k, state in zip(rows, done, strict=True):
                states[k] = state
        return states
    groups: dict[tuple, list[tuple[int, Plan, np.ndarray]]] = {}
    for k, (s, x0) in enumerate(runs):
        p = plan(s)
        groups.setdefault((p.step, tuple(sorted(p.config.items()))), []).append((k, p, initial_state(s, x0)))
    for (step, config), members in groups.items():
        params = np.array([m[1].params for m in members])
        x0 = np.array([m[2] for m in members], dtype=np.float64)
        air = lambda part, members=members: stacked_air([members[i][1] for i in part])  # noqa: E731
        if all(m[1].wind is None for m in members):
            air = None
        done = _lane_call(lanes, step, dict(config), params, x0, stop, air)
        for (k, _, _), state in zip(members, done, strict=True):
            states[k] = state
    return states


@dataclass(frozen=True)
class Outcomes:
    """Outcomes of runs, one entry per run: status names, stop times, METRICS, the robustness
    margin (uncertainty.margins), its parts (each guard's and each requirement's margin) and
    whether each run failed its requirements."""

    status: np.ndarray
    t_stop: np.ndarray
    metrics: dict[str, np.ndarray]
    margin: np.ndarray
    failed: np.ndarray
    # "guard <status>" and "requirement <metric>": the margin is their smallest, row by row.
    parts: dict[str, np.ndarray]

    def __len__(self) -> int:
        return self.status.size

    def nearest(self, k: int) -> str:
        """The guard or requirement run k came closest to violating (or violated most)."""
        return min(self.parts, key=lambda name: self.parts[name][k])

    @staticmethod
    def concat(parts: Sequence["Outcomes"]) -> "Outcomes":
        """The outcomes of consecutive blocks of runs as one, in order."""
        if len(parts) == 1:
            return parts[0]
        join = np.concatenate
        return Outcomes(
            status=join([p.status for p in parts]),
            t_stop=join([p.t_stop for p in parts]),
            metrics={k: join([p.metrics[k] for p in parts]) for k in parts[0].metrics},
            margin=join([p.margin for p in parts]),
            failed=join([p.failed for p in parts]),
            parts={k: join([p.parts[k] for p in parts]) for k in parts[0].parts},
        )

    @staticmethod
    def of(states: Sequence[dict], requirements: dict[str, float]) -> "Outcomes":
        rows = [metrics(s) for s in states]
        status = np.array([STATUS_NAMES[s["code"]] for s in states], dtype=object)
        values = {k: np.array([r[k] for r in rows], dtype=float) for k in METRICS}
        guards = [guard_margins(s) for s in states]
        parts = {f"guard {g}": np.array([m[g] for m in guards], dtype=float) for g in GUARDS}
        required = requirement_margins(values["guard_margin"], values, requirements)
        parts |= {f"requirement {k}": m for k, m in required.items()}
        return Outcomes(
            status=status,
            t_stop=np.array([s["t"] for s in states], dtype=float),
            metrics=values,
            margin=np.minimum.reduce(list(parts.values())),  # uncertainty.margins, from its parts
            failed=np.array([failed(st, r, requirements) for st, r in zip(status, rows, strict=True)], dtype=bool),
            parts=parts,
        )


def run_outcomes(
    runs: Runs,
    requirements: dict[str, float],
    *,
    lanes: int = 1,
    workers: int | None = None,
    stop: Stop | None = None,
    pool: ThreadPoolExecutor | None = None,
    progress=None,
) -> Outcomes:
    """The outcomes of runs ((scenario, x0) pairs or PackedRuns), in order, on `workers` threads
    (default: one per core), each batch of LANE_BATCH lane widths on the lane core of `lanes` (1:
    the scalar core, a run at a time).
    With stop set, Interrupted is raised at the next batch. pool, when given, runs the batches
    (a caller that calls many times keeps its threads). progress, when given, is called with the
    fraction of the batches done."""
    stop = stop or Stop()
    n = workers or os.cpu_count() or 1
    # Batches of whole lane widths, at most LANE_BATCH of them, and enough batches for every thread.
    share = -(-len(runs) // (n * lanes)) * lanes
    batch = max(lanes, min(LANE_BATCH * lanes if lanes > 1 else 8, share))
    parts = [runs[i : i + batch] for i in range(0, len(runs), batch)]

    def one(part):
        if stop.is_set():
            raise Interrupted
        return run_states(part, lanes, stop)

    own = pool is None
    pool = pool or ThreadPoolExecutor(max_workers=min(n, max(1, len(parts))), thread_name_prefix="amcg-runs")
    futures = [pool.submit(one, p) for p in parts]
    try:
        states = []
        for k, f in enumerate(futures, start=1):
            states += f.result()
            if progress is not None:
                progress(k / len(futures))
    except BaseException:
        stop.set()  # a Ctrl-C or an error: running batches end, queued ones never start
        for f in futures:
            f.cancel()
        raise
    finally:
        if own:
            pool.shutdown(wait=True)
    return Outcomes.of(states, requirements)
