"""Certified evaluation of a bound ``C D^t rho^kappa``.

:func:`to_arb` encloses a symbol-free sympy expression (or an int, Fraction,
float or ``arb``) in a python-flint ``arb`` ball; :class:`CertifiedBound`
holds ``C, D, rho`` and gives ``floor(C D^t rho^kappa)`` exactly: with
rationals by integer arithmetic, otherwise from ``arb`` balls whose
precision is raised (128 to 8192 bits) until the floor is decided, ``None``
if it never is.

>>> from netlqr_theory.graphs import line
>>> b = CertifiedBound(sp.E, 2, sp.Rational(1, 2), line(3))
>>> b.floor(3, 1), b.floor(10, 0)
(10, 2783)
"""
from __future__ import annotations

from fractions import Fraction
from numbers import Rational as _RationalABC
from typing import Any

import numpy as np
import sympy as sp

from ..errors import InputError, NotCertifiedError
from ..graphs import NetworkGraph
from .symbols import substitute


# ------------------------------------------------------- certified evaluation
def to_arb(expr: Any, prec: int):
    """Enclosure of a symbol-free sympy expression (or int/Fraction/float/arb) at ``prec`` bits."""
    import flint
    from flint import arb

    with flint.ctx.workprec(prec):
        return _arb_rec(expr, arb, flint)


def _arb_rec(e: Any, arb, flint):
    if isinstance(e, arb):
        return e
    if isinstance(e, bool):
        raise InputError(f"not a number: {e!r}", culprit="constant")
    if isinstance(e, (int, np.integer)):
        return arb(int(e))
    if isinstance(e, Fraction):
        return arb(flint.fmpq(e.numerator, e.denominator))
    if isinstance(e, (float, np.floating)):
        q = Fraction(float(e))
        return arb(flint.fmpq(q.numerator, q.denominator))
    if not isinstance(e, sp.Basic):
        raise InputError(f"cannot evaluate {type(e).__name__} {e!r} as a constant", culprit="constant")
    if isinstance(e, sp.UnevaluatedExpr):
        return _arb_rec(e.args[0], arb, flint)
    if e.is_Integer:
        return arb(int(e))
    if e.is_Rational:
        return arb(flint.fmpq(int(e.p), int(e.q)))
    if e.is_Float:
        q = sp.Rational(e)
        return arb(flint.fmpq(int(q.p), int(q.q)))
    if e is sp.E:
        return arb.const_e()
    if e is sp.pi:
        return arb.pi()
    if isinstance(e, sp.log):
        return _arb_rec(e.args[0], arb, flint).log()
    if e.is_Add:
        out = arb(0)
        for a in e.args:
            out = out + _arb_rec(a, arb, flint)
        return out
    if e.is_Mul:
        out = arb(1)
        for a in e.args:
            out = out * _arb_rec(a, arb, flint)
        return out
    if e.is_Pow and len(e.args) == 2:
        base, ex = e.args
        b = _arb_rec(base, arb, flint)
        if ex.is_Integer:
            return b ** int(ex)
        if base is sp.E:
            return _arb_rec(ex, arb, flint).exp()
        return b ** _arb_rec(ex, arb, flint)
    if isinstance(e, sp.exp) and len(e.args) == 1:   # (sympy also calls E**x an exp)
        return _arb_rec(e.args[0], arb, flint).exp()
    raise NotCertifiedError(f"no certified evaluation for {e!r}", reason="unsupported expression")


def as_rational(x: Any) -> Fraction | None:
    if isinstance(x, bool):
        return None
    if isinstance(x, (int, np.integer)):
        return Fraction(int(x))
    if isinstance(x, (_RationalABC, float, np.floating)):
        return Fraction(x) if not isinstance(x, np.floating) else Fraction(float(x))
    if isinstance(x, sp.Basic) and x.is_Rational:
        return Fraction(int(x.p), int(x.q))
    if isinstance(x, sp.Basic) and x.is_Float:
        q = sp.Rational(x)
        return Fraction(int(q.p), int(q.q))
    return None


