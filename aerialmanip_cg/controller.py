"""control: a scenario's controller (the paper's (6)-(25) by default), evaluated by the compiled core."""

import numpy as np
from numpy.typing import ArrayLike

from aerialmanip_cg import _core
from aerialmanip_cg.core import (
    DEFAULT_ARM,
    FUNCTIONS,
    LAYOUTS,
    as_rows,
    batch_size,
    cached_pack,
    call,
    controller_states,
    index,
    pack_checks,
)
from aerialmanip_cg.plant import SINGULAR_COND_J, STATE_LAYOUT, plant_vector
from aerialmanip_cg.scenario import Gains, Limits, Plant

COND_J = index("diagnostics", "cond_J")
V_C = index("diagnostics", "v_c_norm")
THETA_C = slice(index("diagnostics", "phi_c"), index("diagnostics", "psi_c") + 1)
N_DIAGNOSTICS = len(LAYOUTS["diagnostics"])
# Each pair's control function by (arm, controller, saturation).
_CONTROL = {
    tuple(name.split("/", 2)[:2]) + (name.rsplit("/control_", 1)[1],): i
    for name, (i, _, _) in FUNCTIONS.items()
    if "/control_" in name
}
_CHECKS = pack_checks([(1, COND_J, 0.0, SINGULAR_COND_J)])
REFERENCE_LAYOUT = "r = (p_e* (3), p_e*' (3), p_e*'' (3), p* (3), psi*)"


_NO_LIMITS = Limits()


def _controller_of(gains: Gains) -> str:
    """The controller whose gains these are; TypeError for anything but a Gains."""
    if not isinstance(gains, Gains):
        raise TypeError(f"gains must be an aerialmanip_cg.Gains, got {type(gains).__name__}")
    return type(gains).controller


def controller_vectors(gains: Gains, limits: Limits | None) -> tuple[np.ndarray, np.ndarray]:
    """Packed gains and limits, cached on the (immutable) objects."""
    _controller_of(gains)
    return cached_pack(gains, "gains"), cached_pack(limits or _NO_LIMITS, "limits")


def control_with_diagnostics(
    x: ArrayLike,
    r: ArrayLike,
    gains: Gains,
    plant: Plant,
    limits: Limits | None = None,
    arm: str = DEFAULT_ARM,
    c: ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(u, diagnostics) of the controller whose gains these are, on the arm, each one row or a
    batch; diagnostics as in derive/layout.py DIAGNOSTICS. c holds the controller's own states
    (core.controller_states; zero when None)."""
    controller = _controller_of(gains)
    stateless = not controller_states(controller)
    if stateless and c is not None and np.size(c):
        raise ValueError(f"controller '{controller}' has no states, got c of size {np.size(c)}")
    one_row = type(x) is np.ndarray and x.ndim == 1 and type(r) is np.ndarray and r.ndim == 1
    if stateless and one_row:  # straight to the core, without the batch's bookkeeping
        g, lim = controller_vectors(gains, limits)
        u, diag = np.empty(7), np.empty(N_DIAGNOSTICS)
        index = _CONTROL[arm, controller, gains.saturation]
        try:
            if _core.call(index, 1, (x, r, g, plant_vector(plant), lim), (u, diag), _CHECKS, 2) < 0:
                return u, diag
        except (TypeError, ValueError, BufferError):
            pass  # not float64, not contiguous or not the right size: the general path says which
    return _evaluate(x, r, gains, plant, limits, arm, c)[:2]


def _evaluate(
    x: ArrayLike, r: ArrayLike, gains: Gains, plant: Plant, limits: Limits | None, arm: str, c: ArrayLike | None
) -> tuple[np.ndarray, ...]:
    """(u, diagnostics) of the controller, and c_dot for one with states, each one row or a batch."""
    controller = _controller_of(gains)
    names = controller_states(controller)
    g, lim = controller_vectors(gains, limits)
    rows = [("x", as_rows("x", x, 18, STATE_LAYOUT))]
    if names:
        layout = f"c = ({', '.join(names)})"
        rows.append(("c", as_rows("c", np.zeros(len(names)) if c is None else c, len(names), layout)))
    rows.append(("r", as_rows("r", r, 13, REFERENCE_LAYOUT)))
    n = batch_size(rows)
    inputs = [a for _, a in rows] + [g, plant_vector(plant), lim]
    outputs, bad = call(f"control_{gains.saturation}", n, inputs, _CHECKS, len(rows), arm=arm, controller=controller)
    if bad >= 0:
        for name, a in rows:
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} has non-finite entries")
        diag = outputs[1]
        raise ValueError(
            f"singular arm pose at row {bad}: cond J = {diag[bad, COND_J]:.3g}; the controller needs J invertible"
        )
    single = np.ndim(x) == 1 and np.ndim(r) == 1 and (c is None or np.ndim(c) == 1)
    return tuple(o[0] for o in outputs) if single else tuple(outputs)


def controller_rates(
    x: ArrayLike,
    c: ArrayLike,
    r: ArrayLike,
    gains: Gains,
    plant: Plant,
    limits: Limits | None = None,
    arm: str = DEFAULT_ARM,
) -> np.ndarray:
    """c_dot, the rate of the controller's own states before anti-windup (derive/controllers/)."""
    if not controller_states(_controller_of(gains)):
        raise ValueError(f"controller '{_controller_of(gains)}' has no states")
    return _evaluate(x, r, gains, plant, limits, arm, c)[2]


def control(
    x: ArrayLike,
    r: ArrayLike,
    gains: Gains,
    plant: Plant,
    limits: Limits | None = None,
    arm: str = DEFAULT_ARM,
    c: ArrayLike | None = None,
) -> np.ndarray:
    """u = (tau_q, T, tau): for the paper's controller, of (6), (18), (23); T limited to
    [0, T_max] when limits are given."""
    return control_with_diagnostics(x, r, gains, plant, limits, arm, c)[0]
