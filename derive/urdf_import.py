"""An arm description from URDF: a chain of three revolute joints, read with yourdfpy.

    python -m derive.urdf_import ROBOT.urdf NAME [--base LINK] [--tip LINK]

prints arms/NAME.toml (derive/arms.py) and, as comments, the plant values the chain fixes: p_b and
the link lengths l. The chain runs from the base link (the URDF's root unless --base says) to the
tip link (the only leaf below the third revolute joint unless --tip says), through fixed joints
too. Only geometry is read: masses and inertias belong to a scenario's [plant] and [plant.links].

The description's frames are the URDF's frames at q = 0 rotated back to the base's orientation
(derive/arms.py needs frame i = frame i-1 rotated about a_i by q_i, the identity at q = 0), so a
joint origin's rpy is folded into the axes and directions: at q = 0 each joint's axis and each
link's direction are the URDF's, expressed in the base frame.
"""

import argparse
import io
import logging
import math
import sys
from pathlib import Path

import numpy as np
import yourdfpy
from lxml import etree

from derive.arms import LENGTHS, ArmDescription, ArmError, check_rank

REVOLUTE = ("revolute", "continuous")


def _where(path, element) -> str:
    return f"{path}: <{element.tag}> at line {element.sourceline}"


def _numbers(path, element, attribute: str, count: int, default: str | None = None) -> list[float]:
    """An attribute of `count` finite numbers (its default when it is absent and has one)."""
    text = element.get(attribute, default)
    if text is None:
        raise ArmError(f"{_where(path, element)} needs the attribute {attribute}")
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ArmError(f"{_where(path, element)}: {attribute}={text!r:.60} must be {count} finite numbers")
    return values


def read(path: Path) -> yourdfpy.URDF:
    """The URDF at path, read strictly: well-formed XML (entities neither expanded nor fetched),
    <robot> at its root, every joint between links it defines, every number finite, every
    revolute axis non-zero and every <inertial> whole. Elements of other namespaces (a
    simulator's <drake:...> or <gazebo> extensions), declared or not, are left out. ArmError
    names the element and its line; the parsers' own log lines are not shown."""
    parser = etree.XMLParser(
        recover=True, resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False, remove_comments=True
    )
    try:
        root = etree.parse(str(path), parser).getroot()
    except (etree.XMLSyntaxError, OSError) as exc:
        raise ArmError(f"{path}: not well-formed XML ({exc})") from None
    # recover=True only so that an undeclared namespace prefix is not fatal; any other error is.
    errors = [e for e in parser.error_log if e.domain_name != "NAMESPACE"]
    if errors:
        raise ArmError(f"{path}: not well-formed XML: {errors[0].message} (line {errors[0].line})")
    if root is None or root.tag != "robot":
        raise ArmError(f"{path}: the root element must be <robot>, got <{getattr(root, 'tag', None)}>")
    for element in list(root.iter()):
        if not isinstance(element.tag, str) or ":" in element.tag or element.tag.startswith("{"):
            element.getparent().remove(element)
    _check(path, root)
    logger = logging.getLogger("yourdfpy")
    level, logger.level = logger.level, logging.CRITICAL
    try:
        return yourdfpy.URDF.load(io.BytesIO(etree.tostring(root)), load_meshes=False, build_scene_graph=False)
    except Exception as exc:  # noqa: BLE001 - yourdfpy raises what its own checks raise
        raise ArmError(f"{path}: not a URDF yourdfpy can read ({type(exc).__name__}: {exc})") from None
    finally:
        logger.level = level


