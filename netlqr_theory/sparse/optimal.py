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

import numpy as np
import scipy.sparse as sp

from ..certify.enclosure import Enclosure, add_down, add_up, div_up, mul_up
from ..display import summary_repr
from ..system import NetworkedSystem
from .data import sparse_data
from .evaluation import SparseCertifiedEvaluation, SparseSettings, sparse_certified_evaluation, trace_product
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


def sparse_optimal_controller(system: NetworkedSystem, K0: Any = None, *, settings: SparseSettings | None = None,
                              tol: float = 1e-9, max_newton: int = 30) -> SparseOptimalController:
    """Newton–Kleinman from ``K0`` (default ``system.K0``, which must stabilize) with sparse iterates.

    Stops when ``max |K_{j+1} - K_j| <= tol max |K_{j+1}|`` or the cost stops decreasing; the bracket is
    then certified for the final iterate (:func:`optimal_cost_bracket_sparse`).
    """
    settings = settings or SparseSettings()
    data = sparse_data(system)
    K = as_csr(system.K0 if K0 is None else K0)
    ev = sparse_certified_evaluation(system, K, settings=settings, gradient=False)
    costs = [ev.cost.estimate]
    step = math.inf
    it = 0
    reason = None
    th = max(settings.threshold, COARSE_THRESHOLD)
    ev = sparse_certified_evaluation(system, K, settings=replace(settings, threshold=th, accuracy=math.inf),
                                     gradient=False) if th > settings.threshold else ev
    while it < max_newton:
        if not ev.stable:
            reason = f"iterate {it} not certified: {ev.reason}"
            break
        P = ev.P.center
        BtP = sp.csr_array(data.Bt @ P)
        S = sp.csr_array(data.R + BtP @ data.B)
        N = sp.csr_array(BtP @ data.A)
        # C is quadratic at K*: truncating K at sqrt(accuracy) costs about accuracy in C (and keeps F sparse)
        Knew = matrix_cg(S, N, K, threshold=max(th, 0.1 * math.sqrt(settings.accuracy)), tol=1e-3 * tol)
        step = max_abs(sp.csr_array(Knew - K))
        it += 1
        evn = sparse_certified_evaluation(system, Knew, settings=replace(settings, threshold=th, accuracy=math.inf)
                                          if th > settings.threshold else settings, warm=ev, gradient=False)
        same_level = evn.threshold >= ev.threshold
        if not evn.stable or (same_level and not evn.cost.estimate <= ev.cost.estimate * (1 + 1e-12)):
            reason = "the Newton step did not decrease the cost (truncation level reached); kept the previous iterate"
            break
        decrease = abs(ev.cost.estimate - evn.cost.estimate) / max(abs(evn.cost.estimate), 1e-300)
        K, ev = Knew, evn
        costs.append(ev.cost.estimate)
        if th > settings.threshold:
            # inexact Newton: refine the truncation as the steps shrink (quadratic convergence)
            th = max(settings.threshold, min(th, 1e-2 * decrease))
            continue
        if step <= tol * max(max_abs(K), 1e-300) or decrease <= 0.1 * min(settings.accuracy, tol):
            break
    if ev.threshold > settings.threshold or not ev.stable:
        ev = sparse_certified_evaluation(system, K, settings=settings, warm=ev, gradient=False)
    bracket = optimal_cost_bracket_sparse(system, ev)
    return SparseOptimalController(K, bracket, ev, it, tuple(costs), step, reason,
                                   stats={"nnz_K": K.nnz})


__all__ = ["SparseOptimalController", "sparse_optimal_controller", "optimal_cost_bracket_sparse", "matrix_cg"]
