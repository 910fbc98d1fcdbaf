"""control: the paper's controller (6)-(25), evaluated by the compiled core."""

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
    index,
    pack_checks,
)
from aerialmanip_cg.plant import SINGULAR_COND_J, STATE_LAYOUT, plant_vector
from aerialmanip_cg.scenario import Gains, Limits, Plant

COND_J = index("diagnostics", "cond_J")
V_C = index("diagnostics", "v_c_norm")
THETA_C = slice(index("diagnostics", "phi_c"), index("diagnostics", "psi_c") + 1)
N_DIAGNOSTICS = len(LAYOUTS["diagnostics"])
_CONTROL = {
    (arm, name.removeprefix(f"{arm}/control_")): i
    for arm in ARMS
    for name, (i, _, _) in FUNCTIONS.items()
    if name.startswith(f"{arm}/control_")
}
_CHECKS = pack_checks([(1, COND_J, 0.0, SINGULAR_COND_J)])
REFERENCE_LAYOUT = "r = (p_e* (3), p_e*' (3), p_e*'' (3), p* (3), psi*)"


_NO_LIMITS = Limits()


def controller_vectors(gains: Gains, limits: Limits | None) -> tuple[np.ndarray, np.ndarray]:
    """Packed gains and limits, cached on the (immutable) objects."""
    if not isinstance(gains, Gains):
        raise TypeError(f"gains must be an aerialmanip_cg.Gains, got {type(gains).__name__}")
    return cached_pack(gains, "gains"), cached_pack(limits or _NO_LIMITS, "limits")


def control_with_diagnostics(
    x: ArrayLike, r: ArrayLike, gains: Gains, plant: Plant, limits: Limits | None = None, arm: str = DEFAULT_ARM
) -> tuple[np.ndarray, np.ndarray]:
    """(u, diagnostics) of the arm's controller, each one row or a batch; diagnostics as in
    derive/layout.py DIAGNOSTICS."""
    g, lim = controller_vectors(gains, limits)
    params = plant_vector(plant)
    index = _CONTROL[arm, gains.saturation]
    if type(x) is np.ndarray and x.ndim == 1 and type(r) is np.ndarray and r.ndim == 1:
        u, diag = np.empty(7), np.empty(N_DIAGNOSTICS)
        try:
            if _core.call(index, 1, (x, r, g, params, lim), (u, diag), _CHECKS, 2) < 0:
                return u, diag
        except (TypeError, ValueError, BufferError):
            pass  # not float64, not contiguous or not the right size: the general path says which
    rows = [("x", as_rows("x", x, 18, STATE_LAYOUT)), ("r", as_rows("r", r, 13, REFERENCE_LAYOUT))]
    n = batch_size(rows)
    inputs = [rows[0][1], rows[1][1], g, params, lim]
    (u, diag), bad = call(f"control_{gains.saturation}", n, inputs, _CHECKS, 2, arm=arm)
    if bad >= 0:
        for name, a in rows:
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} has non-finite entries")
        raise ValueError(
            f"singular arm pose at row {bad}: cond J = {diag[bad, COND_J]:.3g}; the controller needs J invertible"
        )
    single = np.ndim(x) == 1 and np.ndim(r) == 1
    return (u[0], diag[0]) if single else (u, diag)


def control(
    x: ArrayLike, r: ArrayLike, gains: Gains, plant: Plant, limits: Limits | None = None, arm: str = DEFAULT_ARM
) -> np.ndarray:
    """u = (tau_q, T, tau) of (6), (18), (23); T limited to [0, T_max] when limits are given."""
    return control_with_diagnostics(x, r, gains, plant, limits, arm)[0]
