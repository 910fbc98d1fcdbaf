"""The drag of issue 34 against a hand-written formula: random attitudes, velocities, air and
coefficients, and the two cases with a known answer (a vehicle at rest in a steady wind, a vehicle
moving with the air)."""

import math

import casadi as ca
import numpy as np

from derive.drag import point_drag, vehicle_drag


def rotation(roll, pitch, yaw):
    """R = Rz(yaw) Ry(pitch) Rx(roll), written out (docs/firmware.md's convention)."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])  # fmt: skip


def hand_vehicle_drag(R, p_dot, air, thrust, k, c):
    body = [sum(R[i][j] * (p_dot[i] - air[i]) for i in range(3)) for j in range(3)]  # R^T (p_dot - air)
    force_body = [-thrust * k[j] * body[j] - c[j] * body[j] * abs(body[j]) for j in range(3)]
    return [sum(R[i][j] * force_body[j] for j in range(3)) for i in range(3)]


def test_the_vehicle_and_point_drag_are_the_formula(rng):
    R_s, p_s, a_s = ca.SX.sym("R", 3, 3), ca.SX.sym("p", 3), ca.SX.sym("a", 3)
    T_s, k_s, c_s = ca.SX.sym("T"), ca.SX.sym("k", 3), ca.SX.sym("c", 3)
    f = ca.Function("f", [R_s, p_s, a_s, T_s, k_s, c_s], [vehicle_drag(R_s, p_s, a_s, T_s, k_s, c_s)])
    g = ca.Function("g", [p_s, a_s, c_s], [point_drag(p_s, a_s, c_s)])
    for _ in range(200):
        R = rotation(*rng.uniform(-1.2, 1.2, 3))
        p_dot, air_v = rng.normal(0, 4, 3), rng.normal(0, 6, 3)
        thrust, k, c = rng.uniform(0, 30), rng.uniform(0, 0.05, 3), rng.uniform(0, 0.2, 3)
        got = np.array(f(R, p_dot, air_v, thrust, k, c)).ravel()
        assert np.allclose(got, hand_vehicle_drag(R, p_dot, air_v, thrust, k, c), rtol=1e-13, atol=1e-13)
        point = np.array(g(p_dot, air_v, c)).ravel()
        v_r = [p_dot[i] - air_v[i] for i in range(3)]
        speed = math.sqrt(sum(v * v for v in v_r))
        assert np.allclose(point, [-c[i] * speed * v_r[i] for i in range(3)], rtol=1e-14, atol=1e-14)


def test_at_rest_in_a_steady_wind_and_moving_with_the_air():
    """Hovering level in 5 m/s along x with k = (0.01, 0.01, 0), c = (0.1, 0.1, 0.2), T = 12 N: the
    rotors' 12 x 0.01 x 5 = 0.6 N and the body's 0.1 x 25 = 2.5 N, downwind. Moving with the air: none."""
    R = rotation(0.0, 0.0, 0.0)  # body axes along the inertial ones: the quadratic term is per body axis
    air_v = np.array([5.0, 0.0, 0.0])
    k, c = np.array([0.01, 0.01, 0.0]), np.array([0.1, 0.1, 0.2])
    force = np.array(ca.DM(vehicle_drag(ca.DM(R), ca.DM.zeros(3), ca.DM(air_v), 12.0, ca.DM(k), ca.DM(c)))).ravel()
    assert np.allclose(force, [3.1, 0.0, 0.0], atol=1e-12)
    with_air = vehicle_drag(ca.DM(R), ca.DM(air_v), ca.DM(air_v), 12.0, ca.DM(k), ca.DM(c))
    assert np.abs(np.array(ca.DM(with_air))).max() == 0.0
