"""Checks of output paths shared by the figure writers (walk figure, gap figure, ``netlqr reproduce``).

:func:`check_figure_prefix` refuses a prefix that names no file; :func:`check_overwrite`
refuses to overwrite a file that git tracks (the committed figures in docs/figures) unless
``force`` is given, so a command run from the repository root never replaces them by accident.
"""
from __future__ import annotations

import os
import subprocess
from typing import Any, Iterable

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


def tracked_by_git(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a file tracked by a git repository (False without git or outside one)."""
    path = os.path.abspath(path)
    d, base = os.path.split(path)
    if not os.path.isdir(d):
        return False
    try:
        res = subprocess.run(["git", "-C", d, "ls-files", "--error-unmatch", "--", base], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError):
        return False
    return res.returncode == 0


def check_overwrite(paths: Iterable[str | os.PathLike], *, force: bool = False, name: str = "--out") -> list[str]:
    """Refuse to overwrite an existing file that git tracks, unless ``force``; returns the paths.

    Raises
    ------
    InputError
        Naming the first tracked file, ``name`` (the option that chose it) and ``--force``.
    """
    paths = [os.fspath(p) for p in paths]
    if not force:
        for p in paths:
            if os.path.isfile(p) and tracked_by_git(p):
                raise InputError(f"{name}: {p} is a file tracked by git (a committed result); choose another "
                                 f"{name}, or pass --force to overwrite it", culprit=name)
    return paths


def graphs_provenance(graphs: Iterable[Any], specs: Iterable[str | None] | None = None, *,
                      command: str | None = None) -> dict:
    """:func:`netlqr_theory.provenance.provenance` of a result computed on ``graphs`` (walk table, figure).

    ``inputs`` lists each graph with the SHA-256 of what was read: a spec file's bytes (when
    ``specs`` names an existing file for that graph, as ``sha256sum``), else the canonical JSON of
    the graph (``{"edges": [...], "nodes": n}``, sorted keys, no spaces).  ``spec_sha256`` is that
    hash for one graph, else the SHA-256 of the canonical JSON of the ``inputs`` list.
    """
    import hashlib
    import json

    from .provenance import file_sha256, provenance

    graphs = list(graphs)
    specs = list(specs) if specs is not None else [None] * len(graphs)
    inputs = []
    for g, spec in zip(graphs, specs):
        if spec is not None and os.path.isfile(spec):
            inputs.append({"graph": g.describe(), "spec": os.path.abspath(spec), "sha256": file_sha256(spec)})
        else:
            text = json.dumps({"nodes": int(g.n), "edges": [list(map(int, e)) for e in g.edges]}, sort_keys=True,
                              separators=(",", ":"))
            inputs.append({"graph": g.describe(), "spec": spec, "sha256": hashlib.sha256(text.encode()).hexdigest()})
    rec = provenance(command=command)
    rec["spec_sha256"] = (inputs[0]["sha256"] if len(inputs) == 1 else
                          hashlib.sha256(json.dumps(inputs, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
                          if inputs else None)
    rec["inputs"] = inputs
    return rec


def figure_axes(ax: Any, n: int, figsize: tuple[float, float]) -> tuple[Any, list, bool]:
    """``(figure, n axes, own)`` for a plot function's ``ax`` argument (matplotlib's convention).

    ``ax=None``: a new :class:`matplotlib.figure.Figure` with ``n`` panels side by side (made without
    pyplot, so no backend is selected and no global figure is left open; it displays in a notebook
    and saves with ``fig.savefig``), ``own`` true.  Otherwise ``ax`` is one Axes (``n == 1``) or a
    sequence of ``n`` Axes of the caller's figure, ``own`` false: the plot draws into them and leaves
    the figure's layout to the caller.

    Raises
    ------
    InputError
        If ``ax`` holds another number of Axes than the plot has panels.
    """
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize)
        return fig, list(fig.subplots(1, n, squeeze=False)[0]), True
    import numpy as np

    axes = [a for a in np.ravel(np.asarray(ax, dtype=object))]
    if len(axes) != n:
        raise InputError(f"ax must hold {n} Axes (one per panel), got {len(axes)}", culprit="ax")
    return axes[0].figure, axes, False


__all__ = ["check_figure_prefix", "check_overwrite", "tracked_by_git", "graphs_provenance", "figure_axes"]