def _check(path, root) -> None:
    """What read() promises of the tree, element by element."""
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name or name in links:
            raise ArmError(f"{_where(path, link)}: a link needs a name of its own, got {name!r}")
        links[name] = link
        for inertial in link.findall("inertial"):
            mass, inertia = inertial.find("mass"), inertial.find("inertia")
            if mass is None or inertia is None:
                raise ArmError(f"{_where(path, inertial)} of link '{name}' needs both <mass> and <inertia>")
            _numbers(path, mass, "value", 1)
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                _numbers(path, inertia, key, 1)
            for origin in inertial.findall("origin"):
                _numbers(path, origin, "xyz", 3, "0 0 0"), _numbers(path, origin, "rpy", 3, "0 0 0")
    if not links:
        raise ArmError(f"{path}: defines no <link>")
    for joint in root.findall("joint"):
        for end in ("parent", "child"):
            element = joint.find(end)
            if element is None or element.get("link") not in links:
                named = None if element is None else element.get("link")
                raise ArmError(f"{_where(path, joint)} '{joint.get('name')}': its {end} link {named!r} is not defined")
        for origin in joint.findall("origin"):
            _numbers(path, origin, "xyz", 3, "0 0 0"), _numbers(path, origin, "rpy", 3, "0 0 0")
        for axis in joint.findall("axis"):
            if not any(_numbers(path, axis, "xyz", 3, "1 0 0")):
                raise ArmError(f"{_where(path, axis)} of joint '{joint.get('name')}': the axis is zero")


def _chain(urdf: yourdfpy.URDF, base: str, tip: str | None) -> list:
    """The joints from base down to tip, in order."""
    children: dict[str, list] = {}
    for joint in urdf.robot.joints:
        children.setdefault(joint.parent, []).append(joint)
    path, link = [], base
    while True:
        below = children.get(link, [])
        if tip is not None and link == tip:
            break
        if not below:
            break
        if len(below) > 1:
            names = sorted(j.child for j in below)
            raise ArmError(f"link '{link}' has several children {names}: name the tip with --tip")
        path.append(below[0])
        link = below[0].child
    if tip is not None and link != tip:
        raise ArmError(f"no chain from '{base}' to '{tip}'")
    return path


def _origin(joint) -> np.ndarray:
    return np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)


def _clean(v: np.ndarray) -> list[float]:
    """Entries rounded to 12 digits, so that a coordinate axis reads as one."""
    return [float(round(c, 12)) + 0.0 for c in v]


def import_arm(path: Path, name: str, base: str | None = None, tip: str | None = None, tip_offset=None):
    """(ArmDescription, p_b, lengths) of the URDF's 3-revolute chain; ArmError says what does not
    fit. The end-effector is the tip link's origin, or the point tip_offset (m) in its frame."""
    urdf = read(path)
    if not urdf.robot.joints:
        raise ArmError(f"{path}: has no joints; an arm is a chain of three revolute joints")
    if base is None:
        roots = sorted({j.parent for j in urdf.robot.joints} - {j.child for j in urdf.robot.joints})
        if len(roots) != 1:
            raise ArmError(f"{path}: the joints have {len(roots)} root links {roots}: name the base with --base")
        base = roots[0]
    joints = _chain(urdf, base, tip)
    revolute = [j for j in joints if j.type in REVOLUTE]
    others = [j for j in joints if j.type not in REVOLUTE + ("fixed",)]
    if others or len(revolute) != 3:
        kinds = [f"{j.name} ({j.type})" for j in joints]
        raise ArmError(f"{path}: needs three revolute joints and fixed ones from '{base}', got {kinds}")
    if joints[-1].type in REVOLUTE and tip_offset is None:
        raise ArmError(
            f"{path}: the tip link '{joints[-1].child}' is joint 3's own, so link 3 has no length: put the "
            "end-effector in its frame with a tip offset, or end the chain at a link after a fixed joint"
        )
    T = np.eye(4)
    positions, axes = [], []
    for joint in joints:
        T = T @ _origin(joint)
        if joint.type in REVOLUTE:
            axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            axes.append(T[:3, :3] @ (axis / np.linalg.norm(axis)))
            positions.append(T[:3, 3].copy())
    offset = np.zeros(3) if tip_offset is None else np.asarray(tip_offset, dtype=float)
    if offset.shape != (3,) or not np.isfinite(offset).all():
        raise ArmError(f"{path}: the tip offset must be 3 finite numbers (m), got {tip_offset!r}")
    positions.append(T[:3, 3] + T[:3, :3] @ offset)
    links = np.diff(np.array(positions), axis=0)
    lengths = np.linalg.norm(links, axis=1)
    if np.any(lengths < 1e-9):
        raise ArmError(f"{path}: a link of zero length between joints: {lengths.tolist()}")
    description = ArmDescription(
        name=name,
        description=f"Imported from {Path(path).name}",
        axes=tuple(tuple(_clean(a)) for a in axes),
        directions=tuple(tuple(_clean(v / n)) for v, n in zip(links, lengths, strict=True)),
        lengths=LENGTHS,
        seed=(0.0, 0.0, 0.0),
    )
    check_rank(description, str(path))
    return description, positions[0], lengths


