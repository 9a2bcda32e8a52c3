"""``netlqr proofs``: machine-check every statement of the paper (the same as ``python -m proofs_check``).

``netlqr proofs --spec FILE [--r R] [--kappa K] [--eta ETA]`` runs every entry that applies on the
system of FILE (its K0 as the controller) and lists the entries that do not apply with the reason.
"""
from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    from proofs_check.__main__ import add_arguments as add

    add(p)


def run(args: argparse.Namespace) -> int:
    from proofs_check.__main__ import run as run_proofs

    return run_proofs(args, prog="netlqr proofs")
