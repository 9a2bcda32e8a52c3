"""Exact walk counts in the expanded graph ``G(r)``.

A walk of length ``t`` from ``i`` to ``j`` is a sequence
``i -> n_1 -> ... -> n_{t-1} -> j`` of adjacent agents.  Definition
``appen:def:walk number`` of the paper calls ``W^t_{i->j}(r)`` the set of such
walks in the expanded graph ``G(r)`` (``i ~ j`` iff ``1 <= dist(i, j) <= r``,
no self loops), so that

.. math::  |W^t_{i \\to j}(r)| = [A_r^t]_{ij},

with ``A_r`` the 0/1 adjacency matrix of ``G(r)``.  These counts grow like
``lambda_max(A_r)^t`` and pass ``2**63`` quickly (on the 21x21 grid with
``r = 3`` already at ``t = 16``), so every count here is an exact integer.

How the counts are kept exact: the columns ``A_r^t[:, sources]`` are built
as ``X_{s+1} = A_r X_s`` with a sparse ``A_r`` and ``X_s`` stored in base
``2**B`` limbs (``int64`` arrays, every limb in ``[0, 2**B)``).  With
``Delta`` the largest degree of ``G(r)`` and ``B = 62 - bit_length(Delta)``,
one product adds at most ``Delta`` limbs below ``2**B`` plus a carry below
``Delta + 1``, which stays below ``2**63``: no step can overflow, whatever
``t`` is; a new limb is appended when a carry leaves the top limb.  When
``G(r)`` has more edges than its complement (for ``r`` at least the diameter
it is complete), the step is ``A_r X = 1 (1^T X) - X - B X`` with the sparse
complement ``B`` and ``B = 62 - bit_length(n + 1)`` (signed carries), which
costs ``O(n + nnz(B))`` per column instead of ``O(nnz(A_r))``.

Examples
--------
>>> from netlqr_theory.graphs import cycle, grid
>>> walk_count(cycle(5), 1, 2, 0, 0)      # 0->1->0 and 0->4->0
2
>>> walk_counts_from(grid(2, 2), 1, 3, 0)
[0, 4, 4, 0]
>>> big = walk_count(grid(21, 21), 3, 40, 220, 220)
>>> big > 2**63 and big == int(walk_count_matrix(grid(21, 21), 3, 40)[220, 220])
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Iterator, Sequence

import numpy as np

from ..errors import InputError
from ..graphs import NetworkGraph, as_graph
from ..validate import check_int


# --------------------------------------------------------------------- input
def _check_node(graph: NetworkGraph, i: object, name: str) -> int:
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= int(i) < graph.n:
        raise InputError(f"{name} = {i!r} is not a node (nodes are 0..{graph.n - 1})", culprit=name)
    return int(i)


#: Longest walk length of :func:`walk_count`, :func:`walk_counts_from` and :func:`walk_count_matrix`.
MAX_WALK_LENGTH = 10_000

#: Work budget of one exact count by those functions, in estimated element operations
#: (:func:`_count_work`): about half a minute on one core.
MAX_COUNT_WORK = 2e10

#: Estimated cost of the Python-level work per limb and step (a sparse product call and a carry pass),
#: in element operations; it dominates on small graphs.
_LIMB_OVERHEAD = 4000


def _effective_range(graph: NetworkGraph, r: int) -> int:
    """``r`` clipped to ``n``: no two nodes are farther apart than ``n - 1``, so ``G(r) = G(n)`` for ``r >= n``."""
    return min(int(r), graph.n)


@lru_cache(maxsize=16)
def sparse_expanded(graph: NetworkGraph, r: int):
    """CSR adjacency of ``G(r)`` (int64) and its largest degree."""
    from scipy.sparse import csr_matrix

    r = _effective_range(graph, r)
    D = graph.dist
    M = (D >= 1) & (D <= r)
    S = csr_matrix(M.astype(np.int64))
    degree = int(np.diff(S.indptr).max()) if graph.n else 0
    return S, degree


@dataclass(frozen=True, eq=False)
class ProductPlan:
    """How one step ``X -> A_r X`` is computed exactly on base-``2**bits`` limbs.

    ``kind == "sparse"``: ``A_r X`` with the CSR adjacency ``S`` of ``G(r)``.
    ``kind == "complement"``: ``A_r = J - I - B`` with ``B`` the CSR adjacency of
    the off-diagonal pairs *not* joined in ``G(r)`` (``None`` when ``G(r)`` is
    complete on its nodes), so ``A_r X = 1 (1^T X) - X - B X`` costs
    ``O(n m + nnz(B) m)`` per limb instead of ``O(nnz(A_r) m)``; chosen when
    ``G(r)`` has more edges than its complement (for ``r >= diameter`` it is
    the complete graph).

    Overflow: in the sparse plan a limb of ``S X`` is a sum of at most
    ``degree`` limbs below ``2**bits`` (``bits = 62 - bit_length(degree)``); in
    the complement plan ``1^T X - X - B X`` lies in ``(-n 2**bits, n 2**bits)``
    and a (signed, floor) carry in ``[-n - 1, n + 1]`` is added, so
    ``bits = 62 - bit_length(n + 1)`` keeps every intermediate below ``2**62``.
    """

    kind: str
    matrix: object
    degree: int
    bits: int


@lru_cache(maxsize=16)
def product_plan(graph: NetworkGraph, r: int) -> ProductPlan:
    from scipy.sparse import csr_matrix

    n = graph.n
    r = _effective_range(graph, r)
    D = graph.dist
    M = (D >= 1) & (D <= r)
    deg = M.sum(axis=1)
    degree = int(deg.max()) if n else 0
    nnz = int(deg.sum())
    n_missing = n * n - n - nnz
    if n and n_missing + 2 * n < nnz:
        if n_missing:
            Bm = ~M
            np.fill_diagonal(Bm, False)
            B = csr_matrix(Bm.astype(np.int64))
        else:
            B = None
        return ProductPlan("complement", B, degree, 62 - (n + 1).bit_length())
    S, degree = sparse_expanded(graph, r)
    return ProductPlan("sparse", S, degree, 62 - max(degree, 1).bit_length())


def _step(plan: ProductPlan, X: np.ndarray) -> np.ndarray:
    """``A_r X`` on normalised limbs ``X`` of shape ``(L, n, m)``, normalised again."""
    L, n, m = X.shape
    if plan.kind == "sparse":
        if L == 1:
            Y = (plan.matrix @ X[0])[None]
        else:
            Y = np.empty((L, n, m), dtype=np.int64)
            for k in range(L):
                Y[k] = plan.matrix @ X[k]
        return _normalise(np.asarray(Y, dtype=np.int64), plan.bits)
    Y = X.sum(axis=1)[:, None, :] - X
    if plan.matrix is not None:
        for k in range(L):
            Y[k] -= plan.matrix @ X[k]
    return _normalise(Y, plan.bits)


def limb_steps(graph: NetworkGraph, r: int, tmax: int, src: Sequence[int]) -> Iterator[tuple[int, np.ndarray, int]]:
    """``(t, X, bits)`` for ``t = 0..tmax``: ``X`` the limbs of ``A_r^t[:, src]``, shape ``(L, n, len(src))``
    (limb-major: each limb is one contiguous ``n x m`` array).

    The arrays yielded are not copied: do not modify them.
    """
    plan = product_plan(graph, r)
    n, m = graph.n, len(src)
    X = np.zeros((1, n, m), dtype=np.int64)
    X[0, list(src), np.arange(m)] = 1
    for t in range(tmax + 1):
        yield t, X, plan.bits
        if t == tmax:
            break
        X = _step(plan, X)


def work_per_source(graph: NetworkGraph, r: int, tmax: int) -> float:
    """Estimated element operations for ``t = 0..tmax`` per source column (products, carries, maxima).

    Per step and limb: ``nnz(A_r) + 4n`` for the sparse plan, ``nnz(B) + 5n``
    for the complement plan; the number of limbs at step ``t`` is bounded by
    ``degree^t`` (an entry of ``A_r^t`` is at most that).
    """
    plan = product_plan(graph, r)
    n = graph.n
    if plan.kind == "sparse":
        per_limb = plan.matrix.nnz + 4 * n
    else:
        per_limb = (0 if plan.matrix is None else plan.matrix.nnz) + 5 * n
    lg = math.log2(max(plan.degree, 1))
    return float(sum(per_limb * (1 + int(t * lg) // plan.bits) for t in range(1, tmax + 1)) + n)


def _count_work(graph: NetworkGraph, r: int, tmax: int, m: int) -> float:
    """Estimated cost of the exact counts of ``t = 0..tmax`` from ``m`` sources: the element operations of
    :func:`work_per_source` plus :data:`_LIMB_OVERHEAD` per limb and step (the Python-level work, which
    dominates on small graphs).  ``tmax`` must be at most :data:`MAX_WALK_LENGTH`."""
    plan = product_plan(graph, r)
    lg = math.log2(max(plan.degree, 1))
    limb_steps = sum(1 + int(t * lg) // plan.bits for t in range(1, tmax + 1))
    return work_per_source(graph, r, tmax) * m + _LIMB_OVERHEAD * limb_steps


def _count_work_lower(graph: NetworkGraph, r: int, tmax: int, m: int) -> float:
    """A lower bound of :func:`_count_work` from the edges alone (no distance matrix is built).

    For ``r >= 1``, ``G(r)`` contains ``G``, so its largest degree is at least
    ``G``'s; a limb holds at most 61 bits and costs at least ``4n`` per step.
    """
    if r < 1 or not graph.edges:
        return 0.0
    deg = int(np.bincount(np.asarray(graph.edges).ravel(), minlength=graph.n).max())
    lg = math.log2(max(deg, 1))
    limb_steps = sum(1 + int(t * lg) // 61 for t in range(1, tmax + 1))
    return float(4 * graph.n * limb_steps * m + _LIMB_OVERHEAD * limb_steps)


def check_walk_length(graph, r: int, t: int, *, name: str = "t", n_sources: int = 1) -> int:
    """Refuse a walk length the exact counts cannot afford; return ``t``.

    ``t`` must be an integer in ``[0, MAX_WALK_LENGTH]`` (10,000) and the
    estimated work of the counts from ``n_sources`` sources at most
    :data:`MAX_COUNT_WORK` (about half a minute; the counts of length ``t``
    have up to ``t log2(degree)`` bits, so long walks on dense ``G(r)`` cost
    more).  ``name`` is the culprit named in the error.

    >>> from netlqr_theory.graphs import line
    >>> check_walk_length(line(5), 1, 200000)
    Traceback (most recent call last):
    ...
    netlqr_theory.errors.InputError: t = 200000 exceeds the longest walk length supported, 10000
    """
    graph = as_graph(graph)
    check_int(r, "r", minimum=0)
    if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or int(t) < 0:
        raise InputError(f"{name} must be an integer >= 0, got {t!r}", culprit=name)
    t = int(t)
    if t > MAX_WALK_LENGTH:
        raise InputError(f"{name} = {t} exceeds the longest walk length supported, {MAX_WALK_LENGTH}",
                         culprit=name)
    m = max(1, int(n_sources))
    work = _count_work_lower(graph, int(r), t, m)     # cheap (no distance matrix): refuses at once
    if work <= MAX_COUNT_WORK:
        work = _count_work(graph, int(r), t, m)
    if work > MAX_COUNT_WORK:
        raise InputError(f"{name} = {t} on {graph.describe()} with r = {int(r)} needs about {work:.2g} element "
                         f"operations; at most {MAX_COUNT_WORK:.0e} (about half a minute) are allowed: "
                         f"lower {name}", culprit=name)
    return t


def spread_sources(graph: NetworkGraph, r: int, m: int) -> tuple[int, ...]:
    """``m`` source nodes (sorted) for a budgeted check: half with the most walks, half evenly spaced.

    "Most walks": the largest entries of ``A_r^30 1`` (30 normalised float
    power steps), where the largest counts sit; the rest are the nodes
    ``round(k (n - 1) / (m' - 1))`` so that the whole graph is sampled.
    Deterministic.
    """
    n = graph.n
    m = max(1, min(int(m), n))
    if m >= n:
        return tuple(range(n))
    plan = product_plan(graph, r)
    v = np.ones(n)
    M = None if plan.matrix is None else plan.matrix.astype(float)
    for _ in range(30):
        if plan.kind == "sparse":
            w = M @ v
        else:
            w = v.sum() - v - (0.0 if M is None else M @ v)
        nrm = float(np.max(np.abs(w)))
        if nrm == 0.0:
            break
        v = w / nrm
    top = [int(i) for i in np.argsort(-v, kind="stable")[: (m + 1) // 2]]
    chosen = set(top)
    rest = m - len(chosen)
    if rest > 0:
        for x in np.linspace(0, n - 1, rest + 2).round().astype(int):
            if len(chosen) >= m:
                break
            chosen.add(int(x))
        k = 0
        while len(chosen) < m:          # fill (linspace may have hit chosen nodes)
            chosen.add(k)
            k += 1
    return tuple(sorted(chosen))


def limbs_needed(graph: NetworkGraph, r: int, tmax: int) -> int:
    """An upper bound on the number of limbs of ``A_r^t``, ``t <= tmax`` (entries are at most ``degree^t``)."""
    plan = product_plan(graph, r)
    bits_needed = tmax * math.log2(max(plan.degree, 1)) + 2
    return int(math.ceil(bits_needed / plan.bits)) + 1


# ------------------------------------------------------------ exact matrices
@dataclass(frozen=True, eq=False)
class WalkCounts:
    """Exact counts ``|W^t_{i->j}(r)|`` for every target ``i`` and the chosen sources.

    ``count(i, j) = sum_k limbs[i, k, c] * 2**(base_bits * k)`` where ``c`` is
    the column of source ``j`` (``sources[c] == j``); all limbs lie in
    ``[0, 2**base_bits)``.  Because ``G(r)`` is undirected the counts are
    symmetric, ``|W_{i->j}| = |W_{j->i}|``, so column ``c`` is also the row of
    counts *from* ``sources[c]``.

    Attributes
    ----------
    t, r : int
        Walk length and range of the expanded graph.
    sources : tuple of int
        The source nodes (the columns).
    limbs : numpy.ndarray
        Read-only ``int64`` array of shape ``(n, L, len(sources))``.
    base_bits : int
        ``B``: limb ``k`` carries the weight ``2**(B*k)``.
    """

    t: int
    r: int
    sources: tuple[int, ...]
    limbs: np.ndarray
    base_bits: int

    @property
    def n(self) -> int:
        return int(self.limbs.shape[0])

    def fits_int64(self) -> bool:
        """True when the counts are held in a single limb (then every count is below ``2**62``).

        A False answer does not mean that a count reaches ``2**63``; :meth:`to_int64`
        decides that exactly.
        """
        return self.limbs.shape[1] == 1

    def column(self, c: int) -> list[int]:
        """Exact counts from ``sources[c]`` to every node, as Python ints."""
        return [self._entry(i, c) for i in range(self.n)]

    def _entry(self, i: int, c: int) -> int:
        value = 0
        for k in range(self.limbs.shape[1] - 1, -1, -1):
            value = (value << self.base_bits) | int(self.limbs[i, k, c])
        return value

    def __getitem__(self, ij: tuple[int, int]) -> int:
        """``W[i, j]``: the exact count from source ``j`` to ``i`` (= from ``i`` to ``j``)."""
        i, j = ij
        try:
            c = self.sources.index(int(j))
        except ValueError:
            if int(i) in self.sources:  # symmetry: counts from i to j
                return self._entry(int(j), self.sources.index(int(i)))
            raise InputError(f"node {j} is not among the computed sources", culprit="j") from None
        return self._entry(int(i), c)

    def to_object_array(self) -> np.ndarray:
        """The counts as an ``(n, len(sources))`` numpy array of Python ints."""
        if self.fits_int64():
            return self.limbs[:, 0, :].astype(object)
        out = np.zeros(self.limbs[:, 0, :].shape, dtype=object)
        for k in range(self.limbs.shape[1] - 1, -1, -1):
            out = out * (1 << self.base_bits) + self.limbs[:, k, :].astype(object)
        return out

    def to_int64(self) -> np.ndarray:
        """The counts as ``int64``; raises :class:`InputError` if one is ``>= 2**63``."""
        if self.fits_int64():
            return self.limbs[:, 0, :].copy()
        values = self.to_object_array()
        if values.max() >= 2**63:
            raise InputError(f"walk counts of length {self.t} reach 2**63; use to_object_array()",
                             culprit="t")
        return values.astype(np.int64)

    def to_fmpz_mat(self):
        """The counts as a ``flint.fmpz_mat`` of shape ``(n, len(sources))``."""
        import flint

        rows, cols = self.limbs.shape[0], self.limbs.shape[2]
        if self.fits_int64():
            return flint.fmpz_mat(rows, cols, self.limbs[:, 0, :].ravel().tolist())
        return flint.fmpz_mat(rows, cols, [int(v) for v in self.to_object_array().ravel()])


def _normalise(Y: np.ndarray, bits: int) -> np.ndarray:
    """Carry propagation (in place) so that every limb of ``Y`` (shape ``(L, n, m)``) lies in ``[0, 2**bits)``.

    Carries are floors (arithmetic shifts), so negative intermediate limbs are
    fine as long as every count is non-negative; a limb is appended while the
    top one carries.
    """
    mask = (1 << bits) - 1
    L = Y.shape[0]
    carry = np.empty(Y.shape[1:], dtype=np.int64)
    for k in range(L - 1):
        np.right_shift(Y[k], bits, out=carry)
        np.bitwise_and(Y[k], mask, out=Y[k])
        np.add(Y[k + 1], carry, out=Y[k + 1])
    while int(Y[L - 1].max()) > mask:       # the top limb carries (counts are >= 0, so carries are too)
        top = Y[L - 1] >> bits
        Y[L - 1] &= mask
        Y = np.concatenate([Y, top[None]], axis=0)
        L += 1
    return Y


def iter_walk_counts(graph, r: int, tmax: int, *, sources: Sequence[int] | None = None,
                     tmin: int = 0) -> Iterator[WalkCounts]:
    """Exact walk counts ``|W^t_{i->j}(r)|`` for ``t = tmin, ..., tmax`` (definition ``appen:def:walk number``).

    Yields one :class:`WalkCounts` per ``t``, the counts from each source in
    ``sources`` (default: every node, i.e. the whole matrix ``A_r^t``) to every
    node.  Costs one sparse product per step (by ``A_r`` or, for a dense
    ``G(r)``, by its complement) and never overflows (see the module docstring).

    Parameters
    ----------
    graph : NetworkGraph, networkx graph or spec string
        The underlying graph ``G``.
    r : int
        Range of the expanded graph ``G(r)`` (``r >= 0``; ``G(0)`` has no edges).
    tmax : int
        Largest walk length.
    sources : sequence of int, optional
        Source nodes (default: all nodes).
    tmin : int
        First walk length yielded (earlier ones are computed but not yielded).

    Raises
    ------
    InputError
        For a negative ``r``/``t``, ``tmin > tmax`` or an unknown source node.

    Examples
    --------
    >>> from netlqr_theory.graphs import line
    >>> [w[0, 0] for w in iter_walk_counts(line(3), 1, 4)]     # 1, 0, 1, 0, 2
    [1, 0, 1, 0, 2]
    """
    graph = as_graph(graph)
    r = check_int(r, "r", minimum=0)
    tmax = check_int(tmax, "t", minimum=0)
    tmin = check_int(tmin, "tmin", minimum=0)
    if tmin > tmax:
        raise InputError(f"tmin = {tmin} exceeds tmax = {tmax}", culprit="tmin")
    if sources is None:
        src = tuple(range(graph.n))
    else:
        src = tuple(_check_node(graph, s, "source") for s in sources)
    for t, X, bits in limb_steps(graph, r, tmax, src):
        if t >= tmin:
            limbs = np.moveaxis(X, 0, 1)          # (n, L, m) view of the limb-major array
            limbs.setflags(write=False)
            yield WalkCounts(t=t, r=r, sources=src, limbs=limbs, base_bits=bits)


def _last(graph, r: int, t: int, sources) -> WalkCounts:
    graph = as_graph(graph)
    check_int(r, "r", minimum=0)
    t = check_walk_length(graph, r, t, n_sources=graph.n if sources is None else len(sources))
    *_, w = iter_walk_counts(graph, r, t, sources=sources, tmin=t)
    return w


def walk_count(graph, r: int, t: int, i: int, j: int) -> int:
    """Exact ``|W^t_{i->j}(r)|``, the number of walks of length ``t`` from ``i`` to ``j`` in ``G(r)``.

    Definition ``appen:def:walk number``: ``|W^t_{i->j}(r)| = [A_r^t]_{ij}``.

    Parameters
    ----------
    graph : NetworkGraph, networkx graph or spec string
    r : int
        Range of the expanded graph (``i ~ j`` iff ``1 <= dist(i, j) <= r``).
    t : int
        Walk length (``t = 0`` counts the empty walk: 1 if ``i == j``).
    i, j : int
        Source and target nodes.

    Returns
    -------
    int
        The exact count (a Python int, not bounded by ``2**63``).

    Raises
    ------
    InputError
        For negative ``r`` or ``t``, nodes that do not exist, or a walk length refused by
        :func:`check_walk_length` (``t <= 10,000`` and a work budget of about half a minute).

    Examples
    --------
    On a path, the walks of length ``t`` from 0 to ``t`` are the single
    geodesic; from 0 to 2 in four steps there are three (the end 0 reflects):

    >>> from netlqr_theory.graphs import line
    >>> walk_count(line(10), 1, 4, 0, 4), walk_count(line(10), 1, 4, 0, 2)
    (1, 3)

    In ``G(2)`` the common neighbours of 0 and 2 are just node 1, while 0 and 1
    share node 2:

    >>> walk_count(line(10), 2, 2, 0, 2), walk_count(line(10), 2, 2, 0, 1)
    (1, 1)
    """
    graph = as_graph(graph)
    i = _check_node(graph, i, "source i")
    j = _check_node(graph, j, "target j")
    return _last(graph, r, t, (i,))[j, i]


def walk_counts_from(graph, r: int, t: int, i: int) -> list[int]:
    """Exact ``|W^t_{i->j}(r)|`` for every target ``j = 0..n-1`` (definition ``appen:def:walk number``).

    Parameters
    ----------
    graph : NetworkGraph, networkx graph or spec string
    r, t : int
        Range of ``G(r)`` and walk length.
    i : int
        Source node.

    Returns
    -------
    list of int
        ``out[j] = |W^t_{i->j}(r)|``, exact Python ints.

    Examples
    --------
    The counts from one node sum to the number of walks of length ``t`` from it:

    >>> from netlqr_theory.graphs import cycle
    >>> out = walk_counts_from(cycle(7), 1, 30, 0)
    >>> sum(out) == 2**30 and out[1] == out[6]
    True
    """
    graph = as_graph(graph)
    i = _check_node(graph, i, "source i")
    return _last(graph, r, t, (i,)).column(0)


def walk_count_matrix(graph, r: int, t: int):
    """All-pairs exact counts ``[A_r^t]_{ij} = |W^t_{i->j}(r)|`` as a ``flint.fmpz_mat``.

    Definition ``appen:def:walk number``.  Entries are read as Python ints with
    ``int(M[i, j])``.  For every ``t = 0..tmax`` at once (one sparse product
    per step), use :func:`iter_walk_counts`.

    Parameters
    ----------
    graph : NetworkGraph, networkx graph or spec string
    r, t : int
        Range of ``G(r)`` and walk length.

    Returns
    -------
    flint.fmpz_mat
        The ``n x n`` exact, symmetric count matrix.

    Examples
    --------
    >>> import flint
    >>> from netlqr_theory.graphs import grid
    >>> g = grid(3, 3)
    >>> A = flint.fmpz_mat(g.adjacency.tolist())
    >>> walk_count_matrix(g, 1, 7) == A ** 7
    True
    """
    return _last(graph, r, t, None).to_fmpz_mat()


__all__ = ["walk_count", "walk_counts_from", "walk_count_matrix", "iter_walk_counts", "WalkCounts",
           "check_walk_length", "MAX_WALK_LENGTH", "MAX_COUNT_WORK", "ProductPlan", "product_plan", "sparse_expanded",
           "limb_steps", "limbs_needed", "work_per_source", "spread_sources"]
