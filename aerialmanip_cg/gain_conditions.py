"""verify_gains: the paper's sufficient conditions, and the local stability it leaves open.

Sufficient conditions (the paper's equation numbers): set Q (5), (9) as three inequalities,
the bound (10) on |tau_q|, (16), (17) and both halves of (21), with (21) read as
M g - sqrt(3) K (m g + m D2* + eps_bar lambda2*) >= v > sqrt(3) lambda2* eps (docs/paper_notes.md
item 4). The largest admissible v is the left side; (16) and (17) are evaluated with it.
They are sufficient, not necessary: a failed row does not mean instability. Local stability
is decided separately, from the eigenvalues of the exact closed-loop Jacobian at hover with
the reference frozen at points along its trajectory (docs/gain_conditions.md).
"""

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from aerialmanip_cg.controller import controller_vectors
from aerialmanip_cg.core import cached_pack, call
from aerialmanip_cg.kinematics import Unreachable, arm, inverse_kinematics
from aerialmanip_cg.plant import plant_vector
from aerialmanip_cg.scenario import Scenario

SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class Condition:
    id: str
    equation: str
    lhs: float
    rhs: float
    margin: float  # positive when the condition holds
    passed: bool
    note: str = ""


@dataclass(frozen=True)
class Bound:
    value: float
    method: str  # "exact" or "sampled"
    upper_bound: float  # from the amplitudes (per-axis sums): always >= the sup


@dataclass(frozen=True)
class LocalStability:
    spectral_abscissa: float
    slowest_mode: complex
    fastest_mode: complex
    max_stable_rk4_step: float
    scenario_step: float
    sample_times: list[float]
    stable: bool


@dataclass
class Report:
    scenario: str
    derived_gains: dict[str, float]
    bounds: dict[str, Bound]
    K_Q: dict
    v_bar: float  # the largest admissible v of (16)-(21)
    conditions: list[Condition]
    local: LocalStability | None
    suggestions: list[str] = field(default_factory=list)
    maps: dict | None = None

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.conditions)

    def condition(self, cid: str) -> Condition:
        return next(c for c in self.conditions if c.id == cid)

    def to_dict(self) -> dict:
        local = None
        if self.local is not None:
            local = asdict(self.local)
            for key in ("slowest_mode", "fastest_mode"):
                local[key] = {"re": local[key].real, "im": local[key].imag}
        return {
            "scenario": self.scenario,
            "passed": self.passed,
            "conditions": [
                {
                    "id": c.id,
                    "equation": c.equation,
                    "lhs": _finite(c.lhs),
                    "rhs": _finite(c.rhs),
                    "margin": _finite(c.margin),
                    "pass": c.passed,
                    "note": c.note,
                }
                for c in self.conditions
            ],
            "derived_gains": self.derived_gains,
            "bounds": {k: asdict(v) for k, v in self.bounds.items()},
            "K_Q": self.K_Q,
            "v_bar": self.v_bar,
            "local_stability": local,
            "suggestions": self.suggestions,
            "admissible": self.maps and {k: v for k, v in self.maps.items() if k in ("best_eps", "best_attitude")},
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


def derived_gains(s: Scenario) -> dict[str, float]:
    """(8) and (20): lambda_i = eps^(i-1) lambda_i*, k_i = eps k_i*, with eps_bar for the arm."""
    g = s.gains
    return {
        "lambda1_bar": g.lambda1_star,
        "lambda2_bar": g.eps_bar * g.lambda2_star,
        "k1_bar": g.eps_bar * g.k1_star,
        "k2_bar": g.eps_bar * g.k2_star,
        "lambda1": g.lambda1_star,
        "lambda2": g.eps * g.lambda2_star,
        "k1": g.eps * g.k1_star,
        "k2": g.eps * g.k2_star,
    }


def _reference_samples(s: Scenario) -> tuple[np.ndarray, list[np.ndarray]]:
    """Times covering the reference densely, and p_e* with its derivatives there."""
    freqs = [x.frequency for x in s.reference.sines if x.frequency > 0]
    if not freqs:
        t = np.array([0.0])
    else:
        horizon = max(s.simulation.duration, 20.0 / min(freqs))
        n = min(400_000, int(horizon * max(freqs) * 200) + 1)
        t = np.linspace(0.0, horizon, n)
    ref = cached_pack(s.reference, "reference_params")
    outs, _ = call("reference_derivatives", t.size, [t.reshape(-1, 1), ref])
    return t, outs


def reference_bounds(s: Scenario) -> tuple[dict[str, Bound], np.ndarray, np.ndarray]:
    """D1*, D2*, D3* of Assumption 3.1 as sup norms of the vector; also the sampled positions."""
    t, (pos, *derivs) = _reference_samples(s)
    uppers = s.reference.derivative_bounds()
    out = {}
    for name, values, upper in zip(("D1", "D2", "D3"), derivs, uppers, strict=True):
        sup = float(np.linalg.norm(values, axis=1).max())
        exact = len(s.reference.sines) <= 1 or math.isclose(sup, upper, rel_tol=1e-9, abs_tol=1e-15)
        out[name] = Bound(value=upper if exact else sup, method="exact" if exact else "sampled", upper_bound=upper)
    return out, t, pos


def _body_targets(s: Scenario, pos: np.ndarray) -> np.ndarray:
    """End-effector targets in the body frame, UAV at p* hovering with yaw psi*."""
    c, sn = math.cos(s.reference.psi), math.sin(s.reference.psi)
    rel = pos - s.reference.p
    return np.column_stack([c * rel[:, 0] + sn * rel[:, 1], -sn * rel[:, 0] + c * rel[:, 1], rel[:, 2]])


def arm_poses(s: Scenario, t: np.ndarray, pos: np.ndarray) -> dict:
    """K_Q demanded by the reference: the worst cond J over the inverse-kinematics poses."""
    targets = _body_targets(s, pos)
    try:
        q = inverse_kinematics(targets, s.plant)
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
    pose = arm(q, s.plant)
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
        "elbow_branch": "sin(q3) > 0, q1 facing the target",
    }


