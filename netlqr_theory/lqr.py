"""Exact LQR quantities of a controller ``K`` (floating point).

For a stabilizing ``K`` (``rho(A - B K) < 1``), with ``A_K = A - B K``:

* ``P_K = Q + K^T R K + A_K^T P_K A_K``  (``equ:definition of P_K in Bellman equation``),
* ``Xi_K = Psi + A_K Xi_K A_K^T``          (``sigma_K``; the stationary covariance),
* ``C(K) = tr(P_K Psi) + sigma0^2 tr(R) = tr((Q + K^T R K) Xi_K) + sigma0^2 tr(R)``,
* ``grad C(K) = 2 E_K Xi_K`` with ``E_K = (R + B^T P_K B) K - B^T P_K A``
  (``lem:policy gradient theorem``),
* the local costs ``C_i(K)`` with ``Q_i, R_i`` in place of ``Q, R`` and their
  gradients ``2 [(R_i + B^T P_K^i B) K - B^T P_K^i A] Xi_K``, where
  ``P_K^i = Q_i + K^T R_i K + A_K^T P_K^i A_K``; ``C = (1/n) sum_i C_i``.

Non-stabilizing controllers have ``C(K) = +inf`` (:func:`cost`) and no gradient
(:func:`gradient` raises :class:`~netlqr_theory.errors.UnstableControllerError`).

Speed.  Both Lyapunov equations of one ``K`` share one factorization
(:class:`~netlqr_theory.mateqn.LyapunovSolver`): one ``eigh`` when ``A_K`` is
symmetric (the paper's systems along the whole gradient path from ``K0 = 0``),
shared doubling powers otherwise; stability is decided by the same
factorization.  When ``A_K`` is symmetric the gradient is assembled in the
eigenbasis, and identity or diagonal ``B, Q, R, Psi`` (detected once per
system) are applied as scalings, not products.  Measured speed-ups:
``docs/theory/lyapunov_and_dare.md``.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.examples import paper_system
>>> sys = paper_system("line", n=5)
>>> ev = evaluate(sys, sys.K0)
>>> bool(np.isclose(ev.cost, ev.cost_via_xi))
True
>>> opt = optimal_controller(sys)
>>> bool(np.abs(gradient(sys, opt.K)).max() < 1e-10)
True
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from . import mateqn
from .errors import InputError, UnstableControllerError
from .lqr_structure import as_gain, closed_loop_of, eig_cost, eig_terms, stabilizing_solver, structure, times_Xt
from .system import NetworkedSystem

#: The old private name, still read by netlqr_theory.bounds.empirical.
_structure = structure


# ------------------------------------------------------------------ basic quantities
def closed_loop(system: NetworkedSystem, K: Any) -> np.ndarray:
    """``A - B K``, the closed-loop matrix ``A_K``.

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=3)
    >>> bool((closed_loop(sys, sys.K0) == sys.A).all())
    True
    """
    return closed_loop_of(system, structure(system), as_gain(system, K))


def spectral_radius(M: np.ndarray) -> float:
    """``rho(M) = max |lambda_i(M)|`` in floating point (``eigvalsh`` for symmetric ``M``).

    >>> import numpy as np
    >>> spectral_radius(np.array([[0.5, 1.0], [0.0, -2.0]]))
    2.0
    """
    M = np.asarray(M, float)
    if M.size == 0:
        return 0.0
    if np.array_equal(M, M.T):
        return float(np.abs(np.linalg.eigvalsh(M)).max())
    return float(np.abs(np.linalg.eigvals(M)).max())


def is_stabilizing(system: NetworkedSystem, K: Any) -> bool:
    """Floating-point test ``rho(A - B K) < 1`` (certified test: :mod:`netlqr_theory.certify`).

    Decided by the same factorization that solves the Lyapunov equations
    (:class:`~netlqr_theory.mateqn.LyapunovSolver`), so no separate
    eigendecomposition is needed when ``K`` stabilizes.

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("cycle", n=5)
    >>> is_stabilizing(sys, sys.K0), is_stabilizing(sys, sys.K0 - 1.0)
    (True, False)
    """
    K = as_gain(system, K)
    st = structure(system)
    return st.solver(closed_loop_of(system, st, K)).stable


def closed_loop_solver(system: NetworkedSystem, K: Any) -> mateqn.LyapunovSolver:
    """The prepared :class:`~netlqr_theory.mateqn.LyapunovSolver` of ``A_K = A - B K``.

    Use it to solve further Lyapunov equations of the same closed loop (for
    example ``P_K^i`` for many local costs) at the price of one solve each.

    Raises
    ------
    UnstableControllerError
        If ``rho(A - B K) >= 1``.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("grid", n=3)
    >>> s = closed_loop_solver(sys, sys.K0)
    >>> P1 = s.solve_left(sys.local_Q[0])
    >>> bool(np.allclose(P1, sys.local_Q[0] + sys.A.T @ P1 @ sys.A))
    True
    """
    K = as_gain(system, K)
    return stabilizing_solver(system, structure(system), K)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Every exact quantity of one stabilizing controller.

    Attributes
    ----------
    K, closed_loop : ndarray
        ``K`` and ``A_K = A - B K``.
    spectral_radius : float
        ``rho(A - B K)`` (a property: free on the eigh path, one ``eigvals`` on
        first access otherwise).
    spectral_radius_computed : float or None
        ``rho(A - B K)`` if already known, else ``None`` (a property that never computes it).
    P, Xi : ndarray
        ``P_K`` and ``Xi_K``.
    cost : float
        ``tr(P_K Psi) + sigma0^2 tr R``.
    cost_via_xi : float
        ``tr((Q + K^T R K) Xi_K) + sigma0^2 tr R`` (must agree with ``cost``).
    E : ndarray
        ``E_K = (R + B^T P_K B) K - B^T P_K A``.
    gradient : ndarray
        ``grad C(K) = 2 E_K Xi_K``.
    residual_P, residual_Xi : float
        Relative Lyapunov residuals (:func:`netlqr_theory.mateqn.left_residual`,
        :func:`~netlqr_theory.mateqn.right_residual`) with the exact ``A_K``.
    method, solver_reason : str
        The Lyapunov solver that ran (``"eigh"``, ``"doubling"``, ``"schur"``) and why it was chosen
        (:attr:`netlqr_theory.mateqn.LyapunovSolver.reason`; ``"schur"`` for a non-normal ``A_K``).

    solver : LyapunovSolver
        A prepared solver of ``A_K`` for further equations of the same closed loop (a property: built
        on first access and then kept).  The evaluation does not keep the factorization used by
        :func:`evaluate` (doubling powers or eigenvectors): storing many costs only their matrices.
    """

    K: np.ndarray
    closed_loop: np.ndarray
    P: np.ndarray
    Xi: np.ndarray
    cost: float
    cost_via_xi: float
    E: np.ndarray
    gradient: np.ndarray
    residual_P: float
    residual_Xi: float
    method: str
    _rho: float | None = field(default=None, repr=False)
    _solver: mateqn.LyapunovSolver | None = field(default=None, repr=False)
    solver_reason: str = ""

    @property
    def spectral_radius(self) -> float:
        if self._rho is None:
            object.__setattr__(self, "_rho", spectral_radius(self.closed_loop))
        return self._rho

    @property
    def spectral_radius_computed(self) -> float | None:
        """``rho(A - B K)`` if it is already known (the eigh path, or ``spectral_radius`` read before),
        else ``None``; never computes it."""
        return self._rho

    @property
    def solver(self) -> mateqn.LyapunovSolver:
        if self._solver is None:
            object.__setattr__(self, "_solver", mateqn.LyapunovSolver(self.closed_loop))
        return self._solver


