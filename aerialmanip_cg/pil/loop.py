"""The closed loop with the controller outside the host's core: the plant on the host, the firmware
unit on the target (or on the host), a sample at every step of the scenario's RK4.

It is the loop of `simulate` with control = "sampled" (aerialmanip_cg/_native/simulate.c,
run_rk4), step for step:
  1. at t_k = k h, the reference and the wind from the scenario's generated `signals`;
  2. the controller measures y_k = x_k + noise_k, delayed by [sensing] delay steps, noise drawn in
     step order from the run's generator (simulation.Measurement's stream);
  3. the unit's step gives u_k from (y_k, r_k), advancing its own states once by h;
  4. the guards of simulate.c look at the true state and at u_k with the diagnostics (p_e, its
     velocity and cond J of the true vehicle from the generated law's kinematics, |v_c| and
     theta_c from the unit); a unit that returned an error stops the run with the matching status;
  5. the plant advances by classical RK4 with u_k held (and with [rotors] the mixer's commands for
     it), the wind varying within the step: the generated plant_rhs, or truth_plant_rhs with the
     links and rotors.
Each point is judged and counted by the driver's own code (_core.visit: amcg_sim_guard and
amcg_sim_settle), so the guards, the metrics and the margins are simulate's.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from aerialmanip_cg import _core
from aerialmanip_cg.controller import control_with_diagnostics
from aerialmanip_cg.core import LAYOUTS, cached_pack, controller_states, function, index
from aerialmanip_cg.pil.emulator import Harness
from aerialmanip_cg.plant import truth_blocks
from aerialmanip_cg.scenario import Scenario
from aerialmanip_cg.simulation import (
    COMPLETED,
    LEFT_Q,
    NOT_FINITE,
    VC_DOWN,
    VC_LOW,
    Measurement,
    Result,
    Status,
    closed_loop_params,
    guard_margins,
    initial_state,
    metrics,
    plan,
    status_reason,
)

N_STATE = len(LAYOUTS["state"])
N_TRUE_DIAGNOSTICS = index("diagnostics", "cond_J") + 1  # p_e, p_e_dot, cond J: the true vehicle's
# The status a unit's error code (docs/firmware.md, "Behaviour on error") stops a run with.
_STATUS_OF_UNIT = {1: NOT_FINITE, 3: LEFT_Q, 4: VC_LOW, 5: NOT_FINITE, 6: VC_DOWN}


class LoopError(ValueError):
    """The unit refused the scenario's values, or a step it cannot take."""


@dataclass
class Flight:
    """A run with the unit in the loop: the Result in simulate's layout, the unit's codes a step,
    and the unit's names of the codes it returned."""

    result: Result
    codes: np.ndarray
    error_names: dict[int, str] = field(default_factory=dict)


class _Plant:
    """The scenario's plant on the host, advanced over one period with the control held."""

    def __init__(self, scenario: Scenario):
        s = scenario
        self.truth = s.truth_plant
        self.params = closed_loop_params(s)
        pair = (s.arm, s.controller)
        self.signals = function("signals", *pair)[0]
        plant = cached_pack(s.plant, "plant")
        if self.truth:
            links, rotors = truth_blocks(s)
            self.rhs = function("truth_plant_rhs", s.arm)[0]
            self.blocks = (plant, links, rotors)
            self.n = len(LAYOUTS["truth_state"])
        else:
            self.rhs = function("plant_rhs", s.arm)[0]
            self.blocks = (plant,)
            self.n = N_STATE
        self._r, self._w = np.empty(len(LAYOUTS["reference"])), np.empty(len(LAYOUTS["disturbance"]))
        rotors = len(LAYOUTS["rotor_state"])
        # The rhs's other outputs: the mixer's commands and saturation flag, or the model's health
        self._dx, self._aux = np.empty(self.n), (np.empty(rotors), np.empty(1)) if self.truth else (np.empty(2),)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(r, w) at t."""
        _core.call(self.signals, 1, (np.array([t]), self.params), (self._r, self._w))
        return self._r.copy(), self._w.copy()

    def rate(self, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        _core.call(self.rhs, 1, (x, u, w, *self.blocks), (self._dx, *self._aux))
        return self._dx.copy()

    def mixer(self) -> tuple[np.ndarray, bool]:
        """The mixer's rotor commands of the last rate, and whether it limited a rotor (zeros without [rotors])."""
        if not self.truth:
            return np.zeros(len(LAYOUTS["rotor_state"])), False
        return self._aux[0].copy(), bool(self._aux[1][0] > 0.5)

    def step(self, t: float, h: float, x: np.ndarray, u: np.ndarray, k1: np.ndarray) -> np.ndarray:
        """x(t + h) by RK4 with u held, given k1 = rate(x, u, w(t))."""
        w_half = self.at(t + h / 2)[1]
        k2 = self.rate(x + h / 2 * k1, u, w_half)
        k3 = self.rate(x + h / 2 * k2, u, w_half)
        k4 = self.rate(x + h * k3, u, self.at(t + h)[1])
        return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


