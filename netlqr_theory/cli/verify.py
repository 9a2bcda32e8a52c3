"""``netlqr verify [SPEC] [--example KIND] [--kappa K] [--r R] [--eta ETA] [--T T] [--epsilon E]
[--ed-constants SOURCE] [--ed-C C --ed-rho RHO] [--format text|json|markdown|latex] [--details]``.

The text output is the headline (is the main theorem's guarantee established here, and why), the
settings, the summary (wrapped at the terminal's width; 100 columns when piped) and one line
pointing to ``--details``.  Bad values exit with code 2 and one line naming the flag."""
from __future__ import annotations

import argparse
import math

from ._common import add_system_arguments, load_system_from_args, print_json


def _count(flag: str):
    """An argparse type: any integer the user writes (``4000``, ``1e9``, ``200000000000000``), read
    exactly; its range is checked by the library's settings (the message names the flag)."""
    def parse(text: str) -> int:
        from decimal import Decimal, InvalidOperation

        try:
            d = Decimal(text.strip().replace("_", ""))
        except InvalidOperation:
            raise argparse.ArgumentTypeError(f"{flag} must be an integer, got {text!r}") from None
        if not d.is_finite() or d != d.to_integral_value():
            raise argparse.ArgumentTypeError(f"{flag} must be an integer, got {text!r}")
        return int(d)
    parse.__name__ = "integer"
    return parse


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
    # the defaults are the library's (netlqr_theory.bounds.settings.PAPER_SETTINGS, read from the paper's
    # Section V-A values in netlqr_theory.examples); none is written here, and --help imports no numpy
    g = p.add_argument_group("the theorem's parameters (defaults: the paper's Section V-A values; kappa and r the "
                             "smallest of its lists)")
    g.add_argument("--kappa", type=_count("--kappa"), default=None, metavar="K",
                   help="communication range kappa (default: the smallest of the paper's list)")
    g.add_argument("--r", type=_count("--r"), default=None, metavar="R",
                   help="control range r (default: the smallest of the paper's list)")
    g.add_argument("--eta", type=_real_arg, default=None, metavar="ETA", help="step size (default: the paper's)")
    g.add_argument("--T", type=_count("--T"), default=None, metavar="T",
                   help="number of steps: any positive integer, 1e9 and 200000000000000 too (default: the paper's)")
    g.add_argument("--epsilon", type=_real_arg, default=None, metavar="E",
                   help="target accuracy of the main result (default 1e-3 C(K*))")
    g.add_argument("--ed-constants", choices=("auto", "table", "walks", "fitted", "given"), default="auto",
                   help="source of the exponential-decay constants: the paper's table row, walk-count constants "
                        "certified for this graph, the decay fitted at K0 (conditional), or --ed-C/--ed-rho "
                        "(default auto: given, else table where the graph is a paper family, else walks)")
    g.add_argument("--ed-C", type=_real_arg, default=None, metavar="C", help="given ED constant C (> 0)")
    g.add_argument("--ed-rho", type=_real_arg, default=None, metavar="RHO", help="given ED rate rho in (0, 1)")
    p.add_argument("--format", choices=("text", "json", "markdown", "latex"), default="text",
                   help="text (the headline and the summary), json, markdown (a document) or latex (a document "
                        "that compiles)")
    p.add_argument("--details", action="store_true",
                   help="text: every section after the summary (default: headline, summary, one pointer line)")
    p.add_argument("--no-certify", action="store_true", help="skip certification (numbers labelled uncertified)")
    p.add_argument("--sdp", action="store_true", help="add the section 'sdp' (SDP-derived optimal controller)")
    p.add_argument("--sdp-route", metavar="ROUTE", default="auto",
                   help="SDP route: auto (chosen by size), clarabel-covariance, clarabel-value, scs-covariance, "
                        "scs-value (see docs/sdp.md)")
    p.add_argument("--sdp-time-limit", metavar="SECONDS", type=_real_arg, default=60.0,
                   help="time limit of the SDP solve (default 60)")
    p.add_argument("--iterates", metavar="T", type=_count("--iterates"), default=None,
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

    try:
        given = {k: getattr(args, k) for k in ("kappa", "r", "eta", "T") if getattr(args, k) is not None}
        settings = VerifySettings(**given, epsilon=args.epsilon, ed_constants=args.ed_constants, ed_C=args.ed_C,
                                  ed_rho=args.ed_rho, iterates=args.iterates, sdp=args.sdp,
                                  sdp_route=args.sdp_route, sdp_time_limit=args.sdp_time_limit)
    except InputError as exc:                  # the library names parameters; the command line names flags
        raise InputError(as_flags(str(exc), exc.culprit), culprit=FLAGS.get(exc.culprit, exc.culprit)) from None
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
        print(report.to_text(details=args.details, width=text_width()), end="")
    return 0


#: The parameters of :class:`~netlqr_theory.report.VerifySettings` and their flags.
FLAGS = {"kappa": "--kappa", "r": "--r", "eta": "--eta", "T": "--T", "epsilon": "--epsilon",
         "ed_constants": "--ed-constants", "ed_C": "--ed-C", "ed_rho": "--ed-rho", "iterates": "--iterates",
         "sdp_time_limit": "--sdp-time-limit", "sdp": "--sdp"}


def as_flags(message: str, culprit: str | None = None) -> str:
    """A library message with the parameter names written as the flags a command-line user typed (a
    one-letter name only where it is the culprit that opens the message).

    >>> as_flags("ed_constants = 'given' needs both ed_C and ed_rho (ed_C is missing)")
    "--ed-constants 'given' needs both --ed-C and --ed-rho (--ed-C is missing)"
    >>> as_flags("T must be at least 1, got 0", "T")
    '--T must be at least 1, got 0'
    """
    import re

    if culprit in FLAGS and message.startswith(f"{culprit} "):
        message = FLAGS[culprit] + message[len(culprit):]

    out = re.sub(r"\b(ed_constants|ed_C|ed_rho|sdp_time_limit|iterates|epsilon|kappa|eta)\b(?! =)",
                 lambda m: FLAGS[m.group(1)], message)
    return re.sub(r"\b(ed_constants|ed_C|ed_rho|sdp_time_limit|iterates|epsilon|kappa|eta) = ",
                  lambda m: FLAGS[m.group(1)] + " ", out)


def text_width() -> int:
    """The terminal's width when the output is a terminal (at most 200), else 100 columns."""
    import shutil
    import sys

    from netlqr_theory.report.render import MAX_WIDTH

    if sys.stdout.isatty():
        return max(60, min(200, shutil.get_terminal_size((MAX_WIDTH, 24)).columns))
    return MAX_WIDTH
