"""The sparse certified engine: LQR quantities of large networks from truncated sparse matrices.

Public API: :func:`sparse_certified_evaluation` (:class:`SparseCertifiedEvaluation`,
:class:`SparseSettings`), :func:`stein_bound`, :func:`sparse_optimal_controller`,
:func:`choose_engine`, :func:`certified_evaluation_auto`, :func:`sparse_paper_system`,
:func:`local_localized_gradient` and :func:`run_local_algorithm`.
See ``docs/theory/sparse_certification.md``.
"""
from __future__ import annotations

from .evaluation import SparseCertifiedEvaluation, SparseMatrixEnclosure, SparseSettings, sparse_certified_evaluation
from .stein import SteinBound, stein_bound

__all__ = ["SparseCertifiedEvaluation", "SparseMatrixEnclosure", "SparseSettings", "sparse_certified_evaluation",
           "SteinBound", "stein_bound"]
