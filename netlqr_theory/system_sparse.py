"""A :class:`~netlqr_theory.system.NetworkedSystem` holding sparse operators, validated block by block.

When any of ``A, B, Q, R, Psi, Phi, K0`` is a ``scipy.sparse`` matrix, the system stores all of them
as CSR arrays and validates them without forming anything of size ``d_x^2``:

* entries real and finite, at most :data:`~netlqr_theory.system.MAX_MAGNITUDE`; shapes as for dense data;
* ``Q``, ``R``, ``Psi`` (``Phi``) symmetric within ``1e-10 ||X||_F`` (the exact symmetric part is kept);
* the graph structure from the stored entries (``A in M^1``, ``B, R in M^0``, ``Q in M^2``), with
  the hop patterns of the graph as sparse ``(I + Adj)^k`` (:func:`hop_pattern`);
* ``R``, ``Psi`` positive definite and ``Q`` positive semidefinite in floating point: the diagonal of
  a diagonal matrix, the blocks of a block-diagonal one (``eigvalsh``), otherwise the pivots of a
  sparse ``LDL^T``-type factorization (SuperLU with diagonal pivoting, symmetric mode): a symmetric
  matrix is positive definite iff all pivots of such a factorization are positive (Sylvester);
* stabilizability is proven when every agent's ``B_ii`` has full row rank (then ``K = B^+ A``
  gives ``A - B K = 0``); otherwise it is *not checked* (no Schur form of a large ``A``) and
  ``system.meta["sparse_checks"]`` says so: any certified stabilizing controller (the sparse
  engine's ``rho(A - BK) < 1``) proves it.  Detectability of a singular ``Q`` is likewise not
  checked (recorded).

The default split of the local costs is the dense one (``docs/notation.md``), stored lazily: block
``(j, k)`` of ``Q`` goes to every ``i in N_j ∩ N_k``, scaled by ``n / |N_j ∩ N_k|``, and ``Q_i`` is
built from the sparse ``Q`` when first read.  ``local_costs_psd`` is ``None`` (not checked) on a
sparse system.

Examples
--------
>>> import scipy.sparse as sp
>>> from netlqr_theory.graphs import line
>>> from netlqr_theory.system import NetworkedSystem
>>> g = line(4)
>>> I = sp.eye_array(4, format="csr")
>>> sys = NetworkedSystem(g, 0.3 * sp.csr_array(g.adjacency), I, I, I, Psi=0.5 * I)
>>> dense = NetworkedSystem(g, 0.3 * g.adjacency, I.toarray(), I.toarray(), I.toarray(), Psi=0.5 * I.toarray())
>>> sys.is_sparse, sys.A.nnz, bool(np.allclose(sys.local_Q.compact(1), dense.local_Q.compact(1)))
(True, 6, True)
"""
from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from .blocks import BlockPartition
from .errors import AssumptionError, InputError
from .graphs import NetworkGraph

SPARSE_FIELDS = ("A", "B", "Q", "R", "Psi", "Phi", "K0")

_PATTERNS: dict[int, dict] = {}


def _cache_for(graph: NetworkGraph) -> dict:
    key = id(graph)
    entry = _PATTERNS.get(key)
    if entry is None:
        entry = _PATTERNS[key] = {}
        weakref.finalize(graph, _PATTERNS.pop, key, None)
    return entry


def adjacency_csr(graph: NetworkGraph) -> sp.csr_array:
    """The 0/1 adjacency matrix as a sparse array (never the dense ``graph.adjacency``)."""
    cache = _cache_for(graph)
    if "adj" not in cache:
        e = np.asarray(graph.edges, dtype=np.int64).reshape(-1, 2)
        i = np.concatenate([e[:, 0], e[:, 1]])
        j = np.concatenate([e[:, 1], e[:, 0]])
        cache["adj"] = sp.csr_array((np.ones(i.size), (i, j)), shape=(graph.n, graph.n))
    return cache["adj"]


