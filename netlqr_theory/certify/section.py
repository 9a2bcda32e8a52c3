"""The certification of ``netlqr verify``: enclosures for the sections "optimal" and "initial".

:func:`enclose_optimal` and :func:`enclose_initial` take plain inputs (the
system, the floating optimum or evaluation of ``K0`` as centers: nothing is
solved again except the Lyapunov certificates of the spectral-radius
enclosures) and the section dict being built; the report's sections call them
where they compute the values.  For each numeric field ``x`` they can enclose,
they add the sibling ``x_enclosure: [lo, hi]``; the exact real number (for the
binary64 data of the system and the computed gains) lies in ``[lo, hi]``.
Fields it cannot enclose get ``x_enclosure: null`` and ``x_note: "floating
point, uncertified: <reason>"``.  ``initial.stable`` and ``optimal.stabilizing``
become three-valued (``true`` / ``false`` proven, ``null`` undecided) with a
``*_reason``.  The section ``report["certification"]`` lists the methods, the
relative widths, the assumptions and the timings.

What "certified" means: ``x_enclosure = [lo, hi]`` is a theorem about the exact
real number, proven by the methods listed, under the assumptions listed
(IEEE binary64 round-to-nearest arithmetic, BLAS without Strassen-type
products, LAPACK Cholesky obeying the standard backward error bound).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .bracket import optimal_cost_bracket
from .enclosure import UNCERTIFIED, Enclosure, add_down, add_up, mul_up
from .evaluation import certified_evaluation, closed_loop_midrad, system_facts
from .fast import MidRad, inflate, nonneg_norm2_upper
from .primitives import certify_stability, rho_lower_bound, spectral_radius_enclosure, symmetric_norm


ASSUMPTIONS = [
    "IEEE 754 binary64 arithmetic, rounding to nearest, gradual underflow",
    "matrix products by ordinary inner products in any order, fused multiply-add allowed, "
    "no Strassen-type fast multiplication (OpenBLAS, MKL, reference BLAS)",
    "LAPACK dpotrf (Cholesky) satisfies Demmel's componentwise backward error bound",
    "the exact data are the binary64 numbers stored in the system (A, B, Q, R, Psi, sigma0) "
    "and the binary64 gains K0 and K~ (the computed optimum)",
]

METHODS = {
    "stability": "verified Lyapunov certificate: floating P~ with L(P~) = Q + K^T R K - Res >= (lambda_min(Q) - "
                 "||Res||) I proven, P~ > 0 proven by isspd (Rump 2006); instability by an indefinite certificate",
    "spectral_radius": "two-sided: exact symmetric eigenvalue enclosures when A - BK is exactly symmetric, "
                       "else Lyapunov certificates of the scaled matrices A_K / (rho~ (1 +- m)); above "
                       "n = 1000 for a nearly symmetric A - BK: upper bound ||sym||_2 + ||skew||_2",
    "cost": "C(K) = tr(P_K Psi) + sigma0^2 tr R with ||P_K - P~||_2 <= ||Res|| lambda_max(P~) / c "
            "(monotone inverse Lyapunov operator), intersected with the same bound via tr(M Xi_K)",
    "optimal.cost": "bracket on C(K*): lower from the Riccati LMI H((1 - delta) P~) >= 0 proven by isspd, "
                    "upper = certified C(K~); it encloses both C(K*) and the cost of the computed gain K~",
    "gradient_norm": "||grad C(K)||_F from a spectral-norm ball around 2 E~ Xi~ (E = R K - B^T P_K A_K)",
    "lyapunov_residual": "the exact relative residuals of the floating P~, Xi~ (a certified upper bound)",
}


def _finite_list(e: Enclosure) -> list[float] | None:
    if not e.certified or not (math.isfinite(e.lo) and math.isfinite(e.hi)):
        return None
    return [float(e.lo), float(e.hi)]


def _put(section: dict, key: str, enc: Enclosure | None, widths: dict, prefix: str,
         reason: str | None = None) -> None:
    """Add ``key_enclosure`` (or null plus a note) next to ``key`` if the section has it."""
    if key not in section:
        return
    lst = _finite_list(enc) if enc is not None else None
    section[f"{key}_enclosure"] = lst
    if lst is None:
        why = reason or (enc.reason if enc is not None else None) or "not certified"
        section[f"{key}_note"] = f"{UNCERTIFIED}: {why}"
    else:
        rw = enc.rel_width
        widths[f"{prefix}.{key}"] = float(rw) if math.isfinite(rw) else None
        section.pop(f"{key}_note", None)


def _label(section: dict, key: str, why: str) -> None:
    if key in section and section.get(f"{key}_enclosure") is None:
        section[f"{key}_enclosure"] = None
        section[f"{key}_note"] = f"{UNCERTIFIED}: {why}"


#: Above this order the two-sided scaled-Lyapunov enclosure of ``rho`` (a few dense Lyapunov
#: solves) is replaced, for nearly symmetric closed loops, by the norm bound of :func:`_rho_enclosure`.
LARGE_N = 1000


def _rho_enclosure(F: Any, estimate: float | None, *, large_n: int | None = None) -> Enclosure:
    """Enclosure of ``rho(F)`` for the report.

    Up to :data:`LARGE_N` (or for an exactly symmetric ``F``, where symmetric eigenvalue enclosures
    cost two factorizations): :func:`~netlqr_theory.certify.primitives.spectral_radius_enclosure`.
    Larger nearly symmetric ``F = S + N`` (``S``, ``N`` the exact symmetric and skew parts,
    ``||N||_2 <= delta`` bounded by ``|N|``'s norm): ``rho(F) <= ||F||_2 <= ||S||_2 + delta`` with
    ``||S||_2 = max(lambda_max(S), -lambda_min(S))`` from symmetric eigenvalue enclosures, and
    ``rho(F) >= rho(S) - (2 n - 1) delta`` (derived here): every eigenvalue of ``S + t N``,
    ``0 <= t <= 1``, lies in the union ``U`` of the discs of radius ``delta`` around the eigenvalues of
    the normal ``S`` (Bauer-Fike); eigenvalues move continuously, so the connected component of ``U``
    that contains the extreme eigenvalue ``a`` of ``S`` holds an eigenvalue of ``F`` for every ``t``,
    including ``t = 1``; that component is a chain of at most ``n`` discs with real centers, so its
    points have modulus at least ``|a| - (2 n - 1) delta``.
    """

    Fm = F if isinstance(F, MidRad) else MidRad.exact(np.asarray(F, float))
    c = Fm.c
    n = c.shape[0]
    exact_sym = Fm.is_exact and np.array_equal(c, c.T)
    limit = LARGE_N if large_n is None else large_n
    if n <= limit or exact_sym:
        return spectral_radius_enclosure(Fm, estimate=estimate)
    skew = c - c.T
    if not float(np.abs(skew).max()) <= 1e-8 * max(float(np.abs(c).max()), 1e-300):
        return spectral_radius_enclosure(Fm, estimate=estimate)
    rho_s = symmetric_norm(Fm.symmetric_part())
    if rho_s is None:
        return spectral_radius_enclosure(Fm, estimate=estimate)
    r = Fm.radius_array()
    # |N| <= (|c - c^T| + r + r^T) / 2 entrywise (two roundings of nonnegative sums, one halving)
    nabs = inflate(0.5 * (np.abs(skew) + r + r.T), 3)
    delta = nonneg_norm2_upper(nabs)
    hi = add_up(rho_s.hi, delta)
    lo = max(add_down(rho_s.lo, -mul_up(float(2 * n - 1), delta)), 0.0)
    how = "rho(sym(F)) - (2n - 1) ||skew(F)||_2 (eigenvalue continuity)"
    if not lo > 0:
        lo, how = rho_lower_bound(Fm)
    est = estimate if estimate is not None and math.isfinite(estimate) else rho_s.estimate
    return Enclosure.from_bounds(min(lo, hi), hi, estimate=est,
                                 method=f"upper: ||sym(F)||_2 + ||skew(F)||_2 (nearly symmetric, n > {limit}); "
                                        f"lower: {how}")


@dataclass
class CertificationLog:
    """What the enclosures of a report's sections leave for its ``certification`` section: relative widths,
    what stayed undecided, timings.  Owned by the report; each ``enclose_*`` call adds to it."""

    widths: dict = field(default_factory=dict)
    undecided: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)


def enclose_optimal(system: Any, optimal: Any, section: dict, *, bracket: Enclosure | None = None,
                    log: CertificationLog | None = None) -> dict:
    """Attach to the ``optimal`` section being built (``section``: its floating values) the enclosures of
    ``C(K*)`` (the certified ``bracket`` when given, else :func:`optimal_cost_bracket`), the cost via
    ``Xi``, ``rho(A - BK*)``, the gradient norm and the residuals; ``stabilizing`` becomes the certified
    verdict.  Returns ``section``.

    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import optimal_controller
    >>> s = paper_system("line", n=5)
    >>> opt = optimal_controller(s)
    >>> sec = enclose_optimal(s, opt, {"cost": opt.cost, "stabilizing": True})
    >>> lo, hi = sec["cost_enclosure"]
    >>> bool(lo <= opt.cost <= hi), sec["stabilizing"]
    (True, True)
    """
    log = log if log is not None else CertificationLog()
    widths, undecided, timings = log.widths, log.undecided, log.timings
    opt_sec = section
    t0 = time.perf_counter()
    opt = optimal
    ce = certified_evaluation(system, opt.K, evaluation=opt.evaluation, tight=True)
    timings["optimal_evaluation"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if not ce.stable:
        bracket = Enclosure.undecided(opt.cost, ce.reason or "")
    elif bracket is None:
        bracket = optimal_cost_bracket(system, opt)
    timings["optimal_bracket"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if ce.stable:
        F = closed_loop_midrad(system, opt.K)
        rho = _rho_enclosure(F, float(opt.spectral_radius)).intersect(ce.rho)
    else:
        rho = ce.rho
    timings["optimal_spectral_radius"] = time.perf_counter() - t0
    _put(opt_sec, "cost", bracket, widths, "optimal")
    _put(opt_sec, "cost_via_xi", ce.cost, widths, "optimal")
    _put(opt_sec, "spectral_radius", rho, widths, "optimal")
    _put(opt_sec, "gradient_norm", ce.gradient_norm, widths, "optimal")
    _put(opt_sec, "lyapunov_residual", ce.lyapunov_residual, widths, "optimal")
    _label(opt_sec, "riccati_residual",
           "a floating-point diagnostic of the DARE solve; the certified statement about the optimum "
           "is optimal.cost_enclosure")
    if "stabilizing" in opt_sec:
        opt_sec["stabilizing"] = ce.stable
        opt_sec["stabilizing_reason"] = ("rho(A - B K~) < 1 proven by a verified Lyapunov certificate"
                                         if ce.stable else ce.reason)
    opt_sec["cost_enclosure_method"] = bracket.method if bracket.certified else bracket.reason
    opt_sec["spectral_radius_enclosure_method"] = rho.method
    if not bracket.certified:
        undecided.append(f"optimal.cost: {bracket.reason}")
    if ce.stable is not True:
        undecided.append(f"optimal.stabilizing: {ce.reason}")
    return opt_sec


def enclose_initial(system: Any, initial: Any, section: dict, *, log: CertificationLog | None = None) -> dict:
    """Attach to the ``initial`` section being built the certified stability verdict of ``K0`` (proven
    stable, proven unstable, or undecided, with the reason) and the enclosures of ``rho(A - BK0)``, the
    costs, the gradient norm and the residual.  ``initial``: the floating evaluation of ``K0`` (``None``
    when it does not stabilize).  Returns ``section``."""
    log = log if log is not None else CertificationLog()
    widths, undecided, timings = log.widths, log.undecided, log.timings
    ini = section
    t0 = time.perf_counter()
    K0 = np.asarray(system.K0, float)
    ce0 = certified_evaluation(system, K0, evaluation=initial, tight=True)
    timings["initial_evaluation"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    F0 = closed_loop_midrad(system, K0)
    if ce0.stable is None:
        rho0 = ce0.rho
    else:
        rho0 = _rho_enclosure(F0, _float_or_none(ini.get("spectral_radius")))
        rho0 = rho0.intersect(ce0.rho if ce0.stable else certify_stability(F0).rho)
    timings["initial_spectral_radius"] = time.perf_counter() - t0
    floating_stable = ini.get("stable")
    ini["stable"] = ce0.stable
    if ce0.stable is True:
        ini["stable_reason"] = "rho(A - B K0) < 1 proven by a verified Lyapunov certificate"
    elif ce0.stable is False:
        ini["stable_reason"] = "rho(A - B K0) > 1 proven (indefinite Lyapunov certificate)"
    else:
        ini["stable_reason"] = f"undecided: {ce0.reason}"
        undecided.append(f"initial.stable: {ce0.reason}")
    if floating_stable is not None and ce0.stable is not None and bool(floating_stable) != ce0.stable:
        ini["stable_note"] = (f"the floating-point test said stable={floating_stable}; the certified verdict "
                              f"is {ce0.stable}")
    if "stable_basis" in ini:
        ini["stable_basis"] = "verified Lyapunov certificate" if ce0.stable is not None else \
            "undecided (floating point eigenvalues only)"
    _put(ini, "spectral_radius", rho0, widths, "initial")
    if ce0.stable is True:
        for key, enc in (("cost", ce0.cost), ("cost_via_xi", ce0.cost), ("gradient_norm", ce0.gradient_norm),
                         ("lyapunov_residual", ce0.lyapunov_residual)):
            _put(ini, key, enc, widths, "initial")
    else:
        for key in ("cost", "cost_via_xi", "gradient_norm", "lyapunov_residual"):
            if isinstance(ini.get(key), (int, float)) and not isinstance(ini.get(key), bool):
                _put(ini, key, None, widths, "initial", reason=f"K0 not proven stabilizing: {ce0.reason}")
    ini["spectral_radius_enclosure_method"] = rho0.method if rho0.certified else rho0.reason
    return ini


def certification_section(system: Any, log: CertificationLog) -> dict:
    """The report's ``certification`` section: what certified means, the methods, the relative widths,
    the assumptions (and which were proven), what stayed undecided, the timings."""
    t0 = time.perf_counter()
    facts = system_facts(system)
    log.timings["system_facts"] = time.perf_counter() - t0
    psi_pd = facts.psi_min.certified and facts.psi_min.lo > 0
    q_pd = facts.q_min.certified and facts.q_min.lo > 0
    undecided = list(log.undecided)
    assumptions_checked = {
        "Q positive definite (proven)": bool(q_pd),
        "Psi positive definite (proven)": bool(psi_pd),
        "R positive semidefinite (proven)": facts.r_psd is True,
    }
    # a singular (positive semidefinite) Q is accepted: the enclosures above do not need Q > 0 (the
    # P_K certificate then uses the identity right-hand side), so only a Q the system itself
    # declared positive definite but that could not be proven so is an undecided assumption
    needed = dict(assumptions_checked)
    if not getattr(system, "Q_positive_definite", True):
        needed.pop("Q positive definite (proven)")
    for k, v in needed.items():
        if not v:
            undecided.append(f"assumption not proven: {k}")
    log.timings["total"] = sum(v for k, v in log.timings.items() if k != "total")
    return {
        "certified_means": "x_enclosure = [lo, hi] is proven to contain the exact real value of x for the "
                           "binary64 data, under the assumptions listed; null means not certified (see x_note)",
        "methods": dict(METHODS),
        "spectral_radius_kind": "two-sided enclosure [lower, upper] of rho (the fast path gives an upper bound "
                                "only; the report uses the tight path)",
        "relative_widths": dict(log.widths),
        "assumptions": list(ASSUMPTIONS),
        "assumptions_checked": assumptions_checked,
        "undecided": undecided,
        "not_certified": {
            "optimal.riccati_residual": "floating-point diagnostic of the DARE solve",
        },
        "timings": {k: float(v) for k, v in log.timings.items()},
        "references": [
            "S. M. Rump, Verification methods: rigorous results using floating-point arithmetic, Acta Numerica 19 "
            "(2010)",
            "S. M. Rump, Verification of positive definiteness, BIT 46 (2006)",
            "S. M. Rump, Fast and parallel interval arithmetic, BIT 39 (1999)",
            "N. J. Higham, Accuracy and Stability of Numerical Algorithms, 2nd ed., SIAM (2002)",
        ],
    }


def enclose_report(ctx: Any, report: dict) -> None:
    """The enclosures of ``report["optimal"]`` and ``report["initial"]`` and the ``certification`` section,
    from ``ctx.system``, ``ctx.optimal`` and ``ctx.initial`` (kept for callers of the earlier post-hook;
    ``netlqr verify`` attaches the enclosures where its sections compute the values,
    :func:`enclose_optimal`, :func:`enclose_initial`)."""
    log = CertificationLog()
    if isinstance(report.get("optimal"), dict):
        enclose_optimal(ctx.system, ctx.optimal, report["optimal"], log=log)
    if isinstance(report.get("initial"), dict):
        enclose_initial(ctx.system, ctx.initial, report["initial"], log=log)
    report["certification"] = certification_section(ctx.system, log)


def _float_or_none(x: Any) -> float | None:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


__all__ = ["enclose_optimal", "enclose_initial", "certification_section", "CertificationLog", "enclose_report",
           "ASSUMPTIONS", "METHODS"]
