"""verify_gains: the paper's sufficient conditions, local stability, the certificate and the falsifier.

Three groups, each claiming what it can (docs/gain_conditions.md):
- the paper's sufficient conditions, computed from the scenario alone. They assume what no table
  can promise: q(t) in Q along the trajectory and |Gamma_eta + d| <= nu_M. Beside them, the
  unit-consistent (9b) and d, and sup |Gamma_eta + d| measured along the nominal run;
- local stability at the scenario's step ("local", "rk4"; with sampled control, the discrete
  zero-order-hold loop);
- the certificate (gains/certificate.py: P(fail) <= eps at confidence 1 - beta over the declared
  uncertainty) and the falsifier (gains/falsify.py: a search of that uncertainty for a failing run).

The verdict holds iff the certificate holds, the falsifier finds nothing and the loop is locally
stable at its step; strict also requires the paper's conditions, theory_only runs nothing and
judges the conditions and local stability alone. The paper's conditions are proven for its
controller only: for any other (derive/controllers/) they are not evaluated, and strict and
theory_only, which need them, are refused.
"""

import math
from collections.abc import Callable

import numpy as np

from aerialmanip_cg.core import call
from aerialmanip_cg.gains.bounds import arm_poses, disturbances, elbow_branch, reference_bounds
from aerialmanip_cg.gains.certificate import BETA, RISK, certify, sample_size
from aerialmanip_cg.gains.conditions import EVIDENCE, Condition, row, sufficient_conditions, unit_consistent
from aerialmanip_cg.gains.falsify import BUDGET, falsify
from aerialmanip_cg.gains.provenance import check_independent
from aerialmanip_cg.gains.report import PAPER_CONTROLLER, Report
from aerialmanip_cg.gains.stability import LocalStability, local_stability
from aerialmanip_cg.gains.suggestions import suggestions
from aerialmanip_cg.kinematics import arm
from aerialmanip_cg.plant import plant_vector
from aerialmanip_cg.scenario import Scenario, ScenarioError
from aerialmanip_cg.simulation import Result, Stop, simulate
from aerialmanip_cg.uncertainty import uncertainty_of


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
            note=local.reason or f"{len(local.sample_times)} frozen reference points at hover",
            group=EVIDENCE,
        )
    ]
    sampled = s.simulation.control == "sampled"
    if s.simulation.integrator == "rk4":
        out.append(
            row(
                "rk4",
                "step < largest stable step, control held (ZOH)" if sampled else "step < the largest stable RK4 step",
                s.simulation.step,
                local.max_stable_rk4_step,
                note="the discrete loop: RK4 with the control held over the step, spectral radius < 1"
                if sampled
                else f"fastest mode {local.fastest_mode:.4g} 1/s",
                group=EVIDENCE,
            )
        )
    return out


def _rotations(x: np.ndarray, s: Scenario) -> np.ndarray:
    """R(theta) of each row of x (n, 18), from the generated `drawing` function (the model's own
    rotation), as (n, 3, 3)."""
    n = x.shape[0]
    (_, R), _ = call("drawing", n, [np.ascontiguousarray(x), plant_vector(s.plant)], n_checked=1, arm=s.arm)
    return R.reshape(n, 3, 3).transpose(0, 2, 1)  # column-major to (row, column)


def gamma_eta_plus_d(result: Result) -> np.ndarray:
    """|Gamma_eta + d| along a run, Proposition 2:
    Gamma_eta = [R(theta) - R(theta_c)] [T_c e3 - J^-T(q) tau_q], with T_c = |v_c|."""
    s = result.scenario
    J = arm(result.x[:, 6:9], s.plant, s.arm).J
    force = -np.linalg.solve(np.transpose(J, (0, 2, 1)), result.u[:, 0:3, None])[..., 0]
    force[:, 2] += result.v_c_norm
    commanded = result.x.copy()
    commanded[:, 3:6] = result.theta_c
    dR = _rotations(result.x, s) - _rotations(commanded, s)
    return np.linalg.norm(np.einsum("nij,nj->ni", dR, force) + result.w[:, 0:3], axis=1)


