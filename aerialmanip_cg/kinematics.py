"""Arm kinematics through the compiled core: f_kin, J, cond J, and inverse kinematics.

Inverse kinematics solves f_kin(q) = target (body frame) on a documented branch: q1 faces the
target (horizontal reach rho > 0), and the elbow is the one with sin(q3) > 0 ("elbow down":
the forearm bends below the upper arm for the contract's R2 convention). A closed-form guess
from the planar two-link geometry is refined by Newton's method on the compiled f_kin and J.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from aerialmanip_cg.core import as_rows, call
from aerialmanip_cg.plant import plant_vector
from aerialmanip_cg.scenario import Plant


@dataclass(frozen=True)
class ArmPose:
    f_kin: np.ndarray  # (n, 3) end-effector in the body frame
    J: np.ndarray  # (n, 3, 3)
    cond_J: np.ndarray  # (n,)


def arm(q: ArrayLike, plant: Plant) -> ArmPose:
    """f_kin(q), J(q) and cond J for one pose or a batch (n, 3)."""
    rows = as_rows("q", q, 3, "q = (q1, q2, q3)")
    (f, J, cond), _ = call("arm", rows.shape[0], [rows, plant_vector(plant)], n_checked=1)
    return ArmPose(f_kin=f, J=J.reshape(-1, 3, 3).transpose(0, 2, 1), cond_J=cond[:, 0])


class Unreachable(ValueError):
    """A target outside the arm's workspace."""


def inverse_kinematics(target, plant: Plant, tol: float = 1e-12) -> np.ndarray:
    """q with f_kin(q) = target (body frame, (3,) or (n, 3)), on the branch of the module docstring."""
    targets = as_rows("target", target, 3, "target = (x, y, z) in the body frame")
    l1, l2, l3 = plant.l
    rel = targets - plant.p_b
    rho = np.hypot(rel[:, 0], rel[:, 1])
    height = l1 - rel[:, 2]  # l2 sin q2 + l3 sin(q2 + q3)
    c3 = (rho**2 + height**2 - l2**2 - l3**2) / (2 * l2 * l3)
    bad = np.flatnonzero(np.abs(c3) > 1)
    if bad.size:
        dist = np.hypot(rho[bad[0]], height[bad[0]])
        raise Unreachable(
            f"target {np.round(targets[bad[0]], 4).tolist()} is out of reach: distance {dist:.4f} m from the "
            f"shoulder, reachable from {abs(l2 - l3):.4f} to {l2 + l3:.4f} m"
        )
    q3 = np.arccos(c3)
    q2 = np.arctan2(height, rho) - np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
    q = np.column_stack([np.arctan2(rel[:, 1], rel[:, 0]), q2, q3])
    for _ in range(20):
        pose = arm(q, plant)
        err = pose.f_kin - targets
        if np.abs(err).max() < tol:
            break
        q = q - np.linalg.solve(pose.J, err[..., None])[..., 0]
    return q[0] if np.ndim(target) == 1 else q
