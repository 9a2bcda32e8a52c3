"""``netlqr controllers [SPEC | --example KIND] --r 1,2,3 [--format json|text] [--save K0.json]``.

Structured controllers in ``M^r`` (structured SDP, truncated ``K*``, projected
gradient from each) and the bracket ``lower <= C_r* <= upper`` per ``r``.

``--save FILE`` writes the input system with its ``K0`` replaced by the
certified stabilizing controller of lowest cost in ``M^r`` for the smallest
``r`` listed (so it lies in ``M^r`` for every ``r`` listed), found by
:func:`netlqr_theory.stabilize.stabilizing_controller` among the candidates
above and its own, with a ``provenance`` record: a spec that ``netlqr verify``
reads.
"""
from __future__ import annotations

import argparse

from ._common import (add_system_arguments, check_output_file, load_system_from_args, parse_int_list, print_json,
                      write_text)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_system_arguments(p)
    p.add_argument("--r", default="1,2,3", metavar="LIST", help="control ranges, comma-separated (default 1,2,3)")
    p.add_argument("--format", choices=("json", "text"), default="text")
    p.add_argument("--no-sdp", action="store_true", help="skip the structured SDP controller")
    p.add_argument("--sdp-route", default="auto", help="auto, clarabel-structured or scs-structured")
    p.add_argument("--time-limit", type=float, default=60.0, help="time budget of each SDP solve (s)")
    p.add_argument("--no-descent", action="store_true", help="skip projected gradient descent")
    p.add_argument("--no-certify", action="store_true", help="skip certification of bounds and costs")
    p.add_argument("--save", metavar="FILE.json", default=None,
                   help="write the system with K0 = the best certified stabilizing controller in M^r (r: the "
                        "smallest of --r) and a provenance record, as a spec that netlqr verify reads")


def run(args: argparse.Namespace) -> int:
    rs = parse_int_list(args.r, "--r")
    from netlqr_theory.errors import InputError
    from netlqr_theory.structured import brackets_report, structured_brackets

    from netlqr_theory.sdp.routes import ROUTES

    routes = [k for k, (_, form) in ROUTES.items() if form == "structured"]
    if args.sdp_route != "auto" and args.sdp_route not in routes:
        raise InputError(f"--sdp-route {args.sdp_route!r}: choose auto or one of {', '.join(routes)}",
                         culprit="--sdp-route")
    if not args.time_limit > 0:
        raise InputError(f"--time-limit must be positive, got {args.time_limit}", culprit="--time-limit")
    if args.save is not None:
        check_output_file(args.save, "--save")
        if not args.save.lower().endswith(".json"):
            raise InputError(f"--save {args.save}: the saved spec is JSON (with a provenance record); name it "
                             "*.json", culprit="--save")
        if args.spec and _same_file(args.save, args.spec):
            raise InputError(f"--save {args.save} is the input SPEC; choose another file name (the input is "
                             "never overwritten)", culprit="--save")
    system = load_system_from_args(args)
    brackets = structured_brackets(system, rs, sdp=not args.no_sdp, sdp_route=args.sdp_route,
                                   sdp_time_limit=args.time_limit, descent=not args.no_descent,
                                   certify=not args.no_certify)
    rep = brackets_report(brackets)
    saved = None
    if args.save is not None:
        saved = _save(args, system, brackets)
        rep["saved"] = saved
    if args.format == "json":
        print_json(rep)
        return 0

    def f(x, spec=".10g"):
        return "-" if x is None else format(x, spec) if isinstance(x, float) else str(x)

    print(f"{'r':>3s}  {'method':16s} {'cost':>18s} {'rel_gap':>10s} {'stable':>6s} {'in_Mr':>5s} {'time s':>8s}  status")
    for row in rep["rows"]:
        print(f"{row['r']:3d}  {row['method']:16s} {f(row['cost']):>18s} {f(row['rel_gap'], '.3e'):>10s} "
              f"{f(row['stable']):>6s} {f(row['in_Mr']):>5s} {f(row['solve_time'], '.3f'):>8s}  {row['status']}")
    print()
    print(f"{'r':>3s}  {'lower':>18s} {'upper':>18s} {'upper rel gap':>13s}  best method (certified lower/upper)")
    for b in rep["brackets"]:
        print(f"{b['r']:3d}  {f(b['lower']):>18s} {f(b['upper']):>18s} {f(b['upper_rel_gap'], '.3e'):>13s}  "
              f"{b['best_method']} ({b['lower_certified']}/{b['upper_certified']})")
    if saved is not None:
        lo, hi = saved["rho_enclosure"]
        print()
        print(f"saved {saved['file']}: K0 in M^{saved['r']} from {saved['method']}, rho(A - B K0) in "
              f"[{lo:.6g}, {hi:.6g}] (certified), C(K0) = {saved['cost']:.10g}")
        if saved.get("tie"):
            print(f"note: {saved['tie']}")
    return 0


