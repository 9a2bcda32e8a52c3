"""``netlqr figure gap [--sweep kappa|r] [--graphs ...] [--T ...] [--eta ...] [--out PREFIX] [--force] [--format json|csv|text]``.

``--graphs`` takes the paper's graphs, ``example:KIND[:N]`` strings and spec files (JSON or NPZ).
The files go to ``--out PREFIX`` (default ``netlqr_gap`` in the working directory); an existing
file that git tracks (the committed docs/figures/gap_figure.*) is refused unless ``--force``.
"""
from __future__ import annotations

import argparse

from ._common import parse_int_list, print_json, write_figure, write_text


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sweep", choices=("kappa", "r", "both"), default="both", help="which panel (default both)")
    p.add_argument("--graphs", default="line,cycle,tree,grid",
                   help="comma-separated: paper graphs (line, cycle, tree, grid), example:KIND[:N] or spec files "
                        "(JSON/NPZ, a connected graph each); default line,cycle,tree,grid")
    # the defaults are the library's (netlqr_theory.examples.PAPER_PARAMETERS); --help imports no numpy
    p.add_argument("--T", type=int, default=None, help="steps (default: the paper's)")
    p.add_argument("--eta", type=float, default=None, help="step size (default: the paper's)")
    p.add_argument("--values", default=None, help="comma-separated kappa and r values (default: the paper's lists)")
    p.add_argument("--estimator", choices=("localized", "surrogate"), default="localized",
                   help="estimator of the kappa sweep (default localized)")
    p.add_argument("--noise-rho", type=float, default=None, help="rho of the surrogate's noise law")
    p.add_argument("--size", action="append", default=[], metavar="GRAPH=N",
                   help="size override, e.g. line=20 (repeatable)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: the number of cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster")
    p.add_argument("--database", metavar="DB", help="keep the runs in DB (resumable)")
    p.add_argument("--out", default="netlqr_gap", metavar="PREFIX",
                   help="writes PREFIX.png, PREFIX.pdf, PREFIX.csv, PREFIX_fits.csv, each with its provenance "
                        "(default netlqr_gap in the working directory)")
    p.add_argument("--force", action="store_true",
                   help="overwrite output files that git tracks (for example docs/figures/gap_figure.*)")
    p.add_argument("--no-plot", action="store_true", help="compute and print only")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--format", choices=("text", "json", "csv"), default="text")


def _graphs_and_sizes(args: argparse.Namespace) -> tuple[list[str], dict]:
    """``--graphs`` as a list and ``--size GRAPH=N`` as a dict, each checked."""
    from netlqr_theory.errors import InputError
    from netlqr_theory.examples import COMMAND_MIN_SIZE, KINDS, check_size
    from netlqr_theory.gap_figure import GRAPHS

    graphs = [g.strip() for g in args.graphs.split(",") if g.strip()]
    if not graphs:
        raise InputError(f"--graphs {args.graphs!r} names no graph: choose from {', '.join(KINDS)}, "
                         f"example:KIND[:N] or spec files", culprit="--graphs")
    sizes = {}
    for item in args.size:
        g, _, n = item.partition("=")
        g, n = g.strip(), n.strip()
        if not (n.isascii() and n.isdigit()):
            raise InputError(f"--size must look like GRAPH=N (N a positive integer), got {item!r}",
                             culprit="--size") from None
        if g not in graphs:
            raise InputError(f"--size {item!r}: {g or '(empty)'} is not among --graphs {','.join(graphs)}",
                             culprit="--size")
        if g not in GRAPHS:
            raise InputError(f"--size {item!r}: sizes apply to the paper's graphs ({', '.join(GRAPHS)}), not to "
                             f"{g}", culprit="--size")
        check_size(g, int(n), f"--size {g}", COMMAND_MIN_SIZE)
        sizes[g] = int(n)
    return graphs, sizes


