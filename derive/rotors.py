"""Rotors and motors of the simulated plant (CasADi): allocation, mixer with saturation, lag.

Rotor k = 1..4 sits at the azimuth a_k = azimuth + (k - 1) pi/2 from the body's x axis
(counterclockwise seen from above) at the distance arm_length, and pushes f_k along the body's
e3. Rotors 1 and 3 turn clockwise seen from above, so their drag turns the body's yaw positive:

    T = sum f_k,  tau_x = sum y_k f_k,  tau_y = -sum x_k f_k,  tau_z = c sum s_k f_k,
    s = (+1, -1, +1, -1),  (x_k, y_k) = arm_length (cos a_k, sin a_k),  c = torque_per_thrust.

The rows of this allocation B are orthogonal, B B^T = diag(4, 2 l^2, 2 l^2, 4 c^2), so
B^-1 = B^T diag(1/4, 1/(2 l^2), 1/(2 l^2), 1/(4 c^2)).

The mixer keeps, in order, the collective thrust, then roll and pitch, then yaw: each rotor gets
T/4 clipped into [f_min, f_max]; then the largest fraction in [0, 1] of the roll-pitch part of
B^-1 tau that keeps every rotor in range; then the largest fraction of the yaw part that still
does. A torque that cannot be met is scaled down, never turned. Each motor's thrust follows its
command to first order, f_dot = (f_cmd - f) / time_constant.
"""

import math

import casadi as ca

from derive import layout

SPIN = (1.0, -1.0, 1.0, -1.0)


def _param(rotors: ca.SX, name: str) -> ca.SX:
    return rotors[layout.ROTORS.index(name)]


def allocation(rotors: ca.SX) -> ca.SX:
    """B, with (T, tau) = B f (module docstring)."""
    arm, c = _param(rotors, "arm_length"), _param(rotors, "torque_per_thrust")
    columns = []
    for k in range(layout.N_ROTORS):
        a = _param(rotors, "azimuth") + k * math.pi / 2
        columns.append(ca.vertcat(1, arm * ca.sin(a), -arm * ca.cos(a), c * SPIN[k]))
    return ca.horzcat(*columns)


def _fraction(base: ca.SX, delta: ca.SX, f_min: ca.SX, f_max: ca.SX) -> ca.SX:
    """The largest s in [0, 1] with f_min <= base + s delta <= f_max, for base inside the range."""
    s = ca.SX(1)
    for k in range(layout.N_ROTORS):
        d = delta[k]
        room = ca.if_else(d > 0, (f_max - base[k]) / d, ca.if_else(d < 0, (f_min - base[k]) / d, 1))
        s = ca.fmin(s, room)
    return ca.fmax(s, 0)


def mix(thrust: ca.SX, tau: ca.SX, rotors: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Rotor thrust commands for (T, tau), and 1 where the saturation policy changed them, else 0."""
    arm, c = _param(rotors, "arm_length"), _param(rotors, "torque_per_thrust")
    f_min, f_max = _param(rotors, "f_min"), _param(rotors, "f_max")
    B = allocation(rotors)
    # B^-1 = B^T diag(...)^-1, split into its collective, roll-pitch and yaw columns.
    roll_pitch = ca.mtimes(B[1:3, :].T, tau[0:2]) / (2 * arm * arm)
    yaw = B[3, :].T * tau[2] / (4 * c * c)
    wanted = thrust / layout.N_ROTORS
    collective = ca.fmin(ca.fmax(wanted, f_min), f_max)
    base = ca.repmat(collective, layout.N_ROTORS, 1)
    s_rp = _fraction(base, roll_pitch, f_min, f_max)
    base = base + s_rp * roll_pitch
    s_yaw = _fraction(base, yaw, f_min, f_max)
    command = ca.fmin(ca.fmax(base + s_yaw * yaw, f_min), f_max)
    saturated = ca.logic_or(ca.logic_or(wanted != collective, s_rp < 1), s_yaw < 1)
    return command, saturated


def wrench(f: ca.SX, rotors: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(T, tau) of rotor thrusts f."""
    out = ca.mtimes(allocation(rotors), f)
    return out[0], out[1:4]


def lag(f: ca.SX, command: ca.SX, rotors: ca.SX) -> ca.SX:
    """f_dot of the first-order motors."""
    return (command - f) / _param(rotors, "time_constant")


def enabled(rotors: ca.SX) -> ca.SX:
    return _param(rotors, "enabled")
