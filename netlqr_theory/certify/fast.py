"""Rigorous floating-point error bounds (the fast path).

Matrices are carried in midpoint-radius form (Rump, "Fast and parallel interval
arithmetic", BIT 1999): a :class:`MidRad` ``(c, r)`` stands for every real matrix
``X`` with ``|X - c| <= r`` entrywise, ``c`` and ``r >= 0`` binary64 arrays.
Products, sums and transposes return a ``MidRad`` that provably contains every
exact result, using only round-to-nearest BLAS calls and the standard
worst-case bounds::

    |fl(A B) - A B| <= gamma_k |A| |B| + k eta,      gamma_k = k u / (1 - k u),

    |fl(a +- b) - (a +- b)| <= u |fl(a +- b)|,

with ``u = 2^-53`` and ``eta = 2^-1074`` the smallest subnormal (Higham,
"Accuracy and Stability of Numerical Algorithms", 2nd ed., Section 3.5;
Rump, "Verification methods", Acta Numerica 2010, Section 2 and 10).

Every bound is itself computed in round-to-nearest and then *inflated*
(:func:`inflate`): a nonnegative quantity computed with ``m`` roundings of
``+`` and ``*`` on nonnegative operands underestimates the exact one by at
most a factor ``(1 - u)^m`` and ``m eta`` of underflow, so

    exact <= computed (1 + gamma_m) + m eta (1 + gamma_m),

and ``inflate(W, m)`` returns a binary64 number at least that large.

Assumptions (stated in ``docs/theory/certification.md``): IEEE 754 binary64,
round-to-nearest (the default; nothing here changes the rounding mode),
gradual underflow, and matrix products computed by some ordering of ordinary
inner products (fused multiply-add allowed, no Strassen-type fast algorithms;
OpenBLAS, MKL and reference BLAS satisfy this).  Overflow produces ``inf``,
which makes a bound useless but never wrong.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg.lapack as lapack

from ..display import summary_repr
from ..errors import NotCertifiedError

#: Unit roundoff of binary64, round to nearest.
U = 2.0 ** -53
#: Smallest positive subnormal.
ETA = 2.0 ** -1074
#: Smallest positive normal.
REALMIN = 2.0 ** -1022


@lru_cache(maxsize=4096)
def gamma(k: int) -> float:
    """An upper bound of ``gamma_k = k u / (1 - k u)`` (requires ``k u < 1/2``).

    >>> 100 * U <= gamma(100) <= 1.0000001 * 100 * U / (1 - 100 * U)
    True
    """
    ku = k * U  # exact for k < 2^53
    if not ku < 0.5:
        raise NotCertifiedError(f"gamma_{k} is not defined in binary64 (k u >= 1/2)",
                                reason="rounding-error constant undefined")
    return float(np.nextafter(np.nextafter(ku / np.nextafter(1.0 - ku, 0.0), np.inf), np.inf))


def inflate(W, m: int):
    """An upper bound of the exact value of a nonnegative quantity ``W`` computed with ``m`` roundings.

    Works elementwise on arrays.  The result is
    ``nextafter(W (1 + 2 gamma_{m+2}) + 2 (m + 1) realmin, +inf)``; see the module
    docstring for why this covers rounding and underflow.
    """
    c1, c2 = _inflation_constants(m)
    if isinstance(W, float):
        return math.nextafter(W * c1 + c2, math.inf)
    return np.nextafter(np.asarray(W, dtype=float) * c1 + c2, np.inf)


@lru_cache(maxsize=4096)
def _inflation_constants(m: int) -> tuple[float, float]:
    return 1.0 + 2.0 * gamma(m + 2), 2.0 * (m + 1) * REALMIN


def deflate(W, m: int):
    """A lower bound (clamped at 0) of the exact value of a nonnegative ``W`` computed with ``m`` roundings."""
    c1 = 1.0 - 2.0 * gamma(m + 2)
    c2 = 2.0 * (m + 1) * REALMIN
    return np.maximum(np.nextafter(np.asarray(W, dtype=float) * c1 - c2, -np.inf), 0.0)


def sum_upper(W: np.ndarray) -> float:
    """An upper bound of the exact sum of the nonnegative entries of ``W``."""
    W = np.asarray(W, dtype=float)
    return float(inflate(float(W.sum()), max(W.size, 1)))


def nonneg_norm2_upper(N: np.ndarray) -> float:
    """An upper bound of ``||N||_2`` for a nonnegative matrix ``N`` (hence of ``||X||_2`` for any ``|X| <= N``).

    Uses ``||N||_2 <= sqrt(||N||_1 ||N||_inf)`` (and ``||N||_F`` for vectors).

    >>> N = np.abs(np.random.default_rng(0).normal(size=(5, 5)))
    >>> bool(nonneg_norm2_upper(N) >= np.linalg.norm(N, 2))
    True
    """
    N = np.asarray(N, dtype=float)
    if N.size == 0:
        return 0.0
    if N.ndim == 1:
        N = N[:, None]
    m, n = N.shape
    if m == 1 or n == 1:
        v = N.ravel()
        return inflate(math.sqrt(inflate(float(np.dot(v, v)), v.size + 1)), 1)
    n1 = inflate(float(N.sum(axis=0).max()), m)
    ninf = inflate(float(N.sum(axis=1).max()), n)
    return inflate(math.sqrt(inflate(n1 * ninf, 1)), 1)


def nonneg_norm2_lower_vec(c: np.ndarray, r: np.ndarray) -> float:
    """A lower bound of ``||x||_2`` over every vector with ``|x - c| <= r``."""
    low = np.maximum(np.nextafter(np.abs(c) - r, -np.inf), 0.0)
    s = float(deflate(float(np.sum(low * low)), low.size + 1))
    return max(float(np.nextafter(math.sqrt(s), -np.inf)), 0.0) if s > 0 else 0.0


@dataclass(frozen=True, eq=False)
class MidRad:
    """A matrix enclosure ``{X : |X - c| <= r}`` (entrywise), ``r >= 0``.

    ``r`` may be the scalar ``0.0`` for an exactly known matrix.

    >>> import numpy as np
    >>> A = MidRad.exact(np.array([[0.1, 0.2], [0.3, 0.4]]))
    >>> P = A @ A
    >>> from fractions import Fraction as Fr
    >>> a = [[Fr(0.1), Fr(0.2)], [Fr(0.3), Fr(0.4)]]
    >>> exact00 = a[0][0] * a[0][0] + a[0][1] * a[1][0]
    >>> bool(abs(exact00 - Fr(P.c[0, 0])) <= Fr(P.r[0, 0]))
    True
    """

    __repr__ = summary_repr

    c: np.ndarray
    r: np.ndarray | float = 0.0
    __array_ufunc__ = None   # make ``ndarray @ MidRad`` defer to MidRad

    @classmethod
    def exact(cls, X: np.ndarray) -> "MidRad":
        return cls(np.asarray(X, dtype=float), 0.0)

    @property
    def is_exact(self) -> bool:
        return np.isscalar(self.r) and self.r == 0.0

    @property
    def shape(self) -> tuple[int, ...]:
        return self.c.shape

    @property
    def T(self) -> "MidRad":
        return MidRad(self.c.T, self.r if self.is_exact else self.r.T)

    def magnitude(self) -> np.ndarray:
        """An entrywise upper bound of ``|X|`` over the enclosure."""
        return np.abs(self.c) if self.is_exact else inflate(np.abs(self.c) + self.r, 1)

    def radius_array(self) -> np.ndarray:
        return np.zeros_like(self.c) if self.is_exact else np.asarray(self.r)

    def __matmul__(self, other):
        if isinstance(other, Ball):
            return ball_matmul(as_ball(self), other)
        if not isinstance(other, MidRad):
            other = MidRad.exact(other)
        return midrad_matmul(self, other)

    def __rmatmul__(self, other):
        return MidRad.exact(other) @ self

    def __add__(self, other):
        if isinstance(other, Ball):
            return as_ball(self) + other
        return _addsub(self, other, 1.0)

    def __sub__(self, other):
        if isinstance(other, Ball):
            return as_ball(self) - other
        return _addsub(self, other, -1.0)

    def __neg__(self) -> "MidRad":
        return MidRad(-self.c, self.r)

    def scale(self, s: float) -> "MidRad":
        """Enclosure of ``s X`` for a binary64 ``s``."""
        c = s * self.c
        r = U * np.abs(c) + (0.0 if self.is_exact else abs(s) * self.r)
        return MidRad(c, inflate(r, 2))

    def norm2_upper(self) -> float:
        """An upper bound of ``||X||_2`` over the enclosure."""
        return nonneg_norm2_upper(self.magnitude())

    def radius_norm2_upper(self) -> float:
        """An upper bound of ``||X - c||_2`` over the enclosure."""
        return 0.0 if self.is_exact else nonneg_norm2_upper(self.r)

    def symmetric_part(self) -> "MidRad":
        """The enclosure of ``(X + X^T)/2`` (exact when ``c`` is symmetric and ``r`` too)."""
        if np.array_equal(self.c, self.c.T):
            r = self.r if self.is_exact else inflate(0.5 * (self.r + self.r.T), 2)
            return MidRad(self.c, r)
        c = 0.5 * (self.c + self.c.T)  # fl(a + b) = fl(b + a): c is exactly symmetric
        extra = U * np.abs(c)          # the rounding of a + b; halving is exact barring underflow
        r = inflate(extra + (0.0 if self.is_exact else 0.5 * (self.r + self.r.T)), 3)
        return MidRad(c, r)


def abs_norm2_upper(c: np.ndarray, *, symmetric: bool = False) -> float:
    """An upper bound of ``|| |c| ||_2`` (hence of ``||c||_2``), in ``O(mn)``.

    ``symmetric=True`` promises that ``c`` is exactly symmetric: then ``|c|`` is a symmetric
    nonnegative matrix, ``|| |c| ||_2 = rho(|c|) <= || |c| ||_inf`` (the same number as
    ``sqrt(||c||_1 ||c||_inf)``, with one reduction instead of two).

    >>> S = np.array([[1.0, -2.0], [-2.0, 3.0]])
    >>> bool(abs_norm2_upper(S, symmetric=True) >= np.linalg.norm(np.abs(S), 2))
    True
    """
    if symmetric and c.ndim == 2 and c.shape[0] == c.shape[1] and c.shape[0] > 1:
        return float(inflate(float(np.abs(c).sum(axis=1).max()), c.shape[1]))
    return nonneg_norm2_upper(np.abs(c))


class Ball:
    """A matrix enclosure in spectral-norm form: ``{X : ||X - c||_2 <= rad}``.

    Cheaper than :class:`MidRad`: a product costs one floating product, the
    rounding error being bounded by norms, ``||fl(AB) - AB||_2 <= gamma_k || |A| ||_2
    || |B| ||_2`` (+ underflow), with ``|| |A| ||_2 <= sqrt(||A||_1 ||A||_inf)``.

    >>> import numpy as np
    >>> A = Ball.exact(np.array([[0.1, 0.2], [0.3, 0.4]]))
    >>> P = A @ A
    >>> bool(np.linalg.norm(P.c - np.array([[0.07, 0.1], [0.15, 0.22]]), 2) <= P.rad + 1e-16)
    True
    """

    __slots__ = ("c", "rad", "_absnorm", "_absbound", "sym", "_shape")
    __array_ufunc__ = None   # make ``ndarray @ Ball`` defer to Ball.__rmatmul__

    def __init__(self, c: np.ndarray, rad: float = 0.0, *, sym: bool = False) -> None:
        self.c = c if type(c) is np.ndarray and c.dtype == np.float64 else np.asarray(c, dtype=float)
        self.rad = float(rad)
        self._absnorm: float | None = None
        self._absbound: float | None = None     # a propagated (cheaper, looser) bound of || |c| ||_2
        #: the center is exactly symmetric (set only where that holds by construction or was checked)
        self.sym = sym
        self._shape = None

    @classmethod
    def exact(cls, X: np.ndarray) -> "Ball":
        return cls(np.asarray(X, dtype=float), 0.0)

    @property
    def is_exact(self) -> bool:
        return self.rad == 0.0

    @property
    def shape(self) -> tuple[int, ...]:
        return self.c.shape if self.c is not None else self._shape

    @property
    def T(self) -> "Ball":
        if self.sym:
            return self
        if self._absnorm is None:
            self.absnorm()                   # computed once, shared by the transpose
        b = Ball(self.c.T, self.rad)
        b._absnorm = self._absnorm
        b._absbound = self._absbound
        return b

    def absnorm(self) -> float:
        """An upper bound of ``|| |c| ||_2``."""
        if self._absnorm is None:
            self._absnorm = abs_norm2_upper(self.c, symmetric=self.sym)
        return self._absnorm

    def absbound(self) -> float:
        """An upper bound of ``|| |c| ||_2``, propagated through products and sums when available.

        Used only inside rounding-error terms (multiplied by ``u`` or ``gamma_k``), where a
        looser bound costs nothing; :meth:`absnorm` computes the bound from ``c``.
        """
        if self._absnorm is not None:
            return self._absnorm
        if self._absbound is not None:
            return self._absbound
        return self.absnorm()

    def norm2_upper(self) -> float:
        """An upper bound of ``||X||_2`` over the ball."""
        return float(inflate(self.absnorm() + self.rad, 1))

    def radius_norm2_upper(self) -> float:
        return self.rad

    def __matmul__(self, other) -> "Ball":
        return ball_matmul(self, as_ball(other))

    def __rmatmul__(self, other) -> "Ball":
        return ball_matmul(as_ball(other), self)

    def __add__(self, other) -> "Ball":
        return _ball_addsub(self, as_ball(other), 1.0)

    def __radd__(self, other) -> "Ball":
        return _ball_addsub(as_ball(other), self, 1.0)

    def __sub__(self, other) -> "Ball":
        return _ball_addsub(self, as_ball(other), -1.0)

    def __rsub__(self, other) -> "Ball":
        return _ball_addsub(as_ball(other), self, -1.0)

    def __neg__(self) -> "Ball":
        b = Ball(-self.c, self.rad, sym=self.sym)
        b._absnorm, b._absbound = self._absnorm, self._absbound     # |-c| = |c|
        return b

    def scale(self, s: float) -> "Ball":
        """Enclosure of ``s X`` for a binary64 ``s``."""
        c = s * self.c
        nb = abs(s) * self.absbound() * (1.0 + U)
        rad = abs(s) * self.rad + U * nb
        out = Ball(c, inflate(rad, 4), sym=self.sym)
        out._absbound = inflate(nb, 3)
        return out

    def symmetric_part(self) -> "Ball":
        """Enclosure of ``(X + X^T)/2`` (whose distance to the symmetric center is at most ``rad`` plus rounding).

        A center that is already exactly symmetric is kept with the same radius
        (``||(X + X^T)/2 - c||_2 <= ||X - c||_2`` for a symmetric ``c``); no rounding.
        """
        if self.sym:
            return self
        if np.array_equal(self.c, self.c.T):
            b = Ball(self.c, self.rad, sym=True)
            b._absnorm, b._absbound = self._absnorm, self._absbound
            return b
        c = self.c + self.c.T               # exactly symmetric: fl(a + b) = fl(b + a)
        c *= 0.5
        # |fl((a + b)/2) - (a + b)/2| <= u |(a + b)/2| entrywise, and || |(c + c^T)/2| || <= || |c| ||
        nb = self.absbound()
        b = Ball(c, inflate(self.rad + U * nb, 2), sym=True)
        b._absbound = inflate(nb, 2)
        return b


def as_ball(x) -> Ball:
    """Convert a :class:`MidRad` or an exact array to a :class:`Ball`."""
    if isinstance(x, Ball):
        return x
    if isinstance(x, MidRad):
        return Ball(x.c, x.radius_norm2_upper())
    return Ball.exact(np.asarray(x, dtype=float))


def ball_matmul(a: Ball, b: Ball) -> Ball:
    """Enclosure of ``{X Y : X in a, Y in b}``: one floating product plus ``O(n^2)`` norm bounds.

    ``||XY - fl(c_a c_b)|| <= gamma_k |||c_a||| |||c_b||| + |||c_a||| r_b + r_a |||c_b||| + r_a r_b + underflow``.
    """
    return ball_product(a, b, a.c @ b.c)


def ball_product(a: Ball, b: Ball, c: np.ndarray | None) -> Ball:
    """The enclosure of :func:`ball_matmul` for a center ``c`` already computed as ``fl(a.c @ b.c)``.

    ``c`` must be the result of one floating matrix product of exactly these operands
    (any order of the inner products, as for :func:`ball_matmul`); it is not recomputed.
    ``c = None`` gives a *ghost* ball (radius and ``| |``-norm bound only, no center), usable
    only as an operand of a further :func:`ball_product` whose center is given.
    """
    k = a.shape[-1]
    na, nb = a.absbound(), b.absbound()
    g = gamma(k)
    rad = g * na * nb + na * b.rad + a.rad * nb + a.rad * b.rad
    shape = a.shape[:-1] + b.shape[1:]          # of the product (vectors included)
    m = max(shape) if shape else 1
    rad = inflate(rad + (k + 1) * m * REALMIN, 8)
    if c is None:
        out = Ball.__new__(Ball)
        out.c, out.rad, out._absnorm, out.sym, out._shape = None, float(rad), None, False, shape
    else:
        out = Ball(c, rad)
    # |fl(c_a c_b)| <= (1 + gamma_k) |c_a| |c_b| + k eta
    out._absbound = inflate(na * nb * (1.0 + g) + (k + 1) * m * REALMIN, 4)
    return out


def _ball_addsub(a: Ball, b: Ball, sign: float) -> Ball:
    c = a.c + b.c if sign > 0 else a.c - b.c
    # |fl(x +- y) - (x +- y)| <= u |x +- y| <= u (|x| + |y|), so the norm is at most u (|||a||| + |||b|||)
    na, nb = a.absbound(), b.absbound()
    rad = a.rad + b.rad + U * (na + nb)
    out = Ball(c, inflate(rad, 5), sym=a.sym and b.sym)      # fl(a_ij + b_ij) = fl(a_ji + b_ji)
    out._absbound = inflate((na + nb) * (1.0 + U), 3)
    return out


def two_diff(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Error-free transformation ``a - b = c + e`` exactly, ``c = fl(a - b)`` (Knuth's TwoSum, elementwise).

    Valid in binary64 round-to-nearest without overflow; ``e`` is the exact rounding error.

    >>> c, e = two_diff(np.array([1.0]), np.array([2.0 ** -60]))
    >>> float(c[0]) == 1.0 and float(e[0]) == -2.0 ** -60
    True
    """
    nb = -b
    c = a + nb
    bv = c - a
    e = (a - (c - bv)) + (nb - bv)
    return c, e