def evaluate(system: NetworkedSystem, K: Any) -> Evaluation:
    """Solve both Lyapunov equations of ``K`` and return every derived quantity.

    Parameters
    ----------
    system : NetworkedSystem
    K : (d_u, d_x) array

    Returns
    -------
    Evaluation

    Raises
    ------
    InputError
        ``K`` of the wrong shape or with non-finite entries.
    UnstableControllerError
        If ``rho(A - B K) >= 1`` (a Lyapunov "solution" would be meaningless).

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("grid", n=3)
    >>> ev = evaluate(sys, 0.2 * sys.A)
    >>> bool(np.isclose(ev.cost, ev.cost_via_xi)), ev.residual_P < 1e-13, ev.spectral_radius < 1
    (True, True, True)
    """
    return evaluate_with_products(system, K)[0]


class ResidualProducts(NamedTuple):
    """The floating products the residuals of an eigh-path :func:`evaluate` were computed from.

    ``PF = P @ F``, ``FtPF = F.T @ PF``, ``FXiFt = (F @ Xi) @ F.T``: each a plain ``numpy`` matmul of
    exactly ``ev.P``, ``ev.closed_loop``, ``ev.Xi``; ``M = Q + K.T @ (R K)`` (``R K`` is ``K`` itself
    when ``R = I``).  Fresh arrays that the evaluation does not keep:
    :func:`netlqr_theory.certify.certified_evaluation` bounds their rounding errors instead of
    computing them again.
    """

    PF: np.ndarray
    FtPF: np.ndarray
    FXiFt: np.ndarray
    M: np.ndarray


