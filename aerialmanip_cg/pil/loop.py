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
The metrics are simulate.h's, over the points at t >= transient.
"""

import math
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
    GUARDS,
    LEFT_Q,
    NOT_FINITE,
    PITCH,
    VC_DOWN,
    VC_LOW,
    Result,
    Status,
    closed_loop_params,
    initial_state,
    status_reason,
    whole_steps,
)

N_STATE = len(LAYOUTS["state"])
COND_J, V_C, THETA_C = (index("diagnostics", n) for n in ("cond_J", "v_c_norm", "theta_c"))
N_TRUE_DIAGNOSTICS = COND_J + 1  # p_e, p_e_dot, cond J: the true vehicle's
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
    """y_k of simulate.c's measure(): x_k plus noise row k, delayed by `delay` steps."""

    def __init__(self, scenario: Scenario, points: int):
        sensing = scenario.sensing
        self.delay = sensing.delay if sensing is not None else 0
        rng = np.random.default_rng(sensing.seed) if sensing is not None else None
        self.noise = rng.standard_normal((points, N_STATE)) * sensing.noise_std if sensing is not None else None
        self.history = np.zeros((self.delay + 1, N_STATE))

    def measure(self, k: int, state: np.ndarray) -> np.ndarray:
        if self.noise is None:
            return state.copy()
        d = self.delay
        self.history[k % (d + 1)] = state + self.noise[k]
        return self.history[(k - d) % (d + 1) if k >= d else 0].copy()


def _verdict(scenario: Scenario, x: np.ndarray, u: np.ndarray, diag: np.ndarray, code: int) -> int:
    """simulate.c's amcg_sim_guard, then the unit's own error."""
    lim = scenario.limits
    if not (np.all(np.isfinite(x[:N_STATE])) and np.all(np.isfinite(u)) and np.all(np.isfinite(diag))):
        return NOT_FINITE
    if abs(x[4]) > lim.max_pitch:
        return PITCH
    if diag[COND_J] > lim.K_Q:
        return LEFT_Q
    if code != 0:
        return _STATUS_OF_UNIT.get(code, NOT_FINITE)
    if diag[V_C] < lim.v_c_min:
        return VC_LOW
    if not abs(diag[THETA_C]) < math.pi / 2:
        return VC_DOWN
    return COMPLETED


def _margins(scenario: Scenario, x: np.ndarray, diag: np.ndarray, verdict: int) -> dict[str, float]:
    """Each guard's margin over the run (simulate.h, amcg_guard_margins), the last point's verdict marked."""
    lim = scenario.limits
    m = {
        "left_q": (lim.K_Q - diag[:, COND_J]) / lim.K_Q if lim.K_Q < math.inf else np.full(len(x), math.inf),
        "vc_low": (diag[:, V_C] - lim.v_c_min) / lim.v_c_min if lim.v_c_min > 0 else np.full(len(x), math.inf),
        "pitch": (lim.max_pitch - np.abs(x[:, 4])) / lim.max_pitch,
        "vc_down": (math.pi / 2 - np.abs(diag[:, THETA_C])) / (math.pi / 2),
    }
    codes = {"left_q": LEFT_Q, "vc_low": VC_LOW, "pitch": PITCH, "vc_down": VC_DOWN}
    out = {}
    for g in GUARDS:
        values = np.nan_to_num(m[g], nan=-math.inf)
        if verdict == NOT_FINITE:
            values[-1] = -math.inf
        elif verdict == codes[g] and not values[-1] < 0:
            values[-1] = -np.finfo(float).tiny
        out[g] = float(values.min())
    return out


def _distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """simulate.c's distance3, row by row, its sum in its order."""
    d = a - b
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])


def _rms(e: np.ndarray) -> float:
    """sqrt(sum e^2 / n) with the sum taken in step order, as the driver accumulates it."""
    return float(np.sqrt(np.cumsum(e * e)[-1] / len(e)))


