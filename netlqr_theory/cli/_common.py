"""Helpers shared by the sub-commands (argument conventions, output)."""
from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any


def add_system_arguments(p: argparse.ArgumentParser) -> None:
    """``[SPEC] [--example KIND]``: a spec file or a built-in example."""
    p.add_argument("spec", nargs="?", metavar="SPEC", help="system spec file (.json or .npz)")
    p.add_argument("--example", metavar="KIND", help="built-in paper system: line, cycle, tree or grid")
    p.add_argument("--sigma0", type=float, default=None, help="policy noise for --example (default 0)")
    p.add_argument("--size", type=int, default=None, metavar="N",
                   help="size of --example: nodes of the line or cycle, depth of the tree, side of the grid "
                        "(default: the paper's 99, 99, 6, 11)")


def load_system_from_args(args: argparse.Namespace, default: str | None = "grid"):
    """The system named by ``SPEC`` or ``--example`` (the paper's grid system if neither)."""
    from netlqr_theory.errors import InputError

    if args.spec and args.example:
        raise InputError("give a SPEC file or --example, not both", culprit="--example")
    size = getattr(args, "size", None)
    if args.spec and size is not None:
        raise InputError("--size applies to --example only, not to a SPEC file", culprit="--size")
    if args.spec:
        from netlqr_theory.spec import load_system

        return load_system(args.spec)
    kind = args.example or default
    if kind is None:
        raise InputError("give a SPEC file or --example KIND", culprit="SPEC")
    from netlqr_theory.examples import COMMAND_MIN_SIZE, check_size, paper_system

    if size is not None:
        check_size(kind, size, "--size", COMMAND_MIN_SIZE)
    return paper_system(kind, n=size, sigma0=args.sigma0 or 0.0)


def parse_int_list(text: str, name: str) -> list[int]:
    from netlqr_theory.errors import InputError

    try:
        out = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{name} must be a comma-separated list of integers, got {text!r}", culprit=name) from None
    if not out or any(v < 0 for v in out):
        raise InputError(f"{name} must list non-negative integers, got {text!r}", culprit=name)
    return out


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats to plain JSON (inf, nan -> strings)."""
    try:
        import numpy as np
    except ImportError:  # pragma: no cover
        np = None
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if np is not None:
        if isinstance(obj, np.ndarray):
            return jsonable(obj.tolist())
        if isinstance(obj, np.bool_):
            return bool(obj)
        if isinstance(obj, np.integer):
            return int(obj)
        if isinstance(obj, np.floating):
            obj = float(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return "inf" if obj > 0 else ("-inf" if obj < 0 else "nan")
    return obj


def print_json(obj: Any) -> None:
    json.dump(jsonable(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")
