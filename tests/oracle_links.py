"""An independent model of the aerial manipulator with massive links, for tests only.

Its own formulation: Lagrange's equations in the coordinates (p, theta, q), with the mass matrix
taken from the kinetic energy by polarization (it is quadratic in the rates) and every other
derivative by complex step, exact to rounding. Its own kinematics: the link centres written out
in the arm's reach-height form, the link frames' angular velocities from the ZYX Euler-rate
matrix of oracle.py applied to (0, q2 [+ q3], q1). It shares no code with derive/ or the core.
"""

import numpy as np
from oracle import E3, Arm, euler_rates, rotation

H = 1e-30  # complex step


def _direction(a, q1):
    """A unit vector at elevation -a in the vertical plane of azimuth q1: Rz(q1) Ry(a) e1."""
    return np.array([np.cos(a) * np.cos(q1), np.cos(a) * np.sin(q1), -np.sin(a)])


def _direction_rate(a, q1, a_dot, q1_dot):
    return np.array(
        [
            -np.sin(a) * np.cos(q1) * a_dot - np.cos(a) * np.sin(q1) * q1_dot,
            -np.sin(a) * np.sin(q1) * a_dot + np.cos(a) * np.cos(q1) * q1_dot,
            -np.cos(a) * a_dot,
        ]
    )


class LinkOracle:
    """Plant values as in scenario.Plant, and links: mass (3), com (3), inertia rows (3 x 3)."""

    def __init__(self, plant, mass, com, inertia):
        self.M, self.m, self.g = plant.M, plant.m, plant.g
        self.J = np.asarray(plant.J_uav, dtype=float)
        self.l, self.p_b = np.asarray(plant.l, dtype=float), np.asarray(plant.p_b, dtype=float)
        self.arm = Arm(*plant.l, plant.p_b)
        self.mass, self.com, self.inertia = np.asarray(mass), np.asarray(com), np.asarray(inertia)

    def _links(self, q, qd):
        """Per link: centre and its velocity relative to the UAV (body frame), frame R_i and
        angular velocity relative to the UAV in the link's own frame."""
        l1, l2, l3 = self.l
        c1, c2, c3 = self.com
        q23, q23d = q[1] + q[2], qd[1] + qd[2]
        shoulder = self.p_b + np.array([0.0, 0.0, l1]) + 0 * q[0]
        elbow = shoulder + l2 * _direction(q[1], q[0])
        elbow_dot = l2 * _direction_rate(q[1], q[0], qd[1], qd[0])
        centres = [
            (self.p_b + np.array([0.0, 0.0, c1 * l1]) + 0 * q[0], np.zeros(3) + 0 * qd[0]),
            (shoulder + c2 * l2 * _direction(q[1], q[0]), c2 * elbow_dot),
            (elbow + c3 * l3 * _direction(q23, q[0]), elbow_dot + c3 * l3 * _direction_rate(q23, q[0], q23d, qd[0])),
        ]
        angles = [(0 * q[0], 0 * qd[0]), (q[1], qd[1]), (q23, q23d)]
        out = []
        for (r, r_dot), (a, a_dot) in zip(centres, angles, strict=True):
            zyx = np.array([0 * a, a, q[0]])
            frame = rotation(zyx)
            spin = euler_rates(zyx) @ np.array([0 * a_dot, a_dot, qd[0]])
            out.append((r, r_dot, frame, spin))
        return out

    def kinetic(self, xc, rates):
        theta, q = xc[3:6], xc[6:9]
        pd, thd, qd = rates[0:3], rates[3:6], rates[6:9]
        R = rotation(theta)
        omega = euler_rates(theta) @ thd

        def speed2(r, r_dot):
            v = pd + R @ (np.cross(omega, r) + r_dot)
            return v @ v

        f = self.arm.f_kin(q)
        K = 0.5 * self.M * pd @ pd + 0.5 * omega @ self.J @ omega
        K = K + 0.5 * self.m * speed2(f, self.arm.jacobian(q) @ qd)
        for i, (r, r_dot, frame, spin) in enumerate(self._links(q, qd)):
            w = frame.T @ omega + spin
            K = K + 0.5 * self.mass[i] * speed2(r, r_dot) + 0.5 * w @ (self.inertia[i] * w)
        return K

    def potential(self, xc):
        p, theta, q = xc[0:3], xc[3:6], xc[6:9]
        R = rotation(theta)
        z = self.M * p[2] + self.m * (p + R @ self.arm.f_kin(q))[2]
        for i, (r, _, _, _) in enumerate(self._links(q, np.zeros(3))):
            z = z + self.mass[i] * (p + R @ r)[2]
        return self.g * z

    def mass_matrix(self, xc):
        """K(e_j + e_k) - K(e_j) - K(e_k): exact for a quadratic form."""
        e = np.eye(9)
        diag = [self.kinetic(xc, e[j]) for j in range(9)]
        M = np.empty((9, 9), dtype=np.result_type(xc, float))
        for j in range(9):
            for k in range(9):
                M[j, k] = 2 * diag[j] if j == k else self.kinetic(xc, e[j] + e[k]) - diag[j] - diag[k]
        return M

    def end_effector(self, xc):
        return xc[0:3] + rotation(xc[3:6]) @ self.arm.f_kin(xc[6:9])

    def generalized_forces(self, xc, u, w):
        theta = xc[3:6]
        R = rotation(theta)
        Q = np.zeros(9)
        Q[0:3] = R @ E3 * u[3] + w[0:3]
        Q[3:6] = euler_rates(theta).T @ (u[4:7] + w[6:9])
        Q[6:9] = u[0:3]
        jac = np.array([np.imag(self.end_effector(xc + 1j * H * e)) / H for e in np.eye(9)]).T
        return Q + jac.T @ w[3:6]

    def accelerations(self, x, u, w):
        """x_ddot: M x_ddot = Q - M_dot x_dot + dK/dx - dV/dx."""
        xc, rates = x[0:9], x[9:18]
        M = self.mass_matrix(xc)
        M_dot = np.imag(self.mass_matrix(xc + 1j * H * rates)) / H
        e = np.eye(9)
        dK = np.array([np.imag(self.kinetic(xc + 1j * H * e[k], rates)) / H for k in range(9)])
        dV = np.array([np.imag(self.potential(xc + 1j * H * e[k])) / H for k in range(9)])
        return np.linalg.solve(M, self.generalized_forces(xc, u, w) - M_dot @ rates + dK - dV)

    def energy(self, x):
        return self.kinetic(x[0:9], x[9:18]) + self.potential(x[0:9])

    def energy_rate(self, x, x_dot):
        return np.imag(self.energy(x + 1j * H * x_dot)) / H

    def power(self, x, u, w):
        """Power of the inputs and disturbances (gravity is in the potential)."""
        xc, rates = x[0:9], x[9:18]
        theta = xc[3:6]
        R, omega = rotation(theta), euler_rates(theta) @ rates[3:6]
        p_e_dot = np.imag(self.end_effector(xc + 1j * H * rates)) / H
        pd = rates[0:3]
        return (
            u[3] * (R @ E3) @ pd
            + u[4:7] @ omega
            + u[0:3] @ rates[6:9]
            + w[0:3] @ pd
            + w[3:6] @ p_e_dot
            + w[6:9] @ omega
        )
