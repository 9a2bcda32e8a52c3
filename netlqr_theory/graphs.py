"""Graph structure of a networked system.

A :class:`NetworkGraph` is an undirected simple graph on the agents
``0, ..., n-1`` with its all-pairs hop distance ``dist(i, j)`` (``inf`` across
components, ``dist(i, i) = 0``), the kappa-hop neighbourhoods
``N_i^kappa = {j : dist(i, j) <= kappa}`` and their complements
``N_{-i}^kappa``, the largest neighbourhood size ``N_G^kappa = max_i |N_i^kappa|``
and the expanded graph ``G(r)`` (Appendix A of the paper: ``i ~ j`` in ``G(r)``
iff ``1 <= dist(i, j) <= r``).

The paper's graph families are built by :func:`line`, :func:`cycle`,
:func:`tree` and :func:`grid`; any undirected networkx graph is accepted by
:meth:`NetworkGraph.from_networkx` (a directed one is refused, naming ``to_undirected()``).

Examples
--------
>>> g = grid(3, 4)              # node (i, j) of the 3x4 grid is i*4 + j
>>> g.n, float(g.dist[0, 11])
(12, 5.0)
>>> g.neighbourhood(5, 1).tolist()
[1, 4, 5, 6, 9]
>>> g.max_neighbourhood_size(1)
5
>>> g.expanded(2).has_edge(0, 2)
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .errors import InputError
from .validate import check_real


@dataclass(frozen=True, eq=False)
class NetworkGraph:
    """An undirected graph on agents ``0..n-1``.

    Parameters
    ----------
    n : int
        Number of agents (nodes), at least 1.
    edges : sequence of (int, int)
        Undirected edges; duplicates and both orientations are merged, self
        loops are refused.
    labels : sequence, optional
        Original node labels (kept when built from a networkx graph).
    family : str, optional
        Name of the graph family (``"line"``, ``"cycle"``, ``"tree"``,
        ``"grid"``) when built by one of the family constructors; used to pick
        the paper's walk-count constants.
    params : dict, optional
        The family parameters (for example ``{"rows": 11, "cols": 11}``).
    """

    n: int
    edges: tuple[tuple[int, int], ...]
    labels: tuple[Any, ...] | None = None
    family: str | None = None
    params: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < 1:
            raise InputError(f"graph.nodes must be a positive integer, got {self.n!r}", culprit="graph.nodes")
        object.__setattr__(self, "n", int(self.n))
        clean = set()
        for k, e in enumerate(self.edges):
            try:
                i, j = e
            except (TypeError, ValueError):
                raise InputError(f"graph.edges[{k}] must be a pair [i, j], got {e!r}", culprit=f"graph.edges[{k}]") from None
            for v in (i, j):
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or float(v) != int(v):
                    raise InputError(f"graph.edges[{k}] = {list(e)!r} must hold integer node indices",
                                     culprit=f"graph.edges[{k}]")
                if not 0 <= int(v) < self.n:
                    raise InputError(
                        f"graph.edges[{k}] = {[int(i), int(j)]} names node {int(v)}, which does not exist "
                        f"(nodes are 0..{self.n - 1})", culprit=f"graph.edges[{k}]")
            i, j = int(i), int(j)
            if i == j:
                raise InputError(f"graph.edges[{k}] = [{i}, {j}] is a self loop", culprit=f"graph.edges[{k}]")
            clean.add((min(i, j), max(i, j)))
        object.__setattr__(self, "edges", tuple(sorted(clean)))
        if self.labels is not None:
            object.__setattr__(self, "labels", tuple(self.labels))

    # ------------------------------------------------------------------ basics
    @classmethod
    def from_networkx(cls, G: Any, *, family: str | None = None, params: dict | None = None) -> "NetworkGraph":
        """Build from an undirected networkx graph; nodes are numbered in ``list(G.nodes)`` order.

        Parallel edges of a multigraph are one edge and self loops are dropped (a node is always in
        its own neighbourhood, ``dist(i, i) = 0``).

        Raises
        ------
        InputError
            For a directed graph (``DiGraph``, ``MultiDiGraph``): the paper's communication graph is
            undirected, and a direction has no meaning here.  Convert it yourself, saying what the
            direction meant: ``G.to_undirected()`` keeps an edge when either direction is present,
            ``G.to_undirected(reciprocal=True)`` only when both are.
        """
        directed = getattr(G, "is_directed", None)
        if callable(directed) and directed():
            raise InputError(f"a directed graph ({type(G).__name__}) is not accepted: the paper's graph is "
                             "undirected; pass G.to_undirected() (an edge if either direction exists) or "
                             "G.to_undirected(reciprocal=True) (only if both do)", culprit="graph")
        nodes = list(G.nodes)
        index = {v: k for k, v in enumerate(nodes)}
        edges = [(index[u], index[v]) for u, v in G.edges if u != v]
        return cls(len(nodes), tuple(edges), labels=tuple(nodes), family=family, params=dict(params or {}))

    def to_networkx(self):
        """The graph as a ``networkx.Graph`` on nodes ``0..n-1``."""
        import networkx as nx

        G = nx.Graph()
        G.add_nodes_from(range(self.n))
        G.add_edges_from(self.edges)
        return G

    @cached_property
    def adjacency(self) -> np.ndarray:
        """Dense 0/1 adjacency matrix (``int64``)."""
        M = np.zeros((self.n, self.n), dtype=np.int64)
        for i, j in self.edges:
            M[i, j] = M[j, i] = 1
        return M

    @cached_property
    def dist(self) -> np.ndarray:
        """All-pairs hop distance as a float array (``inf`` across components)."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import shortest_path

        if not self.edges:
            D = np.full((self.n, self.n), np.inf)
            np.fill_diagonal(D, 0.0)
        else:
            D = shortest_path(csr_matrix(self.adjacency), method="D", unweighted=True, directed=False)
        D.setflags(write=False)
        return D

    @property
    def diameter(self) -> float:
        """Largest hop distance (``inf`` if disconnected)."""
        return float(self.dist.max())

    @property
    def is_connected(self) -> bool:
        return bool(np.isfinite(self.dist).all())

    def has_edge(self, i: int, j: int) -> bool:
        return (min(i, j), max(i, j)) in self._edge_set

    @cached_property
    def _edge_set(self) -> frozenset:
        return frozenset(self.edges)

    def degree(self, i: int) -> int:
        return int(self.adjacency[i].sum())

    # ---------------------------------------------------------- neighbourhoods
    def within(self, kappa: float) -> np.ndarray:
        """Boolean ``n x n`` mask of pairs with ``dist(i, j) <= kappa``."""
        _check_range(kappa, "kappa")
        return self.dist <= kappa

    def neighbourhood(self, i: int, kappa: float) -> np.ndarray:
        """Sorted agents of ``N_i^kappa`` (``dist(i, j) <= kappa``, includes ``i``)."""
        self._check_node(i)
        return np.flatnonzero(self.within(kappa)[i])

    def complement(self, i: int, kappa: float) -> np.ndarray:
        """Sorted agents of ``N_{-i}^kappa`` (``dist(i, j) > kappa``)."""
        self._check_node(i)
        return np.flatnonzero(~self.within(kappa)[i])

    def max_neighbourhood_size(self, kappa: float) -> int:
        """``N_G^kappa = max_i |N_i^kappa|``."""
        return int(self.within(kappa).sum(axis=1).max())

    def expanded(self, r: int) -> "NetworkGraph":
        """The expanded graph ``G(r)``: ``i ~ j`` iff ``1 <= dist(i, j) <= r``.

        ``G(1)`` is the graph itself; ``G(0)`` has no edges.
        """
        _check_range(r, "r")
        iu, ju = np.nonzero(np.triu((self.dist <= r) & (self.dist >= 1)))
        return NetworkGraph(self.n, tuple(zip(iu.tolist(), ju.tolist())), labels=self.labels,
                            family=None, params={"expanded_from": self.family, "r": int(r)})

    def _check_node(self, i: int) -> None:
        if not 0 <= int(i) < self.n:
            raise InputError(f"node {i} does not exist (nodes are 0..{self.n - 1})", culprit="node")

    def describe(self) -> str:
        if self.family == "grid":
            return f"grid:{self.params['rows']}x{self.params['cols']}"
        if self.family == "tree":
            return f"tree:{self.params['f']}:{self.params['depth']}"
        if self.family in ("line", "cycle"):
            return f"{self.family}:{self.n}"
        return f"graph(n={self.n}, edges={len(self.edges)})"


