"""Spatially exponential decay (SED) of block matrices on a graph.

Definitions (checked as printed):

* ``appen:defin:spatially exponential decaying (SED)``: an ``n``-by-``n`` block
  matrix ``X`` is ``(c, gamma)``-SED if ``||[X]_ij|| <= c gamma^dist(i, j)`` for
  all agents ``i, j``, with ``0 < gamma < 1`` and ``c > 0``.
* ``appen:defin:local spatially exponential decaying (L-SED)``: a matrix ``X_i``
  of agent ``i`` is ``(c_i, gamma_i)``-L-SED if
  ``||[X_i]_mn|| <= c_i gamma_i^(dist(m, i) + dist(i, n))``.

For a fixed ``gamma`` the smallest admissible ``c`` is the **frontier**

    c_X(gamma) = max_ij ||[X]_ij|| gamma^-dist(i, j)
               = max_d m_X(d) gamma^-d,   m_X(d) = max_{dist(i,j)=d} ||[X]_ij||,

so ``X`` is ``(c, gamma)``-SED iff ``c >= c_X(gamma)`` (a non-zero block between
two components, at infinite distance, makes ``c_X = inf``; the zero matrix has
``c_X = 0``: every ``c > 0`` works).  The profile ``m_X`` is a
:class:`DecayProfile`; :func:`sed_fit` picks one point of the frontier (the
"best fit", defined in :func:`envelope_fit`).

Norms are spectral (``ord=2``) unless ``ord="fro"``.  *Certified* profiles carry
rigorous upper bounds of every ``m_X(d)`` for the exact matrix (see
:func:`block_norm_bounds`), and then :meth:`DecayProfile.frontier_upper` is a
rigorous upper bound of ``c_X(gamma)``.

The appendix's SED algebra (``appen:lem:SEDplusSEDandSEDtimesSED``,
``appen:lem:SEDplusConnandSEDtimesConn``, ``appen:lem:ConnplusConnandConntimesConn``)
is in :func:`sed_sum`, :func:`sed_product`, :func:`sed_plus_connected`,
:func:`sed_times_connected`, :func:`connected_product` and
:func:`connected_sum`: each returns the constant **as printed**, the constant
**derived here** (correct for every graph) and the **tight** constant on the
given graph (the exact supremum over all admissible ``X, Y``), and says whether
the printed one holds; :func:`algebra_counterexample` builds matrices that
break a false printed constant.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.graphs import line
>>> g = line(5)
>>> X = 0.5 ** g.dist                      # exactly (1, 0.5)-SED
>>> p = decay_profile(X, g)
>>> p.max_norm
(1.0, 0.5, 0.25, 0.125, 0.0625)
>>> p.frontier(0.5), p.frontier(0.25)
(1.0, 16.0)
>>> fit = sed_fit(X, g)
>>> (round(fit.c, 12), round(fit.gamma, 12))
(1.0, 0.5)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterator, Sequence

import numpy as np

from .blocks import offsets
from .errors import InputError
from .graphs import NetworkGraph

_U = np.finfo(float).eps / 2          # unit roundoff
#: ``W(1)``, the omega constant: ``gamma e^gamma = 1``.  Below it ``gamma^-kappa > e^(gamma kappa)``.
OMEGA = 0.5671432904097838

__all__ = [
    "DecayProfile", "SEDFit", "AlgebraConstant", "AlgebraResult", "OMEGA",
    "block_norm_bounds", "decay_profile", "local_decay_profile", "sed_constant", "is_sed",
    "envelope_fit", "sed_fit", "local_sed_fit", "controller_sed", "closed_loop_error", "closed_loop_powers", "power_sed",
    "sed_sum", "sed_product", "sed_plus_connected", "sed_times_connected", "connected_product",
    "connected_sum", "algebra_counterexample", "sparse_operand",
]


# ------------------------------------------------------------------ helpers
def _sizes(n: int, sizes: Sequence[int] | None, name: str) -> tuple[int, ...]:
    if sizes is None:
        return (1,) * n
    s = tuple(int(v) for v in sizes)
    if len(s) != n or any(v < 1 for v in s):
        raise InputError(f"{name} must give a positive block size for each of the {n} agents, got {list(sizes)!r}",
                         culprit=name)
    return s


def _matrix(X: Any, graph: NetworkGraph, rows: Sequence[int] | None, cols: Sequence[int] | None,
            name: str = "X") -> tuple[np.ndarray, tuple[int, ...], tuple[int, ...]]:
    if not isinstance(graph, NetworkGraph):
        raise InputError(f"graph must be a NetworkGraph, got {type(graph).__name__}", culprit="graph")
    try:
        M = np.asarray(X, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a real matrix", culprit=name) from None
    if M.ndim != 2:
        raise InputError(f"{name} must be a 2-d matrix, got shape {M.shape}", culprit=name)
    if not np.isfinite(M).all():
        raise InputError(f"{name} has non-finite entries", culprit=name)
    r = _sizes(graph.n, rows, "rows")
    c = _sizes(graph.n, cols, "cols")
    if M.shape != (sum(r), sum(c)):
        raise InputError(f"{name} has shape {M.shape} but the blocks need {sum(r)}x{sum(c)} "
                         f"(pass rows=/cols= block sizes for non-scalar blocks)", culprit=name)
    return M, r, c


def _gamma(gamma: float, name: str = "gamma") -> float:
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float, np.integer, np.floating)) \
            or not 0.0 < float(gamma) < 1.0:
        raise InputError(f"{name} must lie in (0, 1), got {gamma!r}", culprit=name)
    return float(gamma)


def _up(x: np.ndarray | float, factor: float) -> np.ndarray | float:
    """``x * (1 + factor)`` rounded up: an upper bound for a non-negative float computed with relative error <= factor."""
    x = np.asarray(x, float)
    return np.where(x == 0, 0.0, np.nextafter(x * (1.0 + factor), np.inf))


def _down(x: np.ndarray | float, factor: float) -> np.ndarray | float:
    return np.maximum(np.nextafter(np.asarray(x, float) * (1.0 - factor), -np.inf), 0.0)


def _float_up(a: Any) -> float:
    """Smallest-ish float ``>=`` the upper end of the arb ``a``."""
    hi = a.upper()
    f = float(hi)
    import flint

    if flint.arb(f) < hi:
        f = float(np.nextafter(f, np.inf))
    return f


# ------------------------------------------------------ block norms, rigorous

_TINY = 5e-324        # the smallest subnormal: absolute slack for underflow


def _fro_bounds(B: np.ndarray) -> tuple[float, float, float]:
    """``(estimate, lo, hi)`` of ``||B||_F`` with ``lo <= ||B||_F <= hi`` rigorously.

    Computed as ``s sqrt(sum((B / s)^2))`` with ``s = max |B_ij|`` (exact), so
    nothing underflows; the relative error of the sum of ``k`` terms is below
    ``4 (k + 2) u`` and ``k`` subnormal units cover the scaling.
    """
    B = np.asarray(B, float)
    s = float(np.max(np.abs(B))) if B.size else 0.0
    if s == 0.0:
        return 0.0, 0.0, 0.0
    k = B.size
    f = s * math.sqrt(float(np.sum((B / s) ** 2)))
    rel = 4 * (k + 2) * _U
    hi = float(np.nextafter(f * (1 + rel) + k * _TINY, np.inf))
    lo = max(s, float(np.nextafter(f * (1 - rel) - k * _TINY, -np.inf)))
    return f, min(lo, hi), hi

def block_norm_bounds(X: Any, rows: Sequence[int], cols: Sequence[int], *, abs_error: np.ndarray | None = None,
                      radius: float | None = None, ord: int | str = 2
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rigorous lower and upper bounds of ``||[X~]_ij||`` for every exact matrix ``X~`` near ``X``.

    ``X~`` is any matrix with ``|X~ - X| <= abs_error`` entrywise and/or
    ``||X~ - X||_2 <= radius`` (default: ``X~ = X``, the float matrix is the
    exact object).  For each block the float norm is bracketed with a priori
    rounding bounds of the summations (a sum of ``k`` squares carries relative
    error at most ``k u / (1 - k u)``, ``u = 2^-53``; the factor used is
    ``4 (k + 2) u``): scalar and vector blocks are exact up to that rounding;
    for matrix blocks the spectral norm lies between the largest column norm
    and the Frobenius norm.  The block error is at most
    ``min(||[abs_error]_ij||_F, radius)``.

    Returns
    -------
    (estimate, lo, hi) : three ``n x n`` arrays
        The float block norms and the bounds ``lo <= ||[X~]_ij|| <= hi``.

    Examples
    --------
    >>> import numpy as np
    >>> est, lo, hi = block_norm_bounds(np.array([[3.0, 4.0]]), (1,), (2,))
    >>> bool(lo[0, 0] <= 5.0 <= hi[0, 0]), float(est[0, 0])
    (True, 5.0)
    """
    X = np.asarray(X, float)
    rows, cols = tuple(rows), tuple(cols)
    ro, co = offsets(rows), offsets(cols)
    n_r, n_c = len(rows), len(cols)
    if X.shape != (ro[-1], co[-1]):
        raise InputError(f"matrix of shape {X.shape} does not match blocks {ro[-1]}x{co[-1]}", culprit="X")
    if abs_error is not None:
        abs_error = np.asarray(abs_error, float)
        if abs_error.shape != X.shape or (abs_error < 0).any():
            raise InputError("abs_error must be a non-negative array of the shape of X", culprit="abs_error")
    scalar = all(s == 1 for s in rows) and all(s == 1 for s in cols)
    if scalar:
        est = np.abs(X)
        lo = est.copy()
        hi = est.copy()
        err = abs_error if abs_error is not None else None
    else:
        est = np.empty((n_r, n_c))
        lo = np.empty((n_r, n_c))
        hi = np.empty((n_r, n_c))
        err = None if abs_error is None else np.empty((n_r, n_c))
        for i in range(n_r):
            for j in range(n_c):
                B = X[ro[i]:ro[i + 1], co[j]:co[j + 1]]
                f_est, f_lo, f_hi = _fro_bounds(B)
                if ord == "fro" or 1 in B.shape:
                    est[i, j], lo[i, j] = f_est, f_lo
                else:
                    # ||B||_2 >= every column and row norm
                    lo[i, j] = max(max(_fro_bounds(B[:, c])[1] for c in range(B.shape[1])),
                                   max(_fro_bounds(B[r])[1] for r in range(B.shape[0])))
                    est[i, j] = min(max(float(np.linalg.norm(B, 2)), lo[i, j]), f_hi)
                hi[i, j] = f_hi
                if err is not None:
                    err[i, j] = _fro_bounds(abs_error[ro[i]:ro[i + 1], co[j]:co[j + 1]])[2]
    if radius is not None:
        if not np.isfinite(radius) or radius < 0:
            radius = np.inf
        err = np.full_like(lo, radius) if err is None else np.minimum(err, radius)
    if err is not None:
        hi = np.where(err > 0, np.nextafter(hi + err, np.inf), hi)
        lo = np.where(err > 0, np.maximum(np.nextafter(lo - err, -np.inf), 0.0), lo)
    return est, lo, hi


