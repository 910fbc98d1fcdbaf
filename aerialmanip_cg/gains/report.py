"""The verify-gains report: the rows in their two groups, the derived numbers, JSON and text."""

import json
import math
import shlex
from dataclasses import asdict, dataclass, field

from aerialmanip_cg.gains.bounds import Bound
from aerialmanip_cg.gains.certificate import Certificate
from aerialmanip_cg.gains.conditions import CONDITION, EVIDENCE, Condition
from aerialmanip_cg.gains.falsify import Falsification
from aerialmanip_cg.gains.risk import Estimate
from aerialmanip_cg.gains.stability import LocalStability

PAPER_TITLE = (
    "The paper's sufficient conditions (Propositions 1-2 and the bounds their proofs need); they assume "
    "q(t) in Q along the trajectory and |Gamma_eta + d| <= nu_M"
)
# The controller the paper's conditions are proven for (derive/controllers/paper.py).
PAPER_CONTROLLER = "paper"
LOCAL_TITLE = "Local stability at the scenario's step (the linearized loop; with sampled control, the discrete one)"


@dataclass
class Report:
    scenario: str
    derived_gains: dict[str, float]
    bounds: dict[str, Bound]
    disturbances: dict[str, float]
    K_Q: dict
    v_bar: float  # the largest admissible v of (16)-(21)
    conditions: list[Condition]  # both groups: the sufficient conditions, then the evidence
    local: LocalStability | None
    suggestions: list[str] = field(default_factory=list)
    maps: dict | None = None
    sup_gamma_eta_d: float = math.nan  # sup |Gamma_eta + d| along the nominal run (N)
    strict: bool = False  # the verdict also requires the paper's conditions
    theory_only: bool = False  # no runs: the verdict is the conditions' and local stability's
    certificate: Certificate | None = None
    falsification: Falsification | None = None
    estimate: Estimate | None = None  # of P(fail), when asked for (gains/risk.py); not part of the verdict
    controller: str = PAPER_CONTROLLER  # the paper's conditions are proven for its controller only
    source: str = ""  # the scenario as the command line took it (a file or a shipped name), for replays

    @property
    def paper_conditions_apply(self) -> bool:
        return self.controller == PAPER_CONTROLLER

    @property
    def conditions_hold(self) -> bool:
        return self.paper_conditions_apply and all(c.passed for c in self.sufficient)

    @property
    def locally_stable(self) -> bool:
        return bool(self.evidence) and all(c.passed for c in self.evidence)

    @property
    def passed(self) -> bool:
        """The verdict (gains/verify.py): with runs, the certificate holds, the falsifier finds
        nothing and the loop is locally stable at its step (and, strict, the conditions hold);
        theory only, the conditions hold and the loop is locally stable."""
        if self.theory_only:
            return self.conditions_hold and self.locally_stable
        runs_ok = self.certificate is not None and self.certificate.holds
        runs_ok = runs_ok and self.falsification is not None and not self.falsification.found
        return runs_ok and self.locally_stable and (self.conditions_hold or not self.strict)

    def verdict(self) -> str:
        """One line that says what is claimed."""
        held = sum(c.passed for c in self.sufficient)
        paper = f"the paper's sufficient conditions: {held} of {len(self.sufficient)} hold"
        if not self.paper_conditions_apply:
            paper = f"the paper's sufficient conditions: not applicable to controller '{self.controller}'"
        local = "locally stable at its step" if self.locally_stable else "NOT locally stable at its step"
        if self.local is not None and self.local.reason:
            local += f" ({self.local.reason})"
        if self.theory_only:
            return f"{'PASS' if self.passed else 'FAIL'} (theory only, no runs): {paper}; {local}"
        parts = [self.certificate.claim(), _falsifier_claim(self.falsification), paper, local]
        estimate = [f"estimate (not part of the verdict): {self.estimate.claim()}"] if self.estimate else []
        return f"{'PASS' if self.passed else 'FAIL'}: " + "; ".join(parts + estimate)

    @property
    def sufficient(self) -> list[Condition]:
        return [c for c in self.conditions if c.group == CONDITION]

    @property
    def evidence(self) -> list[Condition]:
        return [c for c in self.conditions if c.group == EVIDENCE]

    def _repr_html_(self) -> str:
        from aerialmanip_cg.notebook import report_html

        return report_html(self)

    def condition(self, cid: str) -> Condition:
        return next(c for c in self.conditions if c.id == cid)

    def to_dict(self) -> dict:
        local = None
        if self.local is not None:
            local = asdict(self.local)
            for key in ("slowest_mode", "fastest_mode"):
                local[key] = {"re": _finite(local[key].real), "im": _finite(local[key].imag)}
            local = {k: _finite(v) if isinstance(v, float) else v for k, v in local.items()}
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "paper_conditions_apply": self.paper_conditions_apply,
            "passed": self.passed,
            "verdict": self.verdict(),
            "strict": self.strict,
            "theory_only": self.theory_only,
            "sufficient_conditions_hold": self.conditions_hold,
            "locally_stable": self.locally_stable,
            "sup_gamma_eta_plus_d": _finite(self.sup_gamma_eta_d),
            "certificate": _certificate(self.certificate),
            "falsifier": _falsifier(self.falsification),
            "estimate": self.estimate.to_dict() if self.estimate is not None else None,
            "conditions": [
                {
                    "id": c.id,
                    "group": c.group,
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
            "bounds": {
                k: {kk: _finite(vv) if isinstance(vv, float) else vv for kk, vv in asdict(v).items()}
                for k, v in self.bounds.items()
            },
            "disturbances": self.disturbances,
            "K_Q": {k: _finite(v) if isinstance(v, float) else v for k, v in self.K_Q.items()},
            "v_bar": _finite(self.v_bar),
            "local_stability": local,
            "suggestions": self.suggestions,
            "admissible": self.maps and {k: v for k, v in self.maps.items() if k in ("best_eps", "best_attitude")},
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)


def _falsifier_claim(f: Falsification | None) -> str:
    return f.claim() if f is not None else "falsifier: not run (the certificate failed; --first-failure)"


def _certificate(c: Certificate | None) -> dict | None:
    if c is None:
        return None
    return {
        "holds": c.holds,
        "claim": c.claim(),
        "runs": c.runs,
        "flown": c.flown,
        "stopped_at_first_failure": c.stopped,
        "failures": c.failures,
        "risk": c.risk,
        "beta": c.beta,
        "seed": c.seed,
        "upper_bound": c.upper,
        "worst_margin": _finite(c.worst_margin),
        "failed": [
            {"run": f.run, "status": f.status, "t_stop": f.t_stop, "margin": _finite(f.margin), "values": f.values}
            for f in c.failed
        ],
    }


def _falsifier(f: Falsification | None) -> dict | None:
    if f is None:
        return None
    return {
        "found": f.found,
        "claim": f.claim(),
        "runs": f.runs,
        "budget": f.budget,
        "worst_margin": _finite(f.worst_margin),
        "worst_nearest": f.worst.nearest if f.worst is not None else None,
        "generations": f.generations,
        "restarts": f.restarts,
        "counterexamples": [
            {
                "margin": _finite(c.margin),
                "nearest": c.nearest,
                "status": c.status,
                "t_stop": c.t_stop,
                "values": c.values,
            }
            for c in f.counterexamples
        ],
    }


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


# The equation column fits the longest equation: none is cut.
_ID, _EQUATION = (
    10,
    2
    + max(
        len(e)
        for e in (
            "atan((m D2xy* + sqrt(2) (eps_bar + eps) lambda2*) / v_c,z) < max_pitch",
            "(M + m) g + m D2* + sqrt(3) (eps_bar + eps) lambda2* <= T_max",
        )
    ),
)


def _table(rows: list[Condition]) -> list[str]:
    lines = []
    width = max([_EQUATION] + [len(c.equation) + 2 for c in rows])
    for c in rows:
        lines.append(
            f"{c.id:<{_ID}}{c.equation:<{width}}{c.lhs:>12.5g}{c.rhs:>12.5g}{c.margin:>12.4g}  "
            f"{'PASS' if c.passed else 'FAIL'}"
        )
        if c.note:
            lines.append(f"{'':<{_ID}}  {c.note}")
    return lines


def not_applicable(controller: str) -> str:
    """What verify-gains says of the paper's conditions under another controller."""
    return (
        f"The paper's sufficient conditions (9), (21) are proven for controller '{PAPER_CONTROLLER}' only: "
        f"not evaluated for controller '{controller}', which the certificate, the falsifier and local "
        "stability judge"
    )


def format_report(report: Report) -> str:
    lines = [f"Gain conditions for scenario '{report.scenario}'", ""]
    width = max([_EQUATION] + [len(c.equation) + 2 for c in report.conditions])
    head = f"{'id':<{_ID}}{'equation':<{width}}{'lhs':>12}{'rhs':>12}{'margin':>12}  verdict"
    if report.paper_conditions_apply:
        lines += [PAPER_TITLE, head, "-" * len(head)]
        lines += _table(report.sufficient)
        lines.append("")
    else:
        lines += [not_applicable(report.controller), ""]
    lines += [LOCAL_TITLE, head, "-" * len(head)]
    lines += _table(report.evidence)
    lines += [""] + _runs_lines(report)
    if report.derived_gains:
        lines += [
            "",
            "Derived gains (8), (20): " + ", ".join(f"{k} = {v:.4g}" for k, v in report.derived_gains.items()),
        ]
    lines.append(
        "Reference bounds (Assumption 3.1): "
        + ", ".join(f"{k}* = {b.value:.4g} ({b.method}; sampled {b.sampled:.4g})" for k, b in report.bounds.items())
    )
    lines.append(
        "Disturbance bounds (exact): " + ", ".join(f"sup|{k}| = {v:.4g}" for k, v in report.disturbances.items())
    )
    kq = report.K_Q
    lines.append(
        f"K_Q: the reference demands {kq['reference_max']:.4g} (limit {kq['limit']:g}; elbow branch "
        f"{kq['elbow_branch']})" + ("" if kq["reachable"] else f"; {kq['reason']}")
    )
    if report.paper_conditions_apply:
        lines.append(f"Largest admissible v (left side of (21)): {report.v_bar:.4g} N")
    if report.local and report.local.reason:
        lines.append(f"Local stability: none: {report.local.reason}")
    elif report.local:
        loc = report.local
        lines.append(
            f"Local stability: spectral abscissa {loc.spectral_abscissa:.4g} 1/s, slowest mode "
            f"{loc.slowest_mode:.4g}, fastest {loc.fastest_mode:.4g}; largest stable RK4 step "
            f"{loc.max_stable_rk4_step:.4g} s (scenario step {loc.scenario_step:g} s)"
        )
    if report.suggestions:
        lines += ["", "What to change:"] + [f"  - {s}" for s in report.suggestions]
    lines += ["", "Verdict: " + report.verdict()]
    return "\n".join(lines)


def _runs_lines(report: Report) -> list[str]:
    """The certificate and the falsifier: what they ran and what failed, with how to replay it."""
    c, f = report.certificate, report.falsification
    if c is None:
        return ["Runs: none (--theory-only): nothing is claimed about simulated runs"]
    lines = [
        f"Certificate (over the declared uncertainty, seed {c.seed}): {c.claim()}",
        f"  {c.flown:,} runs on {'the scalar core' if c.lanes == 1 else f'the {c.lanes}-lane core'} in "
        f"{c.wall_time:.2f} s; smallest margin {c.worst_margin:+.3g}",
    ]
    for fail in c.failed[:5]:
        lines.append(
            f"  run {fail.run}: {fail.status} at t = {fail.t_stop:.4g} s (margin {fail.margin:+.3g}); replay: "
            f"aerialmanip-cg simulate {shlex.quote(report.source or report.scenario)} --draw {fail.run} --seed {c.seed}"
        )
    if len(c.failed) > 5:
        lines.append(f"  ... and {len(c.failed) - 5} more")
    if f is None:
        lines.append(_falsifier_claim(f))
    else:
        lines.append(f"Falsifier (CMA-ES over the uncertainty box, budget {f.budget:,} runs): {f.claim()}")
        for ex in f.counterexamples:
            lines.append(f"  counterexample: {ex.note}; " + ", ".join(f"{k} = {v:.5g}" for k, v in ex.values.items()))
    if report.estimate is not None:
        lines.append(f"Estimate (aerialmanip-cg risk, not part of the verdict): {report.estimate.claim()}")
    return lines
