"""simulate: closed-loop runs in the compiled core, reference and wind evaluated in C.

The driver (aerialmanip_cg/_native/simulate.c) advances many steps per call and checks the
guards at every step: the arm leaving Q (5), |v_c| below its bound (17), the pitch nearing the
ZYX singularity, a non-finite state. Python only allocates the output and names the outcome.
"""

import math
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aerialmanip_cg import _core
from aerialmanip_cg.core import (
    CLOSED_LOOP_PARAMS,
    LAYOUTS,
    cached_pack,
    call,
    controller_states,
    function,
    index,
    qualified,
)
from aerialmanip_cg.plant import truth_blocks
from aerialmanip_cg.scenario import Drag, Scenario, ScenarioError, Sensing, Wind

# Status codes and integrators, named by the driver (simulate.c).
STATUS_NAMES: tuple[str, ...] = _core.statuses()
_CODE = {name: code for code, name in enumerate(STATUS_NAMES)}
COMPLETED, LEFT_Q, VC_LOW, PITCH, NOT_FINITE, STEP_UNDERFLOW, VC_DOWN, BUFFER_FULL, PAUSED = (
    _CODE[name]
    for name in (
        "completed",
        "left_q",
        "vc_low",
        "pitch",
        "not_finite",
        "step_underflow",
        "vc_down",
        "buffer_full",
        "paused",
    )
)
if TYPE_CHECKING:
    import pandas as pd

METHODS = {name: code for code, name in enumerate(_core.methods())}
# Points the driver visits per call: between calls Python sees Ctrl-C (about 0.1 s of RK4 steps).
VISIT_BUDGET = 50_000
# The run's figures of merit, computed in C over the points at t >= transient (simulate.h).
# rotor_saturation is the fraction of all steps at which the mixer limited a rotor (0 without [rotors]);
# guard_margin, over every step (the transient too), is negative iff a guard stopped the run (simulate.h).
METRICS = (
    "ee_error_max",
    "ee_error_rms",
    "uav_error_max",
    "uav_error_rms",
    "thrust_max",
    "cond_J_max",
    "v_c_min",
    "rotor_saturation",
    "guard_margin",
)
# The guards, by the status each stops a run with; the driver's state holds each one's margin over
# the run as margin_<status> (simulate.h), and the metric guard_margin is the smallest of them.
GUARDS: tuple[str, ...] = _core.guards()


@dataclass(frozen=True)
class Status:
    """How a run ended: code 0 is a completed run; otherwise reason says why it stopped, at time t."""

    code: int
    reason: str
    t: float

    @property
    def ok(self) -> bool:
        return self.code == COMPLETED


