"""The robustness margin's parts: each guard's and each requirement's margin, each scaled by its
own threshold, so that no limit (T_max above all, which stops no run) can hide a guard from the
falsifier. Checked against the recorded run, on a limit that never binds, and by a falsifier that
must find each guard crossed in a small corner of a design's uncertainty."""

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg.core import index
from aerialmanip_cg.gains.falsify import falsify
from aerialmanip_cg.runs import lane_cores, run_outcomes
from aerialmanip_cg.scenario import scenario_toml
from aerialmanip_cg.simulation import GUARDS
from aerialmanip_cg.uncertainty import uncertainty_of

# The tuned design of docs/gain_conditions.md ("Robust tune under model error") on
# scenarios/model_error.toml: its thrust stays near 11 N, far from T_max = 30 N.
TUNED = dict(
    k1_star=1.003, k2_star=8.812, lambda1_star=0.4766, lambda2_star=11.41,
    eps_bar=0.7371, eps=0.9118, k_P=6.490, k_D=0.2346,
)  # fmt: skip


def _with_limits(scenario, **limits):
    return replace(scenario, limits=replace(scenario.limits, **limits))


def test_each_guard_margin_is_its_distance_over_the_recorded_run(default):
    """Every step recorded: each guard's margin, from the recorded signals by the test's own
    arithmetic, is the C accumulator's, and guard_margin is the smallest of them. T_max (a limit
    that stops no run) changes none of them."""
    short = replace(default, simulation=replace(default.simulation, duration=3.0, output_every=1))
    res = am.simulate(short)
    lim = short.limits
    pitch_limit = lim.max_pitch
    d = res.diagnostics
    expected = {
        "left_q": np.min((lim.K_Q - d[:, index("diagnostics", "cond_J")]) / lim.K_Q),
        "vc_low": np.min((d[:, index("diagnostics", "v_c_norm")] - lim.v_c_min) / lim.v_c_min),
        "pitch": np.min((pitch_limit - np.abs(res.x[:, 4])) / pitch_limit),
        "vc_down": np.min((math.pi / 2 - np.abs(d[:, index("diagnostics", "theta_c")])) / (math.pi / 2)),
    }
    assert set(res.guard_margins) == set(GUARDS) == set(expected)
    for g, value in expected.items():
        assert res.guard_margins[g] == pytest.approx(value, rel=1e-12, abs=1e-15), g
    assert res.metrics["guard_margin"] == min(res.guard_margins.values())
    for T_max in (1000.0, math.inf):
        assert am.simulate(_with_limits(short, T_max=T_max)).guard_margins == res.guard_margins


def test_a_guard_that_cannot_fire_has_an_infinite_margin(default):
    """v_c_min = 0 and K_Q = inf: those guards cannot stop a run, and their parts are +inf (not
    0, not NaN), so the margin is the other guards'."""
    short = replace(default, simulation=replace(default.simulation, duration=1.0))
    res = am.simulate(_with_limits(short, v_c_min=0.0, K_Q=math.inf))
    assert res.guard_margins["vc_low"] == math.inf and res.guard_margins["left_q"] == math.inf
    assert res.metrics["guard_margin"] == min(res.guard_margins["pitch"], res.guard_margins["vc_down"]) > 0


@pytest.fixture(scope="module")
def tuned_model_error(root):
    base = am.load_scenario(root / "scenarios" / "model_error.toml")
    return replace(base, gains=replace(base.gains, **TUNED))


def test_a_limit_that_never_binds_changes_no_margin(tuned_model_error):
    """On 64 draws: the margins and every part are bitwise the same with T_max = 30, 1000 and
    inf, on the scalar core and on each lane core (the thrust never reaches 30 N)."""
    u = uncertainty_of(tuned_model_error)
    runs = [u.draw(5, k)[:2] for k in range(64)]
    assert run_outcomes(runs, u.requirements, lanes=1).metrics["thrust_max"].max() < 15.0
    for lanes in (1, *lane_cores()):
        outcomes = []
        for T_max in (30.0, 1000.0, math.inf):
            limited = [(_with_limits(s, T_max=T_max), x0) for s, x0 in runs]
            outcomes.append(run_outcomes(limited, u.requirements, lanes=lanes))
        for other in outcomes[1:]:
            np.testing.assert_array_equal(other.margin, outcomes[0].margin)
            for name, part in outcomes[0].parts.items():
                np.testing.assert_array_equal(other.parts[name], part)


def test_a_limit_that_never_binds_changes_no_verdict(tuned_model_error, tmp_path, capsys):
    """The false pass of the verdict issue: with T_max = 1000 or inf the old margin's thrust
    term, (|v_c| - v_c_min) / T_max, was the smallest of every run and hid the arm's guard, and
    verify-gains said PASS where T_max = 30 said FAIL. Now the falsifier finds the same failure
    for every T_max, `verify-gains` says FAIL through main, and the counterexample flown with
    T_max = inf leaves Q."""
    found = []
    for T_max in (30.0, 1000.0, math.inf):
        result = falsify(_with_limits(tuned_model_error, T_max=T_max))
        assert result.found, (T_max, result.claim())
        found.append((result.runs, result.worst_margin, result.worst.nearest))
    assert found[0] == found[1] == found[2] and found[0][2] == "guard left_q"
    unlimited = _with_limits(tuned_model_error, T_max=math.inf)
    example = falsify(unlimited).counterexamples[0]
    flown = am.simulate(example.scenario)
    assert flown.status.reason.startswith("the arm left Q")
    path = tmp_path / "unlimited.toml"
    path.write_text(scenario_toml(unlimited, "model_error with the tuned gains and no thrust limit"))
    code, out, _ = run_cli(["verify-gains", path, "--quiet"], capsys)
    assert code == 1 and "FAIL" in out and "(guard left_q)" in out, out