# ------------------------------------------------------------------ profiles
@dataclass(frozen=True)
class DecayProfile:
    """Largest block norm at each distance: ``m(d) = max_{D_ij = d} ||[X]_ij||``.

    ``D`` is ``dist(i, j)`` for SED and ``dist(m, i) + dist(i, n)`` for L-SED.

    Attributes
    ----------
    distance : tuple of int
        ``0, 1, ..., d_max`` (the largest finite distance).
    max_norm : tuple of float
        ``m(d)`` in floating point (0 where no block, or only zero blocks, sit at ``d``).
    max_norm_upper : tuple of float or None
        Rigorous upper bounds of ``m(d)`` (certified profiles only).
    unreachable : float
        Largest block norm between agents at infinite distance (must be 0 for any SED).
    ord : int or str
    certified : bool
    kind : str
        ``"SED"`` or ``"L-SED(i)"``.
    """

    distance: tuple[int, ...]
    max_norm: tuple[float, ...]
    max_norm_upper: tuple[float, ...] | None
    unreachable: float
    ord: int | str = 2
    certified: bool = False
    kind: str = "SED"

    def frontier(self, gamma: float) -> float:
        """``c(gamma) = max_d m(d) gamma^-d``: the smallest ``c`` with ``(c, gamma)``-SED (float)."""
        g = _gamma(gamma)
        if self.unreachable > 0:
            return math.inf
        m = np.asarray(self.max_norm)
        d = np.asarray(self.distance, float)
        pos = m > 0
        if not pos.any():
            return 0.0
        return float(np.max(m[pos] * np.power(g, -d[pos])))

    def frontier_upper(self, gamma: float) -> float | None:
        """A rigorous upper bound of ``c(gamma)`` for the exact matrix (``None`` if not certified)."""
        g = _gamma(gamma)
        if self.max_norm_upper is None:
            return None
        if self.unreachable > 0:
            return math.inf
        import flint

        best = 0.0
        ga = flint.arb(g)
        for d, m in zip(self.distance, self.max_norm_upper):
            if m > 0:
                best = max(best, _float_up(flint.arb(m) / ga ** d))
        return best


