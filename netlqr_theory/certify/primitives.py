"""Certified primitives: extreme eigenvalues, spectral norm, definiteness, stability.

Every function here makes a claim about the *exact* real matrix whose entries
are the given binary64 numbers, and returns an :class:`~.enclosure.Enclosure`
(or a three-valued verdict) that is proven under the assumptions of
:mod:`netlqr_theory.certify.fast` (IEEE binary64, round to nearest, no
Strassen-type products).

* Lower bounds of ``lambda_min(S)`` come from Rump's ``isspd``: a floating
  Cholesky factorization of ``S - t I`` with a rigorous shift
  (:func:`~.fast.certify_pd`).  Upper bounds come from a rigorously evaluated
  Rayleigh quotient ``v^T S v / v^T v`` with the floating eigenvector ``v``.
* ``rho(F) < 1`` comes from a verified Lyapunov certificate: a floating ``Y``
  with ``Y - F^T Y F = I``, then ``Y`` and ``L(Y) = Y - F^T Y F`` proven positive
  definite; ``L(Y) >= c I`` and ``Y <= y I`` give ``rho(F)^2 <= 1 - c / y``.
  If instead ``L(Y)`` is proven positive definite and ``Y`` proven to have a
  negative eigenvalue, ``F`` is proven unstable (``rho(F) > 1``): along
  ``x_{k+1} = F x_k`` the quadratic form ``x_k^T Y x_k`` decreases strictly, so it
  stays below ``v^T Y v < 0`` and ``x_k`` does not tend to zero (derived here;
  it is the easy half of the Stein inertia theorem).
* Small matrices (``n <= EXACT_MAX_N``) that the floating path leaves
  undecided are decided exactly by a rational ``LDL^T`` with diagonal
  pivoting (python-flint ``fmpq``), so exactly singular PSD matrices get a verdict.

Examples
--------
>>> import numpy as np
>>> S = np.array([[2.0, 1.0], [1.0, 2.0]])          # eigenvalues 1 and 3
>>> e = min_eigenvalue(S)
>>> bool(e.contains(1.0)) and e.rel_width < 1e-12
True
>>> is_positive_definite(S), is_psd(np.array([[1.0, 1.0], [1.0, 1.0]])), is_psd(-S)
(True, True, False)
>>> cert = certify_stability(np.array([[0.5, 1.0], [0.0, 0.5]]))
>>> cert.stable, bool(cert.rho.contains(0.5)), cert.rho_upper < 1
(True, True, True)
"""
from __future__ import annotations

import warnings
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..display import summary_repr
from ..errors import InputError
from .enclosure import (Enclosure, add_down, add_up, div_down, div_up, round_down, round_up,
                        sqrt_down, sqrt_up)
from .fast import (Ball, MidRad, U, certify_pd, deflate, gamma, inflate, midrad_matmul, nonneg_norm2_lower_vec,
                   nonneg_norm2_upper, shifted)

#: Size up to which undecided definiteness questions are settled in exact rational arithmetic.
EXACT_MAX_N = 40
#: Relative asymmetry above which a matrix is refused as "not symmetric".
SYMMETRY_RTOL = 1e-10

_INF = math.inf


