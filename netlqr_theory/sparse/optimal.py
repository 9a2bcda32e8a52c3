"""``K*`` with sparse iterates (Newton–Kleinman with truncation) and a certified bracket of ``C(K*)``.

Newton–Kleinman (Kleinman 1968; Hewer 1971 for discrete time): from a stabilizing ``K_0``,
``K_{j+1} = (R + B^T P_j B)^{-1} B^T P_j A`` with ``P_j = P_{K_j}``; every iterate stabilizes and
the convergence is quadratic.  Here ``P_j`` is the sparse engine's truncated center and the linear
system is solved by conjugate gradients on matrices (``R + B^T P B`` is symmetric positive definite;
CG in the Frobenius inner product is CG on the Kronecker form), truncating the iterates.

Certificate (derived here; ``docs/theory/sparse_certification.md``), for the final iterate ``K~``:

* upper: ``C(K*) <= C(K~)`` since ``K*`` minimizes ``C`` over the stabilizing gains, and ``K~`` is
  proven stabilizing with a certified cost enclosure;
* lower (gradient domination, Fazel et al. 2018, Lemma 11, with ``Sigma_0 = Psi``):
  ``C(K~) - C(K*) <= tr(Xi_{K*} E^T (R + B^T P_{K~} B)^{-1} E) <= tr(Xi_{K*}) ||E||_2^2 / lambda_min(R)``
  (the first step is the proof of that lemma before its last inequality), and
  ``tr(Xi_{K*}) <= (C(K*) - sigma0^2 tr R) / lambda_min(Q) <= (C(K~) - sigma0^2 tr R) / lambda_min(Q)``;
  also ``C(K*) >= tr(Q Psi) + sigma0^2 tr R`` (``P_{K*} >= Q``).  The larger lower bound is kept.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory.lqr import optimal_controller
>>> from netlqr_theory.sparse import SparseSettings
>>> sys = paper_system("line", n=40)
>>> opt = sparse_optimal_controller(sys, settings=SparseSettings(max_fill=1.0))
>>> opt.bracket.certified and bool(opt.bracket.contains(optimal_controller(sys).cost))
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import scipy.sparse as sp

from ..certify.enclosure import Enclosure, add_down, add_up, div_up, mul_up
from ..display import summary_repr
from ..system import NetworkedSystem
from .data import sparse_data
from .evaluation import (SparseCertifiedEvaluation, SparseSettings, closed_loop, sparse_certified_evaluation, stage_cost,
                         trace_product)
from .stein import solve_stein
from .matrices import abs_norm2_upper, as_csr, max_abs, truncate


@dataclass(frozen=True, eq=False)
class SparseOptimalController:
    """A truncated ``K~ ~ K*`` with a certified bracket of ``C(K*)``.

    Attributes
    ----------
    K : csr_array
        The final iterate ``K~`` (proven stabilizing when ``evaluation.stable``).
    bracket : Enclosure
        ``[lower, upper]`` containing ``C(K*)``.
    evaluation : SparseCertifiedEvaluation
        The certified evaluation of ``K~``.
    iterations : int
    costs : tuple of float
        ``C(K_j)`` (floating estimates) along the iteration.
    step : float
        ``max |K_{j+1} - K_j|`` of the last step.
    reason : str or None
    """

    __repr__ = summary_repr

    K: sp.csr_array
    bracket: Enclosure
    evaluation: SparseCertifiedEvaluation
    iterations: int
    costs: tuple[float, ...]
    step: float
    reason: str | None = None
    method: str = "Newton-Kleinman (truncated), gradient-domination bracket"
    stats: dict = field(default_factory=dict)


#: Truncation threshold of the first Newton iterates (refined as the steps shrink).
COARSE_THRESHOLD = 1e-4


def _inner(X: sp.csr_array, Y: sp.csr_array) -> float:
    return float(X.multiply(Y).sum())


def matrix_cg(S: sp.csr_array, N: sp.csr_array, X0: sp.csr_array, *, threshold: float, tol: float,
              max_iter: int = 200) -> sp.csr_array:
    """Solve ``S X = N`` (``S`` symmetric positive definite) by CG on matrices, truncating the iterates."""
    X = X0
    Rr = sp.csr_array(N - S @ X)
    scale = max(max_abs(N), 1e-300)
    D = Rr
    rr = _inner(Rr, Rr)
    for _ in range(max_iter):
        if max_abs(Rr) <= tol * scale:
            break
        SD = sp.csr_array(S @ D)
        alpha = rr / _inner(D, SD)
        X = sp.csr_array(X + alpha * D)
        X, _, _ = truncate(X, threshold * max_abs(X), bounds=False)
        Rr = sp.csr_array(Rr - alpha * SD)
        Rr, _, _ = truncate(Rr, 0.01 * threshold * scale, bounds=False)
        rr_new = _inner(Rr, Rr)
        D = sp.csr_array(Rr + (rr_new / rr) * D)
        D, _, _ = truncate(D, 0.01 * threshold * scale, bounds=False)
        rr = rr_new
    return X


def optimal_cost_bracket_sparse(system: NetworkedSystem, ev: SparseCertifiedEvaluation) -> Enclosure:
    """The certified bracket of ``C(K*)`` from the certified evaluation of one stabilizing ``K~`` (module docstring)."""
    if not (ev.stable and ev.cost.certified and ev.E.certified):
        return Enclosure.undecided(ev.cost.estimate, ev.reason or "K~ not certified")
    data = sparse_data(system)
    upper = ev.cost.hi
    tq, eq = trace_product(data.Q, data.Psi)
    weak = add_down(add_down(tq, -eq), data.noise.lo)
    lower = weak
    how = "P* >= Q"
    if data.q_lower > 0 and data.r_lower > 0:
        xi_star = div_up(add_up(upper, -data.noise.lo), data.q_lower)
        # tr(Xi* W) <= tr(Xi*) ||W||_2 with W = E^T (R + B^T P B)^{-1} E, ||W||_2 <= ||E||_2^2 / lambda_min(R)
        e = add_up(abs_norm2_upper(ev.E.center), ev.E.radius)
        gap = div_up(mul_up(xi_star, mul_up(e, e)), data.r_lower)
        gd = add_down(ev.cost.lo, -gap)
        if gd > lower:
            lower, how = gd, "gradient domination (Fazel et al. 2018, Lemma 11)"
    return Enclosure.from_bounds(min(lower, upper), upper, estimate=ev.cost.estimate,
                                 method=f"upper C(K~); lower {how}")


def _floating_P(data, K: sp.csr_array, threshold: float, warm: sp.csr_array | None, max_nnz: int):
    """The truncated floating ``P_K`` of an intermediate Newton iterate (no certification) and ``tr(P Psi)``."""
    F, _, _ = closed_loop(data, K)
    M, _, _, _ = stage_cost(data, K)
    sol = solve_stein(F, sp.csr_array(F.T), M, transpose_left=True, threshold=threshold, X0=warm, max_nnz=max_nnz)
    c, _ = trace_product(sol.X, data.Psi)
    return sol, c


def sparse_optimal_controller(system: NetworkedSystem, K0: Any = None, *, settings: SparseSettings | None = None,
                              tol: float = 1e-9, max_newton: int = 30) -> SparseOptimalController:
    """Newton–Kleinman from ``K0`` (default ``system.K0``, which must stabilize) with sparse iterates.

    The intermediate iterates need only the floating ``P_j`` (truncated, warm-started from the previous
    one; coarse at first, refined as the steps shrink); the initial and the final gain are certified.
    Stops when ``max |K_{j+1} - K_j| <= tol max |K_{j+1}|``, when the relative cost decrease falls below
    a tenth of ``settings.accuracy``, or when the cost stops decreasing; the bracket is then
    certified for the final iterate (:func:`optimal_cost_bracket_sparse`).
    """
    settings = settings or SparseSettings()
    data = sparse_data(system)
    K = as_csr(system.K0 if K0 is None else K0)
    ev0 = sparse_certified_evaluation(system, K, settings=replace(settings, accuracy=math.inf), gradient=False)
    if not ev0.stable:
        return SparseOptimalController(K, optimal_cost_bracket_sparse(system, ev0), ev0, 0, (), math.inf,
                                       f"K0 is not certified stabilizing: {ev0.reason}")
    budget = max(int(settings.max_fill * system.d_x ** 2), 10 * system.d_x)
    th = max(settings.threshold, COARSE_THRESHOLD)
    sol, c = _floating_P(data, K, th, ev0.P.center, budget)
    costs = [ev0.cost.estimate]
    step, it, reason = math.inf, 0, None
    history = [(K, sol.X)]
    while it < max_newton:
        P = sol.X
        BtP = sp.csr_array(data.Bt @ P)
        S = sp.csr_array(data.R + BtP @ data.B)
        N = sp.csr_array(BtP @ data.A)
        # C is quadratic at K*: truncating K at sqrt(accuracy) costs about accuracy in C (and keeps F sparse)
        Knew = matrix_cg(S, N, K, threshold=max(th, 0.1 * math.sqrt(settings.accuracy)), tol=1e-3 * tol)
        step = max_abs(sp.csr_array(Knew - K))
        it += 1
        new, cn = _floating_P(data, Knew, th, P, budget)
        if not new.converged or not cn <= c * (1 + 1e-12):
            if th > settings.threshold:
                th = max(settings.threshold, th * 1e-2)
                sol, c = _floating_P(data, K, th, P, budget)
                continue
            reason = "the Newton step did not decrease the cost (truncation level reached); kept the previous iterate"
            break
        decrease = (c - cn) / max(abs(cn), 1e-300)
        K, sol, c = Knew, new, cn
        costs.append(cn)
        history.append((K, sol.X))
        if th > settings.threshold:
            # inexact Newton: refine the truncation as the steps shrink (quadratic convergence)
            th2 = max(settings.threshold, min(th, 1e-2 * decrease))
            if th2 < th:
                th = th2
                sol, c = _floating_P(data, K, th, sol.X, budget)
            continue
        if step <= tol * max(max_abs(K), 1e-300) or decrease <= 0.1 * settings.accuracy:
            break
    ev = None
    for Kc, Pc in reversed(history):            # certify the last iterate; an earlier one if that fails
        warm = replace(ev0, P=replace(ev0.P, center=Pc))
        ev = sparse_certified_evaluation(system, Kc, settings=settings, warm=warm, gradient=False)
        if ev.stable:
            K = Kc
            break
        reason = f"the final iterate was not certified ({ev.reason}); an earlier one is reported"
    bracket = optimal_cost_bracket_sparse(system, ev)
    return SparseOptimalController(K, bracket, ev, it, tuple(costs), step, reason, stats={"nnz_K": K.nnz})


__all__ = ["SparseOptimalController", "sparse_optimal_controller", "optimal_cost_bracket_sparse", "matrix_cg"]
