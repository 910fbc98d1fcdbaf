"""The firmware controller units: generated/amcg_controller.{h,c} (double) and amcg32_controller.{h,c}.

Self-contained C99 that needs only libm: no heap, no mutable static state, reentrant. The
controller is the same SX function as the runtime's control_<saturation>, emitted in the unit's
precision (float constants and float math calls in amcg32_), wrapped in a step function that
checks its inputs and falls back to documented safe outputs.
"""

import math
import tomllib
from pathlib import Path

import casadi as ca

from derive import layout
from derive.c_emitter import DOUBLE, FLOAT, Precision, count_operations, emit_function

PARAMS = layout.PLANT + layout.GAINS + layout.LIMITS
# Below this |cos pitch| the Euler-rate map Omega^-1 amplifies gyro noise by more than 1000.
MIN_COS_PITCH = 1e-3

HEADER = """\
#ifndef {GUARD}
#define {GUARD}

#ifdef __cplusplus
extern "C" {{
#endif

/* Firmware controller of Mimmo et al. (2020), eqs. (6)-(25), saturation "{sat}".
 *
 * C99, libm only: no heap, no static mutable state, reentrant. SI units; inertial frame z up,
 * gravity -g e3; body thrust along +e3; theta = (roll, pitch, yaw) ZYX, R = Rz Ry Rx.
 *
 * x[{NX}] = p (3), theta (3), q (3), p_dot (3), theta_dot (3), q_dot (3)   [m, rad, m/s, rad/s]
 * r[{NR}] = p_e* (3), p_e*' (3), p_e*'' (3), p* (3), psi*                   [m, m/s, m/s^2, m, rad]
 * u[{NU}]  = tau_q (3) joint torques [N m], T thrust [N], tau (3) body torques [N m]
 *
 * {P}_controller_step returns {PU}_OK (0), or an error code; on error u holds the safe output:
 * tau_q = 0, tau = 0, T = min((M + m) g, T_max) (level hover thrust), never NaN or inf.
 * x, r, u, diagnostics and the parameters must not overlap one another (restrict pointers inside).
 * Compile without -ffast-math: the checks need IEEE NaN and infinity (an #error says so).
 */

typedef {real} {P}_real;

#define {PU}_N_STATE {NX}
#define {PU}_N_REFERENCE {NR}
#define {PU}_N_INPUT {NU}
#define {PU}_N_DIAGNOSTICS {ND}
/* Scalar temporaries of the controller evaluation (all on the stack, no work array). */
#define {PU}_CONTROLLER_N_TEMPORARIES {NT}
#define {PU}_CONTROLLER_OPERATIONS {NOPS}

enum {{
  {PU}_OK = 0,
  {PU}_ERR_INPUT_NOT_FINITE = 1,  /* a NaN or infinity in x or r */
  {PU}_ERR_BAD_PARAMS = 2,        /* a parameter not finite, or not positive where it must be (not v_c_min) */
  {PU}_ERR_OUTSIDE_Q = 3,         /* cond J(q) > K_Q, set Q (5), or J singular */
  {PU}_ERR_VC_LOW = 4,            /* |v_c| < v_c_min, bound (17): thrust direction undefined */
  {PU}_ERR_OUTPUT_NOT_FINITE = 5, /* the control itself overflowed */
  {PU}_ERR_VC_DOWN = 6,           /* v_c points down (|theta_c| >= pi/2): (18) would flip the attitude */
  {PU}_ERR_EULER_SINGULAR = 7     /* |cos pitch| < {PU}_MIN_COS_PITCH: ZYX Euler rates undefined */
}};

/* Plant parameters (Table 2), gains (Table 3 style) and limits. */
typedef struct {{
{FIELDS}
}} {P}_params;

/* X-macro over the fields of {P}_params, in order: X(M) X(J_xx) ... (to fill them from a table). */
#define {PU}_PARAMS_FIELDS(X) {XFIELDS}

/* The values of scenarios/default.toml. */
void {P}_params_default({P}_params *p);

/* {PU}_OK, or {PU}_ERR_BAD_PARAMS when a parameter is unusable. */
int {P}_params_check(const {P}_params *p);

/* One controller evaluation; returns {PU}_OK or an error code (u then holds the safe output). */
int {P}_controller_step(const {P}_params *p, const {P}_real x[{NX}], const {P}_real r[{NR}], {P}_real u[{NU}]);

/* The same, also writing the diagnostics: p_e (3), p_e_dot (3), cond J, |v_c|, theta_c (3). */
int {P}_controller_step_diagnostics(const {P}_params *p, const {P}_real x[{NX}], const {P}_real r[{NR}],
                                   {P}_real u[{NU}], {P}_real diagnostics[{ND}]);

/* Euler rates for the state from the gyros' body rates: theta_dot = Omega(theta)^-1 omega, the
 * inverse of omega = Omega(theta) theta_dot of (4c) (S(omega) = R^T R_dot), generated from the
 * model's own Omega. Returns {PU}_OK, {PU}_ERR_INPUT_NOT_FINITE, or {PU}_ERR_EULER_SINGULAR
 * when |cos pitch| < {PU}_MIN_COS_PITCH (theta_dot is then zero). */
#define {PU}_MIN_COS_PITCH {MIN_COS}
int {P}_theta_dot_from_body_rates(const {P}_real theta[3], const {P}_real omega[3], {P}_real theta_dot[3]);

/* A short name for an error code. */
const char *{P}_error_name(int code);

#ifdef __cplusplus
}}
#endif

#endif
"""

