"""Walks in the expanded graph ``G(r)`` and the walk-count table ``tab:theoretical_bound``.

One idea per module, in the order they build on one another:

* :mod:`.counts` -- exact walk counts ``|W^t_{i->j}(r)| = [A_r^t]_{ij}``
  (definition ``appen:def:walk number``), in int64 limbs that never overflow;
* :mod:`.symbols` -- the table's symbols ``t, kappa, n, f``;
* :mod:`.certified` -- certified evaluation of a bound ``C D^t rho^kappa``
  (exact rationals or ``arb`` balls);
* :mod:`.paper` -- the four rows of the table exactly as printed and their
  constants on a graph;
* :mod:`.check` -- the walk profile ``M(t, kappa)`` and the check of a bound
  against it (``lem:conditionsForLQR2``), with the two readings of
  "kappa-hop neighbours";
* :mod:`.potential` -- the walk potential ``D(rho)`` of ``G(r)``: walk-count constants for every
  ``t`` on any graph (derived here);
* :mod:`.analytic` -- bounds valid for every ``t`` (derived here);
* :mod:`.tightest` -- the tightest constants found on an instance;
* :mod:`.table` -- the table checked on instances and its rendering;
* :mod:`.figure` -- the 21x21 grid figure.

Every public name is importable from the package, ``netlqr_theory.walks.<name>``
(loaded on first use, so that the counts do not import sympy).

>>> from netlqr_theory.graphs import cycle, grid
>>> from netlqr_theory.walks import check_bound, paper_constants_exact, walk_count
>>> walk_count(cycle(5), 1, 2, 0, 0)
2
>>> check_bound(grid(7, 7), 1, *paper_constants_exact(grid(7, 7)), tmax=6, kappamax=6).verdict
'holds'
>>> check_bound(grid(7, 7), 1, 1, 2, 0.5, tmax=6, kappamax=6).verdict
'violated'
"""
from __future__ import annotations

import importlib
from typing import Any

_MODULES = {
    "counts": ("walk_count", "walk_counts_from", "walk_count_matrix", "iter_walk_counts", "WalkCounts",
               "check_walk_length", "MAX_WALK_LENGTH", "MAX_COUNT_WORK"),
    "symbols": ("t_sym", "kappa_sym", "n_sym", "f_sym"),
    "paper": ("PaperRow", "paper_row", "paper_constants", "paper_constants_exact", "paper_constants_arb",
              "FAMILIES"),
    "check": ("check_bound", "WalkRange", "WalkBoundCheck", "walk_profile", "WalkProfile", "check_range", "PAIR_READINGS",
              "MAX_TMAX", "MAX_KAPPAMAX", "MAX_CELLS", "DEFAULT_MAX_WORK", "range_limits_text"),
    "potential": ("WalkPotential", "walk_potential_bound", "POTENTIAL_MAX_WORK"),
    "analytic": ("analytic_bound", "AnalyticBound", "implied_for_all_t", "MAX_ANALYTIC_RANGE"),
    "tightest": ("smallest_D", "tightest_constants", "TightestConstants"),
    "table": ("paper_graphs", "table_rows", "format_table"),
    "figure": ("figure_data", "plot_figure", "figure_csv", "check_figure_prefix", "FIGURE_COLUMNS"),
}
_LAZY = {name: mod for mod, names in _MODULES.items() for name in names}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'netlqr_theory.walks' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(__all__) | set(_MODULES))
