"""The controller against model (4): the closed-loop error dynamics hold pointwise."""

from dataclasses import replace

import numpy as np
import pytest
from oracle import Oracle, random_states, rotation

import aerialmanip_cg as am
from aerialmanip_cg.controller import THETA_C, V_C, control_with_diagnostics


def sigma_quadratic(s):
    c = np.clip(s, -1, 1)
    return c * (2 - np.abs(c))


def sigma_quintic(s):
    c = np.clip(s, -1, 1)
    return (15 * c - 10 * c**3 + 3 * c**5) / 8


SIGMA = {"quadratic": sigma_quadratic, "quintic": sigma_quintic}


def nested(sigma, e, e_dot, k1, k2, l1, l2):
    return l2 * sigma(k2 / l2 * (e_dot + l1 * sigma(k1 / l1 * e)))


def random_reference(rng, oracle, x):
    p_e, _ = oracle.end_effector(x)
    return np.concatenate(
        [
            p_e + rng.normal(0, 0.05, 3),
            rng.normal(0, 0.3, 3),
            rng.normal(0, 1.0, 3),
            rng.normal(0, 0.2, 3),
            [rng.uniform(-np.pi, np.pi)],
        ]
    )


def arm_feedback(sigma, oracle, x, r, G):
    """kappa_bar of (7)-(8): the nested saturation on the end-effector error, from the oracle's p_e."""
    p_e, p_e_dot = oracle.end_effector(x)
    return nested(
        sigma,
        p_e - r[0:3],
        p_e_dot - r[3:6],
        G.eps_bar * G.k1_star,
        G.eps_bar * G.k2_star,
        G.lambda1_star,
        G.eps_bar * G.lambda2_star,
    )


def uav_feedback(x, r, G):
    """kappa of (20): the nested saturation on the UAV position error, with p* constant."""
    return nested(
        sigma_quadratic,
        x[0:3] - r[9:12],
        x[9:12],
        G.eps * G.k1_star,
        G.eps * G.k2_star,
        G.lambda1_star,
        G.eps * G.lambda2_star,
    )


@pytest.mark.parametrize("saturation", ["quadratic", "quintic"])
def test_end_effector_error_dynamics(paper, rng, saturation):
    """m (p_e'' - p_e*'') = -kappa_bar + d_e (Appendix A), kappa_bar computed here from (7)-(8)."""
    gains = replace(paper.gains, saturation=saturation)
    G = gains
    oracle = Oracle(paper.plant)
    for x in random_states(rng, 300, oracle.arm):
        r = random_reference(rng, oracle, x)
        w = rng.normal(0, 0.5, 9)
        u = am.control(x, r, gains, paper.plant)
        x_dot = am.plant_rhs(x, u, w, paper.plant)
        kappa_bar = arm_feedback(SIGMA[saturation], oracle, x, r, G)
        lhs = paper.plant.m * (oracle.end_effector_acceleration(x, x_dot) - r[6:9])
        np.testing.assert_allclose(lhs, -kappa_bar + w[3:6], rtol=1e-9, atol=1e-9)


def test_uav_error_dynamics_at_the_attitude_reference(paper, rng):
    """M p~'' = -kappa + d (B.2 with Gamma_eta = 0) when theta = theta_c and T = T_c."""
    G = paper.gains
    oracle = Oracle(paper.plant)
    checked = 0
    for x in random_states(rng, 200, oracle.arm):
        r = random_reference(rng, oracle, x)
        for _ in range(60):  # theta_c depends on theta only through p_e: a contraction
            _, diag = control_with_diagnostics(x, r, G, paper.plant)
            x[3:6] = diag[THETA_C]
        u, diag = control_with_diagnostics(x, r, G, paper.plant)
        if np.abs(x[3:6] - diag[THETA_C]).max() > 1e-13:
            continue
        w = rng.normal(0, 0.5, 9)
        x_dot = am.plant_rhs(x, u, w, paper.plant)
        kappa = uav_feedback(x, r, G)
        np.testing.assert_allclose(paper.plant.M * x_dot[9:12], -kappa + w[0:3], rtol=1e-9, atol=1e-9)
        checked += 1
    assert checked > 150


