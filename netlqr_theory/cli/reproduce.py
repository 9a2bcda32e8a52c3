"""``netlqr reproduce --out DIR [--parts LIST] [--jobs N] [--redo] [--force]``: the paper's results in one command.

Regenerates into ``DIR`` (created if missing; its parent must exist) these parts:

* ``table-walks``: ``netlqr table walks --format markdown`` writes ``table_walks.md``;
* ``table-bounds``: ``netlqr table bounds --format markdown`` writes ``table_bounds.md``;
* ``figure-walks``: ``netlqr figure walks --out DIR/walks_grid21`` writes
  ``walks_grid21.{png,pdf,csv,provenance.json}``;
* ``figure-gap``: ``netlqr figure gap --jobs N --database DIR/gap.sqlite --out DIR/gap_figure``
  writes ``gap_figure{.png,.pdf,.csv,_fits.csv,.txt}``;
* ``proofs``: ``python -m proofs_check --output DIR/proofs_report.md`` writes ``proofs_report.md``.

Each part runs as its own process (the same Python), its messages and progress on standard
error.  The gap figure, which has its own pool of ``--jobs`` worker processes, starts first and
runs beside the other parts, which run one after the other (``--sequential``: every part in
turn); on two cores that keeps the second core busy while a single-process part runs.
``DIR/reproduce.json`` records, per part, the command, the exit code, the seconds it took, when
it finished, the code identity that ran it (:func:`netlqr_theory.provenance.code_identity`: the
version and the SHA-256 of the package's source files) and the SHA-256 of every file it wrote,
and the whole run's provenance (:func:`netlqr_theory.provenance.provenance`, with the versions of
the numerical stack and the BLAS), thread settings and load average.  It is rewritten after
every part, so an interrupted reproduction resumes: a part recorded as finished by the same code
whose files are all present and unchanged is skipped (with a note and its recorded time); a part
made by other code (a source file edited since) runs again, and so does every other
part runs again, the gap figure resuming from its database ``DIR/gap.sqlite`` (runs already
recorded are not redone).  ``--redo`` runs every selected part again (the gap database still
spares the recorded runs).  A part that fails is recorded as failed, the next parts still run,
and the command ends with exit code 1 naming the failed parts.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from netlqr_theory import provenance as _provenance
from netlqr_theory.provenance import file_sha256, utc_now

#: File (in DIR) that records the parts.
STATE_FILE = "reproduce.json"
#: Format of :data:`STATE_FILE` (2: each part records the code identity that ran it).
STATE_FORMAT = "netlqr-reproduce/2"


@dataclass(frozen=True)
class Part:
    """One part of a reproduction.

    Attributes
    ----------
    name : str
    argv : list of str
        The command (run as ``[sys.executable, *argv]``).
    files : list of str
        Files in DIR the part writes (all of them must exist after a successful run).
    stdout : str, optional
        File in DIR that receives the command's standard output (written to a temporary
        name and renamed when the command succeeds).
    description : str
    background : bool
        Runs beside the other parts (in :func:`reproduce` with ``concurrent=True``): a part with
        its own pool of worker processes, whose last runs leave cores idle, while the others
        are single processes.
    """

    name: str
    argv: tuple[str, ...]
    files: tuple[str, ...]
    stdout: str | None = None
    description: str = ""
    background: bool = False


def default_parts(out: str | os.PathLike, *, jobs: int | None = None, force: bool = False) -> list[Part]:
    """The five parts of the paper for output directory ``out``."""
    d = str(out)
    cli = ("-m", "netlqr_theory.cli")
    jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    f = ("--force",) if force else ()
    return [
        Part("table-walks", cli + ("table", "walks", "--format", "markdown"), ("table_walks.md",),
             stdout="table_walks.md", description="the walk-count bound table (tab:theoretical_bound)"),
        Part("table-bounds", cli + ("table", "bounds", "--format", "markdown"), ("table_bounds.md",),
             stdout="table_bounds.md", description="the theorem's constants for the four paper systems"),
        Part("figure-walks", cli + ("figure", "walks", "--out", os.path.join(d, "walks_grid21")) + f,
             ("walks_grid21.png", "walks_grid21.pdf", "walks_grid21.csv", "walks_grid21.provenance.json"),
             description="true walk counts against the bound on the 21x21 grid"),
        Part("figure-gap", cli + ("figure", "gap", "--jobs", str(jobs), "--database", os.path.join(d, "gap.sqlite"),
                                  "--out", os.path.join(d, "gap_figure")) + f,
             ("gap_figure.png", "gap_figure.pdf", "gap_figure.csv", "gap_figure_fits.csv", "gap_figure.txt"),
             stdout="gap_figure.txt", description="relative performance gap against kappa and r (Algorithm 1)",
             background=True),
        Part("proofs", ("-m", "proofs_check", "--output", os.path.join(d, "proofs_report.md")),
             ("proofs_report.md",), description="the verdict sheet of every statement of the paper"),
    ]


PART_NAMES = tuple(p.name for p in default_parts("DIR"))


def _load() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (OSError, AttributeError):
        return None


def read_state(out: str | os.PathLike) -> dict:
    """The parts recorded in ``DIR/reproduce.json`` (``{}`` if there is none or it is unreadable)."""
    p = Path(out) / STATE_FILE
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or data.get("format") != STATE_FORMAT or not isinstance(data.get("parts"), dict):
        return {}
    return data


def is_finished(out: str | os.PathLike, part: Part, state: dict) -> tuple[bool, str]:
    """Whether ``part`` is recorded as finished by this code with every file present and unchanged,
    and why not."""
    rec = state.get("parts", {}).get(part.name)
    if not isinstance(rec, dict) or rec.get("status") != "finished":
        return False, "not finished before" if rec is None else f"recorded as {rec.get('status')}"
    if rec.get("code") != _provenance.code_identity():
        return False, "made by other code (a source file changed since)"
    files = rec.get("files") or {}
    for name in part.files:
        path = Path(out) / name
        if not path.is_file():
            return False, f"{name} is missing"
        if files.get(name) != file_sha256(path):
            return False, f"{name} changed since it was written"
    if list(rec.get("argv", [])) != list(part.argv):
        return False, "its command changed"
    return True, ""


def _write_state(out: Path, state: dict) -> None:
    tmp = out / (STATE_FILE + ".tmp")
    tmp.write_text(json.dumps(state, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, out / STATE_FILE)


def _run_part(part: Part, out: Path, env: dict) -> int:
    """Run one part's command; its stdout goes to ``part.stdout`` (renamed into place on success)."""
    cmd = [sys.executable, *part.argv]
    if part.stdout is None:
        # its standard output goes to standard error: the command's own output (the summary, JSON with
        # --format json) stays alone on standard output
        return subprocess.run(cmd, env=env, stdin=subprocess.DEVNULL, stdout=2, check=False).returncode
    tmp = out / f".{part.stdout}.partial"
    with open(tmp, "wb") as fh:
        rc = subprocess.run(cmd, env=env, stdin=subprocess.DEVNULL, stdout=fh, check=False).returncode
    if rc == 0:
        os.replace(tmp, out / part.stdout)
    else:
        tmp.unlink(missing_ok=True)
    return rc


