"""A 3-D animation of a run: the quadcopter's body and rotors, the arm's links and joints, the
end-effector and its target, fading trails, the time and the wind's direction.

The arm's points come from the generated `drawing` function (the model's own kinematics), from
its base p_b (a square, joined to the centre by a thin line). The rotors are drawn at ROTOR_ARM
from the centre in the "x" or "+" layout that keeps the booms away from p_b: the paper's model has
no rotor geometry, so this is a picture only. The wind is an arrow with a head in a top corner.
GIF through Pillow (which matplotlib needs anyway); MP4
when ffmpeg is on the PATH.
"""

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aerialmanip_cg import pairs
from aerialmanip_cg.core import (
    ARMS,
    CLOSED_LOOP_PARAMS,
    CONTROLLERS,
    DEFAULT_ARM,
    DEFAULT_CONTROLLER,
    call,
    closed_loop_names,
)

if TYPE_CHECKING:
    from aerialmanip_cg.simulation import Result

ROTOR_ARM = 0.2  # m, drawing only
TRAIL = 2.0  # s of trail behind the UAV, the end-effector and the target
# The most frames an animation has: 10 minutes at 20 frames a second, a GIF of a few hundred MB.
MAX_FRAMES = 12_000


def frame_count(duration: float, fps: float, speed: float) -> int:
    """The frames of an animation of `duration` s of run; ValueError, saying what fits, above MAX_FRAMES."""
    if not (0 < fps < float("inf") and 0 < speed < float("inf")):
        raise ValueError(f"fps and speed must be positive and finite, got {fps} and {speed}")
    n = duration * fps / speed + 1
    if not n <= MAX_FRAMES:
        raise ValueError(
            f"{duration:g} s of run at {fps:g} frames per second and speed {speed:g} make {n:.3g} frames, more than "
            f"{MAX_FRAMES:,}: use --speed {duration * fps / (MAX_FRAMES - 1):.3g} or more, or --fps "
            f"{(MAX_FRAMES - 1) * speed / max(duration, 1e-300):.3g} or less"
        )
    return int(n)


@dataclass(frozen=True)
class Frames:
    """What an animation needs of a run: times, states, references, wind, the plant block."""

    t: np.ndarray
    x: np.ndarray
    r: np.ndarray
    w: np.ndarray
    plant: np.ndarray  # the "plant" block of the closed-loop parameter vector
    name: str
    status: str
    arm: str = DEFAULT_ARM

    @classmethod
    def of(cls, result: "Result") -> "Frames":
        from aerialmanip_cg.simulation import closed_loop_params

        return cls(
            result.t,
            result.x,
            result.r,
            result.w,
            _plant_block(closed_loop_params(result.scenario)),
            result.scenario.name,
            result.status.reason,
            result.scenario.arm,
        )

    @classmethod
    def load(cls, folder: Path) -> "Frames":
        """From a folder `aerialmanip-cg simulate` wrote (results.npz keeps the parameter vector)."""
        from aerialmanip_cg.core import LAYOUTS
        from aerialmanip_cg.files import regular_file

        path = regular_file(Path(folder) / "results.npz", "results file")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in ("t", "x", "r", "w", "params")}
                # Runs written before arms and controllers were data name neither: theirs were the first.
                arm = str(data["arm"]) if "arm" in data.files else DEFAULT_ARM
                arm = json.loads(arm) if arm.startswith("{") else arm  # an arm table (export.py)
                controller = str(data["controller"]) if "controller" in data.files else DEFAULT_CONTROLLER
        except (OSError, KeyError, ValueError, EOFError) as exc:
            raise ValueError(f"{path}: not the results of a run ({exc})") from None
        try:  # a user's pair, named by its files' paths: served from the build cache
            arm, controller = pairs.resolve(arm, controller, path.parent)
        except pairs.PairError as exc:
            raise ValueError(f"{path}: {exc}") from None
        sizes = {"x": len(LAYOUTS["state"]), "r": len(LAYOUTS["reference"]), "w": len(LAYOUTS["disturbance"])}
        t = arrays["t"]
        if t.ndim != 1 or t.size == 0 or not np.issubdtype(t.dtype, np.floating):
            raise ValueError(f"{path}: 't' must be a non-empty vector of times, got shape {t.shape}")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError(f"{path}: the times in 't' must be finite and increase")
        for key, width in sizes.items():
            if arrays[key].shape != (t.size, width):
                raise ValueError(f"{path}: '{key}' must be {t.size} x {width}, got {arrays[key].shape}")
        if controller not in CONTROLLERS:
            raise ValueError(f"{path}: its controller {controller!r} is not one this core serves ({list(CONTROLLERS)})")
        n_params = len(closed_loop_names(controller))
        if arrays["params"].shape != (n_params,):
            raise ValueError(
                f"{path}: 'params' must hold the {n_params} closed-loop parameters of controller '{controller}', "
                f"got {arrays['params'].shape}"
            )
        if arm not in ARMS:
            raise ValueError(f"{path}: its arm {arm!r} is not one this core serves ({list(ARMS)})")
        plant = _plant_block(arrays["params"])
        return cls(arrays["t"], arrays["x"], arrays["r"], arrays["w"], plant, Path(folder).name, "", arm)


