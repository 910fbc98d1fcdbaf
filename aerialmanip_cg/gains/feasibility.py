"""Whether any gains can pass, for a plant, a reference, a wind and limits: the necessary
condition that (21), (17), (9b) and d leave between them, and the change that makes room.

(21) with (17): sqrt(3) lambda2* (eps + K_Q eps_bar) < M g - sqrt(3) K_Q m (g + D2*) - v_c_min.
d gives lambda2* eps > 4 M sup|d|, and (9b) lambda2* eps_bar > 4 m sup|d_e|, whatever the other
gains (4 k1* lambda1* > 0). So gains exist only if
    4 sqrt(3) (M sup|d| + K_Q m sup|d_e|) < M g - sqrt(3) K_Q m (g + D2*) - v_c_min,
and row 5 (the reference's cond J against K_Q) does not depend on the gains at all. As
k1* lambda1* -> 0 and k2* grows, the other rows can always be met, so this is also where the
search for gains has room.

With the paper's ordering eps_bar > eps (Section 4), lambda2* eps_bar > lambda2* eps > 4 M sup|d| as
well, so the need becomes 4 sqrt(3) (M sup|d| + K_Q max(M sup|d|, m sup|d_e|)).
"""

import math

from aerialmanip_cg.gains.bounds import Bound, Disturbances
from aerialmanip_cg.scenario import Scenario

SQRT3 = math.sqrt(3.0)


def room(
    s: Scenario, bounds: dict[str, Bound], dist: Disturbances, paper_ordering: bool = False
) -> tuple[float, float]:
    """(available, needed): gains can exist only if needed < available."""
    p, lim = s.plant, s.limits
    available = p.M * p.g - SQRT3 * lim.K_Q * p.m * (p.g + bounds["D2"].value) - lim.v_c_min
    arm = max(p.M * dist.d, p.m * dist.d_e) if paper_ordering else p.m * dist.d_e
    needed = 4 * SQRT3 * (p.M * dist.d + lim.K_Q * arm)
    return available, needed


def infeasibility(
    s: Scenario, bounds: dict[str, Bound], poses: dict, dist: Disturbances, paper_ordering: bool = False
) -> str | None:
    """Why no gains can pass, with the plant, wind or limit change that would make room; None if
    gains may exist."""
    p, lim = s.plant, s.limits
    if not poses["reachable"]:
        return f"row 5: {poses['reason']}: move the reference or lengthen the links"
    if poses["max_cond"] > lim.K_Q:
        return (
            f"row 5 does not depend on the gains: the reference demands cond J = {poses['max_cond']:.4g} > "
            f"K_Q = {lim.K_Q:g}; raise K_Q to at least {poses['max_cond']:.4g} or move the reference"
        )
    available, needed = room(s, bounds, dist, paper_ordering)
    if needed < available:
        return None
    if paper_ordering and room(s, bounds, dist)[1] < available:
        return (
            "no gains with eps_bar > eps can pass (21), (17) and d together: they need 4 sqrt(3) (M sup|d| + "
            f"K_Q max(M sup|d|, m sup|d_e|)) = {needed:.4g} N to be below {available:.4g} N; without the ordering "
            "there is room"
        )
    D2 = bounds["D2"].value
    k_q = (p.M * p.g - lim.v_c_min - 4 * SQRT3 * p.M * dist.d) / (SQRT3 * p.m * (p.g + D2 + 4 * dist.d_e))
    d_max = (available - 4 * SQRT3 * lim.K_Q * p.m * dist.d_e) / (4 * SQRT3 * p.M)
    m_max = (p.M * p.g - lim.v_c_min - 4 * SQRT3 * p.M * dist.d) / (SQRT3 * lim.K_Q * (p.g + D2 + 4 * dist.d_e))
    changes = []
    if k_q >= poses["max_cond"]:
        changes.append(f"K_Q below {k_q:.4g} (the reference needs {poses['max_cond']:.4g})")
    if d_max > 0:
        changes.append(f"sup|d| (the wind on the UAV) below {d_max:.4g} N (now {dist.d:.4g} N)")
    if m_max > 0:
        changes.append(f"the end-effector mass m below {m_max:.4g} kg (now {p.m:g} kg)")
    return (
        "no gains can pass (21), (17), (9b) and d together: they need 4 sqrt(3) (M sup|d| + K_Q m sup|d_e|) = "
        f"{needed:.4g} N to be below M g - sqrt(3) K_Q m (g + D2*) - v_c_min = {available:.4g} N; "
        + ("make room with " + ", or ".join(changes) if changes else "no single change of K_Q, d or m is enough")
    )
