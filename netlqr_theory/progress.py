"""Progress messages on standard error for long work (``netlqr verify``, ``netlqr table bounds``).

:func:`stderr_progress` writes ``[netlqr <seconds>s] message`` lines: plain
lines, no carriage returns or escape codes, so a redirected standard error
stays a readable log.
"""
from __future__ import annotations

import sys
import time

_START: list[float] = []


def stderr_progress(msg: str) -> None:
    """Write ``[netlqr <seconds since the first message>s] msg`` to stderr."""
    if not _START:
        _START.append(time.perf_counter())
    sys.stderr.write(f"[netlqr {time.perf_counter() - _START[0]:7.1f}s] {msg}\n")
    sys.stderr.flush()


__all__ = ["stderr_progress"]