def _addsub(a: MidRad, b: MidRad, sign: float) -> MidRad:
    c = a.c + sign * b.c
    r = U * np.abs(c)
    m = 1
    if not a.is_exact:
        r = r + a.r
        m += 1
    if not b.is_exact:
        r = r + b.r
        m += 1
    return MidRad(c, inflate(r, m))


def midrad_matmul(a: MidRad, b: MidRad) -> MidRad:
    """Enclosure of ``{X Y : X in a, Y in b}`` (Rump's midpoint-radius product).

    ``|XY - fl(c_a c_b)| <= |c_a| (r_b + gamma_k |c_b|) + r_a (|c_b| + r_b) + k eta``.
    Costs one floating product for the center and one or two for the radius.
    """
    k = a.c.shape[-1]
    c = a.c @ b.c
    g = gamma(k)
    if b.is_exact:
        G1 = inflate(g * np.abs(b.c), 1)
    else:
        G1 = inflate(b.r + g * np.abs(b.c), 2)
    R = inflate(np.abs(a.c) @ G1, k + 1)
    if not a.is_exact:
        G2 = b.magnitude()
        R = inflate(R + inflate(a.r @ G2, k + 1), 1)
    # underflow of the center product: k * eta per entry, absorbed by inflate's realmin term
    R = inflate(R + (k + 1) * REALMIN, 1)
    return MidRad(c, R)