# ------------------------------------------------------------------ input handling
def as_square(S, name: str) -> np.ndarray:
    """``S`` as a finite square float matrix, else :class:`InputError` naming ``name``."""
    try:
        X = np.array(S, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a numeric matrix", culprit=name) from None
    if X.ndim != 2 or X.shape[0] != X.shape[1]:
        raise InputError(f"{name} must be a square matrix, got shape {X.shape}", culprit=name)
    if not np.all(np.isfinite(X)):
        raise InputError(f"{name} has non-finite entries", culprit=name)
    return X


def as_symmetric_midrad(S, name: str = "S") -> MidRad:
    """The enclosure of the symmetric part ``(S + S^T)/2`` of ``S`` (``S`` itself when exactly symmetric).

    Raises
    ------
    InputError
        If ``S`` is not square and finite, or ``max |S - S^T| > 1e-10 ||S||_F``.
    """
    if isinstance(S, MidRad):
        return S.symmetric_part()
    X = as_square(S, name)
    asym = float(np.max(np.abs(X - X.T))) if X.size else 0.0
    if asym > SYMMETRY_RTOL * max(float(np.linalg.norm(X)), 1e-300):
        raise InputError(f"{name} must be symmetric: max |{name} - {name}^T| = {asym:.3g}", culprit=name)
    return MidRad.exact(X).symmetric_part()


# ---------------------------------------------------------- exact rational fallback
def _fmpq(x: float):
    import flint

    num, den = float(x).as_integer_ratio()
    return flint.fmpq(num, den)


def exact_definiteness(S: np.ndarray) -> tuple[bool, bool]:
    """``(is_psd, is_pd)`` of the exact symmetric matrix ``S`` by rational ``LDL^T`` with diagonal pivoting.

    A symmetric matrix with a positive diagonal entry ``a_ii`` is PSD (PD) iff
    its Schur complement with respect to ``a_ii`` is; a negative diagonal entry
    refutes PSD; an all-zero diagonal leaves a PSD matrix only if the matrix is
    zero.  Exact, ``O(n^3)`` rational operations.

    >>> exact_definiteness(np.array([[1.0, 1.0], [1.0, 1.0]]))
    (True, False)
    >>> exact_definiteness(np.array([[0.0, 1e-300], [1e-300, 0.0]]))
    (False, False)
    """
    n = S.shape[0]
    A = [[_fmpq(S[i, j]) for j in range(n)] for i in range(n)]
    active = list(range(n))
    zero = _fmpq(0.0)
    while active:
        diag = [(A[i][i], i) for i in active]
        if any(d < zero for d, _ in diag):
            return False, False
        dmax, p = max(diag, key=lambda t: t[0])
        if dmax == zero:
            nonzero = any(A[i][j] != zero for i in active for j in active)
            return (not nonzero), False
        rest = [i for i in active if i != p]
        for i in rest:
            f = A[i][p] / dmax
            if f != zero:
                for j in rest:
                    A[i][j] -= f * A[p][j]
        active = rest
    return True, True


# --------------------------------------------------------------------- eigenvalues
def _rayleigh_upper(S: MidRad, v: np.ndarray) -> float:
    """An upper bound of ``v^T X v / v^T v`` over every ``X`` in ``S`` (hence of ``lambda_min``)."""
    V = MidRad.exact(v[:, None])
    num = midrad_matmul(V.T, midrad_matmul(S, V))               # v^T S v
    num_hi = add_up(float(num.c[0, 0]), float(np.asarray(num.r).reshape(-1)[0]) if not num.is_exact else 0.0)
    den = float(np.dot(v, v))
    if num_hi >= 0:
        den_lo = float(deflate(den, v.size + 1))
        return div_up(num_hi, den_lo) if den_lo > 0 else _INF
    return div_up(num_hi, float(inflate(den, v.size + 1)))


def _diag_upper_min(S: MidRad) -> float:
    d = np.diag(S.c) + (np.diag(S.r) if not S.is_exact else 0.0)
    return float(inflate(float(np.min(d)), 1)) if np.all(np.diag(S.c) >= 0) else round_up(float(np.min(d)))


def _gershgorin_lower(S: MidRad) -> float:
    """A lower bound of ``lambda_min`` by Gershgorin discs (always valid, often weak)."""
    M = S.magnitude()
    off = inflate(M.sum(axis=1) - np.abs(np.diag(S.c)), M.shape[0] + 1)
    rad = np.diag(S.r) if not S.is_exact else 0.0
    low = np.nextafter(np.diag(S.c) - off - rad, -np.inf)
    low = np.nextafter(low - U * np.abs(low), -np.inf)
    return float(np.min(low))


def _lower_by_cholesky(S: MidRad, estimate: float, tries: int = 6) -> float | None:
    """The largest ``t`` tried for which ``X - t I`` is proven positive definite for all ``X`` in ``S``."""
    n = S.c.shape[0]

    scale = float(np.max(np.abs(np.diag(S.c) - estimate))) + abs(estimate)
    margin = 4.0 * gamma(n + 2) * n * max(scale, 1e-300) + 2.0 * S.radius_norm2_upper()
    margin = max(margin, 8 * U * abs(estimate), 1e-300)
    for _ in range(tries):
        t = round_down(estimate - margin)
        ok, _ = certify_pd(shifted(S, t))
        if ok:
            return t
        margin *= 16.0
    return None


def _eig_min_estimate(c: np.ndarray) -> tuple[float, np.ndarray]:
    n = c.shape[0]
    # LAPACK's subset eigensolver, not Lanczos: at n = 2500 it takes 1.8 s, while ARPACK's smallest
    # eigenvalue took 12-17 s and converged to a wrong (interior) value on clustered spectra
    w, V = sla.eigh(c, subset_by_index=[0, 0], check_finite=False, driver="evr") if n > 1 else \
        (np.array([c[0, 0]]), np.ones((1, 1)))
    return float(w[0]), V[:, 0]


def min_eigenvalue(S) -> Enclosure:
    """Enclosure of the smallest eigenvalue ``sigma_1(S)`` of a symmetric matrix.

    Parameters
    ----------
    S : (n, n) array_like
        Symmetric (up to ``1e-10`` relative asymmetry, in which case the exact
        symmetric part ``(S + S^T)/2`` is meant).

    Returns
    -------
    Enclosure
        ``lo`` from a verified shifted Cholesky factorization (Gershgorin if that
        fails), ``hi`` from a rigorously evaluated Rayleigh quotient; method
        ``"isspd+rayleigh"``.

    Raises
    ------
    InputError
        Not square, not finite or not symmetric.

    Examples
    --------
    >>> import numpy as np
    >>> S = np.diag([0.25, 4.0])
    >>> e = min_eigenvalue(S)
    >>> e.lo <= 0.25 <= e.hi and e.gt(0.2) is True
    True
    """
    M = as_symmetric_midrad(S)
    return min_eig_enclosure(M)


def min_eig_enclosure(M, estimate: tuple[float, np.ndarray] | None = None) -> Enclosure:
    """Enclosure of ``lambda_min`` over a symmetric :class:`MidRad` or :class:`Ball` (Weyl: a ball of radius
    ``r`` moves every eigenvalue by at most ``r``).  ``estimate``: ``_eig_min_estimate(M.c)`` if known."""
    if isinstance(M, Ball):
        e = min_eig_enclosure(MidRad.exact(M.c), estimate)
        if M.rad == 0.0 or not e.certified:
            return e
        return Enclosure.from_bounds(add_down(e.lo, -M.rad), add_up(e.hi, M.rad), estimate=e.estimate,
                                     method=e.method)
    n = M.c.shape[0]
    if n == 0:
        raise InputError("S must not be empty", culprit="S")
    est, v = _eig_min_estimate(M.c) if estimate is None else estimate
    hi = min(_rayleigh_upper(M, v), _diag_upper_min(M))
    lo = _lower_by_cholesky(M, est)
    lo_g = _gershgorin_lower(M)
    lo = lo_g if lo is None else max(lo, lo_g)
    if not (lo <= hi):
        return Enclosure.undecided(est, "eigenvalue bounds crossed (non-finite input?)", method="isspd+rayleigh")
    return Enclosure.from_bounds(lo, hi, estimate=est, method="isspd+rayleigh")


def max_eigenvalue(S) -> Enclosure:
    """Enclosure of the largest eigenvalue ``sigma_n(S)`` of a symmetric matrix (as ``-sigma_1(-S)``).

    >>> import numpy as np
    >>> e = max_eigenvalue(np.array([[2.0, 1.0], [1.0, 2.0]]))
    >>> bool(e.contains(3.0)) and e.rel_width < 1e-12
    True
    """
    M = as_symmetric_midrad(S)
    return -min_eig_enclosure(-M)


def max_eigenvalue_upper(M, *, tight: bool = True) -> float:
    """An upper bound of ``lambda_max`` over a symmetric enclosure (``tight=False``: a norm bound, O(n^2))."""
    if not tight:
        return M.norm2_upper()
    e = -min_eig_enclosure(-M)
    return min(e.hi, M.norm2_upper()) if e.certified else M.norm2_upper()


def spectral_norm(M) -> Enclosure:
    """Enclosure of ``||M||_2`` (the largest singular value) of a real matrix.

    ``hi = sqrt(upper bound of lambda_max(M^T M))`` (the smaller Gram matrix);
    ``lo = ||M v||_2 / ||v||_2`` rigorously evaluated at the floating top right
    singular vector ``v``.

    >>> import numpy as np
    >>> e = spectral_norm(np.array([[3.0, 0.0], [4.0, 5.0]]))   # singular values 3 sqrt 5, sqrt 5
    >>> bool(e.contains(float(np.linalg.norm([[3.0, 0.0], [4.0, 5.0]], 2)))) and e.rel_width < 1e-12
    True
    """
    try:
        X = np.array(M, dtype=float)
    except (TypeError, ValueError):
        raise InputError("M must be a numeric matrix", culprit="M") from None
    if X.ndim != 2 or not np.all(np.isfinite(X)):
        raise InputError(f"M must be a finite 2-D matrix, got shape {X.shape}", culprit="M")
    if X.size == 0:
        return Enclosure.exact(0.0, method="exact")
    if X.shape[0] == X.shape[1] and not np.any(X - np.diag(np.diag(X))):
        return Enclosure.exact(float(np.max(np.abs(np.diag(X)))), method="diagonal (exact)")
    if X.shape[0] == X.shape[1] and np.array_equal(X, X.T):
        e = symmetric_norm(MidRad.exact(X))                # no Gram product
        if e is not None:
            return e
    return spectral_norm_enclosure(MidRad.exact(X))


def symmetric_norm(M: MidRad) -> Enclosure | None:
    """Enclosure of ``||S||_2 = rho(S) = max(lambda_max(S), -lambda_min(S))`` over a symmetric enclosure
    ``M`` (symmetric center; a radius moves every eigenvalue by at most its norm, Weyl), from the two
    extreme eigenvalue enclosures; ``None`` when either is undecided.

    >>> import numpy as np
    >>> e = symmetric_norm(MidRad.exact(np.array([[1.0, 2.0], [2.0, -3.0]])))
    >>> bool(e.contains(float(np.abs(np.linalg.eigvalsh([[1.0, 2.0], [2.0, -3.0]])).max())))
    True
    """
    lo_e, hi_e = min_eig_enclosure(M), -min_eig_enclosure(-M)
    if not (lo_e.certified and hi_e.certified):
        return None
    lo = max(hi_e.lo, -lo_e.hi, 0.0)
    hi = max(hi_e.hi, -lo_e.lo)
    est = max(abs(lo_e.estimate), abs(hi_e.estimate))
    return Enclosure.from_bounds(min(lo, hi), hi, estimate=est, method="symmetric eigenvalue enclosures")


def spectral_norm_enclosure(M: MidRad) -> Enclosure:
    """Enclosure of ``||M||_2`` over the matrices of a :class:`MidRad` (from the smaller Gram matrix)."""
    X = M.c
    A = M if X.shape[0] >= X.shape[1] else M.T           # tall: Gram A^T A is the small one
    G = midrad_matmul(A.T, A).symmetric_part()
    neg_top, v = _eig_min_estimate(-G.c)                     # top eigenpair of the Gram matrix, once
    lam = -min_eig_enclosure(MidRad(-G.c, G.r), (neg_top, v))
    hi_sq = lam.hi if lam.certified else nonneg_norm2_upper(G.magnitude())
    hi = min(sqrt_up(max(hi_sq, 0.0)), nonneg_norm2_upper(M.magnitude()))
    y = midrad_matmul(A, MidRad.exact(v[:, None]))
    num = nonneg_norm2_lower_vec(y.c[:, 0], y.radius_array()[:, 0])
    den = sqrt_up(float(inflate(float(np.dot(v, v)), v.size + 1)))
    lo = div_down(num, den) if den > 0 else 0.0
    est = math.sqrt(max(-neg_top, 0.0))
    return Enclosure.from_bounds(min(lo, hi), hi, estimate=est, method="gram-isspd+vector")


def _decide_pd(M: MidRad, *, semi: bool) -> bool | None:
    ok, _ = certify_pd(M)
    if ok:
        return True
    _, v = _eig_min_estimate(M.c)
    hi = min(_rayleigh_upper(M, v), _diag_upper_min(M))     # lambda_min <= hi, proven
    if hi < 0 or (not semi and hi <= 0):
        return False
    if M.is_exact and M.c.shape[0] <= EXACT_MAX_N:
        psd, pd = exact_definiteness(M.c)
        return psd if semi else pd
    return None


def is_positive_definite(S) -> bool | None:
    """Three-valued test of ``S > 0`` (symmetric ``S``): True proven, False proven not, None undecided.

    >>> import numpy as np
    >>> is_positive_definite(np.eye(3)), is_positive_definite(np.diag([1.0, 0.0])), is_positive_definite(-np.eye(2))
    (True, False, False)
    """
    return _decide_pd(as_symmetric_midrad(S), semi=False)


def is_psd(S) -> bool | None:
    """Three-valued test of ``S >= 0`` (symmetric ``S``): True proven, False proven not, None undecided.

    Positive definite matrices are proven PSD by ``isspd``; a negative
    rigorous Rayleigh quotient proves "not PSD"; small exactly-given matrices
    that remain are decided in rational arithmetic.

    >>> import numpy as np
    >>> is_psd(np.zeros((2, 2))), is_psd(np.array([[1.0, 2.0], [2.0, 1.0]]))
    (True, False)
    """
    return _decide_pd(as_symmetric_midrad(S), semi=True)


# ------------------------------------------------------------------------ stability
@dataclass(frozen=True)
class StabilityCertificate:
    """Verdict on ``rho(F) < 1`` for the exact matrix ``F``.

    Attributes
    ----------
    stable : bool or None
        True: ``rho(F) < 1`` proven; False: ``rho(F) > 1`` proven; None: undecided.
    rho_upper : float or None
        A proven upper bound of ``rho(F)`` (``None`` if none was found).
    rho : Enclosure
        Proven enclosure of ``rho(F)`` (``lo`` may be a weak bound; see ``rho.method``).
    reason : str or None
        Why the verdict is undecided.
    """

    __repr__ = summary_repr

    stable: bool | None
    rho_upper: float | None
    rho: Enclosure
    reason: str | None = None


def lyapunov_operator(F, Y: np.ndarray, *, transpose_left: bool = True):
    """Enclosures of ``L(Y) = Y - F^T Y F`` (or ``Y - F Y F^T``) and of ``Y F`` (or ``F Y``), the latter reusable.

    ``F`` is a :class:`MidRad` (entrywise bounds) or a :class:`Ball` (norm bounds, cheaper).
    """
    if isinstance(Y, (MidRad, Ball)):
        Ym = Y
    else:
        Ym = MidRad.exact(Y) if isinstance(F, MidRad) else Ball.exact(Y)
    if transpose_left:
        YF = Ym @ F
        FYF = F.T @ YF
    else:
        YF = F @ Ym            # F Y
        FYF = YF @ F.T
    return Ym - FYF, YF


def solve_identity_lyapunov(Fc: np.ndarray, *, transpose_left: bool = True) -> np.ndarray | None:
    """Floating solution of ``Y - F^T Y F = I`` (exactly symmetric), or None if the solver fails."""
    n = Fc.shape[0]
    try:
        G = Fc.T if transpose_left else Fc
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)   # near-singular cases: the certificate decides
            Y = sla.solve_discrete_lyapunov(G, np.eye(n), method="direct" if n <= 24 else "bilinear")
    except (ValueError, np.linalg.LinAlgError):
        return None
    if not np.all(np.isfinite(Y)):
        return None
    return 0.5 * (Y + Y.T)