def verify_gains(
    scenario: Scenario,
    *,
    maps: bool = True,
    runs: bool = True,
    strict: bool = False,
    risk: float = RISK,
    beta: float = BETA,
    seed: int = 0,
    budget: int = BUDGET,
    workers: int | None = None,
    lanes: int | None = None,
    progress: Callable[[float], None] | None = None,
    stop: Stop | None = None,
    first_failure: bool = False,
    estimate: str | None = None,
) -> Report:
    """Every group for a scenario (module docstring). maps adds the admissible-gain grids; runs
    False is --theory-only; progress is called with the fraction of the runs done. first_failure
    asks for the verdict alone: the certificate stops at its first failing run, and when one
    fails the falsifier is not run. estimate names a method of gains/risk.py: the report then also
    gives its estimate of P(fail), which does not change the verdict."""
    paper = scenario.controller == PAPER_CONTROLLER
    if not paper and (strict or not runs):
        option = "--strict" if strict else "--theory-only"
        raise ScenarioError(
            f"{option} needs the paper's sufficient conditions, which are proven for controller "
            f"'{PAPER_CONTROLLER}' only (the scenario's is '{scenario.controller}'): drop {option}"
        )
    if runs:
        uncertainty_of(scenario)  # a bad [uncertainty] or [requirements] fails before any work
        check_independent(scenario, seed)
    bounds, t, pos = reference_bounds(scenario)
    poses = arm_poses(scenario, t, pos)
    dist = disturbances(scenario)
    rows, v_bar = sufficient_conditions(scenario, bounds, poses, dist) if paper else ([], math.nan)
    nominal = simulate(scenario)
    sup_gamma = float(np.max(gamma_eta_plus_d(nominal))) if nominal.t.size else math.nan
    rows += unit_consistent(scenario, bounds, dist, sup_gamma) if paper else []
    local = local_stability(scenario, poses, pos)
    rows += local_rows(scenario, local, poses["reason"])
    report = Report(
        scenario=scenario.name,
        source=scenario.source if scenario.source and not scenario.source.startswith("<") else scenario.name,
        controller=scenario.controller,
        derived_gains=derived_gains(scenario) if paper else {},
        bounds=bounds,
        disturbances={"d": dist.d, "d_e": dist.d_e, "d_omega": dist.d_omega},
        K_Q={
            "reference_max": poses["max_cond"],
            "limit": scenario.limits.K_Q,
            "reachable": poses["reachable"],
            "reason": poses["reason"],
            "elbow_branch": elbow_branch(scenario),
        },
        v_bar=v_bar,
        conditions=rows,
        local=local,
        suggestions=suggestions(scenario, rows, bounds, poses, dist, local) if paper else [],
        sup_gamma_eta_d=sup_gamma,
        strict=strict,
        theory_only=not runs,
    )
    if runs:
        n = sample_size(risk, beta)
        shared = {"seed": seed, "workers": workers, "lanes": lanes, "stop": stop}
        on_runs = None if progress is None else lambda f: progress(f * n / (n + budget))
        report.certificate = certify(
            scenario, risk=risk, beta=beta, progress=on_runs, first_failure=first_failure, **shared
        )
        on_search = None if progress is None else lambda f: progress((n + f * budget) / (n + budget))
        if not (first_failure and not report.certificate.holds):
            report.falsification = falsify(scenario, budget=budget, progress=on_search, **shared)
        if estimate is not None:
            from aerialmanip_cg.gains.risk import estimate as estimate_risk

            report.estimate = estimate_risk(scenario, method=estimate, seed=seed, workers=workers, stop=stop)
    if maps and paper and poses["reachable"]:
        from aerialmanip_cg.gains.maps import admissible_gains

        report.maps = admissible_gains(scenario, bounds, poses, pos, dist, None)
        report.suggestions += report.maps["notes"]
    return report
