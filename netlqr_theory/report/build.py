"""Run the sections of a verification in order and assemble the :class:`~.result.Report`.

:data:`SECTIONS` lists every section with the function that computes it, imported
explicitly (the sdp, decay and bounds sections are imported when they run: the
SDP stack loads cvxpy, which costs more than a small verification).  Sections
need others: ``bounds`` and ``decay`` check the iterates of ``algorithm``; the
dependencies of a section asked for with ``--sections`` run too, and the report
says so (``settings.sections_added``).
"""
from __future__ import annotations

import time
from typing import Any, Callable, Sequence

from ..errors import InputError
from ..system import NetworkedSystem
from .claims import conclusion, propagate
from .context import SummaryEntry, VerifyContext, VerifySettings
from .lines import assumptions_of, chain_of, claims_of, required_of
from .sections import algorithm_section, initial_section, optimal_section, system_section


def _sdp_section(ctx: VerifyContext) -> dict:
    """The SDP solved once (shared with the decay section), handed to the sdp section."""
    from ..sdp.section import sdp_section

    return sdp_section(ctx.system, ctx.sdp_result(), ctx.optimal, certify=ctx.certify)


def _decay_section(ctx: VerifyContext) -> dict:
    """The decay section on the context's shared results (the SDP solved once; the floating and certified
    evaluations and the ED fit made once per controller)."""
    from ..decay import SharedResults, decay_controllers, decay_section
    from ..errors import NetlqrError

    sdp_arg: Any = False
    notes = []
    if ctx.settings.sdp:
        try:
            sdp_arg = ctx.sdp_result()
        except (NetlqrError, ImportError) as exc:
            notes.append(f"K_sdp omitted: the SDP solve failed ({ctx.record_error('SDP solve', exc)})")
    # the shared results are made here, once per controller, and handed down as data
    ctrls = decay_controllers(ctx.system, optimal=ctx.optimal, extra=dict(ctx.controllers) or None, sdp=sdp_arg)
    if ctx.settings.sdp and not notes and "K_sdp" not in ctrls:
        notes.append("K_sdp omitted: the SDP gave no stabilizing controller (see the sdp section)")
    shared = {n: SharedResults(ctx.evaluation(n, K), ctx.certified_evaluation(n, K) if ctx.certify else None,
                               ctx.ed_fit(n, K) if n != "K_sdp" else None, ctx.closed_loop_solver(n, K))
              for n, K in ctrls.items()}
    return decay_section(ctx.system, ctrls, shared=shared, certify=ctx.certify, notes=notes, progress=ctx.progress)


def _bounds_section(ctx: VerifyContext) -> dict:
    """The bounds section on the context's shared results."""
    from ..bounds.primitives import CERTIFICATE_FAILURES
    from ..bounds.section import bounds_section
    from ..bounds.settings import BoundsSettings

    st = ctx.settings
    settings = BoundsSettings(kappa=st.kappa, r=st.r, eta=st.eta, T=st.T, epsilon=st.epsilon,
                              ed_constants=st.ed_constants, ed_C=st.ed_C, ed_rho=st.ed_rho)
    cert = bracket = None
    if ctx.certify and ctx.initial is not None:
        cert = ctx.certified_evaluation("K0", ctx.system.K0)
        try:
            bracket = ctx.optimal_bracket()
        except CERTIFICATE_FAILURES as exc:      # primitives tries its own enclosure; the failure is kept
            ctx.record_error("bounds: certified bracket of C(K*)", exc)
    ed_fit = None
    if ctx.initial is not None and ctx.settings.ed_constants == "fitted":
        ed_fit = ctx.ed_fit("K0", ctx.system.K0)
    return bounds_section(ctx.system, settings, optimal=ctx.optimal, initial=ctx.initial,
                          paper=ctx.paper_settings, certify=ctx.certify, certified=cert, bracket=bracket,
                          run=ctx.run, run_records=ctx.run_records, ed_fit=ed_fit, progress=ctx.progress,
                          budget=ctx.budget)


