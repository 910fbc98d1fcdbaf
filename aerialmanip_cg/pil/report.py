"""What a processor-in-the-loop run found: the cost of each step on the target, and how the flight on
the target compares with the same flight with the unit on the host and with the model (`simulate`,
control = "sampled", the double-precision law of the compiled core)."""

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aerialmanip_cg.core import LAYOUTS
from aerialmanip_cg.pil.emulator import StepCost, Trace
from aerialmanip_cg.pil.image import Image, kind_of, source_lines
from aerialmanip_cg.pil.loop import Flight
from aerialmanip_cg.simulation import STATUS_NAMES
from aerialmanip_cg.uncertainty import violated


@dataclass(frozen=True)
class Report:
    """The report as one JSON-ready dict (pil --json) and the arrays results.npz adds."""

    summary: dict
    arrays: dict[str, np.ndarray]


def _stats(values: np.ndarray) -> dict:
    return {"min": int(values.min()), "median": float(np.median(values)), "max": int(values.max())}


def longest_and_typical(costs: list[StepCost]) -> tuple[int, int]:
    """The step of most instructions (the first such) and a step of median count (the first nearest)."""
    counts = np.array([c.instructions for c in costs])
    return int(np.argmax(counts)), int(np.argmin(np.abs(counts - np.median(counts))))


def _routines(trace: Trace) -> dict:
    """A traced step's cost by routine the unit called, its runtime calls included."""
    ordered = sorted(trace.routines.items(), key=lambda kv: -kv[1][0])
    return {name: {"instructions": n, "calls": calls, "per_call": n / calls if calls else None} for name, (n, calls)
            in ordered}  # fmt: skip


def _unit_lines(longest: Trace, usual: Trace, lines: dict[int, int], source: Path) -> str:
    """The unit's own lines the longest step ran more often than the usual one, most instructions first."""
    extra: Counter = Counter()
    for address, n in longest.unit_instructions.items():
        if n > usual.unit_instructions.get(address, 0) and address in lines:
            extra[lines[address]] += n - usual.unit_instructions.get(address, 0)
    if not extra:
        return ""
    text = source.read_text().splitlines()
    shown = [f"{source.name}:{line} ({text[line - 1].strip()[:60]}) +{n}" for line, n in extra.most_common(3)]
    return "; in the unit's own code: " + ", ".join(shown)


def _why(steps: tuple[int, int], traces: tuple[Trace, Trace], flight: Flight, lines: dict[int, int], source: Path):
    """Where the longest step spent what a typical one did not: the routines the unit called that ran
    longer (each with the runtime calls it made), the unit's own lines that ran more (a guard's, a
    saturation's branch), and the unit's return code where it failed."""
    (k_max, typical), (longest, usual) = steps, traces
    codes, t = flight.codes, flight.result.t
    total = sum(n for n, _ in longest.routines.values()) - sum(n for n, _ in usual.routines.values())
    extra = sorted(((n - usual.routines.get(f, (0, 0))[0], f) for f, (n, _) in longest.routines.items()), reverse=True)
    parts = [f"{f} {d:+,}" for d, f in extra[:3] if d > 0]
    text = (
        f"step {k_max} (t = {t[k_max]:.4f} s): {total:+,} instructions beside step {typical}, a step of median "
        f"count; by the routine the unit called: {', '.join(parts) if parts else 'none longer'}"
    )
    text += _unit_lines(longest, usual, lines, source)
    if codes[k_max] != 0:
        code = int(codes[k_max])
        text += f"; the unit returned {code}, {flight.error_names[code]} (its error path)"
    return text


