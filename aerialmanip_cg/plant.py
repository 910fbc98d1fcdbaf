"""plant_rhs: model (4) as derived (derive/dynamics.py); truth_plant_rhs: the simulated truth
plant (docs/truth_plant.md); both evaluated by the compiled core."""

import numpy as np
from numpy.typing import ArrayLike

from aerialmanip_cg import _core
from aerialmanip_cg.core import (
    ARMS,
    DEFAULT_ARM,
    FUNCTIONS,
    LAYOUTS,
    as_rows,
    batch_size,
    cached_pack,
    call,
    function,
    pack,
    pack_checks,
    qualified,
)
from aerialmanip_cg.scenario import Plant, Rotors, Scenario

STATE_LAYOUT = "x = (p, theta, q, p_dot, theta_dot, q_dot)"
INPUT_LAYOUT = "u = (tau_q (3), T, tau (3))"
DISTURBANCE_LAYOUT = "w = (d (3), d_e (3), d_omega (3))"
# Beyond this cond J the solve with J loses more than half of double precision.
SINGULAR_COND_J = 1e8
SINGULAR_COS_PITCH = 1e-8


_PLANT_RHS = {arm: FUNCTIONS[qualified("plant_rhs", arm)][0] for arm in ARMS}
# Rows are rejected in C unless 0 <= cond J <= SINGULAR_COND_J and |cos pitch| >= SINGULAR_COS_PITCH.
_CHECKS = pack_checks([(1, 0, 0.0, SINGULAR_COND_J), (1, 1, SINGULAR_COS_PITCH, 1.0)])


def plant_vector(plant: Plant) -> np.ndarray:
    """The packed parameter vector of plant."""
    if not isinstance(plant, Plant):
        raise TypeError(f"plant must be an aerialmanip_cg.Plant, got {type(plant).__name__}")
    return cached_pack(plant, "plant")


def plant_rhs(x: ArrayLike, u: ArrayLike, w: ArrayLike, plant: Plant, arm: str = DEFAULT_ARM) -> np.ndarray:
    """x_dot = f(x, u, w) of the Lagrangian model of the arm; one vector or a batch (n, 18).

    Raises ValueError for a wrong shape, a non-finite input, or a state where the model is
    singular (J(q) singular; pitch at +-pi/2).
    """
    params = plant_vector(plant)
    if type(x) is np.ndarray and x.ndim == 1 and type(u) is np.ndarray and type(w) is np.ndarray:
        x_dot, health = np.empty(18), np.empty(2)
        try:
            index = _PLANT_RHS[arm] if arm in _PLANT_RHS else function("plant_rhs", arm)[0]
            if _core.call(index, 1, (x, u, w, params), (x_dot, health), _CHECKS, 3) < 0:
                return x_dot
        except (TypeError, ValueError, BufferError):
            pass  # not float64, not contiguous or not the right size: the general path says which
    rows = [
        ("x", as_rows("x", x, 18, STATE_LAYOUT)),
        ("u", as_rows("u", u, 7, INPUT_LAYOUT)),
        ("w", as_rows("w", w, 9, DISTURBANCE_LAYOUT)),
    ]
    n = batch_size(rows)
    (x_dot, health), bad = call("plant_rhs", n, [a for _, a in rows] + [params], _CHECKS, 3, arm=arm)
    if bad >= 0:
        raise ValueError(_diagnose(rows, health))
    return x_dot[0] if all(np.ndim(v) == 1 for v in (x, u, w)) else x_dot


def _diagnose(rows, health: np.ndarray) -> str:
    for name, a in rows:
        bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
        if bad.size:
            return f"{name} has non-finite entries (row {bad[0]})"
    cond = health[:, 0]
    bad = np.flatnonzero(~(cond <= SINGULAR_COND_J))
    if bad.size:
        q = rows[0][1][min(bad[0], rows[0][1].shape[0] - 1), 6:9]
        return (
            f"singular arm pose at row {bad[0]}: cond J = {cond[bad[0]]:.3g} at q = {np.round(q, 6).tolist()} "
            "(J(q) is singular there: for the paper's arm, elbow straight or end-effector on the joint-1 axis)"
        )
    bad = np.flatnonzero(~(health[:, 1] >= SINGULAR_COS_PITCH))
    if bad.size:
        return f"pitch at +-pi/2 at row {bad[0]}: the ZYX Euler rates are singular there"
    return "the model produced non-finite values"


TRUTH_STATE_LAYOUT = "x = (p, theta, q, p_dot, theta_dot, q_dot, rotor thrusts f_1..f_4)"


def truth_blocks(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The packed links and rotors blocks of a scenario; zeros for massless links and the
    placeholder rotor block when a table is absent (the plant then takes (T, tau) as commanded)."""
    s = scenario
    links = (
        pack("links", s.links.values(s.link_lengths, s.link_directions))
        if s.links is not None
        else np.zeros(len(LAYOUTS["links"]))
    )
    rotors = cached_pack(s.rotors, "rotors") if s.rotors is not None else pack("rotors", Rotors.absent())
    return links, rotors


def truth_plant_rhs(
    x: ArrayLike, u: ArrayLike, w: ArrayLike, scenario: Scenario
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x_dot, rotor commands, saturated) of the scenario's truth plant: its links ([plant.links])
    and rotors ([rotors]) with the mixer, for the controller's command u; one vector or a batch.

    x has 22 entries, the state and the four rotor thrusts (N; their derivatives are zero without
    [rotors]). saturated is 1 where the mixer limited a rotor. Kane's equations with the links'
    masses (derive/links.py); with massless links this is model (4) (plant_rhs).
    """
    links, rotors = truth_blocks(scenario)
    rows = [
        ("x", as_rows("x", x, len(LAYOUTS["truth_state"]), TRUTH_STATE_LAYOUT)),
        ("u", as_rows("u", u, 7, INPUT_LAYOUT)),
        ("w", as_rows("w", w, 9, DISTURBANCE_LAYOUT)),
    ]
    n = batch_size(rows)
    for name, a in rows:
        bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
        if bad.size:
            raise ValueError(f"{name} has non-finite entries (row {bad[0]})")
    (x_dot, command, saturated), _ = call(
        "truth_plant_rhs", n, [a for _, a in rows] + [plant_vector(scenario.plant), links, rotors], arm=scenario.arm
    )
    if not np.all(np.isfinite(x_dot)):
        raise ValueError("the truth plant produced non-finite values (a singular arm pose or pitch at +-pi/2)")
    if all(np.ndim(v) == 1 for v in (x, u, w)):
        return x_dot[0], command[0], saturated[0, 0]
    return x_dot, command, saturated[:, 0]
