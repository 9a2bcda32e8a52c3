"""Deprecated alias of :mod:`netlqr_theory.walks`, removed in the next release.

The walk-count bounds of ``tab:theoretical_bound`` now live in the package
:mod:`netlqr_theory.walks` (the paper's table in ``walks.paper``, certified
evaluation in ``walks.certified``, the check in ``walks.check``, the analytic
bound in ``walks.analytic``, the tightest constants in ``walks.tightest``, the
table in ``walks.table`` and the figure in ``walks.figure``).  This module
re-exports the same public names (and warns with a ``DeprecationWarning`` on
import); import them from ``netlqr_theory.walks``.

>>> from netlqr_theory import walk_bounds, walks
>>> walk_bounds.check_bound is walks.check_bound
True
"""
from __future__ import annotations

import warnings

from .walks.analytic import MAX_ANALYTIC_RANGE, AnalyticBound, analytic_bound, implied_for_all_t
from .walks.check import (DEFAULT_MAX_WORK, MAX_CELLS, MAX_KAPPAMAX, MAX_TMAX, PAIR_READINGS, WalkBoundCheck,
                          WalkProfile, check_bound, check_range, range_limits_text, walk_profile)
from .walks.figure import FIGURE_COLUMNS, check_figure_prefix, figure_data, plot_figure
from .walks.paper import (FAMILIES, PaperRow, paper_constants, paper_constants_arb, paper_constants_exact,
                          paper_row)
from .walks.symbols import f_sym, kappa_sym, n_sym, t_sym
from .walks.table import format_table, paper_graphs, table_rows
from .walks.tightest import TightestConstants, smallest_D, tightest_constants

warnings.warn("netlqr_theory.walk_bounds is deprecated and will be removed in the next release; import the same "
              "names from netlqr_theory.walks", DeprecationWarning, stacklevel=2)

__all__ = ["PaperRow", "paper_row", "paper_constants", "paper_constants_exact", "paper_constants_arb",
           "check_bound", "WalkBoundCheck", "walk_profile", "WalkProfile", "analytic_bound", "AnalyticBound",
           "smallest_D", "implied_for_all_t", "tightest_constants", "TightestConstants", "paper_graphs", "table_rows",
           "format_table", "figure_data", "plot_figure", "check_figure_prefix", "check_range", "PAIR_READINGS",
           "FAMILIES", "t_sym", "kappa_sym", "n_sym", "f_sym", "MAX_TMAX", "MAX_KAPPAMAX", "MAX_CELLS",
           "MAX_ANALYTIC_RANGE", "DEFAULT_MAX_WORK", "FIGURE_COLUMNS", "range_limits_text"]
