"""Admissible gains: which (eps, eps_bar) pass the sufficient conditions and local stability,
and which (k_P, k_D) pass local stability; PNG maps of both."""

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aerialmanip_cg.gains.bounds import Bound, Disturbances
from aerialmanip_cg.gains.conditions import sufficient_conditions
from aerialmanip_cg.gains.stability import local_stability, sample_indices
from aerialmanip_cg.scenario import Scenario

if TYPE_CHECKING:
    from aerialmanip_cg.gains.report import Report

EPS_GRID = np.geomspace(0.005, 1.0, 21)
ATTITUDE_SPAN = np.geomspace(1 / 30, 30, 21)
# The conditions that move with eps and eps_bar.
SCALED_ROWS = ("9b", "d", "16", "17", "21-left", "21-right", "vc-up", "thrust", "tilt")


def _with_gains(s: Scenario, **changes) -> Scenario:
    return replace(s, gains=replace(s.gains, **changes))


def _relative_margin(rows) -> float:
    return min(r.margin / max(abs(r.lhs), abs(r.rhs), 1e-12) for r in rows if r.id in SCALED_ROWS)


def admissible_gains(
    s: Scenario,
    bounds: dict[str, Bound],
    poses: dict,
    pos: np.ndarray,
    dist: Disturbances,
    progress: Callable[[float], None] | None = None,
) -> dict:
    """The two grids; progress, when given, is called with the fraction done after each row."""
    n = len(EPS_GRID)
    idx = sample_indices(s, poses, 3)
    sufficient, stable, margin = np.zeros((n, n), bool), np.zeros((n, n), bool), np.full((n, n), -np.inf)
    report = progress or (lambda fraction: None)
    for i, eps in enumerate(EPS_GRID):
        report(0.5 * i / n)
        for j, eps_bar in enumerate(EPS_GRID):
            trial = _with_gains(s, eps=float(eps), eps_bar=float(eps_bar))
            rows, _ = sufficient_conditions(trial, bounds, poses, dist)
            sufficient[i, j] = all(r.passed for r in rows)
            stable[i, j] = local_stability(trial, poses, pos, idx).stable
            margin[i, j] = _relative_margin(rows)
    kp = s.gains.k_P * ATTITUDE_SPAN
    kd = s.gains.k_D * ATTITUDE_SPAN
    abscissa = np.zeros((n, n))
    for i, k_P in enumerate(kp):
        report(0.5 + 0.5 * i / n)
        for j, k_D in enumerate(kd):
            loc = local_stability(_with_gains(s, k_P=float(k_P), k_D=float(k_D)), poses, pos, idx)
            abscissa[i, j] = loc.spectral_abscissa
    notes = []
    both = sufficient & stable
    best_eps = None
    if both.any():
        i, j = np.unravel_index(np.argmax(np.where(both, margin, -np.inf)), margin.shape)
        best_eps = {"eps": float(EPS_GRID[i]), "eps_bar": float(EPS_GRID[j]), "relative_margin": float(margin[i, j])}
        notes.append(
            f"best (eps, eps_bar) on the grid: ({EPS_GRID[i]:.4g}, {EPS_GRID[j]:.4g}), "
            f"relative margin {margin[i, j]:.3g}"
        )
    elif not sufficient.any():
        g = s.gains
        notes.append(
            f"no (eps, eps_bar) in [{EPS_GRID[0]:g}, {EPS_GRID[-1]:g}]^2 satisfies (9b), d, (16), (17) and "
            f"(21) with the starred gains (lambda2* = {g.lambda2_star:g} N, k1* = {g.k1_star:g}, "
            f"lambda1* = {g.lambda1_star:g}): lambda2* sets both the arm's and the UAV's saturation levels "
            f"and has to change first (see the (21) line above)"
        )
    else:
        notes.append("no (eps, eps_bar) on the grid passes both the sufficient conditions and local stability")
    i, j = np.unravel_index(np.argmin(abscissa), abscissa.shape)
    best_att = {"k_P": float(kp[i]), "k_D": float(kd[j]), "spectral_abscissa": float(abscissa[i, j])}
    if abscissa.min() < 0:
        notes.append(
            f"most stable (k_P, k_D) on the grid: ({kp[i]:.4g}, {kd[j]:.4g}), "
            f"spectral abscissa {abscissa[i, j]:.4g} 1/s"
        )
    else:
        notes.append("no (k_P, k_D) on the attitude grid is locally stable")
    return {
        "eps": EPS_GRID,
        "eps_bar": EPS_GRID,
        "sufficient": sufficient,
        "stable": stable,
        "margin": margin,
        "k_P": kp,
        "k_D": kd,
        "abscissa": abscissa,
        "best_eps": best_eps,
        "best_attitude": best_att,
        "scenario_gains": s.gains,
        "notes": notes,
    }


def write_gain_maps(report: "Report", path: Path) -> list[Path]:
    """Two PNG maps: (eps, eps_bar) at path, (k_P, k_D) beside it (stem + '_attitude')."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from aerialmanip_cg.files import save_figure

    maps = report.maps
    if maps is None:
        raise ValueError("no admissible-gain maps: the reference is out of the arm's reach")
    path = Path(path)
    g = maps["scenario_gains"]
    code = maps["sufficient"].astype(int) + 2 * maps["stable"].astype(int)
    fig = Figure(figsize=(6.5, 5), layout="constrained")
    ax = fig.subplots()
    cmap = ListedColormap(["#d9d9d9", "#fdd49e", "#9ecae1", "#31a354"])
    ax.pcolormesh(maps["eps_bar"], maps["eps"], code, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\bar\epsilon$ (arm, (8))")
    ax.set_ylabel(r"$\epsilon$ (UAV, (20))")
    ax.set_title(f"Admissible (eps, eps_bar): {report.scenario}")
    ax.plot(g.eps_bar, g.eps, "k*", markersize=12, label="scenario")
    handles = [
        Patch(color=cmap(k), label=lab)
        for k, lab in enumerate(["neither", "sufficient conditions only", "locally stable only", "both"])
    ]
    ax.legend(handles=handles + ax.get_legend_handles_labels()[0][:1], loc="lower left", fontsize=8)
    save_figure(fig, path, dpi=110)
    att = path.with_name(path.stem + "_attitude" + path.suffix)
    fig = Figure(figsize=(6.5, 5), layout="constrained")
    ax = fig.subplots()
    mesh = ax.pcolormesh(
        maps["k_D"],
        maps["k_P"],
        maps["abscissa"],
        cmap="RdBu_r",
        vmin=-abs(maps["abscissa"]).max(),
        vmax=abs(maps["abscissa"]).max(),
        shading="nearest",
    )
    ax.contour(maps["k_D"], maps["k_P"], maps["abscissa"], levels=[0.0], colors="k")
    fig.colorbar(mesh, ax=ax, label="spectral abscissa [1/s] (< 0: locally stable)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("$k_D$ [s]")
    ax.set_ylabel("$k_P$ [N m/rad]")
    ax.set_title(f"Local stability over (k_P, k_D): {report.scenario}")
    ax.plot(g.k_D, g.k_P, "k*", markersize=12, label="scenario")
    ax.legend(loc="lower left", fontsize=8)
    save_figure(fig, att, dpi=110)
    return [path, att]
