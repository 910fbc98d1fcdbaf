"""What the toolkit makes of an arm, before anything is built: `aerialmanip-cg arm FILE`.

FILE is an arm file (.toml, derive/arms.py; its geometry, p_b and l, comes from --p-b and
--lengths, as a scenario's [plant] gives it) or a URDF, read as a scenario reads it
(derive/urdf_import.py): the chain from the base link to the tip, what the file describes of the
plant (p_b, l, M, J_uav, m, the links' inertials), a
pose in Q (the smallest cond J on a grid, with its f_kin: a scenario's p_e0), and the scenario
lines that fly it. It reads the file with derive/ (the codegen extra), never runs it.
"""

import math
from pathlib import Path

from aerialmanip_cg import pairs

SUFFIXES = pairs.SUFFIXES["arm"]  # an arm file or a URDF


def report(
    path: Path,
    base: str | None = None,
    tip: str | None = None,
    tip_offset=None,
    lengths=None,
    p_b=None,
    active=None,
    hold=None,
) -> dict:
    """The arm at path as a dict (module docstring); ValueError names what is wrong."""
    pairs.require_codegen()
    from derive import arms, urdf_import

    try:
        path = Path(path).resolve()
    except (RuntimeError, OSError):  # Python 3.11 raises RuntimeError on a loop of symbolic links
        raise ValueError(f"{path}: a loop of symbolic links, not an arm") from None
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    if path.stat().st_size > pairs.MAX_SOURCE_BYTES:
        raise ValueError(f"{path}: larger than {pairs.MAX_SOURCE_BYTES // 1024} KiB; an arm's file is a few kB")
    try:
        if path.suffix == ".urdf":
            if lengths is not None or p_b is not None:
                raise ValueError(f"{path}: a URDF gives its own p_b and lengths: drop --p-b and --lengths")
            description, described = urdf_import.described(path, path.stem, base, tip, tip_offset, active, hold)
        else:
            if any(v is not None for v in (base, tip, tip_offset, active, hold)):
                raise ValueError(f"{path}: --base, --tip, --tip-offset, --active and --hold are a URDF's options")
            if lengths is None or p_b is None:
                raise ValueError(f"{path}: an arm file has no geometry: give --lengths L1 L2 L3 and --p-b X Y Z (m)")
            description = arms.load(path)
            described = {"p_b": [float(v) for v in p_b], "l": [float(v) for v in lengths]}
    except arms.ArmError as exc:
        raise ValueError(str(exc)) from None
    joints = described.get("joints") or [{"name": None, "limits": None}] * 3
    limits = [j["limits"] for j in joints]
    try:
        q, p_e0, cond = arms.best_pose(description, described["l"], described["p_b"], limits=limits)
    except arms.ArmError as exc:
        raise ValueError(f"{path}: {exc}") from None
    chain = [
        {"joint": i + 1, "name": joints[i]["name"], "axis": list(description.axes[i]),
         "direction": list(description.directions[i]), "length": described["l"][i],
         "limits": list(limits[i]) if limits[i] is not None else None}
        for i in range(3)
    ]  # fmt: skip
    out = {
        "file": str(path),
        "name": path.stem,
        "chain": chain,
        **{k: described.get(k) for k in ("p_b", "l", "M", "J_uav", "m", "links")},
        "q": q,
        "p_e0": p_e0,
        "cond_J": cond,
        "base": base,
        "tip": tip,
        "tip_offset": list(tip_offset) if tip_offset is not None else None,
        "active": list(active) if active is not None else None,
        "hold": dict(hold) if hold else None,
    }
    out["lumped"] = lumped(out)
    out["scenario"] = scenario_lines(out, path)
    return out


