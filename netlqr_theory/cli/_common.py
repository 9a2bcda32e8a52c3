"""Helpers shared by the sub-commands (argument conventions, output)."""
from __future__ import annotations

import argparse
import json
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

    if args.spec == "":
        raise InputError("SPEC is an empty file name", culprit="SPEC")
    if args.example == "":
        raise InputError("--example is empty: choose line, cycle, tree or grid", culprit="--example")
    if args.spec and args.example:
        raise InputError("give a SPEC file or --example, not both", culprit="--example")
    size = getattr(args, "size", None)
    if args.spec and size is not None:
        raise InputError("--size applies to --example only, not to a SPEC file", culprit="--size")
    if args.spec and getattr(args, "sigma0", None) is not None:
        raise InputError("--sigma0 applies to --example only; a SPEC file states its own sigma0",
                         culprit="--sigma0")
    if args.spec:
        from netlqr_theory.spec import load_system

        return load_system(args.spec, sparse=False)     # the commands use dense matrices
    kind = args.example or default
    if kind is None:
        raise InputError("give a SPEC file or --example KIND", culprit="SPEC")
    from netlqr_theory.examples import COMMAND_MIN_SIZE, check_size, paper_system

    if size is not None:
        check_size(kind, size, "--size", COMMAND_MIN_SIZE)
    return paper_system(kind, n=size, sigma0=args.sigma0 or 0.0)


def parse_int_list(text: str, name: str, minimum: int = 0) -> list[int]:
    """A non-empty comma-separated list of integers ``>= minimum`` written in ASCII digits."""
    from netlqr_theory.errors import InputError

    items = [v.strip() for v in text.split(",")]
    if not any(items):
        raise InputError(f"{name} must list at least one integer, got {text!r}", culprit=name)
    out = []
    for v in items:
        if not v:
            continue
        if not all("0" <= ch <= "9" for ch in v):
            raise InputError(f"{name} must be a comma-separated list of integers >= {minimum} in ASCII digits, "
                             f"got {v[:20]!r}", culprit=name)
        digits = v.lstrip("0") or "0"
        value = int(digits) if len(digits) <= 30 else 10 ** 30     # beyond any limit; int() refuses huge strings
        if value < minimum:
            raise InputError(f"{name} must list integers >= {minimum}, got {value}", culprit=name)
        out.append(value)
    return out


def jsonable(obj: Any) -> Any:
    """:func:`netlqr_theory.serialize.jsonable` (imported on use: ``netlqr --help`` loads no numpy)."""
    from netlqr_theory.serialize import jsonable as convert

    return convert(obj)


def print_json(obj: Any) -> None:
    json.dump(jsonable(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")


def check_output_file(path: str | None, name: str) -> None:
    """Refuse, before any work, an output file that cannot be written: empty, a directory, or in a
    directory that does not exist."""
    import os

    from netlqr_theory.errors import InputError

    if path is None:
        return
    if path == "":
        raise InputError(f"{name} is an empty file name", culprit=name)
    if os.path.isdir(path):
        raise InputError(f"{name} {path}: is a directory", culprit=name)
    parent = os.path.dirname(path) or "."
    if not os.path.isdir(parent):
        raise InputError(f"{name} {path}: the directory {parent} does not exist", culprit=name)


def write_text(path: str, text: str, name: str) -> None:
    """Write ``text`` to ``path``; a failure is an :class:`InputError` naming the option ``name``."""
    from netlqr_theory.errors import InputError

    try:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text if text.endswith("\n") else text + "\n")
    except OSError as exc:
        raise InputError(f"{name} {path}: cannot write: {exc.strerror or exc}", culprit=name) from None


def with_provenance(text: str, fmt: str, prov: dict) -> str:
    """The table with its provenance: a ``provenance`` key (JSON), else a first comment line
    (``# provenance: {...}`` in CSV, ``% provenance:`` in LaTeX, ``<!-- provenance: -->`` in markdown)."""
    import json

    if fmt == "json":
        data = json.loads(text)
        if isinstance(data, list):               # a list of rows: {"provenance": ..., "rows": [...]}
            return json.dumps({"provenance": prov, "rows": data}, indent=2)
        data["provenance"] = prov
        return json.dumps(data, indent=2)
    line = json.dumps(prov, sort_keys=True)
    head = {"csv": f"# provenance: {line}", "latex": f"% provenance: {line}"}.get(fmt, f"<!-- provenance: {line} -->")
    return head + "\n" + text