def test_attitude_reference_points_thrust_along_v_c(paper, rng):
    """(15) and (18): R(theta_c) T_c e3 = v_c, with the yaw of theta_c equal to psi*."""
    oracle = Oracle(paper.plant)
    for x in random_states(rng, 100, oracle.arm):
        r = random_reference(rng, oracle, x)
        u, diag = control_with_diagnostics(x, r, paper.gains, paper.plant)
        theta_c = diag[THETA_C]
        assert theta_c[2] == pytest.approx(r[12], abs=1e-15)
        # The thrust direction R(theta_c) e3 times T_c closes the UAV force balance of (4b).
        F = np.linalg.solve(oracle.arm.jacobian(x[6:9]).T, u[0:3])
        v_ff = paper.plant.M * paper.plant.g * np.array([0, 0, 1.0]) + rotation(x[3:6]) @ F
        kappa = uav_feedback(x, r, paper.gains)
        np.testing.assert_allclose(rotation(theta_c) @ [0, 0, u[3]], v_ff - kappa, rtol=1e-9, atol=1e-9)


def expected_v_c(x, r, G, plant, oracle):
    """v_c of (13)-(14), from the oracle's end-effector and (7), (20) written here:
    M g e3 + m (p_e*'' + g e3) - kappa_bar - kappa."""
    kappa_bar = arm_feedback(sigma_quadratic, oracle, x, r, G)
    e3 = np.array([0.0, 0.0, 1.0])
    return plant.M * plant.g * e3 + plant.m * (r[6:9] + plant.g * e3) - kappa_bar - uav_feedback(x, r, G)


def expected_theta_c(v_c, psi):
    """(18) by a numerical solve: the roll and pitch with R(phi, vartheta, psi*) e3 = v_c / |v_c|."""
    from scipy.optimize import least_squares

    n = v_c / np.linalg.norm(v_c)
    fit = least_squares(
        lambda a: rotation([a[0], a[1], psi]) @ [0, 0, 1] - n, [0.0, 0.0], xtol=1e-15, ftol=1e-15, gtol=1e-15
    )
    return np.array([fit.x[0], fit.x[1], psi])


def test_attitude_torque_is_feedforward_plus_pd(paper, rng):
    """(23)-(25): tau = f_kin x J^-T tau_q - k_P (theta~ + k_D theta_dot), yaw error wrapped, with
    theta_c from the independent v_c and a numerical solve of (18)."""
    oracle = Oracle(paper.plant)
    G = paper.gains
    checked = 0
    for x in random_states(rng, 100, oracle.arm):
        r = random_reference(rng, oracle, x)
        u, diag = control_with_diagnostics(x, r, G, paper.plant)
        v_c = expected_v_c(x, r, G, paper.plant, oracle)
        if v_c[2] <= 0.2 * np.linalg.norm(v_c):
            continue  # near-horizontal or downward v_c: (18) is ill-posed there (the vc_down guard)
        theta_c = expected_theta_c(v_c, r[12])
        np.testing.assert_allclose(diag[THETA_C], theta_c, atol=1e-9)
        err = x[3:6] - theta_c
        err[2] = (err[2] + np.pi) % (2 * np.pi) - np.pi
        F = np.linalg.solve(oracle.arm.jacobian(x[6:9]).T, u[0:3])
        expected = np.cross(oracle.arm.f_kin(x[6:9]), F) - G.k_P * (err + G.k_D * x[12:15])
        np.testing.assert_allclose(u[4:7], expected, rtol=1e-9, atol=1e-9)
        checked += 1
    assert checked >= 30


T_MAX = 60.0  # N: inside the range of T_c over these states, with Table 3's gains


def test_thrust_is_limited(paper, rng):
    oracle = Oracle(paper.plant)
    limits = am.Limits(T_max=T_MAX, K_Q=100.0, v_c_min=0.0)
    x = random_states(rng, 50, oracle.arm)
    r = np.array([random_reference(rng, oracle, xi) for xi in x])
    u, diag = control_with_diagnostics(x, r, paper.gains, paper.plant, limits)
    G = paper.gains
    T_c = np.array([np.linalg.norm(expected_v_c(xi, ri, G, paper.plant, oracle)) for xi, ri in zip(x, r, strict=True)])
    np.testing.assert_allclose(diag[:, V_C], T_c, rtol=1e-12)
    np.testing.assert_allclose(u[:, 3], np.minimum(T_c, T_MAX), rtol=1e-12)
    assert (T_c > T_MAX).any() and (T_c < T_MAX).any()
