"""The ``bounds`` section of ``netlqr verify``: the theorem at the user's ``kappa``, ``r``, ``eta``, ``T``.

:func:`bounds_section` takes plain inputs (a system, its
:class:`~netlqr_theory.bounds.settings.BoundsSettings`, the optimum, the
evaluation of ``K0``, an optional Algorithm 1 run) and knows nothing of the
report that shows it.  It resolves the ED
constants (:mod:`netlqr_theory.bounds.ed_sources`: table / walks / fitted /
given, for any graph), evaluates the theorem's constants at ``K0``, their
empirical counterparts, ``eta`` and ``T`` against what the theorem requires
(:func:`simulation_comparison`), and the hypotheses along the algorithm
run (:mod:`netlqr_theory.bounds.trajectory`).  Each statement gets a verdict
(holds / violated / vacuous / inconclusive) stored beside its quantity; the
report derives its summary lines, with what each rests on, from them
(:mod:`netlqr_theory.report.lines`).

JSON keys (under ``report["bounds"]``): ``settings`` (integers exact), ``graph``
(``diameter``; ``null`` and ``largest_distance`` on a disconnected graph),
``ed`` (``source``, ``C``, ``rho``, ``why``, ``conditional``, ...),
``step_size.status`` (the verdict), ``step_size.verdict`` (with ``reason``),
``step_size.value``, ``step_size.terms.<name>``, ``step_size.binding``, ``step_size.readings``,
``smoothness`` (``L_bar`` readings and ``empirical``), ``kappa_lower_limit``,
``T_min``, ``performance_gap`` (each with ``verdict``), ``trajectory``,
``simulation``, ``supplementary``, ``empirical``, ``findings``.  Every number ``x`` has ``x_enclosure`` (certified
``[lo, hi]`` or ``null``) and, when ``null`` or not finite, ``x_note``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..decay import gradient_error_profile
from ..errors import InputError
from ..examples import PAPER_PARAMETERS
from ..serialize import jsonable
from ..system import NetworkedSystem
from ..certify.enclosure import Enclosure
from .constants import (L_BAR_READINGS, TERM_PURPOSE, TERMS, StepSize, TheoremConstants,
                        oracle_kappa_min, theorem_constants)
from .ed import EDConstants
from .ed_sources import resolve_ed, resolve_source
from .empirical import empirical_smoothness, largest_descent_step, largest_stable_step, one_step_descent
from .primitives import Primitives, at_range, primitives
from ..validate import options_of
from .settings import BoundsSettings
from .trajectory import check_trajectory
from .verdicts import VERDICTS, T_verdict, make_verdict, kappa_verdict, q_positive, step_verdict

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
def put(d: dict, key: str, num: Enclosure | float | None, note: str | None = None) -> None:
    """Store a number as ``key`` (``None`` if not finite), ``key_enclosure`` and ``key_note``."""
    if isinstance(num, Enclosure):
        v, enc, nt = num.value, num.as_list(), num.note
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
    d[f"{key}_enclosure"] = enc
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
    out: dict[str, Any] = {"source": getattr(ed, "source", "") or None}
    put(out, "C", ed.C, None if ed.C is not None else ed.source_C)
    put(out, "rho", ed.rho, None if ed.rho is not None else ed.source_rho)
    put(out, "sum_L", ed.sum_L, "E||grad log pi|| of the Gaussian policy; " + (
        "infinite at sigma0 = 0" if not math.isfinite(ed.sum_L) else "floating point (quadrature)"))
    out.update({"source_C": ed.source_C, "source_rho": ed.source_rho, "source_L": ed.source_L,
                "C_source": ed.source_C, "rho_source": ed.source_rho,
                "status": ed.status(), "sigma0": ed.sigma0})
    return out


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
    eta = PAPER_PARAMETERS["eta"] if eta is None else eta
    T = PAPER_PARAMETERS["T"] if T is None else int(T)
    kv = list(PAPER_PARAMETERS["kappa_values"] if kappa_values is None else kappa_values)
    rv = list(PAPER_PARAMETERS["r_values"] if r_values is None else r_values)
    dmax = float(largest_distance(system))
    pmax = at_range(prims, system, dmax)
    out: dict[str, Any] = {"eta": eta, "eta_enclosure": [eta, eta], "T": T, "kappa_values": kv, "r_values": rv,
                           "protocol": "kappa runs with r = diameter; r runs with kappa = diameter (Section V-A)"}
    out.update(_graph_json(system))
    by_kappa, by_r = [], []
    first = None
    for kap in kv:
        tc = theorem_constants(system, prims.K, r=dmax, kappa=min(float(kap), dmax), ed=ed, eta=eta,
                               epsilon=epsilon, optimal=prims.optimal, prims=pmax, oracle=False)
        first = first or tc
        row = _sim_row(tc, eta, kappa=kap, r=int(dmax))
        kl = tc.kappa_lower_limit["as_printed"]
        put(row, "kappa_lower_limit", kl)
        row["kappa_ok"] = None if math.isnan(kl.value) else bool(kap > kl.value)
        by_kappa.append(row)
    for rr in rv:
        p_r = pmax if min(float(rr), dmax) == dmax else at_range(prims, system, min(float(rr), dmax))
        tc = theorem_constants(system, prims.K, r=min(float(rr), dmax), kappa=dmax, ed=ed, eta=eta,
                               epsilon=epsilon, optimal=prims.optimal, prims=p_r, oracle=False)
        by_r.append(_sim_row(tc, eta, r=rr, kappa=int(dmax)))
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
    put(out, "transient_at_T", eps_T, "(1 - eta mu^2 sigma_1(R)/||Xi*||)^T (C(K0) - C*): the epsilon that "
                                      "T guarantees")
    put(out, "relative_transient_at_T", eps_T.value / prims.optimal.cost,
        "transient_at_T / C(K*), a relative gap")
    return out


# ------------------------------------------------------------------- the graph
def largest_distance(system: NetworkedSystem) -> int:
    """The largest finite hop distance (the diameter on a connected graph; on a disconnected one the
    largest diameter of a component, beyond which ``kappa`` and ``r`` change nothing)."""
    d = system.graph.dist
    fin = d[np.isfinite(d)]
    return int(fin.max()) if fin.size else 0


def _graph_json(system: NetworkedSystem) -> dict:
    dmax = largest_distance(system)
    if system.graph.is_connected:
        return {"diameter": dmax}
    return {"diameter": None, "largest_distance": dmax,
            "note": (f"disconnected graph: the diameter is infinite (null); kappa and r at or beyond the largest "
                     f"distance within a component ({dmax}) act as 'no limit' (the exact gradient, no truncation)")}


# ------------------------------------------------------------------- the section
@dataclass(frozen=True, eq=False)
class BoundsInputs:
    """The shared results :func:`bounds_section` reads (computed once by the report, handed down as data).

    Attributes
    ----------
    optimal : OptimalController
        The DARE optimum.
    initial : Evaluation or None
        The evaluation of ``K0`` (``None`` when it does not stabilize).
    certified, bracket : optional
        The certified evaluation of ``K0`` and the certified bracket on ``C(K*)``.
    run, run_records : optional
        The Algorithm 1 run and its per-iterate records.
    ed_fit : optional
        The one ED fit of ``K0`` (:func:`netlqr_theory.decay.fitted_decay`).
    """

    optimal: Any
    initial: Any
    certified: Any = None
    bracket: Any = None
    run: Any = None
    run_records: Any = None
    ed_fit: Any = None


def bounds_section(system: NetworkedSystem, settings: BoundsSettings, inputs: BoundsInputs | None = None, *,
                   paper: bool = False, certify: bool = True, progress: Callable[[str], None] | None = None,
                   budget: Mapping[str, Any] | None = None, **fields: Any) -> dict:
    """The theorem at the user's ``kappa``, ``r``, ``eta``, ``T`` (keys in the module docstring).

    Plain inputs: the system, the validated settings, the shared results (:class:`BoundsInputs`, or
    its fields by keyword: the DARE optimum, the evaluation of ``K0`` (``None`` when it does not
    stabilize), and optionally the certified evaluation of ``K0`` and the certified bracket on ``C(K*)``
    (``certify=True`` computes what is not given), the Algorithm 1 run and its per-iterate records, the
    one ED fit of ``K0`` (:func:`netlqr_theory.decay.fitted_decay`, used by the ``fitted`` source;
    computed when needed and not given)), a progress callable, and overrides of the empirical work
    (:data:`BUDGETS`).  Each verdict is stored beside its
    quantity (``step_size.verdict``, ``kappa_lower_limit.verdict``, ``T_min.verdict``,
    ``performance_gap.verdict``, ``ed.verdicts``, ``trajectory.verdicts``); the report turns them
    into summary lines.

    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import evaluate, optimal_controller
    >>> s = paper_system("grid", n=3)
    >>> out = bounds_section(s, BoundsSettings(), optimal=optimal_controller(s), initial=evaluate(s, s.K0),
    ...                      certify=False)
    >>> out["step_size"]["status"], out["step_size"]["binding"]      # sigma0 = 0: L_i is infinite
    ('vacuous', 'K2_stabilizing')
    >>> out["ed"]["source"], out["ed"]["rho_source"].split(":")[0]
    ('table', 'table')
    """
    given = options_of(BoundsInputs, inputs, fields)
    st = settings
    opts: dict[str, Any] = dict(budget or {})
    r_i, kappa_i, T, eta = st.r, st.kappa, st.T, st.eta
    r, kappa = float(r_i), float(kappa_i)
    say: Callable[[str], None] = progress or (lambda m: None)
    if given.initial is None:
        v = make_verdict("vacuous", "K0 does not stabilize: the theorem needs a stabilizing K(0)")
        return {"verdict": "vacuous", "note": "K0 does not stabilize: the theorem needs a stabilizing K(0); "
                                              "C(K0) = +inf and every constant is undefined",
                "step_size": {"status": "vacuous", "reason": v["reason"], "verdict": v}}
    budget = budget_for(system.d)
    budget.update({k: v for k, v in opts.items() if k in budget})
    dmax = largest_distance(system)
    say("bounds: primitives (costs, eigenvalues, norms)")
    prims = primitives(system, system.K0, r=r, optimal=given.optimal, evaluation=given.initial,
                       certify=bool(certify), certified=given.certified if certify else None,
                       bracket=given.bracket if certify else None)
    q_ok = q_positive(system, prims)
    fit_k = sorted({k for k in PAPER_PARAMETERS["kappa_values"] if k < max(dmax, 1)}
                   | {min(kappa_i, max(dmax - 1, 0))})
    say("bounds: ED constants")
    res, st_used, fallback = _resolved_ed(system, st, given, (r, fit_k))
    ed = res.ed
    say("bounds: theorem constants")
    tc = theorem_constants(system, system.K0, r=r, kappa=kappa, ed=ed, eta=eta, epsilon=st.epsilon,
                           optimal=given.optimal, prims=prims, oracle=bool(budget["oracle"]))
    out = _header(system, st, (tc, prims, res, q_ok), (paper, budget, fallback))
    cond, cond_note = res.conditional, res.conditional_note
    out["step_size"], sv = _step_size_json(tc, eta, (cond, cond_note, q_ok, ed))
    say("bounds: empirical smoothness")
    out["smoothness"], emp = _smoothness_json(system, tc, (r, prims, budget), say)
    out["kappa_lower_limit"], kv = _kappa_json(system, tc, (kappa_i, dmax, budget), (cond, q_ok, ed), say)
    out["T_min"], tv = _T_json(tc, T, eta)
    out["performance_gap"] = _performance_json(tc, (sv, kv, tv), out["kappa_lower_limit"]["kappa_satisfies"],
                                               (given.run, given.optimal.cost), (kappa_i, r_i, T, eta, dmax))
    for label, statement, v in _ed_verdicts(system, ed, res, tc, fit_k, r):
        out["ed"].setdefault("verdicts", []).append({"label": label, "statement": statement, **v})
    out["supplementary"] = _supplementary_json(system, tc, prims, kappa)
    out["empirical"] = _empirical_steps(given.initial, system, tc, emp, budget, r, eta, say)
    out["trajectory"] = _trajectory(system, given, (kappa_i, r_i, eta, st_used.epsilon), ed, say)
    say("bounds: eta and T against the theorem" + (" (the paper's values)" if paper else ""))
    out["simulation"] = simulation_comparison(system, prims, ed, eta=eta, T=T, epsilon=tc.epsilon,
                                              kappa_values=None if paper else [kappa_i],
                                              r_values=None if paper else [r_i])
    if not paper:
        out["simulation"]["protocol"] = ("the user's kappa (with r = the largest distance) and r (with kappa = the "
                                         "largest distance), as in Section V-A")
    words = {"eta": "the paper's eta" if paper else "eta", "T": "the paper's T" if paper else "T"}
    out["findings"] = list(tc.findings) + _extra_findings(tc, out, words)
    if not q_ok[0]:
        out["findings"].insert(0, f"sigma_1(Q) = 0 ({q_ok[1]}): every statement that needs sigma_1(Q) > 0 (the "
                                  "step-size terms, L-bar natural, the kappa limit) is vacuous")
    return out


def _resolved_ed(system: NetworkedSystem, st: BoundsSettings, given: BoundsInputs, fit: tuple) -> tuple:
    """The ED constants of the requested source (the walk-count constants, said so, when the source does
    not apply to this graph): ``(resolved, the settings used, the fallback note or None)``."""
    r, fit_k = fit
    fallback = None
    try:
        resolve_source(system, st.ed_constants)
    except InputError as exc:
        fallback = f"{exc}; the walk-count constants were used instead"
        st = replace(st, ed_constants="walks")
    res = resolve_ed(system, system.K0, r=r, settings=st, evaluation=given.initial, fit_kappas=fit_k,
                     ed_fit=given.ed_fit)
    return res, st, fallback


def _header(system: NetworkedSystem, st: BoundsSettings, at: tuple, how: tuple) -> dict:
    """``settings``, ``graph``, ``ed`` and ``sigma1_Q_positive`` (``at = (theorem constants, primitives,
    resolved ED, sigma_1(Q) > 0)``, ``how = (paper, budget, fallback note)``)."""
    tc, prims, res, q_ok = at
    paper, budget, fallback = how
    ed_out = _ed_json(res.ed)
    ed_out.update(res.to_dict())
    ed_out["requested"] = st.ed_constants
    if fallback:
        ed_out["fallback"] = fallback
    return {
        "settings": {"K": "K0", "r": st.r, "kappa": st.kappa, "eta": st.eta, "T": st.T, "epsilon": tc.epsilon,
                     "epsilon_note": ("epsilon given" if st.epsilon is not None else
                                      "epsilon = 1e-3 C(K*) (a relative gap of 1e-3), the default"),
                     "paper_settings": paper, "ed_constants": st.ed_constants,
                     "primary_reading": "as_printed",
                     "readings": {"as_printed": "formulas as printed; deferred quantities derived here",
                                  "derived": "every formula re-derived (docs/theory/)",
                                  "derived_oracle": "derived, exact localized-gradient error for the ED bound"},
                     "certified_primitives": sorted(k for k, b in prims.balls.items() if b is not None),
                     "budget": budget},
        "graph": _graph_json(system),
        "ed": ed_out,
        "sigma1_Q_positive": {"value": q_ok[0], "evidence": q_ok[1]},
    }


def _step_size_json(tc: TheoremConstants, eta: float, why: tuple) -> tuple[dict, dict]:
    """``step_size`` with its verdict (as printed) and the other readings (``why = (conditional, its note,
    sigma_1(Q) > 0, ED constants)``); returns the JSON and the verdict."""
    cond, cond_note, q_ok, ed = why
    s = tc.step_size["as_printed"]
    st_json = _step_json(s)
    sv = step_verdict(s, eta, conditional=cond, cond_note=cond_note, q_ok=q_ok, ed=ed, name="as printed")
    st_json["condition_status"] = s.status
    st_json["status"] = sv["verdict"]
    st_json["verdict"] = sv
    _exact(st_json, "eta", eta)
    st_json["purpose"] = dict(TERM_PURPOSE)
    st_json["readings"] = {}
    for name, v in tc.step_size.items():
        if name == "as_printed":
            continue
        js = _step_json(v)
        vv = step_verdict(v, eta, conditional=cond and name != "derived_oracle", cond_note=cond_note, q_ok=q_ok,
                          ed=ed, name=name)
        js["condition_status"], js["status"], js["verdict"] = v.status, vv["verdict"], vv
        st_json["readings"][name] = js
    dv: dict[str, Any] = {}
    for k, v in tc.descent_variants.items():
        put(dv, k, v)
    st_json["descent_variants"] = dv
    ed_terms = {}
    for name in ("K2_stabilizing", "descent"):
        put(ed_terms, name, tc.step_size["derived"].terms[name])
    st_json["ed_terms_note"] = ("the K2_stabilizing term scales as rho^-(kappa+1) (it divides by the ED bound "
                                "sqrt(d) C sum L_i rho^(kappa+1)); see docs/theory/step_size.md")
    return st_json, sv


def _smoothness_json(system: NetworkedSystem, tc: TheoremConstants, at: tuple, say: Callable[[str], None]
                     ) -> tuple[dict, Any]:
    """``smoothness``: the readings of L-bar beside the largest Hessian norm observed (``at = (r,
    primitives, budget)``); returns the JSON and the empirical smoothness."""
    r, prims, budget = at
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
    emp = empirical_smoothness(system, system.K0, r=r, path_points=int(budget["path_points"]),
                               samples=int(budget["samples"]), max_products=int(budget["max_products"]),
                               level=prims["C0"], progress=say)
    e: dict[str, Any] = {}
    put(e, "max_hessian_norm", emp.value, "largest restricted Hessian norm observed (a lower bound on the "
                                          "smoothness constant on S_C(K0)); floating point, uncertified")
    put(e, "hessian_norm_at_K0", emp.at_K, "floating point, uncertified")
    e["path"] = [jsonable(row) for row in emp.path]
    e["samples"] = [jsonable(row) for row in emp.samples]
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
    return sm, emp


def _kappa_json(system: NetworkedSystem, tc: TheoremConstants, at: tuple, why: tuple, say: Callable[[str], None]
                ) -> tuple[dict, dict]:
    """``kappa_lower_limit`` with its verdict and, within the budget, the oracle's smallest kappa (``at =
    (kappa, largest distance, budget)``, ``why = (conditional, sigma_1(Q) > 0, ED constants)``)."""
    kappa_i, dmax, budget = at
    cond, q_ok, ed = why
    kl: dict[str, Any] = {}
    put(kl, "value", tc.kappa_lower_limit["as_printed"])
    kl["readings"] = {}
    for k, v in tc.kappa_lower_limit.items():
        kl["readings"][k] = {}
        put(kl["readings"][k], "value", v)
    klv = tc.kappa_lower_limit["as_printed"].value
    kv = kappa_verdict(tc.kappa_lower_limit["as_printed"], kappa_i, conditional=cond, q_ok=q_ok, ed=ed)
    kl["kappa"] = kappa_i
    kl["kappa_satisfies"] = None if math.isnan(klv) else bool(float(kappa_i) > klv)
    kl["verdict"] = kv
    if budget["oracle_search"]:
        say("bounds: oracle kappa")
        kk = sorted({k for k in PAPER_PARAMETERS["kappa_values"] if k <= dmax} | {min(kappa_i, dmax), dmax})
        km = oracle_kappa_min(system, tc, kappas=kk)
        kl["oracle_smallest_kappa"] = km
        kl["oracle_kappas"] = kk
        kl["oracle_note"] = ("smallest kappa of oracle_kappas (the paper's list, kappa and the largest distance) with "
                             "varpi_0 > 0 when the exact gradient error replaces the ED bound (derived reading); "
                             "null: none")
    return kl, kv


def _T_json(tc: TheoremConstants, T: int, eta: float) -> tuple[dict, dict]:
    """``T_min`` with its verdict for the user's ``T``."""
    tm: dict[str, Any] = {}
    put(tm, "value", tc.T_min)
    put(tm, "factor", tc.T_factor, "||Xi_K*|| / (eta mu^2 sigma_1(R)); floating point, uncertified "
                                   "(||Xi_K*|| at the computed K*)")
    tm["epsilon"] = tc.epsilon
    _exact(tm, "eta", eta)
    tm["T"] = T
    tv = T_verdict(tc.T_min, T)
    tm["verdict"] = tv
    return tm, tv


