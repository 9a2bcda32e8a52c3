"""Algorithm 1 (``alg:main``): distributed policy gradient with kappa-hop communication.

Every agent ``i`` holds the row block ``K_i`` of the controller (its inputs,
acting on the states of ``N_i^r``) and updates

    K_i(t) = K_i(t-1) - eta h_i(t-1),            t = 1, ..., T,

with a gradient estimate ``h_i`` built from what it hears within ``kappa`` hops.
Three estimators are provided (:data:`ESTIMATORS`):

``"localized"`` (default)
    ``h_i = P_{M^r}((1/n) sum_{j in N_i^kappa} grad_{K_i} C_j(K))``, the paper's
    ``hat h_i`` of ``lem:gradient_approximation`` when the truncated Q functions
    are exact (:mod:`netlqr_theory.localized`; why: ``docs/algorithm.md``).
``"surrogate"``
    The paper's left panel of ``fig: relative performance gap with kappa and r``:
    the exact projected gradient plus a Gaussian "approximation error".  The
    error scale is a stated law (:class:`SurrogateNoise`): by default its
    expected Frobenius norm is ``scale * rho^(kappa+1) * ||P_{M^r} grad C(K)||_F``
    with ``rho`` the walk table's ``rho`` of the graph family.
``"montecarlo"``
    Model-free: simulated trajectories of the stochastic policy
    ``u = -K x + sigma0 eps``; agent ``i`` multiplies its own score
    ``-eps_i x_{N_i^r}^T / sigma0`` by the truncated return of the local costs of
    ``N_i^kappa`` (:class:`MonteCarloGradient`; the footnote's "simple
    Monte-Carlo method").  Seeded and reproducible.

Each iteration records ``C(K(t))``, ``rho(A - B K(t))``, the estimator's error
``||h(t) - P_{M^r} grad C(K(t))||_F``, ``||P_{M^r} grad C(K(t))||_F`` and whether
``eta`` satisfied a step-size bound at that iterate (a pluggable check; the
default compares ``eta`` with ``1 / L_t`` for the measured secant smoothness
``L_t``).  An iterate that destabilizes stops the run with a status and a
message, not an exception.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.examples import paper_system
>>> sys = paper_system("cycle", n=8)
>>> run = run_algorithm(sys, kappa=2, r=3, eta=0.002, T=50)
>>> run.status, run.iterations, bool(np.all(np.diff(run.cost) < 0))
('completed', 50, True)
>>> bool(run.rel_gap > 0)
True
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

from . import lqr
from .errors import InputError, UnstableControllerError
from .validate import check_int, check_real
from .localized import LocalizedEvaluation, LocalizedGradient, check_range_float
from .system import NetworkedSystem, as_matrix

#: Names of the gradient estimators of Algorithm 1.
ESTIMATORS = ("localized", "surrogate", "montecarlo")
#: Run statuses.
STATUSES = ("completed", "destabilized", "non-finite")
#: Largest number of steps of one run (the per-step records take 48 bytes per step).
MAX_STEPS = 10 ** 8
#: Largest number of values one Monte-Carlo estimate stores (states, noises and local costs: 8 bytes each).
MAX_MONTECARLO_CELLS = 1 << 27


# ------------------------------------------------------------ step-size checks
@dataclass(frozen=True)
class StepSizeVerdict:
    """Whether ``eta`` satisfied a step-size bound at one iterate.

    Attributes
    ----------
    ok : bool or None
        ``True`` / ``False``; ``None`` when the check cannot decide.
    bound : float
        The bound ``eta`` was compared with (``nan`` when undefined).
    """

    ok: bool | None
    bound: float


class StepSizeCheck(Protocol):
    """A step-size check: called once per iterate, before the update."""

    def __call__(self, t: int, K: np.ndarray, evaluation: LocalizedEvaluation, eta: float) -> StepSizeVerdict:
        ...


class MeasuredSmoothnessCheck:
    """``eta <= 1 / L_t`` with ``L_t`` the measured secant smoothness along the run.

    ``L_t = ||g(t) - g(t-1)||_F / ||K(t) - K(t-1)||_F`` with
    ``g = P_{M^r} grad C``: a lower bound on the Lipschitz constant of the
    projected gradient on the segment ``[K(t-1), K(t)]``, hence on the
    ``L-bar`` of ``corollary:K' Stabilizing``.  ``ok = False`` therefore means
    ``eta > 1/L-bar`` for certain (up to floating point); ``ok = True`` only
    says that ``eta`` is below ``1/L`` for the curvature actually met, not that
    the theorem's ``condition:stepsizecondition`` holds (``netlqr_theory.bounds``
    evaluates that one).  Undecided (``None``) at ``t = 0``.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> run = run_algorithm(paper_system("cycle", n=6), eta=0.001, T=5)
    >>> run.step_size_ok.tolist()[:3], bool(run.step_size_bound[1] > 0.001)
    ([-1, 1, 1], True)
    """

    def __init__(self) -> None:
        self._prev: tuple[np.ndarray, np.ndarray] | None = None

    def __call__(self, t: int, K: np.ndarray, evaluation: LocalizedEvaluation, eta: float) -> StepSizeVerdict:
        return self.step(K, evaluation.projected_gradient, eta)

    def step(self, K: np.ndarray, g: np.ndarray, eta: float) -> StepSizeVerdict:
        """The verdict at iterate ``K`` with projected gradient ``g`` (any orthonormal coordinates)."""
        prev, self._prev = self._prev, (K, g)
        if prev is None:
            return StepSizeVerdict(None, float("nan"))
        dK = float(np.linalg.norm(K - prev[0]))
        if dK == 0.0:
            return StepSizeVerdict(None, float("nan"))
        L = float(np.linalg.norm(g - prev[1])) / dK
        if L == 0.0:
            return StepSizeVerdict(True, float("inf"))
        return StepSizeVerdict(bool(eta * L <= 1.0), 1.0 / L)


def _records(T: int) -> tuple[np.ndarray, ...]:
    """Empty per-iteration records: cost, rho (T + 1); error, gradient norm, step verdict, bound (T)."""
    return (np.empty(T + 1), np.empty(T + 1), np.empty(T), np.empty(T), np.full(T, -1, dtype=np.int8),
            np.full(T, np.nan))


def _record(v: StepSizeVerdict) -> tuple[int, float]:
    return (-1 if v.ok is None else int(bool(v.ok))), v.bound


def rho_stride(record_rho: bool | int) -> int:
    """The stride of ``run_algorithm(record_rho=...)``: ``True`` -> 1 (every iterate), ``False`` -> 0
    (``K(0)`` and the last iterate only), an integer ``m >= 1`` -> ``m``.

    >>> rho_stride(True), rho_stride(False), rho_stride(10)
    (1, 0, 10)
    """
    if isinstance(record_rho, (bool, np.bool_)):
        return int(bool(record_rho))
    try:
        return check_int(record_rho, "record_rho", minimum=1)
    except InputError:
        raise InputError(f"record_rho must be True, False or an integer m >= 1 (every m-th iterate), got "
                         f"{record_rho!r}", culprit="record_rho") from None


def _destabilized(t: int, rho: float) -> str:
    return (f"K({t + 1}) is not stabilizing (rho(A - B K) = {rho:.6g} >= 1); "
            f"stopped after {t} steps, the last stabilizing iterate is K({t})")


# ----------------------------------------------------------------- estimator (b)
@dataclass(frozen=True)
class SurrogateNoise:
    """The scale law of estimator (b): ``h = P_{M^r} grad C(K) + E``.

    ``E`` is Gaussian on the entries of ``M^r`` (zero elsewhere).

    ``law = "rho"`` (default): ``E = s rho^(kappa+1) ||P_{M^r} grad C(K)||_F Z / sqrt(m)``
    with ``Z`` standard normal on the ``m`` entries of ``M^r``, so that
    ``E ||E||_F^2 = (s rho^(kappa+1) ||P_{M^r} grad C(K)||_F)^2`` -- the relative
    error ``rho^(kappa+1)`` of ``lem:gradient_approximation``.  ``rho`` defaults
    to the walk table's ``rho`` of the graph family
    (:func:`netlqr_theory.walks.paper_constants`).

    ``law = "truncation"``: agent ``i``'s error has expected Frobenius norm
    ``s ||h^(a)_i - [P_{M^r} grad C(K)]_i||_F``, the actual truncation error of
    estimator (a) at the iterate (costs one localized evaluation per step).

    Attributes
    ----------
    law : {"rho", "truncation"}
    scale : float
        ``s`` (default 1).
    rho : float or None
        ``rho`` of the ``"rho"`` law (``None``: the graph family's table value).
    """

    law: str = "rho"
    scale: float = 1.0
    rho: float | None = None

    def __post_init__(self) -> None:
        if self.law not in ("rho", "truncation"):
            raise InputError(f"surrogate noise law must be 'rho' or 'truncation', got {self.law!r}",
                             culprit="noise_law")
        if not (isinstance(self.scale, (int, float)) and math.isfinite(self.scale) and self.scale >= 0):
            raise InputError(f"noise scale must be a finite non-negative number, got {self.scale!r}",
                             culprit="noise_scale")
        if self.rho is not None and not (isinstance(self.rho, (int, float)) and 0 <= self.rho < 1):
            raise InputError(f"noise rho must be in [0, 1), got {self.rho!r}", culprit="noise_rho")


def family_rho(system: NetworkedSystem) -> float | None:
    """The walk table's ``rho`` (``tab:theoretical_bound``) for the system's graph family, or ``None``."""
    if system.graph.family not in ("line", "cycle", "tree", "grid"):
        return None
    try:
        from .walks import paper_constants
    except ImportError:  # pragma: no cover - the walks module is part of the package
        return None
    try:
        return float(paper_constants(system.graph)[2])
    except (InputError, KeyError, ValueError):
        return None


# ----------------------------------------------------------------- estimator (c)
class MonteCarloGradient:
    """Model-free estimate of the localized gradient from simulated trajectories (estimator (c)).

    The policy is the paper's Gaussian ``u = -K x + sigma0 eps`` (``eps ~ N(0, I)``),
    the process noise ``w ~ N(0, Phi)`` with ``Phi = Psi - sigma0^2 B B^T`` when
    only ``Psi`` is given.  ``B`` parallel trajectories start at ``x = 0``, run
    ``burn_in`` steps (the second half of which gives the baselines ``b_j``, the
    mean local costs), then ``samples`` scored steps followed by ``horizon``
    steps of returns.  Agent ``i`` computes

        h_i = -(1/n) mean_s [ sum_{j in N_i^kappa} sum_{tau=s}^{s+H-1} (c_j(tau) - b_j) ]
              eps_i(s) x_{N_i^r}(s)^T / sigma0,

    which uses only the local costs of its ``kappa``-hop neighbourhood and its
    own observations.  By the policy gradient theorem
    (``lem:policy gradient theorem``) applied to each ``C_j`` its mean is the
    localized gradient of estimator (a), up to ``O(rho(A - B K)^H)`` from the
    truncated returns and the burn-in (the baselines, computed before the scored
    steps, add no bias).

    Parameters
    ----------
    system : NetworkedSystem
        Needs ``sigma0 > 0``.
    kappa, r : float
    trajectories, samples, horizon, burn_in : int

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=3, sigma0=0.5)
    >>> mc = MonteCarloGradient(sys, kappa=1, r=2, trajectories=8, samples=20)
    >>> h1 = mc.estimate(sys.K0, np.random.default_rng(7))
    >>> h2 = mc.estimate(sys.K0, np.random.default_rng(7))
    >>> bool(np.array_equal(h1, h2)) and bool(np.all(h1[~sys.mask(2)] == 0))
    True
    """

    def __init__(self, system: NetworkedSystem, kappa: float, r: float, *, trajectories: int = 64,
                 samples: int = 100, horizon: int = 60, burn_in: int = 100) -> None:
        for name, v, lo in (("trajectories", trajectories, 1), ("samples", samples, 1),
                            ("horizon", horizon, 1), ("burn_in", burn_in, 2)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise InputError(f"{name} must be an integer >= {lo}, got {v!r}", culprit=name)
        # the estimate keeps (d_x + d_u) S nb states and noises and n (S + H) nb local costs
        cells = ((system.d_x + system.d_u) * samples + system.n * (samples + horizon)) * trajectories
        if cells > MAX_MONTECARLO_CELLS:
            raise InputError(f"trajectories = {trajectories}, samples = {samples}, horizon = {horizon} need "
                             f"{cells:.3g} stored numbers per estimate; at most {MAX_MONTECARLO_CELLS:.0e} "
                             f"(about {8 * MAX_MONTECARLO_CELLS / 2 ** 30:.1f} GiB)", culprit="trajectories")
        if not system.sigma0 > 0:
            raise InputError("the Monte-Carlo estimator needs a stochastic policy: sigma0 > 0 "
                             "(for example paper_system(kind, sigma0=0.5))", culprit="sigma0")
        self.system = system
        self.kappa = check_range_float(kappa, "kappa")
        self.r = check_range_float(r, "r")
        self.trajectories, self.samples = int(trajectories), int(samples)
        self.horizon, self.burn_in = int(horizon), int(burn_in)
        s0 = system.sigma0
        Phi = system.Phi if system.Phi is not None else system.Psi - s0 ** 2 * (system.B @ system.B.T)
        lam, U = np.linalg.eigh(0.5 * (Phi + Phi.T))
        if lam.min() < -1e-12 * max(1.0, abs(lam).max()):
            raise InputError(f"Psi - sigma0^2 B B^T is not positive semidefinite (smallest eigenvalue "
                             f"{lam.min():.3g}): sigma0 = {s0} is too large for the given Psi", culprit="sigma0")
        self._noise_factor = U * np.sqrt(np.clip(lam, 0.0, None))
        part = system.partition
        self._near = system.graph.within(self.kappa).astype(float)
        self._mask = system.mask(self.r)
        self._u_owner = part.u_owner
        self._cost_terms = []
        for j in range(system.n):
            Qj = system.local_Q[j]
            xs = np.flatnonzero(np.any(Qj != 0, axis=1))
            us = np.arange(*part.u_slice(j).indices(system.d_u))
            self._cost_terms.append((xs, Qj[np.ix_(xs, xs)], us, system.local_R[j][np.ix_(us, us)]))

    def _local_costs(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """``c_j = x^T Q_j x + u^T R_j u`` for every agent ``j`` and every column of ``X``, ``U``."""
        out = np.empty((self.system.n, X.shape[1]))
        for j, (xs, Qs, us, Rs) in enumerate(self._cost_terms):
            xj, uj = X[xs], U[us]
            out[j] = np.einsum("an,an->n", xj, Qs @ xj) + np.einsum("an,an->n", uj, Rs @ uj)
        return out

    def estimate(self, K: Any, rng: np.random.Generator) -> np.ndarray:
        """One estimate of ``h(K)`` (shape ``(d_u, d_x)``, in ``M^r``) drawn with ``rng``."""
        system = self.system
        K = as_matrix(K, "K", (system.d_u, system.d_x))
        A, B, s0 = system.A, system.B, system.sigma0
        nb, S, H, burn = self.trajectories, self.samples, self.horizon, self.burn_in
        x = np.zeros((system.d_x, nb))
        base = np.zeros(system.n)
        half = burn // 2
        for t in range(burn):
            eps = rng.standard_normal((system.d_u, nb))
            u = -K @ x + s0 * eps
            if t >= half:
                base += self._local_costs(x, u).sum(axis=1)
            x = A @ x + B @ u + self._noise_factor @ rng.standard_normal((system.d_x, nb))
        base /= (burn - half) * nb
        L = S + H
        Xs = np.empty((system.d_x, S, nb))
        Es = np.empty((system.d_u, S, nb))
        C = np.empty((system.n, L, nb))
        for t in range(L):
            eps = rng.standard_normal((system.d_u, nb))
            u = -K @ x + s0 * eps
            if t < S:
                Xs[:, t] = x
                Es[:, t] = eps
            C[:, t] = self._local_costs(x, u)
            x = A @ x + B @ u + self._noise_factor @ rng.standard_normal((system.d_x, nb))
        C -= base[:, None, None]
        cs = np.concatenate([np.zeros((system.n, 1, nb)), np.cumsum(C, axis=1)], axis=1)
        G = cs[:, H:H + S] - cs[:, :S]                      # returns over [s, s + H)
        Gsum = np.tensordot(self._near, G, axes=(1, 0))      # sum over j in N_i^kappa
        w = Gsum[self._u_owner] * Es                         # (d_u, S, nb)
        h = -(w.reshape(system.d_u, -1) @ Xs.reshape(system.d_x, -1).T) / (system.n * s0 * S * nb)
        return np.where(self._mask, h, 0.0)


# ------------------------------------------------------------------ the run
@dataclass(frozen=True, eq=False)
class AlgorithmRun:
    """The record of one run of Algorithm 1.

    Attributes
    ----------
    system_name : str or None
    kappa, r, eta : float
    T : int
        Requested number of steps.
    estimator : str
    seed : int
    status : {"completed", "destabilized", "non-finite"}
    message : str
        One sentence; says where and why a run stopped early.
    iterations : int
        Steps completed (``K(iterations)`` is the last stabilizing iterate).
    cost, spectral_radius : ndarray, shape (iterations + 1,)
        ``C(K(t))`` and ``rho(A - B K(t))`` for ``t = 0..iterations`` (``rho`` is ``nan`` at the
        iterates ``record_rho`` skipped; ``options["record_rho"]`` then holds the stride, 0 for
        only the ends).
    estimator_error, projected_gradient_norm : ndarray, shape (iterations,)
        ``||h(t) - P_{M^r} grad C(K(t))||_F`` and ``||P_{M^r} grad C(K(t))||_F``.
    step_size_ok : ndarray of int8, shape (iterations,)
        ``1`` / ``0`` / ``-1`` for True / False / undecided.
    step_size_bound : ndarray, shape (iterations,)
    K_final : ndarray
        ``K(iterations)``.
    snapshots : tuple of (int, ndarray)
        ``(t, K(t))`` every ``keep_every`` steps (empty by default).
    optimal_cost : float
        ``C(K*)`` of the centralized optimum.
    final_cost, rel_gap : float
        ``C(K(iterations))`` and ``(C(K(iterations)) - C(K*)) / C(K*)``.
    destabilized_at : int or None
        The first ``t`` whose iterate is not stabilizing.
    methods : dict
        How often each evaluation method was used (``"eigh"``, ``"eig"``, ...).
    wall_time : float
        Seconds.
    version : str
        Library version.
    """

    system_name: str | None
    kappa: float
    r: float
    eta: float
    T: int
    estimator: str
    seed: int
    status: str
    message: str
    iterations: int
    cost: np.ndarray
    spectral_radius: np.ndarray
    estimator_error: np.ndarray
    projected_gradient_norm: np.ndarray
    step_size_ok: np.ndarray
    step_size_bound: np.ndarray
    K_final: np.ndarray
    snapshots: tuple
    optimal_cost: float
    final_cost: float
    rel_gap: float
    destabilized_at: int | None
    methods: dict
    wall_time: float
    version: str
    options: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Plain-JSON summary (no arrays)."""
        def num(x):
            x = float(x)
            return x if math.isfinite(x) else None

        ok = self.step_size_ok
        return {
            "system": self.system_name, "kappa": num(self.kappa) if math.isfinite(self.kappa) else "inf",
            "r": num(self.r) if math.isfinite(self.r) else "inf", "eta": self.eta, "T": self.T,
            "estimator": self.estimator, "seed": self.seed, "status": self.status, "message": self.message,
            "iterations": self.iterations, "initial_cost": num(self.cost[0]), "final_cost": num(self.final_cost),
            "optimal_cost": num(self.optimal_cost), "rel_gap": num(self.rel_gap),
            "final_spectral_radius": num(self.spectral_radius[-1]),
            "max_spectral_radius": num(np.nanmax(self.spectral_radius)),
            "max_estimator_error": num(self.estimator_error.max()) if self.iterations else None,
            "step_size_ok": int((ok == 1).sum()), "step_size_violated": int((ok == 0).sum()),
            "step_size_undecided": int((ok == -1).sum()),
            "destabilized_at": self.destabilized_at, "methods": dict(self.methods),
            "wall_time": self.wall_time, "version": self.version, "options": dict(self.options),
        }


