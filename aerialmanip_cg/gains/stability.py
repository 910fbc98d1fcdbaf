"""Local stability of the closed loop, from the exact compiled Jacobian, and the largest RK4 step.

The Jacobian d x_dot / d x is taken at hover with the end-effector at points along the
reference, frozen there (w = 0, zero reference derivatives). This is evidence about the
equilibrium, not one of the paper's sufficient conditions.

With control = "sampled" the controller is evaluated once a step and held, and the loop is the
discrete map of one RK4 step of x' = A x + B u with u = K x_k held:

    x_{k+1} = [P(h A) + h Q(h A) B K] x_k,  P(z) = 1 + z + z^2/2 + z^3/6 + z^4/24,
                                            Q(z) = 1 + z/2 + z^2/6 + z^3/24,

stable iff its spectral radius is below 1; A = df/dx and B = df/du of the plant and K = dk/dx of
the controller come from central differences of the compiled functions. A controller with states c
(derive/controllers/) adds them to x, at zero: K = dk/d(x, c), and the sampled update
c_{k+1} = c_k + h c_dot(x_k, c_k) (C = d c_dot / d(x, c)) adds the rows [h C_x, 1 + h C_c].
"""

import math
from dataclasses import dataclass

import numpy as np

from aerialmanip_cg.controller import control, controller_rates, controller_vectors
from aerialmanip_cg.core import call, controller_states
from aerialmanip_cg.kinematics import arm
from aerialmanip_cg.plant import plant_rhs, plant_vector
from aerialmanip_cg.scenario import Scenario


@dataclass(frozen=True)
class LocalStability:
    spectral_abscissa: float
    slowest_mode: complex
    fastest_mode: complex
    max_stable_rk4_step: float  # the continuous loop's; with sampled control, the discrete loop's
    scenario_step: float
    sample_times: list[float]
    stable: bool
    reason: str = ""  # why it is not, when the Jacobian itself says nothing (not finite)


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
    """d x_dot / d x at hover with the end-effector at each frozen reference point; x holds the
    controller's states too, at zero."""
    n = q_poses.shape[0]
    n_x = 18 + len(controller_states(s.controller))
    x = np.zeros((n, n_x))
    x[:, 0:3] = s.reference.p
    x[:, 5] = s.reference.psi
    x[:, 6:9] = q_poses
    r = np.zeros((n, 13))
    r[:, 0:3] = targets_inertial
    r[:, 9:12] = s.reference.p
    r[:, 12] = s.reference.psi
    g, lim = controller_vectors(s.gains, s.limits)
    (A,), _ = call(
        f"cl_jacobian_{s.gains.saturation}",
        n,
        [x, r, np.zeros(9), plant_vector(s.plant), g, lim],
        n_checked=2,
        arm=s.arm,
        controller=s.controller,
    )
    return [a.reshape(n_x, n_x).T for a in A]


def _central(f, x0: np.ndarray, h: float) -> np.ndarray:
    """d f / d x at x0 by central differences of the batched f, columns per entry of x0."""
    n = x0.size
    points = np.concatenate([x0 + h * np.eye(n), x0 - h * np.eye(n)])
    values = f(points)
    return ((values[:n] - values[n:]) / (2 * h)).T


def sampled_factors(s: Scenario, q_pose: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, ...]:
    """(A, B, K, C) of the plant and the controller at hover with the end-effector at target:
    K = du/d(x, c) and C = d c_dot / d(x, c) (no rows without controller states)."""
    n_c = len(controller_states(s.controller))
    x = np.zeros(18)
    x[0:3] = s.reference.p
    x[5] = s.reference.psi
    x[6:9] = q_pose
    r = np.zeros(13)
    r[0:3] = target
    r[9:12] = s.reference.p
    r[12] = s.reference.psi
    u = control(x, r, s.gains, s.plant, s.limits, s.arm, np.zeros(n_c))
    w = np.zeros(9)
    A = _central(lambda xs: plant_rhs(xs, np.tile(u, (len(xs), 1)), np.tile(w, (len(xs), 1)), s.plant, s.arm), x, 1e-6)
    B = _central(lambda us: plant_rhs(np.tile(x, (len(us), 1)), us, np.tile(w, (len(us), 1)), s.plant, s.arm), u, 1e-6)
    xc = np.concatenate([x, np.zeros(n_c)])

    def k(xs):
        return control(xs[:, :18], np.tile(r, (len(xs), 1)), s.gains, s.plant, s.limits, s.arm, xs[:, 18:])

    def rates(xs):
        return controller_rates(xs[:, :18], xs[:, 18:], np.tile(r, (len(xs), 1)), s.gains, s.plant, s.limits, s.arm)

    K = _central(k, xc, 1e-6)
    C = _central(rates, xc, 1e-6) if n_c else np.zeros((0, 18))
    return A, B, K, C