def _performance_json(tc: TheoremConstants, verdicts: tuple, kappa_ok: bool | None, actual_from: tuple,
                      params: tuple) -> dict:
    """``performance_gap``: the bound of ``result:performance of C(K(T))`` in each reading, whether the
    theorem applies, and the actual gap of the algorithm section's run (``actual_from = (run, C(K*))``,
    ``params = (kappa, r, T, eta, largest distance)``)."""
    sv, kv, tv = verdicts
    kappa_i, r_i, T, eta, dmax = params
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
    pg["kappa"], pg["r"], pg["T"] = kappa_i, r_i, T
    _exact(pg, "eta", eta)
    pg["eta_satisfies_step_size"] = {k: v.admits(eta) for k, v in tc.step_size.items()}
    pg["kappa_exceeds_lower_limit"] = kappa_ok
    pg["applies"] = (None if pg["eta_satisfies_step_size"]["as_printed"] is None or kappa_ok is None
                     else bool(pg["eta_satisfies_step_size"]["as_printed"] and kappa_ok))
    pg["applies_note"] = "the theorem's hypotheses at (eta, r, kappa): step-size condition (as printed) and kappa limit"
    actual = _run_gap(*actual_from)
    pg["actual"] = actual["gap"] if actual else None
    pg["actual_note"] = (actual["note"] if actual else
                         f"no Algorithm 1 run in this report (T = {T} steps are not run by the bounds section); see "
                         "`netlqr verify --iterates T` or `netlqr table bounds --final-gap`")
    exact = kappa_i >= dmax                          # the localized gradient is the exact gradient
    pg["verdict"] = _performance_verdict(sv, kv, tv, main["bound"], actual, T, exact=exact)
    return pg


