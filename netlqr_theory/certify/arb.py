"""The tight path: Lyapunov residuals in python-flint ball arithmetic (``arb_mat``).

Binary64 numbers convert to ``arb`` exactly, and every ``arb`` operation returns
a ball that contains the exact result, so the residual ``Res = C - X~ + F X~ F^T``
(or its transposed form) is enclosed with a radius near ``2^-prec`` instead of
the worst-case ``gamma_n |F| |X~| |F|`` of the fast path.  The rest of the
argument (certificate ``Y``, monotone inverse operator) is the one of
:mod:`.lyapunov`.  Used where the fast path is too loose: closed loops with
``rho`` within rounding of 1, badly scaled or nonnormal data; it costs a few
``arb_mat`` products (about 20 ms each at ``n = 121``).

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.mateqn import solve_lyapunov
>>> F = np.array([[0.9, 0.5], [0.0, 0.8]])
>>> X = solve_lyapunov(F, np.eye(2))
>>> r = arb_residual_norm(F, X, np.eye(2), transpose_left=False)
>>> 0 <= r < 1e-13
True
"""
from __future__ import annotations

import math

import numpy as np

from .enclosure import add_up, mul_up, sqrt_up
from .fast import MidRad

#: Working precision (bits) of the residual computation.
ARB_PREC = 128
#: Largest dimension for which the arb path is attempted automatically.
ARB_MAX_N = 200


def _arb_mat(X: np.ndarray):
    import flint

    X = np.asarray(X, dtype=float)
    return flint.arb_mat([[flint.arb(float(v)) for v in row] for row in X])


def _upper_abs(x) -> float:
    """A binary64 upper bound of ``|x|`` for an ``arb`` ball."""
    u = float(x.abs_upper())
    return math.nextafter(u, math.inf)


def arb_residual_norm(F, X: np.ndarray, C, *, transpose_left: bool, prec: int = ARB_PREC) -> float:
    """A proven upper bound of ``||C - X + F X F^T||_2`` (or ``... F^T X F``) for exact binary64 data.

    ``F`` and ``C`` may be arrays or :class:`~.fast.MidRad` enclosures; the radius of an
    enclosure is added to the matching ``arb`` entry, so the bound holds for every
    matrix in it.  Uses ``||.||_2 <= ||.||_F``.
    """
    import flint

    def to_arb(Z):
        if isinstance(Z, MidRad):
            M = _arb_mat(Z.c)
            if not Z.is_exact:
                r = np.asarray(Z.r)
                for i in range(r.shape[0]):
                    for j in range(r.shape[1]):
                        if r[i, j]:
                            M[i, j] = M[i, j] + flint.arb(0, float(r[i, j]))
            return M
        return _arb_mat(Z)

    old = flint.ctx.prec
    flint.ctx.prec = prec
    try:
        Fa, Xa, Ca = to_arb(F), _arb_mat(X), to_arb(C)
        Ft = Fa.transpose()
        R = (Ca - Xa + Ft * Xa * Fa) if transpose_left else (Ca - Xa + Fa * Xa * Ft)
        n, m = R.nrows(), R.ncols()
        total = 0.0
        for i in range(n):
            for j in range(m):
                a = _upper_abs(R[i, j])
                total = add_up(total, mul_up(a, a))
    finally:
        flint.ctx.prec = old
    return sqrt_up(total)


__all__ = ["arb_residual_norm", "ARB_PREC", "ARB_MAX_N"]
