"""Risk estimates against problems whose answer is known: is the reported CoV the real spread of
the estimates, and do the intervals hold the true value? Each method is repeated 20 times with
independent seeds on a linear limit state in the unit cube (P = Phi(-beta) exactly), on a cliff
(a margin nearly flat over both tails of a wind, then a guard that fires: the margins users have),
where every run fails, and on a scenario whose failure set is known in closed form (one dispersed
wind strength, failing above a threshold found by bisection on the margin). No result may say
what its own runs deny. Then the command through main()."""

import json
import math
import sys
from dataclasses import replace
from statistics import NormalDist

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg.gains.risk import MIN_REPETITIONS, estimate
from aerialmanip_cg.runs import run_outcomes, widest_lanes
from aerialmanip_cg.scenario import scenario_toml

pytest.importorskip("openturns", reason="the risk extra (the suite installs it)")

REPETITIONS = 20
NORMAL = NormalDist()


def _linear(beta: float, d: int):
    """g(u) = beta - sum Phi^-1(u_i) / sqrt(d) on the unit cube, u = Phi(z): P(g < 0) = Phi(-beta).
    The unit point is made from z by the test's own CDF, and mapped back by NormalDist."""
    inverse = np.vectorize(NORMAL.inv_cdf, otypes=[float])
    cdf = np.vectorize(NORMAL.cdf, otypes=[float])

    def g(z: np.ndarray, first: int) -> np.ndarray:
        u = np.clip(cdf(z), 1e-300, 1.0 - 2.0**-53)
        return beta - inverse(u).sum(axis=1) / math.sqrt(d)

    return g


def _repeat(truth: float, **kwargs) -> dict:
    results = [estimate(None, seed=seed, **kwargs) for seed in range(REPETITIONS)]
    p = np.array([r.probability for r in results])
    return {
        "p": p,
        "spread": float(p.std(ddof=1) / truth),  # the estimates' real CoV
        "reported": float(np.mean([r.cov for r in results])),
        "covered": sum(r.interval[0] <= truth <= r.interval[1] for r in results),
        "runs": float(np.mean([r.runs for r in results])),
        "results": results,
    }


def _check_honest(stats: dict, truth: float) -> None:
    """The reported CoV is the spread within what 20 repetitions can tell (the sample CoV of 20
    has a relative error of about 16 %); the intervals hold the truth about 95 % of the time;
    the mean is within 3 standard errors of the truth."""
    assert all(r.estimated for r in stats["results"])
    ratio = stats["spread"] / stats["reported"]
    assert 0.55 <= ratio <= 1.6, stats
    assert stats["covered"] >= 16, stats
    assert abs(stats["p"].mean() - truth) <= 3 * stats["spread"] * truth / math.sqrt(REPETITIONS), stats


@pytest.mark.parametrize(("method", "beta"), [("subset", 4.753424), ("ce", 4.753424), ("subset", 3.719016)])
def test_the_reported_cov_is_the_spread_on_a_linear_limit_state(method, beta):
    """P = 1e-6 (and 1e-4) in 10 dimensions: 20 estimates, each of the fewest runs of the method
    (MIN_REPETITIONS)."""
    truth = NORMAL.cdf(-beta)
    stats = _repeat(truth, method=method, target_cov=10.0, limit_state=_linear(beta, 10), dim=10)
    _check_honest(stats, truth)
    assert stats["runs"] <= 40_000  # thousands of runs, where Monte Carlo needs millions


def test_repetitions_reach_the_target_cov_and_keep_it_honest():
    """With a target below what the fewest runs give, runs are repeated and combined: the
    combined CoV meets the target and is still the spread of the combined estimates."""
    beta = 4.264891  # P = 1e-5
    truth = NORMAL.cdf(-beta)
    stats = _repeat(truth, method="subset", target_cov=0.15, limit_state=_linear(beta, 6), dim=6)
    assert all(len(r.repetitions) > MIN_REPETITIONS and r.cov <= 0.15 for r in stats["results"])
    _check_honest(stats, truth)


