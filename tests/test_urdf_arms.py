"""A URDF as its author wrote it: the file is the source of truth for what it describes.

The arm here is the tracker's hand-written one: a yaw joint at (0, 0, 0.625) m, then two joints
about y, links of 0.2, 0.75 and 0.75 m. A scenario that names it flew the scenario's own [plant]
p_b and l (the default's 0.1/0.2/0.2 m at (0.1, 0.1, 0)) without a word."""

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli
from test_pairs import user_scenario

import aerialmanip_cg as am

pytest.importorskip("casadi", reason="the codegen extra (the suite installs it)")

TUTORIAL = """<?xml version="1.0"?>
<robot name="tutorial_arm">
  <link name="base"/>
  <link name="shoulder"><inertial><origin xyz="0 0 0.1"/><mass value="0.05"/>
    <inertia ixx="2e-4" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="1e-5"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0.375 0 0"/><mass value="0.08"/>
    <inertia ixx="1e-5" ixy="0" ixz="0" iyy="3.75e-3" iyz="0" izz="3.75e-3"/></inertial></link>
  <link name="fore"><inertial><origin xyz="0.375 0 0"/><mass value="0.06"/>
    <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2.8e-3" iyz="0" izz="2.8e-3"/></inertial></link>
  <link name="hand"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="shoulder"/>
    <origin xyz="0 0 0.625"/><axis xyz="0 0 1"/><limit effort="5" velocity="3" lower="-3.1" upper="3.1"/></joint>
  <joint name="shoulder_pitch" type="revolute"><parent link="shoulder"/><child link="upper"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/><limit effort="5" velocity="3" lower="-3.1" upper="3.1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.75 0 0"/><axis xyz="0 1 0"/><limit effort="5" velocity="3" lower="-3.1" upper="3.1"/></joint>
  <joint name="wrist" type="fixed"><parent link="fore"/><child link="hand"/><origin xyz="0.75 0 0"/></joint>
</robot>
"""
P_B, L = [0.0, 0.0, 0.625], [0.2, 0.75, 0.75]


@pytest.fixture(scope="module")
def folder(tmp_path_factory, root):
    folder = tmp_path_factory.mktemp("tutorial")
    (folder / "tutorial_arm.urdf").write_text(TUTORIAL)
    text = user_scenario(root, "tutorial_arm.urdf", None, 1.0)
    (folder / "given.toml").write_text(text)  # the default's [plant] p_b and l, as the tracker's user had it
    (folder / "taken.toml").write_text(re.sub(r"(?m)^(p_b|l) = .*\n", "", text))
    override = text.replace("p_b = [", "p_b_override = [", 1)
    (folder / "override.toml").write_text(re.sub(r"(?m)^l = .*\n", "", override))
    return folder


def test_a_scenario_that_gives_other_geometry_is_refused_with_both_values(folder, capsys, monkeypatch):
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder / "cache"))
    code, _, err = run_cli(["build", folder / "given.toml"], capsys)
    assert code == 2, err
    line = err.strip().splitlines()[-1]
    assert "'p_b' = [0.1, 0.1, 0.0] but" in line and "tutorial_arm.urdf gives [0.0, 0.0, 0.625]" in line
    assert "p_b_override" in line


def test_left_out_the_files_geometry_and_inertials_are_taken(folder, monkeypatch):
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder / "cache"))
    s = am.load_scenario(folder / "taken.toml")
    np.testing.assert_allclose(s.plant.p_b, P_B, atol=1e-12)
    np.testing.assert_allclose(s.plant.l, L, atol=1e-12)
    np.testing.assert_allclose(s.links.mass, [0.05, 0.08, 0.06])
    centres = [[0, 0, 0.1], [0.375, 0, 0], [0.375, 0, 0]]  # each link's inertial origin, from its joint
    np.testing.assert_allclose(s.links.centres(s.link_lengths, s.link_directions), centres, atol=1e-12)
    o = am.load_scenario(folder / "override.toml")
    np.testing.assert_allclose(o.plant.p_b, [0.1, 0.1, 0.0])  # the override flies
    np.testing.assert_allclose(o.plant.l, L, atol=1e-12)


