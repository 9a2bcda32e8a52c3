"""``python -m netlqr_theory.decay --docs DIR [--kinds line,cycle,tree,grid]``: regenerate ``docs/decay/<family>.md``.

The pages come from :func:`netlqr_theory.report.decay_docs.write_docs`; this module is the command line
around it (also ``python -m netlqr_theory.cli.docs_decay``), under the one error policy of every entry
point (:func:`netlqr_theory.cli.run_main`): bad input (an unknown family, a directory that cannot be
written) prints one line ``error: ...`` on stderr and exits with 2.
"""
from __future__ import annotations

import argparse
import sys
from typing import Sequence

from ._common import Parser, run_main

PROG = "python -m netlqr_theory.decay"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--docs", metavar="DIR", required=True, help="directory written (for example docs/decay)")
    p.add_argument("--kinds", default="line,cycle,tree,grid",
                   help="comma-separated paper families (default line,cycle,tree,grid)")


def run(args: argparse.Namespace) -> int:
    from netlqr_theory.errors import InputError
    from netlqr_theory.report.decay_docs import write_docs

    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    try:
        paths = write_docs(args.docs, kinds, progress=lambda m: sys.stderr.write(m + "\n"))
    except OSError as exc:
        raise InputError(f"--docs {args.docs!r}: {exc.strerror or exc}", culprit="--docs") from None
    for path in paths:
        print(path)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog=PROG, description="regenerate docs/decay/<family>.md")
    add_arguments(p)
    args = p.parse_args(argv)
    return run_main(lambda: run(args))


if __name__ == "__main__":
    raise SystemExit(main())
