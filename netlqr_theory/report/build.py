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
from .context import SummaryEntry, VerifyContext, VerifySettings
from .sections import algorithm_section, initial_section, optimal_section, system_section


def _sdp_section(ctx: VerifyContext) -> dict:
    from ..sdp.section import report_section

    return report_section(ctx)


def _decay_section(ctx: VerifyContext) -> dict:
    from ..decay import report_section

    return report_section(ctx)


def _bounds_section(ctx: VerifyContext) -> dict:
    from ..bounds import report_section

    return report_section(ctx)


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
    from ..certify.section import enclose_report
    from .certification import label_uncertified, summarize_core
    from .result import Report

    if not isinstance(system, NetworkedSystem):
        raise InputError(f"system must be a NetworkedSystem, got {type(system).__name__}", culprit="system")
    order, added = _chosen(sections, settings.sdp)
    if "bounds" in order:
        from ..bounds.ed_sources import resolve_source

        resolve_source(system, settings.ed_constants)   # e.g. "table" on a graph outside the table: refused now
    ctx = VerifyContext(system, settings=settings, certify=bool(certify), progress=progress or (lambda m: None))
    data: dict[str, Any] = {}
    timings: dict[str, float] = {}
    funcs = {name: fn for name, fn, _, _ in SECTIONS}
    for name in order:
        ctx.progress(f"section {name} ...")
        ctx.section = name
        t0 = time.perf_counter()
        data[name] = funcs[name](ctx)
        timings[name] = time.perf_counter() - t0
    ctx.section = "certification"
    if certify:
        t0 = time.perf_counter()
        enclose_report(ctx, data)
        timings["enclose_report"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    label_uncertified(data, certify=bool(certify))
    summarize_core(ctx, data)
    timings["summary"] = time.perf_counter() - t0
    settings_json = settings.to_dict(system)
    settings_json["system_name"] = system.name
    ed = (data.get("bounds") or {}).get("ed") if isinstance(data.get("bounds"), dict) else None
    if isinstance(ed, dict) and ed.get("source"):          # the source chosen for "auto", with its constants
        settings_json["ed_constants"] = {"source": ed.get("source"), "C": ed.get("C"), "rho": ed.get("rho")}
    settings_json["sections"] = order
    settings_json["sections_added"] = added
    if added:
        settings_json["sections_note"] = (f"{', '.join(added)} also ran: "
                                          + "; ".join(f"{n} needs {', '.join(d)}" for n, _, _, d in SECTIONS
                                                      if n in order and d and set(d) & set(added)))
    order_summary = {n: i for i, n in enumerate(SECTION_NAMES)}
    summary = sorted(ctx.summary, key=lambda e: order_summary.get(e.section, len(order_summary)))
    return Report(summary=tuple(summary), settings=settings_json, provenance=provenance or {},
                  sections={n: data[n] for n in [*order, "certification"] if n in data}, certified=bool(certify),
                  errors=tuple(e.to_dict() for e in ctx.errors), timings=timings,
                  sdp_solves=ctx._sdp_solves)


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


__all__ = ["SECTIONS", "SECTION_NAMES", "run_verification", "build_report", "SummaryEntry"]