@dataclass(frozen=True, repr=False)
class Result:
    """One row per output time; layouts as in docs/paper_notes.md.

    With the truth plant (docs/truth_plant.md): rotors and rotor_commands are the rotors' thrusts
    and the mixer's commands (N, one column per rotor) when the scenario has [rotors], measured
    is the state the controller saw when it has [sensing]; otherwise they are None.
    controller_states holds the controller's own states (a column per name of state_names, e.g.
    the integrators of derive/controllers/integral.py), None for a controller without any.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    w: np.ndarray
    r: np.ndarray
    diagnostics: np.ndarray  # columns: derive/layout.py DIAGNOSTICS
    status: Status
    steps: int
    rejected_steps: int
    thrust_saturated_steps: int
    wall_time: float
    scenario: Scenario
    metrics: dict[str, float]  # METRICS, computed in C at every step after the transient
    rotors: np.ndarray | None = None
    rotor_commands: np.ndarray | None = None
    measured: np.ndarray | None = None
    rotor_saturated_steps: int = 0
    controller_states: np.ndarray | None = None
    # Each guard's margin over the run, by the status it stops a run with (guard_margins()).
    guard_margins: dict[str, float] | None = None
    # With [wind] model = "dryden": the air's velocity at the vehicle (m/s, inertial) at each row.
    air: np.ndarray | None = None

    @property
    def state_names(self) -> tuple[str, ...]:
        """The names of the controller's states, the columns of controller_states."""
        return controller_states(self.scenario.controller)

    def controller_state(self, name: str) -> np.ndarray:
        """One controller state over the run, by name."""
        if name not in self.state_names:
            raise KeyError(
                f"controller '{self.scenario.controller}' has no state {name!r}"
                f" (it has {', '.join(self.state_names) or 'none'})"
            )
        return self.controller_states[:, self.state_names.index(name)]

    def __repr__(self) -> str:
        return (
            f"Result(scenario={self.scenario.name!r}, rows={self.t.size}, t=[{self.t[0]:g}, {self.t[-1]:g}] s, "
            f"steps={self.steps}, status={self.status.reason!r})"
        )

    def _repr_html_(self) -> str:
        from aerialmanip_cg.notebook import result_html

        return result_html(self)

    def to_dataframe(self) -> "pd.DataFrame":
        """A pandas DataFrame: a row per output time, a column per named entry (with its unit).
        pandas is in the campaign extra: pip install 'aerialmanip-cg[campaign]'."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Result.to_dataframe needs pandas: pip install 'aerialmanip-cg[campaign]'") from None

        from aerialmanip_cg.export import csv_header, table

        return pd.DataFrame(table(self), columns=csv_header(self))

    def save(self, out: str | Path) -> list[Path]:
        """What `aerialmanip-cg simulate` writes: results.npz, results.csv, summary.json, figures."""
        from aerialmanip_cg.export import write_results
        from aerialmanip_cg.figures import write_figures
        from aerialmanip_cg.summary import summarize

        out = Path(out)
        return write_results(self, summarize(self), out) + write_figures(self, out)

    def plot(self, out: str | Path | None = None) -> dict:
        """The figures of Figures 4-9 (matplotlib Figure objects, by file name); with out, also written."""
        from aerialmanip_cg.figures import figures, write_figures

        if out is not None:
            write_figures(self, Path(out))
        return figures(self)

    @property
    def p_e(self) -> np.ndarray:
        return self.diagnostics[:, 0:3]

    @property
    def cond_J(self) -> np.ndarray:
        return self.diagnostics[:, index("diagnostics", "cond_J")]

    @property
    def v_c_norm(self) -> np.ndarray:
        return self.diagnostics[:, index("diagnostics", "v_c_norm")]

    @property
    def theta_c(self) -> np.ndarray:
        return self.diagnostics[:, index("diagnostics", "phi_c") : index("diagnostics", "psi_c") + 1]

    @property
    def end_effector_error(self) -> np.ndarray:
        return self.p_e - self.r[:, 0:3]

    @property
    def uav_error(self) -> np.ndarray:
        return self.x[:, 0:3] - self.r[:, 9:12]


# The closed-loop vector's blocks, in order: the gains, each controller's, close it.
_BLOCKS = tuple(dict.fromkeys(block for block, _ in CLOSED_LOOP_PARAMS)) + ("gains",)


def closed_loop_params(scenario: Scenario) -> np.ndarray:
    """The parameter vector of the generated closed-loop functions: the true plant, the
    controller's model of it, limits, reference, wind, links, rotors and the controller's gains.
    Each table's block is packed once per (immutable) table, so a campaign run repacks only what
    it changed."""
    s = scenario
    links, rotors = truth_blocks(s)
    parts = {
        "plant": cached_pack(s.plant, "plant"),
        "model": cached_pack(s.controller_model, "plant"),
        "gains": cached_pack(s.gains, "gains"),
        "limits": cached_pack(s.limits, "limits"),
        "reference_params": cached_pack(s.reference, "reference_params"),
        "wind": cached_pack(s.wind, "wind"),
        "links": links,
        "rotors": rotors,
        "drag": cached_pack(s.drag if s.drag is not None else _NO_DRAG, "drag"),
    }
    return np.concatenate([parts[block] for block in _BLOCKS])


_NO_DRAG = Drag()


@dataclass(frozen=True)
class Plan:
    """What the driver needs for one run of a scenario: the two generated functions, the
    configuration by field name (amcg_sim_config), the parameter vector, and for the truth plant
    its state size and the sensing."""

    rk4: int
    rhs: int
    config: dict
    params: np.ndarray
    n_state: int = 18
    sensing: Sensing | None = None
    step: str = ""  # the RK4 step function's name
    n_controller_states: int = 0  # last in the state
    wind: Wind | None = None  # with [wind] model = "dryden": the air the run's rows come from

    def air(self) -> np.ndarray | None:
        """The run's air, a row per step (n_steps + 1, 3), or None with the paper's wind."""
        return None if self.wind is None else self.wind.rows(self.config["h"], self.config["n_steps"] + 1)

    @property
    def rows(self) -> int:
        """Output rows to allocate: for RK4 exactly every output_every-th step, the last one and the
        start; for BS23 as many as steps of max_step, and a margin (the buffer grows if needed)."""
        c = self.config
        if c["method"] == METHODS["rk4"]:
            return c["n_steps"] // c["output_every"] + 2
        return int(c["t_end"] / c["h_max"]) // c["output_every"] + 16


# Requests checked before any work: the steps of one run, and the memory of its output rows.
MAX_STEPS = 10**8  # about two minutes of RK4 steps
MAX_AIR_STEPS = 10**7  # 240 MB of air rows
MAX_OUTPUT_BYTES = 2 << 30
# The driver's output row: t, x, u, w, r, diagnostics, rotor thrusts, rotor commands, measurement;
# then the controller's states, as many as it has.
_SIZES = {
    "t": 1,
    "x": len(LAYOUTS["state"]),
    "u": len(LAYOUTS["input"]),
    "w": len(LAYOUTS["disturbance"]),
    "r": len(LAYOUTS["reference"]),
    "diag": len(LAYOUTS["diagnostics"]),
    "rotors": len(LAYOUTS["rotor_state"]),
    "rotor_command": len(LAYOUTS["rotor_state"]),
    "y": len(LAYOUTS["state"]),
}
ROW_BYTES = 8 * sum(_SIZES.values())


def whole_steps(duration: float, h: float) -> int:
    """The whole number of RK4 steps in duration; ScenarioError when there is none or it is not whole."""
    n = duration / h
    if not n <= MAX_STEPS:
        raise ScenarioError(
            f"duration {duration:g} s is {n:.3g} steps of {h:g} s; at most {MAX_STEPS:.0e} steps per run"
        )
    k = round(n)
    if k < 1 or abs(k - n) > 1e-9 * max(1.0, n):
        near = sorted({max(1, math.floor(n)), math.ceil(n)})
        raise ScenarioError(
            f"duration {duration:g} s is not a whole number of steps of {h:g} s "
            f"(use {' or '.join(f'{j * h:.10g} s' for j in near)})"
        )
    return k


def plan(scenario: Scenario, duration: float | None = None, output_every: int | None = None) -> Plan:
    """The run's configuration, with every request checked against the limits above."""
    sim = scenario.simulation
    duration = sim.duration if duration is None else duration
    every = sim.output_every if output_every is None else output_every
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0 < duration < math.inf:
        raise ScenarioError(f"duration must be a positive finite number of seconds, got {duration!r}")
    if isinstance(every, bool) or not isinstance(every, int) or not 1 <= every <= 2**62:
        raise ScenarioError(f"output_every must be an integer from 1 to 2^62, got {every!r}")
    if sim.integrator == "rk4":
        n_steps = whole_steps(duration, sim.step)
        if scenario.wind.air:
            scenario.wind.check_step(sim.step)
        if scenario.wind.air and n_steps >= MAX_AIR_STEPS:
            raise ScenarioError(
                f"duration {duration:g} s is {n_steps} steps; a run in the air holds a row of air per step, "
                f"at most {MAX_AIR_STEPS:.0e} steps"
            )
    elif duration / sim.max_step > MAX_STEPS:
        raise ScenarioError(f"duration {duration:g} s needs more than {MAX_STEPS:.0e} steps of max_step")
    else:
        n_steps = 1
    sat = scenario.gains.saturation
    stepper = "cl_rk4_sampled" if sim.control == "sampled" else "cl_rk4"
    if scenario.truth_plant:
        links = "links" if scenario.links is not None else "paper"
        stepper = f"truth_{links}_rk4_sampled" if sim.control == "sampled" else f"truth_{links}_rk4"
    config = {
        "method": METHODS[sim.integrator],
        "t_origin": 0.0,
        "n_steps": n_steps,
        "t_end": duration,
        "h": sim.step,
        "h_max": sim.max_step,
        "h_min": 1e-12 * max(1.0, duration),
        "rtol": sim.rtol,
        "atol": sim.atol,
        "output_every": every,
        "visit_budget": VISIT_BUDGET,
        "max_pitch": scenario.limits.max_pitch,
        "transient": sim.transient,
    }
    step = qualified(f"{stepper}_{sat}", scenario.arm, scenario.controller)
    n_c = len(controller_states(scenario.controller))
    p = Plan(
        function(f"{stepper}_{sat}", scenario.arm, scenario.controller)[0],
        function(f"cl_rhs_{sat}", scenario.arm, scenario.controller)[0],
        config,
        closed_loop_params(scenario),
        (len(LAYOUTS["truth_state"]) if scenario.truth_plant else 18) + n_c,
        scenario.sensing,
        step,
        n_c,
        scenario.wind if scenario.wind.air else None,
    )
    row_bytes = ROW_BYTES + 8 * n_c
    if p.rows * row_bytes > MAX_OUTPUT_BYTES:
        raise ScenarioError(
            f"{p.rows} output rows need {p.rows * row_bytes / 2**30:.1f} GiB, more than the "
            f"{MAX_OUTPUT_BYTES / 2**30:.0f} GiB allowed: record fewer with --output-every "
            f"{math.ceil(p.rows * row_bytes / MAX_OUTPUT_BYTES) * every}"
        )
    return p


