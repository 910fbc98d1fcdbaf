"""Campaigns: reproducible by run index across workers, chunks and backends; resume after Ctrl-C;
replay; the statistics against independent formulas; named errors for bad files."""

import math
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import aerialmanip_cg as am
from aerialmanip_cg.campaign import CampaignError, load_campaign, replay, run_campaign
from aerialmanip_cg.campaign.analysis import failure_interval, first_order_sobol
from aerialmanip_cg.campaign.design import unit_design, values_of
from aerialmanip_cg.campaign.engine import run_setup
from aerialmanip_cg.simulation import METRICS

SHORT = {"duration = 20.0": "duration = 3.0", "transient = 5.0": "transient = 1.0"}

SPEC = """
scenario = "short.toml"
runs = {runs}
seed = 3
sampling = "{sampling}"
[dispersions]
"plant.m" = {{ distribution = "uniform", low = 0.09, high = 0.12 }}
"plant.J_uav" = {{ distribution = "uniform", scale = [0.8, 1.2] }}
"controller_model.M" = {{ distribution = "normal", mean = 1.05, std = 0.01 }}
"wind.force_uav" = {{ distribution = "truncnormal", mean = 0.3, std = 0.2, low = 0.0, high = 0.8 }}
"wind.chi0" = {{ distribution = "choice", values = [0.0, 1.5, 3.0] }}
"reference.p_e0[2]" = {{ distribution = "loguniform", low = 0.001, high = 0.02 }}
[failure]
ee_error_max = 0.05
[acceptance]
max_failure_probability = 0.5
"""


def _write(folder, root, runs=48, sampling="random", extra=""):
    text = (root / "scenarios" / "default.toml").read_text()
    for a, b in SHORT.items():
        text = text.replace(a, b)
    (folder / "short.toml").write_text(text)
    path = folder / "campaign.toml"
    path.write_text(SPEC.format(runs=runs, sampling=sampling) + extra)
    return path


@pytest.fixture(scope="module")
def spec(root, tmp_path_factory):
    return _write(tmp_path_factory.mktemp("campaign"), root)


@pytest.fixture(scope="module")
def reference_table(spec):
    return run_campaign(load_campaign(spec), workers=1, chunk_size=7).runs


def test_table_is_identical_across_workers_and_chunks(spec, reference_table, tmp_path):
    campaign = load_campaign(spec)
    two = run_campaign(campaign, workers=2, chunk_size=5, out=tmp_path / "out", figures=False)
    pd.testing.assert_frame_equal(reference_table, two.runs, check_exact=True)
    pd.testing.assert_frame_equal(reference_table, pd.read_parquet(tmp_path / "out" / "runs"), check_exact=True)
    # the table really varies: dispersed values, statuses and metrics differ between runs
    assert reference_table["plant.m"].nunique() == len(reference_table)
    assert set(reference_table.columns[:7]) == {"run", *campaign.parameters}


def test_dask_local_cluster_with_worker_processes(spec, reference_table):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = set(client.run(lambda: __import__("os").getpid()).values())
        res = run_campaign(load_campaign(spec), client=client, chunk_size=11)
    assert len(pids) == 2 and not pids & {__import__("os").getpid()}
    pd.testing.assert_frame_equal(reference_table, res.runs, check_exact=True)


