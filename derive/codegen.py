"""Write generated/: the runtime core (double) and the firmware controller units (double, float).

Run as ``python -m derive.codegen [--out DIR]`` (``make codegen``). The output depends only
on derive/ and the pinned CasADi and SymPy versions: no dates, no hashes, no set order.
"""

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import sympy as sp

from derive import arms, layout
from derive.arms import LENGTHS, ArmDescription
from derive.c_emitter import (
    DOUBLE,
    Precision,
    Signature,
    count_operations,
    emit_function,
    emit_lane_function,
    lane_math_declarations,
)
from derive.closed_loop import (
    closed_loop,
    n_closed_loop_params,
    paper_plant,
    reference,
    reference_derivatives,
    rk4_step,
    rk4_step_sampled,
    rotor_command,
    split_params,
    truth_rhs,
    truth_rk4_step,
    truth_rk4_step_sampled,
    wind,
)
from derive.controller import control
from derive.dynamics import LagrangianModel, derive_model
from derive.firmware import write_firmware
from derive.links import link_frames
from derive.plant import BoundModel, link_plant
from derive.rotors import mix
from derive.saturation import SATURATIONS

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "scenarios" / "default.toml"
# The modules the generated C comes from (urdf_import writes arm descriptions, not C).
SOURCES = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "derive").glob("*.py") if p.name != "urdf_import.py")


@dataclass(frozen=True)
class Generated:
    name: str
    function: ca.Function
    doc: str


def _fn(name: str, ins: dict[str, ca.SX], outs: dict[str, ca.SX]) -> ca.Function:
    return ca.Function(
        name, list(ins.values()), [ca.densify(o) for o in outs.values()], list(ins), list(outs), {"cse": True}
    )


def _symbols():
    return (
        ca.SX.sym("x", 18),
        ca.SX.sym("u", 7),
        ca.SX.sym("w", 9),
        ca.SX.sym("plant", len(layout.PLANT)),
        ca.SX.sym("gains", len(layout.GAINS)),
        ca.SX.sym("limits", len(layout.LIMITS)),
        ca.SX.sym("r", 13),
    )


def body_rates(model: LagrangianModel) -> tuple[dict[str, ca.SX], dict[str, ca.SX]]:
    """Euler rates from gyro rates, theta_dot = Omega^-1(theta) omega, from the Omega of the model,
    with |cos pitch| (Omega^-1 is singular where it vanishes)."""
    theta, omega = ca.SX.sym("theta", 3), ca.SX.sym("omega", 3)
    x = ca.vertcat(ca.SX.zeros(3), theta, ca.SX.zeros(12))
    bm = BoundModel(model, x, ca.SX.zeros(7), ca.SX.zeros(9), ca.SX.zeros(len(layout.PLANT)))
    theta_dot = ca.mtimes(bm.sx(model.kinematics.Omega_inv), omega)
    return {"theta": theta, "omega": omega}, {"theta_dot": theta_dot, "cos_pitch": ca.fabs(ca.cos(theta[1]))}


def drawing(model: LagrangianModel) -> tuple[dict[str, ca.SX], dict[str, ca.SX]]:
    """The points an animation draws, from the same kinematics as the model: the arm's base p_b,
    its shoulder (after link 1), its elbow (after link 2) and the end-effector, inertial, and R."""
    x, plant = ca.SX.sym("x", 18), ca.SX.sym("plant", len(layout.PLANT))
    bm = BoundModel(model, x, ca.SX.zeros(7), ca.SX.zeros(9), plant)
    s = model.symbols
    lengths = {n: s.param(n) for n in LENGTHS}
    joints = [joint for _, joint, _ in link_frames(model.description, s.q, lengths, s.p_b)]
    R = bm.R
    points = [x[0:3] + ca.mtimes(R, bm.sx(v)) for v in joints] + [bm.p_e()]
    return {"x": x, "plant": plant}, {"points": ca.vertcat(*points), "R": R}