def hop_pattern(graph: NetworkGraph, r: float) -> sp.csr_array:
    """``n x n`` sparse pattern of the agent pairs with ``dist(i, j) <= r`` (finite ``r``).

    ``(I + Adj)^r`` has the ``r``-hop balls as its pattern; for ``r = 2`` its values are the numbers
    of common closed neighbours ``|N_i ∩ N_j|`` (kept: the default local-cost split divides by them).

    >>> from netlqr_theory.graphs import line
    >>> hop_pattern(line(5), 2).toarray()[0].tolist()
    [2.0, 2.0, 1.0, 0.0, 0.0]
    """
    r = int(r)
    cache = _cache_for(graph)
    if r in cache:
        return cache[r]
    if r <= 0:
        out = sp.eye_array(graph.n, format="csr")
    elif r == 1:
        out = sp.csr_array(adjacency_csr(graph) + sp.eye_array(graph.n, format="csr"))
    else:
        out = sp.csr_array(hop_pattern(graph, r - 1) @ hop_pattern(graph, 1))
        if r > 2:
            out.data[:] = 1.0
    out.sort_indices()
    cache[r] = out
    return out


def owners(sizes: tuple[int, ...]) -> np.ndarray:
    """The agent owning each coordinate."""
    return np.repeat(np.arange(len(sizes)), sizes)


def _expander(sizes: tuple[int, ...]) -> sp.csr_array:
    o = owners(sizes)
    return sp.csr_array((np.ones(o.size), (np.arange(o.size), o)), shape=(o.size, len(sizes)))


def lift_pattern(pattern: sp.csr_array, rows: tuple[int, ...], cols: tuple[int, ...]) -> sp.csr_array:
    """The coordinate-level 0/1 pattern of an agent-level pattern (block sizes ``rows`` x ``cols``)."""
    if all(s == 1 for s in rows) and all(s == 1 for s in cols):
        P = pattern.copy()
    else:
        P = sp.csr_array(_expander(rows) @ pattern @ _expander(cols).T)
    P.data[:] = 1.0
    P.sort_indices()
    return P


def _row_of_entries(X: sp.csr_array) -> np.ndarray:
    return np.repeat(np.arange(X.shape[0]), np.diff(X.indptr))


@dataclass(frozen=True)
class DenseRules:
    """The dense validators and limits of :mod:`netlqr_theory.system` that the sparse path shares
    (passed in by ``NetworkedSystem``, so that this module does not import it back)."""

    as_matrix: Callable[..., np.ndarray]
    as_sigma0: Callable[[Any], float]
    max_magnitude: float
    symmetry_rtol: float


_RULES: list[DenseRules] = []


def as_sparse_matrix(value: Any, name: str, shape: tuple[int, int] | None = None) -> sp.csr_array:
    """A canonical float CSR array, or :class:`InputError` naming ``name`` (dense input is converted)."""
    rules = _RULES[0]
    MAX_MAGNITUDE = rules.max_magnitude
    if not sp.issparse(value):
        value = rules.as_matrix(value, name, shape)
    if value.dtype.kind not in "iuf":
        kind = {"c": "complex", "b": "boolean"}.get(value.dtype.kind, str(value.dtype))
        raise InputError(f"{name} must be a real matrix, got a sparse {kind} matrix", culprit=name)
    if value.ndim != 2:
        raise InputError(f"{name} must be a 2-D matrix", culprit=name)
    X = sp.csr_array(value, dtype=float)
    X.sum_duplicates()
    if X.nnz:
        bad = ~np.isfinite(X.data)
        if bad.any():
            k = int(np.argmax(bad))
            raise InputError(f"{name} has a non-finite entry {X.data[k]} at ({_row_of_entries(X)[k]}, "
                             f"{X.indices[k]})", culprit=name)
        k = int(np.argmax(np.abs(X.data)))
        if abs(X.data[k]) > MAX_MAGNITUDE:
            raise InputError(f"{name} has an entry of magnitude {abs(X.data[k]):.3g} at ({_row_of_entries(X)[k]}, "
                             f"{X.indices[k]}); entries must be at most {MAX_MAGNITUDE:.0e} in absolute value; rescale "
                             f"the units", culprit=name)
    X.eliminate_zeros()
    X.sort_indices()
    if shape is not None and X.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {X.shape}", culprit=name)
    return X


