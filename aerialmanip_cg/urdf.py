"""The vehicle as URDF: the UAV body, the arm's three links and the end-effector, for other tools.

The chain is the arm's description (arms/<arm>.toml, read from the compiled core; derive/links.py
writes the same frames): joint i turns about its axis a_i at the tip of link i-1 (p_b for joint 1),
link i reaches l_i along its direction d_i, and the end-effector is a point mass fixed at the tip of
link 3. Every joint's origin has no rotation, so each link's frame is its joint's. Each link's
centre of mass and inertia tensor are its own frame's (Links.centres and Links.tensors: uniform
rods on the link's line unless [plant.links] gives them). The UAV body has mass M
and inertia J_uav about its origin. URDF leaves the floating base to the reader (a free-flyer joint
in Pinocchio).
"""

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from aerialmanip_cg.core import ARMS
from aerialmanip_cg.scenario import Links, Scenario, ScenarioError

ARM = ("link1", "link2", "link3")


def _number(x) -> str:
    """A finite number as URDF text (a plain Python float's repr); an overflowed length, mass or
    inertia is refused rather than written as nan or inf, which URDF readers take or reject."""
    x = float(x)
    if not math.isfinite(x):
        raise ScenarioError(f"the vehicle's URDF would hold {x}: a length, mass or inertia of the scenario overflows")
    return repr(x)


def _vector(v) -> str:
    return " ".join(_number(x) for x in v)


def _inertial(mass: float, com, inertia: np.ndarray) -> str:
    i = [[_number(x) for x in row] for row in np.asarray(inertia, dtype=float)]
    return (
        f'<inertial><origin xyz="{_vector(com)}" rpy="0 0 0"/><mass value="{_number(mass)}"/>'
        f'<inertia ixx="{i[0][0]}" ixy="{i[0][1]}" ixz="{i[0][2]}" iyy="{i[1][1]}" iyz="{i[1][2]}" '
        f'izz="{i[2][2]}"/></inertial>'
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
    lengths, directions = scenario.link_lengths, np.array(scenario.link_directions)
    links = scenario.links or Links(mass=np.zeros(3))
    centres, tensors = links.centres(lengths, directions), links.tensors(lengths, directions)
    parts = [
        f"<robot name={quoteattr(scenario.name)}>",
        '<link name="uav">' + _inertial(p.M, (0, 0, 0), p.J_uav) + "</link>",
    ]
    for k, name in enumerate(ARM):
        parts.append(f'<link name="{name}">' + _inertial(links.mass[k], centres[k], tensors[k]) + "</link>")
    parts.append('<link name="end_effector">' + _inertial(p.m, (0, 0, 0), np.zeros((3, 3))) + "</link>")
    parents, origin = ("uav",) + ARM, p.p_b
    for k, name in enumerate(ARM):
        parts.append(_joint(f"joint{k + 1}", "revolute", parents[k], name, origin, ARMS[scenario.arm]["axes"][k]))
        origin = directions[k] * lengths[k]
    parts.append(_joint("end_effector_mount", "fixed", ARM[-1], "end_effector", origin))
    parts.append("</robot>")
    return "\n".join(parts) + "\n"
