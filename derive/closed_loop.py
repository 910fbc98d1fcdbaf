"""Reference, wind, closed-loop right-hand side and RK4 step (CasADi).

The closed-loop parameter vector concatenates the blocks of layout.closed_loop_blocks for the
controller's gains. The closed-loop state is the plant's (layout.STATE, or layout.TRUTH_STATE on
the truth plant) followed by the controller's own states (none for the paper's): continuous control
integrates them with the plant, their rates stopped at the anti-windup bounds and the step's end
clipped to them; sampled control updates them once a step, c + h c_dot clipped to the bounds, as
the firmware units do.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from derive import layout, rotors
from derive.controllers import Controller, LawOutput, clamp
from derive.drag import point_drag, vehicle_drag
from derive.dynamics import LagrangianModel
from derive.plant import BoundModel


def split_params(params: ca.SX, controller: Controller) -> dict[str, ca.SX]:
    """Views of the closed-loop parameter vector, one per block."""
    out, start = {}, 0
    for name, names in layout.closed_loop_blocks(controller.gain_names):
        out[name] = params[start : start + len(names)]
        start += len(names)
    return out


def n_closed_loop_params(controller: Controller) -> int:
    return sum(len(names) for _, names in layout.closed_loop_blocks(controller.gain_names))


def windup_stopped(c: ca.SX, c_dot: ca.SX, limits: ca.SX) -> ca.SX:
    """c_dot with each rate that would carry its state past its bound set to 0 (anti-windup).
    Products of comparisons, not logical operators: the lane core's loops stay branch-free."""
    if not c.numel():
        return c_dot
    outward = (c >= limits) * (c_dot > 0) + (c <= -limits) * (c_dot < 0)  # 0 or 1: the two exclude each other
    return c_dot * (1 - outward)


def clamped(x: ca.SX, start: int, limits: ca.SX) -> ca.SX:
    """x with its controller states (from start on) clipped to their bounds: a continuous step
    may carry a state past its bound within the step, by at most h |c_dot|."""
    return ca.vertcat(x[:start], clamp(x[start:], limits)) if x.numel() > start else x


def sampled_update(c: ca.SX, c_dot: ca.SX, h: ca.SX, limits: ca.SX) -> ca.SX:
    """A sampled controller's states after a step: c + h c_dot, clipped to the bounds."""
    return clamp(c + h * c_dot, limits)


def reference_derivatives(t: ca.SX, ref: ca.SX) -> list[ca.SX]:
    """p_e*(t) and its first three derivatives: nominal point plus sinusoids per axis."""
    out = [[], [], [], []]
    for axis in range(3):
        terms = [ref[axis], ca.SX(0), ca.SX(0), ca.SX(0)]
        for k in range(layout.N_SINES):
            base = 3 + 3 * (layout.N_SINES * axis + k)
            amp, freq, phase = ref[base], ref[base + 1], ref[base + 2]
            w = 2 * math.pi * freq
            s, c = ca.sin(w * t + phase), ca.cos(w * t + phase)
            for order, value in enumerate((s, w * c, -w * w * s, -w * w * w * c)):
                terms[order] = terms[order] + amp * value
        for order in range(4):
            out[order].append(terms[order])
    return [ca.vertcat(*v) for v in out]


def reference(t: ca.SX, ref: ca.SX) -> ca.SX:
    """r(t) = (p_e*, p_e*', p_e*'', p*, psi*)."""
    pos, vel, acc, _ = reference_derivatives(t, ref)
    return ca.vertcat(pos, vel, acc, ref[3 + 9 * layout.N_SINES :])


def wind(t: ca.SX, wp: ca.SX) -> ca.SX:
    """w(t) = (d, d_e, d_omega): intensity s(t) along the horizontal direction chi(t).

    The torque acts about the horizontal axis orthogonal to the wind, e3 x n(t), in the body
    frame (the axis a gust tilts a hovering vehicle about).
    """
    P = lambda name: wp[layout.WIND.index(name)]  # noqa: E731
    s = P("s0") + P("s1") * ca.sin(2 * math.pi * P("f_s") * t)
    chi = P("chi0") + P("chi1") * ca.sin(2 * math.pi * P("f_chi") * t)
    n = ca.vertcat(ca.cos(chi), ca.sin(chi), 0)
    axis = ca.vertcat(-ca.sin(chi), ca.cos(chi), 0)
    return ca.vertcat(P("force_uav") * s * n, P("force_ee") * s * n, P("torque") * s * axis)


