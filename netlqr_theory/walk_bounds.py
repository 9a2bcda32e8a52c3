"""The walk-count bounds of ``tab:theoretical_bound``, checked against exact counts.

Lemma ``lem:conditionsForLQR2`` asks for constants ``C > 0``, ``D > 0`` and
``rho in (0, 1)`` with

.. math::  |W^t_{i \\to j}(r)| \\le C D^t \\rho^\\kappa

for agents ``i, j`` that are "kappa-hop neighbours", and the paper's table
``tab:theoretical_bound`` gives ``C``, ``D``, ``rho`` and the bound for the
line, the cycle, the f-ary tree and the "4-regular grid".  This module holds

* the four rows as exact sympy expressions, exactly as printed
  (:func:`paper_row`), with both readings of the Cycle row, whose Bound column
  has ``e^{-kappa}`` while its rho column says ``e^{-1/2}``;
* certified evaluation of any bound ``C D^t rho^kappa`` (exact rationals, or
  python-flint ``arb`` balls whose precision is raised until the comparison
  with the exact integer count is decided) and the check of a bound against
  the exact counts of :mod:`netlqr_theory.walks` (:func:`check_bound`);
* the tightest constants found on an instance (a Pareto front,
  :func:`tightest_constants`) and the analytic bounds derived here
  (:func:`analytic_bound`);
* the table (:func:`table_rows`, :func:`format_table`) and the 21x21 grid
  figure (:func:`figure_data`, :func:`plot_figure`).

"kappa-hop neighbours" has two readings, both implemented (argument
``pairs``): ``"dist==kappa"`` (``j`` at distance exactly ``kappa``; the default,
as in ``lem:conditionsForLQR1`` where ``i, i'`` are "kappa, kappa+1-hop
neighbours" and in the paper's comment that the count "decreases with the
distance kappa between i and j") and ``"dist<=kappa"`` (``j`` in ``N_i^kappa``).
Since ``rho < 1`` the reading ``dist >= kappa`` is equivalent to
``dist == kappa`` (the largest admissible ``kappa`` binds), while under
``dist <= kappa`` a pair at distance 0 must satisfy ``C D^t rho^kappa >= count``
for every ``kappa``, which fails for large ``kappa`` on every graph.

Examples
--------
>>> from netlqr_theory.graphs import grid
>>> row = paper_row("grid")
>>> bool(sp.simplify(row.D - 5 * sp.E**2 / 2) == 0), row.consistent
(True, True)
>>> res = check_bound(grid(11, 11), 1, *paper_row("grid").constants(), tmax=10, kappamax=10)
>>> res.verdict, res.violations
('holds', [])
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from fractions import Fraction
from numbers import Rational as _RationalABC
from typing import Any, Iterable, Sequence

import numpy as np
import sympy as sp

from .errors import InputError, NotCertifiedError
from ._output import check_figure_prefix
from .graphs import NetworkGraph, as_graph
from .walks import _sparse_expanded

#: Symbols of the table: walk length, distance, number of nodes, tree arity.
t_sym = sp.Symbol("t", integer=True, nonnegative=True)
kappa_sym = sp.Symbol("kappa", integer=True, nonnegative=True)
n_sym = sp.Symbol("n", integer=True, positive=True)
f_sym = sp.Symbol("f", integer=True, positive=True)

PAIR_READINGS = ("dist==kappa", "dist<=kappa")
FAMILIES = ("line", "cycle", "tree", "grid")


# ------------------------------------------------------------ the paper's rows
def _u(cls, *args):
    return cls(*args, evaluate=False)


@dataclass(frozen=True)
class PaperRow:
    """One row of ``tab:theoretical_bound``, exactly as printed.

    Attributes
    ----------
    family : str
        ``"line"``, ``"cycle"``, ``"tree"`` (f-ary tree) or ``"grid"`` (the
        "4-regular grid").
    C, D, rho : sympy.Expr
        The C, D and rho columns (possibly in the symbols ``n`` and ``f``).
    bound : sympy.Expr
        The Bound column, in ``t``, ``kappa``, ``n``, ``f``.
    readings : dict
        reading name -> ``(C, D, rho)``.  A consistent row (its Bound column
        equals ``C D^t rho^kappa``) has the single reading ``"printed"``; an
        inconsistent row has ``"bound"`` (the constants of the Bound column)
        and ``"columns"`` (the C, D, rho columns).
    consistent : bool
        Whether the Bound column equals ``C D^t rho^kappa`` identically
        (decided by sympy on the logarithms).
    default_reading : str
        The reading used when none is named: ``"printed"``, or ``"bound"`` for
        an inconsistent row (the Bound column is what the caption and the
        figure call "the theoretical bound", and it is the stronger claim).
    printed : dict
        The LaTeX of each cell, verbatim from the paper's source.
    """

    family: str
    C: sp.Expr
    D: sp.Expr
    rho: sp.Expr
    bound: sp.Expr
    readings: dict
    consistent: bool
    default_reading: str
    printed: dict = field(default_factory=dict)

    def constants(self, reading: str | None = None) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        """``(C, D, rho)`` of a reading (default :attr:`default_reading`), as sympy expressions."""
        name = self.default_reading if reading is None else reading
        if name in self.readings:
            return self.readings[name]
        if self.consistent and name in ("bound", "columns"):
            return self.readings["printed"]
        raise InputError(f"the {self.family} row has the readings {sorted(self.readings)}, not {name!r}",
                         culprit="reading")


def _same_expression(a: sp.Expr, b: sp.Expr) -> bool:
    """``a == b`` identically, for positive products of powers (compared through logs)."""
    diff = sp.expand_log(sp.log(a) - sp.log(b), force=True)
    return sp.simplify(diff) == 0


def _rows() -> dict[str, PaperRow]:
    E, half, t, k, n, f = sp.E, sp.Rational(1, 2), t_sym, kappa_sym, n_sym, f_sym
    e2 = _u(sp.Pow, E, 2)
    spec = {
        "line": dict(
            C=E, D=_u(sp.Pow, _u(sp.Mul, sp.Rational(3, 2), E), sp.Rational(3, 2)),
            rho=_u(sp.Pow, E, -half), bound=None,
            printed={"Bound": r"e \cdot [(\frac{3e}{2})^{\frac{3}{2}}]^t \cdot [e^{-\frac{1}{2}}]^\kappa",
                     "C": "e", "D": r"(\frac{3e}{2})^{\frac{3}{2}}", "rho": r"e^{-\frac{1}{2}}"}),
        "cycle": dict(
            C=_u(sp.Mul, E, _u(sp.Pow, _u(sp.Mul, 2, n), -1)), D=_u(sp.Mul, sp.Rational(3, 2), e2),
            rho=_u(sp.Pow, E, -half), bound="cycle",
            printed={"Bound": r"\frac{e}{2n} (\frac{3}{2} e^{2})^t \cdot e^{-\kappa}", "C": r"\frac{e}{2n}",
                     "D": r"\frac{3}{2} e^{2}", "rho": r"e^{-\frac{1}{2}}"}),
        "tree": dict(
            C=sp.Integer(1), D=_u(sp.Mul, 2, e2, _u(sp.Pow, f, half)),
            rho=_u(sp.Mul, _u(sp.Pow, E, -1), _u(sp.Pow, f, -half)), bound=None,
            printed={"Bound": r"(2e^2 f^{\frac{1}{2}})^t (e^{-1}f^{-\frac{1}{2}})^{\kappa}", "C": "1",
                     "D": r"2e^2 f^{\frac{1}{2}}", "rho": r"e^{-1}f^{-\frac{1}{2}}"}),
        "grid": dict(
            C=_u(sp.Mul, E, sp.Rational(1, 2)), D=_u(sp.Mul, sp.Rational(5, 2), e2),
            rho=_u(sp.Pow, E, -1), bound=None,
            printed={"Bound": r"\frac{e}{2} (\frac{5e^2}{2})^t (e^{-1})^{\kappa}", "C": r"\frac{e}{2}",
                     "D": r"\frac{5e^2}{2}", "rho": r"e^{-1}"}),
    }
    out = {}
    for fam, s in spec.items():
        C, D, rho = s["C"], s["D"], s["rho"]
        if s["bound"] == "cycle":
            # printed: e/(2n) (3/2 e^2)^t . e^{-kappa}
            bound = _u(sp.Mul, C, _u(sp.Pow, D, t), _u(sp.Pow, E, -k))
            bound_rho = _u(sp.Pow, E, -1)
        elif fam == "tree":
            bound = _u(sp.Mul, _u(sp.Pow, D, t), _u(sp.Pow, rho, k))
            bound_rho = rho
        else:
            bound = _u(sp.Mul, C, _u(sp.Pow, D, t), _u(sp.Pow, rho, k))
            bound_rho = rho
        # the Bound column's own constants must reproduce it exactly
        assert _same_expression(bound, C * D**t * bound_rho**k)
        consistent = _same_expression(bound, C * D**t * rho**k)
        if consistent:
            readings = {"printed": (C, D, rho)}
        else:
            readings = {"bound": (C, D, bound_rho), "columns": (C, D, rho)}
        out[fam] = PaperRow(fam, C, D, rho, bound, readings, consistent,
                            "printed" if consistent else "bound", s["printed"])
    return out


_ROWS: dict[str, PaperRow] | None = None
_ALIASES = {"line": "line", "path": "line", "cycle": "cycle", "circle": "cycle", "tree": "tree",
            "f-ary tree": "tree", "grid": "grid", "4-regular grid": "grid"}


def paper_row(family: str) -> PaperRow:
    """The row of ``tab:theoretical_bound`` for a graph family, exactly as printed.

    Parameters
    ----------
    family : str
        ``"line"``, ``"cycle"``, ``"tree"`` or ``"grid"``.

    Returns
    -------
    PaperRow

    Raises
    ------
    InputError
        For a family the table does not list.

    Examples
    --------
    The Cycle row is internally inconsistent (Bound column ``e^{-kappa}``,
    rho column ``e^{-1/2}``); the other rows are consistent:

    >>> [paper_row(f).consistent for f in ("line", "cycle", "tree", "grid")]
    [True, False, True, True]
    >>> sorted(paper_row("cycle").readings)
    ['bound', 'columns']
    >>> C, D, rho = paper_row("cycle").constants("bound")
    >>> bool(sp.simplify(rho - sp.exp(-1)) == 0)
    True
    """
    global _ROWS
    if _ROWS is None:
        _ROWS = _rows()
    key = _ALIASES.get(str(family).lower())
    if key is None:
        raise InputError(f"tab:theoretical_bound has no row for family {family!r}; "
                         f"choose from {list(FAMILIES)}", culprit="family")
    return _ROWS[key]


def _family_of(graph: NetworkGraph) -> str:
    fam = graph.family
    if fam not in FAMILIES:
        raise InputError(f"graph {graph.describe()} is not one of the table's families {list(FAMILIES)} "
                         "(build it with graphs.line/cycle/tree/grid)", culprit="graph.family")
    return fam


def _substitute(expr: sp.Expr, graph: NetworkGraph) -> sp.Expr:
    subs = {n_sym: graph.n}
    if graph.family == "tree":
        subs[f_sym] = graph.params["f"]
    return expr.subs(subs)


def paper_constants_exact(graph, reading: str | None = None) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """The table's ``(C, D, rho)`` for the graph's family, exact sympy numbers (``n``, ``f`` substituted).

    Examples
    --------
    >>> from netlqr_theory.graphs import cycle
    >>> C, D, rho = paper_constants_exact(cycle(99))
    >>> C
    E/198
    """
    graph = as_graph(graph)
    row = paper_row(_family_of(graph))
    return tuple(_substitute(x, graph) for x in row.constants(reading))   # constants are sympy already


def paper_constants(graph, reading: str | None = None) -> tuple[float, float, float]:
    """The table's ``(C, D, rho)`` for ``graph.family``, as floats.

    Row ``tab:theoretical_bound`` of ``graph.family`` with ``n = graph.n`` and
    ``f = graph.params["f"]`` substituted.  Certified enclosures:
    :func:`paper_constants_arb`; exact values: :func:`paper_constants_exact`.

    Parameters
    ----------
    graph : NetworkGraph (or spec string) of family line, cycle, tree or grid
    reading : str, optional
        ``"printed"`` (consistent rows), ``"bound"`` or ``"columns"`` (the
        Cycle row); default :attr:`PaperRow.default_reading`.

    Returns
    -------
    (float, float, float)

    Raises
    ------
    InputError
        If the graph has no family of the table, or the reading is unknown.

    Examples
    --------
    >>> from netlqr_theory.graphs import tree
    >>> C, D, rho = paper_constants(tree(2, 6))
    >>> C, abs(D - 2 * math.e**2 * 2**0.5) < 1e-12, abs(rho - 1 / (math.e * 2**0.5)) < 1e-15
    (1.0, True, True)
    """
    return tuple(float(x) for x in paper_constants_exact(graph, reading))


def paper_constants_arb(graph, reading: str | None = None, *, prec: int = 128):
    """The table's ``(C, D, rho)`` as python-flint ``arb`` balls (certified enclosures).

    Examples
    --------
    >>> import flint
    >>> from netlqr_theory.graphs import grid
    >>> C, D, rho = paper_constants_arb(grid(3, 3))
    >>> bool(C.overlaps(flint.arb.const_e() / 2)) and float(C.rad()) < 1e-30 and bool(rho < 0.37)
    True
    """
    return tuple(_to_arb(x, prec) for x in paper_constants_exact(graph, reading))


# ------------------------------------------------------- certified evaluation
def _to_arb(expr: Any, prec: int):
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


def _as_rational(x: Any) -> Fraction | None:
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


class _Bound:
    """``C D^t rho^kappa``: certified floors and enclosures."""

    PRECS = (128, 512, 2048, 8192)

    def __init__(self, C: Any, D: Any, rho: Any, graph: NetworkGraph) -> None:
        vals = []
        for name, x in (("C", C), ("D", D), ("rho", rho)):
            if isinstance(x, sp.Basic):
                x = _substitute(x, graph)
                if x.free_symbols:
                    raise InputError(f"{name} = {x} has free symbols {sorted(map(str, x.free_symbols))}",
                                     culprit=name)
            elif isinstance(x, str):
                raise InputError(f"{name} must be a number or a sympy expression, not a string", culprit=name)
            vals.append(x)
        self.exact = [_as_rational(v) for v in vals]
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
        return _to_arb(v, prec)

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
        return None

    def ratio(self, t: int, kappa: int, count: int) -> float:
        import flint

        with flint.ctx.workprec(128):
            return float((self.value(t, kappa) / count).mid())

    def as_float(self, t: int, kappa: int) -> float:
        return float(self.value(t, kappa).mid())


# ---------------------------------------------------------------- the check
@dataclass(frozen=True)
class WalkBoundCheck:
    """Result of checking ``|W^t_{i->j}(r)| <= C D^t rho^kappa`` on one graph (``lem:conditionsForLQR2``).

    Attributes
    ----------
    verdict : str
        ``"holds"`` (every comparison decided and satisfied), ``"violated"``
        (at least one certified violation), ``"inconclusive"`` (no violation but
        some comparison undecided, or only a subset of the pairs checked:
        see ``sources``) or ``"vacuous"`` (no pair of the reading in the range).
    violations : list of dict
        One entry per violated ``(t, kappa)``: the worst pair ``i -> j`` (largest
        count), ``count`` (exact int), ``bound`` (float value of
        ``C D^t rho^kappa``), ``floor`` (exact ``floor(bound)``), ``dist``
        (``dist(i, j)``) and ``n_pairs`` (number of ordered pairs violating).
    tightness : float or None
        ``min bound / count`` over the ``(t, kappa)`` with a positive count;
        below 1 exactly when violated.
    tightness_at : dict or None
        Where it is attained (``t``, ``kappa``, ``i``, ``j``, ``count``).
    n_checked : int
        Number of ``(t, kappa, i, j)`` comparisons (ordered pairs).
    n_undecided : int
        ``(t, kappa)`` cells whose comparison could not be certified.
    reading : str
        Pair reading: ``"dist==kappa"`` or ``"dist<=kappa"``.
    r, tmin, tmax, kappamin, kappamax : int
        The range checked (``t in [tmin, tmax]``, ``kappa in [kappamin, kappamax]``).
    graph : str
        ``graph.describe()``.
    sources : tuple of int or None
        ``None``: every ordered pair was checked.  Otherwise the work budget
        restricted the check to the pairs ``(i, j)`` with ``j`` in ``sources``
        (:attr:`WalkProfile.sources`): a violation found is a violation of the
        graph (with its witness), ``n_pairs`` and ``n_checked`` count the
        checked pairs only, and no violation gives ``"inconclusive"``, not
        ``"holds"`` (``holds_on_sources`` then says whether every checked
        comparison held).
    holds_on_sources : bool or None
        With ``sources``: True when every checked comparison was decided and
        held (the bound holds on the checked pairs); None for a full check.
    """

    verdict: str
    violations: list
    tightness: float | None
    n_checked: int
    reading: str
    tightness_at: dict | None = None
    n_undecided: int = 0
    r: int = 1
    tmin: int = 0
    tmax: int = 20
    kappamax: int = 20
    graph: str = ""
    kappamin: int = 0
    sources: tuple | None = None
    holds_on_sources: bool | None = None

    def to_dict(self) -> dict:
        """Plain JSON data."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _check_pairs(pairs: str) -> str:
    if pairs not in PAIR_READINGS:
        raise InputError(f"pairs must be one of {list(PAIR_READINGS)}, got {pairs!r}", culprit="pairs")
    return pairs


