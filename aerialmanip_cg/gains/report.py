"""The verify-gains report: the rows in their two groups, the derived numbers, JSON and text."""

import json
import math
from dataclasses import asdict, dataclass, field

from aerialmanip_cg.gains.bounds import Bound
from aerialmanip_cg.gains.conditions import CONDITION, EVIDENCE, Condition
from aerialmanip_cg.gains.stability import LocalStability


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

    @property
    def passed(self) -> bool:
        """Every sufficient condition holds and the evidence agrees."""
        return all(c.passed for c in self.conditions)

    @property
    def sufficient(self) -> list[Condition]:
        return [c for c in self.conditions if c.group == CONDITION]

    @property
    def evidence(self) -> list[Condition]:
        return [c for c in self.conditions if c.group == EVIDENCE]

    def condition(self, cid: str) -> Condition:
        return next(c for c in self.conditions if c.id == cid)

    def to_dict(self) -> dict:
        local = None
        if self.local is not None:
            local = asdict(self.local)
            for key in ("slowest_mode", "fastest_mode"):
                local[key] = {"re": local[key].real, "im": local[key].imag}
            local = {k: _finite(v) if isinstance(v, float) else v for k, v in local.items()}
        return {
            "scenario": self.scenario,
            "passed": self.passed,
            "sufficient_conditions_hold": all(c.passed for c in self.sufficient),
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


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


def _table(rows: list[Condition]) -> list[str]:
    lines = []
    for c in rows:
        lines.append(
            f"{c.id:<9}{c.equation[:69]:<70}{c.lhs:>12.5g}{c.rhs:>12.5g}{c.margin:>12.4g}  "
            f"{'PASS' if c.passed else 'FAIL'}"
        )
        if c.note:
            lines.append(f"{'':<9}  {c.note}")
    return lines


def format_report(report: Report) -> str:
    lines = [f"Gain conditions for scenario '{report.scenario}'", ""]
    head = f"{'id':<9}{'equation':<70}{'lhs':>12}{'rhs':>12}{'margin':>12}  verdict"
    lines += ["Sufficient conditions (Propositions 1-2 and the bounds their proofs need)", head, "-" * len(head)]
    lines += _table(report.sufficient)
    lines += ["", "Evidence (beyond the paper: the linearized closed loop and simulated runs)", head, "-" * len(head)]
    lines += _table(report.evidence)
    lines += ["", "Derived gains (8), (20): " + ", ".join(f"{k} = {v:.4g}" for k, v in report.derived_gains.items())]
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
    sufficient = all(c.passed for c in report.sufficient)
    if report.passed:
        verdict = "all conditions hold, and the evidence agrees"
    elif sufficient:
        verdict = "the sufficient conditions hold but the evidence does not: " + ", ".join(
            c.id for c in report.evidence if not c.passed
        )
    else:
        verdict = "conditions fail: " + ", ".join(c.id for c in report.conditions if not c.passed)
    lines += ["", "Verdict: " + verdict]
    return "\n".join(lines)
