"""Analytic walk-count bounds valid for every ``t`` and every size of a family (derived here).

:func:`analytic_bound` gives ``C_an, D_an(rho)`` with
``|W^t_{i->j}(r)| <= C_an D_an^t rho^kappa`` proved for all ``t >= 0``
(docs/walks.md, "Analytic bounds (derived here)"); :func:`implied_for_all_t`
decides, with certified enclosures, whether given constants dominate them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from ..errors import InputError
from ..graphs import as_graph
from .certified import CertifiedBound, sympy_number, to_arb
from .paper import family_of
from .symbols import substitute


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
    >>> from netlqr_theory.walks import check_bound
    >>> b = analytic_bound(grid(9, 9), 1, sp.exp(-1))
    >>> bool(sp.simplify(b.D - 2 * (sp.E + sp.exp(-1))) == 0)
    True
    >>> check_bound(grid(9, 9), 1, *b.constants(), tmax=16).verdict
    'holds'
    """
    graph = as_graph(graph)
    fam = family_of(graph)
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1:
        raise InputError(f"r must be an integer >= 1, got {r!r}", culprit="r")
    r = int(r)
    if r > MAX_ANALYTIC_RANGE:
        raise InputError(f"r = {r} exceeds {MAX_ANALYTIC_RANGE}, the largest range of the analytic bound "
                         f"(a sum of O(r) terms); on a graph whose largest distance is d, G(r) = G(d) "
                         f"for r >= d", culprit="r")
    rho = sympy_number(rho, "rho")
    CertifiedBound(1, 1, rho, graph)  # validates 0 < rho < 1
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
    >>> from netlqr_theory.walks import paper_constants_exact
    >>> implied_for_all_t(grid(11, 11), 1, *paper_constants_exact(grid(11, 11)))
    True
    """
    graph = as_graph(graph)
    rho = sympy_number(rho, "rho")
    an = analytic_bound(graph, r, rho)
    out = True
    for mine, theirs in ((C, an.C), (D, an.D)):
        a = to_arb(substitute(mine, graph) if isinstance(mine, sp.Basic) else mine, 256)
        b = to_arb(theirs, 256)
        if bool(a >= b):
            continue
        if bool(a < b):
            return False
        out = None
    return out

__all__ = ["AnalyticBound", "analytic_bound", "implied_for_all_t", "MAX_ANALYTIC_RANGE"]
