"""Sparse Stein (discrete Lyapunov) equations: truncated solves and certified a-posteriori bounds.

For ``F`` (``d x d``, sparse) with ``rho(F) < 1`` the Stein operator ``L(X) = X - F^T X F`` (or
``X - F X F^T``) has the inverse ``L^{-1}(Z) = sum_t (F^t)^T Z F^t``, so for any center ``X~``
and the exact residual ``Res = C - L(X~)``

    ||X - X~|| <= S ||Res||,    S = sum_t ||F^t||_2^2,          (2-norm and Frobenius norm)

because ``||(F^t)^T Z F^t|| <= ||F^t||_2^2 ||Z||`` in both norms.  ``S`` is bounded from ``k``
powers (derived here; ``docs/theory/sparse_certification.md``): with ``t = q k + s``,
``||F^t|| <= ||F^k||^q ||F^s||``, hence

    S <= (sum_{s<k} f_s^2) / (1 - f_k^2)     for any upper bounds f_s >= ||F^s||_2 with f_k < 1,

which also proves ``rho(F) <= f_k^(1/k) < 1``.  The powers are computed truncated,
``G_{s+1} = trunc(fl(G_s F~))``, and ``f_s = ||G_s||_abs + delta_s`` carries the truncation and
rounding errors: ``delta_{s+1} <= drop_{s+1} + round_{s+1} + ||G_s||_abs ||D|| + delta_s (||F~||_abs + ||D||)``
(``D`` the error of the floating ``F~``, ``||.||_abs = sqrt(||.||_1 ||.||_inf)``).

Examples
--------
>>> import numpy as np, scipy.sparse as sp
>>> F = sp.csr_array(np.array([[0.5, 0.1], [0.0, 0.4]]))
>>> b = stein_bound(F, 0.0)
>>> b.stable, b.S >= float(sum(np.linalg.norm(np.linalg.matrix_power(F.toarray(), t), 2) ** 2 for t in range(200)))
(True, True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import scipy.sparse as sp

from ..certify.enclosure import add_up, div_up, mul_up
from .matrices import abs_norm2_upper, fro_upper, max_abs, product_error, sum_error_norms, truncate, up

#: Stop the powers once ``f_k^2`` is at most this (then ``S <= 2 sum_{s<k} f_s^2``).
POWER_TARGET = 0.5


@dataclass(frozen=True)
class SteinBound:
    """A certified bound on the inverse Stein operator of one exact ``F``.

    Attributes
    ----------
    stable : bool or None
        ``rho(F) < 1`` proven (True) or not proven (None; never False: these bounds cannot prove instability).
    S : float
        Upper bound of ``sum_t ||F^t||_2^2`` (``inf`` when not proven).
    rho_upper : float
        Upper bound of ``rho(F)`` (``min_s f_s^(1/s)``; ``inf`` when nothing was proven).
    k : int
        The power that closed the bound (``f_k < 1``).
    norms : tuple of float
        ``f_0 = 1, f_1, ..., f_k``.
    power_nnz : int
        Most stored entries of one power ``G_s`` (the fill of the certificate).
    reason : str or None
    """

    stable: bool | None
    S: float
    rho_upper: float
    k: int
    norms: tuple[float, ...]
    power_nnz: int
    reason: str | None = None


def stein_bound(F: sp.csr_array, d_norm: float, *, threshold: float = 1e-16, max_power: int = 400,
                max_nnz: int | None = None, target: float = POWER_TARGET) -> SteinBound:
    """Bound ``sum_t ||F_exact^t||_2^2`` for every ``F_exact`` with ``||F_exact - F||_2 <= d_norm``.

    ``threshold``: entries of a power below ``threshold * max|G_s|`` are dropped (their norm is
    carried in ``delta_s``).  ``max_nnz``: give up (``stable=None``) once a power holds more entries.
    """
    fa = abs_norm2_upper(F)
    G = F
    norms = [1.0, add_up(fa, d_norm)]
    delta = d_norm
    ga = fa
    peak = F.nnz
    rho_up = norms[1]
    s = 1
    while not (norms[s] < 1.0 and mul_up(norms[s], norms[s]) <= target):
        if s >= max_power:
            return SteinBound(None, math.inf, rho_up if rho_up < 1 else math.inf, s, tuple(norms), peak,
                              f"||F^s||_2 bounds did not fall below {target ** 0.5:.3g} within {max_power} powers "
                              f"(last bound {norms[s]:.6g}): rho(A - B K) is too close to 1 for this certificate, or the powers "
                              f"were truncated too coarsely (threshold {threshold:.3g})")
        H = sp.csr_array(G @ F)
        e2, _ = product_error(G, F, x_abs2=ga, y_abs2=fa)
        H, drop2, _ = truncate(H, threshold * max_abs(H))
        delta = add_up(add_up(add_up(drop2, e2), mul_up(ga, d_norm)), mul_up(delta, add_up(fa, d_norm)))
        G = H
        ga = abs_norm2_upper(G)
        peak = max(peak, G.nnz)
        s += 1
        norms.append(add_up(ga, delta))
        if norms[s] < 1.0:
            rho_up = min(rho_up, up(up(math.exp(math.log(norms[s]) / s)) * (1 + 1e-14)))
        if max_nnz is not None and G.nnz > max_nnz:
            return SteinBound(None, math.inf, rho_up if rho_up < 1 else math.inf, s, tuple(norms), peak,
                              f"the power F^{s} holds {G.nnz} entries, more than the budget {max_nnz}: the closed "
                              f"loop decays too slowly for the sparse certificate")
    k = s
    partial = 0.0
    for f in norms[:k]:
        partial = add_up(partial, mul_up(f, f))
    fk2 = mul_up(norms[k], norms[k])
    S = div_up(partial, 1.0 - fk2 if fk2 < 1 else math.nan)
    S = up(S)          # 1 - fk2 is computed with one rounding
    return SteinBound(True, S, min(rho_up, 1.0), k, tuple(norms), peak)


@dataclass(frozen=True)
class SteinSolve:
    """A truncated floating solution of a Stein equation (not yet certified)."""

    X: sp.csr_array
    iterations: int
    converged: bool
    increment: float


def solve_stein(F: sp.csr_array, Ft: sp.csr_array, C: sp.csr_array, *, transpose_left: bool, threshold: float,
                X0: sp.csr_array | None = None, max_iter: int = 10_000, max_nnz: int | None = None) -> SteinSolve:
    """The truncated series ``X = X0 + sum_t (F^t)^T R0 F^t`` (``F^t R0 (F^t)^T``), ``R0 = C - L(X0)``.

    Each term ``T_{t+1} = F^T T_t F`` is truncated at ``threshold * max|X| / 10`` in absolute value, so
    the late (small) terms are cheap; the sum stops when a term falls below ``threshold * max|X|``, and
    the result is truncated at that level and made exactly symmetric.  ``X0`` (default 0) is a warm
    start, for example the previous iterate's solution.  ``Ft`` is ``F^T`` in CSR form.
    """
    from .matrices import symmetrize

    left, right = (Ft, F) if transpose_left else (F, Ft)
    if X0 is None:
        X = C
        T = C
    else:
        T = sp.csr_array(C + sp.csr_array(left @ sp.csr_array(X0 @ right)) - X0)
        T, _, _ = truncate(T, 0.1 * threshold * max(max_abs(X0), max_abs(C)), bounds=False)
        X = sp.csr_array(X0 + T)
    scale = max(max_abs(X), max_abs(C))
    inc = max_abs(T)
    it = 0
    converged = False
    while it < max_iter:
        if inc <= threshold * scale:
            converged = True
            break
        it += 1
        T = sp.csr_array(left @ sp.csr_array(T @ right))
        T, _, _ = truncate(T, 0.1 * threshold * scale, bounds=False)
        X = sp.csr_array(X + T)
        inc = max_abs(T)
        if it % 8 == 0:
            scale = max(scale, max_abs(X))
        if max_nnz is not None and X.nnz > max_nnz:
            break
    X, _, _ = truncate(symmetrize(X), threshold * max(scale, max_abs(X)), bounds=False)
    return SteinSolve(X, it, converged, inc)


@dataclass(frozen=True)
class SteinResidual:
    """The floating residual ``R~ = C~ + F~^T X~ F~ - X~`` of a center, with rigorous error bounds.

    Attributes
    ----------
    R : csr_array
        The floating residual.
    err2, errF : float
        Upper bounds of ``||Res - R~||_2`` and ``||Res - R~||_F``, ``Res`` the residual of the exact
        data ``C``, ``F`` (within the given distances of ``C~``, ``F~``) and the exact center ``X~``.
    norm2, normF : float
        Upper bounds of ``||Res||_2``, ``||Res||_F``.
    product : csr_array
        ``fl(X~ F~)`` (``fl(F~ X~)`` for the other side), reused by the gradient.
    """

    R: sp.csr_array
    err2: float
    errF: float
    norm2: float
    normF: float
    product: sp.csr_array


def stein_residual(F: sp.csr_array, Ft: sp.csr_array, C: sp.csr_array, X: sp.csr_array, *, transpose_left: bool,
                   f_err2: float, f_errF: float, c_err2: float, c_errF: float) -> SteinResidual:
    """Residual of ``X = C + F^T X F`` (``C + F X F^T``) at the center ``X`` with its error bounds.

    ``f_err2, f_errF``: bounds of ``||F_exact - F||_2`` and ``||F_exact - F||_F``; ``c_err2, c_errF``
    the same for ``C``.  Norm-wise rounding bounds (module :mod:`.matrices`):
    ``fl(L^T fl(X L))`` differs from ``L^T X L`` by at most
    ``gamma ||L||_abs ||fl(X L)||_abs + ||L||_abs gamma ||X||_abs ||L||_abs``; the inexact ``F`` adds
    ``||D|| (2 ||F~|| + ||D||) ||X||``; the two sums round each entry once.
    """
    if transpose_left:
        Y = sp.csr_array(X @ F)                  # X F
        T = sp.csr_array(Ft @ Y)                 # F^T X F
        e1 = product_error(X, F)
        e2 = product_error(Ft, Y)
    else:
        Y = sp.csr_array(F @ X)                  # F X
        T = sp.csr_array(Y @ Ft)                 # F X F^T
        e1 = product_error(F, X)
        e2 = product_error(Y, Ft)
    fa = abs_norm2_upper(F)
    xa = abs_norm2_upper(X)
    xf = fro_upper(X)
    D1 = sp.csr_array(T - X)
    R = sp.csr_array(D1 + C)
    s1 = sum_error_norms(D1)
    s2 = sum_error_norms(R)
    # rounding of the two products (e1 carried through the outer factor) and of the two sums
    err2 = add_up(add_up(e2[0], mul_up(fa, e1[0])), add_up(s1[0], s2[0]))
    errF = add_up(add_up(e2[1], mul_up(fa, e1[1])), add_up(s1[1], s2[1]))
    # the exact F and C
    fd2 = mul_up(f_err2, add_up(mul_up(2.0, fa), f_err2))
    err2 = add_up(add_up(err2, mul_up(fd2, xa)), c_err2)
    errF = add_up(add_up(errF, mul_up(mul_up(f_errF, add_up(mul_up(2.0, fa), f_err2)), xa)), c_errF)
    _ = xf
    norm2 = add_up(abs_norm2_upper(R), err2)
    normF = add_up(fro_upper(R), errF)
    return SteinResidual(R, err2, errF, norm2, normF, Y)


__all__ = ["SteinBound", "stein_bound", "SteinSolve", "solve_stein", "SteinResidual", "stein_residual",
           "POWER_TARGET"]
