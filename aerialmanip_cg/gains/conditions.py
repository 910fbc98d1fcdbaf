"""The sufficient conditions of the paper's Propositions 1 and 2, and the bounds their arguments
need that the paper leaves unstated, as rows: lhs < rhs (or <=), margin = rhs - lhs.

Computed from the scenario alone (docs/gain_conditions.md derives each row):

- 5: the reference keeps the arm in Q (5): cond J <= K_Q along it.
- 9a, 9b, 9c: (9), the arm loop's nested saturation (Proposition 1), with nu_M = sup |d_e|.
- d, 9c-uav: (9b) and (9c) for the UAV position loop. Appendix B writes that loop, (B.2), as
  (A.2) with m -> M, the gains (8) -> (20) and d_e -> d: the same argument needs
  sup |d| / eps + 4 k1* lambda1* < lambda2* / (4 M) and 6 k1* / k2* < 1 / (24 M).
- 16, 17, 21-left, 21-right: (16), (17), both halves of (21), with v the largest value (21)
  allows and the joint-torque bound (10).
- vc-up: v_c has a positive vertical part, which (18) needs: each component of kappa_bar and
  kappa is at most eps_bar lambda2* and eps lambda2*, so
  v_c,z >= (M + m) g - m D2z* - (eps_bar + eps) lambda2*.
- thrust: (15) asks T = |v_c|, which the limit T_max must not clip:
  |v_c| <= (M + m) g + m D2* + sqrt(3) (eps_bar + eps) lambda2* <= T_max.
- tilt: the attitude reference stays inside the pitch guard: the angle of v_c from the vertical,
  at most atan((m D2xy* + sqrt(2) (eps_bar + eps) lambda2*) / v_c,z), is below max_pitch.
- 9b-units, d-units: (9b) and d as (A.2) and (B.2) give them once divided through by the mass, as
  9a and 9c are: nu_M / (m eps_bar) + 4 k1* lambda1* < lambda2* / (4 m), and the same with M, eps
  and nu_M = sup |d| (docs/paper_notes.md item 10). The printed (9b) compares N with m/s^2.
"""

import math
from dataclasses import dataclass

import numpy as np

from aerialmanip_cg.gains.bounds import Bound, Disturbances
from aerialmanip_cg.scenario import Scenario

SQRT3 = math.sqrt(3.0)
CONDITION, EVIDENCE = "condition", "evidence"


@dataclass(frozen=True)
class Condition:
    id: str
    equation: str
    lhs: float
    rhs: float
    margin: float  # positive when the condition holds
    passed: bool
    note: str = ""
    group: str = CONDITION  # CONDITION: a sufficient condition; EVIDENCE: local stability or a run

    @property
    def normalized_margin(self) -> float:
        """margin / max(|lhs|, |rhs|): in (-inf, 1], scale-free, positive when the row holds."""
        scale = max(abs(self.lhs), abs(self.rhs), 1e-12)
        return self.margin / scale if math.isfinite(self.margin) else -math.inf


def row(
    cid: str, equation: str, lhs: float, rhs: float, strict: bool = True, note: str = "", group: str = CONDITION
) -> Condition:
    margin = rhs - lhs
    passed = bool(margin > 0 if strict else margin >= 0)
    return Condition(cid, equation, float(lhs), float(rhs), float(margin), passed, note, group)


def joint_torque_bound(s: Scenario, bounds: dict[str, Bound], poses: dict) -> float:
    """(10): sup |tau_q| <= sqrt(3) sigma_max(J) (m g + m D2* + eps_bar lambda2*)."""
    p, g = s.plant, s.gains
    return SQRT3 * poses["sigma_max"] * (p.m * p.g + p.m * bounds["D2"].value + g.eps_bar * g.lambda2_star)


