"""Certified ``rho(A - BK) < 1``, ``P_K``, ``Xi_K``, ``C(K)`` and ``grad C(K)``.

For the exact system matrices (the binary64 numbers stored in the
:class:`~netlqr_theory.system.NetworkedSystem`) and the exact ``K``:

* ``F = A - B K`` and ``M = Q + K^T R K`` are enclosed (:class:`~.fast.Ball`);
* ``P~`` (floating ``P_K``) is certified by :func:`~.lyapunov.enclose_lyapunov`
  with itself as Lyapunov certificate: ``L(P~) = M - Res_P >= (lambda_min(Q) - r_P) I``
  because ``K^T R K >= 0`` (for a singular ``Q``, with the solution of the identity right-hand
  side as certificate instead: one more floating solve).  So one floating solve proves ``rho(F) < 1``
  (when ``P~ > 0`` is proven), bounds ``rho(F)^2 <= 1 - c / lambda_max(P~)`` and
  bounds ``||P_K - P~||_2``; no extra Lyapunov solve;
* ``Xi~`` likewise, with ``Psi >= lambda_min(Psi) I``;
* ``C(K) = tr(P_K Psi) + sigma0^2 tr R`` from ``||P_K - P~||_2 ||Psi||_*`` and,
  independently, ``C(K) = tr(M Xi_K) + sigma0^2 tr R``; the enclosure is the
  intersection of both;
* ``grad C(K) = 2 E_K Xi_K`` with ``E_K = R K - B^T P_K F`` (equal to
  ``(R + B^T P_K B) K - B^T P_K A``); ``P_K = P~ + Delta`` changes ``E`` by
  ``-B^T Delta F``, so ``||grad - G~||_2 <= rad(G~) + 2 ||E~|| ||Xi - Xi~|| +
  2 ||B|| ||Delta|| ||F|| ||Xi||``.

Cost: at most nine floating matrix products (dense ``B`` and ``R``; six with identity
``B``, ``R``) and one Cholesky factorization beyond the floating evaluation.  When
:func:`certified_evaluation` runs the evaluation itself on the eigh path, it reuses the
residual products and ``M`` the evaluation computed (:func:`netlqr_theory.lqr.evaluate_with_products`),
bounding their rounding errors: on the paper systems one product (``E~ Xi~``) and the
Cholesky factorization remain; see ``benchmarks/bench_certify.py``.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory.lqr import evaluate
>>> sys = paper_system("line", n=6)
>>> ce = certified_evaluation(sys, sys.K0)
>>> ce.stable, ce.cost.certified, ce.cost.rel_width < 1e-12
(True, True, True)
>>> bool(ce.cost.contains(evaluate(sys, sys.K0).cost))
True
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import lqr, mateqn
from ..display import summary_repr
from ..errors import UnstableControllerError
from ..system import NetworkedSystem, as_matrix
from .enclosure import Enclosure, add_down, add_up, div_down, div_up, mul_down, mul_up, sqrt_down, sqrt_up
from .fast import (Ball, MidRad, REALMIN, U, abs_norm2_upper, as_ball, ball_product, certify_pd, deflate, gamma,
                   inflate, sum_upper, two_diff)
from .arb import ARB_MAX_N
from .lyapunov import Known, MatrixEnclosure, enclose_lyapunov, trace_product_enclosure
from .primitives import min_eig_enclosure, certify_stability, max_eigenvalue_upper

_INF = math.inf


# --------------------------------------------------------------- structured data
class StructuredMatrix:
    """An exact data matrix with its detected structure, applied without rounding when possible.

    ``kind`` is ``"identity"``, ``"scalar"`` (``c I``), ``"diag"`` or ``"dense"``.  Multiplying by
    the identity is exact; by a diagonal matrix costs ``O(n^2)`` and rounds each
    entry once (``u |result|``, or nothing for powers of two); a dense matrix uses
    :func:`~.fast.ball_matmul`.
    """

    __slots__ = ("ball", "kind", "d")

    def __init__(self, X: np.ndarray) -> None:
        X = np.asarray(X, dtype=float)
        self.ball = Ball.exact(X)
        self.d = None
        square = X.ndim == 2 and X.shape[0] == X.shape[1]
        if square and np.count_nonzero(X - np.diag(np.diag(X))) == 0:
            d = np.diag(X).copy()
            if np.all(d == 1.0):
                self.kind = "identity"
            else:
                self.kind, self.d = "diag", d
        else:
            self.kind = "dense"

    def left(self, Y: Ball, *, transpose: bool = False) -> Ball:
        """Enclosure of ``X Y`` (``X^T Y`` with ``transpose``)."""
        if self.kind == "identity":
            return Y
        if self.kind == "diag":
            c = self.d[:, None] * Y.c
            m, e = np.frexp(self.d)
            exact = bool(np.all(np.abs(m) == 0.5))          # powers of two scale exactly (barring underflow)
            rnd = 0.0 if exact else U * Ball.exact(c).absnorm()
            dmax = float(np.max(np.abs(self.d))) if self.d.size else 0.0
            return Ball(c, float(inflate(rnd + dmax * Y.rad + (c.shape[0] + 1) * REALMIN, 3)))
        return (self.ball.T if transpose else self.ball) @ Y


# --------------------------------------------------------------- per-system facts
@dataclass(frozen=True, eq=False)
class SystemFacts:
    """Proven facts about the exact system matrices, computed once per system.

    Attributes
    ----------
    q_min, psi_min : Enclosure
        ``lambda_min(Q)``, ``lambda_min(Psi)``.
    r_psd : bool or None
        ``R >= 0`` (needed for ``M = Q + K^T R K >= Q``).
    psi_trace : Enclosure
        ``tr(Psi)`` (equal to ``||Psi||_*`` when ``Psi >= 0``).
    psi_nuclear_upper : float
        An upper bound of ``||Psi||_*``.
    noise : Enclosure
        ``sigma0^2 tr R``.
    A, Q, Psi : Ball
        Exact balls of the data (their ``| |`` norms cached).
    B, R : StructuredMatrix
    """

    __repr__ = summary_repr

    q_min: Enclosure
    psi_min: Enclosure
    r_psd: bool | None
    psi_trace: Enclosure
    psi_nuclear_upper: float
    noise: Enclosure
    A: Ball
    B: StructuredMatrix
    Q: Ball
    R: StructuredMatrix
    Psi: Ball
    psi_symmetric: bool
    #: the diagonals of ``Q`` and ``Psi`` when they are exactly diagonal matrices, else None
    q_diag: np.ndarray | None = None
    psi_diag: np.ndarray | None = None
    #: flat indices of the nonzero entries of ``A`` when ``A`` is sparse (at most a quarter full), else None
    a_support: np.ndarray | None = None


_FACTS: "weakref.WeakKeyDictionary[NetworkedSystem, SystemFacts]" = weakref.WeakKeyDictionary()


def _exact_sum_enclosure(values: np.ndarray, method: str) -> Enclosure:
    s = float(np.sum(values))

    err = mul_up(sum_upper(np.abs(values)), gamma(max(values.size, 1)))
    return Enclosure.from_midrad(s, err, method=method)


def _exact_diagonal(X: np.ndarray) -> np.ndarray | None:
    """The diagonal of ``X`` if ``X`` is a square diagonal matrix (exactly), else None."""
    if X.ndim != 2 or X.shape[0] != X.shape[1]:
        return None
    d = np.diag(X).copy()
    return d if np.count_nonzero(X) == np.count_nonzero(d) else None


def system_facts(system: NetworkedSystem) -> SystemFacts:
    """The proven per-system facts (cached for the lifetime of ``system``)."""
    try:
        cached = _FACTS.get(system)
    except TypeError:
        cached = None
    if cached is not None:
        return cached
    Q = MidRad.exact(system.Q).symmetric_part()
    Psi = np.asarray(system.Psi, float)
    q_min = min_eig_enclosure(Q)
    psi_sym = bool(np.array_equal(Psi, Psi.T))
    psi_min = min_eig_enclosure(MidRad.exact(Psi).symmetric_part())
    R = np.asarray(system.R, float)
    r_psd_ok, _ = certify_pd(MidRad.exact(R).symmetric_part()) if np.array_equal(R, R.T) else (False, None)
    tr = _exact_sum_enclosure(np.diag(Psi).copy(), "trace")
    if psi_sym and psi_min.certified and psi_min.lo >= 0:
        nuc = tr.hi
    else:
        nuc = mul_up(sqrt_up(float(Psi.shape[0])), float(inflate(np.linalg.norm(Psi), Psi.size + 2)))
    s0 = float(system.sigma0)
    trR = _exact_sum_enclosure(np.diag(R).copy(), "trace")
    s2 = Enclosure.from_bounds(mul_down(s0, s0) if s0 != 0 else 0.0, mul_up(s0, s0), estimate=s0 * s0)
    noise = Enclosure.from_bounds(mul_down(s2.lo, trR.lo) if trR.lo >= 0 else mul_down(s2.hi, trR.lo),
                                  mul_up(s2.hi, trR.hi) if trR.hi >= 0 else mul_up(s2.lo, trR.hi),
                                  estimate=s0 * s0 * float(np.trace(R)), method="exact")
    Qa = np.asarray(system.Q, float)
    A = np.asarray(system.A, float)
    a_support = np.flatnonzero(A)
    if a_support.size > A.size // 4:
        a_support = None
    Qb, Psib = Ball.exact(Qa), Ball.exact(Psi)
    Qb.sym, Psib.sym = bool(np.array_equal(Qa, Qa.T)), psi_sym
    facts = SystemFacts(q_min, psi_min, True if r_psd_ok else None, tr, nuc, noise, Ball.exact(A),
                        StructuredMatrix(system.B), Qb, StructuredMatrix(R), Psib, psi_sym,
                        _exact_diagonal(Qa), _exact_diagonal(Psi), a_support)
    try:
        _FACTS[system] = facts
    except TypeError:
        pass
    return facts


# ------------------------------------------------------------------- the result
@dataclass(frozen=True, eq=False)
class CertifiedEvaluation:
    """Proven enclosures of the LQR quantities of one controller ``K``.

    Attributes
    ----------
    stable : bool or None
        ``rho(A - B K) < 1`` proven (True), ``> 1`` proven (False), undecided (None).
    rho : Enclosure
        ``rho(A - B K)`` (``hi`` from the Lyapunov certificate; ``lo`` may be weak,
        see ``rho.method``).
    cost : Enclosure
        ``C(K) = tr(P_K Psi) + sigma0^2 tr R``.
    P, Xi : MatrixEnclosure
        ``P_K`` and ``Xi_K`` (spectral-norm balls).
    gradient : MatrixEnclosure
        ``grad C(K) = 2 E_K Xi_K``.
    reason : str or None
        Why something is not certified.
    gradient_norm : Enclosure
        Frobenius norm ``||grad C(K)||_F``.
    lyapunov_residual : Enclosure or None
        (``tight=True`` only) ``max`` of the exact relative residuals ``||M + F^T P~ F - P~||_F / ||P~||_F``
        (and the same for ``Xi~``) of the floating centers.
    """

    __repr__ = summary_repr

    stable: bool | None
    rho: Enclosure
    cost: Enclosure
    P: MatrixEnclosure
    Xi: MatrixEnclosure
    gradient: MatrixEnclosure
    reason: str | None = None
    gradient_norm: Enclosure | None = None
    lyapunov_residual: Enclosure | None = None
    K: np.ndarray | None = None


def _undecided(K, reason: str, rho_est: float, stable: bool | None = None, rho: Enclosure | None = None,
               cost_est: float = math.nan) -> CertifiedEvaluation:
    nan = np.full((1, 1), np.nan)
    me = MatrixEnclosure.undecided(nan, reason)
    return CertifiedEvaluation(stable, rho if rho is not None else Enclosure.undecided(rho_est, reason),
                               Enclosure.undecided(cost_est, reason), me, me, me, reason,
                               Enclosure.undecided(math.nan, reason), Enclosure.undecided(math.nan, reason), K)


def closed_loop_ball(system: NetworkedSystem, K: np.ndarray) -> tuple[Ball, Ball | None]:
    """Enclosures of ``F = A - B K`` and of ``R K`` (``None`` when ``K = 0``).

    The subtraction is done with an error-free transformation, so ``F`` is exact
    (radius 0) whenever ``B K`` is (``B`` the identity or a diagonal of powers of
    two) and the subtraction happens to be exact.
    """
    facts = system_facts(system)
    if not np.any(K):
        return facts.A, None
    Kb = Ball.exact(K)
    BK = facts.B.left(Kb)
    rad = BK.rad
    sup = facts.a_support
    if sup is None:
        c, e = two_diff(facts.A.c, BK.c)
        if np.any(e):
            rad = float(inflate(rad + abs_norm2_upper(e), 2))
    else:
        # A sparse: a - b is exact where a = 0, so the rounding error lives on A's support
        c = facts.A.c - BK.c
        _, e = two_diff(facts.A.c.ravel()[sup], BK.c.ravel()[sup])
        nz = e != 0
        if nz.any():
            rad = float(inflate(rad + _sparse_abs_norm2_upper(sup[nz], np.abs(e[nz]), c.shape), 2))
    return Ball(c, rad), facts.R.left(Kb)


def _sparse_abs_norm2_upper(flat: np.ndarray, v: np.ndarray, shape: tuple[int, int]) -> float:
    """``sqrt(||E||_1 ||E||_inf)`` (rounded up) for the nonnegative matrix ``E`` with entries ``v`` at ``flat``."""
    m, n = shape
    rows, cols = np.divmod(flat, n)
    n1 = float(inflate(float(np.bincount(cols, v, minlength=n).max()), m))
    ninf = float(inflate(float(np.bincount(rows, v, minlength=m).max()), n))
    return float(inflate(math.sqrt(float(inflate(n1 * ninf, 1))), 1))


def closed_loop_midrad(system: NetworkedSystem, K: np.ndarray) -> MidRad:
    """Entrywise enclosure of ``F = A - B K`` (one more product than :func:`closed_loop_ball` for a dense ``B``)."""
    A = np.asarray(system.A, float)
    if not np.any(K):
        return MidRad.exact(A)
    fb = system_facts(system).B
    if fb.kind == "dense":
        BK = MidRad.exact(fb.ball.c) @ MidRad.exact(K)
    else:
        BKb = fb.left(Ball.exact(K))
        BK = MidRad(BKb.c, 0.0) if BKb.rad == 0 else MidRad(BKb.c, np.full(BKb.c.shape, BKb.rad))
    c, e = two_diff(A, BK.c)
    r = np.abs(e) if BK.is_exact else inflate(np.abs(e) + BK.r, 1)
    return MidRad(c, r) if np.any(r) else MidRad.exact(c)


def _M_midrad(system: NetworkedSystem, K: np.ndarray) -> MidRad:
    Q = MidRad.exact(np.asarray(system.Q, float))
    if not np.any(K):
        return Q
    Km = MidRad.exact(K)
    return (Q + Km.T @ (MidRad.exact(np.asarray(system.R, float)) @ Km)).symmetric_part()


def frobenius_bounds(X: np.ndarray) -> tuple[float, float]:
    """Proven ``(lower, upper)`` bounds of ``||X||_F`` for the exact binary64 matrix ``X``."""
    v = np.ravel(X)
    ss = float(np.dot(v, v))
    m = v.size + 1
    return sqrt_down(float(deflate(ss, m))), sqrt_up(float(inflate(ss, m)))


def _norm_ball_enclosure(center: np.ndarray, rad2: float, method: str) -> Enclosure:
    """Enclosure of ``||X||_F`` for every ``X`` with ``||X - center||_2 <= rad2``."""
    v = np.ravel(center)
    ss = float(np.dot(v, v))
    m = v.size + 1
    lo, hi = sqrt_down(float(deflate(ss, m))), sqrt_up(float(inflate(ss, m)))
    frad = mul_up(sqrt_up(float(min(center.shape))), rad2)    # ||D||_F <= sqrt(rank) ||D||_2
    return Enclosure.from_bounds(max(add_down(lo, -frad), 0.0), add_up(hi, frad),
                                 estimate=math.sqrt(ss), method=method)


def _add_diagonal(X: Ball, d: np.ndarray, *, center: np.ndarray | None = None) -> Ball:
    """Enclosure of ``X + diag(d)`` for exact ``d``, updating the (fresh, owned) center of ``X`` in place.

    Only the diagonal is rounded: a diagonal error matrix of norm ``<= u max_i |fl(c_ii + d_i)|``
    (off the diagonal ``c_ij + 0`` is exact).  ``center``: the sum ``fl(X.c + diag(d))`` already
    computed (entrywise, by any code), ``X`` may then be a ghost ball.
    """
    if center is not None:
        c = center
        new = np.diagonal(c)
    else:
        c = X.c
        idx = np.diag_indices(c.shape[0])
        new = c[idx] + d
        c[idx] = new
    dmax = float(np.abs(d).max()) if d.size else 0.0
    rad = X.rad + U * (float(np.abs(new).max()) if new.size else 0.0)
    out = Ball(c, inflate(rad, 3), sym=X.sym)
    out._absbound = inflate((X.absbound() + dmax) * (1.0 + U), 3)
    return out


def _rel_residual_enclosure(res: Ball, X: np.ndarray) -> Enclosure:
    """Enclosure of ``||Res||_F / ||X||_F`` for the exact residual inside ``res``."""
    num = _norm_ball_enclosure(res.c, res.rad, "fast-residual")
    xlo, xhi = frobenius_bounds(X)
    if not xlo > 0:
        return Enclosure.undecided(math.nan, "zero center")
    return Enclosure.from_bounds(max(div_down(num.lo, xhi), 0.0), div_up(num.hi, xlo), estimate=num.estimate / xlo,
                                 method="fast-residual")


def certified_evaluation(system: NetworkedSystem, K: Any, *, evaluation=None, tight: bool = False
                         ) -> CertifiedEvaluation:
    """Certify stability, ``P_K``, ``Xi_K``, ``C(K)`` and ``grad C(K)`` of one controller.

    Definitions as in :mod:`netlqr_theory.lqr` (``equ:definition of P_K in Bellman equation``,
    ``lem:policy gradient theorem``): ``P_K = Q + K^T R K + A_K^T P_K A_K``,
    ``Xi_K = Psi + A_K Xi_K A_K^T``, ``C(K) = tr(P_K Psi) + sigma0^2 tr R``,
    ``grad C(K) = 2 E_K Xi_K``.

    Parameters
    ----------
    system : NetworkedSystem
    K : (d_u, d_x) array_like
    evaluation : netlqr_theory.lqr.Evaluation, optional
        The floating evaluation of this ``K`` (used as the centers, not recomputed).
    tight : bool
        Bound ``lambda_max`` of the centers by eigenvalues (tighter ``rho`` bound,
        ``O(n^3)`` more) instead of norms, intersect the cost enclosure with the
        one via ``tr(M Xi_K)``, and enclose the Lyapunov residuals (the report uses
        this; the default is the cheap path for iterates).

    Returns
    -------
    CertifiedEvaluation
        Never raises for an unstable ``K``: ``stable`` is then False (proven) or
        None, and the enclosures are undecided with the reason.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("cycle", n=5)
    >>> bad = certified_evaluation(sys, -2.0 * np.eye(5))      # A + 2 I: rho > 1
    >>> bad.stable, bad.cost.certified
    (False, False)
    """
    K = as_matrix(K, "K", (system.d_u, system.d_x))
    facts = system_facts(system)
    if facts.r_psd is not True:
        return _undecided(K, "R is not proven positive semidefinite", math.nan)
    if evaluation is not None and not np.array_equal(evaluation.K, K):
        evaluation = None
    products = None
    if evaluation is None:
        try:
            evaluation, products = lqr.evaluate_with_products(system, K)
        except UnstableControllerError as exc:
            rho_est = float(getattr(exc, "spectral_radius", math.nan))
            cert = certify_stability(closed_loop_midrad(system, K), estimate=rho_est)
            if cert.stable is True:
                # floating rho >= 1 but the certificate proves rho < 1: solve and certify anyway
                M = system.Q + K.T @ system.R @ K
                pair = mateqn.solve_lyapunov_pair(closed_loop_midrad(system, K).c, M, system.Psi)
                return _certify(system, K, facts, _Floating(pair.P, pair.Xi, rho_est), tight)
            reason = ("rho(A - B K) > 1 is proven" if cert.stable is False
                      else f"floating rho(A - B K) = {rho_est:.6g} >= 1 and stability is undecided: {cert.reason}")
            return _undecided(K, reason, rho_est, cert.stable, cert.rho if cert.stable is False else None,
                              cost_est=math.inf)
    return _certify(system, K, facts, _Floating(evaluation.P, evaluation.Xi, _cheap_rho_estimate(evaluation),
                                                products, evaluation.closed_loop), tight)


def _cheap_rho_estimate(evaluation) -> float:
    """The floating ``rho`` of an evaluation if it is already known (``spectral_radius_computed`` of
    :class:`netlqr_theory.lqr.Evaluation` and :class:`netlqr_theory.localized.LocalizedEvaluation`: the
    eigh path, or read before), else NaN (never an extra ``eigvals``)."""
    rho = getattr(evaluation, "spectral_radius_computed", None)
    return float(rho) if rho is not None else math.nan


@dataclass(frozen=True, eq=False)
class _Floating:
    """The floating evaluation a certification starts from: the centers ``P``, ``Xi``, the estimate of
    ``rho``, and (optionally) the evaluation's residual products ``(PF, FtPF, FXiFt, M)``
    (:func:`netlqr_theory.lqr.evaluate_with_products`) with the closed loop they were computed from."""

    P: np.ndarray
    Xi: np.ndarray
    rho_est: float
    products: Any = None
    closed_loop: np.ndarray | None = None


def _certify(system: NetworkedSystem, K: np.ndarray, facts: SystemFacts, fl: _Floating, tight: bool
             ) -> CertifiedEvaluation:
    """The certification proper.  ``fl.products = (PF, FtPF, FXiFt, M)``: the floating residual products of
    the evaluation, computed from ``P``, ``Xi`` and ``closed_loop``; reused (their rounding errors bounded,
    not recomputed) when ``closed_loop`` is bit for bit the center of the enclosure of ``F`` used here.
    ``FtPF`` and ``FXiFt`` are overwritten."""
    F, RK = closed_loop_ball(system, K)
    p_products = x_products = None
    if fl.products is not None and fl.closed_loop is not None and np.array_equal(F.c, fl.closed_loop):
        p_products = (fl.products[0], fl.products[1])
        x_products = (None, fl.products[2])
    M, m_diag = _state_weight(K, facts, RK, p_products, fl.products)
    use_arb = fl.P.shape[0] <= ARB_MAX_N
    cp = _enclose_P(system, K, F, M, (fl.P, m_diag, p_products), facts, tight=tight, use_arb=use_arb)
    if cp.stable is not True:
        reason = cp.reason or "stability undecided"
        rho = Enclosure.undecided(fl.rho_est, reason)
        if cp.stable is False:
            cert = certify_stability(closed_loop_midrad(system, K))
            rho = cert.rho
        return _undecided(K, reason, fl.rho_est, cp.stable, rho, cost_est=math.nan)
    Pe = cp.enclosure
    rho_hi = cp.rho_upper if cp.rho_upper is not None else 1.0
    rho = Enclosure.from_bounds(0.0, rho_hi, estimate=fl.rho_est if math.isfinite(fl.rho_est) else rho_hi,
                                method="lyapunov-certificate P_K (upper bound; lower bound 0)")
    cx = _enclose_Xi(system, K, F, (fl.Xi, x_products), facts, tight=tight, use_arb=use_arb)
    Xe = cx.enclosure
    cost = _cost(facts, Pe, Xe, M, tight=tight)
    Ge, gn = _gradient(facts, (F, RK), cp, cx)
    resid = _rel_residual_enclosure(as_ball(cp.residual), Pe.center) if tight else None
    if tight and cx.residual is not None:
        r2 = _rel_residual_enclosure(as_ball(cx.residual), Xe.center)
        if resid.certified and r2.certified:
            resid = Enclosure.from_bounds(max(resid.lo, r2.lo), max(resid.hi, r2.hi),
                                          estimate=max(resid.estimate, r2.estimate), method="fast-residual")
    return CertifiedEvaluation(True, rho, cost, Pe, Xe, Ge, Xe.reason, gn, resid, K)


def _state_weight(K: np.ndarray, facts: SystemFacts, RK: Any, p_products: Any, products: Any) -> tuple[Any, Any]:
    """The enclosure of ``M = Q + K^T R K`` (and the diagonal of ``Q`` when ``M`` is exactly ``Q``)."""
    if RK is None:
        return facts.Q, facts.q_diag
    Kt = RK.T if RK.c is K else Ball.exact(K.T)      # R = I: K^T K (a syrk, exactly symmetric)
    # (the center need not be symmetric: the residual is symmetrized after C is added)
    if facts.q_diag is not None and p_products is not None and facts.R.kind == "identity":
        # the evaluation's M = fl(Q + fl(K^T K)): bound the product (not recomputed), then the diagonal sum
        return _add_diagonal(ball_product(Kt, RK, None), facts.q_diag, center=products[3]), None
    KRK = Kt @ RK
    return (_add_diagonal(KRK, facts.q_diag) if facts.q_diag is not None else facts.Q + KRK), None


def _enclose_P(system: NetworkedSystem, K: np.ndarray, F: Ball, M: Any, given: tuple, facts: SystemFacts, *,
               tight: bool, use_arb: bool) -> Any:
    """``P_K`` with its own certificate: ``lambda_min(M) >= lambda_min(Q)`` since ``K^T R K >= 0``; for a
    singular (positive semidefinite) ``Q`` no such bound, and :func:`enclose_lyapunov` proves stability
    with the certificate of the identity right-hand side (one more floating solve).  When the norm-wise
    bounds are too loose (or ``tight``): entrywise bounds, and the residual in ball arithmetic for
    moderate sizes.  ``given = (P, diagonal of M or None, residual products or None)``."""
    P, m_diag, p_products = given
    q_lo = facts.q_min.lo if facts.q_min.certified and facts.q_min.lo > 0 else None
    cp = enclose_lyapunov(F, M, P, transpose_left=True, known=Known(c_lower=q_lo, c_diag=m_diag, products=p_products),
                          tight=tight)
    if cp.stable is None or (tight and use_arb):
        cp2 = enclose_lyapunov(closed_loop_midrad(system, K), _M_midrad(system, K), P, transpose_left=True,
                               known=Known(c_lower=q_lo), tight=tight, arb=use_arb)
        if cp.stable is None or (cp2.stable is True and cp2.enclosure.radius <= cp.enclosure.radius):
            cp = cp2
    return cp


def _enclose_Xi(system: NetworkedSystem, K: np.ndarray, F: Ball, given: tuple, facts: SystemFacts, *,
                tight: bool, use_arb: bool) -> Any:
    """``Xi_K``, knowing ``rho(F) < 1``; entrywise (and in ball arithmetic) when the norm-wise enclosure
    fails or ``tight``.  ``given = (Xi, residual products or None)``."""
    Xi, x_products = given
    psi_lo = facts.psi_min.lo if facts.psi_min.certified and facts.psi_min.lo > 0 else None
    cx = enclose_lyapunov(F, facts.Psi, Xi, transpose_left=False, tight=tight,
                          known=Known(c_lower=psi_lo, stable=True, c_diag=facts.psi_diag, products=x_products))
    if not cx.enclosure.certified or (tight and use_arb):
        cx2 = enclose_lyapunov(closed_loop_midrad(system, K), MidRad.exact(facts.Psi.c), Xi, transpose_left=False,
                               known=Known(c_lower=psi_lo, stable=True), tight=tight, arb=use_arb)
        if not cx.enclosure.certified or (cx2.enclosure.certified and cx2.enclosure.radius <= cx.enclosure.radius):
            cx = cx2
    return cx


def _cost(facts: SystemFacts, Pe: MatrixEnclosure, Xe: MatrixEnclosure, M: Any, *, tight: bool) -> Enclosure:
    """``C(K) = tr(P Psi) + sigma0^2 tr R`` with ``|tr((P - P~) Psi)| <= ||P - P~|| ||Psi||_*``; with ``tight``
    intersected with ``tr(M Xi_K)`` (``M`` in a ball and ``Xi~ > 0``)."""
    W = facts.Psi.c if facts.psi_symmetric else facts.Psi.c.T
    c1 = trace_product_enclosure(Pe, W, w_nuclear_upper=facts.psi_nuclear_upper, method="fast-residual",
                                 w_diag=facts.psi_diag) + facts.noise
    if not (Xe.certified and tight):
        return c1
    Xc, Mc = Xe.center, M.c
    xi_tr = _exact_sum_enclosure(np.diag(Xc).copy(), "trace")
    m_tr = _exact_sum_enclosure(np.diag(Mc).copy(), "trace")
    m_nuc = add_up(m_tr.hi, mul_up(float(Mc.shape[0]), M.rad))
    s = trace_product_enclosure(MatrixEnclosure(Xc, 0.0, True), Mc, w_nuclear_upper=0.0)
    rad = add_up(mul_up(M.rad, xi_tr.hi), mul_up(m_nuc, Xe.radius))
    c2 = Enclosure.from_bounds(add_down(s.lo, -rad), add_up(s.hi, rad), estimate=s.estimate) + facts.noise
    lo, hi = max(c1.lo, c2.lo), min(c1.hi, c2.hi)
    if lo <= hi:
        return Enclosure.from_bounds(lo, hi, estimate=c1.estimate, method="fast-residual (P and Xi)")
    # cannot happen when both enclosures are correct
    return Enclosure.undecided(c1.estimate, "the two cost enclosures are disjoint (internal error)")


def _gradient(facts: SystemFacts, loop: tuple, cp: Any, cx: Any) -> tuple[MatrixEnclosure, Enclosure]:
    """``grad C(K) = 2 E Xi`` with ``E = R K - B^T P~ F`` (``loop = (F, RK)``), and its Frobenius norm."""
    F, RK = loop
    Pe, Xe = cp.enclosure, cx.enclosure
    PF = as_ball(cp.product)                          # P~ F
    BtPF = facts.B.left(PF, transpose=True)
    E = (RK - BtPF) if RK is not None else -BtPF
    Xb = cx.center_ball if cx.center_ball is not None else Ball.exact(Xe.center)
    G = E @ Xb
    Gc = G.c                                          # a fresh product: doubled in place (exact)
    Gc *= 2.0
    if not (Xe.certified and Pe.certified):
        reason = Xe.reason or "Xi_K not certified"
        return MatrixEnclosure.undecided(Gc, reason), Enclosure.undecided(float(np.linalg.norm(Gc)), reason)
    e_norm = E.norm2_upper()
    f_norm = F.norm2_upper()
    xi_norm = add_up(max_eigenvalue_upper(Xb, tight=False), Xe.radius)
    b_norm = facts.B.ball.norm2_upper()
    grad_rad = mul_up(2.0, add_up(G.rad, add_up(mul_up(e_norm, Xe.radius),
                                                mul_up(mul_up(b_norm, Pe.radius), mul_up(f_norm, xi_norm)))))
    return MatrixEnclosure(Gc, grad_rad, True, None, "fast-residual"), _norm_ball_enclosure(Gc, grad_rad, "fast-residual")


__all__ = ["CertifiedEvaluation", "certified_evaluation", "SystemFacts", "system_facts", "closed_loop_ball"]