def _profile(est: np.ndarray, hi: np.ndarray | None, D: np.ndarray, ord: int | str, kind: str) -> DecayProfile:
    finite = np.isfinite(D)
    unreachable = float(est[~finite].max()) if (~finite).any() else 0.0
    if hi is not None and (~finite).any():
        unreachable = max(unreachable, float(hi[~finite].max()) if unreachable > 0 else 0.0)
    dmax = int(D[finite].max()) if finite.any() else 0
    Di = np.where(finite, D, -1).astype(int)
    m = np.zeros(dmax + 1)
    np.maximum.at(m, Di[finite], est[finite])
    mu = None
    if hi is not None:
        mu_arr = np.zeros(dmax + 1)
        np.maximum.at(mu_arr, Di[finite], hi[finite])
        mu = tuple(float(v) for v in mu_arr)
    return DecayProfile(tuple(range(dmax + 1)), tuple(float(v) for v in m), mu, unreachable, ord,
                        hi is not None, kind)


def decay_profile(X: Any, graph: NetworkGraph, rows: Sequence[int] | None = None,
                  cols: Sequence[int] | None = None, *, ord: int | str = 2, certified: bool = False,
                  abs_error: np.ndarray | None = None, radius: float | None = None) -> DecayProfile:
    """The SED profile of ``X`` (``appen:defin:spatially exponential decaying (SED)``).

    Parameters
    ----------
    X : (sum(rows), sum(cols)) array
    graph : NetworkGraph
    rows, cols : block sizes per agent (default: scalar blocks)
    ord : 2 or "fro"
    certified : bool
        Also compute rigorous upper bounds (:func:`block_norm_bounds`) for the
        exact matrix within ``abs_error`` (entrywise) / ``radius`` (spectral) of ``X``.

    Raises
    ------
    InputError
        Shapes inconsistent with the graph or the block sizes.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.graphs import line
    >>> p = decay_profile(np.eye(3) + np.eye(3, k=2), line(3), certified=True)
    >>> p.max_norm, p.frontier(0.5), p.frontier_upper(0.5) >= 4.0
    ((1.0, 0.0, 1.0), 4.0, True)
    """
    M, r, c = _matrix(X, graph, rows, cols)
    if certified or abs_error is not None or radius is not None:
        est, _, hi = block_norm_bounds(M, r, c, abs_error=abs_error, radius=radius, ord=ord)
        return _profile(est, hi, graph.dist, ord, "SED")
    from .blocks import block_norms

    est = block_norms(M, r, c, ord=ord)
    return _profile(est, None, graph.dist, ord, "SED")


