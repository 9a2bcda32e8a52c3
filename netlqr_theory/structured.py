"""Structured reference controllers in ``M^r`` and the bracket on the best structured cost.

The paper's main theorem (``theorem:main theorem``) compares a controller
``K in M^r`` with the centralized optimum ``K*``.  The best cost over ``M^r``,

    C_r* = inf { C(K) : K in M^r, rho(A - B K) < 1 },

is not known in closed form, so it is reported as a bracket

    lower <= C(K*) <= C_r* <= upper,

* ``lower``: a certified lower bound on ``C(K*)`` (hence on ``C_r*``) from the
  DARE solution and, when given, SDP dual points, repaired to exact
  feasibility (:func:`netlqr_theory.sdp.dual.optimal_cost_lower_bound`);
* ``upper``: the best cost among stabilizing candidates in ``M^r`` -- the
  structured SDP controller (:func:`netlqr_theory.sdp.structured_sdp_controller`),
  the truncation ``P_{M^r}(K*)`` (if it stabilizes), and
  :func:`projected_gradient_descent` started from each -- certified by the
  enclosure layer when possible, otherwise the exact floating-point Lyapunov
  cost.  Every candidate is reported, with the method that won.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> s = paper_system("line", n=12)
>>> b = structured_bracket(s, 1, sdp=False)
>>> b.lower <= b.optimal_cost <= b.upper and b.best_method.endswith("+pgd")
True
>>> all(c.in_Mr for c in b.candidates if c.K is not None)
True
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .certify import certified_evaluation
from .display import summary_repr
from .errors import InputError, UnstableControllerError
from .lqr import evaluate, optimal_controller
from .sdp import structured_sdp_controller
from .sdp.dual import optimal_cost_lower_bound
from .serialize import jsonable
from .system import NetworkedSystem
from .validate import check_int, options_of


# ------------------------------------------------------------------------ descent
@dataclass(frozen=True, eq=False)
class DescentResult:
    """Result of :func:`projected_gradient_descent`.

    Attributes
    ----------
    K : ndarray
        The last iterate (in ``M^r``, stabilizing).
    cost : float
        Exact ``C(K)``.
    initial_cost : float
    iterations : int
    converged : bool
        True when the stopping test on the projected gradient was met.
    projected_gradient_norm : float
        ``||P_{M^r}(grad C(K))||_F`` at the last iterate.
    reason : str
        Why the iteration stopped.
    costs : tuple of float
        ``C`` after each accepted step (monotone non-increasing by the Armijo test).
    time : float
        Wall time (s).
    """

    __repr__ = summary_repr

    K: np.ndarray
    cost: float
    initial_cost: float
    iterations: int
    converged: bool
    projected_gradient_norm: float
    reason: str
    costs: tuple
    time: float


@dataclass(frozen=True)
class DescentOptions:
    """The stopping rule and line search of :func:`projected_gradient_descent`.

    Attributes
    ----------
    max_iter : int
        Largest number of accepted steps.
    gtol : float
        Converged when ``||G||_F^2 <= gtol^2 C(K)``.
    ftol : float
        Stop when a step lowers the cost by less than ``ftol C(K)``.
    armijo, shrink, max_backtracks : float, float, int
        Accept ``C(K+) <= C(K) - armijo t ||G||_F^2``; else ``t *= shrink``, at most ``max_backtracks`` times.
    """

    max_iter: int = 500
    gtol: float = 1e-7
    ftol: float = 1e-15
    armijo: float = 1e-4
    shrink: float = 0.5
    max_backtracks: int = 60


def projected_gradient_descent(system: NetworkedSystem, K0: Any, r: int, options: DescentOptions | None = None,
                               **fields: Any) -> DescentResult:
    """Projected gradient descent on ``C`` over ``M^r`` with Armijo backtracking.

    Iterates ``K+ = K - t G`` with ``G = P_{M^r}(grad C(K))`` (exact gradient,
    ``lem:policy gradient theorem``).  The trial step is the Barzilai-Borwein
    step ``<S, S> / <S, Y>`` of the last two iterates (first step:
    ``1 / (2 ||R + B^T P_K B||_2 ||Xi_K||_2)``), halved until ``K+``
    stabilizes and ``C(K+) <= C(K) - armijo * t ||G||_F^2``.  Since ``M^r``
    is a subspace and ``K0`` is projected first, every iterate lies in ``M^r``
    exactly, and costs never increase.

    Stops when ``||G||_F^2 <= gtol^2 C(K)`` (converged), when a step lowers the
    cost by less than ``ftol C(K)``, after ``max_iter`` steps, or when no
    acceptable step is found.

    Parameters
    ----------
    system : NetworkedSystem
    K0 : (d_u, d_x) array
        Start; projected onto ``M^r``; must stabilize after projection.
    r : int
        Control range.
    options : DescentOptions, optional
        The stopping rule and line search; its fields may be given one by one (``max_iter=200``).

    Returns
    -------
    DescentResult

    Raises
    ------
    UnstableControllerError
        If ``P_{M^r}(K0)`` does not stabilize.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import projected_gradient
    >>> s = paper_system("cycle", n=10)
    >>> res = projected_gradient_descent(s, s.K0, 1)
    >>> res.converged and res.cost < res.initial_cost
    True
    >>> bool(np.linalg.norm(projected_gradient(s, res.K, 1)) ** 2 <= 1e-14 * res.cost)
    True
    """
    o = options_of(DescentOptions, options, fields)
    r = check_int(r, "r", minimum=0)
    t_start = time.perf_counter()
    mask = system.mask(r)
    K = np.where(mask, np.asarray(K0, dtype=float), 0.0)
    ev = evaluate(system, K)
    c = ev.cost
    c0 = c
    G = np.where(mask, ev.gradient, 0.0)
    g2 = float(np.sum(G * G))
    H = system.R + system.B.T @ ev.P @ system.B
    t = 1.0 / (2.0 * np.linalg.norm(H, 2) * np.linalg.norm(ev.Xi, 2))
    costs = []
    reason = "max_iter reached"
    converged = False
    it = 0
    S = Y = None
    while True:
        if g2 <= o.gtol ** 2 * c:
            converged, reason = True, "projected gradient below tolerance"
            break
        if it >= o.max_iter:
            break
        if S is not None:
            sy = float(np.sum(S * Y))
            if sy > 0:
                t = float(np.sum(S * S)) / sy
        accepted = None
        for _ in range(o.max_backtracks):
            Kn = K - t * G
            try:
                evn = evaluate(system, Kn)
            except UnstableControllerError:
                t *= o.shrink
                continue
            if evn.cost <= c - o.armijo * t * g2:
                accepted = evn
                break
            t *= o.shrink
        if accepted is None:
            reason = "no step satisfies the Armijo condition (at numerical precision)"
            converged = g2 <= 1e-2 * o.gtol * c
            break
        it += 1
        Gn = np.where(mask, accepted.gradient, 0.0)
        S, Y = accepted.K - K, Gn - G
        decrease = c - accepted.cost
        K, ev, c, G = accepted.K, accepted, accepted.cost, Gn
        g2 = float(np.sum(G * G))
        costs.append(c)
        if decrease <= o.ftol * c:
            reason = "cost decrease below ftol"
            converged = g2 <= o.gtol ** 2 * c
            break
    return DescentResult(np.array(K), c, c0, it, converged, math.sqrt(g2), reason, tuple(costs),
                         time.perf_counter() - t_start)


# ------------------------------------------------------------------------ bracket
@dataclass(frozen=True, eq=False)
class Candidate:
    """One structured controller of a bracket.

    Attributes
    ----------
    method : str
        ``"sdp"``, ``"truncation"``, ``"sdp+pgd"`` or ``"truncation+pgd"``.
    K : ndarray or None
    cost : float
        Exact floating-point ``C(K)`` (``+inf`` when not stabilizing or missing).
    cost_upper : float or None
        Certified upper bound of ``C(K)`` (``None`` if not certified).
    stable : bool or None
    in_Mr : bool or None
        Exact membership in ``M^r``.
    rel_gap : float or None
        ``(cost - C(K*)) / C(K*)``.
    solve_time : float
        Time to produce this candidate (s; the descent time for ``+pgd``).
    status : str
        ``"ok"``, ``"unstable"``, or the SDP status when it did not solve.
    iterations : int or None
        Descent iterations (``+pgd`` only).
    note : str or None
    """

    __repr__ = summary_repr

    method: str
    K: np.ndarray | None
    cost: float
    cost_upper: float | None
    stable: bool | None
    in_Mr: bool | None
    rel_gap: float | None
    solve_time: float
    status: str
    iterations: int | None = None
    note: str | None = None


@dataclass(frozen=True, eq=False)
class StructuredBracket:
    """``lower <= C(K*) <= C_r* <= upper`` for one range ``r``.

    Attributes
    ----------
    r : int
    lower : float
        Lower bound on ``C_r*`` (certified when ``lower_certified``).
    lower_certified : bool
    lower_source : str
        Which value matrix gave ``lower`` (``"dare"`` or an SDP dual).
    upper : float
        Best candidate cost: its certified upper bound when ``upper_certified``,
        else its exact floating-point cost; ``+inf`` if no candidate stabilizes.
    upper_certified : bool
    best_method : str or None
    optimal_cost : float
        Floating-point ``C(K*)`` from the DARE.
    candidates : tuple of Candidate
    """

    __repr__ = summary_repr

    r: int
    lower: float
    lower_certified: bool
    lower_source: str
    upper: float
    upper_certified: bool
    best_method: str | None
    optimal_cost: float
    candidates: tuple

    @property
    def rel_width(self) -> float:
        """``(upper - lower) / lower``."""
        return (self.upper - self.lower) / self.lower if self.lower > 0 else math.inf

    @property
    def best(self) -> Candidate | None:
        """The winning candidate."""
        for c in self.candidates:
            if c.method == self.best_method:
                return c
        return None


def _candidate(system: NetworkedSystem, r: int, c_opt: float, certify: bool, method: str, K: Any, t: float,
               **fields: Any) -> Candidate:
    """One candidate evaluated (``fields``: the ``status``, ``iterations`` and ``note`` of :class:`Candidate`)."""
    status, iterations, note = fields.pop("status", "ok"), fields.pop("iterations", None), fields.pop("note", None)
    if fields:
        raise TypeError(f"unexpected field(s) {sorted(fields)}")
    if K is None:
        return Candidate(method, None, math.inf, None, None, None, None, t, status, iterations, note)
    in_mr = bool(np.all(np.where(system.mask(r), 0.0, K) == 0.0))
    try:
        c = evaluate(system, K).cost
    except UnstableControllerError:
        return Candidate(method, K, math.inf, None, False, in_mr, None, t,
                         "unstable" if status == "ok" else status, iterations, note)
    upper = None
    if certify:
        ce = certified_evaluation(system, K)
        if ce.cost.certified and ce.stable:
            upper = ce.cost.hi
    return Candidate(method, K, c, upper, True, in_mr, (c - c_opt) / c_opt, t, status, iterations, note)


@dataclass(frozen=True)
class BracketOptions:
    """What :func:`structured_bracket` tries.

    Attributes
    ----------
    sdp : bool
        Include the structured SDP controller (and descent from it).
    sdp_route, sdp_time_limit
        Passed to :func:`netlqr_theory.sdp.structured_sdp_controller`.
    descent : bool
        Run :func:`projected_gradient_descent` from every stabilizing candidate.
    descent_options : DescentOptions or dict, optional
        Its stopping rule and line search (a dict: the fields of :class:`DescentOptions`).
    certify : bool
        Certify the lower bound and the candidates' costs.
    """

    sdp: bool = True
    sdp_route: str = "auto"
    sdp_time_limit: float = 60.0
    descent: bool = True
    descent_options: DescentOptions | dict | None = None
    certify: bool = True

    @property
    def descent_rule(self) -> DescentOptions:
        """:attr:`descent_options` as a :class:`DescentOptions`."""
        d = self.descent_options
        return d if isinstance(d, DescentOptions) else options_of(DescentOptions, None, d)


def structured_bracket(system: NetworkedSystem, r: int, options: BracketOptions | None = None, *, optimal=None,
                       lower_bound=None, **fields: Any) -> StructuredBracket:
    """The bracket ``lower <= C_r* <= upper`` for controllers in ``M^r`` (module docstring).

    Parameters
    ----------
    system : NetworkedSystem
    r : int
        Control range.
    options : BracketOptions, optional
        Which candidates are tried and certified; its fields may be given one by one (``sdp=False``).
    optimal : OptimalController, optional
        The DARE optimum (computed if not given).
    lower_bound : DualBound, optional
        A precomputed certified lower bound on ``C(K*)`` (shared across ``r``).

    Returns
    -------
    StructuredBracket
    """
    o = options_of(BracketOptions, options, fields)
    r = check_int(r, "r", minimum=0)
    opt = optimal if optimal is not None else optimal_controller(system)
    if lower_bound is None:
        lower_bound = optimal_cost_lower_bound(system, optimal=opt, certify=o.certify)
    c_opt = opt.cost
    cands: list[Candidate] = []
    starts: list[tuple[str, np.ndarray]] = []
    if o.sdp:
        res = structured_sdp_controller(system, r, route=o.sdp_route, time_limit=o.sdp_time_limit)
        note = f"route {res.route}" + (f"; {res.message}" if res.message else "")
        cand = _candidate(system, r, c_opt, o.certify, "sdp", res.K, res.solve_time,
                          status="ok" if res.status == "optimal" else res.status, note=note)
        cands.append(cand)
        if cand.stable:
            starts.append(("sdp", cand.K))
    t0 = time.perf_counter()
    Kt = system.project(opt.K, r)
    cand = _candidate(system, r, c_opt, o.certify, "truncation", Kt, time.perf_counter() - t0)
    cands.append(cand)
    if cand.stable:
        starts.append(("truncation", cand.K))
    if o.descent:
        for name, K in starts:
            d = projected_gradient_descent(system, K, r, o.descent_rule)
            cands.append(_candidate(system, r, c_opt, o.certify, f"{name}+pgd", d.K, d.time,
                                    iterations=d.iterations, note=d.reason))
    good = [c for c in cands if c.stable and c.in_Mr]
    best, upper, upper_cert = None, math.inf, False
    if good:
        certified = [c for c in good if c.cost_upper is not None]
        if certified:
            best = min(certified, key=lambda c: c.cost_upper)
            upper, upper_cert = best.cost_upper, True
        else:
            best = min(good, key=lambda c: c.cost)
            upper = best.cost
    return StructuredBracket(r, lower_bound.lower, lower_bound.certified, lower_bound.source, upper, upper_cert,
                             None if best is None else best.method, c_opt, tuple(cands))


def structured_brackets(system: NetworkedSystem, rs: Sequence[int], **options: Any) -> list[StructuredBracket]:
    """:func:`structured_bracket` for each ``r`` in ``rs``, sharing the optimum and the lower bound.

    >>> from netlqr_theory.examples import paper_system
    >>> bs = structured_brackets(paper_system("line", n=10), [1, 3], sdp=False)
    >>> [b.r for b in bs], bs[0].upper >= bs[1].upper
    ([1, 3], True)
    """
    rs = [check_int(r, "r", minimum=0) for r in rs]
    if not rs:
        raise InputError("give at least one r", culprit="r")
    certify = options.get("certify", True)
    opt = options.pop("optimal", None) or optimal_controller(system)
    lb = options.pop("lower_bound", None)
    if lb is None:
        lb = optimal_cost_lower_bound(system, optimal=opt, certify=certify)
    return [structured_bracket(system, r, optimal=opt, lower_bound=lb, **options) for r in rs]


def brackets_report(brackets: Sequence[StructuredBracket]) -> dict:
    """Plain-JSON rows and brackets (the ``netlqr controllers --format json`` document).

    ``{"rows": [{"r", "method", "cost", "rel_gap", "stable", "in_Mr", "solve_time", ...}],
    "brackets": [{"r", "lower", "upper", "best_method", ...}]}``; non-finite
    costs (unstable or missing controllers) become ``null``
    (:func:`~netlqr_theory.serialize.jsonable` with ``nonfinite="null"``).

    >>> from netlqr_theory.examples import paper_system
    >>> rep = brackets_report(structured_brackets(paper_system("line", n=6), [1], sdp=False))
    >>> sorted(rep["brackets"][0]) [:4], rep["rows"][0]["method"]
    (['best_method', 'lower', 'lower_certified', 'lower_source'], 'truncation')
    """
    rows, out = [], []
    for b in brackets:
        for c in b.candidates:
            rows.append({"r": b.r, "method": c.method, "cost": c.cost, "rel_gap": c.rel_gap,
                         "stable": c.stable, "in_Mr": c.in_Mr, "solve_time": float(c.solve_time),
                         "cost_upper": c.cost_upper, "status": c.status, "iterations": c.iterations,
                         "note": c.note})
        out.append({"r": b.r, "lower": b.lower, "upper": b.upper,
                    "best_method": b.best_method, "lower_certified": b.lower_certified,
                    "lower_source": b.lower_source, "upper_certified": b.upper_certified,
                    "optimal_cost": b.optimal_cost,
                    "upper_rel_gap": (b.upper - b.optimal_cost) / b.optimal_cost})
    return jsonable({"rows": rows, "brackets": out}, nonfinite="null")


__all__ = ["DescentOptions", "DescentResult", "projected_gradient_descent", "BracketOptions", "Candidate",
           "StructuredBracket", "structured_bracket",
           "structured_brackets", "brackets_report"]
