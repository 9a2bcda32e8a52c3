"""``netlqr figure walks [--rows R --cols C | --graph SPEC] [--t T] [--kappa K] [--tmax T2] [--out PREFIX] [--force]``.

``--graph`` takes a graph spec (``line:N``, ``cycle:N``, ``tree:F:DEPTH``, ``grid:RxC``) or a system
spec file (JSON/NPZ; its graph).  The files go to ``--out PREFIX`` (default ``netlqr_walks`` in the
working directory), each with its provenance; an existing file that git tracks (the committed
docs/figures/walks_grid21.*) is refused unless ``--force``.
"""
from __future__ import annotations

import argparse

from ._common import print_json, write_figure

_LIMITS = "max(T, T2) <= 200, K <= 1000 and (max(T, T2) + 1)(K + 1) <= 10000"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rows", type=int, default=None, help="grid rows (default 21; rows x cols at most 10000)")
    p.add_argument("--cols", type=int, default=None, help="grid columns (default 21)")
    p.add_argument("--graph", default=None, metavar="SPEC",
                   help="draw on this graph instead of the grid: line:N, cycle:N, tree:F:DEPTH, grid:RxC or a "
                        "system spec file (.json/.npz); the printed and analytic bounds where the graph is a "
                        "family of the table, the library's proved bound always")
    p.add_argument("--t", type=int, default=20, metavar="T",
                   help=f"walk length of the left panel, T >= 0 (default 20; {_LIMITS})")
    p.add_argument("--kappa", type=int, default=None, metavar="K",
                   help="distance of the right panel, K >= 0 (default 20, or the graph's largest distance when it "
                        "is smaller: no pair lies farther apart)")
    p.add_argument("--tmax", type=int, default=40, metavar="T2",
                   help="largest t of the right panel, T2 >= 0 (default 40)")
    p.add_argument("--r", type=int, default=1,
                   help="range of G(r), r >= 1 (default 1); a range beyond the grid's diameter acts as it")
    p.add_argument("--source", type=int, default=None, help="the fixed source node (default: the centre)")
    p.add_argument("--out", default="netlqr_walks", metavar="PREFIX",
                   help="writes PREFIX.png, PREFIX.pdf and PREFIX.csv with their provenance (default netlqr_walks "
                        "in the working directory); the directory of PREFIX must exist (it is not created)")
    p.add_argument("--force", action="store_true",
                   help="overwrite output files that git tracks (for example docs/figures/walks_grid21.*)")
    p.add_argument("--format", choices=("text", "json"), default="text")


def run(args: argparse.Namespace) -> int:

    from netlqr_theory.errors import InputError
    from netlqr_theory.graphs import max_family_nodes
    from netlqr_theory.walks import check_figure_prefix, check_range, figure_csv, figure_data, plot_figure

    from netlqr_theory._output import check_overwrite, graphs_provenance
    from netlqr_theory.provenance import current_command

    graph = None
    if args.graph is not None:
        if args.rows is not None or args.cols is not None:
            raise InputError("give --graph, or --rows and --cols, not both", culprit="--graph")
        from .walks_count import graph_from_spec

        graph = graph_from_spec(args.graph)
        if graph.n > max_family_nodes():
            raise InputError(f"--graph {args.graph}: {graph.n} nodes; at most {max_family_nodes()} are supported "
                             f"(the distance matrix is dense n x n)", culprit="--graph")
    args.rows = 21 if args.rows is None else args.rows
    args.cols = 21 if args.cols is None else args.cols
    for name, v in (("--rows", args.rows), ("--cols", args.cols)):
        if v < 1:
            raise InputError(f"{name} must be an integer >= 1, got {v}", culprit=name)
    if args.rows * args.cols > max_family_nodes():
        raise InputError(f"--rows {args.rows} --cols {args.cols} gives {args.rows * args.cols} nodes; at most "
                         f"{max_family_nodes()} are supported (the grid's distance matrix is dense n x n)",
                         culprit="--rows")
    from netlqr_theory.decay.common import max_distance

    far = max_distance(graph) if graph is not None else (args.rows - 1) + (args.cols - 1)
    notes = []
    if args.kappa is None:
        args.kappa = min(20, far)
        if far < 20:
            notes.append(f"--kappa defaults to {args.kappa}, the largest distance of the graph (20 would leave the "
                         "panels empty)")
    elif args.kappa > far:
        notes.append(f"--kappa {args.kappa} exceeds the largest distance of the graph ({far}): no pair is that far "
                     "apart, so the right panel is empty")
    for name, v in (("--t", args.t), ("--kappa", args.kappa), ("--tmax", args.tmax)):
        if v < 0:
            raise InputError(f"{name} must be an integer >= 0, got {v}", culprit=name)
    check_range(args.t, args.kappa, tname="--t", kname="--kappa")
    check_range(args.tmax, args.kappa, tname="--tmax", kname="--kappa")
    if args.r < 1:
        raise InputError(f"--r must be an integer >= 1 (the figure draws the analytic bound), got {args.r}",
                         culprit="--r")
    n = args.rows * args.cols if graph is None else graph.n
    what = f"the {args.rows}x{args.cols} grid" if graph is None else graph.describe()
    if args.source is not None and not 0 <= args.source < n:
        raise InputError(f"--source = {args.source} is not a node of {what} "
                         f"(nodes are 0..{n - 1})", culprit="--source")
    check_figure_prefix(args.out, "--out")
    check_overwrite([f"{args.out}.{ext}" for ext in ("png", "pdf", "csv")], force=args.force)
    data = figure_data(args.rows, args.cols, t_fixed=args.t, kappa_fixed=args.kappa, tmax=args.tmax,
                       r=args.r, source=args.source, graph=graph)
    if graph is None:
        from netlqr_theory.graphs import grid

        graph = grid(args.rows, args.cols)
    prov = graphs_provenance([graph], [args.graph], command=current_command())
    paths = write_figure(plot_figure(data), args.out, provenance=prov, csv=figure_csv(data), sidecar=True)
    if args.format == "json":
        print_json({"files": paths[:3], "provenance_file": paths[3], "graph": data["graph"],
                    "source": data["source"], "r": data["r"], "library": data["library"],
                    "notes": notes + list(data["notes"]), "kappa": args.kappa,
                    "provenance": prov})
    else:
        print("\n".join(paths))
        for note in notes + list(data["notes"]):
            print(f"note: {note}")
    return 0
