"""Empirical counterparts of the theorem's constants: how loose is each bound?

* :func:`hessian_vector_product` -- ``H_K[D] = d/dt grad C(K + tD) |_{t=0}`` in
  closed form (two Lyapunov solves with the same ``A_K``);
* :func:`restricted_hessian_norm` -- ``||nabla^2 C(K)||`` restricted to ``M^r``
  (Lanczos on Hessian-vector products), the true local smoothness;
* :func:`empirical_smoothness` -- its maximum along the projected-gradient path
  and at points sampled in the sub-level set ``S_{C(K0)}``: a *lower* bound on
  the smoothness constant ``L`` on ``S_{C(K0)}`` that ``L-bar`` (``equ:bar L``)
  must dominate;
* :func:`largest_stable_step`, :func:`largest_descent_step` -- by bisection
  along ``-P_{M^r} grad C(K)``;
* :func:`one_step_descent` -- the actual ``C(K') - C(K)`` against
  ``corollary:diff between C(K') and C(K)``;
* :func:`final_gap` -- the actual final gap of ``alg:main``
  (:func:`netlqr_theory.algorithm.run_algorithm`, exact or localized gradient).

Hessian (derived here).  With ``A_K = A - B K``, ``R_K = R + B^T P_K B`` and
``E_K = R_K K - B^T P_K A``, differentiating ``grad C = 2 E_K Xi_K`` along ``D``:

    dP  = A_K^T dP A_K + D^T E_K + E_K^T D,
    dXi = A_K dXi A_K^T - B D Xi_K A_K^T - A_K Xi_K D^T B^T,
    H_K[D] = 2 (R_K D - B^T dP A_K) Xi_K + 2 E_K dXi,

and ``<D, H_K[D]> = 2 tr(D^T R_K D Xi_K) - 4 tr(D^T B^T dP A_K Xi_K)``.

All numbers here are floating point, uncertified.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..display import summary_repr
from .. import lqr, lqr_structure, mateqn
from ..errors import InputError, UnstableControllerError
from ..sed import sparse_operand
from ..system import NetworkedSystem
from ..validate import options_of
from .primitives import check_range, controller


def _solves(ev: lqr.Evaluation) -> tuple[Callable, Callable]:
    s = getattr(ev, "solver", None)
    if s is not None and hasattr(s, "solve_left"):
        return s.solve_left, s.solve_right
    F = ev.closed_loop
    return (lambda M: mateqn.solve_lyapunov(F, M, transpose_left=True),
            lambda C: mateqn.solve_lyapunov(F, C, transpose_left=False))


def hessian_vector_product(system: NetworkedSystem, K: Any, D: Any, *,
                           evaluation: lqr.Evaluation | None = None,
                           operator: "HessianOperator | None" = None) -> np.ndarray:
    """``H_K[D]``, the derivative of ``grad C`` at ``K`` in the direction ``D`` (module docstring).

    Parameters
    ----------
    system : NetworkedSystem
    K, D : array (d_u, d_x)
        Stabilizing controller and direction.
    evaluation : Evaluation, optional
        :func:`~netlqr_theory.lqr.evaluate` of ``K`` (reused).
    operator : HessianOperator, optional
        The products' shared pieces at ``K`` (:class:`HessianOperator`), made once for a run of products.

    Returns
    -------
    ndarray (d_u, d_x)

    Raises
    ------
    UnstableControllerError
        If ``K`` does not stabilize.

    Examples
    --------
    Central finite difference of the gradient:

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory import lqr
    >>> sys = paper_system("line", n=4)
    >>> K = 0.1 * sys.A; D = sys.project(np.ones((4, 4)), 1)
    >>> H = hessian_vector_product(sys, K, D)
    >>> h = 1e-5
    >>> fd = (lqr.gradient(sys, K + h * D) - lqr.gradient(sys, K - h * D)) / (2 * h)
    >>> bool(np.allclose(H, fd, rtol=1e-6, atol=1e-6))
    True
    """
    K = controller(system, K)
    D = np.asarray(D, float)
    if D.shape != K.shape:
        raise InputError(f"D must have shape {K.shape}, got {D.shape}", culprit="D")
    op = operator if operator is not None else HessianOperator(system, K, evaluation)
    return op(D)


class HessianOperator:
    """``D -> H_K[D]`` at one controller, owning what every product shares: the Lyapunov solves, the
    closed loop in sparse form when sparse, and ``R + B^T P_K B`` (kept by the operator, not by the
    module: they are freed with it)."""

    def __init__(self, system: NetworkedSystem, K: Any, evaluation: lqr.Evaluation | None = None) -> None:
        K = controller(system, K)
        self.ev = ev = evaluation if evaluation is not None else lqr.evaluate(system, K)
        self.left, self.right = _solves(ev)
        st = lqr_structure.structure(system)
        self.st = st
        self.Fs = sparse_operand(ev.closed_loop)
        self.RK = st.R.left(np.eye(system.d_u)) + st.B.tleft(st.B.tleft(ev.P).T).T if st.B.kind != "dense" else \
            system.R + system.B.T @ ev.P @ system.B

    def __call__(self, D: np.ndarray) -> np.ndarray:
        ev, st, Fs = self.ev, self.st, self.Fs
        E, Xi = ev.E, ev.Xi
        M = D.T @ E
        dP = self.left(M + M.T)
        N = np.asarray(Fs @ (st.B.left(D) @ Xi).T).T           # (B D) Xi F^T
        dXi = self.right(-(N + N.T))
        dE = self.RK @ D - st.B.tleft(np.asarray((Fs.T @ dP.T).T))      # (R + B^T P B) D - B^T dP F
        return 2.0 * (dE @ Xi) + 2.0 * (E @ dXi)


@dataclass(frozen=True)
class HessianNorm:
    """``||nabla^2 C(K)|_{M^r}||`` and how it was obtained.

    Attributes
    ----------
    value : float
        Largest ``|eigenvalue|`` found (a lower bound of the norm when not ``converged``;
        Ritz values of a symmetric operator lie inside its spectrum).
    dimension : int
        ``dim M^r`` (number of free entries of ``K``).
    products : int
        Hessian-vector products used.
    method : str
        ``"dense"`` or ``"lanczos"``.
    converged : bool
    """

    __repr__ = summary_repr

    value: float
    dimension: int
    products: int
    method: str
    converged: bool


def restricted_hessian_norm(system: NetworkedSystem, K: Any = None, *, r: float,
                            evaluation: lqr.Evaluation | None = None, max_products: int = 40,
                            tol: float = 1e-4, dense_limit: int = 40) -> HessianNorm:
    """The spectral norm of the Hessian of ``C`` at ``K`` restricted to ``M^r`` (Frobenius geometry).

    The operator ``D -> P_{M^r}(H_K[D])`` on ``M^r`` is symmetric for the
    Frobenius inner product; its norm is the best local smoothness constant of
    ``C`` on ``M^r`` at ``K``.  Dense for ``dim M^r <= dense_limit``, otherwise
    Lanczos with full reorthogonalization and at most ``max_products`` products
    (stopping when the largest ``|Ritz value|`` settles to ``tol``); an unconverged
    value is still a lower bound of the norm.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=1)      # scalar: C(k) = 0.5 (1 + k^2) / (1 - k^2)
    >>> h = restricted_hessian_norm(sys, r=0)
    >>> round(h.value, 10)                    # C''(0) = 0.5 * (2 + 2) = 2
    2.0
    """
    r = check_range(r, "r")
    K = controller(system, K)
    ev = evaluation if evaluation is not None else lqr.evaluate(system, K)
    mask = system.mask(r)
    idx = np.flatnonzero(mask.ravel())
    m = idx.size
    if m == 0:
        return HessianNorm(0.0, 0, 0, "dense", True)
    count = [0]
    op = HessianOperator(system, K, ev)

    def matvec(v: np.ndarray) -> np.ndarray:
        count[0] += 1
        D = np.zeros(K.size)
        D[idx] = np.ravel(v)
        H = op(D.reshape(K.shape))
        return H.ravel()[idx]

    if m <= dense_limit:
        Hm = np.column_stack([matvec(e) for e in np.eye(m)])
        Hm = 0.5 * (Hm + Hm.T)
        w = np.linalg.eigvalsh(Hm)
        return HessianNorm(float(np.abs(w).max()), m, count[0], "dense", True)
    val, conv = _lanczos_norm(matvec, m, max_products=max_products, tol=tol)
    return HessianNorm(val, m, count[0], "lanczos", conv)


def _lanczos_norm(matvec: Callable[[np.ndarray], np.ndarray], m: int, *, max_products: int, tol: float,
                  seed: int = 0) -> tuple[float, bool]:
    """Largest ``|Ritz value|`` of a symmetric operator after at most ``max_products`` Lanczos steps
    (full reorthogonalization); stops when it changes by less than ``tol`` (relative) over two steps.

    Ritz values lie in the spectrum's hull, so the result never exceeds the true norm.
    """
    rng = np.random.default_rng(seed)
    q = rng.standard_normal(m)
    q /= np.linalg.norm(q)
    Qs = [q]
    alpha: list[float] = []
    beta: list[float] = []
    hist: list[float] = []
    for k in range(max(1, int(max_products))):
        w = matvec(Qs[-1])
        a = float(Qs[-1] @ w)
        alpha.append(a)
        Qm = np.array(Qs)
        w = w - Qm.T @ (Qm @ w)
        w = w - Qm.T @ (Qm @ w)
        b = float(np.linalg.norm(w))
        T = np.diag(alpha) + np.diag(beta, 1) + np.diag(beta, -1)
        ritz = float(np.abs(np.linalg.eigvalsh(T)).max())
        hist.append(ritz)
        if b <= 1e-12 * max(ritz, 1e-300) or len(Qs) >= m:
            return ritz, True
        if len(hist) >= 3 and abs(hist[-1] - hist[-3]) <= tol * hist[-1]:
            return ritz, True
        beta.append(b)
        Qs.append(w / b)
    return hist[-1], False


def _radius(system: NetworkedSystem, K: np.ndarray) -> float:
    return lqr.spectral_radius(lqr.closed_loop(system, K))


def _first_failure(ok: Callable[[float], bool], hint: float, *, rel_tol: float, max_iter: int,
                   upper: float = 1e12) -> tuple[float, bool]:
    """Bisection for the first ``t > 0`` where ``ok`` fails, from a bracket found by doubling ``hint``.

    Returns ``(t, bracketed)``; ``t`` is the last ``ok`` point found (``inf`` if none fails below ``upper``).
    """
    lo, hi = 0.0, max(hint, 1e-300)
    while ok(hi):
        lo, hi = hi, 2.0 * hi
        if hi > upper:
            return math.inf, False
    # shrink the lower end too: ``ok`` may already fail at the hint
    if lo == 0.0:
        t = hi
        for _ in range(200):
            t *= 0.5
            if ok(t):
                lo = t
                break
            hi = t
        else:
            return 0.0, True
    for _ in range(max_iter):
        if hi - lo <= rel_tol * hi:
            break
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo, True


def largest_stable_step(system: NetworkedSystem, K: Any, direction: np.ndarray, *, hint: float = 1e-3,
                        rel_tol: float = 1e-3, max_iter: int = 60) -> float:
    """``sup{eta : rho(A - B (K - s D)) < 1 for the bisection grid s <= eta}`` along ``D = direction``.

    Bisection on the first failure, from a bracket found by doubling ``hint``;
    ``inf`` if no failure below ``1e12``.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=1)       # A = 0 (no edges): rho(k) = |k|
    >>> round(largest_stable_step(sys, 0.0, np.array([[-1.0]]), rel_tol=1e-9), 6)
    1.0
    """
    K = controller(system, K)
    D = np.asarray(direction, float)
    return _first_failure(lambda t: _radius(system, K - t * D) < 1.0, hint, rel_tol=rel_tol, max_iter=max_iter)[0]


def largest_descent_step(system: NetworkedSystem, K: Any, direction: np.ndarray, *, hint: float = 1e-3,
                         rel_tol: float = 1e-3, max_iter: int = 60, cost0: float | None = None) -> float:
    """First ``eta > 0`` (by bisection) where ``C(K - eta D) >= C(K)`` (or ``K - eta D`` is unstable).

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=1)       # C(k) = 0.5 (1 + k^2) / (1 - k^2), minimum at 0
    >>> round(largest_descent_step(sys, 0.5, np.array([[1.0]]), rel_tol=1e-9), 6)   # C(0.5 - t) = C(0.5) at t = 1
    1.0
    """
    K = controller(system, K)
    D = np.asarray(direction, float)
    c0 = lqr.cost(system, K) if cost0 is None else cost0
    return _first_failure(lambda t: lqr.cost(system, K - t * D) < c0, hint, rel_tol=rel_tol, max_iter=max_iter)[0]


@dataclass(frozen=True)
class OneStep:
    """``corollary:diff between C(K') and C(K)`` on one actual step ``K' = K - eta P grad C(K)``.

    Attributes
    ----------
    eta, L : float
    actual : float
        ``C(K') - C(K)`` (``inf`` if ``K'`` does not stabilize).
    bound : float
        ``-(eta - L eta^2 / 2) ||P grad C(K)||_F^2``.
    holds : bool
        ``actual <= bound`` (within a relative ``1e-9`` of ``|C(K)|`` for rounding).
    """

    __repr__ = summary_repr

    eta: float
    L: float
    actual: float
    bound: float
    holds: bool


def one_step_descent(system: NetworkedSystem, K: Any, *, r: float, eta: float, L: float,
                     evaluation: lqr.Evaluation | None = None) -> OneStep:
    """Compare the actual one-step change with ``corollary:diff between C(K') and C(K)``.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=1)
    >>> s = one_step_descent(sys, 0.5, r=0, eta=0.01, L=1e3)   # a generous L: the bound holds
    >>> s.holds, s.actual < 0
    (True, True)
    """
    r = check_range(r, "r")
    K = controller(system, K)
    ev = evaluation if evaluation is not None else lqr.evaluate(system, K)
    g = system.project(ev.gradient, r)
    Kp = K - eta * g
    actual = lqr.cost(system, Kp) - ev.cost
    bound = -(eta - L * eta * eta / 2.0) * float(np.sum(g * g))
    tol = 1e-9 * max(1.0, abs(ev.cost))
    return OneStep(float(eta), float(L), float(actual), float(bound), bool(actual <= bound + tol))


@dataclass(frozen=True)
class EmpiricalSmoothness:
    """Restricted Hessian norms observed in the sub-level set ``S_{C(K0)}``.

    Attributes
    ----------
    value : float
        The largest norm seen: a lower bound on the smoothness constant of ``C`` on ``S_{C(K0)} cap M^r``.
    at_K : float
        The norm at the start ``K``.
    path : list of dict
        ``{"step", "cost", "hessian_norm"}`` along ``K_{t+1} = K_t - eta_path P grad C(K_t)``.
    samples : list of dict
        ``{"cost", "hessian_norm", "fraction"}`` at points ``K + s D`` with random ``D in M^r`` and
        ``C(K + s D) <= C(K0)``.
    eta_path : float
    products : int
        Hessian-vector products used in total.
    """

    __repr__ = summary_repr

    value: float
    at_K: float
    path: list[dict]
    samples: list[dict]
    eta_path: float
    products: int
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class SmoothnessSearch:
    """Where :func:`empirical_smoothness` looks, and how hard.

    Attributes
    ----------
    path_points : int
        Points on the path ``K_{t+1} = K_t - eta_path P grad C(K_t)`` (including ``K``).
    path_eta : float, optional
        Path step (default: half the largest descent step at ``K``, so that the few points spread over
        the descent rather than staying near ``K``).
    samples : int
        Random directions ``D in M^r`` (Gaussian entries, unit Frobenius norm, oriented downhill); for
        each, a point ``K + s D`` with ``s`` uniform in ``(0, s_max)`` where ``s_max`` is the first
        crossing of the level.
    seed : int
        Seed of the directions and of ``s``.
    max_products : int
        Hessian-vector products of one Lanczos run.
    level : float, optional
        The sub-level ``C(K0)`` (default the cost of ``K0``).
    """

    path_points: int = 4
    path_eta: float | None = None
    samples: int = 3
    seed: int = 0
    max_products: int = 60
    level: float | None = None


def empirical_smoothness(system: NetworkedSystem, K: Any = None, search: SmoothnessSearch | None = None, *,
                         r: float, progress: Callable[[str], None] | None = None,
                         **fields: Any) -> EmpiricalSmoothness:
    """Largest restricted Hessian norm along the gradient path and at sampled sub-level-set points.

    Parameters
    ----------
    system : NetworkedSystem
    K : array, optional
        Start (default ``K0``).
    r : float
    search : SmoothnessSearch, optional
        The path, the samples, the seed, the Lanczos budget and the level; its fields may be given one
        by one (``path_points=2, samples=1``).
    progress : callable, optional

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("cycle", n=5)
    >>> e = empirical_smoothness(sys, r=1, path_points=2, samples=1)
    >>> bool(e.value >= e.at_K > 0) and len(e.path) == 2
    True
    """
    o = options_of(SmoothnessSearch, search, fields)
    path_points, path_eta, samples, max_products = o.path_points, o.path_eta, o.samples, o.max_products
    r = check_range(r, "r")
    K = controller(system, K)
    say = progress or (lambda m: None)
    ev = lqr.evaluate(system, K)
    lev = lqr.cost(system, system.K0) if o.level is None else float(o.level)
    rng = np.random.default_rng(o.seed)
    total = [0]
    notes: list[str] = []

    def hess(Kx, evx):
        h = restricted_hessian_norm(system, Kx, r=r, evaluation=evx, max_products=max_products)
        total[0] += h.products
        if not h.converged:
            notes.append(f"Lanczos not converged after {h.products} products (a lower bound)")
        return h.value

    g = system.project(ev.gradient, r)
    gn = float(np.linalg.norm(g))
    if path_eta is None and int(path_points) <= 1:
        path_eta = 0.0
    elif path_eta is None:
        if gn > 0:
            step = largest_descent_step(system, K, g, hint=1.0 / max(gn, 1e-300), rel_tol=1e-2, cost0=ev.cost)
            path_eta = 0.5 * step if math.isfinite(step) and step > 0 else 1e-3
        else:
            path_eta = 0.0
    say(f"bounds: Hessian norm at K ({int(np.count_nonzero(system.mask(r)))} free entries)")
    h0 = hess(K, ev)
    path = [{"step": 0, "cost": ev.cost, "hessian_norm": h0}]
    Kt, evt = K, ev
    for t in range(1, int(path_points)):
        Kt = Kt - path_eta * system.project(evt.gradient, r)
        try:
            evt = lqr.evaluate(system, Kt)
        except UnstableControllerError:
            notes.append(f"path left the stabilizing set at step {t}")
            break
        say(f"bounds: Hessian norm on the path, step {t}")
        path.append({"step": t, "cost": evt.cost, "hessian_norm": hess(Kt, evt)})
    samp = []
    mask = system.mask(r)
    for k in range(int(samples)):
        D = np.where(mask, rng.standard_normal(K.shape), 0.0)
        nD = np.linalg.norm(D)
        if nD == 0:
            break
        D /= nD
        if np.sum(D * g) > 0:
            D = -D
        smax = _first_failure(lambda s: lqr.cost(system, K + s * D) <= lev, 1.0 / max(gn, 1.0),
                              rel_tol=5e-2, max_iter=12)[0]
        if not math.isfinite(smax) or smax <= 0:
            continue
        frac = float(rng.uniform(0.05, 0.95))
        Ks = K + frac * smax * D
        try:
            evs = lqr.evaluate(system, Ks)
        except UnstableControllerError:
            continue
        if evs.cost > lev:
            continue
        say(f"bounds: Hessian norm at sample {k + 1}/{samples}")
        samp.append({"cost": evs.cost, "hessian_norm": hess(Ks, evs), "fraction": frac})
    allv = [p["hessian_norm"] for p in path] + [s["hessian_norm"] for s in samp]
    return EmpiricalSmoothness(float(max(allv)), float(h0), path, samp, float(path_eta), total[0],
                               sorted(set(notes)))


@dataclass(frozen=True)
class FinalGap:
    """The actual ``C(K(T)) - C(K*)`` of the iteration with the paper's parameters.

    Attributes
    ----------
    eta : float
    T : int
    r : float
    kappa : float or None
        ``None``: exact projected gradient (``kappa`` at least the diameter).
    gap, relative_gap : float
        ``C(K(T)) - C*`` and its ratio to ``C*``.
    trace : list of (int, float)
        Costs along the run.
    monotone : bool
        Whether every recorded cost was below the previous one.
    """

    __repr__ = summary_repr

    eta: float
    T: int
    r: float
    kappa: float | None
    gap: float
    relative_gap: float
    trace: list[tuple[int, float]]
    monotone: bool


def final_gap(system: NetworkedSystem, *, r: float, eta: float, T: int, kappa: float | None = None,
              optimal: lqr.OptimalController | None = None, every: int = 0) -> FinalGap:
    """Run ``T`` steps of ``alg:main`` from ``K0`` (:func:`netlqr_theory.algorithm.run_algorithm`, exact
    projected gradient when ``kappa`` is ``None``, localized gradient otherwise) and return the actual
    final gap (floating point).

    Raises
    ------
    UnstableControllerError
        If an iterate leaves the stabilizing set (the gap is then undefined).

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=5)
    >>> fg = final_gap(sys, r=4, eta=0.02, T=300)
    >>> bool(0 <= fg.gap < 1e-9 * fg.trace[0][1]) and fg.monotone
    True
    """
    from ..algorithm import run_algorithm

    opt = optimal if optimal is not None else lqr.optimal_controller(system)
    run = run_algorithm(system, kappa=math.inf if kappa is None else float(kappa), r=float(r), eta=float(eta),
                        T=int(T), estimator="localized", step_size_check=None, optimal=opt)
    if run.status != "completed":
        raise UnstableControllerError(f"the iteration stopped: {run.message}", spectral_radius=None)
    every = every or max(1, int(T) // 20)
    cost = np.asarray(run.cost, float)
    idx = sorted(set(range(0, cost.size, every)) | {cost.size - 1})
    trace = [(int(t), float(cost[t])) for t in idx]
    gap = float(run.final_cost - opt.cost)
    mono = bool(np.all(np.diff(cost) <= 0))
    return FinalGap(float(eta), int(T), float(r), kappa, gap, float(gap / opt.cost), trace, mono)


__all__ = ["SmoothnessSearch", "hessian_vector_product", "HessianOperator", "HessianNorm", "restricted_hessian_norm", "largest_stable_step",
           "largest_descent_step", "OneStep", "one_step_descent",
           "EmpiricalSmoothness", "empirical_smoothness", "FinalGap", "final_gap"]
