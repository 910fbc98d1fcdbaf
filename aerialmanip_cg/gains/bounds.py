"""What the gain conditions need from the scenario: bounds of the reference and the disturbances,
and the arm poses the reference demands.

Every bound here is an upper bound, so that a condition evaluated with it is sound. The
reference is a sum of sinusoids per axis: the sup of the n-th derivative on one axis is at most
the sum over its sines of |amplitude| (2 pi f)^n (reached when the phases align), and the sup of
the vector's norm at most the root of the sum of those squares. The sampled sup over a dense
grid is reported beside each bound, for information only. The wind's intensity
s0 + s1 sin(2 pi f_s t) reaches |s0| + |s1|, so its bounds are exact.
"""

import math
from dataclasses import dataclass

import numpy as np

from aerialmanip_cg.core import cached_pack, call
from aerialmanip_cg.kinematics import Unreachable, arm, has_paper_chain, inverse_kinematics
from aerialmanip_cg.scenario import AXES, Scenario


@dataclass(frozen=True)
class Bound:
    value: float  # the upper bound the conditions use
    method: str  # "amplitude" (sum of the sines' amplitudes) or "exact"
    sampled: float  # the largest value on the sampling grid (<= value)


@dataclass(frozen=True)
class Disturbances:
    """sup |d|, sup |d_e|, sup |d_omega| of the wind (exact)."""

    d: float
    d_e: float
    d_omega: float


def disturbances(s: Scenario) -> Disturbances:
    return Disturbances(*s.wind.bounds())


def axis_amplitudes(s: Scenario, order: int) -> np.ndarray:
    """Per axis, sum over its sines of |amplitude| (2 pi f)^order: the sup of that derivative."""
    return np.array(
        [
            sum(abs(x.amplitude) * (2 * math.pi * x.frequency) ** order for x in s.reference.sines if x.axis == a)
            for a in AXES
        ]
    )


def reference_samples(s: Scenario) -> tuple[np.ndarray, list[np.ndarray]]:
    """Times covering the reference densely (200 per period of the fastest sine, over at least 20
    periods of the slowest), and p_e* with its derivatives there."""
    freqs = [x.frequency for x in s.reference.sines if x.frequency > 0]
    if not freqs:
        t = np.array([0.0])
    else:
        horizon = max(s.simulation.duration, 20.0 / min(freqs))
        # In floating point first: a huge frequency (1e308 Hz) overflows int(), and the grid is capped anyway.
        n = int(min(400_000.0, horizon * max(freqs) * 200.0 + 1.0))
        t = np.linspace(0.0, horizon, n)
    ref = cached_pack(s.reference, "reference_params")
    outs, _ = call("reference_derivatives", t.size, [t.reshape(-1, 1), ref])
    return t, outs


def reference_bounds(s: Scenario) -> tuple[dict[str, Bound], np.ndarray, np.ndarray]:
    """D1*, D2*, D3* of Assumption 3.1 (sup norms of the vector derivatives), D2z* (sup of the
    vertical acceleration) and D2xy* (of the horizontal one); also the sampled times and positions."""
    t, (pos, *derivs) = reference_samples(s)
    out = {}
    for order, (name, values) in enumerate(zip(("D1", "D2", "D3"), derivs, strict=True), start=1):
        amp = axis_amplitudes(s, order)
        per_axis_single = all(sum(x.axis == a for x in s.reference.sines) <= 1 for a in AXES)
        one_axis = sum(amp > 0) <= 1
        method = "exact" if per_axis_single and one_axis else "amplitude"
        out[name] = Bound(float(np.linalg.norm(amp)), method, float(np.linalg.norm(values, axis=1).max()))
    amp2, acc = axis_amplitudes(s, 2), derivs[1]
    out["D2z"] = Bound(
        float(amp2[2]),
        "exact" if sum(x.axis == "z" for x in s.reference.sines) <= 1 else "amplitude",
        float(np.abs(acc[:, 2]).max()),
    )
    out["D2xy"] = Bound(float(np.hypot(amp2[0], amp2[1])), "amplitude", float(np.hypot(acc[:, 0], acc[:, 1]).max()))
    return out, t, pos


def _body_targets(s: Scenario, pos: np.ndarray) -> np.ndarray:
    """End-effector targets in the body frame, UAV at p* hovering with yaw psi*."""
    c, sn = math.cos(s.reference.psi), math.sin(s.reference.psi)
    rel = pos - s.reference.p
    return np.column_stack([c * rel[:, 0] + sn * rel[:, 1], -sn * rel[:, 0] + c * rel[:, 1], rel[:, 2]])


def elbow_branch(s: Scenario) -> str:
    """The inverse-kinematics branch arm_poses takes (aerialmanip_cg.kinematics), in words."""
    if has_paper_chain(s.arm):
        return "sin(q3) > 0, q1 facing the target"
    return f"Newton continuation from the initial pose q = {np.round(s.initial.nominal[6:9], 4).tolist()}"


def arm_poses(s: Scenario, t: np.ndarray, pos: np.ndarray) -> dict:
    """K_Q demanded by the reference: the worst cond J over the inverse-kinematics poses of the
    sampled reference points (sampled, not a bound)."""
    targets = _body_targets(s, pos)
    try:
        q = inverse_kinematics(targets, s.plant, name=s.arm, seed=s.initial.nominal[6:9])
    except Unreachable as exc:
        return {
            "reachable": False,
            "reason": str(exc),
            "max_cond": math.inf,
            "sigma_max": math.nan,
            "sigma_min": math.nan,
            "q": None,
            "t": t,
        }
    pose = arm(q, s.plant, s.arm)
    sv = np.linalg.svd(pose.J, compute_uv=False)
    worst = int(np.argmax(pose.cond_J))
    return {
        "reachable": True,
        "reason": "",
        "max_cond": float(pose.cond_J[worst]),
        "t_worst": float(t[worst]),
        "q_worst": q[worst].tolist(),
        "sigma_max": float(sv[:, 0].max()),
        "sigma_min": float(sv[:, -1].min()),
        "q": q,
        "t": t,
        "elbow_branch": elbow_branch(s),
    }