def run_algorithm(system: NetworkedSystem, *, kappa: float = math.inf, r: float = math.inf, eta: float = 1e-3,
                  T: int = 4000, estimator: str = "localized", seed: int = 0, K0: Any = None,
                  surrogate: SurrogateNoise | None = None, montecarlo: dict | None = None,
                  step_size_check: StepSizeCheck | str | None = "measured", keep_every: int = 0,
                  optimal: lqr.OptimalController | None = None,
                  progress: Callable[[int, int], None] | None = None, fast_path: bool = True,
                  record_rho: bool | int = True) -> AlgorithmRun:
    """Run Algorithm 1 (``alg:main``) for ``T`` steps and record every iterate's exact quantities.

    ``K_i(t) = K_i(t-1) - eta h_i(t-1)`` for every agent, with ``h`` from the
    chosen estimator; ``K(0) = K0`` (default ``system.K0``) projected onto ``M^r``
    is refused if it is not in ``M^r``.

    Parameters
    ----------
    system : NetworkedSystem
    kappa : float
        Communication range (``inf``: exact gradients).
    r : float
        Control range (``inf``: no sparsity constraint).
    eta : float
        Step size, ``> 0``.
    T : int
        Number of steps.
    estimator : {"localized", "surrogate", "montecarlo"}
    seed : int
        Seeds every random draw of the run (estimators (b) and (c)).
    K0 : array, optional
    surrogate : SurrogateNoise, optional
        Noise law of estimator (b) (default ``SurrogateNoise()``).
    montecarlo : dict, optional
        Keyword arguments of :class:`MonteCarloGradient`.
    step_size_check : "measured", None or a :class:`StepSizeCheck`
        ``"measured"``: a fresh :class:`MeasuredSmoothnessCheck`; ``None``: skip (records ``-1``).
    keep_every : int
        Keep ``K(t)`` every ``keep_every`` steps (0: only the final one).
    optimal : OptimalController, optional
        Reuse a computed ``K*``.
    progress : callable(t, T), optional
        Called after every step.
    fast_path : bool
        Allow the modal recursion (:func:`modal_structure`) when it applies; it
        computes the same iterates in ``O(n)`` per step.
    record_rho : bool or int
        Which ``rho(A - B K(t))`` to record in ``spectral_radius``: ``True`` (default) every
        iterate; an integer ``m >= 1`` every ``m``-th (``t % m == 0``); ``False`` only ``K(0)``.
        The last iterate is always recorded, and so is every iterate whose evaluation got ``rho``
        for free (a symmetric closed loop, an eigenbasis below full range, the modal path); the
        others are ``nan``.  Stability never depends on it: every kept iterate is proved
        stabilizing by its Lyapunov solve, and a destabilizing one ends the run with its
        ``rho``.  At ``kappa >= diameter`` with a non-symmetric closed loop, ``rho`` is the only
        eigenvalue problem of a step (``benchmarks/bench_full_range.py``): ``record_rho=False``
        makes a step one ``lqr`` evaluation plus the projection.

    Returns
    -------
    AlgorithmRun

    Raises
    ------
    InputError
        Bad parameters, ``K0`` outside ``M^r``.
    UnstableControllerError
        ``K0`` itself is not stabilizing (a later iterate that destabilizes ends
        the run with ``status = "destabilized"`` instead).

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("grid", n=3)
    >>> a = run_algorithm(sys, kappa=1, r=4, eta=0.02, T=30, estimator="surrogate", seed=3,
    ...                   surrogate=SurrogateNoise(rho=0.5))
    >>> b = run_algorithm(sys, kappa=1, r=4, eta=0.02, T=30, estimator="surrogate", seed=3,
    ...                   surrogate=SurrogateNoise(rho=0.5))
    >>> bool(np.array_equal(a.K_final, b.K_final)), bool(a.estimator_error.min() > 0)
    (True, True)
    """

    if not isinstance(system, NetworkedSystem):
        raise InputError(f"system must be a NetworkedSystem, got {type(system).__name__}", culprit="system")
    kappa = check_range_float(kappa, "kappa")
    r = check_range_float(r, "r")
    eta = check_real(eta, "eta", positive=True)
    if isinstance(T, bool) or not isinstance(T, (int, np.integer)) or not 0 <= T <= MAX_STEPS:
        raise InputError(f"T must be an integer from 0 to {MAX_STEPS:.0e}, got {T!r}", culprit="T")
    T = int(T)
    if estimator not in ESTIMATORS:
        raise InputError(f"unknown estimator {estimator!r}: choose one of {', '.join(ESTIMATORS)}",
                         culprit="estimator")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}", culprit="seed")
    if isinstance(keep_every, bool) or not isinstance(keep_every, (int, np.integer)) or keep_every < 0:
        raise InputError(f"keep_every must be a non-negative integer, got {keep_every!r}", culprit="keep_every")
    rho_every = rho_stride(record_rho)
    K = system.K0 if K0 is None else as_matrix(K0, "K0", (system.d_u, system.d_x))
    outside = np.where(system.mask(r), 0.0, K)
    if np.any(outside != 0):
        raise InputError(f"K0 is not in M^{r:g}: it has nonzero entries outside the control range",
                         culprit="K0")
    K = np.array(K, dtype=float)

    options: dict = {}
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    exact_op = LocalizedGradient(system, kappa if estimator == "localized" else math.inf, r)
    noise = None
    mc = None
    trunc_op = None
    if estimator == "surrogate":
        noise = surrogate if surrogate is not None else SurrogateNoise()
        rho_n = noise.rho if noise.rho is not None else family_rho(system)
        if noise.law == "rho" and rho_n is None:
            raise InputError("the surrogate 'rho' law needs rho: the graph has no family of the walk table, "
                             "give SurrogateNoise(rho=...)", culprit="noise_rho")
        if noise.law == "truncation":
            trunc_op = LocalizedGradient(system, kappa, r)
        options["surrogate"] = {"law": noise.law, "scale": noise.scale, "rho": rho_n}
        m_entries = int(system.mask(r).sum())
        u_owner = system.partition.u_owner
        # entries of M^r in the row block of each input's agent: d_u^i times the allowed columns
        block_entries = system.mask(r).sum(axis=1) * np.asarray(system.partition.u)[u_owner]
    elif estimator == "montecarlo":
        mc = MonteCarloGradient(system, kappa, r, **(montecarlo or {}))
        options["montecarlo"] = {"trajectories": mc.trajectories, "samples": mc.samples,
                                 "horizon": mc.horizon, "burn_in": mc.burn_in}
    if step_size_check == "measured":
        check: StepSizeCheck | None = MeasuredSmoothnessCheck()
    elif step_size_check is None or callable(step_size_check):
        check = step_size_check
    else:
        raise InputError(f"step_size_check must be 'measured', None or a callable, got {step_size_check!r}",
                         culprit="step_size_check")
    opt = optimal if optimal is not None else lqr.optimal_controller(system)
    mask_r = system.mask(r)

    t0 = time.perf_counter()
    use_modal = fast_path and estimator == "localized" and (check is None or type(check) is MeasuredSmoothnessCheck)
    modal = modal_structure(system, K, kappa, r) if use_modal else None
    if modal is not None:
        arrays, status, message, done, destab, snaps = _modal_loop(modal, eta, T, check is not None, keep_every,
                                                                    progress)
        methods = {"modal": done + 1}
        return _finish_run(system, kappa, r, eta, T, estimator, seed, status, message, done, arrays, snaps,
                           opt, destab, methods, t0, options)
    if rho_every != 1:
        options["record_rho"] = rho_every
    # rho(A - B K(t)) is recorded where record_rho asks: ask the evaluator for it there (at kappa >= diameter
    # this picks the exact route that yields rho with the gradient; the method is counted in run.methods)
    ev = exact_op.evaluate(K, rho=True)           # raises if K0 is not stabilizing
    costs, rhos, errs, pgn, oks, bounds = _records(T)
    costs[0], rhos[0] = ev.cost, ev.spectral_radius
    methods: dict[str, int] = {ev.method: 1}
    snaps = []
    if keep_every:
        snaps.append((0, K.copy()))
    status, message, done, destab = "completed", "", 0, None
    for t in range(T):
        g = ev.projected_gradient
        if estimator == "localized":
            h = ev.localized
        elif estimator == "surrogate":
            Z = rng.standard_normal(K.shape)
            if noise.law == "rho":
                amp = noise.scale * rho_n ** (kappa + 1) * float(np.linalg.norm(g)) / math.sqrt(max(m_entries, 1))
                E = amp * Z
            else:
                e_i = trunc_op.evaluate(K).errors
                amp = noise.scale * e_i[u_owner] / np.sqrt(np.maximum(block_entries, 1))
                E = amp[:, None] * Z
            h = g + np.where(mask_r, E, 0.0)
        else:
            h = mc.estimate(K, rng)
        errs[t] = float(np.linalg.norm(h - g))
        pgn[t] = float(np.linalg.norm(g))
        if check is not None:
            oks[t], bounds[t] = _record(check(t, K, ev, eta))
        K_new = K - eta * h
        if not np.all(np.isfinite(K_new)):
            status, message = "non-finite", f"the estimate at t = {t} has non-finite entries; stopped after {t} steps"
            break
        want = rho_every > 0 and (t + 1) % rho_every == 0
        try:
            ev_new = exact_op.evaluate(K_new, rho=want)
        except UnstableControllerError as exc:
            status, destab, message = "destabilized", t + 1, _destabilized(t, exc.spectral_radius)
            break
        K, ev = K_new, ev_new
        done = t + 1
        costs[done] = ev.cost
        rho_t = ev.spectral_radius if want else ev.spectral_radius_computed
        rhos[done] = math.nan if rho_t is None else rho_t
        methods[ev.method] = methods.get(ev.method, 0) + 1
        if keep_every and done % keep_every == 0:
            snaps.append((done, K.copy()))
        if progress is not None:
            progress(done, T)
    if math.isnan(rhos[done]):
        rhos[done] = ev.spectral_radius                  # the last iterate is always recorded
    nerr = done if status == "completed" else min(done + 1, T)
    arrays = (costs[:done + 1], rhos[:done + 1], errs[:nerr], pgn[:nerr], oks[:nerr], bounds[:nerr], K)
    return _finish_run(system, kappa, r, eta, T, estimator, seed, status, message, done, arrays, snaps, opt,
                       destab, methods, t0, options)