def runtime_functions(model: LagrangianModel) -> list[Generated]:
    """Every function of the runtime core, in a fixed order."""
    out: list[Generated] = []

    def add(name: str, ins: dict[str, ca.SX], outs: dict[str, ca.SX], doc: str) -> None:
        out.append(Generated(name, _fn(name, ins, outs), doc))

    x, u, w, plant, gains, limits, r = _symbols()
    bm = BoundModel(model, x, u, w, plant)
    add(
        "plant_rhs",
        {"x": x, "u": u, "w": w, "plant": plant},
        {"x_dot": bm.rhs(), "health": ca.vertcat(bm.cond_J, ca.fabs(ca.cos(x[4])))},
        "Model (4) as derived: x_dot = f(x, u, w); health = (cond J, |cos pitch|).",
    )
    add(
        "euler_rates",
        *body_rates(model),
        "theta_dot = Omega(theta)^-1 omega, omega in the body frame (4c).",
    )
    add(
        "drawing",
        *drawing(model),
        "For figures: the arm's base, shoulder, elbow and end-effector (inertial), R(theta).",
    )
    q = ca.SX.sym("q", 3)
    arm = BoundModel(model, ca.vertcat(ca.SX.zeros(6), q, ca.SX.zeros(9)), u, w, plant)
    add(
        "arm",
        {"q": q, "plant": plant},
        {"f_kin": arm.f_kin, "J": arm.J, "cond_J": arm.cond_J},
        "Arm kinematics: f_kin(q), J(q) (column-major), cond J = sigma_max / sigma_min.",
    )
    t, h = ca.SX.sym("t"), ca.SX.sym("h")
    params = ca.SX.sym("params", n_closed_loop_params())
    ref = ca.SX.sym("reference", len(layout.REFERENCE_PARAMS))
    blocks = split_params(params)
    add(
        "signals",
        {"t": t, "params": params},
        {"r": reference(t, blocks["reference_params"]), "w": wind(t, blocks["wind"])},
        "Reference r(t) and wind w(t) from the closed-loop parameter vector (for external loops).",
    )
    p, v, a, j = reference_derivatives(t, ref)
    add(
        "reference_derivatives",
        {"t": t, "reference": ref},
        {"p": p, "v": v, "a": a, "jerk": j},
        "The end-effector reference p_e*(t) and its derivatives up to the third (Assumption 3.1).",
    )
    steppers = (
        ("cl_rk4", rk4_step, "One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step."),
        (
            "cl_rk4_sampled",
            rk4_step_sampled,
            "One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h).",
        ),
    )
    links_fn = link_plant(model)
    links = ca.SX.sym("links", len(layout.LINKS))
    rotors = ca.SX.sym("rotors", len(layout.ROTORS))
    add(
        "link_plant_rhs",
        {"x": x, "u": u, "w": w, "plant": plant, "links": links},
        {"x_dot": links_fn(x, u, w, plant, links)},
        "The simulated plant with massive links (derive/links.py): x_dot = f(x, u, w, plant, links).",
    )
    command, saturated = mix(u[3], u[4:7], rotors)
    add(
        "rotor_mixer",
        {"u": u, "rotors": rotors},
        {"command": command, "saturated": saturated},
        "The mixer: rotor thrust commands for (T, tau) = u[3:7], and 1 where it saturated.",
    )
    x_truth = ca.SX.sym("x", len(layout.TRUTH_STATE))
    truth_blocks = {"plant": plant, "links": links, "rotors": rotors}
    command, saturated = rotor_command(u, rotors)
    add(
        "truth_plant_rhs",
        {"x": x_truth, "u": u, "w": w, "plant": plant, "links": links, "rotors": rotors},
        {
            "x_dot": truth_rhs(links_fn, x_truth, u, command, w, truth_blocks),
            "command": command,
            "saturated": saturated,
        },
        "The whole simulated plant, links and rotors, on (state, rotor thrusts) for the command u.",
    )
    plants = {"paper": paper_plant(model), "links": links_fn}
    y = ca.SX.sym("y", 18)
    for sat_name, sigma in SATURATIONS.items():
        s = ca.SX.sym("s")
        add(
            f"saturation_{sat_name}",
            {"s": s},
            {"sigma": sigma(s), "slope": ca.jacobian(sigma(s), s)},
            f"The {sat_name} saturation function and its derivative.",
        )
        ctrl_model = BoundModel(model, x, ca.SX.zeros(7), ca.SX.zeros(9), plant)
        ctrl = control(ctrl_model, r, gains, limits, sigma)
        add(
            f"control_{sat_name}",
            {"x": x, "r": r, "gains": gains, "plant": plant, "limits": limits},
            {"u": ctrl.u, "diagnostics": ctrl.diagnostics},
            f"Controller (6)-(25) with the {sat_name} saturation.",
        )
        cl = closed_loop(model, t, x, params, sigma)
        add(
            f"cl_rhs_{sat_name}",
            {"t": t, "x": x, "params": params},
            {"x_dot": cl.x_dot, "u": cl.u, "w": cl.w, "r": cl.r, "diagnostics": cl.diagnostics},
            "Closed loop at (t, x) with reference and wind evaluated inside.",
        )
        for name, stepper, doc in steppers:
            x_next, first = stepper(model, t, h, x, params, sigma)
            add(
                f"{name}_{sat_name}",
                {"t": t, "h": h, "x": x, "params": params},
                {"x_next": x_next, "u": first.u, "w": first.w, "r": first.r, "diagnostics": first.diagnostics},
                doc,
            )
        for variant, plant_fn in plants.items():
            truth_outputs = ("u", "w", "r", "diagnostics", "rotor_command", "saturated")
            x_next, first = truth_rk4_step(model, plant_fn, t, h, x_truth, params, sigma)
            add(
                f"truth_{variant}_rk4_{sat_name}",
                {"t": t, "h": h, "x": x_truth, "params": params},
                {"x_next": x_next, **{k: getattr(first, k) for k in truth_outputs}},
                f"One RK4 step of the closed loop on the truth plant ({variant} arm, rotors): signals at the start.",
            )
            x_next, first = truth_rk4_step_sampled(model, plant_fn, t, h, x_truth, y, params, sigma)
            add(
                f"truth_{variant}_rk4_sampled_{sat_name}",
                {"t": t, "h": h, "x": x_truth, "y": y, "params": params},
                {"x_next": x_next, **{k: getattr(first, k) for k in truth_outputs}},
                f"One RK4 step on the truth plant ({variant} arm, rotors), the control from the measurement y, held.",
            )
        x_dot = BoundModel(model, x, ctrl.u, w, plant).rhs()
        add(
            f"closed_loop_{sat_name}",
            {"x": x, "r": r, "w": w, "plant": plant, "gains": gains, "limits": limits},
            {"x_dot": x_dot, "u": ctrl.u, "diagnostics": ctrl.diagnostics},
            "Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given.",
        )
        add(
            f"cl_jacobian_{sat_name}",
            {"x": x, "r": r, "w": w, "plant": plant, "gains": gains, "limits": limits},
            {"A": ca.jacobian(x_dot, x)},
            "Exact d x_dot / d x of the closed loop with r and w frozen (column-major 18x18).",
        )
    return out