def test_runs_are_reproduced_alone_and_replay_matches_the_row(spec, reference_table, tmp_path):
    """replay runs the scalar core: it gives a scalar campaign's rows exactly, and the lane core's
    (reference_table, when this machine has one) to 1e-9."""
    campaign = load_campaign(spec)
    scalar = run_campaign(campaign, workers=2, chunk_size=16, out=tmp_path, figures=False, lanes=1).runs
    assert (scalar["status"] == reference_table["status"]).all()
    for key in METRICS:
        np.testing.assert_allclose(scalar[key], reference_table[key], rtol=1e-9)
    for run in (0, 17, 47):
        row = scalar.iloc[run]
        res = replay(tmp_path, run)
        assert res.status.t == pytest.approx(row["t_stop"], abs=1e-12)
        assert (res.status.ok) == (row["status"] == "completed")
        for key, value in res.metrics.items():
            assert (math.isnan(value) and math.isnan(row[key])) or value == row[key], key
        # the C metrics against the recorded trajectory, every step after the transient
        keep = (res.t >= campaign.scenario.simulation.transient) & np.all(np.isfinite(res.x), axis=1)
        if keep.any():
            ee = np.linalg.norm(res.end_effector_error[keep], axis=1)
            assert row["ee_error_max"] == pytest.approx(ee.max(), rel=1e-12)
            assert row["ee_error_rms"] == pytest.approx(np.sqrt(np.mean(ee**2)), rel=1e-12)
            assert row["v_c_min"] == pytest.approx(res.v_c_norm[keep].min(), rel=1e-12)


def test_plant_dispersions_leave_the_controller_model(spec):
    campaign = load_campaign(spec)
    values = values_of(campaign, unit_design(campaign, 5, 6))[0]
    s, _ = run_setup(campaign, 5, values)
    base = campaign.scenario
    assert s.plant.m == values["plant.m"] != base.plant.m
    assert np.allclose(s.plant.J_uav, base.plant.J_uav * values["plant.J_uav"])
    assert s.controller_model.m == base.plant.m and np.array_equal(s.controller_model.J_uav, base.plant.J_uav)
    assert s.controller_model.M == values["controller_model.M"] and s.plant.M == base.plant.M
    assert s.wind.force_uav == values["wind.force_uav"] and 0 <= values["wind.force_uav"] <= 0.8
    assert s.reference.p_e0[2] == values["reference.p_e0[2]"] and s.reference.p_e0[0] == base.reference.p_e0[0]


def test_summary_statistics_against_independent_formulas(reference_table, spec):
    campaign = load_campaign(spec)
    res = run_campaign(campaign, workers=2, chunk_size=8)
    s = res.summary
    n, k = s["runs"], s["failures"]
    assert k == int(reference_table["failed"].sum()) and 0 < k < n
    ci = stats.binomtest(k, n).proportion_ci(method="exact")
    assert s["failure_ci"] == pytest.approx([ci.low, ci.high], rel=1e-12)
    # Clopper-Pearson from its definition, beta quantiles
    assert s["failure_ci"] == pytest.approx([stats.beta.ppf(0.025, k, n - k + 1), stats.beta.ppf(0.975, k + 1, n - k)])
    assert s["acceptance"]["passed"] == (s["failure_ci"][1] <= 0.5)
    # a run that stopped early always failed; a completed one failed only past the threshold
    t = reference_table
    stopped = t["status"] != "completed"
    assert t.loc[stopped, "failed"].all()
    assert (t.loc[~stopped, "failed"] == (t.loc[~stopped, "ee_error_max"] > 0.05)).all()
    rho = s["sensitivity_spearman"]["uav_error_max"]["wind.force_uav"]
    assert rho == pytest.approx(stats.spearmanr(t["wind.force_uav"], t["uav_error_max"], nan_policy="omit")[0])
    assert rho > 0.5  # the UAV's error grows with the wind on it
    assert s["percentiles"]["ee_error_max"]["p50"] == pytest.approx(np.nanmedian(t["ee_error_max"]))


def test_failure_interval_at_the_edges():
    """No failure in n runs: [0, 1 - 0.025^(1/n)]; all failed: [0.025^(1/n), 1] (closed forms)."""
    assert failure_interval(0, 50) == pytest.approx((0.0, 1 - 0.025 ** (1 / 50)), rel=1e-12)
    assert failure_interval(50, 50) == pytest.approx((0.025 ** (1 / 50), 1.0), rel=1e-12)


