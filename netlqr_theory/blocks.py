"""Block structure: agents' dimensions, block views, the subspace M^kappa.

Agent ``i`` owns ``d_x^i`` state and ``d_u^i`` input coordinates; the global
vectors stack them in agent order.  For a matrix ``X`` whose rows are
partitioned by ``rows`` and columns by ``cols`` (each a tuple of block sizes),
``[X]_ij`` is the sub-matrix of agent ``i``'s rows and agent ``j``'s columns.

``M^kappa`` (``def:Mr``) is implemented in the **"if" reading**:

    M^kappa = { M : [M]_ij = 0 whenever dist(i, j) > kappa },

which is a linear subspace, so the projection ``P_{M^kappa}`` (orthogonal in
the Frobenius inner product) zeroes the blocks with ``dist(i, j) > kappa``.
The literal "iff" reading of the paper (blocks inside the range must be
non-zero) is not a subspace; it is checked as a finding by ``proofs_check``,
see :func:`in_M_iff`.

Examples
--------
>>> from netlqr_theory.graphs import line
>>> import numpy as np
>>> g = line(3)
>>> part = BlockPartition((1, 2, 1), (1, 1, 1))
>>> K = np.ones((3, 4))
>>> PK = project(K, g, 0, part.u, part.x)
>>> PK.astype(int).tolist()
[[1, 0, 0, 0], [0, 1, 1, 0], [0, 0, 0, 1]]
>>> bool(np.allclose(project(PK, g, 0, part.u, part.x), PK))
True
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from .display import summary_repr
from .errors import InputError
from .graphs import NetworkGraph

Sizes = tuple[int, ...]


def _sizes(v: Sequence[int], name: str) -> Sizes:
    """Block sizes as a tuple of Python ints, or :class:`InputError` naming ``name``.

    Each size must be a positive integer: an ``int`` or numpy integer, or a
    finite float with an integral value (``2.0``).  Booleans, strings,
    non-finite or fractional numbers are refused, never converted.
    """
    if isinstance(v, (str, bytes, dict)) or not isinstance(v, (Sequence, np.ndarray)):
        raise InputError(f"{name} must be a list of positive integers, got {type(v).__name__}", culprit=name)
    out = []
    for k, s in enumerate(v):
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, numbers.Real):
            raise InputError(f"{name} must be a list of positive integers: {name}[{k}] is {s!r:.40}", culprit=name)
        if isinstance(s, numbers.Integral):
            si = int(s)
        else:
            f = float(s)
            if not math.isfinite(f) or f != math.floor(f):
                raise InputError(f"{name} must be a list of positive integers: {name}[{k}] is {f!r}", culprit=name)
            si = int(f)
        if si < 1:
            raise InputError(f"{name} must be a list of positive integers: {name}[{k}] is {si}", culprit=name)
        out.append(si)
    return tuple(out)


def offsets(sizes: Sizes) -> np.ndarray:
    """Start offsets of each block, with the total appended (length ``n + 1``)."""
    return np.concatenate([[0], np.cumsum(sizes)]).astype(int)


@dataclass(frozen=True)
class BlockPartition:
    """Per-agent state and input dimensions.

    Parameters
    ----------
    x : tuple of int
        ``d_x^i`` for each agent.
    u : tuple of int
        ``d_u^i`` for each agent (same length as ``x``).
    """

    __repr__ = summary_repr

    x: Sizes
    u: Sizes

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _sizes(self.x, "state_dims"))
        object.__setattr__(self, "u", _sizes(self.u, "input_dims"))
        if len(self.x) != len(self.u):
            raise InputError(
                f"state_dims has {len(self.x)} agents but input_dims has {len(self.u)}", culprit="input_dims")

    @classmethod
    def uniform(cls, n: int, dx: int = 1, du: int = 1) -> "BlockPartition":
        return cls((dx,) * n, (du,) * n)

    @property
    def n(self) -> int:
        return len(self.x)

    @property
    def d_x(self) -> int:
        return int(sum(self.x))

    @property
    def d_u(self) -> int:
        return int(sum(self.u))

    @cached_property
    def x_offsets(self) -> np.ndarray:
        return offsets(self.x)

    @cached_property
    def u_offsets(self) -> np.ndarray:
        return offsets(self.u)

    @cached_property
    def x_owner(self) -> np.ndarray:
        """Agent owning each state coordinate."""
        return np.repeat(np.arange(self.n), self.x)

    @cached_property
    def u_owner(self) -> np.ndarray:
        """Agent owning each input coordinate."""
        return np.repeat(np.arange(self.n), self.u)

    def x_slice(self, i: int) -> slice:
        o = self.x_offsets
        return slice(int(o[i]), int(o[i + 1]))

    def u_slice(self, i: int) -> slice:
        o = self.u_offsets
        return slice(int(o[i]), int(o[i + 1]))

    def x_index(self, agents: Sequence[int]) -> np.ndarray:
        """State coordinates of the given agents (in agent order given)."""
        return np.concatenate([np.arange(*self.x_slice(a).indices(self.d_x)) for a in agents]) \
            if len(agents) else np.zeros(0, dtype=int)

    def u_index(self, agents: Sequence[int]) -> np.ndarray:
        """Input coordinates of the given agents."""
        return np.concatenate([np.arange(*self.u_slice(a).indices(self.d_u)) for a in agents]) \
            if len(agents) else np.zeros(0, dtype=int)

    def sizes(self, kind: str) -> Sizes:
        """``"x"`` or ``"u"`` block sizes."""
        if kind not in ("x", "u"):
            raise InputError(f"block kind must be 'x' or 'u', got {kind!r}", culprit="kind")
        return self.x if kind == "x" else self.u


# ------------------------------------------------------------- block views
def block(X: np.ndarray, i: int, j: int, rows: Sizes, cols: Sizes) -> np.ndarray:
    """The view ``[X]_ij``."""
    ro, co = offsets(rows), offsets(cols)
    return X[ro[i]:ro[i + 1], co[j]:co[j + 1]]


def block_norms(X: np.ndarray, rows: Sizes, cols: Sizes, ord: int | str = 2) -> np.ndarray:
    """``n x n`` array of ``||[X]_ij||`` (spectral norm by default, ``"fro"`` for Frobenius).

    Scalar blocks take the fast path ``|X|``.
    """
    X = np.asarray(X, dtype=float)
    if X.shape != (sum(rows), sum(cols)):
        raise InputError(f"matrix of shape {X.shape} does not match blocks {sum(rows)}x{sum(cols)}", culprit="X")
    n_r, n_c = len(rows), len(cols)
    if all(s == 1 for s in rows) and all(s == 1 for s in cols):
        return np.abs(X)
    ro, co = offsets(rows), offsets(cols)
    out = np.empty((n_r, n_c))
    for i in range(n_r):
        for j in range(n_c):
            B = X[ro[i]:ro[i + 1], co[j]:co[j + 1]]
            scale = np.abs(B).max() if B.size else 0.0
            if scale == 0.0 or not np.isfinite(scale):
                out[i, j] = scale
            elif ord == "fro" or B.shape[0] == 1 or B.shape[1] == 1:
                # scaled, so that tiny blocks do not underflow in the sum of squares
                out[i, j] = scale * np.linalg.norm(B / scale)
            else:
                out[i, j] = scale * np.linalg.norm(B / scale, 2)
    return out


def overline(X: np.ndarray, rows: Sizes, cols: Sizes) -> float:
    """``overline[X] = max_ij ||[X]_ij||`` (spectral norm of the blocks)."""
    return float(block_norms(X, rows, cols).max())


def underline(X: np.ndarray, rows: Sizes, cols: Sizes) -> float:
    """``underline[X] = min_ij ||[X]_ij||``, over all blocks as printed in the paper's notation."""
    return float(block_norms(X, rows, cols).min())