def _check_options(args: argparse.Namespace) -> None:
    """``--noise-rho``, ``--out`` (before the runs, not after them) and ``--jobs``."""
    from netlqr_theory.errors import InputError
    from netlqr_theory.gap_figure import SUFFIXES

    if args.noise_rho is not None:
        if args.estimator != "surrogate":
            raise InputError("--noise-rho applies to --estimator surrogate only", culprit="--noise-rho")
        if not 0 <= args.noise_rho < 1:
            raise InputError(f"--noise-rho must be in [0, 1), got {args.noise_rho}", culprit="--noise-rho")
    if not args.no_plot:
        from netlqr_theory._output import check_figure_prefix, check_overwrite

        check_figure_prefix(args.out, "--out")
        check_overwrite([f"{args.out}{s}" for s in SUFFIXES], force=args.force)
    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {args.jobs}", culprit="--jobs")


def _print_text(out: dict, wall: float) -> None:
    print(f"{'graph':<6} {'sweep':<5} {'kappa':>5} {'r':>4} {'rel_gap':>11} {'final_cost':>11} status")
    for r in out["rows"]:
        gap = "-" if r["rel_gap"] is None else f"{r['rel_gap']:.4e}"
        mark = "" if r["truncated"] else "  (>= diameter)"
        print(f"{r['graph']:<6} {r['sweep']:<5} {r['kappa']:>5} {r['r']:>4} {gap:>11} "
              f"{r['final_cost']:>11.5g} {r['status']}{mark}")
    for f in out["fits"]:
        rate = "-" if f["rate"] is None else f"{f['rate']:.4f}"
        rho = "-" if f["theory_rho"] is None else f"{f['theory_rho']:.4f}"
        sk = "-" if f["sed_rate_K_star"] is None else f"{f['sed_rate_K_star']:.4f}"
        print(f"fit {f['graph']:<6} {f['sweep']:<5} rate {rate} per unit of {f['exponent']} "
              f"({f['points']} points); table rho {rho}; SED rate of K* {sk}")
    for p in out["files"]:
        print(p)
    print(f"wall time {wall:.1f} s")


def write_gap_figure(out: dict, prefix: str) -> list[str]:
    """Write what :func:`netlqr_theory.gap_figure.make_figure` returned: ``PREFIX.png``, ``PREFIX.pdf``,
    ``PREFIX.csv`` and ``PREFIX_fits.csv``, each with the figure's provenance; returns the paths."""
    from netlqr_theory.gap_figure import FIT_FIELDS, csv_text

    prov = out["provenance"]
    files = write_figure(out["figure"], prefix, provenance=prov) if out["figure"] is not None else []
    for suffix, rows, fields in ((".csv", out["rows"], None), ("_fits.csv", out["fits"], FIT_FIELDS)):
        text = csv_text(rows, provenance=prov) if fields is None else csv_text(rows, fields, provenance=prov)
        write_text(prefix + suffix, text, "--out")
        files.append(prefix + suffix)
    return files


def run(args: argparse.Namespace) -> int:
    import os
    import sys
    import time

    from netlqr_theory.gap_figure import ROW_FIELDS, make_figure
    from netlqr_theory.provenance import current_command

    graphs, sizes = _graphs_and_sizes(args)
    _check_options(args)
    sweeps = ["kappa", "r"] if args.sweep == "both" else [args.sweep]
    options = {} if args.noise_rho is None else {"noise_rho": args.noise_rho}
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    command = current_command()
    given = {"T": args.T, "eta": args.eta,
             "values": None if args.values is None else parse_int_list(args.values, "--values")}
    t0 = time.perf_counter()
    out = make_figure(command=command, plot_figure=not args.no_plot, graphs=graphs,
                      sweeps=sweeps, **{k: v for k, v in given.items() if v is not None},
                      estimator=args.estimator, sizes=sizes or None, options=options, jobs=jobs,
                      database=args.database, scheduler=args.scheduler, progress=not args.no_progress)
    out["files"] = [] if args.no_plot else write_gap_figure(out, args.out)
    wall = time.perf_counter() - t0
    if args.format == "json":
        print_json({"rows": out["rows"], "fits": out["fits"], "files": out["files"], "wall_time": wall,
                    "command": command, "provenance": out["provenance"]})
    elif args.format == "csv":
        import csv

        w = csv.DictWriter(sys.stdout, fieldnames=list(ROW_FIELDS), lineterminator="\n", extrasaction="ignore")
        w.writeheader()
        for r in out["rows"]:
            w.writerow(r)
    else:
        _print_text(out, wall)
    return 0