#: Largest ``tmax`` and ``kappamax`` of a walk profile or bound check, and the largest number of
#: ``(t, kappa)`` cells ``(tmax + 1) (kappamax + 1)``: every cell is an exact comparison with a certified
#: floor of the bound, so the cells bound the time (about 0.3 ms each, several times over for the
#: tightest constants).
MAX_TMAX = 200
MAX_KAPPAMAX = 1000
MAX_CELLS = 10_000


def range_limits_text(tname: str = "tmax", kname: str = "kappamax") -> str:
    """The limits of :func:`check_range`, in words (for error messages and help texts)."""
    return (f"{tname} <= {MAX_TMAX}, {kname} <= {MAX_KAPPAMAX} and ({tname} + 1)({kname} + 1) <= {MAX_CELLS}")


def check_range(tmax: Any, kappamax: Any, *, tname: str = "tmax", kname: str = "kappamax",
                tmin: Any = 0) -> tuple[int, int]:
    """Refuse a range ``t = 0..tmax``, ``kappa = 0..kappamax`` that is negative, not integer or too large.

    Limits: :data:`MAX_TMAX`, :data:`MAX_KAPPAMAX` and at most :data:`MAX_CELLS`
    cells ``(tmax + 1)(kappamax + 1)``.  ``tname`` and ``kname`` are the
    culprits named in the errors (for example ``"--tmax"``).

    >>> check_range(20, 20)
    (20, 20)
    >>> check_range(100000, 3, tname="--tmax")
    Traceback (most recent call last):
    ...
    netlqr_theory.errors.InputError: --tmax = 100000 exceeds the limit 200 (--tmax <= 200, ...)
    """
    for name, v in ((tname, tmax), (kname, kappamax), ("tmin", tmin)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"{name} must be a non-negative integer, got {v!r}", culprit=name)
    tmax, kappamax = int(tmax), int(kappamax)
    limits = range_limits_text(tname, kname)
    if tmax > MAX_TMAX:
        raise InputError(f"{tname} = {tmax} exceeds the limit {MAX_TMAX} ({limits})", culprit=tname)
    if kappamax > MAX_KAPPAMAX:
        raise InputError(f"{kname} = {kappamax} exceeds the limit {MAX_KAPPAMAX} ({limits}); distances "
                         "beyond the graph's diameter have no pairs", culprit=kname)
    if (tmax + 1) * (kappamax + 1) > MAX_CELLS:
        raise InputError(f"{tname} = {tmax} with {kname} = {kappamax} gives {(tmax + 1) * (kappamax + 1)} "
                         f"(t, kappa) cells; at most {MAX_CELLS} are supported ({limits})", culprit=tname)
    return tmax, kappamax


def _check_range(tmin: Any, tmax: Any, kappamax: Any) -> tuple[int, int, int]:
    tmax, kappamax = check_range(tmax, kappamax, tmin=tmin)
    if tmin > tmax:
        raise InputError(f"tmin = {tmin} exceeds tmax = {tmax}", culprit="tmin")
    return int(tmin), tmax, kappamax


