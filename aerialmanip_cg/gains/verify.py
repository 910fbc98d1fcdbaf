"""verify_gains: the sufficient conditions from the scenario alone, then the evidence.

The evidence group is what the paper's theory does not give: "local" (the linearized closed
loop at hover is stable along the reference), "rk4" (the scenario's step is inside RK4's
stability region for every mode) and "run" (the scenario's run completes, from its own initial
state and from EXTRA_SEEDS more draws of its initial spread). A scenario passes only when both
groups do: sufficient conditions assume, for instance, that the arm stays in Q along the
trajectory, which the reference alone cannot promise.
"""

import math
from collections.abc import Callable
from dataclasses import replace

from aerialmanip_cg.gains.bounds import ELBOW_BRANCH, arm_poses, disturbances, reference_bounds
from aerialmanip_cg.gains.conditions import EVIDENCE, Condition, row, sufficient_conditions
from aerialmanip_cg.gains.report import Report
from aerialmanip_cg.gains.stability import LocalStability, local_stability
from aerialmanip_cg.gains.suggestions import suggestions
from aerialmanip_cg.scenario import Scenario
from aerialmanip_cg.simulation import simulate

# Initial states drawn besides the scenario's own for the "run" evidence (seeds 0 .. N-1).
EXTRA_SEEDS = 8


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


def local_rows(s: Scenario, local: LocalStability | None, reason: str) -> list[Condition]:
    if local is None:
        return [
            Condition("local", "spectral abscissa < 0", math.nan, 0.0, math.nan, False, reason, EVIDENCE),
            Condition(
                "rk4", "step < largest stable RK4 step", s.simulation.step, math.nan, math.nan, False, reason, EVIDENCE
            ),
        ]
    out = [
        row(
            "local",
            "spectral abscissa of the closed-loop Jacobian < 0",
            local.spectral_abscissa,
            0.0,
            note=f"{len(local.sample_times)} frozen reference points at hover",
            group=EVIDENCE,
        )
    ]
    if s.simulation.integrator == "rk4":
        out.append(
            row(
                "rk4",
                "the scenario's step < the largest stable RK4 step",
                s.simulation.step,
                local.max_stable_rk4_step,
                note=f"fastest mode {local.fastest_mode:.4g} 1/s",
                group=EVIDENCE,
            )
        )
    return out


def run_row(s: Scenario) -> Condition:
    """The scenario's own run and EXTRA_SEEDS more draws of its initial state all complete."""
    runs = simulate([s] + [replace(s, initial=replace(s.initial, seed=k)) for k in range(EXTRA_SEEDS)], workers=2)
    failed = [(k, r.status.reason) for k, r in enumerate(runs) if not r.status.ok]
    if failed:
        k, reason = failed[0]
        which = "the scenario's own run" if k == 0 else f"the run from initial seed {k - 1}"
        note = f"{len(failed)} of {len(runs)} runs stopped; {which}: {reason}"
    else:
        note = f"the scenario's run and {EXTRA_SEEDS} more initial states (seeds 0..{EXTRA_SEEDS - 1}) complete"
    if s.truth_plant:
        tables = [t for t, on in (("[plant.links]", s.links), ("[rotors]", s.rotors), ("[sensing]", s.sensing)) if on]
        note += f", on the truth plant ({', '.join(tables)})"
    return Condition(
        "run",
        "simulated runs complete (no guard fires)",
        float(len(failed)),
        0.0,
        -float(len(failed)),
        not failed,
        note,
        EVIDENCE,
    )


def verify_gains(
    scenario: Scenario, *, maps: bool = True, runs: bool = True, progress: Callable[[float], None] | None = None
) -> Report:
    """Every row for a scenario; maps adds the admissible-gain grids (progress follows them), runs
    the "run" evidence."""
    bounds, t, pos = reference_bounds(scenario)
    poses = arm_poses(scenario, t, pos)
    dist = disturbances(scenario)
    rows, v_bar = sufficient_conditions(scenario, bounds, poses, dist)
    local = local_stability(scenario, poses, pos)
    rows += local_rows(scenario, local, poses["reason"])
    if runs:
        rows.append(run_row(scenario))
    report = Report(
        scenario=scenario.name,
        derived_gains=derived_gains(scenario),
        bounds=bounds,
        disturbances={"d": dist.d, "d_e": dist.d_e, "d_omega": dist.d_omega},
        K_Q={
            "reference_max": poses["max_cond"],
            "limit": scenario.limits.K_Q,
            "reachable": poses["reachable"],
            "reason": poses["reason"],
            "elbow_branch": ELBOW_BRANCH,
        },
        v_bar=v_bar,
        conditions=rows,
        local=local,
        suggestions=suggestions(scenario, rows, bounds, poses, dist, local),
    )
    if maps and poses["reachable"]:
        from aerialmanip_cg.gains.maps import admissible_gains

        report.maps = admissible_gains(scenario, bounds, poses, pos, dist, progress)
        report.suggestions += report.maps["notes"]
    return report
