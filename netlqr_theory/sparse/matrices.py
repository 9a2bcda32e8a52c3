"""Sparse matrices with rigorous bounds: norms rounded upward, products with their rounding errors.

Every function here works on ``scipy.sparse`` CSR arrays of binary64 numbers and returns upper bounds
of exact quantities (IEEE binary64, round to nearest; any summation order):

* ``|| |X| ||_2 <= sqrt(||X||_1 ||X||_inf)`` (:func:`abs_norm2_upper`), an upper bound of ``||X||_2``;
* ``||X||_F`` (:func:`fro_upper`, :func:`fro_lower`);
* a floating product ``Z = fl(X Y)`` has ``|Z - X Y| <= gamma_m |X| |Y|`` entrywise, ``m`` the most
  terms of one inner product (at most the most nonzeros of a row of ``X``), hence
  ``||Z - X Y||_2 <= gamma_m || |X| ||_2 || |Y| ||_2`` and
  ``||Z - X Y||_F <= gamma_m || |X| ||_F || |Y| ||_2`` (:func:`product_error`);
* truncation splits the entries of a matrix exactly (no arithmetic), so the dropped part is known and
  its norms are bounded like any other matrix (:func:`truncate`).

Underflow: each rounding of a product may add an absolute error of at most ``eta / 2``
(``eta = 2^-1074``); :func:`~netlqr_theory.certify.fast.inflate` adds ``2 (m + 1) realmin`` to every
bound, which covers it.

Examples
--------
>>> import numpy as np, scipy.sparse as sp
>>> X = sp.csr_array(np.array([[1.0, -2.0], [0.0, 3.0]]))
>>> bool(abs_norm2_upper(X) >= np.linalg.norm(X.toarray(), 2))
True
>>> Z = X @ X
>>> bool(np.all(np.abs(Z.toarray() - X.toarray() @ X.toarray()) <= 1e-15))
True
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from ..certify.enclosure import mul_up, sqrt_down, sqrt_up
from ..certify.fast import REALMIN, U, deflate, gamma, inflate
from ..system_sparse import owners


def as_csr(X) -> sp.csr_array:
    """``X`` as a canonical float64 CSR array (sorted indices, duplicates summed, zeros dropped)."""
    Y = sp.csr_array(X, dtype=float) if not isinstance(X, sp.csr_array) else X.astype(float, copy=True)
    Y.sum_duplicates()
    Y.eliminate_zeros()
    Y.sort_indices()
    return Y


def absolute(X: sp.csr_array) -> sp.csr_array:
    """``|X|`` entrywise (same pattern)."""
    Y = X.copy()
    np.abs(Y.data, out=Y.data)
    return Y


def max_row_nnz(X) -> int:
    """The most stored entries of one row of a CSR array."""
    return int(np.diff(X.indptr).max()) if X.shape[0] and X.nnz else 0


def _col_sums(X: sp.csr_array) -> tuple[np.ndarray, int]:
    counts = np.bincount(X.indices, minlength=X.shape[1])
    return np.bincount(X.indices, weights=np.abs(X.data), minlength=X.shape[1]), int(counts.max(initial=0))


def _row_sums(X: sp.csr_array) -> tuple[np.ndarray, int]:
    rows = np.repeat(np.arange(X.shape[0]), np.diff(X.indptr))
    return np.bincount(rows, weights=np.abs(X.data), minlength=X.shape[0]), max_row_nnz(X)


def norm1_upper(X) -> float:
    """An upper bound of ``||X||_1`` (largest absolute column sum)."""
    if not X.nnz:
        return 0.0
    s, m = _col_sums(X)
    return float(inflate(float(s.max()), max(m, 1)))


def norminf_upper(X) -> float:
    """An upper bound of ``||X||_inf`` (largest absolute row sum)."""
    if not X.nnz:
        return 0.0
    s, m = _row_sums(X)
    return float(inflate(float(s.max()), max(m, 1)))


def abs_norm2_upper(X) -> float:
    """An upper bound of ``|| |X| ||_2 >= ||X||_2``: ``sqrt(||X||_1 ||X||_inf)`` rounded up."""
    if not X.nnz:
        return 0.0
    return sqrt_up(mul_up(norm1_upper(X), norminf_upper(X)))


def fro_upper(X) -> float:
    """An upper bound of ``||X||_F``."""
    v = X.data
    if not v.size:
        return 0.0
    return sqrt_up(float(inflate(float(np.dot(v, v)), v.size + 1)))


def fro_lower(X) -> float:
    """A lower bound of ``||X||_F``."""
    v = X.data
    if not v.size:
        return 0.0
    return sqrt_down(float(deflate(float(np.dot(v, v)), v.size + 1)))


def max_abs(X) -> float:
    return float(np.abs(X.data).max()) if X.nnz else 0.0


def product_error(X, Y, *, x_abs2: float | None = None, y_abs2: float | None = None) -> tuple[float, float]:
    """Upper bounds ``(e_2, e_F)`` of ``||fl(X Y) - X Y||_2`` and ``||fl(X Y) - X Y||_F``.

    ``e_F`` is the smaller of ``gamma_m ||X||_F || |Y| ||_2`` and ``gamma_m || |X| ||_2 ||Y||_F``.
    ``x_abs2``, ``y_abs2``: the bounds :func:`abs_norm2_upper` of ``X`` and ``Y`` when already known.
    """
    m = max(max_row_nnz(X), 1)
    g = gamma(m)
    xa = abs_norm2_upper(X) if x_abs2 is None else x_abs2
    ya = abs_norm2_upper(Y) if y_abs2 is None else y_abs2
    fro = min(mul_up(fro_upper(X), ya), mul_up(xa, fro_upper(Y)))
    tiny = 2.0 * (m + 1) * REALMIN * max(X.shape[0], 1)
    e2 = float(inflate(mul_up(g, mul_up(xa, ya)) + tiny, 2))
    ef = float(inflate(mul_up(g, fro) + tiny, 2))
    return e2, ef


def sum_error_norms(X: sp.csr_array) -> tuple[float, float]:
    """``(2-norm, F-norm)`` upper bounds of the rounding error of a floating sum whose result is ``X``
    (each entry rounded once: at most ``u |fl(a + b)|``)."""
    return mul_up(U, abs_norm2_upper(X)) + REALMIN, mul_up(U, fro_upper(X)) + REALMIN


def truncate(X: sp.csr_array, threshold: float, pattern: sp.csr_array | None = None, *, bounds: bool = True
             ) -> tuple[sp.csr_array, float, float]:
    """Drop the entries with ``|x| < threshold`` (and, with ``pattern``, those outside it).

    Returns ``(kept, e_2, e_F)``: ``X = kept + dropped`` exactly, with upper bounds of
    ``||dropped||_2`` and ``||dropped||_F``.  Dropping by magnitude keeps a symmetric matrix symmetric.
    Works on the CSR arrays directly (the kept entries keep their order).  ``bounds=False`` skips the
    two norms (returned as ``nan``) where the caller certifies a posteriori anyway.
    """
    keep = np.abs(X.data) >= threshold
    if pattern is not None:
        keep &= _in_pattern(X, pattern)
    if keep.all():
        return X, 0.0, 0.0
    cs = np.concatenate([[0], np.cumsum(keep)])
    kept = sp.csr_array((X.data[keep], X.indices[keep], cs[X.indptr]), shape=X.shape)
    if not bounds:
        return kept, math.nan, math.nan
    drop = ~keep
    v = np.abs(X.data[drop])
    rows = np.repeat(np.arange(X.shape[0]), np.diff(X.indptr))[drop]
    cols = X.indices[drop]
    m_r = int(np.bincount(rows).max(initial=0)) if rows.size else 0
    m_c = int(np.bincount(cols).max(initial=0)) if cols.size else 0
    if not v.size:
        return kept, 0.0, 0.0
    n1 = float(inflate(float(np.bincount(cols, weights=v).max()), max(m_c, 1)))
    ninf = float(inflate(float(np.bincount(rows, weights=v).max()), max(m_r, 1)))
    e2 = sqrt_up(mul_up(n1, ninf))
    eF = sqrt_up(float(inflate(float(np.dot(v, v)), v.size + 1)))
    return kept, e2, eF


def _in_pattern(X: sp.csr_array, pattern: sp.csr_array) -> np.ndarray:
    """Boolean mask over ``X.data``: the entry's position is stored in ``pattern`` (same shape)."""
    rows = np.repeat(np.arange(X.shape[0]), np.diff(X.indptr)).astype(np.int64)
    keys = rows * X.shape[1] + X.indices
    prow = np.repeat(np.arange(pattern.shape[0]), np.diff(pattern.indptr)).astype(np.int64)
    pkeys = np.sort(prow * pattern.shape[1] + pattern.indices)
    pos = np.searchsorted(pkeys, keys)
    pos[pos >= pkeys.size] = 0
    return pkeys[pos] == keys if pkeys.size else np.zeros(keys.size, bool)


