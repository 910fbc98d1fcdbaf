"""An independent implementation of the paper's model (4), for tests only.

Written by hand with NumPy from the paper and docs/paper_notes.md: its own rotation matrices, its own
closed-form arm kinematics (reach rho and height z), its own Euler-rate matrix. It shares no
code with derive/ or the compiled core. Functions accept complex arrays, so derivatives can
be taken by complex step.
"""

import numpy as np

E3 = np.array([0.0, 0.0, 1.0])


def rotation(theta):
    """R = Rz(psi) Ry(vartheta) Rx(phi), written out."""
    phi, th, psi = theta
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th), np.cos(psi), np.sin(psi)
    return np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )


def euler_rates(theta):
    """Omega(theta), omega = Omega theta_dot in the body frame (ZYX)."""
    phi, th, _ = theta
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th)
    return np.array([[1, 0, -st], [0, cf, sf * ct], [0, -sf, cf * ct]])


def euler_rates_dot(theta, theta_dot):
    phi, th, _ = theta
    dphi, dth, _ = theta_dot
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th)
    return np.array(
        [
            [0, 0, -ct * dth],
            [0, -sf * dphi, cf * ct * dphi - sf * st * dth],
            [0, -cf * dphi, -sf * ct * dphi - cf * st * dth],
        ]
    )


class Arm:
    """f_kin = (rho cos q1, rho sin q1, z) + p_b, rho = l2 c2 + l3 c23, z = l1 - l2 s2 - l3 s23."""

    def __init__(self, l1, l2, l3, p_b):
        self.l1, self.l2, self.l3, self.p_b = l1, l2, l3, np.asarray(p_b)

    def _rz(self, q):
        l2, l3 = self.l2, self.l3
        rho = l2 * np.cos(q[1]) + l3 * np.cos(q[1] + q[2])
        z = self.l1 - l2 * np.sin(q[1]) - l3 * np.sin(q[1] + q[2])
        return rho, z

    def f_kin(self, q):
        rho, z = self._rz(q)
        return np.array([rho * np.cos(q[0]), rho * np.sin(q[0]), z]) + self.p_b

    def jacobian(self, q):
        l2, l3 = self.l2, self.l3
        rho, _ = self._rz(q)
        c1, s1 = np.cos(q[0]), np.sin(q[0])
        s2, c2, s23, c23 = np.sin(q[1]), np.cos(q[1]), np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
        drho2, drho3 = -(l2 * s2 + l3 * s23), -l3 * s23
        dz2, dz3 = -(l2 * c2 + l3 * c23), -l3 * c23
        return np.array(
            [[-rho * s1, drho2 * c1, drho3 * c1], [rho * c1, drho2 * s1, drho3 * s1], [0.0 * rho, dz2, dz3]]
        )

    def jacobian_dot_times(self, q, qd):
        """J_dot(q, qd) qd, the velocity-product part of d^2 f_kin / dt^2."""
        l2, l3 = self.l2, self.l3
        rho, _ = self._rz(q)
        c1, s1 = np.cos(q[0]), np.sin(q[0])
        s2, c2, s23, c23 = np.sin(q[1]), np.cos(q[1]), np.sin(q[1] + q[2]), np.cos(q[1] + q[2])
        w23 = qd[1] + qd[2]
        rho_dot = -(l2 * s2 * qd[1] + l3 * s23 * w23)
        rho_dd = -(l2 * c2 * qd[1] ** 2 + l3 * c23 * w23**2)
        z_dd = l2 * s2 * qd[1] ** 2 + l3 * s23 * w23**2
        return np.array(
            [
                rho_dd * c1 - 2 * rho_dot * s1 * qd[0] - rho * c1 * qd[0] ** 2,
                rho_dd * s1 + 2 * rho_dot * c1 * qd[0] - rho * s1 * qd[0] ** 2,
                z_dd,
            ]
        )

    def cond(self, q):
        s = np.linalg.svd(np.real(self.jacobian(q)), compute_uv=False)
        return s[0] / s[-1]


