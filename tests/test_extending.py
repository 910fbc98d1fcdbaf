"""docs/extending.md as written: its example arm (parsed, derived, against a NumPy chain) and its
example controller (declared, its law against the compiled paper controller, its closed loop flown)."""

import re
import tomllib

import numpy as np
import sympy as sp

from derive.arms import parse
from derive.kinematics import arm_kinematics


def test_the_documented_arm_derives_and_places_its_tip(root, rng):
    text = (root / "docs" / "extending.md").read_text()
    block = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    arm = parse("wrist", tomllib.loads(re.sub(r"^   ", "", block, flags=re.M)))
    q, L = sp.Matrix(sp.symbols("q1:4", real=True)), sp.symbols("l1:4", positive=True)
    kin = arm_kinematics(arm, q, dict(zip(("l1", "l2", "l3"), L, strict=True)), sp.zeros(3, 1))
    f = sp.lambdify([list(q), list(L)], kin.f_kin, "numpy")

    def rot(axis, a):
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K

    lengths = np.array([0.1, 0.2, 0.2])
    for _ in range(10):
        qv = rng.uniform(-2, 2, 3)
        F, tip = np.eye(3), np.zeros(3)
        for i in range(3):
            F = F @ rot(np.array(arm.axes[i]), qv[i])
            tip = tip + F @ np.array(arm.directions[i]) * lengths[i]
        np.testing.assert_allclose(np.ravel(f(qv, lengths)), tip, atol=1e-15)


def test_the_documented_pose_command_prints_what_the_page_says(root, tmp_path, capsys):
    """Step 3's `python -m derive.arms` line on the page's arm prints the page's two comment lines,
    and the pose it recommends lies in the default's Q (cond J < K_Q = 2.5)."""
    from derive import arms

    text = (root / "docs" / "extending.md").read_text()
    block = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    (tmp_path / "wrist.toml").write_text(re.sub(r"^   ", "", block, flags=re.M))
    command = re.search(r"python -m derive.arms wrist.toml (.*)\n((?:   # .*\n)+)", text)
    args = [str(tmp_path / "wrist.toml"), *command.group(1).split()]
    assert arms.main(args) == 0
    printed = capsys.readouterr().out.splitlines()
    documented = [line.strip().removeprefix("# ") for line in command.group(2).splitlines()]
    assert printed == documented
    assert float(printed[1].split("cond J = ")[1].split()[0]) < 2.5


def documented_controller(root):
    """The module of "Add your controller", run as written, its CONTROLLER checked."""
    from derive.controllers import check

    text = (root / "docs" / "extending.md").read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    namespace: dict = {}
    exec(compile(block, "ee_integral.py", "exec"), namespace)  # noqa: S102
    return check(namespace["CONTROLLER"], "ee_integral")


