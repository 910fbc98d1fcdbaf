"""Straight-line C99 from CasADi SX functions.

Each function becomes one C function with named array arguments, local scalars and no
work arrays, heap or static state, so it is reentrant. Constants and math calls follow the
chosen precision (``sinf`` and ``1.5f`` for float), so a single-precision unit really is
single precision (issue 5, item 2).
"""

import heapq
import string
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Precision:
    real: str  # C type name used in the emitted code
    math_suffix: str  # "" for double, "f" for float
    dtype: type

    def literal(self, value: float) -> str:
        if np.isnan(value):
            return "NAN"
        if np.isinf(value):
            return "INFINITY" if value > 0 else "-INFINITY"
        if self.dtype is np.float32:
            text = f"{np.float32(value)!r}".removeprefix("np.float32(").removesuffix(")")
        else:
            text = repr(float(value))
        if not any(ch in text for ch in ".en"):
            text += ".0"
        return f"(({self.real}){text}{self.math_suffix})" if text.startswith("-") else text + self.math_suffix

    def call(self, name: str) -> str:
        return name + self.math_suffix


# The characters text from a user's file keeps as they are in generated C: letters, digits, space
# and the punctuation that starts no escape or trigraph ("??/" is a backslash under -std=c99) and,
# with '*' left out, can end no comment.
_PLAIN = frozenset(string.ascii_letters + string.digits + " !#$%&'()+,-./:;<=>@[]^_{|}~")


def c_text(text: str) -> str:
    """The one way text from outside derive/ (a user's arm file, URDF, controller module, scenario
    file name) reaches generated C: every byte of its UTF-8 outside _PLAIN as a three-digit octal
    escape, which is never longer. The result can only be the inside of a string literal (c_string)
    or of a /* */ comment: no quote, backslash of its own, '?', '*', newline or NUL is left in it as
    itself. The C reads the bytes back exactly."""
    return "".join(ch if ch in _PLAIN else "".join(f"\\{b:03o}" for b in ch.encode()) for ch in str(text))


def c_string(text: str) -> str:
    """text as one C string literal (c_text)."""
    return f'"{c_text(text)}"'


DOUBLE = Precision("double", "", np.float64)
FLOAT = Precision("float", "f", np.float32)

