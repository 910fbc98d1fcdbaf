"""simulate: closed-loop runs in the compiled core, reference and wind evaluated in C.

The driver (aerialmanip_cg/_native/simulate.c) advances many steps per call and checks the
guards at every step: the arm leaving Q (5), |v_c| below its bound (17), the pitch nearing the
ZYX singularity, a non-finite state. Python only allocates the output and names the outcome.
"""

import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from aerialmanip_cg import _core
from aerialmanip_cg.core import CLOSED_LOOP_BLOCKS, FUNCTIONS, LAYOUTS, index, pack
from aerialmanip_cg.scenario import Scenario, ScenarioError

# Status codes of simulate.h.
COMPLETED, LEFT_Q, VC_LOW, PITCH, NOT_FINITE, STEP_UNDERFLOW, BUFFER_FULL = range(7)
METHODS = {"rk4": 0, "bs23": 1}


@dataclass(frozen=True)
class Status:
    """How a run ended: code 0 is a completed run; otherwise reason says why it stopped, at time t."""

    code: int
    reason: str
    t: float

    @property
    def ok(self) -> bool:
        return self.code == COMPLETED


@dataclass(frozen=True)
class Result:
    """One row per output time; layouts as in CONTRACT.md."""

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


def closed_loop_params(scenario: Scenario) -> np.ndarray:
    """The parameter vector of the generated closed-loop functions."""
    values = {
        "plant": scenario.plant.values(),
        "gains": scenario.gains.values(),
        "limits": scenario.limits.values(),
        "reference_params": scenario.reference.values(),
        "wind": scenario.wind.values(),
    }
    return np.concatenate([pack(block, values[block]) for block in CLOSED_LOOP_BLOCKS])


def _reason(code: int, t: float, scenario: Scenario, last_diag: np.ndarray, last_x: np.ndarray) -> str:
    lim = scenario.limits
    if code == COMPLETED:
        return "completed"
    if code == LEFT_Q:
        cond = last_diag[index("diagnostics", "cond_J")]
        return f"the arm left Q at t = {t:.4f} s: cond J = {cond:.3g} > K_Q = {lim.K_Q:g}"
    if code == VC_LOW:
        vc = last_diag[index("diagnostics", "v_c_norm")]
        return f"|v_c| = {vc:.3g} N fell below v_c_min = {lim.v_c_min:g} N at t = {t:.4f} s (17)"
    if code == PITCH:
        return f"pitch {last_x[4]:.3f} rad beyond max_pitch = {lim.max_pitch:g} rad at t = {t:.4f} s"
    if code == NOT_FINITE:
        return f"the state or the control stopped being finite at t = {t:.4f} s (divergence)"
    if code == STEP_UNDERFLOW:
        return f"the adaptive step fell below its minimum at t = {t:.4f} s (stiff or diverging)"
    return f"unknown status {code}"


def _run_one(scenario: Scenario, seed: int | None, duration: float | None, output_every: int | None) -> Result:
    sim = scenario.simulation
    duration = sim.duration if duration is None else duration
    every = sim.output_every if output_every is None else output_every
    if not duration > 0:
        raise ScenarioError(f"duration must be positive, got {duration}")
    if every < 1:
        raise ScenarioError(f"output_every must be at least 1, got {every}")
    sat = scenario.gains.saturation
    stepper = "cl_rk4_sampled" if sim.control == "sampled" else "cl_rk4"
    rk4, rhs = FUNCTIONS[f"{stepper}_{sat}"][0], FUNCTIONS[f"cl_rhs_{sat}"][0]
    params = closed_loop_params(scenario)
    x = scenario.initial.draw(seed)
    n_steps = max(1, round(duration / sim.step))
    h_min = 1e-12 * max(1.0, duration)
    cfg = (
        METHODS[sim.integrator],
        0.0,
        n_steps,
        duration,
        sim.step,
        sim.max_step,
        h_min,
        sim.rtol,
        sim.atol,
        every,
        scenario.limits.max_pitch,
    )
    capacity = n_steps // every + 2 if sim.integrator == "rk4" else int(duration / sim.max_step) // every + 16
    sizes = {"t": 1, "x": 18, "u": 7, "w": 9, "r": 13, "diag": len(LAYOUTS["diagnostics"])}
    state = (0, 0.0, sim.step, 0, 0, 1)
    chunks = []
    start = time.perf_counter()
    while True:
        bufs = {k: np.empty((capacity, n)) for k, n in sizes.items()}
        code, rows, *state = _core.simulate(rk4, rhs, cfg, params, x, tuple(state), capacity, tuple(bufs.values()))
        chunks.append({k: v[:rows] for k, v in bufs.items()})
        if code != BUFFER_FULL:
            break
        capacity *= 2
    wall = time.perf_counter() - start
    out = {k: np.concatenate([c[k] for c in chunks]) for k in sizes}
    step, t_end, _, saturated, rejected, _ = state
    t_stop = float(out["t"][-1, 0])
    status = Status(code, _reason(code, t_stop, scenario, out["diag"][-1], out["x"][-1]), t_stop)
    return Result(
        t=out["t"][:, 0],
        x=out["x"],
        u=out["u"],
        w=out["w"],
        r=out["r"],
        diagnostics=out["diag"],
        status=status,
        steps=step,
        rejected_steps=rejected,
        thrust_saturated_steps=saturated,
        wall_time=wall,
        scenario=scenario,
    )


def simulate(
    scenario: Scenario | Sequence[Scenario],
    *,
    seed: int | None = None,
    duration: float | None = None,
    output_every: int | None = None,
    workers: int | None = None,
) -> Result | list[Result]:
    """Closed-loop run(s) of a scenario, or of a sequence of scenarios in parallel threads.

    seed overrides the scenario's initial-state seed; duration and output_every override its
    [simulation] table. The compiled core is reentrant and releases the GIL, so `workers`
    threads run scenarios truly in parallel.
    """
    if isinstance(scenario, Scenario):
        return _run_one(scenario, seed, duration, output_every)
    scenarios = list(scenario)
    if not all(isinstance(s, Scenario) for s in scenarios):
        raise TypeError("simulate takes a Scenario or a sequence of Scenarios")
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda s: _run_one(s, seed, duration, output_every), scenarios))
