"""The truth plant's link dynamics on arms drawn at random, against Pinocchio.

An arm is drawn whole: joint axes and link directions in any orientation (and, apart, signed
coordinate axes, which the derivation keeps exact), lengths, the base p_b, link masses, centres
anywhere near their links and full inertia tensors (principal moments meeting the triangle
inequality, in frames turned at random), the vehicle's M and a full J_uav.
benchmarks/bench_random_arms.py draws 1,000. Its URDF is written here from the arm's definition
(docs/reference.md: frame i is frame i-1 turned about a_i by q_i, joint i+1 sits at d_i l_i in
frame i, each link's centre and tensor in its frame), and Pinocchio's articulated-body algorithm
(its own parser, kinematics and dynamics) gives the accelerations at random states, inputs and
wind. Both of the toolkit's derivations, Kane's equations (the plant it runs) and Hamel's (its
check at build), must agree with it to 1e-9. Drawn with hypothesis: a failing arm is printed.

The first version fused the end-effector into link 3 with its parallel-axis term on the yy and zz
moments, right only for a link along x: Kane's plant then missed Pinocchio by 0.10 to 0.12 on the
arms of the tracker's table below (axes / directions), which are tested by name."""

import math

import numpy as np
import pinocchio as pin
import pytest
from test_pinocchio import _R, _omega

pytest.importorskip("casadi", reason="the codegen extra (the suite installs it)")
hypothesis = pytest.importorskip("hypothesis", reason="the test extra (the suite installs it)")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from derive import layout  # noqa: E402
from derive.arms import ArmDescription, ArmError, check_rank  # noqa: E402

E = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _urdf(arm: ArmDescription, plant: dict, links: dict) -> str:
    """The vehicle as URDF, from the arm's definition (module docstring), written here."""

    def v(a) -> str:
        return " ".join(repr(float(c)) for c in a)

    def inertial(mass, com, tensor) -> str:
        i = np.asarray(tensor, dtype=float).tolist()  # plain floats: a NumPy scalar's repr is not a number
        return (
            f'<inertial><origin xyz="{v(com)}" rpy="0 0 0"/><mass value="{float(mass)!r}"/>'
            f'<inertia ixx="{i[0][0]!r}" ixy="{i[0][1]!r}" ixz="{i[0][2]!r}" iyy="{i[1][1]!r}" iyz="{i[1][2]!r}" '
            f'izz="{i[2][2]!r}"/></inertial>'
        )

    J = plant["J_uav"]
    body = (
        f'<link name="body"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{plant["M"]!r}"/>'
        f'<inertia ixx="{J[0][0]!r}" ixy="{J[0][1]!r}" ixz="{J[0][2]!r}" iyy="{J[1][1]!r}" iyz="{J[1][2]!r}" '
        f'izz="{J[2][2]!r}"/></inertial></link>'
    )
    parts = [body]
    parent, origin = "body", plant["p_b"]
    for i in range(3):
        length = plant["l"][i]
        d = np.array(arm.directions[i])
        parts.append(f'<link name="link{i + 1}">{inertial(links["m"][i], links["c"][i], links["I"][i])}</link>')
        parts.append(
            f'<joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/><child link="link{i + 1}"/>'
            f'<origin xyz="{v(origin)}" rpy="0 0 0"/><axis xyz="{v(arm.axes[i])}"/>'
            '<limit effort="1e9" velocity="1e9" lower="-1e9" upper="1e9"/></joint>'
        )
        parent, origin = f"link{i + 1}", d * length
    parts.append(f'<link name="end_effector">{inertial(plant["m"], (0, 0, 0), np.zeros((3, 3)))}</link>')
    parts.append(
        f'<joint name="end_effector_mount" type="fixed"><parent link="link3"/><child link="end_effector"/>'
        f'<origin xyz="{v(origin)}" rpy="0 0 0"/></joint>'
    )
    return '<?xml version="1.0"?><robot name="random">' + "".join(parts) + "</robot>"