def evaluate_with_products(system: NetworkedSystem, K: Any) -> tuple[Evaluation, ResidualProducts | None]:
    """:func:`evaluate`, plus the :class:`ResidualProducts` its residuals were computed from (eigh path;
    ``None`` on the other paths, whose solvers form their residuals internally).

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("grid", n=3)
    >>> ev, prod = evaluate_with_products(sys, 0.2 * sys.A)
    >>> ev.method, bool(np.array_equal(prod.PF, ev.P @ ev.closed_loop))
    ('eigh', True)
    """
    K = as_gain(system, K)
    st = structure(system)
    s = stabilizing_solver(system, st, K)
    F = s.F
    M = st.Q.X + K.T @ st.R.left(K)
    if s.method == "eigh":
        t = eig_terms(system, st, K, s, gradient=True)
        c1, c2 = eig_cost(t, st, system.sigma0)
        P = mateqn.symmetrize(s.from_eigenbasis(t.Pt))
        Xi = mateqn.symmetrize((s.V * t.xd) @ s.V.T if t.xd is not None else s.from_eigenbasis(t.Xt))
        E = t.Y @ s.V.T
        G = 2.0 * (times_Xt(t.Y, t) @ s.V.T)
        # mateqn.left_residual / right_residual, with their products kept for the certification
        PF = P @ F
        FtPF = F.T @ PF
        FXiFt = (F @ Xi) @ F.T
        rP = mateqn.relative_residual(M + FtPF - P, P)
        rX = mateqn.relative_residual(system.Psi + FXiFt - Xi, Xi)
        products = ResidualProducts(PF, FtPF, FXiFt, M)
    else:
        products = None
        P, rP = s.solve_with_residual(M, left=True)
        Xi, rX = s.solve_with_residual(system.Psi, left=False)
        rP = mateqn.left_residual(F, P, M) if rP is None else rP
        rX = mateqn.right_residual(F, Xi, system.Psi) if rX is None else rX
        noise = system.sigma0 ** 2 * st.trR
        c1 = float(np.sum(P * system.Psi)) + noise
        c2 = float(np.sum(M * Xi)) + noise
        E = st.R.left(K) - st.B.tleft(P @ F)
        G = 2.0 * (E @ Xi)
    rho = s.spectral_radius if s.method == "eigh" else None     # free on the eigh path, lazy otherwise
    return Evaluation(K, F, P, Xi, c1, c2, E, G, rP, rX, s.method, rho, solver_reason=s.reason), products


