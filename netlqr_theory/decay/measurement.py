"""The Exponential Decay Property measured directly (:func:`measure_ed`).

``Q_K^i`` is quadratic, ``Q_K^i(z) = z^T H^i z + const`` with ``z = (x, u)``,
so for ``z, z'`` equal on the coordinates of ``N_i^kappa``::

    |Q_K^i(z) - Q_K^i(z')| <= eps_i(kappa) ||z + z'||_2 ||z - z'||_2,
    eps_i(kappa) = || H^i[:, out_i(kappa)] ||_2,

with ``out_i(kappa)`` the state and input coordinates of the agents outside
``N_i^kappa`` (:func:`out_coordinates`); ``eps_i(kappa)`` is the smallest
such constant (derived here; :func:`q_dependence` computes it from ``H^i`` itself).
Up to ``ED_DENSE_MAX`` coordinates :func:`measure_ed` measures every agent from a factor of
``H^i`` in the numerical rank of ``P_K^i`` (pivoted Cholesky), one QR and nested Gram matrices per
agent, with one closed-loop solver for all of them (:func:`_agent_factors`, :func:`_agent_eps`);
above it the top singular values of the blocks come from Lanczos on the operator ``Z -> H^i Z``,
never formed.
"""
from __future__ import annotations

import math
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
#: (of the Gram matrices of a factor of ``H^i``, :func:`_ed_dense`); above it, batched Lanczos
#: iterations on ``H^i[:, out]`` (:func:`_ed_lanczos`), which never form ``H^i``.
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

    ``method``: ``"dense"`` (largest eigenvalue of ``(H^i H^i)[out, out]`` by LAPACK, from a factor of
    ``H^i`` in the numerical rank of ``P_K^i``: :func:`_ed_dense`), ``"lanczos"``
    (batched Lanczos on ``H^i[:, out]`` to relative accuracy :data:`ED_LANCZOS_TOL`, ``O(n^2)`` per
    iteration) or ``"auto"`` (dense up to :data:`ED_DENSE_MAX` coordinates).  On the Lanczos path
    with the default ``kappas``, the ``kappa`` after which every agent's ``eps_i`` is below
    :data:`NOISE_FLOOR` times its ``eps_i(0)`` are not measured: ``eps_i`` is non-increasing in
    ``kappa`` (a sub-matrix of fewer columns), so they are rounding noise that is never fitted.
    ``solver``: the closed-loop solver of ``K`` (:func:`netlqr_theory.lqr.closed_loop_solver`) when the
    caller already has it (the caller owns it and shares it between checks); ``evaluation`` is accepted
    for callers of the earlier interface and not needed.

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
    solver = solver if solver is not None else closed_loop_solver(system, K)   # raises UnstableControllerError
    if method == "dense":
        eps = _ed_dense(system, K, solver, ags, kap)
    else:
        eps, kap, truncated = _ed_lanczos(system, K, ags, kap, stop_early=kappas is None, say=say, solver=solver)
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


# ============================================== every agent's eps_i at once
#: Agents whose local factors are formed together (one BLAS-3 product per batch).
ED_AGENT_BATCH = 32


def _psd_factor(X: np.ndarray) -> np.ndarray:
    """``L`` (``m x r``) with ``X = L L^T + S``, ``S`` positive semidefinite with every diagonal entry at most
    ``eps max_k X_kk`` (pivoted Cholesky, LAPACK ``dpstrf``): ``X`` to its own rounding level, in the
    numerical rank ``r`` (derived here; ``docs/theory/exponential_decay.md``)."""
    from scipy.linalg import lapack

    m = X.shape[0]
    top = float(np.max(np.diagonal(X))) if m else 0.0
    if not top > 0:
        return np.zeros((m, 0))
    c, piv, rank, info = lapack.dpstrf(X, lower=1, tol=np.finfo(float).eps * top)
    if info < 0:                                                        # pragma: no cover
        raise np.linalg.LinAlgError(f"dpstrf failed (info = {info})")
    L = np.zeros((m, rank))
    L[piv[:m] - 1] = np.tril(c)[:, :rank]
    return L


def _local_cost_block(system: Any, i: int) -> tuple[np.ndarray, np.ndarray]:
    """``(J, D)``: the coordinates ``J`` of ``z = (x, u)`` that agent ``i``'s local costs touch and
    ``D = diag(Q_i, R_i)`` on them (``|J| x |J|``)."""
    xs, Qc, us, Rc = local_cost_parts(system, i)
    J = np.concatenate([xs, system.d_x + us]).astype(int)
    D = np.zeros((J.size, J.size))
    D[:xs.size, :xs.size] = Qc
    D[xs.size:, xs.size:] = Rc
    return J, D


