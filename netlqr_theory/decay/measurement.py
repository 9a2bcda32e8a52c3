"""The Exponential Decay Property measured directly (:func:`measure_ed`).

``Q_K^i`` is quadratic, ``Q_K^i(z) = z^T H^i z + const`` with ``z = (x, u)``,
so for ``z, z'`` equal on the coordinates of ``N_i^kappa``::

    |Q_K^i(z) - Q_K^i(z')| <= eps_i(kappa) ||z + z'||_2 ||z - z'||_2,
    eps_i(kappa) = || H^i[:, out_i(kappa)] ||_2,

with ``out_i(kappa)`` the state and input coordinates of the agents outside
``N_i^kappa`` (:func:`out_coordinates`); ``eps_i(kappa)`` is the smallest
such constant (derived here).  Small systems form ``H^i`` (:func:`q_dependence`);
above ``ED_DENSE_MAX`` coordinates the top singular values of the blocks come
from Lanczos on the operator ``Z -> H^i Z``, never formed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..errors import InputError
from ..lqr import closed_loop_solver, evaluate, local_q_function
from ..sed import envelope_fit, sparse_operand
from .common import as_controller, check_int, kappa_list, max_distance, to_json


# ===================================================== the direct measurement
def out_coordinates(system: Any, i: int, kappa: int) -> np.ndarray:
    """The coordinates of ``z = (x, u)`` owned by the agents at distance ``> kappa`` from ``i``, increasing."""
    system.graph.complement(i, kappa)                  # validates the agent
    return np.flatnonzero(_far(system, int(i)) > kappa)


def _far(system: Any, i: int) -> np.ndarray:
    """``dist(i, owner(c))`` for every coordinate ``c`` of ``z = (x, u)`` (``inf`` across components)."""
    part = system.partition
    owner = np.concatenate([part.x_owner, part.u_owner])
    return np.asarray(system.graph.dist[i], float)[owner]


def q_dependence(system: Any, K: Any, i: int, kappa: int, *, H: np.ndarray | None = None) -> float:
    """``eps_i(kappa) = ||H^i[:, out_i(kappa)]||_2``: how much ``Q_K^i`` depends on the coordinates
    outside ``N_i^kappa`` (derived here; ``docs/theory/exponential_decay.md``).

    ``H^i`` is the matrix of the quadratic ``Q_K^i(z) = z^T H^i z + const``
    (:func:`netlqr_theory.lqr.local_q_function`), ``z = (x, u)``; ``out_i(kappa)``
    the state and input coordinates of the agents at distance ``> kappa`` from
    ``i``.  It is the smallest constant with::

        |Q_K^i(z) - Q_K^i(z')| <= eps ||z + z'||_2 ||z - z'||_2

    for all ``z, z'`` equal on the coordinates of ``N_i^kappa``.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import local_q_function
    >>> s = paper_system("line", n=6)
    >>> q = local_q_function(s, s.K0, 2)
    >>> eps = q_dependence(s, s.K0, 2, 1, H=q.H)
    >>> rng = np.random.default_rng(0)
    >>> z, z2 = rng.normal(size=12), rng.normal(size=12)
    >>> out = out_coordinates(s, 2, 1); z2[np.setdiff1d(np.arange(12), out)] = z[np.setdiff1d(np.arange(12), out)]
    >>> lhs = abs(q(z[:6], z[6:]) - q(z2[:6], z2[6:]))
    >>> bool(lhs <= eps * np.linalg.norm(z + z2) * np.linalg.norm(z - z2) * (1 + 1e-12))
    True
    """
    if H is None:
        H = local_q_function(system, K, i).H
    out = out_coordinates(system, int(i), int(kappa))
    if out.size == 0:
        return 0.0
    return float(np.linalg.norm(H[:, out], 2))


def local_q_matrix(system: Any, K: np.ndarray, i: int, solver: Any) -> np.ndarray:
    """``H^i`` of :func:`netlqr_theory.lqr.local_q_function` with a closed-loop solver the caller owns
    (one per controller, shared by the agents): ``P_K^i`` from one solve, then
    ``H^i = [[Q_i + A^T P A, A^T P B], [B^T P A, R_i + B^T P B]]``.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import closed_loop_solver
    >>> s = paper_system("line", n=5)
    >>> H = local_q_matrix(s, s.K0, 2, closed_loop_solver(s, s.K0))
    >>> bool(np.allclose(H, local_q_function(s, s.K0, 2).H, rtol=1e-12, atol=1e-14))
    True
    """
    K = np.asarray(K, float)
    Qi, Ri = system.local_Q[i], system.local_R[i]
    P = solver.solve_left(Qi + K.T @ Ri @ K)
    A, B = system.A, system.B
    PA, PB = P @ A, P @ B
    H = np.block([[Qi + A.T @ PA, A.T @ PB], [B.T @ PA, Ri + B.T @ PB]])
    return 0.5 * (H + H.T)


def _eps_all(system: Any, H: np.ndarray, i: int, kappas: Sequence[int]) -> list[float]:
    """``eps_i(kappa)`` for several ``kappa`` from one Gram matrix ``H^T H`` (``H`` symmetric).

    ``(H[:, out]^T H[:, out]) = (H H)[out, out]``; each entry is a dot product of
    two columns, so its rounding error is relative to those (small) columns.
    """
    import scipy.linalg as sla

    G = H.T @ H
    far = _far(system, int(i))
    res = []
    for k in kappas:
        out = np.flatnonzero(far > k)
        if out.size == 0:
            res.append(0.0)
            continue
        sub = G[np.ix_(out, out)]
        m = sub.shape[0]
        lam = sla.eigvalsh(sub, subset_by_index=[m - 1, m - 1]) if m > 1 else np.array([sub[0, 0]])
        res.append(float(np.sqrt(max(float(lam[-1]), 0.0))))
    return res


@dataclass(frozen=True)
class EDMeasurement:
    """The measured dependence of the localized Q functions on far coordinates.

    Attributes
    ----------
    kappas : tuple of int
    agents : tuple of int
    epsilon : ndarray, shape (len(agents), len(kappas))
        ``eps_i(kappa)`` (:func:`q_dependence`).
    max_epsilon : tuple of float
        ``max_i eps_i(kappa)`` per ``kappa``.
    C, rho : float or None
        The envelope ``max_i eps_i(kappa) <= C rho^(kappa + 1)``
        (:func:`netlqr_theory.sed.envelope_fit` in ``kappa + 1``) over the ``kappa`` whose value
        exceeds :data:`NOISE_FLOOR` times the largest one; ``rho`` None when all are 0.
    rho_step : float or None
        ``max_{i, kappa} eps_i(kappa + 1) / eps_i(kappa)`` over consecutive ``kappas`` (both above the
        noise floor): the smallest per-hop decay factor.
    normalization : str
    note : str or None
    """

    kappas: tuple[int, ...]
    agents: tuple[int, ...]
    epsilon: np.ndarray
    max_epsilon: tuple[float, ...]
    C: float
    rho: float | None
    rho_step: float | None
    normalization: str
    note: str | None = None

    def C_at(self, rho: float) -> float:
        """The smallest ``C`` with ``max_i eps_i(kappa) <= C rho^(kappa + 1)`` on the measured range."""
        if not 0 < rho < 1:
            raise InputError(f"rho must lie in (0, 1), got {rho!r}", culprit="rho")
        return float(max((e / rho ** (k + 1) for k, e in zip(self.kappas, self.max_epsilon)), default=0.0))

    def to_dict(self) -> dict:
        d = {"rho": self.rho, "C": self.C, "rho_step": self.rho_step, "normalization": self.normalization,
             "kappas": list(self.kappas), "agents": list(self.agents), "max_epsilon": list(self.max_epsilon)}
        if self.note:
            d["note"] = self.note
        return to_json(d)


#: Relative level below which ``eps_i(kappa)`` (and gradient errors) are rounding noise and not fitted.
NOISE_FLOOR = 1e-12

NORMALIZATION = ("|Q_K^i(z) - Q_K^i(z')| <= eps_i(kappa) ||z + z'||_2 ||z - z'||_2 for z = (x, u), z' equal on "
                 "N_i^kappa; fit max_i eps_i(kappa) <= C rho^(kappa+1)")


def representative_agents(graph: Any, k: int = 6) -> tuple[int, ...]:
    """Up to ``k`` agents spread over the (eccentricity, degree) classes: the most peripheral and the most
    central always included.

    >>> from netlqr_theory.graphs import line
    >>> representative_agents(line(9), 3)       # centre, half-way, end
    (4, 6, 8)
    """
    k = check_int(k, "k", 1)
    D = np.where(np.isfinite(graph.dist), graph.dist, -1)
    ecc = D.max(axis=1)
    deg = graph.adjacency.sum(axis=1)
    order = sorted(range(graph.n), key=lambda a: (ecc[a], -deg[a], a))
    if graph.n <= k:
        return tuple(order)
    idx = np.unique(np.round(np.linspace(0, graph.n - 1, k)).astype(int))
    return tuple(order[i] for i in idx)


#: Largest number of coordinates of ``z = (x, u)`` for which :func:`measure_ed` takes dense eigenvalues
#: of the Gram matrix ``H^i H^i``; above it, batched Lanczos iterations on ``H^i[:, out]``
#: (:func:`_ed_lanczos`), which never form ``H^i``.
ED_DENSE_MAX = 1000

#: Relative accuracy of the Lanczos path: iterations stop when the Ritz residual bound of the
#: largest eigenvalue of ``H[:, out]^T H[:, out]`` is below this times the value.
ED_LANCZOS_TOL = 1e-10

#: ``kappa`` values measured per batch of the Lanczos path.
ED_BATCH = 12


def measure_ed(system: Any, K: Any, *, kappas: Sequence[int] | None = None,
               agents: Sequence[int] | None = None, method: str = "auto",
               progress: Any = None, evaluation: Any = None, solver: Any = None) -> EDMeasurement:
    """Measure ``eps_i(kappa)`` for the given agents (default: all) and ``kappas`` (default ``0..d_max-1``)
    and fit ``(C, rho)`` (``def: Exponential Decay Property``, normalization of :data:`NORMALIZATION`).

    ``method``: ``"dense"`` (largest eigenvalue of ``(H^i H^i)[out, out]`` by LAPACK), ``"lanczos"``
    (batched Lanczos on ``H^i[:, out]`` to relative accuracy :data:`ED_LANCZOS_TOL`, ``O(n^2)`` per
    iteration) or ``"auto"`` (dense up to :data:`ED_DENSE_MAX` coordinates).  On the Lanczos path
    with the default ``kappas``, the ``kappa`` after which every agent's ``eps_i`` is below
    :data:`NOISE_FLOOR` times its ``eps_i(0)`` are not measured: ``eps_i`` is non-increasing in
    ``kappa`` (a sub-matrix of fewer columns), so they are rounding noise that is never fitted.
    ``solver``: the closed-loop solver of ``K`` (:func:`netlqr_theory.lqr.closed_loop_solver`) when the
    caller already has it (the Lanczos path needs one; the caller owns it and shares it between checks).

    Raises
    ------
    UnstableControllerError
        If ``K`` does not stabilize (``Q_K^i`` is undefined).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=7)
    >>> m = measure_ed(s, s.K0)
    >>> bool(0 < m.rho < 1 and all(a >= b for a, b in zip(m.max_epsilon, m.max_epsilon[1:])))
    True
    >>> l = measure_ed(s, s.K0, method="lanczos")
    >>> bool(np.allclose(l.epsilon, m.epsilon, rtol=1e-8, atol=1e-12 * m.epsilon.max()))
    True
    """
    if method not in ("auto", "dense", "lanczos"):
        raise InputError(f"method must be 'auto', 'dense' or 'lanczos', got {method!r}", culprit="method")
    K = as_controller(system, K)
    ev = evaluation_of(system, K, evaluation)          # raises UnstableControllerError early
    g = system.graph
    dmax = max_distance(g)
    kap = kappa_list(kappas, range(max(dmax, 1)))
    ags = tuple(range(g.n)) if agents is None else tuple(sorted({check_int(a, "agents") for a in agents}))
    if any(a >= g.n for a in ags):
        raise InputError(f"agents must be in 0..{g.n - 1}, got {list(ags)}", culprit="agents")
    if method == "auto":
        method = "dense" if system.d_x + system.d_u <= ED_DENSE_MAX else "lanczos"
    say = progress or (lambda m: None)
    truncated = None
    if method == "dense":
        eps = np.zeros((len(ags), len(kap)))
        solver = solver if solver is not None else closed_loop_solver(system, K)
        for r, i in enumerate(ags):
            eps[r] = _eps_all(system, local_q_matrix(system, K, i, solver), i, kap)
    else:
        eps, kap, truncated = _ed_lanczos(system, K, ev, ags, kap, stop_early=kappas is None, say=say, solver=solver)
    mx = tuple(float(v) for v in eps.max(axis=0)) if ags else tuple(0.0 for _ in kap)
    # H^i comes from Lyapunov solves with absolute errors ~ eps ||H^i||: smaller values are noise
    floor = NOISE_FLOOR * max(mx, default=0.0)
    note = None
    fit = [(k, v) for k, v in zip(kap, mx) if v > floor]
    if fit:
        C, rho, interior = envelope_fit(np.array([k for k, _ in fit]) + 1.0, np.array([v for _, v in fit]))
        if not interior:
            note = "no decay with kappa: the tightest envelope has rho -> 1"
        if len(fit) < len(kap) and any(0 < v <= floor for v in mx):
            note = (note + "; " if note else "") + (f"values below {NOISE_FLOOR:g} max eps (the accuracy of "
                                                     "the Lyapunov solves) are not fitted")
    else:
        C, rho = 0.0, None
        note = "Q_K^i does not depend on the coordinates outside N_i^kappa for any kappa measured"
    if method == "lanczos":
        extra = f"eps_i by Lanczos iterations (relative accuracy {ED_LANCZOS_TOL:g})"
        if truncated is not None:
            extra += (f"; kappa > {truncated} not measured: every eps_i is non-increasing in kappa and was "
                      f"below {NOISE_FLOOR:g} eps_i(0) by then")
        note = (note + "; " if note else "") + extra
    steps = []
    for a, b in zip(range(len(kap)), range(1, len(kap))):
        if kap[b] != kap[a] + 1:
            continue
        for r in range(len(ags)):
            if eps[r, a] > floor and eps[r, b] > floor:
                steps.append(eps[r, b] / eps[r, a])
    rho_step = max(steps) if steps else None
    eps.setflags(write=False)
    return EDMeasurement(tuple(kap), ags, eps, mx, float(C), rho, rho_step, NORMALIZATION, note)


#: Above this many coordinates (``d_x + d_u``) the one ED fit of a controller (:func:`fitted_decay`)
#: measures representative agents only (:func:`representative_agents`) and says which.
LARGE_SYSTEM = 1000
#: How many representative agents a large system's fit samples.
SAMPLED_AGENTS = 6


def fit_agents(system: Any) -> tuple[int, ...] | None:
    """The agents of a controller's ED fit: ``None`` (every agent) up to :data:`LARGE_SYSTEM`
    coordinates, else :data:`SAMPLED_AGENTS` representative agents.

    >>> from netlqr_theory.examples import paper_system
    >>> fit_agents(paper_system("grid")) is None
    True
    """
    if system.d_x + system.d_u <= LARGE_SYSTEM:
        return None
    return representative_agents(system.graph, SAMPLED_AGENTS)


def fitted_decay(system: Any, K: Any, *, evaluation: Any = None, progress: Any = None,
                 solver: Any = None) -> EDMeasurement:
    """The one fit of the exponential decay of a controller: :func:`measure_ed` over :func:`fit_agents`
    at the default ``kappas``.  ``netlqr verify`` (its decay section and ``--ed-constants fitted``) and
    ``netlqr figure decay`` all use it, so one controller gets one ``(C, rho)``; ``agents`` of the result
    says which agents were measured (all, or the sample of a large system).

    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=6)
    >>> m = fitted_decay(s, s.K0)
    >>> m.agents == tuple(range(6)) and m.rho == measure_ed(s, s.K0).rho
    True
    """
    return measure_ed(system, K, agents=fit_agents(system), evaluation=evaluation, progress=progress, solver=solver)


def evaluation_of(system: Any, K: np.ndarray, evaluation: Any = None) -> Any:
    """``evaluation`` if it is the floating evaluation of this ``K``, else ``lqr.evaluate(system, K)``."""
    if evaluation is not None and np.array_equal(getattr(evaluation, "K", None), K):
        return evaluation
    return evaluate(system, K)


def local_cost_parts(system: Any, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(x support, Q_i on it, u support, R_i on it)`` of agent ``i``'s local costs."""
    LQ, LR = system.local_Q, system.local_R
    if hasattr(LQ, "compact") and hasattr(LR, "compact"):
        return LQ.support(i), LQ.compact(i), LR.support(i), LR.compact(i)
    Qi, Ri = np.asarray(LQ[i], float), np.asarray(LR[i], float)
    xs = np.flatnonzero(np.any(Qi != 0, axis=0) | np.any(Qi != 0, axis=1))
    us = np.flatnonzero(np.any(Ri != 0, axis=0) | np.any(Ri != 0, axis=1))
    return xs, Qi[np.ix_(xs, xs)], us, Ri[np.ix_(us, us)]


