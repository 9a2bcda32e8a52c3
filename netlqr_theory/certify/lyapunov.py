"""Enclosures of solutions of discrete Lyapunov equations.

For ``X = C + F X F^T`` write ``L(Z) = Z - F Z F^T`` (``L(Z) = Z - F^T Z F`` for the
transposed equation).  Given a floating center ``X~`` (exactly symmetric),

1. the residual ``Res = C - L(X~)`` is enclosed rigorously (:mod:`.fast`), giving
   ``||Res||_2 <= r``;
2. a certificate ``Y`` with ``L(Y) >= c I`` (``c > 0`` proven) and ``Y > 0``
   (proven) shows ``rho(F) < 1`` and ``L^{-1}(I) <= Y / c``.  When ``C >= c0 I``
   is proven, the center itself serves: ``L(X~) = C - Res >= (c0 - r) I``; otherwise
   ``Y`` solves ``Y - F Y F^T = I`` in floating point;
3. ``L^{-1}`` is monotone (``L^{-1}(Z) = sum_k F^k Z F^{kT}``), so
   ``||X - X~||_2 = ||L^{-1}(Res)||_2 <= r ||L^{-1}(I)||_2 <= r lambda_max(Y) / c``
   (for a nonsymmetric ``Res`` by Cauchy-Schwarz on ``sum_k u^T F^k Res F^{kT} v``;
   derived here).

Examples
--------
>>> import numpy as np
>>> F = np.array([[0.5, 0.2], [0.0, -0.3]])
>>> enc = lyapunov_enclosure(F, np.eye(2))
>>> X = enc.center
>>> enc.certified and enc.radius < 1e-13
True
>>> bool(np.linalg.norm(np.eye(2) + F @ X @ F.T - X) < 1e-14)
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import mateqn
from ..display import summary_repr
from ..errors import InputError
from .arb import arb_residual_norm
from .enclosure import Enclosure, add_down, add_up, div_up, mul_up
from .fast import Ball, MidRad, U, as_ball, ball_product, gamma, inflate, sum_upper
from .primitives import (as_square, as_symmetric_midrad, lyapunov_operator, max_eigenvalue_upper, min_eig_enclosure,
                         solve_identity_lyapunov, spectral_norm_enclosure, stability_from_certificate)

_INF = math.inf


@dataclass(frozen=True, eq=False)
class MatrixEnclosure:
    """A proven spectral-norm ball ``{X : ||X - center||_2 <= radius}`` around an exact matrix.

    Attributes
    ----------
    center : ndarray
        The floating-point approximation.
    radius : float
        ``||X - center||_2 <= radius`` is proven (``inf`` when not certified).
    certified : bool
    reason : str or None
        Why certification failed.
    method : str
    """

    __repr__ = summary_repr

    center: np.ndarray
    radius: float
    certified: bool
    reason: str | None = None
    method: str = ""

    def entry(self, i: int, j: int) -> Enclosure:
        """Enclosure of the exact entry ``X[i, j]`` (``|X_ij - c_ij| <= ||X - c||_2``)."""
        c = float(self.center[i, j])
        if not self.certified:
            return Enclosure.undecided(c, self.reason or "not certified", method=self.method)
        return Enclosure.from_midrad(c, self.radius, method=self.method)

    def contains(self, X: np.ndarray, *, slack: float = 0.0) -> bool:
        """Floating-point check ``||X - center||_2 <= radius (1 + slack)`` (for tests against references)."""
        if not self.certified:
            return True
        return float(np.linalg.norm(np.asarray(X, float) - self.center, 2)) <= self.radius * (1 + slack)

    def norm_enclosure(self) -> Enclosure:
        """Enclosure of ``||X||_2``."""
        e = spectral_norm_enclosure(MidRad.exact(self.center))
        if not self.certified:
            return Enclosure.undecided(e.estimate, self.reason or "not certified", method=self.method)
        return Enclosure.from_bounds(max(add_down(e.lo, -self.radius), 0.0), add_up(e.hi, self.radius),
                                     estimate=e.estimate, method=self.method)

    @classmethod
    def undecided(cls, center: np.ndarray, reason: str, method: str = "") -> "MatrixEnclosure":
        return cls(center, _INF, False, reason, method)


@dataclass(frozen=True, eq=False)
class LyapunovCertificate:
    """Internal result of :func:`enclose_lyapunov`: the enclosure plus what was proven on the way."""

    __repr__ = summary_repr

    enclosure: MatrixEnclosure
    stable: bool | None
    rho_upper: float | None
    residual: Ball | None        # enclosure of C - L(X~)
    product: Ball | None         # enclosure of X~ F (transpose_left) or F X~
    inverse_bound: float | None  # proven upper bound of ||L^{-1}(I)||_2
    reason: str | None
    center_ball: Ball | None = None   # Ball.exact(center), with its cached norms


def _ball_residual(Fb: Ball, Cb: Ball, Xb: Ball, *, transpose_left: bool,
                   c_diag: np.ndarray | None = None, given=None) -> tuple[Ball, Ball]:
    """Norm-wise enclosures of ``Res = C - L(X~)`` (its symmetric part, exactly symmetric center) and of ``X~ F``
    (``F X~``), for a symmetric center ``Xb``.

    Fused form of ``(Cb - (Xb - F^T Xb F)).symmetric_part()``: with ``T = fl(F^T (X~ F))`` (a fresh
    array, updated in place), ``R = fl(fl(T - X~) + C)`` and ``S = fl(fl(R + R^T) / 2)``, every
    rounding of a sum is at most ``u |fl(a +- b)| <= u (|a| + |b|)`` entrywise, so in norm at
    most ``u (|||a||| + |||b|||)``; with ``c_diag`` (``C`` exactly the diagonal matrix of
    ``c_diag``) only the diagonal is touched, the off-diagonal sums ``r + 0`` are exact and the
    rounding of the diagonal is a diagonal matrix of norm ``<= u max_i |fl(R_ii)|``.

    ``given = (first, second)``: the two floating products already computed (``fl(X~ F)``
    and ``fl(F^T fl(X~ F))``, or ``fl(F X~)`` and ``fl(fl(F X~) F^T)``), of exactly these
    centers; ``first`` may be None (only its norm bounds enter).  ``second`` is overwritten.
    """
    if given is not None:
        first, second = given
        if transpose_left:
            prod = ball_product(Xb, Fb, first)
            T = ball_product(Fb.T, prod, second)
        else:
            prod = ball_product(Fb, Xb, first)
            T = ball_product(prod, Fb.T, second)
    elif transpose_left:
        prod = Xb @ Fb             # X F
        T = Fb.T @ prod            # F^T X F
    else:
        prod = Fb @ Xb             # F X
        T = prod @ Fb.T            # F X F^T
    nX, nT = Xb.absbound(), T.absbound()
    R = T.c                        # a fresh product: ours to overwrite
    np.subtract(R, Xb.c, out=R)
    rad = T.rad + U * (nX + nT)
    nR = (nX + nT) * (1.0 + U)
    if c_diag is not None:
        idx = np.diag_indices(R.shape[0])
        d = R[idx] + c_diag
        R[idx] = d
        dmax = float(np.abs(d).max()) if d.size else 0.0
        rad = rad + U * dmax
        nR2 = (nR + float(np.abs(c_diag).max() if c_diag.size else 0.0)) * (1.0 + U)
    else:
        nC = Cb.absbound()
        np.add(R, Cb.c, out=R)
        rad = rad + U * (nR + nC)
        nR2 = (nR + nC) * (1.0 + U)
    S = R + R.T                    # exactly symmetric: fl(a + b) = fl(b + a)
    S *= 0.5
    rad = Cb.rad + rad + U * nR2
    # about 20 roundings of nonnegative numbers above (the absbounds included), plus the
    # underflow of the halving (at most eta / 2 per entry), covered by inflate's realmin term
    res = Ball(S, inflate(rad, 24), sym=True)
    res._absbound = inflate(nR2, 2)
    return res, prod


@dataclass(frozen=True, eq=False)
class Known:
    """What the caller of :func:`enclose_lyapunov` has already proven or computed.

    Attributes
    ----------
    c_lower : float, optional
        A proven lower bound of ``lambda_min(C)``; when it exceeds the residual bound, the center is
        its own certificate (no extra solve).
    stable : bool
        ``rho(F) < 1`` already proven (then ``Y > 0`` need not be shown).
    c_diag : ndarray, optional
        (Norm-wise path) the diagonal of ``C`` when ``C``'s center is exactly that diagonal matrix: the
        residual then adds it to the diagonal only.
    products : (ndarray or None, ndarray), optional
        (Norm-wise path) the floating products of the residual, already computed from exactly the
        center and ``F.c`` (see :func:`_ball_residual`); used only when the center is exactly symmetric
        (so that it is the center certified).  The second array is overwritten.
    """

    c_lower: float | None = None
    stable: bool = False
    c_diag: np.ndarray | None = None
    products: Any = None


def enclose_lyapunov(F, C, center: np.ndarray, *, transpose_left: bool, known: Known = Known(), tight: bool = False,
                     arb: bool = False) -> LyapunovCertificate:
    """Certify a floating center of ``X = C + F X F^T`` (``X = C + F^T X F`` if ``transpose_left``).

    Parameters
    ----------
    F, C : Ball, MidRad or array
        Enclosures of the exact data.
    center : ndarray
        Floating solution (symmetrized here if needed).
    known : Known
        What is already proven (a lower bound of ``lambda_min(C)``, ``rho(F) < 1``) or computed (the
        diagonal of ``C``, the residual's floating products).
    tight : bool
        Bound ``lambda_max(Y)`` by eigenvalues (``O(n^3)``) rather than by norms.
    arb : bool
        Also bound the residual in ball arithmetic (:mod:`.arb`) and keep the smaller bound.
    """
    Fb, Cb, method = _operands(F, C)
    X = np.asarray(center, dtype=float)
    Xb = Ball(X, 0.0)                  # one ball: its | |-norm is computed once and reused
    # one sequential pass first (the | |-norm bound: finite exactly when every entry is), then the
    # symmetry test on data now in cache
    if not math.isfinite(Xb.absnorm()):
        return LyapunovCertificate(MatrixEnclosure.undecided(X, "non-finite floating solution", method),
                                   None, None, None, None, None, "non-finite floating solution")
    products = known.products
    if np.array_equal(X, X.T):
        Xb.sym = True
    else:
        X = 0.5 * (X + X.T)            # exactly symmetric
        products = None                # they were computed from the unsymmetrized center
        Xb = Ball(X, 0.0, sym=True)
    if isinstance(Fb, MidRad):
        LX, prod = lyapunov_operator(Fb, X, transpose_left=transpose_left)
        Res = (Cb - LX).symmetric_part()
    else:
        Res, prod = _ball_residual(Fb, Cb, Xb, transpose_left=transpose_left, c_diag=known.c_diag, given=products)
    r = Res.norm2_upper()
    if arb:
        r_arb = arb_residual_norm(_as_midrad(F, Fb), X, _as_midrad(C, Cb, norm=True), transpose_left=transpose_left)
        if r_arb < r:
            r = r_arb
            method += "+arb-residual"
    return _certified_radius(Fb, Xb, r, (Res, prod), known, transpose_left=transpose_left, tight=tight,
                             method=method)


def _operands(F: Any, C: Any) -> tuple[Any, Any, str]:
    """``F`` and ``C`` in one arithmetic: entrywise (``MidRad``) when ``F`` is, else norm-wise balls."""
    if not isinstance(F, MidRad):
        return as_ball(F), as_ball(C), "fast-residual"
    if isinstance(C, MidRad):
        Cb = C
    elif isinstance(C, Ball):
        Cb = MidRad(C.c, np.full(C.c.shape, C.rad)) if C.rad else MidRad.exact(C.c)
    else:
        Cb = MidRad.exact(np.asarray(C, float))
    return F, Cb, "fast-residual (entrywise)"     # entrywise bounds throughout (tighter, one more product each)


def _as_midrad(given: Any, operand: Any, *, norm: bool = False) -> MidRad:
    """The entrywise enclosure the ball-arithmetic residual takes: ``given`` when it is one, else from the
    operand's center and radius (``norm``: the spectral-norm radius of a ball as an entrywise one)."""
    if isinstance(given, MidRad):
        return given
    if norm:
        return MidRad.exact(np.asarray(operand.c)) if operand.is_exact else MidRad(
            operand.c, np.full(operand.c.shape, operand.radius_norm2_upper()))
    return MidRad(operand.c, np.full(operand.c.shape, operand.rad)) if operand.rad else MidRad.exact(operand.c)


def _certified_radius(Fb: Any, Xb: Ball, r: float, residual: tuple, known: Known, *, transpose_left: bool,
                      tight: bool, method: str) -> LyapunovCertificate:
    """From the residual bound ``r`` to ``||X - X~||_2 <= r ||L^{-1}(I)||_2`` for the center ``X~ = Xb.c``:
    the certificate ``Y`` (the center itself when ``lambda_min(C)`` exceeds ``r``, else the solution of
    ``L(Y) = I``), stability, the radius."""
    Res, prod = residual
    X = Xb.c
    stable: bool | None = True if known.stable else None
    rho_up = None
    cY = -_INF
    if known.c_lower is not None and known.c_lower > r:
        Y, cY = X, add_down(known.c_lower, -r)
    else:
        Y = solve_identity_lyapunov(Fb.c, transpose_left=transpose_left)
        if Y is not None:
            LY, _ = lyapunov_operator(Fb, Y, transpose_left=transpose_left)
            e = min_eig_enclosure(LY.symmetric_part())
            cY = e.lo if e.certified else -_INF
            method += "+identity-certificate"
    if Y is None:
        reason = "the floating Lyapunov certificate could not be computed"
        return LyapunovCertificate(MatrixEnclosure.undecided(X, reason, method), None, None, Res, prod, None, reason)
    if not known.stable:
        stable, rho_up, _, reason = stability_from_certificate(Xb if Y is X else Y, cY, tight=tight)
        if stable is not True:
            reason = reason or "the closed loop is proven unstable: no Lyapunov solution exists as a limit"
            if stable is False:
                reason = "rho(F) > 1 is proven (the Lyapunov 'solution' is indefinite): refused"
            return LyapunovCertificate(MatrixEnclosure.undecided(X, reason, method), stable, None, Res, prod, None,
                                       reason)
    elif not cY > 0:
        reason = "the Lyapunov certificate L(Y) is not proven positive definite (residual too large?)"
        return LyapunovCertificate(MatrixEnclosure.undecided(X, reason, method), stable, None, Res, prod, None,
                                   reason)
    ymax = max_eigenvalue_upper(Xb if Y is X else Ball.exact(Y), tight=tight)
    inv = div_up(ymax, cY)
    radius = mul_up(r, inv)
    enc = MatrixEnclosure(X, radius, True, None, method)
    return LyapunovCertificate(enc, stable, rho_up, Res, prod, inv, None, Xb)


def lyapunov_enclosure(F, C, *, transpose_left: bool = False, tight: bool = False) -> MatrixEnclosure:
    """Enclosure of the solution of ``X = C + F X F^T`` (or ``X = C + F^T X F``) for the exact ``F``, ``C``.

    The floating center comes from :func:`netlqr_theory.mateqn.solve_lyapunov`;
    the radius bounds ``||X - center||_2`` rigorously (module docstring).  Not
    certified (``radius = inf``, ``reason`` set) when ``rho(F) < 1`` cannot be
    proven, including when ``F`` is proven unstable: the floating "solution"
    scipy returns in that case is refused.

    Parameters
    ----------
    F : (n, n) array_like
    C : (n, n) array_like
        Symmetric (the symmetric part is used when ``C`` is symmetric within 1e-10).
    transpose_left : bool
        Solve ``X = C + F^T X F`` instead (the ``P_K`` convention).

    Raises
    ------
    InputError
        Non-square, non-finite, mismatched or non-symmetric input.

    Examples
    --------
    >>> import numpy as np
    >>> enc = lyapunov_enclosure(np.array([[1.2]]), np.array([[1.0]]))   # unstable: x = 1/(1 - 1.44) < 0
    >>> enc.certified, "refused" in enc.reason
    (False, True)
    """
    Fa = as_square(F, "F")
    Cm = as_symmetric_midrad(C, "C")
    if Cm.c.shape != Fa.shape:
        raise InputError(f"C must have the shape of F {Fa.shape}, got {Cm.c.shape}", culprit="C")
    try:
        X = mateqn.solve_lyapunov(Fa, Cm.c, transpose_left=transpose_left)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return MatrixEnclosure.undecided(np.full(Fa.shape, np.nan), f"floating Lyapunov solver failed: {exc}")
    ce = min_eig_enclosure(Cm)
    c_lower = ce.lo if ce.certified and ce.lo > 0 else None
    return enclose_lyapunov(MidRad.exact(Fa), Cm, X, transpose_left=transpose_left, known=Known(c_lower=c_lower),
                            tight=tight).enclosure


def trace_product_enclosure(X: MatrixEnclosure, W: np.ndarray, *, w_nuclear_upper: float,
                            method: str = "", w_diag: np.ndarray | None = None) -> Enclosure:
    """Enclosure of ``tr(X W^T) = sum_ij X_ij W_ij`` given ``||X - c||_2 <= radius`` and ``||W||_* <= w_nuclear_upper``.

    ``|tr((X - c) W^T)| <= ||X - c||_2 ||W||_*``; the floating sum of ``c * W``
    has error at most ``gamma_{n^2} sum |c| |W|``.  With ``w_diag`` (``W`` exactly the
    diagonal matrix of ``w_diag``) the sum has ``n`` terms, ``sum_i c_ii w_i``, and error
    at most ``gamma_{n+1} sum_i |c_ii| |w_i|``.
    """
    c = X.center
    if w_diag is not None:
        cd = np.diag(c)
        s = float(np.dot(cd, w_diag))
        err = float(inflate(mul_up(sum_upper(np.abs(cd) * np.abs(w_diag)), _gamma(cd.size + 1)), 1))
    else:
        s = float(np.sum(c * W))
        err = float(inflate(mul_up(sum_upper(np.abs(c) * np.abs(W)), _gamma(c.size + 1)), 1))
    if not X.certified:
        return Enclosure.undecided(s, X.reason or "not certified", method=method)
    rad = add_up(err, mul_up(X.radius, w_nuclear_upper))
    return Enclosure.from_midrad(s, rad, method=method)


def _gamma(k: int) -> float:
    return gamma(k)


__all__ = ["MatrixEnclosure", "lyapunov_enclosure", "enclose_lyapunov", "Known", "LyapunovCertificate",
           "trace_product_enclosure"]
