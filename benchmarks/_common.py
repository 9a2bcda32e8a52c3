"""Helpers every benchmark script shares: CPU time of a call, the load average, the thread setting."""
from __future__ import annotations

import os
import time
from typing import Callable

THREAD_VARIABLES = ("NETLQR_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def cpu_seconds(f: Callable[[], object]) -> float:
    """CPU seconds (``time.process_time``) of one call ``f()``."""
    t = time.process_time()
    f()
    return time.process_time() - t


def load_average() -> str:
    """The 1, 5 and 15 minute load averages, as printed with each number."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover
        return "unknown"


def thread_setting() -> str:
    """The BLAS thread variables as set for this run (``unset`` when not set)."""
    return ", ".join(f"{k}={os.environ.get(k, 'unset')}" for k in THREAD_VARIABLES)


# ------------------------------------------------- old and new code in one session
def child_code(argv: list[str]) -> str | None:
    """The checkout named by ``--code PATH`` in ``argv`` (a child run of :func:`alternate`), else ``None``."""
    return argv[argv.index("--code") + 1] if "--code" in argv else None


def alternate(script: str, old: str, new: str, args: list[str], repeats: int, say=print) -> dict[str, list]:
    """Run ``script --child --code CODE ARGS`` alternately with the old and the new checkout first on
    ``PYTHONPATH`` (old, new, old, new, ...: a change of load hits both), ``repeats`` times each, in fresh
    processes; each child prints one JSON object on its last line.  Returns ``{"old": [...], "new": [...]}``."""
    import json
    import subprocess
    import sys

    out: dict[str, list] = {"old": [], "new": []}
    for rep in range(repeats):
        for label, code in (("old", old), ("new", new)):
            env = dict(os.environ, PYTHONPATH=os.path.abspath(code))
            p = subprocess.run([sys.executable, script, "--child", "--code", os.path.abspath(code), *args],
                               capture_output=True, text=True, env=env, cwd=os.path.abspath(code))
            if p.returncode != 0:
                raise SystemExit(f"{label} run failed ({code}):\n{p.stderr.strip()[-2000:]}")
            out[label].append(json.loads(p.stdout.strip().splitlines()[-1]))
            say(f"  {label} run {rep + 1}/{repeats} done (load average {load_average()})")
    return out


def median(values: list[float]) -> float:
    import statistics

    return float(statistics.median(values))