def stability_from_certificate(Y: np.ndarray, c_lo: float, LY: MidRad | None = None, *,
                               tight: bool = True) -> tuple[bool | None, float | None, float | None, str | None]:
    """Decide ``rho(F) < 1`` from a symmetric ``Y`` with proven ``lambda_min(L(Y)) >= c_lo``.

    Returns ``(stable, rho_upper, rho_lower, reason)``.  Stable when ``Y`` is
    proven positive definite (``rho^2 <= 1 - c_lo / lambda_max(Y)``); unstable when
    ``c_lo > 0`` and ``Y`` has a proven negative Rayleigh quotient ``v^T Y v <=
    -m |v|^2`` (then an eigenvalue has ``|lambda|^2 >= 1 + c_lo / lambda`` with
    ``lambda = |lambda_min(Y)|``; we use the proven ``m`` only for the verdict).
    """
    if not c_lo > 0:
        return None, None, None, "the Lyapunov certificate L(Y) is not proven positive definite"
    if isinstance(Y, Ball):            # an exact ball (its cached | |-norm is reused)
        Yb, Y = Y, Y.c
        Ym = Yb if Yb.rad == 0.0 else MidRad.exact(Y)
    else:
        Ym = MidRad.exact(Y)
    ok, why = certify_pd(Ym)
    if ok:
        ymax = max_eigenvalue_upper(Ym, tight=tight)
        q = div_down(c_lo, ymax)
        rho_up = sqrt_up(add_up(1.0, -q)) if q < 1 else 0.0
        return True, min(rho_up, 1.0), None, None
    Ym = MidRad.exact(Y)
    est, v = _eig_min_estimate(Y)
    hi = _rayleigh_upper(Ym, v)
    if hi < 0:
        # |lambda|^2 >= 1 + c_lo / |lambda_min(Y)| for some eigenvalue; |lambda_min(Y)| <= ||Y||_2
        ynorm = nonneg_norm2_upper(np.abs(Y))
        rho_lo = sqrt_down(add_down(1.0, div_down(c_lo, ynorm)))
        return False, None, max(rho_lo, 1.0), None
    return None, None, None, f"the Lyapunov certificate Y is neither proven definite nor indefinite ({why})"


