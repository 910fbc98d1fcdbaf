"""The vehicle as URDF: the UAV body, the arm's three links and the end-effector, for other tools.

The chain is the one derive/links.py writes (docs/truth_plant.md): joint 1 about the body z axis
at p_b, joint 2 about link 1's y axis at its tip (l1 along z), joint 3 about link 2's y axis at
its tip (l2 along x), the end-effector a point mass fixed at l3 along link 3's x axis. Each link's
centre of mass sits at the fraction com of its length and its principal inertias are taken in
its own frame (Links.moments: uniform rods unless [plant.links] gives them). The UAV body has mass
M and inertia J_uav about its origin. URDF leaves the floating base to the reader (a free-flyer
joint in Pinocchio).
"""

from xml.sax.saxutils import quoteattr

import numpy as np

from aerialmanip_cg.scenario import Links, Scenario

ARM = ("link1", "link2", "link3")


def _vector(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def _inertial(mass: float, com, inertia: np.ndarray) -> str:
    i = np.asarray(inertia, dtype=float).tolist()  # Python floats: repr gives plain numbers
    return (
        f'<inertial><origin xyz="{_vector(com)}" rpy="0 0 0"/><mass value="{float(mass)!r}"/>'
        f'<inertia ixx="{i[0][0]!r}" ixy="{i[0][1]!r}" ixz="{i[0][2]!r}" iyy="{i[1][1]!r}" iyz="{i[1][2]!r}" '
        f'izz="{i[2][2]!r}"/></inertial>'
    )


def _joint(name: str, kind: str, parent: str, child: str, origin, axis=None) -> str:
    # A revolute joint's limits are the URDF's required fields only: the model has none.
    extra = (
        ""
        if axis is None
        else f'<axis xyz="{_vector(axis)}"/><limit effort="1e9" velocity="1e9" lower="-1e9" upper="1e9"/>'
    )
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_vector(origin)}" rpy="0 0 0"/>{extra}</joint>'
    )


def to_urdf(scenario: Scenario) -> str:
    """The scenario's true vehicle as a URDF document; links are massless (mass 0) without
    [plant.links], as in the paper's model."""
    p = scenario.plant
    links = scenario.links or Links(mass=np.zeros(3))
    moments = links.moments(p.l)
    axes = ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (1.0, 0.0, 0.0))  # each link lies along its axis
    parts = [
        f"<robot name={quoteattr(scenario.name)}>",
        '<link name="uav">' + _inertial(p.M, (0, 0, 0), p.J_uav) + "</link>",
    ]
    for k, name in enumerate(ARM):
        com = np.array(axes[k]) * links.com[k] * p.l[k]
        parts.append(f'<link name="{name}">' + _inertial(links.mass[k], com, np.diag(moments[k])) + "</link>")
    parts.append('<link name="end_effector">' + _inertial(p.m, (0, 0, 0), np.zeros((3, 3))) + "</link>")
    parts.append(_joint("joint1", "revolute", "uav", "link1", p.p_b, (0, 0, 1)))
    parts.append(_joint("joint2", "revolute", "link1", "link2", (0, 0, p.l[0]), (0, 1, 0)))
    parts.append(_joint("joint3", "revolute", "link2", "link3", (p.l[1], 0, 0), (0, 1, 0)))
    parts.append(_joint("end_effector_mount", "fixed", "link3", "end_effector", (p.l[2], 0, 0)))
    parts.append("</robot>")
    return "\n".join(parts) + "\n"
