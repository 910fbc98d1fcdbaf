"""Run the Cortex-M4F image on QEMU and compare its controller outputs with the host's.

    python examples/firmware/qemu/compare.py build/firmware-qemu.elf build/qemu_states.h

The image evaluates the single-precision unit (amcg32_params_default, the values of
scenarios/default.toml) on the states recorded in qemu_states.h. Each output is compared with
the compiled double-precision controller of the same scenario on the host, as a fraction of that
output's range over the states. Prints PASS or FAIL with the worst error; the exit status is 0
for PASS, 1 for FAIL.
"""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np

import aerialmanip_cg as am
from aerialmanip_cg.core import LAYOUTS

TOLERANCE = 1e-4  # of each output's range: float has 24 bits, the controller ~400 operations
ROOT = Path(__file__).resolve().parents[3]


def recorded(header: Path) -> tuple[np.ndarray, np.ndarray]:
    text = header.read_text()
    x_part, r_part = text.split("recorded_r")
    rows = lambda part: [[float(v.rstrip("f")) for v in row.split(",")] for row in re.findall(r"\{([^{}]*)\}", part)]  # noqa: E731
    return np.array(rows(x_part)), np.array(rows(r_part))


def main(argv: list[str]) -> int:
    elf, header = Path(argv[1]), Path(argv[2])
    qemu = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-semihosting-config", "enable=on,target=native"]
    out = subprocess.run([*qemu, "-kernel", str(elf)], capture_output=True, text=True, timeout=300)
    rows = [line.split() for line in out.stdout.splitlines() if line.startswith("row")]
    if out.returncode != 0 or not out.stdout.rstrip().endswith("done"):
        print(f"FAIL: QEMU exited with {out.returncode}: {out.stderr.strip()[-300:]}")
        return 1
    codes = np.array([int(r[3]) for r in rows])
    u = np.array([[np.frombuffer(bytes.fromhex(h)[::-1], dtype=np.float32)[0] for h in r[4:11]] for r in rows])
    x, r = recorded(header)
    s = am.load_scenario(ROOT / "scenarios" / "default.toml")
    u_host = am.control(x, r, s.gains, s.plant, s.limits)
    span = np.maximum(u_host.max(axis=0) - u_host.min(axis=0), 1e-12)
    rel = np.abs(u - u_host).max(axis=0) / span
    worst = int(np.argmax(rel))
    ok = (codes == 0).all() and len(rows) == len(x) and rel.max() <= TOLERANCE
    print(
        f"{'PASS' if ok else 'FAIL'}: {len(rows)} states on the emulated Cortex-M4F, worst error "
        f"{rel.max():.2e} of the range ({LAYOUTS['input'][worst]}), tolerance {TOLERANCE:g}; "
        f"codes {'all 0' if (codes == 0).all() else np.unique(codes).tolist()}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