def test_links_that_differ_from_the_files_need_the_override_table(folder, capsys, monkeypatch):
    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder / "cache"))
    text = (folder / "taken.toml").read_text()
    (folder / "links.toml").write_text(text + "\n[plant.links]\nmass = [0.1, 0.1, 0.1]\n")
    code, _, err = run_cli(["simulate", folder / "links.toml", "--out", folder / "o", "--quiet"], capsys)
    assert code == 2 and "[plant.links_override]" in err and "tutorial_arm.urdf gives" in err, err
    (folder / "links.toml").write_text(text + "\n[plant.links_override]\nmass = [0.1, 0.1, 0.1]\n")
    s = am.load_scenario(folder / "links.toml")
    np.testing.assert_allclose(s.links.mass, [0.1, 0.1, 0.1])


def test_a_scenario_written_back_reads_back(folder, monkeypatch, tmp_path):
    """What the toolkit writes for such a scenario (a counterexample, a tuned design) gives the
    file's own values, which are taken."""
    from aerialmanip_cg.scenario import scenario_toml

    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(folder / "cache"))
    s = am.load_scenario(folder / "taken.toml")
    path = Path(folder / "again.toml")
    path.write_text(scenario_toml(s, "written back"))
    again = am.load_scenario(path)
    np.testing.assert_array_equal(again.plant.p_b, s.plant.p_b)
    np.testing.assert_array_equal(again.links.mass, s.links.mass)


@pytest.mark.parametrize("name", ["default", "truth", "hanging"])
def test_the_export_reads_back_as_the_same_vehicle(name, tmp_path):
    """to_urdf of a scenario, read as a URDF arm is: the same p_b and l, M, J_uav and m (the body
    link's and the end-effector's inertials), the same links (another writer, aerialmanip_cg/urdf.py)."""
    from dataclasses import replace

    from aerialmanip_cg.urdf import to_urdf
    from derive.urdf_import import described

    s = am.load_scenario(name)
    if s.links is None:
        s = replace(s, links=am.load_scenario("truth").links)
    (tmp_path / "vehicle.urdf").write_text(to_urdf(s))
    _, got = described(tmp_path / "vehicle.urdf", "vehicle")
    np.testing.assert_allclose(got["p_b"], s.plant.p_b, atol=1e-12)
    np.testing.assert_allclose(got["l"], s.plant.l, rtol=1e-12)
    np.testing.assert_allclose(got["J_uav"], s.plant.J_uav, rtol=1e-12)
    assert got["M"] == pytest.approx(s.plant.M, rel=1e-12) and got["m"] == pytest.approx(s.plant.m, rel=1e-12)
    np.testing.assert_allclose(got["links"]["mass"], s.links.mass, rtol=1e-12)
    np.testing.assert_allclose(got["links"]["com"], s.links.centres(s.link_lengths, s.link_directions), atol=1e-12)
    tensors = s.links.tensors(s.link_lengths, s.link_directions)
    np.testing.assert_allclose(got["links"]["inertia"], tensors, rtol=1e-9, atol=1e-15)


def _pinocchio_tip(urdf_text: str, q, frame: str, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The end-effector's position at q, by Pinocchio from the URDF (fixed base)."""
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf_text)
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
    placement = data.oMf[model.getFrameId(frame)]
    return placement.translation + placement.rotation @ np.asarray(offset)


