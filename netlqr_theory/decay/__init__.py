"""The Exponential Decay Property and its sufficient conditions, checked on controllers.

What is checked (each as printed, readings kept apart; see
``docs/theory/exponential_decay.md``):

* ``lem:conditionsForLQR1`` (:func:`lemma1_check`): over ``t = 1..t_max`` and
  every ``j`` and ``i, i'`` at ``kappa`` and ``kappa + 1`` hops of ``j``, the
  smallest ``rho`` with ``||[(A-BK)^t]_i'j|| <= rho ||[(A-BK)^t]_ij||``, or a
  certified witness ``(t, j, i, i', both norms)`` that no ``rho < 1`` works.
* ``lem:conditionsForLQR2`` (:func:`lemma2_check`): the walk-count condition
  in ``G(r)`` with the constants of ``tab:theoretical_bound`` and with the
  tightest constants found (:mod:`netlqr_theory.walks`), and the
  interaction condition ``overline[A - BK] * D <= 1``.
* The property itself, measured directly (:func:`measure_ed`).  ``Q_K^i`` is
  quadratic, ``Q_K^i(z) = z^T H^i z + const`` with ``z = (x, u)``, so for
  ``z, z'`` equal on the coordinates of ``N_i^kappa``::

      |Q_K^i(z) - Q_K^i(z')| <= eps_i(kappa) ||z + z'||_2 ||z - z'||_2,
      eps_i(kappa) = || H^i[:, out_i(kappa)] ||_2,

  with ``out_i(kappa)`` the state and input coordinates of the agents outside
  ``N_i^kappa``; ``eps_i(kappa)`` is the smallest such constant (derived here).
* The localized gradient error ``||h_i(K) - grad_{K_i} C(K)||_F`` versus
  ``kappa`` (:func:`gradient_error_profile`, via
  :func:`netlqr_theory.localized.localized_gradient_errors`).

:func:`analyze_controller` runs all of them on one controller and
:func:`report_section` is the ``decay`` section of ``netlqr verify``; the pages
``docs/decay/<family>.md`` are written by :mod:`netlqr_theory.report.decay_docs`
(``python -m netlqr_theory.decay --docs docs/decay``, the command line of
:mod:`netlqr_theory.cli.docs_decay`).

Modules: :mod:`.lemma1`, :mod:`.lemma2`, :mod:`.measurement` (the ED
measurement, dense or with Lanczos operators), :mod:`.gradient` (the
gradient-error profile), :mod:`.analysis` (all checks on one controller),
:mod:`.section` (the report section) and :mod:`.common` (verdict words, argument checks, JSON values).  Every public
name is importable from the package, ``netlqr_theory.decay.<name>``.

Verdict words: ``"holds"``, ``"violated"``, ``"vacuous"`` (the hypotheses
fail, so a statement says nothing here), ``"inconclusive"``.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> s = paper_system("line", n=8)
>>> l1 = lemma1_check(s, s.K0, t_max=4)
>>> l1.verdict, l1.witness["t"], l1.witness["norm_i"]     # [A]_jj = 0 < [A]_i'j
('violated', 1, 0.0)
"""
from __future__ import annotations

from .analysis import ControllerDecay, DecaySettings, SharedResults, analyze_controller, decay_controllers
from .common import LEMMA1_READINGS, VERDICTS
from .gradient import TRUNCATION, GradientErrorProfile, gradient_error_profile
from .lemma1 import Lemma1Check, lemma1_check
from .lemma2 import ConditionCheck, Lemma2Check, control_range, lemma2_check
from .measurement import (ED_BATCH, ED_DENSE_MAX, ED_LANCZOS_TOL, NOISE_FLOOR, NORMALIZATION, EDMeasurement,
                          LARGE_SYSTEM, fit_agents, fitted_decay, measure_ed, out_coordinates, q_dependence,
                          representative_agents)
from .section import SECTION_DEFAULTS, decay_section, report_section, section_settings

__all__ = [
    "VERDICTS", "LEMMA1_READINGS", "Lemma1Check", "lemma1_check", "ConditionCheck", "Lemma2Check",
    "lemma2_check", "EDMeasurement", "q_dependence", "measure_ed", "GradientErrorProfile",
    "gradient_error_profile", "ControllerDecay", "analyze_controller", "decay_controllers",
    "representative_agents", "report_section", "control_range", "out_coordinates",
    "NOISE_FLOOR", "NORMALIZATION", "TRUNCATION", "ED_DENSE_MAX", "ED_LANCZOS_TOL", "ED_BATCH", "SECTION_DEFAULTS",
    "LARGE_SYSTEM", "decay_section", "fitted_decay", "fit_agents", "DecaySettings", "SharedResults",
    "section_settings",
]
