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

from derive import layout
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
from derive.kinematics import rot_y, rot_z
from derive.plant import BoundModel, link_plant
from derive.rotors import mix
from derive.saturation import SATURATIONS

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "scenarios" / "default.toml"
SOURCES = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "derive").glob("*.py"))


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
    q, p = model.symbols.x[6:9, 0], x[0:3]
    l1, l2 = (model.symbols.param(n) for n in ("l1", "l2"))
    p_b = sp.Matrix([model.symbols.param(n) for n in ("p_b_x", "p_b_y", "p_b_z")])
    shoulder = p_b + rot_z(q[0]) * sp.Matrix([0, 0, l1])
    elbow = shoulder + rot_z(q[0]) * rot_y(q[1]) * sp.Matrix([l2, 0, 0])
    R = bm.R
    points = [p + ca.mtimes(R, bm.sx(v)) for v in (p_b, shoulder, elbow)] + [bm.p_e()]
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
    counts = "\n".join(f" *   {g.name}: {count_operations(g.function)}" for g in functions)
    sources = "\n".join(f" *   {s}" for s in SOURCES + list(extra_sources))
    return f"""/*
 * {title}
 *
 * GENERATED FILE: DO NOT EDIT. Regenerate with `make codegen` (python -m derive.codegen).
 * Generated from:
{sources}
 * Tools: CasADi {ca.__version__}, SymPy {sp.__version__}. Precision: {precision.real}.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
{counts}
 */
"""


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


def _registry(sigs: list[Signature]) -> str:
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
        f'  {{"{s.name.removeprefix("amcg_")}", {len(s.inputs)}, {len(s.outputs)}, '
        f"{s.name}_in, {s.name}_out, {s.name}_v}}"
        for s in sigs
    )
    out.append(f"const amcg_function amcg_functions[] = {{\n{rows}\n}};")
    out.append(f"const int amcg_n_functions = {len(sigs)};")
    return "\n\n".join(out)


def write_runtime(functions: list[Generated], out_dir: Path) -> None:
    emitted = [emit_function(g.function, f"amcg_{g.name}", DOUBLE) for g in functions]
    layout_decl, layout_defs = _layout_c()
    protos = "\n".join(f"/* {g.doc} */\n{e.prototype};" for g, e in zip(functions, emitted, strict=True))
    header = f"""{_banner("aerialmanip-cg runtime core: plant, controller, closed loop (double).", DOUBLE, functions)}
#ifndef AMCG_MODEL_H
#define AMCG_MODEL_H

#ifdef __cplusplus
extern "C" {{
#endif

{layout_decl}
#define AMCG_N_CLOSED_LOOP_PARAMS {n_closed_loop_params()}

{protos}

/* Uniform entry points, for bindings: in[i] and out[i] point to dense arrays. */
typedef void (*amcg_entry)(const double *const *in, double *const *out);
typedef struct {{
  const char *name;
  int n_in, n_out;
  const int *in_sizes, *out_sizes;
  amcg_entry entry;
}} amcg_function;
extern const amcg_function amcg_functions[];
extern const int amcg_n_functions;

typedef struct {{
  const char *block;
  int size;
  const char *const *names;
}} amcg_layout;

/* The lane variants of LANE_STEPS (amcg_lanes.c, compiled once per instruction set with
 * AMCG_LANES lanes): the same entry shape, every array [element][AMCG_LANES]. */
typedef struct {{
  const char *name;
  amcg_entry entry;
}} amcg_lane_function;
extern const amcg_layout amcg_layouts[];
extern const int amcg_n_layouts;

#ifdef __cplusplus
}}
#endif

#endif
"""
    source = "\n".join(
        [
            _banner("aerialmanip-cg runtime core: plant, controller, closed loop (double).", DOUBLE, functions),
            '#include <math.h>\n#include "amcg_model.h"\n',
            *[e.code for e in emitted],
            _registry([e.signature for e in emitted]),
            layout_defs,
            "",
        ]
    )
    (out_dir / "amcg_model.h").write_text(header)
    (out_dir / "amcg_model.c").write_text(source)


# The steps campaigns run, generated in lane form too (write_lanes).
LANE_STEPS = ("cl_rk4", "cl_rk4_sampled")


def write_lanes(functions: list[Generated], out_dir: Path) -> None:
    """amcg_lanes.c: LANE_STEPS of every saturation over AMCG_LANES runs at once. The file is not
    compiled alone: aerialmanip_cg/_native/lanes_<isa>.c include it with AMCG_LANES, the
    instruction set and AMCG_LANE_ISA(name), which names its registry for that set."""
    lane = [g for g in functions if g.name.rsplit("_", 1)[0] in LANE_STEPS]
    emitted = [emit_lane_function(g.function, f"amcg_{g.name}_lanes", "AMCG_LANES") for g in lane]
    wrappers = []
    for e in emitted:
        n_in = len(e.signature.inputs)
        args = [f"(const double (*)[AMCG_LANES])in[{i}]" for i in range(n_in)]
        args += [f"(double (*)[AMCG_LANES])out[{i}]" for i in range(len(e.signature.outputs))]
        wrappers.append(
            f"static void {e.signature.name}_v(const double *const *in, double *const *out) {{\n"
            f"  {e.signature.name}({', '.join(args)});\n}}"
        )
    rows = ",\n".join(f'  {{"{g.name}", amcg_{g.name}_lanes_v}}' for g in lane)
    banner = _banner("aerialmanip-cg lane core: closed-loop steps over AMCG_LANES runs.", DOUBLE, lane)
    text = "\n".join(
        [
            banner,
            "#ifndef AMCG_LANES",
            '#error "included by aerialmanip_cg/_native/lanes_<isa>.c, which sets AMCG_LANES"',
            "#endif",
            '#include <math.h>\n#include "amcg_model.h"\n',
            lane_math_declarations(),
            "",
            *[e.code for e in emitted],
            "\n\n".join(wrappers),
            "",
            f"const amcg_lane_function AMCG_LANE_ISA(amcg_lane_functions)[] = {{\n{rows}\n}};",
            f"const int AMCG_LANE_ISA(amcg_n_lane_functions) = {len(lane)};",
            "",
        ]
    )
    (out_dir / "amcg_lanes.c").write_text(text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "generated", help="output folder")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    functions = runtime_functions(derive_model())
    write_runtime(functions, args.out)
    write_lanes(functions, args.out)
    by_name = {g.name: g for g in functions}
    source = f"{DEFAULT_SCENARIO.relative_to(ROOT).as_posix()} (amcg_params_default)"
    write_firmware(
        {name: g.function for name, g in by_name.items()},
        DEFAULT_SCENARIO,
        lambda precision, saturation: _banner(
            "aerialmanip-cg firmware controller unit.",
            precision,
            [by_name[f"control_{saturation}"], by_name["euler_rates"]],
            (source,),
        ),
        args.out,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
