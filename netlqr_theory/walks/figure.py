"""The figure ``fig:number of walks in 4-regular graph``: its data and its files.

:func:`figure_data` computes the largest exact counts on the 21x21 grid (by
default, or on any graph given as ``graph``) with the family row's bound as
printed and the analytic bound (for the paper's families) and always the
constants the library proves for the graph (:func:`~netlqr_theory.walks.table.library_constants`);
:func:`plot_figure` draws it (``ax=None``: a new figure; it returns the
``Figure`` and writes nothing) and :func:`figure_csv` gives the CSV behind it;
``netlqr figure walks`` writes ``prefix.png``, ``prefix.pdf`` and ``prefix.csv``
with the provenance record (PNG text chunk, PDF ``Subject``, and the sidecar
``prefix.provenance.json`` with the SHA-256 of the three files; the CSV stays plain).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .._output import check_figure_prefix
from .._output import figure_axes as _figure_axes
from ..errors import InputError
from ..graphs import as_graph, grid
from .analytic import analytic_bound
from .certified import CertifiedBound
from .check import check_range, max_distance, walk_profile
from .counts import iter_walk_counts as _iter
from .paper import FAMILIES, paper_constants_exact
from .table import library_constants


# ----------------------------------------------------------------- the figure
def figure_data(rows: int = 21, cols: int = 21, *, t_fixed: int = 20, kappa_fixed: int = 20, tmax: int = 40,
                r: int = 1, source: int | None = None, graph=None) -> dict:
    """The data of ``fig:number of walks in 4-regular graph`` (21x21 grid by default).

    Left panel: ``t = t_fixed``, ``kappa = 0..kappa_fixed``; right panel:
    ``kappa = kappa_fixed``, ``t = 0..tmax``.  For each point: the largest
    exact count over all ordered pairs at distance ``kappa`` (with its pair),
    the largest count from the centre node ``source`` (default the middle of
    the grid) to a node at distance ``kappa``, the Grid row's bound as
    printed ``e/2 (5e^2/2)^t e^{-kappa}`` and the analytic bound
    ``(2(e + 1/e))^t e^{-kappa}`` (derived here).  Counts of the wrong parity
    are 0 (the grid is bipartite).

    With ``graph`` (a :class:`~netlqr_theory.graphs.NetworkGraph` or spec string) the figure is
    drawn on it instead of the ``rows x cols`` grid; its default ``source`` is the first node of
    least eccentricity (a centre).  ``bound_printed`` and ``bound_analytic`` are ``None`` for
    a graph outside the paper's families; ``bound_library`` (``D(rho)^t rho^kappa`` with the
    constants the library proves for every ``t`` on the graph) is always given.

    Returns
    -------
    dict
        ``{"graph", "source", "left": [point, ...], "right": [...]}`` where a
        point is a dict ``panel, t, kappa, max_count, max_i, max_j,
        centre_count, centre_j, bound_printed, bound_analytic``.

    Examples
    --------
    Walks of length 4 from the centre of a 5x5 grid never feel the border, so
    they are counted as on the lattice, ``W(a, b) = W_Z(a+b) W_Z(a-b)`` with
    ``W_Z(s) = binomial(4, (4+s)/2)``; the maxima at ``kappa = 0, 2, 4`` are at
    the displacements (0, 0), (1, 1) and (2, 2):

    >>> from math import comb
    >>> d = figure_data(5, 5, t_fixed=4, kappa_fixed=4, tmax=6)
    >>> [p["centre_count"] for p in d["left"]] == [comb(4, 2)**2, 0, comb(4, 3) * comb(4, 2), 0, comb(4, 2)]
    True
    >>> all(p["max_count"] <= p["bound_printed"] for p in d["left"] + d["right"])
    True
    """
    for name, v in (("t_fixed", t_fixed), ("kappa_fixed", kappa_fixed), ("tmax", tmax)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"{name} must be a non-negative integer, got {v!r}", culprit=name)
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1:
        raise InputError(f"r must be an integer >= 1 (the analytic bound needs it), got {r!r}", culprit="r")
    t_fixed, kappa_fixed, tmax = int(t_fixed), int(kappa_fixed), int(tmax)
    kmax = kappa_fixed
    T = max(tmax, t_fixed)
    check_range(T, kmax, tname="max(t_fixed, tmax)", kname="kappa_fixed")
    if graph is None:
        g = grid(rows, cols)
        if source is None:
            source = (rows // 2) * cols + cols // 2
    else:
        g = as_graph(graph)
        if source is None:
            ecc = np.where(np.isfinite(g.dist), g.dist, np.inf).max(axis=1)
            source = int(np.argmin(ecc))
    if isinstance(source, bool) or not isinstance(source, (int, np.integer)) or not 0 <= source < g.n:
        raise InputError(f"source {source!r} is not a node of {g.describe()} (nodes are 0..{g.n - 1})",
                         culprit="source")
    src = int(source)
    maxd = max_distance(g)
    r_req = int(r)
    r = min(r_req, max(maxd, 1))          # no pair is farther apart than maxd: G(r) = G(maxd) beyond it
    notes = []
    if r != r_req:
        notes.append(f"r = {r_req} acts as r = {r}: no two nodes are farther apart than {maxd}, so G(r) = G({r})")
    if kmax > maxd:
        notes.append(f"no pair is at distance kappa > {maxd}: those points have no count")
    prof = walk_profile(g, r, tmax=T, kappamax=kmax)
    printed = analytic = None
    if g.family in FAMILIES:
        C, D, rho = paper_constants_exact(g)
        printed = CertifiedBound(C, D, rho, g)
        an = analytic_bound(g, r, rho)
        analytic = CertifiedBound(an.C, an.D, an.rho, g)
    else:
        notes.append(f"{g.describe()} is not a family of tab:theoretical_bound: no printed or analytic bound; "
                     "the library's bound (proved for every t on this graph) is drawn")
    lib = library_constants(g, r)
    library = CertifiedBound(lib["C"], lib["D"], lib["rho"], g)
    dist_src = g.dist[src]

    def point(panel: str, t: int, kappa: int, centre: list[int]) -> dict:
        at = prof.witness[t][kappa]
        targets = [j for j in range(g.n) if dist_src[j] == kappa]
        cj = max(targets, key=lambda j: centre[j]) if targets else None
        return {"panel": panel, "t": t, "kappa": kappa, "max_count": prof.counts[t][kappa],
                "max_i": None if at is None else at[0], "max_j": None if at is None else at[1],
                "centre_count": None if cj is None else centre[cj], "centre_j": cj,
                "bound_printed": None if printed is None else printed.as_float(t, kappa),
                "bound_analytic": None if analytic is None else analytic.as_float(t, kappa),
                "bound_library": library.as_float(t, kappa)}

    centre_by_t = {w.t: w.column(0) for w in _iter(g, r, T, sources=[src])}
    left = [point("left", t_fixed, k, centre_by_t[t_fixed]) for k in range(kmax + 1)]
    right = [point("right", t, kappa_fixed, centre_by_t[t]) for t in range(T + 1)]
    return {"graph": g.describe(), "family": g.family if g.family in FAMILIES else None, "r": int(r),
            "r_requested": r_req, "source": src, "t_fixed": t_fixed, "kappa_fixed": kappa_fixed,
            "library": {"C": float(lib["C"]), "D": float(lib["D"]), "rho": float(lib["rho"]), "method": lib["method"]},
            "left": left, "right": right, "notes": notes}


FIGURE_COLUMNS = ("panel", "t", "kappa", "max_count", "max_i", "max_j", "centre_count", "centre_j",
                  "bound_printed", "bound_analytic", "bound_library")


def figure_csv(data: dict) -> str:
    """The CSV text behind the figure (columns :data:`FIGURE_COLUMNS`, one row per point of both panels)."""
    import csv
    import io

    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(FIGURE_COLUMNS)
    for p in data["left"] + data["right"]:
        w.writerow(["" if p[c] is None else (f"{p[c]:.17g}" if isinstance(p[c], float) else p[c])
                    for c in FIGURE_COLUMNS])
    return out.getvalue()


def _panel(ax: Any, data: dict, key: str, xkey: str, xlabel: str, title: str) -> None:
    """One panel: the bounds and the true counts against ``xkey``."""
    from matplotlib.ticker import MaxNLocator

    pts = data[key]

    def series(field_):
        xs = [p[xkey] for p in pts if p[field_]]
        ys = [float(p[field_]) for p in pts if p[field_]]
        return xs, ys

    grid_r1 = data.get("family", "grid") == "grid" and data["r"] == 1
    if any(p["bound_printed"] for p in pts):
        ax.semilogy(*series("bound_printed"), "-", color="C3", lw=2,
                    label=r"bound as printed $\frac{e}{2}(\frac{5e^2}{2})^t e^{-\kappa}$" if grid_r1 else
                    f"bound as printed (tab:theoretical_bound, {data.get('family')} row)")
    if any(p["bound_analytic"] for p in pts):
        ax.semilogy(*series("bound_analytic"), "--", color="C2", lw=1.8,
                    label=r"analytic bound $(2(e+e^{-1}))^t e^{-\kappa}$ (derived here)" if grid_r1 else
                    "analytic bound of the family (derived here)")
    lib = data.get("library")
    if lib is not None:
        ax.semilogy(*series("bound_library"), ":", color="C4", lw=1.8,
                    label=rf"library bound ${lib['D']:.4g}^t\,{lib['rho']:.4g}^\kappa$ (this graph, every $t$)")
    ax.semilogy(*series("max_count"), "o", color="C0", ms=5,
                label=rf"true $\max|W^t_{{i\to j}}({data['r']})|$ over pairs at distance $\kappa$")
    ax.semilogy(*series("centre_count"), "x", color="k", ms=6,
                label=rf"true count from the centre node {data['source']}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(rf"number of walks $|W^t_{{i\to j}}({data['r']})|$")
    ax.set_title(f"{data['graph']}, r = {data['r']}: {title}")
    ax.grid(True, which="major", alpha=0.3)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def plot_figure(data: dict, *, ax: Any = None) -> Any:
    """Draw :func:`figure_data` (two panels: counts against ``kappa`` at fixed ``t``, against ``t`` at
    fixed ``kappa``) and return the :class:`matplotlib.figure.Figure`.

    ``ax``: two Axes to draw into (matplotlib's convention), or ``None`` for a new figure (made
    without pyplot: no backend is selected).  Log y-axis; zero counts (wrong parity) are not drawn.
    Nothing is written: ``netlqr figure walks`` saves the figure, its CSV (:func:`figure_csv`) and its
    provenance.

    >>> fig = plot_figure(figure_data(5, 5, t_fixed=4, kappa_fixed=2, tmax=6))
    >>> [a.get_yscale() for a in fig.axes[:2]]
    ['log', 'log']
    """
    fig, axes, own = _figure_axes(ax, 2, (11, 5.0))
    _panel(axes[0], data, "left", "kappa", r"distance $\kappa$ between $i$ and $j$", f"t = {data['t_fixed']}")
    _panel(axes[1], data, "right", "t", r"walk length $t$", rf"$\kappa$ = {data['kappa_fixed']}")
    note = ("zero counts (odd distance at even t and vice versa: the grid is bipartite) are not drawn"
            if data.get("family", "grid") == "grid" else "zero counts are not drawn")
    if not own:
        axes[0].legend(fontsize=7)
        return fig
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=9, frameon=False,
               bbox_to_anchor=(0.5, 0.035))
    fig.text(0.5, 0.005, note, ha="center", va="bottom", fontsize=8, color="0.35")
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    return fig


__all__ = ["figure_data", "plot_figure", "figure_csv", "FIGURE_COLUMNS", "check_figure_prefix"]