def _finish_run(system, kappa, r, eta, T, estimator, seed, status, message, done, arrays, snaps, opt, destab,
                methods, t0, options) -> AlgorithmRun:
    from . import __version__

    wall = time.perf_counter() - t0
    if status == "completed":
        message = f"completed {T} steps"
    final_cost = float(arrays[0][done])
    rel = (final_cost - opt.cost) / opt.cost
    for a in arrays:
        a.setflags(write=False)
    return AlgorithmRun(system.name, kappa, r, eta, T, estimator, int(seed), status, message, done,
                        *arrays, tuple(snaps), float(opt.cost), final_cost, float(rel), destab, methods,
                        float(wall), __version__, options)


# ------------------------------------------------------------- modal fast path
@dataclass(frozen=True, eq=False)
class ModalStructure:
    """A system on which exact full-range gradient descent is diagonal in a fixed orthonormal basis.

    Holds when ``A`` is symmetric, ``B = b I``, ``Q = q I``, ``R = rho_R I``,
    ``Psi = psi I`` and ``K(0) = V diag(k0) V^T`` in an eigenbasis ``V`` of ``A``
    (for example ``K(0) = 0``), with ``kappa`` and ``r`` at least the diameter.
    Then every iterate is ``V diag(k) V^T`` and, mode by mode (derived here,
    ``docs/algorithm.md``), with ``f = lambda - b k``:

        p = (q + rho_R k^2) / (1 - f^2),   xi = psi / (1 - f^2),
        g = 2 ((rho_R + b^2 p) k - b p lambda) xi,   C = psi sum p + sigma0^2 tr R,

    ``rho(A - B K) = max |f|`` and ``k <- k - eta g``.  The paper systems with
    ``K(0) = 0`` are of this kind.
    """

    lam: np.ndarray
    V: np.ndarray
    k0: np.ndarray
    b: float
    q: float
    rho_R: float
    psi: float
    noise: float