SOURCE = """\
#include <math.h>

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "the input and output checks rely on IEEE NaN and infinity: compile without -ffast-math"
#endif

#include "{P}_controller.h"

{BODY}
{RATES}
void {P}_params_default({P}_params *p) {{
{DEFAULTS}
}}

/* NaN fails every comparison, so a NaN parameter is caught here too. */
static int params_positive(const {P}_params *p) {{
  return {POSITIVE};
}}

/* What only amcg_params_check looks at, once: J_uav positive definite (Sylvester's criterion) and
 * K_Q >= 1, as load_scenario asks. The step needs neither to stay safe (the controller does not
 * use J_uav, and K_Q < 1 fails every step with the safe output), so it does not pay for them. */
static int params_consistent(const {P}_params *p) {{
  const {P}_real minor2 = p->J_xx * p->J_yy - p->J_xy * p->J_xy;
  const {P}_real det = p->J_xx * (p->J_yy * p->J_zz - p->J_yz * p->J_yz)
                     - p->J_xy * (p->J_xy * p->J_zz - p->J_yz * p->J_xz)
                     + p->J_xz * (p->J_xy * p->J_yz - p->J_yy * p->J_xz);
  return minor2 > {ZERO} && det > {ZERO} && p->K_Q >= {ONE};
}}

int {P}_params_check(const {P}_params *p) {{
  const {P}_real finite[] = {{{FINITE}}};
  unsigned i;
  for (i = 0; i < sizeof finite / sizeof finite[0]; ++i)
    if (!isfinite(finite[i])) return {PU}_ERR_BAD_PARAMS;
  return params_positive(p) && params_consistent(p) ? {PU}_OK : {PU}_ERR_BAD_PARAMS;
}}

static int all_finite(const {P}_real *v, int n) {{
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}}

/* The exact check, on the rare path where the sum of every input is not finite. */
static int check_inputs(const {P}_params *p, const {P}_real x[{NX}], const {P}_real r[{NR}]) {{
  if (!all_finite(x, {NX}) || !all_finite(r, {NR})) return {PU}_ERR_INPUT_NOT_FINITE;
  return {P}_params_check(p);
}}

static void safe_output(const {P}_params *p, {P}_real u[{NU}]) {{
  {P}_real hover = (p->M + p->m) * p->g;
  /* Element by element: a loop here becomes a call to memset, which is not libm. */
  {ZERO_TORQUES} = {ZERO};
  if (!isfinite(hover) || hover < {ZERO}) hover = {ZERO};
  u[{T}] = hover < p->T_max ? hover : (isfinite(p->T_max) && p->T_max > {ZERO} ? p->T_max : {ZERO});
}}

int {P}_controller_step_diagnostics(const {P}_params *p, const {P}_real x[{NX}], const {P}_real r[{NR}],
                                   {P}_real u[{NU}], {P}_real diagnostics[{ND}]) {{
  /* A sum of all the inputs is finite unless one of them is NaN or infinite (or the sum
   * overflowed, which check_inputs clears): one test on the common path instead of {NCHECK}. */
  const {P}_real sum = {SUM};
  {P}_real u_sum;
  int code;
  if (!(sum - sum == {ZERO}) || !params_positive(p)) {{
    code = check_inputs(p, x, r);
    if (code != {PU}_OK) {{ safe_output(p, u); return code; }}
  }}
  {P}_control_eval(x, r, p, u, diagnostics);
  /* NaN fails both comparisons: a singular J (cond J = inf or NaN) is outside Q. */
  if (!(diagnostics[{COND}] <= p->K_Q)) {{ safe_output(p, u); return {PU}_ERR_OUTSIDE_Q; }}
  if (!(diagnostics[{VC}] >= p->v_c_min)) {{ safe_output(p, u); return {PU}_ERR_VC_LOW; }}
  /* theta_c = atan2(horizontal, vertical part of v_c): |theta_c| < pi/2 exactly when v_c points up. */
  if (!(diagnostics[{THC}] < {HALF_PI} && diagnostics[{THC}] > -{HALF_PI})) {{
    safe_output(p, u);
    return {PU}_ERR_VC_DOWN;
  }}
  u_sum = {USUM};
  if (!(u_sum - u_sum == {ZERO}) && !all_finite(u, {NU})) {{ safe_output(p, u); return {PU}_ERR_OUTPUT_NOT_FINITE; }}
  return {PU}_OK;
}}

int {P}_controller_step(const {P}_params *p, const {P}_real x[{NX}], const {P}_real r[{NR}], {P}_real u[{NU}]) {{
  {P}_real diagnostics[{ND}];
  return {P}_controller_step_diagnostics(p, x, r, u, diagnostics);
}}

int {P}_theta_dot_from_body_rates(const {P}_real theta[3], const {P}_real omega[3], {P}_real theta_dot[3]) {{
  {P}_real cos_pitch;
  theta_dot[0] = theta_dot[1] = theta_dot[2] = {ZERO};
  if (!all_finite(theta, 3) || !all_finite(omega, 3)) return {PU}_ERR_INPUT_NOT_FINITE;
  cos_pitch = {COS}(theta[1]);
  if (!(cos_pitch >= {PU}_MIN_COS_PITCH || cos_pitch <= -{PU}_MIN_COS_PITCH)) return {PU}_ERR_EULER_SINGULAR;
  {P}_rates_eval(theta, omega, theta_dot, &cos_pitch);
  return {PU}_OK;
}}

const char *{P}_error_name(int code) {{
  switch (code) {{
    case {PU}_OK: return "ok";
    case {PU}_ERR_INPUT_NOT_FINITE: return "input not finite";
    case {PU}_ERR_BAD_PARAMS: return "bad parameters";
    case {PU}_ERR_OUTSIDE_Q: return "arm outside Q";
    case {PU}_ERR_VC_LOW: return "|v_c| below its bound";
    case {PU}_ERR_OUTPUT_NOT_FINITE: return "output not finite";
    case {PU}_ERR_VC_DOWN: return "v_c points down";
    case {PU}_ERR_EULER_SINGULAR: return "Euler rates singular (pitch near +-pi/2)";
    default: return "unknown error";
  }}
}}
"""


