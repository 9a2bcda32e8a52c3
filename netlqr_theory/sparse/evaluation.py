"""Certified ``rho(A - BK) < 1``, ``P_K``, ``Xi_K``, ``C(K)`` and ``grad C(K)`` with sparse, truncated matrices.

The floating centers ``P~``, ``Xi~`` are truncated fixed-point solutions (:func:`.stein.solve_stein`);
everything reported is then certified a posteriori (``docs/theory/sparse_certification.md``):

* ``rho(F) < 1`` and ``S >= sum_t ||F^t||_2^2`` from truncated powers (:func:`.stein.stein_bound`);
* ``||P_K - P~|| <= S ||Res_P||`` and ``||Xi_K - Xi~|| <= S ||Res_Xi||`` in the 2-norm and the
  Frobenius norm, from residuals with rigorous rounding bounds (:func:`.stein.stein_residual`);
* the cost by the adjoint correction (derived here): ``tr((P_K - P~) Psi) = tr(Res_P Xi_K)``, so

      C(K) = tr(P~ Psi) + tr(Res~_P Xi~) + sigma0^2 tr R  +/-  ( ||Res_P - Res~_P||_F ||Xi~||_F
                                                               + ||Res_P||_F S ||Res_Xi||_F + rounding ),

  second order in the truncation; intersected with the first-order ``|tr((P - P~) Psi)| <= ||P - P~||_2 ||Psi||_*``;
* ``grad C(K) = 2 E_K Xi_K`` on a pattern (``M^r``, or every entry), with
  ``||P_Omega(grad - G~)||_F <= 2 [(||B|| ||dP||_F ||F|| + e_E)(||Xi~|| + ||dXi||_2) + ||E~|| ||dXi||_F + rounding]``.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory.lqr import evaluate
>>> sys = paper_system("line", n=80)
>>> ce = sparse_certified_evaluation(sys, sys.K0, settings=SparseSettings(max_fill=1.0))   # small: allow fill
>>> ce.stable, ce.cost.certified, ce.cost.rel_width < 1e-8
(True, True, True)
>>> bool(ce.cost.contains(evaluate(sys, sys.K0).cost))
True
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..certify.enclosure import Enclosure, add_down, add_up, mul_up
from ..certify.fast import gamma, inflate
from ..display import summary_repr
from ..errors import InputError
from ..system import NetworkedSystem
from .data import SparseData, sparse_data
from ..system_sparse import hop_pattern, lift_pattern
from .matrices import (abs_norm2_upper, as_csr, block_norms_sparse, fro_upper, max_row_nnz, product_error,
                       sum_error_norms, symmetrize, truncate)
from .stein import SteinBound, solve_stein, stein_bound, stein_residual

_INF = math.inf
#: Entries a power of the Stein certificate may hold even beyond the fill budget (small systems fill up).
POWER_NNZ = 20_000_000


@dataclass(frozen=True)
class SparseSettings:
    """Settings of the sparse engine.

    Attributes
    ----------
    threshold : float
        Entries of ``P~``, ``Xi~`` below ``threshold * max|X|`` are dropped (relative magnitude).
    radius : int or None
        Also drop blocks of agents farther apart than ``radius`` hops (truncation by graph distance).
    accuracy : float
        Target relative width of the cost enclosure; the threshold is divided by 100 (warm start)
        until it is met or ``min_threshold`` is passed.
    min_threshold : float
    max_fill : float
        Give up (``applicable=False``) when a matrix holds more than ``max_fill * d^2`` entries: the
        truncated matrices are then effectively dense and the dense engine is the better tool.
    power_threshold : float
        Relative truncation of the powers ``F^s`` of the Stein certificate.
    max_iter : int
        Fixed-point iterations per solve.
    """

    threshold: float = 1e-6
    radius: int | None = None
    accuracy: float = 1e-8
    min_threshold: float = 1e-15
    max_fill: float = 0.3
    power_threshold: float = 1e-15
    max_iter: int = 20_000


@dataclass(frozen=True, eq=False)
class SparseMatrixEnclosure:
    """A proven ball around a sparse center: ``||X - center||_2 <= radius`` and ``||X - center||_F <= radius_F``.

    For a gradient on a pattern ``Omega`` the claims are about ``P_Omega(X)`` (``radius = radius_F``).
    """

    __repr__ = summary_repr

    center: sp.csr_array
    radius: float
    radius_F: float
    certified: bool
    reason: str | None = None

    def entry(self, i: int, j: int) -> Enclosure:
        """Enclosure of the exact entry ``X[i, j]`` (``|X_ij - c_ij| <= ||X - c||_2``)."""
        c = float(self.center[i, j])
        if not self.certified:
            return Enclosure.undecided(c, self.reason or "not certified")
        return Enclosure.from_midrad(c, min(self.radius, self.radius_F), method="sparse a posteriori")

    def eigenvalue_bounds(self) -> tuple[Enclosure, Enclosure]:
        """Certified ``(lambda_min, lambda_max)`` enclosures of the exact symmetric matrix in the ball, from
        Gershgorin discs of the center widened by the radius (Weyl: eigenvalues move by at most
        ``||X - center||_2``); ``lambda_max`` is also capped by ``||center||_abs + radius`` and bounded
        below by the Rayleigh quotient of the all-ones vector.  Gershgorin's lower bound of ``lambda_min``
        is weak for matrices with large off-diagonal row sums (``P_K`` of the paper's grid); there the
        equations give better ones (``P_K >= Q``, ``Xi_K >= Psi``)."""
        if not self.certified:
            return (Enclosure.undecided(math.nan, self.reason or "not certified"),) * 2
        C = self.center
        d = C.diagonal()
        off = np.bincount(np.repeat(np.arange(C.shape[0]), np.diff(C.indptr)), weights=np.abs(C.data),
                          minlength=C.shape[0]) - np.abs(d)
        m = max(max_row_nnz(C), 1)
        off = inflate(np.maximum(off, 0.0) + 2 * gamma(m + 2) * np.abs(d), m + 2)
        lo_min = add_down(float(np.nextafter(d - off, -np.inf).min()), -self.radius)
        hi_min = add_up(float(np.nextafter(d + off, np.inf).min()), self.radius)
        top = min(float(np.nextafter(d + off, np.inf).max()), abs_norm2_upper(C))
        hi_max = add_up(top, self.radius)
        # lambda_max >= the Rayleigh quotient of the all-ones vector, sum_ij c_ij / n (rounded down)
        tot = float(np.sum(C.data))
        err = mul_up(gamma(max(C.nnz, 1)), float(inflate(float(np.sum(np.abs(C.data))), C.nnz + 1)))
        rayleigh = (tot - err) / C.shape[0] if C.shape[0] else -math.inf
        rayleigh = math.nextafter(math.nextafter(rayleigh, -math.inf), -math.inf)
        lo_max = add_down(max(float(np.nextafter(d - off, -np.inf).max()), rayleigh), -self.radius)
        return (Enclosure.from_bounds(lo_min, hi_min, method="Gershgorin + radius"),
                Enclosure.from_bounds(lo_max, hi_max, method="Gershgorin + radius"))

    def contains(self, X, *, slack: float = 0.0) -> bool:
        """Floating check ``||X - center||_F <= radius_F (1 + slack)`` (for tests against references)."""
        if not self.certified:
            return True
        D = np.asarray(X.toarray() if sp.issparse(X) else X, float) - self.center.toarray()
        return float(np.linalg.norm(D)) <= self.radius_F * (1 + slack)


@dataclass(frozen=True, eq=False)
class SparseCertifiedEvaluation:
    """Proven enclosures of the LQR quantities of one controller, from truncated sparse matrices.

    Attributes
    ----------
    applicable : bool
        False when the engine declined (fill or ``rho`` too close to 1); ``reason`` says why.
    stable : bool or None
        ``rho(A - B K) < 1`` proven (True) or undecided (None).
    rho : Enclosure
        ``[0, rho_upper]`` from the Stein certificate.
    cost : Enclosure
        ``C(K)``.
    P, Xi : SparseMatrixEnclosure
    gradient : SparseMatrixEnclosure
        ``P_Omega(grad C(K))`` on ``gradient_pattern`` (``"M^r"`` or ``"all"``).
    E : SparseMatrixEnclosure
        ``E_K = R K - B^T P_K A_K`` (Frobenius radius).
    stein : SteinBound
    threshold : float
        The truncation threshold that was used last.
    stats : dict
        Stored entries, iterations, timings.
    meets_accuracy : bool
        The cost enclosure's relative width is at most ``settings.accuracy``.
    """

    __repr__ = summary_repr

    applicable: bool
    stable: bool | None
    rho: Enclosure
    cost: Enclosure
    P: SparseMatrixEnclosure
    Xi: SparseMatrixEnclosure
    gradient: SparseMatrixEnclosure
    E: SparseMatrixEnclosure
    stein: SteinBound | None
    threshold: float
    gradient_pattern: str
    reason: str | None = None
    K: sp.csr_array | None = None
    stats: dict = field(default_factory=dict)
    meets_accuracy: bool = False

    def block_norms(self, which: str = "P") -> sp.csr_array:
        """Floating Frobenius norms of the blocks ``[X]_ij`` of the center of ``P``, ``Xi`` or ``gradient``
        (an ``n x n`` sparse array: the decay read per agent pair; add ``radius`` for a bound)."""
        part = self.stats["partition"]
        X = {"P": self.P, "Xi": self.Xi, "gradient": self.gradient, "E": self.E}[which].center
        rows = part.u if which in ("gradient", "E") else part.x
        return block_norms_sparse(X, rows, part.x)


def _undecided_matrix(shape, reason: str) -> SparseMatrixEnclosure:
    return SparseMatrixEnclosure(sp.csr_array(shape), _INF, _INF, False, reason)


def _declined(K, reason: str, shapes, threshold: float, stein=None, stats=None, stable=None,
              rho: Enclosure | None = None) -> SparseCertifiedEvaluation:
    (dx, du) = shapes
    mx = _undecided_matrix((dx, dx), reason)
    mg = _undecided_matrix((du, dx), reason)
    return SparseCertifiedEvaluation(False, stable,
                                     rho or Enclosure.undecided(math.nan, reason),
                                     Enclosure.undecided(math.nan, reason), mx, mx, mg, mg, stein, threshold, "",
                                     reason, K, stats or {})


def closed_loop(data: SparseData, K: sp.csr_array) -> tuple[sp.csr_array, float, float]:
    """``F~ = fl(A - fl(B K))`` with bounds of ``||F - F~||_2`` and ``||F - F~||_F`` (``F`` exact)."""
    if not K.nnz:
        return data.A, 0.0, 0.0
    BK = sp.csr_array(data.B @ K)
    e = product_error(data.B, K, x_abs2=data.b_abs2)
    F = as_csr(data.A - BK)
    s = sum_error_norms(F)
    return F, add_up(e[0], s[0]), add_up(e[1], s[1])


def stage_cost(data: SparseData, K: sp.csr_array) -> tuple[sp.csr_array, sp.csr_array, float, float]:
    """``M~ = sym(fl(Q + K^T fl(R K)))`` and ``fl(R K)``, with bounds of ``||M - M~||`` (2, F)."""
    if not K.nnz:
        return data.Q, sp.csr_array(K.shape), 0.0, 0.0
    RK = sp.csr_array(data.R @ K)
    e_rk = product_error(data.R, K)
    Kt = sp.csr_array(K.T)
    KRK = sp.csr_array(Kt @ RK)
    e_k = product_error(Kt, RK)
    ka = abs_norm2_upper(K)
    M = sp.csr_array(data.Q + KRK)
    s = sum_error_norms(M)
    Ms = symmetrize(M)
    s2 = sum_error_norms(Ms)
    e2 = add_up(add_up(e_k[0], mul_up(ka, e_rk[0])), add_up(s[0], s2[0]))
    eF = add_up(add_up(e_k[1], mul_up(ka, e_rk[1])), add_up(s[1], s2[1]))
    return Ms, RK, e2, eF


def trace_product(X: sp.csr_array, W: sp.csr_array) -> tuple[float, float]:
    """``sum_ij X_ij W_ij`` and a bound of its rounding error (row sums, then a correctly rounded sum)."""
    Z = sp.csr_array(X.multiply(W))
    if not Z.nnz:
        return 0.0, 0.0
    rows = np.repeat(np.arange(Z.shape[0]), np.diff(Z.indptr))
    rs = np.bincount(rows, weights=Z.data, minlength=Z.shape[0])
    s = math.fsum(rs)
    m = max_row_nnz(Z)
    tot = float(inflate(float(np.sum(np.abs(Z.data))), Z.nnz + 1))
    return s, mul_up(gamma(m + 2), tot)


def controller_pattern(system: NetworkedSystem, r: float) -> sp.csr_array:
    """The coordinate pattern of ``M^r`` for controllers (``d_u x d_x``), sparse."""
    part = system.partition
    return lift_pattern(hop_pattern(system.graph, r), part.u, part.x)


def masked_product(E: sp.csr_array, X: sp.csr_array, pattern: sp.csr_array, chunk_entries: int = 4_000_000
                   ) -> sp.csr_array:
    """``P_pattern(E X)`` for a symmetric ``X``, entry ``(i, j)`` as the inner product of row ``i`` of ``E``
    with row ``j`` of ``X`` (no full product formed)."""
    I = np.repeat(np.arange(pattern.shape[0]), np.diff(pattern.indptr))
    J = pattern.indices
    out = np.empty(I.size)
    per = max(1, chunk_entries // max(max_row_nnz(E), 1))
    for a in range(0, I.size, per):
        b = min(a + per, I.size)
        out[a:b] = np.asarray(E[I[a:b]].multiply(X[J[a:b]]).sum(axis=1)).ravel()
    G = sp.csr_array((out, (I, J)), shape=pattern.shape)
    G.eliminate_zeros()
    return G


def _fill_budget(settings: SparseSettings, d: int) -> int:
    return max(int(settings.max_fill * d * d), 10 * d)


def sparse_certified_evaluation(system: NetworkedSystem, K: Any = None, *, settings: SparseSettings | None = None,
                                r: float | None = None, warm: SparseCertifiedEvaluation | None = None,
                                gradient: bool = True) -> SparseCertifiedEvaluation:
    """Certify ``K`` with the sparse engine.

    Parameters
    ----------
    system : NetworkedSystem
        Dense or sparse operators.
    K : (d_u, d_x) array or sparse array, optional
        Default ``system.K0``.
    settings : SparseSettings, optional
    r : float, optional
        Compute the gradient on ``M^r`` only (default: every entry, affordable for small systems only).
    warm : SparseCertifiedEvaluation, optional
        A previous evaluation whose ``P~`` and ``Xi~`` start the fixed points (warm start).
    gradient : bool
        Compute ``grad C(K)`` (``False``: the gradient field is undecided; ``E_K`` is still enclosed).

    Returns
    -------
    SparseCertifiedEvaluation
        Never raises for an unstable or too slowly decaying ``K``: ``applicable``/``stable`` say so.
    """
    settings = settings or SparseSettings()
    t0 = time.perf_counter()
    dx, du = system.d_x, system.d_u
    K = as_csr(system.K0 if K is None else K)
    if K.shape != (du, dx):
        raise InputError(f"K must have shape (d_u, d_x) = ({du}, {dx}), got {K.shape}", culprit="K")
    if not np.all(np.isfinite(K.data)):
        raise InputError("K has a non-finite entry", culprit="K")
    data = sparse_data(system)
    budget = _fill_budget(settings, dx)
    F, f2, fF = closed_loop(data, K)
    Ft = sp.csr_array(F.T)
    stats: dict = {"partition": system.partition, "d_x": dx}
    sb = stein_bound(F, f2, threshold=settings.power_threshold, max_nnz=max(budget, min(dx * dx, POWER_NNZ)))
    stats["t_stein"] = time.perf_counter() - t0
    if sb.stable is not True:
        return _declined(K, sb.reason or "stability not proven", (dx, du), settings.threshold, sb, stats)
    rho = Enclosure.from_bounds(0.0, sb.rho_upper, estimate=sb.rho_upper,
                                method="sparse Stein certificate (upper bound; lower bound 0)")
    M, RK, m2, mF = stage_cost(data, K)
    pattern = None
    if settings.radius is not None:
        part = system.partition
        pattern = lift_pattern(hop_pattern(system.graph, settings.radius), part.x, part.x)
    threshold = settings.threshold
    P0 = warm.P.center if warm is not None and warm.P.center.nnz else None
    X0 = warm.Xi.center if warm is not None and warm.Xi.center.nnz else None
    while True:
        t1 = time.perf_counter()
        sp_ = solve_stein(F, Ft, M, transpose_left=True, threshold=threshold, X0=P0, max_iter=settings.max_iter,
                          max_nnz=budget)
        sx = solve_stein(F, Ft, data.Psi, transpose_left=False, threshold=threshold, X0=X0,
                         max_iter=settings.max_iter, max_nnz=budget)
        P, Xi = sp_.X, sx.X
        if pattern is not None:
            P, _, _ = truncate(P, 0.0, pattern)
            Xi, _, _ = truncate(Xi, 0.0, pattern)
        stats.update(t_solve=time.perf_counter() - t1, iterations_P=sp_.iterations, iterations_Xi=sx.iterations,
                     nnz_P=P.nnz, nnz_Xi=Xi.nnz, fill_P=P.nnz / dx ** 2, fill_Xi=Xi.nnz / dx ** 2)
        if P.nnz > budget or Xi.nnz > budget:
            return _declined(K, f"the truncated P_K or Xi_K holds more than {settings.max_fill:.0%} of d_x^2 entries "
                             f"({max(P.nnz, Xi.nnz)} of {dx * dx}): effectively dense (rho(A - B K) <= "
                             f"{sb.rho_upper:.4g}); use the dense engine", (dx, du), threshold, sb, stats, True, rho)
        out = _certify(system, data, K, F, Ft, f2, fF, M, RK, m2, mF, P, Xi, sb, rho, r, threshold, stats, gradient)
        converged = sp_.converged and sx.converged
        if out.cost.rel_width <= settings.accuracy or threshold / 100 < settings.min_threshold:
            meets = bool(out.cost.rel_width <= settings.accuracy)
            out = replace(out, meets_accuracy=meets)
            if not meets and out.cost.certified and out.reason is None:
                out = replace(out, reason=f"the certified relative width {out.cost.rel_width:.3g} of C(K) exceeds the "
                                          f"requested accuracy {settings.accuracy:.3g} at the finest truncation "
                                          f"{threshold:.3g} (the enclosures still hold)")
            if not converged and out.reason is None:
                out = replace(out, reason="fixed point not converged within max_iter (the enclosures still hold)")
            out.stats["t_total"] = time.perf_counter() - t0
            return out
        threshold /= 100
        P0, X0 = P, Xi


def _certify(system, data: SparseData, K, F, Ft, f2, fF, M, RK, m2, mF, P, Xi, sb: SteinBound, rho: Enclosure,
             r, threshold: float, stats: dict, want_gradient: bool = True) -> SparseCertifiedEvaluation:
    t0 = time.perf_counter()
    S = sb.S
    rp = stein_residual(F, Ft, M, P, transpose_left=True, f_err2=f2, f_errF=fF, c_err2=m2, c_errF=mF)
    rx = stein_residual(F, Ft, data.Psi, Xi, transpose_left=False, f_err2=f2, f_errF=fF, c_err2=0.0, c_errF=0.0)
    dP2, dPF = mul_up(S, rp.norm2), mul_up(S, rp.normF)
    dX2, dXF = mul_up(S, rx.norm2), mul_up(S, rx.normF)
    Pe = SparseMatrixEnclosure(P, dP2, dPF, True)
    Xe = SparseMatrixEnclosure(Xi, dX2, dXF, True)
    # cost: C = tr(P~ Psi) + tr(Res_P Xi) + sigma0^2 tr R (adjoint correction, derived here)
    c0, e0 = trace_product(P, data.Psi)
    c1, e1 = trace_product(rp.R, Xi)
    xiF = fro_upper(Xi)
    rad2 = add_up(add_up(e0, e1), add_up(mul_up(rp.errF, xiF), mul_up(mul_up(rp.normF, S), rx.normF)))
    second = Enclosure.from_midrad(c0 + c1, add_up(rad2, abs(c0 + c1 - c0 - c1) + 4 * math.ulp(c0 + c1)),
                                   estimate=c0 + c1, method="sparse adjoint-corrected residual")
    first = Enclosure.from_midrad(c0, add_up(e0, mul_up(dP2, data.psi_nuclear)), method="sparse first-order")
    cost = second.intersect(first) + data.noise
    # gradient: E = R K - B^T P F, G = 2 E Xi on the pattern
    Y = rp.product                                             # fl(P~ F~)
    BtY = sp.csr_array(data.Bt @ Y)
    eb = product_error(data.Bt, Y, x_abs2=data.b_abs2)
    ey = product_error(P, F)
    E = as_csr(RK - BtY)
    se = sum_error_norms(E)
    e_rk = product_error(data.R, K) if K.nnz else (0.0, 0.0)
    pa = abs_norm2_upper(P)
    fa = abs_norm2_upper(F)
    eE = add_up(add_up(eb[1], mul_up(data.b_abs2, ey[1])), add_up(e_rk[1], se[1]))
    eE = add_up(eE, mul_up(mul_up(data.b_abs2, pa), fF))      # the inexact F~
    dE = add_up(eE, mul_up(mul_up(data.b_abs2, dPF), add_up(fa, f2)))
    eE2 = add_up(add_up(eb[0], mul_up(data.b_abs2, ey[0])), add_up(e_rk[0], se[0]))
    eE2 = add_up(eE2, mul_up(mul_up(data.b_abs2, pa), f2))
    dE2 = add_up(eE2, mul_up(mul_up(data.b_abs2, dP2), add_up(fa, f2)))
    Ee = SparseMatrixEnclosure(E, min(dE2, dE), dE, True)
    if not want_gradient:
        G, pat = sp.csr_array(E.shape), "none"
    elif r is None or not math.isfinite(r):
        G = sp.csr_array(E @ Xi)
        pat = "all"
    else:
        G = masked_product(E, Xi, controller_pattern(system, r))
        pat = f"M^{int(r)}"
    G.data *= 2.0
    ea = abs_norm2_upper(E)
    xa = abs_norm2_upper(Xi)
    rnd = mul_up(gamma(max(max_row_nnz(E), 1)), mul_up(fro_upper(E), xa))
    gF = mul_up(2.0, add_up(add_up(mul_up(dE, add_up(xa, dX2)), mul_up(ea, dXF)), rnd))
    Ge = SparseMatrixEnclosure(G, gF, gF, True) if want_gradient else _undecided_matrix(E.shape, "not computed")
    stats.update(t_certify=time.perf_counter() - t0, residual_P=rp.norm2, residual_Xi=rx.norm2, S=S, k=sb.k,
                 nnz_gradient=G.nnz, nnz_E=E.nnz)
    return SparseCertifiedEvaluation(True, True, rho, cost, Pe, Xe, Ge, Ee, sb, threshold, pat, None, K, stats)


__all__ = ["SparseSettings", "SparseMatrixEnclosure", "SparseCertifiedEvaluation", "sparse_certified_evaluation",
           "controller_pattern", "masked_product", "closed_loop", "stage_cost", "trace_product"]
