"""The front doors of the SDP controllers: choose a route, solve, finish the result.

:func:`sdp_controller` solves the centralized LQR SDP (the covariance or value
form of :mod:`netlqr_theory.sdp.covariance`), :func:`structured_sdp_controller`
the structured one of :mod:`netlqr_theory.sdp.structured`; both go through
:mod:`netlqr_theory.sdp.routes` (solver and form per size, memory estimates,
isolated solves) and return an :class:`~netlqr_theory.sdp.result.SdpResult`.
The builders never import this module, so the routes may import them.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..validate import check_int
from . import routes
from .result import finish
from .structured import controller_from_block_diagonal


def sdp_controller(system, *, route: str = "auto", time_limit: float = 60.0,
                   memory_limit_mb: float | None = None, isolate: bool | None = None):
    """The SDP-derived centralized optimal controller ``K_sdp = L Sigma^{-1}``, exactly re-evaluated.

    Solves the covariance form or the value form (module docstring) with the
    route chosen by :func:`netlqr_theory.sdp.routes.choose_route` (or the one
    named), then evaluates ``C(K_sdp)`` with the exact Lyapunov solver.  In
    exact arithmetic ``K_sdp = K*`` (the DARE controller) and
    ``C(K_sdp) = C(K*)``.

    Parameters
    ----------
    system : NetworkedSystem
    route : str
        ``"auto"`` or a name of :data:`netlqr_theory.sdp.routes.ROUTES` with a centralized form.
    time_limit : float
        Solver time budget (s).
    memory_limit_mb : float, optional
        Address-space cap of an isolated solve (default
        :func:`~netlqr_theory.sdp.routes.default_memory_limit_mb`); solves
        estimated above it are refused.
    isolate : bool, optional
        See :func:`netlqr_theory.sdp.routes.solve`.

    Returns
    -------
    SdpResult
        Check :attr:`~netlqr_theory.sdp.result.SdpResult.status`: a failed or
        inaccurate solve is reported as such (``require_solved()`` raises).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import optimal_controller
    >>> s = paper_system("cycle", n=6)
    >>> res = sdp_controller(s)
    >>> res.status, res.route
    ('optimal', 'clarabel-covariance')
    >>> bool(abs(res.cost - optimal_controller(s).cost) <= 1e-8 * res.cost)
    True
    """
    choice = None
    if route == "auto":
        choice = routes.choose_route("centralized", d_x=system.d_x, d_u=system.d_u, time_limit=time_limit,
                                     memory_limit_mb=memory_limit_mb)
        if choice.route is None:
            raw = routes.RawSolution("refused", None, None, None, None, None, None, None, 0.0,
                                     message=choice.reason)
            return finish(system, raw, route="none", solver="none", form="covariance", choice=choice)
        route = choice.route
    if route not in routes.ROUTES or routes.ROUTES[route][1] == "structured":
        names = [k for k, v in routes.ROUTES.items() if v[1] != "structured"]
        raise InputError(f"unknown centralized route {route!r}: choose auto or one of {', '.join(names)}",
                         culprit="route")
    solver, form = routes.ROUTES[route]
    data = routes.SdpData(form, system.A, system.B, system.Q, system.R, system.Psi, system.sigma0)
    raw = routes.solve(data, route, time_limit=time_limit, memory_limit_mb=memory_limit_mb, isolate=isolate)
    return finish(system, raw, route=route, solver=solver, form=form, choice=choice)


def structured_sdp_controller(system, r: int, *, route: str = "auto", time_limit: float = 60.0,
                              memory_limit_mb: float | None = None, isolate: bool | None = None):
    """A feasible, stabilizing controller in ``M^r`` from the structured SDP (module docstring).

    Parameters
    ----------
    system : NetworkedSystem
    r : int
        Control range (``def:Mr``), ``r >= 0``.
    route : str
        ``"auto"``, ``"clarabel-structured"`` or ``"scs-structured"``.
    time_limit, memory_limit_mb, isolate
        As in :func:`sdp_controller`.

    Returns
    -------
    SdpResult
        ``K`` is in ``M^r`` exactly (``in_Mr``); its exact cost is at least
        ``C(K*)`` and at most the SDP value (up to the solver's tolerance).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import optimal_controller
    >>> s = paper_system("line", n=6)
    >>> res = structured_sdp_controller(s, 1)
    >>> res.status, res.in_Mr, res.stable
    ('optimal', True, True)
    >>> bool(res.cost >= optimal_controller(s).cost)
    True
    """
    r = check_int(r, "r", minimum=0)
    mask = system.mask(r)
    fronts = routes.elimination_fronts(routes.structured_lmi_pattern(system.A, system.B, system.Psi, mask,
                                                                      system.state_dims))
    front_sum4 = float(np.sum(fronts ** 4))
    choice = None
    if route == "auto":
        choice = routes.choose_route("structured", d_x=system.d_x, d_u=system.d_u, time_limit=time_limit,
                                     memory_limit_mb=memory_limit_mb, front_sum4=front_sum4)
        if choice.route is None:
            raw = routes.RawSolution("refused", None, None, None, None, None, None, None, 0.0,
                                     message=choice.reason)
            return finish(system, raw, route="none", solver="none", form="structured", r=r, choice=choice)
        route = choice.route
    if route not in routes.ROUTES or routes.ROUTES[route][1] != "structured":
        names = [k for k, v in routes.ROUTES.items() if v[1] == "structured"]
        raise InputError(f"unknown structured route {route!r}: choose auto or one of {', '.join(names)}",
                         culprit="route")
    solver, form = routes.ROUTES[route]
    data = routes.SdpData("structured", system.A, system.B, system.Q, system.R, system.Psi, system.sigma0,
                          mask, tuple(system.state_dims))
    raw = routes.solve(data, route, time_limit=time_limit, memory_limit_mb=memory_limit_mb, isolate=isolate,
                       front_sum4=front_sum4)
    K = None
    if raw.Sigma is not None and raw.L is not None:
        L = np.where(mask, raw.L, 0.0)
        K = controller_from_block_diagonal(L, raw.Sigma, system.state_dims)
    return finish(system, raw, route=route, solver=solver, form=form, r=r, choice=choice, K=K)


__all__ = ["sdp_controller", "structured_sdp_controller"]