def sparse_symmetric(X: sp.csr_array, name: str, part: BlockPartition, kind: str = "x") -> sp.csr_array:
    """Symmetric within ``1e-10 ||X||_F``; returns the exact symmetric part."""
    SYMMETRY_RTOL = _RULES[0].symmetry_rtol

    if X.shape[0] != X.shape[1]:
        raise InputError(f"{name} must be square, got shape {X.shape}", culprit=name)
    D = sp.csr_array(X - X.T)
    scale = max(float(np.linalg.norm(X.data)), np.finfo(float).tiny)
    if D.nnz and np.abs(D.data).max() > SYMMETRY_RTOL * scale:
        k = int(np.argmax(np.abs(D.data)))
        i, j = int(_row_of_entries(D)[k]), int(D.indices[k])
        own = owners(part.x if kind == "x" else part.u)
        raise InputError(f"{name} must be symmetric: max |{name} - {name}^T| = {abs(D.data[k]):.3g} at entry "
                         f"({i}, {j}), block ({own[i]}, {own[j]})", culprit=name)
    S = sp.csr_array(X + X.T)
    S.data *= 0.5
    S.sort_indices()
    return S


def check_sparse_structure(X: sp.csr_array, name: str, graph: NetworkGraph, kappa: int,
                           rows: tuple[int, ...], cols: tuple[int, ...]) -> None:
    """Raise unless every stored entry of ``X`` lies in a block ``(i, j)`` with ``dist(i, j) <= kappa``."""
    if not X.nnz:
        return
    ri = owners(rows)[_row_of_entries(X)]
    ci = owners(cols)[X.indices]
    if kappa == 0:
        bad = ri != ci
    else:
        pat = hop_pattern(graph, kappa)
        n = graph.n
        keys = ri.astype(np.int64) * n + ci
        pkeys = _row_of_entries(pat).astype(np.int64) * n + pat.indices
        pos = np.minimum(np.searchsorted(pkeys, keys), pkeys.size - 1)
        bad = pkeys[pos] != keys
    if bad.any():
        k = int(np.argmax(bad))
        i, j = int(ri[k]), int(ci[k])
        raise InputError(f"{name} is inconsistent with the graph: block ({i}, {j}) is nonzero but dist({i}, {j}) "
                         f"> {kappa}; the model needs {name} in M^{kappa}", culprit=name, block=(i, j))


def _block_diagonal(X: sp.csr_array, sizes: tuple[int, ...]) -> bool:
    o = owners(sizes)
    return bool(np.all(o[_row_of_entries(X)] == o[X.indices]))


