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
        (["--tip", "nowhere"], "no chain from 'base' to 'nowhere'"),
        (["--tip-offset", "0", "nan", "0"], "must be finite"),
        (["--hold", "elbow=0.1"], "--active and --hold (arms of more than three joints) are not taken yet"),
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


def test_a_scenario_reads_the_chain_as_its_arm_table_says(tmp_path, capsys, monkeypatch, root):
    """arm = { urdf = ..., tip = ..., tip_offset = [...] }: the CAD export whose last link carries
    the end-effector flies, with the file's geometry; the table is part of the pair's key, written
    back into the results, and a scenario written back reads back."""
    from aerialmanip_cg.scenario import scenario_toml

    monkeypatch.setenv("AERIALMANIP_CG_CACHE", str(tmp_path / "cache"))
    export = TUTORIAL.replace('<link name="hand"/>', "").replace(
        '<joint name="wrist" type="fixed"><parent link="fore"/><child link="hand"/><origin xyz="0.75 0 0"/></joint>', ""
    )
    (tmp_path / "cad_arm.urdf").write_text(export)
    text = user_scenario(root, None, None, 1.0)
    table = 'arm = { urdf = "cad_arm.urdf", tip = "fore", tip_offset = [0.75, 0.0, 0.0] }\n'
    text = text.replace("[plant]\n", table + "\n[plant]\n", 1)
    text = re.sub(r"(?m)^(p_b|l) = .*\n", "", text)
    (tmp_path / "cad.toml").write_text(text)
    s = am.load_scenario(tmp_path / "cad.toml")
    np.testing.assert_allclose(s.plant.l, L, atol=1e-12)
    np.testing.assert_allclose(s.links.mass, [0.05, 0.08, 0.06])
    again = tmp_path / "again.toml"
    again.write_text(scenario_toml(s, "written back"))
    assert am.load_scenario(again).arm == s.arm
    args = ["simulate", tmp_path / "cad.toml", "--out", tmp_path / "o", "--no-plots", "--quiet"]
    code, _, err = run_cli(args, capsys)
    assert code in (0, 1), err  # it flies (its pose may leave Q: the default's p_e0 is not this arm's)
    assert "cad_arm.urdf" in str(np.load(tmp_path / "o" / "results.npz")["arm"])
    bad = text.replace('tip = "fore"', 'tip = "fore", hold = { elbow = 0.0 }')
    (tmp_path / "bad.toml").write_text(bad)
    code, _, err = run_cli(["simulate", tmp_path / "bad.toml", "--quiet"], capsys)
    assert code == 2 and "'active' and 'hold'" in err and "not taken yet" in err
