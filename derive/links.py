"""The arm's links as rigid bodies: their kinetic and potential energy (SymPy).

For the simulated plant only (docs/truth_plant.md); the controller keeps the paper's massless
links. Link i has mass m_i, its centre of mass at the fraction c_i of its length from its
proximal joint, and principal inertia diag(I_i_xx, I_i_yy, I_i_zz) about that centre in its
own frame. The frames are the arm description's (derive/arms.py, link_frames); for the paper's arm:

    link 1: frame R3(q1),            from p_b,                 along e3, length l1
    link 2: frame R3(q1) R2(q2),     from the shoulder p_b + l1 e3, along e1, length l2
    link 3: frame R3(q1) R2(q2 + q3), from the elbow,          along e1, length l3

all in the UAV's body frame. A link's kinetic energy is (1/2) m_i |v_ci|^2 + (1/2) w_i^T I_i w_i,
with v_ci = v + omega x r_ci + r_ci_dot its centre's velocity in the body frame and
w_i = R_i^T (omega + G_i q_dot) its angular velocity in its own frame, G_i q_dot its rotation
relative to the UAV (relative_rates). In these body-frame
quasi-velocities the kinetic energy depends on q alone; plant.py forms the equations of motion
from it.
"""

from dataclasses import dataclass

import sympy as sp

from derive import layout
from derive.arms import LENGTHS, ArmDescription
from derive.dynamics import LagrangianModel
from derive.kinematics import rotation

E1, E3 = sp.Matrix([1, 0, 0]), sp.Matrix([0, 0, 1])


# Names of the quasi-velocities' symbols, distinct from the state's (SymPy identifies equal names).
NU = ("nu_v_x", "nu_v_y", "nu_v_z", "nu_omega_x", "nu_omega_y", "nu_omega_z", "nu_q1_dot", "nu_q2_dot", "nu_q3_dot")


@dataclass(frozen=True)
class BodyEnergy:
    """Energy and power of the whole vehicle in the quasi-velocities nu = (v, omega, q_dot), with
    v = R^T p_dot and omega the body velocities of the UAV: K(nu, q) does not depend on p or theta.

    power is that of every force (thrust, torques, wind, and gravity on each body), linear in nu,
    so its gradient in nu is the generalized force. centres are the body-frame velocities of the
    links' own centres of mass, linear in nu: their Jacobians in nu are the partial velocities of a
    force there (the air's drag, plant.link_drag). Symbolic in the model's x, u, w and plant
    symbols, in nu and in links (layout.LINKS).
    """

    nu: sp.Matrix
    links: sp.Matrix
    kinetic: sp.Expr
    power: sp.Expr
    centres: tuple[sp.Matrix, ...]


def link_frames(
    arm: ArmDescription, q: sp.Matrix, lengths: dict[str, sp.Expr], p_b: sp.Matrix
) -> list[tuple[sp.Matrix, sp.Matrix, sp.Matrix]]:
    """(R_i, proximal joint, unit direction) of each link in the body frame, the direction in the
    link's frame: the chain of derive/arms.py. Consecutive parallel joints turn by their summed
    angle in one rotation (for the paper's arm, R3 = R3(q1) R2(q2 + q3))."""
    frames, joint = [], p_b
    R, run_parent, run_angle = None, sp.eye(3), 0
    for i in range(3):
        axis = arm.axis(i)
        if i > 0 and axis == arm.axis(i - 1):
            run_angle = run_angle + q[i]
        else:
            run_parent, run_angle = (R if R is not None else sp.eye(3)), q[i]
        R = rotation(axis, run_angle) if i == 0 else run_parent * rotation(axis, run_angle)
        frames.append((R, joint, arm.direction(i)))
        joint = joint + R * arm.direction(i) * lengths[arm.lengths[i]]
    return frames


def relative_rates(arm: ArmDescription, q: sp.Matrix) -> list[sp.Matrix]:
    """G_i, the Jacobian of link i's angular velocity relative to the UAV (body frame) in q_dot:
    column k <= i is joint k's axis in the body frame, F_(k-1) a_k, the others zero. It is
    vee(R_i_dot R_i^T) in closed form: simplifying that product instead takes SymPy minutes for
    an arm whose axes are not coordinate axes."""
    out, F, columns = [], sp.eye(3), []
    for i in range(3):
        columns.append(F * arm.axis(i))
        F = F * rotation(arm.axis(i), q[i])
        out.append(sp.Matrix.hstack(*columns, *([sp.zeros(3, 1)] * (2 - i))))
    return out


def link_symbols() -> sp.Matrix:
    return sp.Matrix([sp.Symbol(n, real=True) for n in layout.LINKS])


def centre(links: sp.Matrix, i: int) -> sp.Matrix:
    """Link i's centre of mass in its own frame (m, from its proximal joint)."""
    return sp.Matrix([links[layout.LINKS.index(f"c_{i}_{a}")] for a in layout.AXES])


def tensor(links: sp.Matrix, i: int) -> sp.Matrix:
    """Link i's inertia tensor about its centre of mass, in its own frame (kg m^2)."""
    e = {k: links[layout.LINKS.index(f"I_{i}_{k}")] for k in layout.INERTIA}
    return sp.Matrix([[e["xx"], e["xy"], e["xz"]], [e["xy"], e["yy"], e["yz"]], [e["xz"], e["yz"], e["zz"]]])


