"""Draws packed straight into the cores' arrays (aerialmanip_cg.packing) against a Scenario built
per draw, the path every verdict took before: the same parameters, configurations and initial
states bit for bit, so the same outcomes; the cases that must not be packed fall back; a
certificate asked for its verdict alone stops at its first failure."""

import re
from dataclasses import replace

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg.gains import certificate as certificate_module
from aerialmanip_cg.gains.certificate import certify
from aerialmanip_cg.packing import Packing, draws, pack_runs, with_gains
from aerialmanip_cg.runs import lane_cores, run_outcomes
from aerialmanip_cg.simulation import initial_state, plan
from aerialmanip_cg.uncertainty import UncertaintyError, uncertainty_of

# One dispersion of each kind a packed run can take: a relative matrix, a vector's component,
# the controller's model, a gain, a limit in the parameters and one in the driver's configuration
# (max_pitch), a sine's field, the reference, the wind, the nominal initial state; every
# distribution.
EVERY_KIND = {
    "plant.J_uav": {"distribution": "uniform", "scale": [0.8, 1.25]},
    "plant.p_b[1]": {"distribution": "normal", "mean": 0.1, "std": 0.01},
    "controller_model.m": {"distribution": "truncnormal", "mean": 0.1, "std": 0.02, "low": 0.07, "high": 0.13},
    "gains.k_P": {"distribution": "loguniform", "low": 5.0, "high": 15.0},
    "limits.T_max": {"distribution": "uniform", "low": 25.0, "high": 40.0},
    "limits.max_pitch": {"distribution": "choice", "values": [1.0, 1.2]},
    "reference.sines[0].phase": {"distribution": "uniform", "low": -1.0, "high": 1.0},
    "reference.p_e0[2]": {"distribution": "uniform", "low": -0.03, "high": 0.01},
    "wind.s0": {"distribution": "uniform", "low": 0.5, "high": 1.5},
    "initial.nominal[7]": {"distribution": "uniform", "low": -0.6, "high": -0.4},
}


def _bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


@pytest.fixture(scope="module")
def every_kind(default):
    short = replace(default, simulation=replace(default.simulation, duration=2.0))
    return replace(short, uncertainty=EVERY_KIND)


def test_packed_draws_are_the_scenarios_arrays_bit_for_bit(every_kind):
    """Each run's parameter vector, configuration and driver initial state, packed, equal those
    of its Scenario (Uncertainty.draw, plan, initial_state) in every bit."""
    u = uncertainty_of(every_kind)
    packing = Packing(u)
    assert packing.packed
    runs = draws(u, 11, range(40, 240), packing)
    for i, k in enumerate(range(40, 240)):
        scenario, x0, _ = u.draw(11, k)
        p = plan(scenario)
        assert np.array_equal(_bits(runs.params[i]), _bits(p.params)), f"run {k}: parameters"
        assert runs.config[runs.group[i]] == p.config, f"run {k}: configuration"
        assert np.array_equal(_bits(runs.x0[i]), _bits(initial_state(scenario, x0))), f"run {k}: initial state"
    assert len(runs.config) == 2  # the two drawn max_pitch values, one lane call each


@pytest.mark.parametrize("lanes", [1, *lane_cores()])
def test_packed_runs_have_the_outcomes_of_their_scenarios(every_kind, lanes):
    u = uncertainty_of(every_kind)
    packed = run_outcomes(draws(u, 3, range(32)), u.requirements, lanes=lanes, workers=2)
    built = run_outcomes([u.draw(3, k)[:2] for k in range(32)], u.requirements, lanes=lanes, workers=2)
    for name in packed.parts:
        assert np.array_equal(_bits(packed.parts[name]), _bits(built.parts[name])), name
    assert list(packed.status) == list(built.status)
    assert np.array_equal(packed.t_stop, built.t_stop)


def test_a_certificate_is_the_same_packed_or_built(every_kind, monkeypatch):
    """certify on packed draws against certify with every draw through its Scenario (the packing
    switched off): the same runs, failures and margins, bit for bit."""
    packed = certify(every_kind, runs=96, workers=2)

    class Unpacked(Packing):
        def _slots(self):
            return None

    monkeypatch.setattr(certificate_module, "Packing", Unpacked)
    built = certify(every_kind, runs=96, workers=2)
    assert np.array_equal(_bits(packed.outcomes.margin), _bits(built.outcomes.margin))
    assert [f.run for f in packed.failed] == [f.run for f in built.failed]
    assert [f.values for f in packed.failed] == [f.values for f in built.failed]
    assert packed.claim() == built.claim()


