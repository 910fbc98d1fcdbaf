"""The lane core against the scalar core: the same statuses and steps, metrics to 1e-9, runs that
stop at different times and a NaN in one lane, results that do not depend on the lane; the
dispatch on this machine and the scalar fallback."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import aerialmanip_cg as am
from aerialmanip_cg import _core
from aerialmanip_cg.campaign import CampaignError, load_campaign, run_campaign
from aerialmanip_cg.campaign.engine import lane_cores, lane_plan
from aerialmanip_cg.simulation import METRICS, metrics, plan, run_metrics

CORES = lane_cores()


def cpu_flags() -> set[str]:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def test_dispatch_picks_what_this_cpu_has():
    flags = cpu_flags()
    expected = {}
    if {"avx512f", "avx512dq"} <= flags:
        expected[8] = "avx512"
    if {"avx2", "fma"} <= flags:
        expected[4] = "avx2"
    assert CORES == expected
    assert next(iter(CORES), None) == max(expected, default=None)  # widest first


def dispersed_runs(default, n: int, rng):
    """n runs of the default scenario with dispersed plant, wind and K_Q (some leave Q early, at
    different times), the initial states drawn; one NaN initial state."""
    scenarios, states = [], []
    for _ in range(n):
        s = default.with_changes(
            plant=replace(default.plant, M=default.plant.M * rng.uniform(0.9, 1.1), m=rng.uniform(0.08, 0.12)),
            wind=replace(default.wind, force_uav=rng.uniform(0.0, 0.8)),
            limits=replace(default.limits, K_Q=rng.choice([2.5, 2.5, 2.2, 2.1])),
        )
        scenarios.append(s)
        states.append(s.initial.draw_with(rng))
    states[3] = states[3].copy()
    states[3][13] = math.nan
    return scenarios, np.array(states)


def lane_states(lanes, scenarios, states, duration=None):
    """The lane core's final driver states and last states of the runs, and their plans."""
    plans = [plan(s, duration) for s in scenarios]
    params = np.array([p.params for p in plans])
    states = np.ascontiguousarray(states, dtype=float)
    last = np.empty_like(states)
    return plans, _core.simulate_lanes(lanes, plans[0].step, plans[0].config, params, states, last), last


@pytest.mark.parametrize("lanes", sorted(CORES))
@pytest.mark.parametrize("control", ["continuous", "sampled"])
def test_lane_core_agrees_with_the_scalar_core(default, rng, lanes, control):
    base = replace(default, simulation=replace(default.simulation, control=control))
    scenarios, states = dispersed_runs(base, 3 * lanes + 3, rng)
    plans, got, last = lane_states(lanes, scenarios, states)
    finals = states.copy()  # run_metrics leaves each run's last state in its x
    expected = [run_metrics(p, x) for p, x in zip(plans, finals, strict=True)]
    codes = [s["code"] for s in expected]
    assert len(set(codes)) >= 3 and codes[3] == am.simulation.NOT_FINITE  # completed, left_q, the NaN
    assert len({s["step"] for s in expected}) > 3  # runs end at different times
    for a, b in zip(got, expected, strict=True):
        assert (a["code"], a["step"], a["thrust_saturated"], a["count"]) == (
            b["code"],
            b["step"],
            b["thrust_saturated"],
            b["count"],
        )
        assert a["t"] == b["t"]
        ma, mb = metrics(a), metrics(b)
        for key in METRICS:
            assert (math.isnan(ma[key]) and math.isnan(mb[key])) or ma[key] == pytest.approx(mb[key], rel=1e-9), key


@pytest.mark.parametrize("lanes", sorted(CORES))
def test_lane_state_over_the_default_run(default, lanes):
    """The default run's last state on the lane core is the scalar core's to 1e-12."""
    _, (got,), last = lane_states(lanes, [default], default.initial.draw()[None])
    res = am.simulate(default, output_every=5000)
    assert got["code"] == res.status.code == am.simulation.COMPLETED and got["step"] == res.steps == 5000
    np.testing.assert_allclose(last[0], res.x[-1], rtol=0, atol=1e-12)
    assert not np.array_equal(last[0], res.x[-1])  # the vector math rounds differently: really the lane core


