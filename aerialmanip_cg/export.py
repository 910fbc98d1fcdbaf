"""Writing a run to disk: results.npz, results.csv (units in the header), summary.json (strict JSON:
non-finite figures are null, with a note)."""

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aerialmanip_cg.core import CONTROLLERS, LAYOUTS
from aerialmanip_cg.files import atomic_write, atomic_write_with, write_json

if TYPE_CHECKING:
    from aerialmanip_cg.simulation import Result

UNITS = {
    "state": ("m",) * 3 + ("rad",) * 6 + ("m/s",) * 3 + ("rad/s",) * 6,
    "input": ("N m",) * 3 + ("N",) + ("N m",) * 3,
    "disturbance": ("N",) * 6 + ("N m",) * 3,
    "reference": ("m",) * 3 + ("m/s",) * 3 + ("m/s^2",) * 3 + ("m",) * 3 + ("rad",),
    "diagnostics": ("m",) * 3 + ("m/s",) * 3 + ("1", "N") + ("rad",) * 3,
}


def _named(reference: str | dict) -> str:
    """An arm as results.npz names it: a name or path, or an arm table as JSON (animation.py)."""
    import json

    return json.dumps(reference) if isinstance(reference, dict) else reference


def result_arrays(result: "Result") -> dict[str, np.ndarray]:
    """The arrays of results.npz; params is the closed-loop parameter vector of the run (its
    entries named by aerialmanip_cg.core.closed_loop_names of its controller), arm and controller
    name its pair (a shipped name, or the absolute path of a user's file), so the run can be redrawn."""
    from aerialmanip_cg import pairs
    from aerialmanip_cg.simulation import closed_loop_params

    return {
        "params": closed_loop_params(result.scenario),
        "arm": np.array(_named(pairs.reference("arm", result.scenario.arm))),
        "controller": np.array(pairs.reference("controller", result.scenario.controller)),
        "t": result.t,
        "x": result.x,
        "u": result.u,
        "w": result.w,
        "r": result.r,
        "p_e": result.p_e,
        "diagnostics": result.diagnostics,
        **_truth_arrays(result),
    }


def _truth_arrays(result: "Result") -> dict[str, np.ndarray]:
    """The extra outputs the run has: the truth plant's rotor thrusts and commands and
    measurements, the controller's own states, and the air at the vehicle."""
    arrays = {
        "rotors": result.rotors,
        "rotor_commands": result.rotor_commands,
        "measured": result.measured,
        "controller_states": result.controller_states,
        "air": result.air,
    }
    return {k: v for k, v in arrays.items() if v is not None}


def csv_header(result: "Result | None" = None) -> list[str]:
    """Column names with units: t, x, u, w, r, diagnostics, then the extra outputs that result
    has (rotor thrusts f_k, commands f_cmd_k, measured state y_<name>, controller states)."""
    cols = ["t [s]"]
    for block in ("state", "input", "disturbance", "reference", "diagnostics"):
        cols += [f"{n} [{u}]" for n, u in zip(LAYOUTS[block], UNITS[block], strict=True)]
    extra = _truth_arrays(result) if result is not None else {}
    if "rotors" in extra:
        cols += [f"{n} [N]" for n in LAYOUTS["rotor_state"]]
        cols += [f"{n.replace('f_', 'f_cmd_')} [N]" for n in LAYOUTS["rotor_state"]]
    if "measured" in extra:
        cols += [f"y_{n} [{u}]" for n, u in zip(LAYOUTS["state"], UNITS["state"], strict=True)]
    if "controller_states" in extra:
        cols += [f"{st['name']} [{st['unit']}]" for st in CONTROLLERS[result.scenario.controller]["states"]]
    if "air" in extra:
        cols += [f"air_{a} [m/s]" for a in "xyz"]
    return cols


RESULT_FILES = ("results.npz", "results.csv", "summary.json")


def table(result: "Result") -> np.ndarray:
    """The columns of csv_header(result), a row per output time."""
    extra = list(_truth_arrays(result).values())
    return np.column_stack([result.t, result.x, result.u, result.w, result.r, result.diagnostics, *extra])


def write_results(result: "Result", summary: dict, out: Path) -> list[Path]:
    """Write the three data files into out, each atomically; returns their paths."""
    npz, csv, js = (out / name for name in RESULT_FILES)
    atomic_write_with(npz, lambda f: np.savez_compressed(f, **result_arrays(result)))
    text = io.StringIO()
    np.savetxt(text, table(result), delimiter=",", header=",".join(csv_header(result)), comments="", fmt="%.10g")
    atomic_write(csv, text.getvalue().encode())
    write_json(js, summary)
    return [npz, csv, js]