def _supplementary_json(system: NetworkedSystem, tc: TheoremConstants, prims: Primitives, kappa: float) -> dict:
    """``supplementary``: ``E``, ``Upsilon``, ``f_1^j``, ``varpi_j``, ``C_grad`` and the gradient-error bounds."""
    ed = tc.ed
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
    return sup


def _exact(d: dict, key: str, x: float) -> None:
    """Store a given (exact) number with the zero-width enclosure ``[x, x]``."""
    d[key] = x
    d[f"{key}_enclosure"] = [x, x]
    d[f"{key}_note"] = "given, exact as stored"


def _run_gap(run: Any, C_star: float) -> dict | None:
    if run is None:
        return None
    fc = getattr(run, "final_cost", None)
    if fc is None or not math.isfinite(fc):
        return None
    it = int(getattr(run, "iterations", 0))
    return {"gap": float(fc - C_star), "iterations": it,
            "note": (f"C(K({it})) - C(K*) of the algorithm section's run (kappa = {jsonable(run.kappa)}, r = {jsonable(run.r)}, "
                     f"eta = {run.eta:g}, {getattr(run, 'estimator', '?')} estimator); floating point")}


def _performance_verdict(sv: dict, kv: dict, tv: dict, bound: Enclosure, actual: dict | None, T: int, *,
                         exact: bool = False) -> dict:
    hyp = {"step size": sv["verdict"]} if exact else {"step size": sv["verdict"], "kappa limit": kv["verdict"]}
    bad = [k for k, v in hyp.items() if v in ("violated", "vacuous")]
    if bad:
        return make_verdict("vacuous", "the theorem's hypotheses fail: " + ", ".join(f"{k} {hyp[k]}" for k in bad))
    if not math.isfinite(bound.value):
        return make_verdict("vacuous", f"the bound is not finite ({bound.note or 'inf'})")
    unproven = [k for k, v in hyp.items() if v != "holds"]
    if unproven:
        return make_verdict("inconclusive", "hypotheses not proven (" + ", ".join(unproven) + f"); bound {bound.value:.4g}")
    if actual is None or actual["iterations"] != T:
        return make_verdict("inconclusive", f"bound {bound.value:.4g}; no run of T = {T} steps to compare")
    if actual["gap"] <= bound.value:
        return make_verdict("holds", f"actual gap {actual['gap']:.4g} <= bound {bound.value:.4g}")
    return make_verdict("violated", f"actual gap {actual['gap']:.4g} > bound {bound.value:.4g}")