def parallel_axis(offset: sp.Matrix) -> sp.Matrix:
    """The inertia of a unit point mass at offset about the origin: |r|^2 I - r r^T."""
    return offset.dot(offset) * sp.eye(3) - offset * offset.T


def body_energy(model: LagrangianModel) -> BodyEnergy:
    """K and the power of the UAV, the end-effector point mass and the three links (module docstring)."""
    s = model.symbols
    P = s.param
    nu = sp.Matrix([sp.Symbol(n, real=True) for n in NU])
    links = link_symbols()
    L = lambda name: links[layout.LINKS.index(name)]  # noqa: E731
    v, omega, q, q_dot = nu[0:3, 0], nu[3:6, 0], s.q, nu[6:9, 0]
    u, w = s.u, s.w
    gravity = -P("g") * (model.kinematics.R.T * E3)  # per unit mass, body frame

    def point_velocity(r: sp.Matrix) -> sp.Matrix:
        """Body-frame velocity of a point fixed to the arm at r(q) (body frame)."""
        return v + omega.cross(r) + r.jacobian(q) * q_dot

    f_kin = model.arm.f_kin
    v_e = point_velocity(f_kin)
    kinetic = P("M") * v.dot(v) / 2 + (omega.T * s.J_uav * omega)[0] / 2 + P("m") * v_e.dot(v_e) / 2
    R_T = model.kinematics.R.T
    power = (
        (u[3] * E3 + R_T * w[0:3, 0] + P("M") * gravity).dot(v)
        + (u[4:7, 0] + w[6:9, 0]).dot(omega)
        + u[0:3, 0].dot(q_dot)
        + (R_T * w[3:6, 0] + P("m") * gravity).dot(v_e)
    )
    lengths = {n: P(n) for n in LENGTHS}
    arm = model.description
    frames = link_frames(arm, q, lengths, s.p_b)
    centres = []
    for i, ((R_i, joint, _), G_i) in enumerate(zip(frames, relative_rates(arm, q), strict=True), start=1):
        v_i = point_velocity(joint + R_i * centre(links, i))
        w_i = R_i.T * (omega + G_i * q_dot)
        kinetic += L(f"m_{i}") * v_i.dot(v_i) / 2 + (w_i.T * tensor(links, i) * w_i)[0] / 2
        power += (L(f"m_{i}") * gravity).dot(v_i)
        centres.append(v_i)
    return BodyEnergy(nu=nu, links=links, kinetic=kinetic, power=power, centres=tuple(centres))


@dataclass(frozen=True)
class Body:
    """A body carried by the arm, in the UAV's body frame: its centre r(q), the Jacobians of its
    velocity relative to the UAV, r_dot = J q_dot and w_rel = G q_dot, the velocity products
    J_dot q_dot and G_dot q_dot, its mass and its inertia about its centre (R_i I_i R_i^T)."""

    r: sp.Matrix
    J: sp.Matrix
    J_dot_rates: sp.Matrix
    G: sp.Matrix
    G_dot_rates: sp.Matrix
    mass: sp.Expr
    inertia: sp.Matrix


def _rates_product(jacobian: sp.Matrix, q: sp.Matrix, q_dot: sp.Matrix) -> sp.Matrix:
    return (jacobian * q_dot).jacobian(q) * q_dot


def arm_bodies(model: LagrangianModel, links: sp.Matrix) -> list[Body]:
    """The three links, symbolic in q, q_dot, plant and links, with the end-effector's point mass
    fused into link 3, at whose end t = d_3 l_3 (its frame) it sits: mass m_3 + m, centre
    c' = (m_3 c_3 + m t) / (m_3 + m), and inertia about c' by the parallel-axis theorem,
    I_3 + m_3 P(c_3 - c') + m P(t - c'), P(r) = |r|^2 I - r r^T. (The first version added the
    parallel-axis term to link 3's yy and zz moments, right only for a link along x: Kane's plant
    then differed from Hamel's by up to 1.6 on arms whose last link points elsewhere.) One body
    fewer to differentiate; with massless links it is the paper's point mass."""
    s = model.symbols
    P = s.param
    L = lambda name: links[layout.LINKS.index(name)]  # noqa: E731
    q, q_dot = s.q, s.rates[6:9, 0]
    lengths = {n: P(n) for n in LENGTHS}
    arm = model.description
    bodies = []
    frames = link_frames(arm, q, lengths, s.p_b)
    for i, ((R_i, joint, axis), G) in enumerate(zip(frames, relative_rates(arm, q), strict=True), start=1):
        mass, c, own = L(f"m_{i}"), centre(links, i), tensor(links, i)
        if i == 3:
            total, tip = mass + P("m"), axis * lengths[arm.lengths[2]]
            fused = (mass * c + P("m") * tip) / total
            own = own + mass * parallel_axis(c - fused) + P("m") * parallel_axis(tip - fused)
            mass, c = total, fused
        r = joint + R_i * c
        J = r.jacobian(q)
        inertia = R_i * own * R_i.T
        bodies.append(Body(r, J, _rates_product(J, q, q_dot), G, _rates_product(G, q, q_dot), mass, inertia))
    return bodies
