"""What to change when rows fail: the bound each failed row puts on the gain that moves it."""

from aerialmanip_cg.gains.bounds import Bound, Disturbances
from aerialmanip_cg.gains.conditions import SQRT3, Condition
from aerialmanip_cg.gains.feasibility import infeasibility
from aerialmanip_cg.gains.stability import LocalStability
from aerialmanip_cg.scenario import Scenario


def suggestions(
    s: Scenario,
    rows: list[Condition],
    bounds: dict[str, Bound],
    poses: dict,
    dist: Disturbances,
    local: LocalStability | None,
) -> list[str]:
    g, p, lim = s.gains, s.plant, s.limits
    failed = {r.id for r in rows if not r.passed}
    out = []
    if failed - {"local", "rk4", "run"}:
        reason = infeasibility(s, bounds, poses, dist)
        if reason:
            out.append(reason)
    if SQRT3 * g.lambda2_star * g.eps >= p.M * p.g:
        out.append(
            f"right half of (21) fails for every arm pose: sqrt(3) lambda2* eps = "
            f"{SQRT3 * g.lambda2_star * g.eps:.4g} N >= M g = {p.M * p.g:.4g} N, and v < M g; eps must be "
            f"below {p.M * p.g / (SQRT3 * g.lambda2_star):.4g} at the very least"
        )
    if {"21-left", "21-right", "16", "17"} & failed:
        arm_load0 = p.m * p.g + p.m * bounds["D2"].value
        room = p.M * p.g - SQRT3 * lim.K_Q * arm_load0
        if room > 0:
            eps_max = max(0.0, room - SQRT3 * lim.K_Q * g.eps_bar * g.lambda2_star) / (SQRT3 * g.lambda2_star)
            eps_bar_max = max(0.0, (p.M * p.g - SQRT3 * g.lambda2_star * g.eps) / (SQRT3 * lim.K_Q) - arm_load0)
            out.append(f"right half of (21): eps must be below {eps_max:.4g} (now {g.eps:g}) for this eps_bar")
            out.append(
                f"left half of (21): eps_bar must be below {eps_bar_max / g.lambda2_star:.4g} (now {g.eps_bar:g})"
            )
    slope = 4 * g.k1_star * g.lambda1_star
    if "9a" in failed:
        out.append(f"(9a): raise k2* above {4 * g.lambda2_star / g.lambda1_star:.4g} or lower lambda2*")
    if "9b" in failed:
        out.append(f"(9b): lambda2* must exceed {4 * p.m * (dist.d_e / g.eps_bar + slope):.4g}, or lower k1* lambda1*")
    if "d" in failed:
        out.append(
            f"d: lambda2* must exceed {4 * p.M * (dist.d / g.eps + slope):.4g} N for this eps and k1* lambda1* "
            f"(or raise eps, or lower k1* lambda1*); `aerialmanip-cg tune` searches all of them"
        )
    if {"9c", "9c-uav"} & failed:
        k2 = 144 * max(p.m, p.M) * g.k1_star
        out.append(f"(9c) for the arm and the UAV: raise k2* above {k2:.4g} (now {g.k2_star:g})")
    if "5" in failed:
        out.append(f"(5): the reference demands cond J = {rows[0].lhs:.4g}; raise K_Q or move the reference")
    if local is not None and not local.stable:
        out.append("local stability fails: Proposition 3 asks for k_D small and k_P large; see the attitude map")
    if local is not None and local.max_stable_rk4_step < s.simulation.step:
        out.append(
            f"the RK4 step {s.simulation.step:g} s exceeds the largest stable step {local.max_stable_rk4_step:.4g} s"
        )
    return out
