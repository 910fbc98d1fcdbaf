"""Controllers as code (derive/controllers/): the integral controller's law against the paper's,
its integrators in continuous and sampled control, anti-windup, the mass-mismatch offset it
removes, and every (arm, controller) pair through the core, the scenario file and the commands."""

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg.controller import control_with_diagnostics, controller_rates
from aerialmanip_cg.core import ARMS, COMPILED_PAIRS, CONTROLLERS, FUNCTIONS, controller_states, gain_names

XI = ("xi_x", "xi_y", "xi_z")


@pytest.fixture(scope="module")
def integral(root):
    return am.load_scenario(root / "scenarios" / "integral.toml")


def test_every_pair_is_compiled_with_its_declarations():
    """Two arms times two controllers; the integral's gains are the paper's and its own two, its
    states the three integrators, each clamped by xi_max."""
    # ARMS and CONTROLLERS hold the compiled ones first, then any user's this process loaded.
    assert list(CONTROLLERS)[:2] == ["paper", "integral"] and list(ARMS)[:2] == ["paper", "hanging"]
    assert COMPILED_PAIRS == tuple((a, c) for a in ("paper", "hanging") for c in ("paper", "integral"))
    for arm, controller in COMPILED_PAIRS:
        assert f"{arm}/{controller}/cl_rk4_quadratic" in FUNCTIONS
        assert f"{arm}/{controller}/truth_links_rk4_sampled_quintic" in FUNCTIONS
    assert gain_names("integral") == gain_names("paper") + ("k_I", "xi_max")
    assert controller_states("paper") == () and controller_states("integral") == XI
    assert {s["limit"] for s in CONTROLLERS["integral"]["states"]} == {"xi_max"}
    with pytest.raises(am.ScenarioError, match=r"'eps' must lie in \(0, 1\] \(1\) for controller 'paper', got 1.5"):
        replace(am.load_scenario("default").gains, eps=1.5)
    # The integral pair's steps carry the three states after the plant's (and the rotors').
    assert FUNCTIONS["paper/integral/cl_rk4_quadratic"][1][2] == 21
    assert FUNCTIONS["hanging/integral/truth_paper_rk4_quadratic"][1][2] == 25