def symmetrize(X: sp.csr_array) -> sp.csr_array:
    """``(X + X^T) / 2``, exactly symmetric (``fl(a + b) = fl(b + a)``)."""
    Y = (X + X.T).tocsr()
    Y.data *= 0.5
    Y.sort_indices()
    return sp.csr_array(Y)


# ----------------------------------------------------------------------------- per agent pair
def block_norms_sparse(X: sp.csr_array, rows: tuple[int, ...], cols: tuple[int, ...]) -> sp.csr_array:
    """Frobenius norms of the blocks ``[X]_ij`` as an ``n x n`` sparse array (only nonzero blocks stored).

    Floating point (not an enclosure): for reading the decay of truncated matrices per agent pair.
    """
    r = np.repeat(owners(rows), np.diff(X.indptr))
    c = owners(cols)[X.indices]
    S = sp.coo_array((X.data ** 2, (r, c)), shape=(len(rows), len(cols))).tocsr()
    S.sum_duplicates()
    S.data = np.sqrt(S.data)
    return sp.csr_array(S)


def up(x: float) -> float:
    """``x`` rounded up (one ulp)."""
    return math.nextafter(float(x), math.inf)


__all__ = ["as_csr", "absolute", "max_row_nnz", "norm1_upper", "norminf_upper", "abs_norm2_upper", "fro_upper",
           "fro_lower", "max_abs", "product_error", "sum_error_norms", "truncate", "symmetrize", "block_norms_sparse",
           "up"]