class _LocalQOperator:
    """``Z -> H^i Z`` for the matrix ``H^i = diag(Q_i, R_i) + W^T P_K^i W`` of ``Q_K^i``, ``W = [A B]``,
    without forming ``H^i`` (or ``P_K^i`` on the eigh path, where ``P_K^i = V Y V^T``)."""

    def __init__(self, system: Any, K: np.ndarray, solver: Any, i: int, A: Any, B: Any) -> None:
        self.dx = system.d_x
        self.A, self.B = A, B
        xs, Qc, us, Rc = local_cost_parts(system, i)
        self.xs, self.Qc, self.us, self.Rc = xs, Qc, us, Rc
        if eigh_solver(solver):
            V = solver.V
            Vx = V[xs]
            KV = K[us] @ V
            Ct = Vx.T @ (Qc @ Vx) + KV.T @ (Rc @ KV)
            self.V, self.Y, self.P = V, solver.divide(0.5 * (Ct + Ct.T)), None
        else:
            Ci = np.zeros((system.d_x, system.d_x))
            Ci[np.ix_(xs, xs)] += Qc
            Ku = K[us]
            Ci += Ku.T @ Rc @ Ku
            self.P = solver.solve_left(0.5 * (Ci + Ci.T))

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        dx = self.dx
        out = np.zeros_like(Z)
        out[self.xs] += self.Qc @ Z[self.xs]
        out[dx + self.us] += self.Rc @ Z[dx + self.us]
        w = np.asarray(self.A @ Z[:dx]) + np.asarray(self.B @ Z[dx:])            # W z
        Pw = self.P @ w if self.P is not None else self.V @ (self.Y @ (self.V.T @ w))
        out[:dx] += np.asarray(self.A.T @ Pw)
        out[dx:] += np.asarray(self.B.T @ Pw)
        return out