def _check_range(value: float, name: str) -> None:
    """A distance threshold: a non-negative real number or ``inf`` (``nan`` is refused)."""
    if isinstance(value, (float, np.floating)) and value == math.inf:
        return
    check_real(value, name, minimum=0)


# --------------------------------------------------------------- the families
#: Largest number of nodes of a family graph (and of a built-in example, ``examples.MAX_EXAMPLE_AGENTS``):
#: every graph holds dense ``n x n`` distance and adjacency matrices.
MAX_FAMILY_NODES = 10_000


def max_family_nodes() -> int:
    """The largest number of nodes a family graph may have: :data:`MAX_FAMILY_NODES` (10,000).

    Every graph holds dense ``n x n`` distance and adjacency matrices, so the
    limit is the one of the library's dense examples (``examples.MAX_EXAMPLE_AGENTS`` is the same constant).
    """
    return int(MAX_FAMILY_NODES)


def family_size(kind: str, *params: int) -> int | None:
    """Number of nodes of ``line(n)``, ``cycle(n)``, ``tree(f, depth)`` or ``grid(rows, cols)``.

    Computed from the parameters without building the graph and in exact
    integers; ``None`` when it exceeds :func:`max_family_nodes` (a tree's
    ``(f**(depth+1) - 1)/(f - 1)`` can be astronomically large, so its levels
    are added only until the limit is passed).
    """
    limit = max_family_nodes()
    if kind == "tree":
        f, depth = (int(v) for v in params)
        if f == 1:
            n = depth + 1
        else:
            n, level = 0, 1
            for _ in range(depth + 1):
                n += level
                if n > limit:
                    return None
                level *= f
    elif kind == "grid":
        n = int(params[0]) * int(params[1])
    else:
        n = int(params[0])
    return n if n <= limit else None