def lyapunov_pair_for(system: NetworkedSystem, K: Any) -> mateqn.LyapunovPair:
    """``P_K`` and ``Xi_K`` with their residuals, and nothing else.

    Raises
    ------
    UnstableControllerError
        If ``rho(A - B K) >= 1``.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=4)
    >>> pair = lyapunov_pair_for(sys, sys.K0)
    >>> bool(np.allclose(pair.Xi, sys.Psi + sys.A @ pair.Xi @ sys.A.T))
    True
    """
    K = as_gain(system, K)
    st = structure(system)
    s = stabilizing_solver(system, st, K)
    return s.solve_pair(st.Q.X + K.T @ st.R.left(K), system.Psi)


def reference_gradient(system: NetworkedSystem, K: Any) -> np.ndarray:
    """``grad C(K)`` in extended precision: a slow, simple reference for accuracy checks.

    ``P_K`` and ``Xi_K`` by :func:`netlqr_theory.mateqn.extended_precision_pair`
    (plain doubling in ``numpy.longdouble``, no BLAS), then
    ``2 [(R + B^T P_K B) K - B^T P_K A] Xi_K`` in the same precision, rounded to
    binary64 at the end.  About ``1e3`` times slower than :func:`gradient`.

    Raises
    ------
    SolverError
        If ``rho(A - B K)`` is not clearly below 1.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=6)
    >>> G, Gr = gradient(sys, sys.K0), reference_gradient(sys, sys.K0)
    >>> bool(np.abs(G - Gr).max() <= 1e-13 * np.abs(Gr).max())
    True
    """
    K = as_gain(system, K)
    L = np.longdouble
    A, B, Q, R = (np.asarray(X, dtype=L) for X in (system.A, system.B, system.Q, system.R))
    KL = np.asarray(K, dtype=L)
    P, Xi = mateqn.extended_precision_pair(A - B @ KL, Q + KL.T @ R @ KL, np.asarray(system.Psi, dtype=L))
    return (2 * ((R + B.T @ P @ B) @ KL - B.T @ P @ A) @ Xi).astype(float)


def cost(system: NetworkedSystem, K: Any) -> float:
    """``C(K) = tr(P_K Psi) + sigma0^2 tr R``; ``+inf`` when ``K`` does not stabilize.

    Only ``P_K`` is computed (on the eigh path, only its eigenbasis form).

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("cycle", n=6)
    >>> cost(sys, 100 * sys.K0 + 10) == float("inf")
    True
    """
    K = as_gain(system, K)
    st = structure(system)
    try:
        s = stabilizing_solver(system, st, K)
    except UnstableControllerError:
        return float("inf")
    if s.method == "eigh":
        return eig_cost(eig_terms(system, st, K, s, gradient=False), st, system.sigma0)[0]
    P = s.solve_left(st.Q.X + K.T @ st.R.left(K))
    return float(np.sum(P * system.Psi)) + system.sigma0 ** 2 * st.trR


def gradient(system: NetworkedSystem, K: Any) -> np.ndarray:
    """``grad C(K) = 2 E_K Xi_K`` (``lem:policy gradient theorem``), shape ``(d_u, d_x)``.

    ``E_K = (R + B^T P_K B) K - B^T P_K A = R K - B^T P_K A_K``.

    Raises
    ------
    UnstableControllerError
        If ``rho(A - B K) >= 1``.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=4)
    >>> ev = evaluate(sys, sys.K0)
    >>> G = gradient(sys, sys.K0)
    >>> bool(np.allclose(G, 2 * ((sys.R + sys.B.T @ ev.P @ sys.B) @ sys.K0 - sys.B.T @ ev.P @ sys.A) @ ev.Xi))
    True
    """
    K = as_gain(system, K)
    st = structure(system)
    s = stabilizing_solver(system, st, K)
    if s.method == "eigh":
        t = eig_terms(system, st, K, s, gradient=True)
        return 2.0 * (times_Xt(t.Y, t) @ s.V.T)
    F = s.F
    P = s.solve_left(st.Q.X + K.T @ st.R.left(K))
    Xi = s.solve_right(system.Psi)
    E = st.R.left(K) - st.B.tleft(P @ F)
    return 2.0 * (E @ Xi)


