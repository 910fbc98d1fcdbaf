"""Figures of a run: the paper's Figures 4-9 (UAV error, end-effector tracking and error, thrust,
torques), the joint angles, the attitude against theta_c, the wind, cond J against K_Q.

Figures are matplotlib.figure.Figure objects built without pyplot: importing this module
changes no global backend, so notebooks keep their inline plots. A run that stopped early has
its stop time and reason marked on every figure; references are dashed, in their own colour.
"""

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from aerialmanip_cg.files import save_figure

if TYPE_CHECKING:
    from aerialmanip_cg.simulation import Result

# The paper's Figures 4-9, then four more: the arm's joints, the attitude against its reference
# theta_c, the wind, and cond J against K_Q.
FIGURE_STEMS = (
    "fig4_uav_position_error",
    "fig5_end_effector_tracking",
    "fig6_end_effector_error",
    "fig7_thrust",
    "fig8_uav_torques",
    "fig9_joint_torques",
    "joint_angles",
    "attitude",
    "wind",
    "cond_J",
)
# With the truth plant (docs/truth_plant.md): the rotors' thrusts with their limits ([rotors]), and
# what the controller measured against the truth ([sensing]).
TRUTH_FIGURE_STEMS = ("rotor_thrusts", "measurement_error")
# In the air ([wind] model = "dryden"): its velocity at the vehicle, the gusts marked, beside the errors.
AIR_FIGURE_STEMS = ("air",)
FORMATS = ("png", "pdf", "svg")
# Every figure file a run can leave, whatever its format (a new run removes the old ones).
FIGURE_FILES = tuple(
    f"{stem}.{fmt}" for stem in FIGURE_STEMS + TRUTH_FIGURE_STEMS + AIR_FIGURE_STEMS for fmt in FORMATS
)

AXES = ("x", "y", "z")