def local_decay_profile(X: Any, graph: NetworkGraph, i: int, rows: Sequence[int] | None = None,
                        cols: Sequence[int] | None = None, *, ord: int | str = 2, certified: bool = False,
                        abs_error: np.ndarray | None = None, radius: float | None = None) -> DecayProfile:
    """The L-SED profile of ``X_i`` for agent ``i``: distance ``dist(m, i) + dist(i, n)`` of block ``(m, n)``
    (``appen:defin:local spatially exponential decaying (L-SED)``).

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.graphs import line
    >>> g = line(4)
    >>> d0 = g.dist[:, 0]
    >>> X0 = 0.5 ** np.add.outer(d0, d0)      # (1, 0.5)-L-SED around agent 0
    >>> p = local_decay_profile(X0, g, 0)
    >>> p.frontier(0.5), p.kind
    (1.0, 'L-SED(0)')
    """
    M, r, c = _matrix(X, graph, rows, cols)
    if not 0 <= int(i) < graph.n:
        raise InputError(f"agent {i} does not exist (agents are 0..{graph.n - 1})", culprit="i")
    d = graph.dist[:, int(i)]
    D = np.add.outer(d, d)
    if certified or abs_error is not None or radius is not None:
        est, _, hi = block_norm_bounds(M, r, c, abs_error=abs_error, radius=radius, ord=ord)
    else:
        from .blocks import block_norms

        est, hi = block_norms(M, r, c, ord=ord), None
    return _profile(est, hi, D, ord, f"L-SED({int(i)})")


def sed_constant(X: Any, graph: NetworkGraph, gamma: float, rows: Sequence[int] | None = None,
                 cols: Sequence[int] | None = None, *, ord: int | str = 2) -> float:
    """The frontier ``c_X(gamma) = max_ij ||[X]_ij|| gamma^-dist(i, j)`` (float).

    >>> import numpy as np
    >>> from netlqr_theory.graphs import cycle
    >>> g = cycle(6)
    >>> bool(np.isclose(sed_constant(0.3 ** g.dist, g, 0.3), 1.0))
    True
    """
    return decay_profile(X, graph, rows, cols, ord=ord).frontier(gamma)


def is_sed(X: Any, graph: NetworkGraph, c: float, gamma: float, rows: Sequence[int] | None = None,
           cols: Sequence[int] | None = None, *, abs_error: np.ndarray | None = None,
           radius: float | None = None) -> bool | None:
    """Three-valued ``(c, gamma)``-SED test of the exact matrix.

    True: every block provably satisfies ``||[X]_ij|| <= c gamma^dist(i, j)``;
    False: some block provably violates it; None: undecided by the rounding
    bounds of :func:`block_norm_bounds`.

    >>> import numpy as np
    >>> from netlqr_theory.graphs import line
    >>> g = line(4)
    >>> is_sed(0.5 ** g.dist, g, 1.0, 0.6), is_sed(0.5 ** g.dist, g, 1.0, 0.4)
    (True, False)
    """
    M, r, cc = _matrix(X, graph, rows, cols)
    g = _gamma(gamma)
    if not c > 0:
        raise InputError(f"c must be positive, got {c!r}", culprit="c")
    _, lo, hi = block_norm_bounds(M, r, cc, abs_error=abs_error, radius=radius)
    import flint

    D = graph.dist
    if ((~np.isfinite(D)) & (lo > 0)).any():
        return False
    undecided = bool(((~np.isfinite(D)) & (hi > 0)).any())
    ga, ca = flint.arb(g), flint.arb(c)
    fin = np.isfinite(D)
    for d in np.unique(D[fin]).astype(int):
        sel = fin & (D == d)
        bound = ca * ga ** int(d)
        if flint.arb(float(lo[sel].max())) > bound:
            return False
        if not flint.arb(float(hi[sel].max())) <= bound:
            undecided = True
    return None if undecided else True


# ------------------------------------------------------------------- fitting
def envelope_fit(x: Sequence[float], y: Sequence[float], *, base_bounds: tuple[float, float] = (1e-12, 1 - 1e-12)
                 ) -> tuple[float, float, bool]:
    """The tightest exponential envelope ``y_k <= c b^x_k`` in the mean-log sense.

    Among all ``(c, b)`` with ``b`` in ``base_bounds`` and ``c b^x_k >= y_k`` for
    every ``k`` with ``y_k > 0``, return the one minimizing the mean over those
    ``k`` of ``log(c b^x_k / y_k)``; for each ``b`` the best ``c`` is the
    frontier ``max_k y_k b^-x_k``.  The objective is convex piecewise linear in
    ``log b`` with breakpoints at the pairwise slopes, so the minimum is found
    exactly among them (ties go to the larger ``b``, i.e. the smaller ``c``).

    Returns
    -------
    (c, b, interior) : the constants, and whether ``b`` is not at a bound (``b``
    at the upper bound means the data do not decay).

    Examples
    --------
    >>> c, b, interior = envelope_fit([0, 1, 2, 3], [2.0, 1.0, 0.5, 0.25])
    >>> round(c, 12), round(b, 12), interior
    (2.0, 0.5, True)
    """
    xs = np.asarray(x, float)
    ys = np.asarray(y, float)
    if xs.shape != ys.shape or xs.ndim != 1:
        raise InputError("x and y must be 1-d of equal length", culprit="y")
    lo_b, hi_b = base_bounds
    if not 0 < lo_b <= hi_b:
        raise InputError(f"base_bounds must satisfy 0 < lo <= hi, got {base_bounds}", culprit="base_bounds")
    pos = ys > 0
    if not pos.any():
        return 0.0, hi_b, False
    xs, ly = xs[pos], np.log(ys[pos])
    xbar = float(xs.mean())
    s_lo, s_hi = math.log(lo_b), math.log(hi_b)
    cand = {s_lo, s_hi}
    for a in range(len(xs)):
        for b in range(a + 1, len(xs)):
            if xs[a] != xs[b]:
                s = (ly[b] - ly[a]) / (xs[b] - xs[a])
                if s_lo < s < s_hi:
                    cand.add(float(s))
    best = None
    for s in sorted(cand, reverse=True):       # larger b first: ties keep it
        logc = float(np.max(ly - s * xs))
        obj = logc + s * xbar
        if best is None or obj < best[0] - 1e-12 * max(1.0, abs(obj)):
            best = (obj, logc, s)
    _, logc, s = best
    b = math.exp(s)
    c = float(np.max(np.exp(ly - s * xs)))       # the frontier at b, so the envelope is valid
    interior = s_lo < s < s_hi
    return c, b, interior


