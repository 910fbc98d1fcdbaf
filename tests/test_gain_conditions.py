"""verify-gains: hand-computed values for Tables 2-3, targeted violations, no false pass against
fresh simulation, tune."""

import json
import math
import subprocess
import sys
import tomllib
from dataclasses import replace

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg.gains import tune, verify_gains
from aerialmanip_cg.scenario import Wind
from aerialmanip_cg.simulation import simulate

PAPER = {"5", "9a", "9b", "9c", "d", "9c-uav", "16", "17", "21-left", "21-right", "vc-up", "thrust", "tilt"}
CONDITIONS = PAPER | {"9b-units", "d-units"}
EVIDENCE = {"local", "rk4"}
SQRT3 = math.sqrt(3.0)


@pytest.fixture(scope="module")
def paper_report(paper):
    return verify_gains(paper, maps=False, runs=False)


@pytest.fixture(scope="module")
def retired(root):
    """The design that passed every row of the old verify-gains (the paper's rows and 9 runs)."""
    return am.load_scenario(root / "tests" / "data" / "retired_certified.toml")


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


def test_default_fails_the_uav_loop_rows_and_the_units_forms(default):
    """The default's gains work in most runs but not by the UAV loop's conditions: 4 k1* lambda1* =
    4 alone exceeds lambda2* / (4 M) = 0.476, and k2* = 40 < 144 M k1* = 302. In m/s^2, (9b) reads
    0.03 / (0.1 x 0.15) + 4 = 6 > 2 / 0.4 = 5."""
    report = verify_gains(default, maps=False, runs=False)
    assert {c.id for c in report.conditions} == CONDITIONS | EVIDENCE
    assert {c.id for c in report.conditions if not c.passed} == {"d", "9c-uav", "9b-units", "d-units"}
    d = report.condition("d")
    assert d.lhs == pytest.approx(0.3 / 0.25 + 4) and d.rhs == pytest.approx(2 / 4.2)
    units = report.condition("9b-units")
    assert units.lhs == pytest.approx(0.03 / (0.1 * 0.15) + 4) and units.rhs == pytest.approx(5.0)
    assert not report.passed and report.locally_stable


def test_the_old_false_pass_is_refused(retired):
    """The retired design passes every one of the paper's printed rows and local stability, as it
    passed the old verify-gains; it leaves Q from some of its own initial states, and the new
    verdict says so: no certificate, counterexamples found, and (9b) in m/s^2 fails (3.620 > 3.363)."""
    report = verify_gains(retired, maps=False)
    assert all(c.passed for c in report.sufficient if c.id in PAPER) and report.locally_stable
    assert report.condition("9b-units").lhs == pytest.approx(3.620, abs=1e-3)
    assert report.condition("9b-units").rhs == pytest.approx(3.363, abs=1e-3)
    assert not report.certificate.holds and report.falsification.found and not report.passed
    assert report.local.max_stable_rk4_step == pytest.approx(2.785 / abs(report.local.fastest_mode), rel=2e-3)
    # Gamma_eta is not small along the retired design's own run: the assumption of d fails.
    assert report.sup_gamma_eta_d > 1.0 > report.disturbances["d"]


def test_windy_copy_is_refused(default, retired):
    """The issue's probe: force_uav 0.2 -> 0.6 leaves Q in simulation; the check must refuse it."""
    for base in (default, retired):
        windy = replace(base, wind=replace(base.wind, force_uav=0.6))
        report = verify_gains(windy, maps=False, risk=0.05, beta=1e-3, budget=200)
        assert not report.passed and not report.condition("d").passed
    assert not simulate(replace(default, wind=replace(default.wind, force_uav=0.6))).status.ok


def _gains(s, **kw):
    return replace(s, gains=replace(s.gains, **kw))


def _limits(s, **kw):
    return replace(s, limits=replace(s.limits, **kw))


def _wind(s, **kw):
    return replace(s, wind=replace(s.wind, **kw))