@pytest.mark.parametrize("arm", ["paper", "hanging"])
def test_integral_law_is_the_papers_with_the_uav_target_moved(default, rng, arm):
    """u(x, xi, r) of the integral controller is the paper's u(x, r') with p*' = p* - k_I clip(xi):
    k_I xi joins the position error inside the innermost saturation of (19). xi_dot = p - p*."""
    s = default.with_controller("integral")
    g = s.gains
    n = 64
    x = np.tile(default.initial.nominal, (n, 1)) + rng.normal(0, [0.1] * 3 + [0.05] * 6 + [0.2] * 9, (n, 18))
    r = np.tile(default.reference.at_rest(), (n, 1)) + rng.normal(0, 0.02, (n, 13))
    c = rng.uniform(-2 * g.xi_max, 2 * g.xi_max, (n, 3))  # half of them past the clamp
    u, diag = control_with_diagnostics(x, r, g, s.plant, s.limits, arm, c)
    moved = r.copy()
    moved[:, 9:12] -= g.k_I * np.clip(c, -g.xi_max, g.xi_max)
    u_paper, diag_paper = control_with_diagnostics(x, moved, default.gains, s.plant, s.limits, arm)
    np.testing.assert_allclose(u, u_paper, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(diag, diag_paper, rtol=1e-12, atol=1e-12)
    rates = controller_rates(x, c, r, g, s.plant, s.limits, arm)
    np.testing.assert_array_equal(rates, x[:, 0:3] - r[:, 9:12])
    # k_I = 0 (the range is closed at 0) is the paper's controller exactly.
    off = replace(g, k_I=0.0)
    np.testing.assert_allclose(
        control_with_diagnostics(x, r, off, s.plant, s.limits, arm, c)[0],
        control_with_diagnostics(x, r, default.gains, s.plant, s.limits, arm)[0],
        rtol=1e-13,
        atol=1e-13,
    )


def _mismatched(s: am.Scenario, control: str) -> am.Scenario:
    """s with a true UAV 4 % heavier than the controller's model, no wind, a still reference."""
    heavier = replace(s.plant, M=1.04 * s.plant.M)
    still = replace(s.reference, sines=())
    quiet = replace(s.wind, s0=0.0, s1=0.0)
    sim = replace(s.simulation, control=control, duration=30.0)
    return replace(s, plant=heavier, controller_model=s.plant, reference=still, wind=quiet, simulation=sim)


@pytest.mark.parametrize("control", ["continuous", "sampled"])
def test_integral_action_removes_the_offset_of_a_wrong_mass(default, integral, control):
    """A controller that underestimates M by 4 % (0.41 N of weight) keeps the paper's UAV below
    p*: its position loop needs an error to make up the force. The integrator takes the force up
    instead: the UAV returns to p*, and the integrator settles where k_I xi_z supplies that error."""
    paper = am.simulate(_mismatched(default, control), output_every=25)
    fast = replace(integral, gains=replace(integral.gains, k_I=0.3))  # settled within the run
    res = am.simulate(_mismatched(fast, control), output_every=25)
    assert paper.status.ok and res.status.ok
    paper_offset = paper.uav_error[-1, 2]
    offset = res.uav_error[-1, 2]
    assert paper_offset < -5e-3  # below p*, by the error its proportional loop needs
    assert abs(offset) < 1e-2 * abs(paper_offset)
    # At rest the inner argument e + k_I xi is the paper's offset: the integral holds what the error held.
    assert fast.gains.k_I * res.controller_state("xi_z")[-1] == pytest.approx(paper_offset, rel=0.03)
    assert np.abs(res.controller_states).max() <= fast.gains.xi_max


def test_sampled_integrators_take_the_euler_update_and_continuous_ones_the_integral(integral):
    """Sampled: xi_{k+1} = clip(xi_k + h (p_k - p*_k)), to rounding. Continuous: xi(t) is the
    integral of p - p* (trapezoid over the steps, to h^2)."""
    h = integral.simulation.step
    sampled = replace(integral, simulation=replace(integral.simulation, control="sampled", duration=4.0))
    res = am.simulate(sampled, output_every=1)
    lim = integral.gains.xi_max
    expected = np.clip(res.controller_states[:-1] + h * res.uav_error[:-1], -lim, lim)
    np.testing.assert_allclose(res.controller_states[1:], expected, rtol=0, atol=1e-15)
    assert np.abs(res.controller_states[-1]).min() > 1e-3  # they moved
    continuous = am.simulate(
        replace(sampled, simulation=replace(sampled.simulation, control="continuous")), output_every=1
    )
    e = continuous.uav_error
    trapezoid = np.concatenate([np.zeros((1, 3)), np.cumsum(h / 2 * (e[1:] + e[:-1]), axis=0)])
    np.testing.assert_allclose(continuous.controller_states, trapezoid, rtol=0, atol=5e-6)


@pytest.mark.parametrize("control", ["continuous", "sampled"])
def test_anti_windup_holds_the_integrators_at_their_bound(integral, control):
    """p* 5 m away: the loop saturates, and each integrator stops at xi_max instead of winding up."""
    far = replace(integral.reference, p=np.array([0.0, 0.0, 1.0]), sines=())
    small = replace(integral.gains, xi_max=0.05)
    s = replace(
        integral, reference=far, gains=small, simulation=replace(integral.simulation, control=control, duration=3.0)
    )
    res = am.simulate(s, output_every=1)
    xi_z = res.controller_state("xi_z")
    assert xi_z.min() >= -0.05 - 1e-15
    assert np.isclose(xi_z, -0.05, atol=2e-4).sum() > 100  # held at the bound, not past it


def test_results_name_the_controller_and_its_states(root, integral, tmp_path, capsys):
    """simulate through main: results.npz holds the controller and its states, results.csv their
    columns with units; animate redraws the run."""
    out = tmp_path / "run"
    code, _, err = run_cli(["simulate", root / "scenarios/integral.toml", "--out", out, "--duration", "2"], capsys)
    assert code == 0, err
    with np.load(out / "results.npz") as data:
        assert str(data["controller"]) == "integral" and data["controller_states"].shape[1] == 3
        assert data["params"].size == len(am.core.closed_loop_names("integral"))
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[-3:] == ["xi_x [m s]", "xi_y [m s]", "xi_z [m s]"]
    code, _, err = run_cli(["animate", out, "--out", tmp_path / "a.gif", "--fps", "4", "--speed", "4"], capsys)
    assert code == 0, err


@pytest.mark.parametrize(
    "top, gain, message",
    [
        ('controller = "integral"', "", None),
        ('controller = "pid"', "", "'controller' must be one of ['paper', 'integral']"),
        ('controller = "integral"', "k_I = -1.0", "[gains]: 'k_I' must be non-negative"),
        ("", "k_I = 0.3", "[gains]: unknown key(s) 'k_I'"),
        ('controller = "integral"', "xi_max = 0.0", "[gains]: 'xi_max' must be positive"),
    ],
)
def test_the_scenario_key_controller(root, tmp_path, capsys, top, gain, message):
    """controller picks the law; its gains are checked against its declarations, and a gain of
    another controller is an unknown key. Through main, a bad one is exit 2 with one line."""
    text = (root / "scenarios" / "default.toml").read_text()
    text = text.replace('name = "default"\n', f'name = "edited"\n{top}\n', 1).replace(
        "[gains]\n", f"[gains]\n{gain}\n", 1
    )
    path = tmp_path / "edited.toml"
    path.write_text(text)
    code, out, err = run_cli(["simulate", path, "--duration", "0.4", "--out", tmp_path / "o"], capsys)
    if message is None:
        assert code == 0, err
        assert am.load_scenario(path).controller == "integral"
    else:
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "o" / "results.npz").exists()


