"""Arms as data (arms/*.toml, derive/arms.py): the descriptions, the general 3x3 kinematics, URDF
import against yourdfpy's own forward kinematics, numerical inverse kinematics, and the second
shipped arm through the scenario, the CLI and the lane core."""

import tomllib
from dataclasses import replace

import numpy as np
import pytest
import sympy as sp
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg.kinematics import Unreachable, arm, inverse_kinematics
from aerialmanip_cg.urdf import to_urdf
from derive.arms import ARMS_DIR, SHIPPED, ArmError, load, parse
from derive.kinematics import _general_inverse, _planar_inverse, chain_position, rotation

PAPER = {
    "description": "x",
    "joints": [
        {"axis": [0, 0, 1], "direction": [0, 0, 1], "length": "l1"},
        {"axis": [0, 1, 0], "direction": [1, 0, 0], "length": "l2"},
        {"axis": [0, 1, 0], "direction": [1, 0, 0], "length": "l3"},
    ],
}


def _rodrigues(axis, angle):
    """Rotation about a unit axis, written here."""
    a = np.asarray(axis, dtype=float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _chain(description, q, lengths, p_b):
    """The chain of docs/extending.md, in NumPy: F_i = F_(i-1) rot(a_i, q_i), joints at link tips."""
    F, point = np.eye(3), np.asarray(p_b, dtype=float)
    for i in range(3):
        F = F @ _rodrigues(description.axes[i], q[i])
        point = point + F @ np.asarray(description.directions[i]) * lengths[i]
    return point


def test_every_shipped_arm_is_compiled_in_order():
    assert list(am.core.ARMS) == list(SHIPPED)
    for name in SHIPPED:
        d = load(ARMS_DIR / f"{name}.toml")
        compiled = am.core.ARMS[name]
        assert compiled["axes"] == d.axes and compiled["directions"] == d.directions and compiled["seed"] == d.seed


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["joints"].pop(), "exactly three"),
        (lambda d: d["joints"][1].update(axis=[0, 2, 0]), "unit vector"),
        (lambda d: d["joints"][1].update(axis=[0, True, 0]), "list of 3 numbers"),
        (lambda d: d["joints"][2].update(length="l2"), "each once"),
        (lambda d: d["joints"][0].pop("direction"), "needs the keys"),
        (lambda d: d.update(colour="red"), "unknown keys"),
        (lambda d: d.update(seed=[0, 1]), "seed"),
    ],
)
def test_a_bad_description_is_refused_by_name(change, message):
    data = {"description": PAPER["description"], "joints": [dict(j) for j in PAPER["joints"]]}
    change(data)
    with pytest.raises(ArmError, match=message):
        parse("bad", data)


def test_general_kinematics_of_an_arm_without_the_planar_structure(rng):
    """An arm with axes x, y, z has no planar block, so it takes the general 3x3 forms: its f_kin
    and J against the NumPy chain and finite differences; the general J^-1 and cond J, formed on
    a symbolic 3x3 matrix, against NumPy on random and near-singular matrices."""
    data = {
        "joints": [
            {"axis": [1, 0, 0], "direction": [0, 0, -1], "length": "l1"},
            {"axis": [0, 1, 0], "direction": [1, 0, 0], "length": "l2"},
            {"axis": [0, 0, 1], "direction": [1, 0, 0], "length": "l3"},
        ]
    }
    d = parse("xyz", data)
    q, L = sp.Matrix(sp.symbols("q1:4", real=True)), sp.symbols("l1:4", positive=True)
    p_b = sp.Matrix(sp.symbols("b1:4", real=True))
    f_kin = chain_position(d, q, dict(zip(("l1", "l2", "l3"), L, strict=True)), p_b)
    assert _planar_inverse(f_kin.jacobian(q), rotation(d.axis(0), q[0])) is None
    f = sp.lambdify((list(q), list(L), list(p_b)), f_kin, "numpy")
    J = sp.lambdify((list(q), list(L), list(p_b)), f_kin.jacobian(q), "numpy")
    lengths, base = [0.1, 0.2, 0.15], [0.01, -0.02, 0.0]
    for _ in range(10):
        qv = rng.uniform(-2, 2, 3)
        np.testing.assert_allclose(np.ravel(f(qv, lengths, base)), _chain(d, qv, lengths, base), atol=1e-15)
        h = 1e-6
        fd = np.column_stack(
            [(_chain(d, qv + h * e, lengths, base) - _chain(d, qv - h * e, lengths, base)) / (2 * h) for e in np.eye(3)]
        )
        np.testing.assert_allclose(np.array(J(qv, lengths, base), dtype=float), fd, atol=1e-9)
    M = sp.Matrix(3, 3, sp.symbols("m0:9", real=True))
    inverse, s_max, s_min = (sp.lambdify([list(M)], e, "numpy") for e in _general_inverse(M))
    U, _, Vt = np.linalg.svd(rng.normal(size=(3, 3)))
    matrices = [rng.normal(size=(3, 3)) for _ in range(30)] + [U @ np.diag([2.0, 1.0, 1e-7]) @ Vt, 0.3 * U @ Vt]
    for m in matrices:
        s = np.linalg.svd(m, compute_uv=False)
        np.testing.assert_allclose(np.array(inverse(m.ravel()), dtype=float) @ m, np.eye(3), atol=1e-8 * s[0] / s[-1])
        assert s_max(m.ravel()) == pytest.approx(s[0], rel=1e-12)
        assert s_min(m.ravel()) == pytest.approx(s[-1], rel=1e-8)