def _figure(title: str, ylabel: str) -> tuple[Figure, object]:
    fig = Figure(figsize=(8, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.set_title(title)
    ax.set_xlabel(r"time $t$ [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _lines(ax, t, data, labels, style="-", colours=None):
    for k, label in enumerate(labels):
        colour = colours[k] if colours else f"C{k}"
        ax.plot(t, data[:, k], style, color=colour, label=label, linewidth=1.2 if style == "-" else 1.0)


def _mark_stop(ax, result: "Result") -> None:
    """A line where the run stopped, and why, written inward from it so that it is not cut."""
    if not result.status.ok:
        t0, t1 = result.t[0], max(result.t[-1], result.t[0] + 1e-12)
        right = (result.status.t - t0) / (t1 - t0) > 0.5
        ax.axvline(result.status.t, color="k", linestyle="--", linewidth=1.0)
        ax.text(
            result.status.t,
            0.98,
            f" stopped: {result.status.reason.split(' at t')[0]} ",
            transform=ax.get_xaxis_transform(),
            va="top",
            ha="right" if right else "left",
            fontsize=7,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none", "pad": 1.0},
        )


def figures(result: "Result") -> dict[str, Figure]:
    """The figures, by file stem (FIGURE_STEMS)."""
    t, name = result.t, result.scenario.name
    specs = {}

    fig, ax = _figure(rf"UAV position error $p - p^\star$ ({name}; cf. paper Fig. 4)", "error [m]")
    _lines(ax, t, result.uav_error, [rf"$\tilde p_{a}$" for a in AXES])
    specs[FIGURE_STEMS[0]] = fig, ax

    fig, ax = _figure(rf"End-effector position $p_e$ and reference $p_e^\star$ ({name}; cf. Fig. 5)", "position [m]")
    _lines(ax, t, result.p_e, [rf"$p_{{e,{a}}}$" for a in AXES])
    # Each reference in its signal's colour, dashed.
    _lines(ax, t, result.r[:, 0:3], [rf"$p^\star_{{e,{a}}}$" for a in AXES], style="--")
    specs[FIGURE_STEMS[1]] = fig, ax

    fig, ax = _figure(rf"End-effector position error $p_e - p_e^\star$ ({name}; cf. Fig. 6)", "error [m]")
    _lines(ax, t, result.end_effector_error, [rf"$\tilde p_{{e,{a}}}$" for a in AXES])
    specs[FIGURE_STEMS[2]] = fig, ax

    fig, ax = _figure(f"UAV thrust $T$ ({name}; cf. Fig. 7)", "thrust [N]")
    ax.plot(t, result.u[:, 3], color="C0", label="$T$")
    ax.plot(t, result.v_c_norm, "--", color="C3", label=r"$T_c = |v_c|$ (before the limit)")
    T_max = result.scenario.limits.T_max
    if np.isfinite(T_max) and T_max < 2 * np.nanmax(result.u[:, 3], initial=0.0):
        ax.axhline(T_max, color="k", linestyle=":", label=r"$T_{max}$")
    specs[FIGURE_STEMS[3]] = fig, ax

    fig, ax = _figure(rf"UAV torques $\tau$ ({name}; cf. Fig. 8)", "torque [N m]")
    _lines(ax, t, result.u[:, 4:7], [rf"$\tau_{a}$" for a in AXES])
    specs[FIGURE_STEMS[4]] = fig, ax

    fig, ax = _figure(rf"Joint torques $\tau_q$ ({name}; cf. Fig. 9)", "torque [N m]")
    _lines(ax, t, result.u[:, 0:3], [rf"$\tau_{{q{k + 1}}}$" for k in range(3)])
    specs[FIGURE_STEMS[5]] = fig, ax

    fig, ax = _figure(rf"Joint angles $q$ ({name})", "angle [rad]")
    _lines(ax, t, result.x[:, 6:9], [rf"$q_{k + 1}$" for k in range(3)])
    specs[FIGURE_STEMS[6]] = fig, ax

    fig, ax = _figure(rf"Attitude $\theta$ and its reference $\theta_c$ (18) ({name})", "angle [rad]")
    names = (r"\phi", r"\vartheta", r"\psi")
    _lines(ax, t, result.x[:, 3:6], [rf"${n}$" for n in names])
    _lines(ax, t, result.theta_c, [rf"${n}_c$" for n in names], style="--")
    specs[FIGURE_STEMS[7]] = fig, ax

    what = "Drag of the air" if result.air is not None else "Wind"
    fig, ax = _figure(rf"{what}: force on the UAV $d$ and on the end-effector $d_e$ ({name})", "force [N]")
    _lines(ax, t, result.w[:, 0:3], [rf"$d_{a}$" for a in AXES])
    _lines(ax, t, result.w[:, 3:6], [rf"$d_{{e,{a}}}$" for a in AXES], style="--")
    specs[FIGURE_STEMS[8]] = fig, ax

    fig, ax = _figure(rf"Arm conditioning cond $J$ and the bound $K_Q$ of (5) ({name})", "cond J")
    ax.plot(t, result.cond_J, color="C0", label=r"cond $J$")
    if np.isfinite(result.scenario.limits.K_Q):
        ax.axhline(result.scenario.limits.K_Q, color="k", linestyle=":", label="$K_Q$")
    specs[FIGURE_STEMS[9]] = fig, ax

    specs.update(_truth_figures(result))
    if result.air is not None:
        specs[AIR_FIGURE_STEMS[0]] = _air_figure(result)
    for _, ax in specs.values():
        _mark_stop(ax, result)
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    return {name: fig for name, (fig, _) in specs.items()}


def _rotor_figure(result: "Result") -> tuple[Figure, object]:
    """One panel per rotor: its thrust, the mixer's command, and the band [f_min, f_max] shaded."""
    rotors, t = result.scenario.rotors, result.t
    fig = Figure(figsize=(8, 6.4), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    fig.suptitle(f"Rotor thrusts $f_k$, the mixer's commands and the limits ({result.scenario.name})")
    for k, ax in enumerate(axes):
        ax.axhspan(rotors.f_min, rotors.f_max, color="0.92", label=r"$[f_{min}, f_{max}]$")
        for limit in (rotors.f_min, rotors.f_max):
            ax.axhline(limit, color="0.45", linewidth=0.8)
        ax.plot(t, result.rotors[:, k], color=f"C{k}", linewidth=1.2, label=f"$f_{k + 1}$")
        ax.plot(t, result.rotor_commands[:, k], "--", color=f"C{k}", linewidth=1.0, label=rf"$f_{{{k + 1},cmd}}$")
        ax.set_ylabel("thrust [N]")
        ax.grid(True, alpha=0.3)
        if k < 3:
            ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    axes[-1].set_xlabel(r"time $t$ [s]")
    return fig, axes[-1]


def _air_figure(result: "Result") -> tuple[Figure, object]:
    """The air's velocity at the vehicle (inertial components and the speed) over the run, each
    gust's interval shaded, above the UAV's and the end-effector's position errors."""
    t, wind = result.t, result.scenario.wind
    fig = Figure(figsize=(8, 6.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    fig.suptitle(f"The air at the vehicle and the errors it makes ({result.scenario.name})")
    _lines(top, t, result.air, [f"air$_{a}$" for a in AXES])
    top.plot(t, np.linalg.norm(result.air, axis=1), color="k", linewidth=0.8, label="speed")
    for k, gust in enumerate(wind.gusts):
        for ax in (top, bottom):
            ax.axvspan(gust.start, gust.start + gust.duration, color="C8", alpha=0.18, label="gust" if k == 0 else None)
    top.set_ylabel("velocity [m/s]")
    bottom.plot(t, 1e3 * np.linalg.norm(result.uav_error, axis=1), color="C0", label=r"$|p - p^\star|$")
    bottom.plot(t, 1e3 * np.linalg.norm(result.end_effector_error, axis=1), color="C3", label=r"$|p_e - p_e^\star|$")
    bottom.set_ylabel("error [mm]")
    bottom.set_xlabel(r"time $t$ [s]")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    top.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    _mark_stop(top, result)
    return fig, bottom


def _truth_figures(result: "Result") -> dict[str, tuple[Figure, object]]:
    t, name, specs = result.t, result.scenario.name, {}
    if result.rotors is not None:
        specs[TRUTH_FIGURE_STEMS[0]] = _rotor_figure(result)
    if result.measured is not None:
        fig, ax = _figure(f"Measured minus true UAV position, noise and delay ({name})", "error [m]")
        _lines(ax, t, result.measured[:, 0:3] - result.x[:, 0:3], [rf"$y_{{p_{a}}} - p_{a}$" for a in AXES])
        specs[TRUTH_FIGURE_STEMS[1]] = fig, ax
    return specs


def write_figures(result: "Result", out: Path, fmt: str = "png", dpi: int = 110) -> list[Path]:
    """Every figure as a file of the format fmt (png, pdf or svg), each written atomically."""
    if fmt not in FORMATS:
        raise ValueError(f"figure format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    return [save_figure(fig, Path(out) / f"{stem}.{fmt}", dpi=dpi) for stem, fig in figures(result).items()]