def test_the_arm_command_reads_a_urdf_as_a_scenario_would(tmp_path, capsys):
    """aerialmanip-cg arm FILE --json: the chain's p_b and l, and a pose in Q whose f_kin is where
    Pinocchio puts the hand at that pose; the scenario lines it prints fly that pose."""
    import json

    (tmp_path / "tutorial_arm.urdf").write_text(TUTORIAL)
    code, out, err = run_cli(["arm", tmp_path / "tutorial_arm.urdf", "--json"], capsys)
    assert code == 0, err
    arm = json.loads(out)
    np.testing.assert_allclose(arm["p_b"], P_B, atol=1e-12)
    np.testing.assert_allclose(arm["l"], L, atol=1e-12)
    assert arm["M"] is None and 1.0 <= arm["cond_J"] < 2.5
    np.testing.assert_allclose(arm["p_e0"], _pinocchio_tip(TUTORIAL, arm["q"], "hand"), atol=1e-12)
    assert 'arm = "tutorial_arm.urdf"' in arm["scenario"]
    code, out, _ = run_cli(["arm", tmp_path / "tutorial_arm.urdf"], capsys)
    assert code == 0 and "best pose on a grid" in out and "leave p_b, l out" in out


def test_a_last_link_that_carries_the_end_effector_takes_a_tip_offset(tmp_path, capsys):
    """A CAD export ends its chain at the link the end-effector is part of: refused, saying what
    to give; with --tip-offset, the end-effector is that point of the link's frame."""
    import json

    export = TUTORIAL.replace('<link name="hand"/>', "").replace(
        '<joint name="wrist" type="fixed"><parent link="fore"/><child link="hand"/><origin xyz="0.75 0 0"/></joint>', ""
    )
    (tmp_path / "export.urdf").write_text(export)
    code, _, err = run_cli(["arm", tmp_path / "export.urdf"], capsys)
    assert code == 2 and "put the end-effector in its frame with a tip offset" in err, err
    code, out, err = run_cli(["arm", tmp_path / "export.urdf", "--tip-offset", "0.75", "0", "0", "--json"], capsys)
    assert code == 0, err
    arm = json.loads(out)
    np.testing.assert_allclose(arm["l"], L, atol=1e-12)
    np.testing.assert_allclose(arm["p_e0"], _pinocchio_tip(export, arm["q"], "fore", (0.75, 0, 0)), atol=1e-12)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--lengths", "1", "1", "1"], "a URDF gives its own p_b and lengths"),
        (["--tip", "nowhere"], "no link 'nowhere' to be the tip"),
        (["--tip-offset", "0", "nan", "0"], "must be finite"),
        (["--hold", "elbow=0.1"], "name the three the controller drives (active)"),
        (["--active", "yaw", "shoulder_pitch", "elbow", "--hold", "elbow=0.1"], "'elbow' is both active and held"),
        (["--hold", "elbow"], "give a joint and its finite angle (rad) as J=ANGLE"),
        (["--active", "yaw", "elbow", "shoulder_pitch"], "the active joints must be in chain order"),
    ],
)
def test_bad_arm_command_options_are_one_line(tmp_path, capsys, args, message):
    (tmp_path / "tutorial_arm.urdf").write_text(TUTORIAL)
    code, _, err = run_cli(["arm", tmp_path / "tutorial_arm.urdf", *args], capsys)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_the_arm_command_on_an_arm_file_and_a_planar_urdf(tmp_path, capsys, root):
    import json

    code, out, err = run_cli(
        ["arm", root / "arms" / "paper.toml", "--lengths", "0.1", "0.2", "0.2", "--p-b", "0.1", "0.1", "0", "--json"],
        capsys,
    )
    assert code == 0, err
    arm = json.loads(out)

    def f_kin(q):
        """The paper's arm, written here: R3(q1) [R2(q2) (R2(q3) e1 l3 + e1 l2) + e3 l1] + p_b."""
        def R2(a):
            return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])

        def R3(a):
            return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])

        e1, e3 = np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
        return R3(q[0]) @ (R2(q[1]) @ (R2(q[2]) @ e1 * 0.2 + e1 * 0.2) + e3 * 0.1) + np.array([0.1, 0.1, 0])

    q = np.array(arm["q"])
    np.testing.assert_allclose(arm["p_e0"], f_kin(q), atol=1e-15)
    h = 1e-6
    J = np.column_stack([(f_kin(q + h * e) - f_kin(q - h * e)) / (2 * h) for e in np.eye(3)])
    s = np.linalg.svd(J, compute_uv=False)
    assert arm["cond_J"] == pytest.approx(s[0] / s[-1], rel=1e-6)
    code, _, err = run_cli(["arm", root / "arms" / "paper.toml"], capsys)
    assert code == 2 and "give --lengths L1 L2 L3 and --p-b X Y Z" in err
    planar = TUTORIAL.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 0"/>')
    (tmp_path / "planar.urdf").write_text(planar)
    code, _, err = run_cli(["arm", tmp_path / "planar.urdf"], capsys)
    assert code == 2 and "rank 2 at every pose" in err, err


