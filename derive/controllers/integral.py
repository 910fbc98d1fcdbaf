"""The paper's law with integral action on the UAV position error.

xi_dot = p - p*, each axis clamped to |xi| <= xi_max (anti-windup: the integrator stops where it
would pass the clamp). k_I xi is added to the UAV position error inside the innermost saturation
of (19):

    kappa = lambda2 sigma(k2/lambda2 (p_dot + lambda1 sigma(k1/lambda1 (p - p* + k_I xi)))).

Why the paper's bounded-force arguments still hold: (10) and (21) bound the arm's and the UAV's
feedback by the saturation levels alone, |kappa_bar_i| <= eps_bar lambda2* and |kappa_i| <= eps
lambda2*, for any argument of the saturations. The integral enters only an argument, so every bound
on the total force (v_c of (13), |v_c| >= v of (17), the (21) margin sqrt(3) lambda2* eps < M g)
holds unchanged, with the paper's gains. The clamp adds nothing to those bounds; it keeps the
integrator from winding up while the loop is saturated (past |k_I xi| = lambda1/k1 the inner
saturation ignores it). What integral action changes is the steady state: a constant force the
model misses (a wrong mass, the wind's mean) is taken up by xi, not by a UAV position error that
the arm must absorb, as long as it is below the saturation level eps lambda2* per axis.

The default k_I. The UAV loop linearized at the default gains (sigma'(0) = 2, quadratic),
M s^3 + 2 k2 s^2 + 4 k1 k2 s + 4 k1 k2 k_I with k1 = eps k1*, k2 = eps k2*, is Hurwitz for
k_I < 2 k2 / M = 19 1/s, and k_I = 0.3 would put the integral's pair at -0.5 +- 0.2i. But the runs
that fail under wind and model error (campaigns/wind_and_model_error.toml) leave Q in the first
3 s, while the UAV is still closing its initial offset: an integrator that fast winds up on that
offset and overshoots: with xi_max = 0.5 m s it failed 3,032 runs of 10,000, the paper's 2,334.
On a separate seed of that campaign (3,000 runs each), k_I = 0.01, 0.03, 0.05 and 0.1 failed 642,
615, 617 and 660 runs against the paper's 664: k_I = 0.03 (a time constant of about 30 s) takes up
the slow offset without feeding the transient. xi_max = 2 m s gives k_I xi up to 6 cm, past the
5 cm at which the inner saturation already drives the outer one to its level eps lambda2*: the
integral can supply the whole of it, and no more is of use.
"""

from derive.controllers import Controller, Gain, LawInputs, LawOutput, State
from derive.controllers.paper import GAINS as PAPER_GAINS
from derive.controllers.paper import paper_law

GAINS = PAPER_GAINS + (
    Gain("k_I", "1/s", 0.03, low_closed=True, doc="integral gain: k_I xi joins the UAV position error"),
    Gain("xi_max", "m s", 2.0, doc="anti-windup bound of each integrator, |xi| <= xi_max"),
)
STATES = tuple(State(f"xi_{axis}", "m s", "xi_max", f"integral of p_{axis} - p*_{axis}") for axis in "xyz")


def integral_law(inputs: LawInputs) -> LawOutput:
    """The paper's law with k_I xi inside (19); xi_dot = p - p*."""
    paper = paper_law(inputs, uav_offset=inputs.gains["k_I"] * inputs.c)
    return LawOutput(paper.u, paper.diagnostics, inputs.bm.x[0:3] - inputs.r[9:12])


CONTROLLER = Controller(
    name="integral",
    description="the paper's law with integral action on the UAV position, inside the saturations",
    gains=GAINS,
    states=STATES,
    law=integral_law,
)
