"""Public hypothesis strategies for networked LQR systems.

They follow hypothesis's API conventions: keyword-only arguments with
defaults, values valid by construction (a drawn ``A`` is scaled to the target
spectral radius rather than filtered for stability; positive definite
matrices are diagonally dominant or Gram matrices plus a floor), and an
impossible request raises ``hypothesis.errors.InvalidArgument`` when the
strategy is *created*, not when it is drawn from.

* :func:`connected_graphs` — connected graphs by construction (the paper's
  families, or a random spanning tree plus edges);
* :func:`block_partitions` — per-agent dimensions ``d_x^i, d_u^i``;
* :func:`networked_systems` — validated :class:`~netlqr_theory.system.NetworkedSystem`
  objects with ``A in M^1``, ``B, R in M^0``, ``Q = (1/n) sum_i Q_i in M^2``
  (each ``Q_i`` positive semidefinite on ``N_i x N_i``), a stable ``A`` with
  a target spectral radius, or an unstable but stabilizable one;
* :func:`block_matrices_in_M` and :func:`controllers_in_M` — matrices in
  ``M^kappa`` (``def:Mr``, "if" reading);
* :func:`stabilizing_controllers` and :func:`systems_with_controllers` —
  stabilizing ``K in M^r``;
* :func:`sed_matrices` — ``(c, gamma)``-SED block matrices
  (``appen:defin:spatially exponential decaying (SED)``);
* :func:`stress_systems` — ill-conditioned ``Q`` and ``R``, near-marginal and non-normal
  closed loops (the hard cases a check must meet).

Importing this module registers the public types with hypothesis
(``st.register_type_strategy``, :func:`register_type_strategies`), so that
``st.from_type`` and ``st.builds`` draw them with their defaults:
:class:`~netlqr_theory.graphs.NetworkGraph` (:func:`connected_graphs`),
:class:`~netlqr_theory.blocks.BlockPartition` (:func:`block_partitions` of a
drawn size) and :class:`~netlqr_theory.system.NetworkedSystem`
(:func:`networked_systems`).

Examples
--------
Test a claim of your own: the cost of any stabilizing controller in ``M^1``
is at least the centralized optimum.

>>> from hypothesis import given, settings
>>> import netlqr_theory as nt
>>> from netlqr_theory import strategies as nst
>>> @settings(max_examples=5, derandomize=True, deadline=None, database=None)
... @given(nst.systems_with_controllers(r=1))
... def test_optimum_is_a_lower_bound(pair):
...     system, K = pair
...     assert nt.cost(system, K) >= nt.optimal_controller(system).cost * (1 - 1e-9)
>>> test_optimum_is_a_lower_bound()
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .errors import NetlqrError
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from .blocks import BlockPartition, mask
from .graphs import NetworkGraph, cycle, grid, line, tree
from .system import NetworkedSystem

FAMILIES = ("line", "cycle", "tree", "grid", "random")


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise InvalidArgument(msg)


def _int(value: object, name: str, lo: int | None = None) -> int:
    _check(isinstance(value, (int, np.integer)) and not isinstance(value, bool),
           f"{name} must be an integer, got {value!r}")
    if lo is not None:
        _check(int(value) >= lo, f"{name} must be >= {lo}, got {value!r}")
    return int(value)


def _unit(lo: float = -1.0, hi: float = 1.0) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


# ------------------------------------------------------------------- graphs
@st.composite
def _random_connected(draw, min_nodes: int, max_nodes: int) -> NetworkGraph:
    n = draw(st.integers(min_nodes, max_nodes))
    # a random spanning tree (each node attaches to an earlier one) plus extra edges
    edges = [(draw(st.integers(0, v - 1)), v) for v in range(1, n)]
    if n >= 3:
        extra = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=n))
        edges += [(a, b) for a, b in extra if a != b]
    return NetworkGraph(n, tuple(edges))


def connected_graphs(*, min_nodes: int = 2, max_nodes: int = 8,
                     families: Sequence[str] = FAMILIES) -> st.SearchStrategy[NetworkGraph]:
    """Connected graphs with ``min_nodes..max_nodes`` nodes, connected by construction.

    Parameters
    ----------
    min_nodes, max_nodes : int
        Bounds on the number of agents (``1 <= min_nodes <= max_nodes``).
    families : sequence of str
        Any of ``"line"``, ``"cycle"``, ``"tree"`` (full binary trees),
        ``"grid"`` and ``"random"`` (a random spanning tree plus random edges).

    Raises
    ------
    InvalidArgument
        Bad bounds, unknown families, or no member of the families has a size
        in the range.

    >>> from hypothesis import find
    >>> g = find(connected_graphs(min_nodes=4, families=("cycle",)), lambda g: True)
    >>> g.family, g.n, g.is_connected
    ('cycle', 4, True)
    """
    min_nodes = _int(min_nodes, "min_nodes", 1)
    max_nodes = _int(max_nodes, "max_nodes", 1)
    _check(min_nodes <= max_nodes, f"need min_nodes <= max_nodes, got {min_nodes}, {max_nodes}")
    families = tuple(families)
    bad = set(families) - set(FAMILIES)
    _check(not bad and len(families) > 0, f"unknown families {sorted(bad)}; choose from {FAMILIES}")
    options = []
    if "line" in families:
        options.append(st.integers(min_nodes, max_nodes).map(line))
    if "cycle" in families and max_nodes >= 3:
        options.append(st.integers(max(3, min_nodes), max_nodes).map(cycle))
    if "tree" in families:
        depths = [d for d in range(0, 12) if min_nodes <= 2 ** (d + 1) - 1 <= max_nodes]
        if depths:
            options.append(st.sampled_from(depths).map(lambda d: tree(2, d)))
    if "grid" in families:
        shapes = [(r, c) for r in range(1, max_nodes + 1) for c in range(r, max_nodes + 1)
                  if min_nodes <= r * c <= max_nodes and r * c > 1]
        if shapes:
            options.append(st.sampled_from(shapes).map(lambda rc: grid(*rc)))
    if "random" in families:
        options.append(_random_connected(min_nodes, max_nodes))
    _check(bool(options), f"no graph of the families {list(families)} has {min_nodes}..{max_nodes} nodes")
    return st.one_of(options)


def block_partitions(n: int, *, max_dim: int = 2) -> st.SearchStrategy[BlockPartition]:
    """Per-agent dimensions ``d_x^i, d_u^i`` in ``1..max_dim`` for ``n`` agents.

    >>> from hypothesis import find
    >>> p = find(block_partitions(3, max_dim=2), lambda p: p.d_x == 6)
    >>> p.x
    (2, 2, 2)
    """
    n = _int(n, "n", 1)
    max_dim = _int(max_dim, "max_dim", 1)
    dims = st.lists(st.integers(1, max_dim), min_size=n, max_size=n)
    return st.builds(lambda x, u: BlockPartition(tuple(x), tuple(u)), dims, dims)


# ------------------------------------------------------------ matrix pieces
def _masked_matrix(draw, M: np.ndarray, lo: float = -1.0, hi: float = 1.0) -> np.ndarray:
    vals = draw(st.lists(_unit(lo, hi), min_size=int(M.sum()), max_size=int(M.sum())))
    X = np.zeros(M.shape)
    X[M] = vals
    return X


def _diag_dominant(draw, M: np.ndarray, floor: float) -> np.ndarray:
    """A symmetric positive definite matrix supported on the symmetric mask ``M`` (diagonal included)."""
    X = _masked_matrix(draw, M)
    X = 0.5 * (X + X.T)
    d = np.abs(X).sum(axis=1) - np.abs(np.diag(X)) + floor
    X[np.diag_indices_from(X)] = d + np.abs(np.diag(X))
    return X


def _local_costs(draw, g: NetworkGraph, part: BlockPartition, floor: float, q_range: int):
    """Local costs ``Q_i`` (PSD) and ``R_i`` (PD on block (i, i)); ``Q = (1/n) sum Q_i`` is PD."""
    n = g.n
    Qs, Rs = [], []
    for i in range(n):
        Qi = np.zeros((part.d_x, part.d_x))
        if q_range >= 2:
            idx = part.x_index(g.neighbourhood(i, 1))
        else:                     # keep Q in M^1: agent i's cost couples it with one neighbour at most
            nb = [j for j in g.neighbourhood(i, 1) if j != i]
            j = draw(st.sampled_from(nb)) if nb else i
            idx = part.x_index(sorted({i, j}))
        G = _masked_matrix(draw, np.ones((len(idx), len(idx)), bool))
        Qi[np.ix_(idx, idx)] = G @ G.T
        own = part.x_slice(i)
        Qi[own, own] += floor * np.eye(part.x[i])
        Qs.append(n * Qi)
        Ri = np.zeros((part.d_u, part.d_u))
        blk = _diag_dominant(draw, np.ones((part.u[i], part.u[i]), bool), floor)
        Ri[part.u_slice(i), part.u_slice(i)] = blk
        Rs.append(n * Ri)
    Q = sum(Qs) / n
    R = sum(Rs) / n
    return 0.5 * (Q + Q.T), 0.5 * (R + R.T), tuple(Qs), tuple(Rs)


def _interval(value: float | tuple[float, float], name: str) -> tuple[float, float]:
    if isinstance(value, tuple):
        _check(len(value) == 2, f"{name} must be a number or a (low, high) pair, got {value!r}")
        lo, hi = float(value[0]), float(value[1])
    else:
        lo = hi = float(value)
    _check(math.isfinite(lo) and math.isfinite(hi) and lo <= hi, f"bad {name} {value!r}")
    return lo, hi


def networked_systems(*, min_agents: int = 2, max_agents: int = 6, max_block_dim: int = 2,
                      graphs: st.SearchStrategy[NetworkGraph] | None = None, stable: bool = True,
                      target_spectral_radius: float | tuple[float, float] | None = None,
                      sigma0: float | tuple[float, float] | None = 0.0,
                      q_range: int = 2) -> st.SearchStrategy[NetworkedSystem]:
    """Networked systems valid by construction.

    ``A`` is drawn in ``M^1`` and scaled so that ``rho(A)`` equals the target
    (a number, or drawn from an interval; default ``(0.3, 0.95)`` when
    ``stable`` and ``(1.05, 1.5)`` otherwise).  ``B`` is block diagonal with
    well-conditioned blocks (square and invertible when not ``stable``, so
    ``(A, B)`` is stabilizable).  The local costs ``Q_i`` are positive
    semidefinite Gram matrices on ``N_i x N_i`` (``q_range=2``; the paper's
    ``Q in M^2``) or on one edge at a time (``q_range=1``, ``Q in M^1``), plus
    a floor on agent ``i``'s own block, and ``Q = (1/n) sum_i Q_i``; ``R`` is
    block diagonal.  The process noise ``Phi`` is dense and positive definite;
    ``Psi = Phi + sigma0^2 B B^T``.

    Parameters
    ----------
    min_agents, max_agents : int
        Number of agents (ignored when ``graphs`` is given).
    max_block_dim : int
        Largest ``d_x^i`` and ``d_u^i``.
    graphs : strategy of NetworkGraph, optional
        Default :func:`connected_graphs`.
    stable : bool
        ``rho(A) < 1`` (then ``K0 = 0`` stabilizes) or ``rho(A) > 1``.
    target_spectral_radius : float or (float, float), optional
    sigma0 : float, (float, float) or None
        The policy noise, fixed or drawn from the interval (None: ``(0, 0.5)``).
    q_range : {1, 2}

    Raises
    ------
    InvalidArgument
        Inconsistent bounds, a stable request with a target ``>= 1``, a
        negative ``sigma0``.

    >>> from hypothesis import find
    >>> s = find(networked_systems(max_agents=3, sigma0=(0.1, 0.2)), lambda s: s.n == 3)
    >>> import numpy as np
    >>> bool(np.allclose(s.Psi, s.Phi + s.sigma0 ** 2 * s.B @ s.B.T)) and 0.1 <= s.sigma0 <= 0.2
    True
    """
    min_agents = _int(min_agents, "min_agents", 1)
    max_agents = _int(max_agents, "max_agents", 1)
    _check(min_agents <= max_agents, f"need min_agents <= max_agents, got {min_agents}, {max_agents}")
    max_block_dim = _int(max_block_dim, "max_block_dim", 1)
    q_range = _int(q_range, "q_range")
    _check(q_range in (1, 2), f"q_range must be 1 or 2, got {q_range}")
    if target_spectral_radius is None:
        target = (0.3, 0.95) if stable else (1.05, 1.5)
    else:
        target = _interval(target_spectral_radius, "target_spectral_radius")
    _check(0 < target[0], f"target_spectral_radius must be positive, got {target_spectral_radius!r}")
    if stable:
        _check(target[1] < 1, f"stable=True needs target_spectral_radius < 1, got {target_spectral_radius!r}")
    s0 = _interval((0.0, 0.5) if sigma0 is None else sigma0, "sigma0")
    _check(s0[0] >= 0, f"sigma0 must be non-negative, got {sigma0!r}")
    if graphs is None:
        graphs = connected_graphs(min_nodes=min_agents, max_nodes=max_agents)

    @st.composite
    def build(draw) -> NetworkedSystem:
        rho = draw(st.floats(*target)) if target[0] < target[1] else target[0]
        g = draw(graphs)
        xd = draw(st.lists(st.integers(1, max_block_dim), min_size=g.n, max_size=g.n))
        ud = draw(st.lists(st.integers(1, max_block_dim), min_size=g.n, max_size=g.n)) if stable else list(xd)
        part = BlockPartition(tuple(xd), tuple(ud))
        A = _masked_matrix(draw, mask(g, 1, part.x, part.x))
        lam = np.abs(np.linalg.eigvals(A)).max() if A.any() else 0.0
        if lam < 1e-8:
            A = A + np.eye(part.d_x)
            lam = np.abs(np.linalg.eigvals(A)).max()
        A = A * (rho / lam)
        B = np.zeros((part.d_x, part.d_u))
        for i in range(g.n):
            blk = _masked_matrix(draw, np.ones((part.x[i], part.u[i]), bool), 0.0, 0.5)
            k = min(part.x[i], part.u[i])
            blk[:k, :k] += (0.5 * max(part.x[i], part.u[i]) + 1.0) * np.eye(k)  # diagonally dominant: full rank
            B[part.x_slice(i), part.u_slice(i)] = blk
        floor = draw(st.floats(0.1, 1.0))
        Q, R, Qs, Rs = _local_costs(draw, g, part, floor, q_range)
        Phi = _diag_dominant(draw, np.ones((part.d_x, part.d_x), bool), draw(st.floats(0.1, 1.0)))
        sig = draw(st.floats(*s0)) if s0[0] < s0[1] else s0[0]
        return NetworkedSystem(g, A, B, Q, R, Phi=Phi, sigma0=sig, state_dims=part.x, input_dims=part.u,
                               local_costs=(Qs, Rs))

    return build()


STRESS_KINDS = ("ill_conditioned", "near_marginal", "non_normal")


def stress_systems(kind: str, *, max_agents: int = 4, max_block_dim: int = 1,
                   sigma0: float | tuple[float, float] | None = 0.0,
                   decades: float = 3.0) -> st.SearchStrategy[NetworkedSystem]:
    """Hard cases for a check (stable open loop, so ``K0 = 0`` stabilizes).

    * ``"ill_conditioned"`` -- each agent's ``Q_i`` and ``R_i`` scaled by ``10^u``, ``u`` drawn in
      ``[-decades, decades]``: ``cond(Q)`` and ``cond(R)`` up to ``10^(2 decades)``;
    * ``"near_marginal"`` -- ``rho(A)`` drawn in ``[0.97, 0.989]`` (below the ``0.99`` that
      :func:`stabilizing_controllers` keeps);
    * ``"non_normal"`` -- every edge ``(i < j)`` given a coupling block, ``rho(A)`` kept (at least 0.3), then
      ``A`` replaced by ``D A D^{-1}`` with a graded diagonal ``D`` (agent ``i``'s block scaled by
      ``10^(decades (n - 1 - i) / (n - 1))``): the same eigenvalues and sparsity, a norm up to
      ``10^decades`` times larger (transient growth of ``A^t``).

    >>> from hypothesis import Phase, find, settings
    >>> quick = settings(max_examples=50, phases=[Phase.generate], database=None, deadline=None)
    >>> s = find(stress_systems("non_normal", max_agents=3), lambda s: s.n >= 2, settings=quick)
    >>> bool(np.linalg.norm(s.A, 2) > 10 * np.abs(np.linalg.eigvals(s.A)).max())
    True
    """
    _check(kind in STRESS_KINDS, f"kind must be one of {STRESS_KINDS}, got {kind!r}")
    _check(math.isfinite(decades) and decades > 0, f"decades must be positive, got {decades!r}")
    if kind == "near_marginal":
        return networked_systems(max_agents=max_agents, max_block_dim=max_block_dim, sigma0=sigma0,
                                 target_spectral_radius=(0.97, 0.989))
    base = networked_systems(max_agents=max_agents, max_block_dim=max_block_dim, sigma0=sigma0)

    @st.composite
    def build(draw) -> NetworkedSystem:
        s = draw(base)
        p = s.partition
        if kind == "ill_conditioned":
            cq = [10.0 ** draw(st.floats(-decades, decades)) for _ in range(s.n)]
            cr = [10.0 ** draw(st.floats(-decades, decades)) for _ in range(s.n)]
            Qs = tuple(c * Qi for c, Qi in zip(cq, s.local_Q))
            Rs = tuple(c * Ri for c, Ri in zip(cr, s.local_R))
            Q, R = sum(Qs) / s.n, sum(Rs) / s.n
            return s.with_(Q=0.5 * (Q + Q.T), R=0.5 * (R + R.T), local_costs=(Qs, Rs))
        # every edge (i < j) gets a coupling block, the spectral radius is kept, then the graded similarity
        # D A D^-1 (D decreasing along the agents) inflates the couplings: the same eigenvalues, a large norm
        rho = float(np.abs(np.linalg.eigvals(s.A)).max())
        U = np.zeros_like(s.A)
        for i, j in s.graph.edges:
            a, b = min(i, j), max(i, j)
            U[p.x_slice(a), p.x_slice(b)] = 1.0
        A1 = s.A + 0.5 * max(rho, 0.3) * U
        lam = float(np.abs(np.linalg.eigvals(A1)).max())
        if lam < 1e-8:
            A1 = A1 + 0.5 * np.eye(p.d_x)
            lam = float(np.abs(np.linalg.eigvals(A1)).max())
        A1 = A1 * (max(rho, 0.3) / lam)
        d = np.concatenate([np.full(p.x[i], 10.0 ** (decades * (s.n - 1 - i) / max(s.n - 1, 1))) for i in range(s.n)])
        return s.with_(A=(d[:, None] * A1) / d[None, :])

    return build()


# --------------------------------------------------------------- M^kappa
def block_matrices_in_M(graph: NetworkGraph, rows: Sequence[int], cols: Sequence[int], *, kappa: float = 1,
                        scale: float = 1.0) -> st.SearchStrategy[np.ndarray]:
    """Block matrices in ``M^kappa`` ("if" reading of ``def:Mr``): blocks with
    ``dist(i, j) > kappa`` are zero, the others have entries in ``[-scale, scale]``.

    >>> from hypothesis import find
    >>> from netlqr_theory.blocks import in_M
    >>> g = line(4)
    >>> X = find(block_matrices_in_M(g, (1,) * 4, (2,) * 4, kappa=1), lambda X: True)
    >>> in_M(X, g, 1, (1,) * 4, (2,) * 4)
    True
    """
    rows, cols = tuple(rows), tuple(cols)
    _check(len(rows) == graph.n and len(cols) == graph.n, "rows/cols must have one size per node")
    _check(all(isinstance(s, (int, np.integer)) and s >= 1 for s in rows + cols), "block sizes must be >= 1")
    _check(scale > 0 and math.isfinite(scale), f"scale must be positive, got {scale!r}")
    M = mask(graph, kappa, rows, cols)

    @st.composite
    def build(draw) -> np.ndarray:
        return _masked_matrix(draw, M, -scale, scale)

    return build()


def controllers_in_M(system: NetworkedSystem, *, r: int = 1, scale: float = 1.0) -> st.SearchStrategy[np.ndarray]:
    """Arbitrary controllers ``K in M^r`` with entries in ``[-scale, scale]`` (not necessarily stabilizing)."""
    _check(r >= 0, f"r must be >= 0, got {r!r}")
    return block_matrices_in_M(system.graph, system.partition.u, system.partition.x, kappa=r, scale=scale)


def _known_stabilizing(system: NetworkedSystem, r: float, bound: float) -> np.ndarray | None:
    from .lqr import optimal_controller, spectral_radius

    def rho(K):
        return spectral_radius(system.A - system.B @ K)

    cands = [system.K0]
    try:
        cands.append(system.project(np.linalg.pinv(system.B) @ system.A, r))
    except np.linalg.LinAlgError:  # pragma: no cover
        pass
    try:
        Ks = optimal_controller(system).K
        cands.append(system.project(Ks, r))
        cands.extend(system.project(Ks, r) * s for s in (0.75, 0.5, 1.25))
    except (NetlqrError, np.linalg.LinAlgError):  # an unsolvable DARE leaves the other candidates
        pass
    for K in cands:
        if rho(K) < bound:
            return np.asarray(K, float)
    return None


def stabilizing_controllers(system: NetworkedSystem, *, r: int = 1, max_spectral_radius: float = 0.99,
                            scale: float = 1.0) -> st.SearchStrategy[np.ndarray]:
    """Controllers ``K in M^r`` with ``rho(A - B K) < max_spectral_radius``, by construction.

    A known stabilizing ``K_s in M^r`` is found when the strategy is created
    (``K0``, the projection of ``B^+ A``, or the projection of ``K*``, scaled);
    a draw returns ``K_s + t D`` with ``D in M^r`` (entries in
    ``[-scale, scale]``) and ``t in [0, 1]`` halved until the closed loop is
    stable enough.

    Raises
    ------
    InvalidArgument
        No stabilizing controller in ``M^r`` is known for this system.

    >>> from hypothesis import find
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import spectral_radius
    >>> s = paper_system("line", n=4)
    >>> K = find(stabilizing_controllers(s, r=1), lambda K: abs(K).max() > 0.1)
    >>> bool(spectral_radius(s.A - s.B @ K) < 0.99)
    True
    """
    from .lqr import spectral_radius

    _check(r >= 0, f"r must be >= 0, got {r!r}")
    _check(0 < max_spectral_radius <= 1, f"max_spectral_radius must be in (0, 1], got {max_spectral_radius!r}")
    base = _known_stabilizing(system, r, max_spectral_radius)
    _check(base is not None, f"no known stabilizing controller in M^{r} with rho < {max_spectral_radius}")
    M = system.mask(r)

    @st.composite
    def build(draw) -> np.ndarray:
        D = _masked_matrix(draw, M, -scale, scale)
        t = draw(st.floats(0.0, 1.0))
        K = base + t * D
        while spectral_radius(system.A - system.B @ K) >= max_spectral_radius and t > 1e-12:
            t *= 0.5
            K = base + t * D
        return K if t > 1e-12 else base.copy()

    return build()


def systems_with_controllers(*, r: int = 1, max_spectral_radius: float = 0.99,
                             **system_kwargs) -> st.SearchStrategy[tuple[NetworkedSystem, np.ndarray]]:
    """Pairs ``(system, K)`` with ``K`` a stabilizing controller in ``M^r``.

    ``system_kwargs`` go to :func:`networked_systems`.  An unstable request
    (``stable=False``) needs ``r >= 1`` (then ``B^{-1} A in M^1`` is known to
    stabilize).
    """
    _check(r >= 0, f"r must be >= 0, got {r!r}")
    if not system_kwargs.get("stable", True):
        _check(r >= 1, "stable=False needs r >= 1: no stabilizing controller in M^0 is known by construction")
    systems = networked_systems(**system_kwargs)

    @st.composite
    def build(draw):
        system = draw(systems)
        return system, draw(stabilizing_controllers(system, r=r, max_spectral_radius=max_spectral_radius))

    return build()


def sed_matrices(graph: NetworkGraph, rows: Sequence[int], cols: Sequence[int], *,
                 c: float = 1.0, gamma: float = 0.5) -> st.SearchStrategy[np.ndarray]:
    """``(c, gamma)``-SED block matrices: ``||[X]_ij|| <= c gamma^dist(i, j)`` by construction.

    Each block is drawn, then scaled to a drawn fraction in ``[0, 1]`` of its
    allowed spectral norm (fraction 1 is reachable: the bound is attained).
    Blocks across components are zero.

    >>> from hypothesis import find
    >>> from netlqr_theory.blocks import block_norms
    >>> g = line(3)
    >>> X = find(sed_matrices(g, (1, 1, 1), (1, 1, 1), c=2.0, gamma=0.5), lambda X: True)
    >>> bool((block_norms(X, (1,) * 3, (1,) * 3) <= 2.0 * 0.5 ** g.dist + 1e-12).all())
    True
    """
    _check(c > 0 and 0 < gamma < 1, f"need c > 0 and 0 < gamma < 1, got c={c}, gamma={gamma}")
    rows, cols = tuple(rows), tuple(cols)
    _check(len(rows) == graph.n and len(cols) == graph.n, "rows/cols must have one size per node")
    ro = np.concatenate([[0], np.cumsum(rows)])
    co = np.concatenate([[0], np.cumsum(cols)])

    @st.composite
    def build(draw) -> np.ndarray:
        X = np.zeros((ro[-1], co[-1]))
        for i in range(graph.n):
            for j in range(graph.n):
                d = graph.dist[i, j]
                if not np.isfinite(d):
                    continue
                blk = _masked_matrix(draw, np.ones((rows[i], cols[j]), bool))
                nrm = np.linalg.norm(blk, 2)
                if nrm > 1e-150:  # rescaling a subnormal block would overflow
                    frac = draw(st.floats(0.0, 1.0))
                    blk = blk * (frac * c * gamma ** d / nrm)
                else:
                    blk = np.zeros_like(blk)
                X[ro[i]:ro[i + 1], co[j]:co[j + 1]] = blk
        return X

    return build()


def register_type_strategies() -> None:
    """Register the strategies of the public types with hypothesis (done on import; idempotent).

    >>> from hypothesis import find, strategies as st
    >>> from netlqr_theory.system import NetworkedSystem
    >>> find(st.from_type(NetworkedSystem), lambda s: s.n >= 3).n
    3
    """
    st.register_type_strategy(NetworkGraph, connected_graphs())
    st.register_type_strategy(BlockPartition, st.integers(1, 6).flatmap(block_partitions))
    st.register_type_strategy(NetworkedSystem, networked_systems())


register_type_strategies()


__all__ = ["FAMILIES", "register_type_strategies", "STRESS_KINDS", "stress_systems", "connected_graphs", "block_partitions", "networked_systems",
           "block_matrices_in_M",
           "controllers_in_M", "stabilizing_controllers", "systems_with_controllers", "sed_matrices"]