def test_first_order_sobol_index_of_the_ishigami_function():
    """S1 = 0.3139, S2 = 0.4424, S3 = 0 for y = sin x1 + 7 sin^2 x2 + 0.1 x3^4 sin x1 (exact values)."""
    from scipy.stats import qmc

    x = qmc.Sobol(3, seed=1).random(2**13) * 2 * np.pi - np.pi
    y = np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])
    s = [first_order_sobol(x[:, j], y) for j in range(3)]
    assert s == pytest.approx([0.3139, 0.4424, 0.0], abs=0.02)


@pytest.mark.parametrize("sampling", ["sobol", "lhs"])
def test_quasi_random_designs(root, tmp_path, sampling):
    campaign = load_campaign(_write(tmp_path, root, runs=64, sampling=sampling))
    u = unit_design(campaign, 0, 64)
    assert u.shape == (64, 6) and np.all((u >= 0) & (u < 1))
    np.testing.assert_array_equal(u[20:30], unit_design(campaign, 20, 30))  # by index, chunk-free
    if sampling == "lhs":  # one point in each of the 64 strata of every column
        assert all(np.unique((u[:, j] * 64).astype(int)).size == 64 for j in range(6))
    res = run_campaign(campaign, workers=2, chunk_size=20)
    if sampling == "sobol":
        assert set(res.summary["sobol_first_order"]["uav_error_max"]) == set(campaign.parameters)


