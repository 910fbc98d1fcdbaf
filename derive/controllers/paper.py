"""The paper's controller u = k(x, r, gains, plant, limits) in CasADi.

Arm torques (6)-(8); UAV control vector (13)-(14); thrust and attitude reference (15),
(18) with the yaw reference psi* (docs/paper_notes.md item 9); position feedback (19)-(20);
attitude torque (23)-(25). The thrust is limited to [0, T_max]. No states of its own.
"""

import math
from collections.abc import Callable

import casadi as ca

from derive.controllers import Controller, Gain, LawInputs, LawOutput

E3 = ca.DM([0, 0, 1])

# Table 3's gains; the defaults are scenarios/default.toml's (its comments say why they depart
# from Table 3). eps_bar and eps scale the starred gains down, (8) and (20), so they are at most 1.
GAINS = (
    Gain("k1_star", "1/s", 2.0, doc="inner gain of the nested saturations (7), (19)"),
    Gain("k2_star", "kg/s", 40.0, doc="outer gain of the nested saturations (7), (19)"),
    Gain("lambda1_star", "m/s", 0.5, doc="inner saturation level"),
    Gain("lambda2_star", "N", 2.0, doc="outer saturation level"),
    Gain("eps_bar", "1", 0.15, high=1.0, doc="the arm's scaling (8)"),
    Gain("eps", "1", 0.25, high=1.0, doc="the UAV position loop's scaling (20)"),
    Gain("k_P", "N m/rad", 5.0, doc="attitude gain (25)"),
    Gain("k_D", "s", 0.1, doc="attitude rate time constant (25)"),
)


def nested_saturation(
    sigma: Callable[[ca.SX], ca.SX], e: ca.SX, e_dot: ca.SX, k1: ca.SX, k2: ca.SX, lam1: ca.SX, lam2: ca.SX
) -> ca.SX:
    """lambda2 sigma(k2/lambda2 (e_dot + lambda1 sigma(k1/lambda1 e))), (7) and (19)."""
    return lam2 * sigma(k2 / lam2 * (e_dot + lam1 * sigma(k1 / lam1 * e)))


def wrap_angle(a: ca.SX) -> ca.SX:
    """a wrapped into (-pi, pi]: a - 2 pi ceil((a - pi) / (2 pi)), exact and without trigonometry."""
    return a - 2 * math.pi * ca.ceil((a - math.pi) / (2 * math.pi))


def attitude_reference(v_c: ca.SX, psi_ref: ca.SX) -> ca.SX:
    """theta_c = (phi_c, vartheta_c, psi*) with R(theta_c) e3 = v_c / |v_c|, (18), ZYX.

    Rz(psi)^T n = Ry(vartheta) Rx(phi) e3 = (cos phi sin vartheta, -sin phi, cos phi cos vartheta).
    """
    c, s = ca.cos(psi_ref), ca.sin(psi_ref)
    bx = c * v_c[0] + s * v_c[1]
    by = -s * v_c[0] + c * v_c[1]
    bz = v_c[2]
    phi_c = ca.atan2(-by, ca.sqrt(bx * bx + bz * bz))
    theta_c = ca.atan2(bx, bz)
    return ca.vertcat(phi_c, theta_c, psi_ref)


def paper_law(inputs: LawInputs, uav_offset: ca.SX | None = None, ee_offset: ca.SX | None = None) -> LawOutput:
    """(6)-(25). uav_offset is added to the UAV position error inside the innermost saturation
    of (19), ee_offset to the end-effector error inside that of (7): for laws built on this one
    (derive/controllers/integral.py, docs/extending.md); the paper's has neither."""
    bm, r, G, sigma = inputs.bm, inputs.r, inputs.gains, inputs.sigma
    x = bm.x
    k1s, k2s, l1s, l2s = G["k1_star"], G["k2_star"], G["lambda1_star"], G["lambda2_star"]
    eps_bar, eps = G["eps_bar"], G["eps"]
    M, m, g = bm.param("M"), bm.param("m"), bm.param("g")
    R, f_kin = bm.R, bm.f_kin

    p_e, p_e_dot = bm.p_e(), bm.p_e_dot()
    # (8): lambda_bar_i = eps_bar^(i-1) lambda_i*, k_bar_i = eps_bar k_i*.
    e_ee = p_e - r[0:3] if ee_offset is None else p_e - r[0:3] + ee_offset
    kappa_bar = nested_saturation(sigma, e_ee, p_e_dot - r[3:6], eps_bar * k1s, eps_bar * k2s, l1s, eps_bar * l2s)
    # Force the arm exerts on the end-effector, R J^-T tau_q; (6) gives tau_q = J^T R^T force.
    force = m * (r[6:9] + g * E3) - kappa_bar
    tau_q = ca.mtimes(bm.J.T, ca.mtimes(R.T, force))
    # (20) with p* constant, so the velocity error is p_dot.
    e = x[0:3] - r[9:12] if uav_offset is None else x[0:3] - r[9:12] + uav_offset
    kappa = nested_saturation(sigma, e, x[9:12], eps * k1s, eps * k2s, l1s, eps * l2s)
    # (13)-(14) with J^-T (docs/paper_notes.md item 3): v_FF = M g e3 + R J^-T tau_q.
    v_c = M * g * E3 + force - kappa
    T_c = ca.norm_2(v_c)
    theta_c = attitude_reference(v_c, r[12])
    theta_err = ca.vertcat(x[3:5] - theta_c[0:2], wrap_angle(x[5] - theta_c[2]))
    tau_ff = ca.cross(f_kin, ca.mtimes(R.T, force))  # (24)
    tau_fb = -G["k_P"] * (theta_err + G["k_D"] * x[12:15])  # (25)
    thrust = ca.fmin(ca.fmax(T_c, 0), inputs.limits["T_max"])
    u = ca.vertcat(tau_q, thrust, tau_ff + tau_fb)
    diagnostics = ca.vertcat(p_e, p_e_dot, bm.cond_J, T_c, theta_c)
    return LawOutput(u=u, diagnostics=diagnostics, c_dot=ca.SX(0, 1))


CONTROLLER = Controller(
    name="paper",
    description="Mimmo et al. (2020), (6)-(25): nested saturations, no integral action",
    gains=GAINS,
    states=(),
    law=paper_law,
)
