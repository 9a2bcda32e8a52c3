"""Algorithm 1 with local work per agent: each localized gradient computed on the agent's own neighbourhood.

Agent ``i``'s update direction (``alg:main``, estimator (a); ``netlqr_theory.localized``) is

    h_i = P_{M^r}( (2/n) ( [R_i]_ii K_i - B_ii^T [S_i]_{i,:} F ) Xi_K ),
    S_i = M_(i) + F^T S_i F,   M_(i) = sum_{j in N_i^kappa} (Q_j + K^T R_j K),   F = A - B K.

Here ``S_i`` is solved on the ball ``B_i`` of agents within ``kappa + r + t`` hops of ``i`` (``t`` the
truncation radius): the restricted equation ``S~ = M_(i)|B + F|B^T S~ F|B`` is a dense Lyapunov
equation of the ball's size, independent of ``n``.  Padded with zeros, ``S~`` has the global residual
``Res_i = M_(i) + F^T S~ F - S~``, supported on ``B_i`` plus one hop, so (``.stein``)
``||S_i - S~||_2 <= S ||Res_i||_2`` with the engine's certified ``S >= sum_t ||F^t||_2^2``; the error
of ``h_i`` follows (:attr:`LocalGradient.errors`, floating point: the local residuals are computed
in binary64 without rounding bounds).  ``Xi_K`` comes from the sparse engine once per step (work
linear in ``n``), warm-started from the previous step.

With ``scheduler`` (a Dask scheduler address, or a ``distributed.Client``) the agents are processed
in blocks as Dask tasks; the arithmetic of each agent is the same, so the results are identical.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory.localized import localized_gradient
>>> sys = paper_system("line", n=30)
>>> K = 0.05 * sys.project(np.ones((30, 30)), 1)
>>> lg = local_localized_gradient(sys, K, kappa=2, r=1, radius=40)
>>> D = lg.h.toarray() - localized_gradient(sys, K, 2, 1)
>>> bool(np.all(np.linalg.norm(D, axis=1) <= lg.errors)), bool(lg.errors.max() < 1e-4)
(True, True)
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from ..display import summary_repr
from ..errors import InputError
from ..localized import check_range_float
from ..system import NetworkedSystem
from ..system_sparse import adjacency_csr
from .data import sparse_data
from .evaluation import SparseSettings, closed_loop, sparse_certified_evaluation
from .matrices import abs_norm2_upper, as_csr

#: Agents per Dask task.
BLOCK_AGENTS = 256
#: Engine settings of the steps: a finer truncation than the cost needs, since ``h`` is first order in
#: the error of ``Xi_K``.
LOCAL_SETTINGS = SparseSettings(threshold=1e-8, max_fill=1.0)


def ball(adj: sp.csr_array, i: int, radius: int) -> np.ndarray:
    """Agents within ``radius`` hops of ``i`` (sorted), by breadth-first search on the sparse adjacency."""
    seen = np.zeros(adj.shape[0], bool)
    seen[i] = True
    frontier = np.array([i])
    for _ in range(int(radius)):
        if not frontier.size:
            break
        nb = np.unique(np.concatenate([adj.indices[adj.indptr[v]:adj.indptr[v + 1]] for v in frontier]))
        nb = nb[~seen[nb]]
        seen[nb] = True
        frontier = nb
    return np.flatnonzero(seen)


@dataclass(frozen=True)
class LocalProblem:
    """What agent-local work needs, shipped once to every worker."""

    F: sp.csr_array
    K: sp.csr_array
    Xi: sp.csr_array
    B: sp.csr_array
    adj: sp.csr_array
    x_off: np.ndarray
    u_off: np.ndarray
    localQ: Any
    localR: Any
    n: int
    kappa: float
    r: float
    radius: int
    S: float
    xi_err: float
    f_norm: float
    xi_norm: float


def _coords(off: np.ndarray, agents: np.ndarray) -> np.ndarray:
    return np.concatenate([np.arange(off[a], off[a + 1]) for a in agents]) if agents.size else np.zeros(0, int)


def agent_gradient(pb: LocalProblem, i: int) -> tuple[np.ndarray, np.ndarray, float]:
    """``(columns, h_i on them, error bound)`` for agent ``i`` (module docstring)."""
    adj, n = pb.adj, pb.n
    kap = int(min(pb.kappa, n)) if math.isfinite(pb.kappa) else n
    rr = int(min(pb.r, n)) if math.isfinite(pb.r) else n
    near = ball(adj, i, kap)                                  # N_i^kappa
    region = ball(adj, i, kap + rr + pb.radius)               # B_i
    bx = _coords(pb.x_off, region)
    ext = ball(adj, i, kap + rr + pb.radius + 1)                # the ball plus one hop: the residual's support
    ex = _coords(pb.x_off, ext)
    inner = np.searchsorted(ex, bx)
    Fx = pb.F[ex][:, ex].toarray()
    Fb = Fx[np.ix_(inner, inner)]
    pos = np.full(pb.F.shape[0], -1)
    pos[bx] = np.arange(bx.size)
    m = bx.size
    # M_(i) on the ball: sum_{j in N_i^kappa} Q_j + K^T R_j K (K_j's row block only: rows are cheap in CSR)
    Mloc = np.zeros((m, m))
    for j in near:
        idx = pos[pb.localQ.support(int(j))]
        Mloc[np.ix_(idx, idx)] += pb.localQ.compact(int(j))
        Kj = pb.K[pb.u_off[j]:pb.u_off[j + 1]].toarray()[:, bx]
        Mloc += Kj.T @ pb.localR.compact(int(j)) @ Kj
    S_loc = scipy.linalg.solve_discrete_lyapunov(Fb.T, Mloc)        # S = M + F^T S F on the ball
    S_loc = 0.5 * (S_loc + S_loc.T)
    # residual of the padded S~ against the global F
    Sx = np.zeros((ex.size, ex.size))
    Sx[np.ix_(inner, inner)] = S_loc
    res = Fx.T @ Sx @ Fx - Sx
    res[np.ix_(inner, inner)] += Mloc
    rnorm = math.sqrt(np.abs(res).sum(0).max() * np.abs(res).sum(1).max())
    s_err = pb.S * rnorm
    # h_i = (2/n) ([R_i]_ii K_i - B_ii^T [S~]_{i,:} F) Xi, on the columns within r of i
    xi_rows = _coords(pb.x_off, np.array([i]))
    ui = np.arange(pb.u_off[i], pb.u_off[i + 1])
    y = (sp.csr_array(Sx[np.searchsorted(ex, xi_rows)]) @ pb.F[ex]).toarray()   # [S~]_{i,:} F, global columns
    Bii = pb.B[xi_rows].toarray()[:, ui]
    z = pb.localR.compact(i) @ pb.K[ui].toarray() - Bii.T @ y
    cols = _coords(pb.x_off, ball(adj, i, rr))
    h = (2.0 / n) * np.asarray(sp.csr_array(z) @ pb.Xi[cols].T.toarray())      # Xi symmetric: rows, not columns
    err = (2.0 / n) * (np.linalg.norm(Bii, 2) * s_err * pb.f_norm * (pb.xi_norm + pb.xi_err)
                       + np.linalg.norm(z) * pb.xi_err)
    return cols, h, float(err)


def _block(pb: LocalProblem, agents: list[int]) -> list[tuple[int, np.ndarray, np.ndarray, float]]:
    return [(i, *agent_gradient(pb, i)) for i in agents]


@dataclass(frozen=True, eq=False)
class LocalGradient:
    """The stacked localized gradient ``h(K)`` from per-agent local work.

    Attributes
    ----------
    h : csr_array, shape (d_u, d_x)
        Row block ``i`` is ``h_i`` on the columns of ``M^r``.
    errors : ndarray, shape (n,)
        Per-agent bounds of ``||h_i - h_i^exact||_F`` from the local residuals (floating point) and the
        engine's certified Stein bound and ``Xi_K`` radius.
    evaluation : SparseCertifiedEvaluation
        The engine's evaluation of ``K`` (``Xi_K``, stability, cost).
    radius : int
    """

    __repr__ = summary_repr

    h: sp.csr_array
    errors: np.ndarray
    evaluation: Any
    radius: int
    wall_time: float = 0.0


@contextlib.contextmanager
def _client(scheduler: Any):
    """A ``distributed.Client`` for ``scheduler`` (an address, or a client used as it is); closed on exit
    when made here.  dask is an optional extra: imported only when a scheduler is given."""
    if scheduler is None:
        yield None
        return
    from distributed import Client

    if isinstance(scheduler, Client):
        yield scheduler
        return
    client = Client(scheduler)
    try:
        yield client
    finally:
        client.close()


def local_localized_gradient(system: NetworkedSystem, K: Any, kappa: float, r: float, *, radius: int = 8,
                             settings: SparseSettings | None = None, warm: Any = None, evaluation: Any = None,
                             scheduler: Any = None) -> LocalGradient:
    """``h(K)`` with each agent's work on its own ball (module docstring).

    Parameters
    ----------
    system : NetworkedSystem
    K : (d_u, d_x) array or sparse array, in ``M^r``
    kappa, r : float
        Communication and control range (``inf`` allowed: then the ball is the whole graph).
    radius : int
        Truncation radius ``t`` beyond ``kappa + r``; the reported errors say whether it sufficed.
    warm, evaluation : SparseCertifiedEvaluation, optional
        A previous evaluation (warm start), or this ``K``'s own (reused).
    scheduler : str or distributed.Client, optional
        Run the agents as Dask tasks on that cluster.
    """
    t0 = time.perf_counter()
    kappa = check_range_float(kappa, "kappa")
    r = check_range_float(r, "r")
    if isinstance(radius, bool) or not isinstance(radius, (int, np.integer)) or radius < 0:
        raise InputError(f"radius must be a non-negative integer, got {radius!r}", culprit="radius")
    K = as_csr(K)
    ev = evaluation if evaluation is not None else sparse_certified_evaluation(
        system, K, settings=settings or LOCAL_SETTINGS, warm=warm, gradient=False)
    if not ev.stable:
        raise InputError(f"K is not certified stabilizing: {ev.reason}", culprit="K")
    data = sparse_data(system)
    F, _, _ = closed_loop(data, K)
    part = system.partition
    pb = LocalProblem(F, K, ev.Xi.center, data.B, adjacency_csr(system.graph), part.x_offsets, part.u_offsets,
                      system.local_Q, system.local_R, system.n, kappa, r, int(radius), ev.stein.S, ev.Xi.radius,
                      abs_norm2_upper(F), abs_norm2_upper(ev.Xi.center))
    agents = list(range(system.n))
    blocks = [agents[a:a + BLOCK_AGENTS] for a in range(0, len(agents), BLOCK_AGENTS)]
    with _client(scheduler) as client:
        if client is None:
            parts = [_block(pb, b) for b in blocks]
        else:
            shared = client.scatter(pb, broadcast=True)
            parts = client.gather(client.map(_block, [shared] * len(blocks), blocks, pure=False))
    rows, cols, vals = [], [], []
    errors = np.zeros(system.n)
    for part_out in parts:
        for i, c, h, e in part_out:
            ui = np.arange(part.u_offsets[i], part.u_offsets[i + 1])
            rows.append(np.repeat(ui, c.size))
            cols.append(np.tile(c, ui.size))
            vals.append(h.ravel())
            errors[i] = e
    H = sp.csr_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=K.shape)
    return LocalGradient(H, errors, ev, int(radius), time.perf_counter() - t0)


@dataclass(frozen=True, eq=False)
class LocalAlgorithmRun:
    """A run of Algorithm 1 with per-agent local gradients.

    Attributes
    ----------
    K_final : csr_array
    cost : ndarray
        ``C(K(t))`` (the engine's floating estimate; ``cost_enclosures`` hold the certified ones).
    cost_enclosures : tuple of Enclosure
    max_error : ndarray
        ``max_i`` of the per-agent error bounds at each step.
    status : str
        ``"completed"`` or ``"uncertified"`` (an iterate's stability could not be proven; the run stops).
    """

    __repr__ = summary_repr

    K_final: sp.csr_array
    cost: np.ndarray
    cost_enclosures: tuple
    max_error: np.ndarray
    status: str
    message: str
    wall_time: float
    options: dict = field(default_factory=dict)


def run_local_algorithm(system: NetworkedSystem, *, kappa: float, r: float, eta: float = 1e-3, T: int = 10,
                        K0: Any = None, radius: int = 8, settings: SparseSettings | None = None,
                        scheduler: Any = None) -> LocalAlgorithmRun:
    """``K_i(t) = K_i(t-1) - eta h_i(t-1)`` for ``T`` steps, each ``h`` by :func:`local_localized_gradient`,
    each ``Xi_K`` warm-started from the previous step's."""
    t0 = time.perf_counter()
    if isinstance(T, bool) or not isinstance(T, (int, np.integer)) or T < 0:
        raise InputError(f"T must be a non-negative integer, got {T!r}", culprit="T")
    if not (isinstance(eta, (int, float)) and math.isfinite(eta) and eta > 0):
        raise InputError(f"eta must be a positive number, got {eta!r}", culprit="eta")
    settings = settings or LOCAL_SETTINGS
    K = as_csr(system.K0 if K0 is None else K0)
    with _client(scheduler) as client:
        return _run(system, K, kappa, r, eta, int(T), radius, settings, client, t0)


def _run(system, K, kappa, r, eta, T, radius, settings, client, t0) -> LocalAlgorithmRun:
    ev = sparse_certified_evaluation(system, K, settings=settings, gradient=False)
    costs, encs, errs = [ev.cost.estimate], [ev.cost], []
    status, message = "completed", ""
    for t in range(T):
        if not ev.stable:
            status, message = "uncertified", f"step {t}: {ev.reason}"
            break
        lg = local_localized_gradient(system, K, kappa, r, radius=radius, evaluation=ev, scheduler=client)
        errs.append(float(lg.errors.max()))
        K = as_csr(K - eta * lg.h)
        ev = sparse_certified_evaluation(system, K, settings=settings, warm=ev, gradient=False)
        costs.append(ev.cost.estimate)
        encs.append(ev.cost)
    if status == "completed" and not ev.stable:
        status, message = "uncertified", f"the final iterate: {ev.reason}"
    return LocalAlgorithmRun(K, np.array(costs), tuple(encs), np.array(errs), status, message,
                             time.perf_counter() - t0, {"kappa": kappa, "r": r, "eta": eta, "T": T, "radius": radius})


__all__ = ["local_localized_gradient", "LocalGradient", "run_local_algorithm", "LocalAlgorithmRun", "ball",
           "agent_gradient", "BLOCK_AGENTS"]
