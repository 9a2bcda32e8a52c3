"""``python -m proofs_check [--format markdown|json] [--budget N] [--select TEXT] [--output FILE]``."""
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
    return " ".join(parts)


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
    progress = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    t0 = time.perf_counter()
    results = runner.run(budget=args.budget, select=args.select, progress=progress)
    if args.select and not results:
        raise InputError(f"no entry matches --select {args.select!r}", culprit="--select")
    secs = time.perf_counter() - t0
    cmd = command_line(args, prog)
    if args.format == "json":
        import json

        text = json.dumps(report.to_json(results, command=cmd, budget=args.budget, seconds=secs), indent=1) + "\n"
    else:
        text = report.to_markdown(results, command=cmd, budget=args.budget, seconds=secs)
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