def rho_lower_bound(F: MidRad) -> tuple[float, str]:
    """A proven lower bound of ``rho(F)``: Rayleigh for symmetric, Collatz-Wielandt for nonnegative ``F``, else 0."""
    c = F.c
    n = c.shape[0]
    if isinstance(F, Ball):
        if not F.is_exact:
            return 0.0, "trivial lower bound 0"
        F = MidRad.exact(c)
    if F.is_exact and np.array_equal(c, c.T):
        w, V = np.linalg.eigh(c)
        best = 0.0
        for idx in (0, n - 1):
            v = V[:, idx]
            S = MidRad.exact(c)
            if w[idx] >= 0:
                lo = -_rayleigh_upper(MidRad(-c, 0.0), v)           # lower bound of v^T F v / v^T v
            else:
                lo = -_rayleigh_upper(S, v)                        # lower bound of -v^T F v / v^T v
            best = max(best, lo)
        return max(best, 0.0), "rayleigh (symmetric)"
    if np.all(F.c - F.radius_array() >= 0):
        low = np.nextafter(F.c - F.radius_array(), -np.inf)
        low = np.maximum(low, 0.0)
        if np.any(low > 0):
            w, V = np.linalg.eig(low)
            k = int(np.argmax(np.abs(w)))
            x = np.abs(np.real(V[:, k]))
            if np.all(x > 0):
                y = midrad_matmul(MidRad.exact(low), MidRad.exact(x[:, None]))
                ylo = np.nextafter(y.c[:, 0] - y.radius_array()[:, 0], -np.inf)
                ratios = [div_down(max(a, 0.0), b) for a, b in zip(ylo, x)]
                return max(min(ratios), 0.0), "collatz-wielandt (nonnegative)"
    return 0.0, "trivial lower bound 0"


