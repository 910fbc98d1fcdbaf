"""Why runs failed: the campaign summary's statuses with their stop times, influences ranked by
Sobol' indices where the campaign has them, the initial state dispersed and recorded, and the
verify-gains rows read as their equations."""

from pathlib import Path

import numpy as np
import pytest

import aerialmanip_cg as am
from aerialmanip_cg.campaign import run_campaign
from aerialmanip_cg.campaign.spec import parse_campaign


@pytest.fixture(scope="module")
def v_shaped(root):
    """The end-effector mass dispersed around its nominal value, the controller keeping 0.1 kg:
    failure grows on both sides (V-shaped), which a rank correlation misses and a Sobol' index
    sees; and the nominal q3 dispersed, which barely matters."""
    spec = {
        "scenario": str(root / "scenarios" / "default.toml"),
        "runs": 256,
        "seed": 3,
        "sampling": "sobol",
        "dispersions": {
            "plant.m": {"distribution": "uniform", "low": 0.02, "high": 0.18},
            "initial.nominal[8]": {"distribution": "uniform", "low": 1.95, "high": 2.05},
        },
        "failure": {"ee_error_max": 0.02},
    }
    return run_campaign(parse_campaign(spec, str(Path(root) / "c.toml")), workers=2, figures=False)


def test_statuses_say_when_runs_stopped(v_shaped):
    table, why = v_shaped.runs, v_shaped.summary["why"]
    assert sum(w["runs"] for k, w in why.items() if k != "completed_but_failed_a_bound") == len(table)
    for status, w in why.items():
        if status == "completed_but_failed_a_bound":
            assert w["runs"] == int(((table.status == "completed") & table.failed).sum())
            continue
        t = table.loc[table.status == status, "t_stop"]
        assert (w["t_stop_median"], w["t_stop_min"], w["t_stop_max"]) == (t.median(), t.min(), t.max())


def test_influences_ranked_by_sobol(v_shaped):
    ranked = v_shaped.summary["influences"]
    assert ranked[0]["parameter"] == "plant.m" and ranked[0]["by"] == "sobol"
    assert ranked[0]["sobol_failed"] > ranked[1]["sobol_failed"]
    # The V: failures at both ends of the mass range, few in the middle.
    t = v_shaped.runs
    low, mid, high = (
        t[(t["plant.m"] > a) & (t["plant.m"] < b)].failed.mean() for a, b in ((0, 0.05), (0.08, 0.12), (0.15, 1))
    )
    assert low > mid and high > mid


def test_the_initial_state_is_dispersed_and_recorded(v_shaped, default):
    t = v_shaped.runs
    # x0.q3 is the dispersed nominal plus the spread's draw (+-0.05 rad): within the spread of it.
    assert np.all(np.abs(t["x0.q3"] - t["initial.nominal[8]"]) <= default.initial.spread[8] + 1e-12)
    assert np.all(np.abs(t["x0.p_x"] - default.initial.nominal[0]) <= default.initial.spread[0] + 1e-12)
    # The recorded x0 is what ran: a run rebuilt from its row stops as the table says.
    from dataclasses import replace

    from aerialmanip_cg.scenario import InitialState

    for k in (0, 5, 9):
        row = t.iloc[k]
        rebuilt = replace(
            default,
            plant=replace(default.plant, m=row["plant.m"]),
            controller_model=default.plant,
            initial=InitialState(nominal=row.filter(like="x0.").to_numpy(float)),
        )
        res = am.simulate(rebuilt)
        assert am.simulation.STATUS_NAMES[res.status.code] == row.status
        assert res.status.t == pytest.approx(row.t_stop)


def test_rows_read_as_their_equations(default, capsys):
    from aerialmanip_cg import cli

    assert cli.main(["verify-gains", "default", "--theory-only"]) == 1
    out = capsys.readouterr().out
    assert "no sup|d| satisfies the row" in out and "holds for sup|d| < -" not in out
    assert "< max_pitch " in out  # the longest equation is not cut
    report = am.verify_gains(default, runs=False, maps=False)
    for cid in ("16", "17", "21-left", "21-right", "vc-up"):
        row = report.condition(cid)
        left, right = row.equation.split(" < ", 1)
        assert row.passed == (row.lhs < row.rhs)
        if left.strip() == "0":
            assert row.lhs == 0.0
