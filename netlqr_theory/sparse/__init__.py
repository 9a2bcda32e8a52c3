"""The sparse certified engine: LQR quantities of large networks from truncated sparse matrices.

Public API: :func:`sparse_certified_evaluation` (:class:`SparseCertifiedEvaluation`,
:class:`SparseMatrixEnclosure`, :class:`SparseSettings`), :func:`stein_bound` (:class:`SteinBound`),
:func:`sparse_optimal_controller` (:class:`SparseOptimalController`), :func:`choose_engine` and
:func:`certified_evaluation_auto` (:class:`EngineChoice`, :class:`EngineResult`),
:func:`sparse_paper_system` and :func:`random_geometric_system`, :func:`local_localized_gradient`
and :func:`run_local_algorithm` (Algorithm 1 with local work per agent, optionally on Dask).
See ``docs/theory/sparse_certification.md``.

>>> from netlqr_theory.sparse import sparse_paper_system, sparse_certified_evaluation
>>> ce = sparse_certified_evaluation(sparse_paper_system("grid", n=40), r=1)
>>> ce.stable, ce.cost.rel_width < 1e-8, ce.gradient_pattern
(True, True, 'M^1')
"""
from __future__ import annotations

from .engine import EngineChoice, EngineResult, certified_evaluation_auto, choose_engine
from .evaluation import SparseCertifiedEvaluation, SparseMatrixEnclosure, SparseSettings, sparse_certified_evaluation
from .examples import random_geometric_system, sparse_paper_system
from .local import LocalAlgorithmRun, LocalGradient, local_localized_gradient, run_local_algorithm
from .optimal import SparseOptimalController, sparse_optimal_controller
from .stein import SteinBound, stein_bound

__all__ = ["SparseCertifiedEvaluation", "SparseMatrixEnclosure", "SparseSettings", "sparse_certified_evaluation",
           "SteinBound", "stein_bound", "SparseOptimalController", "sparse_optimal_controller", "EngineChoice",
           "EngineResult", "choose_engine", "certified_evaluation_auto", "sparse_paper_system",
           "random_geometric_system", "LocalGradient", "LocalAlgorithmRun", "local_localized_gradient",
           "run_local_algorithm"]