def default_values(data: dict) -> dict[str, float]:
    """Plant, gains and limits of a parsed scenario file, by the names of layout.PLANT/GAINS/LIMITS.

    derive/ runs before the compiled package exists, so it reads the TOML itself; the tests
    check the result against aerialmanip_cg.load_scenario (test_params_default_are_default_toml).
    """
    plant, gains, limits = data["plant"], data["gains"], data["limits"]
    J = plant["J_uav"]
    values = {
        "M": plant["M"],
        "J_xx": J[0][0],
        "J_xy": J[0][1],
        "J_xz": J[0][2],
        "J_yy": J[1][1],
        "J_yz": J[1][2],
        "J_zz": J[2][2],
        "m": plant["m"],
        "p_b_x": plant["p_b"][0],
        "p_b_y": plant["p_b"][1],
        "p_b_z": plant["p_b"][2],
        "l1": plant["l"][0],
        "l2": plant["l"][1],
        "l3": plant["l"][2],
        "g": plant.get("g", 9.81),
    }
    values.update({k: gains[k] for k in layout.GAINS})
    values.update({k: limits[k] for k in layout.LIMITS})
    return {k: float(v) for k, v in values.items()}


def with_params(control: ca.Function) -> ca.Function:
    """control(x, r, gains, plant, limits) as control(x, r, p), p the fields of amcg_params in order."""
    x, r = ca.SX.sym("x", control.size1_in(0)), ca.SX.sym("r", control.size1_in(1))
    p = ca.SX.sym("p", len(PARAMS))
    view = {name: p[i] for i, name in enumerate(PARAMS)}
    block = lambda names: ca.vertcat(*(view[n] for n in names))  # noqa: E731
    u, diagnostics = control(x, r, block(layout.GAINS), block(layout.PLANT), block(layout.LIMITS))
    return ca.Function("control", [x, r, p], [u, diagnostics], ["x", "r", "p"], ["u", "diagnostics"])


