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
            moments = {k: _numbers(path, inertia, k, 1)[0] for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
            _rigid(path, inertial, name, _numbers(path, mass, "value", 1)[0], moments)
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
        for limit in joint.findall("limit") if joint.get("type") == "revolute" else ():
            lower, upper = (_numbers(path, limit, key, 1, "0")[0] for key in ("lower", "upper"))
            if lower > upper:
                raise ArmError(
                    f"{_where(path, limit)} of joint '{joint.get('name')}': lower = {lower:g} rad lies above "
                    f"upper = {upper:g} rad"
                )


def _rigid(path, inertial, link: str, mass: float, i: dict[str, float]) -> None:
    """A link's inertial is a rigid body's: a non-negative mass, and an inertia tensor whose
    principal moments are non-negative, each at most the sum of the other two."""
    where = f"{_where(path, inertial)} of link '{link}'"
    if mass < 0:
        raise ArmError(f"{where}: a negative mass, {mass:g} kg")
    tensor = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]])
    a, b, c = np.linalg.eigvalsh(tensor)
    tol = 1e-12 * max(abs(a), abs(c), 1e-300)
    if a < -tol or a + b < c - tol:
        raise ArmError(
            f"{where}: not a rigid body's inertia (principal moments {a:.6g}, {b:.6g}, {c:.6g} kg m^2: each must be "
            "non-negative and at most the sum of the other two)"
        )


def _origin(joint) -> np.ndarray:
    return np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)


def _clean(v: np.ndarray) -> list[float]:
    """Entries rounded to 12 digits, so that a coordinate axis reads as one."""
    return [float(round(c, 12)) + 0.0 for c in v]


def _root(urdf: yourdfpy.URDF, path) -> str:
    roots = sorted({j.parent for j in urdf.robot.joints} - {j.child for j in urdf.robot.joints})
    if len(roots) != 1:
        raise ArmError(f"{path}: the joints have {len(roots)} root links {roots}: name the base with --base")
    return roots[0]


def _chain(urdf: yourdfpy.URDF, path, base: str, tip: str | None) -> list:
    """The joints from base down to tip, in order. Without a tip: the only leaf below base whose
    path holds at least three revolute joints (a rotor's holds one)."""
    links = {link.name for link in urdf.robot.links}
    for role, name in (("base", base), ("tip", tip)):
        if name is not None and name not in links:
            raise ArmError(f"{path}: no link '{name}' to be the {role} (its links: {', '.join(sorted(links))})")
    above = {j.child: j for j in urdf.robot.joints}

    def joints_to(link: str) -> list | None:
        out = []
        while link != base:
            if link not in above:
                return None
            out.append(above[link])
            link = above[link].parent
        return out[::-1]

    if tip is None:
        parents = {j.parent for j in urdf.robot.joints}
        leaves = [name for name in links - parents if name != base]
        found = {}
        for leaf in sorted(leaves):
            joints = joints_to(leaf)
            if joints is not None and sum(j.type in REVOLUTE for j in joints) >= 3:
                found[leaf] = joints
        if len(found) != 1:
            which = f"leaves {sorted(found)} each end" if found else "no leaf ends"
            raise ArmError(f"{path}: {which} a chain of three revolute joints from '{base}': name the tip")
        return next(iter(found.values()))
    joints = joints_to(tip)
    if joints is None:
        raise ArmError(f"{path}: no chain from '{base}' to '{tip}'")
    return joints