def _same_file(a: str, b: str) -> bool:
    import os

    try:
        return os.path.exists(a) and os.path.samefile(a, b)
    except OSError:
        return False


def _save(args: argparse.Namespace, system, brackets) -> dict:
    """Find the best certified stabilizing controller for the smallest r and write the spec."""
    import json

    from netlqr_theory.provenance import provenance
    from netlqr_theory.spec import system_to_dict
    from netlqr_theory.stabilize import stabilizing_controller

    b = min(brackets, key=lambda b: b.r)
    extra = {c.method: c.K for c in b.candidates if c.K is not None and c.stable and c.in_Mr}
    res = stabilizing_controller(system, b.r, best=True, sdp=False, descent=not args.no_descent, extra=extra)
    data = system_to_dict(system.with_(K0=res.K))
    what = (f"K0: certified stabilizing controller in M^{res.r} ({res.method}), rho(A - B K0) in "
            f"[{res.rho.lo:.6g}, {res.rho.hi:.6g}], written by netlqr controllers --save")
    desc = system.meta.get("description") if isinstance(system.meta, dict) else None
    data["description"] = f"{desc} {what}" if desc else what
    prov = provenance(system=system, spec_path=args.spec or None)
    prov["K0"] = {"r": res.r, "method": res.method, "rho_enclosure": [res.rho.lo, res.rho.hi],
                  "cost": res.cost}
    data["provenance"] = prov
    write_text(args.save, json.dumps(data, indent=1), "--save")
    out = {"file": args.save, "r": res.r, "method": res.method, "rho_enclosure": [res.rho.lo, res.rho.hi],
           "cost": res.cost, "tried": [a.to_dict() for a in res.tried], "bracket_best_method": b.best_method}
    out["tie"] = tie_note(b, res.method, res.cost)
    return out


#: Relative difference of costs under which two methods tie for "best".
TIE_RTOL = 1e-9


def tie_note(bracket, method: str, cost: float | None) -> str | None:
    """Why the saved controller's method differs from the bracket's best method, or ``None`` when it does not:
    a tie (costs equal to :data:`TIE_RTOL`), or the certified search found a cheaper one.

    >>> from types import SimpleNamespace as NS
    >>> b = NS(best_method="sdp+pgd", candidates=[NS(method="sdp+pgd", cost=2.0)])
    >>> tie_note(b, "truncation+pgd", 2.0 + 1e-12)
    'truncation+pgd and sdp+pgd tie (costs equal to 1e-09 relative): either is the best controller found'
    >>> tie_note(b, "sdp+pgd", 2.0) is None
    True
    """
    if method == bracket.best_method or bracket.best_method is None:
        return None
    best = next((c for c in bracket.candidates if c.method == bracket.best_method), None)
    if best is None or best.cost is None or cost is None:
        return f"{method} was certified; {bracket.best_method} (the bracket's best) has no certified cost to compare"
    if abs(best.cost - cost) <= TIE_RTOL * max(abs(cost), abs(best.cost)):
        return (f"{method} and {bracket.best_method} tie (costs equal to {TIE_RTOL:g} relative): either is the best "
                "controller found")
    return (f"{method} (cost {cost:.10g}) is the certified controller of lowest cost; {bracket.best_method} "
            f"(cost {best.cost:.10g}) is the bracket's best upper bound")