def metrics(state: dict) -> dict[str, float]:
    """METRICS from the driver's accumulators; NaN when no point passed the transient."""
    n = state["count"]
    if n == 0:
        return {**dict.fromkeys(METRICS, math.nan), "guard_margin": min(guard_margins(state).values())}
    return {
        "ee_error_max": state["ee_error_max"],
        "ee_error_rms": math.sqrt(state["ee_error_sumsq"] / n),
        "uav_error_max": state["uav_error_max"],
        "uav_error_rms": math.sqrt(state["uav_error_sumsq"] / n),
        "thrust_max": state["thrust_max"],
        "cond_J_max": state["cond_J_max"],
        "v_c_min": state["v_c_min"],
        "rotor_saturation": state["rotor_saturated"] / max(state["step"], 1),
        "guard_margin": min(guard_margins(state).values()),
    }


class Measurement:
    """The sensing of one run: the noise rows, drawn in step order from the run's generator (so a
    run's noise does not depend on how the driver's calls split it), and the delay line."""

    N_STATE = 18

    def __init__(self, sensing: Sensing, points: int):
        self.points = points  # the run's points: steps + 1
        self.rng = np.random.default_rng(sensing.seed)
        self.std = sensing.noise_std
        self.noise = np.empty((0, self.N_STATE))
        self.first = 0
        self.history = np.zeros((sensing.delay + 1, self.N_STATE))

    def at(self, step: int) -> tuple[np.ndarray, int, np.ndarray]:
        """The driver's sensing argument from step on: noise rows for VISIT_BUDGET steps, or to the end."""
        self.noise = self.noise[max(0, step - self.first) :]
        self.first = step
        missing = min(VISIT_BUDGET + 1, self.points - step) - self.noise.shape[0]
        if missing > 0:
            fresh = self.rng.standard_normal((missing, self.N_STATE)) * self.std
            self.noise = np.ascontiguousarray(np.concatenate([self.noise, fresh]))
        return self.noise, self.first, self.history


