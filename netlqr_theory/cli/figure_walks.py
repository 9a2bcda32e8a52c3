"""``netlqr figure walks [--rows R --cols C] [--t T] [--kappa K] [--tmax T2] [--out PREFIX]``."""
from __future__ import annotations

import argparse

from ._common import print_json

_LIMITS = "max(T, T2) <= 200, K <= 1000 and (max(T, T2) + 1)(K + 1) <= 10000"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rows", type=int, default=21, help="grid rows (default 21; rows x cols at most 10000)")
    p.add_argument("--cols", type=int, default=21, help="grid columns (default 21)")
    p.add_argument("--t", type=int, default=20, metavar="T",
                   help=f"walk length of the left panel, T >= 0 (default 20; {_LIMITS})")
    p.add_argument("--kappa", type=int, default=20, metavar="K",
                   help="distance of the right panel, K >= 0 (default 20)")
    p.add_argument("--tmax", type=int, default=40, metavar="T2",
                   help="largest t of the right panel, T2 >= 0 (default 40)")
    p.add_argument("--r", type=int, default=1,
                   help="range of G(r), r >= 1 (default 1); a range beyond the grid's diameter acts as it")
    p.add_argument("--source", type=int, default=None, help="the fixed source node (default: the centre)")
    p.add_argument("--out", default="docs/figures/walks_grid21", metavar="PREFIX",
                   help="writes PREFIX.png, PREFIX.pdf and PREFIX.csv (default docs/figures/walks_grid21); "
                        "the directory of PREFIX must exist (it is not created)")
    p.add_argument("--format", choices=("text", "json"), default="text")


def run(args: argparse.Namespace) -> int:

    from netlqr_theory.errors import InputError
    from netlqr_theory.graphs import max_family_nodes
    from netlqr_theory.walks import check_figure_prefix, check_range, figure_data, plot_figure

    for name, v in (("--rows", args.rows), ("--cols", args.cols)):
        if v < 1:
            raise InputError(f"{name} must be an integer >= 1, got {v}", culprit=name)
    if args.rows * args.cols > max_family_nodes():
        raise InputError(f"--rows {args.rows} --cols {args.cols} gives {args.rows * args.cols} nodes; at most "
                         f"{max_family_nodes()} are supported (the grid's distance matrix is dense n x n)",
                         culprit="--rows")
    for name, v in (("--t", args.t), ("--kappa", args.kappa), ("--tmax", args.tmax)):
        if v < 0:
            raise InputError(f"{name} must be an integer >= 0, got {v}", culprit=name)
    check_range(args.t, args.kappa, tname="--t", kname="--kappa")
    check_range(args.tmax, args.kappa, tname="--tmax", kname="--kappa")
    if args.r < 1:
        raise InputError(f"--r must be an integer >= 1 (the figure draws the analytic bound), got {args.r}",
                         culprit="--r")
    n = args.rows * args.cols
    if args.source is not None and not 0 <= args.source < n:
        raise InputError(f"--source = {args.source} is not a node of the {args.rows}x{args.cols} grid "
                         f"(nodes are 0..{n - 1})", culprit="--source")
    check_figure_prefix(args.out, "--out")
    data = figure_data(args.rows, args.cols, t_fixed=args.t, kappa_fixed=args.kappa, tmax=args.tmax,
                       r=args.r, source=args.source)
    paths = plot_figure(data, args.out, name="--out")
    if args.format == "json":
        print_json({"files": paths, "graph": data["graph"], "source": data["source"], "r": data["r"],
                    "notes": data["notes"]})
    else:
        print("\n".join(paths))
        for note in data["notes"]:
            print(f"note: {note}")
    return 0
