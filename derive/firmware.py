"""The firmware controller units: generated/amcg_controller.{h,c} (double) and amcg32_controller.{h,c}.

Self-contained C99 that needs only libm: no heap, no mutable static state, reentrant. The
controller is the same SX function as the runtime's control_<saturation>, emitted in the unit's
precision (float constants and float math calls in amcg32_), wrapped in a step function that
checks its inputs and falls back to documented safe outputs.
"""

import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from derive import layout
from derive.c_emitter import DOUBLE, FLOAT, Precision, c_text, count_operations, emit_function
from derive.controllers import Controller


def params_fields(controller: Controller) -> tuple[str, ...]:
    """The fields of a unit's params struct, in order: plant, the controller's gains, limits."""
    return layout.PLANT + controller.gain_names + layout.LIMITS


# Below this |cos pitch| the Euler-rate map Omega^-1 amplifies gyro noise by more than 1000.
MIN_COS_PITCH = 1e-3

HEADER = """\
#ifndef {GUARD}
#define {GUARD}

#ifdef __cplusplus
extern "C" {{
#endif

/* Firmware controller "{ctrl}": {ctrl_doc}; saturation "{sat}".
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
  {PU}_ERR_INPUT_NOT_FINITE = 1,  /* a NaN or infinity in x or r{IN_STATES} */
  {PU}_ERR_BAD_PARAMS = 2,        /* a parameter not finite, or not positive where it must be (not v_c_min) */
  {PU}_ERR_OUTSIDE_Q = 3,         /* cond J(q) > K_Q, set Q (5), or J singular */
  {PU}_ERR_VC_LOW = 4,            /* |v_c| < v_c_min, bound (17): thrust direction undefined */
  {PU}_ERR_OUTPUT_NOT_FINITE = 5, /* the control itself overflowed */
  {PU}_ERR_VC_DOWN = 6,           /* v_c points down (|theta_c| >= pi/2): (18) would flip the attitude */
  {PU}_ERR_EULER_SINGULAR = 7{STATE_COMMA}     /* |cos pitch| < {PU}_MIN_COS_PITCH: ZYX Euler rates undefined */\
{STATE_ERROR}
}};

/* Plant parameters (Table 2), the controller's gains and the limits. */
typedef struct {{
{FIELDS}
}} {P}_params;

/* X-macro over the fields of {P}_params, in order: X(M) X(J_xx) ... (to fill them from a table). */
#define {PU}_PARAMS_FIELDS(X) {XFIELDS}

/* The values of {DEFAULTS_FROM}. */
void {P}_params_default({P}_params *p);
/* The SHA-256 of the scenario file those values come from: a unit written from another version
 * of the file is stale. */
#define {PU}_SCENARIO_SHA256 "{SCENARIO_SHA256}"

/* {PU}_OK, or {PU}_ERR_BAD_PARAMS when a parameter is unusable. */
int {P}_params_check(const {P}_params *p);
{STATE_DECL}
/* One controller evaluation; returns {PU}_OK or an error code (u then holds the safe output{KEPT}). */
int {P}_controller_step(const {P}_params *p, {STATE_ARG}const {P}_real x[{NX}], const {P}_real r[{NR}], \
{DT_ARG}{P}_real u[{NU}]);

/* The same, also writing the diagnostics: p_e (3), p_e_dot (3), cond J, |v_c|, theta_c (3). */
int {P}_controller_step_diagnostics(const {P}_params *p, {STATE_ARG}const {P}_real x[{NX}], const {P}_real r[{NR}],
                                   {DT_ARG}{P}_real u[{NU}], {P}_real diagnostics[{ND}]);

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
static int check_inputs(const {P}_params *p, {STATE_ARG_CONST}const {P}_real x[{NX}], \
const {P}_real r[{NR}]{DT_PARAM}) {{
  if (!all_finite(x, {NX}) || !all_finite(r, {NR}){STATE_FINITE}) return {PU}_ERR_INPUT_NOT_FINITE;{DT_CHECK}
  return {P}_params_check(p);
}}

static void safe_output(const {P}_params *p, {P}_real u[{NU}]) {{
  {P}_real hover = (p->M + p->m) * p->g;
  /* Element by element: a loop here becomes a call to memset, which is not libm. */
  {ZERO_TORQUES} = {ZERO};
  if (!isfinite(hover) || hover < {ZERO}) hover = {ZERO};
  u[{T}] = hover < p->T_max ? hover : (isfinite(p->T_max) && p->T_max > {ZERO} ? p->T_max : {ZERO});
}}

int {P}_controller_step_diagnostics(const {P}_params *p, {STATE_ARG}const {P}_real x[{NX}], const {P}_real r[{NR}],
                                   {DT_ARG}{P}_real u[{NU}], {P}_real diagnostics[{ND}]) {{
  /* A sum of all the inputs is finite unless one of them is NaN or infinite (or the sum
   * overflowed, which check_inputs clears): one test on the common path instead of {NCHECK}. */
  const {P}_real sum = {SUM};
  {P}_real u_sum;{C_DOT_DECL}
  int code;
  if (!(sum - sum == {ZERO}) || !params_positive(p){DT_FAST}) {{
    code = check_inputs(p, {STATE_PASS}x, r{DT_PASS});
    if (code != {PU}_OK) {{ safe_output(p, u); return code; }}
  }}
  {P}_control_eval({EVAL_ARGS});
  /* NaN fails both comparisons: a singular J (cond J = inf or NaN) is outside Q. */
  if (!(diagnostics[{COND}] <= p->K_Q)) {{ safe_output(p, u); return {PU}_ERR_OUTSIDE_Q; }}
  if (!(diagnostics[{VC}] >= p->v_c_min)) {{ safe_output(p, u); return {PU}_ERR_VC_LOW; }}
  /* theta_c = atan2(horizontal, vertical part of v_c): |theta_c| < pi/2 exactly when v_c points up. */
  if (!(diagnostics[{THC}] < {HALF_PI} && diagnostics[{THC}] > -{HALF_PI})) {{
    safe_output(p, u);
    return {PU}_ERR_VC_DOWN;
  }}
  u_sum = {USUM};
  if (!(u_sum - u_sum == {ZERO}) && !all_finite(u, {NU})) {{ safe_output(p, u); return {PU}_ERR_OUTPUT_NOT_FINITE; }}\
{STATE_UPDATE}
  return {PU}_OK;
}}

int {P}_controller_step(const {P}_params *p, {STATE_ARG}const {P}_real x[{NX}], const {P}_real r[{NR}], \
{DT_ARG}{P}_real u[{NU}]) {{
  {P}_real diagnostics[{ND}];
  return {P}_controller_step_diagnostics(p, {STATE_PASS}x, r, {DT_PASS_FIRST}u, diagnostics);
}}
{STATE_FUNCS}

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
    case {PU}_ERR_EULER_SINGULAR: return "Euler rates singular (pitch near +-pi/2)";{STATE_ERROR_NAME}
    default: return "unknown error";
  }}
}}
"""