def projected_gradient(system: NetworkedSystem, K: Any, r: float) -> np.ndarray:
    """``P_{M^r}(grad C(K))`` (``equ:def of K'``).

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=5)
    >>> G = projected_gradient(sys, sys.K0, 1)
    >>> float(abs(G[0, 4]))
    0.0
    """
    return system.project(gradient(system, K), r)


def in_sublevel_set(system: NetworkedSystem, K: Any, level: float, r: float | None = None) -> bool:
    """Membership in ``S_level = {K : rho(A - BK) < 1, C(K) < level, K in M^r}`` (``corollary:K' Stabilizing``).

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=5)
    >>> c0 = cost(sys, sys.K0)
    >>> in_sublevel_set(sys, sys.K0, c0 + 1, r=0), in_sublevel_set(sys, sys.K0, c0)
    (True, False)
    """
    K = as_gain(system, K)
    if r is not None and np.any(np.where(system.mask(r), 0.0, K) != 0):
        return False
    return cost(system, K) < level


# ---------------------------------------------------------------- local costs
@dataclass(frozen=True, eq=False)
class LocalEvaluation:
    """Local costs ``C_i(K)``, local value matrices ``P_K^i`` and local gradients.

    Attributes
    ----------
    costs : (n,) ndarray
        ``C_i(K) = tr(P_K^i Psi) + sigma0^2 tr R_i``.
    P : tuple of ndarray
        ``P_K^i = Q_i + K^T R_i K + A_K^T P_K^i A_K``.
    gradients : tuple of ndarray
        ``grad C_i(K) = 2 [(R_i + B^T P_K^i B) K - B^T P_K^i A] Xi_K``.
    Xi : ndarray
        ``Xi_K``.
    """

    costs: np.ndarray              # (n,)
    P: tuple[np.ndarray, ...]       # P_K^i
    gradients: tuple[np.ndarray, ...]
    Xi: np.ndarray


def _local(system: NetworkedSystem, K: Any, *, with_P: bool, with_gradients: bool):
    K = as_gain(system, K)
    st = structure(system)
    s = stabilizing_solver(system, st, K)
    sup = st.local_supports(system)
    noise = system.sigma0 ** 2
    costs, Ps, grads = [], [], []
    if s.method == "eigh":
        V, lam = s.V, s.lam
        t = eig_terms(system, st, K, s, gradient=True)
        Xi = mateqn.symmetrize((V * t.xd) @ V.T if t.xd is not None else s.from_eigenbasis(t.Xt))
        for xi, Qs, ui, Rs, trRi in sup:
            Vx = V[xi]
            KVu = t.KV[ui]
            RKVu = Rs @ KVu
            Mt = Vx.T @ (Qs @ Vx) + KVu.T @ RKVu            # V^T (Q_i + K^T R_i K) V, from supports
            Pt = s.divide(Mt)
            c = st.Psi.c * float(np.trace(Pt)) if t.xd is not None else float(np.sum(Pt * t.Psit))
            costs.append(c + noise * trRi)
            if with_P:
                Ps.append(mateqn.symmetrize(s.from_eigenbasis(Pt)))
            if with_gradients:
                Y = -(t.BV @ Pt) * lam
                Y[ui] += RKVu                                 # (R_i K - B^T P_i A_K) V
                grads.append(2.0 * (times_Xt(Y, t) @ V.T))
    else:
        F = s.F
        Xi = s.solve_right(system.Psi)
        for xi, Qs, ui, Rs, trRi in sup:
            Ku = K[ui]
            RKu = Rs @ Ku
            Mi = Ku.T @ RKu                           # Q_i + K^T R_i K from the supports of Q_i, R_i
            Mi[np.ix_(xi, xi)] += Qs
            Pi = s.solve_left(Mi)
            costs.append(float(np.sum(Pi * system.Psi)) + noise * trRi)
            if with_P:
                Ps.append(Pi)
            if with_gradients:
                Ei = -st.B.tleft(Pi @ F)
                Ei[ui] += RKu                          # E_i = R_i K - B^T P_i A_K
                grads.append(2.0 * (Ei @ Xi))
    return np.array(costs), tuple(Ps), tuple(grads), Xi


