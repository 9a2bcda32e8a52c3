"""Solvers of matrix equations.  They know nothing of graphs or agents.

Conventions (stated once, tested in ``tests/test_mateqn.py``):

* the **left** discrete Lyapunov (Stein) equation, transpose on the left::

      P = M + F^T P F                (the ``P_K`` equation)

* the **right** one, transpose on the right::

      Xi = Psi + F Xi F^T            (the ``Xi_K`` equation)

  both for a Schur-stable ``F`` (``rho(F) < 1``), where the solutions are the
  convergent series ``P = sum_t (F^T)^t M F^t`` and ``Xi = sum_t F^t Psi (F^T)^t``;
* the discrete algebraic Riccati equation (DARE), with stabilizing solution ``X``::

      X = Q + A^T X A - A^T X B (R + B^T X B)^{-1} B^T X A.

Every solver returns its solution together with a relative residual.

Algorithms (details, references and measured speed: ``docs/theory/lyapunov_and_dare.md``):

* ``"eigh"`` -- ``F = F_0 + Delta`` with ``F_0 = V diag(lam) V^T`` (the
  symmetric part of ``F``, or a checked warm-start basis ``V``) and ``Delta``
  small enough that the perturbation bound of :class:`LyapunovSolver` is under
  :data:`EIGH_PERTURBATION_TOL`: one symmetric eigendecomposition solves both
  equations, ``V^T P V = (V^T M V) / (1 - lam lam^T)`` entrywise, and gives
  ``rho(F) <= max|lam| + ||Delta||_2`` (Bauer-Fike for the normal ``F_0``).
* ``"doubling"`` -- squared Smith doubling: the powers ``F^(2^k)`` are formed
  once and shared by every equation of the same ``F``;
  ``P_{k+1} = P_k + (F^(2^k))^T P_k F^(2^k)``.  Stops when
  ``||F^(2^k)||_F <= DOUBLING_TOL``, which also proves ``rho(F) < 1``.
* ``"schur"`` -- Bartels-Stewart on the complex Schur form ``F = U T U^H`` (one Schur
  decomposition shared by both equations, then one triangular solve per column,
  :func:`_schur_stein`; it also gives ``rho(F)``): for a strongly non-normal ``F``, whose doubling powers grow beyond
  :data:`NONNORMAL_GROWTH` ``sqrt(m)`` (their rounding errors would dominate the doubling sums),
  when doubling does not converge in :data:`DOUBLING_MAX_STEPS` squarings but ``rho(F) < 1``,
  or for an unstable ``F``.  :attr:`LyapunovSolver.reason` says why a method was chosen.
* DARE: a closed form per eigenvalue when ``A`` is symmetric and
  ``Q = q I``, ``B R^{-1} B^T = g I`` (``"scalar-eigh"``); otherwise the
  structure-preserving doubling algorithm (``"sda"``, Chu et al. 2004); scipy's
  ``solve_discrete_are`` as a last resort.  Each result is checked by its residual.

Examples
--------
>>> import numpy as np
>>> F = np.array([[0.5, 0.2], [0.0, -0.3]])
>>> M = np.eye(2); Psi = np.array([[1.0, 0.1], [0.1, 2.0]])
>>> pair = solve_lyapunov_pair(F, M, Psi)
>>> bool(np.allclose(pair.P, M + F.T @ pair.P @ F)), bool(np.allclose(pair.Xi, Psi + F @ pair.Xi @ F.T))
(True, True)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .errors import InputError, SolverError

# BLAS thread pools are left alone on import (the command line limits them; a library user calls
# netlqr_theory.limit_threads(), see netlqr_theory._threads).

#: The eigh path is used when the bound on the relative error caused by using
#: the symmetric part of ``F`` is at most this.
EIGH_PERTURBATION_TOL = 1e-13
#: Doubling stops when ``||F^(2^k)||_F`` is at most this (truncation ``<= DOUBLING_TOL**2``).
DOUBLING_TOL = 1e-9
#: At most this many squarings (``rho(F)`` up to about ``1 - 1e-11``).
DOUBLING_MAX_STEPS = 40
#: A doubling solution whose relative residual exceeds this is refined (at most twice).
REFINE_RESIDUAL = 1e-12
#: Largest transient growth ``max_k ||F^(2^k)||_F / sqrt(m)`` of the doubling powers for which the
#: doubling solution is kept; beyond it (a strongly non-normal closed loop) the rounding errors of
#: the powers dominate and the Schur-based solver is used instead (``"schur"``, reason recorded).
NONNORMAL_GROWTH = 100.0

#: Entries below this fraction of a matrix's largest entry are set to zero inside the doubling
#: iterations (see :func:`_flush_tiny`).
FLUSH_RELATIVE = 1e-100
#: Doubling for Lyapunov equations flushes from this dimension on (the SDA always does).
FLUSH_FROM_DIM = 200

_TINY = np.finfo(float).tiny
_EPS = np.finfo(float).eps
_METHODS = ("auto", "eigh", "doubling", "schur")


def _flush_tiny(X: np.ndarray) -> np.ndarray:
    """Zero, in place, the entries below ``FLUSH_RELATIVE * max|X|``.

    On graphs with a large diameter the iterates of doubling algorithms have
    entries that decay exponentially with the hop distance; they end up
    subnormal, and BLAS arithmetic on subnormal numbers was measured 5x slower
    (SDA on the 1000-node line).  The dropped entries change any product by
    at most ``m * FLUSH_RELATIVE`` relative to its scale, far below rounding.
    """
    a = np.abs(X)
    top = a.max() if a.size else 0.0
    if top > 0.0:
        X[a < FLUSH_RELATIVE * top] = 0.0
    return X


def _eig_margin(F: np.ndarray) -> float:
    """Backward-error margin ``m * eps * ||F||_F`` for eigenvalues computed by LAPACK."""
    return F.shape[0] * _EPS * _fro(F)


def _fro(X: np.ndarray) -> float:
    return float(np.sqrt(np.einsum("ij,ij->", X, X)))


def relative_residual(R: np.ndarray, X: np.ndarray) -> float:
    """``||R||_F / ||X||_F`` (the relative residual of a solution ``X`` with residual ``R``)."""
    return _fro(R) / max(_fro(X), _TINY)


def symmetrize(X: np.ndarray) -> np.ndarray:
    """``(X + X^T) / 2`` (a new array)."""
    X = X + X.T
    X *= 0.5
    return X


_rel, _sym = relative_residual, symmetrize     # the short names used in this module


def _square(F: object, name: str = "F") -> np.ndarray:
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[0] != F.shape[1]:
        raise InputError(f"{name} must be a square matrix, got shape {F.shape}", culprit=name)
    if not np.isfinite(F).all():
        raise InputError(f"{name} has non-finite entries", culprit=name)
    return F


def left_residual(F: np.ndarray, P: np.ndarray, M: np.ndarray) -> float:
    """``||M + F^T P F - P||_F / ||P||_F`` (the left equation, ``P_K``).

    >>> import numpy as np
    >>> left_residual(np.zeros((2, 2)), np.eye(2), np.eye(2))
    0.0
    """
    return _rel(M + F.T @ (P @ F) - P, P)


def right_residual(F: np.ndarray, X: np.ndarray, C: np.ndarray) -> float:
    """``||C + F X F^T - X||_F / ||X||_F`` (the right equation, ``Xi_K``).

    >>> import numpy as np
    >>> right_residual(0.5 * np.eye(2), np.eye(2) / 0.75, np.eye(2)) < 1e-15
    True
    """
    return _rel(C + (F @ X) @ F.T - X, X)


class LyapunovSolver:
    """A prepared solver of both discrete Lyapunov equations of one matrix ``F``.

    One factorization (eigh) or one set of powers ``F^(2^k)`` (doubling) is
    computed at construction and shared by every later solve, so the ``n``
    local value matrices ``P_K^i`` of one controller cost little more than
    one solve each.  Construction also decides stability without an extra
    eigendecomposition: ``stable`` is ``True`` only when it is proved
    (``max|lam| + ||S||_F < 1`` for eigh, ``||F^(2^k)||_F < 1`` for doubling)
    and ``False`` only when ``numpy.linalg.eigvals`` gives ``rho(F) >= 1``.

    Parameters
    ----------
    F : (m, m) array
    method : {"auto", "eigh", "doubling", "schur"}
        ``"auto"`` takes eigh for (numerically) symmetric ``F`` and doubling
        otherwise; a forced ``"eigh"`` on a non-symmetric ``F`` raises
        :class:`~netlqr_theory.errors.InputError`.
    basis : (m, m) orthogonal array, optional
        A warm-start eigenbasis (for example ``V`` of a previous, commuting
        ``F``).  It is used, and ``eigh`` skipped, when ``V^T F V`` is
        diagonal up to ``1e-12 * max|lam|`` (then ``F = V (diag(lam) + E) V^T``
        exactly and the same perturbation bound applies with ``||E||_F``).

    Attributes
    ----------
    F : ndarray
    method : str
        The method actually used.
    stable : bool
        ``rho(F) < 1``.
    offset_norm : float
        ``||F - F_0||_F`` with ``F_0 = V diag(lam) V^T`` the matrix actually
        factorized (eigh method; the skew part ``||(F - F^T)/2||_F`` unless a
        warm-start basis was used; 0 otherwise).
    lam, V : ndarray or None
        Eigenvalues and orthonormal eigenvectors of ``F_0`` (eigh method).
    steps : int
        Number of squarings (doubling method).
    growth : float
        ``max_k ||F^(2^k)||_F / sqrt(m)`` over the doubling powers (``nan`` when none were formed).
    reason : str
        Why :attr:`method` was chosen (for example the growth that sent a non-normal ``F`` to
        ``"schur"``).

    Notes
    -----
    The eigh method solves the equations of ``F_0`` instead of ``F``; with
    ``s = ||F - F_0||_F`` and ``rho_0 = max|lam|`` the relative error this
    causes is at most ``(2 rho_0 + s) s / (1 - (rho_0 + s)^2)`` (derived in
    ``docs/theory/lyapunov_and_dare.md``), and the method is taken only when
    this bound, for the part of ``s`` beyond the backward error of ``eigh``,
    is at most :data:`EIGH_PERTURBATION_TOL`.

    Examples
    --------
    >>> import numpy as np
    >>> F = np.array([[0.6, 0.3], [-0.1, 0.2]])
    >>> s = LyapunovSolver(F)
    >>> s.method, s.stable
    ('doubling', True)
    >>> P = s.solve_left(np.eye(2))
    >>> bool(np.allclose(P, np.eye(2) + F.T @ P @ F))
    True
    """

    __slots__ = ("F", "method", "stable", "offset_norm", "lam", "V", "_inv_denom", "_powers", "steps",
                 "_rho", "_rho_is_exact", "growth", "reason", "_schur")

    def __init__(self, F: np.ndarray, *, method: str = "auto", basis: np.ndarray | None = None) -> None:
        if method not in _METHODS:
            raise InputError(f"unknown Lyapunov method {method!r}: choose one of {_METHODS}", culprit="method")
        F = _square(F)
        self.F = F
        self.offset_norm = 0.0
        self.lam = self.V = self._inv_denom = None
        self._powers: list[np.ndarray] = []
        self.steps = 0
        self._rho: float | None = None
        self._rho_is_exact = False
        self.growth = float("nan")
        self.reason = ""
        self._schur = None
        if method in ("auto", "eigh") and self._try_eigh(method == "eigh", basis):
            self.reason = "symmetric (or numerically symmetric) F"
            return
        if method in ("auto", "doubling") and self._try_doubling():
            if method == "auto" and self.growth > NONNORMAL_GROWTH:
                # stability is proved by the powers; their rounding errors (amplified by the transient
                # growth of a strongly non-normal F) would dominate the doubling sums
                self.method, self._powers, self.stable = "schur", [], True
                self.reason = (f"non-normal F: doubling powers grow to {self.growth:.3g} x sqrt(m) > "
                               f"{NONNORMAL_GROWTH:g} (stability proved by the powers)")
                return
            self.reason = f"{self.steps} squarings, power growth {self.growth:.3g} x sqrt(m)"
            return
        # schur: decide stability by eigenvalues, with the backward error of eigvals as margin
        self.method = "schur"
        self.reason = "forced" if method == "schur" else "doubling did not converge"
        self.stable = bool(self.spectral_radius + _eig_margin(F) < 1.0)

    # ------------------------------------------------------------- methods
    def _try_eigh(self, forced: bool, basis: np.ndarray | None) -> bool:
        F = self.F
        lam = V = None
        if basis is not None and basis.shape == F.shape:
            # warm start: F = V (diag(lam) + E) V^T exactly for the orthogonal V, E = off-diagonal part
            D = basis.T @ (F @ basis)
            lam = np.diagonal(D).copy()
            D.flat[:: D.shape[0] + 1] = 0.0
            s = _fro(D)
            if s <= 1e-12 * max(float(np.abs(lam).max()), _TINY):
                V = basis
            else:
                lam = None
        if V is None:
            s = 0.5 * _fro(F - F.T)
            if s > 1e-10 * max(_fro(F), _TINY) and not forced:
                return False
            lam, V = np.linalg.eigh(F if s == 0.0 else 0.5 * (F + F.T))
        rho0 = float(np.abs(lam).max()) if lam.size else 0.0
        bound_rho = rho0 + s + F.shape[0] * _EPS * rho0     # Bauer-Fike plus the backward error of eigh
        if s > 0.0:
            # relative error of P (and Xi) caused by replacing F with F_0 = V diag(lam) V^T:
            # ||dP|| / ||P|| <= (2 ||F_0|| + ||F - F_0||) ||F - F_0|| / (1 - ||F||^2); only the part of
            # ||F - F_0|| beyond the backward error of eigh itself (m eps ||F||) counts as extra error
            excess = max(0.0, s - F.shape[0] * _EPS * rho0)
            ok = bound_rho < 1.0 and (2 * rho0 + s) * excess / (1.0 - bound_rho ** 2) <= EIGH_PERTURBATION_TOL
            if not ok:
                if forced:
                    raise InputError(f"F is not symmetric enough for the eigh method (||F - F_0||_F = {s:.3g})",
                                     culprit="F")
                return False
        self.method = "eigh"
        self.offset_norm = s
        self.lam, self.V = lam, V
        self._rho = rho0
        self._rho_is_exact = s == 0.0
        if bound_rho < 1.0:
            self.stable = True
            self._inv_denom = 1.0 / (1.0 - np.multiply.outer(lam, lam))
        elif s == 0.0:
            self.stable = False
        else:  # not provably stable: eigenvalues of F itself decide
            self._rho = float(np.abs(np.linalg.eigvals(F)).max())
            self._rho_is_exact = True
            self.stable = bool(self._rho + _eig_margin(F) < 1.0)
        return True

    def _try_doubling(self) -> bool:
        F = self.F
        m = F.shape[0]
        A = F
        powers = []
        top = 0.0
        for k in range(DOUBLING_MAX_STEPS + 1):
            nrm = _fro(A)
            top = max(top, nrm)
            if nrm <= DOUBLING_TOL:
                self.method = "doubling"
                self.stable = True           # ||F^(2^k)||_2 <= ||F^(2^k)||_F < 1 implies rho(F) < 1
                self._powers = powers
                self.steps = k
                self.growth = top / max(np.sqrt(m), 1.0)
                return True
            if not np.isfinite(nrm) or nrm > 1e100 or abs(np.trace(A)) >= m:
                break                       # diverging: |tr F^(2^k)| >= m proves rho(F) >= 1
            powers.append(A)
            if k < DOUBLING_MAX_STEPS:
                A = A @ A
                if m >= FLUSH_FROM_DIM:
                    _flush_tiny(A)
        return False

    # ------------------------------------------------------------- queries
    @property
    def spectral_radius(self) -> float:
        """``rho(F)``: from the eigh factorization (within ``offset_norm``), the Schur form, or ``eigvals`` on demand."""
        if self._schur is not None and (self._rho is None or not self._rho_is_exact):
            self._rho = float(np.abs(np.diagonal(self._schur[0])).max()) if self.F.size else 0.0
            self._rho_is_exact = True
        if self._rho is None or (not self._rho_is_exact and self.method != "eigh"):
            F = self.F
            self._rho = float(np.abs(np.linalg.eigvals(F)).max()) if F.size else 0.0
            self._rho_is_exact = True
        return self._rho

    def _require_stable(self) -> None:
        if not self.stable and self.method != "schur":
            raise SolverError("rho(F) >= 1: the Lyapunov series diverges", spectral_radius=self.spectral_radius)

    # ------------------------------------------------------------- eigenbasis helpers (eigh method)
    def to_eigenbasis(self, X: np.ndarray) -> np.ndarray:
        """``V^T X V`` (eigh method)."""
        return self.V.T @ (X @ self.V)

    def from_eigenbasis(self, Xt: np.ndarray) -> np.ndarray:
        """``V Xt V^T`` (eigh method)."""
        return (self.V @ Xt) @ self.V.T

    def divide(self, Ct: np.ndarray) -> np.ndarray:
        """``Ct / (1 - lam_i lam_j)`` entrywise: the solution of either equation in the eigenbasis."""
        return Ct * self._inv_denom

    # ------------------------------------------------------------- solves
    def solve_left(self, M: np.ndarray) -> np.ndarray:
        """``P`` with ``P = M + F^T P F`` (symmetrized when ``M`` is symmetric)."""
        return self._solve(np.asarray(M, float), left=True)

    def solve_right(self, C: np.ndarray) -> np.ndarray:
        """``X`` with ``X = C + F X F^T``."""
        return self._solve(np.asarray(C, float), left=False)

    def _solve(self, C: np.ndarray, left: bool) -> np.ndarray:
        return self.solve_with_residual(C, left=left)[0]

    def solve_with_residual(self, C: np.ndarray, *, left: bool) -> tuple[np.ndarray, float | None]:
        """The solution of the left (``left=True``) or right equation and its relative residual.

        The residual is computed (and a doubling solution refined, at most
        twice, while it exceeds :data:`REFINE_RESIDUAL`) only by the doubling method; the other
        methods return ``None`` for it (use :func:`left_residual` /
        :func:`right_residual`).
        """
        self._require_stable()
        C = np.asarray(C, float)
        sym = np.array_equal(C, C.T)
        res = None
        if self.method == "eigh":
            X = self.from_eigenbasis(self.divide(self.to_eigenbasis(C)))
        elif self.method == "doubling":
            F = self.F
            X = self._doubling_sum(C, left)
            for refinements in range(3):          # at most two refinements; res is that of the X returned
                if sym:
                    X = _sym(X)
                R = (C + F.T @ (X @ F) - X) if left else (C + (F @ X) @ F.T - X)
                res = _rel(R, X)
                if res <= REFINE_RESIDUAL or refinements == 2:
                    break
                X = X + self._doubling_sum(R, left)
            return X, res
        else:
            if self._schur is None:
                self._schur = _complex_schur(self.F)
            X = _schur_stein(*self._schur, C, left)
        return (_sym(X) if sym else X), res

    def _doubling_sum(self, C: np.ndarray, left: bool) -> np.ndarray:
        X = C.copy()
        flush = X.shape[0] >= FLUSH_FROM_DIM
        for A in self._powers:
            X += (A.T @ (X @ A)) if left else ((A @ X) @ A.T)
            if flush:
                _flush_tiny(X)
        return X

    def solve_pair(self, M: np.ndarray, Psi: np.ndarray) -> "LyapunovPair":
        """Both equations at once, with residuals."""
        P, rP = self.solve_with_residual(M, left=True)
        Xi, rX = self.solve_with_residual(Psi, left=False)
        rP = left_residual(self.F, P, M) if rP is None else rP
        rX = right_residual(self.F, Xi, Psi) if rX is None else rX
        return LyapunovPair(P, Xi, rP, rX, self.method)


def _complex_schur(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(T, U)`` with ``F = U T U^H``, ``U`` unitary, ``T`` upper triangular (real Schur form, then
    ``scipy.linalg.rsf2csf``)."""
    T, Z = sla.schur(F, output="real")
    return sla.rsf2csf(T, Z)


