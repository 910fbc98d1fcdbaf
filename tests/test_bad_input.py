"""Bad input gets a clear ValueError that names the problem."""

import math

import numpy as np
import pytest

import aerialmanip_cg as am

X = np.zeros(18)
X[6:9] = [0.0, 0.3, 1.2]
U = np.array([0, 0, 0, 11.3, 0, 0, 0.0])
W = np.zeros(9)
R = np.concatenate([[0.27, 0.1, -0.16], np.zeros(9), [0.0]])


@pytest.mark.parametrize(
    "x, u, w, message",
    [
        (X[:17], U, W, r"x must have shape \(18,\) or \(n, 18\) with layout x = \(p, theta, q"),
        (X, U[:6], W, r"u must have shape \(7,\) or \(n, 7\) with layout u = \(tau_q"),
        (X, U, np.zeros((2, 3, 9)), r"w must have shape \(9,\)"),
        (["a"] * 18, U, W, r"x must be numeric with layout"),
        (X + 1j, U, W, r"x must be real"),
        (np.tile(X, (3, 1)), np.tile(U, (2, 1)), W, r"batch sizes differ"),
    ],
)
def test_plant_rhs_shapes_and_types(paper, x, u, w, message):
    with pytest.raises(ValueError, match=message):
        am.plant_rhs(x, u, w, paper.plant)


def test_plant_rhs_rejects_non_finite_input(paper):
    x = X.copy()
    x[10] = np.nan
    with pytest.raises(ValueError, match="x has non-finite entries"):
        am.plant_rhs(x, U, W, paper.plant)
    with pytest.raises(ValueError, match="u has non-finite entries"):
        am.plant_rhs(X, np.full(7, np.inf), W, paper.plant)


@pytest.mark.parametrize("q", [[0.0, 0.3, 0.0], [0.4, 0.3, math.pi]])
def test_plant_rhs_rejects_straight_elbow(paper, q):
    x = X.copy()
    x[6:9] = q
    with pytest.raises(ValueError, match="singular arm pose"):
        am.plant_rhs(x, U, W, paper.plant)


def test_plant_rhs_rejects_end_effector_on_joint_1_axis(paper):
    # rho = l2 cos q2 + l3 cos(q2 + q3) = 0 with l2 = l3: q3 = pi - 2 q2.
    x = X.copy()
    x[6:9] = [0.0, 0.4, math.pi - 0.8]
    with pytest.raises(ValueError, match="singular arm pose"):
        am.plant_rhs(x, U, W, paper.plant)


def test_plant_rhs_rejects_pitch_singularity(paper):
    x = X.copy()
    x[4] = math.pi / 2
    with pytest.raises(ValueError, match="pitch at \\+-pi/2"):
        am.plant_rhs(x, U, W, paper.plant)


def test_batch_error_names_the_row(paper):
    x = np.tile(X, (4, 1))
    x[2, 8] = 0.0
    with pytest.raises(ValueError, match="row 2"):
        am.plant_rhs(x, U, W, paper.plant)


def test_control_rejects_bad_input(paper):
    with pytest.raises(ValueError, match=r"r must have shape \(13,\)"):
        am.control(X, R[:12], paper.gains, paper.plant)
    r = R.copy()
    r[0] = np.nan
    with pytest.raises(ValueError, match="r has non-finite entries"):
        am.control(X, r, paper.gains, paper.plant)
    x = X.copy()
    x[8] = 0.0
    with pytest.raises(ValueError, match="singular arm pose"):
        am.control(x, R, paper.gains, paper.plant)


def test_wrong_parameter_objects(paper):
    with pytest.raises(TypeError, match="plant must be an aerialmanip_cg.Plant"):
        am.plant_rhs(X, U, W, paper.gains)
    with pytest.raises(TypeError, match="gains must be an aerialmanip_cg.Gains"):
        am.control(X, R, paper.plant, paper.plant)


def test_plant_rejects_bad_values():
    good = dict(M=1.0, J_uav=np.eye(3) * 0.01, m=0.1, p_b=np.zeros(3), l=np.array([0.1, 0.2, 0.2]))
    with pytest.raises(am.ScenarioError, match="'M' must be positive"):
        am.Plant(**{**good, "M": -1.0})
    with pytest.raises(am.ScenarioError, match="positive definite"):
        am.Plant(**{**good, "J_uav": np.diag([0.01, -0.01, 0.01])})