def local_evaluation(system: NetworkedSystem, K: Any) -> LocalEvaluation:
    """``C_i(K)``, ``P_K^i`` and ``grad C_i(K)`` for every agent, sharing one factorization of ``A_K``.

    ``(1/n) sum_i C_i(K) = C(K)`` and ``(1/n) sum_i grad C_i = grad C``.

    Raises
    ------
    UnstableControllerError
        If ``rho(A - B K) >= 1``.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=4)
    >>> loc = local_evaluation(sys, sys.K0)
    >>> bool(np.isclose(loc.costs.mean(), cost(sys, sys.K0)))
    True
    >>> bool(np.allclose(sum(loc.gradients) / sys.n, gradient(sys, sys.K0)))
    True
    """
    c, P, g, Xi = _local(system, K, with_P=True, with_gradients=True)
    return LocalEvaluation(c, P, g, Xi)


def local_costs(system: NetworkedSystem, K: Any) -> np.ndarray:
    """``[C_1(K), ..., C_n(K)]`` (no ``P_K^i`` is formed on the eigh path).

    Raises
    ------
    UnstableControllerError
        If ``rho(A - B K) >= 1``.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("cycle", n=5)
    >>> bool(np.isclose(local_costs(sys, sys.K0).mean(), cost(sys, sys.K0)))
    True
    """
    return _local(system, K, with_P=False, with_gradients=False)[0]


def local_gradients(system: NetworkedSystem, K: Any) -> tuple[np.ndarray, ...]:
    """``(grad C_1(K), ..., grad C_n(K))`` without forming the ``P_K^i`` on the eigh path.

    Raises
    ------
    UnstableControllerError
        If ``rho(A - B K) >= 1``.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("cycle", n=5)
    >>> bool(np.allclose(np.mean(local_gradients(sys, 0.1 * sys.A), axis=0), gradient(sys, 0.1 * sys.A)))
    True
    """
    return _local(system, K, with_P=False, with_gradients=True)[2]


# ------------------------------------------------------------------ Q functions
@dataclass(frozen=True, eq=False)
class QuadraticQ:
    """A Q-function ``Q(x, u) = [x; u]^T H [x; u] + offset``.

    ``H = [[Q + A^T P A, A^T P B], [B^T P A, R + B^T P B]]`` and
    ``offset = -tr(P Xi) - sigma0^2 tr(R + P B B^T)`` (Section III-B, Proposition 3.1
    of Yang et al. 2019), with the local ``Q_i, R_i, P^i`` for ``Q_K^i``.
    """

    H: np.ndarray
    offset: float
    d_x: int

    def __call__(self, x: np.ndarray, u: np.ndarray) -> float:
        z = np.concatenate([np.ravel(x), np.ravel(u)])
        return float(z @ self.H @ z + self.offset)


def _q_of(system: NetworkedSystem, P: np.ndarray, Xi: np.ndarray, Qm: np.ndarray, Rm: np.ndarray) -> QuadraticQ:
    A, B = system.A, system.B
    H = np.block([[Qm + A.T @ P @ A, A.T @ P @ B], [B.T @ P @ A, Rm + B.T @ P @ B]])
    H = 0.5 * (H + H.T)
    offset = -float(np.sum(P * Xi)) - system.sigma0 ** 2 * float(np.trace(Rm) + np.trace(P @ B @ B.T))
    return QuadraticQ(H, offset, system.d_x)


def q_function(system: NetworkedSystem, K: Any) -> QuadraticQ:
    """The global relative action-value function ``Q_K`` (``equ: definition of Q_K globally 1``).

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=3)
    >>> qf = q_function(sys, sys.K0)
    >>> ev = evaluate(sys, sys.K0)
    >>> x = np.ones(3)     # E_u Q(x, u) = x^T P x - tr(P Xi) for u = -K x when sigma0 = 0
    >>> bool(np.isclose(qf(x, -sys.K0 @ x), x @ ev.P @ x - np.sum(ev.P * ev.Xi)))
    True
    """
    ev = evaluate(system, K)
    return _q_of(system, ev.P, ev.Xi, system.Q, system.R)