def _schur_stein(T: np.ndarray, U: np.ndarray, C: np.ndarray, left: bool) -> np.ndarray:
    """Bartels-Stewart for the Stein equation in the complex Schur form ``F = U T U^H`` (real ``F``).

    Left (``X = C + F^T X F``): ``Y = U^H X U`` solves ``Y = C~ + T^H Y T``, column by column:
    ``(I - t_jj T^H) y_j = c~_j + T^H (Y[:, :j] t_{:j, j})``, a lower triangular solve.
    Right (``X = C + F X F^T``): ``Y = C~ + T Y T^H``, row by row from the last:
    ``(I - t_ii conj(T)) y_i^T = c~_i^T + conj(T) (Y[i+1:, :]^T t_{i, i+1:}^T)``, an upper
    triangular solve.  ``O(m^3)`` in all (``m`` solves of order ``m``); needs
    ``t_ii t_jj != 1`` (unique solution), which ``rho(F) < 1`` guarantees.
    """
    from scipy.linalg import solve_triangular

    m = T.shape[0]
    Ct = U.conj().T @ C @ U
    Y = np.zeros((m, m), dtype=complex)
    TH = np.ascontiguousarray(T.conj().T)
    L = np.empty((m, m), dtype=complex)
    diag = np.arange(m)
    if left:
        for j in range(m):
            rhs = Ct[:, j] + TH @ (Y[:, :j] @ T[:j, j])
            np.multiply(TH, -T[j, j], out=L)
            L[diag, diag] += 1.0
            Y[:, j] = solve_triangular(L, rhs, lower=True, check_finite=False)
    else:
        Tc = np.ascontiguousarray(T.conj())
        Yt = Y.T                                   # rows of Y as columns of a view
        for i in range(m - 1, -1, -1):
            rhs = Ct[i, :] + Tc @ (Yt[:, i + 1:] @ T[i, i + 1:])
            np.multiply(Tc, -T[i, i], out=L)
            L[diag, diag] += 1.0
            Y[i, :] = solve_triangular(L, rhs, lower=False, check_finite=False)
    return ((U @ Y) @ U.conj().T).real


