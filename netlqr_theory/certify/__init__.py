"""Certified enclosures: every reported number with a proof, or "undecided" with a reason.

Two layers.  :mod:`.fast` bounds floating-point rounding errors rigorously
(midpoint-radius and norm-ball matrices, Rump's ``isspd``) and is cheap enough
for every iterate; :mod:`.arb` redoes residuals in python-flint ball arithmetic
where the fast path is too loose and for the report numbers.  Results are
:class:`Enclosure` objects whose comparisons are three-valued (True / False / None).

Public API: :class:`Enclosure`, :func:`min_eigenvalue`, :func:`max_eigenvalue`,
:func:`spectral_norm`, :func:`is_positive_definite`, :func:`is_psd`,
:func:`certify_stability` (:class:`StabilityCertificate`),
:func:`spectral_radius_enclosure`, :func:`lyapunov_enclosure`
(:class:`MatrixEnclosure`), :func:`certified_evaluation`
(:class:`CertifiedEvaluation`), :func:`optimal_cost_bracket`, and the report
hook ``netlqr_theory.certify.section:enclose_report``.

See ``docs/theory/certification.md`` for the methods, the assumptions (IEEE
binary64, round to nearest, no Strassen-type products on the fast path) and
what "certified" means in the ``netlqr verify`` report.

>>> import numpy as np
>>> from netlqr_theory.certify import certify_stability, is_psd
>>> certify_stability(np.array([[0.5, 2.0], [0.0, 0.5]])).stable, is_psd(np.eye(2))
(True, True)
"""
from __future__ import annotations

from .bracket import optimal_cost_bracket
from .enclosure import Enclosure, three_valued_and
from .evaluation import CertifiedEvaluation, certified_evaluation
from .lyapunov import MatrixEnclosure, lyapunov_enclosure
from .primitives import (StabilityCertificate, certify_stability, is_positive_definite, is_psd, max_eigenvalue,
                         min_eigenvalue, spectral_norm, spectral_radius_enclosure)

__all__ = ["Enclosure", "three_valued_and", "min_eigenvalue", "max_eigenvalue", "spectral_norm",
           "is_positive_definite", "is_psd", "StabilityCertificate", "certify_stability",
           "spectral_radius_enclosure", "MatrixEnclosure", "lyapunov_enclosure", "CertifiedEvaluation",
           "certified_evaluation", "optimal_cost_bracket"]
