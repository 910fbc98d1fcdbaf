"""Rotations, Euler-rate map and arm kinematics (2)-(3), symbolic (SymPy).

Conventions are those of docs/paper_notes.md: R(theta) = Rz(psi) Ry(vartheta) Rx(phi) (ZYX),
omega = Omega(theta) theta_dot in the body frame. The arm is a description of derive/arms.py; the
paper's (arms/paper.toml, docs/paper_notes.md item 1) is
f_kin(q) = R3(q1) [R2(q2) (R2(q3) e1 l3 + e1 l2) + e3 l1] + p_b.
"""

import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from derive.arms import ArmDescription


def rot_x(a: sp.Expr) -> sp.Matrix:
    """Elementary right-handed rotation about e1."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: sp.Expr) -> sp.Matrix:
    """Elementary right-handed rotation about e2 (R2 of docs/paper_notes.md)."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: sp.Expr) -> sp.Matrix:
    """Elementary right-handed rotation about e3 (R3 of docs/paper_notes.md)."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def skew(v: sp.Matrix) -> sp.Matrix:
    """S(v), with S(v) w = v x w."""
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def vee(S: sp.Matrix) -> sp.Matrix:
    """Inverse of skew."""
    return sp.Matrix([S[2, 1], S[0, 2], S[1, 0]])


def attitude(theta: sp.Matrix) -> sp.Matrix:
    """R(theta) = Rz(psi) Ry(vartheta) Rx(phi)."""
    return rot_z(theta[2]) * rot_y(theta[1]) * rot_x(theta[0])


def euler_rate_matrix(theta: sp.Matrix) -> sp.Matrix:
    """Omega(theta) of (4c), derived from S(omega) = R^T R_dot."""
    return _euler_rate_matrix(tuple(theta)).copy()


@functools.cache
def _euler_rate_matrix(angles: tuple[sp.Symbol, ...]) -> sp.Matrix:
    """euler_rate_matrix, by composing the rotations of R = Rz(psi) Ry(vartheta) Rx(phi): each
    angle's rate turns about its axis carried into the body frame by the rotations after it,

        omega = e1 phi_dot + Rx^T e2 vartheta_dot + (Ry Rx)^T e3 psi_dot,

    which is vee(R^T R_dot) without simplifying it (seconds of trigsimp for every new pair;
    tests/test_model.py holds the two equal)."""
    phi, vartheta, _ = angles
    e = sp.eye(3)
    return sp.Matrix.hstack(e[:, 0], rot_x(phi).T * e[:, 1], (rot_y(vartheta) * rot_x(phi)).T * e[:, 2])


def without_tan(m: sp.Matrix) -> sp.Matrix:
    """tan written as sin / cos, whose values the generated code has already computed."""
    return m.replace(sp.tan, lambda a: sp.sin(a) / sp.cos(a))


@dataclass(frozen=True)
class Arm:
    """Symbolic arm kinematics: f_kin, J = d f_kin / d q, J^-1, and the singular values of J."""

    f_kin: sp.Matrix
    J: sp.Matrix
    J_inv: sp.Matrix
    sigma_max: sp.Expr
    sigma_min: sp.Expr


def rotation(axis: sp.Matrix, a: sp.Expr) -> sp.Matrix:
    """Right-handed rotation by a about the unit vector axis; the elementary rotations for
    coordinate axes (so that the paper's arm keeps its expressions), Rodrigues' formula otherwise."""
    for k, elementary in enumerate((rot_x, rot_y, rot_z)):
        e = sp.Matrix([int(i == k) for i in range(3)])
        if axis == e:
            return elementary(a)
        if axis == -e:
            return elementary(-a)
    K = skew(axis)
    return sp.eye(3) + sp.sin(a) * K + (1 - sp.cos(a)) * K * K


def chain_position(arm: ArmDescription, q: sp.Matrix, lengths: dict[str, sp.Expr], p_b: sp.Matrix) -> sp.Matrix:
    """f_kin(q) = p_b + rot(a1, q1) (d1 l1 + rot(a2, q2) (d2 l2 + rot(a3, q3) d3 l3)), (2) for the
    chain of derive/arms.py, nested from the tip so that each rotation multiplies once."""
    tip = sp.zeros(3, 1)
    for i in (2, 1, 0):
        tip = rotation(arm.axis(i), q[i]) * (tip + arm.direction(i) * lengths[arm.lengths[i]])
    return tip + p_b


def _planar_inverse(J: sp.Matrix, frame: sp.Matrix):
    """J^-1 and the singular values of J in closed form where J = frame J_l with
    J_l = [[0, a, b], [rho, 0, 0], [0, c, d]]: joint 1 turns the plane of the other two, so the
    singular values of J are |rho| (the reach from joint 1's axis) and those of the 2x2 block, whose
    determinant is -l2 l3 sin(q3) for the paper's arm; None where J has not this structure.
    The structure is looked for numerically first, at random values of every symbol: simplifying
    a general arm's J_l (axes in floating point) takes minutes, and it has not the structure."""
    J_l = frame.T * J
    symbols = sorted(J_l.free_symbols, key=str)
    rng = np.random.default_rng(0)
    for _ in range(2):
        values = dict(zip(symbols, rng.uniform(0.3, 1.3, len(symbols)), strict=True))
        at = np.array(J_l.subs(values).evalf(), dtype=float)
        if np.abs(at[[0, 1, 1, 2], [0, 1, 2, 0]]).max() > 1e-9 * np.abs(at).max():
            return None
    J_l = sp.simplify(J_l)
    if any(sp.simplify(J_l[i, j]) != 0 for i, j in ((0, 0), (1, 1), (1, 2), (2, 0))):
        return None
    rho, a, b, c, d = J_l[1, 0], J_l[0, 1], J_l[0, 2], J_l[2, 1], J_l[2, 2]
    det2 = sp.trigsimp(sp.expand_trig(sp.simplify(a * d - b * c)))
    J_l_inv = sp.Matrix([[0, 1 / rho, 0], [d / det2, 0, -b / det2], [-c / det2, 0, a / det2]])
    if sp.simplify(J_l_inv * J_l - sp.eye(3)) != sp.zeros(3, 3):
        raise AssertionError("closed-form inverse of the arm Jacobian is wrong")
    # frob^2 - 4 det^2 written as a product of squares, so rounding cannot make it negative;
    # the small singular value as |det| / s_hi rather than a difference that cancels.
    frob2 = a**2 + b**2 + c**2 + d**2
    gap = sp.sqrt(((a - d) ** 2 + (b + c) ** 2) * ((a + d) ** 2 + (b - c) ** 2))
    s_hi = sp.sqrt((frob2 + gap) / 2)
    s_lo = sp.Abs(det2) / s_hi
    return J_l_inv * frame.T, sp.Max(sp.Abs(rho), s_hi), sp.Min(sp.Abs(rho), s_lo)


def _general_inverse(J: sp.Matrix):
    """J^-1 = adj(J) / det J and the extreme singular values of any 3x3 J, without iteration.

    The eigenvalues of A = J^T J by the trigonometric solution of its characteristic cubic give
    sigma_max^2 = lambda_max and the middle root lambda_mid, each to rounding of A's entries (the
    smallest root, a difference of nearly equal numbers at a near-singular J, is not used), and
    sigma_min = |det J| / sqrt(lambda_max lambda_mid): a small singular value keeps its relative
    accuracy, and so do nearly equal ones (a quadratic for the two smaller roots would lose half
    their digits near an isotropic J).

    Each stage is written on symbols of the one before (J, then A, then its deviatoric part D =
    A - mean I), and bound only at the end, unevaluated: SymPy would otherwise expand the spread
    sqrt(|D|_F^2 / 6) into a polynomial of J's entries that rounding makes negative (NaN at an
    isotropic J, an arm's best pose). As a sum of squares of D's entries it cannot be."""
    Jm = sp.Matrix(3, 3, sp.symbols("jac0:9", real=True))
    Am = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"ata{min(i, j)}{max(i, j)}", real=True))
    Dm = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"dev{min(i, j)}{max(i, j)}", real=True))
    mean_s, spread_s = sp.symbols("ata_mean ata_spread", real=True)
    det = Jm.det(method="berkowitz")
    spread = sp.sqrt(sum((Dm[i, j] ** 2 for i in range(3) for j in range(3)), sp.Integer(0)) / 6)
    # Below a relative 1e-12 the spread is rounding: the angle of the cubic is then arbitrary (any
    # is exact to that order), and D / scale stays bounded, so its determinant is finite.
    scale = sp.Max(spread_s, sp.Float(1e-12) * sp.Abs(mean_s), sp.Float(1e-300))
    half_det = (Dm / scale).det(method="berkowitz") / 2
    angle = sp.acos(sp.Max(-1, sp.Min(1, half_det))) / 3
    lam_max = mean_s + 2 * spread_s * sp.cos(angle)
    lam_mid = mean_s + 2 * spread_s * sp.cos(angle - sp.Float(2 * math.pi / 3))
    out = (Jm.adjugate(method="berkowitz") / det, sp.sqrt(lam_max), sp.Abs(det) / sp.sqrt(lam_max * lam_mid))
    # Bound from the last stage to the first, each unevaluated: evaluating Max, Min and Abs of the
    # bound entries also asks SymPy's assumptions about them, which takes minutes.
    A = Jm.T * Jm
    stages = (
        {spread_s: spread},
        {Dm[i, j]: Am[i, j] - (mean_s if i == j else 0) for i in range(3) for j in range(i, 3)},
        {mean_s: (Am[0, 0] + Am[1, 1] + Am[2, 2]) / 3},
        {Am[i, j]: A[i, j] for i in range(3) for j in range(i, 3)},
        dict(zip(Jm, J, strict=True)),
    )
    with sp.evaluate(False):
        for bind in stages:
            out = tuple(e.xreplace(bind) for e in out)
    return out


def arm_kinematics(arm: ArmDescription, q: sp.Matrix, lengths: dict[str, sp.Expr], p_b: sp.Matrix) -> Arm:
    """f_kin, J = d f_kin / d q, J^-1 and the extreme singular values of J for an arm description.

    Where J in joint 1's frame has the planar block structure of the paper's arm (docs/paper_notes.md
    item 7), J^-1 and cond J are in that closed form (_planar_inverse); any other arm gets the
    general 3x3 forms (_general_inverse)."""
    f_kin = chain_position(arm, q, lengths, p_b)
    J = f_kin.jacobian(q)
    planar = _planar_inverse(J, rotation(arm.axis(0), q[0]))
    # sin/cos(q2 + q3) by angle addition: the C then needs the sines and cosines of q1, q2, q3 only.
    if planar is not None:
        J_inv, s_max, s_min = (sp.expand_trig(e) for e in planar)
    else:
        # From the expanded J: expanding the adjugate and the eigenvalues afterwards would take long.
        J_inv, s_max, s_min = _general_inverse(sp.expand_trig(J))
    return Arm(f_kin=sp.expand_trig(f_kin), J=sp.expand_trig(J), J_inv=J_inv, sigma_max=s_max, sigma_min=s_min)
