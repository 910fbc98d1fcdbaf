"""verify-gains: hand-computed values for Tables 2-3, targeted violations, no false pass against
simulation, tune."""

import json
import math
import subprocess
import sys
import tomllib
from dataclasses import replace

import numpy as np
import pytest

import aerialmanip_cg as am
from aerialmanip_cg.gains import tune, verify_gains
from aerialmanip_cg.scenario import Wind
from aerialmanip_cg.simulation import simulate

CONDITIONS = {"5", "9a", "9b", "9c", "d", "9c-uav", "16", "17", "21-left", "21-right", "vc-up", "thrust", "tilt"}
EVIDENCE = {"local", "rk4", "run"}
SQRT3 = math.sqrt(3.0)


@pytest.fixture(scope="module")
def paper_report(paper):
    return verify_gains(paper, maps=False)


@pytest.fixture(scope="module")
def certified(root):
    return am.load_scenario(root / "scenarios" / "certified.toml")


def _d2_amplitude(s):
    """sqrt(sum over axes (sum of amplitude (2 pi f)^2)^2), written out from the sines."""
    per_axis = {
        a: sum(x.amplitude * (2 * math.pi * x.frequency) ** 2 for x in s.reference.sines if x.axis == a) for a in "xyz"
    }
    return math.sqrt(sum(v * v for v in per_axis.values())), per_axis["z"]


def test_paper_tables_hand_computed(paper, paper_report):
    r = paper_report
    assert r.condition("9a").lhs == pytest.approx(1.0) and r.condition("9a").rhs == pytest.approx(1.25)
    assert r.condition("9a").passed
    assert r.condition("9c").lhs == pytest.approx(6 / 150) and r.condition("9c").rhs == pytest.approx(1 / 2.4)
    # (9b): nu_M / eps_bar + 4 k1* lambda1* = (0.05 x 1.5) / 0.3 + 4 x 1 x 5 = 20.25 < 150 / 0.4
    assert r.condition("9b").lhs == pytest.approx(20.25) and r.condition("9b").rhs == pytest.approx(375.0)
    # d: sup|d| / eps + 4 k1* lambda1* = (0.5 x 1.5) / 0.1 + 20 = 27.5 < 150 / (4 x 1.05) = 35.71
    assert r.condition("d").lhs == pytest.approx(27.5) and r.condition("d").rhs == pytest.approx(150 / 4.2)
    assert r.condition("d").passed
    # 9c-uav: 6 / 150 = 0.04 > 1 / (24 x 1.05) = 0.0397: fails by a hair
    assert r.condition("9c-uav").rhs == pytest.approx(1 / 25.2) and not r.condition("9c-uav").passed
    # (21), left: M g - sqrt(3) K_Q (m g + m D2* + eps_bar lambda2*), about -787 N
    d2, d2z = _d2_amplitude(paper)
    left = 1.05 * 9.81 - SQRT3 * 10.0 * (0.1 * 9.81 + 0.1 * d2 + 0.3 * 150)
    assert left == pytest.approx(-787.0, abs=0.5)
    assert r.condition("21-left").rhs == pytest.approx(left, rel=1e-12) and not r.condition("21-left").passed
    right = r.condition("21-right")
    assert right.lhs == pytest.approx(SQRT3 * 150 * 0.1)  # 25.98 N > M g: no v can fit
    assert right.lhs > 1.05 * 9.81 and not right.passed
    # vc-up: (M + m) g - m D2z* - (eps_bar + eps) lambda2* = 11.28 - 0.039 - 60 < 0: v_c can point down
    assert r.condition("vc-up").rhs == pytest.approx(1.15 * 9.81 - 0.1 * d2z - 0.4 * 150)
    assert not r.condition("vc-up").passed
    # thrust: (M + m) g + m D2* + sqrt(3) 0.4 x 150 = 115.3 N > T_max = 30 N
    assert r.condition("thrust").lhs == pytest.approx(1.15 * 9.81 + 0.1 * d2 + SQRT3 * 60)
    g = r.derived_gains
    assert (g["lambda2_bar"], g["k1_bar"], g["k2_bar"]) == pytest.approx((45.0, 0.3, 45.0))
    assert (g["lambda2"], g["k1"], g["k2"]) == pytest.approx((15.0, 0.1, 15.0))
    assert any("right half of (21) fails for every arm pose" in s for s in r.suggestions)
    assert not r.passed


def test_bounds_are_upper_bounds_of_the_sampled_reference(paper_report, default):
    for report in (paper_report, verify_gains(default, maps=False, runs=False)):
        for name, b in report.bounds.items():
            assert b.sampled <= b.value * (1 + 1e-12), name
    d2, _ = _d2_amplitude(default)
    assert verify_gains(default, maps=False, runs=False).bounds["D2"].value == pytest.approx(d2)


