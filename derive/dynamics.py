"""The Lagrangian model of the aerial manipulator, coordinates (p, theta, q) (SymPy).

Kinetic energy of the UAV (translation, rotation with omega = Omega(theta) theta_dot) and
of the end-effector point mass p_e = p + R(theta) f_kin(q) (2); potential energy of both
in gravity -g e3; generalized forces of T, tau, tau_q, d, d_e, d_omega by virtual work.
Links are massless (Section 2).

Structure. With the quasi-velocities v = (p_dot, omega, p_e_dot) = T(x) x_dot, the kinetic
energy is (1/2) v^T D v with D = blockdiag(M I, J_uav, m I), so the 9x9 mass matrix is
T^T D T and T is block lower-triangular: [[I, 0, 0], [0, Omega, 0], [I, A, R J]].
Lagrange's equations read T^T D v_dot = b with

    b = Q - dV/dx + (dv/dx - T_dot)^T D v.

The term (dv/dx - T_dot) vanishes identically for p and p_e (holonomic velocities) and is
S(omega) Omega for the rotation; the derivation checks both symbolically. Solving the
block-triangular system needs 3x3 blocks only, (R J)^-T, Omega^-T and J_uav^-1; written in
the body frame this is model (4) (structured_accelerations), and the derivation checks it
against a generic 9x9 solve of the equations above at random points.
"""

from dataclasses import dataclass

import numpy as np
import sympy as sp

from derive import layout
from derive.arms import ARMS_DIR, LENGTHS, ArmDescription, load
from derive.kinematics import Arm, arm_kinematics, attitude, euler_rate_matrix, skew, without_tan

E3 = sp.Matrix([0, 0, 1])


def _vector(names) -> sp.Matrix:
    return sp.Matrix([sp.Symbol(n, real=True) for n in names])


@dataclass(frozen=True)
class Symbols:
    """The SymPy symbols for x, u, w and the plant parameters, laid out as in layout.py."""

    x: sp.Matrix
    u: sp.Matrix
    w: sp.Matrix
    plant: sp.Matrix

    @property
    def p(self) -> sp.Matrix:
        return self.x[0:3, 0]

    @property
    def theta(self) -> sp.Matrix:
        return self.x[3:6, 0]

    @property
    def q(self) -> sp.Matrix:
        return self.x[6:9, 0]

    @property
    def coords(self) -> sp.Matrix:
        return self.x[0:9, 0]

    @property
    def rates(self) -> sp.Matrix:
        return self.x[9:18, 0]

    def param(self, name: str) -> sp.Symbol:
        return self.plant[layout.PLANT.index(name)]

    @property
    def J_uav(self) -> sp.Matrix:
        P = self.param
        return sp.Matrix(
            [
                [P("J_xx"), P("J_xy"), P("J_xz")],
                [P("J_xy"), P("J_yy"), P("J_yz")],
                [P("J_xz"), P("J_yz"), P("J_zz")],
            ]
        )

    @property
    def p_b(self) -> sp.Matrix:
        return sp.Matrix([self.param("p_b_x"), self.param("p_b_y"), self.param("p_b_z")])


def make_symbols() -> Symbols:
    return Symbols(
        x=_vector(layout.STATE),
        u=_vector(layout.INPUT),
        w=_vector(layout.DISTURBANCE),
        plant=_vector(layout.PLANT),
    )


def make_arm(s: Symbols, description: ArmDescription) -> Arm:
    return arm_kinematics(description, s.q, {n: s.param(n) for n in LENGTHS}, s.p_b)


@dataclass(frozen=True)
class Kinematics:
    """The kinematic pieces of the structured right-hand side, in SymPy or in CasADi.

    Omega_dot_rates = Omega_dot theta_dot and J_dot_rates = J_dot q_dot are the
    velocity-product terms of omega_dot and of J q_dot's derivative.
    """

    R: object
    Omega: object
    Omega_inv: object
    f_kin: object
    J: object
    J_inv: object
    J_uav: object
    Omega_dot_rates: object
    J_dot_rates: object


