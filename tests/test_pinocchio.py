"""The truth plant's link dynamics against Pinocchio (an independent model: its own URDF parser,
kinematics and articulated-body algorithm), on the URDF export, at random states."""

from dataclasses import replace

import numpy as np
import pinocchio as pin  # noqa: E402 - the test extra's independent model
import pytest

import aerialmanip_cg as am
from aerialmanip_cg.urdf import to_urdf


def _R(theta):
    """R = Rz(psi) Ry(vartheta) Rx(phi), written here."""
    f, t, s = theta
    Rx = np.array([[1, 0, 0], [0, np.cos(f), -np.sin(f)], [0, np.sin(f), np.cos(f)]])
    Ry = np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])
    Rz = np.array([[np.cos(s), -np.sin(s), 0], [np.sin(s), np.cos(s), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _omega(theta):
    """Body rates = Omega(theta) theta_dot for ZYX Euler angles, written here (works on complex)."""
    f, t = theta[0], theta[1]
    return np.array([[1, 0, -np.sin(t)], [0, np.cos(f), np.sin(f) * np.cos(t)], [0, -np.sin(f), np.cos(f) * np.cos(t)]])


def _pinocchio_accelerations(model, data, scenario, x, u, w):
    """(p_ddot, theta_ddot, q_ddot) from Pinocchio's ABA with a free-flyer base."""
    p, theta, q = x[0:3], x[3:6], x[6:9]
    p_dot, theta_dot, q_dot = x[9:12], x[12:15], x[15:18]
    R = _R(theta)
    quat = pin.Quaternion(R).coeffs()  # (x, y, z, w)
    v_body, omega = R.T @ p_dot, _omega(theta) @ theta_dot
    q_pin = np.concatenate([p, quat, q])
    v_pin = np.concatenate([v_body, omega, q_dot])
    tau = np.concatenate([np.array([0, 0, u[3]]) + R.T @ w[0:3], u[4:7] + w[6:9], u[0:3]])
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    # d_e acts at the end-effector, fixed at the tip of link 3 (in joint 3's frame): read from the
    # URDF's fixed mount, not from the toolkit's description.
    pin.forwardKinematics(model, data, q_pin, v_pin)
    R3 = data.oMi[model.getJointId("joint3")].rotation
    f_local = R3.T @ w[3:6]
    r = model.frames[model.getFrameId("end_effector_mount")].placement.translation
    fext[model.getJointId("joint3")] = pin.Force(f_local, np.cross(r, f_local))
    a = pin.aba(model, data, q_pin, v_pin, tau, fext)
    v_dot, omega_dot, q_ddot = a[0:3], a[3:6], a[6:9]
    p_ddot = R @ (v_dot + np.cross(omega, v_body))  # Pinocchio's is the spatial acceleration
    h = 1e-30  # complex step: d/dt Omega(theta) theta_dot, exact to rounding
    omega_dot_of_rates = (_omega(theta + 1j * h * theta_dot) @ theta_dot).imag / h
    theta_ddot = np.linalg.solve(_omega(theta), omega_dot - omega_dot_of_rates)
    return np.concatenate([p_ddot, theta_ddot, q_ddot])


def _scenario(name: str):
    """The shipped scenario; "hanging+links" is the hanging arm with the truth scenario's links."""
    if name == "hanging+links":
        return replace(am.load_scenario("hanging"), links=am.load_scenario("truth").links)
    return am.load_scenario(name)


@pytest.mark.parametrize("name", ["truth", "default", "hanging", "hanging+links"])
def test_link_plant_equals_pinocchio(name, tmp_path, rng):
    scenario = replace(_scenario(name), rotors=None, sensing=None)
    path = tmp_path / "vehicle.urdf"
    path.write_text(to_urdf(scenario))
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    model.gravity.linear = np.array([0.0, 0.0, -scenario.plant.g])
    data = model.createData()
    worst = 0.0
    for _ in range(20):
        x = np.concatenate(
            [
                rng.uniform(-1, 1, 3),
                rng.uniform(-0.6, 0.6, 3),
                scenario.initial.nominal[6:9] + rng.uniform(-0.4, 0.4, 3),
                rng.uniform(-1, 1, 3),
                rng.uniform(-1, 1, 3),
                rng.uniform(-1, 1, 3),
            ]
        )
        u = np.concatenate([rng.uniform(-0.5, 0.5, 3), [rng.uniform(5, 15)], rng.uniform(-0.2, 0.2, 3)])
        w = rng.uniform(-0.5, 0.5, 9)
        x_dot, _, _ = am.truth_plant_rhs(np.concatenate([x, np.zeros(4)]), u, w, scenario)
        expected = _pinocchio_accelerations(model, data, scenario, x, u, w)
        np.testing.assert_allclose(x_dot[0:9], x[9:18], rtol=0, atol=0)
        scale = np.abs(expected).max()
        worst = max(worst, np.abs(x_dot[9:18] - expected).max() / scale)
    print(f"{name}: largest relative difference from Pinocchio {worst:.2e}")
    assert worst < 1e-9, worst


def test_pinocchio_comparison_sees_a_moved_link_centre(tmp_path, rng):
    """The comparison can fail: Pinocchio given the hanging arm with link 2's centre moved by 5 % of
    its length disagrees with the toolkit's plant far above the tolerance."""
    scenario = replace(_scenario("hanging+links"), rotors=None, sensing=None)
    com = np.array(scenario.links.com)
    com[1] += 0.05
    path = tmp_path / "moved.urdf"
    path.write_text(to_urdf(replace(scenario, links=replace(scenario.links, com=com))))
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    model.gravity.linear = np.array([0.0, 0.0, -scenario.plant.g])
    x = np.concatenate([np.zeros(6), scenario.initial.nominal[6:9], rng.uniform(-1, 1, 9)])
    u = np.concatenate([np.zeros(3), [10.0], np.zeros(3)])
    x_dot, _, _ = am.truth_plant_rhs(np.concatenate([x, np.zeros(4)]), u, np.zeros(9), scenario)
    expected = _pinocchio_accelerations(model, model.createData(), scenario, x, u, np.zeros(9))
    assert np.abs(x_dot[9:18] - expected).max() / np.abs(expected).max() > 1e-4
