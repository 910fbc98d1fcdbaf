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
from aerialmanip_cg.scenario import ScenarioError
from aerialmanip_cg.urdf import _number as urdf_number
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
    # core.ARMS holds the compiled arms first, then any user's arm this process loaded.
    assert list(am.core.ARMS)[: len(SHIPPED)] == list(SHIPPED)
    assert list(dict.fromkeys(arm for arm, _ in am.core.COMPILED_PAIRS)) == list(SHIPPED)
    for name in SHIPPED:
        d = load(ARMS_DIR / f"{name}.toml")
        compiled = am.core.ARMS[name]
        assert compiled["axes"] == d.axes and compiled["directions"] == d.directions and compiled["seed"] == d.seed


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["joints"].pop(), "exactly three"),
        (lambda d: d["joints"][1].update(axis=[0, 2, 0]), "unit vector"),
        (lambda d: d["joints"][1].update(axis=[0, True, 0]), "list of 3 finite numbers"),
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
    for m in _hard_matrices(rng):
        s = np.linalg.svd(m, compute_uv=False)
        np.testing.assert_allclose(np.array(inverse(m.ravel()), dtype=float) @ m, np.eye(3), atol=1e-8 * s[0] / s[-1])
        _assert_extreme_singular_values(s_max(m.ravel()), s_min(m.ravel()), s)


def _hard_matrices(rng) -> list[np.ndarray]:
    """Random 3x3 matrices and, each under 20 random rotations, the poses where closed forms
    break: isotropic (three equal singular values, an arm's best pose), near-isotropic (equal to
    1e-8 relative), two equal, near-singular (1e-7 and 1e-10 of the largest)."""
    spectra = (
        [0.3] * 3,
        [0.3, 0.3 * (1 + 1e-8), 0.3 * (1 - 1e-8)],
        [1.0, 0.5, 0.5],
        [2.0, 1.0, 1e-7],
        [1.0, 0.7, 1e-10],
    )
    out = [rng.normal(size=(3, 3)) for _ in range(30)]
    for _ in range(20):
        U, _, Vt = np.linalg.svd(rng.normal(size=(3, 3)))
        out += [U @ np.diag(sv) @ Vt for sv in spectra]
    return out


def _assert_extreme_singular_values(s_max: float, s_min: float, s: np.ndarray) -> None:
    """Against NumPy's SVD, finite and never NaN, to what the closed form can promise: a few eps of
    |J| (the matrix itself is only that exact), and at a double root distinct from the third
    (two equal singular values) sqrt(eps) of the spectrum's width, where acos of the cubic's
    angle has an infinite slope. Isotropic and near-isotropic J are not such a case: their width
    is zero or 1e-8 of |J|."""
    assert np.isfinite(s_max) and np.isfinite(s_min)
    width = s[0] - s[-1]
    double = min(s[0] - s[1], s[1] - s[2]) < 1e-6 * width
    tol = 1e-11 * s[0] + (1e-7 * width if double else 0.0)
    assert abs(s_max - s[0]) <= tol and abs(s_min - s[-1]) <= tol, (s_max, s_min, s)
    if s[-1] < 1e-6 * s[0] and not double:
        # Near-singular: sigma_min = |det J| / sqrt(lambda_max lambda_mid) keeps its relative
        # digits, to the rounding of det J's terms (a few eps of |J|^3 against |det J| = 7e-11).
        assert s_min == pytest.approx(s[-1], rel=1e-3)


LANE_PRAGMAS = {"avx2": ('#pragma GCC target("avx2,fma")', 4), "avx512": ('#pragma GCC target("avx512f,avx512dq")', 8)}