def _ed_verdicts(system: NetworkedSystem, ed: EDConstants, res: Any, tc: TheoremConstants, fit_k: list,
                 r: float) -> list[tuple[str, str, dict]]:
    """The checks of the ED constants themselves: the walks rate's interaction condition (Lemma 2), the
    given constants against the errors measured at ``K0``, finite ``L_i``.  Each verdict carries its
    ``key`` and the assumptions a violation refutes (``contradicts``)."""
    out = []
    if res.source == "walks":
        w = res.details.get("walk_constants", {})
        li = w.get("lemma2_interaction", {})
        holds = li.get("verdict") == "holds"
        rate = (f"rho = {w.get('rho'):.4g} with |W^t_ij(r)| <= D^t rho^dist(i,j), D = {w.get('D'):.4g} "
                f"(self-loops counted)") if holds else "no rho in (0, 1)"
        out.append(("lem:conditionsForLQR2", "hypothesis: Lemma 2's interaction overline[A - BK] D(rho) <= 1 at K(0)",
                    make_verdict("holds" if holds else "violated",
                                 f"{rate}: overline[A - BK0] (D + 1) = {li.get('product_upper'):.4g} "
                                 + ("<= 1" if holds else "> 1 for every rho; the walks source offers no rate"),
                                 key="ed.walks", contradicts=["ed.rho"], certified=holds)))
    if res.source == "given" and ed.finite:
        prof = gradient_error_profile(system, system.K0, kappas=tuple(fit_k), r=r)
        errs = np.asarray(prof.errors, float)
        L = np.asarray(ed.L, float)
        worst, where = 0.0, None
        for c, k in enumerate(prof.kappas):
            ratio = errs[:, c] / (ed.C * L * ed.rho ** (k + 1))
            i = int(np.argmax(ratio))
            if ratio[i] > worst:
                worst, where = float(ratio[i]), (i, int(k))
        v = ("holds", "<=") if worst <= 1 else ("violated", ">")
        at = f"at K(0), agent {where[0]}, kappa = {where[1]}: " if where else "at K(0): "
        out.append(("lem:gradient_approximation", "the given C, rho bound the localized-gradient errors at K(0)",
                    make_verdict(v[0], f"{at}err_i / (C L_i rho^(kappa+1)) = {worst:.4g} {v[1]} 1 over kappa in "
                                       f"{list(prof.kappas)} (floating point)", ratio=worst, key="ed.given",
                                 contradicts=["ed.C", "ed.rho"])))
    elif not math.isfinite(ed.sum_L):
        out.append(("lem:gradient_approximation", "hypothesis: finite L_i (the ED bound C L_i rho^(kappa+1))",
                    make_verdict("vacuous", ed.status().removeprefix("vacuous: "), key="ed.finite")))
    return out


