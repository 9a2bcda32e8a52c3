"""BLAS thread pools: limited by the command line, and by a library user who asks.

numpy and scipy wheels each bring their own OpenBLAS thread pool; on a small
machine the two pools oversubscribe the cores and mixed numpy/scipy code was
measured 9-170x slower.  Importing the library changes nothing: the host
process keeps its pools.  The ``netlqr`` command line (and the worker
processes the library starts itself, such as the isolated SDP solve) limit
each BLAS pool to ``NETLQR_NUM_THREADS`` threads (default 1; ``0`` leaves the
pools alone).  A library user opts in with :func:`limit_threads`:

>>> import netlqr_theory as nt
>>> limit = nt.limit_threads(1)          # every BLAS pool of this process: one thread
>>> limit.restore()                      # back to what it was
>>> with nt.limit_threads(1):            # or for a block only
...     pass

``limit_threads()`` without an argument reads ``NETLQR_NUM_THREADS`` (default 1).
"""
from __future__ import annotations

import logging
import os
from typing import Any

from .errors import InputError

_applied = False
logger = logging.getLogger(__name__)


def default_threads() -> int:
    """``NETLQR_NUM_THREADS`` as an int (default 1; an unreadable value counts as 1; ``<= 0``: no limit)."""
    try:
        return int(os.environ.get("NETLQR_NUM_THREADS", "1"))
    except ValueError:
        return 1


class ThreadLimit:
    """A BLAS thread limit in force (the result of :func:`limit_threads`).

    ``restore()`` (or leaving the ``with`` block) puts back the pools' earlier sizes; ``threads`` is the
    limit (``None`` when nothing was limited: ``n <= 0`` or no threadpoolctl).
    """

    def __init__(self, threads: int | None, controller: Any = None) -> None:
        self.threads = threads
        self._controller = controller

    def restore(self) -> None:
        if self._controller is not None:
            self._controller.restore_original_limits()
            self._controller = None

    def __enter__(self) -> "ThreadLimit":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.restore()

    def __repr__(self) -> str:
        return f"ThreadLimit(threads={self.threads})"


def limit_threads(n: int | None = None) -> ThreadLimit:
    """Limit every BLAS thread pool of this process to ``n`` threads, now; return a :class:`ThreadLimit`.

    ``n = None``: ``NETLQR_NUM_THREADS`` (default 1).  ``n <= 0``: no limit.  The limit stays until
    :meth:`ThreadLimit.restore` (or the end of a ``with`` block).

    Raises
    ------
    InputError
        If ``n`` is not an integer.
    """
    if n is None:
        n = default_threads()
    elif isinstance(n, bool) or not isinstance(n, int):
        raise InputError(f"n must be an integer number of threads, got {n!r}", culprit="n")
    if n <= 0:
        return ThreadLimit(None)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        logger.warning("threadpoolctl is not installed: the BLAS thread pools are not limited")
        return ThreadLimit(None)
    import numpy  # noqa: F401  (load the BLAS libraries first)
    import scipy.linalg  # noqa: F401

    return ThreadLimit(int(n), threadpool_limits(limits=int(n), user_api="blas"))


def apply_default() -> None:
    """The command line's limit: :func:`limit_threads` with ``NETLQR_NUM_THREADS``, once per process.

    For entry points only (``netlqr``, ``python -m proofs_check``, worker processes, benchmarks); library
    code never calls it.
    """
    global _applied
    if _applied:
        return
    _applied = True
    limit_threads(None)


__all__ = ["limit_threads", "ThreadLimit", "default_threads", "apply_default"]
