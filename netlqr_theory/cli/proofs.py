"""``netlqr proofs`` (also ``python -m proofs_check``): machine-check every statement of the paper and
print the verification sheet.

``netlqr proofs [--format markdown|json] [--budget N] [--select TEXT] [--output FILE]
[--spec FILE [--r R] [--kappa K] [--eta ETA]]``.  With ``--spec`` every entry that applies to the
system of FILE (its ``K0`` as the controller, the ranges ``r`` and ``kappa``, the step ``eta``) is run
on it alone, with the same verdicts and mutants; the entries that do not apply are listed with the
reason.
"""
from __future__ import annotations

import argparse
import sys
import time

from proofs_check.defaults import DEFAULT_BUDGET, MAX_BUDGET

from ._common import check_output_file, write_text

#: The description of the command (``python -m proofs_check --help`` shows it too).
DESCRIPTION = "Machine-check every statement of the paper and print the verification sheet."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--format", choices=("markdown", "json"), default="markdown", help="output format (markdown)")
    p.add_argument("--budget", type=int, default=DEFAULT_BUDGET,
                   help=f"generated examples per entry, derandomized (default {DEFAULT_BUDGET})")
    p.add_argument("--select", metavar="TEXT", help="only the entries whose label or reading contains TEXT")
    p.add_argument("--output", metavar="FILE", help="write the report to FILE instead of stdout")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--spec", metavar="FILE", help="run every entry that applies on the system of this spec file "
                   "(.json or .npz), with its K0, instead of the paper's instances")
    # the defaults are the library's (netlqr_theory.bounds.settings.PAPER_SETTINGS); --help imports no numpy
    p.add_argument("--r", type=int, default=None,
                   help="with --spec: control range r (default: the paper's, the smallest of its list)")
    p.add_argument("--kappa", type=int, default=None,
                   help="with --spec: communication range kappa (default: the paper's, the smallest of its list)")
    p.add_argument("--eta", type=float, default=None, help="with --spec: step size eta (default: the paper's)")


def command_line(args: argparse.Namespace, prog: str) -> str:
    """The command that reproduces the sheet (recorded in it)."""
    parts = [prog]
    if args.format != "markdown":
        parts += ["--format", args.format]
    if args.budget != DEFAULT_BUDGET:
        parts += ["--budget", str(args.budget)]
    if args.select:
        parts += ["--select", repr(args.select)]
    if args.output:
        parts += ["--output", args.output]
    for opt in ("spec", "r", "kappa", "eta"):
        v = getattr(args, opt, None)
        if v is not None:
            parts += [f"--{opt}", str(v)]
    return " ".join(parts)


def user_case(args: argparse.Namespace):
    """The user's system as a case (``--spec``), with the ranges and step checked (defaults: the paper's)."""
    import math

    from netlqr_theory.bounds.settings import PAPER_SETTINGS
    from netlqr_theory.errors import InputError
    from netlqr_theory.spec import load_system
    from proofs_check.instances import Case

    r = PAPER_SETTINGS["r"] if args.r is None else args.r
    kappa = PAPER_SETTINGS["kappa"] if args.kappa is None else args.kappa
    eta = PAPER_SETTINGS["eta"] if args.eta is None else args.eta
    if not 0 <= r <= 10_000:
        raise InputError(f"--r must be an integer from 0 to 10000, got {r}", culprit="--r")
    if not 0 <= kappa <= 10_000:
        raise InputError(f"--kappa must be an integer from 0 to 10000, got {kappa}", culprit="--kappa")
    if not (math.isfinite(eta) and eta > 0):
        raise InputError(f"--eta must be a positive finite number, got {eta}", culprit="--eta")
    system = load_system(args.spec)
    name = f"{args.spec} (n = {system.n}, K0 of the spec, r = {r}, kappa = {kappa}, eta = {eta:g})"
    return Case(system, system.K0, r=r, kappa=kappa, eta=eta, name=name)


def _check_options(args: argparse.Namespace) -> None:
    from netlqr_theory.errors import InputError

    if not 0 <= args.budget <= MAX_BUDGET:
        raise InputError(f"--budget must be an integer from 0 to {MAX_BUDGET}, got {args.budget}",
                         culprit="--budget")
    check_output_file(args.output, "--output")           # before the checks run, not after
    if getattr(args, "spec", None) is None and any(getattr(args, o, None) is not None for o in ("r", "kappa", "eta")):
        raise InputError("--r, --kappa and --eta apply to --spec only (the paper's instances carry their own)",
                         culprit="--spec")


def run(args: argparse.Namespace, prog: str = "netlqr proofs") -> int:
    """Run the registry and print (or write) the sheet; exit code 0."""
    from netlqr_theory.errors import InputError
    from proofs_check import report, runner

    _check_options(args)
    progress = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    t0, c0 = time.perf_counter(), time.process_time()
    skipped = None
    if args.spec is not None:
        results, skipped = runner.run_on_case(user_case(args), select=args.select, progress=progress)
        if args.select and not results and not skipped:
            raise InputError(f"no entry matches --select {args.select!r}", culprit="--select")
    else:
        results = runner.run(budget=args.budget, select=args.select, progress=progress)
        if args.select and not results:
            raise InputError(f"no entry matches --select {args.select!r}", culprit="--select")
    secs, cpu = time.perf_counter() - t0, time.process_time() - c0
    cmd = command_line(args, prog)
    if args.format == "json":
        import json

        text = json.dumps(report.to_json(results, command=cmd, budget=args.budget, seconds=secs,
                                         not_applicable=skipped, cpu_seconds=cpu), indent=1) + "\n"
    else:
        text = report.to_markdown(results, command=cmd, budget=args.budget, seconds=secs, not_applicable=skipped,
                                  cpu_seconds=cpu)
    if args.output is not None:
        write_text(args.output, text, "--output")
    else:
        sys.stdout.write(text)
    return 0