#: (name, function, on by default, sections it needs)
SECTIONS: list[tuple[str, Callable[[VerifyContext], dict], bool, tuple[str, ...]]] = [
    ("system", system_section, True, ()),
    ("optimal", optimal_section, True, ()),
    ("initial", initial_section, True, ()),
    ("sdp", _sdp_section, False, ()),
    ("algorithm", algorithm_section, True, ("initial",)),
    ("decay", _decay_section, True, ("algorithm",)),
    ("bounds", _bounds_section, True, ("algorithm",)),
]
SECTION_NAMES = tuple(name for name, *_ in SECTIONS)


def run_section(name: str, ctx: VerifyContext) -> dict:
    """One section on a context (the sections it needs are not run: set ``ctx.run`` etc. first)."""
    funcs = {n: fn for n, fn, _, _ in SECTIONS}
    if name not in funcs:
        raise InputError(f"unknown section {name!r} -- choose from {', '.join(SECTION_NAMES)}", culprit="name")
    ctx.section = name
    return funcs[name](ctx)


def _chosen(sections: Sequence[str] | None, sdp: bool) -> tuple[list[str], list[str]]:
    """The sections to run, in order, and those added because a chosen one needs them."""
    if sections is None:
        wanted = {name for name, _, on, _ in SECTIONS if on or (name == "sdp" and sdp)}
        return [n for n in SECTION_NAMES if n in wanted], []
    sections = list(sections)
    unknown = [x for x in sections if x not in SECTION_NAMES]
    if unknown or not sections:
        raise InputError(f"unknown section(s) {unknown} -- choose from {', '.join(SECTION_NAMES)}" if unknown
                         else f"no section named; choose from {', '.join(SECTION_NAMES)}", culprit="sections")
    needs = {name: deps for name, _, _, deps in SECTIONS}
    wanted = set(sections)
    stack = list(sections)
    while stack:
        for dep in needs[stack.pop()]:
            if dep not in wanted:
                wanted.add(dep)
                stack.append(dep)
    added = [n for n in SECTION_NAMES if n in wanted and n not in sections]
    return [n for n in SECTION_NAMES if n in wanted], added