def _pinocchio(model, tip, x, u, w, g, air=None, drag=None, centres=None):
    """(p_ddot, theta_ddot, q_ddot) from ABA with a free-flyer base; d_e at the end-effector, and
    at each link's centre (centres: in its joint's frame) the air's drag -c |v_r| v_r, v_r the
    centre's velocity from Pinocchio's own kinematics less the air's (inertial); none by default."""
    air = np.zeros(3) if air is None else air
    drag = np.zeros(3) if drag is None else drag
    centres = np.zeros((3, 3)) if centres is None else centres
    p, theta, q = x[0:3], x[3:6], x[6:9]
    p_dot, theta_dot, q_dot = x[9:12], x[12:15], x[15:18]
    data = model.createData()
    R = _R(theta)
    v_body, omega = R.T @ p_dot, _omega(theta) @ theta_dot
    q_pin = np.concatenate([p, pin.Quaternion(R).coeffs(), q])
    v_pin = np.concatenate([v_body, omega, q_dot])
    tau = np.concatenate([np.array([0, 0, u[3]]) + R.T @ w[0:3], u[4:7] + w[6:9], u[0:3]])
    pin.forwardKinematics(model, data, q_pin, v_pin)
    joint3 = model.getJointId("joint3")
    f_local = data.oMi[joint3].rotation.T @ w[3:6]
    forces = {joint3: pin.Force(f_local, np.cross(tip, f_local))}
    for i in range(3):
        k = model.getJointId(f"joint{i + 1}")
        v = data.v[k]  # the link's spatial velocity, its own frame
        v_r = v.linear + np.cross(v.angular, centres[i]) - data.oMi[k].rotation.T @ air
        f = -drag[i] * np.linalg.norm(v_r) * v_r
        forces[k] = forces.get(k, pin.Force.Zero()) + pin.Force(f, np.cross(centres[i], f))
    fext = pin.StdVec_Force()
    for k in range(model.njoints):
        fext.append(forces.get(k, pin.Force.Zero()))
    a = pin.aba(model, data, q_pin, v_pin, tau, fext)
    p_ddot = R @ (a[0:3] + np.cross(omega, v_body))
    h = 1e-30
    omega_dot_of_rates = (_omega(theta + 1j * h * theta_dot) @ theta_dot).imag / h
    theta_ddot = np.linalg.solve(_omega(theta), a[3:6] - omega_dot_of_rates)
    return np.concatenate([p_ddot, theta_ddot, a[6:9]])


def _vectors(plant: dict, links: dict) -> tuple[np.ndarray, np.ndarray]:
    """The plant and links vectors in derive/layout.py's order."""
    J = plant["J_uav"]
    values = {
        "M": plant["M"], "J_xx": J[0][0], "J_xy": J[0][1], "J_xz": J[0][2], "J_yy": J[1][1], "J_yz": J[1][2],
        "J_zz": J[2][2], "m": plant["m"], "p_b_x": plant["p_b"][0], "p_b_y": plant["p_b"][1],
        "p_b_z": plant["p_b"][2], "l1": plant["l"][0], "l2": plant["l"][1], "l3": plant["l"][2], "g": plant["g"],
    }  # fmt: skip
    for i in range(3):
        values[f"m_{i + 1}"] = links["m"][i]
        for k, a in enumerate("xyz"):
            values[f"c_{i + 1}_{a}"] = links["c"][i][k]
        for e in layout.INERTIA:
            values[f"I_{i + 1}_{e}"] = links["I"][i]["xyz".index(e[0])]["xyz".index(e[1])]
    return np.array([values[n] for n in layout.PLANT]), np.array([values[n] for n in layout.LINKS])


def check_arm(arm: ArmDescription, plant: dict, links: dict, rng: np.random.Generator, states: int = 6) -> float:
    """The largest difference, relative to Pinocchio's accelerations, of Kane's and Hamel's plants,
    at random states, inputs and winds, with the air's drag on every link."""
    from derive.dynamics import derive_model
    from derive.links import arm_bodies, body_energy
    from derive.plant import hamel_plant, kane_plant, link_drag

    model = derive_model(arm, check_points=4)
    energy = body_energy(model)
    drag = link_drag(model, energy)
    kane = kane_plant(model, energy.links, arm_bodies(model, energy.links), drag)
    hamel = hamel_plant(model, energy, drag)
    urdf = pin.buildModelFromXML(_urdf(arm, plant, links), pin.JointModelFreeFlyer())
    urdf.gravity.linear = np.array([0.0, 0.0, -plant["g"]])
    # Pinocchio drops an inertial it cannot parse with a printed line only: it must hold every mass.
    total = plant["M"] + plant["m"] + sum(links["m"])
    assert sum(urdf.inertias[k].mass for k in range(urdf.njoints)) == pytest.approx(total, rel=1e-12)
    tip = np.array(arm.directions[2]) * plant["l"][2]
    p, k = _vectors(plant, links)
    worst = 0.0
    for _ in range(states):
        x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.6, 0.6, 3), rng.uniform(-math.pi, math.pi, 3),
                            rng.uniform(-1, 1, 9)])  # fmt: skip
        u = np.concatenate([rng.uniform(-0.5, 0.5, 3), [rng.uniform(5, 15)], rng.uniform(-0.2, 0.2, 3)])
        w = rng.uniform(-0.5, 0.5, 9)
        air, c = rng.uniform(-8, 8, 3), rng.uniform(0.0, 0.5, 3)
        expected = _pinocchio(urdf, tip, x, u, w, plant["g"], air, c, np.asarray(links["c"], dtype=float))
        still = _pinocchio(urdf, tip, x, u, w, plant["g"])
        assert np.abs(expected - still).max() > 1e-3 * np.abs(expected).max()  # the drag matters
        for plant_rhs in (kane, hamel):
            x_dot = np.asarray(plant_rhs(x, u, w, p, k, air, c)).ravel()
            worst = max(worst, np.abs(x_dot[9:18] - expected).max() / np.abs(expected).max())
    return worst


