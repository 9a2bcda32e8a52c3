"""``netlqr controllers [SPEC | --example KIND] --r 1,2,3 [--format json|text]``.

Structured controllers in ``M^r`` (structured SDP, truncated ``K*``, projected
gradient from each) and the bracket ``lower <= C_r* <= upper`` per ``r``.
"""
from __future__ import annotations

import argparse

from ._common import add_system_arguments, load_system_from_args, parse_int_list, print_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_system_arguments(p)
    p.add_argument("--r", default="1,2,3", metavar="LIST", help="control ranges, comma-separated (default 1,2,3)")
    p.add_argument("--format", choices=("json", "text"), default="text")
    p.add_argument("--no-sdp", action="store_true", help="skip the structured SDP controller")
    p.add_argument("--sdp-route", default="auto", help="auto, clarabel-structured or scs-structured")
    p.add_argument("--time-limit", type=float, default=60.0, help="time budget of each SDP solve (s)")
    p.add_argument("--no-descent", action="store_true", help="skip projected gradient descent")
    p.add_argument("--no-certify", action="store_true", help="skip certification of bounds and costs")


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
    system = load_system_from_args(args)
    brackets = structured_brackets(system, rs, sdp=not args.no_sdp, sdp_route=args.sdp_route,
                                   sdp_time_limit=args.time_limit, descent=not args.no_descent,
                                   certify=not args.no_certify)
    rep = brackets_report(brackets)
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
    return 0
