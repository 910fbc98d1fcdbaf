"""The saturation functions of derive/saturation.py meet the four properties of Section 1.1."""

import casadi as ca
import numpy as np
import pytest

from derive.saturation import SATURATIONS, SLOPE_AT_ZERO

S = np.concatenate([np.linspace(-3, 3, 60001), [-1e-9, 1e-9, -1.0, 1.0]])


def evaluate(name):
    s = ca.SX.sym("s")
    sigma = SATURATIONS[name](s)
    f = ca.Function("f", [s], [sigma, ca.jacobian(sigma, s)])
    value, slope = f.map(S.size)(S)
    return np.asarray(value).ravel(), np.asarray(slope).ravel()


@pytest.mark.parametrize("name", sorted(SATURATIONS))
def test_four_properties(name):
    value, slope = evaluate(name)
    assert np.all(np.abs(slope) <= 2.0 + 1e-12)  # |sigma'| <= 2
    nonzero = S != 0
    assert np.all(S[nonzero] * value[nonzero] > 0)  # s sigma(s) > 0
    outside = np.abs(S) >= 1
    np.testing.assert_array_equal(value[outside], np.sign(S[outside]))  # sigma = sign outside
    inside = nonzero & (np.abs(S) < 1)
    assert np.all(np.abs(S[inside]) < np.abs(value[inside]))  # |s| < |sigma(s)|
    assert np.all(np.abs(value[inside]) < 1)  # |sigma(s)| < 1


@pytest.mark.parametrize("name", sorted(SATURATIONS))
def test_slope_at_zero_and_continuity(name):
    value, slope = evaluate(name)
    assert slope[np.argmin(np.abs(S))] == pytest.approx(SLOPE_AT_ZERO[name], rel=1e-6)
    # C^1: no jump in the derivative where the inside meets sign(s).
    near = np.abs(np.abs(S) - 1) < 1e-4
    assert np.abs(slope[near]).max() < 1e-3
    grid = value[:60001]  # the sorted part of S
    assert np.abs(np.diff(grid)).max() < 2.1 * (S[1] - S[0])
