"""The plant x_dot = f(x, u, w, plant) in CasADi, from the Lagrangian model (SymPy).

BoundModel.rhs is the paper's model (4) in its structured form, the controller's model and the
default simulated plant. link_plant is the simulated plant with massive links (links.py): Kane's
equations written out (kane_plant, the form generated), checked against Hamel's equations formed
by differentiating the energy (hamel_plant), and reducing to rhs with massless links. Both take
the air's drag on each link (link_drag) as a generalized force: x_dot = f(x, u, w, plant, links,
air, link_drag).
"""

import casadi as ca
import numpy as np
import sympy as sp

from derive import layout
from derive.drag import point_drag
from derive.dynamics import Kinematics, LagrangianModel, structured_accelerations
from derive.links import Body, BodyEnergy, arm_bodies, body_energy
from derive.sympy_to_casadi import Translator


class BoundModel:
    """The symbolic model bound to CasADi symbols x, u, w and plant."""

    def __init__(self, model: LagrangianModel, x: ca.SX, u: ca.SX, w: ca.SX, plant: ca.SX, extra: dict | None = None):
        s = model.symbols
        bindings = dict(extra or {})
        for sym_vec, sx in ((s.x, x), (s.u, u), (s.w, w), (s.plant, plant)):
            bindings.update({sym_vec[i]: sx[i] for i in range(sym_vec.rows)})
        self.model = model
        self.tr = Translator(bindings)
        self.x, self.u, self.w, self.plant = x, u, w, plant

    def sx(self, e: sp.Matrix) -> ca.SX:
        return self.tr.matrix(e)

    def param(self, name: str) -> ca.SX:
        return self.tr.expr(self.model.symbols.param(name))

    @property
    def R(self) -> ca.SX:
        return self.sx(self.model.kinematics.R)

    @property
    def omega(self) -> ca.SX:
        """Body angular velocity, (4c)."""
        return ca.mtimes(self.sx(self.model.kinematics.Omega), self.x[12:15])

    @property
    def f_kin(self) -> ca.SX:
        return self.sx(self.model.arm.f_kin)

    @property
    def J(self) -> ca.SX:
        return self.sx(self.model.arm.J)

    @property
    def cond_J(self) -> ca.SX:
        """sigma_max(J) / sigma_min(J), the quantity bounded by K_Q in (5)."""
        arm = self.model.arm
        return self.tr.expr(arm.sigma_max) / self.tr.expr(arm.sigma_min)

    def p_e(self) -> ca.SX:
        """End-effector position (2)."""
        return self.x[0:3] + ca.mtimes(self.R, self.f_kin)

    def p_e_dot(self) -> ca.SX:
        """End-effector velocity (3): p_dot + R (omega x f_kin + J q_dot)."""
        local = ca.cross(self.omega, self.f_kin) + ca.mtimes(self.J, self.x[15:18])
        return self.x[9:12] + ca.mtimes(self.R, local)

    def kinematics(self) -> Kinematics:
        k = self.model.kinematics
        return Kinematics(**{name: self.sx(getattr(k, name)) for name in Kinematics.__dataclass_fields__})

    def rhs(self) -> ca.SX:
        """x_dot of the Lagrangian model, in the structured form of dynamics.py."""
        M, m, g = self.param("M"), self.param("m"), self.param("g")
        accel = structured_accelerations(self.kinematics(), self.x, self.u, self.w, M, m, g, ca.vertcat, ca.solve)
        return ca.vertcat(self.x[9:18], *accel)


