"""A certified bracket ``[lower, upper]`` on the optimal cost ``C(K*)``, without an SDP solver.

Upper bound: ``C(K*) <= C(K~)`` for any stabilizing ``K~`` (``K*`` minimizes ``C``
over stabilizing gains), so the certified cost enclosure of the computed,
certified-stabilizing gain ``K~ ~ K*`` gives ``upper = hi(C(K~))``.

Lower bound (derived here; the Riccati LMI is standard, e.g. Balakrishnan &
Vandenberghe 2003 for the discrete-time LQR SDP): if a symmetric ``P`` satisfies

    H(P) = [[A^T P A - P + Q, A^T P B], [B^T P A, R + B^T P B]] >= 0,

then for every stabilizing ``K`` the congruence ``T = [[I, 0], [-K, I]]`` gives
``T^T H T = [[A_K^T P A_K - P + Q + K^T R K, *], [*, *]] >= 0``, so
``L_K(P) <= Q + K^T R K = L_K(P_K)`` with ``L_K(Z) = Z - A_K^T Z A_K``; ``L_K^{-1}`` is
monotone, hence ``P <= P_K``, and with ``Psi >= 0``

    tr(P Psi) + sigma0^2 tr R <= C(K)   for every stabilizing K,   so <= C(K*).

We take ``P = (1 - delta) P~`` (``P~`` the floating ``P_{K~}``, ``delta = 2^-k``) and
prove ``T~^T H(P) T~ > 0`` (``T~`` built from the floating ``K~``, exactly invertible)
with midpoint-radius arithmetic and ``isspd``.  In these coordinates the
matrix is ``[[delta M + (1 - delta) Res, -E^T], [-E, R + (1 - delta) B^T P~ B]]``
(``M = Q + K~^T R K~``, ``Res`` the Lyapunov residual, ``E`` nearly zero at the
optimum), positive definite for small ``delta`` once ``delta lambda_min(M)``
dominates the rounding errors; the relative loss of the bound is ``delta``.
(Using ``P* - delta I``, as one might first try, needs ``||A_{K*}||_2 < 1``; the
scaling ``(1 - delta) P~`` needs nothing.)  When ``M`` is singular (a positive semidefinite ``Q``)
``delta M`` need not dominate the residual; then ``P = P~ - t Y`` is tried, ``Y`` the floating
solution of ``Y = I + F~^T Y F~``, whose top-left block is about ``Res + t I`` (derived here; the LMI
is proven for the exact ``P`` used, so the bound holds for any ``Y``).  If nothing works, the weak
bound ``P* >= Q`` gives ``C(K*) >= tr(Q Psi) + sigma0^2 tr R``.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory.lqr import optimal_controller
>>> sys = paper_system("line", n=8)
>>> opt = optimal_controller(sys)
>>> b = optimal_cost_bracket(sys, opt)
>>> b.certified and b.rel_width < 1e-8 and bool(b.contains(opt.cost))
True
"""
from __future__ import annotations

import numpy as np

from .. import lqr, mateqn
from ..system import NetworkedSystem
from .enclosure import Enclosure, add_down, mul_down
from .evaluation import certified_evaluation, system_facts
from .fast import ETA, U, MidRad, certify_pd, inflate, midrad_matmul
from .lyapunov import MatrixEnclosure, trace_product_enclosure

#: Exponents k of delta = 2^-k tried, smallest delta (tightest bound) first.
DELTA_EXPONENTS = (40, 36, 32, 28, 24, 20, 16, 12, 8)


