"""Processor-in-the-loop on the emulated Cortex-M4F (aerialmanip_cg/pil/), against baselines in the same run.

1. A 20 s flight of the default scenario at its control rate (5,001 steps) with the float unit on
   the target: wall time (target: <= 60 s), beside the same flight with the same unit on the host
   (the same loop) and with the model in the compiled core (`simulate`, control = "sampled").
2. Repeatability: the same flight again, its instruction counts step by step.
3. The float unit's own instructions per step on the target beside x86-64's (gcc -O2, callgrind:
   benchmarks/bench_firmware.py), on the default initial state with the reference at rest.
4. The math libraries: instructions, cycles, stack and image of each toolchain and libm, for the
   float and the double unit, over 4 s of the default scenario (1,001 steps).

    python benchmarks/bench_pil.py
"""

import shutil
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
import aerialmanip_cg as am  # noqa: E402
from aerialmanip_cg.builtin import resolve  # noqa: E402
from aerialmanip_cg.pil import emulator, image, loop, run  # noqa: E402
from aerialmanip_cg.simulation import simulate  # noqa: E402


def _flight(tmp: Path, s) -> None:
    path = resolve("default", "scenarios")
    unit = run._units(s, path, tmp / "units", double=False)
    for sub in ("target", "host"):
        (tmp / sub).mkdir()
    built = image.build(unit, tmp / "target", "zig")
    host = emulator.Host(image.host_library(unit, tmp / "host"), "float", 0)
    counts = []
    walls = {}
    for name in ("target", "target again"):
        target = emulator.Target(built.elf, "float", 0)
        start = time.perf_counter()
        loop.fly(s, target)
        walls[name] = time.perf_counter() - start
        counts.append(np.array([c.instructions for c in target.costs]))
    start = time.perf_counter()
    loop.fly(s, host)
    walls["host"] = time.perf_counter() - start
    sampled = replace(s, simulation=replace(s.simulation, control="sampled"))
    start = time.perf_counter()
    simulate(sampled, output_every=1)
    walls["model"] = time.perf_counter() - start
    steps = len(counts[0])
    print(f"1. a {s.simulation.duration:g} s flight of the default scenario, {steps} steps of {s.simulation.step:g} s")
    print(f"  the float unit on the emulated Cortex-M4F (zig, compiler-rt): {walls['target']:6.1f} s  (target <= 60 s)")
    print(f"  baseline: the same unit on the host, the same loop:          {walls['host']:6.1f} s")
    print(f"  baseline: the model in the compiled core (simulate):         {walls['model']:6.2f} s")
    same = np.array_equal(counts[0], counts[1])
    print(f"2. two flights, instructions step by step: {'the same' if same else 'DIFFERENT'} "
          f"(median {np.median(counts[0]):,.0f}, {walls['target again']:.1f} s the second time)")  # fmt: skip


def _own_instructions(tmp: Path, s) -> None:
    """The unit's own instructions per call on the target and on x86-64 (callgrind), one input."""
    from bench_firmware import SOURCE, compile_c, instructions_per_call

    x, r = s.initial.draw(), s.reference.at_rest()
    generated = ROOT / "generated"
    unit = image.Unit(generated, "amcg32", False)
    rows = []
    for toolchain in ("zig", "gcc"):
        (tmp / f"own-{toolchain}").mkdir()
        built = image.build(unit, tmp / f"own-{toolchain}", toolchain)
        target = emulator.Target(built.elf, "float", 0)
        target.reset()
        trace = target.trace(x, r, s.simulation.step, np.zeros(0), built.unit_functions)
        own = sum(n for f, (n, _) in trace.routines.items() if f in built.unit_functions)
        label = f"Cortex-M4F, {toolchain}: {built.compiler.split(' (')[0]} -O2"
        rows.append((label, own, sum(n for n, _ in trace.routines.values())))
    if shutil.which("valgrind"):
        exe = compile_c(tmp / "amcg32", [SOURCE, generated / "amcg32_controller.c"], ["-DAMCG_F32", f"-I{generated}"])
        state = " ".join(repr(float(v)) for v in [*x, *r])
        total, own = instructions_per_call(exe, state, "amcg32_controller_step", tmp)
        rows.append(("baseline: x86-64, gcc -O2 (callgrind)", own, total))
    print("3. the float unit's own instructions per step (libm and runtime aside), default initial state")
    print(f"  {'':58}{'own':>8}{'with libm':>11}")
    for label, own, total in rows:
        print(f"  {label:58}{own:8,.0f}{total:11,.0f}")


def _libms(s) -> None:
    path = resolve("default", "scenarios")
    rows = []
    for double in (False, True):
        for toolchain, libm in (("zig", "compiler-rt"), ("zig", "newlib"), ("gcc", "newlib")):
            rep, _ = run.run(s, path, duration=4.0, double=double, toolchain=toolchain, libm=libm)
            r = rep.summary
            math = {f: v for f, v in r["by_routine"].items() if v["calls"]}
            rows.append((("double" if double else "float"), f"{toolchain} / {libm}", r, math))
    print("4. instructions per step by math library (4 s of the default scenario, 1,001 steps)")
    print(f"  {'unit':7}{'toolchain / libm':22}{'median':>9}{'max':>9}{'cycles max':>12}{'stack':>7}{'.text':>8}"
          f"{'rate at 168 MHz':>17}  per call")  # fmt: skip
    for kind, label, r, math in rows:
        ins, cyc = r["instructions_per_step"], r["cycles_per_step"]["upper"]["max"]
        calls = ", ".join(f"{f} {v['per_call']:,.0f}" for f, v in math.items())
        print(f"  {kind:7}{label:22}{ins['median']:9,.0f}{ins['max']:9,}{cyc:12,}{r['stack_bytes']:7}"
              f"{r['image_bytes']['text']:8,}{r['max_rate_hz']:14,.0f} Hz  {calls}")  # fmt: skip


def main() -> None:
    s = am.load_scenario("default")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _flight(tmp, s)
        _own_instructions(tmp, s)
    _libms(s)


if __name__ == "__main__":
    main()