def _empirical_steps(initial: Any, system: NetworkedSystem, tc: TheoremConstants, emp: Any, budget: dict, r: float,
                     eta: float, say: Callable[[str], None]) -> dict:
    say("bounds: largest stable and descent steps")
    g = system.project(initial.gradient, r)
    gn = float(np.linalg.norm(g))
    em: dict[str, Any] = {}
    desc = math.nan
    if gn > 0 and budget["steps"]:
        hint = 1.0 / gn
        stab = largest_stable_step(system, system.K0, g, hint=hint, rel_tol=budget["rel_tol"],
                                   max_iter=int(budget["max_iter"]))
        desc = largest_descent_step(system, system.K0, g, hint=hint, rel_tol=budget["rel_tol"],
                                    max_iter=int(budget["max_iter"]), cost0=initial.cost)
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
        tol = 1e-9 * max(1.0, abs(initial.cost))
        for et in etas:
            o = one_step_descent(system, system.K0, r=r, eta=et, L=tc.L_bar["natural"].value,
                                 evaluation=initial)
            row: dict[str, Any] = {"eta": et, "actual": jsonable(o.actual, nonfinite="null")}
            for Lname, L in (("natural", tc.L_bar["natural"].value), ("as_printed", tc.L_bar["as_printed"].value),
                             ("empirical", emp.value)):
                bound = -(et - L * et * et / 2.0) * g2
                row[f"bound_L_{Lname}"] = jsonable(bound, nonfinite="null")
                row[f"holds_L_{Lname}"] = bool(o.actual <= bound + tol)
            steps.append(row)
        em["one_step"] = steps
        em["one_step_note"] = ("C(K0 - eta P grad) - C(K0) against -(eta - L eta^2/2)||P grad||_F^2 "
                               "(corollary:diff between C(K') and C(K)); floating point, uncertified")
    else:
        em["note"] = "P_{M^r} grad C(K0) = 0: K0 is stationary on M^r"
    return em