def held_air(blocks: dict) -> ca.SX:
    """The air's velocity held over the step (m/s, inertial): the wind block's layout.HELD_AIR."""
    return ca.vertcat(*(blocks["wind"][layout.WIND.index(name)] for name in layout.HELD_AIR))


def disturbance(t: ca.SX, blocks: dict, kin: BoundModel, thrust: ca.SX) -> ca.SX:
    """w = (d, d_e, d_omega) at t on the vehicle whose state kin holds: the paper's wind (4) when
    the wind block's air is 0; with air = 1 the drag (derive/drag.py) of the air held over the step
    (layout.HELD_AIR) on the vehicle, its rotors' with the thrust given, and on the end-effector.
    if_else adds the branch not taken as an exact zero: the paper's w is bitwise what it was."""
    P = lambda name: blocks["wind"][layout.WIND.index(name)]  # noqa: E731
    D = lambda name: blocks["drag"][layout.DRAG.index(name)]  # noqa: E731
    air = held_air(blocks)
    rotor = ca.vertcat(*(D(f"rotor_{a}") for a in layout.AXES))
    body = ca.vertcat(*(D(f"body_{a}") for a in layout.AXES))
    d = vehicle_drag(kin.R, kin.x[9:12], air, thrust, rotor, body)
    d_e = point_drag(kin.p_e_dot(), air, D("ee"))
    return ca.if_else(P("air") > 0.5, ca.vertcat(d, d_e, ca.SX.zeros(3)), wind(t, blocks["wind"]))


def vehicle_w(model: LagrangianModel, t: ca.SX, blocks: dict) -> Callable[[ca.SX, ca.SX], ca.SX]:
    """w(state, u) on the plant of model (4) (block "plant") at t: the thrust is the commanded one."""
    return lambda state, u: disturbance(t, blocks, BoundModel(model, state, u, ca.SX.zeros(9), blocks["plant"]), u[3])


@dataclass(frozen=True)
class ClosedLoop:
    """SX expressions of the closed loop at (t, x): x_dot and the signals that made it; c_dot is
    the controller states' rate before anti-windup (the sampled update's)."""

    x_dot: ca.SX
    u: ca.SX
    w: ca.SX
    r: ca.SX
    diagnostics: ca.SX
    c_dot: ca.SX


def _true_diagnostics(truth: BoundModel, ctrl) -> ca.SX:
    """layout.DIAGNOSTICS: p_e, its velocity and cond J of the true vehicle; |v_c| and theta_c
    are the controller's own signals."""
    own = layout.DIAGNOSTICS.index("v_c_norm")
    return ca.vertcat(truth.p_e(), truth.p_e_dot(), truth.cond_J, ctrl.diagnostics[own:])


def _control(model: LagrangianModel, controller: Controller, y: ca.SX, c: ca.SX, r: ca.SX, blocks: dict, sigma):
    """The law on the measured plant state y and the controller states c, with the model of block "model"."""
    bm = BoundModel(model, y, ca.SX.zeros(7), ca.SX.zeros(9), blocks["model"])
    return controller.evaluate(bm, c, r, blocks["gains"], blocks["limits"], sigma)


def fused(
    model: LagrangianModel, controller: Controller, x: ca.SX, r: ca.SX, w, blocks: dict, sigma
) -> tuple[ca.SX, LawOutput, BoundModel]:
    """x_dot of the plant of blocks["plant"] under the controller, which uses blocks["model"], at
    x (the plant state and the controller's states) with r and w given (or w(state, u): vehicle_w);
    also the law's output and the true vehicle."""
    plant_x, c = x[0:18], x[18:]
    ctrl = _control(model, controller, plant_x, c, r, blocks, sigma)
    w = w(plant_x, ctrl.u) if callable(w) else w
    truth = BoundModel(model, plant_x, ctrl.u, w, blocks["plant"])
    c_rate = windup_stopped(c, ctrl.c_dot, controller.state_limits(blocks["gains"]))
    return ca.vertcat(truth.rhs(), c_rate), ctrl, truth


