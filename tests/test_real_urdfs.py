"""URDFs written by other people, read and flown as their authors wrote them (tests/data/urdf,
each with its origin and licence in its README): the SO-100 arm as the SolidWorks exporter wrote it
(continuous joints, a '.' in the file's name, the end-effector part of the last link) and as a
description package ships it (example-robot-data: joint limits, <transmission> tags, rotated
joint frames). Six revolute joints each: three active, two held, the jaw riding with the tip.

Every figure is held to Pinocchio reading the same file: masses, limits, the pose's f_kin from
the vehicle body's centre of mass, and the truth plant's accelerations."""

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am

pytest.importorskip("casadi", reason="the codegen extra (the suite installs it)")
pin = pytest.importorskip("pinocchio", reason="the test extra (the suite installs it)")

DATA = Path(__file__).resolve().parent / "data" / "urdf"
# The file, its tip link, the end-effector in the tip's frame (m; the jaw's end), the three joints
# the controller drives and the others' angles (rad).
FILES = {
    "exported": ("SO_5DOF_ARM100_8j_URDF.SLDASM.urdf", "Fixed_Jaw", (0.0, -0.1, 0.0),
                 ("Rotation", "Pitch", "Elbow"), {"Wrist_Pitch": 0.0, "Wrist_Roll": 0.0}),
    "package": ("so100.urdf", "gripper", (0.0, -0.1, 0.0),
                ("shoulder_pan", "shoulder_lift", "elbow_flex"), {"wrist_flex": 0.3, "wrist_roll": -0.2}),
}  # fmt: skip


def _arm_args(case: str) -> list[str]:
    name, tip, offset, active, hold = FILES[case]
    return [DATA / name, "--tip", tip, "--tip-offset", *map(str, offset), "--active", *active,
            "--hold", *(f"{k}={v}" for k, v in hold.items())]  # fmt: skip


def _configuration(model, angles: dict[str, float]) -> np.ndarray:
    """Pinocchio's configuration with these joints at these angles, every other one at zero (a
    continuous joint is a unit complex number in Pinocchio, cos and sin)."""
    q = pin.neutral(model)
    for name, angle in angles.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = np.cos(angle), np.sin(angle)
        else:
            q[joint.idx_q] = angle
    return q


