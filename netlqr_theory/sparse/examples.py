"""Large example systems with sparse operators: the paper's families at any size, and random geometric networks.

:func:`sparse_paper_system` builds the Simulation section's systems (``netlqr_theory.examples``:
``A = 0.9^m * adjacency`` with the smallest ``m`` giving ``rho(A) < 1``, ``B = Q = R = I``,
``Psi = 0.5 I``, ``K0 = 0``) with sparse matrices, so a 316 x 316 grid (99,856 agents) fits in a
few megabytes; the graph is not limited to the 10,000 nodes of the dense families.

:func:`random_geometric_system` places ``n`` agents uniformly in the unit square, joins those
closer than ``radius``, and draws a nonsymmetric ``A in M^1`` with absolute row sums at most
``row_sum`` (so ``rho(A) <= ||A||_inf <= row_sum < 1``), ``B = I``, ``Q = I + L/4`` (``L`` the graph
Laplacian, positive semidefinite, in ``M^1``), ``R = I``, ``Psi = 0.5 I``.

>>> sys = sparse_paper_system("grid", n=30)
>>> sys.n, sys.is_sparse, sys.A.nnz
(900, True, 3480)
>>> from netlqr_theory.examples import paper_system
>>> bool(abs(sys.A - paper_system("grid", n=30).A).max() == 0)
True
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from ..graphs import NetworkGraph
from ..system import NetworkedSystem, as_sigma0
from ..system_sparse import adjacency_csr
from ..validate import check_int


def _family_graph(kind: str, n: int) -> NetworkGraph:
    if kind == "line":
        return NetworkGraph(n, tuple((i, i + 1) for i in range(n - 1)), family="line", params={"n": n})
    if kind == "cycle":
        if n < 3:
            raise InputError(f"a cycle needs at least 3 nodes, got {n}", culprit="n")
        return NetworkGraph(n, tuple((i, (i + 1) % n) for i in range(n)), family="cycle", params={"n": n})
    if kind == "grid":
        idx = np.arange(n * n).reshape(n, n)
        e = np.concatenate([np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1),
                            np.stack([idx[:-1, :].ravel(), idx[1:, :].ravel()], 1)])
        return NetworkGraph(n * n, tuple(map(tuple, e.tolist())), family="grid", params={"rows": n, "cols": n})
    if kind == "tree":
        if n > 20:
            raise InputError(f"tree depth {n} gives more than 2^21 agents", culprit="n")
        m = 2 ** (n + 1) - 1
        return NetworkGraph(m, tuple((v, 2 * v + c) for v in range(m) for c in (1, 2) if 2 * v + c < m),
                            family="tree", params={"f": 2, "depth": n})
    raise InputError(f"unknown example {kind!r}: choose one of line, cycle, tree, grid", culprit="example")


def perron_root(adj: sp.csr_array) -> float:
    """The largest eigenvalue of a nonnegative symmetric sparse matrix (floating point)."""
    if adj.nnz == 0:
        return 0.0
    if adj.shape[0] <= 400:
        return float(np.abs(np.linalg.eigvalsh(adj.toarray())).max())
    from scipy.sparse.linalg import eigsh

    return float(eigsh(adj, k=1, which="LA", tol=1e-14, return_eigenvectors=False)[0])


def sparse_paper_system(kind: str, *, n: int | None = None, sigma0: float = 0.0) -> NetworkedSystem:
    """The paper's system ``kind`` (``line``, ``cycle``, ``tree``, ``grid``) with sparse operators.

    ``n``: nodes of the line and cycle, depth of the tree, side of the grid (default: the paper's sizes).
    """
    defaults = {"line": 99, "cycle": 99, "tree": 6, "grid": 11}
    if kind not in defaults:
        raise InputError(f"unknown example {kind!r}: choose one of line, cycle, tree, grid", culprit="example")
    n = defaults[kind] if n is None else check_int(n, "n")
    if n < 1:
        raise InputError(f"n must be at least 1, got {n}", culprit="n")
    g = _family_graph(kind, n)
    adj = adjacency_csr(g)
    # the adjacency spectra of the path, cycle and grid in closed form (ARPACK is slow on big grids)
    lam = {"line": 2 * math.cos(math.pi / (n + 1)) if n > 1 else 0.0, "cycle": 2.0,
           "grid": 4 * math.cos(math.pi / (n + 1)) if n > 1 else 0.0}.get(kind)
    if lam is None:
        lam = perron_root(adj)
    m = 0
    while lam * 0.9 ** m >= 1.0:
        m += 1
    sigma0 = as_sigma0(sigma0)
    if sigma0 > 0.5 ** 0.5:
        raise InputError(f"sigma0 = {sigma0} contradicts Psi = 0.5 I (needs sigma0^2 <= 0.5)", culprit="sigma0")
    I = sp.eye_array(g.n, format="csr")
    return NetworkedSystem(g, sp.csr_array(0.9 ** m * adj), I, I, I, Psi=0.5 * I, sigma0=sigma0,
                           name=f"paper-{kind}-sparse", meta={"example": kind, "scale_exponent": m})


def random_geometric_system(n: int, *, radius: float | None = None, row_sum: float = 0.85, seed: int = 0
                            ) -> NetworkedSystem:
    """A random geometric network of ``n`` agents (module docstring); ``radius`` defaults to
    ``sqrt(8 / (pi n))`` (about eight neighbours each)."""
    from scipy.spatial import cKDTree

    n = check_int(n, "n")
    if n < 2:
        raise InputError(f"n must be at least 2, got {n}", culprit="n")
    if not 0 < row_sum < 1:
        raise InputError(f"row_sum must lie in (0, 1), got {row_sum}", culprit="row_sum")
    rng = np.random.default_rng(seed)
    pts = rng.random((n, 2))
    radius = math.sqrt(8.0 / (math.pi * n)) if radius is None else float(radius)
    pairs = cKDTree(pts).query_pairs(radius, output_type="ndarray")
    g = NetworkGraph(n, tuple(map(tuple, pairs.tolist())), family=None, params={"radius": radius, "seed": seed})
    adj = adjacency_csr(g)
    W = sp.csr_array(adj + sp.eye_array(n, format="csr"))
    W.data = rng.uniform(-1.0, 1.0, W.nnz)
    rs = np.asarray(abs(W).sum(axis=1)).ravel()
    A = sp.csr_array(sp.diags_array(row_sum / rs) @ W)
    deg = np.asarray(adj.sum(axis=1)).ravel()
    L = sp.csr_array(sp.diags_array(deg) - adj)
    I = sp.eye_array(n, format="csr")
    return NetworkedSystem(g, A, I, sp.csr_array(I + 0.25 * L), I, Psi=0.5 * I, name=f"random-geometric-{n}",
                           meta={"seed": seed, "radius": radius, "row_sum": row_sum})


__all__ = ["sparse_paper_system", "random_geometric_system", "perron_root"]
