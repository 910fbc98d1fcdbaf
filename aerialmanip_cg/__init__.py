"""aerialmanip-cg: the aerial manipulator of Mimmo et al. (2020), generated into C.

Public API: load_scenario, plant_rhs, control, simulate, verify_gains, tune; the truth plant's
tables Links, Rotors, Sensing (docs/truth_plant.md); campaigns in aerialmanip_cg.campaign.
"""

from importlib.metadata import PackageNotFoundError, version

from aerialmanip_cg.controller import control
from aerialmanip_cg.gains import Report, TuneResult, tune, verify_gains
from aerialmanip_cg.plant import plant_rhs
from aerialmanip_cg.scenario import (
    Gains,
    Limits,
    Links,
    Plant,
    Rotors,
    Scenario,
    ScenarioError,
    Sensing,
    load_scenario,
)
from aerialmanip_cg.simulation import Result, Status, simulate

try:
    __version__ = version("aerialmanip-cg")
except PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "0+unknown"

__all__ = [
    "__version__",
    "Gains",
    "Limits",
    "Links",
    "Plant",
    "Report",
    "Result",
    "Rotors",
    "Scenario",
    "ScenarioError",
    "Sensing",
    "Status",
    "TuneResult",
    "control",
    "load_scenario",
    "plant_rhs",
    "simulate",
    "tune",
    "verify_gains",
]
