"""Translate SymPy expressions into CasADi SX, sharing repeated subexpressions."""

from collections.abc import Mapping

import casadi as ca
import sympy as sp

_UNARY = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.atan: ca.atan,
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,
}


class Translator:
    """Memoised SymPy -> SX translation; one instance per function being built."""

    def __init__(self, bindings: Mapping[sp.Symbol, ca.SX]):
        self._memo: dict[sp.Basic, ca.SX] = dict(bindings)

    def expr(self, e: sp.Expr) -> ca.SX:
        if e in self._memo:
            return self._memo[e]
        out = self._translate(e)
        self._memo[e] = out
        return out

    def matrix(self, m: sp.Matrix) -> ca.SX:
        rows = [ca.horzcat(*[self.expr(m[i, j]) for j in range(m.cols)]) for i in range(m.rows)]
        return ca.vertcat(*rows)

    def _translate(self, e: sp.Expr) -> ca.SX:
        if e.is_Symbol:
            raise KeyError(f"unbound symbol {e}")
        if e.is_Number:
            return ca.SX(float(e))
        if e.is_Add:
            terms = [self.expr(a) for a in e.args]
            return sum(terms[1:], terms[0])
        if e.is_Mul:
            factors = [self.expr(a) for a in e.args]
            out = factors[0]
            for f in factors[1:]:
                out = out * f
            return out
        if e.is_Pow:
            return self._power(e)
        if e.func in _UNARY:
            return _UNARY[e.func](self.expr(e.args[0]))
        if e.func is sp.atan2:
            return ca.atan2(self.expr(e.args[0]), self.expr(e.args[1]))
        if e.func in (sp.Max, sp.Min):
            op = ca.fmax if e.func is sp.Max else ca.fmin
            args = [self.expr(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = op(out, a)
            return out
        raise NotImplementedError(f"no CasADi translation for {e.func}")

    def _power(self, e: sp.Pow) -> ca.SX:
        base, exp = self.expr(e.base), e.exp
        if exp == sp.Rational(1, 2):
            return ca.sqrt(base)
        if exp == -sp.Rational(1, 2):
            return 1 / ca.sqrt(base)
        if exp.is_Integer:
            n = int(exp)
            if n == -1:
                return 1 / base
            if n == 2:
                return base * base
            if n < 0:
                return 1 / ca.constpow(base, -n)
            return ca.constpow(base, n)
        return ca.power(base, self.expr(exp))