def test_paper_tables_are_locally_unstable(paper_report):
    loc = paper_report.local
    assert not loc.stable and loc.spectral_abscissa > 0
    assert loc.fastest_mode.real < -800  # the end-effector velocity loop, m / (2 k2_bar) ~ 1.1 ms


def test_default_fails_only_the_uav_loop_rows(default):
    """The default's gains work in simulation but not by the UAV loop's conditions: 4 k1* lambda1* =
    4 alone exceeds lambda2* / (4 M) = 0.476, and k2* = 40 < 144 M k1* = 302."""
    report = verify_gains(default, maps=False)
    assert {c.id for c in report.conditions} == CONDITIONS | EVIDENCE
    assert {c.id for c in report.conditions if not c.passed} == {"d", "9c-uav"}
    d = report.condition("d")
    assert d.lhs == pytest.approx(0.3 / 0.25 + 4) and d.rhs == pytest.approx(2 / 4.2)
    assert not report.passed
    assert all(c.passed for c in report.evidence)


def test_certified_passes_every_row(certified):
    report = verify_gains(certified, maps=False)
    assert {c.id for c in report.conditions if not c.passed} == set()
    assert report.passed
    assert report.local.max_stable_rk4_step > certified.simulation.step
    # The largest stable step agrees with the fastest eigenvalue on the real axis: 2.785 / |lambda|.
    assert report.local.max_stable_rk4_step == pytest.approx(2.785 / abs(report.local.fastest_mode), rel=2e-3)


def test_windy_copy_is_refused_naming_d(default, certified):
    """The issue's probe: force_uav 0.2 -> 0.6 leaves Q in simulation; the check must refuse it."""
    for base in (default, certified):
        windy = replace(base, wind=replace(base.wind, force_uav=0.6))
        report = verify_gains(windy, maps=False)
        assert not report.passed and not report.condition("d").passed
    assert not simulate(replace(default, wind=replace(default.wind, force_uav=0.6))).status.ok


def _gains(s, **kw):
    return replace(s, gains=replace(s.gains, **kw))


def _limits(s, **kw):
    return replace(s, limits=replace(s.limits, **kw))


def _wind(s, **kw):
    return replace(s, wind=replace(s.wind, **kw))


VIOLATIONS = {
    # what is changed from certified.toml -> the sufficient conditions that must fail
    "9a": (lambda s: _gains(s, lambda1_star=0.01), {"9a"}),
    "9b": (lambda s: _wind(s, force_ee=0.2), {"9b"}),
    "d": (lambda s: _wind(s, force_uav=0.6), {"d"}),
    # 6 k1*/k2* < 1/(24 M) needs k1* < 2.16; k1* also enters d through 4 k1* lambda1*.
    "9c-uav": (lambda s: _gains(s, k1_star=2.5), {"9c-uav", "d"}),
    "5": (lambda s: _limits(s, K_Q=2.1), {"5"}),
    "17": (lambda s: _limits(s, v_c_min=3.0), {"17"}),
    # A larger K_Q empties the left half; (17) and the right half use the same v, so they follow.
    "21-left": (lambda s: _limits(s, K_Q=8.0), {"21-left", "21-right", "17"}),
    "thrust": (lambda s: _limits(s, T_max=12.0), {"thrust"}),
    "tilt": (lambda s: _limits(s, max_pitch=0.1), {"tilt"}),
}


@pytest.mark.parametrize("target", sorted(VIOLATIONS))
def test_targeted_violations_fail_exactly_their_rows(certified, target):
    build, expected = VIOLATIONS[target]
    report = verify_gains(build(certified), maps=False, runs=False)
    failed = {c.id for c in report.sufficient if not c.passed}
    assert failed == expected


def test_no_false_pass_over_a_grid(certified, default):
    """Whenever every row passes (conditions and evidence), runs from other initial states complete.
    The grid varies the wind on the UAV and on the end-effector, the end-effector mass and the gains."""
    gain_sets = {
        "certified": certified.gains,
        "default": default.gains,
        "certified x1.3 lambda2*": replace(certified.gains, lambda2_star=1.3 * certified.gains.lambda2_star),
    }
    passed = failed = 0
    for f_uav in (0.05, 0.1, 0.2):
        for f_ee in (0.02, 0.1):
            for m in (0.08, 0.1, 0.12):
                for gains in gain_sets.values():
                    s = replace(
                        certified,
                        gains=gains,
                        wind=replace(certified.wind, force_uav=f_uav, force_ee=f_ee),
                        plant=replace(certified.plant, m=m),
                        controller_model=None,
                    )
                    s = replace(s, controller_model=s.plant)
                    if not verify_gains(s, maps=False).passed:
                        failed += 1
                        continue
                    passed += 1
                    for seed in (101, 202, 303, 404):
                        res = simulate(replace(s, initial=replace(s.initial, seed=seed)))
                        assert res.status.ok, (f_uav, f_ee, m, gains, seed, res.status.reason)
    assert passed >= 3 and failed >= 3, (passed, failed)


