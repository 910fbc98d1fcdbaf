"""The derived Lagrangian model against the paper's model (4), and its energy balance."""

import numpy as np
import pytest
from oracle import Oracle, random_states
from scipy.integrate import solve_ivp

import aerialmanip_cg as am


def random_plant(rng) -> am.Plant:
    L = rng.uniform(-0.03, 0.03, (3, 3))
    J = np.diag(rng.uniform(0.01, 0.05, 3)) + L @ L.T  # full symmetric, positive definite
    return am.Plant(
        M=rng.uniform(0.6, 2.0),
        J_uav=J,
        m=rng.uniform(0.05, 0.3),
        p_b=rng.uniform(-0.1, 0.1, 3),
        l=rng.uniform(0.08, 0.3, 3),
        g=9.81,
    )


@pytest.mark.parametrize("which", ["paper", "random"])
def test_lagrangian_model_agrees_with_model_4(which, paper, rng):
    plant = paper.plant if which == "paper" else random_plant(rng)
    oracle = Oracle(plant)
    x = random_states(rng, 1000, oracle.arm)
    u = rng.uniform(-1, 1, (1000, 7)) * [0.5, 0.5, 0.5, 0, 0.2, 0.2, 0.2] + [0, 0, 0, 15, 0, 0, 0]
    w = rng.uniform(-1, 1, (1000, 9))
    x_dot = am.plant_rhs(x, u, w, plant)
    assert x_dot.shape == (1000, 18)
    np.testing.assert_array_equal(x_dot[:, 0:9], x[:, 9:18])
    expected = np.array([oracle.accelerations(*row) for row in zip(x, u, w, strict=True)])
    scale = np.maximum(np.abs(expected), 1.0)
    rel = np.abs(x_dot[:, 9:18] - expected) / scale
    assert rel.max() < 1e-9, f"worst relative error {rel.max():.2e}"


def test_single_vector_equals_batch_row(paper, rng):
    oracle = Oracle(paper.plant)
    x = random_states(rng, 5, oracle.arm)
    u, w = rng.normal(size=(5, 7)), rng.normal(size=(5, 9))
    batch = am.plant_rhs(x, u, w, paper.plant)
    for i in range(5):
        np.testing.assert_array_equal(am.plant_rhs(x[i], u[i], w[i], paper.plant), batch[i])


def test_energy_is_conserved_without_inputs(paper, rng):
    oracle = Oracle(paper.plant)
    for x in random_states(rng, 200, oracle.arm):
        x_dot = am.plant_rhs(x, np.zeros(7), np.zeros(9), paper.plant)
        rate = oracle.energy_rate(x, x_dot)
        assert abs(rate) < 1e-10 * max(1.0, abs(oracle.energy(x)))


def test_energy_rate_equals_input_power(rng):
    plant = random_plant(rng)
    oracle = Oracle(plant)
    for x in random_states(rng, 200, oracle.arm):
        u, w = rng.normal(size=7), rng.normal(size=9)
        x_dot = am.plant_rhs(x, u, w, plant)
        assert oracle.energy_rate(x, x_dot) == pytest.approx(oracle.power(x, u, w), rel=1e-9, abs=1e-9)


def test_energy_drift_along_accurate_integration(paper):
    """Free flight with spring joints tau_q = -K (q - q0): E + K |q - q0|^2 / 2 is constant.

    The springs pass energy between the end-effector, the UAV's translation and its rotation,
    so every coupling term of the model is exercised. DOP853 at rtol 1e-12.
    """
    oracle = Oracle(paper.plant)
    K, q0 = 0.02, np.array([0.0, 0.3, 1.2])
    x0 = np.zeros(18)
    x0[3:9] = [0.1, -0.2, 0.3, 0.1, 0.4, 1.3]
    x0[12:18] = [0.3, -0.2, 0.5, 0.3, 0.1, -0.2]
    zero_w = np.zeros(9)

    def rhs(t, x):
        u = np.concatenate([-K * (x[6:9] - q0), np.zeros(4)])
        return am.plant_rhs(x, u, zero_w, paper.plant)

    sol = solve_ivp(rhs, (0, 2.0), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success, sol.message
    total = np.array([oracle.energy(x) + 0.5 * K * np.sum((x[6:9] - q0) ** 2) for x in sol.y.T])
    drift = np.abs(total - total[0]).max() / abs(total[0])
    assert drift < 1e-10, f"relative energy drift {drift:.2e}"
    spring = np.array([0.5 * K * np.sum((x[6:9] - q0) ** 2) for x in sol.y.T])
    assert spring.max() - spring.min() > 1e-4 * abs(total[0]), "the springs must exchange energy"


def test_euler_rates_from_body_rates_invert_omega(rng):
    """The generated euler_rates (the firmware's gyro helper) against the oracle's Omega."""
    from oracle import euler_rates

    from aerialmanip_cg.core import call

    theta = rng.uniform([-1.5, -1.5, -3.1], [1.5, 1.5, 3.1], (500, 3))
    omega = rng.normal(0, 3.0, (500, 3))
    (theta_dot, cos_pitch), _ = call("euler_rates", 500, [theta, omega])
    for t, w, td in zip(theta, omega, theta_dot, strict=True):
        np.testing.assert_allclose(euler_rates(t) @ td, w, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cos_pitch[:, 0], np.abs(np.cos(theta[:, 1])))


def test_the_euler_rate_matrix_is_vee_of_r_transpose_r_dot(rng):
    """Omega (4c), composed from the elementary rotations (derive/kinematics.py), against the
    definition S(omega) = R^T R_dot, evaluated at random attitudes and rates."""
    import sympy as sp

    from derive.kinematics import attitude, euler_rate_matrix

    theta, rates = sp.Matrix(sp.symbols("phi vartheta psi")), sp.Matrix(sp.symbols("r0:3"))
    R = attitude(theta)
    R_dot = sum((R.diff(theta[i]) * rates[i] for i in range(3)), sp.zeros(3, 3))
    S = sp.lambdify([list(theta), list(rates)], R.T * R_dot, "numpy")
    Omega = sp.lambdify([list(theta)], euler_rate_matrix(theta), "numpy")
    for _ in range(20):
        a, w = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        s = np.asarray(S(a, w), dtype=float)
        np.testing.assert_allclose([s[2, 1], s[0, 2], s[1, 0]], np.asarray(Omega(a), dtype=float) @ w, atol=1e-14)
        np.testing.assert_allclose(s, -s.T, atol=1e-14)