def _lmi_blocks(system: NetworkedSystem, K: np.ndarray, P: np.ndarray):
    """Midpoint-radius enclosures of the pieces of ``T^T H(s P) T`` that do not depend on the scale ``s``.

    ``P`` must be exactly symmetric (then ``F^T P = (P F)^T`` exactly).  An identity ``B`` and a
    diagonal ``R`` (the paper's systems) are used as such: three matrix products instead of nine.
    """
    Km = MidRad.exact(K)
    Pm = MidRad.exact(P)
    A, Q = MidRad.exact(np.asarray(system.A, float)), MidRad.exact(np.asarray(system.Q, float))
    Bn, Rn = np.asarray(system.B, float), np.asarray(system.R, float)
    b_identity = Bn.shape[0] == Bn.shape[1] and np.array_equal(Bn, np.eye(Bn.shape[0]))
    r_diag = np.array_equal(Rn, np.diag(np.diag(Rn)))
    R = MidRad.exact(Rn)
    if b_identity:
        F = A - Km
    else:
        B = MidRad.exact(Bn)
        F = A - midrad_matmul(B, Km)
    if r_diag:
        RK = _scale_rows(Km, np.diag(Rn))                   # R K
        KR = RK.T                                           # K^T R = (R K)^T, R diagonal
    else:
        RK = midrad_matmul(R, Km)
        KR = midrad_matmul(Km.T, R)
    M = Q + midrad_matmul(Km.T, RK)
    PF = midrad_matmul(Pm, F)
    G1 = midrad_matmul(F.T, PF) - Pm            # F^T P F - P
    if b_identity:
        G2 = PF.T                               # F^T P B = (P F)^T
        G3 = Pm                                 # B^T P B = P
    else:
        PB = midrad_matmul(Pm, B)
        G2 = midrad_matmul(F.T, PB)             # F^T P B
        G3 = midrad_matmul(B.T, PB)             # B^T P B
    return M, G1, G2, G3, KR, R


def _scale_rows(X: MidRad, d: np.ndarray) -> MidRad:
    """Enclosure of ``diag(d) X`` for an exact ``d``: one rounding per entry (``|fl(ab) - ab| <= u |fl(ab)|``
    up to underflow)."""
    c = d[:, None] * X.c
    r = U * np.abs(c) + ETA
    if not X.is_exact:
        r = r + np.abs(d)[:, None] * X.radius_array()
    return MidRad(c, inflate(r, 3))


def _assemble(s: float, M, G1, G2, G3, KR, R) -> MidRad:
    TL = (G1.scale(s) + M)
    OFF = G2.scale(s) - KR
    BR = R + G3.scale(s)
    c = np.block([[TL.c, OFF.c], [OFF.c.T, BR.c]])
    r = np.block([[TL.radius_array(), OFF.radius_array()], [OFF.radius_array().T, BR.radius_array()]])
    return MidRad(c, r).symmetric_part()


def riccati_lmi_lower_bound(system: NetworkedSystem, K: np.ndarray, P: np.ndarray
                            ) -> tuple[float | None, float | None, str]:
    """A proven lower bound of ``C(K*)`` from the Riccati LMI at ``(1 - delta) P``.

    Returns ``(lower, delta, message)``; ``lower`` is None when no ``delta`` in
    :data:`DELTA_EXPONENTS` gives a proven LMI.
    """
    facts = system_facts(system)
    if not (facts.psi_min.certified and facts.psi_min.lo >= 0):
        return None, None, "Psi is not proven positive semidefinite"
    P = np.asarray(P, float)
    if not np.array_equal(P, P.T):
        P = 0.5 * (P + P.T)
    blocks = _lmi_blocks(system, np.asarray(K, float), P)
    W = system.Psi if facts.psi_symmetric else system.Psi.T
    base = trace_product_enclosure(MatrixEnclosure(P, 0.0, True), W, w_nuclear_upper=0.0)
    for k in DELTA_EXPONENTS:
        delta = 2.0 ** -k
        s = 1.0 - delta                           # exact
        ok, _ = certify_pd(_assemble(s, *blocks))
        if ok:
            # tr((1 - delta) P Psi) >= (1 - delta) lo(tr(P Psi)) when that is >= 0
            lo_tr = mul_down(s, base.lo) if base.lo >= 0 else base.lo
            return add_down(lo_tr, facts.noise.lo), delta, f"Riccati LMI proven at P = (1 - 2^-{k}) P_K~"
    # a singular M = Q + K~^T R K~ (for example a singular Q): the scaling adds delta M, which does not
    # dominate the residual on M's null space; shift by the solution Y of Y = I + F~^T Y F~ instead:
    # at P = P~ - t Y the top-left block is Res + t (Y - F~^T Y F~) ~ Res + t I (derived here; the LMI
    # is still proven for the exact P used, so the bound holds whatever Y is)

    Fc = np.asarray(system.A, float) - np.asarray(system.B, float) @ np.asarray(K, float)
    try:
        Y = mateqn.solve_lyapunov(Fc, np.eye(P.shape[0]), transpose_left=True)
    except (ValueError, np.linalg.LinAlgError, ArithmeticError):
        Y = None
    if Y is not None and np.all(np.isfinite(Y)):
        Y = 0.5 * (Y + Y.T)
        scale = float(np.linalg.norm(P, 2)) / max(float(np.linalg.norm(Y, 2)), np.finfo(float).tiny)
        for k in DELTA_EXPONENTS:
            t = scale * 2.0 ** -k
            Pt = P - t * Y                                # exactly symmetric (both are)
            ok, _ = certify_pd(_assemble(1.0, *_lmi_blocks(system, np.asarray(K, float), Pt)))
            if ok:
                lo = trace_product_enclosure(MatrixEnclosure(Pt, 0.0, True), W, w_nuclear_upper=0.0).lo
                return add_down(lo, facts.noise.lo), t, (f"Riccati LMI proven at P = P_K~ - t Y, t = {t:.3g} "
                                                         "(Y: Lyapunov solution with identity right-hand side)")
    return None, None, "the Riccati LMI could not be proven for any delta tried"


