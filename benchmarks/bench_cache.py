"""A user's pair through the build cache, beside the package's path for the same pair.

The pair: the paper's arm and law as a user's files (wrist.toml, my_law.py), so that it can be
set against the compiled paper pair run for run. Measured, in one run:

- cold: `aerialmanip-cg simulate` of a scenario naming the files, with an empty cache, from the
  command to its exit (the build: generation, then one compiler per core; then a 1 s flight);
- baseline for the cold build: the package's path for one pair, `python -m derive.codegen --arm
  paper` into a scratch folder (it writes the arm's two pairs) and the pair's model and lane files
  compiled one after the other with setup.py's flags, as `make codegen && make build` did per pair;
- the truth plant: a scenario of the same pair with [plant.links] and [rotors], its first run
  (the pair's second piece is built);
- warm: the same command again (a dlopen and a hash check), and in a fresh interpreter the time
  from `import aerialmanip_cg` to the first simulation's result;
- speed: the closed-loop RHS per row (20,000-row batches) and a 20 s simulate() of the cached
  pair against the compiled paper pair, best of interleaved rounds in one process.

    python benchmarks/bench_cache.py [--rounds N]
"""

import argparse
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
EXE = str(Path(sys.executable).parent / "aerialmanip-cg")
LAW = """from aerialmanip_cg.controllers import PAPER_GAINS, Controller, LawInputs, LawOutput, paper_law


def law(inputs: LawInputs) -> LawOutput:
    return paper_law(inputs)


CONTROLLER = Controller(name="my_law", description="the paper's law", gains=PAPER_GAINS, states=(), law=law)
"""


def user_folder(folder: Path) -> Path:
    (folder / "wrist.toml").write_text((ROOT / "arms" / "paper.toml").read_text())
    (folder / "my_law.py").write_text(LAW)
    text = (ROOT / "scenarios" / "default.toml").read_text()
    (folder / "mine.toml").write_text(
        text.replace("[plant]\n", 'arm = "wrist.toml"\ncontroller = "my_law.py"\n\n[plant]\n', 1)
    )
    return folder / "mine.toml"


def timed(cmd, **kw) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, **kw)
    return time.perf_counter() - start


def package_path(scratch: Path) -> tuple[float, float]:
    """(generation, serial compile) of one pair as the package builds its pairs."""
    from aerialmanip_cg.pairs import LANE_ISAS

    gen = timed([sys.executable, "-m", "derive.codegen", "--arm", "paper", "--out", str(scratch)], cwd=ROOT)
    cc = sysconfig.get_config_var("CC").split()
    flags = ["-O1", "-std=c99", "-fno-math-errno", "-fPIC", f"-I{scratch}", f"-I{ROOT / 'aerialmanip_cg' / '_native'}"]
    start = time.perf_counter()
    subprocess.run([*cc, *flags, "-c", str(scratch / "amcg_model.c"), "-o", str(scratch / "m.o")], check=True)
    for isa, (optimize, target, width) in LANE_ISAS.items():  # what lanes_<isa>.c compiles, this pair's alone
        unit = scratch / f"lanes_{isa}.c"
        unit.write_text(
            f"{optimize}\n{target}\n#define AMCG_LANES {width}\n#define AMCG_LANE_ISA(n) n##_{isa}\n"
            '#include "amcg_lanes.c"\n'
        )
        subprocess.run([*cc, *flags, "-fopenmp-simd", "-c", str(unit), "-o", str(unit.with_suffix(".o"))], check=True)
    return gen, time.perf_counter() - start


TRUTH = """
[plant.links]
mass = [0.02, 0.03, 0.01]

[rotors]
arm_length = 0.17
torque_per_thrust = 0.016
f_max = 8.0
time_constant = 0.03
"""
FIRST_RUN = """
import time, sys
start = time.perf_counter()
import aerialmanip_cg as am
s = am.load_scenario(sys.argv[1])
am.simulate(s, duration=1.0)
print(time.perf_counter() - start)
"""


def speed(scenario: Path, rounds: int) -> dict[str, tuple[float, float]]:
    """Per pair: (RHS ns per row, 20 s simulate ms), best of rounds, the two pairs interleaved."""
    import numpy as np

    import aerialmanip_cg as am
    from aerialmanip_cg import _core
    from aerialmanip_cg.core import FUNCTIONS, qualified
    from aerialmanip_cg.simulation import closed_loop_params, initial_state

    cases = {"compiled paper/paper": am.load_scenario("default"), "cached wrist/my_law": am.load_scenario(scenario)}
    best = {name: [np.inf, np.inf] for name in cases}
    rows = 20_000
    for _ in range(rounds):
        for name, s in cases.items():
            index, _, outs = FUNCTIONS[qualified("cl_rhs_quadratic", s.arm, s.controller)]
            x = np.tile(initial_state(s, s.initial.nominal), (rows, 1))
            t, p = np.zeros(rows), np.tile(closed_loop_params(s), (rows, 1))
            out = tuple(np.empty((rows, n)) for n in outs)
            start = time.perf_counter()
            _core.call(index, rows, (t, x, p), out)
            best[name][0] = min(best[name][0], (time.perf_counter() - start) / rows * 1e9)
            start = time.perf_counter()
            am.simulate(s)
            best[name][1] = min(best[name][1], (time.perf_counter() - start) * 1e3)
    return {k: (v[0], v[1]) for k, v in best.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=30)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scenario = user_folder(tmp)
        env = {**os.environ, "AERIALMANIP_CG_CACHE": str(tmp / "cache")}
        cmd = [EXE, "simulate", str(scenario), "--duration", "1", "--no-plots", "--out", str(tmp / "o")]
        cold = timed(cmd, env=env)
        warm = timed(cmd, env=env)
        truth = tmp / "truth.toml"  # the same pair on the truth plant: its second piece is built
        truth.write_text(scenario.read_text() + TRUTH)
        truth_cold = timed([*cmd[:2], str(truth), *cmd[3:]], env=env)
        first = float(
            subprocess.run(
                [sys.executable, "-c", FIRST_RUN, str(scenario)], env=env, check=True, capture_output=True, text=True
            ).stdout
        )
        (tmp / "scratch").mkdir()
        gen, compile_serial = package_path(tmp / "scratch")
        os.environ["AERIALMANIP_CG_CACHE"] = str(tmp / "cache")
        figures = speed(scenario, args.rounds)
        shutil.rmtree(tmp / "cache", ignore_errors=True)
    print(f"{'new pair, cold cache: scenario to first result':58s} {cold:8.1f} s")
    print(f"{'  baseline: derive.codegen --arm paper (2 pairs)':58s} {gen:8.1f} s")
    print(f"{'  baseline: its model and lanes compiled serially':58s} {compile_serial:8.1f} s")
    print(f"{'the same pair on the truth plant, first run':58s} {truth_cold:8.1f} s")
    print(f"{'cached pair: the same command':58s} {warm:8.2f} s")
    print(f"{'cached pair: import to first simulation result':58s} {first:8.2f} s")
    for name, (rhs, sim) in figures.items():
        print(f"{name + ': closed-loop RHS per row, 20 s simulate':58s} {rhs:6.0f} ns {sim:7.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