def test_interrupted_campaign_resumes_to_the_same_table(root, tmp_path):
    spec = _write(tmp_path, root, runs=600)
    cli = [sys.executable, "-m", "aerialmanip_cg.cli", "campaign", str(spec), "--quiet", "--no-plots"]
    cut_cli = [*cli, "--chunk-size", "25"]  # 24 chunks; --resume keeps the recorded size
    whole = subprocess.run([*cli, "--out", str(tmp_path / "whole")], capture_output=True, text=True, timeout=300)
    assert whole.returncode in (0, 1), whole.stderr
    out = tmp_path / "cut"
    proc = subprocess.Popen([*cut_cli, "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list((out / "runs").glob("part-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    started = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - started < 3.0
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "--resume" in err
    kept = len(list((out / "runs").glob("part-*.parquet")))
    assert 0 < kept < int(re.search(r'"chunks": (\d+)', (out / "campaign.json").read_text())[1])
    resumed = subprocess.run([*cli, "--out", str(out), "--resume"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == whole.returncode, resumed.stderr
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "whole" / "runs"), pd.read_parquet(out / "runs"), check_exact=True
    )


def test_resume_refuses_a_different_spec(spec, tmp_path):
    campaign = load_campaign(spec)
    run_campaign(replace(campaign, runs=10), workers=1, chunk_size=5, out=tmp_path, figures=False)
    with pytest.raises(CampaignError, match="differs"):
        run_campaign(replace(campaign, runs=12), workers=1, out=tmp_path, resume=True)


BAD = [
    ("runs = {runs}", "runs = 0", "'runs' must be an integer >= 1"),
    ('sampling = "{sampling}"', 'sampling = "grid"', "'sampling' must be one of random, sobol, lhs"),
    ('"plant.m"', '"plant.mass"', "[plant] has no key 'mass'"),
    ('"plant.m"', '"rotor.m"', "table 'rotor' cannot be dispersed"),
    ('"plant.m"', '"plant..m"', "is not a dotted path"),
    ("low = 0.09, high = 0.12", "low = 0.12, high = 0.09", "'low' must be below 'high'"),
    ('distribution = "uniform", low = 0.09', 'distribution = "beta", low = 0.09', "'distribution' must be one of"),
    ("low = 0.09, high = 0.12 }}", "low = 0.09, high = 0.12, mode = 1 }}", "unknown key(s) 'mode'"),
    ("low = 0.09, high = 0.12", "low = -0.1, high = 0.12", "can draw -0.1, which makes an invalid scenario"),
    ("mean = 1.05, std = 0.01", "mean = 1.05, std = 0.5", "(a truncnormal bounds the draws)"),
    ('"reference.p_e0[2]"', '"reference.p_e0"', "disperse one component"),
    ('"reference.p_e0[2]"', '"reference.p_e0[3]"', "has no component 3"),
    ("ee_error_max = 0.05", "ee_eror_max = 0.008", "unknown key(s) 'ee_eror_max'"),
    ("max_failure_probability = 0.5", "max_failure_probability = 1.5", "must be in [0, 1]"),
    ('scenario = "short.toml"', 'scenario = "missing.toml"', "cannot read the scenario file"),
    ('scenario = "short.toml"', 'scenario = "defualt"', "did you mean 'default'?"),
]


def test_a_campaign_names_its_scenario_as_simulate_does(root, tmp_path):
    """'scenario' is a file relative to the campaign or, given as a bare name with no such file, a
    shipped scenario (or one of the checkout's scenarios/), as `simulate NAME` takes it."""
    _write(tmp_path, root)
    path = tmp_path / "by_name.toml"
    path.write_text(SPEC.replace('scenario = "short.toml"', 'scenario = "default"').format(runs=4, sampling="random"))
    campaign = load_campaign(path)
    assert campaign.scenario.name == "default" and campaign.scenario.simulation.duration == 20.0
    assert campaign.scenario_ref == "default"


@pytest.mark.parametrize("old, new, message", BAD)
def test_bad_campaign_files_are_named(root, tmp_path, old, new, message):
    path = _write(tmp_path, root)
    text = SPEC.replace(old, new) if old in SPEC else None
    assert text is not None, old
    path.write_text(text.format(runs=48, sampling="random"))
    with pytest.raises(CampaignError if "scenario file" not in message else am.ScenarioError) as exc:
        load_campaign(path)
    assert message in str(exc.value)
    cli = subprocess.run(
        [sys.executable, "-m", "aerialmanip_cg.cli", "campaign", str(path), "--quiet"], capture_output=True, text=True
    )
    assert cli.returncode == 2 and "Traceback" not in cli.stderr and len(cli.stderr.strip().splitlines()) == 1


AIR_SPEC = """
scenario = "air.toml"
runs = 24
seed = 5
[dispersions]
"wind.mean_speed" = { distribution = "uniform", low = 0.5, high = 3.0 }
"wind.gusts[0].amplitude" = { distribution = "uniform", low = 0.0, high = 3.0 }
"wind.w20" = { distribution = "uniform", low = 7.72, high = 23.15 }
"plant.drag.body[0]" = { distribution = "uniform", low = 0.0, high = 0.1 }
[failure]
ee_error_max = 0.05
"""


def test_a_campaign_in_the_air_is_the_same_on_every_backend(root, tmp_path):
    """Each run's own turbulence and dispersed air: the same table serial, on two threads in other
    chunks, and on two Dask worker processes; a row replays exactly."""
    distributed = pytest.importorskip("distributed")
    text = (root / "scenarios" / "turbulence.toml").read_text()
    for a, b in {**SHORT, "start = 8.0 ": "start = 1.0 "}.items():
        text = text.replace(a, b)
    (tmp_path / "air.toml").write_text(text)
    (tmp_path / "campaign.toml").write_text(AIR_SPEC)
    campaign = load_campaign(tmp_path / "campaign.toml")
    serial = run_campaign(campaign, workers=1, chunk_size=7, out=tmp_path / "serial", figures=False).runs
    threads = run_campaign(campaign, workers=2, chunk_size=5).runs
    pd.testing.assert_frame_equal(serial, threads, check_exact=True)
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = run_campaign(campaign, client=client, chunk_size=11).runs
    pd.testing.assert_frame_equal(serial, on_dask, check_exact=True)
    assert serial["status"].nunique() > 1 and serial["t_stop"].nunique() > 10  # the air varies
    for run in (3, 20):
        res = replay(tmp_path / "serial", run)
        assert res.status.t == pytest.approx(serial.iloc[run]["t_stop"], abs=1e-12)
        assert res.air is not None and np.abs(res.air).max() > 0.3
