"""``python -m proofs_check [--format markdown|json] [--budget N] [--select TEXT] [--output FILE]
[--spec FILE [--r R] [--kappa K] [--eta ETA]]``: the verification sheet.

The same command as ``netlqr proofs``: its arguments and its run are :mod:`netlqr_theory.cli.proofs`,
under the one error policy of every entry point (:func:`netlqr_theory.cli.run_main`: bad input is one
line ``error: ...`` on stderr and exit code 2).
"""
from __future__ import annotations

from typing import Sequence

from netlqr_theory.cli import Parser, proofs, run_main

PROG = "python -m proofs_check"


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog=PROG, description=proofs.DESCRIPTION)
    proofs.add_arguments(p)
    args = p.parse_args(argv)
    return run_main(lambda: proofs.run(args, prog=PROG))


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
