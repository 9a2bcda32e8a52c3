"""Verdicts of the theorem's hypotheses at one controller: holds / violated / vacuous / inconclusive.

Each function turns a constant of :mod:`netlqr_theory.bounds.constants` and the
user's parameter into a verdict with a one-line reason naming the binding
quantity, and says whether its evidence is certified.  A verdict computed with
fitted or given ED constants is reported as it is; what it takes on trust is
attached by the report (:mod:`netlqr_theory.report.lines`), which words it
"holds, assuming ...".  ``sigma_1(Q) = 0`` makes every statement that needs it vacuous.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..display import format_certified, format_number
from ..errors import InputError
from ..system import NetworkedSystem
from ._arith import enclosure_of_ball
from ..certify.enclosure import Enclosure
from .constants import StepSize
from .ed import EDConstants
from .primitives import Primitives



VERDICTS = ("holds", "violated", "vacuous", "inconclusive")


def stabilize_hint(r: int) -> str:
    """Where to get a controller in ``M^r`` that stabilizes (said wherever ``K0`` does not)."""
    return (f"find a stabilizing controller in M^{r} with `netlqr controllers SPEC --r {r} --save K0.json` "
            f"or netlqr_theory.stabilizing_controller(system, {r})")


def q_positive(system: NetworkedSystem, prims: Primitives) -> tuple[bool, str]:
    """Whether ``sigma_1(Q) > 0`` and the evidence (the system's own flag when it has one, else the
    certified or floating-point smallest eigenvalue)."""
    for name in ("Q_positive_definite", "q_positive_definite"):
        flag = getattr(system, name, None)
        if isinstance(flag, (bool, np.bool_)):
            return bool(flag), f"system.{name} = {bool(flag)}"
    for name in ("sigma1_Q", "q_min"):
        v = getattr(system, name, None)
        if isinstance(v, (int, float, np.floating)) and not isinstance(v, bool):
            return bool(v > 0), f"system.{name} = {float(v):.6g}"
    q = enclosure_of_ball(prims.balls.get("q_min"), prims["q_min"])
    if q.gt(0.0) is True:
        return True, f"sigma_1(Q) in [{q.lo:.6g}, {q.hi:.6g}] (certified)"
    q = prims["q_min"]
    tol = 8 * np.finfo(float).eps * max(abs(prims["q_max"]), 1.0) * max(system.d_x, 1)
    return bool(q > tol), f"sigma_1(Q) = {q:.6g} (floating point)"


NEEDS_Q = ("xi_perturbation", "convergence", "K2_stabilizing", "descent")


def shown(n: Enclosure) -> str:
    """A constant as the summary prints it: the digits its enclosure certifies
    (:func:`netlqr_theory.display.format_certified`), else 6 significant digits of the floating-point
    value (the verdict's ``certified`` is then false).

    >>> shown(Enclosure.from_bounds(62.55, 62.65, estimate=62.6)), shown(Enclosure.uncertified(136976.123))
    ('62.6', '136976')
    """
    text, certified = format_certified(n.value, n.as_list())
    return text if certified else format_number(n.value, 6)
#: The step-size terms that use the ED constants (through the localized-gradient error bound).
ED_TERMS = ("K2_stabilizing", "descent")


def make_verdict(v: str, reason: str, **extra: Any) -> dict:
    """``{"verdict": v, "reason": reason, **extra}`` (``v`` one of :data:`VERDICTS`; non-finite floats of
    ``extra`` dropped, so the record is plain JSON)."""
    if v not in VERDICTS:
        raise InputError(f"verdict must be one of {', '.join(VERDICTS)}, got {v!r}", culprit="verdict")
    out = {"verdict": v, "reason": reason}
    out.update({k: x for k, x in extra.items() if not (isinstance(x, float) and not math.isfinite(x))})
    return out


def step_verdict(s: StepSize, eta: float, *, conditional: bool, cond_note: str | None,
                 q_ok: tuple[bool, str], ed: EDConstants, name: str) -> dict:
    """``condition:stepsizecondition`` at ``K0`` for the step size ``eta`` (one reading)."""
    if not q_ok[0]:
        return make_verdict("vacuous", f"sigma_1(Q) = 0 ({q_ok[1]}): the terms {', '.join(NEEDS_Q)} divide by or "
                                   "multiply sigma_1(Q), so no step size satisfies the condition")
    if s.status == "vacuous":
        why = s.value.note or "a term is <= 0"
        if s.binding in ("K2_stabilizing", "descent") and not math.isfinite(ed.sum_L):
            why = f"the {s.binding} term: {ed.status().removeprefix('vacuous: ')}"
        return make_verdict("vacuous", why)
    if s.status == "undefined":
        low = [(k, t) for k, t in s.terms.items() if math.isfinite(t.value) and t.value <= eta]
        if low:                      # eta already fails a term that is a real number: the nan term cannot help
            k, t = min(low, key=lambda kt: kt[1].value)
            if not t.certified or t.hi <= eta:
                return make_verdict("violated", f"eta = {eta:g} >= {shown(t)}, the {k} term ({name}; "
                                            f"{s.value.note or 'another term is not a real number'})",
                                margin=t.value - eta)
        return make_verdict("inconclusive", s.value.note or "a term is not a real number")
    ok = s.admits(eta)
    bound = s.value.value
    if ok is None:
        return make_verdict("inconclusive", f"eta = {eta:g} against the bound {shown(s.value)} ({s.binding}): not decided "
                                        "(the enclosure contains eta)")
    if not ok:
        return make_verdict("violated", f"eta = {eta:g} >= {shown(s.value)}, the {s.binding} term ({name})",
                        margin=bound - eta)
    cert = "certified" if s.value.certified else "floating point, uncertified"
    return make_verdict("holds", f"eta = {eta:g} < {shown(s.value)} ({s.binding}; {cert})", margin=bound - eta,
                        certified=s.value.certified, uses_ed=bool(conditional or s.binding in ED_TERMS))


def kappa_verdict(kl: Enclosure, kappa: int, *, conditional: bool, q_ok: tuple[bool, str], ed: EDConstants) -> dict:
    """``condition:kappa low limit`` for the user's ``kappa``."""
    if not q_ok[0]:
        return make_verdict("vacuous", f"sigma_1(Q) = 0 ({q_ok[1]}): the limit divides by sigma_1(Q) (+inf)")
    v = kl.value
    if not math.isfinite(ed.sum_L):
        return make_verdict("vacuous", f"the limit is +inf: {ed.status().removeprefix('vacuous: ')}")
    if math.isnan(v):
        return make_verdict("inconclusive", "the limit is not a real number" + (f" ({kl.note})" if kl.note else ""))
    if math.isinf(v):
        return make_verdict("vacuous", f"the limit is +inf ({kl.note or 'not finite'})")
    gt = kl.lt(kappa)
    if gt is None:
        gt = kappa > v
    if not gt:
        return make_verdict("violated", f"kappa = {kappa} <= limit {shown(kl)}", margin=kappa - v)
    return make_verdict("holds", f"kappa = {kappa} > limit {shown(kl)}", margin=kappa - v,
                        certified=kl.certified)


def T_verdict(Tm: Enclosure, T: int) -> dict:
    """``condition:T condition`` for the user's ``T``."""
    v = Tm.value
    if math.isnan(v):
        return make_verdict("inconclusive", "T_min is not a real number" + (f" ({Tm.note})" if Tm.note else ""))
    if v <= 0:
        return make_verdict("holds", f"T_min = {v:.4g} <= 0: the condition asks for no step (C(K0) - C* <= epsilon); "
                                     "whether the run reaches epsilon is the result's line", margin=T - v,
                            certified=Tm.certified)
    if math.isinf(v):
        return make_verdict("vacuous", f"T_min = +inf ({Tm.note or 'not finite'})")
    if Tm.certified and Tm.lo <= T < Tm.hi:
        return make_verdict("inconclusive", f"T = {T} lies in the enclosure of T_min [{Tm.lo:.6g}, {Tm.hi:.6g}]")
    if T >= v:
        return make_verdict("holds", f"T = {T} >= T_min = {shown(Tm)}", margin=T - v, certified=Tm.certified)
    return make_verdict("violated", f"T = {T} < T_min = {shown(Tm)}", margin=T - v)



__all__ = ["VERDICTS", "NEEDS_Q", "ED_TERMS", "stabilize_hint", "q_positive", "make_verdict", "step_verdict", "kappa_verdict", "T_verdict"]