def hamel_accelerations(kinetic: ca.SX, power: ca.SX, nu: ca.SX, q: ca.SX) -> ca.SX:
    """nu_dot from Hamel's equations of a floating base in the body-frame quasi-velocities
    nu = (v, omega, q_dot), with p = dK/dnu = (p_v, p_w, p_q) and Q = d(power)/dnu:

        d/dt p_v + omega x p_v             = Q_v
        d/dt p_w + omega x p_w + v x p_v   = Q_w
        d/dt p_q - dK/dq                   = Q_q

    K = (1/2) nu^T M(q) nu, so d/dt p = M nu_dot + (dp/dq) q_dot and the system is linear in
    nu_dot, with M symmetric positive definite (solved by LDL^T). nu and q must be symbols.
    """
    v, omega, q_dot = nu[0:3], nu[3:6], nu[6:9]
    momentum = ca.gradient(kinetic, nu)
    p_v, p_w = momentum[0:3], momentum[3:6]
    mass = ca.jacobian(momentum, nu)
    transport = ca.vertcat(ca.cross(omega, p_v), ca.cross(omega, p_w) + ca.cross(v, p_v), -ca.gradient(kinetic, q))
    rhs = ca.gradient(power, nu) - ca.jtimes(momentum, q, q_dot) - transport
    D, LT, perm = ca.ldl(mass)
    return ca.ldl_solve(rhs, D, LT, perm)


def link_drag(model: LagrangianModel, energy: BodyEnergy) -> ca.Function:
    """Q(x, plant, links, air, c): the generalized force, in nu = (v, omega, q_dot), of the air's
    drag on the links' centres of mass: the sum over links of J_i^T F_i, with v_i the centre's
    body-frame velocity (linear in nu, BodyEnergy.centres), J_i = d v_i / d nu its partial
    velocities (Kane's), and F_i = -c_i |v_r| v_r, v_r = v_i - R^T air (derive/drag.py's point drag,
    isotropic, so taken in the body frame)."""
    x, plant = ca.SX.sym("x", 18), ca.SX.sym("plant", len(layout.PLANT))
    links, air, c = ca.SX.sym("links", len(layout.LINKS)), ca.SX.sym("air", 3), ca.SX.sym("c", 3)
    nu = ca.SX.sym("nu", 9)
    extra = {energy.links[i]: links[i] for i in range(links.numel())}
    extra.update({energy.nu[i]: nu[i] for i in range(9)})
    bm = BoundModel(model, x, ca.SX.zeros(7), ca.SX.zeros(9), plant, extra)
    k = bm.kinematics()
    Q = ca.SX.zeros(9)
    for i, centre in enumerate(energy.centres):
        v_i = bm.sx(centre)
        Q += ca.mtimes(ca.jacobian(v_i, nu).T, point_drag(v_i, ca.mtimes(k.R.T, air), c[i]))
    nu_of_x = ca.vertcat(ca.mtimes(k.R.T, x[9:12]), ca.mtimes(k.Omega, x[12:15]), x[15:18])
    return ca.Function("link_drag", [x, plant, links, air, c], [ca.substitute(Q, nu, nu_of_x)])


def _plant_inputs() -> list[ca.SX]:
    """The link plant's inputs (x, u, w, plant, links, air, link_drag) as symbols."""
    return [
        ca.SX.sym("x", 18), ca.SX.sym("u", 7), ca.SX.sym("w", 9), ca.SX.sym("plant", len(layout.PLANT)),
        ca.SX.sym("links", len(layout.LINKS)), ca.SX.sym("air", 3), ca.SX.sym("link_drag", len(layout.LINK_DRAG)),
    ]  # fmt: skip


def hamel_plant(model: LagrangianModel, energy: BodyEnergy, drag: ca.Function) -> ca.Function:
    """x_dot = f(x, u, w, plant, links, air, link_drag) of the UAV, the end-effector and three
    massive links: Hamel's equations in nu = (R^T p_dot, Omega theta_dot, q_dot), the links' drag
    (drag) among the generalized forces, then p_ddot = R (v_dot + omega x v) and
    theta_ddot = Omega^-1 (omega_dot - Omega_dot theta_dot)."""
    args = _plant_inputs()
    x, u, w, plant, links, air, c = args
    nu = ca.SX.sym("nu", 9)
    extra = {energy.links[i]: links[i] for i in range(links.numel())}
    extra.update({energy.nu[i]: nu[i] for i in range(9)})
    bm = BoundModel(model, x, u, w, plant, extra)
    k = bm.kinematics()
    v, omega = ca.mtimes(k.R.T, x[9:12]), ca.mtimes(k.Omega, x[12:15])
    nu_of_x = ca.vertcat(v, omega, x[15:18])
    # The drag's generalized force at the state x (not a function of the symbol nu): its power
    # Q . nu has gradient Q, which Hamel's equations add to d(power)/d(nu).
    power = bm.tr.expr(energy.power) + ca.dot(drag(x, plant, links, air, c), nu)
    nu_dot = hamel_accelerations(bm.tr.expr(energy.kinetic), power, nu, x[6:9])
    nu_dot = ca.substitute(nu_dot, nu, nu_of_x)
    return _plant_function("hamel_plant", k, args, nu_dot)