def _difference(a: Flight, b: Flight) -> dict:
    """The largest absolute difference of the two runs over their common steps, per state and input.
    u is compared where both units returned OK: at an error, a unit's u is its safe output."""
    n = min(len(a.result.t), len(b.result.t))
    ok = (a.codes[:n] == 0) & (b.codes[:n] == 0)
    dx = np.abs(a.result.x[:n] - b.result.x[:n]).max(axis=0)
    du = np.abs(a.result.u[:n][ok] - b.result.u[:n][ok]).max(axis=0, initial=0.0)
    return {
        "x": float(dx.max()),
        "u": float(du.max()),
        "by_state": dict(zip(LAYOUTS["state"], map(float, dx), strict=True)),
        "by_input": dict(zip(LAYOUTS["input"], map(float, du), strict=True)),
        "steps_compared": n,
        "steps_with_a_unit_error": int(n - ok.sum()),
    }


def _verdict(flight: Flight, required: dict[str, float]) -> dict:
    r = flight.result
    judged = bool(required) and r.t[-1] >= r.scenario.simulation.transient
    return {
        "status": STATUS_NAMES[r.status.code],
        "reason": r.status.reason,
        "t_end": r.status.t,
        "completed": r.status.ok,
        "requirements": violated(r.metrics, required) if judged else None,
    }


def _same(a: dict, b: dict) -> bool:
    """The same status (completed, or stopped by the same guard, at whatever step) and the same
    requirement verdict (each met, or each failed)."""
    return (
        a["status"] == b["status"]
        and (a["requirements"] is None) == (b["requirements"] is None)
        and (a["requirements"] is None or bool(a["requirements"]) == bool(b["requirements"]))
    )


def report(
    target: Flight,
    host: Flight,
    model: Flight,
    costs: list[StepCost],
    image: Image,
    steps: tuple[int, int],
    traces: tuple[Trace, Trace],
    source: Path,
    stack_static: int | None,
    clock_mhz: float,
    budget: float,
    required: dict[str, float],
) -> Report:
    """The summary of pil --json (docs/pil.md) and the per-step arrays of results.npz."""
    counts = np.array([c.instructions for c in costs])
    lower = np.array([c.cycles_lower for c in costs])
    upper = np.array([c.cycles_upper for c in costs])
    k_max = steps[0]
    t = target.result.t
    names = sorted({f for c in costs for f in c.by_function})
    per_function = {f: np.array([c.by_function.get(f, 0) for c in costs]) for f in names}
    by_function = {f: float(v.mean()) for f, v in sorted(per_function.items(), key=lambda kv: -kv[1].mean())}
    kinds = {}
    for f, v in by_function.items():
        kind = kind_of(f, image.unit_functions)
        kinds[kind] = kinds.get(kind, 0.0) + v
    worst = int(upper.max())
    verdicts = {name: _verdict(f, required) for name, f in (("target", target), ("host", host), ("model", model))}
    summary = {
        "scenario": target.result.scenario.name,
        "cpu": "cortex-m4f",
        "steps": len(counts),
        "instructions_per_step": {
            **_stats(counts),
            "max_step": k_max,
            "max_t": float(t[k_max]),
            "why": _why(steps, traces, target, source_lines(image.elf, source), source),
        },  # fmt: skip
        "by_function": by_function,
        "by_kind": kinds,
        "by_routine": _routines(traces[1]),
        "stack_bytes": int(max(c.stack_bytes for c in costs)),
        "stack_static_bytes": stack_static,
        "image_bytes": {"text": image.text_bytes, "data": image.data_bytes, "bss": image.bss_bytes},
        "build": {
            "toolchain": image.toolchain,
            "compiler": image.compiler,
            "flags": list(image.flags),
            "libm": image.libm,
        },  # fmt: skip
        "cycles_per_step": {"lower": _stats(lower), "upper": _stats(upper)},
        "clock_mhz": clock_mhz,
        "step_us": {"lower": float(lower.max() / clock_mhz), "upper": float(worst / clock_mhz)},
        "budget": budget,
        "max_rate_hz": float(budget * clock_mhz * 1e6 / worst),
        "control_rate_hz": 1.0 / target.result.scenario.simulation.step,
        "difference": _difference(target, host),
        "model_difference": _difference(target, model),
        "verdict": verdicts,
        "same_verdict": _same(verdicts["target"], verdicts["host"]),
        "same_verdict_as_model": _same(verdicts["target"], verdicts["model"]),
        "metrics": {"target": target.result.metrics, "host": host.result.metrics, "model": model.result.metrics},
    }
    arrays = {"instructions": counts, "cycles_lower": lower, "cycles_upper": upper,
              "unit_code": target.codes, "stack_bytes": np.array([c.stack_bytes for c in costs])}  # fmt: skip
    return Report(summary, arrays)