def sampled_map(A: np.ndarray, B: np.ndarray, K: np.ndarray, h: float, C: np.ndarray | None = None) -> np.ndarray:
    """One RK4 step of x' = A x + B u with u = K (x, c) held over the step, and the controller's
    states' sampled update c + h C (x, c) (module docstring)."""
    n, n_c = A.shape[0], 0 if C is None else C.shape[0]
    Z = h * A
    eye = np.eye(n)
    Z2 = Z @ Z
    Z3 = Z2 @ Z
    P = eye + Z + Z2 / 2 + Z3 / 6 + Z3 @ Z / 24
    Q = eye + Z / 2 + Z2 / 6 + Z3 / 24
    plant_rows = np.hstack([P, np.zeros((n, n_c))]) + h * Q @ B @ K
    if not n_c:
        return plant_rows
    return np.vstack([plant_rows, h * C + np.hstack([np.zeros((n_c, n)), np.eye(n_c)])])


def sampled_max_step(factors: list[tuple[np.ndarray, ...]], h_guess: float) -> float:
    """The largest control period h below which every sampled map has spectral radius < 1 (the
    first loss of stability on a grid up to 4 h_guess, then bisection); inf if none is found."""

    def stable(h: float) -> bool:
        return all(np.abs(np.linalg.eigvals(sampled_map(A, B, K, h, C))).max() < 1.0 for A, B, K, C in factors)

    grid = np.linspace(4 * h_guess / 200, 4 * h_guess, 200)
    first_bad = next((h for h in grid if not stable(h)), None)
    if first_bad is None:
        return math.inf
    lo, hi = first_bad - grid[0], first_bad
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def sample_indices(s: Scenario, poses: dict, n_samples: int) -> np.ndarray:
    """n_samples points spread along the reference, and its worst-conditioned one."""
    idx = np.unique(np.linspace(0, len(poses["t"]) - 1, n_samples).astype(int))
    return np.unique(np.append(idx, np.argmax(arm(poses["q"], s.plant, s.arm).cond_J)))


def local_stability(s: Scenario, poses: dict, pos: np.ndarray, idx: np.ndarray | None = None) -> LocalStability | None:
    """None when the reference is out of the arm's reach (no pose to linearize at)."""
    if not poses["reachable"]:
        return None
    idx = sample_indices(s, poses, 12) if idx is None else idx
    jacobians = hover_jacobians(s, poses["q"][idx], pos[idx])
    if not all(np.isfinite(A).all() for A in jacobians):
        return LocalStability(
            math.nan, complex(math.nan), complex(math.nan), math.nan, s.simulation.step,
            [float(poses["t"][i]) for i in idx], False,
            "the closed loop's Jacobian is not finite at hover: the law's output is NaN or infinite there",
        )  # fmt: skip
    eigs = np.concatenate([np.linalg.eigvals(A) for A in jacobians])
    slowest = eigs[np.argmax(eigs.real)]
    fastest = eigs[np.argmax(np.abs(eigs))]
    abscissa = float(eigs.real.max())
    h_max = rk4_max_step(eigs)
    if s.simulation.control == "sampled":
        factors = [sampled_factors(s, poses["q"][i], pos[i]) for i in idx]
        h_max = sampled_max_step(factors, min(h_max, 10 * s.simulation.step))
    return LocalStability(
        spectral_abscissa=abscissa,
        slowest_mode=complex(slowest),
        fastest_mode=complex(fastest),
        max_stable_rk4_step=h_max,
        scenario_step=s.simulation.step,
        sample_times=[float(poses["t"][i]) for i in idx],
        stable=abscissa < 0,
    )