# -------------------------------------------------------------------- M^kappa
def mask(graph: NetworkGraph, kappa: float, rows: Sizes, cols: Sizes) -> np.ndarray:
    """Boolean entry mask of ``M^kappa``: entry allowed iff its blocks' agents are within kappa hops."""
    if len(rows) != graph.n or len(cols) != graph.n:
        raise InputError(f"block partition has {len(rows)}x{len(cols)} agents, graph has {graph.n}", culprit="graph")
    within = graph.within(kappa)
    return within[np.repeat(np.arange(graph.n), rows)][:, np.repeat(np.arange(graph.n), cols)]


def project(X: np.ndarray, graph: NetworkGraph, kappa: float, rows: Sizes, cols: Sizes) -> np.ndarray:
    """``P_{M^kappa}(X)``: zero every block ``[X]_ij`` with ``dist(i, j) > kappa``.

    This is the orthogonal projection onto ``M^kappa`` for the Frobenius inner product.
    """
    X = np.asarray(X, dtype=float)
    return np.where(mask(graph, kappa, rows, cols), X, 0.0)


def distance_to_M(X: np.ndarray, graph: NetworkGraph, kappa: float, rows: Sizes, cols: Sizes) -> float:
    """Frobenius norm of the part of ``X`` outside ``M^kappa``."""
    X = np.asarray(X, dtype=float)
    return float(np.linalg.norm(np.where(mask(graph, kappa, rows, cols), 0.0, X)))


def in_M(X: np.ndarray, graph: NetworkGraph, kappa: float, rows: Sizes, cols: Sizes, *,
         rtol: float = 0.0, atol: float = 0.0) -> bool:
    """Membership in ``M^kappa`` ("if" reading) with a tolerance.

    True iff the Frobenius norm outside ``M^kappa`` is at most
    ``atol + rtol * ||X||_F``.  With the default zero tolerances the test is exact.
    """
    X = np.asarray(X, dtype=float)
    return distance_to_M(X, graph, kappa, rows, cols) <= atol + rtol * float(np.linalg.norm(X))


def in_M_iff(X: np.ndarray, graph: NetworkGraph, kappa: float, rows: Sizes, cols: Sizes) -> bool:
    """The literal "iff" reading of ``def:Mr``: ``[X]_ij = 0`` exactly when ``dist(i, j) > kappa``.

    Not a subspace (0 is not a member unless kappa < 0); provided for ``proofs_check``.
    """
    nz = block_norms(X, rows, cols) > 0
    return bool(np.array_equal(nz, graph.within(kappa)))


def min_range(X: np.ndarray, graph: NetworkGraph, rows: Sizes, cols: Sizes, *, atol: float = 0.0) -> float:
    """Smallest kappa with ``X in M^kappa`` (largest distance of a block with norm > atol); ``-inf`` for 0."""
    norms = block_norms(X, rows, cols)
    d = graph.dist[norms > atol]
    return float(d.max()) if d.size else float("-inf")


__all__ = [
    "BlockPartition", "block", "block_norms", "overline", "underline", "mask", "project",
    "distance_to_M", "in_M", "in_M_iff", "min_range", "offsets",
]
