"""Write the data files the firmware examples read, from a scenario file.

    python examples/firmware/write_scenario.py SCENARIO OUT_DIR

OUT_DIR/firmware_scenario.txt: the closed-loop parameter vector, the initial state, the step and
the transient (for build/firmware-example). OUT_DIR/qemu_states.h: states and references
recorded along the scenario's run, as float arrays (for the QEMU image).
"""

import sys
from pathlib import Path

import numpy as np

import aerialmanip_cg as am
from aerialmanip_cg.simulation import closed_loop_params

N_RECORDED = 200


def main(argv: list[str]) -> int:
    scenario_path, out = Path(argv[1]), Path(argv[2])
    s = am.load_scenario(scenario_path)
    out.mkdir(parents=True, exist_ok=True)
    values = [*closed_loop_params(s), *s.initial.draw(), s.simulation.step, s.simulation.transient]
    (out / "firmware_scenario.txt").write_text(" ".join(repr(float(v)) for v in values) + "\n")
    res = am.simulate(s, output_every=1)
    rows = np.linspace(0, len(res.t) - 1, N_RECORDED).astype(int)
    x, r = res.x[rows].astype(np.float32), res.r[rows].astype(np.float32)

    def table(name, a):
        body = ",\n".join(
            "  {" + ", ".join(f"{v!s}f" for v in row) + "}"
            for row in a  # str(): the shortest float32 repr
        )
        return f"static const float {name}[{a.shape[0]}][{a.shape[1]}] = {{\n{body}\n}};\n"

    (out / "qemu_states.h").write_text(
        f"/* Recorded from {scenario_path} by examples/firmware/write_scenario.py. */\n"
        f"#define N_RECORDED {N_RECORDED}\n" + table("recorded_x", x) + table("recorded_r", r)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