NO_RUN_NOTE = "no Algorithm 1 run (netlqr verify --iterates T)"


def _trajectory(system: NetworkedSystem, given: BoundsInputs, theorem: tuple, ed: EDConstants,
                say: Callable[[str], None]) -> dict:
    """``trajectory``: the hypotheses at every iterate of the run (``theorem = (kappa, r, eta, epsilon)``)."""
    kappa, r, eta, epsilon = theorem
    run, records, optimal = given.run, given.run_records, given.optimal
    if run is None:
        return {"iterates_checked": 0, "first_failure": None, "kappa_lower_limit": None, "note": NO_RUN_NOTE}
    iterates = list(getattr(run, "snapshots", ()) or ())
    if not iterates:
        return {"iterates_checked": 0, "first_failure": None, "kappa_lower_limit": None,
                "note": "the Algorithm 1 run kept no iterates (snapshots)"}
    say(f"bounds: the hypotheses along the run ({len(iterates)} iterates)")
    t0 = time.perf_counter()
    tr = check_trajectory(system, run, kappa=kappa, r=r, eta=eta, ed=ed, epsilon=epsilon,
                          optimal=optimal, certify=False, progress=say, records=records).to_dict()
    tr["seconds"] = time.perf_counter() - t0
    tr["certification_note"] = ("floating point along the run (one certified evaluation per iterate is not made); "
                                "K(0) is certified above")
    n_it = int(tr.get("iterates_checked", 0))
    kl = tr.get("kappa_lower_limit") or {}
    span = (f"limit over the run: min {_g(kl.get('min'))}, max {_g(kl.get('max'))}, last {_g(kl.get('last'))}"
            if kl and kl.get("max") is not None else "")
    verdicts = {}
    for cond, label, statement in (("step_size", "condition:stepsizecondition",
                                    f"hypothesis at every iterate: eta = {eta:g} meets the step-size condition"),
                                   ("kappa_lower_limit", "condition:kappa low limit",
                                    f"hypothesis at every iterate: kappa = {kappa} above its lower limit"),
                                   ("stability", "theorem:main theorem",
                                    "observed: every iterate K(t) of the run stabilizing")):
        f = (tr.get("first_failures") or {}).get(f"{cond}:{tr.get('reading', 'as_printed')}")
        if f:
            v = make_verdict("vacuous" if f.get("vacuous") else "violated",
                         f"first at t = {f.get('iterate')} of {n_it}: {f.get('reason')}"
                         + (f"; {span}" if cond == "kappa_lower_limit" and span and not f.get("vacuous") else ""))
        elif n_it == 0:
            v = make_verdict("inconclusive", "no iterate checked")
        elif cond == "stability":
            rr = np.asarray(getattr(run, "spectral_radius", ()), float)
            rr = rr[np.isfinite(rr)]
            mx = float(rr.max()) if rr.size else (tr.get("stability") or {}).get("max_spectral_radius")
            v = make_verdict("holds", f"{n_it} iterates, max rho(A - BK(t)) = {_g(mx)} < 1 (floating point)")
        elif tr.get("status") == "inconclusive":
            v = make_verdict("inconclusive", tr.get("reason") or "undecided at some iterate")
        else:
            v = make_verdict("holds", f"no failure over {n_it} iterates"
                                  + (f"; {span}" if cond == "kappa_lower_limit" and span else ""))
        verdicts[cond] = {**v, "label": label, "statement": statement}
    tr["verdicts"] = verdicts
    growth = tr.get("growth")
    if isinstance(growth, dict) and growth.get("grows_without_bound"):
        tr["kappa_lower_limit_growth_note"] = growth.get("statement") or (
            "the kappa lower limit grows without bound as the projected gradient vanishes; see growth")
    return tr