AERIAL = """<?xml version="1.0"?>
<robot name="aerial_manipulator">
  <link name="base_link"><inertial><origin xyz="0 0 0.02"/><mass value="1.2"/>
    <inertia ixx="0.011" ixy="0.0002" ixz="0" iyy="0.012" iyz="0" izz="0.021"/></inertial></link>
""" + "".join(
    f"""  <link name="rotor_{k}"><inertial><origin xyz="0 0 0"/><mass value="0.02"/>
    <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="2e-6"/></inertial></link>
  <joint name="rotor_{k}_joint" type="continuous"><parent link="base_link"/><child link="rotor_{k}"/>
    <origin xyz="{x} {y} 0.05"/><axis xyz="0 0 1"/></joint>
"""
    for k, (x, y) in enumerate([(0.2, 0.0), (0.0, 0.2), (-0.2, 0.0), (0.0, -0.2)])
) + """  <link name="mount"/>
  <joint name="mount_joint" type="fixed"><parent link="base_link"/><child link="mount"/>
    <origin xyz="0.05 0 -0.08" rpy="3.141592653589793 0 0"/></joint>
  <link name="a1"><inertial><origin xyz="0 0 0.03"/><mass value="0.06"/>
    <inertia ixx="2e-5" ixy="1e-6" ixz="0" iyy="2e-5" iyz="0" izz="1e-5"/></inertial></link>
  <link name="a2"><inertial><origin xyz="0.08 0.01 0"/><mass value="0.05"/>
    <inertia ixx="1e-5" ixy="0" ixz="2e-6" iyy="6e-5" iyz="0" izz="6e-5"/></inertial></link>
  <link name="a3"><inertial><origin xyz="0.06 0 0.005"/><mass value="0.04"/>
    <inertia ixx="8e-6" ixy="0" ixz="0" iyy="4e-5" iyz="1e-6" izz="4e-5"/></inertial></link>
  <link name="a4"><inertial><origin xyz="0.03 0 0"/><mass value="0.03"/>
    <inertia ixx="5e-6" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <link name="gripper"><inertial><origin xyz="0.02 0 0"/><mass value="0.05"/>
    <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <link name="finger_l"><inertial><origin xyz="0.02 0 0"/><mass value="0.01"/>
    <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial></link>
  <link name="finger_r"><inertial><origin xyz="0.02 0 0"/><mass value="0.01"/>
    <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="mount"/><child link="a1"/><origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/><limit effort="2" velocity="3" lower="-3" upper="3"/></joint>
  <joint name="j2" type="revolute"><parent link="a1"/><child link="a2"/><origin xyz="0 0 0.06"/>
    <axis xyz="0 1 0"/><limit effort="2" velocity="3" lower="-3" upper="3"/></joint>
  <joint name="j3" type="revolute"><parent link="a2"/><child link="a3"/><origin xyz="0.16 0 0"/>
    <axis xyz="0 1 0"/><limit effort="2" velocity="3" lower="-3" upper="3"/></joint>
  <joint name="j4" type="revolute"><parent link="a3"/><child link="a4"/><origin xyz="0.12 0 0"/>
    <axis xyz="1 0 0"/><limit effort="2" velocity="3" lower="-3" upper="3"/></joint>
  <joint name="wrist" type="fixed"><parent link="a4"/><child link="gripper"/><origin xyz="0.06 0 0"/></joint>
  <joint name="finger_l_joint" type="prismatic"><parent link="gripper"/><child link="finger_l"/>
    <origin xyz="0.04 0.01 0"/><axis xyz="0 1 0"/><limit effort="5" velocity="0.1" lower="0" upper="0.02"/></joint>
  <joint name="finger_r_joint" type="prismatic"><parent link="gripper"/><child link="finger_r"/>
    <origin xyz="0.04 -0.01 0"/><axis xyz="0 -1 0"/><limit effort="5" velocity="0.1" lower="0" upper="0.02"/></joint>
</robot>
"""


