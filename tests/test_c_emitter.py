"""The straight-line C emitter on the cases its scheduler and slot reuse must get right."""

import subprocess

import casadi as ca
import numpy as np
import pytest

from derive.c_emitter import DOUBLE, FLOAT, emit_function

MAIN = """
#include <stdio.h>
int main(void) {{
  {real} x[3], y[2], out0[4], out1[3];
  double v;
  int i;
  for (i = 0; i < 3; ++i) {{ if (scanf("%lf", &v) != 1) return 2; x[i] = ({real})v; }}
  for (i = 0; i < 2; ++i) {{ if (scanf("%lf", &v) != 1) return 2; y[i] = ({real})v; }}
  tricky(x, y, {unused}out0, out1);
  for (i = 0; i < 4; ++i) printf("%.17g ", (double)out0[i]);
  for (i = 0; i < 3; ++i) printf("%.17g ", (double)out1[i]);
  return 0;
}}
"""


@pytest.fixture(scope="module")
def tricky():
    """An output that later expressions reuse, one value stored twice, a constant output, an input
    passed straight through, an unused input, shared subexpressions, fmin/fmax and a math call."""
    x, y, unused = ca.SX.sym("x", 3), ca.SX.sym("y", 2), ca.SX.sym("unused", 1)
    s = ca.sin(x[0] * y[0])
    shared = s * x[1] + y[1]
    out0 = ca.vertcat(shared, shared * shared + s, 3.5, x[2])
    out1 = ca.vertcat(ca.fmin(ca.fmax(shared, -0.5), 0.5), shared, ca.atan2(out0[1], x[1]) / (1 + s * s))
    return ca.Function("tricky", [x, y, unused], [out0, out1], ["x", "y", "unused"], ["out0", "out1"])


@pytest.mark.parametrize("precision", [DOUBLE, FLOAT], ids=["double", "float"])
def test_emitted_c_matches_casadi(tmp_path, tricky, precision):
    code = emit_function(tricky, "tricky", precision).code
    src = tmp_path / "t.c"
    src.write_text(
        "#include <math.h>\n" + code + MAIN.format(real=precision.real, unused=f"({precision.real}[1]){{0}}, ")
    )
    exe = tmp_path / "t"
    subprocess.run(
        ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", str(src), "-lm", "-o", str(exe)],
        check=True,
        capture_output=True,
        text=True,
    )
    rng = np.random.default_rng(3)
    rtol = 1e-15 if precision is DOUBLE else 2e-6
    for _ in range(25):
        x, y = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 2)
        got = np.array(
            subprocess.run(
                [str(exe)], input=" ".join(repr(float(v)) for v in [*x, *y]), capture_output=True, text=True, check=True
            ).stdout.split(),
            dtype=float,
        )
        want = np.concatenate([np.asarray(v).ravel() for v in tricky(x, y, 0)])
        np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol)


def test_fmin_fmax_propagate_nan(tmp_path):
    a = ca.SX.sym("a", 1)
    f = ca.Function("clip", [a], [ca.fmin(ca.fmax(a, -1), 1)], ["a"], ["c"])
    src = tmp_path / "c.c"
    src.write_text(
        "#include <math.h>\n#include <stdio.h>\n"
        + emit_function(f, "clip", DOUBLE).code
        + 'int main(void) { double a[1] = {NAN}, c[1]; clip(a, c); printf("%d", isnan(c[0])); return 0; }'
    )
    subprocess.run(["gcc", "-std=c99", "-O2", str(src), "-lm", "-o", str(tmp_path / "c")], check=True)
    # C's fmin/fmax would return the bound, a finite value that hides the fault from the output check.
    assert subprocess.run([str(tmp_path / "c")], capture_output=True, text=True).stdout == "1"
