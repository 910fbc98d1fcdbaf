"""Rotations, Euler-rate map and arm kinematics (2)-(3), symbolic (SymPy).

Conventions are those of docs/paper_notes.md: R(theta) = Rz(psi) Ry(vartheta) Rx(phi) (ZYX),
omega = Omega(theta) theta_dot in the body frame, and the anthropomorphic arm of
docs/paper_notes.md item 1, f_kin(q) = R3(q1) [R2(q2) (R2(q3) e1 l3 + e1 l2) + e3 l1] + p_b.
"""

from dataclasses import dataclass

import sympy as sp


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
    rates = sp.Matrix(sp.symbols("rate0:3"))
    R = attitude(theta)
    R_dot = sum((R.diff(theta[i]) * rates[i] for i in range(3)), sp.zeros(3, 3))
    omega = vee(sp.simplify(R.T * R_dot))
    return sp.simplify(omega.jacobian(rates))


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


def arm_kinematics(q: sp.Matrix, l1: sp.Expr, l2: sp.Expr, l3: sp.Expr, p_b: sp.Matrix) -> Arm:
    """The arm of docs/paper_notes.md, with J^-1 and cond J in closed form.

    J = R3(q1) J_l with J_l = [[0, a, b], [rho, 0, 0], [0, c, d]]: the first column (joint 1)
    is orthogonal to the plane of the other two, so the singular values of J are |rho| (the
    horizontal reach) and those of the 2x2 block, whose determinant is -l2 l3 sin(q3). J is
    singular with the elbow straight or with the end-effector on the joint-1 axis (docs/paper_notes.md
    item 7).
    """
    e1, e3 = sp.Matrix([1, 0, 0]), sp.Matrix([0, 0, 1])
    f_kin = rot_z(q[0]) * (rot_y(q[1]) * (rot_y(q[2]) * e1 * l3 + e1 * l2) + e3 * l1) + p_b
    J = f_kin.jacobian(q)
    J_l = sp.simplify(rot_z(q[0]).T * J)
    if any(sp.simplify(J_l[i, j]) != 0 for i, j in ((0, 0), (1, 1), (1, 2), (2, 0))):
        raise AssertionError("arm Jacobian lost its block structure")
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
    # sin/cos(q2 + q3) by angle addition: the C then needs the sines and cosines of q1, q2, q3 only.
    return Arm(
        f_kin=sp.expand_trig(f_kin),
        J=sp.expand_trig(J),
        J_inv=sp.expand_trig(J_l_inv * rot_z(q[0]).T),
        sigma_max=sp.expand_trig(sp.Max(sp.Abs(rho), s_hi)),
        sigma_min=sp.expand_trig(sp.Min(sp.Abs(rho), s_lo)),
    )