def test_what_cannot_be_packed_goes_through_a_scenario_each(default, root):
    """The truth plant, and a sine whose amplitude and frequency are both dispersed (their one
    joint check), are not packed; their draws are still the Scenario path's."""
    truth = am.load_scenario(root / "scenarios" / "truth.toml")
    assert not Packing(uncertainty_of(truth)).packed
    both = {
        "reference.sines[0].amplitude": {"distribution": "uniform", "low": 0.01, "high": 0.05},
        "reference.sines[0].frequency": {"distribution": "uniform", "low": 0.5, "high": 1.0},
    }
    u = uncertainty_of(replace(default, uncertainty=both))
    assert not Packing(u).packed
    runs = draws(u, 0, range(3))
    assert all(s.reference.sines[0] == u.draw(0, k)[0].reference.sines[0] for k, (s, _) in enumerate(runs))


def test_a_draw_beyond_the_checked_reach_is_checked_by_its_scenario(default):
    """A normal is checked at mean +- 6 std when the file is read; a draw further out (u = 2^-53
    is 8.2 std) gets the Scenario's own check, the error the Scenario path raises."""
    tail = {"plant.m": {"distribution": "normal", "mean": 0.1, "std": 0.0151}}
    u = uncertainty_of(replace(default, uncertainty=tail))
    packing = Packing(u)
    assert packing.packed
    with pytest.raises(UncertaintyError) as built:
        u.scenario_for({"plant.m": -0.02})
    with pytest.raises(UncertaintyError) as packed:
        packing.runs(np.array([[0.1], [-0.02]]), np.zeros((2, 18)))
    assert str(packed.value) == str(built.value)
    assert "'m' must be positive" in str(packed.value)


def test_the_verdict_alone_stops_at_the_first_failure(default):
    """first_failure: the certificate stops within a block of runs of its first failure, names
    the run the full certificate finds first, and says so."""
    full = certify(default, workers=2)
    quick = certify(default, workers=2, first_failure=True)
    assert not full.holds and not quick.holds
    assert quick.stopped and quick.flown < full.runs
    assert quick.failed[0].run == full.failed[0].run
    assert f"run {full.failed[0].run} of the 1,375 failed (stopped at the first failure" in quick.claim()
    assert np.array_equal(quick.outcomes.margin, full.outcomes.margin[: quick.flown])


def test_verify_gains_first_failure_through_main(capsys):
    code, out, _ = run_cli(["verify-gains", "default", "--first-failure", "--quiet"], capsys)
    assert code == 1
    assert "stopped at the first failure" in out
    assert "falsifier: not run (the certificate failed; --first-failure)" in out
    assert re.search(r"replay: aerialmanip-cg simulate \S*default\.toml --draw \d+ --seed 0", out), out


def test_design_draws_packed_once_take_each_candidates_gains(root):
    """tune's design draws are planned once and each candidate writes only its gains: the arrays
    are bitwise those of the draws' Scenarios with the candidate's gains; with rotors (whose
    initial thrusts depend on the gains) the draws are not packed."""
    s = am.load_scenario(root / "scenarios" / "model_error.toml")
    u = uncertainty_of(s)
    draws_ = [u.draw(5, k)[:2] for k in range(24)]
    packed = pack_runs(draws_)
    candidate = replace(s.gains, k_P=3.25, lambda2_star=7.5)
    runs = with_gains(packed, candidate)
    for i, (scenario, x0) in enumerate(draws_):
        with_candidate = replace(scenario, gains=candidate)
        assert np.array_equal(_bits(runs.params[i]), _bits(plan(with_candidate).params))
        assert np.array_equal(_bits(runs.x0[i]), _bits(initial_state(with_candidate, x0)))
    truth = am.load_scenario(root / "scenarios" / "truth.toml")
    assert pack_runs([(truth, truth.initial.nominal)]) is None