def initial_state(scenario: Scenario, x0: np.ndarray) -> np.ndarray:
    """The driver's initial state: x0, with the truth plant the rotor thrusts, which start at
    the mixer's commands for the control at x0 (zero without [rotors]), and the controller's own
    states, which start at zero."""
    x0 = np.asarray(x0, dtype=np.float64)
    c0 = np.zeros(len(controller_states(scenario.controller)))
    if not scenario.truth_plant:
        return np.concatenate([x0, c0])
    f0 = np.zeros(len(LAYOUTS["rotor_state"]))
    if scenario.rotors is not None:
        pair = {"arm": scenario.arm, "controller": scenario.controller}
        (r0, _), _ = call("signals", 1, [np.zeros(1), closed_loop_params(scenario)], **pair)
        inputs = [cached_pack(scenario.gains, "gains"), cached_pack(scenario.controller_model, "plant")]
        outputs, _ = call(
            f"control_{scenario.gains.saturation}",
            1,
            [x0, *([c0] if c0.size else []), r0[0], *inputs, cached_pack(scenario.limits, "limits")],
            **pair,
        )
        (command, _), _ = call("rotor_mixer", 1, [outputs[0][0], cached_pack(scenario.rotors, "rotors")], **pair)
        f0 = command[0]
    return np.concatenate([x0, f0, c0])


