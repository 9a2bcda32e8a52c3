"""The ``netlqr`` command line: parse, call the library, print.

Each sub-command lives in its own module of this package and exposes
``add_arguments(parser)`` and ``run(args) -> int``; modules import the heavy
libraries only inside ``run`` so that ``netlqr --help`` answers quickly.

Exit codes: 0 success, 2 invalid input (one line ``error: ...`` on stderr
naming the culprit), 1 internal failure: the one error policy of every entry
point, :func:`run_main` (with :class:`Parser`, the argument parser whose errors
are one line too).  Every entry point uses them: ``netlqr`` (:func:`main`),
``python -m proofs_check``, ``python -m proofs_check.changes``,
``python -m netlqr_theory.decay`` and ``python -m netlqr_theory.cli.docs_bounds``.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from ._common import Parser, run_main

#: (command words, module, one-line help).  Two words make a nested command.
COMMANDS: list[tuple[tuple[str, ...], str, str]] = [
    (("verify",), "verify", "check the paper's conditions for a system and report every quantity"),
    (("walks", "count"), "walks_count", "exact walk counts |W^t_{i->j}(r)| in the expanded graph G(r)"),
    (("table", "walks"), "table_walks", "the walk-count bound table (tab:theoretical_bound) checked"),
    (("table", "bounds"), "table_bounds", "the theorem's constants for one or more systems"),
    (("figure", "walks"), "figure_walks", "true walk counts against the bound on the 21x21 grid"),
    (("figure", "gap"), "figure_gap", "relative performance gap against kappa and r (Algorithm 1)"),
    (("figure", "decay"), "figure_decay", "measured eps_i(kappa), its fit, the lemmas' rates and the localized "
                                          "gradient error against kappa"),
    (("controllers",), "controllers", "structured controllers in M^r and the bracket on their optimal cost"),
    (("sweep",), "sweep", "run a grid of Algorithm 1 runs, resumable, optionally on Dask"),
    (("proofs",), "proofs", "machine-check every statement of the paper"),
    (("reproduce",), "reproduce", "regenerate the paper's tables, figures and verdict sheet into a directory"),
]

GROUP_HELP = {
    "walks": "walk counts in expanded graphs",
    "table": "paper-ready tables",
    "figure": "paper figures (PNG, PDF and the CSV behind them)",
}


def _available() -> list[tuple[tuple[str, ...], str, str]]:
    out = []
    for words, mod, help_ in COMMANDS:
        try:
            importlib.import_module(f"{__name__}.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{mod}":
                continue
            raise
        out.append((words, mod, help_))
    return out


def build_parser() -> argparse.ArgumentParser:
    from netlqr_theory import __version__

    parser = Parser(prog="netlqr", description="Certified checks of the theory of distributed policy "
                     "gradient for networked LQR (Yan & Shen, arXiv:2403.03055).")
    parser.add_argument("--version", action="version", version=f"netlqr-theory {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    groups: dict[str, argparse._SubParsersAction] = {}
    for words, mod, help_ in _available():
        module = importlib.import_module(f"{__name__}.{mod}")
        if len(words) == 1:
            p = sub.add_parser(words[0], help=help_, description=help_)
        else:
            if words[0] not in groups:
                gp = sub.add_parser(words[0], help=GROUP_HELP.get(words[0], ""))
                groups[words[0]] = gp.add_subparsers(dest="subcommand", metavar="SUBCOMMAND",
                                                      parser_class=Parser)
            p = groups[words[0]].add_parser(words[1], help=help_, description=help_)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def groups_of(parser: argparse.ArgumentParser) -> dict[str, list[str]]:
    """``{command: [sub-commands]}`` of the commands that group sub-commands."""
    out: dict[str, list[str]] = {}
    for action in parser._subparsers._group_actions if parser._subparsers else []:
        for name, sp in action.choices.items():
            for a in sp._actions:
                if isinstance(a, argparse._SubParsersAction):
                    out[name] = list(a.choices)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "_run"):
        if args.command is None:
            parser.print_help()
            return 0
        names = sorted(groups_of(parser).get(args.command, []))
        sys.stderr.write(f"error: netlqr {args.command} needs a sub-command: {', '.join(names)} "
                         f"(see netlqr {args.command} --help)\n")
        return 2
    return run_main(lambda: args._run(args))


__all__ = ["main", "build_parser", "groups_of", "run_main", "Parser", "COMMANDS"]


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
