"""A plain NumPy implementation of the closed loop: the baseline of bench_simulate.py.

Model (4) comes from tests/oracle.py (its own kinematics). The controller (6)-(25), the
reference and the wind are written here from the paper and the scenario, with NumPy only.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from oracle import Oracle, rotation  # noqa: E402

E3 = np.array([0.0, 0.0, 1.0])


def sigma(s):
    c = np.clip(s, -1.0, 1.0)
    return c * (2.0 - np.abs(c))


def nested(e, e_dot, k1, k2, l1, l2):
    return l2 * sigma(k2 / l2 * (e_dot + l1 * sigma(k1 / l1 * e)))


class NumpyClosedLoop:
    def __init__(self, scenario):
        self.s = scenario
        self.oracle = Oracle(scenario.plant)
        ref = scenario.reference
        self.sines = [(("xyz".index(x.axis)), x.amplitude, 2 * np.pi * x.frequency, x.phase) for x in ref.sines]

    def reference(self, t):
        ref = self.s.reference
        p, v, a = ref.p_e0.astype(float).copy(), np.zeros(3), np.zeros(3)
        for axis, amp, w, ph in self.sines:
            p[axis] += amp * np.sin(w * t + ph)
            v[axis] += amp * w * np.cos(w * t + ph)
            a[axis] -= amp * w * w * np.sin(w * t + ph)
        return p, v, a

    def wind(self, t):
        wd = self.s.wind
        s = wd.s0 + wd.s1 * np.sin(2 * np.pi * wd.f_s * t)
        chi = wd.chi0 + wd.chi1 * np.sin(2 * np.pi * wd.f_chi * t)
        n = np.array([np.cos(chi), np.sin(chi), 0.0])
        axis = np.array([-np.sin(chi), np.cos(chi), 0.0])
        return np.concatenate([wd.force_uav * s * n, wd.force_ee * s * n, wd.torque * s * axis])

    def control(self, t, x):
        g, pl, lim, ref = self.s.gains, self.s.plant, self.s.limits, self.s.reference
        pe_ref, ve_ref, ae_ref = self.reference(t)
        p_e, p_e_dot = self.oracle.end_effector(x)
        R, J = rotation(x[3:6]), self.oracle.arm.jacobian(x[6:9])
        kb = nested(
            p_e - pe_ref,
            p_e_dot - ve_ref,
            g.eps_bar * g.k1_star,
            g.eps_bar * g.k2_star,
            g.lambda1_star,
            g.eps_bar * g.lambda2_star,
        )
        force = pl.m * (ae_ref + pl.g * E3) - kb
        tau_q = J.T @ (R.T @ force)
        kappa = nested(
            x[0:3] - ref.p, x[9:12], g.eps * g.k1_star, g.eps * g.k2_star, g.lambda1_star, g.eps * g.lambda2_star
        )
        v_c = pl.M * pl.g * E3 + force - kappa
        c, s = np.cos(ref.psi), np.sin(ref.psi)
        b = np.array([c * v_c[0] + s * v_c[1], -s * v_c[0] + c * v_c[1], v_c[2]])
        theta_c = np.array([np.arctan2(-b[1], np.hypot(b[0], b[2])), np.arctan2(b[0], b[2]), ref.psi])
        err = x[3:6] - theta_c
        err[2] = (err[2] + np.pi) % (2 * np.pi) - np.pi
        tau = np.cross(self.oracle.arm.f_kin(x[6:9]), R.T @ force) - g.k_P * (err + g.k_D * x[12:15])
        return np.concatenate([tau_q, [min(max(np.linalg.norm(v_c), 0.0), lim.T_max)], tau])

    def rhs(self, t, x):
        u, w = self.control(t, x), self.wind(t)
        return np.concatenate([x[9:18], self.oracle.accelerations(x, u, w)])
