"""A provably stabilizing controller in ``M^r`` when the user has none.

Algorithm 1 and the main theorem (``theorem:main theorem``) start from a
controller ``K(0) in M^r`` with ``rho(A - B K(0)) < 1``.  :func:`stabilizing_controller`
looks for one, cheapest candidate first, and returns it only with a proof:
an enclosure of ``rho(A - B K)`` (for the exact binary64 ``K`` and the exact
closed loop ``A - B K``, whose rounding is enclosed entrywise) whose upper end
is below 1.  The proof is a verified Lyapunov certificate
(:func:`netlqr_theory.certify.certify_stability`: ``Y - F^T Y F`` proven
positive definite and ``Y`` proven positive definite) sharpened by scaled
certificates (:func:`netlqr_theory.certify.spectral_radius_enclosure`).

Candidates, in this order:

1. ``zero``: ``K = 0`` (stabilizes exactly when ``A`` is stable);
2. ``K0``: the system's own ``K0``, when it is nonzero and lies in ``M^r``;
3. ``truncation``: ``P_{M^r}(K*)``, the projection of the LQR gain;
4. ``truncation x s``: the projection scaled by ``s`` in :data:`SCALES`;
5. ``B^+A``: ``P_{M^r}(B^+ A)`` (a dead-beat gain for agents with ``d_u^i >= d_x^i``);
6. ``sdp``: the structured SDP controller (:func:`netlqr_theory.sdp.structured_sdp_controller`);
7. ``discounted pgd``: projected gradient descent over ``M^r`` on the discounted
   systems ``(A / gamma, B / gamma)`` (for which ``K = 0`` stabilizes once
   ``gamma > rho(A)``), lowering ``gamma`` towards 1 as the closed loop allows
   (discount annealing); every iterate stays in ``M^r``.

With ``best=False`` (default) the first certified candidate is returned;
with ``best=True`` every candidate is tried, projected gradient descent on the
true cost is run from the best one, and the certified candidate of lowest cost
is returned.

When no candidate is certified, :class:`~netlqr_theory.errors.NoStabilizingControllerError`
says what was tried (with each floating ``rho``) and, where it finds one, an
eigenvalue of ``A`` outside the unit disc that every controller tried left in
place (a decentralized fixed mode of ``M^r`` in floating point: then no
controller in ``M^r`` stabilizes, and a larger ``r`` is needed).

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.examples import paper_system
>>> s = paper_system("line", n=6)
>>> res = stabilizing_controller(s.with_(A=1.3 * s.A), 1)
>>> res.rho.hi < 1 and bool(np.all(res.K[~s.mask(1)] == 0))
True
>>> bool(np.abs(np.linalg.eigvals(1.3 * s.A - s.B @ res.K)).max() <= res.rho.hi)
True
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .errors import NoStabilizingControllerError, UnstableControllerError
from .system import NetworkedSystem, as_matrix
from .validate import check_int

#: Scalings of the truncated LQR gain tried after the truncation itself.
SCALES = (0.5, 0.75, 1.25, 1.5, 0.25)

#: Rounds of discount annealing (each one projected gradient descent on a discounted system).
ANNEAL_ROUNDS = 40

#: Descent steps per annealing round.
ANNEAL_STEPS = 60

__all__ = ["Attempt", "StabilizingController", "stabilizing_controller", "certify_controller", "SCALES"]


@dataclass(frozen=True)
class Attempt:
    """One candidate tried by :func:`stabilizing_controller`.

    Attributes
    ----------
    method : str
    rho_estimate : float
        Floating ``rho(A - B K)`` (``nan`` when the candidate could not be built).
    stable : bool or None
        Certified verdict on ``rho(A - B K) < 1`` (``None``: undecided or not built).
    cost : float
        Floating ``C(K)`` (``inf`` when not stabilizing).
    note : str or None
    """

    method: str
    rho_estimate: float
    stable: bool | None
    cost: float = math.inf
    note: str | None = None

    def to_dict(self) -> dict:
        f = (lambda x: float(x) if math.isfinite(x) else None)
        return {"method": self.method, "rho_estimate": f(self.rho_estimate), "stable": self.stable,
                "cost": f(self.cost), "note": self.note}


@dataclass(frozen=True, eq=False)
class StabilizingController:
    """A controller ``K in M^r`` with a proof of ``rho(A - B K) < 1``.

    Attributes
    ----------
    K : (d_u, d_x) ndarray
        The controller; its entries outside ``M^r`` are exactly zero.
    r : int
    rho : Enclosure
        Certified enclosure of ``rho(A - B K)``; ``rho.hi < 1``.
    method : str
        The candidate that won (see the module docstring).
    cost : float
        Floating-point ``C(K)`` (exact Lyapunov evaluation).
    cost_enclosure : Enclosure or None
        Certified enclosure of ``C(K)`` (``None`` when it could not be certified).
    tried : tuple of Attempt
        Every candidate tried, in order.
    seconds : float
    cost_note : str or None
        Why ``cost_enclosure`` is ``None`` (including an error of the certification, never hidden).
    """

    K: np.ndarray
    r: int
    rho: Any
    method: str
    cost: float
    cost_enclosure: Any
    tried: tuple
    seconds: float = 0.0
    cost_note: str | None = None

    def to_dict(self) -> dict:
        """Plain JSON (the controller as a nested list)."""
        ce = self.cost_enclosure
        return {"r": self.r, "method": self.method, "rho_enclosure": [self.rho.lo, self.rho.hi],
                "rho_method": self.rho.method, "cost": float(self.cost),
                "cost_enclosure": None if ce is None or not ce.certified else [ce.lo, ce.hi],
                "cost_note": self.cost_note, "tried": [a.to_dict() for a in self.tried], "K": np.asarray(self.K).tolist()}

    def __repr__(self) -> str:
        return (f"StabilizingController(r={self.r}, method={self.method!r}, rho in [{self.rho.lo:.6g}, "
                f"{self.rho.hi:.6g}], cost={self.cost:.6g}, tried={len(self.tried)})")


def _rho_float(system: NetworkedSystem, K: np.ndarray) -> float:
    from .lqr import closed_loop, spectral_radius

    try:
        return spectral_radius(closed_loop(system, K))
    except np.linalg.LinAlgError:
        return math.nan


def certify_controller(system: NetworkedSystem, K: Any) -> tuple[bool | None, Any]:
    """Certified verdict on ``rho(A - B K) < 1`` and an enclosure of ``rho(A - B K)``.

    The closed loop is enclosed entrywise (:func:`netlqr_theory.certify.evaluation.closed_loop_midrad`,
    so the rounding of ``B K`` and of the subtraction is accounted for), a Lyapunov certificate decides
    stability, and scaled certificates tighten the enclosure.  Returns ``(stable, rho)`` with
    ``stable`` True (proven ``< 1``), False (proven ``> 1``) or None (undecided).

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("cycle", n=5)
    >>> ok, rho = certify_controller(s, s.K0)
    >>> ok, rho.hi < 1, bool(rho.contains(np.abs(np.linalg.eigvals(s.A)).max()))
    (True, True, True)
    """
    from .certify import spectral_radius_enclosure
    from .certify.evaluation import closed_loop_midrad
    from .certify.primitives import certify_stability

    K = as_matrix(K, "K", (system.d_u, system.d_x))
    F = closed_loop_midrad(system, K)
    est = _rho_float(system, K)
    cert = certify_stability(F, estimate=est if math.isfinite(est) else None)
    if cert.stable is not True:
        return cert.stable, cert.rho
    rho = cert.rho
    if math.isfinite(est) and est > 0:
        tight = spectral_radius_enclosure(F, estimate=est)
        if tight.certified:
            rho = rho.intersect(tight)
    return True, rho


def _fixed_modes(system: NetworkedSystem, r: int, Ks: list[np.ndarray], seed: int = 0) -> list[complex]:
    """Eigenvalues of ``A`` with ``|lambda| >= 1`` that are also eigenvalues of ``A - B K`` for every ``K``
    tried and for random ``K in M^r`` (floating-point evidence of a decentralized fixed mode)."""
    A = np.asarray(system.A, float)
    lam = np.linalg.eigvals(A)
    cand = [complex(l) for l in lam if abs(l) >= 1 - 1e-9]
    if not cand:
        return []
    rng = np.random.default_rng(seed)
    M = system.mask(r)
    scale = max(1.0, float(np.abs(A).max())) / max(float(np.abs(system.B).max()), 1e-300)
    trials = [K for K in Ks if K is not None] + [np.where(M, rng.standard_normal(M.shape), 0.0) * scale
                                                  for _ in range(3)]
    out = []
    for l in cand:
        tol = 1e-6 * max(1.0, abs(l))
        if all(np.min(np.abs(np.linalg.eigvals(A - system.B @ K) - l)) <= tol for K in trials):
            out.append(l)
    return out


def _discounted(system: NetworkedSystem, gamma: float) -> NetworkedSystem:
    return system.with_(A=system.A / gamma, B=system.B / gamma, K0=None, check_stabilizable=False)


def _anneal(system: NetworkedSystem, r: int, K: np.ndarray, rounds: int, steps: int,
            deadline: float) -> tuple[np.ndarray | None, str]:
    """Discount annealing: descent on ``(A / gamma, B / gamma)`` with ``gamma`` lowered towards 1."""
    from .structured import projected_gradient_descent

    rho = _rho_float(system, K)
    if not math.isfinite(rho):
        return None, "floating rho undefined"
    gamma = max(rho, 1e-3) * 1.05
    history = []
    for k in range(rounds):
        if time.perf_counter() > deadline:
            return None, f"time limit after {k} rounds (gamma = {gamma:.4g})"
        try:
            d = projected_gradient_descent(_discounted(system, gamma), K, r, max_iter=steps, gtol=1e-6)
        except UnstableControllerError:
            return None, f"descent left the stable set at gamma = {gamma:.4g}"
        K = d.K
        rho = _rho_float(system, K)
        if rho < 1:
            note = f"{k + 1} rounds, final gamma = {gamma:.4g}"
            try:                   # a few steps on the true cost move K away from the boundary
                K = projected_gradient_descent(system, K, r, max_iter=steps, gtol=1e-6).K
                note += f", then {steps} steps at most on C"
            except UnstableControllerError:
                pass
            return K, note
        history.append(rho)
        if len(history) >= 4 and history[-4] - rho <= 1e-4 * rho:
            return None, f"rho(A - B K) stalled at {rho:.6g} after {k + 1} rounds (gamma = {gamma:.4g})"
        # the next discounted system must keep K stabilizing: gamma > rho; approach rho, never below 1
        gamma = max(rho * 1.01, 0.5 * (gamma + rho), 1.0 + 1e-6)
    return None, f"{rounds} rounds without rho(A - B K) < 1 (last rho {rho:.6g})"


def stabilizing_controller(system: NetworkedSystem, r: int, *, best: bool = False, sdp: bool = True,
                           descent: bool = True, extra: Mapping[str, Any] | None = None,
                           sdp_time_limit: float = 60.0, time_limit: float = 600.0) -> StabilizingController:
    """A controller in ``M^r`` with a certified ``rho(A - B K) < 1`` (module docstring).

    Parameters
    ----------
    system : NetworkedSystem
    r : int
        Control range: the result lies in ``M^r`` (``system.mask(r)``) exactly.
    best : bool
        False: the first certified candidate (cheapest first).  True: try every
        candidate, descend from the best, return the certified one of lowest cost.
    sdp : bool
        Try the structured SDP controller.
    descent : bool
        Try discount-annealed projected gradient descent (and, with ``best``, descent on ``C``).
    extra : mapping name -> (d_u, d_x) array, optional
        Further candidates (projected onto ``M^r``), tried after the cheap ones.
    sdp_time_limit : float
        Time budget of the SDP solve (s).
    time_limit : float
        Overall budget of the descent candidates (s).

    Returns
    -------
    StabilizingController

    Raises
    ------
    NoStabilizingControllerError
        No candidate was certified; ``tried`` lists them, ``fixed_modes`` the
        eigenvalues of ``A`` that no controller tried could move.
    InputError
        ``r`` is not a non-negative integer.
    """
    r = check_int(r, "r", minimum=0)
    t0 = time.perf_counter()
    c = _Candidates(system, r, best)
    _try_cheap(c, extra)
    if sdp and not c.done():
        _try_sdp(c, sdp_time_limit)
    if descent:
        _try_descent(c, t0 + float(time_limit))
    if not c.certified:
        raise _none_certified(c)
    return _chosen(c, t0)


class _Candidates:
    """The candidates :func:`stabilizing_controller` has tried: each controller (projected onto ``M^r``)
    certified at most once, every attempt listed in order."""

    def __init__(self, system: NetworkedSystem, r: int, best: bool) -> None:
        self.system, self.r, self.best = system, r, best
        self.mask = system.mask(r)
        self.tried: list[Attempt] = []
        self.certified: list[tuple[str, np.ndarray, Any, float]] = []
        self.seen: list[np.ndarray] = []
        self.seen_by: list[Attempt] = []

    def failed(self, method: str, note: str) -> None:
        """A candidate that could not be built."""
        self.tried.append(Attempt(method, math.nan, None, math.inf, note))

    def consider(self, method: str, K: Any, note: str | None = None) -> bool:
        """Try one controller: certified stable (True) or not."""
        from .lqr import evaluate

        if K is None:
            self.tried.append(Attempt(method, math.nan, None, math.inf, note))
            return False
        K = np.where(self.mask, np.asarray(K, float), 0.0)
        same = next((a for S, a in zip(self.seen, self.seen_by) if np.array_equal(K, S)), None)
        if same is not None:                 # listed, not certified twice
            self.tried.append(Attempt(method, same.rho_estimate, same.stable, same.cost,
                                      f"the same controller as {same.method}"))
            return False
        est = _rho_float(self.system, K)
        if not (math.isfinite(est) and est < 1 + 1e-6):
            self.tried.append(Attempt(method, est, None if not math.isfinite(est) else False, math.inf, note))
            self.seen.append(K)
            self.seen_by.append(self.tried[-1])
            return False
        stable, rho = certify_controller(self.system, K)
        c = math.inf
        if stable:
            try:
                c = evaluate(self.system, K).cost
            except UnstableControllerError:
                pass
            self.certified.append((method, K, rho, c))
        self.tried.append(Attempt(method, est, stable, c, note))
        self.seen.append(K)
        self.seen_by.append(self.tried[-1])
        return bool(stable)

    def done(self) -> bool:
        """A certified controller is found and the first one is asked for."""
        return bool(self.certified) and not self.best


def _try_cheap(c: _Candidates, extra: Mapping[str, Any] | None) -> None:
    """Zero, the system's ``K0``, the truncated optimum and its scalings, ``B^+ A``, the user's candidates."""
    from .lqr import optimal_controller

    system, r = c.system, c.r
    c.consider("zero", np.zeros((system.d_u, system.d_x)))
    if not c.done() and np.any(system.K0):
        K0 = np.asarray(system.K0, float)
        if np.all(K0[~c.mask] == 0):
            c.consider("K0", K0)
        else:
            c.failed("K0", f"the system's K0 is not in M^{r}")
    Kstar = None
    if not c.done():
        try:
            Kstar = optimal_controller(system).K
        except Exception as exc:              # noqa: BLE001 - an unsolvable DARE leaves the other candidates
            c.failed("truncation", f"K* unavailable: {exc}")
    if Kstar is not None and not c.done():
        c.consider("truncation", Kstar)
        for s in SCALES:
            if c.done():
                break
            c.consider(f"truncation x {s:g}", s * Kstar)
    if not c.done():
        try:
            Kp = np.linalg.pinv(np.asarray(system.B, float)) @ np.asarray(system.A, float)
        except np.linalg.LinAlgError:
            Kp = None
        c.consider("B^+A", Kp, None if Kp is not None else "pseudo-inverse failed")
    for name, K in (extra or {}).items():
        if c.done():
            break
        c.consider(str(name), as_matrix(K, str(name), (system.d_u, system.d_x)))


def _try_sdp(c: _Candidates, time_limit: float) -> None:
    """The structured SDP controller (a failed solve is one failed candidate)."""
    try:
        from .sdp import structured_sdp_controller

        with warnings.catch_warnings():       # an inaccurate solve is judged by the certificate
            warnings.simplefilter("ignore")
            res = structured_sdp_controller(c.system, c.r, time_limit=time_limit)
        c.consider("sdp", res.K, None if res.K is not None else f"SDP status {res.status}")
    except Exception as exc:              # noqa: BLE001 - a failed solve is one failed candidate
        c.failed("sdp", f"SDP failed: {exc}")


def _try_descent(c: _Candidates, deadline: float) -> None:
    """Discount-annealed descent when nothing is certified yet; with ``best``, descent on ``C`` from the
    cheapest certified candidate (a descended candidate is not descended again)."""
    system, r = c.system, c.r
    if not c.certified:
        K, note = _anneal(system, r, np.zeros((system.d_u, system.d_x)), ANNEAL_ROUNDS, ANNEAL_STEPS, deadline)
        c.consider("discounted pgd", K, note)
    if not (c.best and c.certified):
        return
    m, K = min(c.certified, key=lambda x: x[3])[:2]
    if m.endswith("pgd"):
        return
    from .structured import projected_gradient_descent

    try:
        d = projected_gradient_descent(system, K, r)
        c.consider(f"{m}+pgd", d.K, d.reason)
    except UnstableControllerError as exc:
        c.failed(f"{m}+pgd", str(exc))


def _none_certified(c: _Candidates) -> NoStabilizingControllerError:
    """The error when no candidate is certified: what was tried and, when one stays, the fixed mode."""
    r, tried = c.r, c.tried
    fixed = _fixed_modes(c.system, r, [np.where(c.mask, K, 0.0) for K in c.seen])
    parts = [f"{a.method} (rho {a.rho_estimate:.4g})" if math.isfinite(a.rho_estimate)
             else f"{a.method} ({a.note})" for a in tried]
    if any(a.stable is None and math.isfinite(a.rho_estimate) and a.rho_estimate < 1 for a in tried):
        parts.append("floating rho < 1 for some, but stability could not be certified")
    msg = f"no controller in M^{r} was proven to stabilize (rho(A - B K) < 1): tried " + ", ".join(parts)
    if fixed:
        l = fixed[0]
        msg += (f"; the eigenvalue {l:.6g} of A (|lambda| = {abs(l):.4g}) stayed in A - B K for every "
                f"controller tried and for random ones in M^{r}, so it looks like a fixed mode of M^{r} "
                "(floating point): no controller in M^{r} can move it; try a larger r")
    else:
        msg += "; try a larger r, or give a stabilizing K0 in the spec"
    return NoStabilizingControllerError(msg, r=r, tried=tuple(tried), fixed_modes=tuple(fixed))


def _chosen(c: _Candidates, t0: float) -> StabilizingController:
    """The certified candidate returned (the cheapest with ``best``, else the first), its cost certified
    when it can be."""
    if c.best:
        method, K, rho, cost = min(c.certified, key=lambda x: x[3])
    else:
        method, K, rho, cost = c.certified[0]
    cost_enc, cost_note = None, None
    try:
        from .certify import certified_evaluation

        ce = certified_evaluation(c.system, K)
        if ce.cost.certified:
            cost_enc = ce.cost
        else:
            cost_note = f"C(K) not certified: {ce.cost.reason or 'no reason given'}"
    except Exception as exc:                   # noqa: BLE001 - the cost is a by-product; rho is the claim
        cost_note = f"C(K) not certified: the certification failed ({type(exc).__name__}: {exc})"
    K = np.array(K)
    K.setflags(write=False)
    return StabilizingController(K, c.r, rho, method, float(cost), cost_enc, tuple(c.tried), time.perf_counter() - t0,
                                 cost_note)