def _metrics(scenario: Scenario, a: dict, counted: np.ndarray, saturated_steps: int, steps: int, margins: dict):
    """METRICS as simulate.h accumulates them, over the counted points at t >= transient."""
    x, u, r, diag = a["x"], a["u"], a["r"], a["diag"]
    after = (a["t"] >= scenario.simulation.transient) & counted
    ee, uav = _distance(diag[after, 0:3], r[after, 0:3]), _distance(x[after, 0:3], r[after, 9:12])
    if not after.any():
        values = dict.fromkeys(("ee_error_max", "ee_error_rms", "uav_error_max", "uav_error_rms", "thrust_max",
                                "cond_J_max", "v_c_min", "rotor_saturation"), math.nan)  # fmt: skip
    else:
        values = {
            "ee_error_max": float(ee.max()),
            "ee_error_rms": _rms(ee),
            "uav_error_max": float(uav.max()),
            "uav_error_rms": _rms(uav),
            "thrust_max": float(u[after, 3].max()),
            "cond_J_max": float(diag[after, COND_J].max()),
            "v_c_min": float(diag[after, V_C].min()),
            "rotor_saturation": saturated_steps / max(steps, 1),
        }
    return {**values, "guard_margin": min(margins.values())}


def fly(
    scenario: Scenario,
    unit: Harness,
    duration: float | None = None,
    seed: int | None = None,
) -> Flight:
    """A run of the scenario with `unit` computing u at every step (module docstring)."""
    s = scenario
    h = s.simulation.step
    n = whole_steps(s.simulation.duration if duration is None else duration, h)
    plant = _Plant(s)
    code = unit.reset()
    if code != 0:
        raise LoopError(f"the unit's params_check refuses the scenario's values: {unit.error_name(code)} ({code})")
    x = initial_state(s, s.initial.draw(seed))[: plant.n]
    sensing = _Sensing(s, n + 1)
    n_c = len(controller_states(s.controller))
    rows = {k: [] for k in ("t", "x", "u", "w", "r", "diag", "y", "c", "rotors", "command", "code")}
    saturated_steps = thrust_saturated = 0
    verdict = COMPLETED
    start = time.perf_counter()
    for k in range(n + 1):
        t = k * h
        r, w = plant.at(t)
        y = sensing.measure(k, x[:N_STATE])
        c = unit.states()
        code, u, unit_diag = unit.step(y, r, h)
        true = control_with_diagnostics(x[:N_STATE], r, s.gains, s.plant, s.limits, s.arm, c if n_c else None)[1]
        diag = np.concatenate([true[:N_TRUE_DIAGNOSTICS], unit_diag[N_TRUE_DIAGNOSTICS:]])
        verdict = _verdict(s, x, u, diag, code)
        k1 = plant.rate(x, u, w) if verdict != NOT_FINITE else None
        command, saturated = plant.mixer()
        for key, v in zip(rows, (t, x[:N_STATE], u, w, r, diag, y, c, x[N_STATE:], command, code), strict=True):
            rows[key].append(v)
        thrust_saturated += diag[V_C] > s.limits.T_max
        saturated_steps += saturated
        if verdict != COMPLETED or k == n:
            break
        x = plant.step(t, h, x, u, k1)
    wall = time.perf_counter() - start
    a = {k: np.array(v, dtype=np.int32 if k == "code" else np.float64) for k, v in rows.items()}
    margins = _margins(s, a["x"], a["diag"], verdict)
    steps = len(a["t"]) - 1
    counted = np.ones(len(a["t"]), dtype=bool)
    counted[-1] = verdict != NOT_FINITE
    metrics = _metrics(s, a, counted, saturated_steps, steps, margins)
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
        steps=steps,
        rejected_steps=0,
        thrust_saturated_steps=int(thrust_saturated),
        wall_time=wall,
        scenario=s,
        metrics=metrics,
        rotors=a["rotors"] if s.rotors is not None else None,
        rotor_commands=a["command"] if s.rotors is not None else None,
        measured=a["y"] if s.sensing is not None else None,
        rotor_saturated_steps=int(saturated_steps),
        controller_states=a["c"] if n_c else None,
        guard_margins=margins,
    )
    return Flight(result, a["code"], {int(c): unit.error_name(int(c)) for c in np.unique(a["code"]) if c})
