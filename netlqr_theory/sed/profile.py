"""Decay profiles ``m_X(d)``, the SED frontier ``c_X(gamma)`` and the best fit.

:func:`decay_profile` (SED) and :func:`local_decay_profile` (L-SED) give a
:class:`DecayProfile`; :func:`sed_constant` and :func:`is_sed` read the
frontier; :func:`envelope_fit` is the tightest exponential envelope and
:func:`sed_fit` / :func:`local_sed_fit` its point on the frontier
(:class:`SEDFit`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..blocks import block_norms
from ..errors import InputError
from ..graphs import NetworkGraph
from ..serialize import json_number
from .norms import as_block_matrix, block_norm_bounds, check_gamma, float_up


# ------------------------------------------------------------------ profiles
@dataclass(frozen=True)
class Accuracy:
    """What a float matrix ``X`` is known to be, for the certified profiles and fits.

    ``X`` lies within ``abs_error`` of the exact matrix entrywise (``|X - X_exact| <= abs_error``),
    within ``radius`` in the spectral norm, or, with neither (:data:`EXACT`), its float entries are the
    exact matrix.  A profile or fit given an ``Accuracy`` carries rigorous upper bounds of every block
    norm of the exact matrix (:func:`~netlqr_theory.sed.norms.block_norm_bounds`); without one it is
    floating point, uncertified.

    >>> Accuracy(radius=1e-3).radius, EXACT.abs_error is None
    (0.001, True)
    """

    abs_error: np.ndarray | None = None
    radius: float | None = None


#: The accuracy of a matrix whose float entries are the exact matrix.
EXACT = Accuracy()


def _norms(M: np.ndarray, r: Sequence[int], c: Sequence[int], ord: int | str, accuracy: Accuracy | None
           ) -> tuple[np.ndarray, np.ndarray | None]:
    """Block norms (float) and, with ``accuracy``, their rigorous upper bounds for the exact matrix."""
    if accuracy is None:
        return block_norms(M, r, c, ord=ord), None
    est, _, hi = block_norm_bounds(M, r, c, abs_error=accuracy.abs_error, radius=accuracy.radius, ord=ord)
    return est, hi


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
        g = check_gamma(gamma)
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
        g = check_gamma(gamma)
        if self.max_norm_upper is None:
            return None
        if self.unreachable > 0:
            return math.inf
        import flint

        best = 0.0
        ga = flint.arb(g)
        for d, m in zip(self.distance, self.max_norm_upper):
            if m > 0:
                best = max(best, float_up(flint.arb(m) / ga ** d))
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
                  cols: Sequence[int] | None = None, *, ord: int | str = 2,
                  accuracy: Accuracy | None = None) -> DecayProfile:
    """The SED profile of ``X`` (``appen:defin:spatially exponential decaying (SED)``).

    Parameters
    ----------
    X : (sum(rows), sum(cols)) array
    graph : NetworkGraph
    rows, cols : block sizes per agent (default: scalar blocks)
    ord : 2 or "fro"
    accuracy : Accuracy, optional
        Also compute rigorous upper bounds (:func:`block_norm_bounds`) for the exact matrix within
        this accuracy of ``X`` (:data:`EXACT`: ``X`` is exact).

    Raises
    ------
    InputError
        Shapes inconsistent with the graph or the block sizes.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.graphs import line
    >>> p = decay_profile(np.eye(3) + np.eye(3, k=2), line(3), accuracy=EXACT)
    >>> p.max_norm, p.frontier(0.5), p.frontier_upper(0.5) >= 4.0
    ((1.0, 0.0, 1.0), 4.0, True)
    """
    M, r, c = as_block_matrix(X, graph, rows, cols)
    est, hi = _norms(M, r, c, ord, accuracy)
    return _profile(est, hi, graph.dist, ord, "SED")


def local_decay_profile(X: Any, graph: NetworkGraph, i: int, rows: Sequence[int] | None = None,
                        cols: Sequence[int] | None = None, *, ord: int | str = 2,
                        accuracy: Accuracy | None = None) -> DecayProfile:
    """The L-SED profile of ``X_i`` for agent ``i``: distance ``dist(m, i) + dist(i, n)`` of block ``(m, n)``
    (``appen:defin:local spatially exponential decaying (L-SED)``; ``accuracy`` as in :func:`decay_profile`).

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
    M, r, c = as_block_matrix(X, graph, rows, cols)
    if not 0 <= int(i) < graph.n:
        raise InputError(f"agent {i} does not exist (agents are 0..{graph.n - 1})", culprit="i")
    d = graph.dist[:, int(i)]
    est, hi = _norms(M, r, c, ord, accuracy)
    return _profile(est, hi, np.add.outer(d, d), ord, f"L-SED({int(i)})")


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
           cols: Sequence[int] | None = None, *, accuracy: Accuracy = EXACT) -> bool | None:
    """Three-valued ``(c, gamma)``-SED test of the exact matrix (within ``accuracy`` of ``X``).

    True: every block provably satisfies ``||[X]_ij|| <= c gamma^dist(i, j)``;
    False: some block provably violates it; None: undecided by the rounding
    bounds of :func:`block_norm_bounds`.

    >>> import numpy as np
    >>> from netlqr_theory.graphs import line
    >>> g = line(4)
    >>> is_sed(0.5 ** g.dist, g, 1.0, 0.6), is_sed(0.5 ** g.dist, g, 1.0, 0.4)
    (True, False)
    """
    M, r, cc = as_block_matrix(X, graph, rows, cols)
    g = check_gamma(gamma)
    if not c > 0:
        raise InputError(f"c must be positive, got {c!r}", culprit="c")
    acc = accuracy if accuracy is not None else EXACT
    _, lo, hi = block_norm_bounds(M, r, cc, abs_error=acc.abs_error, radius=acc.radius)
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
        d: dict[str, Any] = {"c": json_number(self.c), "gamma": self.gamma, "decays": self.decays,
                             "max_norm_by_distance": [float(v) for v in self.profile.max_norm]}
        if self.c_upper is not None:
            d["c_enclosure"] = [json_number(self.c), json_number(self.c_upper)] if self.c <= self.c_upper else None
        if self.note:
            d["note"] = self.note
        return d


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
            ord: int | str = 2, accuracy: Accuracy | None = None,
            base_bounds: tuple[float, float] = (1e-12, 1 - 1e-12)) -> SEDFit:
    """Best-fit SED constants of ``X``: :func:`envelope_fit` on :func:`decay_profile`.

    The returned ``c`` is the frontier at the fitted ``gamma``, so ``X`` is
    ``(c, gamma)``-SED (exactly up to the float block norms; ``c_upper`` is
    rigorous when an ``accuracy`` is given).

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.graphs import grid
    >>> g = grid(3, 3)
    >>> X = 2.0 * 0.3 ** g.dist
    >>> f = sed_fit(X, g, accuracy=EXACT)
    >>> bool(np.isclose(f.gamma, 0.3) and np.isclose(f.c, 2.0) and f.c_upper >= f.c)
    True
    """
    return _fit_profile(decay_profile(X, graph, rows, cols, ord=ord, accuracy=accuracy), base_bounds)


def local_sed_fit(X: Any, graph: NetworkGraph, i: int, rows: Sequence[int] | None = None,
                  cols: Sequence[int] | None = None, *, ord: int | str = 2, accuracy: Accuracy | None = None,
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
    return _fit_profile(local_decay_profile(X, graph, i, rows, cols, ord=ord, accuracy=accuracy), base_bounds)

__all__ = ["Accuracy", "EXACT", "DecayProfile", "decay_profile", "local_decay_profile", "sed_constant", "is_sed", "envelope_fit",
           "SEDFit", "sed_fit", "local_sed_fit"]