def smallest_pivot_sign(X: sp.csr_array, sizes: tuple[int, ...], shift: float) -> tuple[bool, float]:
    """Is ``X + shift I`` positive definite (floating point)?  Returns ``(answer, witness)``, the witness a
    smallest eigenvalue (diagonal, block diagonal) or the smallest pivot of the factorization."""
    d = X.diagonal()
    m = X.shape[0]
    if m == 0:
        return True, math.inf
    if np.count_nonzero(X.data) == np.count_nonzero(d):               # diagonal
        lam = float(d.min()) + shift
        return lam > 0, lam
    if _block_diagonal(X, sizes):
        off = np.concatenate([[0], np.cumsum(sizes)])
        lam = math.inf
        by_size: dict[int, list[int]] = {}
        for i, s in enumerate(sizes):
            by_size.setdefault(int(s), []).append(i)
        for s, agents in by_size.items():
            idx = (off[np.array(agents)][:, None] + np.arange(s)[None, :])
            blocks = np.stack([X[ix][:, ix].toarray() for ix in idx])
            lam = min(lam, float(np.linalg.eigvalsh(blocks)[:, 0].min()) + shift)
        return lam > 0, lam
    from scipy.sparse.linalg import splu

    S = sp.csc_matrix(X + shift * sp.eye_array(m))
    try:
        lu = splu(S, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError:                 # exactly singular
        return False, 0.0
    if not np.array_equal(lu.perm_r, lu.perm_c):
        # an off-diagonal pivot was taken: fall back to the smallest eigenvalue (ARPACK, shift-invert free)
        from scipy.sparse.linalg import eigsh

        lam = float(eigsh(S, k=1, which="SA", return_eigenvectors=False, tol=1e-10)[0])
        return lam > 0, lam
    piv = lu.U.diagonal()
    return bool(np.all(piv > 0)), float(piv.min())


def check_sparse_definite(X: sp.csr_array, name: str, sizes: tuple[int, ...], *, semi: bool = False) -> None:
    """:class:`AssumptionError` unless ``X`` is positive (semi)definite, tolerance ``m eps ||X||_1``."""
    m = X.shape[0]
    scale = float(np.bincount(X.indices, weights=np.abs(X.data), minlength=m).max(initial=0.0)) if X.nnz else 0.0
    tol = m * np.finfo(float).eps * max(scale, np.finfo(float).tiny)
    ok, lam = smallest_pivot_sign(X, sizes, tol if semi else -tol)
    if not ok:
        what = "semidefinite" if semi else "definite"
        raise AssumptionError(f"{name} must be positive {what}: smallest eigenvalue (or pivot) {lam:.3g}",
                              culprit=name, eigenvalue=lam)


def blocks_full_row_rank_sparse(B: sp.csr_array, part: BlockPartition, rtol: float = 1e-9) -> bool:
    """Every agent's ``B_ii`` has full row rank (singular values above ``rtol`` times the largest)."""
    xo, uo = part.x_offsets, part.u_offsets
    if all(a == 1 for a in part.x) and all(b == 1 for b in part.u):
        d = np.abs(B.diagonal())
        return bool(np.all(d > rtol * max(float(d.max(initial=0.0)), np.finfo(float).tiny)))
    for i in range(part.n):
        blk = B[xo[i]:xo[i + 1]][:, uo[i]:uo[i + 1]].toarray()
        s = np.linalg.svd(blk, compute_uv=False) if blk.size else np.zeros(0)
        if blk.shape[0] > blk.shape[1] or s.size < blk.shape[0] or s.min(initial=math.inf) <= rtol * max(
                s.max(initial=0.0), np.finfo(float).tiny):
            return False
    return True


class SparseLocalCosts:
    """The default split of ``Q`` (or ``R``) into ``Q_i``, stored as one weighted sparse matrix, built lazily.

    Has the interface of :class:`~netlqr_theory.system.LocalCostMatrices` (``support``, ``compact``,
    ``len``, indexing builds the full matrix: avoid on large systems).
    """

    def __init__(self, weighted: sp.csr_array, supports: list[np.ndarray] | None, graph: NetworkGraph,
                 sizes: tuple[int, ...], n_scale: int, whole: sp.csr_array) -> None:
        self._W = weighted
        self._whole = whole
        self._graph = graph
        self._sizes = sizes
        self._off = np.concatenate([[0], np.cumsum(sizes)])
        self._n = n_scale
        self._supports = supports
        self._cache: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self._sizes)

    def support(self, i: int) -> np.ndarray:
        if self._supports is not None:
            return self._supports[i]
        pat = hop_pattern(self._graph, 1)
        agents = pat.indices[pat.indptr[i]:pat.indptr[i + 1]]
        return np.concatenate([np.arange(self._off[a], self._off[a + 1]) for a in agents])

    def compact(self, i: int) -> np.ndarray:
        hit = self._cache.get(i)
        if hit is None:
            idx = self.support(i)
            hit = self._n * self._W[idx][:, idx].toarray()
            hit.setflags(write=False)
            if len(self._cache) < 4096:
                self._cache[i] = hit
        return hit

    def __getitem__(self, i):
        i = int(i)
        if not 0 <= i < len(self):
            raise IndexError(f"agent {i} does not exist (agents are 0..{len(self) - 1})")
        m = int(self._off[-1])
        X = np.zeros((m, m))
        idx = self.support(i)
        X[np.ix_(idx, idx)] = self.compact(i)
        return X

    def total(self) -> sp.csr_array:
        """``sum_i X_i = n X`` as a sparse array."""
        return sp.csr_array(self._n * self._whole)

    def __repr__(self) -> str:
        return f"SparseLocalCosts(n={len(self)})"