def _roles(path, joints: list, active, hold) -> tuple[list, dict[str, float]]:
    """The three joints the controller drives, in chain order, and the angle (rad) of each other
    revolute joint, held: every revolute joint between base and tip is one or the other."""
    revolute = [j for j in joints if j.type in REVOLUTE]
    moving = [j for j in joints if j.type not in REVOLUTE + ("fixed",)]
    if moving:
        kinds = ", ".join(f"'{j.name}' ({j.type})" for j in moving)
        raise ArmError(
            f"{path}: the chain holds {kinds}: the arm's joints are revolute (the model's coordinates are angles); "
            "end the chain before it"
        )
    hold = {str(k): float(v) for k, v in (hold or {}).items()}
    names = [j.name for j in revolute]
    for name, angle in hold.items():
        if name not in names:
            raise ArmError(f"{path}: held joint '{name}' is not a revolute joint of the chain {names}")
        if not math.isfinite(angle):
            raise ArmError(f"{path}: held joint '{name}' needs a finite angle (rad), got {angle}")
        limits = joint_limits(next(j for j in revolute if j.name == name))
        if limits is not None and not limits[0] <= angle <= limits[1]:
            raise ArmError(
                f"{path}: held joint '{name}' at {angle:g} rad lies outside the file's limits "
                f"[{limits[0]:g}, {limits[1]:g}] rad"
            )
    if active is None:
        active = [n for n in names if n not in hold]
    active = list(active)
    unknown = [n for n in active if n not in names]
    if unknown:
        raise ArmError(f"{path}: active joint '{unknown[0]}' is not a revolute joint of the chain {names}")
    if len(active) != 3 or len(set(active)) != 3:
        raise ArmError(
            f"{path}: the chain from base to tip has {len(names)} revolute joints {names}: name the three the "
            "controller drives (active) and hold every other one at an angle (hold)"
        )
    if active != [n for n in names if n in active]:
        raise ArmError(f"{path}: the active joints must be in chain order, {[n for n in names if n in active]}")
    both = [n for n in active if n in hold]
    left = [n for n in names if n not in active and n not in hold]
    if both or left:
        what = f"'{both[0]}' is both active and held" if both else f"joint '{left[0]}' is neither active nor held"
        raise ArmError(f"{path}: {what}: each revolute joint between base and tip is one or the other")
    by_name = {j.name: j for j in revolute}
    return [by_name[n] for n in active], hold


def joint_limits(joint) -> tuple[float, float] | None:
    """The joint's limits (rad) as its file gives them: None for a continuous joint or a revolute
    one whose <limit> gives no range."""
    limit = joint.limit
    if joint.type == "continuous" or limit is None or limit.lower is None or limit.upper is None:
        return None
    lower, upper = float(limit.lower), float(limit.upper)
    return (lower, upper) if lower < upper else None


def _axis(joint) -> np.ndarray:
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    return axis / np.linalg.norm(axis)


def _motion(joint, angles: dict[str, float]) -> np.ndarray:
    """The joint's transform, parent to child, at its angle (0 unless angles gives it)."""
    T = _origin(joint)
    angle = angles.get(joint.name, 0.0)
    if angle:
        a = _axis(joint)
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        R = np.eye(4)
        R[:3, :3] = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
        T = T @ R
    return T


def _poses(urdf: yourdfpy.URDF, base: str, angles: dict[str, float]) -> dict[str, np.ndarray]:
    """Every link's frame below base, in base's frame, each joint at its angle (held) or zero."""
    below: dict[str, list] = {}
    for joint in urdf.robot.joints:
        below.setdefault(joint.parent, []).append(joint)
    poses, todo = {base: np.eye(4)}, [base]
    while todo:
        link = todo.pop()
        for joint in below.get(link, []):
            poses[joint.child] = poses[link] @ _motion(joint, angles)
            todo.append(joint.child)
    return poses


def import_arm(
    path: Path, name: str, base: str | None = None, tip: str | None = None, tip_offset=None, active=None, hold=None
):
    """(ArmDescription, p_b, lengths) of the URDF's chain from base to tip, its three active
    joints at their zeros and every other one at its held angle; ArmError says what does not fit.
    The end-effector is the tip link's origin, or the point tip_offset (m) in its frame."""
    return _import_arm(read(path), path, name, base, tip, tip_offset, active, hold)