def _banner(title: str, precision: Precision, functions: list[Generated], extra_sources: tuple[str, ...] = ()) -> str:
    counts = "".join(
        ["\n * Operations per call (arithmetic and math, after common-subexpression elimination):"]
        + [f"\n *   {g.name}: {count_operations(g.function)}" for g in functions]
        if functions
        else []
    )
    sources = "\n".join(f" *   {s}" for s in SOURCES + list(extra_sources))
    return f"""/*
 * {title}
 *
 * GENERATED FILE: DO NOT EDIT. Regenerate with `make codegen` (python -m derive.codegen).
 * Generated from:
{sources}
 * Tools: CasADi {ca.__version__}, SymPy {sp.__version__}. Precision: {precision.real}.{counts}
 */
"""


@dataclass(frozen=True)
class Target:
    """Where one arm's C goes. The first arm of arms.SHIPPED (the paper's) keeps the names it has
    always had, amcg_* in amcg_model.{h,c}, amcg_lanes.c and the firmware units amcg_controller and
    amcg32_controller, so that code built on them keeps building; arm A's are amcg_A_*, in
    amcg_A_model.{h,c}, amcg_A_lanes.c, amcg_A_controller and amcg32_A_controller."""

    arm: ArmDescription
    first: bool

    @property
    def prefix(self) -> str:
        return "amcg_" if self.first else f"amcg_{self.arm.name}_"

    @property
    def model(self) -> str:
        return f"{self.prefix}model"

    @property
    def lanes(self) -> str:
        return f"{self.prefix}lanes"

    @property
    def firmware(self) -> tuple[str, str]:
        return ("amcg", "amcg32") if self.first else (f"amcg_{self.arm.name}", f"amcg32_{self.arm.name}")

    @property
    def source(self) -> str:
        return f"arms/{self.arm.name}.toml"

    def title(self, what: str) -> str:
        """A file's title line; the first arm's files keep theirs unchanged."""
        return f"aerialmanip-cg {what}." if self.first else f"aerialmanip-cg {what}, arm '{self.arm.name}'."


