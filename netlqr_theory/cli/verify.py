"""``netlqr verify [SPEC] [--example KIND] [--format text|json|markdown]``."""
from __future__ import annotations

import argparse

from ._common import add_system_arguments, load_system_from_args, print_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_system_arguments(p)
    p.add_argument("--format", choices=("text", "json", "markdown"), default="text")
    p.add_argument("--no-certify", action="store_true", help="skip certification (numbers labelled uncertified)")
    p.add_argument("--sdp", action="store_true", help="add the section 'sdp' (SDP-derived optimal controller)")
    p.add_argument("--sdp-route", metavar="ROUTE", default="auto",
                   help="SDP route: auto (chosen by size), clarabel-covariance, clarabel-value, scs-covariance, "
                        "scs-value (see docs/sdp.md)")
    p.add_argument("--sdp-time-limit", metavar="SECONDS", type=float, default=60.0,
                   help="time limit of the SDP solve (default 60)")
    p.add_argument("--iterates", metavar="T", type=int, default=None,
                   help="steps of Algorithm 1 (kappa = r = 2, eta = 0.001) whose iterate the decay section checks "
                        "(default 100 for up to 200 agents, else 0)")
    p.add_argument("--sections", metavar="LIST", default=None,
                   help="comma-separated sections to run (default: every default section)")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def run(args: argparse.Namespace) -> int:
    import math

    from netlqr_theory.errors import InputError
    from netlqr_theory.sdp.routes import ROUTES

    routes = [k for k, (_, form) in ROUTES.items() if form != "structured"]
    if args.sdp_route != "auto" and args.sdp_route not in routes:
        raise InputError(f"--sdp-route {args.sdp_route!r}: choose auto or one of {', '.join(routes)}",
                         culprit="--sdp-route")
    if not (math.isfinite(args.sdp_time_limit) and args.sdp_time_limit > 0):
        raise InputError(f"--sdp-time-limit must be a positive number of seconds, got {args.sdp_time_limit:g}",
                         culprit="--sdp-time-limit")
    system = load_system_from_args(args)
    from netlqr_theory.report import build_report, render_markdown, render_text, stderr_progress

    sections = [s.strip() for s in args.sections.split(",") if s.strip()] if args.sections is not None else None
    report = build_report(system, certify=not args.no_certify, sections=sections,
                          options={"sdp": args.sdp, "sdp_route": args.sdp_route,
                                   "sdp_time_limit": args.sdp_time_limit, "iterates_T": args.iterates},
                          progress=None if args.quiet else stderr_progress)
    if args.format == "json":
        print_json(report)
    elif args.format == "markdown":
        print(render_markdown(report))
    else:
        print(render_text(report), end="")
    return 0
