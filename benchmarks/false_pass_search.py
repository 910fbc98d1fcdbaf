"""A search for false passes: designs that verify-gains passes and fresh simulations then fail.

    python benchmarks/false_pass_search.py [--fresh N]

Variants of the certified and the default designs (the wind on the UAV and on the end-effector,
K_Q, the end-effector mass, the gains scaled) each go through verify-gains with its defaults
(P(fail) <= 1 % at confidence 1 - 1e-6, a 2,000-run falsifier). Every variant that passes then
flies N fresh draws of its declared uncertainty (a seed verify-gains never uses) and the failures
are counted. A false pass would be a passing variant whose fresh failure count exceeds the
1 - 1e-6 quantile of Binomial(N, 1 %); the table prints each variant's verdict and fresh count.
"""

import argparse
import itertools
import time
from dataclasses import replace

from scipy import stats


def variants(certified, default):
    for f_uav, f_ee, K_Q, m, (label, gains), scale in itertools.product(
        (0.2, 0.35),
        (0.02, 0.06),
        (2.3, 2.5),
        (0.1, 0.12),
        (("certified", certified.gains), ("default", default.gains)),
        (1.0, 0.7),
    ):
        g = replace(gains, lambda1_star=gains.lambda1_star * scale)
        s = replace(
            certified,
            name=f"{label}-uav{f_uav}-ee{f_ee}-KQ{K_Q}-m{m}-l1x{scale}",
            gains=g,
            wind=replace(certified.wind, force_uav=f_uav, force_ee=f_ee),
            limits=replace(certified.limits, K_Q=K_Q),
            plant=replace(certified.plant, m=m),
            controller_model=None,
        )
        yield s


def main() -> None:
    import aerialmanip_cg as am
    from aerialmanip_cg.gains.certificate import certify

    parser = argparse.ArgumentParser()
    parser.add_argument("--fresh", type=int, default=2000)
    args = parser.parse_args()
    certified, default = am.load_scenario("certified"), am.load_scenario("default")
    bound = stats.binom.ppf(1 - 1e-6, args.fresh, 0.01)
    passes = false_passes = total = 0
    start = time.perf_counter()
    for s in variants(certified, default):
        total += 1
        report = am.verify_gains(s, maps=False)
        line = f"{s.name:<45} {'PASS' if report.passed else 'fail'}"
        if report.passed:
            passes += 1
            fresh = certify(s, runs=args.fresh, seed=31_337)
            false = fresh.failures > bound
            false_passes += false
            line += f"  fresh: {fresh.failures} of {args.fresh} failed{'  FALSE PASS' if false else ''}"
        else:
            c, found = report.certificate, len(report.falsification.counterexamples)
            line += f"  certificate {c.failures}/{c.runs} failed, falsifier found {found}"
        print(line, flush=True)
    print(
        f"{total} variants, {passes} passed, {false_passes} false passes (fresh failures above {bound:.0f} of "
        f"{args.fresh}); {time.perf_counter() - start:.0f} s"
    )


if __name__ == "__main__":
    main()