def _layout_c() -> tuple[str, str]:
    blocks = [
        ("state", layout.STATE),
        ("input", layout.INPUT),
        ("disturbance", layout.DISTURBANCE),
        ("reference", layout.REFERENCE),
        ("plant", layout.PLANT),
        ("gains", layout.GAINS),
        ("limits", layout.LIMITS),
        ("reference_params", layout.REFERENCE_PARAMS),
        ("wind", layout.WIND),
        ("links", layout.LINKS),
        ("rotors", layout.ROTORS),
        ("rotor_state", layout.ROTOR_STATE),
        ("truth_state", layout.TRUTH_STATE),
        ("diagnostics", layout.DIAGNOSTICS),
        ("closed_loop_params", layout.CLOSED_LOOP_PARAMS),
    ]
    decl = ["/* Vector layouts (derive/layout.py), by name. */"]
    defs = []
    for name, names in blocks:
        decl.append(f"#define AMCG_N_{name.upper()} {len(names)}")
        if name != "closed_loop_params":
            # Entry names keep their case (M and m are both plant entries).
            decl += [f"#define AMCG_{name.upper()}_{n} {i}" for i, n in enumerate(names)]
        entries = ", ".join(f'"{n}"' for n in names)
        defs.append(f"static const char *const amcg_names_{name}[] = {{{entries}}};")
    start = 0
    for name, names in layout.CLOSED_LOOP_BLOCKS:
        decl.append(f"#define AMCG_CLOSED_LOOP_{name.upper()}_OFFSET {start}")
        start += len(names)
    table = ",\n".join(f'  {{"{n}", {len(v)}, amcg_names_{n}}}' for n, v in blocks)
    defs.append(f"const amcg_layout amcg_layouts[] = {{\n{table}\n}};")
    defs.append(f"const int amcg_n_layouts = {len(blocks)};")
    return "\n".join(decl), "\n".join(defs)


def _registry(sigs: list[Signature], target: Target) -> str:
    out = []
    for sig in sigs:
        args = [f"in[{i}]" for i in range(len(sig.inputs))] + [f"out[{i}]" for i in range(len(sig.outputs))]
        out.append(
            f"static void {sig.name}_v(const double *const *in, double *const *out) {{\n"
            f"  {sig.name}({', '.join(args)});\n}}"
        )
        ins = ", ".join(str(n) for _, n in sig.inputs)
        outs = ", ".join(str(n) for _, n in sig.outputs)
        out.append(f"static const int {sig.name}_in[] = {{{ins}}};\nstatic const int {sig.name}_out[] = {{{outs}}};")
    rows = ",\n".join(
        f'  {{"{s.name.removeprefix(target.prefix)}", {len(s.inputs)}, {len(s.outputs)}, '
        f"{s.name}_in, {s.name}_out, {s.name}_v}}"
        for s in sigs
    )
    out.append(f"const amcg_function {target.prefix}functions[] = {{\n{rows}\n}};")
    out.append(f"const int {target.prefix}n_functions = {len(sigs)};")
    return "\n\n".join(out)


RUNTIME_TYPES = """\
/* Uniform entry points, for bindings: in[i] and out[i] point to dense arrays. */
typedef void (*amcg_entry)(const double *const *in, double *const *out);
typedef struct {
  const char *name;
  int n_in, n_out;
  const int *in_sizes, *out_sizes;
  amcg_entry entry;
} amcg_function;
extern const amcg_function amcg_functions[];
extern const int amcg_n_functions;

typedef struct {
  const char *block;
  int size;
  const char *const *names;
} amcg_layout;

/* The lane variants of LANE_STEPS (amcg_lanes.c, compiled once per instruction set with
 * AMCG_LANES lanes): the same entry shape, every array [element][AMCG_LANES]. */
typedef struct {
  const char *name;
  amcg_entry entry;
} amcg_lane_function;
extern const amcg_layout amcg_layouts[];
extern const int amcg_n_layouts;"""


