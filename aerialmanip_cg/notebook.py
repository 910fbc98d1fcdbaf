"""HTML views of a Result, a verify-gains Report and a CampaignResult, for Jupyter (_repr_html_)."""

import html
import math
from collections.abc import Iterable


def _table(rows: Iterable[tuple], head: tuple[str, ...] | None = None) -> str:
    def cell(v, tag="td"):
        text = f"{v:.5g}" if isinstance(v, float) and math.isfinite(v) else str(v)
        return f"<{tag}>{html.escape(text)}</{tag}>"

    out = ["<table>"]
    if head:
        out.append("<tr>" + "".join(cell(h, "th") for h in head) + "</tr>")
    out += ["<tr>" + "".join(cell(v) for v in row) + "</tr>" for row in rows]
    return "".join(out + ["</table>"])


def _mm(value: float) -> str:
    return f"{value * 1e3:.3f} mm" if math.isfinite(value) else "n/a"


def result_html(result) -> str:
    m = result.metrics
    rows = [
        ("status", result.status.reason),
        ("rows", f"{result.t.size} (t = {result.t[0]:g} .. {result.t[-1]:g} s)"),
        ("steps", f"{result.steps} {result.scenario.simulation.integrator}"),
        ("end-effector error after the transient", f"max {_mm(m['ee_error_max'])}, rms {_mm(m['ee_error_rms'])}"),
        ("UAV error after the transient", f"max {_mm(m['uav_error_max'])}, rms {_mm(m['uav_error_rms'])}"),
        ("guard margin", f"{m['guard_margin']:+.4g}"),
        ("wall time", f"{result.wall_time * 1e3:.1f} ms"),
    ]
    return f"<b>Result of '{html.escape(result.scenario.name)}'</b>" + _table(rows)


def report_html(report) -> str:
    from aerialmanip_cg.gains.report import LOCAL_TITLE, PAPER_TITLE, not_applicable

    parts = [f"<b>verify-gains '{html.escape(report.scenario)}'</b><p>{html.escape(report.verdict())}</p>"]
    head = ("id", "equation", "lhs", "rhs", "margin", "verdict")
    groups = [(LOCAL_TITLE, report.evidence)]
    if report.paper_conditions_apply:
        groups.insert(0, (PAPER_TITLE, report.sufficient))
    else:
        parts.append(f"<p>{html.escape(not_applicable(report.controller))}</p>")
    for title, group in groups:
        rows = [(c.id, c.equation, c.lhs, c.rhs, c.margin, "PASS" if c.passed else "FAIL") for c in group]
        parts.append(f"<p>{html.escape(title)}</p>" + _table(rows, head))
    return "".join(parts)


def campaign_html(result) -> str:
    s = result.summary
    low, high = s["failure_ci"]
    rows = [
        ("runs", s["runs"]),
        ("failures", f"{s['failures']} (p = {s['failure_probability']:.4f}, 95 % [{low:.4f}, {high:.4f}])"),
        ("core", "scalar" if result.lanes == 1 else f"{result.lanes}-lane {result.instruction_set}"),
    ]
    for status, why in s["why"].items():
        if status != "completed_but_failed_a_bound":
            rows.append((status, f"{why['runs']} runs, t_stop median {why['t_stop_median']:.4g} s"))
    p = s["percentiles"]["ee_error_max"]
    if p["p95"] is not None:
        rows.append(("ee_error_max", f"p50 {_mm(p['p50'])}, p95 {_mm(p['p95'])}, max {_mm(p['max'])}"))
    return "<b>Campaign</b>" + _table(rows)
