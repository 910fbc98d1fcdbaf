"""What a user sees besides the numbers: name suggestions, notebook views, campaign figures from
Python, progress callbacks, and the truth plant's right-hand side."""

from dataclasses import replace

import numpy as np
import pytest

import aerialmanip_cg as am


def test_a_misspelt_shipped_name_gets_a_suggestion():
    with pytest.raises(am.ScenarioError, match=r"did you mean 'default'\?"):
        am.load_scenario("defualt")
    with pytest.raises(
        am.ScenarioError, match="shipped: certified, default, hanging, integral, model_error, paper, truth"
    ):
        am.load_scenario("zzz")


def test_notebook_views(default):
    res = am.simulate(default, duration=6.0)
    view = res._repr_html_()
    assert "<table>" in view and "completed" in view and "mm" in view
    report = am.verify_gains(default, runs=False, maps=False)
    view = report._repr_html_()
    assert report.verdict().split(":")[0] in view and "9b-units" in view and "q(t) in Q" in view


def test_campaign_result_plots_and_shows_itself(default):
    from aerialmanip_cg.campaign import load_campaign, run_campaign

    result = run_campaign(replace(load_campaign("wind_and_model_error"), runs=24), workers=2, figures=False)
    figs = result.plot()
    assert set(figs) == {"metric_distributions.png", "failure_map.png", "sensitivity.png"}
    assert all(f.axes for f in figs.values())
    view = result._repr_html_()
    assert "24" in view and "failures" in view


def test_progress_reaches_the_end(default, tmp_path):
    from aerialmanip_cg.animation import Frames, animate
    from aerialmanip_cg.gains.certificate import certify

    seen = []
    certify(default, runs=64, progress=seen.append)
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)
    seen.clear()
    animate(Frames.of(am.simulate(default, duration=1.0)), tmp_path / "a.gif", fps=5, progress=seen.append)
    assert seen[-1] == 1.0 and len(seen) == 6


def test_truth_plant_rhs(default, root):
    """Massless links and no rotors: model (4), from another generated function; with [rotors],
    each thrust follows its command to first order, f' = (command - f) / time constant."""
    res = am.simulate(default, duration=0.5)
    x = np.concatenate([res.x[20], np.full(4, 3.0)])
    x_dot, command, saturated = am.truth_plant_rhs(x, res.u[20], res.w[20], default)
    np.testing.assert_allclose(x_dot[:18], am.plant_rhs(res.x[20], res.u[20], res.w[20], default.plant), atol=1e-12)
    assert np.all(x_dot[18:] == 0) and saturated == 0
    truth = am.load_scenario("truth")
    x_dot, command, saturated = am.truth_plant_rhs(x, res.u[20], res.w[20], truth)
    np.testing.assert_allclose(x_dot[18:], (command - 3.0) / truth.rotors.time_constant, rtol=1e-12)
    batch = am.truth_plant_rhs(np.tile(x, (3, 1)), np.tile(res.u[20], (3, 1)), np.tile(res.w[20], (3, 1)), truth)
    np.testing.assert_allclose(batch[0][1], x_dot)
    with pytest.raises(ValueError, match="x has non-finite entries"):
        am.truth_plant_rhs(np.full(22, np.nan), res.u[20], res.w[20], truth)
