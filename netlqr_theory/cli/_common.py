"""Helpers shared by the sub-commands (argument conventions, output) and the one error policy of every
command line (:func:`run_main`, :class:`Parser`)."""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any, Callable, Sequence


class Parser(argparse.ArgumentParser):
    """An ``argparse`` parser whose argument errors are one line ``error: ...`` on stderr, exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {message}\n")
        raise SystemExit(2)


def run_main(fn: Callable[[], int | None], *, limit_threads: bool = True) -> int:
    """Run a command's body under the one error policy of every command line; return its exit code.

    ``fn()`` returns the exit code (``None`` is 0).  With ``limit_threads`` the BLAS pools are
    limited first (``NETLQR_NUM_THREADS``, default 1).  What may go wrong becomes one line on stderr
    and an exit code, never a traceback:

    * invalid input or a violated assumption (:class:`~netlqr_theory.errors.InputError`,
      :class:`~netlqr_theory.errors.AssumptionError`): ``error: MESSAGE``, exit code 2;
    * any other library failure (:class:`~netlqr_theory.errors.NetlqrError`):
      ``error: internal failure: MESSAGE``, exit code 1;
    * an operating-system error (a full disk, an unwritable output): ``error: STRERROR: FILE``, 1;
    * Ctrl-C: ``error: interrupted``, 130; a closed pipe on standard output (``| head``): 0.

    Every entry point calls it: ``netlqr`` (:func:`netlqr_theory.cli.main`) and the ``__main__``
    modules, as ``raise SystemExit(run_main(lambda: run(args)))``.
    """
    from netlqr_theory import _threads
    from netlqr_theory.errors import AssumptionError, InputError, NetlqrError

    if limit_threads:
        _threads.apply_default()
    try:
        return int(fn() or 0)
    except (InputError, AssumptionError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except NetlqrError as exc:
        sys.stderr.write(f"error: internal failure: {exc}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return 0
    except OSError as exc:
        sys.stderr.write(f"error: {exc.strerror or exc}{f': {exc.filename}' if exc.filename else ''}\n")
        return 1


def _silence_stdout() -> None:
    """After a closed pipe, point stdout at /dev/null so that the interpreter's final flush is quiet."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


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


def write_figure(fig: Any, prefix: str, *, formats: Sequence[str] = ("png", "pdf"), provenance: dict | None = None,
                 name: str = "--out", csv: str | None = None, sidecar: bool = False) -> list[str]:
    """Write a figure the library drew: ``PREFIX.png`` and ``PREFIX.pdf`` (those in ``formats``) with
    ``provenance`` as JSON in the PNG's ``provenance`` text chunk and the PDF's ``Subject``, then
    ``PREFIX.csv`` (the text ``csv``, when given) and, with ``sidecar``, ``PREFIX.provenance.json``
    (the provenance and the SHA-256 of each file written before it).  Returns the paths written.

    A file that cannot be written is an :class:`~netlqr_theory.errors.InputError` naming ``name``.
    """
    import os

    from netlqr_theory.errors import InputError
    from netlqr_theory.provenance import file_sha256

    text = None if provenance is None else json.dumps(provenance, sort_keys=True)
    paths = []
    try:
        for ext in ("png", "pdf"):
            if ext in formats:
                meta = None if text is None else ({"provenance": text} if ext == "png" else {"Subject": text})
                # the format is explicit: matplotlib would read a prefix ending in ".pdf" as a name
                fig.savefig(f"{prefix}.{ext}", dpi=150, format=ext, metadata=meta)
                paths.append(f"{prefix}.{ext}")
    except OSError as exc:
        raise InputError(f"{name}: cannot write {exc.filename or prefix}: {exc.strerror or exc}",
                         culprit=name) from None
    if csv is not None:
        write_text(f"{prefix}.csv", csv, name)
        paths.append(f"{prefix}.csv")
    if sidecar and provenance is not None:
        side = f"{prefix}.provenance.json"
        write_text(side, json.dumps({"provenance": provenance, "files": {os.path.basename(p): file_sha256(p)
                                                                         for p in paths}}, indent=2, sort_keys=True),
                   name)
        paths.append(side)
    return paths