def write_runtime(functions: list[Generated], target: Target, out_dir: Path) -> None:
    """The arm's runtime functions. The first arm's header also holds the layouts and the types
    every arm's functions share; another arm's includes it."""
    emitted = [emit_function(g.function, f"{target.prefix}{g.name}", DOUBLE) for g in functions]
    protos = "\n".join(f"/* {g.doc} */\n{e.prototype};" for g, e in zip(functions, emitted, strict=True))
    guard = f"{target.model.upper()}_H"
    banner = _banner(
        target.title("runtime core: plant, controller, closed loop (double)"),
        DOUBLE,
        functions,
        (target.source,),
    )
    if target.first:
        layout_decl, layout_defs = _layout_c()
        n_params = f"#define AMCG_N_CLOSED_LOOP_PARAMS {n_closed_loop_params()}"
        shared = f"{layout_decl}\n{n_params}\n\n{protos}\n\n{RUNTIME_TYPES}"
    else:
        layout_defs = ""
        shared = (
            f'#include "amcg_model.h"\n\n{protos}\n\n'
            f"extern const amcg_function {target.prefix}functions[];\nextern const int {target.prefix}n_functions;"
        )
    header = f"""{banner}
#ifndef {guard}
#define {guard}

#ifdef __cplusplus
extern "C" {{
#endif

{shared}

#ifdef __cplusplus
}}
#endif

#endif
"""
    source = "\n".join(
        [
            banner,
            f'#include <math.h>\n#include "{target.model}.h"\n',
            *[e.code for e in emitted],
            _registry([e.signature for e in emitted], target),
            *([layout_defs] if layout_defs else []),
            "",
        ]
    )
    (out_dir / f"{target.model}.h").write_text(header)
    (out_dir / f"{target.model}.c").write_text(source)


# The steps campaigns run, generated in lane form too (write_lanes).
LANE_STEPS = ("cl_rk4", "cl_rk4_sampled")


def write_lanes(functions: list[Generated], target: Target, out_dir: Path) -> None:
    """amcg_lanes.c: LANE_STEPS of every saturation over AMCG_LANES runs at once. The file is not
    compiled alone: amcg_lane_arms.c includes every arm's, and aerialmanip_cg/_native/lanes_<isa>.c
    includes that with AMCG_LANES, the instruction set and AMCG_LANE_ISA(name), which names each
    registry for that set. The lane math is declared once, in the first arm's file."""
    lane = [g for g in functions if g.name.rsplit("_", 1)[0] in LANE_STEPS]
    emitted = [emit_lane_function(g.function, f"{target.prefix}{g.name}_lanes", "AMCG_LANES") for g in lane]
    wrappers = []
    for e in emitted:
        n_in = len(e.signature.inputs)
        args = [f"(const double (*)[AMCG_LANES])in[{i}]" for i in range(n_in)]
        args += [f"(double (*)[AMCG_LANES])out[{i}]" for i in range(len(e.signature.outputs))]
        wrappers.append(
            f"static void {e.signature.name}_v(const double *const *in, double *const *out) {{\n"
            f"  {e.signature.name}({', '.join(args)});\n}}"
        )
    rows = ",\n".join(f'  {{"{g.name}", {target.prefix}{g.name}_lanes_v}}' for g in lane)
    banner = _banner(
        target.title("lane core: closed-loop steps over AMCG_LANES runs"),
        DOUBLE,
        lane,
        (target.source,),
    )
    text = "\n".join(
        [
            banner,
            "#ifndef AMCG_LANES",
            '#error "included by aerialmanip_cg/_native/lanes_<isa>.c, which sets AMCG_LANES"',
            "#endif",
            f'#include <math.h>\n#include "{target.model}.h"\n',
            *([lane_math_declarations(), ""] if target.first else []),
            *[e.code for e in emitted],
            "\n\n".join(wrappers),
            "",
            f"const amcg_lane_function AMCG_LANE_ISA({target.prefix}lane_functions)[] = {{\n{rows}\n}};",
            f"const int AMCG_LANE_ISA({target.prefix}n_lane_functions) = {len(lane)};",
            "",
        ]
    )
    (out_dir / f"{target.lanes}.c").write_text(text)