VIOLATIONS = {
    # what is changed from the retired design -> the sufficient conditions that must fail (besides
    # 9b-units, which it fails already)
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
def test_targeted_violations_fail_exactly_their_rows(retired, target):
    build, expected = VIOLATIONS[target]
    report = verify_gains(build(retired), maps=False, runs=False)
    failed = {c.id for c in report.sufficient if not c.passed} - {"9b-units", "d-units"}
    assert failed == expected


def test_no_false_pass_over_a_grid(root, default):
    """Whenever verify-gains passes, fresh draws of the declared uncertainty (a seed it never ran)
    fail no more often than it claims: at most the 1 - 1e-6 quantile of Binomial(300, risk). The
    grid varies the wind on the UAV, the end-effector mass and the gains, and uses a quick
    certificate (risk 5 % at confidence 1 - 1e-3: 135 runs) so that passes and failures both occur."""
    from scipy import stats

    from aerialmanip_cg.gains.certificate import certify

    tuned = am.load_scenario(root / "scenarios" / "certified.toml")
    verdicts = []
    for f_uav in (0.1, 0.4):
        for m in (0.08, 0.12):
            for gains in (tuned.gains, default.gains):
                s = replace(tuned, gains=gains, wind=replace(tuned.wind, force_uav=f_uav))
                s = replace(s, plant=replace(s.plant, m=m), controller_model=None)
                report = verify_gains(s, maps=False, risk=0.05, beta=1e-3, budget=400)
                verdicts.append(report.passed)
                if report.passed:
                    fresh = certify(s, runs=300, seed=424_242)
                    assert fresh.failures <= stats.binom.ppf(1 - 1e-6, 300, 0.05), (f_uav, m, gains)
    assert any(verdicts) and not all(verdicts), verdicts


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
            "default",
            "--theory-only",
            "--json",
            "--plot",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 1, run.stderr
    data = json.loads(run.stdout)
    assert {c["id"] for c in data["conditions"]} == CONDITIONS | EVIDENCE
    assert {c["id"] for c in data["conditions"] if c["group"] == "evidence"} == EVIDENCE
    for c in data["conditions"]:
        assert set(c) >= {"id", "group", "equation", "lhs", "rhs", "margin", "pass"}
    assert data["theory_only"] and data["certificate"] is None and data["verdict"].startswith("FAIL (theory only")
    assert data["local_stability"]["stable"] and data["K_Q"]["reachable"]
    assert out.exists() and (tmp_path / "maps_attitude.png").exists()
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "aerialmanip_cg.cli",
            "verify-gains",
            str(root / "scenarios/paper.toml"),
            "--theory-only",
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 1 and "FAIL" in res.stdout and "Local stability" in res.stdout


def test_unreachable_reference_is_reported(default):
    far = replace(default, reference=replace(default.reference, p_e0=np.array([1.0, 0.0, 0.0])))
    report = verify_gains(far, maps=False, runs=False)
    five = report.condition("5")
    assert not five.passed and "out of reach" in five.note
    assert not report.condition("local").passed


def test_tune_writes_only_gains_and_beats_its_input(root, tmp_path):
    """A short robust search from the retired design: on the same design draws it fails no more
    and tracks better than its input; the written file differs from the input only in [gains] and
    its header, and a second tune replaces that header instead of adding another."""
    from aerialmanip_cg.gains.tune import tuned_text

    source = root / "tests" / "data" / "retired_certified.toml"
    s = am.load_scenario(source)
    r = tune(s, keep=("k_D",), design_draws=24, evaluations=36, rounds=1, budget=200)
    assert r.tradeoff and r.objective <= r.baseline and r.gains.k_D == s.gains.k_D
    text = tuned_text(source.read_text(), r)
    before, after = tomllib.loads(source.read_text()), tomllib.loads(text)
    assert {k: v for k, v in before.items() if k != "gains"} == {k: v for k, v in after.items() if k != "gains"}
    assert text.startswith("#: [gains] by `aerialmanip-cg tune`") and "verify-gains:" in text
    again = tuned_text(text, r)
    assert again.count("#: [gains] by") == 1
    # Edited as TOML, not by pattern: a "[gains]" line inside a multi-line description, a table
    # written [ gains ], or none at all (every gain at its default) all fly the tuned gains, and
    # every comment of the input is kept.
    plain = source.read_text()
    description = next(line for line in plain.splitlines() if line.startswith("description = "))
    hostile = plain.replace("\n[gains]", "\n[ gains ]  # spaced").replace(
        description, 'description = """Retired\n[gains]\nk1_star = 99.0\n"""', 1
    )
    gains_start = plain.index("\n[gains]") + 1
    no_gains = plain[:gains_start] + plain[plain.index("\n[", gains_start + 1) + 1 :]
    for variant in (hostile, no_gains):
        written = tuned_text(variant, r)
        assert am.load_scenario(written).gains == r.gains
        kept = [line for line in variant.splitlines() if line.lstrip().startswith("#")]
        assert all(line in written for line in kept)


def test_tune_refuses_what_it_cannot_search(retired):
    with pytest.raises(am.ScenarioError, match="no gain named"):
        tune(retired, keep=("k_Q",))
    with pytest.raises(am.ScenarioError, match="nothing to tune"):
        tune(retired, keep=tuple(am.scenario.GAIN_NAMES))


def test_tune_certifies_on_draws_its_design_never_saw(root, tmp_path, capsys):
    """Each round's certificate has a seed of its own, held at beta / rounds; a failed round's
    seed joins the design seeds (its failures join the design draws); the file records both, and
    verify-gains refuses to certify it on a design seed, through main."""
    from aerialmanip_cg.gains.certificate import BETA, sample_size
    from aerialmanip_cg.gains.provenance import design_seeds
    from aerialmanip_cg.gains.tune import _DESIGN_SEED, certificate_seed, write_tuned

    # model_error's uncertainty fails a quarter of the default gains' runs: a short search cannot
    # pass its first certificate, so the second round runs.
    source = root / "scenarios" / "model_error.toml"
    r = tune(am.load_scenario(source), seed=3, design_draws=8, evaluations=12, rounds=2, budget=32)
    assert r.rounds == 2 and r.design_seeds[0] == _DESIGN_SEED + 3
    assert r.certificate_seed == certificate_seed(3, r.rounds) and r.certificate_seed not in r.design_seeds
    assert r.design_seeds[1:] == [certificate_seed(3, k) for k in range(1, r.rounds)]
    assert r.report.certificate.seed == r.certificate_seed
    assert r.report.certificate.runs == sample_size(0.01, BETA / 2) > sample_size(0.01, BETA)
    out = tmp_path / "tuned.toml"
    write_tuned(source, r, out)
    assert design_seeds(out.read_text()) == set(r.design_seeds)
    code, _, err = run_cli(["verify-gains", out, "--seed", str(_DESIGN_SEED + 3), "--budget", "32"], capsys)
    assert code == 2 and "its design saw the draws of seed 1000000003" in err
    code, _, err = run_cli(["verify-gains", out, "--budget", "32", "--quiet"], capsys)
    assert code in (0, 1), err
