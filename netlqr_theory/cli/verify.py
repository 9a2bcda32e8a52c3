"""``netlqr verify [SPEC] [--example KIND] [--kappa K] [--r R] [--eta ETA] [--T T] [--epsilon E]
[--ed-constants SOURCE] [--ed-C C --ed-rho RHO] [--format text|json|markdown|latex]``."""
from __future__ import annotations

import argparse
import math

from ._common import add_system_arguments, load_system_from_args, print_json


def _int_arg(text: str) -> int:
    t = text.strip()
    if not t or not all("0" <= ch <= "9" for ch in t.lstrip("-")) or len(t) > 12:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")
    return int(t)


def _real_arg(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a real number, got {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite real number, got {text!r}")
    return x


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_system_arguments(p)
    g = p.add_argument_group("the theorem's parameters (defaults: kappa = r = 2, the smallest of the paper's "
                             "lists; eta = 0.001 and T = 4000, the paper's values)")
    g.add_argument("--kappa", type=_int_arg, default=2, metavar="K", help="communication range kappa (default 2)")
    g.add_argument("--r", type=_int_arg, default=2, metavar="R", help="control range r (default 2)")
    g.add_argument("--eta", type=_real_arg, default=0.001, metavar="ETA", help="step size (default 0.001)")
    g.add_argument("--T", type=_int_arg, default=4000, metavar="T", help="number of steps (default 4000)")
    g.add_argument("--epsilon", type=_real_arg, default=None, metavar="E",
                   help="target accuracy of the main result (default 1e-3 C(K*))")
    g.add_argument("--ed-constants", choices=("auto", "table", "walks", "fitted", "given"), default="auto",
                   help="source of the exponential-decay constants: the paper's table row, walk-count constants "
                        "certified for this graph, the decay fitted at K0 (conditional), or --ed-C/--ed-rho "
                        "(default auto: given, else table where the graph is a paper family, else walks)")
    g.add_argument("--ed-C", type=_real_arg, default=None, metavar="C", help="given ED constant C (> 0)")
    g.add_argument("--ed-rho", type=_real_arg, default=None, metavar="RHO", help="given ED rate rho in (0, 1)")
    p.add_argument("--format", choices=("text", "json", "markdown", "latex"), default="text",
                   help="text (summary first), json, markdown (a document) or latex (the summary table)")
    p.add_argument("--no-certify", action="store_true", help="skip certification (numbers labelled uncertified)")
    p.add_argument("--sdp", action="store_true", help="add the section 'sdp' (SDP-derived optimal controller)")
    p.add_argument("--sdp-route", metavar="ROUTE", default="auto",
                   help="SDP route: auto (chosen by size), clarabel-covariance, clarabel-value, scs-covariance, "
                        "scs-value (see docs/sdp.md)")
    p.add_argument("--sdp-time-limit", metavar="SECONDS", type=_real_arg, default=60.0,
                   help="time limit of the SDP solve (default 60)")
    p.add_argument("--iterates", metavar="T", type=_int_arg, default=None,
                   help="steps of Algorithm 1 (at kappa, r, eta) whose iterates the bounds and decay sections "
                        "check (default 100 for up to 200 agents, else 0)")
    p.add_argument("--sections", metavar="LIST", default=None,
                   help="comma-separated sections to run (default: every default section); the sections they "
                        "need run too")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def run(args: argparse.Namespace) -> int:
    from netlqr_theory.errors import InputError
    from netlqr_theory.sdp.routes import ROUTES

    routes = [k for k, (_, form) in ROUTES.items() if form != "structured"]
    if args.sdp_route != "auto" and args.sdp_route not in routes:
        raise InputError(f"--sdp-route {args.sdp_route!r}: choose auto or one of {', '.join(routes)}",
                         culprit="--sdp-route")
    from netlqr_theory.report import VerifySettings, run_verification, stderr_progress

    settings = VerifySettings(kappa=args.kappa, r=args.r, eta=args.eta, T=args.T, epsilon=args.epsilon,
                              ed_constants=args.ed_constants, ed_C=args.ed_C, ed_rho=args.ed_rho,
                              iterates=args.iterates, sdp=args.sdp, sdp_route=args.sdp_route,
                              sdp_time_limit=args.sdp_time_limit)
    sections = [s.strip() for s in args.sections.split(",") if s.strip()] if args.sections is not None else None
    if sections is not None and not sections:
        raise InputError("no section named in --sections", culprit="--sections")
    system = load_system_from_args(args)
    from netlqr_theory.provenance import provenance

    prov = provenance(system=None if args.spec else system, spec_path=args.spec or None)
    report = run_verification(system, settings, certify=not args.no_certify, sections=sections,
                              progress=None if args.quiet else stderr_progress, provenance=prov)
    if args.format == "json":
        print_json(report.to_dict())
    elif args.format == "markdown":
        print(report.to_markdown(), end="")
    elif args.format == "latex":
        print(report.to_latex(), end="")
    else:
        print(report.to_text(), end="")
    return 0