def _scalar_identity(X: np.ndarray) -> float | None:
    if X.shape[0] != X.shape[1]:
        return None
    c = float(X[0, 0])
    return c if np.array_equal(X, c * np.eye(X.shape[0])) else None


def modal_structure(system: NetworkedSystem, K0: Any, kappa: float, r: float) -> ModalStructure | None:
    """The :class:`ModalStructure` of ``(system, K0)`` at ranges ``kappa``, ``r``, or ``None`` if it does not apply.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("tree", n=3)
    >>> modal_structure(sys, sys.K0, kappa=6, r=6) is not None, modal_structure(sys, sys.K0, 5, 6) is None
    (True, True)
    """
    if not (system.graph.within(kappa).all() and system.graph.within(r).all()):
        return None
    if system.d_x != system.d_u or not np.array_equal(system.A, system.A.T):
        return None
    vals = [_scalar_identity(X) for X in (system.B, system.Q, system.R, system.Psi)]
    if any(v is None for v in vals):
        return None
    b, q, rho_R, psi = vals
    lam, V = np.linalg.eigh(system.A)
    K0 = np.asarray(K0, float)
    if np.any(K0 != 0):
        Kt = V.T @ K0 @ V
        k0 = np.diag(Kt).copy()
        if not np.allclose(Kt, np.diag(k0), rtol=0, atol=1e-14 * max(1.0, np.abs(K0).max())):
            return None
    else:
        k0 = np.zeros(system.n)
    noise = system.sigma0 ** 2 * float(np.trace(system.R))
    return ModalStructure(lam, V, k0, b, q, rho_R, psi, noise)


