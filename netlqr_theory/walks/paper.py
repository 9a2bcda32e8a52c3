"""The rows of ``tab:theoretical_bound`` exactly as printed, and their constants on a graph.

The four rows (line, cycle, f-ary tree, "4-regular grid") are exact sympy
expressions built unevaluated from the print (:func:`paper_row`), with both
readings of the Cycle row, whose Bound column has ``e^{-kappa}`` while its
rho column says ``e^{-1/2}``.  :func:`paper_constants_exact`,
:func:`paper_constants` and :func:`paper_constants_arb` give a graph's
``(C, D, rho)`` as sympy numbers, floats and certified ``arb`` balls.

>>> row = paper_row("grid")
>>> bool(sp.simplify(row.D - 5 * sp.E**2 / 2) == 0), row.consistent
(True, True)
"""
from __future__ import annotations

import math  # noqa: F401  (used by the doctests)
from dataclasses import dataclass, field

import sympy as sp

from ..errors import InputError
from ..graphs import NetworkGraph, as_graph
from .certified import to_arb
from .symbols import f_sym, kappa_sym, n_sym, substitute, t_sym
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
FAMILY_ALIASES = {"line": "line", "path": "line", "cycle": "cycle", "circle": "cycle", "tree": "tree",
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
    key = FAMILY_ALIASES.get(str(family).lower())
    if key is None:
        raise InputError(f"tab:theoretical_bound has no row for family {family!r}; "
                         f"choose from {list(FAMILIES)}", culprit="family")
    return _ROWS[key]


def family_of(graph: NetworkGraph) -> str:
    fam = graph.family
    if fam not in FAMILIES:
        raise InputError(f"graph {graph.describe()} is not one of the table's families {list(FAMILIES)} "
                         "(build it with graphs.line/cycle/tree/grid)", culprit="graph.family")
    return fam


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
    row = paper_row(family_of(graph))
    return tuple(substitute(x, graph) for x in row.constants(reading))   # constants are sympy already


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
    return tuple(to_arb(x, prec) for x in paper_constants_exact(graph, reading))

__all__ = ["PaperRow", "paper_row", "paper_constants", "paper_constants_exact", "paper_constants_arb",
           "family_of", "FAMILIES", "FAMILY_ALIASES"]
