"""Closed-loop runs: convergence, the paper's qualitative result, accuracy, guards, reproducibility."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from oracle import Oracle
from scipy.integrate import solve_ivp

import aerialmanip_cg as am
from aerialmanip_cg import _core
from aerialmanip_cg.core import FUNCTIONS, qualified
from aerialmanip_cg.scenario import Reference, Wind
from aerialmanip_cg.simulation import LEFT_Q, closed_loop_params, simulate


def calm(scenario, **sim):
    """No wind and a constant reference at the nominal end-effector point."""
    return replace(
        scenario,
        wind=Wind(),
        reference=replace(scenario.reference, sines=()),
        simulation=replace(scenario.simulation, **sim),
    )


def test_asymptotic_tracking_without_disturbances(default):
    """Proposition 3's last remark: with d = d_e = d_w = 0 and zero jerk the errors vanish."""
    s = calm(default, duration=60.0, output_every=50)
    res = simulate(s)
    assert res.status.ok, res.status.reason
    ee = np.linalg.norm(res.end_effector_error[-1])
    uav = np.linalg.norm(res.uav_error[-1])
    assert ee < 1e-6 and uav < 1e-6, f"final errors: end-effector {ee:.2e} m, UAV {uav:.2e} m"
    # and it got there from a real initial error
    assert np.linalg.norm(res.end_effector_error[0]) > 1e-2


def test_wind_errors_are_bounded_and_end_effector_beats_uav(default):
    res = simulate(default)
    assert res.status.ok, res.status.reason
    after = res.t >= default.simulation.transient
    ee = np.linalg.norm(res.end_effector_error[after], axis=1)
    uav = np.linalg.norm(res.uav_error[after], axis=1)
    assert ee.max() < 0.02 and uav.max() < 0.1
    assert np.sqrt(np.mean(ee**2)) < 0.5 * np.sqrt(np.mean(uav**2))  # Section 4: e-e tracking is better
    assert res.cond_J.max() < default.limits.K_Q
    assert np.abs(res.w[:, 0:3]).max() > 0.1  # the wind was really on


def test_rk4_agrees_with_accurate_solution(default):
    """RK4 at the default step against DOP853 at rtol 1e-10 on the compiled right-hand side."""
    res = simulate(default, output_every=1)
    index = FUNCTIONS[qualified(f"cl_rhs_{default.gains.saturation}")][0]
    params = closed_loop_params(default)
    sizes = FUNCTIONS[qualified(f"cl_rhs_{default.gains.saturation}")][2]

    def rhs(t, x):
        outs = [np.empty(n) for n in sizes]
        _core.call(index, 1, (np.array([t]), x, params), tuple(outs))
        return outs[0]

    ref = solve_ivp(
        rhs,
        (0.0, default.simulation.duration),
        res.x[0],
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
        t_eval=res.t[::50],
        dense_output=False,
    )
    assert ref.success
    diff = np.abs(res.x[::50, 0:3] - ref.y[0:3].T).max()
    oracle = Oracle(default.plant)  # the end-effector from independent kinematics
    ee_diff = np.abs(res.p_e[::50] - np.array([oracle.end_effector(y)[0] for y in ref.y.T])).max()
    assert diff < 1e-6, f"UAV position differs by {diff:.2e} m"
    assert ee_diff < 1e-6, f"end-effector position differs by {ee_diff:.2e} m"


def test_bs23_matches_rk4(default):
    """The ode23 pair (max step 0.01 s, as in Section 4) tracks the same trajectory."""
    sim = replace(default.simulation, integrator="bs23", step=1e-3, max_step=0.01, rtol=1e-6, atol=1e-9)
    res = simulate(replace(default, simulation=sim))
    ref = simulate(default)
    assert res.status.ok and res.rejected_steps >= 0
    np.testing.assert_allclose(res.t[-1], ref.t[-1])
    assert np.abs(res.x[-1, 0:9] - ref.x[-1, 0:9]).max() < 1e-4
    assert np.diff(res.t).max() <= 0.01 * default.simulation.output_every + 1e-12


