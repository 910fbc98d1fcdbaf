"""Saturation functions of Section 1.1, selectable by name (docs/paper_notes.md item 6).

Each meets the four properties on all of R: |sigma'| <= 2, s sigma(s) > 0 for s != 0,
sigma(s) = sign(s) for |s| >= 1, |s| < |sigma(s)| < 1 for 0 < |s| < 1. The hard clip and
tanh do not (the clip has |sigma(s)| = |s| inside, tanh never reaches 1).
"""

from collections.abc import Callable

import casadi as ca


def _quadratic(s: ca.SX) -> ca.SX:
    """s (2 - |s|) inside, sign(s) outside: C^1, sigma'(0) = 2."""
    c = ca.fmin(ca.fmax(s, -1), 1)
    return c * (2 - ca.fabs(c))


def _quintic(s: ca.SX) -> ca.SX:
    """(15 s - 10 s^3 + 3 s^5) / 8 inside, sign(s) outside: C^2, sigma'(0) = 15/8."""
    c = ca.fmin(ca.fmax(s, -1), 1)
    c2 = c * c
    return c * (15 + c2 * (-10 + 3 * c2)) / 8


SATURATIONS: dict[str, Callable[[ca.SX], ca.SX]] = {"quadratic": _quadratic, "quintic": _quintic}

# sigma'(0): it multiplies every linear gain of the controller.
SLOPE_AT_ZERO: dict[str, float] = {"quadratic": 2.0, "quintic": 15.0 / 8.0}