def matmul3(a: MidRad, b: MidRad, c: MidRad) -> MidRad:
    """Enclosure of ``a b c`` (evaluated as ``a (b c)``)."""
    return midrad_matmul(a, midrad_matmul(b, c))


# --------------------------------------------------------------------------- isspd
def _power_of_two_scaling(diag: np.ndarray) -> np.ndarray | None:
    """Powers of two ``s_i`` with ``s_i^2 diag_i`` in ``[1/4, 4)`` (``None`` if a diagonal entry is not positive)."""
    if not np.all(diag > 0) or not np.all(np.isfinite(diag)):
        return None
    _, e = np.frexp(diag)              # diag = f 2^e, f in [1/2, 1)
    return np.ldexp(1.0, -(e // 2))


def certify_pd(S, *, scale: bool = True) -> tuple[bool, str | None]:
    """Rump's ``isspd``: prove every symmetric ``X`` in ``S`` positive definite, or fail.

    A floating-point Cholesky factorization of ``S~ = D (c - s I) D`` (``D`` a
    diagonal of powers of two, exact) that runs to completion proves
    ``D c D - s I + Delta`` positive semidefinite for some ``|Delta| <= gamma_{n+1}
    (1 - gamma_{n+1})^{-1} d d^T``, ``d_i = sqrt(S~_ii)`` (Demmel 1989; Rump,
    "Verification of positive definiteness", BIT 46, 2006, Theorem 2.3), hence
    ``||Delta||_2 <= gamma_{n+1} (1 - gamma_{n+1})^{-1} tr(S~)``.  Choosing the
    shift ``s > 2 gamma_{n+2} tr + ||D r D||_2 + underflow`` makes every ``X``
    in the enclosure positive definite.

    ``S.c`` must be exactly symmetric.  Returns ``(True, None)`` or
    ``(False, reason)``; ``False`` means "not proven", never "proven indefinite".
    """
    c = S.c
    n = c.shape[0]
    if n == 0:
        return True, None
    if not (getattr(S, "sym", False) or np.array_equal(c, c.T)):
        return False, "center matrix is not exactly symmetric"
    # a finite bound of || |c| ||_2 (sums of |c_ij|) already shows every entry finite
    known_finite = isinstance(S, Ball) and S._absnorm is not None and math.isfinite(S._absnorm)
    if not (known_finite or np.isfinite(c).all()):
        return False, "non-finite entries"
    diag = c.diagonal()
    dmin, dmax = float(diag.min()), float(diag.max())
    if scale and dmin > 0 and dmax <= 16.0 * dmin:
        scale = False                  # a well-scaled diagonal gains nothing from scaling
    if scale:
        d = _power_of_two_scaling(diag)
        if d is None:
            return False, "a diagonal entry is not positive"
        cs = c * d[:, None] * d[None, :]
        # powers of two scale exactly unless an entry leaves the normal range
        back = cs / d[:, None] / d[None, :]
        if not np.array_equal(back, c) or not np.all(np.isfinite(cs)):
            cs, d = c, np.ones(n)
        if isinstance(S, Ball):
            rho = float(inflate(S.rad * float(d.max()) ** 2, 2)) if S.rad else 0.0
        else:
            rho = 0.0 if S.is_exact else nonneg_norm2_upper(inflate(S.r * d[:, None] * d[None, :], 2))
        dg = cs.diagonal()
        dmin, dmax = float(dg.min()), float(dg.max())
    else:
        cs = c
        rho = S.radius_norm2_upper()
        dg = diag
    if not dmin > 0:
        return False, "a diagonal entry is not positive"
    tr = float(inflate(float(np.sum(dg)), n))
    g = gamma(n + 2)
    under = 4.0 * n * (2.0 * (n + 1) + dmax) * ETA
    shift = float(inflate(2.0 * g * tr + rho + under + REALMIN, 4))
    shifted_diag = np.nextafter(dg - shift, -np.inf)
    if not shifted_diag.min() > 0:
        return False, "the verification shift exceeds a diagonal entry (ill-conditioned or not positive definite)"
    At = cs.copy()
    At[np.diag_indices(n)] = shifted_diag
    _, info = lapack.dpotrf(At, lower=1, clean=0, overwrite_a=1)
    if info != 0:
        return False, "Cholesky factorization of the shifted matrix failed (not proven positive definite)"
    return True, None


def shifted(S, t: float):
    """An enclosure of ``{X - t I : X in S}`` (the rounding of the diagonal goes into the radius)."""
    c = S.c.copy()
    idx = np.diag_indices(c.shape[0])
    diff = c[idx] - t
    # fl(a - t) is within u|fl(a - t)|: absorb that into the radius rather than rounding the center
    c[idx] = diff
    if isinstance(S, Ball):
        extra = float(inflate(U * float(np.max(np.abs(diff))) + ETA, 2)) if diff.size else 0.0
        return Ball(c, float(inflate(S.rad + extra, 1)))
    extra = np.zeros_like(c)
    extra[idx] = np.nextafter(U * np.abs(diff) + ETA, np.inf)
    r = extra if S.is_exact else inflate(S.r + extra, 1)
    return MidRad(c, r)


__all__ = ["two_diff", "Ball", "as_ball", "ball_matmul", "ball_product", "abs_norm2_upper", "U", "ETA", "REALMIN", "gamma", "inflate", "deflate", "sum_upper", "nonneg_norm2_upper",
           "nonneg_norm2_lower_vec", "MidRad", "midrad_matmul", "matmul3", "certify_pd", "shifted"]