def lumped(arm: dict) -> dict | None:
    """The links' masses lumped into the paper's two bodies, for a [controller_model]: its model
    has a vehicle M and an end-effector point mass m, and no link masses. Link i's mass goes to
    m in the fraction f_i of the chain's length at which its centre lies (its centre projected on
    the link, from joint 1), and the rest to M: the total mass and the static moment about joint
    1 along the chain are kept. {"M": kg added to M, "m": kg added to m}; None without links."""
    links = arm.get("links")
    if not links or not any(links["mass"]):
        return None
    lengths = [j["length"] for j in arm["chain"]]
    to_m = 0.0
    for i, (mass, com) in enumerate(zip(links["mass"], links["com"], strict=True)):
        along = sum(c * d for c, d in zip(com, arm["chain"][i]["direction"], strict=True))
        to_m += mass * (sum(lengths[:i]) + min(max(along, 0.0), lengths[i])) / sum(lengths)
    return {"M": sum(links["mass"]) - to_m, "m": to_m}


def scenario_lines(arm: dict, path: Path) -> list[str]:
    """The lines a scenario takes to fly the arm from this pose."""
    urdf = path.suffix == ".urdf"
    taken = [k for k in ("p_b", "l", "M", "J_uav", "m") if arm.get(k) is not None] if urdf else []
    chain = {k: arm[k] for k in ("base", "tip", "tip_offset", "active", "hold") if arm.get(k) is not None}
    if chain:
        fields = [f'urdf = "{path.name}"'] + [f"{k} = {_toml(v)}" for k, v in chain.items()]
        lines = [f"arm = {{ {', '.join(fields)} }}"]
    else:
        lines = [f'arm = "{path.name}"']
    if urdf:
        lines.append(f"# [plant]: leave {', '.join(taken)} out (the file's are taken)")
    else:
        lines += ["[plant]", f"p_b = {_v(arm['p_b'])}", f"l = {_v(arm['l'])}"]
    if arm.get("lumped"):
        share = arm["lumped"]
        lines.append(
            f"# [controller_model]: the paper's model has no link masses; lumped, the links add {share['M']:.4g} kg "
            f"to M and {share['m']:.4g} kg to m (write M and m there with them)"
        )
    lines += [
        "[reference]",
        f"p_e0 = {_v(arm['p_e0'])}  # m, f_kin(q) at the initial pose",
        "[initial]",
        f"q = {_v(arm['q'])}  # rad, cond J = {arm['cond_J']:.3g}: K_Q must lie above it",
    ]
    return lines


def _toml(value) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {v!r}" for k, v in value.items()) + " }"
    return "[" + ", ".join(_toml(v) if isinstance(v, str) else repr(v) for v in value) + "]"


def _v(values) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def text(arm: dict) -> str:
    """The report for a terminal."""
    lines = [f"{arm['name']} ({arm['file']}): joint 1 at p_b = {_v(arm['p_b'])} m in the body frame"]
    for j in arm["chain"]:
        name = f" ('{j['name']}'" + (f", limits {_v(j['limits'])} rad)" if j["limits"] else ", no limits)")
        lines.append(
            f"  joint {j['joint']}{name if j['name'] else ''} about {_v(j['axis'])}, then link {j['joint']} along "
            f"{_v(j['direction'])}, {j['length']:.6g} m"
        )
    if arm.get("M") is not None:
        lines.append(f"  vehicle body (base link and the links outside the arm): M = {arm['M']:.6g} kg, J_uav = "
                     f"[{', '.join(_v(r) for r in arm['J_uav'])}] kg m^2")  # fmt: skip
    if arm.get("m") is not None:
        lines.append(f"  end-effector: m = {arm['m']:.6g} kg")
    links = arm.get("links")
    if links:
        lines.append(f"  links: mass {_v(links['mass'])} kg")
        for i in range(3):
            tensor = ", ".join(_v(r) for r in links["inertia"][i])
            lines.append(
                f"    link {i + 1}: centre {_v(links['com'][i])} m from its joint, inertia [{tensor}] kg m^2 about it"
            )
    cond = arm["cond_J"]
    best = f"{cond:.4g}" if math.isfinite(cond) else "inf"
    within = " within the joints' limits" if any(j["limits"] for j in arm["chain"]) else ""
    lines.append(
        f"  best pose on a grid{within}: q = {_v(arm['q'])} rad, cond J = {best}, f_kin = {_v(arm['p_e0'])} m"
    )
    lines += ["", "scenario lines:"] + [f"  {line}" for line in arm["scenario"]]
    return "\n".join(lines)