def reproduce(out: str | os.PathLike, parts: Sequence[Part], *, redo: bool = False,
              log: Callable[[str], None] | None = None, command: str | None = None,
              runner: Callable[[Part, Path, dict], int] = _run_part, concurrent: bool = True) -> dict:
    """Run the ``parts`` not yet finished in ``out``; returns the state written to ``out/reproduce.json``.

    Each part's entry: ``status`` (finished / failed / skipped-this-time entries keep
    ``finished``), ``returncode``, ``seconds`` (its own wall time), ``finished_at``, ``argv`` and
    ``files`` (name -> SHA-256).  ``skipped`` (list) names the parts found finished by this call;
    ``ran`` and ``failed`` keep the order of ``parts``.  With ``concurrent`` the ``background``
    parts (the gap figure) start first and run beside the others, which run one after the other
    (their messages interleave on standard error); ``seconds_this_call`` is the wall time of the
    whole call, less than the sum of the parts' when they overlapped.
    """
    log = log or (lambda msg: None)
    out = Path(out)
    old = read_state(out)
    code = _provenance.code_identity()
    state = {"format": STATE_FORMAT, "version": code["version"], "code": code, "parts": dict(old.get("parts", {}))}
    state["provenance"] = _provenance.provenance(command=command)
    state["threads"] = {k: os.environ.get(k) for k in ("NETLQR_NUM_THREADS", "OMP_NUM_THREADS",
                                                       "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    state["load_average_start"] = _load()
    state["skipped"], state["ran"], state["failed"] = [], [], []
    env = dict(os.environ)
    t_all = time.perf_counter()
    lock = threading.Lock()
    todo = []
    for k, part in enumerate(parts, 1):
        head = f"[reproduce {k}/{len(parts)}] {part.name}"
        done, why = (False, "--redo") if redo else is_finished(out, part, old)
        if done:
            rec = old["parts"][part.name]
            log(f"{head}: already finished ({rec.get('seconds', 0):.1f} s, {rec.get('finished_at')}); skipped "
                f"(--redo runs it again)")
            state["skipped"].append(part.name)
        else:
            todo.append((part, head, why))

    def run_one(part: Part, head: str, why: str) -> None:
        with lock:
            log(f"{head}: {part.description or 'running'} ({why}) ...")
        t0 = time.perf_counter()
        rc = runner(part, out, env)
        secs = time.perf_counter() - t0
        missing = [f for f in part.files if not (out / f).is_file()]
        ok = rc == 0 and not missing
        rec = {"status": "finished" if ok else "failed", "returncode": rc, "seconds": round(secs, 2),
               "finished_at": utc_now(), "argv": list(part.argv), "code": code,
               "files": {f: file_sha256(out / f) for f in part.files if (out / f).is_file()},
               "load_average": _load()}
        if missing and rc == 0:
            rec["message"] = f"exit code 0 but {', '.join(missing)} not written"
        with lock:
            state["parts"][part.name] = rec
            (state["ran"] if ok else state["failed"]).append(part.name)
            _write_state(out, state)
            log(f"{head}: {'done' if ok else 'FAILED (exit code ' + str(rc) + ')'} in {secs:.1f} s"
                + (f"; {rec['message']}" if "message" in rec else ""))

    beside = [t for t in todo if concurrent and t[0].background and len(todo) > 1]
    threads = [threading.Thread(target=run_one, args=t, name=f"reproduce-{t[0].name}") for t in beside]
    for th in threads:
        th.start()
    try:
        for t in todo:
            if t not in beside:
                run_one(*t)
    finally:
        for th in threads:
            th.join()
    order = {p.name: i for i, p in enumerate(parts)}
    state["ran"].sort(key=order.get)
    state["failed"].sort(key=order.get)
    state["concurrent"] = [t[0].name for t in beside]
    state["seconds_this_call"] = round(time.perf_counter() - t_all, 2)
    state["seconds_all_parts"] = round(sum(state["parts"].get(p.name, {}).get("seconds", 0.0) for p in parts), 2)
    state["load_average_end"] = _load()
    _write_state(out, state)
    return state


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory (created if missing; its parent must exist); resumes what it holds")
    p.add_argument("--parts", default=None, metavar="LIST",
                   help=f"comma-separated parts to run (default all: {','.join(PART_NAMES)})")
    p.add_argument("--jobs", type=int, default=None, help="worker processes of the gap figure (default: the cores)")
    p.add_argument("--redo", action="store_true", help="run the selected parts again even if finished")
    p.add_argument("--sequential", action="store_true",
                   help="run the parts one after the other (default: the gap figure beside the others)")
    p.add_argument("--force", action="store_true",
                   help="let the figures overwrite files that git tracks (a DIR such as docs/figures)")
    p.add_argument("--format", choices=("text", "json"), default="text", help="the summary on standard output")


def run(args: argparse.Namespace) -> int:
    from netlqr_theory.errors import InputError
    from netlqr_theory.provenance import current_command

    from ._common import print_json

    if not isinstance(args.out, str) or not args.out.strip():
        raise InputError("--out must name a directory", culprit="--out")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory", culprit="--out")
    parent = out.resolve().parent
    if not out.exists() and not parent.is_dir():
        raise InputError(f"--out {out}: the parent directory {parent} does not exist (it is not created)",
                         culprit="--out")
    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {args.jobs}", culprit="--jobs")
    parts = default_parts(out.resolve(), jobs=args.jobs, force=args.force)   # one spelling of DIR
    if args.parts is not None:
        names = [s.strip() for s in args.parts.split(",") if s.strip()]
        unknown = [n for n in names if n not in PART_NAMES]
        if not names or unknown:
            raise InputError(f"--parts {args.parts!r}: {'unknown part ' + repr(unknown[0]) if unknown else 'empty'}; "
                             f"choose from {', '.join(PART_NAMES)}", culprit="--parts")
        parts = [p for p in parts if p.name in names]
    if not os.access(parent if not out.exists() else out, os.W_OK):
        raise InputError(f"--out {out}: not writable", culprit="--out")
    out.mkdir(exist_ok=True)

    def log(msg: str) -> None:
        sys.stderr.write(msg + "\n")
        sys.stderr.flush()

    state = reproduce(out, parts, redo=args.redo, log=log, command=current_command(),
                      concurrent=not args.sequential)
    if args.format == "json":
        print_json(state)
    else:
        print(f"{'part':<13} {'status':<9} {'seconds':>9}  files")
        for p in parts:
            rec = state["parts"].get(p.name, {})
            status = "skipped" if p.name in state["skipped"] else rec.get("status", "-")
            print(f"{p.name:<13} {status:<9} {rec.get('seconds', 0.0):>9.1f}  "
                  f"{', '.join(str(out / f) for f in p.files)}")
        print(f"this call {state['seconds_this_call']:.1f} s; all parts as recorded {state['seconds_all_parts']:.1f} s; "
              f"load average {state['load_average_start']} -> {state['load_average_end']}; "
              f"{out / STATE_FILE}")
    if state["failed"]:
        sys.stderr.write(f"error: part(s) {', '.join(state['failed'])} failed (see their messages above and "
                         f"{out / STATE_FILE}); run the same command again to retry them\n")
        return 1
    return 0