def eigh_solver(solver: Any) -> bool:
    return getattr(solver, "method", None) == "eigh" and getattr(solver, "V", None) is not None


def _ed_lanczos(system: Any, K: np.ndarray, ev: Any, agents: Sequence[int], kappas: Sequence[int], *,
                stop_early: bool, say: Any, solver: Any = None) -> tuple[np.ndarray, list[int], int | None]:
    solver = solver if solver is not None else closed_loop_solver(system, K)
    A, B = sparse_operand(system.A, min_n=0), sparse_operand(system.B, min_n=0)
    kap = list(kappas)
    values: dict[int, dict[int, float]] = {}
    stops: dict[int, int] = {}
    for c, i in enumerate(agents):
        say(f"ED: agent {i} ({c + 1}/{len(agents)})")
        op = _LocalQOperator(system, K, solver, int(i), A, B)
        vals: dict[int, float] = {}
        pos = 0
        while pos < len(kap):
            chunk = kap[pos:pos + ED_BATCH]
            for k, v in zip(chunk, _top_singular_values(system, op, int(i), chunk)):
                vals[k] = v
            pos += len(chunk)
            first = vals.get(kap[0], 0.0)
            if stop_early and kap[0] == 0 and vals[chunk[-1]] <= NOISE_FLOOR * first:
                break
        values[i] = vals
        stops[i] = pos
    need = max(stops.values(), default=0)
    for i in agents:              # agents that stopped early: measure up to the common range
        if stops[i] < need:
            op = _LocalQOperator(system, K, solver, int(i), A, B)
            rest = kap[stops[i]:need]
            for p in range(0, len(rest), ED_BATCH):
                ch = rest[p:p + ED_BATCH]
                values[i].update(zip(ch, _top_singular_values(system, op, int(i), ch)))
    used = kap[:need]
    eps = np.array([[values[i][k] for k in used] for i in agents]).reshape(len(agents), len(used))
    truncated = used[-1] if need < len(kap) else None
    return eps, used, truncated