def certify_stability(F, *, Y: np.ndarray | None = None, tight: bool = True,
                      estimate: float | None = None) -> StabilityCertificate:
    """Prove ``rho(F) < 1`` (or ``> 1``) with a verified Lyapunov certificate.

    Solves ``Y - F^T Y F = I`` in floating point (unless ``Y`` is given), encloses
    ``L(Y) = Y - F^T Y F`` rigorously, proves ``lambda_min(L(Y)) >= c > 0`` and then
    ``Y > 0`` (stable, ``rho(F)^2 <= 1 - c / lambda_max(Y)``) or ``Y`` indefinite
    (unstable).  A Lyapunov "solution" for an unstable ``F`` (which scipy returns
    without complaint) is indefinite, so it is refused as a stability proof.

    Parameters
    ----------
    F : (n, n) array_like or MidRad
        The exact matrix (binary64 entries), or an enclosure of it.
    Y : (n, n) array, optional
        A candidate certificate (symmetric).
    tight : bool
        Use an eigenvalue bound (``O(n^3)``) rather than a norm bound for ``lambda_max(Y)``.
    estimate : float, optional
        The floating ``rho(F)`` if known (otherwise one ``eigvals``); only for display.

    Returns
    -------
    StabilityCertificate

    Examples
    --------
    >>> import numpy as np
    >>> certify_stability(np.array([[1.5, 0.0], [0.0, 0.2]])).stable
    False
    >>> c = certify_stability(np.array([[0.9, 0.0], [0.0, 0.2]]))
    >>> c.stable and 0.9 <= c.rho_upper < 0.9 + 1e-12
    True
    """
    if isinstance(F, (MidRad, Ball)):
        Fm = F
    else:
        Fm = MidRad.exact(as_square(F, "F"))
    n = Fm.c.shape[0]
    if n == 0:
        return StabilityCertificate(True, 0.0, Enclosure.exact(0.0), None)
    if estimate is not None:
        est = float(estimate)
    else:
        try:
            est = float(np.max(np.abs(np.linalg.eigvals(Fm.c))))
        except np.linalg.LinAlgError:
            est = math.nan
    method = "lyapunov-certificate"
    if Y is None:
        Y = solve_identity_lyapunov(Fm.c)
    if Y is None:
        return StabilityCertificate(None, None, Enclosure.undecided(est, "Lyapunov solver failed", method=method),
                                    "Lyapunov solver failed (an eigenvalue product near 1?)")
    Y = 0.5 * (np.asarray(Y, float) + np.asarray(Y, float).T)
    LY, _ = lyapunov_operator(Fm, Y)
    c = min_eig_enclosure(LY.symmetric_part())
    c_lo = c.lo if c.certified else -_INF
    stable, up, lo, reason = stability_from_certificate(Y, c_lo, LY, tight=tight)
    if stable is None:
        return StabilityCertificate(None, None, Enclosure.undecided(est, reason or "undecided", method=method), reason)
    if stable:
        glo, how = rho_lower_bound(Fm)
        rho = Enclosure.from_bounds(min(glo, up), up, estimate=est, method=f"{method}; lower: {how}")
        return StabilityCertificate(True, up, rho, None)
    hi = Fm.norm2_upper()
    rho = Enclosure.from_bounds(lo, max(hi, lo), estimate=est, method=f"{method} (inertia); upper: norm bound")
    return StabilityCertificate(False, hi, rho, None)