def text(summary: dict) -> str:
    """The report as pil prints it."""
    s = summary
    ins, cyc, d, md = s["instructions_per_step"], s["cycles_per_step"], s["difference"], s["model_difference"]
    b = s["build"]
    top = list(s["by_function"].items())[:6]
    lines = [
        f"pil {s['scenario']}: {s['steps']} steps on an emulated Cortex-M4F, {s['verdict']['target']['reason']}",
        f"  image: {b['compiler']} ({b['toolchain']}), libm {b['libm']}: .text {s['image_bytes']['text']:,} B, "
        f".data {s['image_bytes']['data']:,} B, .bss {s['image_bytes']['bss']:,} B",
        f"    flags: {' '.join(b['flags'])}",
        f"  instructions per step: min {ins['min']:,}, median {ins['median']:,.0f}, max {ins['max']:,}",
        f"    longest: {ins['why']}",
        "    by kind: " + ", ".join(f"{k} {v:,.0f}" for k, v in sorted(s["by_kind"].items(), key=lambda kv: -kv[1])),
        "    by function: " + ", ".join(f"{f} {v:,.0f}" for f, v in top),
        f"  cycles per step (TRM timings, zero wait states): {cyc['lower']['median']:,.0f} to "
        f"{cyc['upper']['median']:,.0f} (median), at most {cyc['upper']['max']:,}",
        f"    at {s['clock_mhz']:g} MHz a step takes {s['step_us']['lower']:.1f} to {s['step_us']['upper']:.1f} us;"
        f" with the step in {s['budget']:.0%} of the period the rate can reach {s['max_rate_hz']:,.0f} Hz"
        f" (the scenario runs {s['control_rate_hz']:g} Hz)",
        f"  stack: {s['stack_bytes']} B measured, static bound "
        + (f"{s['stack_static_bytes']} B" if s["stack_static_bytes"] is not None else "none (an indirect call)"),
        f"  target vs host (the same unit, host cc): largest |dx| {d['x']:.3g}, |du| {d['u']:.3g}; "
        f"same verdict: {'yes' if s['same_verdict'] else 'NO'}",
        f"  target vs model (simulate, control = sampled): largest |dx| {md['x']:.3g}, |du| {md['u']:.3g}; "
        f"same verdict: {'yes' if s['same_verdict_as_model'] else 'NO'}",
    ]
    for name in ("target", "host", "model"):
        req = s["verdict"][name]["requirements"]
        if req:
            lines.append(f"  {name}: FAILED [requirements]: {'; '.join(req)}")
    return "\n".join(lines)


def figure(t: np.ndarray, counts: np.ndarray, upper: np.ndarray, clock_mhz: float, title: str, out: Path) -> Path:
    """Instructions per step over the flight, and the step's time at the clock (upper bound)."""
    from matplotlib.figure import Figure

    from aerialmanip_cg.files import save_figure

    fig = Figure(figsize=(8, 4.5))
    ax = fig.add_subplot(2, 1, 1)
    ax.plot(t[: len(counts)], counts, lw=0.8)
    ax.set_ylabel("instructions / step")
    ax.set_title(title)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    ax2.plot(t[: len(upper)], upper / clock_mhz, lw=0.8, color="tab:red")
    ax2.set_ylabel(f"us at {clock_mhz:g} MHz\n(upper bound)")
    ax2.set_xlabel("t [s]")
    fig.tight_layout()
    return save_figure(fig, out / "pil_instructions.png", dpi=120)