def _plant_function(name: str, k: Kinematics, args: list[ca.SX], nu_dot: ca.SX) -> ca.Function:
    """x_dot = f(x, u, w, plant, links) from nu_dot = (v_dot, omega_dot, q_ddot):
    p_ddot = R (v_dot + omega x v), theta_ddot = Omega^-1 (omega_dot - Omega_dot theta_dot)."""
    x = args[0]
    v, omega = ca.mtimes(k.R.T, x[9:12]), ca.mtimes(k.Omega, x[12:15])
    p_ddot = ca.mtimes(k.R, nu_dot[0:3] + ca.cross(omega, v))
    theta_ddot = ca.mtimes(k.Omega_inv, nu_dot[3:6] - k.Omega_dot_rates)
    x_dot = ca.vertcat(x[9:18], p_ddot, theta_ddot, nu_dot[6:9])
    names = ["x", "u", "w", "plant", "links", "air", "link_drag"]
    return ca.Function(name, args, [x_dot], names, ["x_dot"], {"cse": True})


def _skew(r: ca.SX) -> ca.SX:
    return ca.vertcat(ca.horzcat(0, -r[2], r[1]), ca.horzcat(r[2], 0, -r[0]), ca.horzcat(-r[1], r[0], 0))


def kane_plant(model: LagrangianModel, links_symbols: sp.Matrix, bodies: list[Body], drag: ca.Function) -> ca.Function:
    """x_dot = f(x, u, w, plant, links, air, link_drag) by Kane's equations in nu = (v, omega, q_dot), v = R^T p_dot:

        sum_b J_b^T (D_b J_b nu_dot + h_b) = sum_b J_b^T wrench_b + (0, 0, tau_q),

    over the UAV and the bodies the arm carries (links.arm_bodies), each with J_b = [[I, -S(r_b), J_b], [0, I, G_b]]
    (its centre's velocity and its angular velocity, UAV frame), D_b = diag(m_b I, I_b) and the
    velocity-product wrench h_b = (m_b a_b, I_b alpha_b + w_b x I_b w_b), where with nu_dot = 0
    a_b = omega x v + omega x (omega x r_b) + 2 omega x J_b q_dot + J_dot_b q_dot and
    alpha_b = G_dot_b q_dot + omega x G_b q_dot, w_b = omega + G_b q_dot. The wrenches are gravity,
    thrust, torques and wind (d_e at the end-effector), and the links' drag enters as its generalized
    force (drag, link_drag's). Then p_ddot = R (v_dot + omega x v) and
    theta_ddot = Omega^-1 (omega_dot - Omega_dot theta_dot). derive checks it against
    hamel_accelerations, the same physics by differentiation of the energy.
    """
    args = _plant_inputs()
    x, u, w, plant, links, air, c = args
    bm = BoundModel(model, x, u, w, plant, {links_symbols[i]: links[i] for i in range(links.numel())})
    k = bm.kinematics()
    M, g = bm.param("M"), bm.param("g")
    q_dot = x[15:18]
    v, omega = ca.mtimes(k.R.T, x[9:12]), ca.mtimes(k.Omega, x[12:15])
    gravity = -g * k.R.T[:, 2]
    mass = ca.diagcat(M * ca.SX.eye(3), k.J_uav, ca.SX.zeros(3, 3))
    rhs = ca.vertcat(
        u[3] * ca.DM([0, 0, 1]) + ca.mtimes(k.R.T, w[0:3]) + M * gravity - M * ca.cross(omega, v),
        u[4:7] + w[6:9] - ca.cross(omega, ca.mtimes(k.J_uav, omega)),
        u[0:3],
    )
    # The wind on the end-effector acts at f_kin, through that point's Jacobian.
    d_e = ca.mtimes(k.R.T, w[3:6])
    rhs = rhs + ca.vertcat(d_e, ca.cross(bm.f_kin, d_e), ca.mtimes(bm.J.T, d_e))
    rhs = rhs + drag(x, plant, links, air, c)
    eye, zero = ca.SX.eye(3), ca.SX.zeros(3, 3)
    for body in bodies:
        r, J, G, inertia = (bm.sx(getattr(body, n)) for n in ("r", "J", "G", "inertia"))
        m = bm.tr.expr(body.mass)
        Jq, Gq = ca.mtimes(J, q_dot), ca.mtimes(G, q_dot)
        a = ca.cross(omega, v) + ca.cross(omega, ca.cross(omega, r)) + 2 * ca.cross(omega, Jq) + bm.sx(body.J_dot_rates)
        spin = omega + Gq
        alpha = bm.sx(body.G_dot_rates) + ca.cross(omega, Gq)
        force = m * (gravity - a)
        torque = -(ca.mtimes(inertia, alpha) + ca.cross(spin, ca.mtimes(inertia, spin)))
        jac = ca.vertcat(ca.horzcat(eye, -_skew(r), J), ca.horzcat(zero, eye, G))
        rhs = rhs + ca.mtimes(jac.T, ca.vertcat(force, torque))
        mass = mass + ca.mtimes(jac.T, ca.mtimes(ca.diagcat(m * eye, inertia), jac))
    D, LT, perm = ca.ldl(mass)
    return _plant_function("kane_plant", k, args, ca.ldl_solve(rhs, D, LT, perm))