@dataclass(frozen=True)
class WalkProfile:
    """Largest walk counts by length and distance: ``M(t, kappa) = max |W^t_{i->j}(r)|``.

    The maximum runs over the ordered pairs of the reading ``pairs``
    (``dist(i, j) == kappa`` or ``dist(i, j) <= kappa``); a bound
    ``C D^t rho^kappa`` holds on the instance iff it exceeds every ``M(t, kappa)``.

    Attributes
    ----------
    counts : tuple of tuple of int
        ``counts[t][kappa]`` (exact; 0 when there is no pair or no walk).
    witness : tuple of tuple
        ``witness[t][kappa] = (i, j)`` attaining it (``None`` without pairs).
    n_pairs : tuple of int
        ``n_pairs[kappa]``: number of ordered pairs of the reading.
    graph : str
    r, tmax, kappamax : int
    pairs : str
    minima : tuple of tuple or None
        ``minima[t][kappa]``: the smallest count over the same pairs (``None``
        without pairs); a bound below it is exceeded by all ``n_pairs[kappa]``
        pairs, so violating pairs need no second pass over the counts.
    sources : tuple of int or None
        ``None``: every ordered pair was counted (exact all-pairs profile).
        Otherwise the work budget (``max_work``) restricted the pairs to those
        ``(i, j)`` with ``j`` in ``sources``: every count, maximum, minimum,
        witness and ``n_pairs`` is then exact *for those pairs*, so the maxima
        are lower bounds of the graph's.
    """

    counts: tuple
    witness: tuple
    n_pairs: tuple
    graph: str
    r: int
    tmax: int
    kappamax: int
    pairs: str
    minima: tuple | None = None
    sources: tuple | None = None


#: Largest number of int64 limbs held per array (128 MB) when the sources are processed in blocks.
_BLOCK_ELEMENTS = 1 << 24


#: Default work budget of one walk profile: estimated element operations
#: (:func:`netlqr_theory.walks._work_per_source` times the number of sources), about half a minute
#: on one core.  Above it the pairs are restricted to a stated subset of sources (``WalkProfile.sources``).
DEFAULT_MAX_WORK = 2e10