def _rk4_max_step(eigs: np.ndarray) -> float:
    """Largest h with |1 + z + z^2/2 + z^3/6 + z^4/24| <= 1 for z = h lambda, every decaying mode.

    Growing modes (an unstable closed loop) are left out: no step makes them decay, and the
    question is whether the integrator adds an instability of its own.
    """
    eigs = eigs[eigs.real < 0]

    def stable(h):
        z = h * eigs
        return bool(np.all(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) <= 1 + 1e-12))

    if eigs.size == 0:
        return math.inf
    scale = np.abs(eigs).max()
    lo, hi = 0.0, 3.0 / scale
    grid = np.linspace(hi / 400, hi, 400)  # the first unstable h along the ray, then bisect
    first_bad = next((h for h in grid if not stable(h)), None)
    if first_bad is None:
        return hi
    lo, hi = first_bad - grid[0], first_bad
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def hover_jacobians(s: Scenario, q_poses: np.ndarray, targets_inertial: np.ndarray) -> list[np.ndarray]:
    """d x_dot / d x at hover with the end-effector at each frozen reference point."""
    n = q_poses.shape[0]
    x = np.zeros((n, 18))
    x[:, 0:3] = s.reference.p
    x[:, 5] = s.reference.psi
    x[:, 6:9] = q_poses
    r = np.zeros((n, 13))
    r[:, 0:3] = targets_inertial
    r[:, 9:12] = s.reference.p
    r[:, 12] = s.reference.psi
    g, lim = controller_vectors(s.gains, s.limits)
    (A,), _ = call(
        f"cl_jacobian_{s.gains.saturation}", n, [x, r, np.zeros(9), plant_vector(s.plant), g, lim], n_checked=2
    )
    return [a.reshape(18, 18).T for a in A]