_BINARY = {ca.OP_ADD: "{0} + {1}", ca.OP_SUB: "{0} - {1}", ca.OP_MUL: "{0} * {1}", ca.OP_DIV: "{0} / {1}"}
_COMPARE = {ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!=", ca.OP_AND: "&&", ca.OP_OR: "||"}
_UNARY_CALL = {
    ca.OP_SIN: "sin",
    ca.OP_COS: "cos",
    ca.OP_TAN: "tan",
    ca.OP_ASIN: "asin",
    ca.OP_ACOS: "acos",
    ca.OP_ATAN: "atan",
    ca.OP_SQRT: "sqrt",
    ca.OP_FABS: "fabs",
    ca.OP_EXP: "exp",
    ca.OP_LOG: "log",
    ca.OP_FLOOR: "floor",
    ca.OP_CEIL: "ceil",
}
_BINARY_CALL = {ca.OP_ATAN2: "atan2", ca.OP_POW: "pow", ca.OP_HYPOT: "hypot"}


@dataclass(frozen=True)
class Signature:
    name: str
    inputs: tuple[tuple[str, int], ...]
    outputs: tuple[tuple[str, int], ...]


def signature(f: ca.Function, name: str) -> Signature:
    """Argument names and sizes of f; every argument must be dense (densify before)."""

    def sizes(count, sparsity, names):
        out = []
        for i in range(count):
            if not sparsity(i).is_dense():
                raise ValueError(f"{name}: argument {names(i)} must be dense")
            out.append((names(i), sparsity(i).numel()))
        return tuple(out)

    return Signature(
        name=name,
        inputs=sizes(f.n_in(), f.sparsity_in, f.name_in),
        outputs=sizes(f.n_out(), f.sparsity_out, f.name_out),
    )


@dataclass(frozen=True)
class _Node:
    op: int
    args: tuple[int, ...] = ()
    source: tuple[int, int] = (-1, -1)  # (argument, element) of an OP_INPUT
    value: float = 0.0  # of an OP_CONST


def _graph(f: ca.Function) -> tuple[list[_Node], list[tuple[int, int, int]]]:
    """f's expression graph in SSA form, and its outputs as (argument, element, node)."""
    nodes: list[_Node] = []
    outputs: list[tuple[int, int, int]] = []
    holds: dict[int, int] = {}  # CasADi work slot -> node whose value it holds
    for k in range(f.n_instructions()):
        op, ins, outs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outputs.append((outs[0], outs[1], holds[ins[0]]))
            continue
        if op == ca.OP_ASSIGN:
            holds[outs[0]] = holds[ins[0]]
            continue
        if op == ca.OP_INPUT:
            node = _Node(op, source=(ins[0], ins[1]))
        elif op == ca.OP_CONST:
            node = _Node(op, value=f.instruction_constant(k))
        else:
            node = _Node(op, tuple(holds[i] for i in ins))
        holds[outs[0]] = len(nodes)
        nodes.append(node)
    return nodes, outputs


def _schedule(nodes: list[_Node], outputs: list[tuple[int, int, int]]) -> list[tuple[int, ...]]:
    """Statements in emission order: (node,) computes a node, (node, argument, element) stores one.

    Depth-first from each output, the operand that needs more registers first (Sethi-Ullman
    numbers of the expression tree), and every output stored as soon as it is computed, so
    that fewer values stay live and fewer are spilled. Measured once with callgrind on the double
    firmware step (x86-64, gcc -O2): 1950 instructions per call, against 2003 in CasADi's order.
    """
    need: list[int] = []
    for node in nodes:
        ranks = sorted((need[a] for a in node.args), reverse=True) + [0, 0]
        need.append(max(ranks[0], ranks[1] + 1) if node.args else 0)
    stores: dict[int, list[tuple[int, int]]] = {}
    for arg, element, n in outputs:
        stores.setdefault(n, []).append((arg, element))
    done: set[int] = set()
    order: list[tuple[int, ...]] = []
    for _, _, root in outputs:
        stack = [(root, False)]
        while stack:
            n, expanded = stack.pop()
            if n in done:
                continue
            if expanded:
                done.add(n)
                order.append((n,))
                order.extend((n, arg, element) for arg, element in stores.get(n, ()))
                continue
            stack.append((n, True))
            stack.extend((a, False) for a in sorted((a for a in nodes[n].args if a not in done), key=need.__getitem__))
    return order


@dataclass(frozen=True)
class Emitted:
    signature: Signature
    prototype: str  # without storage class or semicolon, for a header
    code: str
    n_temporaries: int  # local scalars of the C function, its only working storage


def emit_function(
    f: ca.Function,
    name: str,
    precision: Precision,
    storage: str = "",
    struct_inputs: dict[str, tuple[str, tuple[str, ...]]] | None = None,
    restrict: bool = False,
) -> Emitted:
    """C source of f as ``void name(inputs..., outputs...)``; matrices are column-major.

    struct_inputs maps an input argument to (C struct type, field names): that argument is then
    passed as ``const type *name`` and its element i read as ``name->fields[i]``. With restrict,
    the arguments are C99 restrict pointers: the compiler may then reload an input after an
    output store instead of keeping it in a register, but no two arguments may overlap.
    """
    sig = signature(f, name)
    struct_inputs = struct_inputs or {}

    def read(arg: int, element: int) -> str:
        arg_name = sig.inputs[arg][0]
        if arg_name in struct_inputs:
            return f"{arg_name}->{struct_inputs[arg_name][1][element]}"
        return f"{arg_name}[{element}]"

    body, n_slots, used = _statements(*_graph(f), read, [n for n, _ in sig.outputs], precision)
    qualifier = "restrict " if restrict else ""
    args = [
        f"const {struct_inputs[n][0]} *{qualifier}{n}"
        if n in struct_inputs
        else f"const {precision.real} {n}[{qualifier}{size}]"
        for n, size in sig.inputs
    ]
    args += [f"{precision.real} {n}[{qualifier}{size}]" for n, size in sig.outputs]
    prototype = f"void {name}({', '.join(args)})"
    lines = [f"{storage}{prototype} {{"]
    lines += _declarations(precision.real, n_slots, "  ")
    lines += [f"  (void){n};" for i, (n, _) in enumerate(sig.inputs) if i not in used]
    lines += body
    lines.append("}")
    return Emitted(sig, prototype, "\n".join(lines) + "\n", n_slots)


def _declarations(real: str, n_slots: int, indent: str) -> list[str]:
    """The locals a0 .. a<n_slots - 1>, sixteen to a line."""
    return [
        f"{indent}{real} {', '.join(f'a{i}' for i in range(start, min(start + 16, n_slots)))};"
        for start in range(0, n_slots, 16)
    ]


def _statements(
    nodes: list[_Node], outputs: list[tuple[int, int, int]], read, output_names: list[str], precision: Precision
) -> tuple[list[str], int, set[int]]:
    """C statements of the scheduled graph, with a local ``a<k>`` reused once its value is dead;
    also the number of locals and the inputs read."""
    order = _schedule(nodes, outputs)
    last_use: dict[int, int] = {}  # node -> index of the last statement that reads it
    for i, statement in enumerate(order):
        for a in nodes[statement[0]].args if len(statement) == 1 else statement[:1]:
            last_use[a] = i
    slot_of: dict[int, int] = {}
    free: list[int] = []  # a heap: the lowest free local is reused first, so the output is deterministic
    used: set[int] = set()
    n_slots = 0

    def operand(n: int) -> str:
        node = nodes[n]
        return precision.literal(node.value) if node.op == ca.OP_CONST else f"a{slot_of[n]}"

    body: list[str] = []
    for i, statement in enumerate(order):
        n, node = statement[0], nodes[statement[0]]
        if len(statement) == 3:
            body.append(f"  {output_names[statement[1]]}[{statement[2]}] = {operand(n)};")
            if last_use[n] == i and n in slot_of:
                heapq.heappush(free, slot_of[n])
            continue
        if node.op == ca.OP_CONST:
            continue
        if node.op == ca.OP_INPUT:
            used.add(node.source[0])
            expr = read(*node.source)
        else:
            expr = _expression(node, [operand(a) for a in node.args], nodes, precision)
            for a in set(node.args):
                if a in slot_of and last_use[a] == i:
                    heapq.heappush(free, slot_of[a])
        slot = heapq.heappop(free) if free else n_slots
        n_slots = max(n_slots, slot + 1)
        slot_of[n] = slot
        body.append(f"  a{slot} = {expr};")
    return body, n_slots, used


def _expression(node: _Node, a: list[str], nodes: list[_Node], p: Precision) -> str:
    op = node.op
    zero, one = p.literal(0.0), p.literal(1.0)
    if op in _BINARY:
        return _BINARY[op].format(*a)
    # NaN in the first operand propagates (C's fmin/fmax would drop it), and the comparison
    # compiles to one minsd/maxsd (vminnm on ARM) instead of a libm call.
    if op == ca.OP_FMIN:
        return f"({a[1]} < {a[0]} ? {a[1]} : {a[0]})"
    if op == ca.OP_FMAX:
        return f"({a[0]} < {a[1]} ? {a[1]} : {a[0]})"
    if op in _UNARY_CALL:
        return f"{p.call(_UNARY_CALL[op])}({a[0]})"
    if op in _BINARY_CALL:
        return f"{p.call(_BINARY_CALL[op])}({a[0]}, {a[1]})"
    if op in _COMPARE:
        return f"({p.real})({a[0]} {_COMPARE[op]} {a[1]})"
    if op == ca.OP_NEG:
        return f"-{a[0]}"
    if op == ca.OP_SQ:
        return f"{a[0]} * {a[0]}"
    if op == ca.OP_TWICE:
        return f"{a[0]} + {a[0]}"
    if op == ca.OP_INV:
        return f"{one} / {a[0]}"
    if op == ca.OP_NOT:
        return f"({p.real})(!{a[0]})"
    if op == ca.OP_IF_ELSE_ZERO:
        return f"({a[0]} != {zero} ? {a[1]} : {zero})"
    if op == ca.OP_SIGN:
        return f"({a[0]} > {zero} ? {one} : ({a[0]} < {zero} ? -{one} : {zero}))"
    if op == ca.OP_COPYSIGN:
        return f"{p.call('copysign')}({a[0]}, {a[1]})"
    if op == ca.OP_CONSTPOW:
        exponent = nodes[node.args[1]]
        if exponent.op == ca.OP_CONST and float(exponent.value).is_integer() and 2 <= exponent.value <= 4:
            return " * ".join([a[0]] * int(exponent.value))
        return f"{p.call('pow')}({a[0]}, {a[1]})"
    raise NotImplementedError(f"CasADi operation {op} has no C emission")


def count_operations(f: ca.Function) -> int:
    """Arithmetic and math operations, without inputs, outputs and constants."""
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_ASSIGN}
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in skip)