@dataclass(frozen=True)
class SEDFit:
    """One point ``(c, gamma)`` of the SED frontier of a matrix.

    Attributes
    ----------
    c : float
        ``c_X(gamma)`` (the smallest valid ``c`` at ``gamma``; float).
    gamma : float or None
        The fitted rate (:func:`envelope_fit` on the profile); ``None`` when
        every ``gamma`` works: the zero matrix, or non-zero blocks at a single
        distance ``d0`` only (then ``c`` is the block maximum and the matrix is
        ``(c gamma^-d0, gamma)``-SED for every ``gamma``).
    c_upper : float or None
        Rigorous upper bound of ``c_X(gamma)`` for the exact matrix (certified fits).
    decays : bool
        False when the tightest envelope has ``gamma`` at its upper bound (no decay with distance).
    profile : DecayProfile
    note : str or None
    """

    c: float
    gamma: float | None
    c_upper: float | None
    decays: bool
    profile: DecayProfile
    note: str | None = None

    def as_dict(self) -> dict:
        """Plain JSON data (``c``, ``gamma``, ``c_upper``, ``decays``, ``profile`` as lists)."""
        d: dict[str, Any] = {"c": _json(self.c), "gamma": self.gamma, "decays": self.decays,
                             "max_norm_by_distance": [float(v) for v in self.profile.max_norm]}
        if self.c_upper is not None:
            d["c_enclosure"] = [_json(self.c), _json(self.c_upper)] if self.c <= self.c_upper else None
        if self.note:
            d["note"] = self.note
        return d


