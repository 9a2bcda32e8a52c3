"""The records of a run for :mod:`.trajectory`: each iterate's ``K``-dependent scalars.

:func:`~netlqr_theory.bounds.trajectory.check_trajectory` needs, at every iterate ``K(t)``, the
scalars of :data:`.primitives.PRIMITIVES` that depend on ``K``; the others are those of ``K(0)``.
:func:`k_values` computes them by the expressions of :func:`.primitives` (spectral norms by
:func:`norm2_eigh`, about half the cost of an SVD), :func:`fast_primitives` assembles a
:class:`.primitives.Primitives` from them, and :class:`TrajectoryRecorder` keeps them along a run
of :func:`~netlqr_theory.algorithm.run_algorithm` from the run's own evaluation (no Lyapunov
solve).  Floating point, uncertified.  :class:`TheoremStepSizeCheck` is the other step-size check
of :mod:`netlqr_theory.bounds` for a run: the condition itself, every ``every`` iterates.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import lqr
from ..system import NetworkedSystem
from ..validate import check_int
from .primitives import UNCERTIFIED, Primitives, check_range, norm2


def fast_primitives(system: NetworkedSystem, K: np.ndarray, ev: Any, p0: Primitives, r: float,
                     values_K: dict | None = None) -> Primitives:
    """:func:`.primitives` at ``K`` (uncertified) reusing every ``K``-independent scalar of ``p0``.

    The ``K``-dependent values are computed by the same expressions as in
    :func:`.primitives` (equal up to a few units of rounding in the spectral norms), or taken from
    ``values_K`` (a :class:`TrajectoryRecorder` record; ``ev`` may then be ``None``).
    """
    if values_K is None:
        values_K = k_values(system, K, ev.closed_loop, ev.P, ev.gradient, ev.cost, p0.values["mu"], r)
    values = dict(p0.values)
    values.update(values_K)
    balls = {k: None for k in values}
    reasons = {k: f"{UNCERTIFIED}: certification not requested" for k in values}
    return Primitives(values, balls, reasons, p0.d, p0.n, r, K, ev, p0.evaluation0, p0.optimal, False, {})


class TrajectoryRecorder:
    """A step-size check for :func:`~netlqr_theory.algorithm.run_algorithm` that keeps, at every iterate, the
    ``K``-dependent scalars :func:`~netlqr_theory.bounds.trajectory.check_trajectory` needs, from the run's own evaluation (no Lyapunov solve).

    Pass it as ``run_algorithm(..., step_size_check=recorder, keep_every=1)`` and then
    ``check_trajectory(..., records=recorder)`` (:mod:`.trajectory`): the iterates it recorded are checked without evaluating
    them again (the last iterate, after the final step, is evaluated there).  It records
    ``C``, ``||A - BK||``, ``||P grad||``, ``||P grad||_F``, ``||grad - P grad||_F``,
    ``||R + B^T P_K B||``, ``||B^T P_K A||`` and ``||R + (C/mu) B^T B||`` (the same expressions as
    :func:`.primitives`) and returns an undecided verdict.  It switches off the run's modal fast path
    (only a plain :class:`~netlqr_theory.algorithm.MeasuredSmoothnessCheck` keeps it): use it where that
    path does not apply (``kappa`` or ``r`` below the diameter).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.algorithm import run_algorithm
    >>> sys = paper_system("line", n=5, sigma0=0.2)
    >>> rec = TrajectoryRecorder(sys, r=1)
    >>> run = run_algorithm(sys, kappa=1, r=1, eta=1e-3, T=3, keep_every=1, step_size_check=rec)
    >>> sorted(rec.records)
    [0, 1, 2]
    """

    def __init__(self, system: NetworkedSystem, *, r: float) -> None:
        from .primitives import extreme_eigenvalues

        self.system = system
        self.r = check_range(r, "r")
        self.mu = extreme_eigenvalues(system.Psi)[0]
        self.records: dict[int, dict[str, float]] = {}

    def __call__(self, t: int, K: np.ndarray, evaluation: Any, eta: float):
        from ..algorithm import StepSizeVerdict

        self.records[int(t)] = k_values(self.system, np.asarray(K, float), lqr.closed_loop(self.system, K),
                                         evaluation.P, evaluation.gradient, float(evaluation.cost), self.mu, self.r)
        return StepSizeVerdict(None, float("nan"))


class TheoremStepSizeCheck:
    """A step-size check for :func:`~netlqr_theory.algorithm.run_algorithm`: ``condition:stepsizecondition``
    itself, from :func:`netlqr_theory.bounds.theorem_constants`.

    Evaluated every ``every`` iterates (the constants cost far more than a step)
    and undecided (``None``) in between.  ``bound`` is the minimum of the six
    terms under ``reading``; ``ok`` is :meth:`netlqr_theory.bounds.StepSize.admits`.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.algorithm import run_algorithm
    >>> sys = paper_system("line", n=5, sigma0=0.2)
    >>> run = run_algorithm(sys, kappa=2, r=2, eta=1e-3, T=3,
    ...                     step_size_check=TheoremStepSizeCheck(sys, r=2, kappa=2, every=2))
    >>> run.step_size_ok[1]
    np.int8(-1)
    """

    def __init__(self, system: NetworkedSystem, *, r: float, kappa: float, reading: str = "derived",
                 every: int = 100, certify: bool = False) -> None:
        every = check_int(every, "every", minimum=1)
        self.system, self.r, self.kappa = system, float(r), float(kappa)
        self.reading, self.every, self.certify = reading, int(every), bool(certify)
        self._opt = None

    def __call__(self, t: int, K: np.ndarray, evaluation: Any, eta: float):
        from ..algorithm import StepSizeVerdict
        from .constants import theorem_constants

        if t % self.every:
            return StepSizeVerdict(None, float("nan"))
        if self._opt is None:
            self._opt = lqr.optimal_controller(self.system)
        tc = theorem_constants(self.system, K, r=self.r, kappa=self.kappa, eta=eta, optimal=self._opt,
                                      certify=self.certify, oracle=False)
        step = tc.step_size[self.reading]
        return StepSizeVerdict(step.admits(eta), float(step.value.value))


def norm2_eigh(M: np.ndarray, *, psd: bool = False) -> float:
    """The spectral norm by the largest eigenvalue of ``M`` (``psd``) or of its Gram matrix, scaled to avoid
    overflow: the same number as :func:`.primitives.norm2` up to a few units of rounding, at about half the
    cost of an SVD (diagonal and large matrices go to :func:`.primitives.norm2`)."""
    M = np.asarray(M, float)
    if M.size == 0 or max(M.shape) > 600 or (M.shape[0] == M.shape[1] and not np.any(M - np.diag(np.diag(M)))):
        return norm2(M)
    m = float(np.max(np.abs(M)))
    if m == 0.0 or not math.isfinite(m):
        return norm2(M)
    from scipy.linalg import eigh

    X = M / m
    if not psd:
        X = X.T @ X if X.shape[1] <= X.shape[0] else X @ X.T
    k = X.shape[0]
    lam = float(eigh(X, eigvals_only=True, subset_by_index=[k - 1, k - 1], check_finite=False)[0])
    return m * (max(lam, 0.0) if psd else math.sqrt(max(lam, 0.0)))


def k_values(system: NetworkedSystem, K: np.ndarray, F: np.ndarray, P: np.ndarray, G: np.ndarray, cost: float,
              mu: float, r: float) -> dict[str, float]:
    """The ``K``-dependent scalars of :data:`.primitives.PRIMITIVES` (the expressions of :func:`.primitives`;
    spectral norms by :func:`norm2_eigh`)."""
    A, B, R = system.A, system.B, system.R
    Gp = system.project(G, r)
    return {
        "C": cost,
        "norm_AK": norm2_eigh(F),
        "grad_proj_2": norm2_eigh(Gp),
        "grad_proj_F": float(np.linalg.norm(Gp)),
        "grad_out_F": float(np.linalg.norm(G - Gp)),
        "norm_RK": norm2_eigh(R + B.T @ P @ B, psd=True),          # R > 0, B^T P_K B >= 0
        "norm_BPA": norm2_eigh(B.T @ P @ A),
        "norm_Rc": norm2_eigh(R + (cost / mu) * (B.T @ B), psd=True),
    }


__all__ = ["TheoremStepSizeCheck", "TrajectoryRecorder", "fast_primitives", "k_values", "norm2_eigh"]