class Oracle:
    """Model (4) and the energy of the aerial manipulator, from scenario Plant values."""

    def __init__(self, plant):
        self.M, self.m, self.g = plant.M, plant.m, plant.g
        self.J = np.asarray(plant.J_uav, dtype=float)
        self.arm = Arm(*plant.l, plant.p_b)

    def end_effector(self, x):
        """p_e (2) and p_e_dot (3)."""
        p, theta, q, pd, thd, qd = x[0:3], x[3:6], x[6:9], x[9:12], x[12:15], x[15:18]
        R, f = rotation(theta), self.arm.f_kin(q)
        omega = euler_rates(theta) @ thd
        return p + R @ f, pd + R @ (np.cross(omega, f) + self.arm.jacobian(q) @ qd)

    def model4(self, x, u, w):
        """(p_e_ddot, p_ddot, omega_dot) of (4a), (4b), (4d)."""
        theta, q, thd = x[3:6], x[6:9], x[12:15]
        tau_q, T, tau = u[0:3], u[3], u[4:7]
        d, d_e, d_w = w[0:3], w[3:6], w[6:9]
        R, f = rotation(theta), self.arm.f_kin(q)
        omega = euler_rates(theta) @ thd
        F = np.linalg.solve(self.arm.jacobian(q).T, tau_q)  # J^-T tau_q
        p_e_dd = (R @ F - self.m * self.g * E3 + d_e) / self.m
        p_dd = (R @ (T * E3 - F) - self.M * self.g * E3 + d) / self.M
        omega_dot = np.linalg.solve(self.J, -np.cross(omega, self.J @ omega) - np.cross(f, F) + tau + d_w)
        return p_e_dd, p_dd, omega_dot

    def accelerations(self, x, u, w):
        """x_ddot in the Lagrangian coordinates, recovered from (4a), (4b), (4d)."""
        p_e_dd, p_dd, omega_dot = self.model4(x, u, w)
        return np.concatenate([p_dd, *self.coordinate_accelerations(x, p_e_dd, p_dd, omega_dot)])

    def coordinate_accelerations(self, x, p_e_dd, p_dd, omega_dot):
        theta, q, thd, qd = x[3:6], x[6:9], x[12:15], x[15:18]
        R, f, J = rotation(theta), self.arm.f_kin(q), self.arm.jacobian(q)
        omega = euler_rates(theta) @ thd
        th_dd = np.linalg.solve(euler_rates(theta), omega_dot - euler_rates_dot(theta, thd) @ thd)
        rel = (
            R.T @ (p_e_dd - p_dd)
            - np.cross(omega_dot, f)
            - np.cross(omega, np.cross(omega, f))
            - 2 * np.cross(omega, J @ qd)
            - self.arm.jacobian_dot_times(q, qd)
        )
        return th_dd, np.linalg.solve(J, rel)

    def end_effector_acceleration(self, x, x_dot):
        """p_e_ddot from a state and its derivative (kinematics only)."""
        theta, q, thd, qd = x[3:6], x[6:9], x[12:15], x[15:18]
        p_dd, th_dd, q_dd = x_dot[9:12], x_dot[12:15], x_dot[15:18]
        R, f, J = rotation(theta), self.arm.f_kin(q), self.arm.jacobian(q)
        Om = euler_rates(theta)
        omega = Om @ thd
        omega_dot = Om @ th_dd + euler_rates_dot(theta, thd) @ thd
        local = (
            np.cross(omega_dot, f)
            + np.cross(omega, np.cross(omega, f))
            + 2 * np.cross(omega, J @ qd)
            + J @ q_dd
            + self.arm.jacobian_dot_times(q, qd)
        )
        return p_dd + R @ local

    def energy(self, x):
        p, theta, pd, thd = x[0:3], x[3:6], x[9:12], x[12:15]
        omega = euler_rates(theta) @ thd
        p_e, p_e_dot = self.end_effector(x)
        kinetic = 0.5 * self.M * pd @ pd + 0.5 * omega @ self.J @ omega + 0.5 * self.m * p_e_dot @ p_e_dot
        return kinetic + self.g * (self.M * p[2] + self.m * p_e[2])

    def energy_rate(self, x, x_dot, h=1e-30):
        """dE/dt = grad E . x_dot, by complex step (exact to rounding)."""
        return np.imag(self.energy(x + 1j * h * x_dot)) / h

    def power(self, x, u, w):
        """Power of the inputs and disturbances."""
        theta, pd, thd, qd = x[3:6], x[9:12], x[12:15], x[15:18]
        R = rotation(theta)
        omega = euler_rates(theta) @ thd
        _, p_e_dot = self.end_effector(x)
        return u[3] * (R @ E3) @ pd + u[4:7] @ omega + u[0:3] @ qd + w[0:3] @ pd + w[3:6] @ p_e_dot + w[6:9] @ omega


def random_states(rng, n, arm: Arm, k_q=8.0):
    """States with the arm inside Q (cond J <= k_q) and pitch well away from +-pi/2."""
    out = []
    while len(out) < n:
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-1.2, 1.2), rng.uniform(0.3, 2.6)])
        if arm.cond(q) > k_q:
            continue
        x = np.concatenate(
            [
                rng.uniform(-2, 2, 3),
                rng.uniform(-0.8, 0.8, 2),
                rng.uniform(-np.pi, np.pi, 1),
                q,
                rng.uniform(-1, 1, 3),
                rng.uniform(-1, 1, 3),
                rng.uniform(-1, 1, 3),
            ]
        )
        out.append(x)
    return np.array(out)