def _modal_loop(ms: ModalStructure, eta: float, T: int, check: bool, keep_every: int,
                progress: Callable[[int, int], None] | None):
    lam, b, q, rr, psi = ms.lam, ms.b, ms.q, ms.rho_R, ms.psi
    k = ms.k0.copy()
    costs, rhos, errs, pgn, oks, bounds = _records(T)
    errs[:] = 0.0                          # exact gradients
    snaps = []

    def grad(k):
        f = lam - b * k
        rho = float(np.abs(f).max())
        if not rho < 1.0:
            return None, None, rho
        den = 1.0 - f * f
        p = (q + rr * k * k) / den
        g = 2.0 * ((rr + b * b * p) * k - b * p * lam) * (psi / den)
        return g, psi * float(p.sum()) + ms.noise, rho

    g, c, rho = grad(k)
    if g is None:
        raise UnstableControllerError(f"K does not stabilize: rho(A - B K) = {rho:.6g} >= 1", spectral_radius=rho)
    costs[0], rhos[0] = c, rho
    if keep_every:
        snaps.append((0, (ms.V * k) @ ms.V.T))
    status, message, done, destab = "completed", "", 0, None
    secant = MeasuredSmoothnessCheck() if check else None
    for t in range(T):
        pgn[t] = float(np.linalg.norm(g))
        if secant is not None:             # Frobenius norms are the same in the orthonormal basis V
            oks[t], bounds[t] = _record(secant.step(k, g, eta))
        k_new = k - eta * g
        g_new, c_new, rho_new = grad(k_new)
        if g_new is None:
            status, destab, message = "destabilized", t + 1, _destabilized(t, rho_new)
            break
        k, g = k_new, g_new
        done = t + 1
        costs[done], rhos[done] = c_new, rho_new
        if keep_every and done % keep_every == 0:
            snaps.append((done, (ms.V * k) @ ms.V.T))
        if progress is not None:
            progress(done, T)
    nerr = done if status == "completed" else min(done + 1, T)
    K = (ms.V * k) @ ms.V.T
    arrays = (costs[:done + 1], rhos[:done + 1], errs[:nerr], pgn[:nerr], oks[:nerr], bounds[:nerr], K)
    return arrays, status, message, done, destab, snaps


__all__ = ["ESTIMATORS", "STATUSES", "StepSizeVerdict", "StepSizeCheck", "MeasuredSmoothnessCheck",
           "SurrogateNoise", "family_rho", "MonteCarloGradient", "AlgorithmRun", "run_algorithm", "rho_stride",
           "ModalStructure", "modal_structure"]