def test_v_c_up_row_agrees_with_simulation(default):
    """A design whose UAV feedback can outweigh the vehicle fails vc-up, and its run stops on the
    vc_down guard."""
    s = replace(
        _gains(default, eps=1.0, lambda2_star=20.0, eps_bar=0.01),
        reference=replace(default.reference, p=np.array([0.0, 0.0, -5.0])),
    )
    report = verify_gains(s, maps=False, runs=False)
    assert not report.condition("vc-up").passed
    assert simulate(s).status.reason.startswith("v_c points down")


def calm(s):
    return replace(
        s, wind=Wind(), reference=replace(s.reference, sines=()), simulation=replace(s.simulation, duration=30.0)
    )


def test_local_verdict_agrees_with_simulation(default):
    stable = calm(default)
    unstable = _gains(calm(default), k_P=2.0, k_D=0.06)
    assert verify_gains(stable, maps=False, runs=False).local.stable
    assert not verify_gains(unstable, maps=False, runs=False).local.stable
    good = simulate(stable)
    assert good.status.ok and np.linalg.norm(good.uav_error[-1]) < 1e-4
    bad = simulate(unstable)
    # The saturations bound the inputs, so the unstable equilibrium is left for a bounded limit
    # cycle rather than infinity: the attitude keeps oscillating and the errors do not vanish.
    last = bad.t > bad.t[-1] - 10.0
    assert np.abs(bad.x[last, 3:5]).max() > 1e-2
    assert np.linalg.norm(bad.uav_error[last], axis=1).max() > 1e-4


def test_maps_and_json(tmp_path, root):
    out = tmp_path / "maps.png"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "aerialmanip_cg.cli",
            "verify-gains",
            str(root / "scenarios/certified.toml"),
            "--json",
            "--plot",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    assert {c["id"] for c in data["conditions"]} == CONDITIONS | EVIDENCE
    assert {c["id"] for c in data["conditions"] if c["group"] == "evidence"} == EVIDENCE
    for c in data["conditions"]:
        assert set(c) >= {"id", "group", "equation", "lhs", "rhs", "margin", "pass"}
    assert data["passed"] and data["local_stability"]["stable"] and data["K_Q"]["reachable"]
    assert out.exists() and (tmp_path / "maps_attitude.png").exists()
    for name in ("paper", "default"):
        res = subprocess.run(
            [sys.executable, "-m", "aerialmanip_cg.cli", "verify-gains", str(root / f"scenarios/{name}.toml")],
            capture_output=True,
            text=True,
        )
        assert res.returncode == 1 and "FAIL" in res.stdout and "Evidence" in res.stdout


def test_unreachable_reference_is_reported(default):
    far = replace(default, reference=replace(default.reference, p_e0=np.array([1.0, 0.0, 0.0])))
    report = verify_gains(far, maps=False, runs=False)
    five = report.condition("5")
    assert not five.passed and "out of reach" in five.note
    assert not report.condition("local").passed


def test_tune_repairs_broken_gains_and_writes_only_gains(certified, root, tmp_path):
    """The default's gains on the certified vehicle fail d and 9c-uav; tune finds a passing set,
    its run completes, and the written file differs from the input only in [gains]."""
    text = (root / "scenarios" / "certified.toml").read_text()
    broken_gains = tomllib.loads((root / "scenarios" / "default.toml").read_text())["gains"]
    lines = [f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"' for k, v in broken_gains.items()]
    start = text.index("\n[gains]") + 1
    end = text.index("\n[limits]") + 1
    broken = tmp_path / "broken.toml"
    broken.write_text(text[:start] + "[gains]\n" + "\n".join(lines) + "\n\n" + text[end:])
    assert not verify_gains(am.load_scenario(broken), maps=False).passed
    out = tmp_path / "tuned.toml"
    cli = subprocess.run(
        [sys.executable, "-m", "aerialmanip_cg.cli", "tune", str(broken), "--out", str(out), "--keep", "k_D"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert cli.returncode == 0, cli.stdout + cli.stderr
    tuned = am.load_scenario(out)
    report = verify_gains(tuned, maps=False)
    assert report.passed and simulate(tuned).status.ok
    assert tuned.gains.k_D == broken_gains["k_D"]
    before, after = tomllib.loads(broken.read_text()), tomllib.loads(out.read_text())
    assert {k: v for k, v in before.items() if k != "gains"} == {k: v for k, v in after.items() if k != "gains"}
    assert out.read_text().startswith("# [gains] written by `aerialmanip-cg tune`")


def test_tune_says_when_no_gains_exist(paper, certified):
    r = tune(paper)
    assert not r.passed and "no gains can pass (21), (17), (9b) and d" in r.reason and "m below" in r.reason
    r = tune(certified, paper_ordering=True)
    assert not r.passed and "eps_bar > eps" in r.reason
    with pytest.raises(am.ScenarioError, match="no gain named"):
        tune(certified, keep=("k_Q",))
