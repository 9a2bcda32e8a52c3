"""Spatially exponential decay (SED) of block matrices on a graph.

Definitions (checked as printed):

* ``appen:defin:spatially exponential decaying (SED)``: an ``n``-by-``n`` block
  matrix ``X`` is ``(c, gamma)``-SED if ``||[X]_ij|| <= c gamma^dist(i, j)`` for
  all agents ``i, j``, with ``0 < gamma < 1`` and ``c > 0``.
* ``appen:defin:local spatially exponential decaying (L-SED)``: a matrix ``X_i``
  of agent ``i`` is ``(c_i, gamma_i)``-L-SED if
  ``||[X_i]_mn|| <= c_i gamma_i^(dist(m, i) + dist(i, n))``.

For a fixed ``gamma`` the smallest admissible ``c`` is the **frontier**

    c_X(gamma) = max_ij ||[X]_ij|| gamma^-dist(i, j)
               = max_d m_X(d) gamma^-d,   m_X(d) = max_{dist(i,j)=d} ||[X]_ij||,

so ``X`` is ``(c, gamma)``-SED iff ``c >= c_X(gamma)`` (a non-zero block between
two components, at infinite distance, makes ``c_X = inf``; the zero matrix has
``c_X = 0``: every ``c > 0`` works).  The profile ``m_X`` is a
:class:`DecayProfile`; :func:`sed_fit` picks one point of the frontier (the
"best fit", defined in :func:`envelope_fit`).

Norms are spectral (``ord=2``) unless ``ord="fro"``.  *Certified* profiles (given the
:class:`Accuracy` of ``X``: :data:`EXACT`, or an entrywise or spectral bound of its rounding) carry
rigorous upper bounds of every ``m_X(d)`` for the exact matrix (see
:func:`block_norm_bounds`), and then :meth:`DecayProfile.frontier_upper` is a
rigorous upper bound of ``c_X(gamma)``.

The appendix's SED algebra (``appen:lem:SEDplusSEDandSEDtimesSED``,
``appen:lem:SEDplusConnandSEDtimesConn``, ``appen:lem:ConnplusConnandConntimesConn``)
is in :func:`sed_sum`, :func:`sed_product`, :func:`sed_plus_connected`,
:func:`sed_times_connected`, :func:`connected_product` and
:func:`connected_sum`: each returns the constant **as printed**, the constant
**derived here** (correct for every graph) and the **tight** constant on the
given graph (the exact supremum over all admissible ``X, Y``), and says whether
the printed one holds; :func:`algebra_counterexample` builds matrices that
break a false printed constant.

Modules: :mod:`.norms` (block norms with rigorous bounds), :mod:`.profile`
(profiles, frontier, fits), :mod:`.powers` (powers of ``A - BK`` with rounding
bounds, the SED of a controller's matrices) and :mod:`.algebra` (the SED
algebra).  Every public name is importable from the package,
``netlqr_theory.sed.<name>``.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.graphs import line
>>> g = line(5)
>>> X = 0.5 ** g.dist                      # exactly (1, 0.5)-SED
>>> p = decay_profile(X, g)
>>> p.max_norm
(1.0, 0.5, 0.25, 0.125, 0.0625)
>>> p.frontier(0.5), p.frontier(0.25)
(1.0, 16.0)
>>> fit = sed_fit(X, g)
>>> (round(fit.c, 12), round(fit.gamma, 12))
(1.0, 0.5)
"""
from __future__ import annotations

from .algebra import (OMEGA, AlgebraConstant, AlgebraResult, algebra_counterexample, connected_product,
                      connected_sum, sed_plus_connected, sed_product, sed_sum, sed_times_connected)
from .norms import block_norm_bounds
from .powers import ARB_ERROR_MAX_ENTRIES, closed_loop_error, closed_loop_powers, controller_sed, power_sed, sparse_operand
from .profile import (EXACT, Accuracy, DecayProfile, SEDFit, decay_profile, envelope_fit, is_sed, local_decay_profile, local_sed_fit,
                      sed_constant, sed_fit)

__all__ = [
    "Accuracy", "EXACT", "DecayProfile", "SEDFit", "AlgebraConstant", "AlgebraResult", "OMEGA",
    "block_norm_bounds", "decay_profile", "local_decay_profile", "sed_constant", "is_sed",
    "envelope_fit", "sed_fit", "local_sed_fit", "controller_sed", "closed_loop_error", "closed_loop_powers", "power_sed",
    "sed_sum", "sed_product", "sed_plus_connected", "sed_times_connected", "connected_product",
    "connected_sum", "algebra_counterexample", "sparse_operand", "ARB_ERROR_MAX_ENTRIES",
]
