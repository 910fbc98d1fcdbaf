"""A campaign's figures: metric distributions with their thresholds, failure over the two most
influential parameters, and the rank-correlation sensitivities.

Figures are built on matplotlib.figure.Figure directly: no pyplot, no global backend change.
"""

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from aerialmanip_cg.campaign.analysis import most_influential
from aerialmanip_cg.campaign.spec import Campaign
from aerialmanip_cg.files import save_figure
from aerialmanip_cg.simulation import METRICS
from aerialmanip_cg.uncertainty import unit_of

ERROR_METRICS = ("ee_error_max", "ee_error_rms", "uav_error_max", "uav_error_rms")
DISTRIBUTIONS, FAILURE_MAP, SENSITIVITY = "metric_distributions.png", "failure_map.png", "sensitivity.png"
FIGURE_NAMES = (DISTRIBUTIONS, FAILURE_MAP, SENSITIVITY)


def metric_distributions(table: pd.DataFrame, campaign: Campaign) -> Figure:
    fig = Figure(figsize=(10, 6.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    for ax, key in zip(axes, ERROR_METRICS, strict=True):
        values = table[key].to_numpy(float)
        values = values[np.isfinite(values)] * 1e3
        if values.size:
            ax.hist(values, bins=min(60, max(10, values.size // 20)), color="C0", alpha=0.8)
        if key in campaign.failure:
            ax.axvline(campaign.failure[key] * 1e3, color="C3", linestyle="--", label="failure threshold")
            ax.legend()
        ax.set_xlabel(f"{key} [mm]")
        ax.set_ylabel("runs")
        ax.grid(True, alpha=0.3)
    stopped = int((table["status"] != "completed").sum())
    shown = int(np.isfinite(table["ee_error_max"].to_numpy(float)).sum())
    fig.suptitle(
        f"Error metrics after the transient: {shown} of {len(table)} runs ({stopped} stopped early; those that "
        "stopped before the transient have no value)"
    )
    return fig


def _label(campaign: Campaign, name: str) -> str:
    """A parameter with its unit: "plant.m [kg]", "plant.J_uav [x nominal]"."""
    return f"{name} [{unit_of(next(d for d in campaign.dispersions if d.name == name))}]"


def failure_map(table: pd.DataFrame, summary: dict, campaign: Campaign) -> Figure:
    names = most_influential(summary, campaign.parameters)
    fig = Figure(figsize=(7, 5.5), layout="constrained")
    ax = fig.subplots()
    failed = table["failed"].to_numpy(bool)
    x = table[names[0]].to_numpy(float)
    y = table[names[1]].to_numpy(float) if len(names) > 1 else np.zeros_like(x)
    ax.scatter(x[~failed], y[~failed], s=6, color="0.6", label=f"passed ({(~failed).sum()})", alpha=0.6)
    ax.scatter(x[failed], y[failed], s=6, color="C3", label=f"failed ({failed.sum()})", alpha=0.7)
    ax.set_xlabel(_label(campaign, names[0]))
    ax.set_ylabel(_label(campaign, names[1]) if len(names) > 1 else "")
    by = "Sobol' index" if summary.get("sobol_first_order") else "|Spearman rho|"
    ax.set_title(f"Failure over the two parameters it depends on most ({by})")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    return fig


def sensitivity(summary: dict, campaign: Campaign) -> Figure:
    outcomes = [*METRICS, "failed"]
    rho = np.array(
        [[_nan(summary["sensitivity_spearman"][o][p]) for o in outcomes] for p in campaign.parameters], dtype=float
    )
    fig = Figure(figsize=(1.1 * len(outcomes) + 3, 0.45 * len(campaign.parameters) + 2), layout="constrained")
    ax = fig.subplots()
    image = ax.imshow(np.ma.masked_invalid(rho), cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    ax.set_xticks(range(len(outcomes)), outcomes, rotation=35, ha="right")
    ax.set_yticks(range(len(campaign.parameters)), [_label(campaign, p) for p in campaign.parameters])
    for i in range(rho.shape[0]):
        for j in range(rho.shape[1]):
            # None in the summary (a constant metric, too few finite runs) is "n/a", not a zero.
            ax.text(j, i, "n/a" if np.isnan(rho[i, j]) else f"{rho[i, j]:+.2f}", ha="center", va="center", fontsize=8)
    fig.colorbar(image, ax=ax, label="Spearman rank correlation")
    ax.set_title("Sensitivity of each metric and of failure to each dispersed parameter")
    return fig


def _nan(value: float | None) -> float:
    return np.nan if value is None else value


def campaign_figures(table: pd.DataFrame, summary: dict, campaign: Campaign) -> dict[str, Figure]:
    """The campaign's figures by file name (the failure map and sensitivities need dispersions)."""
    figs = {DISTRIBUTIONS: metric_distributions(table, campaign)}
    if campaign.parameters:
        figs[FAILURE_MAP] = failure_map(table, summary, campaign)
        figs[SENSITIVITY] = sensitivity(summary, campaign)
    return figs


def write_campaign_figures(table: pd.DataFrame, summary: dict, campaign: Campaign, out: Path) -> list[Path]:
    return [save_figure(fig, out / name, dpi=120) for name, fig in campaign_figures(table, summary, campaign).items()]