def optimal_cost_bracket(system: NetworkedSystem, optimal=None, *, certified=None) -> Enclosure:
    """Enclosure ``[lower, upper]`` of the optimal cost ``C(K*)`` (``K*`` the exact DARE optimum).

    Parameters
    ----------
    system : NetworkedSystem
    optimal : netlqr_theory.lqr.OptimalController, optional
        The floating optimum (its gain ``K~`` and ``P_{K~}`` are the centers).

    Returns
    -------
    Enclosure
        ``upper``: certified ``C(K~)`` of the certified-stabilizing floating gain;
        ``lower``: the Riccati-LMI bound (module docstring), or the weak bound
        ``tr(Q Psi) + sigma0^2 tr R`` if the LMI cannot be proven (``method`` says
        which).  The enclosure contains both ``C(K*)`` and ``C(K~)``.  Undecided if
        ``K~`` is not proven stabilizing.
    certified : CertifiedEvaluation, optional
        ``certified_evaluation(system, K~)`` if already computed (reused).
    """
    opt = optimal if optimal is not None else lqr.optimal_controller(system)
    ce = certified
    if ce is None or not np.array_equal(getattr(ce, "K", None), opt.K):
        ce = certified_evaluation(system, opt.K, evaluation=opt.evaluation)
    if ce.stable is not True or not ce.cost.certified:
        return Enclosure.undecided(float(opt.cost), f"the computed optimal gain is not certified: {ce.reason}",
                                   method="bracket")
    upper = ce.cost.hi
    lower, delta, msg = riccati_lmi_lower_bound(system, opt.K, ce.P.center)
    method = f"lower: {msg}; upper: certified C(K~)"
    if lower is None:
        facts = system_facts(system)
        W = system.Psi if facts.psi_symmetric else system.Psi.T
        qpsi = trace_product_enclosure(MatrixEnclosure(np.asarray(system.Q, float), 0.0, True), W,
                                       w_nuclear_upper=0.0)
        if not (facts.psi_min.certified and facts.psi_min.lo >= 0):
            return Enclosure.undecided(float(opt.cost), msg, method="bracket")
        lower = add_down(qpsi.lo, facts.noise.lo)
        method = f"lower: P* >= Q (weak; {msg}); upper: certified C(K~)"
    if not lower <= upper:
        return Enclosure.undecided(float(opt.cost), "bracket bounds crossed (internal error)", method="bracket")
    return Enclosure.from_bounds(lower, upper, estimate=float(opt.cost), method=method)


__all__ = ["optimal_cost_bracket", "riccati_lmi_lower_bound", "DELTA_EXPONENTS"]