def _g(x: Any) -> str:
    return "null" if x is None else (f"{x:.4g}" if isinstance(x, float) else str(x))


def _extra_findings(tc: TheoremConstants, out: dict, words: Mapping[str, str] | None = None) -> list[str]:
    w = {"eta": "eta", "T": "T"} if words is None else words
    f = []
    sim = out.get("simulation", {})
    kf = sim.get("kappa_free_bound", {}).get("derived")
    if kf is not None and sim.get("eta") is not None and 0 < kf < sim["eta"]:
        f.append(f"{w['eta']} = {sim['eta']:g} exceeds the ED-free part of the step-size condition at "
                 f"r = the largest distance ({kf:.3g}) by a factor {sim['eta'] / kf:.3g}: the theorem does not cover "
                 + ("the paper's runs" if w["eta"] != "eta" else "a run with this eta"))
    if sim.get("T_sufficient") is False:
        f.append(f"{w['T']} = {sim['T']} is below T_min = {sim.get('T_min'):.6g} for epsilon = "
                 f"{sim.get('epsilon'):.3g}; it guarantees only a transient of {sim.get('relative_transient_at_T'):.3g} "
                 f"C(K*)")
    sm = out.get("smoothness", {}).get("comparison", {})
    for k, v in sm.items():
        if not v.get("dominates", True):
            f.append(f"L-bar ({k}) is below an observed Hessian norm: as a smoothness constant it is violated here")
    return f


__all__ = ["bounds_section", "BoundsInputs", "simulation_comparison", "budget_for", "put", "BUDGETS", "largest_distance",
           "step_verdict", "kappa_verdict", "T_verdict", "q_positive", "VERDICTS"]