def default_values(data: dict, controller: Controller) -> dict[str, float]:
    """Plant, gains and limits of a parsed scenario file, by the names of params_fields; a gain the
    file does not give takes the controller's declared default.

    derive/ runs before the compiled package exists, so it reads the TOML itself; the tests
    check the result against aerialmanip_cg.load_scenario (test_params_default_are_default_toml).
    """
    plant, gains, limits = data["plant"], data.get("gains", {}), data["limits"]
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
    values.update({g.name: gains.get(g.name, g.default) for g in controller.gains})
    values.update({k: limits[k] for k in layout.LIMITS})
    return {k: float(v) for k, v in values.items()}


def with_params(control: ca.Function, controller: Controller) -> ca.Function:
    """control(x, [c,] r, gains, plant, limits) as control(x, [c,] r, p), p the fields of the params
    struct in order (params_fields)."""
    fields = params_fields(controller)
    stateful = controller.n_states > 0
    x, r = ca.SX.sym("x", control.size1_in(0)), ca.SX.sym("r", len(layout.REFERENCE))
    c = ca.SX.sym("c", controller.n_states)
    p = ca.SX.sym("p", len(fields))
    view = {name: p[i] for i, name in enumerate(fields)}
    block = lambda names: ca.vertcat(*(view[n] for n in names))  # noqa: E731
    state = [c] if stateful else []
    outs = control(x, *state, r, block(controller.gain_names), block(layout.PLANT), block(layout.LIMITS))
    names = ["u", "diagnostics"] + (["c_dot"] if stateful else [])
    ins, in_names = [x, *state, r, p], ["x", *(["c"] if stateful else []), "r", "p"]
    return ca.Function("control", ins, list(outs), in_names, names)


