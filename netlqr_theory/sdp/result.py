"""SDP-derived controllers, re-evaluated exactly.

An SDP solve produces ``Sigma`` and ``L``; the controller is
``K_sdp = L Sigma^{-1}`` and its reported cost is the exact Lyapunov cost
``C(K_sdp)`` (:func:`netlqr_theory.lqr.evaluate`), never the SDP objective,
which is kept only as a hint (``sdp_value``).  A solve that failed or was
inaccurate keeps its status: :attr:`SdpResult.solved` is true only for status
``"optimal"``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..display import summary_repr
from ..errors import SolverError, UnstableControllerError
from ..lqr import closed_loop, evaluate, spectral_radius
from ..system import NetworkedSystem
from .routes import RawSolution, RouteChoice


@dataclass(frozen=True, eq=False)
class SdpResult:
    """An SDP-derived controller and everything about how it was obtained.

    Attributes
    ----------
    route, solver, form : str
        The route (``netlqr_theory.sdp.routes``), its solver and SDP form.
    r : int or None
        The range of the structured form (``None``: centralized).
    status : str
        Normalized solver status; ``"optimal"`` only for a solved SDP.
    solver_status : str or None
        cvxpy's status string.
    K : ndarray or None
        ``K_sdp = L Sigma^{-1}`` (``None`` when the solver returned no point).
    cost : float
        Exact ``C(K_sdp)`` (``+inf`` when ``K_sdp`` does not stabilize or is missing).
    stable : bool or None
        ``rho(A - B K_sdp) < 1`` in floating point (``None``: no controller).
    spectral_radius : float or None
    in_Mr : bool or None
        Exact membership of ``K_sdp`` in ``M^r`` (structured form only).
    sdp_value : float or None
        The solver's objective value (a hint, not a cost).
    Sigma, L, P : ndarray or None
        Solver's covariance, ``L`` and value matrix ``P`` (the dual point).
    solve_time : float
        Wall time of the solve, including model building (s).
    solver_time : float or None
        Time the solver reports (s).
    peak_memory_mb : float or None
        Peak resident memory of the worker (isolated solves).
    isolated : bool
    choice : RouteChoice or None
        The estimates behind an automatic route choice.
    message : str or None
    """

    __repr__ = summary_repr

    route: str
    solver: str
    form: str
    r: int | None
    status: str
    solver_status: str | None
    K: np.ndarray | None
    cost: float
    stable: bool | None
    spectral_radius: float | None
    in_Mr: bool | None
    sdp_value: float | None
    Sigma: np.ndarray | None
    L: np.ndarray | None
    P: np.ndarray | None
    solve_time: float
    solver_time: float | None
    peak_memory_mb: float | None
    isolated: bool
    choice: RouteChoice | None
    message: str | None

    @property
    def solved(self) -> bool:
        """True only when the solver reported ``"optimal"`` and a stabilizing controller came out."""
        return self.status == "optimal" and bool(self.stable)

    def require_solved(self) -> "SdpResult":
        """Return ``self`` or raise :class:`~netlqr_theory.errors.SolverError` naming the status.

        >>> from netlqr_theory.examples import paper_system
        >>> from netlqr_theory.sdp import sdp_controller
        >>> sdp_controller(paper_system("line", n=3)).require_solved().status
        'optimal'
        """
        if not self.solved:
            raise SolverError(f"SDP route {self.route} did not solve: status {self.status}"
                              + (f" ({self.message})" if self.message else "")
                              + ("" if self.stable or self.K is None else "; K_sdp does not stabilize"),
                              status=self.status, route=self.route)
        return self


def finish(system: NetworkedSystem, raw: RawSolution, *, route: str, solver: str, form: str,
           r: int | None = None, choice: RouteChoice | None = None, K: np.ndarray | None = None) -> SdpResult:
    """Turn a raw solve into an :class:`SdpResult` with the exact cost of ``K_sdp``.

    ``K`` overrides ``L Sigma^{-1}`` (the structured form inverts block by block).

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import evaluate
    >>> from netlqr_theory.sdp.routes import RawSolution
    >>> s = paper_system("line", n=3); ev = evaluate(s, 0.5 * s.A)
    >>> raw = RawSolution("optimal", "optimal", ev.Xi, 0.5 * s.A @ ev.Xi, None, None, None, None, 0.0)
    >>> res = finish(s, raw, route="given", solver="none", form="covariance")
    >>> bool(np.allclose(res.K, 0.5 * s.A) and res.cost == ev.cost and res.solved)
    True
    """
    message = raw.message
    if K is None and raw.Sigma is not None and raw.L is not None:
        S = 0.5 * (raw.Sigma + raw.Sigma.T)
        try:
            K = np.linalg.solve(S, raw.L.T).T
        except np.linalg.LinAlgError:
            K = None
            message = (message + "; " if message else "") + "Sigma is singular"
        if K is not None and not np.all(np.isfinite(K)):
            K = None
            message = (message + "; " if message else "") + "L Sigma^-1 is not finite"
    cost, stable, rho, in_mr = float("inf"), None, None, None
    if K is not None:
        rho = spectral_radius(closed_loop(system, K))
        stable = bool(rho < 1.0)
        if stable:
            try:
                cost = evaluate(system, K).cost
            except UnstableControllerError:
                stable = False
        if r is not None:
            in_mr = bool(np.all(np.where(system.mask(r), 0.0, K) == 0.0))
    return SdpResult(route, solver, form, r, raw.status, raw.solver_status, K, cost, stable, rho, in_mr,
                     raw.value, raw.Sigma, raw.L, raw.P, raw.wall_time, raw.solver_time, raw.peak_memory_mb,
                     raw.isolated, choice, message)


__all__ = ["SdpResult", "finish"]