def _check_family_size(kind: str, *params: int, spec: str | None = None) -> None:
    if family_size(kind, *params) is None:
        what = spec if spec is not None else f"{kind}({', '.join(str(int(v)) for v in params)})"
        raise InputError(f"{what} has more than {max_family_nodes()} nodes; at most {max_family_nodes()} "
                         "are supported (the graph's distance matrix is dense n x n)",
                         culprit="graph" if spec is not None else "n")


def line(n: int) -> NetworkGraph:
    """Path graph ``0 - 1 - ... - (n-1)``; at most :func:`max_family_nodes` nodes."""
    _positive(n, "n")
    _check_family_size("line", n)
    return NetworkGraph(n, tuple((i, i + 1) for i in range(n - 1)), family="line", params={"n": n})


def cycle(n: int) -> NetworkGraph:
    """Cycle on ``n >= 3`` nodes; at most :func:`max_family_nodes` nodes."""
    _positive(n, "n")
    if n < 3:
        raise InputError(f"a cycle needs at least 3 nodes, got {n}", culprit="n")
    _check_family_size("cycle", n)
    return NetworkGraph(n, tuple((i, (i + 1) % n) for i in range(n)), family="cycle", params={"n": n})


def tree(f: int, depth: int) -> NetworkGraph:
    """Full ``f``-ary tree of the given depth (edges from root to a leaf).

    Nodes are numbered breadth first: the root is 0 and the children of node
    ``v`` are ``f*v + 1, ..., f*v + f``.  ``tree(2, 6)`` has ``2**7 - 1 = 127``
    nodes (seven levels).  At most :func:`max_family_nodes` nodes (checked
    before the tree is built).
    """
    _positive(f, "f")
    if isinstance(depth, bool) or not isinstance(depth, (int, np.integer)) or depth < 0:
        raise InputError(f"depth must be a non-negative integer, got {depth!r}", culprit="depth")
    _check_family_size("tree", f, depth)
    n = family_size("tree", f, depth)
    edges = tuple((v, f * v + c) for v in range(n) for c in range(1, f + 1) if f * v + c < n)
    return NetworkGraph(n, edges, family="tree", params={"f": f, "depth": depth})


