"""aerialmanip-cg: the aerial manipulator of Mimmo et al. (2020), generated into C.

Public API: load_scenario, plant_rhs, control, simulate, verify_gains, tune; the truth plant's
tables Links, Rotors, Sensing (docs/truth_plant.md); campaigns in aerialmanip_cg.campaign.

The names are imported when first used (PEP 562), so that `import aerialmanip_cg.cli` stays
light and a Ctrl-C while the command line starts is answered like any other.
"""

from importlib import import_module

# Each public name and the module it lives in.
_HOME = {
    "control": "aerialmanip_cg.controller",
    "Report": "aerialmanip_cg.gains",
    "TuneResult": "aerialmanip_cg.gains",
    "tune": "aerialmanip_cg.gains",
    "verify_gains": "aerialmanip_cg.gains",
    "plant_rhs": "aerialmanip_cg.plant",
    "truth_plant_rhs": "aerialmanip_cg.plant",
    "Gains": "aerialmanip_cg.scenario",
    "Limits": "aerialmanip_cg.scenario",
    "Links": "aerialmanip_cg.scenario",
    "Plant": "aerialmanip_cg.scenario",
    "Rotors": "aerialmanip_cg.scenario",
    "Scenario": "aerialmanip_cg.scenario",
    "ScenarioError": "aerialmanip_cg.scenario",
    "Sensing": "aerialmanip_cg.scenario",
    "load_scenario": "aerialmanip_cg.scenario",
    "Result": "aerialmanip_cg.simulation",
    "Status": "aerialmanip_cg.simulation",
    "simulate": "aerialmanip_cg.simulation",
}

__all__ = ["__version__", *_HOME]


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("aerialmanip-cg")
    except PackageNotFoundError:  # a source tree on sys.path without an install
        return "0+unknown"


def __getattr__(name: str):
    if name == "__version__":
        globals()[name] = value = _version()
        return value
    if name in _HOME:
        value = getattr(import_module(_HOME[name]), name)
        globals()[name] = value
        return value
    try:  # a submodule, as `import aerialmanip_cg` made them attributes before the names were lazy
        return import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":
            raise  # the submodule is there and needs something that is not
        raise AttributeError(f"module 'aerialmanip_cg' has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(__all__)