def link_plant(model: LagrangianModel, check_points: int = 20) -> ca.Function:
    """kane_plant, checked at random states, inputs and links against hamel_plant; derived once
    per model (the two derivations take seconds, and every function of the truth plant uses it)."""
    cached = model.__dict__.get("_link_plant")
    if cached is None:
        cached = _checked_link_plant(model, check_points)
        object.__setattr__(model, "_link_plant", cached)
    return cached


def _inertias(rng: np.random.Generator) -> np.ndarray:
    """Three inertia tensors of rigid bodies (layout.INERTIA's entries, link by link): principal
    moments that meet the triangle inequality, turned by a random rotation."""
    out = []
    for _ in range(3):
        a, b = rng.uniform(1e-6, 1e-3, 2)
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        I = Q @ np.diag([a, b, rng.uniform(abs(a - b), a + b)]) @ Q.T  # noqa: E741
        out += [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return np.array(out)


def _checked_link_plant(model: LagrangianModel, check_points: int) -> ca.Function:
    energy = body_energy(model)
    drag = link_drag(model, energy)
    kane = kane_plant(model, energy.links, arm_bodies(model, energy.links), drag)
    hamel = hamel_plant(model, energy, drag)
    rng = np.random.default_rng(20201005)
    for _ in range(check_points):
        x = np.concatenate([rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 3) + [0, -0.5, 2.0], rng.uniform(-1, 1, 9)])
        u, w = rng.uniform(-2, 2, 7), rng.uniform(-1, 1, 9)
        J = rng.uniform(0.005, 0.05, 3)
        plant = np.array([1.0, J[0], 0, 0, J[1], 0, J[2], 0.1, 0.1, 0.05, -0.02, 0.1, 0.2, 0.2, 9.81])
        links = np.concatenate([rng.uniform(0.01, 0.1, 3), rng.uniform(-0.1, 0.2, 9), _inertias(rng)])
        air, c = rng.uniform(-3, 3, 3), rng.uniform(0, 0.05, 3)
        a = np.asarray(kane(x, u, w, plant, links, air, c)).ravel()
        b = np.asarray(hamel(x, u, w, plant, links, air, c)).ravel()
        if not np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max()):
            raise AssertionError(f"Kane's and Hamel's equations disagree at x = {x}, links = {links}")
    return kane
