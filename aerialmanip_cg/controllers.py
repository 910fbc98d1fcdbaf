"""What a controller module is written against (docs/extending.md): a module that defines
CONTROLLER, named in a scenario by its path (`controller = "my_law.py"`), imports these.

    from aerialmanip_cg.controllers import Controller, Gain, State, LawInputs, LawOutput, paper_law, PAPER_GAINS

A law is written in CasADi, once: the build cache generates the pair's C from it (the simulation,
the lane core, the firmware units). Building needs the `codegen` extra (CasADi and SymPy, pinned).
"""

try:
    from derive.controllers import Controller, Gain, LawInputs, LawOutput, State
    from derive.controllers.paper import GAINS as PAPER_GAINS
    from derive.controllers.paper import attitude_reference, nested_saturation, paper_law
except ImportError as exc:  # CasADi or SymPy missing
    raise ImportError(
        f"aerialmanip_cg.controllers needs the codegen extra ({exc.name} is missing): "
        "pip install 'aerialmanip-cg[codegen]'"
    ) from None

__all__ = [
    "PAPER_GAINS",
    "Controller",
    "Gain",
    "LawInputs",
    "LawOutput",
    "State",
    "attitude_reference",
    "nested_saturation",
    "paper_law",
]