def extended_precision_pair(F: np.ndarray, M: np.ndarray, Psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P, Xi)`` in ``numpy.longdouble`` by plain squared-Smith doubling: a slow, simple reference.

    ``P = M + F^T P F`` and ``Xi = Psi + F Xi F^T`` summed as
    ``P_{k+1} = P_k + (F^(2^k))^T P_k F^(2^k)`` in extended precision (64-bit
    mantissa on x86) until ``max|F^(2^k)| <= 1e-30``.  Meant for accuracy
    checks of the fast solvers, not for use in computations (no BLAS).

    Raises
    ------
    SolverError
        If the powers do not decay within 60 squarings (``rho(F) >= 1`` or too close to 1).

    >>> import numpy as np
    >>> P, Xi = extended_precision_pair(0.5 * np.eye(1), np.eye(1), np.eye(1))
    >>> float(P[0, 0]) == float(Xi[0, 0]) == 4 / 3
    True
    """
    L = np.longdouble
    Fk = np.asarray(F, dtype=L)
    P, Xi = np.array(M, dtype=L), np.array(Psi, dtype=L)
    for _ in range(60):
        if np.abs(Fk).max() <= 1e-30:
            return P, Xi
        P = P + Fk.T @ P @ Fk
        Xi = Xi + Fk @ Xi @ Fk.T
        Fk = Fk @ Fk
    raise SolverError("extended_precision_pair: the powers of F do not decay (rho(F) >= 1 or too close to 1)")


@dataclass(frozen=True)
class LyapunovPair:
    """Solutions of the two Lyapunov equations of one closed loop.

    Attributes
    ----------
    P, Xi : ndarray
        ``P = M + F^T P F`` and ``Xi = Psi + F Xi F^T``.
    residual_P, residual_Xi : float
        ``||M + F^T P F - P||_F / ||P||_F`` (and the same for ``Xi``), in floating point.
    method : str
        ``"eigh"`` (symmetric ``F``), ``"doubling"`` or ``"schur"``.
    """

    P: np.ndarray
    Xi: np.ndarray
    residual_P: float
    residual_Xi: float
    method: str


def solve_lyapunov_pair(F: np.ndarray, M: np.ndarray, Psi: np.ndarray, *, method: str = "auto") -> LyapunovPair:
    """Solve ``P = M + F^T P F`` and ``Xi = Psi + F Xi F^T`` with one factorization of ``F``.

    Parameters
    ----------
    F : (m, m) array with ``rho(F) < 1``
    M, Psi : (m, m) arrays
    method : {"auto", "eigh", "doubling", "schur"}
        See :class:`LyapunovSolver`.

    Returns
    -------
    LyapunovPair

    Raises
    ------
    SolverError
        If ``rho(F) >= 1`` (the series defining ``P`` and ``Xi`` diverge).

    Examples
    --------
    >>> import numpy as np
    >>> F = np.array([[0.2, 0.1], [0.1, -0.4]])
    >>> pair = solve_lyapunov_pair(F, np.eye(2), 2 * np.eye(2))
    >>> pair.method, pair.residual_P < 1e-14, pair.residual_Xi < 1e-14
    ('eigh', True, True)
    """
    solver = LyapunovSolver(F, method=method)
    if not solver.stable:
        raise SolverError(f"rho(F) = {solver.spectral_radius:.6g} >= 1: the Lyapunov series diverge",
                          spectral_radius=solver.spectral_radius)
    return solver.solve_pair(np.asarray(M, float), np.asarray(Psi, float))


def solve_lyapunov(F: np.ndarray, C: np.ndarray, *, transpose_left: bool = False) -> np.ndarray:
    """Solve ``X = C + F X F^T`` (or ``X = C + F^T X F`` with ``transpose_left=True``).

    For a Schur-stable ``F`` the fast methods of :class:`LyapunovSolver` are
    used; otherwise scipy's Schur method (the solution exists when no two
    eigenvalues satisfy ``lam_i lam_j = 1``).

    >>> import numpy as np
    >>> F = np.array([[0.5, 1.0], [0.0, 0.5]])
    >>> X = solve_lyapunov(F, np.eye(2), transpose_left=True)
    >>> bool(np.allclose(X, np.eye(2) + F.T @ X @ F))
    True
    """
    solver = LyapunovSolver(F)
    if not solver.stable:
        solver.method = "schur"
    return solver.solve_left(C) if transpose_left else solver.solve_right(C)


# ----------------------------------------------------------------------------- DARE
@dataclass(frozen=True)
class DareSolution:
    """Stabilizing solution of the DARE with its relative residual.

    Attributes
    ----------
    X : ndarray
    residual : float
        :func:`dare_residual` of ``X``.
    iterations : int
        Doubling iterations (0 for the closed form, -1 for scipy).
    method : str
        ``"scalar-eigh"``, ``"sda"`` or ``"scipy"``.
    """

    X: np.ndarray
    residual: float
    iterations: int
    method: str


def dare_residual(X: np.ndarray, A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> float:
    """``||Q + A^T X A - A^T X B (R + B^T X B)^{-1} B^T X A - X||_F / ||X||_F``.

    >>> import numpy as np
    >>> I = np.eye(1)
    >>> x = (1 + 5 ** 0.5) / 2     # x^2 = x + 1 solves the scalar DARE with a = b = q = r = 1
    >>> dare_residual(x * I, I, I, I, I) < 1e-15
    True
    """
    XB = X @ B
    G = R + B.T @ XB
    try:
        res = Q + A.T @ X @ A - (A.T @ XB) @ np.linalg.solve(G, XB.T @ A) - X
    except np.linalg.LinAlgError:      # R + B^T X B numerically singular: no usable candidate
        return float("inf")
    return _rel(res, X)


def scalar_dare(a: np.ndarray, b2r: float, q: float) -> np.ndarray:
    """The stabilizing solutions ``x > 0`` of the scalar DAREs ``x = q + a^2 x - a^2 x^2 g / (1 + g x)``.

    With ``g = b^2 / r`` this is ``g x^2 + (1 - a^2 - q g) x - q = 0``; the
    positive root is taken in the cancellation-free form.

    >>> float(scalar_dare(np.array([1.0]), 1.0, 1.0)[0]) == (1 + 5 ** 0.5) / 2
    True
    """
    a2 = np.asarray(a, float) ** 2
    g, q = float(b2r), float(q)
    beta = 1.0 - a2 - q * g
    disc = np.sqrt(beta * beta + 4.0 * g * q)
    with np.errstate(divide="ignore", invalid="ignore"):
        pos = 2.0 * q / (beta + disc)
        neg = (disc - beta) / (2.0 * g) if g > 0 else np.full_like(beta, np.inf)
    return np.where(beta >= 0, pos, neg)


def _scalar_structure(X: np.ndarray) -> float | None:
    """``c`` when ``X == c I`` exactly, else ``None``."""
    if X.shape[0] != X.shape[1]:
        return None
    c = float(X[0, 0]) if X.size else 0.0
    if np.count_nonzero(X) != np.count_nonzero(np.diag(X)) or not np.all(np.diag(X) == c):
        return None
    return c


def _dare_scalar_eigh(A, B, Q, R, eig=None) -> DareSolution | None:
    if not np.array_equal(A, A.T):
        return None
    q = _scalar_structure(Q)
    if q is None:
        return None
    G = B @ np.linalg.solve(R, B.T)
    g = float(np.mean(np.diag(G)))
    if np.abs(G - g * np.eye(G.shape[0])).max() > 1e-14 * abs(g):
        return None
    lam, V = np.linalg.eigh(A) if eig is None else eig
    x = scalar_dare(lam, g, q)
    if not np.all(np.isfinite(x)):
        return None
    X = _sym((V * x) @ V.T)
    return DareSolution(X, dare_residual(X, A, B, Q, R), 0, "scalar-eigh")


def _dare_sda(A, B, Q, R, tol, max_iter) -> DareSolution | None:
    n = A.shape[0]
    Ak = A.copy()
    Gk = _sym(B @ np.linalg.solve(R, B.T))
    Hk = Q.copy()
    I = np.eye(n)
    for k in range(1, max_iter + 1):
        W = I + Gk @ Hk
        try:
            # an explicit inverse and two products are faster than LU solves with 2n right-hand
            # sides (matrix products run at full BLAS speed); the result is checked by its residual
            Wi = sla.inv(W, overwrite_a=True, check_finite=False)
        except (ValueError, np.linalg.LinAlgError):
            return None
        _flush_tiny(Wi)
        WA, WG = Wi @ Ak, Wi @ Gk                                            # W^{-1} A_k, W^{-1} G_k
        H_new = _flush_tiny(_sym(Hk + Ak.T @ (Hk @ WA)))
        Gk = _flush_tiny(_sym(Gk + (Ak @ WG) @ Ak.T))
        Ak = _flush_tiny(Ak @ WA)
        delta = _fro(H_new - Hk) / max(_fro(H_new), _TINY)
        Hk = H_new
        if not np.isfinite(delta):
            return None
        if delta <= tol:
            return DareSolution(Hk, dare_residual(Hk, A, B, Q, R), k, "sda")
    return None


def solve_dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, *,
               tol: float = 1e-14, max_iter: int = 100, method: str = "auto",
               eig: tuple[np.ndarray, np.ndarray] | None = None) -> DareSolution:
    """Stabilizing solution of the discrete algebraic Riccati equation.

    ``X = Q + A^T X A - A^T X B (R + B^T X B)^{-1} B^T X A`` with
    ``rho(A - B (R + B^T X B)^{-1} B^T X A) < 1``.

    Methods, tried in this order by ``"auto"``:

    * ``"scalar-eigh"`` when ``A = A^T``, ``Q = q I`` and ``B R^{-1} B^T = g I``
      (the paper's systems): with ``A = V diag(a) V^T`` the solution is
      ``V diag(x(a_i)) V^T``, ``x`` the positive root of the scalar DARE
      (:func:`scalar_dare`);
    * ``"sda"``, structure-preserving doubling (Chu, Fan, Lin & Wang 2004):
      ``A_0 = A``, ``G_0 = B R^{-1} B^T``, ``H_0 = Q``, ``W_k = I + G_k H_k``,
      ``A_{k+1} = A_k W_k^{-1} A_k``, ``G_{k+1} = G_k + A_k W_k^{-1} G_k A_k^T``,
      ``H_{k+1} = H_k + A_k^T H_k W_k^{-1} A_k``; ``H_k`` increases to ``X``
      quadratically; stops when the relative change is at most ``tol``;
    * ``"scipy"``, ``scipy.linalg.solve_discrete_are``.

    A closed-form or doubling result whose residual exceeds ``1e-10`` is
    discarded in favour of the next method.

    Parameters
    ----------
    A : (m, m), B : (m, p), Q : (m, m) symmetric, R : (p, p) symmetric positive definite
    tol, max_iter : SDA stopping rule
    method : {"auto", "scalar-eigh", "sda", "scipy"}
    eig : (eigenvalues, eigenvectors), optional
        ``numpy.linalg.eigh(A)`` if already computed (used by ``"scalar-eigh"`` only).

    Returns
    -------
    DareSolution

    Raises
    ------
    SolverError
        If no method produces a solution.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.9, 0.3], [0.0, 1.1]]); B = np.eye(2)[:, :1] + 0.5; Q = np.eye(2); R = np.eye(1)
    >>> sol = solve_dare(A, B, Q, R)
    >>> sol.method, sol.residual < 1e-13
    ('sda', True)
    """
    if method not in ("auto", "scalar-eigh", "sda", "scipy"):
        raise InputError(f"unknown DARE method {method!r}", culprit="method")
    A = np.asarray(A, float); B = np.asarray(B, float); Q = np.asarray(Q, float); R = np.asarray(R, float)
    accept = 1e-10
    if method in ("auto", "scalar-eigh"):
        sol = _dare_scalar_eigh(A, B, Q, R, eig)
        if sol is not None and sol.residual <= accept:
            return sol
        if method == "scalar-eigh":
            raise SolverError("the scalar-eigh DARE method needs A = A^T, Q = q I and B R^{-1} B^T = g I")
    if method in ("auto", "sda"):
        sol = _dare_sda(A, B, Q, R, tol, max_iter)
        if sol is not None and (sol.residual <= accept or method == "sda"):
            return sol
        if method == "sda":
            raise SolverError("structure-preserving doubling did not converge")
    try:
        X = sla.solve_discrete_are(A, B, Q, R)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"DARE solver failed: {exc}") from exc
    X = _sym(X)
    return DareSolution(X, dare_residual(X, A, B, Q, R), -1, "scipy")


__all__ = ["LyapunovSolver", "LyapunovPair", "solve_lyapunov_pair", "solve_lyapunov", "extended_precision_pair",
           "left_residual", "relative_residual", "symmetrize",
           "right_residual", "DareSolution", "solve_dare", "dare_residual", "scalar_dare",
           "EIGH_PERTURBATION_TOL", "DOUBLING_TOL", "DOUBLING_MAX_STEPS", "REFINE_RESIDUAL", "FLUSH_RELATIVE",
           "FLUSH_FROM_DIM", "NONNORMAL_GROWTH"]