def test_monte_carlo_intervals_hold_the_truth():
    beta = 2.326348  # P = 1e-2
    truth = NORMAL.cdf(-beta)
    stats = _repeat(truth, method="mc", target_cov=0.15, limit_state=_linear(beta, 4), dim=4)
    _check_honest(stats, truth)


def _cliff(p_fail: float):
    """A margin shaped as a guard's, after the default vehicle flown 8 s with its wind force normal
    (mean 0.2 N, std 0.04 N): nearly flat over both tails of z_0, highest at z_0 = 0.74 where the
    vehicle holds best, falling steeply over the last 0.6 before z* = Phi^-1(1 - p_fail) where the
    arm is pushed out of Q, and small, irregular and negative beyond it (the guard's margin at the
    step it fired). Only z_0 > z* fails, so P(fail) = p_fail exactly. The left tail's margin falls
    slowly and never fails: the low region that makes subset simulation's chains lose the other."""
    z_star = -NORMAL.inv_cdf(p_fail)

    def smooth(z):
        return 0.1265 - 4e-4 * (z - 0.74) ** 2

    drop = smooth(z_star) - 4e-4

    def g(z: np.ndarray, first: int) -> np.ndarray:
        z0 = z[:, 0]
        ramp = np.clip((z0 - (z_star - 0.6)) / 0.6, 0.0, None) ** 2
        fired = -(1e-4 + 4e-3 * (np.sin(12345.678 * z0) + 1.0))
        return np.where(z0 >= z_star, fired, smooth(z0) - drop * ramp)

    return g


def _check_consistent(result) -> None:
    """Nothing a result says is denied by its own runs: a failing run seen rules out "no failing
    run"; its most likely failure fails; an interval lies in [0, 1] around a number; an undefined
    CoV is no estimate; the JSON has no null beside a number it should go with."""
    record = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    if result.failures:
        assert result.kind not in ("upper_bound", "below_level") and "no failing run" not in result.claim()
        assert result.design_margin < 0 and result.lowest < 0
    else:
        assert result.design_point == {} and result.lowest >= 0
    if record["interval"] is None:
        assert record["p_f"] is None and result.kind in ("below_level", "not_estimated")
    else:
        low, high = record["interval"]
        assert record["p_f"] is not None and 0.0 <= low <= record["p_f"] <= high <= 1.0
    if result.estimated:
        assert record["cov"] is not None and record["cov"] >= 0 and "P(fail) = " in record["claim"]
    else:
        assert record["cov"] is None and "P(fail) = " not in record["claim"]


CLIFFS = [1e-3, 1e-5, 1e-6]


@pytest.mark.parametrize("truth", CLIFFS)
def test_subset_simulation_on_a_cliff_brackets_the_truth(truth):
    """At the default target CoV. The runs whose chains lose the failing tail count as 0 beside
    those that reach it, so the mean is right and the spread is the CoV. At 1e-6 about one
    estimate in six has all of its 8 or more repetitions lose the failing tail and no run fail: it
    then says P(fail) is estimated below its deepest level (docs/gain_conditions.md)."""
    results = [estimate(None, seed=seed, limit_state=_cliff(truth), dim=2) for seed in range(REPETITIONS)]
    for r in results:
        _check_consistent(r)
    estimated = [r for r in results if r.estimated]
    assert len(estimated) >= REPETITIONS - (4 if truth < 1e-5 else 0)
    assert all(r.kind == "below_level" for r in results if not r.estimated)
    p = np.array([r.probability for r in estimated])
    spread = float(p.std(ddof=1) / truth)
    assert 0.55 <= spread / np.mean([r.cov for r in estimated]) <= 1.6
    assert sum(r.interval[0] <= truth <= r.interval[1] for r in estimated) >= 0.8 * len(estimated)
    assert abs(p.mean() - truth) <= 3 * spread * truth / math.sqrt(len(estimated))


