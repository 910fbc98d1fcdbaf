"""Instructions per controller call on x86-64 at gcc -O2, counted by valgrind's callgrind (counts are
repeatable, unlike times), for the double and single firmware units and, in the same run, for CasADi's
own code generation of the same SX controller (the "straightforward" baseline, without the checks).

Each count is split into the unit's own instructions and those of libm (glibc's sincos and atan2),
which the unit calls and cannot change. The state is the default scenario's initial state.
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import aerialmanip_cg as am  # noqa: E402
from aerialmanip_cg.controller import controller_vectors  # noqa: E402
from aerialmanip_cg.plant import plant_vector  # noqa: E402

CALLS = 1000
SOURCE = ROOT / "benchmarks" / "firmware_calls.c"


def instructions_per_call(exe: Path, stdin: str, function: str, workdir: Path) -> tuple[float, float]:
    """(all, the executable's own) instructions per call of function, libm's being the difference."""
    out = workdir / f"{exe.name}.callgrind"
    subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={out}",
            f"--toggle-collect={function}",
            str(exe),
            str(CALLS),
        ],
        input=stdin,
        capture_output=True,
        text=True,
        check=True,
    )
    annotated = subprocess.run(
        ["callgrind_annotate", "--inclusive=no", "--threshold=100", str(out)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    defined = set(
        subprocess.run(["nm", "--defined-only", str(exe)], capture_output=True, text=True, check=True).stdout.split()
    )
    total = own = 0
    for count, name in re.findall(r"^\s*([\d,]+) \([\s\d.]+%\)\s+\S*?:(\S+)", annotated, re.MULTILINE):
        if name == "TOTALS":
            continue
        total += int(count.replace(",", ""))
        own += int(count.replace(",", "")) if name in defined else 0
    return total / CALLS, own / CALLS


def compile_c(exe: Path, sources: list[Path], flags: list[str]) -> Path:
    subprocess.run(["gcc", "-O2", "-std=c99", *flags, *map(str, sources), "-lm", "-o", str(exe)], check=True)
    return exe


def main() -> None:
    if not shutil.which("valgrind"):
        sys.exit("valgrind is needed: apt-get install valgrind (or `make firmware-deps`)")
    from derive.codegen import runtime_functions
    from derive.dynamics import derive_model

    s = am.load_scenario(ROOT / "scenarios" / "default.toml")
    x = s.initial.draw()
    r = s.reference.at_rest()
    g, lim = controller_vectors(s.gains, s.limits)
    state = " ".join(repr(float(v)) for v in [*x, *r])
    extra = " ".join(repr(float(v)) for v in [*g, *plant_vector(s.plant), *lim])
    generated = ROOT / "generated"
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for label, unit, flags in (
            ("amcg_controller_step (double)", "amcg", []),
            ("amcg32_controller_step (float)", "amcg32", ["-DAMCG_F32"]),
        ):
            exe = compile_c(tmp / unit, [SOURCE, generated / f"{unit}_controller.c"], [*flags, f"-I{generated}"])
            rows.append((label, *instructions_per_call(exe, state, f"{unit}_controller_step", tmp)))
        control = next(f.function for f in runtime_functions(derive_model()) if f.name == "control_quadratic")
        gen = ca.CodeGenerator("baseline.c", {"with_header": True})
        gen.add(control)
        gen.generate(str(tmp) + os.sep)
        exe = compile_c(
            tmp / "baseline",
            [SOURCE, tmp / "baseline.c"],
            ["-DCASADI_BASELINE", f"-DSZ_W={control.sz_w()}", f"-DSZ_IW={control.sz_iw()}", f"-I{tmp}"],
        )
        rows.append(
            (
                "baseline: CasADi codegen of the same controller, no checks",
                *instructions_per_call(exe, f"{state} {extra}", "control_quadratic", tmp),
            )
        )
    print(f"instructions per call, x86-64 gcc -O2, callgrind, {CALLS} calls on the default initial state")
    print(f"  {'':60}{'total':>8}{'own':>8}{'libm':>8}")
    for label, total, own in rows:
        print(f"  {label:60}{total:8.0f}{own:8.0f}{total - own:8.0f}")


if __name__ == "__main__":
    main()
