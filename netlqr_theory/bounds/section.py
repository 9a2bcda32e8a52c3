"""The ``bounds`` section of ``netlqr verify`` and the paper's simulation parameters.

:func:`report_section` evaluates the theorem's constants at ``K0`` for one
``(r, kappa)`` (default ``r = kappa = 2``, the smallest values of the paper's
lists; override with ``ctx.options["bounds"] = {"r": ..., "kappa": ...}``),
their empirical counterparts, and the paper's ``eta = 0.001`` and ``T = 4000``
against what the theorem requires (:func:`simulation_comparison`).

JSON keys (under ``report["bounds"]``): ``step_size.value``,
``step_size.terms.<name>``, ``step_size.binding``, ``step_size.readings``,
``smoothness`` (``L_bar`` readings and ``empirical``), ``kappa_lower_limit``,
``T_min``, ``performance_gap``, ``simulation``, ``supplementary``,
``empirical``, ``findings``.  Every number ``x`` has ``x_enclosure`` (certified
``[lo, hi]`` or ``null``) and, when ``null`` or not finite, ``x_note``.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..examples import PAPER_PARAMETERS
from ..system import NetworkedSystem
from .constants import (L_BAR_READINGS, TERM_PURPOSE, TERMS, Number, StepSize, TheoremConstants,
                        oracle_kappa_min, theorem_constants)
from .ed import EDConstants, ed_constants
from .empirical import empirical_smoothness, largest_descent_step, largest_stable_step, one_step_descent
from .primitives import Primitives, at_range, primitives

#: Work done by the section, by system size ``d = max(d_x, d_u)``.
BUDGETS = (
    (200, {"path_points": 3, "samples": 2, "max_products": 30, "rel_tol": 1e-2, "max_iter": 20, "oracle": True,
           "oracle_search": True, "steps": True}),
    (1500, {"path_points": 2, "samples": 1, "max_products": 15, "rel_tol": 2e-2, "max_iter": 10, "oracle": True,
            "oracle_search": False, "steps": True}),
    (math.inf, {"path_points": 1, "samples": 0, "max_products": 4, "rel_tol": 5e-2, "max_iter": 8,
                "oracle": False, "oracle_search": False, "steps": False}),
)


def budget_for(d: int) -> dict:
    """The empirical work done for a system of size ``d`` (see :data:`BUDGETS`).

    >>> budget_for(121)["samples"], budget_for(2500)["samples"]
    (2, 0)
    """
    for limit, b in BUDGETS:
        if d <= limit:
            return dict(b)
    return dict(BUDGETS[-1][1])  # pragma: no cover


# ------------------------------------------------------------------ JSON helpers
def _f(x: Any) -> Any:
    if x is None:
        return None
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    return float(x)


def put(d: dict, key: str, num: Number | float | None, note: str | None = None) -> None:
    """Store a number as ``key`` (``None`` if not finite), ``key_enclosure`` and ``key_note``."""
    if isinstance(num, Number):
        v, enc, nt = num.value, num.enclosure, num.note
    else:
        v, enc, nt = (math.nan if num is None else float(num)), None, None
    nt = note if note is not None else nt
    if v is None or not math.isfinite(v):
        word = "undefined (not a real number)" if (v is None or math.isnan(v)) else (
            "+inf" if v > 0 else "-inf")
        d[key] = None
        nt = word if nt is None else f"{word}; {nt}"
    else:
        d[key] = float(v)
    d[f"{key}_enclosure"] = list(enc) if enc is not None else None
    if nt is not None or enc is None:
        d[f"{key}_note"] = nt if nt is not None else "floating point, uncertified"


def _step_json(s: StepSize) -> dict:
    out: dict[str, Any] = {}
    put(out, "value", s.value)
    out["binding"] = s.binding
    out["status"] = s.status
    out["reading"] = s.reading
    terms: dict[str, Any] = {}
    for name in TERMS:
        put(terms, name, s.terms[name])
    out["terms"] = terms
    return out


def _ed_json(ed: EDConstants) -> dict:
    out: dict[str, Any] = {}
    put(out, "C", ed.C, None if ed.C is not None else ed.source_C)
    put(out, "rho", ed.rho, None if ed.rho is not None else ed.source_rho)
    put(out, "sum_L", ed.sum_L, "E||grad log pi|| of the Gaussian policy; " + (
        "infinite at sigma0 = 0" if not math.isfinite(ed.sum_L) else "floating point (quadrature)"))
    out.update({"source_C": ed.source_C, "source_rho": ed.source_rho, "source_L": ed.source_L,
                "status": ed.status(), "sigma0": ed.sigma0})
    return out


def _certified_K0(ctx: Any) -> Any:
    """The certified evaluation of ``K0``, shared with other sections (:meth:`VerifyContext.certified_evaluation`)."""
    return ctx.certified_evaluation("K0", ctx.system.K0)


# ------------------------------------------------------------ simulation check
def _sim_row(tc: TheoremConstants, eta: float, **head: Any) -> dict:
    row: dict[str, Any] = dict(head)
    for name in ("as_printed", "derived"):
        s = tc.step_size[name]
        put(row, f"step_size_{name}", s.value)
        row[f"binding_{name}"] = s.binding
        row[f"eta_ok_{name}"] = s.admits(eta)
    return row


def simulation_comparison(system: NetworkedSystem, prims: Primitives, ed: EDConstants, *,
                          eta: float | None = None, T: int | None = None,
                          kappa_values: Sequence[int] | None = None, r_values: Sequence[int] | None = None,
                          epsilon: float | None = None) -> dict:
    """The paper's ``eta``, ``T``, ``kappa`` and ``r`` (Section V-A) against what the theorem requires.

    As in the paper's experiments: the ``kappa`` runs use ``r`` = the diameter
    (no truncation), the ``r`` runs use ``kappa`` = the diameter (exact
    gradient).  Returns plain JSON data.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.bounds.ed import ed_constants
    >>> sys = paper_system("line", n=7)
    >>> p = primitives(sys, r=6, certify=False)
    >>> out = simulation_comparison(sys, p, ed_constants(sys, r=6))
    >>> out["eta_satisfies_condition"]["as_printed"]     # sigma0 = 0: vacuous
    False
    """
    eta = PAPER_PARAMETERS["eta"] if eta is None else float(eta)
    T = PAPER_PARAMETERS["T"] if T is None else int(T)
    kv = list(PAPER_PARAMETERS["kappa_values"] if kappa_values is None else kappa_values)
    rv = list(PAPER_PARAMETERS["r_values"] if r_values is None else r_values)
    diam = system.graph.diameter
    dmax = float(diam) if math.isfinite(diam) else float(system.n)
    pmax = at_range(prims, system, dmax)
    out: dict[str, Any] = {"eta": eta, "T": T, "kappa_values": kv, "r_values": rv,
                           "diameter": _f(dmax),
                           "protocol": "kappa runs with r = diameter; r runs with kappa = diameter (Section V-A)"}
    by_kappa, by_r = [], []
    first = None
    for kap in kv:
        tc = theorem_constants(system, prims.K, r=dmax, kappa=min(float(kap), dmax), ed=ed, eta=eta,
                               epsilon=epsilon, optimal=prims.optimal, prims=pmax, oracle=False)
        first = first or tc
        row = _sim_row(tc, eta, kappa=kap, r=_f(dmax))
        kl = tc.kappa_lower_limit["as_printed"]
        put(row, "kappa_lower_limit", kl)
        row["kappa_ok"] = None if math.isnan(kl.value) else bool(kap > kl.value)
        by_kappa.append(row)
    for rr in rv:
        p_r = pmax if min(float(rr), dmax) == dmax else at_range(prims, system, min(float(rr), dmax))
        tc = theorem_constants(system, prims.K, r=min(float(rr), dmax), kappa=dmax, ed=ed, eta=eta,
                               epsilon=epsilon, optimal=prims.optimal, prims=p_r, oracle=False)
        by_r.append(_sim_row(tc, eta, r=rr, kappa=_f(dmax)))
    out["by_kappa"] = by_kappa
    out["by_r"] = by_r
    tc = first or theorem_constants(system, prims.K, r=dmax, kappa=dmax, ed=ed, eta=eta, epsilon=epsilon,
                                    optimal=prims.optimal, prims=pmax, oracle=False)
    # eta against the kappa-free terms (xi_perturbation, convergence, 1/L-bar): these alone already decide
    free = {}
    for name in ("as_printed", "derived"):
        s = tc.step_size[name]
        vals = [s.terms[k] for k in ("xi_perturbation", "convergence", "K1_stabilizing", "one")]
        m = min(vals, key=lambda t: t.value)
        free[name] = m
    out["eta_satisfies_condition"] = {
        name: (None if any(r_[f"eta_ok_{name}"] is None for r_ in by_kappa + by_r)
               else all(r_[f"eta_ok_{name}"] for r_ in by_kappa + by_r)) for name in ("as_printed", "derived")}
    kf: dict[str, Any] = {}
    for name, m in free.items():
        put(kf, name, m)
    out["kappa_free_bound"] = kf
    out["kappa_free_bound_note"] = ("min of xi_perturbation, convergence, 1/L-bar and 1 at r = diameter: "
                                    "independent of the ED constants, so it decides eta even when sigma0 = 0")
    ratio = {}
    for name, m in free.items():
        put(ratio, name, eta / m.value if m.value > 0 else math.inf)
    out["eta_over_kappa_free_bound"] = ratio
    put(out, "T_min", tc.T_min)
    put(out, "T_factor", tc.T_factor)
    out["epsilon"] = tc.epsilon
    out["T_sufficient"] = None if not math.isfinite(tc.T_min.value) else bool(T >= tc.T_min.value)
    eps_T = tc.epsilon_at(T)
    put(out, "transient_at_T", eps_T, "(1 - eta mu^2 sigma_1(R)/||Xi*||)^T (C(K0) - C*): the epsilon that the "
                                      "paper's T guarantees")
    put(out, "relative_transient_at_T", eps_T.value / prims.optimal.cost,
        "transient_at_T / C(K*), comparable with the paper's relative gap")
    return out


# ------------------------------------------------------------------- the section
def report_section(ctx: Any) -> dict:
    """The ``bounds`` section of ``netlqr verify`` (keys in the module docstring).

    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.report import VerifyContext
    >>> out = report_section(VerifyContext(paper_system("grid", n=3), certify=False))
    >>> out["step_size"]["status"], out["step_size"]["binding"]      # sigma0 = 0: L_i is infinite
    ('vacuous', 'K2_stabilizing')
    >>> out["smoothness"]["comparison"]["natural"]["dominates"]
    True
    """
    system: NetworkedSystem = ctx.system
    opts: dict[str, Any] = {}
    raw = (ctx.options or {}).get("bounds")
    if isinstance(raw, Mapping):
        opts.update(raw)
    r = float(opts.get("r", 2))
    kappa = float(opts.get("kappa", 2))
    eta = float(opts.get("eta", PAPER_PARAMETERS["eta"]))
    say: Callable[[str], None] = ctx.progress
    if ctx.initial is None:
        return {"verdict": "vacuous", "note": "K0 does not stabilize: the theorem needs a stabilizing K(0); "
                                              "C(K0) = +inf and every constant is undefined"}
    budget = budget_for(system.d)
    budget.update({k: v for k, v in opts.items() if k in budget})
    diam = system.graph.diameter
    dmax = int(diam) if math.isfinite(diam) else system.n
    say("bounds: primitives (costs, eigenvalues, norms)")
    cert = _certified_K0(ctx) if ctx.certify else None
    bracket = None
    if ctx.certify and hasattr(ctx, "optimal_bracket"):
        try:
            bracket = ctx.optimal_bracket()
        except Exception:            # reported by primitives' own attempt
            bracket = None
    prims = primitives(system, system.K0, r=r, optimal=ctx.optimal, evaluation=ctx.initial,
                       certify=bool(ctx.certify), certified=cert, bracket=bracket)
    fit_k = sorted({k for k in PAPER_PARAMETERS["kappa_values"] if k < max(dmax, 1)} | {min(int(kappa), max(dmax - 1, 0))})
    say("bounds: ED constants")
    ed = ed_constants(system, system.K0, r=r, evaluation=ctx.initial, fit_kappas=fit_k)
    say("bounds: theorem constants")
    tc = theorem_constants(system, system.K0, r=r, kappa=kappa, ed=ed, eta=eta, optimal=ctx.optimal,
                           prims=prims, oracle=bool(budget["oracle"]))
    out: dict[str, Any] = {
        "settings": {"K": "K0", "r": r, "kappa": kappa, "eta": eta, "epsilon": tc.epsilon,
                     "epsilon_note": "epsilon = 1e-3 C(K*) (a relative gap of 1e-3) unless given",
                     "primary_reading": "as_printed",
                     "readings": {"as_printed": "formulas as printed; deferred quantities derived here",
                                  "derived": "every formula re-derived (docs/theory/)",
                                  "derived_oracle": "derived, exact localized-gradient error for the ED bound"},
                     "certified_primitives": sorted(k for k, b in prims.balls.items() if b is not None),
                     "budget": budget},
        "ed": _ed_json(ed),
    }
    # ---- step size
    s = tc.step_size["as_printed"]
    st = _step_json(s)
    st["purpose"] = dict(TERM_PURPOSE)
    st["readings"] = {name: _step_json(v) for name, v in tc.step_size.items() if name != "as_printed"}
    dv: dict[str, Any] = {}
    for k, v in tc.descent_variants.items():
        put(dv, k, v)
    st["descent_variants"] = dv
    out["step_size"] = st
    # ---- smoothness
    sm: dict[str, Any] = {}
    put(sm, "L_bar", tc.L_bar["as_printed"])
    sm["L_bar_reading"] = L_BAR_READINGS["as_printed"][2]
    rd = {}
    for k, v in tc.L_bar.items():
        rd[k] = {}
        put(rd[k], "value", v)
        rd[k]["reading"] = L_BAR_READINGS[k][2]
    sm["readings"] = rd
    put(sm, "zeta", tc.zeta)
    say("bounds: empirical smoothness")
    emp = empirical_smoothness(system, system.K0, r=r, path_points=int(budget["path_points"]),
                               samples=int(budget["samples"]), max_products=int(budget["max_products"]),
                               level=prims["C0"], progress=say)
    e: dict[str, Any] = {}
    put(e, "max_hessian_norm", emp.value, "largest restricted Hessian norm observed (a lower bound on the "
                                          "smoothness constant on S_C(K0)); floating point, uncertified")
    put(e, "hessian_norm_at_K0", emp.at_K, "floating point, uncertified")
    e["path"] = [{k: _f(v) for k, v in row.items()} for row in emp.path]
    e["samples"] = [{k: _f(v) for k, v in row.items()} for row in emp.samples]
    e["eta_path"] = emp.eta_path
    e["hessian_vector_products"] = emp.products
    if emp.notes:
        e["notes"] = emp.notes
    sm["empirical"] = e
    ratios = {}
    for k, v in tc.L_bar.items():
        ratios[k] = {}
        put(ratios[k], "L_bar_over_empirical", v.value / emp.value if emp.value > 0 else math.inf,
            "floating point, uncertified")
        ratios[k]["dominates"] = bool(v.value >= emp.value)
    sm["comparison"] = ratios
    out["smoothness"] = sm
    # ---- kappa lower limit
    kl: dict[str, Any] = {}
    put(kl, "value", tc.kappa_lower_limit["as_printed"])
    kl["readings"] = {}
    for k, v in tc.kappa_lower_limit.items():
        kl["readings"][k] = {}
        put(kl["readings"][k], "value", v)
    klv = tc.kappa_lower_limit["as_printed"].value
    kl["kappa"] = kappa
    kl["kappa_satisfies"] = None if math.isnan(klv) else bool(kappa > klv)
    if budget["oracle_search"]:
        say("bounds: oracle kappa")
        km = oracle_kappa_min(system, tc, kappas=[k for k in PAPER_PARAMETERS["kappa_values"] if k <= dmax] + [dmax])
        kl["oracle_smallest_paper_kappa"] = km
        kl["oracle_note"] = ("smallest kappa of the paper's list (and the diameter) with varpi_0 > 0 when the exact "
                             "gradient error replaces the ED bound (derived reading); null: none")
    out["kappa_lower_limit"] = kl
    # ---- T
    tm: dict[str, Any] = {}
    put(tm, "value", tc.T_min)
    put(tm, "factor", tc.T_factor, "||Xi_K*|| / (eta mu^2 sigma_1(R)); floating point, uncertified "
                                   "(||Xi_K*|| at the computed K*)")
    tm["epsilon"] = tc.epsilon
    tm["eta"] = eta
    out["T_min"] = tm
    # ---- performance
    pg: dict[str, Any] = {}
    main = tc.performance.get("derived")
    put(pg, "bound", main["bound"])
    put(pg, "relative_bound", main["relative_bound"])
    pg["reading"] = "as printed, with M_1 F_1 and M_2 F_2 derived here (ED bound)"
    pg["readings"] = {}
    for k, v in tc.performance.items():
        pg["readings"][k] = {}
        put(pg["readings"][k], "bound", v["bound"])
        put(pg["readings"][k], "relative_bound", v["relative_bound"])
        put(pg["readings"][k], "M1F1_rho", tc.M1F1[k])
        put(pg["readings"][k], "M2F2_rho", tc.M2F2[k])
    pg["kappa"], pg["r"], pg["eta"] = kappa, r, eta
    pg["eta_satisfies_step_size"] = {k: v.admits(eta) for k, v in tc.step_size.items()}
    pg["kappa_exceeds_lower_limit"] = kl["kappa_satisfies"]
    pg["applies"] = (None if pg["eta_satisfies_step_size"]["as_printed"] is None or kl["kappa_satisfies"] is None
                     else bool(pg["eta_satisfies_step_size"]["as_printed"] and kl["kappa_satisfies"]))
    pg["applies_note"] = "the theorem's hypotheses at (eta, r, kappa): step-size condition (as printed) and kappa limit"
    pg["actual"] = None
    pg["actual_note"] = ("not run in verify (T = 4000 iterations); see `netlqr table bounds --final-gap` and "
                         "docs/bounds.md")
    out["performance_gap"] = pg
    # ---- supplementary quantities
    sup: dict[str, Any] = {}
    put(sup, "E", tc.E)
    put(sup, "E0", tc.E0)
    sup["upsilon"] = {}
    for k, v in tc.upsilon.items():
        put(sup["upsilon"], k, v)
    put(sup["upsilon"], "actual_norm_A_minus_BK", prims["norm_AK"], "||A - B K|| at K (Upsilon bounds ||A - BK'||)")
    sup["f"] = {}
    for k, v in tc.f.items():
        sup["f"][k] = {}
        for a, b in v.items():
            put(sup["f"][k], a, b)
    sup["varpi"] = {}
    for k, v in tc.varpi.items():
        sup["varpi"][k] = {}
        for a, b in v.items():
            put(sup["varpi"][k], a, b)
    put(sup, "C_grad", tc.C_grad)
    if tc.oracle.get("delta") is not None:
        put(sup, "oracle_gradient_error", tc.oracle["delta"], tc.oracle["note"])
    put(sup, "ed_gradient_error_bound", ed.error_bound(system.d, kappa),
        "sqrt(d) C sum_i L_i rho^(kappa+1) (appen:equ:K'-K''); " + (ed.status() if not ed.finite else
                                                                    "floating point, uncertified"))
    out["supplementary"] = sup
    # ---- empirical steps
    say("bounds: largest stable and descent steps")
    g = system.project(ctx.initial.gradient, r)
    gn = float(np.linalg.norm(g))
    em: dict[str, Any] = {}
    desc = math.nan
    if gn > 0 and budget["steps"]:
        hint = 1.0 / gn
        stab = largest_stable_step(system, system.K0, g, hint=hint, rel_tol=budget["rel_tol"],
                                   max_iter=int(budget["max_iter"]))
        desc = largest_descent_step(system, system.K0, g, hint=hint, rel_tol=budget["rel_tol"],
                                    max_iter=int(budget["max_iter"]), cost0=ctx.initial.cost)
        put(em, "largest_stable_step", stab, "first eta with rho(A - B(K0 - eta P grad)) >= 1 (bisection); "
                                             "floating point, uncertified")
        put(em, "largest_descent_step", desc, "first eta with C(K0 - eta P grad) >= C(K0) (bisection); "
                                              "floating point, uncertified")
        for name, v in tc.step_size.items():
            if v.value.value > 0:
                put(em, f"largest_descent_step_over_bound_{name}", desc / v.value.value, "floating point, uncertified")
    elif gn > 0:
        em["largest_steps_note"] = f"bisection skipped for d = {system.d} (budget); see `netlqr table bounds`"
    if gn > 0:
        steps = []
        etas = sorted({eta} | ({v.value.value for v in tc.step_size.values() if 0 < v.value.value < 1}
                               if budget["steps"] else set())
                      | ({0.5 * desc} if math.isfinite(desc) and desc > 0 else set()))
        g2 = gn * gn
        tol = 1e-9 * max(1.0, abs(ctx.initial.cost))
        for et in etas:
            o = one_step_descent(system, system.K0, r=r, eta=et, L=tc.L_bar["natural"].value,
                                 evaluation=ctx.initial)
            row: dict[str, Any] = {"eta": et, "actual": _f(o.actual) if math.isfinite(o.actual) else None}
            for Lname, L in (("natural", tc.L_bar["natural"].value), ("as_printed", tc.L_bar["as_printed"].value),
                             ("empirical", emp.value)):
                bound = -(et - L * et * et / 2.0) * g2
                row[f"bound_L_{Lname}"] = _f(bound)
                row[f"holds_L_{Lname}"] = bool(o.actual <= bound + tol)
            steps.append(row)
        em["one_step"] = steps
        em["one_step_note"] = ("C(K0 - eta P grad) - C(K0) against -(eta - L eta^2/2)||P grad||_F^2 "
                               "(corollary:diff between C(K') and C(K)); floating point, uncertified")
    else:
        em["note"] = "P_{M^r} grad C(K0) = 0: K0 is stationary on M^r"
    out["empirical"] = em
    # ---- simulation parameters
    say("bounds: the paper's simulation parameters")
    out["simulation"] = simulation_comparison(system, prims, ed, eta=PAPER_PARAMETERS["eta"],
                                              T=PAPER_PARAMETERS["T"], epsilon=tc.epsilon)
    out["findings"] = list(tc.findings) + _extra_findings(tc, out)
    return out


def _extra_findings(tc: TheoremConstants, out: dict) -> list[str]:
    f = []
    sim = out.get("simulation", {})
    kf = sim.get("kappa_free_bound", {}).get("derived")
    if kf is not None and sim.get("eta") is not None and kf < sim["eta"]:
        f.append(f"the paper's eta = {sim['eta']} exceeds the ED-free part of the step-size condition at "
                 f"r = diameter ({kf:.3g}) by a factor {sim['eta'] / kf:.3g}: the theorem does not cover the "
                 f"paper's runs")
    if sim.get("T_sufficient") is False:
        f.append(f"the paper's T = {sim['T']} is below T_min = {sim.get('T_min'):.6g} for epsilon = "
                 f"{sim.get('epsilon'):.3g}; it guarantees only a transient of {sim.get('relative_transient_at_T'):.3g} "
                 f"C(K*)")
    sm = out.get("smoothness", {}).get("comparison", {})
    for k, v in sm.items():
        if not v.get("dominates", True):
            f.append(f"L-bar ({k}) is below an observed Hessian norm: as a smoothness constant it is violated here")
    return f


__all__ = ["report_section", "simulation_comparison", "budget_for", "put", "BUDGETS"]
