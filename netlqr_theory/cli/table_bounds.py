"""``netlqr table bounds [SPECS...] [--example LIST] [--size N] [--columns LIST | --all]
[--format latex|markdown|csv|json]``.

The theorem's constants (step-size bound, L-bar, kappa lower limit, T, the
performance bound) beside their empirical counterparts, one row per system;
the four paper systems by default.  By default the few columns an author
carries (``netlqr_theory.bounds.DEFAULT_COLUMNS``), every number with the digits
its enclosure certifies (:mod:`netlqr_theory.report.tables`).
"""
from __future__ import annotations

import argparse
import sys

#: Largest ``--final-gap`` (steps of exact projected gradient descent per system).
MAX_FINAL_GAP_T = 1_000_000
#: ``--final-gap`` without a number: the paper's ``T`` (read from the library when the command runs).
PAPER_T = "the paper's T"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("specs", nargs="*", metavar="SPEC", help="system spec files (.json or .npz)")
    p.add_argument("--example", default=None, metavar="LIST",
                   help="comma-separated paper systems: line,cycle,tree,grid (default: all four when no SPEC)")
    p.add_argument("--size", type=int, default=None, metavar="N",
                   help="size of the --example systems: nodes of the line or cycle, depth of the tree, side of the "
                        "grid (default: the paper's)")
    p.add_argument("--sigma0", type=float, default=None, help="policy noise of the paper systems (default 0)")
    p.add_argument("--columns", default=None, metavar="LIST",
                   help="comma-separated columns to print (default: system, n, C(K*), L-bar, the step-size bound, "
                        "the kappa limit, T_min, the verdict); see --list-columns")
    p.add_argument("--all", action="store_true", help="print every column")
    p.add_argument("--list-columns", action="store_true", help="list the columns and exit")
    p.add_argument("--caption", default=None, help="the LaTeX caption")
    # the defaults are the library's (netlqr_theory.bounds.settings.PAPER_SETTINGS); --help imports no numpy
    p.add_argument("--r", default=None, metavar="R", help="control range r, a non-negative integer (default: the "
                                                         "smallest of the paper's list)")
    p.add_argument("--kappa", default=None, metavar="K", help="communication range kappa, a non-negative integer "
                                                             "(default: the smallest of the paper's list)")
    p.add_argument("--eta", default=None, metavar="ETA", help="step size compared (default: the paper's)")
    p.add_argument("--T", default=None, metavar="T", help="number of steps compared (default: the paper's)")
    p.add_argument("--epsilon", default=None, metavar="E",
                   help="target of condition:T condition (default 1e-3 C(K*))")
    p.add_argument("--ed-constants", default="auto", metavar="SOURCE",
                   help="source of the ED constants C, rho: auto (default: given, else table for a paper "
                        "family, else walks), table, walks, fitted or given")
    p.add_argument("--ed-C", default=None, metavar="C", help="the ED constant C (implies --ed-constants given)")
    p.add_argument("--ed-rho", default=None, metavar="RHO",
                   help="the ED rate rho in (0, 1) (implies --ed-constants given)")
    p.add_argument("--final-gap", type=int, default=None, metavar="T", nargs="?", const=PAPER_T,
                   help="also run T steps (default: the paper's T) of exact projected gradient descent with eta "
                        "at r = the largest distance and report the actual final gap")
    p.add_argument("--no-certify", action="store_true", help="skip certification")
    p.add_argument("--no-empirical", action="store_true", help="skip the empirical smoothness and descent step")
    p.add_argument("--format", choices=("latex", "markdown", "csv", "json"), default="markdown")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def run(args: argparse.Namespace) -> int:
    from netlqr_theory.bounds import TABLE_COLUMNS, bounds_table
    from netlqr_theory.errors import InputError
    from netlqr_theory.examples import KINDS, paper_system
    from netlqr_theory.progress import stderr_progress
    from netlqr_theory.report.tables import choose_columns, render_table

    from netlqr_theory.bounds.settings import BoundsSettings

    from .verify import FLAGS, as_flags

    if args.list_columns:
        for key, head, what in TABLE_COLUMNS:
            print(f"{key:<22} {head:<24} {what}")
        return 0
    if args.all and args.columns is not None:
        raise InputError("--columns and --all: give one", culprit="--columns")
    try:
        cols = choose_columns(args.columns.split(",") if args.columns is not None else None, all_columns=args.all)
    except InputError as exc:
        raise InputError(f"--columns: {exc}", culprit="--columns") from None
    given = {k: getattr(args, k) for k in ("kappa", "r", "eta", "T", "epsilon", "ed_C", "ed_rho")
             if getattr(args, k) is not None}
    try:
        settings = BoundsSettings(ed_constants=args.ed_constants, **given)
    except InputError as exc:                  # the library names parameters; the command line names flags
        raise InputError(as_flags(str(exc), exc.culprit), culprit=FLAGS.get(exc.culprit, exc.culprit)) from None
    if args.final_gap is PAPER_T:
        from netlqr_theory.examples import PAPER_PARAMETERS

        args.final_gap = PAPER_PARAMETERS["T"]
    if args.final_gap is not None and not 1 <= args.final_gap <= MAX_FINAL_GAP_T:
        raise InputError(f"--final-gap must be a number of steps from 1 to {MAX_FINAL_GAP_T}, got {args.final_gap}",
                         culprit="--final-gap")
    if args.size is not None and args.example is None and args.specs:
        raise InputError("--size applies to the paper systems (--example) only", culprit="--size")
    if args.sigma0 is not None and args.example is None and args.specs:
        raise InputError("--sigma0 applies to the paper systems (--example) only; a SPEC file states its own",
                         culprit="--sigma0")
    systems = []
    if args.specs:
        from netlqr_theory.spec import load_system

        systems += [load_system(s) for s in args.specs]
    if args.example is not None or not args.specs:
        kinds = [k.strip() for k in (",".join(KINDS) if args.example is None else args.example).split(",")
                 if k.strip()]
        if not kinds:
            raise InputError(f"--example {args.example!r} names no system: choose from {', '.join(KINDS)}",
                             culprit="--example")
        for k in kinds:
            if k not in KINDS:
                raise InputError(f"unknown example {k!r}: choose from {', '.join(KINDS)}", culprit="--example")
            systems.append(paper_system(k, sigma0=args.sigma0 or 0.0, **({} if args.size is None else
                                                                       {"n": args.size})))
    rows = bounds_table(systems, settings, final_gap_T=args.final_gap, certify=not args.no_certify,
                        empirical=not args.no_empirical, progress=None if args.quiet else stderr_progress)
    from netlqr_theory.provenance import current_command, file_sha256, provenance, system_sha256

    from ._common import with_provenance

    inputs = [{"system": s.name, "spec": spec, "sha256": file_sha256(spec) if spec else system_sha256(s)}
              for s, spec in zip(systems, list(args.specs or []) + [None] * len(systems))]
    prov = provenance(command=current_command())
    prov["spec_sha256"] = inputs[0]["sha256"] if len(inputs) == 1 else None
    prov["inputs"] = inputs
    text = render_table(rows, args.format, columns=cols if args.columns is not None else None, all_columns=args.all,
                        caption=args.caption)
    sys.stdout.write(with_provenance(text, args.format, prov).rstrip("\n") + "\n")
    return 0