def sparse_default_local_costs(graph: NetworkGraph, part: BlockPartition, Q: sp.csr_array, R: sp.csr_array):
    """The default split (module docstring) of sparse ``Q`` and ``R``, lazily."""
    n = graph.n
    common = hop_pattern(graph, 2)                       # |N_j ∩ N_k|
    xo = owners(part.x)
    rows = xo[_row_of_entries(Q)]
    cols = xo[Q.indices]
    keys = rows.astype(np.int64) * n + cols
    ckeys = _row_of_entries(common).astype(np.int64) * n + common.indices
    pos = np.searchsorted(ckeys, keys)
    W = sp.csr_array((Q.data / common.data[pos], Q.indices.copy(), Q.indptr.copy()), shape=Q.shape)
    Qs = SparseLocalCosts(W, None, graph, part.x, n, Q)
    uo = part.u_offsets
    Rs = SparseLocalCosts(R, [np.arange(uo[i], uo[i + 1]) for i in range(n)], graph, part.u, n, R)
    return Qs, Rs


def register_rules(rules: DenseRules) -> None:
    """Called once by :mod:`netlqr_theory.system` at import."""
    _RULES[:] = [rules]


def init_sparse(system: Any, graph: NetworkGraph, part: BlockPartition) -> None:
    """Validate and store the sparse operators of ``system`` (called by ``NetworkedSystem.__post_init__``)."""
    as_sigma0 = _RULES[0].as_sigma0
    s = object.__setattr__
    dx, du = part.d_x, part.d_u
    if system.local_costs is not None:
        raise InputError("explicit local_costs are not supported with sparse operators (the default split is used)",
                         culprit="local_costs")
    A = as_sparse_matrix(system.A, "A")
    if A.shape[0] != A.shape[1]:
        raise InputError(f"A must be square, got shape {A.shape}", culprit="A")
    if A.shape != (dx, dx):
        raise InputError(f"A is {A.shape[0]}x{A.shape[1]} but the state_dims add up to d_x = {dx}", culprit="A")
    B = as_sparse_matrix(system.B, "B")
    if B.shape != (dx, du):
        raise InputError(f"B must have shape (d_x, d_u) = ({dx}, {du}), got {B.shape}", culprit="B")
    Q = as_sparse_matrix(system.Q, "Q")
    if Q.shape != (dx, dx):
        raise InputError(f"Q must have shape (d_x, d_x) = ({dx}, {dx}), got {Q.shape}", culprit="Q")
    R = as_sparse_matrix(system.R, "R")
    if R.shape != (du, du):
        raise InputError(f"R must have shape (d_u, d_u) = ({du}, {du}), got {R.shape}", culprit="R")
    Q = sparse_symmetric(Q, "Q", part)
    R = sparse_symmetric(R, "R", part, "u")
    sigma0 = as_sigma0(system.sigma0)
    if system.Psi is not None and system.Phi is not None:
        raise InputError("give either Psi or Phi (then Psi = Phi + sigma0^2 B B^T), not both", culprit="Psi")
    Phi = None
    if system.Phi is not None:
        Phi = sparse_symmetric(as_sparse_matrix(system.Phi, "Phi", (dx, dx)), "Phi", part)
        check_sparse_definite(Phi, "Phi", part.x, semi=True)
        Psi = sparse_symmetric(sp.csr_array(Phi + sigma0 ** 2 * (B @ B.T)), "Psi", part)
        as_sparse_matrix(Psi, "Psi")            # magnitude of the derived Psi
    elif system.Psi is not None:
        Psi = as_sparse_matrix(system.Psi, "Psi")
        if Psi.shape != (dx, dx):
            raise InputError(f"Psi must have shape (d_x, d_x) = ({dx}, {dx}), got {Psi.shape}", culprit="Psi")
        Psi = sparse_symmetric(Psi, "Psi", part)
    else:
        raise InputError("the noise covariance is missing: give Psi or Phi", culprit="Psi")
    check_sparse_structure(A, "A", graph, 1, part.x, part.x)
    check_sparse_structure(B, "B", graph, 0, part.x, part.u)
    check_sparse_structure(Q, "Q", graph, 2, part.x, part.x)
    check_sparse_structure(R, "R", graph, 0, part.u, part.u)
    check_sparse_definite(Q, "Q", part.x, semi=True)
    try:
        check_sparse_definite(Q, "Q", part.x)
        q_pd = True
    except AssumptionError:
        q_pd = False
    check_sparse_definite(R, "R", part.u)
    check_sparse_definite(Psi, "Psi", part.x)
    K0 = sp.csr_array((du, dx)) if system.K0 is None else as_sparse_matrix(system.K0, "K0", (du, dx))
    checks = {}
    if blocks_full_row_rank_sparse(B, part):
        checks["stabilizability"] = "proven: every B_ii has full row rank (K = B^+ A gives A - B K = 0)"
    else:
        checks["stabilizability"] = ("not checked (sparse system: no Schur form of A); any certified stabilizing "
                                     "controller proves it")
    if not q_pd:
        checks["detectability"] = "not checked (sparse system, singular Q)"
    for k, v in (("A", A), ("B", B), ("Q", Q), ("R", R), ("Psi", Psi), ("Phi", Phi), ("K0", K0)):
        s(system, k, v)
    s(system, "sigma0", sigma0)
    s(system, "Q_positive_definite", q_pd)
    Qs, Rs = sparse_default_local_costs(graph, part, Q, R)
    s(system, "local_costs_source", "default split")
    s(system, "local_Q", Qs)
    s(system, "local_R", Rs)
    s(system, "local_costs", (Qs, Rs))
    s(system, "local_costs_psd", None)
    s(system, "meta", {**dict(system.meta), "sparse_checks": checks})