def sufficient_conditions(
    s: Scenario, bounds: dict[str, Bound], poses: dict, dist: Disturbances
) -> tuple[list[Condition], float]:
    """Every row, and the largest admissible v of (21) (its left side)."""
    p, g, lim = s.plant, s.gains, s.limits
    m, M, grav = p.m, p.M, p.g
    D2 = bounds["D2"].value
    arm_load = m * grav + m * D2 + g.eps_bar * g.lambda2_star  # the bracket of (10) and (21)
    v_bar = M * grav - SQRT3 * lim.K_Q * arm_load  # left side of (21): the largest admissible v
    both = (g.eps_bar + g.eps) * g.lambda2_star  # per-component bound of kappa_bar + kappa
    slope = 4 * g.k1_star * g.lambda1_star
    rows = [
        row(
            "5",
            "sigma_max(J)/sigma_min(J) <= K_Q along the reference",
            poses["max_cond"],
            lim.K_Q,
            strict=False,
            note=poses["reason"]
            or f"sampled along the reference at hover; worst pose q = {np.round(poses.get('q_worst', []), 4).tolist()}",
        ),
        row("9a", "lambda2*/k2* < lambda1*/4", g.lambda2_star / g.k2_star, g.lambda1_star / 4),
        row(
            "9b",
            "nu_M/eps_bar + 4 k1* lambda1* < lambda2*/(4 m)",
            dist.d_e / g.eps_bar + slope,
            g.lambda2_star / (4 * m),
            note=f"nu_M = sup|d_e| = {dist.d_e:.4g} N; "
            + _allows(g.eps_bar * (g.lambda2_star / (4 * m) - slope), "sup|d_e|"),
        ),
        row("9c", "6 k1*/k2* < 1/(24 m)", 6 * g.k1_star / g.k2_star, 1 / (24 * m)),
        row(
            "d",
            "sup|d|/eps + 4 k1* lambda1* < lambda2*/(4 M)",
            dist.d / g.eps + slope,
            g.lambda2_star / (4 * M),
            note=f"(9b) for the UAV loop (B.2); sup|d| = {dist.d:.4g} N; "
            + _allows(g.eps * (g.lambda2_star / (4 * M) - slope), "sup|d|"),
        ),
        row("9c-uav", "6 k1*/k2* < 1/(24 M)", 6 * g.k1_star / g.k2_star, 1 / (24 * M), note="(9c) for the UAV loop"),
    ]
    tau_bound = joint_torque_bound(s, bounds, poses) if poses["reachable"] else math.inf
    v_ff_floor = M * grav - tau_bound / poses["sigma_min"] if poses["reachable"] else -math.inf
    rows += [
        row(
            "16",
            "0 < M g - |tau_q|/sigma_min(J) (v of (16); poses of the reference)",
            0.0,
            v_ff_floor,
            note=f"|tau_q| <= {tau_bound:.4g} N m by (10)",
        ),
        row(
            "17",
            "v_c_min < v - sqrt(3) lambda2* eps",
            lim.v_c_min,
            v_bar - SQRT3 * g.lambda2_star * g.eps,
            note="rhs: the lower bound on |v_c| left by v and |kappa| <= sqrt(3) lambda2* eps",
        ),
        row(
            "21-left",
            "0 < M g - sqrt(3) K_Q (m g + m D2* + eps_bar lambda2*) = v",
            0.0,
            v_bar,
            note=f"rhs: {M * grav:.4g} - {SQRT3 * lim.K_Q:.4g} x {arm_load:.4g} N",
        ),
        row(
            "21-right",
            "sqrt(3) lambda2* eps < v",
            SQRT3 * g.lambda2_star * g.eps,
            v_bar,
            note=f"M g = {M * grav:.4g} N bounds v from above",
        ),
    ]
    v_z = (M + m) * grav - m * bounds["D2z"].value - both
    rows.append(
        row(
            "vc-up",
            "0 < (M + m) g - m D2z* - (eps_bar + eps) lambda2*",
            0.0,
            v_z,
            note="the vertical part of v_c: (18) needs it positive",
        )
    )
    v_max = (M + m) * grav + m * D2 + SQRT3 * both
    rows.append(
        row(
            "thrust",
            "(M + m) g + m D2* + sqrt(3) (eps_bar + eps) lambda2* <= T_max",
            v_max,
            lim.T_max,
            strict=False,
            note="(15) needs T = |v_c| unclipped",
        )
    )
    horizontal = m * bounds["D2xy"].value + math.sqrt(2.0) * both
    tilt = math.atan2(horizontal, v_z) if v_z > 0 else math.pi
    rows.append(
        row(
            "tilt",
            "atan((m D2xy* + sqrt(2) (eps_bar + eps) lambda2*) / v_c,z) < max_pitch",
            tilt,
            lim.max_pitch,
            note="the attitude reference stays inside the pitch guard (tracking error left to 'local')",
        )
    )
    return rows, v_bar


def _allows(bound: float, what: str) -> str:
    """The disturbance a row allows, or that none does (the gains alone break it)."""
    if bound > 0:
        return f"holds for {what} < {bound:.4g} N"
    return f"no {what} satisfies the row: it fails with no disturbance at all (the gains alone break it)"


def unit_consistent(s: Scenario, bounds: dict[str, Bound], dist: Disturbances, sup_gamma_d: float) -> list[Condition]:
    """9b-units and d-units (module docstring); sup_gamma_d is sup |Gamma_eta + d| along the
    nominal run, printed beside the nu_M that d-units allows (Proposition 2 needs it below)."""
    p, g = s.plant, s.gains
    slope = 4 * g.k1_star * g.lambda1_star
    allowed_e = p.m * g.eps_bar * (g.lambda2_star / (4 * p.m) - slope)
    allowed = p.M * g.eps * (g.lambda2_star / (4 * p.M) - slope)

    return [
        row(
            "9b-units",
            "nu_M/(m eps_bar) + 4 k1* lambda1* < lambda2*/(4 m)",
            dist.d_e / (p.m * g.eps_bar) + slope,
            g.lambda2_star / (4 * p.m),
            note=f"(9b) in m/s^2; nu_M = sup|d_e| = {dist.d_e:.4g} N; {_allows(allowed_e, 'sup|d_e|')}",
        ),
        row(
            "d-units",
            "nu_M/(M eps) + 4 k1* lambda1* < lambda2*/(4 M)",
            dist.d / (p.M * g.eps) + slope,
            g.lambda2_star / (4 * p.M),
            note=f"d in m/s^2; nu_M = sup|d| = {dist.d:.4g} N; along the nominal run sup|Gamma_eta + d| = "
            f"{sup_gamma_d:.4g} N; {_allows(allowed, 'nu_M')}",
        ),
    ]