# Each guard and a requirement, with the status a run that crosses it ends with and the metric
# (or the driver's per-guard margin) the test reads its worst value from.
CORNERS = {
    "left_q": ("K_Q", 0.997),
    "vc_low": ("v_c_min", 0.003),
    "pitch": ("max_pitch", 0.997),
    "ee_error_max": ("ee_error_max", 0.997),
}
LOOSE = dict(K_Q=100.0, v_c_min=1e-3)


def _worst_values(o, max_pitch: float) -> dict[str, np.ndarray]:
    """Each run's worst value of what each corner limits, from the parts with the loose limits:
    the largest cond J, the smallest |v_c|, the largest |pitch| (every step), ee_error_max."""
    return {
        "left_q": LOOSE["K_Q"] * (1.0 - o.parts["guard left_q"]),
        "vc_low": LOOSE["v_c_min"] * (1.0 + o.parts["guard vc_low"]),
        "pitch": max_pitch * (1.0 - o.parts["guard pitch"]),
        "ee_error_max": o.metrics["ee_error_max"],
    }


@pytest.fixture(scope="module")
def corner_base(root):
    """certified.toml on 3 s flights with every limit loose: its uncertainty (the wind's direction
    and strength, the initial state: 11 dimensions) and what 1,024 of its draws reach."""
    s = am.load_scenario(root / "scenarios" / "certified.toml")
    s = replace(
        s,
        simulation=replace(s.simulation, duration=3.0, transient=1.0),
        limits=replace(s.limits, **LOOSE, max_pitch=1.5),
        requirements={},
    )
    u = uncertainty_of(s)
    learned = run_outcomes([u.draw(11, k)[:2] for k in range(1024)], {}, lanes=next(iter(lane_cores()), 1))
    return s, _worst_values(learned, 1.5)


@pytest.mark.parametrize("guard", list(CORNERS))
def test_falsifier_finds_each_guard_crossed_in_a_small_corner(corner_base, guard):
    """For each guard (and a requirement): its limit set where 0.3 % of 1,024 learning draws cross
    it. On 1,024 fresh draws at most 1 % fail, and of that guard only: a small corner. The
    falsifier, from the centre of the box, finds a run that crosses that guard and no other, and
    names it; `simulate` of the counterexample fails the same way."""
    base, reached = corner_base
    key, q = CORNERS[guard]
    limit = float(np.quantile(reached[guard], q))
    if guard == "ee_error_max":
        design = replace(base, requirements={"ee_error_max": limit})
    else:
        design = _with_limits(base, **{key: limit})
    u = uncertainty_of(design)
    fresh = run_outcomes([u.draw(12, k)[:2] for k in range(1024)], u.requirements, lanes=next(iter(lane_cores()), 1))
    assert 0 < fresh.failed.sum() <= 10
    name = f"requirement {guard}" if guard == "ee_error_max" else f"guard {guard}"
    assert all(fresh.nearest(k) == name for k in np.flatnonzero(fresh.failed))

    result = falsify(design)
    assert result.found, result.claim()
    example = result.counterexamples[0]
    assert example.nearest == name
    flown = am.simulate(example.scenario)
    if guard == "ee_error_max":
        assert flown.status.code == 0 and flown.metrics["ee_error_max"] > limit
    else:
        assert flown.status.code != 0 and example.status == guard
        assert flown.guard_margins[guard] < 0
    assert all(m >= 0 for g, m in flown.guard_margins.items() if g != guard)


def test_falsifier_finds_the_attitude_reference_flipping_in_a_small_corner(corner_base):
    """vc_down's threshold is fixed (|theta_c| = pi/2): the corner is made by the design instead.
    With eps = eps_bar = 1 the vertical command can exceed the weight; lambda2* is set by
    bisection where 3 or so of 1,024 learning draws command a downward thrust. Fresh draws fail
    rarely and only there, and the falsifier finds such a run and names the guard."""
    base, _ = corner_base
    lanes = next(iter(lane_cores()), 1)

    def design(lambda2: float):
        return replace(base, gains=replace(base.gains, lambda2_star=lambda2, eps_bar=1.0, eps=1.0))

    def crossings(lambda2: float, seed: int) -> tuple[int, object]:
        u = uncertainty_of(design(lambda2))
        o = run_outcomes([u.draw(seed, k)[:2] for k in range(1024)], u.requirements, lanes=lanes)
        return int((o.parts["guard vc_down"] < 0).sum()), o

    low, high = 6.0, 8.0  # 0 and 8 of the learning draws cross, measured
    assert crossings(low, 11)[0] == 0 and crossings(high, 11)[0] >= 3
    for _ in range(7):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if crossings(mid, 11)[0] < 3 else (low, mid)
    count, fresh = crossings(high, 12)
    assert 0 < fresh.failed.sum() <= 10 and count == fresh.failed.sum()
    assert all(fresh.nearest(k) == "guard vc_down" for k in np.flatnonzero(fresh.failed))
    result = falsify(design(high))
    assert result.found and result.counterexamples[0].nearest == "guard vc_down", result.claim()
    flown = am.simulate(result.counterexamples[0].scenario)
    assert flown.status.code != 0 and flown.guard_margins["vc_down"] < 0
    assert all(m >= 0 for g, m in flown.guard_margins.items() if g != "vc_down")