@pytest.mark.parametrize("lanes", sorted(CORES))
def test_a_run_does_not_depend_on_its_lane_or_neighbours(default, rng, lanes):
    """The same runs in another order, and a run alone with idle lanes, give the same bits."""
    scenarios, states = dispersed_runs(default, 2 * lanes + 1, rng)
    _, got, last = lane_states(lanes, scenarios, states, duration=4.0)
    order = rng.permutation(len(scenarios))
    _, shuffled, shuffled_last = lane_states(lanes, [scenarios[k] for k in order], states[order], duration=4.0)
    for i, k in enumerate(order):
        assert shuffled[i] == got[k]
        np.testing.assert_array_equal(shuffled_last[i], last[k])
    for k in (0, 3, len(scenarios) - 1):  # 3 is the NaN run: it stays in its lane
        _, (alone,), alone_last = lane_states(lanes, [scenarios[k]], states[k : k + 1], duration=4.0)
        assert alone == got[k]
        np.testing.assert_array_equal(alone_last[0], last[k])


def test_lane_plan_and_the_scalar_fallback(root, tmp_path, monkeypatch):
    campaign = load_campaign(root / "campaigns" / "wind_and_model_error.toml")
    assert lane_plan(campaign, 1) == (1, "scalar")
    widest = next(iter(CORES.items()), (1, "scalar"))
    assert lane_plan(campaign, None) == widest
    with pytest.raises(CampaignError, match="no 3-lane core"):
        lane_plan(campaign, 3)
    truth = load_campaign(root / "campaigns" / "truth_plant.toml")
    assert lane_plan(truth, None) == (1, "scalar")
    with pytest.raises(CampaignError, match="rk4 only: use --lanes 1"):
        lane_plan(truth, 8)
    monkeypatch.setenv("AMCG_NO_LANES", "1")  # a machine without the vector units
    assert lane_plan(campaign, None) == (1, "scalar")


def test_campaigns_on_the_lane_core(root, tmp_path):
    campaign = replace(load_campaign(root / "campaigns" / "wind_and_model_error.toml"), runs=70)
    campaign = replace(
        campaign,
        scenario=replace(
            campaign.scenario, simulation=replace(campaign.scenario.simulation, duration=3.0, transient=1.0)
        ),
    )
    scalar = run_campaign(campaign, workers=2, lanes=1, chunk_size=16)
    lanes = run_campaign(campaign, workers=2, chunk_size=9, out=tmp_path / "out", figures=False)
    again = run_campaign(campaign, workers=1, chunk_size=31)
    assert (lanes.lanes, lanes.instruction_set) == next(iter(CORES.items()), (1, "scalar"))
    meta = json.loads((tmp_path / "out" / "campaign.json").read_text())
    assert (meta["lanes"], meta["instruction_set"]) == (lanes.lanes, lanes.instruction_set)
    assert lanes.runs.equals(again.runs)  # bit-identical across workers and chunk sizes
    assert (lanes.runs["status"] == scalar.runs["status"]).all() and lanes.runs["failed"].equals(scalar.runs["failed"])
    for key in METRICS:
        np.testing.assert_allclose(lanes.runs[key], scalar.runs[key], rtol=1e-9)


def test_cli_lanes(root, tmp_path):
    import subprocess
    import sys

    cli = [sys.executable, "-m", "aerialmanip_cg.cli", "campaign", "wind_and_model_error", "--runs", "16", "--quiet"]
    bad = subprocess.run([*cli, "--lanes", "3", "--out", str(tmp_path / "a")], capture_output=True, text=True)
    assert bad.returncode == 2 and "no 3-lane core" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    one = subprocess.run(
        [*cli, "--lanes", "1", "--no-plots", "--out", str(tmp_path / "b")], capture_output=True, text=True
    )
    assert one.returncode in (0, 1) and "ran on the scalar core" in one.stdout, one.stderr