def test_urdf_export_imports_back_to_the_same_arm(tmp_path):
    from derive.urdf_import import import_arm

    for name in ("default", "hanging"):
        s = am.load_scenario(name)
        path = tmp_path / f"{name}.urdf"
        path.write_text(to_urdf(s))
        d, p_b, lengths = import_arm(path, "copy")
        shipped = load(ARMS_DIR / f"{s.arm}.toml")
        assert d.axes == shipped.axes and d.directions == shipped.directions
        np.testing.assert_allclose(p_b, s.plant.p_b, atol=1e-15)
        np.testing.assert_allclose(lengths, s.plant.l, atol=1e-15)


ROTATED = """<robot name="rotated">
<link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="tool"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
  <origin xyz="0.05 0 -0.02" rpy="0.3 0 0.2"/><axis xyz="0 0 1"/>
  <limit effort="1" velocity="1" lower="-3" upper="3"/></joint>
<joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
  <origin xyz="0 0 0.1" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
  <limit effort="1" velocity="1" lower="-3" upper="3"/></joint>
<joint name="j3" type="continuous"><parent link="b"/><child link="c"/>
  <origin xyz="0.2 0 0" rpy="0 0 0.4"/><axis xyz="0 0.6 0.8"/></joint>
<joint name="mount" type="fixed"><parent link="c"/><child link="tool"/>
  <origin xyz="0.15 0.01 0" rpy="0.1 0.2 0.3"/></joint>
</robot>
"""


def test_urdf_import_keeps_the_forward_kinematics_of_a_chain_with_rotated_origins(tmp_path, rng):
    """Origins with rpy are folded into axes and directions: the imported chain puts the tip where
    yourdfpy's own forward kinematics does, at random joint angles."""
    import yourdfpy

    from derive.urdf_import import import_arm

    path = tmp_path / "rotated.urdf"
    path.write_text(ROTATED)
    d, p_b, lengths = import_arm(path, "rotated")
    robot = yourdfpy.URDF.load(str(path), load_meshes=False)
    for _ in range(10):
        q = rng.uniform(-2, 2, 3)
        robot.update_cfg(q)
        expected = robot.get_transform("tool", "base")[:3, 3]
        np.testing.assert_allclose(_chain(d, q, lengths, p_b), expected, atol=1e-12)


def test_urdf_import_command_writes_an_arm_file_that_parses(tmp_path, capsys):
    """python -m derive.urdf_import as a user types it: the printed file is an arm description
    whose comments give the chain's p_b and lengths."""
    from derive.urdf_import import main

    path = tmp_path / "hanging.urdf"
    path.write_text(to_urdf(am.load_scenario("hanging")))
    assert main([str(path), "copy"]) == 0
    text = capsys.readouterr().out
    d = parse("copy", tomllib.loads(text))
    assert d.axes == load(ARMS_DIR / "hanging.toml").axes
    assert "#   p_b = [0.0, 0.0, -0.05]" in text and "#   l = [0.1, 0.2, 0.2]" in text


