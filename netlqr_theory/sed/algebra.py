"""The appendix's SED algebra: each constant as printed, derived here and tight on the given graph.

``appen:lem:SEDplusSEDandSEDtimesSED`` (:func:`sed_sum`, :func:`sed_product`),
``appen:lem:SEDplusConnandSEDtimesConn`` (:func:`sed_plus_connected`,
:func:`sed_times_connected`) and ``appen:lem:ConnplusConnandConntimesConn``
(:func:`connected_product`, :func:`connected_sum`); each says whether the
printed constant holds, and :func:`algebra_counterexample` builds matrices
that break a false one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..graphs import NetworkGraph
from .norms import check_gamma
from ..validate import check_int
#: ``W(1)``, the omega constant: ``gamma e^gamma = 1``.  Below it ``gamma^-kappa > e^(gamma kappa)``.
OMEGA = 0.5671432904097838


# ------------------------------------------------------------- SED algebra
@dataclass(frozen=True)
class AlgebraConstant:
    """One constant of an SED-algebra statement.

    Attributes
    ----------
    reading : str
        ``"as printed"``, ``"derived here"`` or ``"tight on this graph"``.
    c : float or None
        The SED constant (``None`` when the statement gives none).
    gamma : float or None
    support : int or None
        For ``M^kappa`` conclusions: the ``kappa`` of the result.
    holds : bool or None
        Whether the statement with this constant is true for every admissible
        ``X, Y`` on the graph (``None`` when no graph was given to decide it).
    formula : str
    """

    reading: str
    c: float | None
    gamma: float | None
    support: int | None
    holds: bool | None
    formula: str


@dataclass(frozen=True)
class AlgebraResult:
    """An SED-algebra statement evaluated on numbers (and optionally a graph).

    Attributes
    ----------
    lemma : str
        The paper's label.
    operation : str
        ``"X+Y"`` or ``"XY"``.
    inputs : dict
    printed, derived : AlgebraConstant
    tight : AlgebraConstant or None
        The exact supremum over all admissible ``X, Y`` on the graph (``None`` without a graph).
    printed_correct : bool or None
        ``tight <= printed`` (``None`` without a graph; then see ``printed.holds``).
    notes : tuple of str
    """

    lemma: str
    operation: str
    inputs: dict
    printed: AlgebraConstant
    derived: AlgebraConstant
    tight: AlgebraConstant | None
    printed_correct: bool | None
    notes: tuple[str, ...] = field(default=())

    def corrected(self) -> AlgebraConstant:
        """The constant to use: the printed one when it is correct, else the derived one."""
        return self.printed if self.printed_correct else self.derived


def _pos(v: float, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v) \
            or v <= 0:
        raise InputError(f"{name} must be a positive number, got {v!r}", culprit=name)
    return float(v)


def _dist_finite(graph: NetworkGraph) -> np.ndarray:
    return graph.dist


def _holds(tight: float | None, c: float) -> bool | None:
    if tight is None:
        return None
    return bool(tight <= c * (1 + 1e-12))


def sed_sum(x: float, y: float, gamma: float, graph: NetworkGraph | None = None) -> AlgebraResult:
    """``X + Y`` for ``(x, gamma)``-SED ``X`` and ``(y, gamma)``-SED ``Y`` (``appen:lem:SEDplusSEDandSEDtimesSED``).

    Printed: ``(x + y, gamma)``-SED.  It is correct and tight (take equal-sign
    blocks of maximal norm): ``||[X + Y]_ij|| <= (x + y) gamma^dist(i, j)``.

    >>> r = sed_sum(1.0, 2.0, 0.5)
    >>> r.printed.c, r.derived.c, r.printed_correct
    (3.0, 3.0, True)
    """
    x, y, g = _pos(x, "x"), _pos(y, "y"), check_gamma(gamma)
    pr = AlgebraConstant("as printed", x + y, g, None, True, "x + y")
    de = AlgebraConstant("derived here", x + y, g, None, True, "x + y (triangle inequality)")
    ti = None if graph is None else AlgebraConstant("tight on this graph", x + y, g, None, True, "x + y")
    return AlgebraResult("appen:lem:SEDplusSEDandSEDtimesSED", "X+Y", {"x": x, "y": y, "gamma": g},
                         pr, de, ti, True, ("printed constant is correct and tight",))


def _product_tight_sum(graph: NetworkGraph, gamma: float, inner: np.ndarray | None = None) -> float:
    """``max_ij sum_k w_ik gamma^(d(i,k) + d(k,j) - d(i,j))`` over finite ``d(i, j)``.

    With ``inner`` a boolean ``n x n`` mask ``[k, j]`` the ``Y`` factor is the
    indicator ``inner[k, j]`` and the exponent is ``d(i, k) - d(i, j)``.
    """
    D = graph.dist
    G = np.where(np.isfinite(D), gamma ** np.where(np.isfinite(D), D, 0.0), 0.0)
    Ginv = np.where(np.isfinite(D), gamma ** -np.where(np.isfinite(D), D, 0.0), 0.0)
    S = G @ (G if inner is None else inner.astype(float))
    return float(np.max(S * Ginv))


def sed_product(x: float, y: float, gamma: float, graph: NetworkGraph | None = None) -> AlgebraResult:
    """``X Y`` for ``(x, gamma)``- and ``(y, gamma)``-SED ``X, Y`` (``appen:lem:SEDplusSEDandSEDtimesSED``).

    Printed: ``(n x y, gamma)``-SED.  Derived here:
    ``||[XY]_ij|| <= sum_k x gamma^d(i,k) y gamma^d(k,j) <= n x y gamma^d(i,j)``
    by ``d(i,k) + d(k,j) >= d(i,j)`` and ``gamma < 1``, so the printed constant
    is correct.  Tight on a graph: ``x y max_ij sum_k gamma^(d(i,k) + d(k,j) - d(i,j))``
    (attained by non-negative scalar blocks of maximal norm).

    >>> from netlqr_theory.graphs import line
    >>> r = sed_product(1.0, 1.0, 0.5, line(4))
    >>> r.printed.c, r.printed_correct, r.tight.c <= r.printed.c
    (4.0, True, True)
    """
    x, y, g = _pos(x, "x"), _pos(y, "y"), check_gamma(gamma)
    n = None if graph is None else graph.n
    tight = None if graph is None else x * y * _product_tight_sum(graph, g)
    notes = ["printed constant is correct (n x y >= the tight constant on every graph)"]
    if graph is None:
        pr = AlgebraConstant("as printed", None, g, None, True, "n x y (n = number of agents; give a graph)")
        de = AlgebraConstant("derived here", None, g, None, True, "n x y")
        return AlgebraResult("appen:lem:SEDplusSEDandSEDtimesSED", "XY", {"x": x, "y": y, "gamma": g},
                             pr, de, None, True, tuple(notes))
    pr = AlgebraConstant("as printed", n * x * y, g, None, _holds(tight, n * x * y), "n x y")
    de = AlgebraConstant("derived here", n * x * y, g, None, True, "n x y")
    ti = AlgebraConstant("tight on this graph", tight, g, None, True,
                         "x y max_ij sum_k gamma^(d(i,k) + d(k,j) - d(i,j))")
    return AlgebraResult("appen:lem:SEDplusSEDandSEDtimesSED", "XY", {"x": x, "y": y, "gamma": g, "n": n},
                         pr, de, ti, _holds(tight, n * x * y), tuple(notes))


def sed_times_connected(x: float, ybar: float, gamma: float, kappa: int, graph: NetworkGraph | None = None
                        ) -> AlgebraResult:
    """``X Y`` for ``(x, gamma)``-SED ``X`` and ``Y in M^kappa`` with ``max_ij ||[Y]_ij|| = ybar``
    (``appen:lem:SEDplusConnandSEDtimesConn``).

    Printed: ``(n x ybar e^(gamma kappa), gamma)``-SED.  Derived here: only
    ``k`` with ``d(k, j) <= kappa`` contribute and ``d(i, k) >= d(i, j) - kappa``, so
    ``||[XY]_ij|| <= x ybar |N_j^kappa| gamma^-kappa gamma^d(i,j)``: the correct
    constant is ``n x ybar gamma^-kappa``.  ``e^(gamma kappa) < gamma^-kappa``
    exactly when ``gamma < OMEGA = W(1) ~ 0.567`` (and ``kappa >= 1``); the tight
    constant ``x ybar max_ij sum_{k in N_j^kappa} gamma^(d(i,k) - d(i,j))``
    decides whether the printed one still holds on a given graph.

    >>> from netlqr_theory.graphs import line
    >>> r = sed_times_connected(1.0, 1.0, 0.01, 1, line(4))
    >>> r.printed_correct, r.tight.c > r.printed.c
    (False, True)
    """
    x, yb, g, k = _pos(x, "x"), _pos(ybar, "ybar"), check_gamma(gamma), check_int(kappa, "kappa", minimum=0)
    lemma = "appen:lem:SEDplusConnandSEDtimesConn"
    notes = ["the printed factor e^(gamma kappa) grows with gamma; the derivation gives gamma^-kappa, which "
             f"exceeds e^(gamma kappa) for gamma < {OMEGA:.6f} (gamma e^gamma = 1) when kappa >= 1"]
    if graph is None:
        pr = AlgebraConstant("as printed", None, g, None, None, "n x ybar e^(gamma kappa)")
        de = AlgebraConstant("derived here", None, g, None, True, "n x ybar gamma^-kappa")
        return AlgebraResult(lemma, "XY", {"x": x, "ybar": yb, "gamma": g, "kappa": k}, pr, de, None, None,
                             tuple(notes))
    n = graph.n
    tight = x * yb * _product_tight_sum(graph, g, inner=graph.within(k))
    c_pr = n * x * yb * math.exp(g * k)
    c_de = n * x * yb * g ** -k
    pr = AlgebraConstant("as printed", c_pr, g, None, _holds(tight, c_pr), "n x ybar e^(gamma kappa)")
    de = AlgebraConstant("derived here", c_de, g, None, True, "n x ybar gamma^-kappa")
    ti = AlgebraConstant("tight on this graph", tight, g, None, True,
                         "x ybar max_ij sum_{k: d(k,j) <= kappa} gamma^(d(i,k) - d(i,j))")
    return AlgebraResult(lemma, "XY", {"x": x, "ybar": yb, "gamma": g, "kappa": k, "n": n}, pr, de, ti,
                         _holds(tight, c_pr), tuple(notes))


def sed_plus_connected(x: float, ybar: float, gamma: float, kappa: int, graph: NetworkGraph | None = None, *,
                       yhat: float | None = None) -> AlgebraResult:
    """``X + Y`` for ``(x, gamma)``-SED ``X`` and ``Y in M^kappa`` with ``max_ij ||[Y]_ij|| = ybar``
    (``appen:lem:SEDplusConnandSEDtimesConn``).

    Printed: ``(x + yhat / e^(-gamma kappa), gamma)``-SED, with ``yhat``
    undefined in the paper; the reading used is ``yhat = ybar`` unless
    ``yhat`` is given.  Derived here: for ``d(i, j) <= kappa``,
    ``||[X + Y]_ij|| <= x gamma^d + ybar <= (x + ybar gamma^-kappa) gamma^d``, so
    the correct constant is ``x + ybar gamma^-kappa``; tight:
    ``x + ybar gamma^-min(kappa, d_max)``.

    >>> from netlqr_theory.graphs import line
    >>> r = sed_plus_connected(1.0, 1.0, 0.3, 2, line(5))
    >>> r.printed_correct, round(r.tight.c, 6) == round(1 + 0.3 ** -2, 6)
    (False, True)
    """
    x, yb, g, k = _pos(x, "x"), _pos(ybar, "ybar"), check_gamma(gamma), check_int(kappa, "kappa", minimum=0)
    yh = yb if yhat is None else _pos(yhat, "yhat")
    lemma = "appen:lem:SEDplusConnandSEDtimesConn"
    notes = ["'hat y' is undefined in the paper; read as ybar = max_ij ||[Y]_ij||" if yhat is None
             else f"'hat y' read as the given value {yh}",
             "the printed factor 1/e^(-gamma kappa) = e^(gamma kappa); the derivation gives gamma^-kappa"]
    c_pr = x + yh * math.exp(g * k)
    c_de = x + yb * g ** -k
    if graph is None:
        pr = AlgebraConstant("as printed", c_pr, g, None, None, "x + yhat e^(gamma kappa)")
        de = AlgebraConstant("derived here", c_de, g, None, True, "x + ybar gamma^-kappa")
        return AlgebraResult(lemma, "X+Y", {"x": x, "ybar": yb, "yhat": yh, "gamma": g, "kappa": k}, pr, de,
                             None, None, tuple(notes))
    dmax = int(graph.dist[np.isfinite(graph.dist)].max())
    tight = x + yb * g ** -min(k, dmax)
    pr = AlgebraConstant("as printed", c_pr, g, None, _holds(tight, c_pr), "x + yhat e^(gamma kappa)")
    de = AlgebraConstant("derived here", c_de, g, None, True, "x + ybar gamma^-kappa")
    ti = AlgebraConstant("tight on this graph", tight, g, None, True, "x + ybar gamma^-min(kappa, d_max)")
    return AlgebraResult(lemma, "X+Y", {"x": x, "ybar": yb, "yhat": yh, "gamma": g, "kappa": k}, pr, de, ti,
                         _holds(tight, c_pr), tuple(notes))


def connected_product(xbar: float, kappa_x: int, ybar: float, kappa_y: int, graph: NetworkGraph | None = None
                      ) -> AlgebraResult:
    """``X Y`` for ``X in M^kappa_x``, ``Y in M^kappa_y`` with block maxima ``xbar, ybar``
    (``appen:lem:ConnplusConnandConntimesConn``).

    Printed: ``X Y in M^(kappa_x + kappa_y)`` (true: ``[X]_ik [Y]_kj != 0`` needs
    ``d(i,j) <= d(i,k) + d(k,j) <= kappa_x + kappa_y``); ``xbar, ybar`` are
    introduced but no norm constant is stated.  Derived here:
    ``max_ij ||[XY]_ij|| <= min(N^kappa_x, N^kappa_y) xbar ybar <= n xbar ybar``
    (``N^kappa`` the largest neighbourhood size); tight:
    ``xbar ybar max_ij |N_i^kappa_x cap N_j^kappa_y|``.  ``c`` here is a bound on
    ``max_ij ||[XY]_ij||`` (no ``gamma``).

    >>> from netlqr_theory.graphs import line
    >>> r = connected_product(1.0, 1, 1.0, 1, line(5))
    >>> r.printed.support, r.printed.c, r.derived.c, r.tight.c
    (2, None, 3.0, 3.0)
    """
    xb, kx, yb, ky = _pos(xbar, "xbar"), check_int(kappa_x, "kappa_x", minimum=0), _pos(ybar, "ybar"), check_int(kappa_y, "kappa_y", minimum=0)
    lemma = "appen:lem:ConnplusConnandConntimesConn"
    notes = ["printed statement omits a norm constant although it introduces xbar and ybar",
             "the label names a sum (ConnplusConn) but the statement has no sum; see connected_sum"]
    pr = AlgebraConstant("as printed", None, None, kx + ky, True, "X Y in M^(kappa_x + kappa_y)")
    if graph is None:
        de = AlgebraConstant("derived here", None, None, kx + ky, True, "n xbar ybar (give a graph)")
        return AlgebraResult(lemma, "XY", {"xbar": xb, "kappa_x": kx, "ybar": yb, "kappa_y": ky}, pr, de, None,
                             None, tuple(notes))
    Nx = graph.within(kx).astype(float)
    Ny = graph.within(ky).astype(float)
    tight = xb * yb * float((Nx @ Ny).max())
    de = AlgebraConstant("derived here", xb * yb * min(graph.max_neighbourhood_size(kx),
                                                       graph.max_neighbourhood_size(ky)),
                         None, kx + ky, True, "min(N^kappa_x, N^kappa_y) xbar ybar")
    ti = AlgebraConstant("tight on this graph", tight, None, kx + ky, True,
                         "xbar ybar max_ij |N_i^kappa_x cap N_j^kappa_y|")
    return AlgebraResult(lemma, "XY", {"xbar": xb, "kappa_x": kx, "ybar": yb, "kappa_y": ky}, pr, de, ti,
                         None, tuple(notes))


def connected_sum(xbar: float, kappa_x: int, ybar: float, kappa_y: int, graph: NetworkGraph | None = None
                  ) -> AlgebraResult:
    """``X + Y`` for ``X in M^kappa_x``, ``Y in M^kappa_y``: in ``M^max(kappa_x, kappa_y)`` with block
    maximum at most ``xbar + ybar`` (derived here; the lemma's label promises a sum it does not state).

    >>> r = connected_sum(1.0, 1, 2.0, 3)
    >>> r.derived.support, r.derived.c, r.printed.c
    (3, 3.0, None)
    """
    xb, kx, yb, ky = _pos(xbar, "xbar"), check_int(kappa_x, "kappa_x", minimum=0), _pos(ybar, "ybar"), check_int(kappa_y, "kappa_y", minimum=0)
    lemma = "appen:lem:ConnplusConnandConntimesConn"
    pr = AlgebraConstant("as printed", None, None, None, None, "(not stated)")
    de = AlgebraConstant("derived here", xb + yb, None, max(kx, ky), True, "X + Y in M^max(kappa_x, kappa_y), xbar + ybar")
    ti = None
    if graph is not None:
        ti = AlgebraConstant("tight on this graph", xb + yb if graph.n else None, None, max(kx, ky), True, "xbar + ybar")
    return AlgebraResult(lemma, "X+Y", {"xbar": xb, "kappa_x": kx, "ybar": yb, "kappa_y": ky}, pr, de, ti, None,
                         ("the printed statement has no sum",))


def algebra_counterexample(result: AlgebraResult, graph: NetworkGraph) -> dict | None:
    """Matrices meeting the hypotheses of ``result``'s statement that break its printed constant.

    Built from the extremal case (non-negative scalar blocks of maximal norm:
    ``[X]_ik = x gamma^d(i,k)``, ``[Y]_kj = ybar`` for ``d(k, j) <= kappa``), so
    one exists exactly when the tight constant exceeds the printed one.

    Returns
    -------
    dict or None
        ``{"X", "Y", "Z" (the sum or product), "i", "j", "lhs" = ||[Z]_ij||,
        "rhs" = c_printed gamma^d(i,j)}`` with ``lhs > rhs``; ``None`` when the
        printed constant holds on this graph.

    Examples
    --------
    >>> from netlqr_theory.graphs import line
    >>> g = line(4)
    >>> ce = algebra_counterexample(sed_times_connected(1.0, 1.0, 0.01, 1, g), g)
    >>> bool(ce["lhs"] > ce["rhs"])
    True
    """
    if result.printed_correct is not False or result.printed.c is None:
        return None
    inp = result.inputs
    g = inp["gamma"]
    D = graph.dist
    fin = np.isfinite(D)
    X = np.where(fin, inp["x"] * g ** np.where(fin, D, 0.0), 0.0)
    if result.lemma == "appen:lem:SEDplusConnandSEDtimesConn":
        Y = np.where(graph.within(inp["kappa"]), inp["ybar"], 0.0)
    else:
        Y = np.where(fin, inp["y"] * g ** np.where(fin, D, 0.0), 0.0)
    Z = X @ Y if result.operation == "XY" else X + Y
    ratio = np.where(fin, Z * g ** -np.where(fin, D, 0.0), 0.0)
    i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    lhs = float(Z[i, j])
    rhs = float(result.printed.c * g ** D[i, j])
    if not lhs > rhs:
        return None
    return {"X": X, "Y": Y, "Z": Z, "i": int(i), "j": int(j), "lhs": lhs, "rhs": rhs}

__all__ = ["AlgebraConstant", "AlgebraResult", "OMEGA", "sed_sum", "sed_product", "sed_plus_connected",
           "sed_times_connected", "connected_product", "connected_sum", "algebra_counterexample"]
