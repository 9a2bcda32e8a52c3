"""The tightest constants ``(C, D, rho)`` found on one instance (a certified Pareto front).

:func:`tightest_constants` builds the front of :class:`TightestConstants`
from the walk profile, :func:`smallest_D` the least ``D`` for given ``C`` and
``rho``; every point is rounded up to short decimals and certified by the
check of :mod:`netlqr_theory.walks.check` on the range computed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Sequence

import numpy as np
import sympy as sp

from ..errors import InputError
from ..graphs import NetworkGraph, as_graph
from .certified import CertifiedBound, as_rational, sympy_number, to_arb
from .check import WalkProfile, WalkRange, check_bound, decide, walk_profile  # noqa: F401  (check_bound: doctests)
from .counts import product_plan, sparse_expanded
from .paper import FAMILIES, paper_constants_exact, paper_row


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
        rho = sympy_number(rho, "rho")
        return [p for p in self.front if _same_number(p[2], rho)]


def _spectral_radius(graph: NetworkGraph, r: int) -> float:
    """``lambda_max(A_r)`` (float; only used to cut the front where no bound can hold for all t)."""

    plan = product_plan(graph, r)
    if plan.degree == 0:
        return 0.0
    if graph.n <= 600:
        S, _ = sparse_expanded(graph, r)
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
        res = decide(graph, prof, CertifiedBound(C, D, rho, graph), 0, count_pairs=False)
        if res.verdict == "holds" or res.holds_on_sources:
            return C, D
        if res.verdict != "violated":
            return None
        if which == "D":
            D = _bump(D, digits)
        else:
            C = _bump(C, digits)
    return None


def smallest_D(graph, r: int, C: Any, rho: Any, within: WalkRange | None = None, *, digits: int = 4,
               **options: Any) -> Fraction | None:
    """The least ``D`` (rounded up to ``digits`` significant digits, certified) with ``C``, ``rho`` fixed.

    ``D = max_{t >= 1, kappa} (M(t, kappa) / (C rho^kappa))^(1/t)`` over the
    range ``within`` (a :class:`~netlqr_theory.walks.check.WalkRange`, or its fields ``tmax``,
    ``kappamax``, ``pairs``, ``max_work`` as ``options``; every ``t`` and ``kappa`` from 0); ``None``
    when no ``D`` works because ``C`` fails at ``t = 0`` (``C < 1``: a node has one walk of length 0
    to itself).  Past the work budget ``max_work`` (:func:`walk_profile`) the maxima are those of a
    subset of sources, and the ``D`` returned is only a lower bound of the least ``D``.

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
    w = _from_zero(WalkRange.of(within, **options), "smallest_D")
    prof = walk_profile(graph, r, tmax=w.tmax, kappamax=w.kappamax, pairs=w.pairs, max_work=w.max_work)
    b = CertifiedBound(C, 1, rho, graph)
    lc, lr = math.log(b.as_float(0, 0)), math.log(float(to_arb(b.raw[2], 64).mid()))
    at0 = decide(graph, _truncate(prof, 0), b, 0, count_pairs=False)
    if not (at0.verdict == "holds" or at0.holds_on_sources):
        return None
    d = -math.inf
    for t, cells in _log_profile(prof, 1):
        for k, lm in cells:
            d = max(d, (lm - lc - k * lr) / t)
    if d == -math.inf:
        return None
    out = _certify(graph, prof, as_rational(C) if as_rational(C) is not None else C,
                   _decimal_up(math.exp(d), digits), rho, digits)
    return None if out is None else out[1]


def _from_zero(w: WalkRange, name: str) -> WalkRange:
    """Refuse a range that does not start at ``t = kappa = 0`` (the tightest constants look at all of it)."""
    if w.tmin or w.kappamin:
        raise InputError(f"{name} looks at every t and kappa from 0: tmin and kappamin must be 0, got "
                         f"{w.tmin} and {w.kappamin}", culprit="tmin" if w.tmin else "kappamin")
    return w


def _truncate(prof: WalkProfile, tmax: int) -> WalkProfile:
    return WalkProfile(prof.counts[: tmax + 1], prof.witness[: tmax + 1], prof.n_pairs, prof.graph,
                       prof.r, tmax, prof.kappamax, prof.pairs,
                       None if prof.minima is None else prof.minima[: tmax + 1], prof.sources)


def _same_number(a: Any, b: Any) -> bool:
    """``a == b`` for symbol-free numbers: structure first, then 128-bit balls, then sympy."""
    a, b = sympy_number(a, "rho").doit(), sympy_number(b, "rho").doit()
    if a == b:
        return True
    if not bool(to_arb(a, 128).overlaps(to_arb(b, 128))):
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


def tightest_constants(graph, r: int, within: WalkRange | None = None, *, rhos: Sequence | None = None,
                       rho_ref: Any = None, digits: int = 4, **options: Any) -> TightestConstants:
    """Pareto front of the constants ``(C, D, rho)`` of ``lem:conditionsForLQR2`` on one instance.

    See :class:`TightestConstants` for the construction.  The front is exact
    for the range ``t <= tmax``, ``kappa <= kappamax`` (other ranges need a
    bound valid for all ``t``, such as :func:`analytic_bound`).

    Parameters
    ----------
    graph : NetworkGraph or spec string
    r : int
    within : WalkRange, optional
        ``tmax``, ``kappamax`` (from ``t = kappa = 0``), the pair reading ``pairs`` (default
        ``"dist==kappa"``) and the work budget ``max_work`` of the exact counts (:func:`walk_profile`;
        above it the front comes from a subset of sources, :attr:`TightestConstants.sources`, and is
        only a lower bound).
    rhos : sequence, optional
        Values of ``rho`` to try (default ``0.1, ..., 0.9``, ``e^-1``,
        ``e^-1/2`` and the paper's ``rho`` for the family).
    rho_ref : optional
        The ``rho`` of :attr:`TightestConstants.best`.
    digits : int
        Significant digits of the rounded-up ``C`` and ``D``.
    **options
        Fields of :class:`~netlqr_theory.walks.check.WalkRange` one by one (``tmax=10``).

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
    graph = as_graph(graph)
    w = _from_zero(WalkRange.of(within, **options), "tightest_constants")
    prof = walk_profile(graph, r, tmax=w.tmax, kappamax=w.kappamax, pairs=w.pairs, max_work=w.max_work)
    if rhos is None:
        rhos = _default_rhos(graph)
        rho_ref = _reference_rho(graph) if rho_ref is None else sympy_number(rho_ref, "rho_ref")
    else:
        rhos = [sympy_number(x, "rho") for x in rhos]
        if not rhos:
            raise InputError("rhos must not be empty", culprit="rhos")
        rho_ref = rhos[0] if rho_ref is None else sympy_number(rho_ref, "rho_ref")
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
                             prof.tmax, prof.kappamax, w.pairs, graph.describe(), prof.sources)

__all__ = ["TightestConstants", "tightest_constants", "smallest_D"]
