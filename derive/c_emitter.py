"""Straight-line C99 from CasADi SX functions.

Each function becomes one C function with named array arguments, local scalars and no
work arrays, heap or static state, so it is reentrant. Constants and math calls follow the
chosen precision (``sinf`` and ``1.5f`` for float), so a single-precision unit really is
single precision (issue 5, item 2).
"""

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
_BINARY_CALL = {ca.OP_ATAN2: "atan2", ca.OP_FMIN: "fmin", ca.OP_FMAX: "fmax", ca.OP_POW: "pow", ca.OP_HYPOT: "hypot"}


@dataclass(frozen=True)
class Signature:
    name: str
    inputs: tuple[tuple[str, int], ...]
    outputs: tuple[tuple[str, int], ...]

    def prototype(self, real: str) -> str:
        args = [f"const {real} {n}[{size}]" for n, size in self.inputs]
        args += [f"{real} {n}[{size}]" for n, size in self.outputs]
        return f"void {self.name}({', '.join(args)})"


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


def _operand(slot: int) -> str:
    return f"a{slot}"


def emit_function(f: ca.Function, name: str, precision: Precision, storage: str = "") -> tuple[Signature, str]:
    """C source of f as ``void name(inputs..., outputs...)``; matrices are column-major."""
    sig = signature(f, name)
    n_slots = f.sz_w()
    body: list[str] = []
    consts: dict[int, float] = {}
    used_inputs: set[int] = set()
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins, outs = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            used_inputs.add(ins[0])
            consts.pop(outs[0], None)
            body.append(f"  a{outs[0]} = {sig.inputs[ins[0]][0]}[{ins[1]}];")
            continue
        if op == ca.OP_OUTPUT:
            body.append(f"  {sig.outputs[outs[0]][0]}[{outs[1]}] = a{ins[0]};")
            continue
        dst = outs[0]
        if op == ca.OP_CONST:
            value = f.instruction_constant(k)
            consts[dst] = value
            body.append(f"  a{dst} = {precision.literal(value)};")
            continue
        expr = _expression(op, ins, consts, precision)
        consts.pop(dst, None)
        body.append(f"  a{dst} = {expr};")
    lines = [f"{storage}{sig.prototype(precision.real)} {{"]
    lines += [f"  (void){n};" for i, (n, _) in enumerate(sig.inputs) if i not in used_inputs]
    if n_slots:
        for start in range(0, n_slots, 16):
            names = ", ".join(_operand(i) for i in range(start, min(start + 16, n_slots)))
            lines.append(f"  {precision.real} {names};")
    lines += body
    lines.append("}")
    return sig, "\n".join(lines) + "\n"


def _expression(op: int, ins: list[int], consts: dict[int, float], p: Precision) -> str:
    a = [_operand(i) for i in ins]
    zero, one = p.literal(0.0), p.literal(1.0)
    if op in _BINARY:
        return _BINARY[op].format(*a)
    if op in _UNARY_CALL:
        return f"{p.call(_UNARY_CALL[op])}({a[0]})"
    if op in _BINARY_CALL:
        return f"{p.call(_BINARY_CALL[op])}({a[0]}, {a[1]})"
    if op in _COMPARE:
        return f"({p.real})({a[0]} {_COMPARE[op]} {a[1]})"
    if op == ca.OP_ASSIGN:
        return a[0]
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
        exponent = consts.get(ins[1])
        if exponent is not None and float(exponent).is_integer() and 2 <= exponent <= 4:
            return " * ".join([a[0]] * int(exponent))
        return f"{p.call('pow')}({a[0]}, {a[1]})"
    raise NotImplementedError(f"CasADi operation {op} has no C emission")


def count_operations(f: ca.Function) -> int:
    """Arithmetic and math operations, without inputs, outputs and constants."""
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_ASSIGN}
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in skip)
