"""Gain verification and tuning: the paper's sufficient conditions with the bounds their proofs
need, evidence from the linearized loop and from runs, maps of admissible gains, and a search
for gains that pass.

Modules, in the order they import one another: bounds, conditions, feasibility, stability,
suggestions, report, maps, verify, tune.
"""

from aerialmanip_cg.gains.report import Report, format_report
from aerialmanip_cg.gains.tune import TuneResult, tune
from aerialmanip_cg.gains.verify import verify_gains

__all__ = ["Report", "TuneResult", "format_report", "tune", "verify_gains"]
