"""A URDF arm against the same arm as an arm file: reading and checking the file, and the first
simulation on a cold cache.

    python benchmarks/bench_urdf.py [--repeats 2]

1. Reading and checking a URDF (derive.urdf_import.described: strict XML, every number, the
   chain, the held joints, the lumped inertials), median of 20, for the files of tests/data/urdf
   and the hand-written ones of the tests; the baseline, Pinocchio's parser on the same file.
2. `aerialmanip-cg simulate` from a cold cache (a fresh AERIALMANIP_CG_CACHE, so the pair's core
   and truth pieces are generated and compiled): the SO-100 export as its URDF, beside the same
   arm written as an arm file with the same [plant] and [plant.links] values (the baseline). The
   target: the URDF within 5 s of the arm file.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "tests"), str(ROOT)]
DATA = ROOT / "tests" / "data" / "urdf"
EXE = Path(sys.executable).parent / "aerialmanip-cg"


def _median_ms(call, repeats: int = 20) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def reading() -> None:
    import pinocchio as pin
    from test_real_urdfs import FILES
    from test_urdf_arms import AERIAL, TUTORIAL

    from derive import urdf_import

    print("reading and checking a URDF (median of 20), beside Pinocchio's parser on the same file:")
    with tempfile.TemporaryDirectory() as tmp:
        cases = [(DATA / name, {"tip": tip, "tip_offset": offset, "active": active, "hold": hold})
                 for name, tip, offset, active, hold in FILES.values()]  # fmt: skip
        for name, text, chain in (("tutorial_arm.urdf", TUTORIAL, {}),
                                  ("aerial.urdf", AERIAL, {"tip": "gripper", "active": ["j1", "j2", "j3"],
                                                           "hold": {"j4": 0.3}})):  # fmt: skip
            path = Path(tmp) / name
            path.write_text(text)
            cases.append((path, chain))
        for path, chain in cases:
            ours = _median_ms(lambda p=path, c=chain: urdf_import.described(p, "arm", **c))
            theirs = _median_ms(lambda p=path: pin.buildModelFromUrdf(str(p)))
            print(f"  {path.name:<40} {ours:7.2f} ms   Pinocchio {theirs:6.2f} ms   (target <= 50 ms)")


def _cold_simulate(folder: Path, scenario: Path) -> float:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    with tempfile.TemporaryDirectory() as cache:
        env["AERIALMANIP_CG_CACHE"] = cache
        start = time.perf_counter()
        done = subprocess.run([EXE, "simulate", scenario, "--out", folder / "out", "--no-plots"], cwd=folder, env=env,
                              capture_output=True, text=True)  # fmt: skip
        seconds = time.perf_counter() - start
    if done.returncode not in (0, 1):
        raise SystemExit(f"simulate {scenario.name} failed:\n{done.stdout}{done.stderr}")
    return seconds


def first_simulation(repeats: int) -> None:
    from test_real_urdfs import FILES, _scenario

    from aerialmanip_cg.arms import report
    from derive import urdf_import

    name, tip, offset, active, hold = FILES["exported"]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / name).write_text((DATA / name).read_text())
        arm = report(folder / name, tip=tip, tip_offset=offset, active=active, hold=hold)
        (folder / "urdf.toml").write_text(_scenario(ROOT, "exported", arm, 8.0))
        description, p_b, lengths = urdf_import.import_arm(folder / name, "so_arm", tip=tip, tip_offset=offset,
                                                           active=active, hold=hold)  # fmt: skip
        (folder / "so_arm.toml").write_text(urdf_import.arm_toml(description, p_b, lengths))
        text = (folder / "urdf.toml").read_text()
        text = re.sub(r"(?m)^arm = .*$", 'arm = "so_arm.toml"', text)
        links = arm["links"]
        plant = (f"p_b = {arm['p_b']}\nl = {arm['l']}\n")
        links_table = (f"\n[plant.links]\nmass = {links['mass']}\ncom = {links['com']}\n"
                       f"inertia = {json.dumps(links['inertia'])}\n")  # fmt: skip
        text = text.replace("[plant]\n", f"[plant]\n{plant}", 1)
        text = re.sub(r"(?m)^(M|J_uav)_override = ", r"\1 = ", text)
        text = text.replace("\n[gains]", f"{links_table}\n[gains]", 1) if "[controller_model]" not in text else \
            text.replace("\n[controller_model]", f"{links_table}\n[controller_model]", 1)  # fmt: skip
        (folder / "file.toml").write_text(text)
        print("first simulation on a cold cache (core and truth pieces generated and compiled):")
        urdf, file = [], []
        for _ in range(repeats):
            file.append(_cold_simulate(folder, folder / "file.toml"))
            urdf.append(_cold_simulate(folder, folder / "urdf.toml"))
        print(f"  the arm file (baseline)  {statistics.median(file):6.1f} s  ({', '.join(f'{t:.1f}' for t in file)})")
        print(f"  the URDF                 {statistics.median(urdf):6.1f} s  ({', '.join(f'{t:.1f}' for t in urdf)})")
        difference = statistics.median(urdf) - statistics.median(file)
        print(f"  difference               {difference:+6.1f} s  (target <= 5 s)")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    reading()
    first_simulation(args.repeats)


if __name__ == "__main__":
    main()
