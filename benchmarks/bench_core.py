"""Speed of the core, side by side with baselines measured in the same run.

- ns per closed-loop RHS in a C loop (controller + plant; and the full closed loop with
  reference and wind), this project's emitted C against CasADi's own code generation of the
  same SX functions, both built with the same compiler flags;
- us per Python call of plant_rhs and control, against the same functions on CasADi's VM;
- the time of `make codegen` and of compiling generated/amcg_model.c.
"""

import os
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import aerialmanip_cg as am  # noqa: E402
from aerialmanip_cg.controller import controller_vectors  # noqa: E402
from aerialmanip_cg.plant import plant_vector  # noqa: E402
from aerialmanip_cg.simulation import closed_loop_params  # noqa: E402

CFLAGS = ["-O2", "-std=c99", "-fno-math-errno"]


def c_loop(functions, s, x, r, workdir: Path) -> dict[str, tuple[float, float]]:
    g, lim = controller_vectors(s.gains, s.limits)
    params = closed_loop_params(s)
    stdin = " ".join(str(v) for v in [params.size, *plant_vector(s.plant), *g, *lim, *params, *x, *r])
    ours = workdir / "ours"
    subprocess.run(
        [
            "gcc",
            *CFLAGS,
            f"-I{ROOT / 'generated'}",
            str(ROOT / "benchmarks/rhs_loop.c"),
            str(ROOT / "generated/amcg_model.c"),
            "-lm",
            "-o",
            str(ours),
        ],
        check=True,
    )
    chosen = [functions[n] for n in ("closed_loop_quadratic", "cl_rhs_quadratic")]
    gen = ca.CodeGenerator("baseline.c", {"with_header": True})
    for f in chosen:
        gen.add(f)
    gen.generate(str(workdir) + os.sep)
    sz_w = max(f.sz_w() for f in chosen)
    sz_iw = max(f.sz_iw() for f in chosen) + 1
    base = workdir / "baseline"
    subprocess.run(
        [
            "gcc",
            *CFLAGS,
            "-DCASADI_BASELINE",
            f"-DSZ_W={sz_w}",
            f"-DSZ_IW={sz_iw}",
            f"-I{workdir}",
            str(ROOT / "benchmarks/rhs_loop.c"),
            str(workdir / "baseline.c"),
            "-lm",
            "-o",
            str(base),
        ],
        check=True,
    )
    out = {}
    for name, exe in (("emitted straight-line C", ours), ("CasADi codegen", base)):
        pair, full, _ = subprocess.run(
            [str(exe)], input=stdin, capture_output=True, text=True, check=True
        ).stdout.split()
        out[name] = (float(pair), float(full))
    return out


def per_call_us(fn, number=20000) -> float:
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def main() -> None:
    from derive.codegen import runtime_functions
    from derive.dynamics import derive_model

    s = am.load_scenario(ROOT / "scenarios" / "default.toml")
    x = s.initial.draw()
    r = s.reference.at_rest()
    u, w = am.control(x, r, s.gains, s.plant), np.zeros(9)

    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "derive.codegen", "--out", tmp], cwd=ROOT, check=True)
    t_codegen = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run(
            ["gcc", *CFLAGS, "-fPIC", "-c", str(ROOT / "generated/amcg_model.c"), "-o", str(Path(tmp) / "m.o")],
            check=True,
        )
        t_compile = time.perf_counter() - start
        functions = {g.name: g.function for g in runtime_functions(derive_model())}
        loops = c_loop(functions, s, x, r, Path(tmp))

    plant, g, lim = plant_vector(s.plant), *controller_vectors(s.gains, s.limits)
    f_plant, f_ctrl = functions["plant_rhs"], functions["control_quadratic"]
    rows = [
        ("plant_rhs, one vector (compiled core)", per_call_us(lambda: am.plant_rhs(x, u, w, s.plant))),
        ("plant_rhs on CasADi's VM", per_call_us(lambda: f_plant(x, u, w, plant), 5000)),
        ("control, one vector (compiled core)", per_call_us(lambda: am.control(x, r, s.gains, s.plant, s.limits))),
        ("control on CasADi's VM", per_call_us(lambda: f_ctrl(x, r, g, plant, lim), 5000)),
    ]
    xs = np.tile(x, (10000, 1))
    batch = per_call_us(lambda: am.plant_rhs(xs, u, w, s.plant), 20) / 10000 * 1e3

    print("closed-loop RHS in a C loop [ns per evaluation], gcc " + " ".join(CFLAGS))
    print(f"  {'':28}{'controller+plant':>18}{'with reference+wind':>22}")
    for name, (pair, full) in loops.items():
        print(f"  {name:28}{pair:>18.1f}{full:>22.1f}")
    print("Python calls [us per call]")
    for name, value in rows:
        print(f"  {name:44}{value:8.2f}")
    print(f"  plant_rhs on a batch of 10000: {batch:.1f} ns per row")
    print(f"make codegen: {t_codegen:.1f} s; compiling generated/amcg_model.c: {t_compile:.1f} s")


if __name__ == "__main__":
    main()
