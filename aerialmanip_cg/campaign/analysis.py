"""What a campaign's run table says: failure probability with its exact interval, metric
percentiles, and the sensitivity of each metric and of failure to each dispersed parameter."""

import math
import warnings

import numpy as np
import pandas as pd
from scipy import stats

from aerialmanip_cg.campaign.spec import Campaign
from aerialmanip_cg.simulation import METRICS

PERCENTILES = (50, 95, 99)


def failure_interval(failures: int, runs: int, level: float = 0.95) -> tuple[float, float]:
    """Clopper-Pearson interval of the failure probability."""
    ci = stats.binomtest(failures, runs).proportion_ci(confidence_level=level, method="exact")
    return float(ci.low), float(ci.high)


def percentiles(values: pd.Series) -> dict[str, float | None]:
    finite = values[np.isfinite(values)]
    if finite.empty:
        return {**{f"p{q}": None for q in PERCENTILES}, "max": None, "runs": 0}
    out = {f"p{q}": float(np.percentile(finite, q)) for q in PERCENTILES}
    return {**out, "max": float(finite.max()), "runs": int(finite.size)}


def spearman(x: pd.Series, y: pd.Series) -> float | None:
    """Spearman's rank correlation over the runs where both are finite; None when undefined."""
    keep = np.isfinite(x.to_numpy(float)) & np.isfinite(y.to_numpy(float))
    if keep.sum() < 3 or np.ptp(x[keep]) == 0 or np.ptp(y[keep]) == 0:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rho = stats.spearmanr(x[keep], y[keep]).statistic
    return float(rho) if math.isfinite(rho) else None


def first_order_sobol(x: np.ndarray, y: np.ndarray, bins: int | None = None) -> float | None:
    """First-order Sobol' index Var(E[y | x]) / Var(y) from given data.

    The runs are sorted by x and cut into equal-count bins (about sqrt(n)); the between-bin sum
    of squares, less its expected value under no effect ((bins - 1) times the within-bin mean
    square), over the total sum of squares: a one-way analysis of variance. It needs no special
    design, so it reads the Sobol' campaign's own runs (Plischke, Borgonovo and Smith 2013).
    """
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    n = y.size
    if n < 16 or np.ptp(y) == 0:
        return None
    bins = bins or max(2, int(round(math.sqrt(n))))
    groups = np.array_split(y[np.argsort(x, kind="stable")], bins)
    mean = y.mean()
    between = sum(g.size * (g.mean() - mean) ** 2 for g in groups)
    within = sum(((g - g.mean()) ** 2).sum() for g in groups)
    total = ((y - mean) ** 2).sum()
    corrected = between - (bins - 1) * within / (n - bins)
    return float(min(1.0, max(0.0, corrected / total)))


def summarize(table: pd.DataFrame, campaign: Campaign) -> dict:
    runs = len(table)
    failures = int(table["failed"].sum())
    low, high = failure_interval(failures, runs)
    outcomes = [*METRICS, "failed"]
    sensitivity = {
        key: {p: spearman(table[p], table[key].astype(float)) for p in campaign.parameters} for key in outcomes
    }
    summary = {
        "runs": runs,
        "failures": failures,
        "failure_probability": failures / runs,
        "failure_ci": [low, high],
        "failure_ci_level": 0.95,
        "statuses": {k: int(v) for k, v in table["status"].value_counts().sort_index().items()},
        "why": why_runs_failed(table),
        "percentiles": {m: percentiles(table[m]) for m in [*METRICS, "t_stop"]},
        "failure_thresholds": campaign.failure,
        "sensitivity_spearman": sensitivity,
    }
    if campaign.sampling == "sobol":
        summary["sobol_first_order"] = {
            key: {
                p: first_order_sobol(table[p].to_numpy(float), table[key].to_numpy(float)) for p in campaign.parameters
            }
            for key in outcomes
        }
    summary["influences"] = influences(summary, campaign.parameters)
    if campaign.max_failure_probability is not None:
        summary["acceptance"] = {
            "max_failure_probability": campaign.max_failure_probability,
            "judged_on": "upper end of the 95 % interval",
            "passed": high <= campaign.max_failure_probability,
        }
    return summary


def why_runs_failed(table: pd.DataFrame) -> dict:
    """Each status with its runs and when they stopped (median and range of t_stop), and the runs
    that completed but failed a [failure] bound."""
    out = {}
    for status, group in table.groupby("status", sort=True):
        t = group["t_stop"].to_numpy(float)
        out[str(status)] = {
            "runs": int(len(group)),
            "t_stop_median": float(np.median(t)),
            "t_stop_min": float(t.min()),
            "t_stop_max": float(t.max()),
        }
    missed = table[(table["status"] == "completed") & table["failed"]]
    out["completed_but_failed_a_bound"] = {"runs": int(len(missed))}
    return out


def influences(summary: dict, parameters: tuple[str, ...]) -> list[dict]:
    """The parameters ranked by their influence on failure: by first-order Sobol' index when the
    campaign has them (a V-shaped dependence, as of a mismatch around its nominal value, has a
    large index and a rank correlation near 0), by |Spearman's rho| otherwise, then by the
    end-effector error's."""
    rho = summary["sensitivity_spearman"]
    sobol = summary.get("sobol_first_order")

    def score(p: str) -> tuple[float, float]:
        if sobol is not None:
            return (sobol["failed"][p] or 0.0, sobol["ee_error_max"][p] or 0.0)
        return (abs(rho["failed"][p] or 0.0), abs(rho["ee_error_max"][p] or 0.0))

    ranked = sorted(parameters, key=score, reverse=True)
    return [
        {
            "parameter": p,
            "by": "sobol" if sobol is not None else "spearman",
            "sobol_failed": None if sobol is None else sobol["failed"][p],
            "spearman_failed": rho["failed"][p],
        }
        for p in ranked
    ]


def most_influential(summary: dict, parameters: tuple[str, ...], n: int = 2) -> list[str]:
    """The n parameters that influence failure most (influences)."""
    return [entry["parameter"] for entry in influences(summary, parameters)[:n]]