def _top_singular_values(system: Any, op: _LocalQOperator, i: int, kappas: Sequence[int]) -> list[float]:
    """``||H^i[:, out_i(kappa)]||_2`` for several ``kappa`` at once: Lanczos with full
    reorthogonalization on each ``(H H)[out, out]``, the operator applied to all columns in one product."""
    import scipy.linalg as sla

    N = system.d_x + system.d_u
    m = len(kappas)
    mask = np.zeros((N, m))
    for c, k in enumerate(kappas):
        mask[out_coordinates(system, i, k), c] = 1.0
    sizes = mask.sum(axis=0)
    live = sizes > 0
    result = np.zeros(m)
    if not live.any():
        return result.tolist()
    rng = np.random.default_rng(12345 + i)
    q = rng.standard_normal((N, m)) * mask
    q[:, live] /= np.linalg.norm(q[:, live], axis=0)
    basis = [q]
    alphas, betas = [], []
    q_prev = np.zeros_like(q)
    b_prev = np.zeros(m)
    done = ~live
    theta = np.zeros(m)
    max_iter = int(min(N, 200))
    for it in range(max_iter):
        w = op(op(q * mask)) * mask
        a = np.einsum("ij,ij->j", q, w)
        w -= a * q + b_prev * q_prev
        for _ in range(2):                      # full reorthogonalization, twice
            for qq in basis:
                w -= qq * np.einsum("ij,ij->j", qq, w)
        b = np.linalg.norm(w, axis=0)
        alphas.append(a)
        betas.append(b)
        k = len(alphas)
        if k % 4 == 0 or k == max_iter or np.all((b <= 1e-300) | done):
            for c in np.flatnonzero(~done):
                al = np.array([x[c] for x in alphas])
                be = np.array([x[c] for x in betas])
                if k == 1:
                    th, res = al[0], abs(be[0])
                else:
                    lam, vec = sla.eigh_tridiagonal(al, be[:-1], select="i", select_range=(k - 1, k - 1))
                    th, res = float(lam[0]), abs(be[-1] * vec[-1, 0])
                theta[c] = th
                if res <= ED_LANCZOS_TOL * max(th, 0.0) or be[-1] <= 1e-300 or k >= sizes[c]:
                    done[c] = True
            if done.all():
                break
        safe = np.where(b > 0, b, 1.0)
        q_prev, q = q, w / safe
        q[:, b <= 0] = 0.0
        b_prev = b
        basis.append(q)
    result[live] = np.sqrt(np.maximum(theta[live], 0.0))
    return result.tolist()

__all__ = ["EDMeasurement", "measure_ed", "local_q_matrix", "fitted_decay", "fit_agents", "LARGE_SYSTEM", "q_dependence", "out_coordinates", "representative_agents",
           "evaluation_of", "local_cost_parts", "eigh_solver", "NOISE_FLOOR",
           "NORMALIZATION", "ED_DENSE_MAX", "ED_LANCZOS_TOL", "ED_BATCH"]