def spectral_radius_enclosure(F, *, estimate: float | None = None,
                              margins: tuple[float, ...] = (1e-9, 1e-8, 1e-7, 1e-6, 1e-4, 1e-2, 1e-1)
                              ) -> Enclosure:
    """A two-sided enclosure of ``rho(F)`` for the exact ``F`` (tight path, a few Lyapunov solves).

    * ``F`` exactly symmetric: ``rho = max(lambda_max, -lambda_min)`` from
      :func:`max_eigenvalue` and :func:`min_eigenvalue`.
    * otherwise, with the floating estimate ``rho~``: for ``s = 1 / (rho~ (1 + m))`` a
      Lyapunov certificate of ``s F`` proves ``rho(F) <= rho_upper(s F) / s``; for
      ``s = 1 / (rho~ (1 - m))`` an inertia certificate of ``s F`` proves
      ``rho(F) >= rho_lower(s F) / s``; margins ``m`` are tried from small to large.

    Returns an undecided enclosure (with the reason) when no side can be proven.

    >>> import numpy as np
    >>> F = np.array([[0.5, 3.0], [0.0, -0.25]])
    >>> e = spectral_radius_enclosure(F)
    >>> bool(e.contains(0.5)) and e.rel_width < 1e-6
    True
    """
    Fm = F if isinstance(F, (MidRad, Ball)) else MidRad.exact(as_square(F, "F"))
    c = Fm.c
    n = c.shape[0]
    if n == 0:
        return Enclosure.exact(0.0)
    if Fm.is_exact and np.array_equal(c, c.T):
        e = symmetric_norm(MidRad.exact(c))
        if e is not None:
            return e
    if estimate is None or not math.isfinite(estimate):
        estimate = float(np.max(np.abs(np.linalg.eigvals(c))))
    if estimate == 0.0:
        cert = certify_stability(Fm)
        if cert.stable:
            return Enclosure.from_bounds(0.0, cert.rho_upper, estimate=0.0, method="lyapunov-certificate")
        return Enclosure.undecided(0.0, cert.reason or "undecided", method="scaled lyapunov certificates")
    hi = lo = None
    for m in margins:
        if hi is None:
            sc = 1.0 / (estimate * (1.0 + m))
            cert = certify_stability(Fm.scale(sc), tight=True, estimate=estimate * sc)
            if cert.stable is True and cert.rho_upper is not None:
                hi = div_up(cert.rho_upper, sc)
            elif cert.stable is False:          # the estimate was too low: rho(F) > 1/sc
                lo = max(lo or 0.0, div_down(cert.rho.lo, sc))
        if lo is None and m < 1.0:
            sc = 1.0 / (estimate * (1.0 - m))
            cert = certify_stability(Fm.scale(sc), tight=True, estimate=estimate * sc)
            if cert.stable is False:
                lo = div_down(cert.rho.lo, sc)
            elif cert.stable is True and cert.rho_upper is not None:   # the estimate was too high
                hi = min(hi, div_up(cert.rho_upper, sc)) if hi is not None else div_up(cert.rho_upper, sc)
        if hi is not None and lo is not None:
            break
    method = "scaled lyapunov certificates"
    if hi is None:
        return Enclosure.undecided(estimate, "no scaled Lyapunov certificate found for an upper bound", method=method)
    if lo is None:
        glo, how = rho_lower_bound(Fm)
        lo, method = glo, f"{method}; lower: {how}"
    return Enclosure.from_bounds(min(lo, hi), hi, estimate=estimate, method=method)


__all__ = ["spectral_radius_enclosure", "symmetric_norm", "min_eigenvalue", "max_eigenvalue", "spectral_norm", "is_positive_definite", "is_psd",
           "StabilityCertificate", "certify_stability", "exact_definiteness", "as_symmetric_midrad",
           "lyapunov_operator", "stability_from_certificate", "solve_identity_lyapunov", "max_eigenvalue_upper",
           "EXACT_MAX_N", "as_square", "min_eig_enclosure", "spectral_norm_enclosure", "rho_lower_bound"]
