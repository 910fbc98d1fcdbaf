"""Verdicts by sampling and search: the certificate, the falsifier, the margin, and the theory rows
they stand beside. Each verdict is tested against runs it did not see."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli
from scipy import integrate, stats

import aerialmanip_cg as am
from aerialmanip_cg import cli
from aerialmanip_cg.gains import provenance
from aerialmanip_cg.gains.certificate import certify, sample_size, upper_bound
from aerialmanip_cg.gains.falsify import falsify, write_counterexamples
from aerialmanip_cg.gains.stability import sampled_factors, sampled_map
from aerialmanip_cg.runs import lane_cores, run_outcomes
from aerialmanip_cg.scenario import scenario_toml
from aerialmanip_cg.uncertainty import UncertaintyError, uncertainty_of

COUNTEREXAMPLES = sorted((Path(__file__).parent / "counterexamples").glob("*.toml"))


@pytest.fixture(scope="module")
def certified(root):
    return am.load_scenario(root / "scenarios" / "certified.toml")


def test_sample_size_is_the_smallest_that_certifies():
    for eps, beta in ((0.01, 1e-6), (0.05, 1e-3), (0.001, 1e-9)):
        n = sample_size(eps, beta)
        assert (1 - eps) ** n <= beta < (1 - eps) ** (n - 1)
    assert sample_size(0.01, 1e-6) == 1375


def test_clopper_pearson_upper_bound_is_exact():
    """P(Binomial(n, p_up) <= k) = beta at the bound: the test's own binomial CDF, not the code's."""
    for k, n, beta in ((0, 1375, 1e-6), (3, 500, 0.05), (42, 500, 1e-3)):
        p = upper_bound(k, n, beta)
        assert stats.binom.cdf(k, n, p) == pytest.approx(beta, rel=1e-6)
    assert upper_bound(0, 1375, 1e-6) == pytest.approx(1 - 1e-6 ** (1 / 1375), rel=1e-9)


def test_margin_is_negative_iff_the_run_fails(default):
    """On 256 draws of the default's uncertainty, with a requirement tight enough that guards and
    requirements both fail runs: margin < 0 exactly where a guard fired or ee_error_max > 8 mm,
    on the scalar core and on the lane core alike."""
    tight = replace(default, requirements={"ee_error_max": 0.008}, limits=replace(default.limits, K_Q=2.4))
    u = uncertainty_of(tight)
    runs = [u.draw(3, k)[:2] for k in range(256)]
    scalar = run_outcomes(runs, u.requirements, lanes=1)
    stopped = scalar.status != "completed"
    missed = scalar.metrics["ee_error_max"] > 0.008
    assert stopped.sum() >= 3 and (missed & ~stopped).sum() >= 3
    np.testing.assert_array_equal(scalar.failed, stopped | missed)
    np.testing.assert_array_equal(scalar.margin < 0, scalar.failed)
    for lanes in lane_cores():
        vec = run_outcomes(runs, u.requirements, lanes=lanes)
        np.testing.assert_array_equal(vec.failed, scalar.failed)
        np.testing.assert_allclose(vec.margin, scalar.margin, rtol=1e-7, atol=1e-9)


def test_guard_margin_reaches_zero_where_the_guard_fires(default):
    """A run whose arm leaves Q: its margin is (K_Q - cond J)/K_Q at the stop, just below 0."""
    tight = replace(default, limits=replace(default.limits, K_Q=2.0))
    res = am.simulate(tight)
    assert res.status.reason.startswith("the arm left Q")
    assert -5e-3 < res.metrics["guard_margin"] < 0  # within one 4 ms step of the crossing
    assert res.metrics["guard_margin"] == pytest.approx((2.0 - res.cond_J[-1]) / 2.0, abs=1e-12)


def test_certificate_draws_are_a_random_campaign(default):
    """The certificate's runs are those of a campaign with sampling = "random" over the same
    dispersions and seed: the same failures, by an independent path (the campaign engine)."""
    from aerialmanip_cg.campaign import run_campaign
    from aerialmanip_cg.campaign.spec import parse_campaign

    cert = certify(default, runs=160, seed=5)
    spec = {
        "scenario": str(Path(default.source)),
        "runs": 160,
        "seed": 5,
        "dispersions": default.uncertainty,
        "failure": default.requirements,
    }
    table = run_campaign(parse_campaign(spec, str(Path(default.source).parent / "c.toml")), workers=2, figures=False)
    np.testing.assert_array_equal(table.runs["failed"].to_numpy(), cert.outcomes.failed)
    np.testing.assert_allclose(table.runs["margin"].to_numpy(), cert.outcomes.margin, rtol=1e-12)


def test_a_pass_holds_on_fresh_draws(certified):
    """The shipped certified design passes verify-gains; on 600 fresh draws (seeds it never ran)
    its failures stay within its claimed risk: at most the 1 - 1e-6 quantile of Binomial(600, 1 %)."""
    report = am.verify_gains(certified, maps=False)
    assert report.passed, report.verdict()
    fresh = certify(certified, runs=600, seed=987_654)
    assert fresh.failures <= stats.binom.ppf(1 - 1e-6, 600, report.certificate.risk)


def test_falsifier_finds_the_failures_of_a_design_that_only_the_old_rows_passed(root, tmp_path, capsys):
    """The retired certified.toml gains (they passed every row of the old verify-gains) on the
    default vehicle: the falsifier finds a failing run within its default budget, and the file
    it writes fails again under `simulate`."""
    old = am.load_scenario(root / "tests" / "data" / "retired_certified.toml")
    result = falsify(old)
    assert result.found and result.runs <= 2000 and result.worst_margin < 0
    paths = write_counterexamples(result, tmp_path, old)
    for path in paths:
        code, out, _ = run_cli(["simulate", path, "--out", tmp_path / path.stem, "--no-plots"], capsys)
        assert code == 1 and "left Q" in out


@pytest.mark.parametrize("path", COUNTEREXAMPLES, ids=[p.stem for p in COUNTEREXAMPLES])
def test_counterexamples_still_fail(path):
    """Each kept counterexample still fails with the gains that produced it."""
    s = am.load_scenario(path)
    res = am.simulate(s)
    req = uncertainty_of(s).requirements
    assert not res.status.ok or any(res.metrics[k] > v for k, v in req.items())


def test_verify_gains_from_the_command_line(root, tmp_path, capsys):
    code, out, _ = run_cli(["verify-gains", "default", "--theory-only"], capsys)
    assert code == 1 and "theory only" in out and "q(t) in Q along the trajectory" in out
    code, out, _ = run_cli(
        [
            "verify-gains",
            "default",
            "--risk",
            "0.1",
            "--confidence",
            "1-1e-2",
            "--budget",
            "64",
            "--out",
            tmp_path / "cx",
            "--json",
        ],
        capsys,
    )
    import json

    doc = json.loads(out)
    assert doc["certificate"]["runs"] == sample_size(0.1, 1e-2) == 44
    assert code == (0 if doc["passed"] else 1)
    for bad in (["--risk", "1.5"], ["--confidence", "1"], ["--budget", "0"]):
        with pytest.raises(SystemExit) as exc:
            cli.main(["verify-gains", "default", *bad])
        assert exc.value.code == 2


def test_falsify_and_replay_from_the_command_line(root, tmp_path, capsys):
    src = root / "tests" / "data" / "retired_certified.toml"
    code, out, _ = run_cli(["falsify", src, "--out", tmp_path / "f", "--quiet"], capsys)
    assert code == 1 and "counterexample" in out
    assert sorted(p.name for p in (tmp_path / "f").iterdir())[0] == "counterexample-1.toml"
    # A certificate's failure replays from its run and seed: the same stop, at the same time.
    cert = certify(am.load_scenario(src), runs=200, seed=2)
    assert cert.failed
    fail = cert.failed[0]
    code, out, _ = run_cli(
        ["simulate", src, "--draw", fail.run, "--seed", 2, "--out", tmp_path / "r", "--no-plots"], capsys
    )
    assert code == 1 and f"t = {fail.t_stop:.4f} s" in out


def test_bad_uncertainty_is_named(default):
    bad = replace(default, uncertainty={"plant.mass": {"distribution": "uniform", "low": 1, "high": 2}})
    with pytest.raises(UncertaintyError, match="has no key 'mass'"):
        am.verify_gains(bad)
    twice = replace(
        default,
        uncertainty={
            "plant.l[0]": {"distribution": "uniform", "low": 0.1, "high": 0.2},
            "plant.l[00]": {"distribution": "uniform", "low": 0.1, "high": 0.2},
        },
    )
    with pytest.raises(UncertaintyError, match="disperse the same value"):
        uncertainty_of(twice)
    with pytest.raises(UncertaintyError, match="unknown key"):
        uncertainty_of(replace(default, requirements={"ee_eror_max": 0.1}))


def test_scenario_files_round_trip(root):
    """scenario_toml writes every value: loading it gives the same scenario back."""
    for path in sorted((root / "scenarios").glob("*.toml")):
        s = am.load_scenario(path)
        back = am.load_scenario(scenario_toml(s, "header"))
        assert back.plant.values() == s.plant.values() and back.gains == s.gains and back.wind == s.wind
        np.testing.assert_array_equal(back.initial.spread, s.initial.spread)
        assert back.simulation == s.simulation and back.uncertainty == s.uncertainty
        assert back.controller_model.values() == s.controller_model.values()


def test_sampled_loop_matches_the_generated_held_step(certified):
    """The zero-order-hold map from (A, B, K) equals finite differences of the generated
    cl_rk4_sampled step (the code that runs), at a frozen hover point."""
    from aerialmanip_cg.core import call
    from aerialmanip_cg.kinematics import arm
    from aerialmanip_cg.simulation import closed_loop_params

    s = certified
    q = s.initial.nominal[6:9]
    target = arm(q, s.plant).f_kin[0]  # the UAV at the origin with zero attitude: body = inertial
    frozen = replace(s, reference=replace(s.reference, p_e0=target, sines=()), wind=replace(s.wind, s0=0.0, s1=0.0))
    params = closed_loop_params(frozen)
    x = np.zeros(18)
    x[6:9] = q
    A, B, K, _ = sampled_factors(s, q, target)
    for h in (0.002, 0.004):
        e = 1e-7
        points = np.concatenate([x + e * np.eye(18), x - e * np.eye(18)])
        (nxt, *_), _ = call("cl_rk4_sampled_quadratic", 36, [np.zeros((36, 1)), np.full((36, 1), h), points, params])
        direct = ((nxt[:18] - nxt[18:]) / (2 * e)).T
        np.testing.assert_allclose(sampled_map(A, B, K, h), direct, atol=2e-4 * np.abs(direct).max())


def _double_integrator(m, lam1, lam2, k1, k2, d, t_end=20.0):
    """(A.2) for one axis, in its own code: m x'' = -lam2 s(k2/lam2 (x' + lam1 s(k1 x/lam1))) + d,
    s(v) = v (2 - |v|) on [-1, 1] and sign(v) beyond."""

    def sat(v):
        return np.where(np.abs(v) <= 1, v * (2 - np.abs(v)), np.sign(v))

    def rhs(t, y):
        x, v = y
        return [v, (-lam2 * sat(k2 / lam2 * (v + lam1 * sat(k1 * x / lam1))) + d) / m]

    return integrate.solve_ivp(rhs, (0, t_end), [0.5, 0.0], rtol=1e-10, atol=1e-12, dense_output=True)


def test_9b_must_be_read_in_acceleration_units():
    """(A.2) divided by m depends on d/m and lambda2/m only: scaling m, d and lambda2 by c gives the
    same trajectory. A sound condition is invariant under that scaling: nu/(m eps_bar) + 4 k1 lambda1
    < lambda2/(4 m) is, the printed nu/eps_bar + 4 k1 lambda1 < lambda2/(4 m) is not. At the bound of
    the invariant form the loop converges, in both scalings."""
    eps_bar, k1s, lam1, lam2s = 0.15, 2.0, 0.5, 2.0
    for m in (0.1, 1.0):
        c = m / 0.1
        lam2 = eps_bar * lam2s * c
        nu = 0.999 * m * eps_bar * (lam2s * c / (4 * m) - 4 * k1s * lam1)  # the units form at its bound
        sol = _double_integrator(m, lam1, lam2, eps_bar * k1s, eps_bar * 40 * c, nu)
        x_end = sol.y[0, -1]
        # The steady state: lam2 s(k2/lam2 lam1 s(k1 x/lam1)) = nu, reached and held.
        assert abs(sol.sol(19.0)[0] - x_end) < 1e-4 and abs(sol.y[1, -1]) < 1e-5
        if m == 0.1:
            reference = sol
        else:
            np.testing.assert_allclose(sol.y[0, -1], reference.y[0, -1], rtol=1e-6)
    units = [
        nu_ / (m_ * eps_bar) + 4 * k1s * lam1 - lam2s * c_ / (4 * m_)
        for m_, c_, nu_ in ((0.1, 1, 0.01), (1.0, 10, 0.1))
    ]
    printed = [
        nu_ / eps_bar + 4 * k1s * lam1 - lam2s * c_ / (4 * m_) for m_, c_, nu_ in ((0.1, 1, 0.01), (1.0, 10, 0.1))
    ]
    assert units[0] == pytest.approx(units[1])
    assert not math.isclose(printed[0], printed[1])


def test_inverse_cdfs_agree_with_scipy():
    """The core's normal and truncated-normal inverse CDFs (standard library NormalDist) against
    SciPy's, in the bulk and in a far tail, and the Clopper-Pearson bound against SciPy's beta."""
    from aerialmanip_cg.uncertainty import Distribution

    u = np.concatenate([np.linspace(1e-9, 1 - 1e-9, 101), [2.0**-53, 1 - 2.0**-53]])
    normal = Distribution("normal", (("mean", 1.0), ("std", 2.0)))
    np.testing.assert_allclose(normal.ppf(u[:-2]), stats.norm.ppf(u[:-2], 1.0, 2.0), rtol=1e-12, atol=1e-12)
    for mean, std, low, high in ((0.2, 0.1, 0.0, 0.6), (0.0, 0.1, 0.5, 0.6), (0.0, 1.0, -7.0, -6.5)):
        d = Distribution("truncnormal", (("mean", mean), ("std", std), ("low", low), ("high", high)))
        a, b = (low - mean) / std, (high - mean) / std
        np.testing.assert_allclose(d.ppf(u), stats.truncnorm.ppf(u, a, b, loc=mean, scale=std), rtol=1e-9, atol=1e-12)
        assert np.all((d.ppf(u) >= low) & (d.ppf(u) <= high))
    for k, n, beta in ((0, 1375, 1e-6), (1, 44, 1e-2), (42, 500, 1e-3), (999, 1000, 0.01), (5, 10**6, 1e-6)):
        assert upper_bound(k, n, beta) == pytest.approx(stats.beta.ppf(1 - beta, k + 1, n - k), rel=1e-9)


def test_a_certificate_on_the_designs_own_draws_is_fooled_and_a_fresh_one_is_not(default, tmp_path, capsys):
    """The bias of item 2 of the verdict issue, built on purpose. A design search that is judged
    on the draws it learned from can pass by fitting those draws. Here the search's only knob,
    delta, shifts the wind direction's declared interval [-pi + delta, pi + delta]. The direction
    stays uniform over a full turn, so P(fail) is the same for every delta, but each draw of a
    seed gets another wind. The vehicle fails in one arc of wind directions, about 2.5 % of the
    turn (the default with 1.48 times its wind force and no initial spread). A search over delta finds
    one where none of the certificate seed's 100 draws falls in that arc. The reused certificate
    then passes, and a certificate on fresh draws fails the same design, as P(fail) says it must.
    A file whose header records the design's seed is refused that seed by verify-gains."""
    base = replace(
        default,
        initial=replace(default.initial, spread=np.zeros(18)),
        simulation=replace(default.simulation, duration=10.0),
        wind=replace(default.wind, force_uav=1.48 * default.wind.force_uav),
    )

    def shifted(delta: float):
        turn = {"distribution": "uniform", "low": -math.pi + delta, "high": math.pi + delta}
        return replace(base, uncertainty={"wind.chi0": turn})

    design_seed, fresh_seed = 11, 12
    fitted = next(
        d for d in np.linspace(0.0, 2 * math.pi, 64, endpoint=False)
        if certify(shifted(d), runs=100, seed=design_seed, workers=2).holds
    )  # fmt: skip
    reused = certify(shifted(fitted), runs=100, seed=design_seed, workers=2)
    full = certify(shifted(fitted), seed=fresh_seed, workers=2)  # 1,375 runs: P(fail) <= 1 % at 1 - 1e-6
    unshifted = certify(shifted(0.0), seed=fresh_seed + 1, workers=2)
    assert reused.holds and not full.holds, (full.failures, unshifted.failures)
    # The fitted design is no better than any other delta: the same P(fail) on fresh draws.
    rate, other = full.failures / full.runs, unshifted.failures / unshifted.runs
    assert 0.015 < rate < 0.06 and abs(rate - other) < 4 * math.sqrt(rate * (1 - rate) / full.runs) + 0.01
    # The toolkit's guard: a design that records its seed is not certified on it.
    path = tmp_path / "fitted.toml"
    path.write_text(
        "\n".join(provenance.record_lines([design_seed], fresh_seed, 1e-6, 1))
        + "\n"
        + scenario_toml(shifted(fitted), "fitted to seed 11")
    )
    code, _, err = run_cli(["verify-gains", path, "--seed", design_seed, "--quiet"], capsys)
    assert code == 2 and f"its design saw the draws of seed {design_seed}" in err
