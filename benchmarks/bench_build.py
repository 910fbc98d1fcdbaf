"""What building the core costs, and what the optimization level buys, measured in one run.

- Compiling generated/amcg_model.c (the largest file of a pair) at -O1 and at -O2, and the
  closed-loop RHS of each object in a C loop (benchmarks/rhs_loop.c, ns per evaluation): the
  numbers setup.py's choice of level stands on.
- Every pair's model file compiled one at a time (setuptools' own way) beside one compiler per
  core (setup.py's ParallelBuildExt), at the level setup.py uses.
"""

import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import aerialmanip_cg as am  # noqa: E402
from aerialmanip_cg.controller import controller_vectors  # noqa: E402
from aerialmanip_cg.plant import plant_vector  # noqa: E402
from aerialmanip_cg.simulation import closed_loop_params  # noqa: E402

BASE = ["-std=c99", "-fno-math-errno", "-fPIC", f"-I{ROOT / 'generated'}"]
LEVELS = ("-O1", "-O2")


def compile_seconds(source: Path, level: str, out: Path) -> float:
    start = time.perf_counter()
    subprocess.run(["cc", level, *BASE, "-c", str(source), "-o", str(out)], check=True)
    return time.perf_counter() - start


def rhs_ns(model_object: Path, workdir: Path, level: str) -> tuple[float, float]:
    """ns per evaluation of the fused controller and plant, and of the full closed loop."""
    s = am.load_scenario("default")
    g, lim = controller_vectors(s.gains, s.limits)
    x, r = s.initial.draw(), s.reference.at_rest()
    params = closed_loop_params(s)
    stdin = " ".join(str(v) for v in [params.size, *plant_vector(s.plant), *g, *lim, *params, *x, *r])
    exe = workdir / f"rhs{level}"
    # The harness at -O2 either way: only the model's level differs.
    subprocess.run(
        ["cc", "-O2", *BASE, str(ROOT / "benchmarks/rhs_loop.c"), str(model_object), "-lm", "-o", str(exe)], check=True
    )
    pair, full, _ = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, check=True).stdout.split()
    return float(pair), float(full)


def main() -> None:
    model = ROOT / "generated" / "amcg_model.c"
    models = sorted((ROOT / "generated").glob("amcg*_model.c"), key=lambda p: -p.stat().st_size)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        rows = []
        for level in LEVELS:
            obj = work / f"model{level}.o"
            seconds = compile_seconds(model, level, obj)
            rows.append((level, seconds, *rhs_ns(obj, work, level)))
        level = _setup_level()
        start = time.perf_counter()
        for k, path in enumerate(models):
            compile_seconds(path, level, work / f"serial{k}.o")
        serial = time.perf_counter() - start
        start = time.perf_counter()
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            list(pool.map(lambda kp: compile_seconds(kp[1], level, work / f"par{kp[0]}.o"), enumerate(models)))
        parallel = time.perf_counter() - start

    print(f"generated/amcg_model.c ({model.stat().st_size / 1e6:.1f} MB), cc {' '.join(BASE[:2])}")
    print(f"  {'level':8}{'compile [s]':>14}{'controller+plant [ns]':>24}{'closed loop [ns]':>19}")
    for level, seconds, pair, full in rows:
        print(f"  {level:8}{seconds:>14.1f}{pair:>24.1f}{full:>19.1f}")
    print(
        f"{len(models)} pairs' model files at {level} (setup.py's level): one at a time {serial:.1f} s, "
        f"{os.cpu_count()} compilers at once {parallel:.1f} s ({serial / parallel:.2f}x)"
    )


def _setup_level() -> str:
    """The optimization level setup.py compiles the model with (its OPTIMIZATION)."""
    line = next(x for x in (ROOT / "setup.py").read_text().splitlines() if x.startswith("OPTIMIZATION = "))
    return line.split("=", 1)[1].strip().strip('"')


if __name__ == "__main__":
    main()
