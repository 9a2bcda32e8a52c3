"""``python -m netlqr_theory.cli.docs_bounds --docs docs/bounds.md``: regenerate the page of the theorem's
constants on the four paper systems.

The page comes from :func:`netlqr_theory.report.tables.write_docs`; this module is the command line
around it.  Bad input prints one line ``error: ...`` on stderr and exits with 2.
"""
from __future__ import annotations

import argparse
import sys
from typing import Sequence

PROG = "python -m netlqr_theory.cli.docs_bounds"


def main(argv: Sequence[str] | None = None) -> int:
    from netlqr_theory.errors import InputError
    from netlqr_theory.progress import stderr_progress
    from netlqr_theory.report.tables import write_docs

    ap = argparse.ArgumentParser(prog=PROG, description="regenerate docs/bounds.md")
    ap.add_argument("--docs", required=True, metavar="PATH", help="write the bounds page (docs/bounds.md)")
    ap.add_argument("--sigma0", type=float, default=0.3, help="policy noise of the second table (default 0.3)")
    ap.add_argument("--final-gap", type=int, default=4000, metavar="T",
                    help="steps of exact projected gradient descent for the actual gap (default 4000)")
    args = ap.parse_args(argv)
    try:
        write_docs(args.docs, sigma0=args.sigma0, final_gap_T=args.final_gap, progress=stderr_progress)
    except InputError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except OSError as exc:
        sys.stderr.write(f"error: --docs {args.docs!r}: {exc.strerror or exc}\n")
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