def _rotor_corners(plant: np.ndarray) -> np.ndarray:
    """Four rotors at ROTOR_ARM in the body frame, in the "x" or the "+" layout, whichever keeps
    its booms farther from the arm's base p_b, so that the arm is not drawn on a boom (the paper's
    model has no rotor geometry: this is a picture only)."""
    from aerialmanip_cg.core import LAYOUTS

    names = LAYOUTS["plant"]
    p_b = np.array([plant[names.index(f"p_b_{a}")] for a in "xyz"])
    azimuth = np.arctan2(p_b[1], p_b[0])

    def clearance(offset: float) -> float:  # the angle from p_b to the nearest boom
        return float(np.min(np.abs(np.angle(np.exp(1j * (azimuth - offset - np.arange(4) * np.pi / 2))))))

    offset = max((0.0, np.pi / 4), key=clearance)
    angles = offset + np.array([0.0, np.pi, np.pi / 2, 3 * np.pi / 2])  # pairs across the body
    return ROTOR_ARM * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(4)])


def _plant_block(params: np.ndarray) -> np.ndarray:
    """The true plant's entries of a closed-loop parameter vector (any controller's: the gains close it)."""
    return np.array([params[i] for i, (block, _) in enumerate(CLOSED_LOOP_PARAMS) if block == "plant"])


