"""Figures of merit of a closed-loop run: errors, actuator ranges, saturation, status."""

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from aerialmanip_cg.simulation import Result


def _error_stats(err: np.ndarray) -> dict[str, float | None]:
    """Max and RMS of |err|; None for both when the window is empty (a run that stopped early)."""
    norm = np.linalg.norm(err, axis=1)
    if norm.size == 0:
        return {"max": None, "rms": None}
    return {"max": float(norm.max()), "rms": float(np.sqrt(np.mean(norm**2)))}


def summarize(result: "Result") -> dict:
    """Max and RMS end-effector and UAV errors (whole run, after the transient), ranges, status."""
    after = result.t >= result.scenario.simulation.transient
    ee, uav = result.end_effector_error, result.uav_error
    u = result.u
    duration = float(result.t[-1] - result.t[0]) if result.t.size else 0.0
    return {
        "scenario": result.scenario.name,
        "status": {
            "code": result.status.code,
            "ok": result.status.ok,
            "reason": result.status.reason,
            "t": result.status.t,
        },
        "simulated_time_s": duration,
        "wall_time_s": result.wall_time,
        "real_time_factor": duration / result.wall_time if result.wall_time > 0 else float("inf"),
        "integrator": result.scenario.simulation.integrator,
        "steps": result.steps,
        "rejected_steps": result.rejected_steps,
        "transient_s": result.scenario.simulation.transient,
        "end_effector_error_m": {"whole_run": _error_stats(ee), "after_transient": _error_stats(ee[after])},
        "uav_error_m": {"whole_run": _error_stats(uav), "after_transient": _error_stats(uav[after])},
        "thrust_N": {"min": float(u[:, 3].min()), "max": float(u[:, 3].max())},
        "uav_torque_Nm": {"min": u[:, 4:7].min(axis=0).tolist(), "max": u[:, 4:7].max(axis=0).tolist()},
        "joint_torque_Nm": {"min": u[:, 0:3].min(axis=0).tolist(), "max": u[:, 0:3].max(axis=0).tolist()},
        "thrust_saturated_steps": result.thrust_saturated_steps,
        "cond_J_max": float(result.cond_J.max()),
        "v_c_norm_min_N": float(result.v_c_norm.min()),
        **_truth_summary(result),
        **_joint_limits(result),
    }


def _joint_limits(result: "Result") -> dict:
    """The run against the limits a URDF arm's file gives its active joints (q_i is the URDF
    joint's angle): for each limited joint, its range over the run and the first time it left
    its limits (None when it never did). Empty for an arm whose file gives none."""
    from aerialmanip_cg import pairs
    from aerialmanip_cg.core import LAYOUTS

    described = pairs.described(result.scenario.arm)
    joints = (described[0].get("joints") if described is not None else None) or []
    out = []
    for i, joint in enumerate(joints):
        if joint["limits"] is None:
            continue
        lower, upper = joint["limits"]
        q = result.x[:, LAYOUTS["state"].index(f"q{i + 1}")]
        outside = np.flatnonzero((q < lower) | (q > upper))
        out.append({
            "joint": i + 1, "name": joint["name"], "limits": [lower, upper],
            "q_min": float(q.min()), "q_max": float(q.max()),
            "first_outside_s": float(result.t[outside[0]]) if outside.size else None,
        })  # fmt: skip
    return {"joint_limits": out} if out else {}


def _truth_summary(result: "Result") -> dict:
    """What the truth plant adds (docs/truth_plant.md): which effects, and the rotors' figures."""
    s = result.scenario
    if not s.truth_plant:
        return {}
    out = {"truth_plant": {name: getattr(s, name) is not None for name in ("links", "rotors", "sensing")}}
    if result.rotors is not None:
        out["rotor_saturated_steps"] = result.rotor_saturated_steps
        out["rotor_thrust_N"] = {"min": result.rotors.min(axis=0).tolist(), "max": result.rotors.max(axis=0).tolist()}
    if result.measured is not None:
        error = result.measured - result.x
        out["measurement_error_rms"] = np.sqrt(np.mean(error**2, axis=0)).tolist()
    return out
