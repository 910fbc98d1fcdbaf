"""verify-gains: hand-computed values for Tables 2-3, targeted violations, agreement with simulation."""

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from aerialmanip_cg.gain_conditions import verify_gains
from aerialmanip_cg.scenario import Wind
from aerialmanip_cg.simulation import simulate

ALL = {"5", "9a", "9b", "9c", "10", "16", "17", "21-left", "21-right", "local"}


@pytest.fixture(scope="module")
def paper_report(paper):
    return verify_gains(paper, maps=False)


def test_paper_tables_hand_computed(paper_report):
    r = paper_report
    assert r.condition("9a").lhs == pytest.approx(1.0) and r.condition("9a").rhs == pytest.approx(1.25)
    assert r.condition("9a").passed
    assert r.condition("9c").lhs == pytest.approx(6 / 150) and r.condition("9c").rhs == pytest.approx(1 / 2.4)
    assert r.condition("9b").rhs == pytest.approx(150 / 0.4)
    right = r.condition("21-right")
    assert right.lhs == pytest.approx(math.sqrt(3) * 150 * 0.1, abs=5e-3)  # 25.98 N
    assert right.lhs > 1.05 * 9.81 and not right.passed  # larger than M g = 10.30 N: no v can fit
    assert not r.condition("21-left").passed
    g = r.derived_gains
    assert (g["lambda2_bar"], g["k1_bar"], g["k2_bar"]) == pytest.approx((45.0, 0.3, 45.0))
    assert (g["lambda2"], g["k1"], g["k2"]) == pytest.approx((15.0, 0.1, 15.0))
    assert any("right half of (21) fails for every arm pose" in s for s in r.suggestions)
    assert not r.passed


def test_paper_tables_are_locally_unstable(paper_report):
    loc = paper_report.local
    assert not loc.stable and loc.spectral_abscissa > 0
    assert loc.fastest_mode.real < -800  # the end-effector velocity loop, m / (2 k2_bar) ~ 1.1 ms


def test_default_passes_everything(default):
    report = verify_gains(default, maps=False)
    failed = {c.id for c in report.conditions if not c.passed}
    assert failed == set(), failed
    assert {c.id for c in report.conditions} == ALL
    assert report.local.max_stable_rk4_step > default.simulation.step
    # The largest stable step agrees with the fastest eigenvalue on the real axis: 2.785 / |lambda|.
    assert report.local.max_stable_rk4_step == pytest.approx(2.785 / abs(report.local.fastest_mode), rel=2e-3)


def _gains(s, **kw):
    return replace(s, gains=replace(s.gains, **kw))


def _limits(s, **kw):
    return replace(s, limits=replace(s.limits, **kw))


VIOLATIONS = {
    # what is changed from default.toml -> the rows that must fail (implied ones included)
    "9a": (lambda s: _gains(s, lambda1_star=0.15), {"9a"}),
    "9b": (lambda s: replace(s, wind=replace(s.wind, force_ee=0.2)), {"9b"}),
    "9c": (lambda s: _gains(s, k2_star=28.0), {"9c"}),
    "5": (lambda s: _limits(s, K_Q=2.1), {"5"}),
    "17": (lambda s: _limits(s, v_c_min=3.0), {"17"}),
    # A larger K_Q empties the left half; (17) and the right half use the same v, so they follow.
    "21-left": (lambda s: _limits(s, K_Q=8.0), {"21-left", "21-right", "17"}),
    # (17) with v_c_min >= 0 implies the right half of (21): both fail together. A UAV loop this
    # fast needs a faster attitude loop too, or local stability goes as well.
    "21-right": (lambda s: _gains(s, eps=1.2, k_P=20.0, k_D=0.05), {"21-right", "17"}),
    "local": (lambda s: _gains(s, k_P=2.0, k_D=0.06), {"local"}),
}


@pytest.mark.parametrize("target", sorted(VIOLATIONS))
def test_targeted_violations_fail_exactly_their_rows(default, target):
    build, expected = VIOLATIONS[target]
    report = verify_gains(build(default), maps=False)
    failed = {c.id for c in report.conditions if not c.passed}
    assert failed == expected


def calm(s):
    return replace(
        s, wind=Wind(), reference=replace(s.reference, sines=()), simulation=replace(s.simulation, duration=30.0)
    )


def test_local_verdict_agrees_with_simulation(default):
    stable = calm(default)
    unstable = _gains(calm(default), k_P=2.0, k_D=0.06)
    assert verify_gains(stable, maps=False).local.stable
    assert not verify_gains(unstable, maps=False).local.stable
    good = simulate(stable)
    assert good.status.ok and np.linalg.norm(good.uav_error[-1]) < 1e-4
    bad = simulate(unstable)
    # The saturations bound the inputs, so the unstable equilibrium is left for a bounded limit
    # cycle rather than infinity: the attitude keeps oscillating and the errors do not vanish.
    last = bad.t > bad.t[-1] - 10.0
    assert np.abs(bad.x[last, 3:5]).max() > 1e-2
    assert np.linalg.norm(bad.uav_error[last], axis=1).max() > 1e-4


def test_maps_and_json(default, tmp_path, root):
    out = tmp_path / "maps.png"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "aerialmanip_cg.cli",
            "verify-gains",
            str(root / "scenarios/default.toml"),
            "--json",
            "--plot",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    ids = [c["id"] for c in data["conditions"]]
    assert set(ids) == ALL
    for c in data["conditions"]:
        assert set(c) >= {"id", "equation", "lhs", "rhs", "margin", "pass"}
    assert data["local_stability"]["stable"] and data["K_Q"]["reachable"]
    assert data["admissible"]["best_eps"] is not None
    assert out.exists() and (tmp_path / "maps_attitude.png").exists()
    paper = subprocess.run(
        [sys.executable, "-m", "aerialmanip_cg.cli", "verify-gains", str(root / "scenarios/paper.toml")],
        capture_output=True,
        text=True,
    )
    assert paper.returncode == 1 and "FAIL" in paper.stdout


def test_unreachable_reference_is_reported(default):
    far = replace(default, reference=replace(default.reference, p_e0=np.array([1.0, 0.0, 0.0])))
    report = verify_gains(far, maps=False)
    five = report.condition("5")
    assert not five.passed and "out of reach" in five.note
    assert not report.condition("local").passed
