"""Model mismatch: the controller computes with [controller_model], the plant is [plant]; the
run's metrics are computed in C and equal those of its recorded trajectory."""

import math

import numpy as np
import pytest
from oracle import Oracle

import aerialmanip_cg as am
from aerialmanip_cg.controller import control_with_diagnostics

MODEL = """
[controller_model]
M = 1.07
m = 0.11
p_b = [0.1, 0.1, 0.005]
"""


@pytest.fixture(scope="module")
def mismatched(root, tmp_path_factory):
    path = tmp_path_factory.mktemp("mismatch") / "mismatch.toml"
    path.write_text((root / "scenarios" / "default.toml").read_text() + MODEL)
    return am.load_scenario(path)


def test_controller_model_table_overrides_only_its_keys(mismatched, default):
    model, plant = mismatched.controller_model, mismatched.plant
    assert (model.M, model.m) == (1.07, 0.11) and model.p_b.tolist() == [0.1, 0.1, 0.005]
    assert np.array_equal(model.J_uav, plant.J_uav) and np.array_equal(model.l, plant.l) and model.g == plant.g
    assert plant.values() == default.plant.values()
    assert default.controller_model is default.plant  # no table: the controller knows the plant


def test_recorded_input_is_the_controller_of_the_model(mismatched):
    res = am.simulate(mismatched, duration=2.0, output_every=1)
    assert res.status.ok, res.status.reason
    s = mismatched
    u_model, _ = control_with_diagnostics(res.x, res.r, s.gains, s.controller_model, s.limits)
    u_plant, _ = control_with_diagnostics(res.x, res.r, s.gains, s.plant, s.limits)
    scale = np.abs(res.u).max(axis=0)
    assert np.abs(res.u - u_model).max(axis=0).max() <= 1e-12 * scale.max()
    # and the plant's own controller would differ: the feed-forward (M + m) g alone by 0.29 N
    assert np.abs(res.u[:, 3] - u_plant[:, 3]).min() > 0.2


def test_recorded_end_effector_is_the_true_one(mismatched):
    """The diagnostics' p_e comes from the true arm (l of [plant]), by the independent model."""
    res = am.simulate(mismatched, duration=1.0, output_every=5)
    truth = Oracle(mismatched.plant)
    model = Oracle(mismatched.controller_model)
    p_true = np.array([truth.end_effector(x)[0] for x in res.x])
    p_model = np.array([model.end_effector(x)[0] for x in res.x])
    assert np.abs(res.p_e - p_true).max() < 1e-12
    assert np.abs(res.p_e - p_model).max() > 1e-3


def _metrics_from_trajectory(res, transient):
    keep = res.t >= transient
    ee = np.linalg.norm(res.end_effector_error[keep], axis=1)
    uav = np.linalg.norm(res.uav_error[keep], axis=1)
    return {
        "ee_error_max": ee.max(),
        "ee_error_rms": math.sqrt(np.mean(ee**2)),
        "uav_error_max": uav.max(),
        "uav_error_rms": math.sqrt(np.mean(uav**2)),
        "thrust_max": res.u[keep, 3].max(),
        "cond_J_max": res.cond_J[keep].max(),
        "v_c_min": res.v_c_norm[keep].min(),
    }


@pytest.mark.parametrize("integrator", ["rk4", "bs23"])
def test_c_metrics_equal_the_trajectory_metrics(mismatched, integrator):
    from dataclasses import replace

    s = replace(mismatched, simulation=replace(mismatched.simulation, integrator=integrator, duration=8.0))
    res = am.simulate(s, output_every=1)
    assert res.status.ok
    expected = _metrics_from_trajectory(res, s.simulation.transient)
    for key, value in expected.items():
        assert res.metrics[key] == pytest.approx(value, rel=1e-12), key


def test_metrics_of_a_run_that_stops_before_the_transient_are_nan(default):
    from dataclasses import replace

    s = replace(default, limits=replace(default.limits, K_Q=1.5))  # the start pose is outside Q
    res = am.simulate(s)
    assert not res.status.ok and res.status.t < s.simulation.transient
    assert all(math.isnan(v) for k, v in res.metrics.items() if k != "guard_margin")
    # The guard margin counts every step: the pose it started from is already outside Q.
    assert (
        res.metrics["guard_margin"] == pytest.approx((1.5 - res.cond_J[-1]) / 1.5) and res.metrics["guard_margin"] < 0
    )


def _downward(default):
    """The UAV 5 m above p* with a UAV feedback stronger than the weight: kappa_z = lambda2 > (M + m) g."""
    from dataclasses import replace

    gains = replace(default.gains, eps=1.0, lambda2_star=20.0, eps_bar=0.01)
    return replace(default, gains=gains, reference=replace(default.reference, p=np.array([0.0, 0.0, -5.0])))


def test_downward_v_c_stops_the_run_with_its_reason(default):
    res = am.simulate(_downward(default), duration=1.0)
    assert res.status.reason.startswith("v_c points down"), res.status.reason
    # the driver's verdict agrees with the controller's own v_c at the last point
    s = _downward(default)
    _, diag = control_with_diagnostics(res.x[-1], res.r[-1], s.gains, s.controller_model, s.limits)
    assert abs(diag[-2]) >= math.pi / 2