def _import_arm(urdf: yourdfpy.URDF, path, name, base, tip, tip_offset, active, hold):
    """import_arm of the file as read()."""
    if not urdf.robot.joints:
        raise ArmError(f"{path}: has no joints; an arm is a chain of three revolute joints")
    base = base or _root(urdf, path)
    joints = _chain(urdf, path, base, tip)
    moving, held = _roles(path, joints, active, hold)
    if joints[-1] is moving[-1] and tip_offset is None:
        raise ArmError(
            f"{path}: the tip link '{joints[-1].child}' is joint 3's own, so link 3 has no length: put the "
            "end-effector in its frame with a tip offset, or end the chain at a link after a fixed joint"
        )
    poses = _poses(urdf, base, held)
    positions, axes = [], []
    for joint in moving:
        T = poses[joint.parent] @ _origin(joint)
        axes.append(T[:3, :3] @ _axis(joint))
        positions.append(T[:3, 3].copy())
    offset = np.zeros(3) if tip_offset is None else np.asarray(tip_offset, dtype=float)
    if offset.shape != (3,) or not np.isfinite(offset).all():
        raise ArmError(f"{path}: the tip offset must be 3 finite numbers (m), got {tip_offset!r}")
    T = poses[joints[-1].child]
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


def link_inertials(path: Path, **chain) -> dict | None:
    """[plant.links] from the URDF (described)."""
    return described(path, Path(path).stem, **chain)[1]["links"]


def described(path: Path, name: str, base=None, tip=None, tip_offset=None, active=None, hold=None):
    """(ArmDescription, what the file describes of the plant): p_b and l (m), "links", the three
    links' inertials as [plant.links] takes them (or None), and where they carry mass, the vehicle
    body's M and J_uav (kg, kg m^2) and the end-effector's m; "joints", each active joint's name
    and limits (rad, joint_limits: q_i is its angle). The chain runs from base to tip
    (import_arm), the held joints at their angles and every joint off the chain at its zero.

    The vehicle body is the base link and every link outside the arm, lumped rigidly (rotors,
    legs, sensors): p is its centre of mass, so p_b is measured from it, and the body frame has
    the base link's orientation. Link i is active joint i's child with everything that rides on it
    up to the next active joint (held joints and links fixed to it, side branches); link 3 carries
    everything below joint 3 (a gripper, its fingers at their zeros). The end-effector's own link,
    where it is a point mass at the tip (the toolkit's export writes it so), is m instead."""
    urdf = read(path)
    description, p_b, lengths = _import_arm(urdf, path, name, base, tip, tip_offset, active, hold)
    base = base or _root(urdf, path)
    joints = _chain(urdf, path, base, tip)
    moving, held = _roles(path, joints, active, hold)
    poses = _poses(urdf, base, held)
    below = [_descendants(urdf, j.child) for j in moving]
    groups = [below[0] - below[1], below[1] - below[2], below[2]]
    joints_at = [(poses[j.parent] @ _origin(j))[:3, 3] for j in moving]
    M, centre, J = _lumped(urdf, poses, set(poses) - below[0])
    plant = {"p_b": [float(v) for v in np.asarray(p_b) - centre], "l": [float(v) for v in lengths]}
    if M:
        plant |= {"M": M, "J_uav": J.tolist()}
    tip_link = joints[-1].child
    if tip_link != moving[-1].child:
        m_tip, centre_tip, inertia_tip = _lumped(urdf, poses, _descendants(urdf, tip_link))
        at = (poses[tip_link] @ np.append(tip_offset if tip_offset is not None else np.zeros(3), 1))[:3]
        point = np.linalg.norm(centre_tip - at) <= 1e-9 * lengths[2] and np.abs(inertia_tip).max() <= 1e-12
        if m_tip and point:
            plant["m"] = m_tip
            groups[2] = groups[2] - _descendants(urdf, tip_link)
    joints_out = [{"name": j.name, "limits": joint_limits(j)} for j in moving]
    return description, plant | {"links": _link_inertials(urdf, poses, groups, joints_at), "joints": joints_out}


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
