"""Progress of long work, one way: :func:`progress_bar` (tqdm) and :func:`stderr_progress` (messages).

:func:`progress_bar` is the one progress wrapper of the library: a tqdm bar on a
terminal; on a standard error that is a file or a pipe the same tqdm object
writes plain lines instead (no carriage returns or escape codes, so a log stays
readable): its header, the first update, then at most one line every
:data:`PLAIN_INTERVAL` seconds, and the last.  :func:`stderr_progress` writes a
message line ``[netlqr <seconds>s] message`` through ``tqdm.write``, so it never
breaks a bar that is being drawn.  Both go to standard error; library code
that only reports (fallbacks, decisions) logs to the ``netlqr_theory`` logger,
silent unless the application configures logging.

>>> with progress_bar(3, desc="demo", unit="run", enabled=False) as bar:
...     bar.update(3)
>>> bar.n
3
"""
from __future__ import annotations

import sys
import time
from typing import Any

from tqdm import tqdm

#: Seconds between two progress lines when standard error is not a terminal.
PLAIN_INTERVAL = 30.0

_START: list[float] = []


def stderr_is_terminal() -> bool:
    """Whether standard error is a terminal (bars) or a file or pipe (plain lines)."""
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):
        return False


class _Silent(tqdm):
    """A bar that counts and draws nothing (``enabled=False``, and inner bars off a terminal)."""

    monitor_interval = 0

    def display(self, msg: str | None = None, pos: int | None = None) -> None:
        pass

    def close(self) -> None:
        if self.disable:
            return
        self.disable = True
        with self._lock:
            self._instances.discard(self)


class _PlainLines(_Silent):
    """tqdm for a standard error that is not a terminal: whole lines (see the module docstring)."""

    def __init__(self, *args: Any, header: str | None = None, **kwargs: Any) -> None:
        self._header, self._shown, self._last, self._final = header, False, None, False
        kwargs.update(mininterval=0, miniters=1, ascii=True,
                      bar_format="{desc}: {n_fmt}/{total_fmt} {unit}s ({elapsed_s:.0f} s){postfix}")
        super().__init__(*args, **kwargs)

    def display(self, msg: str | None = None, pos: int | None = None) -> None:
        fp = self.fp
        if not self._shown:                       # the header, once, at creation
            self._shown = True
            fp.write((self._header or f"{self.desc}: {self.total} {self.unit}s") + "\n")
            fp.flush()
            return
        if self.n == self.initial or self._final:
            return
        now = time.perf_counter()
        final = self.total is not None and self.n >= self.total
        if self._last is None or now - self._last >= PLAIN_INTERVAL or final:
            self._last, self._final = now, final
            fp.write(self.format_meter(**self.format_dict).replace("\r", "") + "\n")
            fp.flush()

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        super().set_postfix_str(s, refresh=False)


def progress_bar(total: int | None = None, *, desc: str, unit: str = "it", initial: int = 0,
                 enabled: bool = True, leave: bool = True, header: str | None = None) -> tqdm:
    """The library's progress bar: a ``tqdm`` object (``update``, ``set_postfix_str``, ``close``, ``with``).

    On a terminal, a tqdm bar on standard error; otherwise plain lines (the module docstring),
    the first of them ``header`` (default ``"DESC: TOTAL UNITs"``); an inner bar (``leave=False``)
    prints nothing off a terminal.  ``enabled=False`` gives a bar that counts and prints nothing.
    """
    if not enabled:
        return _Silent(total=total, initial=initial, desc=desc, unit=unit, file=sys.stderr, mininterval=1e9)
    if stderr_is_terminal():
        return tqdm(total=total, initial=initial, desc=desc, unit=unit, leave=leave, dynamic_ncols=True,
                    mininterval=0.5, file=sys.stderr)
    if not leave:                                 # an inner bar: no lines in a log
        return _Silent(total=total, initial=initial, desc=desc, unit=unit, file=sys.stderr, mininterval=1e9)
    return _PlainLines(total=total, initial=initial, desc=desc, unit=unit, header=header, file=sys.stderr)


def stderr_progress(msg: str) -> None:
    """Write ``[netlqr <seconds since the first message>s] msg`` to stderr (through ``tqdm.write``)."""
    if not _START:
        _START.append(time.perf_counter())
    tqdm.write(f"[netlqr {time.perf_counter() - _START[0]:7.1f}s] {msg}", file=sys.stderr)
    sys.stderr.flush()


__all__ = ["progress_bar", "stderr_progress", "stderr_is_terminal", "PLAIN_INTERVAL"]