def test_general_singular_values_in_generated_c(rng, tmp_path):
    """The general sigma_max and sigma_min as the C emitter writes them for an arm without the
    planar block, compiled here: the scalar function, and the lane form on every instruction set
    this CPU runs (as the lane core builds it: target pragma, O3, glibc's vector math), on the
    hard matrices against NumPy's SVD."""
    import ctypes
    import subprocess

    import casadi as ca

    from aerialmanip_cg.runs import lane_cores
    from derive.c_emitter import DOUBLE, emit_function, emit_lane_function, lane_math_declarations
    from derive.sympy_to_casadi import Translator

    M = sp.Matrix(3, 3, sp.symbols("m0:9", real=True))
    j = ca.SX.sym("j", 9)
    translate = Translator(dict(zip(M, ca.vertsplit(j), strict=True)))
    _, s_max, s_min = _general_inverse(M)
    f = ca.Function("svd", [j], [ca.vertcat(translate.expr(s_max), translate.expr(s_min))], ["j"], ["s"])
    scalar = emit_function(f, "svd_scalar", DOUBLE).code
    source = [f"#include <math.h>\n{scalar}", "void scalar_n(const double *j, double *s, long n) {",
              "  long k; for (k = 0; k < n; ++k) svd_scalar(j + 9 * k, s + 2 * k);\n}"]  # fmt: skip
    cores = lane_cores()
    for isa, (pragma, lanes) in LANE_PRAGMAS.items():
        if lanes not in cores:
            continue
        lane = emit_lane_function(f, f"svd_{isa}", str(lanes)).code
        source += [
            f'#pragma GCC push_options\n{pragma}\n#pragma GCC optimize("O3", "no-trapping-math")',
            lane,
            f"void {isa}_n(const double *j, double *s, long n) {{",
            f"  double in[9][{lanes}], out[2][{lanes}]; long k; int i, l;",
            f"  for (k = 0; k < n; k += {lanes}) {{",
            f"    for (i = 0; i < 9; ++i) for (l = 0; l < {lanes}; ++l) in[i][l] = j[9 * (k + l) + i];",
            f"    svd_{isa}(in, out);",
            f"    for (i = 0; i < 2; ++i) for (l = 0; l < {lanes}; ++l) s[2 * (k + l) + i] = out[i][l];",
            "  }\n}\n#pragma GCC pop_options",
        ]
    c_file, lib = tmp_path / "svd.c", tmp_path / "libsvd.so"
    c_file.write_text(lane_math_declarations() + "\n" + "\n".join(source) + "\n")
    subprocess.run(
        ["cc", "-O2", "-std=c99", "-fno-math-errno", "-fopenmp-simd", "-fPIC", "-shared", str(c_file), "-o", str(lib),
         "-lmvec", "-lm"],
        check=True,
    )  # fmt: skip
    so = ctypes.CDLL(str(lib))
    matrices = _hard_matrices(rng)
    matrices += matrices[: -len(matrices) % 8]  # whole lane widths
    batch = np.ascontiguousarray([m.T.ravel() for m in matrices])  # CasADi's column-major order
    pointer = ctypes.POINTER(ctypes.c_double)
    for name in ["scalar", *(isa for isa, (_, lanes) in LANE_PRAGMAS.items() if lanes in cores)]:
        out = np.empty((len(matrices), 2))
        getattr(so, f"{name}_n")(
            batch.ctypes.data_as(pointer), out.ctypes.data_as(pointer), ctypes.c_long(len(matrices))
        )
        for m, (hi, lo) in zip(matrices, out, strict=True):
            _assert_extreme_singular_values(hi, lo, np.linalg.svd(m, compute_uv=False))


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
    with pytest.raises(am.ScenarioError, match=r"'arm' must be one of \['paper', 'hanging'[\],]"):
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


def test_massless_links_have_no_inertia_in_any_direction():
    """A link off its frame's axes needs its inertia given only when it has mass: a massless one
    has none, whatever its direction and length (0 * inf included)."""
    from aerialmanip_cg.scenario import Links

    tilted = [[0.0, 0.6, 0.8], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    np.testing.assert_array_equal(Links(mass=np.zeros(3)).moments(np.array([0.1, 0.2, 1e160]), tilted), 0.0)
    with pytest.raises(ScenarioError, match="off its frame's axes"):
        Links(mass=np.array([0.01, 0.0, 0.0])).moments(np.array([0.1, 0.2, 0.2]), tilted)


def test_urdf_export_refuses_values_that_overflow(default):
    """l3 = 1e160 was a valid scenario whose link inertias overflowed in the export; a scenario now
    refuses it, and at the largest length it takes the export is finite. The export still refuses
    what overflows rather than writing nan."""
    from aerialmanip_cg.scenario import Links

    with pytest.raises(ScenarioError, match="beyond 1e"):
        replace(default, plant=replace(default.plant, l=np.array([0.1, 0.2, 1e160])))
    far = replace(default, plant=replace(default.plant, l=np.array([0.1, 0.2, 1e12])))
    text = to_urdf(replace(far, links=Links(mass=np.array([0.01, 0.01, 0.01]))))
    assert "nan" not in text and "inf" not in text
    with pytest.raises(ScenarioError, match="overflows"):
        urdf_number(1e160 * 1e160)


def test_pose_of_an_arm_file_before_any_build(tmp_path, capsys):
    """python -m derive.arms FILE --q ...: the p_e0 of a new arm's initial pose and its cond J,
    against the test's NumPy chain and the SVD of its finite-difference J; a bad file is one line,
    exit 2."""
    from derive import arms as arms_module

    text = """description = "x, y, z"
[[joints]]
axis = [1, 0, 0]
direction = [0, 0, -1]
length = "l1"
[[joints]]
axis = [0, 1, 0]
direction = [1, 0, 0]
length = "l2"
[[joints]]
axis = [0, 0, 1]
direction = [0.6, 0.8, 0]
length = "l3"
"""
    path = tmp_path / "xyz.toml"
    path.write_text(text)
    q, lengths, p_b = [0.3, -0.7, 1.1], [0.1, 0.25, 0.15], [0.05, -0.02, 0.01]
    args = [str(path), "--q", *map(str, q), "--lengths", *map(str, lengths), "--p-b", *map(str, p_b)]
    assert arms_module.main(args) == 0
    out = capsys.readouterr().out
    printed = [float(v) for v in out.split("[", 1)[1].split("]", 1)[0].split(",")]
    d = load(path)
    np.testing.assert_allclose(printed, _chain(d, q, lengths, p_b), rtol=1e-5)
    h = 1e-6
    J = np.column_stack(
        [(_chain(d, np.add(q, h * e), lengths, p_b) - _chain(d, np.subtract(q, h * e), lengths, p_b)) / (2 * h)
         for e in np.eye(3)]
    )  # fmt: skip
    s = np.linalg.svd(J, compute_uv=False)
    assert float(out.split("cond J = ")[1].split()[0]) == pytest.approx(s[0] / s[-1], rel=1e-3)
    path.write_text(text.replace("[0.6, 0.8, 0]", "[0.6, 0.8, 1]"))
    assert arms_module.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "unit vector" in err and "\n" not in err