@pytest.mark.parametrize("truth", CLIFFS)
def test_cross_entropy_on_a_cliff_estimates_or_says_it_cannot(truth):
    """One shifted normal density cannot follow both tails: its mean settles in the tail that never
    fails, and it says P(fail) is not estimated (where it estimates, its intervals hold the truth)."""
    results = [estimate(None, method="ce", seed=seed, limit_state=_cliff(truth), dim=2) for seed in range(8)]
    for r in results:
        _check_consistent(r)
        assert r.kind in ("estimate", "not_estimated")
    estimated = [r for r in results if r.estimated]
    assert sum(r.interval[0] <= truth <= r.interval[1] for r in estimated) >= 0.7 * len(estimated)


@pytest.mark.parametrize("truth", CLIFFS)
def test_monte_carlo_on_a_cliff_holds_the_truth(truth):
    """Exact intervals whatever the margin's shape; beyond its budget's reach, an upper bound."""
    results = [estimate(None, method="mc", seed=seed, limit_state=_cliff(truth), dim=2) for seed in range(8)]
    for r in results:
        _check_consistent(r)
        assert r.interval[0] <= truth <= r.interval[1]


@pytest.mark.parametrize("method", ["subset", "ce", "mc"])
def test_when_every_run_fails_the_estimate_is_one_with_its_exact_interval(method):
    """No CoV of -1 taken as a value and no interval above 1: N of N runs failed, P(fail) = 1 with
    the Clopper-Pearson interval of N of N."""
    result = estimate(None, method=method, limit_state=lambda z, first: -1.0 - z[:, 0] ** 2, dim=3)
    _check_consistent(result)
    assert result.estimated and result.probability == 1.0 and result.cov == 0.0
    low, high = result.interval
    assert high == 1.0 and low == pytest.approx(0.025 ** (1 / result.runs), rel=1e-9)
    assert f"every one of the {result.runs:,} runs failed" in result.claim()


@pytest.fixture(scope="module")
def wind_threshold():
    """A 0.5 s flight of the certified design, nothing uncertain but the wind's strength s0, which
    fails when the UAV strays more than 5 cm (a requirement over the whole run), and the s0 above
    which it fails (bisection on the margin to 1e-12); the failure set is checked to be exactly
    s0 > s* on a grid below and just above it."""
    base = am.load_scenario("certified")
    base = replace(
        base,
        simulation=replace(base.simulation, duration=0.5, transient=0.0),
        initial=replace(base.initial, spread=np.zeros(18)),
        uncertainty={},
        requirements={"uav_error_max": 0.05},
    )
    lanes = widest_lanes(base)

    def margin(values) -> np.ndarray:
        runs = [(replace(base, wind=replace(base.wind, s0=float(v))), base.initial.nominal) for v in values]
        return run_outcomes(runs, dict(base.requirements), lanes=lanes, workers=2).margin

    low, high = 0.0, 8.0
    assert margin([low])[0] > 0 > margin([high])[0]
    while high - low > 1e-12 * high:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if margin([mid])[0] > 0 else (low, mid)
    assert (margin(np.linspace(0.0, low, 400)) > 0).all()
    return base, high, margin


@pytest.mark.parametrize(("method", "truth"), [("subset", 1e-4)])
def test_a_scenario_whose_failure_set_is_known(wind_threshold, method, truth):
    """wind.s0 uniform on [0, b] with b = s* / (1 - P): P(fail) = (b - s*) / b = P exactly. (The
    default method here; both methods at 1e-6 in benchmarks/bench_risk.py.)"""
    base, s_star, margin = wind_threshold
    b = s_star / (1.0 - truth)
    assert (margin(np.linspace(s_star, b, 24)[1:]) < 0).all()
    scenario = replace(base, uncertainty={"wind.s0": {"distribution": "uniform", "low": 0.0, "high": b}})
    results = [estimate(scenario, method=method, target_cov=10.0, seed=seed, workers=2) for seed in range(REPETITIONS)]
    p = np.array([r.probability for r in results])
    spread = p.std(ddof=1) / truth
    assert 0.55 <= spread / np.mean([r.cov for r in results]) <= 1.6
    assert sum(r.interval[0] <= truth <= r.interval[1] for r in results) >= 16
    assert abs(p.mean() - truth) <= 3 * spread * truth / math.sqrt(REPETITIONS)
    # The most likely failure is at the threshold, in the uncertainty's own units (m/s of s0's scale).
    assert all(s_star <= r.design_point["wind.s0"] <= b for r in results)