def test_the_documented_controller_declares_and_computes_its_law(root, rng, default, derived_model):
    """The documented law is the compiled paper controller with the end-effector target moved by
    k_Ie xi_e (clipped to xi_e_max), with xi_e_dot = p_e - p_e*."""
    import casadi as ca

    import aerialmanip_cg as am
    from derive import layout
    from derive.plant import BoundModel
    from derive.saturation import SATURATIONS

    controller = documented_controller(root)
    assert controller.gain_names[-2:] == ("k_Ie", "xi_e_max") and controller.n_states == 3

    x, c, r = ca.SX.sym("x", 18), ca.SX.sym("c", 3), ca.SX.sym("r", 13)
    gains, plant, limits = ca.SX.sym("g", len(controller.gains)), ca.SX.sym("p", 15), ca.SX.sym("lim", 3)
    bm = BoundModel(derived_model, x, ca.SX.zeros(7), ca.SX.zeros(9), plant)
    out = controller.evaluate(bm, c, r, gains, limits, SATURATIONS["quadratic"])
    law = ca.Function("law", [x, c, r, gains, plant, limits], [out.u, out.diagnostics, out.c_dot])

    k_ie, xi_max = 0.5, 0.05
    g = np.array([*default.gains.values().values(), k_ie, xi_max])
    lim = np.array([getattr(default.limits, n) for n in layout.LIMITS])
    p = am.plant.plant_vector(default.plant)
    for _ in range(20):
        xv = default.initial.nominal + rng.normal(0, [0.1] * 3 + [0.05] * 6 + [0.2] * 9)
        rv = default.reference.at_rest() + rng.normal(0, 0.02, 13)
        cv = rng.uniform(-2 * xi_max, 2 * xi_max, 3)
        u, diag, c_dot = (v.full().ravel() for v in law(xv, cv, rv, g, p, lim))
        moved = rv.copy()
        moved[0:3] -= k_ie * np.clip(cv, -xi_max, xi_max)
        u_paper, diag_paper = am.controller.control_with_diagnostics(
            xv, moved, default.gains, default.plant, default.limits
        )
        np.testing.assert_allclose(u, u_paper, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(diag, diag_paper, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c_dot, diag_paper[0:3] - rv[0:3], rtol=0, atol=1e-14)


def test_the_documented_controller_flies_its_closed_loop(root, default, derived_model):
    """The closed loop step 2 generates, the sampled RK4 step with the controller's states after
    the plant's, flown in CasADi for a second of the default run: the integrators are the sum of
    h (p_e - p_e*) over the steps, clipped to xi_e_max, and the UAV stays near its target."""
    import casadi as ca

    from aerialmanip_cg.simulation import closed_loop_params
    from derive.closed_loop import n_closed_loop_params, rk4_step_sampled
    from derive.saturation import SATURATIONS

    controller = documented_controller(root)
    t, h = ca.SX.sym("t"), ca.SX.sym("h")
    x = ca.SX.sym("x", 18 + controller.n_states)
    params = ca.SX.sym("params", n_closed_loop_params(controller))
    x_next, first = rk4_step_sampled(derived_model, controller, t, h, x, params, SATURATIONS["quadratic"])
    step = ca.Function("step", [t, h, x, params], [x_next, first.r, first.diagnostics])
    k_ie, xi_max = 0.5, 0.05
    values = np.concatenate([closed_loop_params(default), [k_ie, xi_max]])  # the paper's gains, then its own
    h_step = default.simulation.step
    state = np.concatenate([default.initial.draw(), np.zeros(3)])
    expected = np.zeros(3)
    for k in range(int(round(1.0 / h_step))):
        nxt, r, diag = (v.full().ravel() for v in step(k * h_step, h_step, state, values))
        expected = np.clip(expected + h_step * (diag[0:3] - r[0:3]), -xi_max, xi_max)
        state = nxt
        np.testing.assert_allclose(state[18:], expected, rtol=0, atol=1e-15)
    assert np.abs(expected).max() > 1e-4 and np.isfinite(state).all()
    assert np.linalg.norm(state[0:3] - default.reference.p) < 0.3


def test_the_pages_steps_as_written(root, tmp_path):
    """Steps 3 and 4 of both walk-throughs, from a folder outside the source tree with a fresh
    cache, as an installed package runs them: the page's files, its scenario edits (on a copy of
    the default scenario), simulate (which builds the pair) and firmware."""
    import json
    import os
    import subprocess
    import sys

    import tomlkit

    text = (root / "docs" / "extending.md").read_text()
    blocks = [re.sub(r"^   ", "", b, flags=re.M) for b in re.findall(r"```toml\n(.*?)```", text, re.S)]
    folder = tmp_path / "work"
    folder.mkdir()
    (folder / "wrist.toml").write_text(blocks[0])
    (folder / "ee_integral.py").write_text(re.search(r"```python\n(.*?)```", text, re.S).group(1))
    scenario = tomlkit.parse((root / "scenarios" / "default.toml").read_text())
    for edits in (tomllib.loads(b) for b in blocks[1:3]):
        for key, value in edits.items():
            if isinstance(value, dict):
                scenario[key].update(value)
            else:
                scenario[key] = value
    (folder / "my_wrist.toml").write_text(tomlkit.dumps(scenario))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"AERIALMANIP_CG_CACHE": str(tmp_path / "cache")}
    exe = str(__import__("pathlib").Path(sys.executable).parent / "aerialmanip-cg")

    def cli(*args):
        return subprocess.run([exe, *args], cwd=folder, env=env, capture_output=True, text=True, timeout=900)

    res = cli("simulate", "my_wrist.toml", "--duration", "2", "--no-plots")
    assert res.returncode == 0, res.stderr
    assert "building arm 'wrist' x controller 'ee_integral' (first use; cached in" in res.stderr
    run = np.load(folder / "out" / "my_wrist" / "results.npz")
    assert run["controller_states"].shape[1] == 3 and np.isfinite(run["x"]).all()
    # The user's pair in the air: its generated steppers have the drag (docs/air.md).
    scenario["name"] = "my_wrist_air"
    scenario["wind"] = {"model": "dryden", "mean_speed": 1.0, "severity": "light", "altitude": 10.0}
    scenario["plant"]["drag"] = {"rotor": [0.01, 0.01, 0.0], "body": [0.02, 0.02, 0.04], "ee": 0.001}
    (folder / "my_wrist_air.toml").write_text(tomlkit.dumps(scenario))
    res = cli("simulate", "my_wrist_air.toml", "--duration", "2", "--no-plots")
    assert res.returncode in (0, 1) and "Traceback" not in res.stderr, res.stderr
    air_run = np.load(folder / "out" / "my_wrist_air" / "results.npz")
    assert air_run["air"].shape == (air_run["t"].size, 3) and np.abs(air_run["w"][:, 0:3]).max() > 0.01
    res = cli("firmware", "my_wrist.toml", "--out", "firmware")
    assert res.returncode == 0, res.stderr
    units = sorted(p.name for p in (folder / "firmware").iterdir())
    assert units == [f"{p}_wrist_ee_integral_controller.{e}" for p in ("amcg32", "amcg") for e in ("c", "h")]
    header = (folder / "firmware" / "amcg_wrist_ee_integral_controller.h").read_text()
    assert "AMCG_WRIST_EE_INTEGRAL_SCENARIO_SHA256" in header
    compile_line = next(line for line in res.stdout.splitlines() if "(double)" in line).split(": ", 1)[1]
    assert subprocess.run(compile_line.split() + ["-o", str(tmp_path / "u.o")], cwd=folder).returncode == 0
    # The pair's float unit, with its three states, on the emulated Cortex-M4F in closed loop.
    res = cli("pil", "my_wrist.toml", "--duration", "2", "--json", "--out", "pil")
    assert res.returncode == 0, res.stderr
    pil = json.loads(res.stdout)
    assert pil["same_verdict"] and pil["same_verdict_as_model"] and pil["difference"]["x"] < 1e-4
    assert pil["by_kind"]["unit"] > 0 and pil["stack_bytes"] <= pil["stack_static_bytes"]
    states = np.load(folder / "pil" / "results.npz")["controller_states"]
    assert states.shape == (501, 3) and np.abs(states).max() > 0