class CertifiedBound:
    """``C D^t rho^kappa``: certified floors and enclosures."""

    PRECS = (128, 512, 2048, 8192)

    def __init__(self, C: Any, D: Any, rho: Any, graph: NetworkGraph) -> None:
        vals = []
        for name, x in (("C", C), ("D", D), ("rho", rho)):
            if isinstance(x, sp.Basic):
                x = substitute(x, graph)
                if x.free_symbols:
                    raise InputError(f"{name} = {x} has free symbols {sorted(map(str, x.free_symbols))}",
                                     culprit=name)
            elif isinstance(x, str):
                raise InputError(f"{name} must be a number or a sympy expression, not a string", culprit=name)
            vals.append(x)
        self.exact = [as_rational(v) for v in vals]
        self.rational = all(q is not None for q in self.exact)
        self.raw = vals
        self._arb: dict[int, tuple] = {}
        lo = [self._enclosure(v, 128) for v in vals]
        for name, a, positive_only in (("C", lo[0], True), ("D", lo[1], True), ("rho", lo[2], False)):
            if not bool(a > 0):
                raise InputError(f"{name} must be positive (lem:conditionsForLQR2), got {a}", culprit=name)
        if not bool(lo[2] < 1):
            raise InputError(f"rho must lie in (0, 1) (lem:conditionsForLQR2), got {lo[2]}", culprit="rho")

    @staticmethod
    def _enclosure(v: Any, prec: int):
        return to_arb(v, prec)

    def _arbs(self, prec: int):
        if prec not in self._arb:
            self._arb[prec] = tuple(self._enclosure(v, prec) for v in self.raw)
        return self._arb[prec]

    def _power(self, which: int, e: int, prec: int):
        """``D**e`` (``which = 1``) or ``rho**e`` (``which = 2``) as an arb ball at ``prec`` bits, kept."""
        cache = self.__dict__.setdefault("_powers", {})
        key = (which, e, prec)
        if key not in cache:
            import flint

            with flint.ctx.workprec(prec):
                cache[key] = self._arbs(prec)[which] ** e
        return cache[key]

    def value(self, t: int, kappa: int, prec: int = 128):
        import flint

        C = self._arbs(prec)[0]
        Dt, rk = self._power(1, t, prec), self._power(2, kappa, prec)
        with flint.ctx.workprec(prec):
            return C * Dt * rk

    def _int_power(self, which: int, e: int) -> tuple[int, int]:
        """Numerator and denominator of ``D**e`` or ``rho**e`` (rational constants), kept."""
        cache = self.__dict__.setdefault("_int_powers", {})
        key = (which, e)
        if key not in cache:
            q = self.exact[which]
            cache[key] = (q.numerator ** e, q.denominator ** e)
        return cache[key]

    def floor(self, t: int, kappa: int) -> int | None:
        """``floor(C D^t rho^kappa)`` exactly, or None if undecided at the highest precision."""
        if self.rational:
            C = self.exact[0]
            (dn, dd), (rn, rd) = self._int_power(1, t), self._int_power(2, kappa)
            return (C.numerator * dn * rn) // (C.denominator * dd * rd)
        import flint

        for prec in self.PRECS:
            v = self.value(t, kappa, prec)
            with flint.ctx.workprec(prec):
                lo, hi = v.lower().floor().unique_fmpz(), v.upper().floor().unique_fmpz()
            if lo is not None and lo == hi:
                return int(lo)
        return self._exact_floor(t, kappa)

    def _exact_floor(self, t: int, kappa: int) -> int | None:
        """The floor by exact symbolic simplification, for a bound that is exactly an integer (a ball around
        an integer never decides its floor): ``2/sqrt(f)`` at ``f = 4`` is ``1``."""
        try:
            e = sp.simplify(sp.sympify(self.raw[0]) * sp.sympify(self.raw[1]) ** t
                            * sp.sympify(self.raw[2]) ** kappa)
        except (TypeError, ValueError, sp.SympifyError):
            return None
        if isinstance(e, sp.Basic) and e.is_Rational:
            return int(sp.floor(e))
        return None

    def ratio(self, t: int, kappa: int, count: int) -> float:
        import flint

        with flint.ctx.workprec(128):
            return float((self.value(t, kappa) / count).mid())

    def as_float(self, t: int, kappa: int) -> float:
        return float(self.value(t, kappa).mid())


def sympy_number(x: Any, name: str) -> sp.Expr:
    if isinstance(x, sp.Basic):
        return x
    q = as_rational(x)
    if q is None:
        raise InputError(f"{name} must be a number or a sympy expression, got {x!r}", culprit=name)
    return sp.Rational(q.numerator, q.denominator)

__all__ = ["to_arb", "as_rational", "sympy_number", "CertifiedBound"]
