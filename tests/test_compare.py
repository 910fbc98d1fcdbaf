"""compare: two designs on identical draws, with paired statistics."""

from dataclasses import replace

import numpy as np
import pytest

import aerialmanip_cg as am
from aerialmanip_cg import cli
from aerialmanip_cg.campaign import load_campaign
from aerialmanip_cg.campaign.compare import compare, mcnemar, paired_difference


def test_mcnemar_exact_by_hand():
    """8 runs fail with A only and 2 with B only: p = 2 P(X <= 2), X ~ Binomial(10, 1/2) =
    2 (1 + 10 + 45) / 1024."""
    a = np.array([True] * 8 + [False] * 2 + [True] * 5 + [False] * 20)
    b = np.array([False] * 8 + [True] * 2 + [True] * 5 + [False] * 20)
    m = mcnemar(a, b)
    assert (m["a_only"], m["b_only"], m["both"]) == (8, 2, 5)
    assert m["p_value"] == pytest.approx(2 * 56 / 1024)


def test_paired_difference_interval_by_hand():
    a = np.array([1.0, 2.0, 3.0, 4.0, np.nan])
    b = a + np.array([0.5, 1.5, 0.5, 1.5, 0.0])
    d = paired_difference(a, b)
    # mean 1, sample std sqrt(1/3), t(0.975, 3) = 3.1824: half width 3.1824 sqrt(1/3) / 2
    assert d["runs"] == 4 and d["mean"] == pytest.approx(1.0) and d["median"] == pytest.approx(1.0)
    assert d["ci"][1] - 1.0 == pytest.approx(3.182446 * np.sqrt(1 / 3) / 2, rel=1e-5)


def test_a_design_against_itself_differs_by_nothing(default):
    """Common random numbers: the same design twice gives the same runs, bit for bit."""
    campaign = replace(load_campaign("wind_and_model_error"), runs=48)
    result = compare(default, default, campaign, workers=2)
    for m in ("ee_error_max", "uav_error_max", "margin"):
        np.testing.assert_array_equal(result.runs[f"a_{m}"].to_numpy(), result.runs[f"b_{m}"].to_numpy())
    assert result.summary["mcnemar"]["p_value"] == 1.0
    assert result.summary["paired_difference_b_minus_a"]["ee_error_max"]["mean"] == 0.0


def test_compare_from_the_command_line(default, tmp_path, capsys):
    """A windier design on the same draws: it fails at least as often, and the files are written."""
    windy = tmp_path / "windy.toml"
    from aerialmanip_cg.scenario import scenario_toml

    windy.write_text(scenario_toml(replace(default, name="windy", wind=replace(default.wind, force_ee=0.2))))
    code = cli.main(
        [
            "compare",
            "default",
            str(windy),
            "--campaign",
            "wind_and_model_error",
            "--runs",
            "64",
            "--out",
            str(tmp_path / "cmp"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0 and "McNemar's exact p" in out
    assert {p.name for p in (tmp_path / "cmp").iterdir()} == {"runs.parquet", "summary.json", "compare.png"}
    import json

    s = json.loads((tmp_path / "cmp" / "summary.json").read_text())
    assert s["runs"] == 64 and s["failures"]["b"] >= s["failures"]["a"]
    assert am.load_scenario(windy).wind.force_ee == 0.2