def run_verification(system: NetworkedSystem, settings: VerifySettings, *, certify: bool = True,
                     sections: Sequence[str] | None = None, progress: Callable[[str], None] | None = None,
                     provenance: dict | None = None):
    """Run the chosen sections and return the :class:`~netlqr_theory.report.result.Report`."""
    from ..certify.section import certification_section
    from .certification import label_uncertified
    from .result import Report

    if not isinstance(system, NetworkedSystem):
        raise InputError(f"system must be a NetworkedSystem, got {type(system).__name__}", culprit="system")
    order, added = _chosen(sections, settings.sdp)
    if "bounds" in order:
        from ..bounds.ed_sources import resolve_source

        resolve_source(system, settings.ed_constants)   # e.g. "table" on a graph outside the table: refused now
    ctx = VerifyContext(system, settings=settings, certify=bool(certify), progress=progress)
    data: dict[str, Any] = {}
    timings: dict[str, float] = {}
    funcs = {name: fn for name, fn, _, _ in SECTIONS}
    for name in order:
        ctx.say(f"section {name} ...")
        ctx.section = name
        t0 = time.perf_counter()
        data[name] = funcs[name](ctx)
        timings[name] = time.perf_counter() - t0
    ctx.section = "certification"
    if certify and ("optimal" in data or "initial" in data):
        t0 = time.perf_counter()
        data["certification"] = certification_section(system, ctx.certification)
        timings["certification"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    label_uncertified(data, certify=bool(certify))
    settings_json = _settings_json(system, settings, data, order, added, ctx)
    assumptions = assumptions_of(data)
    in_Mr = bool((system.project(system.K0, settings.r) == system.K0).all())
    claims = propagate(claims_of(data, settings_json, in_Mr=in_Mr, certify=bool(certify), assumptions=assumptions),
                       assumptions)
    concl = conclusion(claims, chain_of(data, settings_json), _statement(system, settings, data), assumptions,
                       required=required_of(data, settings_json))
    timings["summary"] = time.perf_counter() - t0
    order_summary = {n: i for i, n in enumerate(SECTION_NAMES)}
    summary = sorted((SummaryEntry.from_claim(c) for c in claims),
                     key=lambda e: order_summary.get(e.section, len(order_summary)))
    return Report(summary=tuple(summary), settings=settings_json, provenance=provenance or {},
                  sections={n: data[n] for n in [*order, "certification"] if n in data}, certified=bool(certify),
                  errors=tuple(e.to_dict() for e in ctx.errors), timings=timings,
                  sdp_solves=ctx._sdp_solves, conclusion=concl.to_dict(),
                  assumptions={k: a.to_dict() for k, a in assumptions.items()})


def _settings_json(system: NetworkedSystem, settings: VerifySettings, data: dict, order: list[str],
                   added: list[str], ctx: VerifyContext) -> dict:
    """The JSON ``settings``: the user's values, ``epsilon`` as the number used, the ED source chosen."""
    out = settings.to_dict(system)
    out["system_name"] = system.name
    b = data.get("bounds") if isinstance(data.get("bounds"), dict) else {}
    eps = (b.get("settings") or {}).get("epsilon")
    if settings.epsilon is not None:
        out["epsilon"], out["epsilon_rule"] = settings.epsilon, "given"
    elif isinstance(eps, (int, float)):
        out["epsilon"], out["epsilon_rule"] = float(eps), "1e-3 C(K*) (the default)"
    elif "optimal" in ctx.__dict__:
        out["epsilon"], out["epsilon_rule"] = 1e-3 * float(ctx.optimal.cost), "1e-3 C(K*) (the default)"
    else:
        out["epsilon_rule"] = "1e-3 C(K*) (the default; C(K*) not computed by the chosen sections)"
    ed = b.get("ed")
    if isinstance(ed, dict) and ed.get("source"):          # the source chosen for "auto", with its constants
        out["ed_constants"] = {"source": ed.get("source"), "C": ed.get("C"), "rho": ed.get("rho"),
                               "C_source": ed.get("C_source"), "rho_source": ed.get("rho_source"),
                               "kinds": ed.get("kinds")}
    out["sections"] = order
    out["sections_added"] = added
    if added:
        out["sections_note"] = (f"{', '.join(added)} also ran: "
                                + "; ".join(f"{n} needs {', '.join(d)}" for n, _, _, d in SECTIONS
                                            if n in order and d and set(d) & set(added)))
    return out


def _statement(system: NetworkedSystem, settings: VerifySettings, data: dict) -> str:
    """What the headline speaks of: the main theorem's guarantee at the user's settings."""
    s = settings
    out = (f"theorem:main theorem for {system.name or 'the system'} at kappa = {s.kappa}, r = {s.r}, "
           f"eta = {s.eta:g}, T = {s.T}: C(K(T)) - C(K*) <= the bound of result:performance of C(K(T))")
    pg = (data.get("bounds") or {}).get("performance_gap") if isinstance(data.get("bounds"), dict) else None
    bound = pg.get("bound") if isinstance(pg, dict) else None
    if isinstance(bound, (int, float)):
        out += f" (= {bound:.4g})"
    return out


def build_report(system: NetworkedSystem, *, certify: bool = True, sections: list[str] | None = None,
                 options: dict | None = None, progress: Callable[[str], None] | None = None,
                 settings: VerifySettings | None = None) -> dict:
    """The report as plain JSON data (``Report.to_dict()``), for callers of the earlier interface.

    ``options`` keys kept from it: ``iterates_T``, ``iterates_kappa``, ``iterates_r`` (the run's
    length, kappa and r), ``sdp``, ``sdp_route``, ``sdp_time_limit``.  New code calls
    :func:`netlqr_theory.verify`.
    """
    if settings is None:
        o = dict(options or {})
        unknown = set(o) - {"iterates_T", "iterates_kappa", "iterates_r", "sdp", "sdp_route", "sdp_time_limit"}
        if unknown:
            raise InputError(f"unknown option(s) {sorted(unknown)}", culprit=sorted(unknown)[0])
        kw: dict[str, Any] = {}
        if o.get("iterates_T") is not None:
            kw["iterates"] = o["iterates_T"]
        if "iterates_kappa" in o:
            kw["kappa"] = o["iterates_kappa"]
        if "iterates_r" in o:
            kw["r"] = o["iterates_r"]
        for k in ("sdp", "sdp_route", "sdp_time_limit"):
            if k in o:
                kw[k] = o[k]
        settings = VerifySettings(**kw)
    return run_verification(system, settings, certify=certify, sections=sections, progress=progress).to_dict()


__all__ = ["SECTIONS", "SECTION_NAMES", "run_verification", "run_section", "build_report", "SummaryEntry"]