def _profile_sources(graph: NetworkGraph, r: int, tmax: int, max_work: Any) -> tuple | None:
    """``None`` (all sources) if the all-pairs profile fits the work budget, else the sources to use."""
    from .walks import _spread_sources, _work_per_source

    if max_work is None:
        budget = DEFAULT_MAX_WORK
    elif isinstance(max_work, bool) or not isinstance(max_work, (int, float, np.integer, np.floating)) \
            or not max_work > 0:
        raise InputError(f"max_work must be a positive number, got {max_work!r}", culprit="max_work")
    else:
        budget = float(max_work)
    per = _work_per_source(graph, r, tmax)
    if per * graph.n <= budget:
        return None
    return _spread_sources(graph, r, max(1, int(budget // per)))


def _source_blocks(graph: NetworkGraph, r: int, tmax: int, sources: tuple | None = None) -> list[tuple]:
    """The sources (default all nodes) cut in blocks such that ``n * L * len(block)`` stays within
    ``_BLOCK_ELEMENTS``."""
    from .walks import _limbs_needed

    n = graph.n
    src = tuple(range(n)) if sources is None else tuple(sources)
    per_col = max(1, n * _limbs_needed(graph, r, tmax))
    m = max(1, min(max(len(src), 1), _BLOCK_ELEMENTS // per_col))
    return [src[c0:c0 + m] for c0 in range(0, len(src), m)]


def _block_classes(graph: NetworkGraph, block: tuple, kmax: int) -> list[np.ndarray]:
    """Flat positions ``i * m + col`` (``m = len(block)``, ascending) of the pairs ``(i, block[col])`` at
    distance ``d``, ``d = 0..kmax``."""
    flat = graph.dist[:, list(block)].ravel()
    return [np.flatnonzero(flat == d) for d in range(kmax + 1)]


def _lex_argmax(X: np.ndarray, idx: np.ndarray, bits: int) -> tuple[int, int]:
    """Largest count among the entries ``idx`` of the limb-major counts ``X`` (``(L, n, m)``, normalised)
    and its first position in ``idx``.

    Limbs are compared from the top one down (the counts are normalised, so
    the lexicographic order of the limbs is the order of the integers); only
    the entries tied so far are read again.
    """
    value, pos, _ = _lex_extremes(X, idx, bits, minimum=False)
    return value, pos


def _lex_extremes(X: np.ndarray, idx: np.ndarray, bits: int,
                  minimum: bool = True) -> tuple[int, int, int | None]:
    """``(largest count, first position in idx attaining it, smallest count or None)``, as :func:`_lex_argmax`."""
    pos = None
    value = 0
    lo = None                    # candidates for the minimum (None: the same entries as for the maximum)
    low = 0 if minimum else None
    for k in range(X.shape[0] - 1, -1, -1):
        limb = X[k].reshape(-1)
        v = limb.take(idx)
        mx = int(v.max())
        value |= mx << (bits * k)
        if minimum:
            w = v if lo is None else limb.take(lo)
            mn = int(w.min())
            low |= mn << (bits * k)
            if lo is not None or mn != mx:         # the two searches part here
                if lo is None:
                    lo = idx
                keep_lo = w == mn
                if not keep_lo.all():
                    lo = lo[keep_lo]
        if k == 0:                                 # last limb: the first maximum among the ties
            first = int(np.argmax(v))
            return value, first if pos is None else int(pos[first]), low
        keep = v == mx
        if not keep.all():
            sel = np.flatnonzero(keep)
            idx = idx[sel]
            pos = sel if pos is None else pos[sel]
    return value, 0 if pos is None else int(pos[0]), low


def _count_above(X: np.ndarray, idx: np.ndarray, bits: int, threshold: int) -> int:
    """Number of entries ``idx`` of the limb-major counts ``X`` (normalised) exceeding ``threshold >= 0``."""
    L = X.shape[0]
    if threshold >> (bits * L):
        return 0
    mask = (1 << bits) - 1
    gt = np.zeros(idx.size, dtype=bool)
    eq = np.ones(idx.size, dtype=bool)
    for k in range(L - 1, -1, -1):
        v = X[k].reshape(-1).take(idx)
        f = (threshold >> (bits * k)) & mask
        gt |= eq & (v > f)
        eq &= v == f
        if not eq.any():
            break
    return int(np.count_nonzero(gt))


@lru_cache(maxsize=8)
def _distance_profile(graph: NetworkGraph, r: int, tmax: int, kappamax: int, sources: tuple | None = None):
    """Per ``(t, d)``: the largest count over pairs at distance exactly ``d``, and its first pair.

    "First" is the smallest ``i * n + j`` among the pairs attaining the maximum.
    The sources (default all; else the pairs ``(i, j)`` with ``j`` in
    ``sources``) are processed in column blocks (:func:`_source_blocks`); the
    maxima are found on the limbs, without forming Python integers.
    """
    from .walks import _limb_steps

    n = graph.n
    K = min(kappamax, _max_distance(graph)) + 1     # no pair lies farther apart: the rest is padding
    best: list[list] = [[None] * K for _ in range(tmax + 1)]
    low: list[list] = [[None] * K for _ in range(tmax + 1)]
    npairs = [0] * K
    for block in _source_blocks(graph, r, tmax, sources):
        classes = _block_classes(graph, block, K - 1)
        m = len(block)
        for d, idx in enumerate(classes):
            npairs[d] += int(idx.size)
        for t, X, bits in _limb_steps(graph, r, tmax, block):
            row, lrow = best[t], low[t]
            for d, idx in enumerate(classes):
                if idx.size == 0:
                    continue
                value, k, mn = _lex_extremes(X, idx, bits)
                i, col = divmod(int(idx[k]), m)
                flat = i * n + block[col]
                cur = row[d]
                if cur is None or value > cur[0] or (value == cur[0] and flat < cur[1]):
                    row[d] = (value, flat)
                if lrow[d] is None or mn < lrow[d]:
                    lrow[d] = mn
    pad = kappamax + 1 - K
    counts = tuple(tuple(0 if c is None else c[0] for c in row) + (0,) * pad for row in best)
    wit = tuple(tuple(None if c is None else divmod(c[1], n) for c in row) + (None,) * pad for row in best)
    return (counts, wit, tuple(npairs) + (0,) * pad,
            tuple(tuple(lrow) + (None,) * pad for lrow in low))


@lru_cache(maxsize=16)
def _max_distance(graph: NetworkGraph) -> int:
    """The largest finite hop distance of the graph (its diameter when connected; 0 for one node)."""
    D = graph.dist
    finite = D[np.isfinite(D)]
    return int(finite.max()) if finite.size else 0


def walk_profile(graph, r: int, *, tmax: int = 20, kappamax: int = 20,
                 pairs: str = "dist==kappa", max_work: float | None = None) -> WalkProfile:
    """The largest exact walk count ``M(t, kappa)`` for each length and distance (``lem:conditionsForLQR2``).

    Parameters
    ----------
    graph : NetworkGraph or spec string
    r : int
        Range of ``G(r)``.
    tmax, kappamax : int
        ``t = 0..tmax``, ``kappa = 0..kappamax``.
    pairs : str
        ``"dist==kappa"`` (default) or ``"dist<=kappa"``.
    max_work : float, optional
        Work budget in estimated element operations (default
        :data:`DEFAULT_MAX_WORK`; ``math.inf`` for no budget).  When the exact
        all-pairs profile would exceed it, only the pairs ``(i, j)`` with ``j``
        in a deterministic subset of sources are counted (half the nodes with
        the most walks, half evenly spaced), recorded in
        :attr:`WalkProfile.sources`.

    Returns
    -------
    WalkProfile

    Examples
    --------
    On a long path the most walks of length ``t`` between nodes at distance
    ``kappa`` are ``binomial(t, (t + kappa)/2)`` (pairs far from the ends):

    >>> from math import comb
    >>> from netlqr_theory.graphs import line
    >>> prof = walk_profile(line(41), 1, tmax=8, kappamax=4)
    >>> prof.counts[8][2] == comb(8, 5), prof.counts[8][3]
    (True, 0)
    """
    graph = as_graph(graph)
    pairs = _check_pairs(pairs)
    _, tmax, kappamax = _check_range(0, tmax, kappamax)
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 0:
        raise InputError(f"r must be a non-negative integer, got {r!r}", culprit="r")
    sources = _profile_sources(graph, int(r), tmax, max_work)
    counts, wit, npairs, low = _distance_profile(graph, int(r), tmax, kappamax, sources)
    if pairs == "dist<=kappa":
        cum_c, cum_w, cum_l = [], [], []
        for t in range(tmax + 1):
            best, at, mn, rc, rw, rl = 0, None, None, [], [], []
            for k in range(kappamax + 1):
                if wit[t][k] is not None and (at is None or counts[t][k] > best):
                    best, at = counts[t][k], wit[t][k]
                if low[t][k] is not None and (mn is None or low[t][k] < mn):
                    mn = low[t][k]
                rc.append(best)
                rw.append(at)
                rl.append(mn)
            cum_c.append(tuple(rc))
            cum_w.append(tuple(rw))
            cum_l.append(tuple(rl))
        counts, wit, low = tuple(cum_c), tuple(cum_w), tuple(cum_l)
        npairs = tuple(int(sum(npairs[: k + 1])) for k in range(kappamax + 1))
    return WalkProfile(counts, wit, npairs, graph.describe(), int(r), tmax, kappamax, pairs, low, sources)


_VIOLATION_CACHE: dict = {}


def _violating_pairs(graph: NetworkGraph, r: int, pairs: str, cells: dict, kappamax: int,
                     sources: tuple | None = None) -> dict:
    """Number of ordered pairs violating, per violated ``(t, kappa)`` (``cells`` maps it to the floor).

    One pass over the walk counts (up to the largest ``t`` needed) answers
    every ``(t, d, floor)`` not already known; the answers are kept per graph,
    ``r`` and sources (the checks of one instance ask for the same cells
    again, e.g. the ``t >= 1`` reading of the same bound).  With ``sources``,
    only the pairs ``(i, j)``, ``j`` in ``sources``, are counted.
    """
    from .walks import _limb_steps

    key = (graph, int(r), sources)
    known = _VIOLATION_CACHE.get(key)
    if known is None:
        if len(_VIOLATION_CACHE) >= 8:
            _VIOLATION_CACHE.pop(next(iter(_VIOLATION_CACHE)))
        known = _VIOLATION_CACHE[key] = {}
    need: dict[int, set] = {}
    for (t, k), fl in cells.items():
        members = [k] if pairs == "dist==kappa" else range(k + 1)
        for d in members:
            if (t, d, fl) not in known:
                need.setdefault(t, set()).add((d, fl))
    if need:
        tmax = max(need)
        dmax = max(d for s in need.values() for d, _ in s)
        found = {(t, d, fl): 0 for t, s in need.items() for d, fl in s}
        for block in _source_blocks(graph, r, tmax, sources):
            classes = _block_classes(graph, block, dmax)
            for t, X, bits in _limb_steps(graph, r, tmax, block):
                for d, fl in need.get(t, ()):
                    if classes[d].size:
                        found[(t, d, fl)] += _count_above(X, classes[d], bits, fl)
        known.update(found)
    out = {}
    for (t, k), fl in cells.items():
        members = [k] if pairs == "dist==kappa" else range(k + 1)
        out[(t, k)] = int(sum(known[(t, d, fl)] for d in members))
    return out


def check_bound(graph, r: int, C: Any, D: Any, rho: Any, *, tmax: int = 20, kappamax: int = 20,
                pairs: str = "dist==kappa", tmin: int = 0, kappamin: int = 0,
                max_work: float | None = None) -> WalkBoundCheck:
    """Check ``|W^t_{i->j}(r)| <= C D^t rho^kappa`` for every ``t``, ``kappa`` and pair in range.

    The condition of ``lem:conditionsForLQR2`` on one graph, for
    ``t = tmin..tmax`` and ``kappa = 0..kappamax``, over the ordered pairs
    ``(i, j)`` that are "kappa-hop neighbours" in the reading ``pairs``
    (``"dist==kappa"``: ``dist(i, j) = kappa``; ``"dist<=kappa"``:
    ``dist(i, j) <= kappa``; distances in the underlying graph ``G``).  Counts
    are exact integers; each comparison ``count <= bound`` is decided
    exactly as ``count <= floor(bound)`` with ``floor(bound)`` certified
    (exact rational arithmetic when ``C, D, rho`` are rational, else ``arb``
    balls at increasing precision).

    Parameters
    ----------
    graph : NetworkGraph or spec string
    r : int
        Range of the expanded graph ``G(r)``.
    C, D, rho : number or sympy expression
        ``C > 0``, ``D > 0``, ``0 < rho < 1``; int, Fraction, float (its exact
        binary value), sympy expressions (``n`` and ``f`` are replaced by the
        graph's values) or ``flint.arb`` balls.
    tmax, kappamax, tmin, kappamin : int
        The range ``tmin <= t <= tmax``, ``kappamin <= kappa <= kappamax``.
    pairs : str
        ``"dist==kappa"`` (default) or ``"dist<=kappa"``.
    max_work : float, optional
        Work budget of the exact counts (:func:`walk_profile`); above it only a
        stated subset of sources is checked (:attr:`WalkBoundCheck.sources`).

    Returns
    -------
    WalkBoundCheck

    Raises
    ------
    InputError
        For constants outside the lemma's ranges, an unknown reading or a bad range.

    Examples
    --------
    On a path, ``|W^t_{i->j}| <= (rho + 1/rho)^t rho^kappa`` (derived here,
    :func:`analytic_bound`); a bound too small by a factor 2 is caught with a witness:

    >>> from netlqr_theory.graphs import line
    >>> check_bound(line(12), 1, 1, Fraction(5, 2), Fraction(1, 2), tmax=12, kappamax=11).verdict
    'holds'
    >>> bad = check_bound(line(12), 1, Fraction(1, 2), Fraction(5, 2), Fraction(1, 2), tmax=12)
    >>> v = bad.violations[0]
    >>> bad.verdict, (v["t"], v["kappa"], v["count"], v["floor"])
    ('violated', (0, 0, 1, 0))
    """
    graph = as_graph(graph)
    pairs = _check_pairs(pairs)
    tmin, tmax, kappamax = _check_range(tmin, tmax, kappamax)
    if isinstance(kappamin, bool) or not isinstance(kappamin, (int, np.integer)) or not 0 <= kappamin:
        raise InputError(f"kappamin must be a non-negative integer, got {kappamin!r}", culprit="kappamin")
    bound = _Bound(C, D, rho, graph)
    prof = walk_profile(graph, r, tmax=tmax, kappamax=kappamax, pairs=pairs, max_work=max_work)
    return _decide(graph, prof, bound, tmin, kappamin=int(kappamin))


def _decide(graph: NetworkGraph, prof: WalkProfile, bound: "_Bound", tmin: int,
            count_pairs: bool = True, kappamin: int = 0) -> WalkBoundCheck:
    violations: list[dict] = []
    cells: dict = {}
    best: tuple[float, dict] | None = None
    n_checked = 0
    n_undecided = 0
    for t in range(tmin, prof.tmax + 1):
        for kappa in range(kappamin, prof.kappamax + 1):
            if prof.n_pairs[kappa] == 0:
                continue
            n_checked += prof.n_pairs[kappa]
            mx = prof.counts[t][kappa]
            if mx == 0:
                continue
            i, j = prof.witness[t][kappa]
            ratio = bound.ratio(t, kappa, mx)
            if best is None or ratio < best[0]:
                best = (ratio, {"t": t, "kappa": kappa, "i": i, "j": j, "count": mx})
            fl = bound.floor(t, kappa)
            if fl is None:
                n_undecided += 1
                continue
            if mx > fl:
                low = None if prof.minima is None else prof.minima[t][kappa]
                every = low is not None and low > fl       # even the smallest count exceeds the bound
                if not every:
                    cells[(t, kappa)] = fl
                violations.append({"t": t, "kappa": kappa, "i": i, "j": j, "count": mx,
                                   "bound": bound.as_float(t, kappa), "floor": fl,
                                   "dist": int(graph.dist[i, j]),
                                   "n_pairs": prof.n_pairs[kappa] if (every and count_pairs) else None})
    if cells and count_pairs:
        npairs = _violating_pairs(graph, prof.r, prof.pairs, cells, prof.kappamax, prof.sources)
        for v in violations:
            if (v["t"], v["kappa"]) in cells:
                v["n_pairs"] = npairs[(v["t"], v["kappa"])]
    partial = prof.sources is not None
    if violations:
        verdict = "violated"
    elif n_undecided or partial:
        verdict = "inconclusive"
    elif n_checked == 0:
        verdict = "vacuous"
    else:
        verdict = "holds"
    return WalkBoundCheck(verdict=verdict, violations=violations, tightness=None if best is None else best[0],
                          n_checked=n_checked, reading=prof.pairs, tightness_at=None if best is None else best[1],
                          n_undecided=n_undecided, r=prof.r, tmin=tmin, tmax=prof.tmax,
                          kappamax=prof.kappamax, graph=graph.describe(), kappamin=kappamin,
                          sources=prof.sources,
                          holds_on_sources=(not violations and not n_undecided) if partial else None)


# ----------------------------------------------------- analytic bounds (derived here)
@dataclass(frozen=True)
class AnalyticBound:
    """A bound ``|W^t_{i->j}(r)| <= C D^t rho^kappa`` proved for every ``t >= 0`` (derived here).

    Attributes
    ----------
    C, D, rho : sympy.Expr
        Exact constants.
    family : str
        The family the proof covers.
    r : int
    method : str
        The argument (see docs/walks.md, "Analytic bounds (derived here)").
    """

    C: sp.Expr
    D: sp.Expr
    rho: sp.Expr
    family: str
    r: int
    method: str

    def constants(self) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        return self.C, self.D, self.rho


def _sympy_number(x: Any, name: str) -> sp.Expr:
    if isinstance(x, sp.Basic):
        return x
    q = _as_rational(x)
    if q is None:
        raise InputError(f"{name} must be a number or a sympy expression, got {x!r}", culprit=name)
    return sp.Rational(q.numerator, q.denominator)


#: Largest range ``r`` of :func:`analytic_bound` (its ``D`` is a sum of ``O(r)`` terms); the graphs of the
#: library have at most 10,000 nodes, so their ``G(r)`` stops changing below it.
MAX_ANALYTIC_RANGE = 10_000


def analytic_bound(graph, r: int, rho: Any) -> AnalyticBound:
    """The bound of ``lem:conditionsForLQR2`` proved for all ``t`` and all sizes of a family (derived here).

    For a graph ``H`` containing ``G(r)`` (same nodes or more, distances no
    smaller) and a positive weight ``phi`` with ``A_H phi <= lambda phi``,
    ``[A_H^t]_{ij} phi(j) <= (A_H^t phi)(i) <= lambda^t phi(i)``, so
    ``|W^t_{i->j}(r)| <= lambda^t phi(i)/phi(j)``.  With ``x = 1/rho``:

    * line: ``H`` = the integers with steps ``1..r``, ``phi(u) = x^{+-u}``:
      ``C = 1``, ``D = sum_{s=1}^r (rho^s + rho^-s)``;
    * cycle of ``n`` nodes: lift the walks to the integers and sum over the
      lifts ``k + m n`` of ``j``: ``C = (1 + rho^(n mod 2)) / (1 - rho^n)``,
      ``D`` as for the line;
    * f-ary tree: ``H`` = the (f+1)-regular tree, ``phi = x^b`` with ``b`` the
      Busemann function of an end beyond ``i`` on the ray from ``j``:
      ``C = 1``, ``D = sum_{s=1}^r [f^s rho^-s + sum_{m=1}^{s-1} (f-1) f^(s-m-1) rho^(2m-s) + rho^s]``
      (``rho + f/rho`` for ``r = 1``);
    * grid: ``H = Z^2`` with the steps of L1 length ``1..r``,
      ``phi(a, b) = x^{+-a +- b}``: ``C = 1``,
      ``D = sum_{1 <= |a|+|b| <= r} rho^(a+b)`` (``2 (rho + 1/rho)`` for ``r = 1``).

    For ``r = 1`` the line's and the grid's ``D(rho)`` are the smallest
    possible on the infinite path and lattice (the generating function
    ``(x + 1/x)^t`` is attained up to polynomial factors).

    Parameters
    ----------
    graph : NetworkGraph of family line, cycle, tree or grid
    r : int
        Range of ``G(r)``, ``r >= 1``.
    rho : number or sympy expression in (0, 1)

    Returns
    -------
    AnalyticBound

    Raises
    ------
    InputError
        For another family, ``r < 1``, ``r > MAX_ANALYTIC_RANGE`` (10,000) or ``rho`` outside ``(0, 1)``.

    Examples
    --------
    >>> from netlqr_theory.graphs import grid
    >>> b = analytic_bound(grid(9, 9), 1, sp.exp(-1))
    >>> bool(sp.simplify(b.D - 2 * (sp.E + sp.exp(-1))) == 0)
    True
    >>> check_bound(grid(9, 9), 1, *b.constants(), tmax=16).verdict
    'holds'
    """
    graph = as_graph(graph)
    fam = _family_of(graph)
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1:
        raise InputError(f"r must be an integer >= 1, got {r!r}", culprit="r")
    r = int(r)
    if r > MAX_ANALYTIC_RANGE:
        raise InputError(f"r = {r} exceeds {MAX_ANALYTIC_RANGE}, the largest range of the analytic bound "
                         f"(a sum of O(r) terms); on a graph whose largest distance is d, G(r) = G(d) "
                         f"for r >= d", culprit="r")
    rho = _sympy_number(rho, "rho")
    _Bound(1, 1, rho, graph)  # validates 0 < rho < 1
    x = 1 / rho
    one = sp.Integer(1)
    line_D = sp.Add(*[rho ** s + x ** s for s in range(1, r + 1)])
    if fam == "line":
        return AnalyticBound(one, line_D, rho, fam, r, "potential x^u on the integers (derived here)")
    if fam == "cycle":
        n = graph.n
        C = (1 + rho ** (n % 2)) / (1 - rho ** n)
        return AnalyticBound(C, line_D, rho, fam, r, "lift to the integers, sum over lifts (derived here)")
    if fam == "tree":
        f = int(graph.params["f"])
        coef: dict[int, int] = {}          # exponent of x -> coefficient (the same sum, gathered)
        for s_ in range(1, r + 1):
            coef[s_] = coef.get(s_, 0) + f ** s_
            coef[-s_] = coef.get(-s_, 0) + 1
            if f > 1:
                for m in range(1, s_):
                    coef[s_ - 2 * m] = coef.get(s_ - 2 * m, 0) + (f - 1) * f ** (s_ - m - 1)
        D = sp.Add(*[c * x ** e for e, c in sorted(coef.items()) if c])
        return AnalyticBound(one, D, rho, fam, r, "Busemann potential on the (f+1)-regular tree (derived here)")
    # sum over 1 <= |a| + |b| <= r of x^(a+b): the pairs with a + b = e number |e| + 1 + 2 floor((r - |e|)/2)
    # (a between 0 and e, then two more per unit of extra length), less the pair (0, 0) for e = 0
    D = sp.Add(*[(abs(e) + 1 + 2 * ((r - abs(e)) // 2) - (e == 0)) * x ** e for e in range(-r, r + 1)
                 if abs(e) + 1 + 2 * ((r - abs(e)) // 2) - (e == 0)])
    return AnalyticBound(one, D, rho, fam, r, "potential x^(a+b) on Z^2 (derived here)")


def implied_for_all_t(graph, r: int, C: Any, D: Any, rho: Any) -> bool | None:
    """Whether ``C D^t rho^kappa`` dominates the analytic bound of the family at the same ``rho``.

    If ``C >= C_an(rho)`` and ``D >= D_an(rho)`` (:func:`analytic_bound`), the
    bound holds for every ``t >= 0``, every ``kappa`` and every size of the
    family (a proof, not a finite check).  Three-valued: True (implied,
    certified with ``arb``), False (not implied: this is *not* a violation),
    None (undecided).

    Examples
    --------
    >>> from netlqr_theory.graphs import grid
    >>> implied_for_all_t(grid(11, 11), 1, *paper_constants_exact(grid(11, 11)))
    True
    """
    graph = as_graph(graph)
    rho = _sympy_number(rho, "rho")
    an = analytic_bound(graph, r, rho)
    out = True
    for mine, theirs in ((C, an.C), (D, an.D)):
        a = _to_arb(_substitute(mine, graph) if isinstance(mine, sp.Basic) else mine, 256)
        b = _to_arb(theirs, 256)
        if bool(a >= b):
            continue
        if bool(a < b):
            return False
        out = None
    return out


# ------------------------------------------------------------ tightest found
def _decimal_up(x: float, digits: int) -> Fraction:
    """A short decimal rational ``>= x`` (``digits`` significant digits)."""
    if x <= 0:
        return Fraction(0)
    e = math.floor(math.log10(x)) - digits + 1
    q = Fraction(10) ** e
    return math.ceil(Fraction(x) / q) * q


def _bump(x: Fraction, digits: int) -> Fraction:
    e = math.floor(math.log10(x)) - digits + 1
    return x + Fraction(10) ** e


@dataclass(frozen=True)
class TightestConstants:
    """The tightest constants found on one instance: a Pareto front of ``(C, D, rho)``.

    For each ``rho`` tried, the minimal ``C`` as a function of ``D`` is
    ``C(D) = max_{t, kappa} M(t, kappa) / (D^t rho^kappa)`` (``M`` from
    :func:`walk_profile`), a decreasing convex function in log-log; its
    vertices are the Pareto-optimal points listed here, from ``C = 1``
    (the least possible: ``t = 0, i = j`` has one walk) down to
    ``D = lambda_max(A_r)`` (no smaller ``D`` can hold for all ``t``).  Every
    point is rounded up to short decimals and certified by :func:`check_bound`
    over the range.  The result iterates over :attr:`front`.

    Attributes
    ----------
    front : tuple of (Fraction, Fraction, rho)
        Pareto points ``(C, D, rho)`` (``C``, ``D`` rational, rounded up; ``rho`` exact).
    best : (Fraction, Fraction, rho) or None
        The single choice: ``C = 1`` and the least ``D`` at ``rho_ref``.
        ``None`` with an empty front when ``G(r)`` has no edges (one node, or
        ``r = 0``): there is no walk of length ``t >= 1``, so ``C = 1`` with
        any ``D > 0`` holds and no least ``D`` exists.
    rho_ref : sympy.Expr
        The reference ``rho`` (the paper's for the family, else ``1/e``).
    spectral_radius : float
        ``lambda_max(A_r)``, the least ``D`` valid for every ``t``.
    certified : bool
        Every point was certified to hold over the range (False when only a
        subset of sources was checked).
    r, tmax, kappamax : int
    pairs : str
    graph : str
    sources : tuple of int or None
        ``None``: computed from every pair.  Otherwise the work budget
        restricted the counts to the pairs ``(i, j)`` with ``j`` in ``sources``
        (:attr:`WalkProfile.sources`): the points hold on those pairs only and
        are *lower bounds* of the tightest constants of the graph.
    """

    front: tuple
    best: tuple
    rho_ref: Any
    spectral_radius: float
    certified: bool
    r: int
    tmax: int
    kappamax: int
    pairs: str
    graph: str
    sources: tuple | None = None

    def __iter__(self):
        return iter(self.front)

    def __len__(self) -> int:
        return len(self.front)

    def __getitem__(self, k):
        return self.front[k]

    def at(self, rho: Any) -> list:
        """The front points with the given ``rho``."""
        rho = _sympy_number(rho, "rho")
        return [p for p in self.front if _same_number(p[2], rho)]


def _spectral_radius(graph: NetworkGraph, r: int) -> float:
    """``lambda_max(A_r)`` (float; only used to cut the front where no bound can hold for all t)."""
    from .walks import _product_plan

    plan = _product_plan(graph, r)
    if plan.degree == 0:
        return 0.0
    if graph.n <= 600:
        S, _ = _sparse_expanded(graph, r)
        return float(np.max(np.abs(np.linalg.eigvalsh(S.toarray().astype(float)))))
    from scipy.sparse.linalg import LinearOperator, eigsh

    if plan.kind == "sparse":
        op = plan.matrix.astype(float)
    else:                      # A_r = J - I - B, never formed
        B = None if plan.matrix is None else plan.matrix.astype(float)

        def mv(v):
            v = np.asarray(v, dtype=float).reshape(-1)
            out = v.sum() - v
            return out if B is None else out - B @ v

        op = LinearOperator((graph.n, graph.n), matvec=mv, dtype=float)
    return float(abs(eigsh(op, k=1, which="LA", return_eigenvectors=False)[0]))


def _log_profile(prof: WalkProfile, tmin: int = 0):
    """``[(t, [(kappa, log M)])]`` over the cells with a positive count."""
    out = []
    for t in range(tmin, prof.tmax + 1):
        cells = [(k, math.log(m)) for k, m in enumerate(prof.counts[t]) if m > 0]
        out.append((t, cells))
    return out


def _certify(graph, prof: WalkProfile, C: Fraction, D: Fraction, rho: Any, digits: int,
             which: str = "D") -> tuple[Fraction, Fraction] | None:
    """Raise ``D`` (or ``C``) by decimal steps until the bound is certified on the profile."""
    for _ in range(50):
        res = _decide(graph, prof, _Bound(C, D, rho, graph), 0, count_pairs=False)
        if res.verdict == "holds" or res.holds_on_sources:
            return C, D
        if res.verdict != "violated":
            return None
        if which == "D":
            D = _bump(D, digits)
        else:
            C = _bump(C, digits)
    return None


def smallest_D(graph, r: int, C: Any, rho: Any, *, tmax: int = 20, kappamax: int = 20,
               pairs: str = "dist==kappa", digits: int = 4, max_work: float | None = None) -> Fraction | None:
    """The least ``D`` (rounded up to ``digits`` significant digits, certified) with ``C``, ``rho`` fixed.

    ``D = max_{t >= 1, kappa} (M(t, kappa) / (C rho^kappa))^(1/t)`` over the
    range; ``None`` when no ``D`` works because ``C`` fails at ``t = 0``
    (``C < 1``: a node has one walk of length 0 to itself).  Past the work
    budget ``max_work`` (:func:`walk_profile`) the maxima are those of a subset
    of sources, and the ``D`` returned is only a lower bound of the least ``D``.

    Examples
    --------
    >>> from netlqr_theory.graphs import line
    >>> D = smallest_D(line(30), 1, 1, Fraction(1, 2), tmax=12, kappamax=12)
    >>> check_bound(line(30), 1, 1, D, Fraction(1, 2), tmax=12, kappamax=12).verdict
    'holds'
    >>> smallest_D(line(30), 1, Fraction(1, 3), Fraction(1, 2), tmax=12) is None
    True
    """
    graph = as_graph(graph)
    prof = walk_profile(graph, r, tmax=tmax, kappamax=kappamax, pairs=pairs, max_work=max_work)
    b = _Bound(C, 1, rho, graph)
    lc, lr = math.log(b.as_float(0, 0)), math.log(float(_to_arb(b.raw[2], 64).mid()))
    at0 = _decide(graph, _truncate(prof, 0), b, 0, count_pairs=False)
    if not (at0.verdict == "holds" or at0.holds_on_sources):
        return None
    d = -math.inf
    for t, cells in _log_profile(prof, 1):
        for k, lm in cells:
            d = max(d, (lm - lc - k * lr) / t)
    if d == -math.inf:
        return None
    out = _certify(graph, prof, _as_rational(C) if _as_rational(C) is not None else C,
                   _decimal_up(math.exp(d), digits), rho, digits)
    return None if out is None else out[1]


def _truncate(prof: WalkProfile, tmax: int) -> WalkProfile:
    return WalkProfile(prof.counts[: tmax + 1], prof.witness[: tmax + 1], prof.n_pairs, prof.graph,
                       prof.r, tmax, prof.kappamax, prof.pairs,
                       None if prof.minima is None else prof.minima[: tmax + 1], prof.sources)


def _same_number(a: Any, b: Any) -> bool:
    """``a == b`` for symbol-free numbers: structure first, then 128-bit balls, then sympy."""
    a, b = _sympy_number(a, "rho").doit(), _sympy_number(b, "rho").doit()
    if a == b:
        return True
    if not bool(_to_arb(a, 128).overlaps(_to_arb(b, 128))):
        return False
    return sp.simplify(a - b) == 0


def _reference_rho(graph: NetworkGraph) -> sp.Expr:
    if graph.family in FAMILIES:
        return paper_constants_exact(graph)[2]
    return sp.exp(-1)


def _default_rhos(graph: NetworkGraph) -> list:
    rhos = [sp.Rational(k, 10) for k in range(1, 10)]
    extra = [sp.exp(-1), sp.exp(-sp.Rational(1, 2))]
    if graph.family in FAMILIES:
        for rd in paper_row(graph.family).readings:
            extra.append(paper_constants_exact(graph, rd)[2])
    for e in extra:
        if not any(_same_number(e, q) for q in rhos):
            rhos.append(e)
    return sorted(rhos, key=float)


def tightest_constants(graph, r: int, *, tmax: int = 20, kappamax: int = 20, rhos: Sequence | None = None,
                       pairs: str = "dist==kappa", rho_ref: Any = None, digits: int = 4,
                       max_work: float | None = None) -> TightestConstants:
    """Pareto front of the constants ``(C, D, rho)`` of ``lem:conditionsForLQR2`` on one instance.

    See :class:`TightestConstants` for the construction.  The front is exact
    for the range ``t <= tmax``, ``kappa <= kappamax`` (other ranges need a
    bound valid for all ``t``, such as :func:`analytic_bound`).

    Parameters
    ----------
    graph : NetworkGraph or spec string
    r : int
    tmax, kappamax : int
    rhos : sequence, optional
        Values of ``rho`` to try (default ``0.1, ..., 0.9``, ``e^-1``,
        ``e^-1/2`` and the paper's ``rho`` for the family).
    pairs : str
        Pair reading (default ``"dist==kappa"``).
    rho_ref : optional
        The ``rho`` of :attr:`TightestConstants.best`.
    digits : int
        Significant digits of the rounded-up ``C`` and ``D``.
    max_work : float, optional
        Work budget of the exact counts (:func:`walk_profile`); above it the
        front comes from a subset of sources (:attr:`TightestConstants.sources`)
        and is only a lower bound.

    Returns
    -------
    TightestConstants

    Examples
    --------
    >>> from netlqr_theory.graphs import cycle
    >>> tc = tightest_constants(cycle(15), 1, tmax=10, kappamax=7, rhos=[Fraction(1, 2)])
    >>> tc.certified and all(check_bound(cycle(15), 1, *p, tmax=10, kappamax=7).verdict == "holds" for p in tc)
    True
    >>> C, D, rho = tc.best
    >>> C == 1 and D < 2.5           # below the analytic rho + 1/rho = 2.5, valid for t <= 10 only
    True
    """
    from . import _threads

    _threads.apply_default()
    graph = as_graph(graph)
    prof = walk_profile(graph, r, tmax=tmax, kappamax=kappamax, pairs=pairs, max_work=max_work)
    if rhos is None:
        rhos = _default_rhos(graph)
        rho_ref = _reference_rho(graph) if rho_ref is None else _sympy_number(rho_ref, "rho_ref")
    else:
        rhos = [_sympy_number(x, "rho") for x in rhos]
        if not rhos:
            raise InputError("rhos must not be empty", culprit="rhos")
        rho_ref = rhos[0] if rho_ref is None else _sympy_number(rho_ref, "rho_ref")
    if not any(_same_number(rho_ref, q) for q in rhos):
        rhos = sorted(list(rhos) + [rho_ref], key=float)
    lam = _spectral_radius(graph, int(r))
    logs = _log_profile(prof)
    front, certified, best = [], True, None
    for rho in rhos:
        lr = math.log(float(rho))
        pts = []
        for t, cells in logs:
            if cells:
                pts.append((t, max(lm - k * lr for k, lm in cells)))
        # upper convex hull of (t, a_t); its edges are the Pareto vertices
        hull: list = []
        for p in pts:
            while len(hull) >= 2 and (hull[-1][1] - hull[-2][1]) * (p[0] - hull[-2][0]) <= \
                    (p[1] - hull[-2][1]) * (hull[-1][0] - hull[-2][0]):
                hull.pop()
            hull.append(p)
        vertices = []
        for (p, ap), (q, aq) in zip(hull, hull[1:]):
            d = (aq - ap) / (q - p)
            if lam > 0 and d < math.log(lam):
                d = math.log(lam)
                vertices.append((max(0.0, ap - p * d), d))
                break
            vertices.append((max(0.0, ap - p * d), d))
        else:
            if lam > 0 and hull and (not vertices or vertices[-1][1] > math.log(lam)):
                q, aq = hull[-1]
                vertices.append((max(0.0, aq - q * math.log(lam)), math.log(lam)))
        for k, (c, d) in enumerate(vertices):
            C0 = Fraction(1) if (k == 0 and c == 0.0) else _decimal_up(math.exp(c), digits)
            out = _certify(graph, prof, C0, _decimal_up(math.exp(d), digits), rho, digits)
            if out is None:
                certified = False
                continue
            if front and front[-1][:2] == out and front[-1][2] is rho:
                continue          # two vertices rounded to the same decimals
            front.append((out[0], out[1], rho))
            if k == 0 and _same_number(rho, rho_ref):
                best = front[-1]
    if best is None and front:
        best = front[0]
    return TightestConstants(tuple(front), best, rho_ref, lam, certified and prof.sources is None, int(r),
                             prof.tmax, prof.kappamax, pairs, graph.describe(), prof.sources)


# ------------------------------------------------------------------ the table
def paper_graphs(families: Sequence[str] | None = None, sizes: Sequence[int] | None = None) -> list[NetworkGraph]:
    """Instances of the table's families.

    Without ``sizes``: the sizes of the paper's experiments (line 99, cycle 99,
    binary tree 127 = ``tree(2, 6)``, grid 11x11 and 21x21).  With ``sizes``
    (numbers of nodes, each used for every family): ``line(n)``, ``cycle(n)``,
    the full binary tree with ``n = 2**(depth+1) - 1`` nodes and the square
    grid with ``n = side**2``.

    Raises
    ------
    InputError
        For an unknown family or a size the family cannot have.

    Examples
    --------
    >>> [g.describe() for g in paper_graphs()]
    ['line:99', 'cycle:99', 'tree:2:6', 'grid:11x11', 'grid:21x21']
    >>> [g.describe() for g in paper_graphs(["line", "grid"], [49])]
    ['line:49', 'grid:7x7']
    """
    from .graphs import cycle, grid, line, tree

    fams = list(FAMILIES) if families is None else [_ALIASES.get(str(f).lower(), f) for f in families]
    for f in fams:
        if f not in FAMILIES:
            raise InputError(f"unknown family {f!r}; choose from {list(FAMILIES)}", culprit="family")
    if sizes is None:
        default = {"line": [line(99)], "cycle": [cycle(99)], "tree": [tree(2, 6)],
                   "grid": [grid(11, 11), grid(21, 21)]}
        return [g for f in fams for g in default[f]]
    out = []
    for f in fams:
        for n in sizes:
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
                raise InputError(f"sizes must be positive integers, got {n!r}", culprit="n")
            n = int(n)
            if f == "line":
                out.append(line(n))
            elif f == "cycle":
                out.append(cycle(n))
            elif f == "tree":
                depth = (n + 1).bit_length() - 2
                if 2 ** (depth + 1) - 1 != n:
                    raise InputError(f"a full binary tree has 2**(depth+1) - 1 nodes, not {n}; "
                                     "use --graph tree:F:DEPTH for other trees", culprit="n")
                out.append(tree(2, depth))
            else:
                side = math.isqrt(n)
                if side * side != n:
                    raise InputError(f"a square grid has side**2 nodes, not {n}; use --graph grid:RxC",
                                     culprit="n")
                out.append(grid(side, side))
    return out


def _fmt_fraction(q: Any) -> float | None:
    return None if q is None else float(q)


def table_rows(graphs: Iterable | None = None, *, r: int | Sequence[int] = 1, tmax: int = 20,
               kappamax: int = 20, pairs: str = "dist==kappa", tightest: bool = True) -> list[dict]:
    """The rows of ``tab:theoretical_bound`` checked on instances, with the tightest constants found.

    One row per graph, ``r`` and reading of the family's row (the Cycle row
    has two).  Plain JSON data: the verdict in ``"holds"`` (a verdict word)
    for the pair reading ``pairs``, every violated ``(t, kappa)`` with its worst
    pair in ``"violations"``, the tightness (least bound/count), the verdict
    for ``t >= 1`` only and for the other pair reading, and under
    ``"tightest"`` the least ``D`` with the printed ``C`` and ``rho``, with
    ``C = 1``, and the analytic ``D`` valid for all ``t`` (derived here).

    Parameters
    ----------
    graphs : iterable of NetworkGraph or spec strings, optional
        Default :func:`paper_graphs`.
    r : int or sequence of int
    tmax, kappamax : int
    pairs : str
    tightest : bool
        Also compute the tightest constants (the "as printed vs tightest" table).

    Returns
    -------
    list of dict

    Examples
    --------
    >>> rows = table_rows(["cycle:21"], tmax=8, kappamax=8, tightest=False)
    >>> [(row["reading"], row["holds"]) for row in rows]
    [('bound', 'violated'), ('columns', 'violated')]
    >>> v = rows[0]["violations"][0]
    >>> v["count"] > v["bound"]
    True
    """
    gs = paper_graphs() if graphs is None else [as_graph(g) for g in graphs]
    if not gs:
        raise InputError("no graph selected: give at least one graph", culprit="graphs")
    rs = [r] if isinstance(r, (int, np.integer)) and not isinstance(r, bool) else list(r)
    if not rs:
        raise InputError("no range selected: give at least one r", culprit="r")
    for rr in rs:
        low = 1 if tightest else 0
        if isinstance(rr, bool) or not isinstance(rr, (int, np.integer)) or rr < low:
            raise InputError(f"r must be an integer >= {low}, got {rr!r}"
                             + ("" if not tightest else " (the analytic bound of the tightest constants needs "
                                "r >= 1; skip the tightest constants for r = 0)"), culprit="r")
    pairs = _check_pairs(pairs)
    _, tmax, kappamax = _check_range(0, tmax, kappamax)
    other = [p for p in PAIR_READINGS if p != pairs][0]
    rows = []
    for g in gs:
        row_def = paper_row(_family_of(g))
        maxd = _max_distance(g)
        for r_req in rs:
            r_req = int(r_req)
            # no two nodes are farther apart than maxd: G(r) = G(maxd) for r >= maxd (G(1) for one node)
            rr = min(r_req, max(maxd, 1)) if r_req >= 1 else 0
            notes = []
            if rr != r_req:
                notes.append(f"r = {r_req} acts as r = {rr}: no two nodes are farther apart than {maxd}, "
                             f"so G(r) = G({rr}); everything in this row is computed with r = {rr}")
            edgeless = g.n == 1 or rr == 0
            if g.n == 1:
                notes.append("a single node: the only walk is the one of length 0 from the node to itself "
                             "(count 1 at t = 0, kappa = 0); there is no walk of length t >= 1")
            elif rr == 0:
                notes.append("G(0) has no edges: the only walks are those of length 0")
            if kappamax > maxd:
                notes.append(f"kappa > {maxd} (the largest distance) has no pair at distance kappa; under "
                             "dist<=kappa those kappa repeat the pairs of kappa = "
                             f"{maxd} against a smaller bound")
            for reading in row_def.readings:
                C, D, rho = paper_constants_exact(g, reading)
                res = check_bound(g, rr, C, D, rho, tmax=tmax, kappamax=kappamax, pairs=pairs)
                res1 = check_bound(g, rr, C, D, rho, tmax=tmax, kappamax=kappamax, pairs=pairs,
                                   tmin=min(1, tmax))
                oth = check_bound(g, rr, C, D, rho, tmax=tmax, kappamax=kappamax, pairs=other)
                sym = row_def.constants(reading)
                row = {
                    "family": g.family, "graph": g.describe(), "n": g.n, "r": r_req, "r_effective": rr,
                    "reading": reading,
                    "C": float(C), "D": float(D), "rho": float(rho),
                    "C_expr": sp.latex(sym[0]), "D_expr": sp.latex(sym[1]), "rho_expr": sp.latex(sym[2]),
                    "bound_printed": row_def.printed["Bound"], "row_consistent": row_def.consistent,
                    "pairs": pairs, "tmax": int(tmax), "kappamax": int(kappamax), "max_distance": maxd,
                    "holds": res.verdict,
                    "violations": res.violations, "n_violations": len(res.violations),
                    "tightness": res.tightness, "tightness_at": res.tightness_at, "n_checked": res.n_checked,
                    "holds_t_ge_1": res1.verdict, "n_violations_t_ge_1": len(res1.violations),
                    "other_pairs": {"pairs": other, "holds": oth.verdict, "n_violations": len(oth.violations),
                                    "first_violation": oth.violations[0] if oth.violations else None},
                    "notes": list(notes),
                }
                if tightest:
                    an = analytic_bound(g, rr, rho)
                    d_same = smallest_D(g, rr, C, rho, tmax=tmax, kappamax=kappamax, pairs=pairs)
                    d_one = smallest_D(g, rr, 1, rho, tmax=tmax, kappamax=kappamax, pairs=pairs)
                    implied = implied_for_all_t(g, rr, C, D, rho)
                    scope = ("every t, every size" if rr == r_req else
                             f"every t on this instance (G({r_req}) = G({rr}) here)")
                    row["holds_all_t"] = ("violated" if res.verdict == "violated" else
                                          "holds" if implied else "inconclusive")
                    row["holds_all_t_reason"] = (
                        "violated on the instance" if res.verdict == "violated" else
                        f"C >= C_an and D >= D_an of the analytic bound (derived here): {scope}"
                        if implied else "not implied by the analytic bound; checked for t <= tmax only")
                    any_d = "any D > 0 works: G(r) has no edges, so there is no walk of length t >= 1"
                    c_fails = "no D works: C < 1 fails at t = 0 (one walk of length 0 from a node to itself)"
                    row["tightest"] = {
                        "D_same_C_rho": _fmt_fraction(d_same),
                        "D_same_C_rho_note": None if d_same is not None else
                        (any_d if edgeless and float(C) >= 1 else c_fails),
                        "D_C1": _fmt_fraction(d_one),
                        "D_C1_note": None if d_one is not None else any_d,
                        "analytic": {"C": float(an.C), "D": float(an.D), "rho": float(rho),
                                     "C_expr": sp.latex(sp.nsimplify(an.C)), "D_expr": sp.latex(an.D),
                                     "method": an.method, "r": rr,
                                     "valid": "all t >= 0, every size of the family" if rr == r_req else
                                     f"all t >= 0, every size of the family at range {rr}, and this "
                                     f"instance at range {r_req} (G({r_req}) = G({rr}) here)"},
                        "ratio_printed_over_tightest": None if d_same is None else float(D) / float(d_same),
                    }
                rows.append(row)
        if tightest:
            done: dict = {}
            for row in rows:
                if row["graph"] != g.describe() or "tightest" not in row or "front" in row["tightest"]:
                    continue
                rr = row["r_effective"]
                if rr not in done:
                    done[rr] = tightest_constants(g, rr, tmax=tmax, kappamax=kappamax, pairs=pairs)
                tc = done[rr]
                row["tightest"]["front"] = [[float(c), float(d), float(q)] for c, d, q in tc.front]
                row["tightest"]["best"] = None if tc.best is None else [float(x) for x in tc.best]
                if tc.best is None:
                    row["tightest"]["best_note"] = ("C = 1 and any D > 0: G(r) has no edges, so no walk of "
                                                    "length t >= 1 exists" if tc.spectral_radius == 0 else
                                                    "no point of the front could be certified")
                row["tightest"]["spectral_radius"] = tc.spectral_radius
                row["tightest"]["certified"] = tc.certified
    return rows


def _g4(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return f"{x:.4g}"


def _witness(v: dict | None) -> str:
    if not v:
        return "-"
    return f"t={v['t']}, kappa={v['kappa']}, {v['i']}->{v['j']}: {v['count']} > {v['bound']:.3g}"


def _check_table(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    head = ["graph", "n", "r", "reading", "C", "D", "rho", "verdict", "violated (t,kappa)", "worst violation",
            "tightness", "verdict t>=1", "verdict dist<=kappa"]
    body = []
    for row in rows:
        body.append([row["graph"], str(row["n"]), str(row["r"]), row["reading"], _g4(row["C"]), _g4(row["D"]),
                     _g4(row["rho"]), row["holds"], str(row["n_violations"]),
                     _witness(max(row["violations"], key=lambda v: v["count"] / v["bound"], default=None)),
                     _g4(row["tightness"]), row["holds_t_ge_1"],
                     row["other_pairs"]["holds"] if row["other_pairs"]["pairs"] == "dist<=kappa" else row["holds"]])
    return head, body


def _compare_table(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    head = ["graph", "reading", "rho", "C printed", "D printed", "D* (same C, rho)", "D* (C=1)",
            "analytic C", "analytic D (all t)", "printed D / D*", "all t"]
    body = []
    for row in rows:
        tt = row.get("tightest")
        if not tt:
            continue
        body.append([row["graph"], row["reading"], _g4(row["rho"]), _g4(row["C"]), _g4(row["D"]),
                     _g4(tt["D_same_C_rho"]) if tt["D_same_C_rho"] is not None else
                     ("any D > 0" if str(tt.get("D_same_C_rho_note", "")).startswith("any") else "none (C<1)"),
                     _g4(tt["D_C1"]) if tt["D_C1"] is not None else "any D > 0", _g4(tt["analytic"]["C"]), _g4(tt["analytic"]["D"]),
                     _g4(tt["ratio_printed_over_tightest"]), row.get("holds_all_t", "-")])
    return head, body


def format_table(rows: list[dict], fmt: str = "markdown", *, command: str | None = None) -> str:
    """Render :func:`table_rows` as ``"markdown"``, ``"latex"``, ``"csv"`` or ``"json"``.

    Text formats hold two tables: the check of each row as printed, and "as
    printed vs tightest found" (when the rows carry ``"tightest"``).

    Examples
    --------
    >>> rows = table_rows(["line:9"], tmax=4, kappamax=4, tightest=False)
    >>> print(format_table(rows, "csv").splitlines()[0][:20])
    graph,n,r,reading,C,
    """
    import csv
    import io
    import json

    fmt = str(fmt).lower()
    if fmt == "json":
        from . import __version__

        return json.dumps({"rows": rows, "command": command, "version": __version__}, indent=2)
    tables = [_check_table(rows)]
    if any("tightest" in row for row in rows):
        tables.append(_compare_table(rows))
    notes, seen = [], set()
    for row in rows:
        for note in row.get("notes", ()):
            key = (row["graph"], row["r"], note)
            if key not in seen:
                seen.add(key)
                notes.append([row["graph"], str(row["r"]), note])
    if notes and fmt == "csv":
        tables.append((["graph", "r", "note"], notes))
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        for k, (head, body) in enumerate(tables):
            if k:
                buf.write("\n")
            w.writerow(head)
            w.writerows(body)
        return buf.getvalue()
    if fmt == "markdown":
        out = []
        for head, body in tables:
            out.append("| " + " | ".join(head) + " |")
            out.append("|" + "|".join("---" for _ in head) + "|")
            out += ["| " + " | ".join(c.replace("|", "\\|") for c in line) + " |" for line in body]
            out.append("")
        if notes:
            out += ["Notes:", ""] + [f"- {g}, r = {r_}: {note}" for g, r_, note in notes] + [""]
        return "\n".join(out)
    if fmt == "latex":
        def esc(c: str) -> str:
            c = c.replace("_", r"\_").replace("->", "\x00").replace(">=", "\x01").replace("<=", "\x02")
            c = c.replace(">", "$>$").replace("<", "$<$").replace("kappa", r"$\kappa$").replace("rho", r"$\rho$")
            return c.replace("\x00", r"$\to$").replace("\x01", r"$\ge$").replace("\x02", r"$\le$")
        out = []
        for head, body in tables:
            out.append(r"\begin{tabular}{" + "l" * len(head) + "}")
            out.append(r"\hline")
            out.append(" & ".join(esc(h) for h in head) + r" \\")
            out.append(r"\hline")
            out += [" & ".join(esc(c) for c in line) + r" \\" for line in body]
            out.append(r"\hline")
            out.append(r"\end{tabular}")
            out.append("")
        out += [f"% note: {g}, r = {r_}: {note}" for g, r_, note in notes]
        return "\n".join(out)
    raise InputError(f"format must be latex, markdown, csv or json, got {fmt!r}", culprit="format")


# ----------------------------------------------------------------- the figure
def figure_data(rows: int = 21, cols: int = 21, *, t_fixed: int = 20, kappa_fixed: int = 20, tmax: int = 40,
                r: int = 1, source: int | None = None) -> dict:
    """The data of ``fig:number of walks in 4-regular graph`` (21x21 grid by default).

    Left panel: ``t = t_fixed``, ``kappa = 0..kappa_fixed``; right panel:
    ``kappa = kappa_fixed``, ``t = 0..tmax``.  For each point: the largest
    exact count over all ordered pairs at distance ``kappa`` (with its pair),
    the largest count from the centre node ``source`` (default the middle of
    the grid) to a node at distance ``kappa``, the Grid row's bound as
    printed ``e/2 (5e^2/2)^t e^{-kappa}`` and the analytic bound
    ``(2(e + 1/e))^t e^{-kappa}`` (derived here).  Counts of the wrong parity
    are 0 (the grid is bipartite).

    Returns
    -------
    dict
        ``{"graph", "source", "left": [point, ...], "right": [...]}`` where a
        point is a dict ``panel, t, kappa, max_count, max_i, max_j,
        centre_count, centre_j, bound_printed, bound_analytic``.

    Examples
    --------
    Walks of length 4 from the centre of a 5x5 grid never feel the border, so
    they are counted as on the lattice, ``W(a, b) = W_Z(a+b) W_Z(a-b)`` with
    ``W_Z(s) = binomial(4, (4+s)/2)``; the maxima at ``kappa = 0, 2, 4`` are at
    the displacements (0, 0), (1, 1) and (2, 2):

    >>> from math import comb
    >>> d = figure_data(5, 5, t_fixed=4, kappa_fixed=4, tmax=6)
    >>> [p["centre_count"] for p in d["left"]] == [comb(4, 2)**2, 0, comb(4, 3) * comb(4, 2), 0, comb(4, 2)]
    True
    >>> all(p["max_count"] <= p["bound_printed"] for p in d["left"] + d["right"])
    True
    """
    from .graphs import grid

    for name, v in (("t_fixed", t_fixed), ("kappa_fixed", kappa_fixed), ("tmax", tmax)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"{name} must be a non-negative integer, got {v!r}", culprit=name)
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1:
        raise InputError(f"r must be an integer >= 1 (the analytic bound needs it), got {r!r}", culprit="r")
    t_fixed, kappa_fixed, tmax = int(t_fixed), int(kappa_fixed), int(tmax)
    kmax = kappa_fixed
    T = max(tmax, t_fixed)
    check_range(T, kmax, tname="max(t_fixed, tmax)", kname="kappa_fixed")
    g = grid(rows, cols)
    if source is None:
        source = (rows // 2) * cols + cols // 2
    if isinstance(source, bool) or not isinstance(source, (int, np.integer)) or not 0 <= source < g.n:
        raise InputError(f"source {source!r} is not a node of the {rows}x{cols} grid (nodes are 0..{g.n - 1})",
                         culprit="source")
    src = int(source)
    maxd = _max_distance(g)
    r_req = int(r)
    r = min(r_req, max(maxd, 1))          # no pair is farther apart than maxd: G(r) = G(maxd) beyond it
    notes = []
    if r != r_req:
        notes.append(f"r = {r_req} acts as r = {r}: no two nodes are farther apart than {maxd}, so G(r) = G({r})")
    if kmax > maxd:
        notes.append(f"no pair is at distance kappa > {maxd}: those points have no count")
    prof = walk_profile(g, r, tmax=T, kappamax=kmax)
    C, D, rho = paper_constants_exact(g)
    printed = _Bound(C, D, rho, g)
    an = analytic_bound(g, r, rho)
    analytic = _Bound(an.C, an.D, an.rho, g)
    dist_src = g.dist[src]

    def point(panel: str, t: int, kappa: int, centre: list[int]) -> dict:
        at = prof.witness[t][kappa]
        targets = [j for j in range(g.n) if dist_src[j] == kappa]
        cj = max(targets, key=lambda j: centre[j]) if targets else None
        return {"panel": panel, "t": t, "kappa": kappa, "max_count": prof.counts[t][kappa],
                "max_i": None if at is None else at[0], "max_j": None if at is None else at[1],
                "centre_count": None if cj is None else centre[cj], "centre_j": cj,
                "bound_printed": printed.as_float(t, kappa), "bound_analytic": analytic.as_float(t, kappa)}

    from .walks import iter_walk_counts as _iter

    centre_by_t = {w.t: w.column(0) for w in _iter(g, r, T, sources=[src])}
    left = [point("left", t_fixed, k, centre_by_t[t_fixed]) for k in range(kmax + 1)]
    right = [point("right", t, kappa_fixed, centre_by_t[t]) for t in range(T + 1)]
    return {"graph": g.describe(), "r": int(r), "r_requested": r_req, "source": src, "t_fixed": t_fixed,
            "kappa_fixed": kappa_fixed, "left": left, "right": right, "notes": notes}


FIGURE_COLUMNS = ("panel", "t", "kappa", "max_count", "max_i", "max_j", "centre_count", "centre_j",
                  "bound_printed", "bound_analytic")


def plot_figure(data: dict, prefix: str, *, name: str = "prefix") -> list[str]:
    """Write ``prefix.png``, ``prefix.pdf`` and ``prefix.csv`` for :func:`figure_data`; return the paths.

    Log y-axis; zero counts (wrong parity) are not drawn.  The directory of
    ``prefix`` must exist (:func:`check_figure_prefix`); a file that cannot
    be written raises :class:`InputError` naming ``name``.
    """
    import csv

    check_figure_prefix(prefix, name)
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    src = data["source"]
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(1, 2, figsize=(11, 5.0))
    for ax, key, xkey, xlabel, title in (
            (axes[0], "left", "kappa", r"distance $\kappa$ between $i$ and $j$", f"t = {data['t_fixed']}"),
            (axes[1], "right", "t", r"walk length $t$", rf"$\kappa$ = {data['kappa_fixed']}")):
        pts = data[key]

        def series(field_):
            xs = [p[xkey] for p in pts if p[field_]]
            ys = [float(p[field_]) for p in pts if p[field_]]
            return xs, ys

        ax.semilogy(*series("bound_printed"), "-", color="C3", lw=2,
                    label=r"bound as printed $\frac{e}{2}(\frac{5e^2}{2})^t e^{-\kappa}$")
        ax.semilogy(*series("bound_analytic"), "--", color="C2", lw=1.8,
                    label=r"analytic bound $(2(e+e^{-1}))^t e^{-\kappa}$ (derived here)")
        ax.semilogy(*series("max_count"), "o", color="C0", ms=5,
                    label=r"true $\max|W^t_{i\to j}(1)|$ over pairs at distance $\kappa$")
        ax.semilogy(*series("centre_count"), "x", color="k", ms=6,
                    label=rf"true count from the centre node {src}")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(r"number of walks $|W^t_{i\to j}(1)|$")
        ax.set_title(f"{data['graph']}, r = {data['r']}: {title}")
        ax.grid(True, which="major", alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=9, frameon=False,
               bbox_to_anchor=(0.5, 0.035))
    fig.text(0.5, 0.005, "zero counts (odd distance at even t and vice versa: the grid is bipartite) are not drawn",
             ha="center", va="bottom", fontsize=8, color="0.35")
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    paths = [prefix + ".png", prefix + ".pdf", prefix + ".csv"]
    try:
        # the format is explicit: matplotlib would otherwise read ".pdf" alone as a name without extension
        fig.savefig(paths[0], dpi=150, format="png")
        fig.savefig(paths[1], format="pdf")
        with open(paths[2], "w", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(FIGURE_COLUMNS)
            for p in data["left"] + data["right"]:
                w.writerow(["" if p[c] is None else (f"{p[c]:.17g}" if isinstance(p[c], float) else p[c])
                            for c in FIGURE_COLUMNS])
    except OSError as exc:
        raise InputError(f"{name}: cannot write {exc.filename or prefix}: {exc.strerror or exc}",
                         culprit=name) from None
    finally:
        plt.close(fig)
    return paths


__all__ = ["PaperRow", "paper_row", "paper_constants", "paper_constants_exact", "paper_constants_arb",
           "check_bound", "WalkBoundCheck", "walk_profile", "WalkProfile", "analytic_bound", "AnalyticBound",
           "smallest_D", "implied_for_all_t", "tightest_constants", "TightestConstants", "paper_graphs", "table_rows",
           "format_table", "figure_data", "plot_figure", "check_figure_prefix", "check_range", "PAIR_READINGS",
           "FAMILIES", "t_sym", "kappa_sym", "n_sym", "f_sym", "MAX_TMAX", "MAX_KAPPAMAX", "MAX_CELLS",
           "MAX_ANALYTIC_RANGE"]