def local_q_function(system: NetworkedSystem, K: Any, i: int) -> QuadraticQ:
    """The localized ``Q_K^i`` of agent ``i`` (local costs ``Q_i, R_i`` and ``P_K^i``).

    Raises
    ------
    InputError
        If agent ``i`` does not exist.
    UnstableControllerError
        If ``rho(A - B K) >= 1``.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=3)
    >>> qs = [local_q_function(sys, sys.K0, i) for i in range(3)]
    >>> bool(np.allclose(sum(q.H for q in qs) / 3, q_function(sys, sys.K0).H))
    True
    """
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < system.n:
        raise InputError(f"agent {i!r} does not exist (agents are 0..{system.n - 1})", culprit="i")
    ev = evaluate(system, K)
    Kx = ev.K
    Pi = stabilizing_solver(system, structure(system), Kx).solve_left(system.local_Q[i] + Kx.T @ system.local_R[i] @ Kx)
    return _q_of(system, Pi, ev.Xi, system.local_Q[i], system.local_R[i])


# ----------------------------------------------------------- the optimum (DARE)
@dataclass(frozen=True, eq=False)
class OptimalController:
    """The centralized optimum ``K* = (R + B^T P B)^{-1} B^T P A`` from the DARE.

    Attributes
    ----------
    K : ndarray
    P : ndarray
        The stabilizing DARE solution (equal to ``P_{K*}``).
    cost : float
        ``C(K*)`` from the exact Lyapunov evaluation of ``K``.
    spectral_radius : float
        ``rho(A - B K*)``.
    riccati_residual : float
        Relative DARE residual of ``P``.
    stabilizing : bool
    evaluation : Evaluation
    method : str
    """

    K: np.ndarray
    P: np.ndarray
    cost: float
    spectral_radius: float
    riccati_residual: float
    stabilizing: bool
    evaluation: Evaluation
    method: str


def optimal_controller(system: NetworkedSystem) -> OptimalController:
    """Solve the DARE and evaluate ``K*`` exactly.

    Raises
    ------
    UnstableControllerError
        If the computed ``K*`` does not stabilize (the DARE solve failed).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("tree", n=3)
    >>> opt = optimal_controller(sys)
    >>> opt.stabilizing, opt.riccati_residual < 1e-13, opt.cost <= cost(sys, sys.K0)
    (True, True, True)
    """
    # the eigen-decomposition of a symmetric A serves the closed-form DARE and the evaluations
    sol = mateqn.solve_dare(system.A, system.B, system.Q, system.R, eig=structure(system).a_eigh())
    P = sol.X
    A, B, R = system.A, system.B, system.R
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    ev = evaluate(system, K)
    rho = ev.spectral_radius
    return OptimalController(K, P, ev.cost, rho, sol.residual, rho < 1, ev, sol.method)


def open_loop_spectral_radius(system: NetworkedSystem) -> float:
    """``rho(A)`` in floating point, from the eigen-decomposition of a symmetric ``A`` that the
    evaluations and the DARE share (computed once per system), else :func:`spectral_radius`.

    >>> from netlqr_theory.examples import paper_system
    >>> round(open_loop_spectral_radius(paper_system("line", n=5)), 12) == round(spectral_radius(paper_system("line", n=5).A), 12)
    True
    """
    eig = structure(system).a_eigh()
    if eig is not None:
        return float(np.abs(eig[0]).max()) if eig[0].size else 0.0
    return spectral_radius(system.A)


__all__ = [
    "closed_loop", "spectral_radius", "open_loop_spectral_radius", "is_stabilizing", "closed_loop_solver", "Evaluation", "evaluate",
    "ResidualProducts", "evaluate_with_products",
    "lyapunov_pair_for", "cost", "gradient", "reference_gradient", "projected_gradient", "in_sublevel_set", "LocalEvaluation",
    "local_evaluation", "local_costs", "local_gradients", "QuadraticQ", "q_function", "local_q_function",
    "OptimalController", "optimal_controller",
]
