"""Checks of output paths shared by the figure writers (walk figure, gap figure)."""
from __future__ import annotations

import os
from typing import Any

from .errors import InputError


def check_figure_prefix(prefix: Any, name: str = "prefix") -> str:
    """Refuse an output prefix of :func:`plot_figure` that names no file or lies in a missing directory.

    The prefix must end in a file name (not be empty, not end with a path
    separator) and its directory must exist and be a directory: no directory
    is created (as ``netlqr figure gap``).  ``name`` is the culprit named in
    the error (for example ``"--out"``).
    """
    if not isinstance(prefix, str) or not prefix.strip():
        raise InputError(f"{name} must name the output files (a path prefix such as docs/figures/walks), "
                         f"got {prefix!r}", culprit=name)
    d, base = os.path.split(prefix)
    if not base or base in (".", ".."):
        raise InputError(f"{name} = {prefix!r} names a directory, not a file prefix: add a file name "
                         "(for example DIR/walks)", culprit=name)
    if d and not os.path.isdir(d):
        what = "is not a directory" if os.path.exists(d) else "does not exist"
        raise InputError(f"{name}: the output directory {d} {what} (it is not created)", culprit=name)
    return prefix


__all__ = ["check_figure_prefix"]