def test_an_aerial_manipulator_with_rotors_four_joints_and_a_gripper(tmp_path, capsys):
    """A base link with four rotor links and a 4-joint arm with a two-finger gripper: the tip is
    named (two leaves), one joint held; the vehicle body is the base with its rotors, every gram of
    the file is flown (nothing dropped), the vehicle's J_uav is Pinocchio's sum of those bodies, and
    the pose the command gives is where Pinocchio puts the gripper at that pose, measured from the
    vehicle body's centre of mass. (The truth plant on a URDF read by Pinocchio, held joints locked:
    tests/test_real_urdfs.py.)"""
    import json

    import pinocchio as pin

    path = tmp_path / "aerial.urdf"
    path.write_text(AERIAL)
    code, _, err = run_cli(["arm", path], capsys)
    assert code == 2 and "finger_l" in err and "name the tip" in err, err
    code, _, err = run_cli(["arm", path, "--tip", "gripper"], capsys)
    assert code == 2 and "4 revolute joints ['j1', 'j2', 'j3', 'j4']" in err and "(active)" in err, err
    args = ["arm", path, "--tip", "gripper", "--active", "j1", "j2", "j3", "--hold", "j4=0.3", "--json"]
    code, out, err = run_cli(args, capsys)
    assert code == 0, err
    arm = json.loads(out)
    total = 1.2 + 4 * 0.02 + 0.06 + 0.05 + 0.04 + 0.03 + 0.05 + 2 * 0.01
    assert arm["M"] == pytest.approx(1.2 + 4 * 0.02, rel=1e-12)
    assert arm["M"] + sum(arm["links"]["mass"]) == pytest.approx(total, rel=1e-12)  # nothing dropped
    model = pin.buildModelFromXML(AERIAL)
    data = model.createData()
    q = pin.neutral(model)
    for name, value in zip(["j1", "j2", "j3"], arm["q"], strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = value
    q[model.joints[model.getJointId("j4")].idx_q] = 0.3
    pin.centerOfMass(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    gripper = data.oMf[model.getFrameId("gripper")].translation
    # The vehicle body's centre: the base link and its rotors, from the file's numbers here.
    rotors = np.array([[0.2, 0, 0.05], [0, 0.2, 0.05], [-0.2, 0, 0.05], [0, -0.2, 0.05]])
    centre = (1.2 * np.array([0, 0, 0.02]) + 0.02 * rotors.sum(axis=0)) / (1.2 + 4 * 0.02)
    np.testing.assert_allclose(arm["p_e0"], gripper - centre, atol=1e-12)
    # J_uav: the base link and its rotors as one body, summed by Pinocchio's own inertia algebra.
    vehicle = model.inertias[0]
    for k in range(4):
        joint = model.getJointId(f"rotor_{k}_joint")
        vehicle = vehicle + data.oMi[joint].act(model.inertias[joint])
    np.testing.assert_allclose(vehicle.lever, centre, atol=1e-12)
    np.testing.assert_allclose(arm["J_uav"], vehicle.inertia, rtol=1e-12, atol=1e-15)
