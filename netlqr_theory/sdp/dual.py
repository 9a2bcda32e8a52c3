"""Certified lower bounds on ``C(K*)`` from a value matrix ``P`` (weak duality, repaired).

Weak duality (derived here; ``docs/sdp.md``).  For a symmetric ``P`` let

    M(P) = [[Q + A^T P A - P, A^T P B], [B^T P A, R + B^T P B]].

For every stabilizing ``K`` (``A_K = A - B K``, ``Xi_K`` from ``sigma_K``), the
Lyapunov identity ``tr(P Psi) = tr((P - A_K^T P A_K) Xi_K)`` gives

    C(K) - tr(P Psi) - sigma0^2 tr R = tr([I; -K]^T M(P) [I; -K] Xi_K),

so ``M(P) >= 0`` implies ``C(K) >= tr(P Psi) + sigma0^2 tr R`` for *every*
stabilizing ``K`` -- in particular ``C(K*)`` and the optimal cost over ``M^r``.

Repair.  A solver's ``P`` (or the DARE solution, for which ``M(P*)`` is
singular) satisfies ``M(P) >= 0`` only up to rounding; its raw value may
exceed the optimum.  Because ``M`` is affine,

    M(alpha P) = alpha M(P) + (1 - alpha) diag(Q, R),

so with a certified ``lambda_min(M(P)) >= mu`` and
``lambda_min(diag(Q, R)) >= c > 0``, the scaled point ``alpha P`` with
``alpha = c / (c - mu)`` (``alpha = 1`` when ``mu >= 0``), rounded down, is
*exactly* feasible, and

    C(K*) >= alpha tr(P Psi) + sigma0^2 tr R,

evaluated with outward rounding.  Before certifying, ``P`` is pre-scaled in
floating point by the same formula with a small positive target
``lambda_min = 1000 size eps ||M(P)||`` instead of 0, so that a point that is
feasible only up to rounding (the DARE solution) gets a certificate with
``alpha = 1`` and loses only about ``1e-12`` relatively.  This is the repair-then-bound scheme of
Jansson, Chaykin and Keil's VSDP (2007), specialised to the Bellman LMI: the
eigenvalue bound ``mu`` comes from :func:`netlqr_theory.certify.min_eigenvalue`
applied to a midpoint-radius enclosure of ``M(P)``.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory.lqr import optimal_controller
>>> s = paper_system("line", n=8)
>>> opt = optimal_controller(s)
>>> b = dual_lower_bound(s, opt.P)
>>> b.certified and b.lower <= opt.cost and (opt.cost - b.lower) < 1e-10 * opt.cost
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..certify import min_eigenvalue, optimal_cost_bracket
from ..certify.enclosure import add_down, add_up, div_down, mul_down
from ..certify.evaluation import system_facts
from ..certify.fast import MidRad, certify_pd, matmul3
from ..certify.lyapunov import MatrixEnclosure, trace_product_enclosure
from ..display import summary_repr
from ..errors import InputError
from ..lqr import optimal_controller
from ..system import NetworkedSystem
from .covariance import bellman_matrix

#: Floating pre-repair targets, tried in turn: lambda_min(M(alpha0 P)) = factor * size * eps * ||M(P)||_2.
PRE_REPAIR_MARGINS = (1e3, 1e5, 1e7)


@dataclass(frozen=True)
class DualBound:
    """A lower bound ``C(K*) >= lower`` from a value matrix ``P``.

    Attributes
    ----------
    lower : float
        When ``certified``: a binary64 number proven ``<= C(K*)`` (and ``<=
        C(K)`` for every stabilizing ``K``).  Otherwise the floating estimate
        of the repaired bound (no claim).
    certified : bool
    estimate : float
        The raw, unrepaired dual value ``tr(P Psi) + sigma0^2 tr R`` in floating point.
    alpha : float
        The total repair factor: the bound is that of ``alpha P`` (``1`` when
        ``P`` was feasible with a margin).
    mu_lower : float or None
        Certified lower bound of ``lambda_min(M(alpha0 P))`` after the floating
        pre-repair ``alpha0`` (module docstring).
    source : str
        Where ``P`` came from (for example ``"dare"`` or ``"sdp:scs-value"``).
    method : str
    reason : str or None
        Why the bound is not certified.
    """

    __repr__ = summary_repr

    lower: float
    certified: bool
    estimate: float
    alpha: float
    mu_lower: float | None
    source: str
    method: str
    reason: str | None = None


def bellman_enclosure(system: NetworkedSystem, P: np.ndarray):
    """Midpoint-radius enclosure (:class:`netlqr_theory.certify.fast.MidRad`) of the exact ``M(P)``.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.sdp.covariance import bellman_matrix
    >>> s = paper_system("line", n=3)
    >>> E = bellman_enclosure(s, np.eye(3))
    >>> M = bellman_matrix(np.eye(3), s.A, s.B, s.Q, s.R)
    >>> bool(np.all(np.abs(M - E.c) <= E.r))
    True
    """
    P = MidRad.exact(P)
    A, B, Q, R = (MidRad.exact(X) for X in (system.A, system.B, system.Q, system.R))
    top = matmul3(A.T, P, A) + Q - P
    mid = matmul3(A.T, P, B)
    bot = matmul3(B.T, P, B) + R
    c = np.block([[top.c, mid.c], [mid.c.T, bot.c]])
    r = np.block([[top.radius_array(), mid.radius_array()], [mid.radius_array().T, bot.radius_array()]])
    return MidRad(c, r).symmetric_part()


def _trace_product_lower(system: NetworkedSystem, P: np.ndarray) -> tuple[float, float]:
    """``(estimate, certified lower bound)`` of ``tr(P Psi)`` (the certification layer's trace enclosure)."""

    facts = system_facts(system)
    W = system.Psi if facts.psi_symmetric else system.Psi.T
    e = trace_product_enclosure(MatrixEnclosure(P, 0.0, True), W, w_nuclear_upper=0.0)
    return e.estimate, e.lo


def _noise_lower(system: NetworkedSystem) -> float:
    """A certified lower bound of ``sigma0^2 tr R``."""
    return system_facts(system).noise.lo


def dual_lower_bound(system: NetworkedSystem, P: np.ndarray, *, source: str = "given",
                     certify: bool = True) -> DualBound:
    """Certified lower bound on ``C(K*)`` from a (possibly slightly infeasible) value matrix ``P``.

    Parameters
    ----------
    system : NetworkedSystem
    P : (d_x, d_x) array
        Candidate value matrix: the dual ``P`` of an SDP solve, the DARE
        solution, or anything symmetric (the symmetric part is used).
    source : str
        Recorded in the result.
    certify : bool
        False: skip the certified eigenvalue (the result is then uncertified).

    Returns
    -------
    DualBound
        ``lower <= C(K*)`` proven when ``certified``.  Certification fails
        (``certified=False``, ``reason`` set) when the smallest eigenvalue of
        ``M(P)`` cannot be enclosed or ``Q``, ``R`` are not proven positive definite.

    Raises
    ------
    InputError
        ``P`` of the wrong shape or not finite.
    """

    P = np.array(P, dtype=float)
    d = system.d_x
    if P.shape != (d, d) or not np.all(np.isfinite(P)):
        raise InputError(f"P must be a finite ({d}, {d}) matrix, got shape {P.shape}", culprit="P")
    P = 0.5 * (P + P.T)   # exactly symmetric (fl(a + b) = fl(b + a)); the bound is about this P
    trR = float(np.trace(system.R))
    noise = system.sigma0 ** 2 * trR
    est_tr, tr_lo = _trace_product_lower(system, P)
    raw = est_tr + noise
    if not certify:
        mu = float(np.linalg.eigvalsh(bellman_matrix(P, system.A, system.B, system.Q, system.R))[0])
        c = min(float(np.linalg.eigvalsh(system.Q)[0]), float(np.linalg.eigvalsh(system.R)[0]))
        alpha = 1.0 if mu >= 0 else c / (c - mu)
        return DualBound(alpha * est_tr + noise, False, raw, alpha, None, source, "repaired dual (floating point)",
                         "certification skipped")
    # Pre-repair in floating point: shrink P towards 0 until M(P) has a margin tau above the rounding
    # level, then prove M(alpha0 P) positive definite (Rump's isspd).  The certificate is about the
    # exact binary64 matrix alpha0 P actually bounded, so the floating steps need no error analysis.

    M0 = bellman_matrix(P, system.A, system.B, system.Q, system.R)
    w0 = float(np.linalg.eigvalsh(0.5 * (M0 + M0.T))[0])
    normM = max(float(np.linalg.norm(M0, 2)), np.finfo(float).tiny)
    c_f = min(float(np.linalg.eigvalsh(system.Q)[0]), float(np.linalg.eigvalsh(system.R)[0]))
    method = "repaired dual + certified positive definiteness (VSDP-style)"
    for factor in PRE_REPAIR_MARGINS:
        tau = factor * M0.shape[0] * np.finfo(float).eps * normM
        alpha0 = (c_f - tau) / (c_f - w0) if w0 < tau < c_f else 1.0
        P1 = alpha0 * P if alpha0 != 1.0 else P
        enc = bellman_enclosure(system, P1)
        if certify_pd(enc, scale=False)[0] or certify_pd(enc)[0]:
            _, lo1 = _trace_product_lower(system, P1)
            return DualBound(add_down(lo1, _noise_lower(system)), True, raw, float(alpha0), 0.0, source, method)
    # Fallback: a certified (possibly negative) lower bound of lambda_min(M(P)) and the exact repair.
    mu_enc = min_eigenvalue(bellman_enclosure(system, P))
    cq, cr = min_eigenvalue(system.Q), min_eigenvalue(system.R)
    method = "repaired dual + certified lambda_min (VSDP-style)"
    if not (mu_enc.certified and cq.certified and cr.certified):
        why = mu_enc.reason or cq.reason or cr.reason or "eigenvalue not certified"
        return DualBound(-math.inf, False, raw, float("nan"), None, source, method, why)
    c_lo = min(cq.lo, cr.lo)
    if not c_lo > 0:
        return DualBound(-math.inf, False, raw, float("nan"), mu_enc.lo, source, method,
                         "Q and R not proven positive definite (no repair direction)")
    mu_lo = mu_enc.lo
    alpha = 1.0 if mu_lo >= 0 else div_down(c_lo, add_up(c_lo, -mu_lo))
    if not 0 < alpha <= 1:
        return DualBound(-math.inf, False, raw, alpha, mu_lo, source, method, "repair factor out of range")
    # alpha * tr(P Psi) rounded down (tr may have either sign)
    lower = add_down(mul_down(alpha, tr_lo), _noise_lower(system))
    return DualBound(lower, True, raw, alpha, mu_lo, source, method, None)



def optimal_cost_lower_bound(system: NetworkedSystem, *, optimal=None, P_candidates: dict | None = None,
                             certify: bool = True) -> DualBound:
    """The best certified lower bound on ``C(K*)`` among the DARE solution and other candidates.

    Parameters
    ----------
    optimal : OptimalController, optional
        The DARE optimum (computed if not given); its bound is the lower end of
        :func:`netlqr_theory.certify.optimal_cost_bracket` (uncertified
        floating repair of ``P*`` when ``certify=False``).
    P_candidates : dict, optional
        ``{source name: P}``, for example SDP dual points.

    Returns
    -------
    DualBound
        The certified bound with the largest ``lower`` (an uncertified one only
        if none could be certified).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import optimal_controller
    >>> s = paper_system("cycle", n=7)
    >>> b = optimal_cost_lower_bound(s)
    >>> b.source, b.certified, b.lower <= optimal_controller(s).cost
    ('dare', True, True)
    """
    opt = optimal if optimal is not None else optimal_controller(system)
    if certify:
        # the DARE point: the certification layer's Riccati-LMI bracket (same weak-duality argument,
        # in coordinates adapted to K*)

        enc = optimal_cost_bracket(system, opt)
        bounds = [DualBound(enc.lo if enc.certified else -math.inf, enc.certified, float(opt.cost), float("nan"),
                            None, "dare", f"certify.optimal_cost_bracket ({enc.method})", enc.reason)]
    else:
        bounds = [dual_lower_bound(system, opt.P, source="dare", certify=False)]
    bounds += [dual_lower_bound(system, P, source=name, certify=certify)
               for name, P in (P_candidates or {}).items()]
    good = [b for b in bounds if b.certified]
    pool = good if good else bounds
    return max(pool, key=lambda b: b.lower)


__all__ = ["DualBound", "dual_lower_bound", "optimal_cost_lower_bound", "bellman_enclosure"]
