"""Local stability of the closed loop, from the exact compiled Jacobian, and the largest RK4 step.

The Jacobian d x_dot / d x is taken at hover with the end-effector at points along the
reference, frozen there (w = 0, zero reference derivatives). This is evidence about the
equilibrium, not one of the paper's sufficient conditions.
"""

import math
from dataclasses import dataclass

import numpy as np

from aerialmanip_cg.controller import controller_vectors
from aerialmanip_cg.core import call
from aerialmanip_cg.kinematics import arm
from aerialmanip_cg.plant import plant_vector
from aerialmanip_cg.scenario import Scenario


@dataclass(frozen=True)
class LocalStability:
    spectral_abscissa: float
    slowest_mode: complex
    fastest_mode: complex
    max_stable_rk4_step: float
    scenario_step: float
    sample_times: list[float]
    stable: bool


def rk4_max_step(eigs: np.ndarray) -> float:
    """Largest h with |1 + z + z^2/2 + z^3/6 + z^4/24| <= 1 for z = h lambda, every decaying mode.

    Growing modes (an unstable closed loop) are left out: no step makes them decay, and the
    question is whether the integrator adds an instability of its own.
    """
    eigs = eigs[eigs.real < 0]

    def stable(h):
        z = h * eigs
        return bool(np.all(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) <= 1 + 1e-12))

    if eigs.size == 0:
        return math.inf
    scale = np.abs(eigs).max()
    lo, hi = 0.0, 3.0 / scale
    grid = np.linspace(hi / 400, hi, 400)  # the first unstable h along the ray, then bisect
    first_bad = next((h for h in grid if not stable(h)), None)
    if first_bad is None:
        return hi
    lo, hi = first_bad - grid[0], first_bad
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def hover_jacobians(s: Scenario, q_poses: np.ndarray, targets_inertial: np.ndarray) -> list[np.ndarray]:
    """d x_dot / d x at hover with the end-effector at each frozen reference point."""
    n = q_poses.shape[0]
    x = np.zeros((n, 18))
    x[:, 0:3] = s.reference.p
    x[:, 5] = s.reference.psi
    x[:, 6:9] = q_poses
    r = np.zeros((n, 13))
    r[:, 0:3] = targets_inertial
    r[:, 9:12] = s.reference.p
    r[:, 12] = s.reference.psi
    g, lim = controller_vectors(s.gains, s.limits)
    (A,), _ = call(
        f"cl_jacobian_{s.gains.saturation}", n, [x, r, np.zeros(9), plant_vector(s.plant), g, lim], n_checked=2
    )
    return [a.reshape(18, 18).T for a in A]


def sample_indices(s: Scenario, poses: dict, n_samples: int) -> np.ndarray:
    """n_samples points spread along the reference, and its worst-conditioned one."""
    idx = np.unique(np.linspace(0, len(poses["t"]) - 1, n_samples).astype(int))
    return np.unique(np.append(idx, np.argmax(arm(poses["q"], s.plant).cond_J)))


def local_stability(s: Scenario, poses: dict, pos: np.ndarray, idx: np.ndarray | None = None) -> LocalStability | None:
    """None when the reference is out of the arm's reach (no pose to linearize at)."""
    if not poses["reachable"]:
        return None
    idx = sample_indices(s, poses, 12) if idx is None else idx
    eigs = np.concatenate([np.linalg.eigvals(A) for A in hover_jacobians(s, poses["q"][idx], pos[idx])])
    slowest = eigs[np.argmax(eigs.real)]
    fastest = eigs[np.argmax(np.abs(eigs))]
    abscissa = float(eigs.real.max())
    return LocalStability(
        spectral_abscissa=abscissa,
        slowest_mode=complex(slowest),
        fastest_mode=complex(fastest),
        max_stable_rk4_step=rk4_max_step(eigs),
        scenario_step=s.simulation.step,
        sample_times=[float(poses["t"][i]) for i in idx],
        stable=abscissa < 0,
    )
