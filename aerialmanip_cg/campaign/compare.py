"""compare: two designs on identical draws of one campaign, with paired statistics.

Design A and design B each replace the campaign's scenario; run k of either draws the same
dispersed values (the same points of the unit cube, the same relative factors) and the same
initial-state and noise streams, so the two tables differ by the designs alone (common random
numbers). The statistics are paired:

- failures: McNemar's exact test, the two-sided binomial test of the discordant runs (A fails
  and B does not, against B fails and A does not) with p = 1/2 under "no difference";
- each metric: the mean of the paired difference B - A over the runs where both are finite, with
  its 95 % t interval, and the median difference.
"""

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from aerialmanip_cg.campaign.engine import run_campaign
from aerialmanip_cg.campaign.spec import Campaign, CampaignError
from aerialmanip_cg.files import save_figure, strict, write_json
from aerialmanip_cg.scenario import Scenario
from aerialmanip_cg.simulation import METRICS

LEVEL = 0.95


@dataclass(frozen=True)
class Comparison:
    runs: pd.DataFrame  # one row per run: the dispersed values, then each design's outcome (a_*, b_*)
    summary: dict
    out: Path | None = None


def mcnemar(a_failed: np.ndarray, b_failed: np.ndarray) -> dict:
    """McNemar's exact test on paired failures."""
    only_a = int(np.sum(a_failed & ~b_failed))
    only_b = int(np.sum(b_failed & ~a_failed))
    discordant = only_a + only_b
    p = 1.0 if discordant == 0 else float(stats.binomtest(only_a, discordant, 0.5).pvalue)
    return {"a_only": only_a, "b_only": only_b, "both": int(np.sum(a_failed & b_failed)), "p_value": p}


def paired_difference(a: np.ndarray, b: np.ndarray) -> dict:
    """B - A over the runs where both are finite: mean with its t interval, and the median."""
    keep = np.isfinite(a) & np.isfinite(b)
    diff = b[keep] - a[keep]
    if diff.size < 2:
        return {"runs": int(diff.size), "mean": None, "ci": [None, None], "median": None}
    mean = float(diff.mean())
    half = float(stats.t.ppf(0.5 + LEVEL / 2, diff.size - 1) * diff.std(ddof=1) / math.sqrt(diff.size))
    return {"runs": int(diff.size), "mean": mean, "ci": [mean - half, mean + half], "median": float(np.median(diff))}


def _for_design(campaign: Campaign, design: Scenario, label: str) -> Campaign:
    """The campaign with design in place of its scenario; each dispersion must name a value the
    design has."""
    try:
        for d in campaign.dispersions:
            d.nominal(design)
    except (AttributeError, IndexError, TypeError):
        raise CampaignError(f"design {label} ({design.name}) has no value for '{d.name}' of {campaign.path}") from None
    return replace(campaign, scenario=design)


def compare(a: Scenario, b: Scenario, campaign: Campaign, *, workers: int | None = None, out=None) -> Comparison:
    """Designs a and b on the campaign's draws; with out, runs.parquet, summary.json and compare.png."""
    tables = {}
    for label, design in (("a", a), ("b", b)):
        result = run_campaign(_for_design(campaign, design, label.upper()), workers=workers, figures=False)
        tables[label] = result.runs
    shared = ["run", *campaign.parameters]
    for label in "ab":
        tables[label] = tables[label].rename(columns={c: f"{label}_{c}" for c in tables[label] if c not in shared})
    runs = tables["a"].merge(tables["b"], on=shared, validate="one_to_one")
    a_failed, b_failed = runs["a_failed"].to_numpy(bool), runs["b_failed"].to_numpy(bool)
    test = mcnemar(a_failed, b_failed)
    summary = {
        "a": a.name,
        "b": b.name,
        "campaign": campaign.path,
        "runs": len(runs),
        "failures": {"a": int(a_failed.sum()), "b": int(b_failed.sum())},
        "mcnemar_p": test["p_value"],  # the exact test's p-value (CONTRACT's key), with its counts below
        "mcnemar": test,
        "paired_difference_b_minus_a": {
            m: paired_difference(runs[f"a_{m}"].to_numpy(float), runs[f"b_{m}"].to_numpy(float))
            for m in [*METRICS, "margin"]
        },
        "level": LEVEL,
    }
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        from aerialmanip_cg.files import atomic_write_with

        atomic_write_with(out / "runs.parquet", lambda f: runs.to_parquet(f, engine="pyarrow", index=False))
        write_json(out / "summary.json", strict(summary))
        save_figure(figure(runs, summary), out / "compare.png", dpi=120)
    return Comparison(runs, summary, out)


def figure(runs: pd.DataFrame, summary: dict):
    """ee_error_max of A against B per run (failures marked), and the failure counts."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.5), layout="constrained")
    ax, bars = fig.subplots(1, 2, width_ratios=(1.4, 1))
    a, b = runs["a_ee_error_max"].to_numpy(float) * 1e3, runs["b_ee_error_max"].to_numpy(float) * 1e3
    both = np.isfinite(a) & np.isfinite(b)
    ok = both & ~runs["a_failed"].to_numpy(bool) & ~runs["b_failed"].to_numpy(bool)
    ax.scatter(a[ok], b[ok], s=6, alpha=0.5, label="neither fails")
    ax.scatter(a[both & ~ok], b[both & ~ok], s=10, color="C3", label="a requirement fails")
    if both.any():
        lim = [min(a[both].min(), b[both].min()), max(a[both].max(), b[both].max())]
        ax.plot(lim, lim, "k--", lw=0.8, label="B = A")
    ax.set_xlabel(f"A ({summary['a']}): ee_error_max [mm]")
    ax.set_ylabel(f"B ({summary['b']}): ee_error_max [mm]")
    ax.set_title("ee_error_max after the transient, per paired run", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    m = summary["mcnemar"]
    labels = ["A fails only", "B fails only", "both fail"]
    bars.bar(labels, [m["a_only"], m["b_only"], m["both"]], color=["C0", "C1", "C3"])
    bars.set_ylabel("runs")
    bars.set_title(f"Failures of {summary['runs']} paired runs\nMcNemar's exact p = {m['p_value']:.3g}", fontsize=10)
    return fig