def test_urdf_import_refuses_what_is_not_a_three_joint_chain(tmp_path):
    from derive.urdf_import import main

    path = tmp_path / "two.urdf"
    path.write_text(ROTATED.replace('type="continuous"', 'type="fixed"'))
    assert main([str(path), "two"]) == 2
    path.write_text("<robot")
    assert main([str(path), "broken"]) == 2


def test_numerical_inverse_kinematics_of_the_hanging_arm(rng):
    """Newton from the arm's seed reaches targets around the reference, continuation keeps the
    branch (small steps in q for small steps in the target), and an unreachable target is named."""
    s = am.load_scenario("hanging")
    q0 = s.initial.nominal[6:9]
    centre = arm(q0, s.plant, "hanging").f_kin[0]
    path = centre + np.column_stack(
        [0.03 * np.sin(np.linspace(0, 6, 200)), 0.04 * np.cos(np.linspace(0, 6, 200)), 0 * np.ones(200)]
    )
    q = inverse_kinematics(path, s.plant, name="hanging", seed=q0)
    np.testing.assert_allclose(arm(q, s.plant, "hanging").f_kin, path, atol=1e-12)
    assert np.abs(np.diff(q, axis=0)).max() < 0.05
    with pytest.raises(Unreachable, match="out of reach of arm 'hanging'"):
        inverse_kinematics(centre + [1.0, 0, 0], s.plant, name="hanging")


def test_an_unknown_arm_is_refused_with_the_list():
    with pytest.raises(am.ScenarioError, match=r"'arm' must be one of \['paper', 'hanging'\]"):
        replace(am.load_scenario("default"), arm="tentacle")


def test_hanging_simulates_through_main_and_writes_its_arm(capsys, tmp_path):
    code, out, err = run_cli(
        ["simulate", "hanging", "--out", str(tmp_path / "h"), "--duration", "2", "--no-plots"], capsys
    )
    assert code == 0, err
    with np.load(tmp_path / "h" / "results.npz") as data:
        assert str(data["arm"]) == "hanging"
    code, out, err = run_cli(["animate", str(tmp_path / "h"), "--out", str(tmp_path / "h.gif"), "--fps", "2"], capsys)
    assert code == 0, err


def test_hanging_lane_core_runs_as_the_scalar_core():
    """The hanging arm's lane steps give the scalar core's statuses and metrics, run for run."""
    from aerialmanip_cg.runs import lane_cores, run_outcomes

    if not lane_cores():
        pytest.skip("no lane core on this machine")
    s = am.load_scenario("hanging")
    s = replace(s, simulation=replace(s.simulation, duration=2.0, transient=0.5))
    runs = [(s, s.initial.draw(k)) for k in range(8)]
    lane = run_outcomes(runs, {"ee_error_max": 0.05}, lanes=next(iter(lane_cores())))
    scalar = run_outcomes(runs, {"ee_error_max": 0.05}, lanes=1)
    assert list(lane.status) == list(scalar.status)
    for name, values in scalar.metrics.items():
        np.testing.assert_allclose(lane.metrics[name], values, rtol=1e-12, err_msg=name)


def test_results_of_an_arm_this_core_lacks_are_refused_by_name(capsys, tmp_path):
    """A results.npz whose arm the core does not serve: animate exits 2 naming it, writes nothing."""
    code, _, err = run_cli(["simulate", "hanging", "--out", tmp_path / "h", "--duration", "1", "--no-plots"], capsys)
    assert code == 0, err
    npz = tmp_path / "h" / "results.npz"
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["arm"] = np.array("tentacle")
    np.savez(npz, **arrays)
    code, _, err = run_cli(["animate", tmp_path / "h", "--out", tmp_path / "h.gif"], capsys)
    assert code == 2 and "'tentacle'" in err and "Traceback" not in err
    assert not (tmp_path / "h.gif").exists()
