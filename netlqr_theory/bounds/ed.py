"""The Exponential Decay inputs of the theorem: ``C``, ``rho`` and ``L_i``.

``lem:gradient_approximation`` (b) bounds the error of agent ``i``'s localized
gradient by ``C L_i rho^(kappa+1)`` *assuming*
``E_{x ~ nu_K, u ~ pi_K} ||grad_{K_i} log pi_{K_i}(u_i | x_{N_i^r})|| <= L_i``.
These three numbers enter the third term of ``condition:stepsizecondition``,
``condition:kappa low limit`` and ``result:performance of C(K(T))`` only through
the product ``sqrt(d) C sum_i L_i rho^(kappa+1)`` (the bound on
``||K'' - K'|| / eta`` of ``appen:equ:K'-K''``).

``L_i`` of the Gaussian policy (derived here).  With
``pi_{K_i}(. | x) = N(-K_i x_{N_i^r}, sigma0^2 I)`` and ``u_i = -K_i x + sigma0 w``,
``w ~ N(0, I_{d_u^i})`` independent of ``x``,

    grad_{K_i} log pi = -(u_i + K_i x) x^T / sigma0^2 = -(1 / sigma0) w x_{N_i^r}^T,

a rank-one matrix whose spectral and Frobenius norms are ``||w|| ||x|| / sigma0``.
Hence the smallest admissible ``L_i`` is

    L_i = E||w|| E||x_{N_i^r}|| / sigma0,
    E||w|| = sqrt(2) Gamma((k+1)/2) / Gamma(k/2)  (k = d_u^i),
    x_{N_i^r} ~ N(0, [Xi_K]_{N_i^r, N_i^r}).

It scales like ``1 / sigma0`` and is infinite at ``sigma0 = 0``: for the
paper's own set-up (deterministic policy, ``sigma0`` not stated, Psi = 0.5 I)
the hypothesis of ``lem:gradient_approximation`` (b) holds for no finite
``L_i``, and every term that multiplies ``L_i`` is vacuous.

Defaults for ``C`` and ``rho``.  ``rho`` defaults to the walk-count decay rate
of ``tab:theoretical_bound`` for the graph's family (line and cycle
``e^{-1/2}``, f-ary tree ``e^{-1} f^{-1/2}``, grid ``e^{-1}``); ``C`` defaults to
the smallest constant for which ``lem:gradient_approximation`` (b) holds at
``K`` for every agent and every ``kappa = 0, ..., diam - 1`` with that ``rho``
(a fit from the exact localized gradient errors, a lower bound on any uniform
constant).  Both can be given explicitly (for example the fit of
:mod:`netlqr_theory.decay`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import lqr
from ..decay import gradient_error_profile
from ..display import summary_repr
from ..errors import InputError
from ..system import NetworkedSystem
from ..validate import check_real, options_of
from .primitives import check_range, controller

#: Decay rates of ``tab:theoretical_bound`` by graph family.
TABLE_RHO = {
    "line": math.exp(-0.5),
    "cycle": math.exp(-0.5),
    "grid": math.exp(-1.0),
}


def table_rho(system: NetworkedSystem) -> float | None:
    """The ``rho`` column of ``tab:theoretical_bound`` for the system's graph family (``None`` if none).

    >>> from netlqr_theory.examples import paper_system
    >>> round(table_rho(paper_system("grid", n=3)), 6)
    0.367879
    """
    fam = system.graph.family
    if fam in TABLE_RHO:
        return TABLE_RHO[fam]
    if fam == "tree":
        return math.exp(-1.0) / math.sqrt(system.graph.params["f"])
    return None


def expected_gaussian_norm(S: np.ndarray) -> float:
    """``E||x||`` for ``x ~ N(0, S)`` (``S`` symmetric positive semidefinite).

    With ``Y = ||x||^2 = sum_k lambda_k z_k^2``,
    ``E sqrt(Y) = (1 / (2 sqrt(pi))) int_0^inf (1 - E e^{-tY}) t^{-3/2} dt`` and
    ``E e^{-tY} = prod_k (1 + 2 t lambda_k)^{-1/2}``; the integral is evaluated
    by adaptive quadrature in ``log t``.

    >>> import numpy as np
    >>> bool(np.isclose(expected_gaussian_norm(np.array([[4.0]])), 2 * np.sqrt(2 / np.pi)))
    True
    >>> bool(np.isclose(expected_gaussian_norm(np.eye(2)), np.sqrt(np.pi / 2)))
    True
    """
    from scipy.integrate import quad

    lam = np.clip(np.linalg.eigvalsh(np.atleast_2d(np.asarray(S, float))), 0.0, None)
    tot = float(lam.sum())
    if tot == 0.0:
        return 0.0
    lam = lam / tot

    def g(u: float) -> float:
        t = math.exp(u)
        return -math.expm1(-0.5 * float(np.log1p(2.0 * t * lam).sum())) * math.exp(-0.5 * u)

    val = 0.0
    for a, b in ((-60.0, -5.0), (-5.0, 5.0), (5.0, 60.0)):
        val += quad(g, a, b, limit=200, epsabs=0.0, epsrel=1e-12)[0]
    return math.sqrt(tot) * val / (2.0 * math.sqrt(math.pi))


def expected_chi(k: int) -> float:
    """``E||w||`` for ``w ~ N(0, I_k)``: ``sqrt(2) Gamma((k+1)/2) / Gamma(k/2)``.

    >>> round(expected_chi(1), 12) == round(math.sqrt(2 / math.pi), 12)
    True
    """
    return math.sqrt(2.0) * math.exp(math.lgamma((k + 1) / 2.0) - math.lgamma(k / 2.0))


def policy_score_bounds(system: NetworkedSystem, K: Any = None, *, r: float,
                        sigma0: float | None = None, Xi: np.ndarray | None = None) -> np.ndarray:
    """``L_i = E||grad_{K_i} log pi_{K_i}(u_i | x_{N_i^r})||`` for every agent (derived here).

    ``L_i = E||w|| E||x_{N_i^r}|| / sigma0`` with ``x ~ nu_K = N(0, Xi_K)``
    (``lem:gradient_approximation``; see the module docstring).  ``+inf`` for
    every agent when ``sigma0 = 0``.

    Parameters
    ----------
    system : NetworkedSystem
    K : array, optional
        Stabilizing controller (default ``K0``).
    r : float
        Control range (the columns of ``K_i`` are the states of ``N_i^r``).
    sigma0 : float, optional
        Policy noise (default ``system.sigma0``).
    Xi : array, optional
        ``Xi_K`` if already computed.

    Returns
    -------
    ndarray (n,)

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=4, sigma0=0.5)
    >>> L = policy_score_bounds(sys, r=0)
    >>> Xi = np.linalg.inv(np.eye(4) - sys.A @ sys.A) * 0.5   # Xi_0 for symmetric A
    >>> bool(np.allclose(L, np.sqrt(2 / np.pi) * np.sqrt(2 * np.diag(Xi) / np.pi) / 0.5))
    True
    >>> bool(np.isinf(policy_score_bounds(paper_system("line", n=4), r=0)).all())
    True
    """
    r = check_range(r, "r")
    s0 = system.sigma0 if sigma0 is None else check_real(sigma0, "sigma0", minimum=0.0)
    if s0 == 0.0:
        return np.full(system.n, np.inf)
    if Xi is None:
        Xi = lqr.evaluate(system, controller(system, K)).Xi
    part = system.partition
    within = system.graph.within(r)
    out = np.empty(system.n)
    for i in range(system.n):
        idx = part.x_index(np.flatnonzero(within[i]))
        out[i] = expected_chi(part.u[i]) * expected_gaussian_norm(Xi[np.ix_(idx, idx)]) / s0
    return out


@dataclass(frozen=True)
class EDConstants:
    """The Exponential Decay inputs ``(C, rho, L_1..L_n)`` of ``lem:gradient_approximation`` (b).

    Attributes
    ----------
    C : float or None
        The constant ``C`` (``None``: not available, every term using it is undefined).
    rho : float or None
        The decay rate ``rho in (0, 1)``.
    L : tuple of float
        ``L_i`` per agent (``inf`` at ``sigma0 = 0``).
    sigma0 : float
    source_C, source_rho, source_L : str
        Where each came from ("given", "tab:theoretical_bound", "fitted at K", ...).
    source : str
        The source of the pair (``"table"``, ``"walks"``, ``"fitted"``, ``"given"``; see
        :mod:`netlqr_theory.bounds.ed_sources`), ``""`` when mixed or not named.
    """

    __repr__ = summary_repr

    C: float | None
    rho: float | None
    L: tuple[float, ...]
    sigma0: float
    source_C: str
    source_rho: str
    source_L: str
    source: str = ""

    @property
    def sum_L(self) -> float:
        """``sum_i L_i``."""
        return float(np.sum(self.L))

    @property
    def finite(self) -> bool:
        """Whether ``C sum_i L_i`` is a finite number (the terms that use it are meaningful)."""
        return (self.C is not None and self.rho is not None and math.isfinite(self.sum_L)
                and math.isfinite(self.C))

    def status(self) -> str:
        """Why the ED-dependent terms are or are not usable."""
        if not math.isfinite(self.sum_L):
            return ("vacuous: sigma0 = 0, so E||grad log pi|| is infinite and no finite L_i satisfies "
                    "the hypothesis of lem:gradient_approximation (b)")
        if self.C is None:
            return f"undefined: the ED constant C is not available ({self.source_C})"
        if self.rho is None:
            return f"undefined: the decay rate rho is not available ({self.source_rho})"
        return "ok"

    def error_bound(self, d: int, kappa: float) -> float:
        """``sqrt(d) C sum_i L_i rho^(kappa+1)``, the bound on ``||K'' - K'|| / eta`` (``appen:equ:K'-K''``)."""
        if not self.finite:
            return math.inf if not math.isfinite(self.sum_L) else math.nan
        return math.sqrt(d) * self.C * self.sum_L * self.rho ** (kappa + 1)


@dataclass(frozen=True, eq=False)
class GivenED:
    """The ED inputs given instead of their defaults (:func:`ed_constants`).

    Attributes
    ----------
    C, rho : float, optional
        The ED constant and rate (for example the fit of the decay module).
    L : array (n,), optional
        The score bounds ``L_i``.
    sigma0 : float, optional
        Policy noise (default ``system.sigma0``).
    """

    C: float | None = None
    rho: float | None = None
    L: Any = None
    sigma0: float | None = None


def ed_constants(system: NetworkedSystem, K: Any = None, given: GivenED | None = None, *, r: float,
                 evaluation: lqr.Evaluation | None = None, fit_kappas: Any = None, **fields: Any) -> EDConstants:
    """Resolve the ED inputs, with documented defaults (see the module docstring).

    Parameters
    ----------
    system : NetworkedSystem
    K : array, optional
        Controller at which ``L_i`` and the default ``C`` are evaluated (default ``K0``).
    given : GivenED, optional
        ``C``, ``rho``, ``L``, ``sigma0`` given instead of their defaults; its fields may be given one by
        one (``C=2.0, rho=0.5``).
    r : float
        Control range.
    evaluation : optional
        The evaluation of ``K`` (reused).
    fit_kappas : sequence of int, optional
        The ``kappa`` values of the default fit of ``C`` (default ``0, ..., diam - 1``).

    Returns
    -------
    EDConstants

    Raises
    ------
    InputError
        If ``rho`` is not in ``(0, 1)`` or ``C`` is negative.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> ed = ed_constants(paper_system("grid", n=3), r=1)
    >>> ed.status().startswith("vacuous")
    True
    >>> ed2 = ed_constants(paper_system("grid", n=3, sigma0=0.1), r=1)
    >>> bool(ed2.finite and 0 < ed2.rho < 1)
    True
    """
    g = options_of(GivenED, given, fields)
    C, rho, L = g.C, g.rho, g.L
    r = check_range(r, "r")
    K = controller(system, K)
    s0 = system.sigma0 if g.sigma0 is None else float(g.sigma0)
    if rho is not None:
        rho = check_real(rho, "rho", minimum=0.0, maximum=1.0, open_interval=True)
    if C is not None:
        C = check_real(C, "C", minimum=0.0)
    if rho is None:
        rho_v, src_rho = table_rho(system), "tab:theoretical_bound (graph family)"
        if rho_v is None:
            src_rho = "not available: the graph is not a family of tab:theoretical_bound; give rho"
    else:
        rho_v, src_rho = float(rho), "given"
    ev = evaluation if evaluation is not None else lqr.evaluate(system, K)
    if L is None:
        Lv = policy_score_bounds(system, K, r=r, sigma0=s0, Xi=ev.Xi)
        src_L = "E||grad log pi|| of the Gaussian policy (derived here)"
    else:
        Lv = np.asarray(L, float).reshape(-1)
        if Lv.shape != (system.n,) or not np.all(Lv >= 0):
            raise InputError(f"L must be n = {system.n} non-negative numbers", culprit="L")
        src_L = "given"
    if C is not None:
        C_v, src_C = float(C), "given"
    elif rho_v is None:
        C_v, src_C = None, "not fitted: rho is not available"
    elif not np.all(np.isfinite(Lv)):
        C_v, src_C = None, "not fitted: L_i is infinite (sigma0 = 0)"
    else:
        C_v, src_C = fit_C(system, K, r=r, rho=rho_v, L=Lv, kappas=fit_kappas)
    pair = "given" if (C is not None and rho is not None) else ("table" if rho is None and rho_v is not None else "")
    return EDConstants(C_v, rho_v, tuple(float(x) for x in Lv), s0, src_C, src_rho, src_L, pair)


def fit_C(system: NetworkedSystem, K: Any, *, r: float, rho: float, L: np.ndarray,
          kappas: Any = None) -> tuple[float | None, str]:
    """Smallest ``C`` with ``||h_i(K) - [P grad C(K)]_i||_F <= C L_i rho^(kappa+1)`` for every agent ``i``
    and every ``kappa`` in ``kappas`` (default ``0, ..., diam - 1``): ``lem:gradient_approximation`` (b)
    at ``K``, with the errors of :func:`netlqr_theory.decay.gradient_error_profile`.

    Returns ``(C, source)``; ``(None, reason)`` when the localized gradient is not available.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=4, sigma0=0.2)
    >>> C, src = fit_C(sys, sys.K0, r=1, rho=0.5, L=np.ones(4), kappas=[0, 1])
    >>> C > 0 and src.startswith("fitted at K")
    True
    """
    diam = system.graph.diameter
    top = int(diam) if math.isfinite(diam) else system.n
    kap = tuple(range(0, max(top, 1))) if kappas is None else tuple(sorted({int(k) for k in kappas}))
    prof = gradient_error_profile(system, K, kappas=kap, r=r)
    errs = np.asarray(prof.errors, float)
    best = 0.0
    for c, kappa in enumerate(prof.kappas):
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(errs[:, c] > 0, errs[:, c] / (L * rho ** (kappa + 1)), 0.0)
        best = max(best, float(np.max(ratio)))
    return best, (f"fitted at K: max over agents and kappa in {list(prof.kappas)} "
                  "(a lower bound on a uniform C)")


__all__ = ["EDConstants", "GivenED", "ed_constants", "policy_score_bounds", "expected_gaussian_norm", "expected_chi",
           "table_rho", "fit_C", "TABLE_RHO"]