def local_stability(s: Scenario, poses: dict, pos: np.ndarray, n_samples: int = 12) -> LocalStability | None:
    if not poses["reachable"]:
        return None
    idx = np.unique(np.linspace(0, len(poses["t"]) - 1, n_samples).astype(int))
    idx = np.unique(np.append(idx, np.argmax(arm(poses["q"], s.plant).cond_J)))
    eigs = np.concatenate([np.linalg.eigvals(A) for A in hover_jacobians(s, poses["q"][idx], pos[idx])])
    slowest = eigs[np.argmax(eigs.real)]
    fastest = eigs[np.argmax(np.abs(eigs))]
    abscissa = float(eigs.real.max())
    return LocalStability(
        spectral_abscissa=abscissa,
        slowest_mode=complex(slowest),
        fastest_mode=complex(fastest),
        max_stable_rk4_step=_rk4_max_step(eigs),
        scenario_step=s.simulation.step,
        sample_times=[float(poses["t"][i]) for i in idx],
        stable=abscissa < 0,
    )


def _row(cid: str, equation: str, lhs: float, rhs: float, strict: bool = True, note: str = "") -> Condition:
    margin = rhs - lhs
    passed = bool(margin > 0 if strict else margin >= 0)
    return Condition(cid, equation, float(lhs), float(rhs), float(margin), passed, note)


def sufficient_conditions(
    s: Scenario, bounds: dict[str, Bound], poses: dict, nu_M: float, max_joint_torque: float | None
) -> tuple[list, float]:
    """Rows of (5), (9), (10), (16), (17), (21); returns them and the largest admissible v.

    max_joint_torque is sup |tau_q| along a run, checked against bound (10); None leaves that row out.
    """
    p, g, lim = s.plant, s.gains, s.limits
    m, M, grav = p.m, p.M, p.g
    D2 = bounds["D2"].value
    arm_load = m * grav + m * D2 + g.eps_bar * g.lambda2_star  # the bracket of (10) and (21)
    v_bar = M * grav - SQRT3 * lim.K_Q * arm_load  # left side of (21): the largest admissible v
    k_ref = poses["max_cond"]
    rows = [
        _row(
            "5",
            "sigma_max(J)/sigma_min(J) <= K_Q along the reference",
            k_ref,
            lim.K_Q,
            strict=False,
            note=poses["reason"] or f"worst pose q = {np.round(poses.get('q_worst', []), 4).tolist()}",
        ),
        _row("9a", "lambda2*/k2* < lambda1*/4", g.lambda2_star / g.k2_star, g.lambda1_star / 4),
        _row(
            "9b",
            "nu_M/eps_bar + 4 k1* lambda1* < lambda2*/(4 m)",
            nu_M / g.eps_bar + 4 * g.k1_star * g.lambda1_star,
            g.lambda2_star / (4 * m),
            note=f"nu_M = sup|d_e| = {nu_M:.4g} N; (9b) holds for nu_M < "
            f"{g.eps_bar * (g.lambda2_star / (4 * m) - 4 * g.k1_star * g.lambda1_star):.4g} N",
        ),
        _row("9c", "6 k1*/k2* < 1/(24 m)", 6 * g.k1_star / g.k2_star, 1 / (24 * m)),
    ]
    tau_bound = SQRT3 * poses["sigma_max"] * arm_load
    if max_joint_torque is not None:
        rows.append(
            _row(
                "10",
                "sup|tau_q| along the run <= sqrt(3) sigma_max(J) (m g + m D2* + eps_bar lambda2*)",
                max_joint_torque,
                tau_bound,
                strict=False,
                note="Proposition 1's bound, against a simulated run of the scenario",
            )
        )
    v_ff_floor = M * grav - tau_bound / poses["sigma_min"] if poses["reachable"] else -math.inf
    rows.append(
        _row(
            "16",
            "M g - |tau_q|/sigma_min(J) >= v > 0 (poses of the reference)",
            0.0,
            v_ff_floor,
            note="lhs 0: a positive v must exist; rhs: M g - bound (10) / sigma_min",
        )
    )
    rows.append(
        _row(
            "17",
            "v - sqrt(3) lambda2* eps > v_c_min",
            lim.v_c_min,
            v_bar - SQRT3 * g.lambda2_star * g.eps,
            note="rhs: the lower bound on |v_c| left by v and |kappa| <= sqrt(3) lambda2* eps",
        )
    )
    rows.append(
        _row(
            "21-left",
            "M g - sqrt(3) K_Q (m g + m D2* + eps_bar lambda2*) >= v > 0",
            0.0,
            v_bar,
            note=f"rhs: {M * grav:.4g} - {SQRT3 * lim.K_Q:.4g} x {arm_load:.4g} N",
        )
    )
    rows.append(
        _row(
            "21-right",
            "v > sqrt(3) lambda2* eps",
            SQRT3 * g.lambda2_star * g.eps,
            v_bar,
            note=f"M g = {M * grav:.4g} N bounds v from above",
        )
    )
    return rows, v_bar


