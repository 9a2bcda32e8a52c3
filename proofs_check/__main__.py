"""``python -m proofs_check [--format markdown|json] [--budget N] [--select TEXT] [--output FILE]
[--spec FILE [--r R] [--kappa K] [--eta ETA]]``.

With ``--spec`` every entry that applies to the system of FILE (its ``K0`` as the controller, the
ranges ``r`` and ``kappa``, the step ``eta``) is run on it alone, with the same verdicts and mutants;
the entries that do not apply are listed with the reason.
"""
from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

from ._defaults import DEFAULT_BUDGET, MAX_BUDGET


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--format", choices=("markdown", "json"), default="markdown", help="output format (markdown)")
    p.add_argument("--budget", type=int, default=DEFAULT_BUDGET,
                   help=f"generated examples per entry, derandomized (default {DEFAULT_BUDGET})")
    p.add_argument("--select", metavar="TEXT", help="only the entries whose label or reading contains TEXT")
    p.add_argument("--output", metavar="FILE", help="write the report to FILE instead of stdout")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--spec", metavar="FILE", help="run every entry that applies on the system of this spec file "
                   "(.json or .npz), with its K0, instead of the paper's instances")
    p.add_argument("--r", type=int, default=None, help="with --spec: control range r (default 2, the paper's)")
    p.add_argument("--kappa", type=int, default=None,
                   help="with --spec: communication range kappa (default 2, the paper's)")
    p.add_argument("--eta", type=float, default=None, help="with --spec: step size eta (default 0.001, the paper's)")


def command_line(args: argparse.Namespace, prog: str) -> str:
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


def _user_case(args: argparse.Namespace):
    """The user's system as a case (``--spec``), with the ranges and step checked."""
    import math

    from netlqr_theory.errors import InputError
    from netlqr_theory.spec import load_system

    from .instances import Case

    r = 2 if args.r is None else args.r
    kappa = 2 if args.kappa is None else args.kappa
    eta = 0.001 if args.eta is None else args.eta
    if not 0 <= r <= 10_000:
        raise InputError(f"--r must be an integer from 0 to 10000, got {r}", culprit="--r")
    if not 0 <= kappa <= 10_000:
        raise InputError(f"--kappa must be an integer from 0 to 10000, got {kappa}", culprit="--kappa")
    if not (math.isfinite(eta) and eta > 0):
        raise InputError(f"--eta must be a positive finite number, got {eta}", culprit="--eta")
    system = load_system(args.spec)
    name = f"{args.spec} (n = {system.n}, K0 of the spec, r = {r}, kappa = {kappa}, eta = {eta:g})"
    return Case(system, system.K0, r=r, kappa=kappa, eta=eta, name=name)


def run(args: argparse.Namespace, prog: str = "python -m proofs_check") -> int:
    """Run the registry and print (or write) the report; exit code 0."""
    from netlqr_theory import _threads
    from netlqr_theory.errors import InputError

    from . import report, runner

    _threads.apply_default()
    if not 0 <= args.budget <= MAX_BUDGET:
        raise InputError(f"--budget must be an integer from 0 to {MAX_BUDGET}, got {args.budget}",
                         culprit="--budget")
    from netlqr_theory.cli._common import check_output_file, write_text

    check_output_file(args.output, "--output")           # before the checks run, not after
    spec = getattr(args, "spec", None)
    if spec is None and any(getattr(args, o, None) is not None for o in ("r", "kappa", "eta")):
        raise InputError("--r, --kappa and --eta apply to --spec only (the paper's instances carry their own)",
                         culprit="--spec")
    progress = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    t0, c0 = time.perf_counter(), time.process_time()
    skipped = None
    if spec is not None:
        case = _user_case(args)
        results, skipped = runner.run_on_case(case, select=args.select, progress=progress)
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


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m proofs_check", description="Machine-check every statement of "
                                "the paper and print the verification sheet.")
    add_arguments(p)
    args = p.parse_args(argv)
    from netlqr_theory.errors import InputError

    try:
        return run(args)
    except InputError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