def _sensing_arg(measurement: Measurement | None, state: dict):
    return None if measurement is None else measurement.at(state["step"])


class Interrupted(Exception):
    """Raised inside a run or a batch when its caller is being stopped."""


class Stop:
    """A stop request that the compiled drivers see too: set() from any thread, and a run on the
    scalar core ends at its next pause (VISIT_BUDGET points), a lane batch within 256 steps."""

    def __init__(self):
        self.flag = np.zeros(1)  # read by the lane driver (lanes.h)
        self._event = threading.Event()

    def set(self) -> None:
        self.flag[0] = 1.0
        self._event.set()

    def is_set(self) -> bool:
        return self._event.is_set()


def guard_margins(state: dict) -> dict[str, float]:
    """Each guard's margin over the run (by status name): its smallest normalized distance to
    firing, negative iff it stopped the run (simulate.h)."""
    return {g: state[f"margin_{g}"] for g in GUARDS}


def run_metrics(
    p: Plan, x0: np.ndarray, stop: "Stop | threading.Event | None" = None, air: np.ndarray | None = None
) -> dict:
    """A run for its metrics only: nothing recorded. x0 is initial_state's; air the run's rows
    (Plan.air's, drawn here when not given). Returns the driver's final state; raises Interrupted
    at a pause once stop is set."""
    x = np.array(x0, dtype=np.float64)
    state = _core.start_state(0.0, p.config["h"])
    none = (None,) * 10
    measurement = Measurement(p.sensing, p.config["n_steps"] + 1) if p.sensing is not None else None
    air = p.air() if air is None else air
    while True:
        state = _core.simulate(
            p.rk4, p.rhs, p.config, p.params, x, state, 0, none, _sensing_arg(measurement, state), air
        )
        if state["code"] != PAUSED:
            return state
        if stop is not None and stop.is_set():
            raise Interrupted


def status_reason(code: int, t: float, scenario: Scenario, last_diag: np.ndarray, last_x: np.ndarray) -> str:
    lim = scenario.limits
    if code == COMPLETED:
        return "completed"
    if code == LEFT_Q:
        cond = last_diag[index("diagnostics", "cond_J")]
        return f"the arm left Q at t = {t:.4f} s: cond J = {cond:.6g} > K_Q = {lim.K_Q:g}"
    if code == VC_LOW:
        vc = last_diag[index("diagnostics", "v_c_norm")]
        return f"|v_c| = {vc:.3g} N fell below v_c_min = {lim.v_c_min:g} N at t = {t:.4f} s (17)"
    if code == PITCH:
        return f"pitch {last_x[4]:.3f} rad beyond max_pitch = {lim.max_pitch:g} rad at t = {t:.4f} s"
    if code == NOT_FINITE:
        return f"the state or the control stopped being finite at t = {t:.4f} s (divergence)"
    if code == VC_DOWN:
        return (
            f"v_c points down at t = {t:.4f} s (theta_c = {last_diag[index('diagnostics', 'theta_c')]:.3f} rad): "
            "the attitude reference (18) would flip"
        )
    if code == STEP_UNDERFLOW:
        return f"the adaptive step fell below its minimum at t = {t:.4f} s (stiff or diverging)"
    return f"unknown status {code}"