@pytest.mark.parametrize("case", sorted(FILES))
def test_the_arm_command_reads_the_file_as_pinocchio_does(case, capsys):
    """Masses (the vehicle body is the base link; every gram flown), limits, and a pose within
    them whose f_kin is where Pinocchio puts the jaw's end, measured from the vehicle's centre."""
    name, tip, offset, active, hold = FILES[case]
    code, out, err = run_cli(["arm", *_arm_args(case), "--json"], capsys)
    assert code == 0, err
    arm = json.loads(out)
    model = pin.buildModelFromUrdf(str(DATA / name), pin.JointModelFreeFlyer())  # the base link's mass counts
    data = model.createData()
    q = _configuration(model, {**hold, **dict(zip(active, arm["q"], strict=True))})
    pin.centerOfMass(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    j1 = model.getJointId(active[0])
    assert arm["M"] + sum(arm["links"]["mass"]) == pytest.approx(data.mass[0], rel=1e-12)
    assert arm["M"] == pytest.approx(data.mass[0] - data.mass[j1], rel=1e-12)
    arm_centre = data.oMi[j1].act(data.com[j1])  # Pinocchio gives a subtree's centre in its joint's frame
    centre = (data.mass[0] * data.com[0] - data.mass[j1] * arm_centre) / (data.mass[0] - data.mass[j1])
    placement = data.oMf[model.getFrameId(tip, pin.FrameType.BODY)]  # a joint is named 'gripper' too
    np.testing.assert_allclose(arm["p_e0"], placement.act(np.array(offset)) - centre, atol=1e-12)
    for joint, angle in zip(arm["chain"], arm["q"], strict=True):
        index = model.joints[model.getJointId(joint["name"])].idx_q
        if model.joints[model.getJointId(joint["name"])].nq == 2:
            assert joint["limits"] is None  # continuous
            continue
        limits = [model.lowerPositionLimit[index], model.upperPositionLimit[index]]
        np.testing.assert_allclose(joint["limits"], limits, rtol=1e-12)
        assert limits[0] <= angle <= limits[1]
    assert arm["cond_J"] < 8.0


def test_a_held_joint_outside_its_limits_is_refused(capsys):
    args = [str(a) for a in _arm_args("package")]
    args[args.index("wrist_flex=0.3")] = "wrist_flex=2.0"
    code, _, err = run_cli(["arm", *args], capsys)
    assert code == 2 and "held joint 'wrist_flex' at 2 rad lies outside the file's limits [-2.5, 1.2]" in err, err


def _scenario(root: Path, case: str, arm: dict, duration: float) -> str:
    """The default scenario with this arm, on the default's vehicle (M and J_uav overrides: the
    file's base link is the arm's mount), the controller's model lumping the links as the arm
    command says, its pose and p_e0, no initial spread and one sine of 2 cm."""
    table = next(line for line in arm["scenario"] if line.startswith("arm = "))
    text = (root / "scenarios" / "default.toml").read_text().replace('name = "default"', f'name = "so100_{case}"')
    text = text.replace("[plant]\n", f"{table}\n\n[plant]\n", 1)
    text = re.sub(r"(?m)^(p_b|l) = .*\n", "", text)
    text = re.sub(r"(?m)^(M|J_uav) = ", r"\1_override = ", text)
    lumped = f"[controller_model]\nM = {1.05 + arm['lumped']['M']}\nm = {0.1 + arm['lumped']['m']}\n\n[gains]"
    text = text.replace("[gains]", lumped, 1)
    text = re.sub(r"(?m)^p_e0 = .*$", f"p_e0 = {arm['p_e0']}", text, count=1)
    text = re.sub(r"(?m)^q = \[0\.0.*$", f"q = {arm['q']}", text, count=1)
    text = re.sub(r"(?m)^\[initial\.spread\]\n(.*\n){3}", "", text)
    text = re.sub(r"(?m)^\[\[reference\.sines\]\]\n(?:(?!\[).*\n)*", "", text)
    text = text.replace("[wind]", '[[reference.sines]]\naxis = "x"\namplitude = 0.02\nfrequency = 0.5\n\n[wind]', 1)
    for key, value in (("K_Q", 8.0), ("T_max", 40.0), ("lambda2_star", 8.0), ("duration", duration),
                       ("transient", 4.0), ("step", 0.002), ("output_every", 1), ("ee_error_max", 0.04)):  # fmt: skip
        text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", text, count=1)
    return text


def _arm_in(folder: Path, case: str, capsys) -> dict:
    """The case's file copied into a user's folder, and what the arm command makes of it."""
    shutil.copy(DATA / FILES[case][0], folder / FILES[case][0])
    code, out, err = run_cli(["arm", *_arm_args(case), "--json"], capsys)
    assert code == 0, err
    return json.loads(out)


def test_the_exported_arm_flies_as_written(tmp_path, capsys, monkeypatch, root):
    """The SolidWorks export on the default vehicle, from a folder outside the tree with a fresh
    cache: its geometry and links are the file's, and it flies the pose the arm command gives to a
    few centimetres (the paper's controller knows no link masses: its model lumps them). The arm
    table is part of the pair's key, written into the results, and a scenario written back reads
    back, as does its to_urdf; a table that holds one of its active joints is refused before any
    build."""
    from aerialmanip_cg.scenario import scenario_toml
    from aerialmanip_cg.urdf import to_urdf
    from derive.urdf_import import described

    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path / "cache"))
    arm = _arm_in(tmp_path, "exported", capsys)
    text = _scenario(root, "exported", arm, 8.0)
    (tmp_path / "so100.toml").write_text(text)
    s = am.load_scenario(tmp_path / "so100.toml")
    np.testing.assert_allclose(s.plant.l, arm["l"], rtol=1e-12)
    np.testing.assert_allclose(s.links.mass, arm["links"]["mass"], rtol=1e-12)
    again = tmp_path / "again.toml"
    again.write_text(scenario_toml(s, "written back"))
    assert am.load_scenario(again).arm == s.arm
    # to_urdf of the scenario reads back as the same vehicle, arm and links, and Pinocchio reads
    # the same masses from it as from the author's file (with the scenario's vehicle).
    (tmp_path / "back.urdf").write_text(to_urdf(s))
    _, back = described(tmp_path / "back.urdf", "back")
    for key in ("p_b", "l", "J_uav"):
        np.testing.assert_allclose(back[key], getattr(s.plant, key), rtol=1e-12, atol=1e-15)
    assert back["M"] == pytest.approx(s.plant.M, rel=1e-12) and back["m"] == pytest.approx(s.plant.m, rel=1e-12)
    for key in ("mass", "com", "inertia"):
        np.testing.assert_allclose(back["links"][key], arm["links"][key], rtol=1e-9, atol=1e-15)
    exported = pin.buildModelFromUrdf(str(tmp_path / "back.urdf"), pin.JointModelFreeFlyer())
    author = pin.buildModelFromUrdf(str(tmp_path / FILES["exported"][0]), pin.JointModelFreeFlyer())
    assert pin.computeTotalMass(exported) == pytest.approx(
        pin.computeTotalMass(author) - arm["M"] + s.plant.M + s.plant.m, rel=1e-12
    )
    code, out, err = run_cli(["simulate", tmp_path / "so100.toml", "--out", tmp_path / "out", "--no-plots"], capsys)
    assert code == 0, out + err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["end_effector_error_m"]["after_transient"]["max"] < 0.04, out
    assert "joint_limits" not in summary  # continuous joints
    results = str(np.load(tmp_path / "out" / "results.npz")["arm"])
    assert FILES["exported"][0] in results and "Wrist_Pitch" in results
    # Another chain of the same file is another arm: in one process, under another file name.
    shutil.copy(tmp_path / FILES["exported"][0], tmp_path / "held_elbow.urdf")
    bad = text.replace("hold = { Wrist_Pitch = 0.0", "hold = { Elbow = 0.0, Wrist_Pitch = 0.0")
    (tmp_path / "bad.toml").write_text(bad.replace(FILES["exported"][0], "held_elbow.urdf"))
    code, _, err = run_cli(["simulate", tmp_path / "bad.toml", "--quiet"], capsys)
    assert code == 2 and "'Elbow' is both active and held" in err and len(err.strip().splitlines()) == 1, err


