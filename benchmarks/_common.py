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