def grid(rows: int, cols: int) -> NetworkGraph:
    """``rows x cols`` 4-neighbour grid; node ``(i, j)`` is ``i*cols + j`` (row-major).

    At most :func:`max_family_nodes` nodes.
    """
    _positive(rows, "rows")
    _positive(cols, "cols")
    _check_family_size("grid", rows, cols)
    edges = []
    for i in range(rows):
        for j in range(cols):
            v = i * cols + j
            if j + 1 < cols:
                edges.append((v, v + 1))
            if i + 1 < rows:
                edges.append((v, v + cols))
    return NetworkGraph(rows * cols, tuple(edges), family="grid", params={"rows": rows, "cols": cols})


def _positive(v: int, name: str) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise InputError(f"{name} must be a positive integer, got {v!r}", culprit=name)


_SPEC_FORMS = "line:N, cycle:N, tree:F:DEPTH or grid:RxC"


def parse_graph_spec(spec: str) -> NetworkGraph:
    """Parse ``line:N``, ``cycle:N``, ``tree:F:DEPTH`` or ``grid:RxC``.

    The numbers are ASCII digits (no sign, no underscores, no other scripts'
    digits); the graph may have at most :func:`max_family_nodes` nodes, which
    is checked from the numbers before anything is built.  Spec files
    (JSON/npz system specs) are handled by :mod:`netlqr_theory.spec`.

    >>> parse_graph_spec("tree:2:3").n
    15
    >>> parse_graph_spec("tree:2:40")
    Traceback (most recent call last):
    ...
    netlqr_theory.errors.InputError: graph spec 'tree:2:40' has more than 10000 nodes; at most 10000 are supported (the graph's distance matrix is dense n x n)
    """
    if not isinstance(spec, str):
        raise InputError(f"a graph spec must be a string, got {type(spec).__name__}", culprit="graph")
    shown = repr(spec.strip()) if len(spec.strip()) <= 40 else repr(spec.strip()[:37]) + "..."
    parts = spec.strip().split(":")
    kind = parts[0].lower()
    if kind == "path":
        kind = "line"
    shapes = {"line": 2, "cycle": 2, "tree": 3, "grid": 2}
    if kind not in shapes or len(parts) != shapes[kind]:
        raise InputError(f"unknown graph spec {shown}: expected {_SPEC_FORMS}", culprit="graph")
    fields = parts[1].lower().split("x") if kind == "grid" else parts[1:]
    if kind == "grid" and len(fields) != 2:
        raise InputError(f"unknown graph spec {shown}: expected {_SPEC_FORMS}", culprit="graph")
    names = {"line": ("N",), "cycle": ("N",), "tree": ("F", "DEPTH"), "grid": ("R", "C")}[kind]
    values = []
    for name, text in zip(names, fields):
        text = text.strip()
        if not text or not all("0" <= ch <= "9" for ch in text):
            raise InputError(f"graph spec {shown}: {name} must be a non-negative integer written in ASCII "
                             f"digits, got {text[:20]!r} (expected {_SPEC_FORMS})", culprit="graph")
        digits = text.lstrip("0") or "0"
        # more than 12 digits is beyond any size limit; int() of a huge string is refused by Python anyway
        values.append(int(digits) if len(digits) <= 12 else 10 ** 12)
    low = {"line": (1,), "cycle": (3,), "tree": (1, 0), "grid": (1, 1)}[kind]
    for name, v, lo in zip(names, values, low):
        if v < lo:
            raise InputError(f"graph spec {shown}: {name} must be at least {lo}, got {v}", culprit="graph")
    _check_family_size(kind, *values, spec=f"graph spec {shown}")
    if kind == "line":
        return line(values[0])
    if kind == "cycle":
        return cycle(values[0])
    if kind == "tree":
        return tree(values[0], values[1])
    return grid(values[0], values[1])


def as_graph(obj: Any) -> NetworkGraph:
    """Coerce a :class:`NetworkGraph`, a networkx graph or a family spec string."""
    if isinstance(obj, NetworkGraph):
        return obj
    if isinstance(obj, str):
        return parse_graph_spec(obj)
    if hasattr(obj, "nodes") and hasattr(obj, "edges"):
        return NetworkGraph.from_networkx(obj)
    raise InputError(f"cannot interpret {type(obj).__name__} as a graph", culprit="graph")


__all__ = ["NetworkGraph", "line", "cycle", "tree", "grid", "parse_graph_spec", "as_graph", "family_size",
           "max_family_nodes"]