def write_unit(
    control: ca.Function,
    rates: ca.Function,
    saturation: str,
    defaults: dict[str, float],
    precision: Precision,
    prefix: str,
    banner: str,
    out_dir: Path,
) -> None:
    emitted = emit_function(
        with_params(control),
        f"{prefix}_control_eval",
        precision,
        storage="static ",
        struct_inputs={"p": (f"{prefix}_params", PARAMS)},
        restrict=True,
    )
    rates_code = emit_function(rates, f"{prefix}_rates_eval", precision, storage="static ").code
    lit = precision.literal
    positive = ("M", "J_xx", "J_yy", "J_zz", "m", "l1", "l2", "l3", "g") + layout.GAINS + ("T_max", "K_Q")
    summed = [f"x[{i}]" for i in range(len(layout.STATE))] + [f"r[{i}]" for i in range(len(layout.REFERENCE))]
    summed += [f"p->{n}" for n in PARAMS]
    subst = {
        "P": prefix,
        "PU": prefix.upper(),
        "GUARD": f"{prefix.upper()}_CONTROLLER_H",
        "real": precision.real,
        "sat": saturation,
        "NX": len(layout.STATE),
        "NR": len(layout.REFERENCE),
        "NU": len(layout.INPUT),
        "T": layout.INPUT.index("T"),
        "ZERO_TORQUES": " = ".join(f"u[{i}]" for i, name in enumerate(layout.INPUT) if name != "T"),
        "ND": len(layout.DIAGNOSTICS),
        "NT": emitted.n_temporaries,
        "NOPS": count_operations(control),
        "ZERO": lit(0.0),
        "COND": layout.DIAGNOSTICS.index("cond_J"),
        "VC": layout.DIAGNOSTICS.index("v_c_norm"),
        "THC": layout.DIAGNOSTICS.index("theta_c"),
        "HALF_PI": lit(math.pi / 2),
        "FIELDS": "\n".join(f"  {prefix}_real {n};" for n in PARAMS),
        "XFIELDS": " ".join(f"X({n})" for n in PARAMS),
        "ONE": lit(1.0),
        "DEFAULTS": "\n".join(f"  p->{n} = {lit(defaults[n])};" for n in PARAMS),
        "POSITIVE": _wrapped([f"p->{n} > {lit(0.0)}" for n in positive] + [f"p->v_c_min >= {lit(0.0)}"], " && ", 6),
        "FINITE": ", ".join(f"p->{n}" for n in PARAMS),
        "SUM": _wrapped(summed, " + ", 10),
        "NCHECK": len(summed),
        "USUM": " + ".join(f"u[{i}]" for i in range(len(layout.INPUT))),
        "BODY": emitted.code,
        "RATES": rates_code,
        "MIN_COS": lit(MIN_COS_PITCH),
        "COS": "cos" + precision.math_suffix,
    }
    (out_dir / f"{prefix}_controller.h").write_text(banner + "\n" + HEADER.format(**subst))
    (out_dir / f"{prefix}_controller.c").write_text(banner + "\n" + SOURCE.format(**subst))


def _wrapped(terms: list[str], operator: str, per_line: int) -> str:
    """terms joined by a binary operator, per_line to a line."""
    lines = [operator.join(terms[i : i + per_line]) for i in range(0, len(terms), per_line)]
    return f"\n     {operator.rstrip()} ".join(lines)


def write_firmware(
    functions: dict[str, ca.Function], scenario: Path, banner, prefixes: tuple[str, str], out_dir: Path
) -> None:
    """Both units (double, float: their prefixes), with the saturation and the parameter defaults of
    the scenario file."""
    data = tomllib.loads(scenario.read_text())
    saturation = data["gains"].get("saturation", "quadratic")
    control, defaults = functions[f"control_{saturation}"], default_values(data)
    rates = functions["euler_rates"]
    for precision, prefix in zip((DOUBLE, FLOAT), prefixes, strict=True):
        write_unit(control, rates, saturation, defaults, precision, prefix, banner(precision, saturation), out_dir)
