"""Which engine certifies a controller: the dense one (``netlqr_theory.certify``) or the sparse one.

Rules, in order (each choice carries its reason):

1. ``engine="dense"`` or ``"sparse"``: as asked (a sparse-held system is densified for the dense
   engine only up to :data:`DENSE_MAX_DIM` coordinates; beyond, an :class:`InputError`).
2. ``"auto"`` on a system holding sparse operators: sparse (the dense matrices were never formed).
3. ``"auto"`` with fewer than :data:`SPARSE_MIN_AGENTS` agents: dense (below the measured crossover,
   ``benchmarks/bench_scale.py``).
4. ``"auto"`` otherwise: a floating estimate of ``rho(A - BK)`` (ARPACK on the sparse closed loop);
   above :data:`RHO_DENSE` the truncated matrices are effectively dense and the dense engine is used,
   else the sparse one.  If the sparse engine then declines (fill above its budget), the dense one runs.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> choose_engine(paper_system("grid", n=10)).engine
'dense'
>>> from netlqr_theory.sparse.examples import sparse_paper_system
>>> c = choose_engine(sparse_paper_system("grid", n=10))
>>> c.engine, "sparse operators" in c.reason
('sparse', True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from ..system import NetworkedSystem
from ..system_sparse import DENSE_MAX_DIM, dense_copy
from .data import sparse_data
from .evaluation import SparseSettings, closed_loop, sparse_certified_evaluation
from .matrices import as_csr

#: Agents from which ``engine="auto"`` prefers the sparse engine on a dense-held system.  Measured on
#: the paper's grid at ``K0 = 0``, one BLAS thread, certified ``C(K0)``: at 900 agents the sparse engine
#: declines (``P~`` 30 % full), at 1,600 it takes 3.0 s against 4.6 s dense, at 2,500 3.8 s against
#: 18.3 s (``benchmarks/bench_scale.py --compare 50``; ``docs/theory/sparse_certification.md``).
SPARSE_MIN_AGENTS = 1600
#: Above this floating ``rho(A - BK)`` the truncated matrices are effectively dense (issue 24's probe:
#: at 0.95 the 10^4-agent P took 293 s; at 2,500 agents the sparse path lost, P 87 % full).
RHO_DENSE = 0.97

ENGINES = ("auto", "dense", "sparse")


@dataclass(frozen=True)
class EngineChoice:
    """The engine chosen and why."""

    engine: str
    reason: str
    rho_estimate: float | None = None


def rho_estimate(system: NetworkedSystem, K: Any = None) -> float:
    """A floating estimate of ``rho(A - B K)`` from the sparse closed loop (ARPACK; not certified)."""
    data = sparse_data(system)
    F, _, _ = closed_loop(data, as_csr(system.K0 if K is None else K))
    if F.shape[0] <= 200:
        return float(np.abs(np.linalg.eigvals(F.toarray())).max()) if F.shape[0] else 0.0
    from scipy.sparse.linalg import ArpackNoConvergence, eigs

    try:
        v = eigs(F, k=1, which="LM", tol=1e-4, maxiter=2000, return_eigenvectors=False)
        return float(np.abs(v).max())
    except ArpackNoConvergence as exc:
        vals = exc.eigenvalues
        return float(np.abs(vals).max()) if len(vals) else math.nan


def choose_engine(system: NetworkedSystem, K: Any = None, engine: str = "auto") -> EngineChoice:
    """Pick the engine for certifying ``K`` on ``system`` (module docstring)."""
    if engine not in ENGINES:
        raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}", culprit="engine")
    if engine == "dense":
        if system.is_sparse and system.d_x > DENSE_MAX_DIM:
            raise InputError(f"the dense engine needs the d_x x d_x matrices: d_x = {system.d_x} > {DENSE_MAX_DIM} "
                             "for a system given by sparse operators; use engine='sparse'", culprit="engine")
        return EngineChoice("dense", "requested")
    if engine == "sparse":
        return EngineChoice("sparse", "requested")
    if system.is_sparse:
        return EngineChoice("sparse", "the system holds sparse operators (no dense matrix was formed)")
    if system.n < SPARSE_MIN_AGENTS:
        return EngineChoice("dense", f"{system.n} agents, below the measured crossover of {SPARSE_MIN_AGENTS} where "
                                     "the sparse engine wins")
    rho = rho_estimate(system, K)
    if not rho < RHO_DENSE:
        return EngineChoice("dense", f"rho(A - B K) ~ {rho:.4g} >= {RHO_DENSE}: the truncated P_K and Xi_K would be "
                                     "effectively dense", rho)
    return EngineChoice("sparse", f"{system.n} agents >= {SPARSE_MIN_AGENTS} and rho(A - B K) ~ {rho:.4g} < {RHO_DENSE}",
                        rho)


def densified(system: NetworkedSystem) -> NetworkedSystem:
    """The same system with dense matrices (for the dense engine; at most :data:`DENSE_MAX_DIM` coordinates)."""
    return dense_copy(system)


@dataclass(frozen=True, eq=False)
class EngineResult:
    """A certified evaluation from either engine, with the choice that produced it.

    ``evaluation`` is a :class:`~netlqr_theory.certify.CertifiedEvaluation` (dense) or a
    :class:`~netlqr_theory.sparse.SparseCertifiedEvaluation`; both have ``stable``, ``rho``, ``cost``,
    ``P``, ``Xi`` and ``gradient`` with enclosures.
    """

    choice: EngineChoice
    evaluation: Any


def certified_evaluation_auto(system: NetworkedSystem, K: Any = None, *, engine: str = "auto",
                              settings: SparseSettings | None = None, r: float | None = None) -> EngineResult:
    """Certify ``K`` (default ``system.K0``) with the engine :func:`choose_engine` picks."""
    from ..certify import certified_evaluation

    choice = choose_engine(system, K, engine)
    if choice.engine == "sparse":
        ev = sparse_certified_evaluation(system, K, settings=settings, r=r)
        if ev.applicable or engine == "sparse" or system.is_sparse and system.d_x > DENSE_MAX_DIM:
            return EngineResult(choice, ev)
        choice = EngineChoice("dense", f"the sparse engine declined: {ev.reason}", choice.rho_estimate)
    dense = densified(system)
    Kd = dense.K0 if K is None else (K.toarray() if sp.issparse(K) else K)
    return EngineResult(choice, certified_evaluation(dense, Kd))


__all__ = ["EngineChoice", "EngineResult", "choose_engine", "certified_evaluation_auto", "rho_estimate", "densified",
           "SPARSE_MIN_AGENTS", "RHO_DENSE", "DENSE_MAX_DIM", "ENGINES"]