def _gain_checks(controller: Controller, lit) -> list[str]:
    """The C conditions that hold for every admissible gain (its declared range)."""
    out = []
    for g in controller.gains:
        out.append(f"p->{g.name} {'>=' if g.low_closed else '>'} {lit(g.low)}")
        if math.isfinite(g.high):
            out.append(f"p->{g.name} <= {lit(g.high)}")
    return out


def _state_text(controller: Controller, prefix: str, precision: Precision) -> dict[str, str]:
    """The unit's text that a controller with states adds: the state struct the caller owns, the
    time step, and the sampled update c <- clip(c + dt c_dot, -limit, limit) of
    derive/closed_loop.sampled_update."""
    P, PU, lit = prefix, prefix.upper(), precision.literal
    n = controller.n_states
    if n == 0:
        keys = "STATE_DECL STATE_ARG STATE_ARG_CONST DT_ARG DT_PARAM STATE_FINITE DT_CHECK C_DOT_DECL"
        keys += " DT_FAST STATE_PASS DT_PASS DT_PASS_FIRST STATE_UPDATE STATE_FUNCS STATE_COMMA STATE_ERROR"
        keys += " STATE_ERROR_NAME KEPT"
        out = dict.fromkeys(keys.split(), "")
        out["EVAL_ARGS"] = "x, r, p, u, diagnostics"
        out["IN_STATES"] = ""
        return out
    names = ", ".join(f"{st.name} [{st.unit}]" for st in controller.states)
    limits = ", ".join(sorted({st.limit for st in controller.states}))
    update = "\n".join(
        f"  v = s->c[{i}] + dt * c_dot[{i}];\n"
        f"  s->c[{i}] = v > p->{st.limit} ? p->{st.limit} : (v < -p->{st.limit} ? -p->{st.limit} : v);"
        for i, st in enumerate(controller.states)
    )
    return {
        "STATE_DECL": f"""
/* The controller's states: {names}, each kept in [-limit, limit] ({limits}) by anti-windup.
 * The caller owns them: {P}_state_reset before the first step (and after any safe output it
 * does not want integrated on). Each successful step advances them by dt, the time to the next
 * step (the control period): c <- clip(c + dt c_dot). A step that fails leaves them as they were. */
#define {PU}_N_CONTROLLER_STATE {n}
typedef struct {{
  {P}_real c[{n}];
}} {P}_state;

/* Every state to zero. */
void {P}_state_reset({P}_state *s);
""",
        "STATE_ARG": f"{P}_state *s, ",
        "STATE_ARG_CONST": f"const {P}_state *s, ",
        "DT_ARG": f"{P}_real dt, ",
        "DT_PARAM": f", {P}_real dt",
        "STATE_FINITE": f" || !all_finite(s->c, {n})",
        "DT_CHECK": f"\n  if (!(dt >= {lit(0.0)})) return {PU}_ERR_BAD_STEP;",
        "C_DOT_DECL": f"\n  {P}_real c_dot[{n}], v;",
        "DT_FAST": f" || !(dt >= {lit(0.0)})",
        "STATE_PASS": "s, ",
        "DT_PASS": ", dt",
        "DT_PASS_FIRST": "dt, ",
        "STATE_UPDATE": "\n" + update,
        "STATE_FUNCS": f"""
void {P}_state_reset({P}_state *s) {{
  int i;
  for (i = 0; i < {n}; ++i) s->c[i] = {lit(0.0)};
}}
""",
        "STATE_COMMA": ",",
        "STATE_ERROR": f"\n  {PU}_ERR_BAD_STEP = 8            /* dt negative or not finite */",
        "STATE_ERROR_NAME": f'\n    case {PU}_ERR_BAD_STEP: return "bad time step";',
        "KEPT": ", the states are kept",
        "EVAL_ARGS": "x, s->c, r, p, u, diagnostics, c_dot",
        "IN_STATES": ", or in the states",
    }


