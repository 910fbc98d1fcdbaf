"""Aerodynamic drag from the air's velocity: what the air does to a body moving through it, as
CasADi expressions for the closed loop's disturbance w of model (4) (docs/air.md).

The vehicle (body frame, v_r = R^T (p_dot - air), the velocity relative to the air):
    F_body = -T k * v_r - c * v_r * |v_r|        (component by component)
the rotors' drag, linear in the relative velocity and proportional to the thrust T (k, 1/(m/s)
per newton: blade flapping and induced drag), and the body's, quadratic in it (c, N s^2/m^2).
Its force in the inertial frame is R F_body. A point body (the end-effector) of quadratic
coefficient c feels -c |v_r| v_r, v_r its own velocity less the air's: isotropic, the same in
every frame.
"""

import casadi as ca


def vehicle_drag(R: ca.SX, p_dot: ca.SX, air: ca.SX, thrust: ca.SX, rotor: ca.SX, body: ca.SX) -> ca.SX:
    """The vehicle's drag force, inertial frame: R (-T k * v_r - c * v_r * |v_r|), v_r = R^T (p_dot - air)."""
    v_r = R.T @ (p_dot - air)
    return R @ (-thrust * rotor * v_r - body * v_r * ca.fabs(v_r))


def point_drag(velocity: ca.SX, air: ca.SX, c: ca.SX) -> ca.SX:
    """The drag force on a point body moving at velocity (inertial) through the air: -c |v_r| v_r."""
    v_r = velocity - air
    return -c * ca.norm_2(v_r) * v_r
