"""The localized gradient error ``||h_i(K) - grad_{K_i} C(K)||_F`` versus ``kappa``.

:func:`gradient_error_profile` (via
:func:`netlqr_theory.localized.localized_gradient_errors` on small systems,
per agent on large ones); the truncation measured is ``TRUNCATION``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .. import localized
from ..errors import InputError
from ..lqr import closed_loop_solver
from ..sed import envelope_fit, sparse_operand
from .common import as_controller, check_int, kappa_list, max_distance, to_json
from .measurement import NOISE_FLOOR, cost_in_eigenbasis, cost_matrix, eigh_solver, evaluation_of, local_cost_parts


# ============================================================= gradient error
TRUNCATION = ("h_i(K) = P_{M^r}[(1/n) sum_{j in N_i^kappa} grad_{K_i} C_j(K)] (exact local gradients of the costs "
              "of the agents within kappa hops; those outside are dropped), netlqr_theory.localized; error "
              "||h_i(K) - [P_{M^r} grad C(K)]_i||_F")


@dataclass(frozen=True)
class GradientErrorProfile:
    """The localized gradient error versus ``kappa`` (``lem:gradient_approximation`` (b)).

    Attributes
    ----------
    kappas : tuple of int
    r : float
        Control range of the projection (default: the diameter, so no truncation of ``K``).
    errors : ndarray, shape (n, len(kappas)) or (len(agents), len(kappas))
        ``||h_i(K) - [P_{M^r} grad C(K)]_i||_F``.
    max_error : tuple of float
        ``max_i`` per ``kappa`` (over ``agents`` when given).
    relative : tuple of float or None
        ``max_error / ||P_{M^r} grad C(K)||_F`` (``None`` at a stationary ``K`` such as ``K*``,
        where ``||grad C(K)|| <= 1e-9 max(1, C(K))`` and the ratio is meaningless).
    C, rho : float or None
        Envelope ``max_error(kappa) <= C rho^(kappa + 1)`` over the ``kappa`` with a positive error.
    truncation : str
    agents : tuple of int or None
        The agents measured (``None``: all).
    """

    kappas: tuple[int, ...]
    r: float
    errors: np.ndarray
    max_error: tuple[float, ...]
    relative: tuple[float, ...]
    C: float
    rho: float | None
    truncation: str
    agents: tuple[int, ...] | None = None

    def to_dict(self) -> dict:
        d = {"kappas": list(self.kappas), "r": self.r, "max_error": list(self.max_error),
             "relative": list(self.relative), "C": self.C, "rho": self.rho, "truncation": self.truncation}
        if self.agents is not None:
            d["agents"] = list(self.agents)
            d["agents_note"] = (f"errors of {len(self.agents)} representative agents only: max_error is a lower "
                                "bound of the maximum over all agents")
        return to_json(d)


def gradient_error_profile(system: Any, K: Any, *, kappas: Sequence[int] | None = None,
                           r: float | None = None, agents: Sequence[int] | None = None,
                           evaluation: Any = None, solver: Any = None) -> GradientErrorProfile:
    """``||h_i(K) - grad_{K_i} C(K)||_F`` for each agent and ``kappa`` (default ``0..d_max``).

    Uses :func:`netlqr_theory.localized.localized_gradient_errors` with the
    truncation stated in :data:`TRUNCATION`; the error vanishes once ``kappa``
    reaches the diameter.  With ``agents``, only those agents' errors are
    computed, each from the value matrix of the costs outside (or inside)
    ``N_i^kappa`` (:func:`_agent_gradient_errors`: ``O(|N| n^2)`` per agent on a
    symmetric closed loop instead of ``O(n^3)`` for all agents at once).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("cycle", n=9)
    >>> p = gradient_error_profile(s, s.K0)
    >>> p.kappas[-1], p.max_error[-1] < 1e-12, p.max_error[0] > 1e-6
    (4, True, True)
    >>> q = gradient_error_profile(s, s.K0, agents=[0, 4])
    >>> bool(np.allclose(q.errors, p.errors[[0, 4]], rtol=1e-9, atol=1e-12))
    True
    """
    K = as_controller(system, K)
    ev = evaluation_of(system, K, evaluation)
    g = system.graph
    dmax = max_distance(g)
    kap = kappa_list(kappas, range(dmax + 1))
    rr = float(dmax) if r is None else float(r)
    pg = system.project(ev.gradient, rr)
    ref = float(np.linalg.norm(pg))
    ags = None if agents is None else tuple(sorted({check_int(a, "agents") for a in agents}))
    if ags is not None and any(a >= g.n for a in ags):
        raise InputError(f"agents must be in 0..{g.n - 1}, got {list(ags)}", culprit="agents")
    if ags is None:
        errs = np.zeros((g.n, len(kap)))
        for c, k in enumerate(kap):
            if not g.within(k).all():        # every agent within kappa: h_i is the exact gradient, error 0
                errs[:, c] = localized.localized_gradient_errors(system, K, k, rr)
    else:
        errs = _agent_gradient_errors(system, K, ev, ags, kap, rr, solver)
    mx = tuple(float(v) for v in errs.max(axis=0)) if errs.size else tuple(0.0 for _ in kap)
    stationary = not ref > 1e-9 * max(1.0, abs(ev.cost))
    rel = tuple(None if stationary else v / ref for v in mx)
    # only errors well above rounding are fitted
    floor = NOISE_FLOOR * max(max(mx, default=0.0), ref)
    keep = [(k, e) for k, e in zip(kap, mx) if e > floor]
    if keep:
        C, rho, _ = envelope_fit([k + 1.0 for k, _ in keep], [e for _, e in keep])
    else:
        C, rho = 0.0, None
    errs.setflags(write=False)
    return GradientErrorProfile(kap, rr, errs, mx, rel, float(C), rho, TRUNCATION, ags)


def _agent_gradient_errors(system: Any, K: np.ndarray, ev: Any, agents: Sequence[int], kappas: Sequence[int],
                           r: float, solver: Any = None) -> np.ndarray:
    """``||h_i(K) - [P_{M^r} grad C(K)]_i||_F`` for the given agents only (derived here).

    With ``S = N_i^kappa``, ``P^S`` the value matrix of ``sum_{j in S} (Q_j + K^T R_j K)`` and
    ``n P_K = P^S + P^{S^c}``, the localized gradient of :data:`TRUNCATION` differs from the exact one
    by ``h_i - grad_i = (2/n) [B^T P^{S^c} A_K Xi_K]_i`` (the ``R K Xi_K`` terms agree), so each
    error needs one row block of ``P^{S^c}`` -- or of ``n P_K - P^S`` when ``S`` is the smaller
    set.  On a symmetric closed loop ``A_K = V diag(lambda) V^T`` (the eigh solver),
    ``P^S = V ((V^T C_S V) / (1 - lambda_a lambda_b)) V^T`` with ``V^T C_S V`` of rank the support
    of ``C_S``; otherwise ``P^S`` is one Lyapunov solve.
    """
    n = system.n
    part = system.partition
    solver = solver if solver is not None else closed_loop_solver(system, K)
    eig = eigh_solver(solver)
    F = np.asarray(ev.closed_loop, float)
    FXi = sparse_operand(F, min_n=0) @ np.asarray(ev.Xi, float)
    Bs = sparse_operand(system.B, min_n=0)
    P = np.asarray(ev.P, float)
    if eig:
        V = solver.V
        VtFXi = V.T @ FXi
        BtV = np.asarray(Bs.T @ V)
    mask = system.mask(r)
    parts = [local_cost_parts(system, j) for j in range(n)]
    within = system.graph.within
    errs = np.zeros((len(agents), len(kappas)))
    for a, i in enumerate(agents):
        ui = part.u_index([i])
        bi = np.asarray(Bs[:, ui].todense()) if hasattr(Bs, "todense") else Bs[:, ui]
        full_row = None
        for c, k in enumerate(kappas):
            near = within(k)[i]
            inside = np.flatnonzero(near)
            outside = np.flatnonzero(~near)
            if outside.size == 0:
                continue                                   # h_i is the exact gradient
            use = outside if outside.size <= inside.size else inside
            xs = np.unique(np.concatenate([parts[j][0] for j in use]))
            us = np.unique(np.concatenate([parts[j][2] for j in use]))
            Qs = np.zeros((xs.size, xs.size))
            Rs = np.zeros((us.size, us.size))
            for j in use:
                px = np.searchsorted(xs, parts[j][0])
                pu = np.searchsorted(us, parts[j][2])
                Qs[np.ix_(px, px)] += parts[j][1]
                Rs[np.ix_(pu, pu)] += parts[j][3]
            if eig:
                Y = solver.divide(_sym(cost_in_eigenbasis((xs, Qs, us, Rs), K, V)))
                row = (BtV[ui] @ Y) @ VtFXi                # [B^T P^use A_K Xi]_i
            else:
                Puse = solver.solve_left(_sym(cost_matrix((xs, Qs, us, Rs), K, system.d_x)))
                row = bi.T @ (Puse @ FXi)
            if use is inside:
                if full_row is None:
                    full_row = n * ((bi.T @ P) @ FXi)
                row = full_row - row
            d = (2.0 / n) * row * mask[ui]
            errs[a, c] = float(np.linalg.norm(d))
    return errs

def _sym(X: np.ndarray) -> np.ndarray:
    return 0.5 * (X + X.T)

__all__ = ["GradientErrorProfile", "gradient_error_profile", "TRUNCATION"]