def test_risk_through_main(capsys, default, tmp_path):
    """The default design over its declared uncertainty, flown 3 s (a short run for the suite)."""
    short = replace(default, simulation=replace(default.simulation, duration=3.0, transient=1.0))
    path = tmp_path / "short.toml"
    path.write_text(scenario_toml(short, "the default, flown 3 s"))
    code, out, err = run_cli(["risk", path, "--method", "ce", "--quiet", "--plot", tmp_path / "levels.png"], capsys)
    assert code == 0, err
    assert "default: P(fail) = " in out and "by cross-entropy importance sampling in" in out
    assert "most likely failure seen" in out and "wind.chi0 = " in out
    assert (tmp_path / "levels.png").stat().st_size > 10_000
    code, out, _ = run_cli(["risk", path, "--method", "mc", "--target-cov", "0.3", "--json", "--quiet"], capsys)
    record = json.loads(out)
    assert code == 0 and record["method"] == "mc" and record["kind"] == "estimate"
    low, high = record["interval"]
    assert low < record["p_f"] < high


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--budget", "500"], "the budget must be a number of runs from 1,000"),
        (["--method", "form"], "invalid choice: 'form'"),
        (["--plot", "x.txt"], "--plot x.txt: must name a .png file"),
        (["--target-cov", "-1"], "--target-cov"),
    ],
)
def test_bad_risk_options_exit_2(capsys, args, message):
    code, _, err = run_cli(["risk", "default", *args], capsys)
    assert code == 2 and message in err
    assert "Traceback" not in err


def test_risk_without_the_extra_names_the_pip_command(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "openturns", None)  # import openturns raises ImportError
    code, _, err = run_cli(["risk", "default"], capsys)
    assert code == 2
    assert "pip install 'aerialmanip-cg[risk]'" in err


def test_nothing_uncertain_is_refused(capsys, default, tmp_path):
    fixed = replace(default, uncertainty={}, initial=replace(default.initial, spread=np.zeros(18)))
    path = tmp_path / "fixed.toml"
    path.write_text(scenario_toml(fixed, "nothing uncertain"))
    code, _, err = run_cli(["risk", path], capsys)
    assert code == 2 and "nothing is uncertain" in err


def test_verify_gains_gives_the_estimate_beside_its_verdict(capsys, default, tmp_path):
    """--estimate: the verdict line and the JSON say which claims were made, the certificate's
    (eps, beta, runs) and the estimate's (P, CoV, interval, method, runs); the verdict is the one
    without it."""
    short = replace(default, simulation=replace(default.simulation, duration=6.0))
    path = tmp_path / "short.toml"
    path.write_text(scenario_toml(short, "the default, flown 6 s"))
    args = ["verify-gains", path, "--quiet", "--json", "--budget", "64"]
    code, out, _ = run_cli([*args, "--estimate", "mc"], capsys)
    record = json.loads(out)
    plain_code, plain, _ = run_cli(args, capsys)
    assert code == plain_code and record["passed"] == json.loads(plain)["passed"]
    assert "1,375 runs" in record["verdict"] and "at confidence 1 - 1e-06" in record["verdict"]
    assert "estimate (not part of the verdict): P(fail) = " in record["verdict"]
    assert "by Monte Carlo in" in record["verdict"]
    estimate = record["estimate"]
    assert estimate["method"] == "mc" and estimate["runs"] >= 1000
    assert estimate["interval"][0] < estimate["p_f"] < estimate["interval"][1]


def test_ctrl_c_stops_an_estimate_cleanly(tmp_path):
    """Ctrl-C in the middle of OpenTURNS's levels: exit 130 within a few seconds, no traceback."""
    import signal
    import subprocess
    import time

    cli = [sys.executable, "-m", "aerialmanip_cg.cli", "risk", "certified", "--quiet", "--plot", tmp_path / "x.png"]
    proc = subprocess.Popen([str(a) for a in cli], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    proc.send_signal(signal.SIGINT)
    started = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert time.monotonic() - started < 10.0
    assert not (tmp_path / "x.png").exists()
