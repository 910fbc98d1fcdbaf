"""Arm kinematics through the compiled core: f_kin, J, cond J, and inverse kinematics.

Inverse kinematics solves f_kin(q) = target (body frame) by Newton's method on the compiled f_kin
and J. For the paper's arm it starts from a closed-form guess on a documented branch: q1 faces
the target (horizontal reach rho > 0), and the elbow is the one with sin(q3) > 0 ("elbow down":
the forearm bends below the upper arm for the contract's R2 convention). Any other arm has no
closed form here: Newton's method, damped, starts from a seed (the arm's own, arms/<arm>.toml,
unless one is given) and continues along a batch, each target from the previous solution, so
that a trajectory of targets stays on the seed's branch.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from aerialmanip_cg.core import ARMS, DEFAULT_ARM, as_rows, call
from aerialmanip_cg.plant import plant_vector
from aerialmanip_cg.scenario import Plant


@dataclass(frozen=True)
class ArmPose:
    f_kin: np.ndarray  # (n, 3) end-effector in the body frame
    J: np.ndarray  # (n, 3, 3)
    cond_J: np.ndarray  # (n,)


# The paper's arm: joint 1 about the body z axis, joints 2 and 3 about y, links along z, x, x.
NEWTON_STEPS = 50


def arm(q: ArrayLike, plant: Plant, name: str = DEFAULT_ARM) -> ArmPose:
    """f_kin(q), J(q) and cond J of the arm `name` for one pose or a batch (n, 3)."""
    rows = as_rows("q", q, 3, "q = (q1, q2, q3)")
    (f, J, cond), _ = call("arm", rows.shape[0], [rows, plant_vector(plant)], n_checked=1, arm=name)
    return ArmPose(f_kin=f, J=J.reshape(-1, 3, 3).transpose(0, 2, 1), cond_J=cond[:, 0])


class Unreachable(ValueError):
    """A target outside the arm's workspace."""


def has_paper_chain(name: str) -> bool:
    """Whether the arm is the paper's chain (arms/paper.toml; any lengths and p_b), whose pose has
    the closed form of _paper_guess."""
    return all(ARMS[name][k] == ARMS["paper"][k] for k in ("axes", "directions", "lengths"))


def inverse_kinematics(
    target, plant: Plant, tol: float = 1e-12, name: str = DEFAULT_ARM, seed: ArrayLike | None = None
) -> np.ndarray:
    """q with f_kin(q) = target (body frame, (3,) or (n, 3)) for the arm `name`: on the branch of
    the module docstring for the paper's chain (seed unused), from seed (default: the arm's) for
    any other. Raises Unreachable where Newton's method does not reach the target."""
    targets = as_rows("target", target, 3, "target = (x, y, z) in the body frame")
    if has_paper_chain(name):
        q = _paper_guess(targets, plant)
        for _ in range(20):
            pose = arm(q, plant, name)
            err = pose.f_kin - targets
            if np.abs(err).max() < tol:
                break
            q = q - np.linalg.solve(pose.J, err[..., None])[..., 0]
    else:
        start = np.asarray(ARMS[name]["seed"] if seed is None else seed, dtype=float)
        q = np.empty_like(targets)
        for k, t in enumerate(targets):
            start = q[k] = _newton(t, start, plant, name, tol)
    return q[0] if np.ndim(target) == 1 else q


def _newton(target: np.ndarray, q: np.ndarray, plant: Plant, name: str, tol: float) -> np.ndarray:
    """One target by Newton's method from q, each step halved until the error falls (so that a far
    seed does not jump branches or diverge)."""
    err = arm(q, plant, name).f_kin[0] - target
    for _ in range(NEWTON_STEPS):
        if np.abs(err).max() < tol:
            return q
        pose = arm(q, plant, name)
        try:
            step = np.linalg.solve(pose.J[0], err)
        except np.linalg.LinAlgError:
            break
        for _ in range(30):
            trial = q - step
            trial_err = arm(trial, plant, name).f_kin[0] - target
            if np.linalg.norm(trial_err) < np.linalg.norm(err):
                q, err = trial, trial_err
                break
            step = step / 2
        else:
            break
    if np.abs(err).max() < max(tol, 1e-9):
        return q
    raise Unreachable(
        f"target {np.round(target, 4).tolist()} is out of reach of arm '{name}' from q = {np.round(q, 4).tolist()}: "
        f"Newton's method stopped {np.linalg.norm(err):.3g} m away"
    )


def _paper_guess(targets: np.ndarray, plant: Plant) -> np.ndarray:
    """The closed-form pose of the paper's chain: the planar two-link solution, elbow down."""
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
    return np.column_stack([np.arctan2(rel[:, 1], rel[:, 0]), q2, q3])