class _Sensing:
    """y_k of simulate.c's measure() on simulation.Measurement's noise rows and delay line: x_k plus
    noise row k, delayed by `delay` steps (y_0 until k reaches the delay)."""

    def __init__(self, scenario: Scenario, points: int):
        self.measurement = Measurement(scenario.sensing, points) if scenario.sensing is not None else None

    def measure(self, k: int, state: np.ndarray) -> np.ndarray:
        if self.measurement is None:
            return state.copy()
        noise, first, history = self.measurement.at(k)
        slots = len(history)  # delay + 1
        history[k % slots] = state + noise[k - first]
        return history[(k - slots + 1) % slots if k >= slots - 1 else 0].copy()


def fly(
    scenario: Scenario,
    unit: Harness,
    duration: float | None = None,
    seed: int | None = None,
) -> Flight:
    """A run of the scenario with `unit` computing u at every step (module docstring)."""
    s = scenario
    config = plan(s, duration).config
    h, n = config["h"], config["n_steps"]
    plant = _Plant(s)
    code = unit.reset()
    if code != 0:
        raise LoopError(f"the unit's params_check refuses the scenario's values: {unit.error_name(code)} ({code})")
    x = initial_state(s, s.initial.draw(seed))[: plant.n]
    sensing = _Sensing(s, n + 1)
    n_c = len(controller_states(s.controller))
    rows = {k: [] for k in ("t", "x", "u", "w", "r", "diag", "y", "c", "rotors", "command", "code")}
    state = _core.start_state(0.0, h)
    start = time.perf_counter()
    for k in range(n + 1):
        t = k * h
        r, w = plant.at(t)
        y = sensing.measure(k, x[:N_STATE])
        c = unit.states()
        code, u, unit_diag = unit.step(y, r, h)
        true = control_with_diagnostics(x[:N_STATE], r, s.gains, s.plant, s.limits, s.arm, c if n_c else None)[1]
        diag = np.concatenate([true[:N_TRUE_DIAGNOSTICS], unit_diag[N_TRUE_DIAGNOSTICS:]])
        finite = np.all(np.isfinite(x)) and np.all(np.isfinite(u))
        k1 = plant.rate(x, u, w) if finite else None
        command, saturated = plant.mixer() if finite else (np.full(len(LAYOUTS["rotor_state"]), np.nan), False)
        for key, v in zip(rows, (t, x[:N_STATE], u, w, r, diag, y, c, x[N_STATE:], command, code), strict=True):
            rows[key].append(v)
        state["t"], state["step"] = t, k
        refusal = _STATUS_OF_UNIT.get(code, NOT_FINITE) if code else COMPLETED  # COMPLETED: none
        state, stopped = _core.visit(
            config, plant.params, state, x, u, r, diag, saturated, refusal, k == n, plant.truth
        )
        if stopped:
            break
        x = plant.step(t, h, x, u, k1)
    wall = time.perf_counter() - start
    a = {k: np.array(v, dtype=np.int32 if k == "code" else np.float64) for k, v in rows.items()}
    verdict = state["code"]
    reason = status_reason(verdict, float(a["t"][-1]), s, a["diag"][-1], a["x"][-1])
    if verdict != COMPLETED and a["code"][-1] != 0 and verdict == _STATUS_OF_UNIT.get(int(a["code"][-1])):
        reason += f" (the unit returned {int(a['code'][-1])}: {unit.error_name(int(a['code'][-1]))})"
    result = Result(
        t=a["t"],
        x=a["x"],
        u=a["u"],
        w=a["w"],
        r=a["r"],
        diagnostics=a["diag"],
        status=Status(verdict, reason, float(a["t"][-1])),
        steps=state["step"],
        rejected_steps=0,
        thrust_saturated_steps=state["thrust_saturated"],
        wall_time=wall,
        scenario=s,
        metrics=metrics(state),
        rotors=a["rotors"] if s.rotors is not None else None,
        rotor_commands=a["command"] if s.rotors is not None else None,
        measured=a["y"] if s.sensing is not None else None,
        rotor_saturated_steps=state["rotor_saturated"],
        controller_states=a["c"] if n_c else None,
        guard_margins=guard_margins(state),
    )
    return Flight(result, a["code"], {int(c): unit.error_name(int(c)) for c in np.unique(a["code"]) if c})