def closed_loop(
    model: LagrangianModel, controller: Controller, t: ca.SX, x: ca.SX, params: ca.SX, sigma: Callable[[ca.SX], ca.SX]
) -> ClosedLoop:
    """The plant of block "plant" under the controller, which uses the plant of block "model";
    x is the plant state (18) and the controller's states.

    The diagnostics describe the true vehicle where the two differ: p_e, its velocity and cond J
    from the plant; |v_c| and theta_c are the controller's own signals.
    """
    blocks = split_params(params, controller)
    r = reference(t, blocks["reference_params"])
    x_dot, ctrl, truth = fused(model, controller, x, r, vehicle_w(model, t, blocks), blocks, sigma)
    return ClosedLoop(x_dot, ctrl.u, truth.w, r, _true_diagnostics(truth, ctrl), ctrl.c_dot)


def _rk4(f: Callable[[ca.SX, ca.SX], ca.SX], t: ca.SX, h: ca.SX, x: ca.SX, k1: ca.SX) -> ca.SX:
    """x(t + h) by classical RK4 for x_dot = f(t, x), given k1 = f(t, x)."""
    k2 = f(t + h / 2, x + h / 2 * k1)
    k3 = f(t + h / 2, x + h / 2 * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_step(
    model: LagrangianModel, controller: Controller, t: ca.SX, h: ca.SX, x: ca.SX, params: ca.SX, sigma
) -> tuple[ca.SX, ClosedLoop]:
    """Classical RK4 on the closed loop; also returns the signals at the start of the step."""
    first = closed_loop(model, controller, t, x, params, sigma)

    def f(tau, state):
        return closed_loop(model, controller, tau, state, params, sigma).x_dot

    limits = controller.state_limits(split_params(params, controller)["gains"])
    return clamped(_rk4(f, t, h, x, first.x_dot), 18, limits), first


def rk4_step_sampled(
    model: LagrangianModel, controller: Controller, t: ca.SX, h: ca.SX, x: ca.SX, params: ca.SX, sigma
):
    """RK4 on the plant with the control sampled at t and held over the step (a digital controller
    at rate 1/h, as in firmware); the paper's wind still varies within the step (the air is held),
    the controller states take their sampled update."""
    first = closed_loop(model, controller, t, x, params, sigma)
    blocks = split_params(params, controller)

    def held(tau, state):
        return BoundModel(model, state, first.u, vehicle_w(model, tau, blocks)(state, first.u), blocks["plant"]).rhs()

    plant_next = _rk4(held, t, h, x[0:18], first.x_dot[0:18])
    c_next = sampled_update(x[18:], first.c_dot, h, controller.state_limits(blocks["gains"]))
    return ca.vertcat(plant_next, c_next), first


# --- the truth plant: links, rotors and sensing the controller does not model -------------------

PlantFunction = Callable[[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX, ca.SX, ca.SX], ca.SX]


@dataclass(frozen=True)
class TruthLoop:
    """The closed loop on the truth plant at (t, x): x holds the state, the rotor thrusts
    (layout.TRUTH_STATE) and the controller's states; rotor_command and saturated are the mixer's
    (zero without rotors)."""

    x_dot: ca.SX
    u: ca.SX
    w: ca.SX
    r: ca.SX
    diagnostics: ca.SX
    rotor_command: ca.SX
    saturated: ca.SX
    c_dot: ca.SX


N_TRUTH = len(layout.TRUTH_STATE)


def paper_plant(model: LagrangianModel) -> PlantFunction:
    """The paper's model (4) as a plant function of (x, u, w, plant, links, air, link_drag); the
    links and their drag unused."""
    return lambda x, u, w, plant, links, air, link_drag: BoundModel(model, x, u, w, plant).rhs()


def rotor_command(u: ca.SX, rotors_params: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The mixer's rotor commands and saturation flag for the controller's u; zero without rotors."""
    command, saturated = rotors.mix(u[3], u[4:7], rotors_params)
    on = rotors.enabled(rotors_params)
    return ca.if_else(on, command, 0), ca.if_else(on, saturated, 0)


def truth_rhs(plant: PlantFunction, x: ca.SX, u: ca.SX, command: ca.SX, w: ca.SX, blocks: dict) -> ca.SX:
    """x_dot of the truth plant (layout.TRUTH_STATE): with rotors, the plant takes the rotors'
    actual thrust and torques and the rotors lag behind their commands; without, it takes u and the
    rotor states stay."""
    f = x[18 : 18 + layout.N_ROTORS]
    thrust, tau = rotors.wrench(f, blocks["rotors"])
    on = rotors.enabled(blocks["rotors"])
    applied = ca.if_else(on, ca.vertcat(u[0:3], thrust, tau), u)
    link_drag = ca.vertcat(*(blocks["drag"][layout.DRAG.index(name)] for name in layout.LINK_DRAG))
    x_dot = plant(x[0:18], applied, w, blocks["plant"], blocks["links"], held_air(blocks), link_drag)
    return ca.vertcat(x_dot, ca.if_else(on, rotors.lag(f, command, blocks["rotors"]), 0))


def truth_w(model: LagrangianModel, t: ca.SX, x: ca.SX, u: ca.SX, blocks: dict) -> ca.SX:
    """w at t on the truth plant's state x (layout.TRUTH_STATE) under the command u: the rotors'
    drag goes with their actual thrust when there are rotors."""
    kin = BoundModel(model, x[0:18], u, ca.SX.zeros(9), blocks["plant"])
    thrust, _ = rotors.wrench(x[18:N_TRUTH], blocks["rotors"])
    return disturbance(t, blocks, kin, ca.if_else(rotors.enabled(blocks["rotors"]), thrust, u[3]))


def truth_closed_loop(
    model: LagrangianModel, controller: Controller, plant: PlantFunction, t: ca.SX, x: ca.SX, y: ca.SX, params, sigma
) -> TruthLoop:
    """The controller, computed from the measured state y and its own states (x after the truth
    state) with the plant of block "model", on the truth plant at x. Diagnostics as in closed_loop,
    from the true state."""
    blocks = split_params(params, controller)
    r = reference(t, blocks["reference_params"])
    c = x[N_TRUTH:]
    ctrl = _control(model, controller, y, c, r, blocks, sigma)
    w = truth_w(model, t, x, ctrl.u, blocks)
    command, saturated = rotor_command(ctrl.u, blocks["rotors"])
    truth = BoundModel(model, x[0:18], ctrl.u, w, blocks["plant"])
    diagnostics = _true_diagnostics(truth, ctrl)
    c_rate = windup_stopped(c, ctrl.c_dot, controller.state_limits(blocks["gains"]))
    x_dot = ca.vertcat(truth_rhs(plant, x[0:N_TRUTH], ctrl.u, command, w, blocks), c_rate)
    return TruthLoop(x_dot, ctrl.u, w, r, diagnostics, command, saturated, ctrl.c_dot)


def truth_rk4_step(
    model: LagrangianModel, controller: Controller, plant: PlantFunction, t, h, x, params, sigma
) -> tuple[ca.SX, TruthLoop]:
    """RK4 on the truth plant with the controller inside every stage, seeing the exact state."""

    def f(tau, state):
        return truth_closed_loop(model, controller, plant, tau, state, state[0:18], params, sigma)

    first = f(t, x)
    limits = controller.state_limits(split_params(params, controller)["gains"])
    return clamped(_rk4(lambda tau, state: f(tau, state).x_dot, t, h, x, first.x_dot), N_TRUTH, limits), first


def truth_rk4_step_sampled(
    model: LagrangianModel, controller: Controller, plant: PlantFunction, t, h, x, y, params, sigma
) -> tuple[ca.SX, TruthLoop]:
    """RK4 on the truth plant with the control computed at t from the measurement y and held over
    the step, the mixer's rotor commands with it; the paper's wind still varies within the step, the
    controller states take their sampled update."""
    first = truth_closed_loop(model, controller, plant, t, x, y, params, sigma)
    blocks = split_params(params, controller)

    def held(tau, state):
        w = truth_w(model, tau, state, first.u, blocks)
        return truth_rhs(plant, state, first.u, first.rotor_command, w, blocks)

    plant_next = _rk4(held, t, h, x[0:N_TRUTH], first.x_dot[0:N_TRUTH])
    c_next = sampled_update(x[N_TRUTH:], first.c_dot, h, controller.state_limits(blocks["gains"]))
    return ca.vertcat(plant_next, c_next), first
