"""docs/extending.md as written: its example arm parses, derives and agrees with a NumPy chain."""

import re
import tomllib

import numpy as np
import sympy as sp

from derive.arms import parse
from derive.kinematics import arm_kinematics


def test_the_documented_arm_derives_and_places_its_tip(root, rng):
    text = (root / "docs" / "extending.md").read_text()
    block = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    arm = parse("wrist", tomllib.loads(re.sub(r"^   ", "", block, flags=re.M)))
    q, L = sp.Matrix(sp.symbols("q1:4", real=True)), sp.symbols("l1:4", positive=True)
    kin = arm_kinematics(arm, q, dict(zip(("l1", "l2", "l3"), L, strict=True)), sp.zeros(3, 1))
    f = sp.lambdify([list(q), list(L)], kin.f_kin, "numpy")

    def rot(axis, a):
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K

    lengths = np.array([0.1, 0.2, 0.2])
    for _ in range(10):
        qv = rng.uniform(-2, 2, 3)
        F, tip = np.eye(3), np.zeros(3)
        for i in range(3):
            F = F @ rot(np.array(arm.axes[i]), qv[i])
            tip = tip + F @ np.array(arm.directions[i]) * lengths[i]
        np.testing.assert_allclose(np.ravel(f(qv, lengths)), tip, atol=1e-15)
