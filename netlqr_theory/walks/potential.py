"""The walk potential of ``G(r)``: ``|W^t_{i->j}(r)| <= D(rho)^t rho^dist(i,j)`` for every ``t`` (derived here).

For any graph, :func:`walk_potential_bound` counts, for every target ``j`` and agent ``u``, the
neighbours ``v`` of ``u`` in ``G(r)`` by ``dist(v, j) - dist(u, j)``; :class:`WalkPotential` turns the
counts into ``D(rho)`` (floating point or exact for a rational ``rho``).  The walk-count constants of
:func:`netlqr_theory.walks.table.library_constants` and the ``walks`` source of the ED constants
(:mod:`netlqr_theory.bounds.ed_sources`) are built on it (docs/theory/exponential_decay.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from ..display import summary_repr

#: Work limit (edges of ``G(r)`` times targets) of the exact per-target potential; beyond it the
#: coarser bound ``max_u sum_{v ~ u} rho^-dist(u, v)`` (valid as well) is used and stated.
POTENTIAL_MAX_WORK = 4.0e7


@dataclass(frozen=True)
class WalkPotential:
    """``|W^t_{i->j}(r)| <= D(rho)^t rho^dist(i,j)`` for every ``t >= 0`` and every pair (derived here).

    For a target ``j`` the weight ``phi_j(u) = rho^dist(u, j)`` satisfies
    ``(A_r phi_j)(u) <= D phi_j(u)`` with
    ``D = max_{j, u} sum_{v ~_r u} rho^(dist(v,j) - dist(u,j))``, so by induction
    ``[A_r^t]_{ij} = [A_r^t]_{ij} phi_j(j) <= (A_r^t phi_j)(i) <= D^t rho^dist(i,j)``.
    ``D(rho) = max_c sum_e c_e rho^e`` over the integer rows ``c`` of :attr:`rows`
    (``c_e``: neighbours ``v`` of ``u`` in ``G(r)`` with ``dist(v,j) - dist(u,j) = e``).

    Attributes
    ----------
    r : int
    rows : ndarray (m, 2r+1) of int
        The distinct count rows (exponents ``-r..r``).
    exact : bool
        ``False`` when the work limit replaced the per-target rows by the coarser
        ``dist(v, j) - dist(u, j) >= -dist(u, v)`` bound (still valid for every pair).
    """

    __repr__ = summary_repr

    r: int
    rows: np.ndarray
    exact: bool

    def D(self, rho: float) -> float:
        """``D(rho)`` in floating point."""
        if self.rows.size == 0:
            return 0.0
        e = np.arange(-self.r, self.r + 1, dtype=float)
        return float(np.max(self.rows @ (float(rho) ** e)))

    def D_exact(self, rho: Fraction) -> Fraction:
        """``D(rho)`` exactly for a rational ``rho``."""
        rho = Fraction(rho)
        best = Fraction(0)
        powers = [rho ** e for e in range(-self.r, self.r + 1)]
        for row in self.rows:
            v = sum((int(c) * p for c, p in zip(row, powers) if c), Fraction(0))
            best = max(best, v)
        return best


def walk_potential_bound(graph: Any, r: int) -> WalkPotential:
    """The count rows of :class:`WalkPotential` for ``G(r)`` of any graph (components handled separately).

    >>> from netlqr_theory.graphs import grid
    >>> wp = walk_potential_bound(grid(5, 5), 1)
    >>> round(wp.D(0.5), 12) == 2 * (0.5 + 2.0)      # two neighbours closer, two farther: 2(rho + 1/rho)
    True
    """
    r = int(r)
    n = graph.n
    if r <= 0 or n <= 1:
        return WalkPotential(max(r, 0), np.zeros((0, 2 * max(r, 0) + 1), dtype=np.int64), True)
    dist = graph.dist
    W = (dist <= r) & (dist >= 1)
    U, V = np.nonzero(W)
    if U.size == 0:
        return WalkPotential(r, np.zeros((0, 2 * r + 1), dtype=np.int64), True)
    width = 2 * r + 1
    if float(U.size) * n > POTENTIAL_MAX_WORK:
        duv = dist[U, V].astype(np.int64)
        counts = np.zeros((n, width), dtype=np.int64)
        np.add.at(counts, (U, r - duv), 1)
        return WalkPotential(r, np.unique(counts, axis=0), False)
    rows = []
    chunk = max(1, int(2e6 // max(U.size, 1)))
    base = int(np.bincount(U, minlength=n).max()) + 1            # every count is at most the degree in G(r)
    encode = width * math.log2(base) < 62
    weights = base ** np.arange(width, dtype=np.int64) if encode else None
    for j0 in range(0, n, chunk):
        dj = dist[:, j0:j0 + chunk]                                # (n, c)
        fin = np.isfinite(dj[U])                                    # (m, c): same component
        with np.errstate(invalid="ignore"):
            e = np.where(fin, dj[V] - dj[U], 0.0).astype(np.int64) + r  # in 0..2r
        c = dj.shape[1]
        key = (U[:, None] * c + np.arange(c)[None, :]) * width + e
        cnt = np.bincount(key[fin], minlength=n * c * width).reshape(n * c, width)
        rows.append(_distinct_rows(cnt, weights))
    allrows = _distinct_rows(np.concatenate(rows, axis=0), weights)
    return WalkPotential(r, allrows, True)


def _distinct_rows(cnt: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
    """The distinct rows of a small non-negative integer matrix (one integer code per row when it fits)."""
    if weights is None:                   # one byte string per row
        c = np.ascontiguousarray(cnt, dtype=np.int32 if cnt.max(initial=0) < 2**31 else np.int64)
        v = c.view(np.dtype((np.void, c.dtype.itemsize * c.shape[1]))).ravel()
        _, idx = np.unique(v, return_index=True)
        return cnt[idx]
    _, idx = np.unique(cnt @ weights, return_index=True)
    return cnt[idx]


__all__ = ["WalkPotential", "walk_potential_bound", "POTENTIAL_MAX_WORK"]