def _run_one(
    scenario: Scenario,
    seed: int | None,
    duration: float | None,
    output_every: int | None,
    progress: Callable[[float], None] | None = None,
) -> Result:
    p = plan(scenario, duration, output_every)
    sim = scenario.simulation
    x = initial_state(scenario, scenario.initial.draw(seed))
    capacity = p.rows
    kept = {k for k in _SIZES if k not in ("rotors", "rotor_command", "y")}
    kept |= {"rotors", "rotor_command"} if scenario.rotors is not None else set()
    kept |= {"y"} if scenario.sensing is not None else set()
    sizes = {**_SIZES, "c": p.n_controller_states}
    kept |= {"c"} if p.n_controller_states else set()
    bufs = {k: np.empty((capacity, n)) if k in kept else None for k, n in sizes.items()}
    measurement = Measurement(p.sensing, p.config["n_steps"] + 1) if p.sensing is not None else None
    rows = 0
    state = _core.start_state(0.0, sim.step)
    start = time.perf_counter()
    air = p.air()
    while True:
        views = tuple(b[rows:] if b is not None else None for b in bufs.values())
        state = _core.simulate(
            p.rk4, p.rhs, p.config, p.params, x, state, capacity - rows, views, _sensing_arg(measurement, state), air
        )
        rows += state["rows"]
        if progress is not None:
            progress(state["t"] / p.config["t_end"])
        if state["code"] == BUFFER_FULL:
            capacity *= 2
            bufs = {
                k: np.concatenate([b[:rows], np.empty((capacity - rows, b.shape[1]))]) if b is not None else None
                for k, b in bufs.items()
            }
        elif state["code"] != PAUSED:
            break
    wall = time.perf_counter() - start
    out = {k: b[:rows] if b is not None else None for k, b in bufs.items()}
    code = state["code"]
    t_stop = float(out["t"][-1, 0])
    status = Status(code, status_reason(code, t_stop, scenario, out["diag"][-1], out["x"][-1]), t_stop)
    return Result(
        t=out["t"][:, 0],
        x=out["x"],
        u=out["u"],
        w=out["w"],
        r=out["r"],
        diagnostics=out["diag"],
        status=status,
        steps=state["step"],
        rejected_steps=state["rejected"],
        thrust_saturated_steps=state["thrust_saturated"],
        wall_time=wall,
        scenario=scenario,
        metrics=metrics(state),
        rotors=out["rotors"],
        rotor_commands=out["rotor_command"],
        measured=out["y"],
        rotor_saturated_steps=state["rotor_saturated"],
        controller_states=out["c"],
        guard_margins=guard_margins(state),
        air=None if air is None else air[np.rint(out["t"][:, 0] / sim.step).astype(np.int64)],
    )


def simulate(
    scenario: Scenario | Sequence[Scenario],
    *,
    seed: int | None = None,
    duration: float | None = None,
    output_every: int | None = None,
    workers: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> Result | list[Result]:
    """Closed-loop run(s) of a scenario, or of a sequence of scenarios in parallel threads.

    seed overrides the scenario's initial-state seed; duration and output_every override its
    [simulation] table. The compiled core is reentrant and releases the GIL, so `workers`
    threads run scenarios truly in parallel. progress, for one scenario, is called with the
    fraction done every VISIT_BUDGET steps.
    """
    if isinstance(scenario, Scenario):
        return _run_one(scenario, seed, duration, output_every, progress)
    scenarios = list(scenario)
    if not all(isinstance(s, Scenario) for s in scenarios):
        raise TypeError("simulate takes a Scenario or a sequence of Scenarios")
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda s: _run_one(s, seed, duration, output_every), scenarios))