def _unit(rng: np.random.Generator, general: bool) -> tuple[float, float, float]:
    """A unit vector in any orientation, or a signed coordinate axis."""
    if not general:
        v = np.zeros(3)
        v[rng.integers(3)] = rng.choice([-1.0, 1.0])
        return tuple(float(c) for c in v)
    v = rng.standard_normal(3)
    return tuple(float(c) for c in v / np.linalg.norm(v))


def _moments(rng: np.random.Generator) -> list[float]:
    """Principal moments of a rigid body: positive, each at most the sum of the other two."""
    a, b = rng.uniform(1e-5, 1e-3, 2)
    return [float(a), float(b), float(rng.uniform(abs(a - b), a + b))]


def _tensor(rng: np.random.Generator) -> list[list[float]]:
    """A rigid body's inertia tensor: principal moments (_moments) in a frame turned at random."""
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return (Q @ np.diag(_moments(rng)) @ Q.T).tolist()


def draw(seed: int, general: bool = True) -> tuple[ArmDescription, dict, dict]:
    """An arm of full rank, a vehicle and its links, all drawn from the seed: the axes and
    directions in any orientation, or signed coordinate axes."""
    rng = np.random.default_rng(seed)
    while True:
        arm = ArmDescription(
            f"random{seed}", "", tuple(_unit(rng, general) for _ in range(3)),
            tuple(_unit(rng, general) for _ in range(3)), ("l1", "l2", "l3"), (0.0, 0.0, 0.0),
        )  # fmt: skip
        try:
            check_rank(arm, "drawn")
            break
        except ArmError:
            continue
    J = np.diag(_moments(rng))
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    plant = {
        "M": float(rng.uniform(0.5, 3.0)), "J_uav": (Q @ J @ Q.T * 10).tolist(), "m": float(rng.uniform(0.02, 0.3)),
        "p_b": rng.uniform(-0.2, 0.2, 3).tolist(), "l": rng.uniform(0.05, 0.5, 3).tolist(), "g": 9.81,
    }  # fmt: skip
    # Each centre anywhere near its link (in its frame, from its proximal joint), each inertia a
    # full tensor.
    lengths = np.array(plant["l"])
    directions = np.array(arm.directions)
    centres = directions * rng.uniform(0.0, 1.0, (3, 1)) * lengths[:, None] + rng.uniform(-0.05, 0.05, (3, 3))
    links = {"m": rng.uniform(0.005, 0.2, 3).tolist(), "c": centres.tolist(), "I": [_tensor(rng) for _ in range(3)]}
    return arm, plant, links


@settings(max_examples=2, deadline=None, derandomize=True, print_blob=True)
@given(seed=st.integers(min_value=0, max_value=2**32 - 1), general=st.booleans())
def test_the_link_plant_of_an_arm_drawn_at_random_is_pinocchios(seed, general):
    arm, plant, links = draw(seed, general)
    worst = check_arm(arm, plant, links, np.random.default_rng(seed))
    assert worst < 1e-9, f"arm {arm}, plant {plant}, links {links}: {worst:.3g} from Pinocchio"


# The tracker's table of arms whose joints 2 and 3 do not turn about y (axes / directions): Kane's
# plant was off by 0.10 to 0.12 from Pinocchio on these two (benchmarks/bench_random_arms.py flies
# the table's other two, z y y / z z z and z x x / z y z, off from Hamel's by up to 1.59).
NAMED = [("zxx", "zyy"), ("zxx", "zzz")]


@pytest.mark.parametrize(("axes", "directions"), NAMED)
def test_the_arms_whose_joints_2_and_3_do_not_turn_about_y(axes, directions):
    arm = ArmDescription(
        "named", "", tuple(E[a] for a in axes), tuple(E[a] for a in directions), ("l1", "l2", "l3"), (0, -0.5, 2.0)
    )
    _, plant, links = draw(7, general=False)
    assert check_arm(arm, plant, links, np.random.default_rng(1), states=4) < 1e-9