def cross(a, b, vec):
    """a x b for 3-vectors of either backend; vec builds a column from three entries."""
    return vec(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def structured_accelerations(k: Kinematics, x, u, w, M, m, g, vec, solve):
    """(p_ddot, theta_ddot, q_ddot) of T^T D v_dot = b, in body-frame form.

    With F the arm force on the end-effector in the body frame, J^-T tau_q (4a):
      F       = J^-T tau_q
      p_ddot  = (R (T e3 - F) + d) / M - g e3                                   (4b)
      omega_dot = J_uav^-1 (tau + d_omega - omega x J_uav omega - f_kin x F)    (4d)
      a_e     = R^T p_e_ddot = (F + R^T d_e) / m - g R^T e3                     (4a)
      q_ddot  = J^-1 (a_e - R^T p_ddot - omega_dot x f - omega x (omega x f)
                      - 2 omega x (J q_dot) - J_dot q_dot)
      theta_ddot = Omega^-1 (omega_dot - Omega_dot theta_dot)
    derive_model() checks these against a generic solve of Lagrange's equations.
    """
    rates_theta, rates_q = x[12:15, 0], x[15:18, 0]
    tau_q, thrust, tau = u[0:3, 0], u[3, 0], u[4:7, 0]
    d, d_e, d_omega = w[0:3, 0], w[3:6, 0], w[6:9, 0]
    e3 = vec(0, 0, 1)
    omega = k.Omega @ rates_theta
    F = k.J_inv.T @ tau_q
    p_ddot = (k.R @ (thrust * e3 - F) + d) / M - g * e3
    moment = tau + d_omega - cross(omega, k.J_uav @ omega, vec) - cross(k.f_kin, F, vec)
    omega_dot = solve(k.J_uav, moment)
    a_e = (F + k.R.T @ d_e) / m - g * (k.R.T @ e3)
    Jq = k.J @ rates_q
    arm = (
        a_e
        - k.R.T @ p_ddot
        - cross(omega_dot, k.f_kin, vec)
        - cross(omega, cross(omega, k.f_kin, vec), vec)
        - 2 * cross(omega, Jq, vec)
        - k.J_dot_rates
    )
    q_ddot = k.J_inv @ arm
    theta_ddot = k.Omega_inv @ (omega_dot - k.Omega_dot_rates)
    return p_ddot, theta_ddot, q_ddot


@dataclass(frozen=True)
class LagrangianModel:
    """The derived model, symbolic in x, u, w and the plant parameters.

    kinematics feeds structured_accelerations (the form the C is generated from);
    mass_factor T, inertia D and b are Lagrange's equations T^T D T x_ddot = b - T^T D T_dot x_dot
    as derived, kept to check the structured form; kinetic, potential and power give the
    energy balance dE/dt = power.
    """

    symbols: Symbols
    description: ArmDescription
    arm: Arm
    kinematics: Kinematics
    mass_factor: sp.Matrix
    inertia: sp.Matrix
    b: sp.Matrix
    T_dot_xdot: sp.Matrix
    kinetic: sp.Expr
    potential: sp.Expr
    power: sp.Expr


def _time_derivative(expr: sp.Matrix, coords: sp.Matrix, rates: sp.Matrix) -> sp.Matrix:
    return sum((expr.diff(c) * r for c, r in zip(coords, rates, strict=True)), sp.zeros(*expr.shape))


def derive_model(description: ArmDescription | None = None, check_points: int = 40) -> LagrangianModel:
    """Lagrange's equations for (p, theta, q) of the arm description (the paper's by default); see
    the module docstring."""
    description = description or load(ARMS_DIR / "paper.toml")
    s = make_symbols()
    arm = make_arm(s, description)
    P = s.param
    M, m, g = P("M"), P("m"), P("g")
    x_c, x_r = s.coords, s.rates
    theta_dot, q_dot = x_r[3:6, 0], x_r[6:9, 0]

    R = attitude(s.theta)
    Omega = euler_rate_matrix(s.theta)
    omega = Omega * theta_dot
    p_e = s.p + R * arm.f_kin
    v = sp.Matrix.vstack(x_r[0:3, 0], omega, p_e.jacobian(x_c) * x_r)
    T = v.jacobian(x_r)
    D = sp.diag(M * sp.eye(3), s.J_uav, m * sp.eye(3))

    kinetic = (v.T * D * v)[0] / 2
    potential = g * (M * s.p[2] + m * p_e[2])

    tau_q, thrust, tau = s.u[0:3, 0], s.u[3], s.u[4:7, 0]
    d, d_e, d_omega = s.w[0:3, 0], s.w[3:6, 0], s.w[6:9, 0]
    # Virtual work: thrust and d at the UAV centre, body torques through delta(phi_body) =
    # Omega delta(theta), joint torques on delta(q), d_e at the end-effector.
    Q = sp.Matrix.vstack(R * E3 * thrust + d, Omega.T * (tau + d_omega), tau_q) + T[6:9, :].T * d_e

    T_dot = _time_derivative(T, x_c, x_r)
    G = v.jacobian(x_c) - T_dot
    G_trans = sp.expand(sp.Matrix.vstack(G[0:3, :], G[6:9, :]))
    if G_trans != sp.zeros(6, 9):
        raise AssertionError("holonomic quasi-velocities must give no gyroscopic term")
    G_rot = sp.simplify(G[3:6, :])
    expected = sp.Matrix.hstack(sp.zeros(3, 3), skew(omega) * Omega, sp.zeros(3, 3))
    if sp.simplify(G_rot - expected) != sp.zeros(3, 9):
        raise AssertionError("rotational quasi-velocity term is not S(omega) Omega")
    b = Q - sp.Matrix([potential]).jacobian(x_c).T + expected.T * (s.J_uav * omega)

    kin = Kinematics(
        R=R,
        Omega=Omega,
        Omega_inv=without_tan(sp.simplify(Omega.inv())),
        f_kin=arm.f_kin,
        J=arm.J,
        J_inv=arm.J_inv,
        J_uav=s.J_uav,
        Omega_dot_rates=_time_derivative(Omega, s.theta, theta_dot) * theta_dot,
        J_dot_rates=sp.expand_trig(_time_derivative(arm.J, s.q, q_dot) * q_dot),
    )
    power = (
        (R * E3 * thrust).dot(x_r[0:3, 0])
        + tau.dot(omega)
        + tau_q.dot(q_dot)
        + d.dot(x_r[0:3, 0])
        + d_e.dot(v[6:9, 0])
        + d_omega.dot(omega)
    )
    model = LagrangianModel(
        symbols=s,
        description=description,
        arm=arm,
        kinematics=kin,
        mass_factor=T,
        inertia=D,
        b=b,
        T_dot_xdot=T_dot * x_r,
        kinetic=kinetic,
        potential=potential,
        power=power,
    )
    _check_structured_form(model, check_points)
    return model


def _check_structured_form(model: LagrangianModel, n_points: int) -> None:
    """The structured accelerations solve the generic 9x9 Lagrange equations at random points.
    Both sides are evaluated through CasADi, as the generated code is: SymPy's lambdify of the
    generic system took minutes for an arm whose axes are not coordinate axes."""
    import casadi as ca

    from derive.plant import BoundModel

    x_, u_, w_ = ca.SX.sym("x", 18), ca.SX.sym("u", 7), ca.SX.sym("w", 9)
    plant_ = ca.SX.sym("plant", model.symbols.plant.rows)
    bm = BoundModel(model, x_, u_, w_, plant_)
    T, D = bm.sx(model.mass_factor), bm.sx(model.inertia)
    mass_, rhs_ = ca.mtimes([T.T, D, T]), bm.sx(model.b) - ca.mtimes([T.T, D, bm.sx(model.T_dot_xdot)])
    check = ca.Function("check", [x_, u_, w_, plant_], [mass_, rhs_, bm.rhs()[9:18]])
    rng = np.random.default_rng(20200430)
    checked = 0
    for _ in range(20 * n_points):
        if checked == n_points:
            break
        x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.6, 0.6, 3), rng.uniform(-1, 1, 3) + [0, 0.4, 1.2]])
        x = np.concatenate([x, rng.uniform(-1, 1, 9)])
        u, w = rng.uniform(-2, 2, 7), rng.uniform(-1, 1, 9)
        L = rng.uniform(-0.05, 0.05, (3, 3))
        J_uav = np.diag(rng.uniform(0.01, 0.1, 3)) + L @ L.T
        plant = np.array(
            [
                rng.uniform(0.5, 2.0),
                J_uav[0, 0],
                J_uav[0, 1],
                J_uav[0, 2],
                J_uav[1, 1],
                J_uav[1, 2],
                J_uav[2, 2],
                rng.uniform(0.05, 0.3),
                *rng.uniform(-0.1, 0.1, 3),
                *rng.uniform(0.1, 0.3, 3),
                9.81,
            ]
        )
        mass, rhs, got = (np.asarray(v, dtype=float) for v in check(x, u, w, plant))
        if np.linalg.cond(mass) > 1e6:
            continue  # near a singular J both sides lose digits to it: the point tells nothing
        checked += 1
        expected = np.linalg.solve(mass, rhs.ravel())
        got = got.ravel()
        if not np.allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max()):
            raise AssertionError(f"structured accelerations disagree with Lagrange's equations at x = {x}")
    if checked < n_points:
        raise AssertionError(f"only {checked} of {n_points} random states were away from a singular J")