def _column_factors(G: np.ndarray, J: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """``(Z_far, Z)`` for ``H = G^T G + E_J D E_J^T`` (``E_J`` the columns ``J`` of the identity):
    ``||Z[:, S]||_2 = ||H[:, S]||_2`` for every column set ``S``, and ``Z_far`` (``rank(G)`` rows) the
    same for the sets that miss ``J`` (``Z`` is ``None`` when ``D = 0``: then ``Z_far`` serves all).

    ``H = M Y`` with ``M = [G^T  E_J]`` and ``Y = [G; D E_J^T]``; ``M = Q R`` (one QR), so
    ``||H[:, S]|| = ||R Y[:, S]||``; off ``J``, ``Y[:, S] = [G_S; 0]`` and ``R Y[:, S]`` is
    ``R_11 G_S`` (``R_11`` the leading ``r x r`` block of ``R``, zeros below).
    """
    r, N = G.shape
    if not D.any():
        J, D = J[:0], D[:0, :0]
    if r + J.size == 0:
        return np.zeros((0, N)), None
    EJ = np.zeros((N, J.size))
    EJ[J, np.arange(J.size)] = 1.0
    R = np.linalg.qr(np.hstack([G.T, EJ]), mode="r")
    far = R[:r, :r] @ G
    if J.size == 0:
        return far, None
    Y = np.zeros((r + J.size, N))
    Y[:r] = G
    Y[r:, J] = D
    return far, R @ Y


def _agent_factors(system: Any, K: np.ndarray, solver: Any, agents: Sequence[int]):
    """``(i, G^i)`` for the agents: ``H^i = G^{iT} G^i + diag(Q_i, R_i)``, ``G^i`` of ``r_i`` rows.

    ``H^i = diag(Q_i, R_i) + W^T P_K^i W`` with ``W = [A B]``, and ``P_K^i = L L^T`` to its rounding
    level (:func:`_psd_factor`), so ``G^i = L^T W`` (``r_i`` the numerical rank of ``P_K^i``).  On the
    eigh path ``P_K^i = V Y^i V^T`` and ``L = V L_Y``: a batch of agents shares one product
    ``[L_Y ...]^T (V^T W)``; otherwise ``P_K^i`` is one solve of the controller's solver each.
    """
    W = np.hstack([np.asarray(system.A, float), np.asarray(system.B, float)])
    eig = eigh_solver(solver)
    if eig:
        V = solver.V
        What = V.T @ W
    for start in range(0, len(agents), ED_AGENT_BATCH):
        batch = [int(i) for i in agents[start:start + ED_AGENT_BATCH]]
        if eig:
            Ls = [_psd_factor(solver.divide(_sym(cost_in_eigenbasis(local_cost_parts(system, i), K, V))))
                  for i in batch]
            Gall = np.hstack(Ls).T @ What
        else:
            Ls = [_psd_factor(solver.solve_left(_sym(cost_matrix(local_cost_parts(system, i), K, system.d_x))))
                  for i in batch]
            Gall = np.hstack(Ls).T @ W
        ends = np.cumsum([L.shape[1] for L in Ls])
        yield from zip(batch, np.split(Gall, ends[:-1]))


def _agent_eps(system: Any, i: int, G: np.ndarray, far: np.ndarray, kappas: list[int]) -> list[float]:
    """``eps_i(kappa)`` for the ascending ``kappas`` from ``H^i = G^T G + diag(Q_i, R_i)``
    (:func:`_column_factors`): the column sets that miss the local costs' coordinates from ``Z_far``,
    the others (``kappa = 0`` when ``Q_i`` reaches the neighbours) from the full factor."""
    J, D = _local_cost_block(system, i)
    Zfar, Z = _column_factors(G, J, D)
    live = J[np.any(D != 0, axis=0)]
    reach = float(far[live].max()) if (Z is not None and live.size) else -math.inf
    touch = [c for c, k in enumerate(kappas) if k < reach]           # O = out_i(kappa) meets the costs
    rest = [c for c in range(len(kappas)) if c not in touch]
    out = [0.0] * len(kappas)
    for cs, Zc in ((rest, Zfar), (touch, Z)):
        if cs:
            for c, v in zip(cs, _nested_norms(Zc, far, [kappas[c] for c in cs])):
                out[c] = v
    return out


def _sym(X: np.ndarray) -> np.ndarray:
    return 0.5 * (X + X.T)


def cost_matrix(parts: tuple, K: np.ndarray, d_x: int) -> np.ndarray:
    """``Q_S + K^T R_S K`` (dense, ``d_x x d_x``) from local cost parts ``(x support, Q_S on it, u support,
    R_S on it)`` (:func:`local_cost_parts` of one agent, or summed over a set of agents)."""
    xs, Qc, us, Rc = parts
    C = np.zeros((d_x, d_x))
    C[np.ix_(xs, xs)] += Qc
    Ku = K[us]
    C += Ku.T @ Rc @ Ku
    return C


def cost_in_eigenbasis(parts: tuple, K: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``V^T (Q_S + K^T R_S K) V`` from local cost parts (:func:`cost_matrix`), in ``O(|supp| d_x^2)``."""
    xs, Qc, us, Rc = parts
    Vx = V[xs]
    KV = K[us] @ V
    return Vx.T @ (Qc @ Vx) + KV.T @ (Rc @ KV)


def _top_eigenvalue(G: np.ndarray) -> float:
    """The largest eigenvalue of a symmetric ``G`` (LAPACK ``dsyevr`` for that one eigenvalue)."""
    from scipy.linalg import lapack

    m = G.shape[0]
    if m == 1:
        return float(G[0, 0])
    w, _, _, _, info = lapack.dsyevr(G, compute_v=0, range="I", lower=1, il=m, iu=m, overwrite_a=1)
    if info != 0:                                                       # pragma: no cover
        raise np.linalg.LinAlgError(f"dsyevr failed (info = {info})")
    return float(w[0])


def _nested_norms(Z: np.ndarray, far: np.ndarray, kappas: Sequence[int]) -> list[float]:
    """``||Z[:, far > kappa]||_2`` for every ``kappa`` of the ascending ``kappas``.

    With the columns in decreasing ``far``, every set is a leading block of columns, so one Gram matrix
    serves them: leading principal sub-matrices of ``Z_O^T Z_O`` for the sets of at most ``p`` columns
    (``p`` the rows of ``Z``), and the ``p x p`` matrix ``Z_O Z_O^T``, accumulated shell by shell from
    the far end (sums of positive semidefinite terms, no cancellation), for the larger ones.  Each norm
    is the square root of one largest eigenvalue.
    """
    p = Z.shape[0]
    out = [0.0] * len(kappas)
    if p == 0:
        return out
    order = np.argsort(-far, kind="stable")
    Zo = Z[:, order]
    # m_k = #{c : far_c > kappa}: far decreasing along order, so a search on the negated values
    sizes = np.searchsorted(-far[order], -np.asarray(kappas, float), side="left").tolist()
    small = [c for c, m in enumerate(sizes) if 0 < m <= p]
    if small:
        ZS = Zo[:, :sizes[small[0]]]
        G = ZS.T @ ZS
        for c in small:
            m = sizes[c]
            out[c] = math.sqrt(max(_top_eigenvalue(G[:m, :m].copy()), 0.0))
    large = [c for c, m in enumerate(sizes) if m > p]
    if large:
        M = ZS @ ZS.T if small else np.zeros((p, p))
        done = sizes[small[0]] if small else 0
        for c in reversed(large):            # shells from the far end inwards
            if sizes[c] > done:
                Zs = Zo[:, done:sizes[c]]
                M += Zs @ Zs.T
                done = sizes[c]
            out[c] = math.sqrt(max(_top_eigenvalue(M.copy()), 0.0))
    return out


def _ed_dense(system: Any, K: np.ndarray, solver: Any, agents: Sequence[int], kappas: Sequence[int]) -> np.ndarray:
    """``eps_i(kappa)`` of :func:`q_dependence` for the agents and (ascending) ``kappas``: every agent's
    ``Z^i`` (:func:`_agent_factors`, the closed-loop solver shared) and its nested norms
    (:func:`_nested_norms`)."""
    part = system.partition
    owner = np.concatenate([part.x_owner, part.u_owner])
    dist = np.asarray(system.graph.dist, float)
    eps = np.zeros((len(agents), len(kappas)))
    row = {a: r for r, a in enumerate(agents)}
    for i, G in _agent_factors(system, K, solver, agents):
        eps[row[i]] = _agent_eps(system, i, G, dist[i][owner], list(kappas))
    return eps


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
        parts = local_cost_parts(system, i)
        self.xs, self.Qc, self.us, self.Rc = parts
        if eigh_solver(solver):
            self.V, self.Y, self.P = solver.V, solver.divide(_sym(cost_in_eigenbasis(parts, K, solver.V))), None
        else:
            self.P = solver.solve_left(_sym(cost_matrix(parts, K, system.d_x)))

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


def _ed_lanczos(system: Any, K: np.ndarray, agents: Sequence[int], kappas: Sequence[int], *,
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

__all__ = ["EDMeasurement", "measure_ed", "local_q_matrix", "cost_matrix", "cost_in_eigenbasis", "fitted_decay", "fit_agents", "LARGE_SYSTEM", "q_dependence", "out_coordinates", "representative_agents",
           "evaluation_of", "local_cost_parts", "eigh_solver", "NOISE_FLOOR",
           "NORMALIZATION", "ED_DENSE_MAX", "ED_LANCZOS_TOL", "ED_BATCH"]
