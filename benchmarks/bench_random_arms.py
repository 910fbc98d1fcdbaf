"""The truth plant on arms drawn at random, against Pinocchio, and what a random arm costs.

    python benchmarks/bench_random_arms.py [--arms 1000] [--general-only]

0. The six arms of the issue that found the truth plant wrong for joints 2 and 3 not about y
   (axes / link directions, body frame), with the same vehicle and links: Kane's and Hamel's
   plants against Pinocchio.
1. Arms drawn whole (tests/test_random_arms.py's draw: axes and directions in any orientation, or
   signed coordinate axes; lengths, p_b, link masses, centres and inertias, M and J_uav), each
   derived by derive/ and held to Pinocchio's ABA on a URDF written from the arm's definition at
   random states: the largest relative difference of Kane's and Hamel's plants, the time to derive
   and check an arm, beside the paper's arm derived in the same run.
2. The truth plant's RHS of a random arm (CasADi's virtual machine on the generated function)
   against the paper arm's, per call, in the same run.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "tests"), str(ROOT)]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--arms", type=int, default=1000)
    parser.add_argument("--general-only", action="store_true", help="every arm in any orientation")
    args = parser.parse_args()
    from test_random_arms import E, check_arm, draw

    from derive.arms import ArmDescription, load

    _, plant, links = draw(7, general=False)
    print("the issue's six arms (axes / directions), largest difference of Kane's and Hamel's plants from Pinocchio:")
    for axes, directions in (("zyy", "zxx"), ("xyy", "zxx"), ("zxx", "zyy"), ("zxx", "zzz"), ("zyy", "zzz"),
                             ("zxx", "zyz")):  # fmt: skip
        arm = ArmDescription("named", "", tuple(E[a] for a in axes), tuple(E[a] for a in directions),
                             ("l1", "l2", "l3"), (0.0, -0.5, 2.0))  # fmt: skip
        difference = check_arm(arm, plant, links, np.random.default_rng(1))
        print(f"  {' '.join(axes)} / {' '.join(directions)}: {difference:.2e}")

    paper = load(ROOT / "arms" / "paper.toml")
    _, plant, links = draw(0, general=False)
    start = time.perf_counter()
    baseline = check_arm(paper, plant, links, np.random.default_rng(0))
    paper_seconds = time.perf_counter() - start
    print(f"paper arm: {baseline:.2e} from Pinocchio, derived and checked in {paper_seconds:.1f} s (the baseline)")
    worst, seconds, failures = [], [], []
    for seed in range(args.arms):
        general = args.general_only or seed % 4 != 0  # three in four in any orientation
        arm, plant, links = draw(seed, general)
        start = time.perf_counter()
        difference = check_arm(arm, plant, links, np.random.default_rng(seed))
        seconds.append(time.perf_counter() - start)
        worst.append(difference)
        if difference >= 1e-9:
            failures.append((seed, general, difference))
        if (seed + 1) % 50 == 0 or seed + 1 == args.arms:
            print(
                f"  {seed + 1} arms: largest difference {max(worst):.2e}, median {np.median(worst):.2e}; "
                f"{len(failures)} at or above 1e-9; {np.median(seconds):.1f} s an arm (median), "
                f"{max(seconds):.1f} s the slowest",
                flush=True,
            )
    for seed, general, difference in failures[:10]:
        print(f"  seed {seed} ({'any orientation' if general else 'coordinate axes'}): {difference:.3g}")
    rhs_timing()


def rhs_timing() -> None:
    """One call of Kane's plant, a random arm's against the paper arm's, CasADi's VM."""
    from test_random_arms import _vectors, draw

    from derive.arms import load
    from derive.dynamics import derive_model
    from derive.links import arm_bodies, body_energy
    from derive.plant import kane_plant

    def function(arm, plant, links):
        model = derive_model(arm, check_points=2)
        energy = body_energy(model)
        f = kane_plant(model, energy.links, arm_bodies(model, energy.links))
        p, k = _vectors(plant, links)
        rng = np.random.default_rng(0)
        x, u, w = rng.uniform(-1, 1, 18), rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 9)
        return lambda: f(x, u, w, p, k)

    def per_call(call, n: int = 2000) -> float:
        start = time.perf_counter()
        for _ in range(n):
            call()
        return (time.perf_counter() - start) / n

    _, plant, links = draw(0, general=False)
    seeds = (3, 5, 8)
    calls = [function(load(ROOT / "arms" / "paper.toml"), plant, links)]
    calls += [function(*draw(seed, general=True)) for seed in seeds]
    # Interleaved batches, the best of each: a single batch moves by half with the machine's load.
    paper, *random = (min(times) for times in zip(*[[per_call(c) for c in calls] for _ in range(7)], strict=True))
    each = ", ".join(f"{t * 1e6:.1f} us ({t / paper:.2f}x)" for t in random)
    print(f"truth plant RHS, one call (CasADi VM, best of 7): paper arm {paper * 1e6:.1f} us (the baseline); "
          f"arms in any orientation (seeds {seeds}): {each}")  # fmt: skip


if __name__ == "__main__":
    main()