#: Largest ``d_x`` a system given by sparse operators is turned dense for (``dense_copy``).
DENSE_MAX_DIM = 4000


def dense_copy(system: Any, *, culprit: str = "engine") -> Any:
    """The same system with dense matrices (for code that needs them), at most :data:`DENSE_MAX_DIM` coordinates.

    Raises :class:`InputError` naming ``culprit`` for a larger system.
    """
    if isinstance(system.A, np.ndarray):
        return system
    if system.d_x > DENSE_MAX_DIM:
        raise InputError(f"this needs the dense d_x x d_x matrices, but d_x = {system.d_x} > {DENSE_MAX_DIM} for a "
                         f"system given by sparse operators; use the sparse engine (netlqr_theory.sparse)",
                         culprit=culprit)
    kw = {k: getattr(system, k).toarray() for k in ("A", "B", "Q", "R", "K0")}
    noise = {"Phi": system.Phi.toarray()} if system.Phi is not None else {"Psi": system.Psi.toarray()}
    meta = {k: v for k, v in system.meta.items() if k != "sparse_checks"}
    return type(system)(system.graph, kw["A"], kw["B"], kw["Q"], kw["R"], **noise, sigma0=system.sigma0,
                        state_dims=system.state_dims, input_dims=system.input_dims, K0=kw["K0"], name=system.name,
                        meta=meta)


def has_sparse_operator(system: Any) -> bool:
    """Whether any operator field of the (not yet validated) system is a ``scipy.sparse`` matrix."""
    return any(sp.issparse(getattr(system, k)) for k in SPARSE_FIELDS)


__all__ = ["adjacency_csr", "hop_pattern", "lift_pattern", "owners", "as_sparse_matrix", "sparse_symmetric",
           "check_sparse_structure", "check_sparse_definite", "SparseLocalCosts", "sparse_default_local_costs",
           "init_sparse", "has_sparse_operator", "dense_copy", "DENSE_MAX_DIM"]
