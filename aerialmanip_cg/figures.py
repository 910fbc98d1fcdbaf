"""The paper's Figures 4-9 for a run: UAV error, end-effector tracking and error, thrust, torques."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from aerialmanip_cg.files import save_figure  # noqa: E402
from aerialmanip_cg.simulation import Result  # noqa: E402

FIGURE_FILES = (
    "fig4_uav_position_error.png",
    "fig5_end_effector_tracking.png",
    "fig6_end_effector_error.png",
    "fig7_thrust.png",
    "fig8_uav_torques.png",
    "fig9_joint_torques.png",
)

AXES = ("x", "y", "z")


def _figure(title: str, ylabel: str):
    fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    ax.set_title(title)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _lines(ax, t, data, labels, style="-"):
    for k, label in enumerate(labels):
        ax.plot(t, data[:, k], style, color=f"C{k}", label=label, linewidth=1.2)


def write_figures(result: Result, out: Path) -> list[Path]:
    """Six PNG files matching Figures 4-9 of the paper."""
    t, name = result.t, result.scenario.name
    specs = []

    fig, ax = _figure(f"UAV position error p - p* ({name}; cf. paper Fig. 4)", "error [m]")
    _lines(ax, t, result.uav_error, [f"p~_{a}" for a in AXES])
    specs.append((FIGURE_FILES[0], fig, ax))

    fig, ax = _figure(f"End-effector position and reference ({name}; cf. Fig. 5)", "position [m]")
    _lines(ax, t, result.p_e, [f"p_e,{a}" for a in AXES])
    _lines(ax, t, result.r[:, 0:3], [f"p_e*,{a}" for a in AXES], style=":")
    specs.append((FIGURE_FILES[1], fig, ax))

    fig, ax = _figure(f"End-effector position error p_e - p_e* ({name}; cf. Fig. 6)", "error [m]")
    _lines(ax, t, result.end_effector_error, [f"p~_e,{a}" for a in AXES])
    specs.append((FIGURE_FILES[2], fig, ax))

    fig, ax = _figure(f"UAV thrust T ({name}; cf. Fig. 7)", "thrust [N]")
    ax.plot(t, result.u[:, 3], color="C0", label="T")
    ax.plot(t, result.v_c_norm, ":", color="C1", label="T_c = |v_c| (before the limit)")
    specs.append((FIGURE_FILES[3], fig, ax))

    fig, ax = _figure(f"UAV torques tau ({name}; cf. Fig. 8)", "torque [N m]")
    _lines(ax, t, result.u[:, 4:7], [f"tau_{a}" for a in AXES])
    specs.append((FIGURE_FILES[4], fig, ax))

    fig, ax = _figure(f"Joint torques tau_q ({name}; cf. Fig. 9)", "torque [N m]")
    _lines(ax, t, result.u[:, 0:3], [f"tau_q{k + 1}" for k in range(3)])
    specs.append((FIGURE_FILES[5], fig, ax))

    paths = []
    for filename, fig, ax in specs:
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
        paths.append(save_figure(fig, out / filename, dpi=110))
        plt.close(fig)
    return paths
