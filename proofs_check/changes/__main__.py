"""``python -m proofs_check.changes BEFORE.json AFTER.json``: what changed between two verification sheets
(:func:`proofs_check.changes.changes_markdown`), under the one error policy of every entry point
(:func:`netlqr_theory.cli.run_main`)."""
from __future__ import annotations

import argparse
from typing import Sequence

from netlqr_theory.cli import Parser, run_main

from . import changes_markdown, read_sheet

PROG = "python -m proofs_check.changes"


def run(args: argparse.Namespace) -> int:
    print(changes_markdown(read_sheet(args.before), read_sheet(args.after)))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog=PROG, description="what changed between two verification sheets (JSON)")
    p.add_argument("before", metavar="BEFORE.json", help="the earlier sheet (python -m proofs_check --format json)")
    p.add_argument("after", metavar="AFTER.json", help="the later sheet")
    args = p.parse_args(argv)
    return run_main(lambda: run(args), limit_threads=False)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