def test_leaving_q_stops_with_the_reason_at_the_right_time(default):
    """A reference that drives the elbow towards straight: the run stops when cond J crosses K_Q."""
    ref = Reference(p_e0=default.reference.p_e0, sines=(am.scenario.Sine("x", 0.4, 0.05),))
    s = replace(calm(default, duration=10.0, output_every=1), reference=ref)
    res = simulate(s)
    assert res.status.code == LEFT_Q
    assert "left Q" in res.status.reason
    assert res.cond_J[-1] > s.limits.K_Q >= res.cond_J[-2]
    assert res.status.t == pytest.approx(res.t[-1]) and 0.0 < res.status.t < 10.0


def test_same_seed_same_run_bit_for_bit(default):
    a, b = simulate(default, seed=3), simulate(default, seed=3)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)
    c = simulate(default, seed=4)
    assert not np.array_equal(a.x[0], c.x[0])


def test_batch_of_scenarios_in_threads_equals_serial(default):
    scenarios = [replace(default, initial=replace(default.initial, seed=k)) for k in range(4)]
    parallel = simulate(scenarios, workers=2, duration=2.0)
    for s, p in zip(scenarios, parallel, strict=True):
        np.testing.assert_array_equal(p.x, simulate(s, duration=2.0).x)


def test_output_every_one_records_every_step(default):
    res = simulate(default, duration=0.1, output_every=1)
    assert len(res.t) == res.steps + 1
    np.testing.assert_allclose(np.diff(res.t), default.simulation.step)


def test_paper_scenario_reports_cleanly(paper):
    res = simulate(paper)
    assert not res.status.ok and res.status.reason
    assert np.all(np.isfinite(res.x))


def test_cli_writes_results_and_exit_codes(root, tmp_path):
    out = tmp_path / "run"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "aerialmanip_cg.cli",
            "simulate",
            str(root / "scenarios/default.toml"),
            "--out",
            str(out),
            "--duration",
            "2",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    names = sorted(p.name for p in out.iterdir())
    assert {"results.npz", "results.csv", "summary.json"} <= set(names)
    assert len([n for n in names if n.endswith(".png")]) == 10  # Figures 4-9 and four more
    data = np.load(out / "results.npz")
    assert data["x"].shape[1] == 18 and data["u"].shape[1] == 7 and data["r"].shape[1] == 13
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"]["ok"] and summary["simulated_time_s"] == pytest.approx(2.0)
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header.startswith("t [s],p_x [m]") and "tau_q1 [N m]" in header

    paper = subprocess.run(
        [
            sys.executable,
            "-m",
            "aerialmanip_cg.cli",
            "simulate",
            str(root / "scenarios/paper.toml"),
            "--out",
            str(tmp_path / "p"),
            "--no-plots",
        ],
        capture_output=True,
        text=True,
    )
    assert paper.returncode == 1 and "left Q" in paper.stdout


@pytest.mark.parametrize(
    "content, message",
    [("[plant]\nM = 1\n", "missing key"), ("not toml at all [", "not valid TOML"), (None, "cannot read")],
)
def test_cli_bad_scenarios_exit_2(tmp_path, content, message):
    path = tmp_path / "s.toml"
    if content is not None:
        path.write_text(content)
    run = subprocess.run(
        [sys.executable, "-m", "aerialmanip_cg.cli", "simulate", str(path)], capture_output=True, text=True
    )
    assert run.returncode == 2
    assert message in run.stderr and "Traceback" not in run.stderr


def test_closed_loop_agrees_with_independent_numpy_implementation(root, default):
    """Controller, reference and wind written again in NumPy (benchmarks/numpy_closed_loop.py),
    on the oracle's model (4): the compiled closed loop follows the same trajectory."""
    sys.path.insert(0, str(root / "benchmarks"))
    from numpy_closed_loop import NumpyClosedLoop

    res = simulate(default, duration=2.0, output_every=50)
    baseline = NumpyClosedLoop(default)
    ref = solve_ivp(baseline.rhs, (0.0, 2.0), res.x[0], method="DOP853", rtol=1e-10, atol=1e-12, t_eval=res.t)
    assert ref.success
    assert np.abs(ref.y[0:9].T - res.x[:, 0:9]).max() < 1e-6