def _rows_for(t: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """The output row shown in each frame: real time times speed, fps frames per second."""
    times = np.arange(t[0], t[-1] + 1e-12, speed / fps)
    return np.minimum(np.searchsorted(t, times), t.size - 1)


def animate(frames: Frames, out: Path, *, fps: float = 20.0, speed: float = 1.0, dpi: int = 80, progress=None) -> Path:
    """Write the animation to out (.gif or .mp4); returns out. progress, when given, is called
    with the fraction of the frames drawn."""
    out = Path(out)
    if out.suffix not in (".gif", ".mp4"):
        raise ValueError(f"{out}: the animation is a .gif or an .mp4")
    if out.suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError(f"{out}: writing MP4 needs ffmpeg on the PATH; write a .gif instead")
    frame_count(float(frames.t[-1] - frames.t[0]), fps, speed)
    n = frames.t.size
    (points, R), _ = call("drawing", n, [np.ascontiguousarray(frames.x), frames.plant], n_checked=1, arm=frames.arm)
    points = points.reshape(n, 4, 3)
    R = R.reshape(n, 3, 3).transpose(0, 2, 1)  # column-major to (row, column)
    corners = _rotor_corners(frames.plant)
    rotors = frames.x[:, None, 0:3] + np.einsum("nij,kj->nki", R, corners)
    rows = _rows_for(frames.t, fps, speed)
    trail_rows = max(1, int(TRAIL / max(np.median(np.diff(frames.t)) if n > 1 else 1.0, 1e-9)))

    fig = Figure(figsize=(6.4, 5.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    everything = np.vstack([frames.x[:, 0:3], points.reshape(-1, 3), frames.r[:, 0:3], rotors.reshape(-1, 3)])
    centre = (everything.max(axis=0) + everything.min(axis=0)) / 2
    half = max((everything.max(axis=0) - everything.min(axis=0)).max() / 2, 0.3)
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        set_lim(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(
        f"{frames.name}" + (f": {frames.status}" if frames.status and frames.status != "completed" else ""), fontsize=9
    )
    (body1,) = ax.plot([], [], [], color="0.2", linewidth=2.5)
    (body2,) = ax.plot([], [], [], color="0.2", linewidth=2.5)
    (rotor_dots,) = ax.plot([], [], [], "o", color="C0", markersize=7, alpha=0.7)
    (mount,) = ax.plot([], [], [], color="0.5", linewidth=1.0)
    (base_dot,) = ax.plot([], [], [], "s", color="C1", markersize=6, label="arm base $p_b$")
    (arm_line,) = ax.plot([], [], [], "-o", color="C1", linewidth=2, markersize=4)
    (ee_dot,) = ax.plot([], [], [], "o", color="C3", markersize=6, label="end-effector $p_e$")
    (target_dot,) = ax.plot([], [], [], "x", color="C2", markersize=8, label=r"target $p_e^\star$")
    (uav_trail,) = ax.plot([], [], [], color="0.4", linewidth=0.8, alpha=0.5)
    (ee_trail,) = ax.plot([], [], [], color="C3", linewidth=1.0, alpha=0.6)
    (target_trail,) = ax.plot([], [], [], "--", color="C2", linewidth=0.8, alpha=0.6)
    wind_arrow = [None]  # a quiver is redrawn each frame: it has no set_data
    text = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    corner = centre + np.array([-0.8 * half, -0.8 * half, 0.8 * half])

    def draw(k: int):
        i = rows[k]
        lo = max(0, i - trail_rows)
        for line, a, b in ((body1, rotors[i, 0], rotors[i, 1]), (body2, rotors[i, 2], rotors[i, 3])):
            line.set_data_3d(*np.column_stack([a, b]))
        rotor_dots.set_data_3d(*rotors[i].T)
        mount.set_data_3d(*np.vstack([frames.x[i, 0:3], points[i, 0]]).T)
        base_dot.set_data_3d(*points[i, 0:1].T)
        arm_line.set_data_3d(*points[i].T)
        ee_dot.set_data_3d(*points[i, 3:4].T)
        target_dot.set_data_3d(*frames.r[i : i + 1, 0:3].T)
        uav_trail.set_data_3d(*frames.x[lo : i + 1, 0:3].T)
        ee_trail.set_data_3d(*points[lo : i + 1, 3].T)
        target_trail.set_data_3d(*frames.r[lo : i + 1, 0:3].T)
        d = frames.w[i, 0:3]
        norm = np.linalg.norm(d)
        arrow = d / norm * 0.3 * half if norm > 0 else np.zeros(3)
        if wind_arrow[0] is not None:
            wind_arrow[0].remove()
        wind_arrow[0] = ax.quiver(*corner, *arrow, color="C9", linewidth=2, arrow_length_ratio=0.35)
        text.set_text(f"t = {frames.t[i]:5.2f} s   wind {norm:.2f} N (arrow, top corner)   x{speed:g}")
        return ()

    animation = FuncAnimation(fig, draw, frames=len(rows), interval=1000 / fps, blit=False)
    writer = PillowWriter(fps=fps) if out.suffix == ".gif" else FFMpegWriter(fps=fps)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp{out.suffix}")
    try:
        callback = None if progress is None else (lambda i, n: progress((i + 1) / max(n, 1)))
        animation.save(tmp, writer=writer, dpi=dpi, progress_callback=callback)
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)
    return out