def write_unit(
    control: ca.Function,
    rates: ca.Function,
    controller: Controller,
    saturation: str,
    defaults: "UnitDefaults",
    precision: Precision,
    prefix: str,
    banner: str,
    out_dir: Path,
) -> None:
    fields = params_fields(controller)
    emitted = emit_function(
        with_params(control, controller),
        f"{prefix}_control_eval",
        precision,
        storage="static ",
        struct_inputs={"p": (f"{prefix}_params", fields)},
        restrict=True,
    )
    rates_code = emit_function(rates, f"{prefix}_rates_eval", precision, storage="static ").code
    lit = precision.literal
    defaults_from, values = defaults.source, defaults.values
    positive = [f"p->{n} > {lit(0.0)}" for n in ("M", "J_xx", "J_yy", "J_zz", "m", "l1", "l2", "l3", "g")]
    positive += _gain_checks(controller, lit) + [f"p->{n} > {lit(0.0)}" for n in ("T_max", "K_Q")]
    summed = [f"x[{i}]" for i in range(len(layout.STATE))] + [f"r[{i}]" for i in range(len(layout.REFERENCE))]
    summed += [f"s->c[{i}]" for i in range(controller.n_states)] + (["dt"] if controller.n_states else [])
    summed += [f"p->{n}" for n in fields]
    subst = {
        "P": prefix,
        "PU": prefix.upper(),
        "GUARD": f"{prefix.upper()}_CONTROLLER_H",
        "real": precision.real,
        "ctrl": controller.name,
        "ctrl_doc": c_text(controller.description),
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
        "FIELDS": "\n".join(f"  {prefix}_real {n};" for n in fields),
        "XFIELDS": " ".join(f"X({n})" for n in fields),
        "ONE": lit(1.0),
        "DEFAULTS_FROM": c_text(defaults_from),
        "SCENARIO_SHA256": defaults.sha256,
        "DEFAULTS": "\n".join(f"  p->{n} = {lit(values[n])};" for n in fields),
        "POSITIVE": _wrapped(positive + [f"p->v_c_min >= {lit(0.0)}"], " && ", 6),
        "FINITE": ", ".join(f"p->{n}" for n in fields),
        "SUM": _wrapped(summed, " + ", 10),
        "NCHECK": len(summed),
        "USUM": " + ".join(f"u[{i}]" for i in range(len(layout.INPUT))),
        "BODY": emitted.code,
        "RATES": rates_code,
        "MIN_COS": lit(MIN_COS_PITCH),
        "COS": "cos" + precision.math_suffix,
        **_state_text(controller, prefix, precision),
    }
    (out_dir / f"{prefix}_controller.h").write_text(banner + "\n" + HEADER.format(**subst))
    (out_dir / f"{prefix}_controller.c").write_text(banner + "\n" + SOURCE.format(**subst))


def _wrapped(terms: list[str], operator: str, per_line: int) -> str:
    """terms joined by a binary operator, per_line to a line."""
    lines = [operator.join(terms[i : i + per_line]) for i in range(0, len(terms), per_line)]
    return f"\n     {operator.rstrip()} ".join(lines)


@dataclass(frozen=True)
class UnitDefaults:
    """What a unit's params_default holds: the values (params_fields), the saturation, where they
    come from (for its comment) and the SHA-256 of that scenario file."""

    source: str
    sha256: str
    saturation: str
    values: dict[str, float]


def file_defaults(scenario: Path, controller: Controller) -> UnitDefaults:
    """The defaults of a scenario file as make codegen reads it (derive/ runs before the compiled
    package exists): its values, and the declared gains it does not give."""
    raw = scenario.read_bytes()
    data = tomllib.loads(raw.decode())
    gains_from = "" if all(g.name in data.get("gains", {}) for g in controller.gains) else " and the declared gains"
    return UnitDefaults(
        f"{scenario.parent.name}/{scenario.name}{gains_from}",
        hashlib.sha256(raw).hexdigest(),
        data.get("gains", {}).get("saturation", "quadratic"),
        default_values(data, controller),
    )


def write_firmware(
    functions: dict[str, ca.Function],
    controller: Controller,
    defaults: UnitDefaults,
    banner,
    prefixes: tuple[str, str],
    out_dir: Path,
) -> None:
    """Both units (double, float: their prefixes) of the controller, with the saturation and the
    parameter defaults given."""
    control = functions[f"control_{defaults.saturation}"]
    rates = functions["euler_rates"]
    for precision, prefix in zip((DOUBLE, FLOAT), prefixes, strict=True):
        write_unit(
            control,
            rates,
            controller,
            defaults.saturation,
            defaults,
            precision,
            prefix,
            banner(precision, defaults.saturation),
            out_dir,
        )
