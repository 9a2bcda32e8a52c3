"""``netlqr walks count --graph SPEC --r R --t T --source I [--target J] [--format json|text]``."""
from __future__ import annotations

import argparse

from ._common import print_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--graph", required=True, metavar="SPEC",
                   help="line:N, cycle:N, tree:F:DEPTH, grid:RxC (numbers in ASCII digits, at most 10000 "
                        "nodes), or a system spec file (.json/.npz)")
    p.add_argument("--r", type=int, default=1,
                   help="range of the expanded graph G(r), r >= 0 (default 1); a range beyond the largest "
                        "distance acts as that distance")
    p.add_argument("--t", type=int, required=True,
                   help="walk length, 0 <= T <= 10000; longer counts on large or dense G(r) are refused when "
                        "their estimated work exceeds about half a minute")
    p.add_argument("--source", type=int, required=True, metavar="I", help="source node i")
    p.add_argument("--target", type=int, default=None, metavar="J", help="target node j (default: every node)")
    p.add_argument("--format", choices=("json", "text"), default="text")


def graph_from_spec(spec: str, name: str = "--graph"):
    """A family spec (``grid:11x11``) or the graph of a system spec file.

    Errors in a family spec are reported as errors of the argument ``name``.
    """
    import os

    from netlqr_theory.errors import InputError
    from netlqr_theory.graphs import parse_graph_spec

    if os.path.exists(spec):
        from netlqr_theory.spec import load_system

        return load_system(spec).graph
    try:
        return parse_graph_spec(spec)
    except InputError as exc:
        raise InputError(f"{name}: {exc.message}", culprit=name) from None


def _node(graph, value: int, name: str) -> int:
    from netlqr_theory.errors import InputError

    if not 0 <= value < graph.n:
        raise InputError(f"{name} = {value} is not a node of {graph.describe()} (nodes are 0..{graph.n - 1})",
                         culprit=name)
    return value


def run(args: argparse.Namespace) -> int:
    import sys

    from netlqr_theory.errors import InputError
    from netlqr_theory.walks import check_walk_length, walk_count, walk_counts_from

    if args.r < 0:
        raise InputError(f"--r must be an integer >= 0, got {args.r}", culprit="--r")
    if args.t < 0:
        raise InputError(f"--t must be an integer >= 0, got {args.t}", culprit="--t")
    graph = graph_from_spec(args.graph)
    source = _node(graph, args.source, "--source")
    target = None if args.target is None else _node(graph, args.target, "--target")
    check_walk_length(graph, args.r, args.t, name="--t")
    # exact counts can have more digits than Python converts to text by default (4300)
    old_limit = sys.get_int_max_str_digits() if hasattr(sys, "get_int_max_str_digits") else None
    if old_limit is not None:
        sys.set_int_max_str_digits(0)
    try:
        if target is not None:
            count = walk_count(graph, args.r, args.t, source, target)
            if args.format == "json":
                print_json({"count": count})
            else:
                print(count)
            return 0
        counts = walk_counts_from(graph, args.r, args.t, source)
        if args.format == "json":
            print_json({"source": source, "counts": counts})
        else:
            for j, c in enumerate(counts):
                print(j, c)
        return 0
    finally:
        if old_limit is not None:
            sys.set_int_max_str_digits(old_limit)