def test_the_package_arms_truth_plant_is_pinocchios_and_its_limits_are_reported(tmp_path, capsys, monkeypatch, root):
    """The description package's SO-100, two wrist joints held off their zeros: the truth plant's
    accelerations at random states are Pinocchio's for the same file (the held joints locked, the
    jaw at its zero, the scenario's vehicle for the base link and its end-effector mass at the
    jaw's end). Flown, it leaves the file's limit of shoulder_lift, and simulate says when, as the
    run's own q shows."""
    from test_pinocchio import _R, _omega

    name, tip, offset, active, hold = FILES["package"]
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path / "cache"))
    arm = _arm_in(tmp_path, "package", capsys)
    (tmp_path / "so100.toml").write_text(_scenario(root, "package", arm, 1.0))
    s = am.load_scenario(tmp_path / "so100.toml")
    # Pinocchio's reduced models need unique frame names, and this file names a joint and a link
    # 'gripper': the locked joints are held by taking the free rows of the full model's equations
    # (v and a of a locked joint are zero, so M_ff a_f + h_f = tau_f + (J^T f_ext)_f).
    model = pin.buildModelFromUrdf(str(tmp_path / name), pin.JointModelFreeFlyer())
    model.gravity.linear = np.array([0.0, 0.0, -s.plant.g])
    frame = model.frames[model.getFrameId(tip, pin.FrameType.BODY)]
    k = frame.parentJoint  # wrist_roll: the tip link's joint
    point = frame.placement.act(np.array(offset))  # the end-effector in joint k's frame
    model.inertias[k] = model.inertias[k] + pin.Inertia(s.plant.m, point, np.zeros((3, 3)))
    # The scenario's vehicle for the file's base link, about the base link's centre (p).
    c = model.inertias[1].lever.copy()
    model.inertias[1] = pin.Inertia(s.plant.M, c, np.asarray(s.plant.J_uav))
    data = model.createData()
    free = list(range(6)) + [model.joints[model.getJointId(n)].idx_v for n in active]
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(8):
        q = np.array(arm["q"]) + rng.uniform(-0.3, 0.3, 3)
        x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3), q, rng.uniform(-1, 1, 9)])
        u = np.concatenate([rng.uniform(-0.05, 0.05, 3), [rng.uniform(8, 20)], rng.uniform(-0.05, 0.05, 3)])
        w = rng.uniform(-0.5, 0.5, 9)
        x_dot = am.truth_plant_rhs(np.concatenate([x, np.zeros(4)]), u, w, s)[0][9:18]
        R, omega = _R(x[3:6]), _omega(x[3:6]) @ x[12:15]
        origin, v_origin = x[0:3] - R @ c, R.T @ x[9:12] - np.cross(omega, c)
        q_pin = _configuration(model, {**hold, **dict(zip(active, x[6:9], strict=True))})
        q_pin[:7] = np.concatenate([origin, pin.Quaternion(R).coeffs()])
        v_pin = np.zeros(model.nv)
        v_pin[free] = np.concatenate([v_origin, omega, x[15:18]])
        force = np.array([0, 0, u[3]]) + R.T @ w[0:3]  # thrust and wind through the vehicle's centre
        tau = np.concatenate([force, u[4:7] + w[6:9] + np.cross(c, force), u[0:3]])
        pin.forwardKinematics(model, data, q_pin, v_pin)
        f_local = data.oMi[k].rotation.T @ w[3:6]
        fext = pin.StdVec_Force()
        for j in range(model.njoints):
            fext.append(pin.Force(f_local, np.cross(point, f_local)) if j == k else pin.Force.Zero())
        mass = pin.crba(model, data, q_pin)
        mass = np.triu(mass) + np.triu(mass, 1).T
        h = pin.rnea(model, data, q_pin, v_pin, np.zeros(model.nv), fext)
        a = np.linalg.solve(mass[np.ix_(free, free)], tau - h[free])
        v_dot, omega_dot = a[0:3], a[3:6]
        origin_ddot = R @ (v_dot + np.cross(omega, v_origin))
        p_ddot = origin_ddot + R @ (np.cross(omega_dot, c) + np.cross(omega, np.cross(omega, c)))
        step = 1e-30
        rates = (_omega(x[3:6] + 1j * step * x[12:15]) @ x[12:15]).imag / step
        theta_ddot = np.linalg.solve(_omega(x[3:6]), omega_dot - rates)
        expected = np.concatenate([p_ddot, theta_ddot, a[6:9]])
        worst = max(worst, np.abs(x_dot - expected).max() / np.abs(expected).max())
    assert worst < 1e-9, worst

    code, out, err = run_cli(["simulate", tmp_path / "so100.toml", "--out", tmp_path / "out", "--no-plots"], capsys)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    run = np.load(tmp_path / "out" / "results.npz")
    for joint in summary["joint_limits"]:
        q = run["x"][:, 5 + joint["joint"]]
        lower, upper = joint["limits"]
        outside = np.flatnonzero((q < lower) | (q > upper))
        assert joint["first_outside_s"] == (run["t"][outside[0]] if outside.size else None)
        assert (joint["q_min"], joint["q_max"]) == (q.min(), q.max())
    left = [j for j in summary["joint_limits"] if j["first_outside_s"] is not None]
    assert left and f"('{left[0]['name']}')" in out and "outside them from t = " in out, out