def _json(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _fit_profile(p: DecayProfile, base_bounds: tuple[float, float]) -> SEDFit:
    if p.unreachable > 0:
        return SEDFit(math.inf, None, math.inf if p.certified else None, False, p,
                      "a non-zero block joins two components (infinite distance): no (c, gamma) works")
    m = np.asarray(p.max_norm)
    pos = m > 0
    if not pos.any():
        return SEDFit(0.0, None, 0.0 if p.certified else None, True, p,
                      "zero matrix: (c, gamma)-SED for every c > 0 and gamma in (0, 1)")
    d = np.asarray(p.distance, float)
    if not (pos & (d > 0)).any():
        cu = (max(p.max_norm_upper) if p.certified else None)
        return SEDFit(float(m.max()), None, cu, True, p,
                      "only distance-0 blocks: (c, gamma)-SED with this c for every gamma in (0, 1)")
    if int(pos.sum()) == 1:
        d0 = int(d[pos][0])
        c0 = float(m[pos][0])
        return SEDFit(c0, None, (p.max_norm_upper[d0] if p.certified else None), True, p,
                      f"non-zero blocks only at distance {d0}: (c gamma^-{d0}, gamma)-SED for every gamma in "
                      f"(0, 1), with c the value given")
    c, g, interior = envelope_fit(d, m, base_bounds=base_bounds)
    c = p.frontier(g)
    return SEDFit(c, g, p.frontier_upper(g), interior, p,
                  None if interior else "no decay with distance: the tightest envelope has gamma -> 1")


def sed_fit(X: Any, graph: NetworkGraph, rows: Sequence[int] | None = None, cols: Sequence[int] | None = None, *,
            ord: int | str = 2, certified: bool = False, abs_error: np.ndarray | None = None,
            radius: float | None = None, base_bounds: tuple[float, float] = (1e-12, 1 - 1e-12)) -> SEDFit:
    """Best-fit SED constants of ``X``: :func:`envelope_fit` on :func:`decay_profile`.

    The returned ``c`` is the frontier at the fitted ``gamma``, so ``X`` is
    ``(c, gamma)``-SED (exactly up to the float block norms; ``c_upper`` is
    rigorous when ``certified``).

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.graphs import grid
    >>> g = grid(3, 3)
    >>> X = 2.0 * 0.3 ** g.dist
    >>> f = sed_fit(X, g, certified=True)
    >>> bool(np.isclose(f.gamma, 0.3) and np.isclose(f.c, 2.0) and f.c_upper >= f.c)
    True
    """
    p = decay_profile(X, graph, rows, cols, ord=ord, certified=certified, abs_error=abs_error, radius=radius)
    return _fit_profile(p, base_bounds)


def local_sed_fit(X: Any, graph: NetworkGraph, i: int, rows: Sequence[int] | None = None,
                  cols: Sequence[int] | None = None, *, ord: int | str = 2, certified: bool = False,
                  abs_error: np.ndarray | None = None, radius: float | None = None,
                  base_bounds: tuple[float, float] = (1e-12, 1 - 1e-12)) -> SEDFit:
    """Best-fit L-SED constants ``(c_i, gamma_i)`` of ``X_i`` around agent ``i``.

    >>> import numpy as np
    >>> from netlqr_theory.graphs import line
    >>> g = line(5)
    >>> d = g.dist[:, 2]
    >>> f = local_sed_fit(3.0 * 0.2 ** np.add.outer(d, d), g, 2)
    >>> bool(np.isclose(f.c, 3.0) and np.isclose(f.gamma, 0.2))
    True
    """
    p = local_decay_profile(X, graph, i, rows, cols, ord=ord, certified=certified, abs_error=abs_error,
                            radius=radius)
    return _fit_profile(p, base_bounds)


# ---------------------------------------------- powers with rounding bounds
def _matmul_error_factor(k: int) -> float:
    """Relative error bound of a float dot product of length ``k`` (``gamma_k``), inflated for safety."""
    return 4.0 * (k + 4) * _U


#: Largest ``A - B K`` (entries) whose rounding error :func:`closed_loop_error` encloses in ``arb`` balls
#: by default; larger ones use the float bound (``method="fast"``), ``O(n^2)`` for ``B = I``.
ARB_ERROR_MAX_ENTRIES = 40_000


def closed_loop_error(A: np.ndarray, B: np.ndarray, K: np.ndarray, F: np.ndarray | None = None, *,
                      method: str = "auto") -> np.ndarray:
    """Entrywise rigorous bound ``E >= |fl(A - B K) - (A - B K)|`` for float inputs ``A, B, K``.

    ``method="arb"``: the exact ``A - B K`` is enclosed in python-flint ``arb``
    balls at 256 bits (exact whenever the products fit, as with ``B = I``), and
    the distance of each float entry to its ball is rounded up.  ``"fast"``:
    with ``P = fl(B K)`` (``P = K`` exactly when ``B`` is the identity),
    ``|P - B K| <= gamma_k |B| |K| + k eta`` (Higham, *Accuracy and Stability of
    Numerical Algorithms*, Sec. 3.5), and ``A - P = c + e``, ``F - c = d + f``
    exactly by error-free transformations (``two_diff``), so
    ``|F - (A - B K)| <= |d| + |f| + |e| + |P - B K|``, evaluated and rounded up.
    ``"auto"`` (default): ``"arb"`` up to :data:`ARB_ERROR_MAX_ENTRIES` entries, else ``"fast"``.

    >>> import numpy as np
    >>> A = np.array([[0.1, 0.2], [0.3, 0.4]]); K = np.array([[0.3, 0.0], [0.0, 0.7]])
    >>> bool(closed_loop_error(A, np.eye(2), K).max() <= 1e-16)      # B = I: only the subtraction rounds
    True
    >>> E = closed_loop_error(A, np.eye(2), K, method="fast")
    >>> bool((E >= closed_loop_error(A, np.eye(2), K, method="arb")).all() and E.max() <= 1e-16)
    True
    """
    if method not in ("auto", "arb", "fast"):
        raise InputError(f"method must be 'auto', 'arb' or 'fast', got {method!r}", culprit="method")
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    K = np.asarray(K, float)
    F = A - B @ K if F is None else np.asarray(F, float)
    if not K.any():
        return np.zeros_like(F)                 # A - B 0 = A exactly
    if method == "fast" or (method == "auto" and F.size > ARB_ERROR_MAX_ENTRIES):
        return _closed_loop_error_fast(A, B, K, F)
    import flint

    with flint.ctx.workprec(256):
        Dm = flint.arb_mat(A.tolist()) - flint.arb_mat(B.tolist()) * flint.arb_mat(K.tolist()) \
            - flint.arb_mat(F.tolist())
        rows, cols = F.shape
        E = np.empty_like(F)
        for i in range(rows):
            for j in range(cols):
                e = Dm[i, j]
                E[i, j] = 0.0 if (e.is_exact() and e.is_zero()) else _float_up(abs(e))
    return E


def _closed_loop_error_fast(A: np.ndarray, B: np.ndarray, K: np.ndarray, F: np.ndarray) -> np.ndarray:
    k = B.shape[1]
    if B.shape[0] == B.shape[1] and np.array_equal(B, np.eye(k)):
        P, EP, m = K, None, 0                    # B K = K exactly
    else:
        P = B @ K
        # |fl(B K) - B K| <= gamma_k |B| |K| + k eta; the float product of the nonnegative |B| |K|
        # underestimates the exact one by at most a factor (1 + gamma_k)
        g = _matmul_error_factor(k)
        EP = _up(g * (np.abs(B) @ np.abs(K)), 2 * g) + (k + 1) * _TINY
        m = 1
    from .certify.fast import two_diff

    c, e = two_diff(A, P)
    d, f = two_diff(F, c)
    W = np.abs(d) + np.abs(f) + np.abs(e)
    if EP is not None:
        W = W + EP
    # three (four) additions of nonnegative terms, each with relative error <= u
    return _up(W, 8 * _U * (3 + m))


def closed_loop_powers(A: np.ndarray, B: np.ndarray, K: np.ndarray, t_max: int, *, error_bounds: bool = True
                       ) -> Iterator[tuple[int, np.ndarray, np.ndarray | None]]:
    """Yield ``(t, M_t, E_t)`` for ``t = 1..t_max`` with ``M_t ~ (A - B K)^t`` and ``|M_t - (A - B K)^t| <= E_t``.

    ``(A - B K)`` is the exact matrix of the float inputs.  With
    ``F^ = fl(A - B K)``, ``E_1 >= |F^ - (A - B K)|`` (:func:`closed_loop_error`) and
    ``M_t = fl(F^ M_{t-1})``, the standard bound ``|fl(F M) - F M| <= gamma_k |F| |M|``
    (Higham, *Accuracy and Stability of Numerical Algorithms*, Sec. 3.5) gives

        E_t = (|F^| + E_1) E_{t-1} + E_1 |M_{t-1}| + gamma_k |F^| |M_{t-1}|,

    evaluated in non-negative float arithmetic and inflated by
    ``1 + 4 (k + 4) u`` to stay an upper bound, plus ``(2k + 4)`` subnormal units on the support
    of ``(A - B K)^t`` for gradual underflow (outside it the exact power is structurally zero).  ``E_t`` is ``None`` when
    ``error_bounds`` is False.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.5, 0.1], [0.1, 0.5]]); B = np.eye(2); K = 0.1 * np.eye(2)
    >>> out = list(closed_loop_powers(A, B, K, 3))
    >>> t, M, E = out[-1]
    >>> exact = np.linalg.matrix_power(A - B @ K, 3)
    >>> bool(t == 3 and (np.abs(M - exact) <= E + 1e-300).all() and E.max() < 1e-14)
    True
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    K = np.asarray(K, float)
    if isinstance(t_max, bool) or int(t_max) != t_max or t_max < 1:
        raise InputError(f"t_max must be a positive integer, got {t_max!r}", culprit="t_max")
    F = A - B @ K
    Fs = sparse_operand(F)
    sparse = Fs is not F
    if not error_bounds:
        M = F.copy()
        yield 1, M, None
        for t in range(2, int(t_max) + 1):
            M = Fs @ M
            yield t, M, None
        return
    E1 = closed_loop_error(A, B, K, F)
    aF = np.abs(F)
    k = F.shape[0]
    fk = _matmul_error_factor(k)
    M, E = F.copy(), E1
    yield 1, M, E
    has_e1 = bool(E1.any())
    # E1 <= c1 |F^| entrywise (typical: E1 is the rounding of A - B K, c1 ~ u): then
    # (|F^| + E1) E + E1 |M| + gamma |F^| |M| <= |F^| ((1 + c1) E + (gamma + c1) |M|), one product
    c1 = _relative_bound(E1, aF) if has_e1 else 0.0
    fold = has_e1 and c1 <= 1e-8
    # support of the exact powers: underflow can only occur inside it, so the absolute
    # slack for gradual underflow is added there and structural zeros stay exact
    S1 = (aF > 0) | (E1 > 0)
    S = S1.copy()
    full = bool(S.all())
    if sparse:
        aFs, S1s = _csr(aF), _csr(S1.astype(float))
        E1s = sparse_operand(E1) if has_e1 else E1
    else:
        aFs, S1s, E1s = aF, S1.astype(float), E1
    for t in range(2, int(t_max) + 1):
        aM = np.abs(M)
        # |F^| E + gamma |F^| |M| = |F^| (E + gamma |M|); the extra rounding of the inner sum is
        # covered by the inflation below (3 fk >> (k + 2) u)
        if fold:
            E_new = np.asarray(aFs @ ((1.0 + c1) * E + (fk + c1) * aM))
        else:
            E_new = np.asarray(aFs @ (E + fk * aM))
            if has_e1:
                E_new = E_new + np.asarray(E1s @ (E + aM))
        if not full:
            S = np.asarray(S1s @ S.astype(float)) > 0
            full = bool(S.all())
        slack = (2 * k + 4) * _TINY
        E = _up(E_new + (slack if full else slack * S), 3 * fk)
        M = np.asarray(Fs @ M)
        yield t, M, E


def _relative_bound(E: np.ndarray, aF: np.ndarray) -> float:
    """The smallest ``c`` (rounded up) with ``E <= c |F|`` entrywise, ``inf`` if ``E > 0`` where ``F = 0``."""
    pos = E > 0
    if not pos.any():
        return 0.0
    if np.any(pos & (aF == 0)):
        return math.inf
    return float(np.nextafter(np.max(E[pos] / aF[pos]) * (1 + 4 * _U), np.inf))


def _sparse_enough(X: np.ndarray, min_n: int = 200) -> bool:
    """Whether products with ``X`` are cheaper in CSR form (fewer than 10% nonzeros, at least ``min_n`` rows)."""
    return X.ndim == 2 and X.shape[0] >= min_n and np.count_nonzero(X) < 0.1 * X.size


def _csr(X: np.ndarray):
    import scipy.sparse as sps

    return sps.csr_matrix(X)


def sparse_operand(X: Any, *, min_n: int = 200) -> Any:
    """``X`` in CSR form when products with it are cheaper that way (:func:`_sparse_enough`), else ``X``.

    >>> import numpy as np
    >>> type(sparse_operand(np.eye(300))).__name__, type(sparse_operand(np.ones((300, 300)))).__name__
    ('csr_matrix', 'ndarray')
    """
    X = np.asarray(X, float)
    return _csr(X) if _sparse_enough(X, min_n) else X


# ------------------------------------------------------ controller matrices
def controller_sed(system: Any, K: Any, *, evaluation: Any = None, certified: Any = None,
                   certify: bool = False, base_bounds: tuple[float, float] = (1e-12, 1 - 1e-12)
                   ) -> dict[str, SEDFit]:
    """SED fits of ``A``, ``A - B K``, ``K``, ``P_K``, ``Xi_K`` and ``grad C(K)`` of one controller.

    Parameters
    ----------
    system : NetworkedSystem
    K : (d_u, d_x) array, stabilizing
    evaluation : lqr.Evaluation, optional
        Reused if given.
    certified : certify.CertifiedEvaluation, optional
        Its matrix enclosures make the ``P_K``, ``Xi_K`` and ``grad_C`` fits certified.
    certify : bool
        Certify ``A``, ``A - B K`` and ``K`` (exact inputs; rounding of ``A - B K`` bounded a priori).

    Returns
    -------
    dict with keys ``"A"``, ``"A_minus_BK"``, ``"K"``, ``"P_K"``, ``"Xi_K"``, ``"grad_C"``.

    Raises
    ------
    UnstableControllerError
        If ``K`` does not stabilize.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import optimal_controller
    >>> s = paper_system("line", n=8)
    >>> fits = controller_sed(s, optimal_controller(s).K, certify=True)
    >>> f = fits["K"]
    >>> bool(0 < f.gamma < 1 and f.c_upper >= f.c > 0)
    True
    """
    from .lqr import evaluate

    ev = evaluation if evaluation is not None else evaluate(system, K)
    g, part = system.graph, system.partition
    x, u = part.x, part.u
    K = ev.K
    out: dict[str, SEDFit] = {}
    out["A"] = sed_fit(system.A, g, x, x, certified=certify, base_bounds=base_bounds)
    if certify:
        E1 = closed_loop_error(system.A, system.B, K, ev.closed_loop)
        out["A_minus_BK"] = sed_fit(ev.closed_loop, g, x, x, abs_error=E1, certified=True, base_bounds=base_bounds)
    else:
        out["A_minus_BK"] = sed_fit(ev.closed_loop, g, x, x, base_bounds=base_bounds)
    out["K"] = sed_fit(K, g, u, x, certified=certify, base_bounds=base_bounds)
    for key, mat, enc, rr, cc in (("P_K", ev.P, "P", x, x), ("Xi_K", ev.Xi, "Xi", x, x),
                                  ("grad_C", ev.gradient, "gradient", u, x)):
        me = getattr(certified, enc, None) if certified is not None else None
        if me is not None and getattr(me, "certified", False):
            out[key] = sed_fit(me.center, g, rr, cc, radius=float(me.radius), certified=True,
                               base_bounds=base_bounds)
        else:
            out[key] = sed_fit(mat, g, rr, cc, base_bounds=base_bounds)
    return out


def power_sed(system: Any, K: Any, ts: Sequence[int], *, certify: bool = False,
              base_bounds: tuple[float, float] = (1e-12, 1 - 1e-12), powers: Any = None) -> dict[int, SEDFit]:
    """SED fits of the powers ``(A - B K)^t`` for the requested ``t`` (certified with the bounds of
    :func:`closed_loop_powers`).  ``powers``: a mapping ``t -> (M_t, E_t)`` already computed
    (as :func:`closed_loop_powers` gives them, with bounds when ``certify``); missing ones are computed.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=6)
    >>> fits = power_sed(s, s.K0, [1, 2], certify=True)
    >>> fits[2].profile.max_norm[1]       # A^2 has no odd-distance blocks on a line
    0.0
    """
    want = sorted({int(t) for t in ts})
    if not want or want[0] < 1:
        raise InputError(f"ts must be positive integers, got {list(ts)!r}", culprit="ts")
    x = system.partition.x
    out: dict[int, SEDFit] = {}
    have = dict(powers or {})
    if any(t not in have for t in want):
        for t, M, E in closed_loop_powers(system.A, system.B, np.asarray(K, float), want[-1],
                                          error_bounds=certify):
            if t in want:
                have[t] = (M, E)
    for t in want:
        M, E = have[t]
        out[t] = sed_fit(M, system.graph, x, x, abs_error=E, certified=certify, base_bounds=base_bounds)
    return out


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


def _kappa(v: Any, name: str = "kappa") -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
        raise InputError(f"{name} must be a non-negative integer, got {v!r}", culprit=name)
    return int(v)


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
    x, y, g = _pos(x, "x"), _pos(y, "y"), _gamma(gamma)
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
    x, y, g = _pos(x, "x"), _pos(y, "y"), _gamma(gamma)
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
    x, yb, g, k = _pos(x, "x"), _pos(ybar, "ybar"), _gamma(gamma), _kappa(kappa)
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
    x, yb, g, k = _pos(x, "x"), _pos(ybar, "ybar"), _gamma(gamma), _kappa(kappa)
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
    xb, kx, yb, ky = _pos(xbar, "xbar"), _kappa(kappa_x, "kappa_x"), _pos(ybar, "ybar"), _kappa(kappa_y, "kappa_y")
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
    xb, kx, yb, ky = _pos(xbar, "xbar"), _kappa(kappa_x, "kappa_x"), _pos(ybar, "ybar"), _kappa(kappa_y, "kappa_y")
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