def _max_joint_torque(s: Scenario) -> float:
    from aerialmanip_cg.simulation import simulate

    res = simulate(s)
    return float(np.linalg.norm(res.u[:, 0:3], axis=1).max())


def suggestions(s: Scenario, rows: list[Condition], bounds: dict[str, Bound], local: LocalStability | None) -> list:
    g, p, lim = s.gains, s.plant, s.limits
    failed = {r.id for r in rows if not r.passed}
    out = []
    arm_load0 = p.m * p.g + p.m * bounds["D2"].value
    room = p.M * p.g - SQRT3 * lim.K_Q * arm_load0  # v_bar with eps_bar -> 0
    if SQRT3 * g.lambda2_star * g.eps >= p.M * p.g:
        out.append(
            f"right half of (21) fails for every arm pose: sqrt(3) lambda2* eps = "
            f"{SQRT3 * g.lambda2_star * g.eps:.4g} N >= M g = {p.M * p.g:.4g} N, and v < M g; eps must be "
            f"below {p.M * p.g / (SQRT3 * g.lambda2_star):.4g} at the very least"
        )
    if {"21-left", "21-right", "16", "17"} & failed:
        if room <= 0:
            out.append(
                f"(21) cannot hold for any gains: M g = {p.M * p.g:.4g} N <= sqrt(3) K_Q (m g + m D2*) = "
                f"{SQRT3 * lim.K_Q * arm_load0:.4g} N; lower K_Q (keep the arm better conditioned), m or D2*"
            )
        else:
            eps_max = max(0.0, room - SQRT3 * lim.K_Q * g.eps_bar * g.lambda2_star) / (SQRT3 * g.lambda2_star)
            eps_bar_max = max(0.0, (p.M * p.g - SQRT3 * g.lambda2_star * g.eps) / (SQRT3 * lim.K_Q) - arm_load0)
            eps_bar_max /= g.lambda2_star
            out.append(f"right half of (21): eps must be below {eps_max:.4g} (now {g.eps:g}) for this eps_bar")
            out.append(f"left half of (21): eps_bar must be below {eps_bar_max:.4g} (now {g.eps_bar:g}) for this eps")
            out.append(
                f"both halves hold together only if lambda2* (eps + K_Q eps_bar) < {room / SQRT3:.4g} N; "
                f"now {g.lambda2_star * (g.eps + lim.K_Q * g.eps_bar):.4g} N"
            )
    if "9a" in failed:
        out.append(f"(9a): raise k2* above {4 * g.lambda2_star / g.lambda1_star:.4g} or lower lambda2*")
    if "9b" in failed:
        out.append(f"(9b): lambda2* must exceed {4 * p.m * (rows[2].lhs):.4g}, or lower k1* lambda1*")
    if "9c" in failed:
        out.append(f"(9c): raise k2* above {144 * p.m * g.k1_star:.4g} (now {g.k2_star:g})")
    if "5" in failed:
        out.append(f"(5): the reference demands cond J = {rows[0].lhs:.4g}; raise K_Q or move the reference")
    if local is not None and not local.stable:
        out.append("local stability fails: Proposition 3 asks for k_D small and k_P large; see the attitude map")
    if local is not None and local.max_stable_rk4_step < s.simulation.step:
        out.append(
            f"the RK4 step {s.simulation.step:g} s exceeds the largest stable step {local.max_stable_rk4_step:.4g} s"
        )
    return out