def _c_numbers(values) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def write_arms(targets: list[Target], out_dir: Path) -> None:
    """amcg_arms.{h,c}: every arm the core serves, with its description (derive/arms.py), its
    function table and, in amcg_lane_arms.c, its lane table per instruction set."""
    banner = _banner(
        "aerialmanip-cg arms: the registry of every arm's generated functions.",
        DOUBLE,
        [],
        tuple(t.source for t in targets),
    )
    includes = "\n".join(f'#include "{t.model}.h"' for t in targets)
    header = f"""{banner}
#ifndef AMCG_ARMS_H
#define AMCG_ARMS_H

{includes}

/* An arm (derive/arms.py): joint i turns about axes[i] (in frame i-1, the body frame for i = 0),
 * link i points along directions[i] (in frame i) with the plant length lengths[i] ("l1".."l3");
 * seed is the joint pose inverse kinematics starts from. */
typedef struct {{
  const char *name, *description;
  double axes[3][3], directions[3][3], seed[3];
  const char *lengths[3];
  const amcg_function *functions;
  const int *n_functions;
}} amcg_arm_info;
extern const amcg_arm_info amcg_arms[];
extern const int amcg_n_arms;

/* One arm's lane table, for one instruction set (amcg_lane_arms.c). */
typedef struct {{
  const char *arm;
  const amcg_lane_function *functions;
  const int *n_functions;
}} amcg_lane_arm;

#endif
"""
    rows = []
    for t in targets:
        a = t.arm
        lengths = ", ".join(f'"{n}"' for n in a.lengths)
        rows.append(
            f'  {{"{a.name}", "{a.description}",\n'
            f"   {{{', '.join(_c_numbers(v) for v in a.axes)}}},\n"
            f"   {{{', '.join(_c_numbers(v) for v in a.directions)}}},\n"
            f"   {_c_numbers(a.seed)},\n"
            f"   {{{lengths}}},\n"
            f"   {t.prefix}functions, &{t.prefix}n_functions}}"
        )
    source = (
        f'{banner}\n#include "amcg_arms.h"\n\nconst amcg_arm_info amcg_arms[] = {{\n'
        + ",\n".join(rows)
        + f"\n}};\nconst int amcg_n_arms = {len(targets)};\n"
    )
    lane_rows = ",\n".join(
        f'  {{"{t.arm.name}", AMCG_LANE_ISA({t.prefix}lane_functions), &AMCG_LANE_ISA({t.prefix}n_lane_functions)}}'
        for t in targets
    )
    lane_includes = "\n".join(f'#include "{t.lanes}.c"' for t in targets)
    lanes = (
        f"{banner}\n#ifndef AMCG_LANES\n"
        '#error "included by aerialmanip_cg/_native/lanes_<isa>.c, which sets AMCG_LANES"\n'
        f'#endif\n#include "amcg_arms.h"\n{lane_includes}\n\n'
        f"const amcg_lane_arm AMCG_LANE_ISA(amcg_lane_arms)[] = {{\n{lane_rows}\n}};\n"
        f"const int AMCG_LANE_ISA(amcg_n_lane_arms) = {len(targets)};\n"
    )
    (out_dir / "amcg_arms.h").write_text(header)
    (out_dir / "amcg_arms.c").write_text(source)
    (out_dir / "amcg_lane_arms.c").write_text(lanes)


def scenario_of(target: Target) -> Path:
    """The scenario whose values the arm's firmware units carry as defaults."""
    return DEFAULT_SCENARIO if target.first else ROOT / "scenarios" / f"{target.arm.name}.toml"


def write_arm(target: Target, out_dir: Path) -> None:
    """Every file of one arm: runtime core, lane core and firmware units."""
    functions = runtime_functions(derive_model(target.arm))
    write_runtime(functions, target, out_dir)
    write_lanes(functions, target, out_dir)
    by_name = {g.name: g for g in functions}
    scenario = scenario_of(target)
    source = f"{scenario.relative_to(ROOT).as_posix()} (amcg_params_default)"
    write_firmware(
        {name: g.function for name, g in by_name.items()},
        scenario,
        lambda precision, saturation: _banner(
            target.title("firmware controller unit"),
            precision,
            [by_name[f"control_{saturation}"], by_name["euler_rates"]],
            (target.source, source),
        ),
        target.firmware,
        out_dir,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "generated", help="output folder")
    parser.add_argument("--arm", action="append", help="write this arm's files only (repeatable; default: all)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    targets = [Target(arm, k == 0) for k, arm in enumerate(arms.shipped())]
    unknown = set(args.arm or ()) - {t.arm.name for t in targets}
    if unknown:
        parser.error(f"no arm {sorted(unknown)} in derive.arms.SHIPPED {list(arms.SHIPPED)}")
    write_arms(targets, args.out)
    for target in targets:
        if args.arm is None or target.arm.name in args.arm:
            write_arm(target, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
