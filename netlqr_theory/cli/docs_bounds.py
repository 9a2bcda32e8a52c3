"""``python -m netlqr_theory.cli.docs_bounds --docs docs/bounds.md``: regenerate the page of the theorem's
constants on the four paper systems.

The page comes from :func:`netlqr_theory.report.tables.write_docs`; this module is the command line
around it, under the one error policy of every entry point (:func:`netlqr_theory.cli.run_main`): bad
input prints one line ``error: ...`` on stderr and exits with 2.
"""
from __future__ import annotations

import argparse
from typing import Sequence

from ._common import Parser, run_main

PROG = "python -m netlqr_theory.cli.docs_bounds"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--docs", required=True, metavar="PATH", help="write the bounds page (docs/bounds.md)")
    p.add_argument("--sigma0", type=float, default=0.3, help="policy noise of the second table (default 0.3)")
    p.add_argument("--final-gap", type=int, default=None, metavar="T",
                   help="steps of exact projected gradient descent for the actual gap (default: the paper's T)")


def run(args: argparse.Namespace) -> int:
    from netlqr_theory.errors import InputError
    from netlqr_theory.progress import stderr_progress
    from netlqr_theory.report.tables import write_docs

    from ._common import check_output_file

    check_output_file(args.docs, "--docs")          # before the tables are computed, not after
    try:
        write_docs(args.docs, sigma0=args.sigma0, final_gap_T=args.final_gap, progress=stderr_progress)
    except OSError as exc:
        raise InputError(f"--docs {args.docs!r}: {exc.strerror or exc}", culprit="--docs") from None
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog=PROG, description="regenerate docs/bounds.md")
    add_arguments(p)
    args = p.parse_args(argv)
    return run_main(lambda: run(args))


if __name__ == "__main__":
    raise SystemExit(main())