# Math the lane loops call through the vector math library (glibc's libmvec has each since 2.35).
LANE_MATH = ("sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "atan2", "pow")
_LANE_ARITY = {"atan2": 2, "pow": 2}


@dataclass(frozen=True)
class _LanePrecision(Precision):
    """Double precision whose math calls go to the SIMD-declared names of lane_math_declarations."""

    def call(self, name: str) -> str:
        return f"amcg_lane_{name}" if name in LANE_MATH else name


LANE_DOUBLE = _LanePrecision("double", "", np.float64)


def emit_lane_function(f: ca.Function, name: str, lanes: str, storage: str = "static ") -> Emitted:
    """f over `lanes` independent evaluations at once (double precision), every argument laid
    out [element][lane] with `lanes` a C constant.

    The body is the scalar function's inside one loop over the lanes, which the compiler
    vectorizes (``#pragma omp simd``): each local becomes a vector register, and the math calls
    go to the vector math library through lane_math_declarations(). IEEE semantics are kept (no
    fast-math), so a NaN in one lane stays in that lane.
    """
    sig = signature(f, name)
    outputs = [n for n, _ in sig.outputs]
    body, n_slots, used = _statements(
        *_graph(f), lambda arg, element: f"{sig.inputs[arg][0]}[{element}][l]", outputs, LANE_DOUBLE
    )
    stores = tuple(f"  {n}[" for n in outputs)
    body = [line.replace("] = ", "][l] = ", 1) if line.startswith(stores) else line for line in body]
    args = [f"const double (*restrict {n})[{lanes}]" for n, _ in sig.inputs]
    args += [f"double (*restrict {n})[{lanes}]" for n in outputs]
    prototype = f"void {name}({', '.join(args)})"
    lines = [f"{storage}{prototype} {{", "  int l;"]
    lines += [f"  (void){n};" for i, (n, _) in enumerate(sig.inputs) if i not in used]
    lines += ["#pragma omp simd", f"  for (l = 0; l < {lanes}; ++l) {{"]
    lines += _declarations("double", n_slots, "    ")
    lines += ["  " + line for line in body]
    lines += ["  }", "}"]
    return Emitted(sig, prototype, "\n".join(lines) + "\n", n_slots)


def lane_math_declarations() -> str:
    """LANE_MATH declared SIMD-callable (OpenMP) under names of their own bound to libm's symbols,
    so that GCC calls the vector variants (libmvec: _ZGVeN8v_sin, _ZGVdN4v_sin, ...) rather than
    scalar libm in a loop. Own names, because GCC fuses sin and cos of one argument into sincos,
    which has no vector variant, and glibc's math.h declares the variants only under fast-math;
    const (they are, without errno), because a loop with calls that may write memory is not
    if-converted, so its ternaries would keep it scalar."""
    out = []
    for fn in LANE_MATH:
        params = ", ".join(["double"] * _LANE_ARITY.get(fn, 1))
        out.append(
            "#pragma omp declare simd notinbranch\n"
            f'extern double amcg_lane_{fn}({params}) __asm__("{fn}") __attribute__((const, nothrow));'
        )
    return "\n".join(out)
