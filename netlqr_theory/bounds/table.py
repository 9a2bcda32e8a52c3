"""The rows of the table of the theorem's constants (``netlqr table bounds``).

One row per system: the bound, then its empirical counterpart beside it.
Columns are listed in :data:`TABLE_COLUMNS` as ``(key, header, description)``;
:data:`DEFAULT_COLUMNS` are the few an author carries into a paper.  Each row
holds the values, their enclosures (``row["enclosures"][key]``: certified
``[lo, hi]`` or ``None``), the notes (why a value is not a finite number), and
the verdicts of the theorem's hypotheses at ``K0`` (``row["verdicts"]``) with
what they assume (``row["assumes"]``).  Rendering lives in
:mod:`netlqr_theory.report.tables`.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Iterable

import numpy as np

from .. import lqr
from ..certify.enclosure import Enclosure
from ..errors import UnstableControllerError
from ..examples import PAPER_PARAMETERS
from ..system import NetworkedSystem
from ..validate import options_of
from ._arith import enclosure_of_ball
from .constants import oracle_kappa_min, theorem_constants
from .empirical import empirical_smoothness, final_gap, largest_descent_step
from .primitives import primitives
from .verdicts import T_verdict, kappa_verdict, q_positive, stabilize_hint, step_verdict

#: (key, header, description)
TABLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("system", "system", "system name"),
    ("n", "n", "agents"),
    ("sigma0", "sigma0", "policy noise"),
    ("C0", "C(K0)", "initial cost"),
    ("C_star", "C(K*)", "optimal cost"),
    ("L_bar_as_printed", "L-bar (printed)", "equ:bar L, sigma_n = largest eigenvalue"),
    ("L_bar_natural", "L-bar (1/sigma_1(Q))", "equ:bar L with 1/sigma_1(Q) (derived here)"),
    ("L_empirical", "max Hessian", "largest restricted Hessian norm observed in S_C(K0) (lower bound on L)"),
    ("step_as_printed", "eta-bound (printed)", "min of the six terms, as printed"),
    ("binding_as_printed", "binds (printed)", "binding term, as printed"),
    ("step_derived", "eta-bound (derived)", "min of the six terms, derived here"),
    ("binding_derived", "binds (derived)", "binding term, derived here"),
    ("step_kappa_free", "ED-free bound", "min(xi_perturbation, convergence, 1/L-bar, 1), derived"),
    ("step_oracle", "eta-bound (oracle)", "derived, exact gradient error for the ED bound"),
    ("largest_descent_step", "largest descent step", "first eta with C(K0 - eta P grad) >= C(K0)"),
    ("eta_paper", "eta", "the step size compared (default the paper's 0.001)"),
    ("kappa_lower_limit", "kappa lower limit", "condition:kappa low limit, as printed"),
    ("ed_source", "ED source", "where C and rho come from: table, walks, fitted or given (docs/theory/exponential_decay.md)"),
    ("ed_C", "ED C", "the ED constant C (fitted at K0 unless given)"),
    ("ed_rho", "ED rho", "the ED rate rho"),
    ("kappa_oracle", "kappa (oracle)", "smallest kappa of the paper's list, kappa and the largest distance with "
                                       "varpi_0 > 0 for the exact gradient error"),
    ("T_min", "T_min", "condition:T condition at eta, epsilon (default 1e-3 C(K*))"),
    ("T_paper", "T", "the number of steps compared (default the paper's 4000)"),
    ("transient_rel", "transient at T / C*", "(1 - eta mu^2 sigma_1(R)/||Xi*||)^T (C(K0) - C*) / C(K*)"),
    ("gap_bound_rel", "gap bound / C*", "result:performance of C(K(T)) / C(K*) (ED bound)"),
    ("gap_bound_oracle_rel", "gap bound (oracle) / C*", "same with the exact gradient errors"),
    ("gap_actual_rel", "actual gap / C*", "(C(K(T)) - C*) / C* of exact projected gradient descent, paper's eta, T"),
    ("verdict", "verdict", "whether the main theorem's guarantee is established at K0 (step size, kappa limit, T)"),
)

#: The columns printed by default: what an author carries into a paper.
DEFAULT_COLUMNS = ("system", "n", "C_star", "L_bar_as_printed", "step_as_printed", "kappa_lower_limit", "T_min",
                   "verdict")
#: Columns whose value is an upper bound on a step size: zero or negative means no step satisfies it.
BOUND_COLUMNS = ("step_as_printed", "step_derived", "step_kappa_free", "step_oracle")
#: Columns that hold exact values (counts, the user's settings).
EXACT_COLUMNS = ("n", "sigma0", "eta_paper", "T_paper")


def bounds_table(systems: Iterable[NetworkedSystem], settings: Any = None, *, final_gap_T: int | None = None,
                 final_gap_r: float | None = None, certify: bool = True, empirical: bool = True,
                 progress: Callable[[str], None] | None = None, **fields: Any) -> list[dict]:
    """One row of :data:`TABLE_COLUMNS` per system (plain JSON data; ``None`` = not finite/not computed,
    with the reason in ``notes``).

    Parameters
    ----------
    systems : iterable of NetworkedSystem
    settings : BoundsSettings, optional
        ``kappa``, ``r`` (default 2, the smallest of the paper's lists), ``eta``, ``T`` (default the
        paper's 0.001 and 4000), ``epsilon``, ``ed_constants``, ``ed_C``, ``ed_rho``; its fields may be
        given one by one (``r=1, kappa=1``; ``None`` leaves the default).  The ED source is resolved per
        system (``auto``: given, else the table for a paper family, else walks).
    final_gap_T : int, optional
        Run exact projected gradient descent for this many steps (``None``: skip) at
        ``final_gap_r`` (default the diameter) to fill ``gap_actual_rel``.
    certify, empirical : bool
        Certify the primitives; compute the empirical smoothness and descent step.
    progress : callable, optional

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> rows = bounds_table([paper_system("line", n=5)], r=1, kappa=1, certify=False)
    >>> rows[0]["binding_as_printed"], rows[0]["step_as_printed"] <= 0
    ('K2_stabilizing', True)
    >>> rows[0]["verdicts"]["step"]["verdict"], rows[0]["enclosures"]["C_star"] is None
    ('vacuous', True)
    """
    from .ed_sources import resolve_source
    from .settings import BoundsSettings

    st = options_of(BoundsSettings, settings, {k: v for k, v in fields.items()
                                               if not (v is None and k in ("kappa", "r", "eta", "T"))})
    systems = list(systems)
    for system in systems:                       # refuse an inapplicable source before any work
        resolve_source(system, st.ed_constants)
    say = progress or (lambda m: None)
    return [_table_row(system, st, (final_gap_T, final_gap_r, certify, empirical), say) for system in systems]


class _Cells:
    """The cells of one row: a number's value (``None`` when not finite, the reason in ``notes``) and its
    enclosure (``enclosures``)."""

    def __init__(self) -> None:
        self.notes: dict[str, str] = {}
        self.encl: dict[str, list[float] | None] = {}

    def val(self, key: str, num: Any) -> float | None:
        e = num if isinstance(num, Enclosure) else Enclosure.uncertified(math.nan if num is None else num)
        self.encl[key] = e.as_list()
        if not math.isfinite(e.value):
            self.notes[key] = (e.note or "") + (" [+inf]" if e.value > 0 and math.isinf(e.value) else "")
            return None
        return float(e.value)


def _table_row(system: NetworkedSystem, st: Any, run: tuple, say: Callable[[str], None]) -> dict:
    """One row: the theorem's constants at ``K0`` beside their empirical counterparts, with the verdicts
    (``run = (final_gap_T, final_gap_r, certify, empirical)``)."""
    from .ed_sources import resolve_ed
    from .section import largest_distance

    final_gap_T, final_gap_r, certify, empirical = run
    eta, T, r, kappa = st.eta, st.T, st.r, st.kappa
    name = system.name or system.graph.describe()
    say(f"table bounds: {name}")
    opt = lqr.optimal_controller(system)
    try:
        ev0 = lqr.evaluate(system, system.K0)
    except UnstableControllerError as exc:
        raise UnstableControllerError(f"{name}: K0 does not stabilize ({exc}); the table evaluates the "
                                      f"theorem at K0: {stabilize_hint(r)}") from None
    p = primitives(system, system.K0, r=r, optimal=opt, evaluation=ev0, certify=certify)
    dmax = largest_distance(system)
    fit_k = sorted({k for k in PAPER_PARAMETERS["kappa_values"] if k < max(dmax, 1)}
                   | {min(kappa, max(dmax - 1, 0))})
    res = resolve_ed(system, system.K0, r=r, settings=st, evaluation=ev0, fit_kappas=fit_k or None)
    ed = res.ed
    tc = theorem_constants(system, system.K0, r=r, kappa=kappa, ed=ed, eta=eta, epsilon=st.epsilon, optimal=opt,
                           prims=p)
    c = _Cells()
    row = _constant_cells(c, (system, name), (p, opt, tc, res), (eta, T, kappa, dmax))
    row["L_empirical"] = None
    row["largest_descent_step"] = None
    if empirical:
        say(f"table bounds: {name}: empirical smoothness")
        emp = empirical_smoothness(system, system.K0, r=r, level=p["C0"], progress=say)
        row["L_empirical"] = emp.value
        g = system.project(ev0.gradient, r)
        gn = float(np.linalg.norm(g))
        if gn > 0:
            row["largest_descent_step"] = c.val("largest_descent_step", largest_descent_step(
                system, system.K0, g, hint=1.0 / gn, cost0=ev0.cost))
    row["gap_actual_rel"] = None
    if final_gap_T:
        rr = float(dmax) if final_gap_r is None else float(final_gap_r)
        say(f"table bounds: {name}: {final_gap_T} steps of projected gradient descent (r = {rr:g})")
        fg = final_gap(system, r=rr, eta=eta, T=int(final_gap_T), optimal=opt)
        row["gap_actual_rel"] = fg.relative_gap
        c.notes["gap_actual_rel"] = f"exact gradient (kappa >= diameter), r = {rr:g}, T = {final_gap_T}"
    q_ok = q_positive(system, p)
    sv = step_verdict(tc.step_size["as_printed"], eta, conditional=res.conditional, cond_note=res.conditional_note,
                      q_ok=q_ok, ed=ed, name="as printed")
    kv = kappa_verdict(tc.kappa_lower_limit["as_printed"], kappa, conditional=res.conditional, q_ok=q_ok, ed=ed)
    tv = T_verdict(tc.T_min, T)
    row["verdicts"] = {"step": sv, "kappa": kv, "T": tv}
    kinds = res.details.get("kinds") or {}
    row["assumes"] = [f"ED {k} {v}" for k, v in kinds.items() if v not in (None, "proved")]
    if ed.C is not None and res.source == "given":
        c.encl["ed_C"] = [ed.C, ed.C]
    if ed.rho is not None and res.source == "given":
        c.encl["ed_rho"] = [ed.rho, ed.rho]
    row["enclosures"] = c.encl
    row["notes"] = {k: v.strip() for k, v in c.notes.items() if v}
    return row


def _constant_cells(c: _Cells, who: tuple, at: tuple, params: tuple) -> dict:
    """The cells of the theorem's constants (``who = (system, name)``, ``at = (primitives, optimum, theorem
    constants, resolved ED)``, ``params = (eta, T, kappa, largest distance)``)."""
    system, name = who
    p, opt, tc, res = at
    eta, T, kappa, dmax = params
    ed = res.ed

    def ball(key, value):
        return enclosure_of_ball(p.balls.get(key), value)

    row: dict[str, Any] = {"system": name, "n": system.n, "sigma0": system.sigma0,
                           "C0": c.val("C0", ball("C0", p["C0"])), "C_star": c.val("C_star", ball("C_star", opt.cost)),
                           "L_bar_as_printed": c.val("L_bar_as_printed", tc.L_bar["as_printed"]),
                           "L_bar_natural": c.val("L_bar_natural", tc.L_bar["natural"])}
    for reading in ("as_printed", "derived"):
        s = tc.step_size[reading]
        row[f"step_{reading}"] = c.val(f"step_{reading}", s.value)
        row[f"binding_{reading}"] = s.binding
        if s.status != "ok":
            c.notes[f"step_{reading}"] = s.value.note or s.status
    sd = tc.step_size["derived"]
    free = min(sd.terms[k].value for k in ("xi_perturbation", "convergence", "K1_stabilizing", "one"))
    row["step_kappa_free"] = c.val("step_kappa_free", free)
    so = tc.step_size.get("derived_oracle")
    row["step_oracle"] = c.val("step_oracle", so.value) if so is not None else None
    row["eta_paper"] = eta
    row["kappa_lower_limit"] = c.val("kappa_lower_limit", tc.kappa_lower_limit["as_printed"])
    row["ed_source"] = res.source
    row["ed_C"] = c.val("ed_C", ed.C if ed.C is not None else math.nan)
    row["ed_rho"] = c.val("ed_rho", ed.rho if ed.rho is not None else math.nan)
    if res.conditional:
        c.notes["ed_source"] = res.conditional_note or "conditional"
    row["kappa_oracle"] = oracle_kappa_min(system, tc, kappas=sorted(
        {k for k in PAPER_PARAMETERS["kappa_values"] if k <= dmax} | {min(kappa, dmax), dmax}))
    row["T_min"] = c.val("T_min", tc.T_min)
    row["T_paper"] = T
    row["transient_rel"] = c.val("transient_rel", tc.epsilon_at(T).value / opt.cost)
    row["gap_bound_rel"] = c.val("gap_bound_rel", tc.performance["derived"]["relative_bound"])
    po = tc.performance.get("derived_oracle")
    row["gap_bound_oracle_rel"] = c.val("gap_bound_oracle_rel", po["relative_bound"]) if po else None
    return row


__all__ = ["TABLE_COLUMNS", "DEFAULT_COLUMNS", "BOUND_COLUMNS", "EXACT_COLUMNS", "bounds_table"]
