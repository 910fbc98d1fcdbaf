"""The paper's controller u = k(x, r, gains, plant, limits) in CasADi.

Arm torques (6)-(8); UAV control vector (13)-(14); thrust and attitude reference (15),
(18) with the yaw reference psi* (docs/paper_notes.md item 9); position feedback (19)-(20);
attitude torque (23)-(25). The thrust is limited to [0, T_max].
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from derive import layout
from derive.plant import BoundModel

E3 = ca.DM([0, 0, 1])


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


def _gain(gains: ca.SX, name: str) -> ca.SX:
    return gains[layout.GAINS.index(name)]


@dataclass(frozen=True)
class ControlOutput:
    u: ca.SX
    diagnostics: ca.SX


def control(bm: BoundModel, r: ca.SX, gains: ca.SX, limits: ca.SX, sigma: Callable[[ca.SX], ca.SX]) -> ControlOutput:
    """u = (tau_q, T, tau) and the diagnostics of layout.DIAGNOSTICS."""
    x = bm.x
    G = lambda name: _gain(gains, name)  # noqa: E731
    k1s, k2s, l1s, l2s = G("k1_star"), G("k2_star"), G("lambda1_star"), G("lambda2_star")
    eps_bar, eps = G("eps_bar"), G("eps")
    M, m, g = bm.param("M"), bm.param("m"), bm.param("g")
    R, f_kin = bm.R, bm.f_kin

    p_e, p_e_dot = bm.p_e(), bm.p_e_dot()
    # (8): lambda_bar_i = eps_bar^(i-1) lambda_i*, k_bar_i = eps_bar k_i*.
    kappa_bar = nested_saturation(
        sigma, p_e - r[0:3], p_e_dot - r[3:6], eps_bar * k1s, eps_bar * k2s, l1s, eps_bar * l2s
    )
    # Force the arm exerts on the end-effector, R J^-T tau_q; (6) gives tau_q = J^T R^T force.
    force = m * (r[6:9] + g * E3) - kappa_bar
    tau_q = ca.mtimes(bm.J.T, ca.mtimes(R.T, force))
    # (20) with p* constant, so the velocity error is p_dot.
    kappa = nested_saturation(sigma, x[0:3] - r[9:12], x[9:12], eps * k1s, eps * k2s, l1s, eps * l2s)
    # (13)-(14) with J^-T (docs/paper_notes.md item 3): v_FF = M g e3 + R J^-T tau_q.
    v_c = M * g * E3 + force - kappa
    T_c = ca.norm_2(v_c)
    theta_c = attitude_reference(v_c, r[12])
    theta_err = ca.vertcat(x[3:5] - theta_c[0:2], wrap_angle(x[5] - theta_c[2]))
    tau_ff = ca.cross(f_kin, ca.mtimes(R.T, force))  # (24)
    tau_fb = -G("k_P") * (theta_err + G("k_D") * x[12:15])  # (25)
    thrust = ca.fmin(ca.fmax(T_c, 0), limits[layout.LIMITS.index("T_max")])
    u = ca.vertcat(tau_q, thrust, tau_ff + tau_fb)
    diagnostics = ca.vertcat(p_e, p_e_dot, bm.cond_J, T_c, theta_c)
    return ControlOutput(u=u, diagnostics=diagnostics)
