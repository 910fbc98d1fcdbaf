"""Write generated/: the runtime core (double) and the firmware controller units (double, float).

Run as ``python -m derive.codegen [--out DIR]`` (``make codegen``). The output depends only
on derive/ and the pinned CasADi and SymPy versions: no dates, no hashes, no set order.
"""

import argparse
import hashlib
import math
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import sympy as sp

from derive import arms, controllers, layout
from derive.arms import LENGTHS, ArmDescription
from derive.c_emitter import (
    DOUBLE,
    Precision,
    Signature,
    c_string,
    c_text,
    count_operations,
    emit_function,
    emit_lane_function,
    lane_math_declarations,
)
from derive.closed_loop import (
    closed_loop,
    fused,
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
from derive.controllers import Controller
from derive.dynamics import LagrangianModel, derive_model
from derive.firmware import UnitDefaults, file_defaults, write_firmware
from derive.layout import piece_of
from derive.links import link_frames
from derive.plant import BoundModel, link_plant
from derive.rotors import mix
from derive.saturation import SATURATIONS

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENARIO = ROOT / "scenarios" / "default.toml"
# The modules every pair's C comes from: the derivation and the controllers' API with the paper's
# law, on which other laws build. A pair adds its arm file and its controller module (Target.sources);
# urdf_import writes arm descriptions, not C.
SOURCES = sorted(
    p.relative_to(ROOT).as_posix()
    for p in (ROOT / "derive").rglob("*.py")
    if p.name != "urdf_import.py" and (p.parent.name != "controllers" or p.name in ("__init__.py", "paper.py"))
)
# The prefix of a pair built alone, into a shared library of the build cache: its symbols are the
# library's own (hidden but for the export), so every such pair has the same names.
STANDALONE_PREFIX = "amcg_pair_"


@dataclass(frozen=True)
class Generated:
    name: str
    function: ca.Function
    doc: str


def _fn(name: str, ins: dict[str, ca.SX], outs: dict[str, ca.SX]) -> ca.Function:
    return ca.Function(
        name, list(ins.values()), [ca.densify(o) for o in outs.values()], list(ins), list(outs), {"cse": True}
    )


def _symbols(controller: Controller):
    return (
        ca.SX.sym("x", 18),
        ca.SX.sym("w", 9),
        ca.SX.sym("plant", len(layout.PLANT)),
        ca.SX.sym("gains", len(controller.gains)),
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


def plant_functions(model: LagrangianModel, piece: str | None = None) -> list[Generated]:
    """The arm's functions that no controller enters, in a fixed order (of one piece, when given)."""
    out: list[Generated] = []

    def add(name: str, ins: dict[str, ca.SX], outs: dict[str, ca.SX], doc: str) -> None:
        if piece in (None, piece_of(name)):
            out.append(Generated(name, _fn(name, ins, outs), doc))

    x, u, w, plant = ca.SX.sym("x", 18), ca.SX.sym("u", 7), ca.SX.sym("w", 9), ca.SX.sym("plant", len(layout.PLANT))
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
    t = ca.SX.sym("t")
    ref = ca.SX.sym("reference", len(layout.REFERENCE_PARAMS))
    p, v, a, j = reference_derivatives(t, ref)
    add(
        "reference_derivatives",
        {"t": t, "reference": ref},
        {"p": p, "v": v, "a": a, "jerk": j},
        "The end-effector reference p_e*(t) and its derivatives up to the third (Assumption 3.1).",
    )
    if piece != "core":
        _truth_plant_functions(model, add, x, u, w, plant)
    for sat_name, sigma in SATURATIONS.items():
        s = ca.SX.sym("s")
        add(
            f"saturation_{sat_name}",
            {"s": s},
            {"sigma": sigma(s), "slope": ca.jacobian(sigma(s), s)},
            f"The {sat_name} saturation function and its derivative.",
        )
    return out


def _truth_plant_functions(model: LagrangianModel, add, x: ca.SX, u: ca.SX, w: ca.SX, plant: ca.SX) -> None:
    """The truth plant's functions of the arm (its links' derivation takes seconds)."""
    links_fn = link_plant(model)
    links = ca.SX.sym("links", len(layout.LINKS))
    rotors = ca.SX.sym("rotors", len(layout.ROTORS))
    add(
        "link_plant_rhs",
        {"x": x, "u": u, "w": w, "plant": plant, "links": links},
        {"x_dot": links_fn(x, u, w, plant, links, ca.SX.zeros(3), ca.SX.zeros(3))},
        "The simulated plant with massive links (derive/links.py) in still air: x_dot = f(x, u, w, plant, links).",
    )
    command, saturated = mix(u[3], u[4:7], rotors)
    add(
        "rotor_mixer",
        {"u": u, "rotors": rotors},
        {"command": command, "saturated": saturated},
        "The mixer: rotor thrust commands for (T, tau) = u[3:7], and 1 where it saturated.",
    )
    x_truth = ca.SX.sym("x", len(layout.TRUTH_STATE))
    # Still air: the public truth plant takes w as given (the links' drag needs the air's velocity).
    still = {"wind": ca.SX.zeros(len(layout.WIND)), "drag": ca.SX.zeros(len(layout.DRAG))}
    truth_blocks = {"plant": plant, "links": links, "rotors": rotors, **still}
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


def control_function(model: LagrangianModel, controller: Controller, sat_name: str, sigma) -> Generated:
    """The law with one saturation: u = k(x, [c,] r, gains, plant, limits), as the runtime and the
    firmware units evaluate it."""
    x18, _, plant, gains, limits, r = _symbols(controller)
    c = ca.SX.sym("c", controller.n_states)
    stated = {"c": c} if controller.n_states else {}
    ctrl = controller.evaluate(
        BoundModel(model, x18, ca.SX.zeros(7), ca.SX.zeros(9), plant), c, r, gains, limits, sigma
    )
    name = f"control_{sat_name}"
    return Generated(
        name,
        _fn(
            name,
            {"x": x18, **stated, "r": r, "gains": gains, "plant": plant, "limits": limits},
            {"u": ctrl.u, "diagnostics": ctrl.diagnostics, **({"c_dot": ctrl.c_dot} if controller.n_states else {})},
        ),
        f"Controller '{controller.name}' with the {sat_name} saturation"
        + (": u, the diagnostics and the rate of its states c." if controller.n_states else "."),
    )


def controller_functions(model: LagrangianModel, controller: Controller, piece: str | None = None) -> list[Generated]:
    """The functions of one (arm, controller) pair, in a fixed order (of one piece, when given). A
    controller with states takes them after the plant's: x holds the state (or the truth state),
    then c; the control function takes c and also returns c_dot."""
    out: list[Generated] = []
    core, truth = piece in (None, "core"), piece in (None, "truth")

    def add(name: str, ins: dict[str, ca.SX], outs: dict[str, ca.SX], doc: str) -> None:
        out.append(Generated(name, _fn(name, ins, outs), doc))

    x18, w, plant, gains, limits, r = _symbols(controller)
    n_c = controller.n_states
    x = ca.SX.sym("x", 18 + n_c)
    t, h = ca.SX.sym("t"), ca.SX.sym("h")
    params = ca.SX.sym("params", n_closed_loop_params(controller))
    blocks = split_params(params, controller)
    if core:
        add(
            "signals",
            {"t": t, "params": params},
            {"r": reference(t, blocks["reference_params"]), "w": wind(t, blocks["wind"])},
            "Reference r(t) and the paper's wind w(t) from the closed-loop parameter vector (for external loops).",
        )
    steppers = (
        ("cl_rk4", rk4_step, "One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step."),
        (
            "cl_rk4_sampled",
            rk4_step_sampled,
            "One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h).",
        ),
    )
    plants = {"paper": paper_plant(model), "links": link_plant(model)} if truth else {}
    x_truth = ca.SX.sym("x", len(layout.TRUTH_STATE) + n_c)
    y = ca.SX.sym("y", 18)
    for sat_name, sigma in SATURATIONS.items():
        if core:
            out.append(control_function(model, controller, sat_name, sigma))
            cl = closed_loop(model, controller, t, x, params, sigma)
            add(
                f"cl_rhs_{sat_name}",
                {"t": t, "x": x, "params": params},
                {"x_dot": cl.x_dot, "u": cl.u, "w": cl.w, "r": cl.r, "diagnostics": cl.diagnostics},
                "Closed loop at (t, x) with reference and wind evaluated inside.",
            )
            for name, stepper, doc in steppers:
                x_next, first = stepper(model, controller, t, h, x, params, sigma)
                add(
                    f"{name}_{sat_name}",
                    {"t": t, "h": h, "x": x, "params": params},
                    {"x_next": x_next, "u": first.u, "w": first.w, "r": first.r, "diagnostics": first.diagnostics},
                    doc,
                )
        for variant, plant_fn in plants.items():
            truth_outputs = ("u", "w", "r", "diagnostics", "rotor_command", "saturated")
            x_next, first = truth_rk4_step(model, controller, plant_fn, t, h, x_truth, params, sigma)
            add(
                f"truth_{variant}_rk4_{sat_name}",
                {"t": t, "h": h, "x": x_truth, "params": params},
                {"x_next": x_next, **{k: getattr(first, k) for k in truth_outputs}},
                f"One RK4 step of the closed loop on the truth plant ({variant} arm, rotors): signals at the start.",
            )
            x_next, first = truth_rk4_step_sampled(model, controller, plant_fn, t, h, x_truth, y, params, sigma)
            add(
                f"truth_{variant}_rk4_sampled_{sat_name}",
                {"t": t, "h": h, "x": x_truth, "y": y, "params": params},
                {"x_next": x_next, **{k: getattr(first, k) for k in truth_outputs}},
                f"One RK4 step on the truth plant ({variant} arm, rotors), the control from the measurement y, held.",
            )
        if not core:
            continue
        # The closed loop with r and w given, on (x, c): what local stability linearizes.
        given = {"plant": plant, "model": plant, "gains": gains, "limits": limits}
        x_dot, law, _ = fused(model, controller, x, r, w, given, sigma)
        add(
            f"closed_loop_{sat_name}",
            {"x": x, "r": r, "w": w, "plant": plant, "gains": gains, "limits": limits},
            {"x_dot": x_dot, "u": law.u, "diagnostics": law.diagnostics},
            "Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given.",
        )
        add(
            f"cl_jacobian_{sat_name}",
            {"x": x, "r": r, "w": w, "plant": plant, "gains": gains, "limits": limits},
            {"A": ca.jacobian(x_dot, x)},
            f"Exact d x_dot / d x of the closed loop with r and w frozen (column-major {18 + n_c}x{18 + n_c}).",
        )
    return out


def runtime_functions(model: LagrangianModel, controller: Controller | None = None) -> list[Generated]:
    """The arm's functions and those of its pair with the controller (default: the first)."""
    return plant_functions(model) + controller_functions(model, controller or controllers.shipped()[0])


REGENERATE = "Regenerate with `make codegen` (python -m derive.codegen)."
CACHE_BUILD = "Built by the build cache (`aerialmanip-cg build SCENARIO`); remove the entry to rebuild."


def _banner(
    title: str,
    precision: Precision,
    functions: list[Generated],
    extra_sources: tuple[str, ...] = (),
    how: str = REGENERATE,
) -> str:
    counts = "".join(
        ["\n * Operations per call (arithmetic and math, after common-subexpression elimination):"]
        + [f"\n *   {g.name}: {count_operations(g.function)}" for g in functions]
        if functions
        else []
    )
    sources = "\n".join(f" *   {s}" for s in SOURCES + [c_text(s) for s in extra_sources])
    return f"""/*
 * {title}
 *
 * GENERATED FILE: DO NOT EDIT. {how}
 * Generated from:
{sources}
 * Tools: CasADi {ca.__version__}, SymPy {sp.__version__}. Precision: {precision.real}.{counts}
 */
"""


@dataclass(frozen=True)
class Target:
    """Where one (arm, controller) pair's C goes. The first pair (the paper's arm and controller)
    keeps the names it has always had, amcg_* in amcg_model.{h,c}, amcg_lanes.c and the firmware
    units amcg_controller and amcg32_controller, so that code built on them keeps building. Arm A
    with the first controller is amcg_A_* (amcg_A_model.{h,c}, amcg_A_lanes.c, amcg_A_controller,
    amcg32_A_controller); arm A with controller C is amcg_A_C_*, likewise. The first controller's
    pair of each arm also carries the arm's own functions (plant_functions).

    A standalone pair (the build cache's) is amcg_pair_*: its header holds every type it needs
    and its own functions, the arm's included, and amcg_pair_export.c exports it to the core.
    Its sources are the user's files, named with their SHA-256."""

    arm: ArmDescription
    controller: Controller
    first_arm: bool
    first_controller: bool
    standalone: bool = False
    user_sources: tuple[str, ...] = ()

    @property
    def first(self) -> bool:
        return self.first_arm and self.first_controller and not self.standalone

    @property
    def owns_arm(self) -> bool:
        """Whether the pair's table holds the arm's own functions (plant_functions)."""
        return self.first_controller or self.standalone

    @property
    def prefix(self) -> str:
        if self.standalone:
            return STANDALONE_PREFIX
        if self.first:
            return "amcg_"
        return f"amcg_{self.arm.name}_" if self.first_controller else f"amcg_{self.arm.name}_{self.controller.name}_"

    @property
    def model(self) -> str:
        return f"{self.prefix}model"

    @property
    def lanes(self) -> str:
        return f"{self.prefix}lanes"

    @property
    def firmware(self) -> tuple[str, str]:
        stem = self.prefix.removesuffix("_")
        return stem, "amcg32" + stem.removeprefix("amcg")

    @property
    def sources(self) -> tuple[str, ...]:
        if self.user_sources:
            return self.user_sources
        own = () if self.controller.name == "paper" else (f"derive/controllers/{self.controller.name}.py",)
        return (f"arms/{self.arm.name}.toml", *own)

    @property
    def how(self) -> str:
        return CACHE_BUILD if self.standalone else REGENERATE

    def title(self, what: str) -> str:
        """A file's title line; the first pair's files keep theirs unchanged."""
        if self.first:
            return f"aerialmanip-cg {what}."
        if self.first_controller and not self.standalone:
            return f"aerialmanip-cg {what}, arm '{self.arm.name}'."
        return f"aerialmanip-cg {what}, arm '{self.arm.name}', controller '{self.controller.name}'."


def targets() -> list[Target]:
    """Every pair of arms.SHIPPED x controllers.SHIPPED, arm by arm."""
    return [
        Target(arm, controller, i == 0, j == 0)
        for i, arm in enumerate(arms.shipped())
        for j, controller in enumerate(controllers.shipped())
    ]


def _layout_c() -> tuple[str, str]:
    """The layouts every pair shares (the closed-loop vector's without its gains, which are each
    controller's: _pair_layout_c)."""
    blocks = [
        ("state", layout.STATE),
        ("input", layout.INPUT),
        ("disturbance", layout.DISTURBANCE),
        ("reference", layout.REFERENCE),
        ("plant", layout.PLANT),
        ("limits", layout.LIMITS),
        ("reference_params", layout.REFERENCE_PARAMS),
        ("wind", layout.WIND),
        ("links", layout.LINKS),
        ("rotors", layout.ROTORS),
        ("drag", layout.DRAG),
        ("rotor_state", layout.ROTOR_STATE),
        ("truth_state", layout.TRUTH_STATE),
        ("diagnostics", layout.DIAGNOSTICS),
        ("closed_loop_params", layout.CLOSED_LOOP_PARAMS),
    ]
    decl = ["/* Vector layouts (derive/layout.py), by name. */"]
    defs = []
    for name, names in blocks:
        if name != "closed_loop_params":  # whose size is each pair's (_pair_layout_c)
            decl.append(f"#define AMCG_N_{name.upper()} {len(names)}")
            # Entry names keep their case (M and m are both plant entries).
            decl += [f"#define AMCG_{name.upper()}_{n} {i}" for i, n in enumerate(names)]
        entries = ", ".join(f'"{n}"' for n in names)
        defs.append(f"static const char *const amcg_names_{name}[] = {{{entries}}};")
    start = 0
    for name, names in layout.CLOSED_LOOP_BLOCKS:
        decl.append(f"#define AMCG_CLOSED_LOOP_{name.upper()}_OFFSET {start}")
        start += len(names)
    decl.append(
        f"/* The gains, each controller's, follow the blocks above. */\n#define AMCG_CLOSED_LOOP_GAINS_OFFSET {start}"
    )
    table = ",\n".join(f'  {{"{n}", {len(v)}, amcg_names_{n}}}' for n, v in blocks)
    defs.append(f"const amcg_layout amcg_layouts[] = {{\n{table}\n}};")
    defs.append(f"const int amcg_n_layouts = {len(blocks)};")
    return "\n".join(decl), "\n".join(defs)


def _pair_layout_c(target: Target) -> str:
    """The pair's own sizes: its gains, its closed-loop vector and its controller states."""
    pu = target.prefix.upper()
    c = target.controller
    lines = [f"/* Controller '{c.name}' (derive/controllers/{c.name}.py): its gains and states, by name. */"]
    lines.append(f"#define {pu}N_GAINS {len(c.gains)}")
    lines += [f"#define {pu}GAINS_{g.name} {i}" for i, g in enumerate(c.gains)]
    lines.append(f"#define {pu}N_CLOSED_LOOP_PARAMS {n_closed_loop_params(c)}")
    lines.append(f"#define {pu}N_CONTROLLER_STATE {c.n_states}")
    lines += [f"#define {pu}CONTROLLER_STATE_{st.name} {i}" for i, st in enumerate(c.states)]
    return "\n".join(lines)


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


def _split(codes: list[str], parts: int) -> list[list[str]]:
    """The functions' code in `parts` groups of about equal size (largest first onto the smallest
    group), each group in the order of codes: translation units that compile in parallel."""
    groups: list[list[int]] = [[] for _ in range(max(1, min(parts, len(codes))))]
    sizes = [0] * len(groups)
    for i in sorted(range(len(codes)), key=lambda i: (-len(codes[i]), i)):
        k = sizes.index(min(sizes))
        groups[k].append(i)
        sizes[k] += len(codes[i])
    return [[codes[i] for i in sorted(g)] for g in groups]


def write_runtime(functions: list[Generated], target: Target, out_dir: Path, parts: int = 1) -> None:
    """The pair's runtime functions: {model}.h and {model}.c, or with parts > 1 {model}_0.c ..
    (the function table in the first). The first pair's header also holds the layouts and the
    types every pair's functions share, another pair's includes it; a standalone pair's holds
    them itself, with the registry's types and the export's."""
    emitted = [emit_function(g.function, f"{target.prefix}{g.name}", DOUBLE) for g in functions]
    protos = "\n".join(f"/* {g.doc} */\n{e.prototype};" for g, e in zip(functions, emitted, strict=True))
    guard = f"{target.model.upper()}_H"
    banner = _banner(
        target.title("runtime core: plant, controller, closed loop (double)"),
        DOUBLE,
        functions,
        target.sources,
        target.how,
    )
    own = _pair_layout_c(target)
    table = f"extern const amcg_function {target.prefix}functions[];\nextern const int {target.prefix}n_functions;"
    layout_decl, layout_defs = _layout_c()
    if target.standalone:
        layout_defs = ""
        shared = "\n\n".join([layout_decl, own, RUNTIME_TYPES, REGISTRY_TYPES, export_types(), protos, table])
    elif target.first:
        shared = f"{layout_decl}\n\n{own}\n\n{protos}\n\n{RUNTIME_TYPES}"
    else:
        layout_defs = ""
        shared = f'#include "amcg_model.h"\n\n{own}\n\n{protos}\n\n{table}'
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
    (out_dir / f"{target.model}.h").write_text(header)
    groups = _split([e.code for e in emitted], parts)
    for k, codes in enumerate(groups):
        tail = [_registry([e.signature for e in emitted], target), *([layout_defs] if layout_defs else [])]
        source = "\n".join(
            [banner, f'#include <math.h>\n#include "{target.model}.h"\n', *codes, *(tail if k == 0 else []), ""]
        )
        name = target.model if len(groups) == 1 else f"{target.model}_{k}"
        (out_dir / f"{name}.c").write_text(source)


# The steps campaigns run, generated in lane form too (write_lanes).
LANE_STEPS = ("cl_rk4", "cl_rk4_sampled")


def write_lanes(functions: list[Generated], target: Target, out_dir: Path) -> None:
    """amcg_lanes.c: LANE_STEPS of every saturation over AMCG_LANES runs at once. The file is not
    compiled alone: amcg_lane_registry.c includes every pair's, and aerialmanip_cg/_native/lanes_<isa>.c
    includes that with AMCG_LANES, the instruction set and AMCG_LANE_ISA(name), which names each
    registry for that set. The lane math is declared once, in the first pair's file."""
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
        target.sources,
        target.how,
    )
    text = "\n".join(
        [
            banner,
            "#ifndef AMCG_LANES",
            '#error "included by aerialmanip_cg/_native/lanes_<isa>.c, which sets AMCG_LANES"',
            "#endif",
            f'#include <math.h>\n#include "{target.model}.h"\n',
            *([lane_math_declarations(), ""] if target.first or target.standalone else []),
            *[e.code for e in emitted],
            "\n\n".join(wrappers),
            "",
            f"const amcg_lane_function AMCG_LANE_ISA({target.prefix}lane_functions)[] = {{\n{rows}\n}};",
            f"const int AMCG_LANE_ISA({target.prefix}n_lane_functions) = {len(lane)};",
            "",
        ]
    )
    (out_dir / f"{target.lanes}.c").write_text(text)


def _c_number(v: float) -> str:
    """A finite number or an infinity as a C constant (the declarations are checked: no NaN)."""
    v = float(v)
    if v != v:
        raise ValueError("a NaN cannot be a declared constant")
    return "INFINITY" if v == math.inf else "-INFINITY" if v == -math.inf else repr(v)


def _c_numbers(values) -> str:
    return "{" + ", ".join(_c_number(v) for v in values) + "}"


REGISTRY_TYPES = """\
/* An arm (derive/arms.py): joint i turns about axes[i] (in frame i-1, the body frame for i = 0),
 * link i points along directions[i] (in frame i) with the plant length lengths[i] ("l1".."l3");
 * seed is the joint pose inverse kinematics starts from. */
typedef struct {
  const char *name, *description;
  double axes[3][3], directions[3][3], seed[3];
  const char *lengths[3];
} amcg_arm_info;

/* A controller's gain (derive/controllers/): admissible in (low, high], or [low, high] when
 * low_closed; value is its default. */
typedef struct {
  const char *name, *unit, *doc;
  double value, low, high;
  int low_closed;
} amcg_gain_info;

/* A controller state, kept in [-limit, limit] by anti-windup, limit the name of one of its gains. */
typedef struct {
  const char *name, *unit, *limit, *doc;
} amcg_state_info;

typedef struct {
  const char *name, *description;
  int n_gains;
  const amcg_gain_info *gains;
  int n_states;
  const amcg_state_info *states;
} amcg_controller_info;

/* An (arm, controller) pair and its functions. The arm's own functions (no controller in them:
 * plant_rhs, arm, drawing, ...) are in the table of its pair with the first controller. */
typedef struct {
  const amcg_arm_info *arm;
  const amcg_controller_info *controller;
  const amcg_function *functions;
  const int *n_functions;
} amcg_pair_info;

extern const amcg_arm_info amcg_arms[];
extern const int amcg_n_arms;
extern const amcg_controller_info amcg_controllers[];
extern const int amcg_n_controllers;
extern const amcg_pair_info amcg_pairs[];
extern const int amcg_n_pairs;

/* One pair's lane table, for one instruction set (amcg_lane_registry.c). */
typedef struct {
  const char *arm, *controller;
  const amcg_lane_function *functions;
  const int *n_functions;
} amcg_lane_pair;"""


EXPORT_TYPES = """\
/* A pair built alone into a shared library (the build cache, aerialmanip_cg/pairs.py), as the
 * core's loader reads it from the symbol AMCG_PAIR_EXPORT_SYMBOL: abi is AMCG_PAIR_ABI, the hash
 * of every type the library and the core share; the lane tables are NULL in a library built
 * without the lane core. */
typedef struct {
  const char *abi;
  amcg_pair_info pair;
  const amcg_lane_function *lanes_avx512;
  const int *n_lanes_avx512;
  const amcg_lane_function *lanes_avx2;
  const int *n_lanes_avx2;
} amcg_pair_export;
#define AMCG_PAIR_EXPORT_SYMBOL "amcg_pair_export_table"
"""


def export_types() -> str:
    """EXPORT_TYPES and AMCG_PAIR_ABI: a library whose types differ from the core's is refused."""
    shared = "\n".join([_layout_c()[0], RUNTIME_TYPES, REGISTRY_TYPES, EXPORT_TYPES])
    abi = hashlib.sha256(shared.encode()).hexdigest()[:16]
    return f'{EXPORT_TYPES}\n#define AMCG_PAIR_ABI "{abi}"'


def write_export(target: Target, out_dir: Path, lanes: bool = True) -> None:
    """amcg_pair_export.c: a standalone pair's arm, controller, function table and lane tables
    (none without lanes), in the one symbol the library exports."""
    c = target.controller
    states = f"states_{c.name}" if c.states else "NULL"
    banner = _banner(target.title("pair export"), DOUBLE, [], target.sources, target.how)
    p = target.prefix
    text = f"""{banner}
#include <math.h>
#include <stddef.h>
#include "{target.model}.h"

static const amcg_arm_info arm =
{_arm_row(target.arm)};

{_controller_tables(c)}
static const amcg_controller_info controller = {{
  {c_string(c.name)}, {c_string(c.description)}, {len(c.gains)}, gains_{c.name}, {c.n_states}, {states}
}};

#if defined(AMCG_LANE_BUILD) && {int(lanes)}
extern const amcg_lane_function {p}lane_functions_avx512[], {p}lane_functions_avx2[];
extern const int {p}n_lane_functions_avx512, {p}n_lane_functions_avx2;
#define LANES(isa) {p}lane_functions_##isa, &{p}n_lane_functions_##isa
#else
#define LANES(isa) NULL, NULL
#endif

__attribute__((visibility("default"))) const amcg_pair_export amcg_pair_export_table = {{
  AMCG_PAIR_ABI, {{&arm, &controller, {p}functions, &{p}n_functions}}, LANES(avx512), LANES(avx2)
}};
"""
    (out_dir / f"{p}export.c").write_text(text)


def _arm_row(a: ArmDescription) -> str:
    lengths = ", ".join(f'"{n}"' for n in a.lengths)
    return (
        f"  {{{c_string(a.name)}, {c_string(a.description)},\n"
        f"   {{{', '.join(_c_numbers(v) for v in a.axes)}}},\n"
        f"   {{{', '.join(_c_numbers(v) for v in a.directions)}}},\n"
        f"   {_c_numbers(a.seed)},\n"
        f"   {{{lengths}}}}}"
    )


def _controller_tables(c: Controller) -> str:
    gains = ",\n".join(
        f"  {{{c_string(g.name)}, {c_string(g.unit)}, {c_string(g.doc)}, {_c_number(g.default)}, "
        f"{_c_number(g.low)}, {_c_number(g.high)}, {int(g.low_closed)}}}"
        for g in c.gains
    )
    out = f"static const amcg_gain_info gains_{c.name}[] = {{\n{gains}\n}};"
    if c.states:
        states = ",\n".join(
            f"  {{{c_string(st.name)}, {c_string(st.unit)}, {c_string(st.limit)}, {c_string(st.doc)}}}"
            for st in c.states
        )
        out += f"\nstatic const amcg_state_info states_{c.name}[] = {{\n{states}\n}};"
    return out


def write_registry(pairs: list[Target], out_dir: Path) -> None:
    """amcg_registry.{h,c}: every arm, controller and pair the core serves, with the arms'
    descriptions (derive/arms.py), the controllers' declarations (derive/controllers/) and each
    pair's function table; amcg_lane_registry.c: each pair's lane table per instruction set."""
    arm_list = list(dict.fromkeys(t.arm for t in pairs))
    ctrl_list = list(dict.fromkeys(t.controller for t in pairs))
    sources = tuple(dict.fromkeys(src for t in pairs for src in t.sources))
    banner = _banner("aerialmanip-cg registry: every arm, controller and (arm, controller) pair.", DOUBLE, [], sources)
    includes = "\n".join(f'#include "{t.model}.h"' for t in pairs)
    # Room for a loaded pair's controller too (layout.MAX_CONTROLLER_STATES, MAX_GAINS).
    max_states = max(layout.MAX_CONTROLLER_STATES, *(c.n_states for c in ctrl_list))
    max_params = max(len(layout.CLOSED_LOOP_PARAMS) + layout.MAX_GAINS, *(n_closed_loop_params(c) for c in ctrl_list))
    header = f"""{banner}
#ifndef AMCG_REGISTRY_H
#define AMCG_REGISTRY_H

{includes}

/* The most controller states and closed-loop parameters of any pair the core serves, a loaded
 * one's included (for drivers' buffers). */
#define AMCG_MAX_CONTROLLER_STATE {max_states}
#define AMCG_MAX_CLOSED_LOOP_PARAMS {max_params}

{REGISTRY_TYPES}

{export_types()}

#endif
"""
    ctrl_rows = ",\n".join(
        f"  {{{c_string(c.name)}, {c_string(c.description)}, {len(c.gains)}, gains_{c.name}, "
        f"{c.n_states}, {f'states_{c.name}' if c.states else 'NULL'}}}"
        for c in ctrl_list
    )
    pair_rows = ",\n".join(
        f"  {{&amcg_arms[{arm_list.index(t.arm)}], &amcg_controllers[{ctrl_list.index(t.controller)}], "
        f"{t.prefix}functions, &{t.prefix}n_functions}}"
        for t in pairs
    )
    source = "\n".join(
        [
            banner,
            '#include <math.h>\n#include <stddef.h>\n#include "amcg_registry.h"\n',
            "const amcg_arm_info amcg_arms[] = {\n" + ",\n".join(_arm_row(a) for a in arm_list) + "\n};",
            f"const int amcg_n_arms = {len(arm_list)};\n",
            *[_controller_tables(c) for c in ctrl_list],
            f"const amcg_controller_info amcg_controllers[] = {{\n{ctrl_rows}\n}};",
            f"const int amcg_n_controllers = {len(ctrl_list)};\n",
            f"const amcg_pair_info amcg_pairs[] = {{\n{pair_rows}\n}};",
            f"const int amcg_n_pairs = {len(pairs)};",
            "",
        ]
    )
    lane_rows = ",\n".join(
        f'  {{"{t.arm.name}", "{t.controller.name}", AMCG_LANE_ISA({t.prefix}lane_functions), '
        f"&AMCG_LANE_ISA({t.prefix}n_lane_functions)}}"
        for t in pairs
    )
    lane_includes = "\n".join(f'#include "{t.lanes}.c"' for t in pairs)
    lanes = (
        f"{banner}\n#ifndef AMCG_LANES\n"
        '#error "included by aerialmanip_cg/_native/lanes_<isa>.c, which sets AMCG_LANES"\n'
        f'#endif\n#include "amcg_registry.h"\n{lane_includes}\n\n'
        f"const amcg_lane_pair AMCG_LANE_ISA(amcg_lane_pairs)[] = {{\n{lane_rows}\n}};\n"
        f"const int AMCG_LANE_ISA(amcg_n_lane_pairs) = {len(pairs)};\n"
    )
    (out_dir / "amcg_registry.h").write_text(header)
    (out_dir / "amcg_registry.c").write_text(source)
    (out_dir / "amcg_lane_registry.c").write_text(lanes)


def scenario_of(target: Target) -> Path:
    """The scenario whose values the pair's firmware units carry as defaults (the controller's own
    gains that it does not give take their declared defaults)."""
    return DEFAULT_SCENARIO if target.first_arm else ROOT / "scenarios" / f"{target.arm.name}.toml"


def write_units(
    target: Target, functions: dict[str, Generated], defaults: UnitDefaults, out_dir: Path, how: str | None = None
) -> None:
    """The pair's firmware units (double and single), with these defaults."""
    write_firmware(
        {name: g.function for name, g in functions.items()},
        target.controller,
        defaults,
        lambda precision, saturation: _banner(
            target.title("firmware controller unit"),
            precision,
            [functions[f"control_{saturation}"], functions["euler_rates"]],
            (*target.sources, f"{defaults.source} (params_default)"),
            how or target.how,
        ),
        target.firmware,
        out_dir,
    )


def write_pair(target: Target, model: LagrangianModel, own: list[Generated], out_dir: Path) -> None:
    """Every file of one pair: runtime core, lane core and firmware units; own is the arm's
    plant_functions, which the first controller's pair carries."""
    functions = controller_functions(model, target.controller)
    write_runtime((own if target.owns_arm else []) + functions, target, out_dir)
    write_lanes(functions, target, out_dir)
    scenario = scenario_of(target)
    write_units(target, {g.name: g for g in own + functions}, file_defaults(scenario, target.controller), out_dir)


def write_standalone(
    arm: ArmDescription, controller: Controller, out_dir: Path, parts: int, sources: tuple[str, ...], piece: str
) -> None:
    """One piece (layout.PIECES) of a pair built alone, for the build cache (aerialmanip_cg/pairs.py): its
    runtime functions, the arm's included, in `parts` translation units that compile in parallel,
    the core piece's lane steps, and its export; sources name the user's files in the headers. The
    same writers as the shipped pairs'."""
    model = derive_model(arm)
    target = Target(arm, controller, False, False, standalone=True, user_sources=sources)
    functions = controller_functions(model, controller, piece)  # first: a law's mistakes show before the arm's work
    write_runtime(plant_functions(model, piece) + functions, target, out_dir, parts)
    if piece == "core":
        write_lanes(functions, target, out_dir)
    write_export(target, out_dir, lanes=piece == "core")


FIRMWARE_COMMAND = "Written by `aerialmanip-cg firmware SCENARIO --out DIR`: write it again after editing the scenario."


def write_pair_units(target: Target, defaults: UnitDefaults, out_dir: Path) -> None:
    """The firmware units of any pair (aerialmanip-cg firmware): only the law with the defaults'
    saturation and the Euler rates are derived for them."""
    model = derive_model(target.arm)
    sigma = SATURATIONS[defaults.saturation]
    functions = {
        f"control_{defaults.saturation}": control_function(model, target.controller, defaults.saturation, sigma),
        "euler_rates": Generated("euler_rates", _fn("euler_rates", *body_rates(model)), ""),
    }
    write_units(target, functions, defaults, out_dir, FIRMWARE_COMMAND)


def generate(out: Path, arm_names: list[str] | None) -> None:
    """Every file of the pairs (of these arms only, when given) and the registry, into out."""
    pairs = targets()
    write_registry(pairs, out)
    for arm in dict.fromkeys(t.arm for t in pairs):
        if arm_names is not None and arm.name not in arm_names:
            continue
        model = derive_model(arm)
        own = plant_functions(model)
        for target in (t for t in pairs if t.arm == arm):
            write_pair(target, model, own, out)


def install(staged: Path, out: Path, complete: bool) -> list[str]:
    """Move the staged files into out, each replaced atomically and only where its bytes changed
    (an unchanged file keeps its time stamp, so nothing is recompiled for it); when the staging
    is complete, files of out that it no longer holds are removed. Returns the names changed."""
    out.mkdir(parents=True, exist_ok=True)
    changed = []
    for path in sorted(staged.iterdir()):
        target = out / path.name
        if not target.exists() or target.read_bytes() != path.read_bytes():
            os.replace(path, target)
            changed.append(path.name)
    if complete:
        produced = {p.name for p in staged.iterdir()} | set(changed)
        for stale in sorted(out.glob("amcg*")):
            if stale.name not in produced:
                stale.unlink()
                changed.append(stale.name)
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "generated", help="output folder")
    parser.add_argument("--arm", action="append", help="write this arm's files only (repeatable; default: all)")
    args = parser.parse_args(argv)
    try:
        unknown = set(args.arm or ()) - {t.arm.name for t in targets()}
        if unknown:
            parser.error(f"no arm {sorted(unknown)} in derive.arms.SHIPPED {list(arms.SHIPPED)}")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        # Everything is written beside the output first: a failure leaves the output as it was.
        with tempfile.TemporaryDirectory(dir=args.out.parent, prefix=".codegen-") as staging:
            generate(Path(staging), args.arm)
            changed = install(Path(staging), args.out, complete=args.arm is None)
    except KeyboardInterrupt:
        print(f"codegen: interrupted; {args.out} is as it was", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - one line naming the cause, whatever the derivation raised
        print(f"codegen: {type(exc).__name__}: {exc}; {args.out} is as it was", file=sys.stderr)
        return 2
    print(f"codegen: {len(changed)} file(s) of {args.out} changed" + (f": {', '.join(changed)}" if changed else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
