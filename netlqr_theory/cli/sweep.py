"""``netlqr sweep CONFIG [--database DB] [--jobs N] [--scheduler ADDRESS]`` and ``netlqr sweep --export csv|json``."""
from __future__ import annotations

import argparse

from ._common import check_output_file, print_json, write_text


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", metavar="CONFIG", help="sweep configuration (JSON)")
    p.add_argument("--database", metavar="DB", help="SQLite results file (default: the config's 'database' "
                   "key, else CONFIG with the suffix .sqlite)")
    p.add_argument("--jobs", type=int, default=None, help="local worker processes (default: the number of cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask distributed cluster (tcp://host:port)")
    p.add_argument("--export", choices=("csv", "json"), help="print the recorded runs instead of running")
    p.add_argument("--output", metavar="FILE", help="write the export (or the summary) to FILE")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--format", choices=("text", "json"), default="text", help="summary format after a run")


def _database(args: argparse.Namespace, config: dict | None) -> str:
    from pathlib import Path

    from netlqr_theory.errors import InputError

    if args.database:
        return args.database
    if config is not None and config.get("database"):
        db = Path(config["database"])
        return str(db if db.is_absolute() else Path(args.config).parent / db)
    if args.config:
        return str(Path(args.config).with_suffix(".sqlite"))
    raise InputError("give --database DB (or a CONFIG naming its database)", culprit="--database")


def _emit(text: str, output: str | None) -> None:
    if output is not None:
        write_text(output, text, "--output")
    else:
        print(text.rstrip("\n"))


def run(args: argparse.Namespace) -> int:
    import os

    from netlqr_theory import sweep
    from netlqr_theory.errors import InputError

    check_output_file(args.output, "--output")
    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {args.jobs}", culprit="--jobs")
    if args.config == "":
        raise InputError("CONFIG is an empty file name", culprit="CONFIG")
    config = sweep.load_config(args.config) if args.config else None
    db = _database(args, config)
    if args.export:
        _emit(sweep.export(db, args.export), args.output)
        return 0
    if config is None:
        raise InputError("give a sweep CONFIG file (or --export to read a database)", culprit="CONFIG")
    configs = sweep.expand(config, base=os.path.dirname(os.path.abspath(args.config)))
    jobs = args.jobs if args.jobs is not None else max(1, min(os.cpu_count() or 1, len(configs)))
    res = sweep.run_sweep(configs, database=db, jobs=jobs, scheduler=args.scheduler, progress=not args.no_progress)
    summary = {"database": res.database, "total": res.total, "ran": res.ran, "resumed": res.skipped,
               "wall_time": round(res.wall_time, 3), "provenance": sweep.export_provenance(res.rows),
               "runs": [{k: r[k] for k in ("graph", "estimator", "kappa", "r", "eta", "T", "seed", "status",
                                           "rel_gap", "final_cost")} for r in res.rows]}
    if args.format == "json":
        if args.output is not None:
            from ._common import jsonable
            import json

            _emit(json.dumps(jsonable(summary), indent=2), args.output)
        else:
            print_json(summary)
        return 0
    lines = [f"{res.total} runs in {res.database}: {res.ran} ran now, {res.skipped} already recorded "
             f"({res.wall_time:.1f} s)"]
    lines.append(f"{'graph':<12} {'estimator':<11} {'kappa':>6} {'r':>6} {'eta':>8} {'T':>6} {'seed':>4} "
                 f"{'status':<12} {'rel_gap':>11}")
    for r in res.rows:
        gap = "-" if r["rel_gap"] is None else f"{r['rel_gap']:.4e}"
        lines.append(f"{r['graph']:<12} {r['estimator']:<11} {r['kappa']:>6g} {r['r']:>6g} {r['eta']:>8g} "
                     f"{r['T']:>6d} {r['seed']:>4d} {r['status']:<12} {gap:>11}")
    _emit("\n".join(lines), args.output)
    return 0
