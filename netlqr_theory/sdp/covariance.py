"""The centralized LQR problem as a semidefinite program (cvxpy models).

Two forms of the same convex problem are built here; both are Lagrange duals
of each other and their common value is ``C(K*)``.

**Covariance form** (variables ``Sigma = Sigma^T``, ``L = K Sigma``,
``Y = Y^T``; ``R = F^T F`` with ``F`` the upper Cholesky factor)::

    minimize    tr(Q Sigma) + tr(Y) + sigma0^2 tr R
    subject to  [[Sigma - Psi, A Sigma - B L], [(A Sigma - B L)^T, Sigma]]  >= 0   (Lyapunov LMI)
                [[Y, F L], [(F L)^T, Sigma]]                               >= 0   (cost LMI)

By Schur complements the Lyapunov LMI is ``Sigma >= Psi + A_K Sigma A_K^T``
with ``K = L Sigma^{-1}`` and ``A_K = A - B K`` (so ``K`` stabilizes and
``Sigma >= Xi_K``, ``sigma_K`` in the paper), and the cost LMI is
``Y >= F K Sigma K^T F^T``; the value is therefore at least
``tr((Q + K^T R K) Xi_K) + sigma0^2 tr R = C(K)``, with equality at
``Sigma = Xi_K``, ``L = K Xi_K``, ``Y = F K Xi_K K^T F^T``.

**Value form** (variable ``P = P^T``; the dual of the covariance form)::

    maximize    tr(P Psi) + sigma0^2 tr R
    subject to  M(P) = [[Q + A^T P A - P, A^T P B], [B^T P A, R + B^T P B]]  >= 0   (Bellman LMI)

For every symmetric ``P`` with ``M(P) >= 0`` and every stabilizing ``K``,
``C(K) - tr(P Psi) - sigma0^2 tr R = tr([I; -K]^T M(P) [I; -K] Xi_K) >= 0``
(derived here from ``equ:definition of P_K in Bellman equation`` and
``sigma_K``; see ``docs/sdp.md``), so the value form bounds ``C(K*)`` from
below and its optimum is the DARE solution.  Its multiplier
``Z = [[Sigma, -L^T], [-L, K Sigma K^T]]`` carries the optimal covariance
``Sigma = Xi_{K*}`` and ``L = K* Sigma``, so ``K_sdp = L Sigma^{-1}`` comes
from the value form as well.

The builders know nothing of graphs: they take matrices.  Solving (routes,
memory, subprocesses) lives in :mod:`netlqr_theory.sdp.routes`.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory.lqr import evaluate
>>> s = paper_system("line", n=3)
>>> m = build_covariance_sdp(s.A, s.B, s.Q, s.R, s.Psi)
>>> K = 0.5 * s.A; ev = evaluate(s, K)
>>> m.Sigma.value, m.L.value = ev.Xi, K @ ev.Xi
>>> direct = np.block([[ev.Xi - s.Psi, ev.closed_loop @ ev.Xi], [(ev.closed_loop @ ev.Xi).T, ev.Xi]])
>>> bool(np.allclose(m.lyapunov_lmi.value, direct))
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..display import summary_repr
from ..errors import InputError


def load_cvxpy():
    import cvxpy as cp

    return cp


def cholesky_factor(R: np.ndarray, name: str = "R") -> np.ndarray:
    """Upper factor ``F`` with ``F^T F = R`` (``R`` symmetric positive definite).

    >>> import numpy as np
    >>> R = np.array([[4.0, 2.0], [2.0, 3.0]])
    >>> F = cholesky_factor(R)
    >>> bool(np.allclose(F.T @ F, R) and F[1, 0] == 0.0)
    True
    """
    try:
        return np.linalg.cholesky(np.asarray(R, float)).T
    except np.linalg.LinAlgError:
        raise InputError(f"{name} must be positive definite for the SDP cost LMI", culprit=name) from None


def check_shapes(A, B, Q, R, Psi) -> tuple[int, int]:
    A, B, Q, R, Psi = (np.asarray(X, float) for X in (A, B, Q, R, Psi))
    d = A.shape[0]
    if A.shape != (d, d) or B.shape[0] != d or Q.shape != (d, d) or Psi.shape != (d, d):
        raise InputError(f"incompatible shapes A {A.shape}, B {B.shape}, Q {Q.shape}, Psi {Psi.shape}",
                         culprit="A")
    m = B.shape[1]
    if R.shape != (m, m):
        raise InputError(f"R must have shape ({m}, {m}), got {R.shape}", culprit="R")
    return d, m


@dataclass(frozen=True, eq=False)
class CovarianceModel:
    """The covariance-form SDP of the module docstring, as cvxpy objects.

    Attributes
    ----------
    problem : cvxpy.Problem
    Sigma, L, Y : cvxpy.Variable
        Shapes ``(d_x, d_x)``, ``(d_u, d_x)``, ``(d_u, d_u)``.
    lyapunov_lmi, cost_lmi : cvxpy.Expression
        The two block matrices constrained to be positive semidefinite.
    lyapunov_constraint, cost_constraint : cvxpy.Constraint
        The constraints; ``lyapunov_constraint.dual_value[:d_x, :d_x]`` is the
        dual ``P`` (the value-form variable).
    """

    __repr__ = summary_repr

    problem: object
    Sigma: object
    L: object
    Y: object
    lyapunov_lmi: object
    cost_lmi: object
    lyapunov_constraint: object
    cost_constraint: object


def build_covariance_sdp(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, Psi: np.ndarray,
                         sigma0: float = 0.0) -> CovarianceModel:
    """Build the covariance-form LQR SDP (module docstring) for the given matrices.

    Parameters
    ----------
    A : (d_x, d_x), B : (d_x, d_u), Q : (d_x, d_x), R : (d_u, d_u), Psi : (d_x, d_x)
    sigma0 : float
        Adds the constant ``sigma0^2 tr R`` to the objective.

    Returns
    -------
    CovarianceModel

    Examples
    --------
    >>> import numpy as np
    >>> m = build_covariance_sdp([[0.5]], [[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> m.lyapunov_lmi.shape, m.cost_lmi.shape
    ((2, 2), (2, 2))
    """
    cp = load_cvxpy()
    d, m = check_shapes(A, B, Q, R, Psi)
    A, B, Q, R, Psi = (np.asarray(X, float) for X in (A, B, Q, R, Psi))
    F = cholesky_factor(R)
    Sigma = cp.Variable((d, d), symmetric=True, name="Sigma")
    L = cp.Variable((m, d), name="L")
    Y = cp.Variable((m, m), symmetric=True, name="Y")
    off = A @ Sigma - B @ L
    lyap = cp.bmat([[Sigma - Psi, off], [off.T, Sigma]])
    FL = F @ L
    cost = cp.bmat([[Y, FL], [FL.T, Sigma]])
    c1 = lyap >> 0
    c2 = cost >> 0
    objective = cp.trace(Q @ Sigma) + cp.trace(Y) + float(sigma0) ** 2 * float(np.trace(R))
    problem = cp.Problem(cp.Minimize(objective), [c1, c2])
    return CovarianceModel(problem, Sigma, L, Y, lyap, cost, c1, c2)


@dataclass(frozen=True, eq=False)
class ValueModel:
    """The value-form SDP (Bellman LMI) of the module docstring.

    Attributes
    ----------
    problem : cvxpy.Problem
    P : cvxpy.Variable
        Shape ``(d_x, d_x)``, symmetric.
    bellman_lmi : cvxpy.Expression
        ``M(P)``, shape ``(d_x + d_u, d_x + d_u)``.
    bellman_constraint : cvxpy.Constraint
        Its multiplier is ``[[Sigma, -L^T], [-L, K Sigma K^T]]``.
    """

    __repr__ = summary_repr

    problem: object
    P: object
    bellman_lmi: object
    bellman_constraint: object


def bellman_matrix(P: np.ndarray, A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``M(P) = [[Q + A^T P A - P, A^T P B], [B^T P A, R + B^T P B]]`` in floating point.

    >>> import numpy as np
    >>> M = bellman_matrix(np.eye(1), [[0.5]], [[1.0]], [[1.0]], [[1.0]])
    >>> M.tolist()
    [[0.25, 0.5], [0.5, 2.0]]
    """
    P, A, B, Q, R = (np.asarray(X, float) for X in (P, A, B, Q, R))
    APB = A.T @ P @ B
    return np.block([[Q + A.T @ P @ A - P, APB], [APB.T, R + B.T @ P @ B]])


def build_value_sdp(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, Psi: np.ndarray,
                    sigma0: float = 0.0) -> ValueModel:
    """Build the value-form SDP ``max tr(P Psi) s.t. M(P) >= 0`` (module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> m = build_value_sdp([[0.5]], [[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> m.P.value = np.eye(1)
    >>> bool(np.allclose(m.bellman_lmi.value, bellman_matrix(np.eye(1), [[0.5]], [[1.0]], [[1.0]], [[1.0]])))
    True
    """
    cp = load_cvxpy()
    d, m = check_shapes(A, B, Q, R, Psi)
    A, B, Q, R, Psi = (np.asarray(X, float) for X in (A, B, Q, R, Psi))
    P = cp.Variable((d, d), symmetric=True, name="P")
    APB = A.T @ P @ B
    M = cp.bmat([[Q + A.T @ P @ A - P, APB], [APB.T, R + B.T @ P @ B]])
    c = M >> 0
    objective = cp.trace(P @ Psi) + float(sigma0) ** 2 * float(np.trace(R))
    problem = cp.Problem(cp.Maximize(objective), [c])
    return ValueModel(problem, P, M, c)


__all__ = ["CovarianceModel", "ValueModel", "build_covariance_sdp", "build_value_sdp", "bellman_matrix",
           "cholesky_factor", "check_shapes", "load_cvxpy"]
