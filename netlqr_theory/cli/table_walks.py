"""``netlqr table walks [--family ...] [--n ...] [--r ...] [--tmax ...] [--format latex|markdown|csv|json]``."""
from __future__ import annotations

import argparse

from ._common import parse_int_list

_LIMITS = "tmax <= 200, kappamax <= 1000 and (tmax + 1)(kappamax + 1) <= 10000"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--family", default=None, metavar="LIST",
                   help="comma-separated families: line,cycle,tree,grid (default: all four)")
    p.add_argument("--n", default=None, metavar="LIST",
                   help="comma-separated numbers of nodes, at most 10000 each (default: the paper's sizes: "
                        "line 99, cycle 99, tree 127, grid 121 and 441)")
    p.add_argument("--graph", action="append", default=None, metavar="SPEC",
                   help="an explicit graph (line:N, cycle:N, tree:F:DEPTH, grid:RxC; at most 10000 nodes) or a "
                        "system spec file (.json/.npz: its graph; outside the paper's families the row 'library' "
                        "checks the constants the library proves for it); repeatable; replaces --family/--n")
    p.add_argument("--r", default="1", metavar="LIST",
                   help="comma-separated ranges r >= 1 (r >= 0 with --no-tightest; default 1); a range beyond "
                        "a graph's largest distance d acts as d (G(r) = G(d)), which the output says")
    p.add_argument("--tmax", type=int, default=20, help=f"largest walk length t (default 20; {_LIMITS})")
    p.add_argument("--kappamax", type=int, default=None,
                   help="largest distance kappa (default 20 r for the largest r given: a walk of length t in G(r) "
                        "reaches distance r t); distances beyond a graph's largest distance have no pairs")
    p.add_argument("--pairs", choices=("dist==kappa", "dist<=kappa"), default="dist==kappa",
                   help="reading of 'kappa-hop neighbours' for the verdict (the other is reported too)")
    p.add_argument("--no-tightest", action="store_true", help="skip the tightest constants")
    p.add_argument("--format", choices=("latex", "markdown", "csv", "json"), default="markdown")


def run(args: argparse.Namespace) -> int:
    from netlqr_theory.errors import InputError
    from netlqr_theory.walks import check_range, format_table, paper_graphs, table_rows

    tightest = not args.no_tightest
    rs = parse_int_list(args.r, "--r", 1 if tightest else 0)     # (r = 0: the analytic bound needs r >= 1)
    kappamax = args.kappamax if args.kappamax is not None else min(20 * max(rs), 1000)
    tmax, kappamax = check_range(args.tmax, kappamax, tname="--tmax", kname="--kappamax")
    if args.graph and (args.family is not None or args.n is not None):
        raise InputError("give --graph, or --family and --n, not both", culprit="--family")
    specs = None
    if args.graph:
        from .walks_count import graph_from_spec

        graphs = [graph_from_spec(s) for s in args.graph]
        specs = list(args.graph)
    else:
        fams = None
        if args.family is not None:
            fams = [f.strip() for f in args.family.split(",") if f.strip()]
            if not fams:
                raise InputError(f"--family must list at least one of line, cycle, tree, grid, got "
                                 f"{args.family!r}", culprit="--family")
        sizes = parse_int_list(args.n, "--n", 1) if args.n is not None else None
        try:
            graphs = paper_graphs(fams, sizes)
        except InputError as exc:
            name = {"family": "--family", "n": "--n"}.get(exc.culprit, exc.culprit)
            raise InputError(f"{name}: {exc.message}" if name and name.startswith("--") else exc.message,
                             culprit=name) from None
    rows = table_rows(graphs, r=rs, tmax=tmax, kappamax=kappamax, pairs=args.pairs, tightest=tightest)
    from netlqr_theory._output import graphs_provenance
    from netlqr_theory.provenance import current_command

    from ._common import with_provenance

    command = current_command()
    prov = graphs_provenance(graphs, specs, command=command)
    print(with_provenance(format_table(rows, args.format, command=command), args.format, prov))
    return 0

