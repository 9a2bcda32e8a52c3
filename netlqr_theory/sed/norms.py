"""Block norms with rigorous bounds, and the argument checks of the SED modules.

:func:`block_norm_bounds` gives every block norm ``||[X]_ij||`` (spectral or
Frobenius) with certified lower and upper bounds for the exact matrix, given
an entrywise bound of its rounding error; :func:`as_block_matrix` and
:func:`check_gamma` check the arguments; :func:`round_up` and
:func:`float_up` round bounds outward.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ..blocks import offsets
from ..errors import InputError
from ..graphs import NetworkGraph

UNIT_ROUNDOFF = np.finfo(float).eps / 2          # unit roundoff


# ------------------------------------------------------------------ helpers
def _sizes(n: int, sizes: Sequence[int] | None, name: str) -> tuple[int, ...]:
    if sizes is None:
        return (1,) * n
    s = tuple(int(v) for v in sizes)
    if len(s) != n or any(v < 1 for v in s):
        raise InputError(f"{name} must give a positive block size for each of the {n} agents, got {list(sizes)!r}",
                         culprit=name)
    return s


def as_block_matrix(X: Any, graph: NetworkGraph, rows: Sequence[int] | None, cols: Sequence[int] | None,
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


def check_gamma(gamma: float, name: str = "gamma") -> float:
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float, np.integer, np.floating)) \
            or not 0.0 < float(gamma) < 1.0:
        raise InputError(f"{name} must lie in (0, 1), got {gamma!r}", culprit=name)
    return float(gamma)


def round_up(x: np.ndarray | float, factor: float) -> np.ndarray | float:
    """``x * (1 + factor)`` rounded up: an upper bound for a non-negative float computed with relative error <= factor."""
    x = np.asarray(x, float)
    return np.where(x == 0, 0.0, np.nextafter(x * (1.0 + factor), np.inf))


def float_up(a: Any) -> float:
    """Smallest-ish float ``>=`` the upper end of the arb ``a``."""
    hi = a.upper()
    f = float(hi)
    import flint

    if flint.arb(f) < hi:
        f = float(np.nextafter(f, np.inf))
    return f


# ------------------------------------------------------ block norms, rigorous

TINY = 5e-324        # the smallest subnormal: absolute slack for underflow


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
    rel = 4 * (k + 2) * UNIT_ROUNDOFF
    hi = float(np.nextafter(f * (1 + rel) + k * TINY, np.inf))
    lo = max(s, float(np.nextafter(f * (1 - rel) - k * TINY, -np.inf)))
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

__all__ = ["block_norm_bounds", "as_block_matrix", "check_gamma", "round_up", "float_up", "UNIT_ROUNDOFF", "TINY"]
