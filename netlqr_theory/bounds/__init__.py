"""The constants of ``theorem:main theorem``: step size, L-bar, kappa, T and the final bound.

For a system, a controller ``K`` (default ``K0``), a control range ``r`` and a
communication range ``kappa``:

* :func:`theorem_constants` -- everything at once (:class:`TheoremConstants`):
  the six terms of ``condition:stepsizecondition`` (``xi_perturbation``,
  ``convergence``, ``K2_stabilizing``, ``K1_stabilizing`` = ``1/L-bar``,
  ``descent``, ``one``), their minimum and the binding term, ``L-bar``
  (``equ:bar L``), ``Upsilon``, ``E(.)``, ``zeta``, ``f_1^1..f_1^3``,
  ``varpi_0..2``, the lower limit on ``kappa`` (``condition:kappa low limit``),
  ``T`` (``condition:T condition``) and the bound of ``result:performance of C(K(T))``,
  each under the readings of :data:`READINGS`;
* :func:`ed_constants` -- the Exponential Decay inputs ``C``, ``rho``, ``L_i``
  (``L_i`` of the Gaussian policy is infinite at ``sigma0 = 0``);
* :mod:`.empirical` -- the true restricted Hessian norm, the largest stable and
  descent steps, actual one-step descent and the actual final gap;
* :class:`BoundsSettings` / :func:`check_settings` -- the user's ``kappa, r, eta, T, epsilon``
  and ED source, validated once for every entry point (:mod:`.settings`);
* :func:`resolve_ed` -- the ED constants from ``table`` / ``walks`` / ``fitted`` / ``given``
  for any graph (:mod:`.ed_sources`);
* :func:`bounds_section` -- the ``bounds`` section of ``netlqr verify`` (plain inputs);
* :func:`bounds_table` -- the paper-ready table of ``netlqr table bounds``.

Derivations: ``docs/theory/step_size.md``, ``smoothness.md``,
``kappa_lower_limit.md``, ``T_and_performance.md``, ``supplementary_constants.md``.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory import bounds
>>> sys = paper_system("grid", n=3, sigma0=0.1)
>>> tc = bounds.theorem_constants(sys, r=1, kappa=1, certify=False)
>>> s = tc.step_size["derived"]
>>> s.binding in bounds.TERMS and s.value.value == min(t.value for t in s.terms.values())
True
"""
from __future__ import annotations

from .constants import (L_BAR_READINGS, READINGS, TERM_PURPOSE, TERMS, StepSize, TheoremConstants,
                        gradient_error, gradient_sed_constant, oracle_kappa_min, theorem_constants)
from .ed import EDConstants, ed_constants, expected_gaussian_norm, policy_score_bounds, table_rho
from .empirical import (EmpiricalSmoothness, FinalGap, HessianNorm, OneStep, empirical_smoothness, final_gap,
                        hessian_vector_product, largest_descent_step, largest_stable_step, one_step_descent,
                        restricted_hessian_norm)
from .primitives import PRIMITIVES, Primitives, at_range, primitives
from .section import bounds_section, simulation_comparison
from .settings import ED_SOURCES, BoundsSettings, check_settings
from .ed_sources import ResolvedED, resolve_ed, resolve_source, walk_potential_bound, walk_rate
from .table import DEFAULT_COLUMNS, TABLE_COLUMNS, bounds_table
from .trajectory_records import TheoremStepSizeCheck, TrajectoryRecorder

__all__ = [
    "TERMS", "TERM_PURPOSE", "READINGS", "L_BAR_READINGS", "StepSize", "TheoremConstants",
    "theorem_constants", "gradient_error", "gradient_sed_constant", "oracle_kappa_min",
    "EDConstants", "ed_constants", "expected_gaussian_norm", "policy_score_bounds", "table_rho",
    "EmpiricalSmoothness", "FinalGap", "HessianNorm", "OneStep", "empirical_smoothness", "final_gap",
    "hessian_vector_product", "largest_descent_step", "largest_stable_step", "one_step_descent",
    "restricted_hessian_norm",
    "PRIMITIVES", "Primitives", "at_range", "primitives",
    "bounds_section", "simulation_comparison", "TABLE_COLUMNS", "DEFAULT_COLUMNS", "bounds_table",
    "TheoremStepSizeCheck", "TrajectoryRecorder",
    "BoundsSettings", "check_settings", "ED_SOURCES", "ResolvedED", "resolve_ed", "resolve_source",
    "walk_potential_bound", "walk_rate",
]