def _root(urdf: yourdfpy.URDF, path) -> str:
    roots = sorted({j.parent for j in urdf.robot.joints} - {j.child for j in urdf.robot.joints})
    if len(roots) != 1:
        raise ArmError(f"{path}: the joints have {len(roots)} root links {roots}: name the base with --base")
    return roots[0]


def _poses(urdf: yourdfpy.URDF, base: str) -> dict[str, np.ndarray]:
    """Every link's frame below base, in base's frame, with every joint at its zero."""
    below: dict[str, list] = {}
    for joint in urdf.robot.joints:
        below.setdefault(joint.parent, []).append(joint)
    poses, todo = {base: np.eye(4)}, [base]
    while todo:
        link = todo.pop()
        for joint in below.get(link, []):
            poses[joint.child] = poses[link] @ _origin(joint)
            todo.append(joint.child)
    return poses


def _descendants(urdf: yourdfpy.URDF, link: str) -> set[str]:
    """link and every link below it."""
    below: dict[str, list[str]] = {}
    for joint in urdf.robot.joints:
        below.setdefault(joint.parent, []).append(joint.child)
    out, todo = set(), [link]
    while todo:
        name = todo.pop()
        out.add(name)
        todo += below.get(name, [])
    return out


def _lumped(urdf: yourdfpy.URDF, poses: dict, names: set[str]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre (base frame) and inertia about that centre (base frame) of these links as one
    rigid body at the joints' zeros."""
    masses, centres, inertias = [], [], []
    for link in urdf.robot.links:
        if link.name not in names or link.inertial is None or not link.inertial.mass:
            continue
        origin = link.inertial.origin if link.inertial.origin is not None else np.eye(4)
        T = poses[link.name] @ origin
        masses.append(float(link.inertial.mass))
        centres.append(T[:3, 3])
        inertias.append(T[:3, :3] @ np.asarray(link.inertial.inertia, dtype=float) @ T[:3, :3].T)
    total = sum(masses)
    if not total:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    centre = sum(m * c for m, c in zip(masses, centres, strict=True)) / total
    inertia = sum(
        own + m * (np.dot(c - centre, c - centre) * np.eye(3) - np.outer(c - centre, c - centre))
        for m, c, own in zip(masses, centres, inertias, strict=True)
    )
    return total, centre, inertia


def _link_inertials(urdf, poses, groups, joints_at) -> dict | None:
    """[plant.links] of the three links' rigid groups, each link with what is fixed to it: its
    mass, its centre from its proximal joint and its inertia tensor about that centre, both in the
    link's frame (the base's orientation at the joints' zeros); None when they carry no mass."""
    mass, com, inertia = [], [], []
    for names, joint_at in zip(groups, joints_at, strict=True):
        m, centre, tensor = _lumped(urdf, poses, names)
        mass.append(m)
        com.append((centre - joint_at).tolist() if m else [0.0, 0.0, 0.0])
        inertia.append(tensor.tolist())
    return {"mass": mass, "com": com, "inertia": inertia} if any(mass) else None


def link_inertials(path: Path, base: str | None = None, tip: str | None = None) -> dict | None:
    """[plant.links] from the URDF (described)."""
    return described(path, Path(path).stem, base, tip)[1]["links"]


def described(path: Path, name: str, base: str | None = None, tip: str | None = None, tip_offset=None):
    """(ArmDescription, what the file describes of the plant): p_b and l (m), "links", the three
    links' inertials as [plant.links] takes them, or None, and, where the vehicle body carries mass,
    its M and J_uav (kg, kg m^2), and, where the end-effector's links do, m. The vehicle body is
    the base link and every link outside the
    arm, rigid at their joints' zeros (rotors, legs, sensors); p is its centre of mass, so p_b is
    measured from it. Link i is its joint's child with the links fixed to it. What the truth plant
    cannot take yet (an end-effector that is not a point mass at the tip) is refused in
    "links_refused" (a scenario then gives [plant.links])."""
    description, p_b, lengths = import_arm(path, name, base, tip, tip_offset)
    urdf = read(path)
    base = base or _root(urdf, path)
    joints = _chain(urdf, base, tip)
    poses = _poses(urdf, base)
    revolute = [j for j in joints if j.type in REVOLUTE]
    # The end-effector's links: the tip and below it, or only below it where the tip is link 3.
    tip_links = _descendants(urdf, joints[-1].child) - ({joints[-1].child} if tip_offset is not None else set())
    later = [_descendants(urdf, j.child) for j in revolute[1:]] + [tip_links]
    groups = [_descendants(urdf, j.child) - rest for j, rest in zip(revolute, later, strict=True)]
    joints_at = [(poses[j.parent] @ _origin(j))[:3, 3] for j in revolute]
    M, centre, J = _lumped(urdf, poses, set(poses) - _descendants(urdf, revolute[0].child))
    plant = {"p_b": [float(v) for v in np.asarray(p_b) - centre], "l": [float(v) for v in lengths]}
    if M:
        plant |= {"M": M, "J_uav": J.tolist()}
    try:
        m_tip, centre_tip, inertia_tip = _lumped(urdf, poses, tip_links)
        if m_tip:
            # The end-effector is the point mass m at the tip: so it is when its links' centre is
            # there and their inertia about it nil (the toolkit's own export).
            at = (poses[joints[-1].child] @ np.append(tip_offset if tip_offset is not None else np.zeros(3), 1))[:3]
            if np.linalg.norm(centre_tip - at) > 1e-9 * lengths[2] or np.abs(inertia_tip).max() > 1e-12:
                raise ArmError(
                    f"{path}: the end-effector's links ({', '.join(sorted(tip_links))}) carry {m_tip:.4g} kg off the "
                    "tip or with an inertia of their own, which the truth plant does not take yet (its end-effector "
                    "is the point mass m at the tip): give [plant.links] in the scenario"
                )
            plant["m"] = m_tip
        return description, plant | {"links": _link_inertials(urdf, poses, groups, joints_at)}
    except ArmError as exc:
        return description, plant | {"links": None, "links_refused": str(exc)}


def arm_toml(description: ArmDescription, p_b: np.ndarray, lengths: np.ndarray) -> str:
    """The text of arms/<name>.toml, with the plant values as comments."""
    lines = [
        f"# {description.description}, by python -m derive.urdf_import.",
        "# The chain fixes these [plant] values (m):",
        f"#   p_b = {_clean(p_b)}",
        f"#   l = {_clean(lengths)}",
        f'description = "{description.description}"',
        f"seed = {list(description.seed)}          # rad: pick the pose inverse kinematics starts from",
    ]
    for axis, direction, length in zip(description.axes, description.directions, description.lengths, strict=True):
        lines += ["", "[[joints]]", f"axis = {list(axis)}", f"direction = {list(direction)}", f'length = "{length}"']
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("urdf", type=Path)
    parser.add_argument("name", help="the arm's name: arms/NAME.toml")
    parser.add_argument("--base", help="the link the arm is mounted on (default: the URDF's root)")
    parser.add_argument("--tip", help="the end-effector's link (default: the chain's leaf)")
    args = parser.parse_args(argv)
    try:
        description, p_b, lengths = import_arm(args.urdf, args.name, args.base, args.tip)
    except ArmError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(arm_toml(description, p_b, lengths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