def test_verify_gains_says_the_papers_conditions_are_the_papers(root, tmp_path, capsys):
    """Under another controller verify-gains judges by runs (certificate, falsifier) and local
    stability, names the conditions as not applicable, and refuses --theory-only and --strict."""
    scenario = root / "scenarios" / "integral.toml"
    for option in ("--theory-only", "--strict"):
        code, _, err = run_cli(["verify-gains", scenario, option], capsys)
        assert code == 2 and option in err and "controller 'paper' only" in err, err
    quick = ["--risk", "0.5", "--budget", "20", "--quiet"]
    code, out, err = run_cli(["verify-gains", scenario, *quick], capsys)
    assert code in (0, 1), err
    assert "not evaluated for controller 'integral'" in out and "\n9a " not in out
    assert "the paper's sufficient conditions: not applicable to controller 'integral'" in out
    code, out, err = run_cli(["verify-gains", scenario, *quick, "--json"], capsys)
    data = json.loads(out)
    assert data["controller"] == "integral" and not data["paper_conditions_apply"]
    assert {c["group"] for c in data["conditions"]} == {"evidence"} and data["derived_gains"] == {}
    assert data["certificate"]["runs"] > 0 and data["falsifier"]["runs"] > 0


def test_every_pair_runs_campaigns_and_gets_a_verdict(root, tmp_path, capsys):
    """Two arms times two controllers, through main as a user types it: a campaign's paired draws
    (compare) and a verdict (verify-gains, a short certificate and search) for each pair."""
    text = (root / "scenarios" / "hanging.toml").read_text()
    hanging_integral = tmp_path / "hanging_integral.toml"
    hanging_integral.write_text(
        text.replace('name = "hanging"', 'name = "hanging_integral"\ncontroller = "integral"', 1)
    )
    pairs = {"default": "integral", "hanging": hanging_integral}
    for a, b in pairs.items():
        out = tmp_path / f"compare-{a}"
        code, stdout, err = run_cli(
            ["compare", a, b, "--campaign", "wind_and_model_error", "--runs", "16", "--out", out], capsys
        )
        assert code in (0, 1) and "16 paired runs" in stdout, err
        assert json.loads((out / "summary.json").read_text())["runs"] == 16
        for scenario in (a, b):
            code, stdout, err = run_cli(
                ["verify-gains", scenario, "--risk", "0.5", "--budget", "16", "--quiet"], capsys
            )
            assert (
                code in (0, 1) and "Verdict: " in stdout and "Certificate (over the declared uncertainty" in stdout
            ), err


def test_a_dispersion_of_another_controllers_gain_is_refused(root, tmp_path, capsys):
    """gains.k_I disperses the integral's gain; on the paper's controller it names the mistake."""
    campaign = tmp_path / "c.toml"
    campaign.write_text(
        f'scenario = "{root / "scenarios" / "default.toml"}"\nruns = 8\n[dispersions]\n'
        '"gains.k_I" = { distribution = "uniform", low = 0.0, high = 0.1 }\n'
    )
    code, _, err = run_cli(["campaign", campaign, "--out", tmp_path / "out", "--quiet"], capsys)
    assert code == 2 and "[gains] of controller 'paper' has no key 'k_I'" in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_the_notebook_report_of_another_controller(integral):
    """The report's HTML view says the paper's conditions are not evaluated, and lists none."""
    report = am.gains.verify_gains(integral, maps=False, risk=0.5, budget=8)
    page = report._repr_html_()
    assert "not evaluated for controller &#x27;integral&#x27;" in page and ">9a<" not in page
    assert not report.sufficient and report.derived_gains == {} and report.controller == "integral"