def verify_gains(scenario: Scenario, *, maps: bool = True) -> Report:
    """All conditions for a scenario; maps adds the admissible-gain grids (gain_maps.py)."""
    bounds, t, pos = reference_bounds(scenario)
    poses = arm_poses(scenario, t, pos)
    nu_M = scenario.wind.bounds()[1]
    rows, v_bar = sufficient_conditions(scenario, bounds, poses, nu_M, _max_joint_torque(scenario))
    local = local_stability(scenario, poses, pos)
    if local is None:
        rows.append(Condition("local", "spectral abscissa < 0", math.nan, 0.0, math.nan, False, poses["reason"]))
    else:
        rows.append(
            _row(
                "local",
                "spectral abscissa of the closed-loop Jacobian < 0",
                local.spectral_abscissa,
                0.0,
                note=f"{len(local.sample_times)} frozen reference points",
            )
        )
    report = Report(
        scenario=scenario.name,
        derived_gains=derived_gains(scenario),
        bounds=bounds,
        K_Q={
            "reference_max": poses["max_cond"],
            "limit": scenario.limits.K_Q,
            "reachable": poses["reachable"],
            "reason": poses["reason"],
            "elbow_branch": "sin(q3) > 0, q1 facing the target",
        },
        v_bar=v_bar,
        conditions=rows,
        local=local,
        suggestions=suggestions(scenario, rows, bounds, local),
    )
    if maps and poses["reachable"]:
        from aerialmanip_cg.gain_maps import admissible_gains

        report.maps = admissible_gains(scenario, bounds, poses, pos)
        report.suggestions += report.maps["notes"]
    return report


def format_report(report: Report) -> str:
    lines = [f"Gain conditions for scenario '{report.scenario}'", ""]
    head = f"{'id':<9}{'equation':<70}{'lhs':>12}{'rhs':>12}{'margin':>12}  verdict"
    lines += [head, "-" * len(head)]
    for c in report.conditions:
        lines.append(
            f"{c.id:<9}{c.equation[:69]:<70}{c.lhs:>12.5g}{c.rhs:>12.5g}{c.margin:>12.4g}  "
            f"{'PASS' if c.passed else 'FAIL'}"
        )
        if c.note:
            lines.append(f"{'':<9}  {c.note}")
    lines += ["", "Derived gains (8), (20): " + ", ".join(f"{k} = {v:.4g}" for k, v in report.derived_gains.items())]
    lines.append(
        "Reference bounds (Assumption 3.1): "
        + ", ".join(
            f"{k}* = {b.value:.4g} ({b.method}; amplitude bound {b.upper_bound:.4g})" for k, b in report.bounds.items()
        )
    )
    kq = report.K_Q
    lines.append(
        f"K_Q: the reference demands {kq['reference_max']:.4g} (limit {kq['limit']:g}; elbow branch "
        f"{kq['elbow_branch']})" + ("" if kq["reachable"] else f"; {kq['reason']}")
    )
    lines.append(f"Largest admissible v (left side of (21)): {report.v_bar:.4g} N")
    if report.local:
        loc = report.local
        lines.append(
            f"Local stability: spectral abscissa {loc.spectral_abscissa:.4g} 1/s, slowest mode "
            f"{loc.slowest_mode:.4g}, fastest {loc.fastest_mode:.4g}; largest stable RK4 step "
            f"{loc.max_stable_rk4_step:.4g} s (scenario step {loc.scenario_step:g} s)"
        )
    if report.suggestions:
        lines += ["", "What to change:"] + [f"  - {s}" for s in report.suggestions]
    lines += [
        "",
        "Verdict: "
        + (
            "all conditions hold"
            if report.passed
            else "some conditions fail (sufficient conditions are not necessary: see 'local')"
        ),
    ]
    return "\n".join(lines)
