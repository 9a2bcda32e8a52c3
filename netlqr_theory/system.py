"""The networked LQR system, validated at construction.

A :class:`NetworkedSystem` holds the dynamics ``x(t+1) = A x(t) + B u(t) + w(t)``
on a graph of ``n`` agents, the cost ``c(t) = x^T Q x + u^T R u``, the process
noise covariance ``Phi``, the policy noise ``sigma0`` of the Gaussian policy
``u ~ N(-K x, sigma0^2 I)``, and the closed-loop noise covariance

    Psi = Phi + sigma0^2 B B^T          (Section III-B)

(or ``Psi`` given directly).  The local costs ``Q_i, R_i`` satisfy
``Q = (1/n) sum_i Q_i`` and ``R = (1/n) sum_i R_i``.

Structural hypotheses (Section III-A), checked block by block:

* ``A in M^1``: ``x_i(t+1)`` depends only on the states of ``N_i = N_i^1``;
* ``B in M^0`` and ``R in M^0`` (block diagonal);
* ``Q in M^2`` (a sum of local costs supported on ``N_i x N_i``);
* each ``Q_i`` supported on ``N_i x N_i``, each ``R_i`` on block ``(i, i)``.

Default split of the local costs (when ``local_costs`` is not given):
block ``(j, k)`` of ``Q`` is divided equally among the agents
``i in N_j ∩ N_k`` (so it stays inside each ``N_i``) and scaled by ``n``;
block ``(i, i)`` of ``R`` goes to agent ``i``, scaled by ``n``.  For a
block-diagonal ``Q`` every ``Q_i`` is then positive semidefinite; in general it
need not be, and :attr:`NetworkedSystem.local_costs_psd` says whether it is.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.graphs import line
>>> g = line(3)
>>> A = 0.4 * g.adjacency
>>> sys = NetworkedSystem(g, A, np.eye(3), np.eye(3), np.eye(3), Psi=0.5 * np.eye(3))
>>> sys.d_x, sys.d_u, sys.n
(3, 3, 3)
>>> bool(np.allclose(sum(sys.local_Q) / sys.n, sys.Q))
True
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from collections.abc import Sequence
from typing import Any

import numpy as np

from .blocks import BlockPartition, block_norms, mask
from .errors import AssumptionError, InputError
from .graphs import NetworkGraph, as_graph
from .system_sparse import DenseRules, has_sparse_operator, init_sparse, register_rules
from .system_checks import (UNSTABLE_MARGIN, blocks_full_row_rank, pbh_each_eigenvalue, schur_split,
                            uncontrollable_modes, unobservable_modes)

#: The old private name, still read by tests/test_system_checks.py and benchmarks/bench_system.py.
_pbh_each_eigenvalue = pbh_each_eigenvalue

#: Symmetry tolerance, relative to the Frobenius norm of the matrix.
SYMMETRY_RTOL = 1e-10

#: Largest absolute value accepted for an entry of ``A``, ``B``, ``Q``, ``R``,
#: ``Psi``, ``Phi``, ``K0``, the local costs, for ``sigma0`` and for the derived
#: ``Psi = Phi + sigma0^2 B B^T``.  ``1e50`` is about the sixth root of the
#: largest binary64 number (``1.8e308``): a product of up to six such
#: magnitudes (``sigma0^2 tr R``, ``A^T P A`` with ``P`` of the size of
#: ``A^2 Q``, the squared norms of the bounds) stays below ``1e300``, leaving a
#: factor ``1e8`` for sums over the coordinates, so nothing the library computes
#: from an accepted system overflows merely because of its scale.  Rescale the
#: units of a system whose data exceed it.
MAX_MAGNITUDE = 1e50


def _entry_problem(x: Any) -> str | None:
    """Why ``x`` is not a real number usable as a matrix entry (``None`` if it is)."""
    t = type(x)
    if t is float or t is int:
        return None
    if isinstance(x, (bool, np.bool_)):
        return f"a boolean ({x!r})"
    if isinstance(x, (str, bytes, np.str_, np.bytes_)):
        return f"a string ({str(x)[:40]!r})"
    if isinstance(x, (complex, np.complexfloating)):
        return f"a complex number ({x!r})"
    if isinstance(x, numbers.Real):
        return None
    if x is None:
        return "null"
    return f"a {type(x).__name__}"


def _dtype_problem(X: np.ndarray) -> str | None:
    """Why an array of this dtype is not a real numeric matrix (``None`` if it is)."""
    kind = X.dtype.kind
    if kind in "iuf":
        return None
    if kind == "b":
        return "a boolean array"
    if kind == "c":
        return "a complex array (only real matrices are accepted; the imaginary part is not dropped)"
    if kind in "US":
        return "a string array"
    if kind == "O":
        for k, x in enumerate(X.flat):
            why = _entry_problem(x)
            if why is not None:
                return f"an object array whose entry {k} is {why}"
        return None
    return f"an array of dtype {X.dtype}"


def _check_entries(value: Any, name: str, idx: tuple[int, ...] = ()) -> None:
    """Refuse anything but real numbers in a (nested) list or array, naming the first bad entry.

    Only the first two levels are inspected (a matrix has two); deeper nesting
    is refused afterwards as an array with the wrong number of dimensions.
    """
    if not isinstance(value, (np.ndarray, list, tuple)) and hasattr(value, "__array__"):
        try:                                    # an array-like (for example np.matrix or a tensor)
            value = np.asarray(value)
        except Exception:                       # noqa: BLE001 - refused below with the conversion's message
            return
    if isinstance(value, np.ndarray):
        why = _dtype_problem(value)
        if why is not None:
            where = "".join(f"[{i}]" for i in idx)
            raise InputError(f"{name} must be a numeric matrix: {name}{where} is {why}", culprit=name)
        return
    if not isinstance(value, (list, tuple)):
        why = _entry_problem(value)
        if why is not None:
            where = "".join(f"[{i}]" for i in idx)
            what = f"entry {name}{where}" if idx else name
            raise InputError(f"{name} must be a numeric matrix: {what} is {why}", culprit=name)
        return
    if len(idx) >= 2:
        return
    if set(map(type, value)) <= _PLAIN_NUMBERS:
        return
    for k, x in enumerate(value):
        _check_entries(x, name, idx + (k,))


_PLAIN_NUMBERS = {int, float}


def as_matrix(value: Any, name: str, shape: tuple[int, int] | None = None) -> np.ndarray:
    """Convert to a finite 2-D float array or raise :class:`InputError` naming ``name``.

    Entries must be real numbers: strings (even ``"0.1"``), booleans, ``None``,
    complex numbers and string, boolean or complex arrays are refused rather
    than converted.
    """
    if isinstance(value, (str, bytes)):
        raise InputError(f"{name} must be a numeric matrix, got a string", culprit=name)
    _check_entries(value, name)
    try:
        X = np.array(value, dtype=float)
    except OverflowError:
        raise InputError(f"{name} has an entry too large for a binary64 float", culprit=name) from None
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a numeric matrix (a list of equal-length rows of numbers)",
                         culprit=name) from None
    if X.ndim == 0:
        X = X.reshape(1, 1)
    if X.ndim != 2:
        raise InputError(f"{name} must be a 2-D matrix, got an array with {X.ndim} dimensions", culprit=name)
    bad = ~np.isfinite(X)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(f"{name} has a non-finite entry {X[i, j]} at ({i}, {j})", culprit=name)
    if shape is not None and X.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {X.shape}", culprit=name)
    X.setflags(write=False)
    return X


def check_magnitude(X: np.ndarray, name: str, culprit: str | None = None, how: str = "") -> None:
    """Raise :class:`InputError` if an entry of ``X`` exceeds :data:`MAX_MAGNITUDE` in absolute value."""
    if not X.size:
        return
    M = np.abs(X)
    k = int(np.argmax(M))
    if M.flat[k] > MAX_MAGNITUDE:
        i, j = np.unravel_index(k, X.shape)
        raise InputError(
            f"{name}{how} has an entry of magnitude {M.flat[k]:.3g} at ({i}, {j}); entries must be at most "
            f"{MAX_MAGNITUDE:.0e} in absolute value (so that products of up to six of them stay finite in "
            f"binary64); rescale the units", culprit=culprit or name)


def check_symmetric(X: np.ndarray, name: str, part: BlockPartition | None = None, kind: str = "x") -> np.ndarray:
    """Symmetric within ``SYMMETRY_RTOL * ||X||_F``; returns the exact symmetric part."""
    if X.shape[0] != X.shape[1]:
        raise InputError(f"{name} must be square, got shape {X.shape}", culprit=name)
    D = np.abs(X - X.T)
    scale = max(np.linalg.norm(X), np.finfo(float).tiny)
    if D.max() > SYMMETRY_RTOL * scale:
        i, j = np.unravel_index(int(np.argmax(D)), D.shape)
        where = f"entry ({i}, {j})"
        if part is not None:
            owner = part.x_owner if kind == "x" else part.u_owner
            where += f", block ({owner[i]}, {owner[j]})"
        raise InputError(f"{name} must be symmetric: max |{name} - {name}^T| = {D.max():.3g} at {where}",
                         culprit=name)
    S = 0.5 * (X + X.T)
    S.setflags(write=False)
    return S


def smallest_eigenvalue(X: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(X)[0]) if X.size else np.inf


def check_positive_definite(X: np.ndarray, name: str, *, semi: bool = False) -> None:
    """Raise :class:`AssumptionError` unless ``X`` is positive (semi)definite (floating point).

    The test is a Cholesky factorization of ``X - tol I`` (``X + tol I`` for
    semidefiniteness) with ``tol = n eps ||X||_1``; the smallest eigenvalue is
    computed only to word the error.
    """
    scale = max(float(np.abs(X).sum(axis=0).max()), np.finfo(float).tiny)
    tol = X.shape[0] * np.finfo(float).eps * scale
    d = np.diag(X)
    if np.count_nonzero(X) == np.count_nonzero(d):      # diagonal: the eigenvalues are the diagonal
        lam = float(d.min()) if d.size else np.inf
        if (lam >= -tol) if semi else (lam > tol):
            return
    try:
        np.linalg.cholesky(X + (tol if semi else -tol) * np.eye(X.shape[0]))
        return
    except np.linalg.LinAlgError:
        pass
    lam = smallest_eigenvalue(X)
    if semi:
        if lam < -tol:
            raise AssumptionError(f"{name} must be positive semidefinite: smallest eigenvalue {lam:.3g}",
                                  culprit=name, eigenvalue=lam)
        return
    raise AssumptionError(f"{name} must be positive definite: smallest eigenvalue {lam:.3g}",
                          culprit=name, eigenvalue=lam)


def _nonzero_blocks(X: np.ndarray, rows: Sequence[int], cols: Sequence[int]) -> np.ndarray:
    """``n_r x n_c`` boolean array: block ``[X]_ij`` has a nonzero entry (no norms computed)."""
    rows, cols = tuple(rows), tuple(cols)
    if min(rows, default=1) < 1 or min(cols, default=1) < 1:      # empty blocks: reduceat cannot express them
        return block_norms(X, rows, cols) > 0
    nz = (np.asarray(X) != 0).view(np.int8).astype(np.int32)
    ro = np.concatenate([[0], np.cumsum(rows)[:-1]])
    co = np.concatenate([[0], np.cumsum(cols)[:-1]])
    return np.add.reduceat(np.add.reduceat(nz, ro, axis=0), co, axis=1) > 0


def check_graph_structure(X: np.ndarray, name: str, graph: NetworkGraph, kappa: int,
                          rows: Sequence[int], cols: Sequence[int]) -> None:
    """Raise unless every block ``[X]_ij`` with ``dist(i, j) > kappa`` is exactly zero."""
    bad = _nonzero_blocks(X, rows, cols) & ~graph.within(kappa)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        ro, co = np.concatenate([[0], np.cumsum(rows)]), np.concatenate([[0], np.cumsum(cols)])
        blk = np.asarray(X, float)[ro[i]:ro[i + 1], co[j]:co[j + 1]]
        norm = float(block_norms(blk, (blk.shape[0],), (blk.shape[1],))[0, 0])
        d = graph.dist[i, j]
        dtxt = "inf (different components)" if not np.isfinite(d) else str(int(d))
        raise InputError(
            f"{name} is inconsistent with the graph: block ({i}, {j}) is nonzero (norm {norm:.3g}) "
            f"but dist({i}, {j}) = {dtxt} > {kappa}; the model needs {name} in M^{kappa}",
            culprit=name, block=(int(i), int(j)))


def _is_psd(X: np.ndarray) -> bool:
    """``lambda_min(X) >= -m eps max(||X||_2, 1)`` (``m`` the order): the diagonal when ``X`` is diagonal,
    else a Cholesky factorization of ``X + m eps max(||X||_1, 1) I`` and, only if that fails, the eigenvalues."""
    m = X.shape[0]
    if m == 0:
        return True
    d = np.diag(X)
    if np.count_nonzero(X) == np.count_nonzero(d):
        return bool(d.min() >= -m * np.finfo(float).eps * max(float(np.abs(d).max()), 1.0))
    try:
        np.linalg.cholesky(X + m * np.finfo(float).eps * max(float(np.abs(X).sum(axis=0).max()), 1.0) * np.eye(m))
        return True
    except np.linalg.LinAlgError:
        return bool(smallest_eigenvalue(X) >= -m * np.finfo(float).eps * max(np.linalg.norm(X, 2), 1.0))


class LocalCostMatrices(Sequence):
    """The local cost matrices ``Q_i`` (or ``R_i``), stored by their supports.

    ``Q_i`` is supported on the coordinates of ``N_i`` (``R_i`` on agent ``i``'s
    inputs), so only that block is stored: ``support(i)`` are the coordinates,
    ``compact(i)`` the block.  Indexing (``local_Q[i]``) and iteration build the
    full ``d x d`` matrix on demand, so a system with thousands of agents does
    not hold ``n`` dense matrices.
    """

    def __init__(self, size: int, supports: Sequence[np.ndarray], blocks: Sequence[np.ndarray]) -> None:
        self._size = int(size)
        self._supports = tuple(np.asarray(s, dtype=int) for s in supports)
        self._blocks = tuple(blocks)
        for b in self._blocks:
            b.setflags(write=False)

    def __len__(self) -> int:
        return len(self._blocks)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        i = int(i)
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(f"agent {i} does not exist (agents are 0..{len(self) - 1})")
        X = np.zeros((self._size, self._size))
        idx = self._supports[i]
        X[np.ix_(idx, idx)] = self._blocks[i]
        X.setflags(write=False)
        return X

    def support(self, i: int) -> np.ndarray:
        """Coordinates on which the ``i``-th matrix may be nonzero."""
        return self._supports[i]

    def compact(self, i: int) -> np.ndarray:
        """The block ``X[support(i)][:, support(i)]``."""
        return self._blocks[i]

    def total(self) -> np.ndarray:
        """``sum_i X_i`` (dense), built from the compact blocks."""
        X = np.zeros((self._size, self._size))
        for idx, b in zip(self._supports, self._blocks):
            X[np.ix_(idx, idx)] += b
        return X

    def __repr__(self) -> str:
        return f"LocalCostMatrices(n={len(self)}, size={self._size})"


def _compact(mats: Sequence[np.ndarray], supports: Sequence[np.ndarray], size: int) -> LocalCostMatrices:
    return LocalCostMatrices(size, supports, [np.array(M[np.ix_(s, s)], dtype=float) for M, s in zip(mats, supports)])


def default_local_costs(graph: NetworkGraph, part: BlockPartition, Q: np.ndarray, R: np.ndarray
                        ) -> tuple[LocalCostMatrices, LocalCostMatrices]:
    """The documented default split (see the module docstring), stored by supports."""
    n = graph.n
    near = graph.within(1)
    xo, uo = part.x_offsets, part.u_offsets
    agents = [np.flatnonzero(near[i]) for i in range(n)]
    supports = [part.x_index(a) for a in agents]
    # position of agent j's first coordinate inside support(i)
    local_off = []
    for i in range(n):
        pos, off = {}, 0
        for j in agents[i]:
            pos[int(j)] = off
            off += part.x[j]
        local_off.append(pos)
    blocks = [np.zeros((len(s), len(s))) for s in supports]
    for j, k in zip(*np.nonzero(_nonzero_blocks(Q, part.x, part.x))):
        owners = np.flatnonzero(near[j] & near[k])
        blk = Q[xo[j]:xo[j + 1], xo[k]:xo[k + 1]] * (n / len(owners))
        for i in owners:
            a, b = local_off[i][int(j)], local_off[i][int(k)]
            blocks[i][a:a + part.x[j], b:b + part.x[k]] = blk
    Qs = LocalCostMatrices(part.d_x, supports, blocks)
    Rs = LocalCostMatrices(part.d_u, [np.arange(uo[i], uo[i + 1]) for i in range(n)],
                           [n * np.array(R[uo[i]:uo[i + 1], uo[i]:uo[i + 1]]) for i in range(n)])
    return Qs, Rs


def _as_tuple(v: Any) -> Any:
    """``tuple(v)`` for a list-like ``v``; anything else unchanged (refused later, by name)."""
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__"):
        return v
    return tuple(v)


def as_sigma0(sigma0: Any) -> float:
    """``sigma0`` as a float in ``[0, MAX_MAGNITUDE]``, or :class:`InputError`."""
    if isinstance(sigma0, (bool, np.bool_)) or not isinstance(sigma0, numbers.Real):
        raise InputError(f"sigma0 must be a finite non-negative number, got {sigma0!r}", culprit="sigma0")
    try:
        value = float(sigma0)
    except (OverflowError, TypeError, ValueError):
        raise InputError("sigma0 must be a finite non-negative number, got a number too large for a binary64 "
                         "float", culprit="sigma0") from None
    if not np.isfinite(value) or value < 0:
        raise InputError(f"sigma0 must be a finite non-negative number, got {sigma0!r}", culprit="sigma0")
    if value > MAX_MAGNITUDE:
        raise InputError(f"sigma0 = {value:.3g} is too large: at most {MAX_MAGNITUDE:.0e} (so that products of up "
                         f"to six data magnitudes stay finite in binary64); rescale the units", culprit="sigma0")
    return value


register_rules(DenseRules(as_matrix, as_sigma0, MAX_MAGNITUDE, SYMMETRY_RTOL))


@dataclass(frozen=True, eq=False)
class NetworkedSystem:
    """A networked LQR system (Section III of the paper), validated at construction.

    Parameters
    ----------
    graph : NetworkGraph, networkx graph or spec string
        The communication/interaction graph on the ``n`` agents.
    A : (d_x, d_x) array or scipy.sparse matrix
        When any operator is sparse, all are stored as CSR arrays and validated block by block
        (:mod:`netlqr_theory.system_sparse`; explicit ``local_costs`` are then refused).
    B : (d_x, d_u) array
    Q : (d_x, d_x) symmetric positive semidefinite array
        With ``(Q^{1/2}, A)`` detectable when ``Q`` is singular (every eigenvalue of ``A``
        with ``|lambda| >= 1`` observable through ``Q``); :attr:`Q_positive_definite` says
        whether ``Q`` is positive definite (the paper's ``sigma_1(Q) > 0``).
    R : (d_u, d_u) symmetric positive definite array
    Psi : (d_x, d_x) array, optional
        Closed-loop noise covariance; exclusive with ``Phi``.
    Phi : (d_x, d_x) array, optional
        Process noise covariance; then ``Psi = Phi + sigma0^2 B B^T``.
    sigma0 : float
        Policy noise standard deviation (default 0).
    state_dims, input_dims : sequence of int, optional
        ``d_x^i`` and ``d_u^i`` (default all 1).
    local_costs : (sequence of Q_i, sequence of R_i), optional
        Explicit local costs; default split otherwise.
    K0 : (d_u, d_x) array, optional
        Initial controller (default zero).
    name : str, optional
    meta : dict, optional
        Free-form provenance (for example the paper's stated parameters).

    Raises
    ------
    InputError
        Malformed matrices, dimensions, structure inconsistent with the graph;
        entries that are not real numbers (strings, booleans, complex); an
        entry of a matrix, ``sigma0`` or the derived ``Psi`` larger than
        :data:`MAX_MAGNITUDE` (``1e50``) in absolute value; ``local_costs``
        that is not a pair of lists of ``n`` matrices.
        A singular ``Q`` with ``(Q^{1/2}, A)`` not detectable (the message names the
        unobservable eigenvalue and its modulus; ``modes`` lists them all).
    AssumptionError
        ``Q`` not positive semidefinite, ``R`` or ``Psi`` not positive definite, ``(A, B)`` not
        stabilizable.

    Attributes
    ----------
    Q_positive_definite : bool
        ``Q`` is positive definite (``sigma_1(Q) > 0``), decided by a Cholesky factorization of
        ``Q - tol I`` with ``tol = d_x eps ||Q||_1`` (:func:`check_positive_definite`).  ``False``
        for a singular (positive semidefinite) ``Q``: every statement of the paper that divides by
        ``sigma_1(Q)`` is then vacuous.

    Stabilizability (``check_stabilizable``, default on) and detectability test only the modes
    with ``|lambda| >= 1`` (:func:`uncontrollable_modes`, :func:`unobservable_modes`: one ordered
    Schur decomposition of ``A`` and a staircase on its unstable part).
    """

    graph: NetworkGraph
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    Psi: np.ndarray | None = None
    Phi: np.ndarray | None = None
    sigma0: float = 0.0
    state_dims: Sequence[int] | None = None
    input_dims: Sequence[int] | None = None
    local_costs: Any = None
    K0: np.ndarray | None = None
    name: str | None = None
    meta: dict = field(default_factory=dict)
    check_stabilizable: bool = True

    def __post_init__(self) -> None:
        s = object.__setattr__
        g = as_graph(self.graph)
        s(self, "graph", g)
        n = g.n
        sd = self.state_dims if self.state_dims is not None else (1,) * n
        ud = self.input_dims if self.input_dims is not None else (1,) * n
        part = BlockPartition(_as_tuple(sd), _as_tuple(ud))
        if part.n != n:
            raise InputError(f"state_dims/input_dims describe {part.n} agents but the graph has {n} nodes",
                             culprit="state_dims")
        s(self, "partition", part)
        s(self, "state_dims", part.x)
        s(self, "input_dims", part.u)
        if has_sparse_operator(self):
            init_sparse(self, g, part)          # block-by-block validation; nothing of size d_x^2 is formed
            return
        dx, du = part.d_x, part.d_u

        A = as_matrix(self.A, "A")
        if A.shape[0] != A.shape[1]:
            raise InputError(f"A must be square, got shape {A.shape}", culprit="A")
        if A.shape != (dx, dx):
            raise InputError(f"A is {A.shape[0]}x{A.shape[1]} but the state_dims add up to d_x = {dx}",
                             culprit="A")
        B = as_matrix(self.B, "B")
        if B.shape != (dx, du):
            raise InputError(f"B must have shape (d_x, d_u) = ({dx}, {du}), got {B.shape}", culprit="B")
        Q = as_matrix(self.Q, "Q")
        if Q.shape != (dx, dx):
            raise InputError(f"Q must have shape (d_x, d_x) = ({dx}, {dx}), got {Q.shape}", culprit="Q")
        R = as_matrix(self.R, "R")
        if R.shape != (du, du):
            raise InputError(f"R must have shape (d_u, d_u) = ({du}, {du}), got {R.shape}", culprit="R")
        for k, X in (("A", A), ("B", B), ("Q", Q), ("R", R)):
            check_magnitude(X, k)
        Q = check_symmetric(Q, "Q", part, "x")
        R = check_symmetric(R, "R", part, "u")

        sigma0 = as_sigma0(self.sigma0)
        if self.Psi is not None and self.Phi is not None:
            raise InputError("give either Psi or Phi (then Psi = Phi + sigma0^2 B B^T), not both", culprit="Psi")
        Phi = None
        if self.Phi is not None:
            Phi = as_matrix(self.Phi, "Phi", (dx, dx))
            check_magnitude(Phi, "Phi")
            Phi = check_symmetric(Phi, "Phi", part, "x")
            check_positive_definite(Phi, "Phi", semi=True)
            Psi = Phi + sigma0 ** 2 * (B @ B.T)
            Psi = 0.5 * (Psi + Psi.T)
            check_magnitude(Psi, "Psi", "sigma0", " = Phi + sigma0^2 B B^T")
            Psi.setflags(write=False)
        elif self.Psi is not None:
            Psi = as_matrix(self.Psi, "Psi")
            if Psi.shape != (dx, dx):
                raise InputError(f"Psi must have shape (d_x, d_x) = ({dx}, {dx}), got {Psi.shape}", culprit="Psi")
            check_magnitude(Psi, "Psi")
            Psi = check_symmetric(Psi, "Psi", part, "x")
        else:
            raise InputError("the noise covariance is missing: give Psi or Phi", culprit="Psi")

        check_graph_structure(A, "A", g, 1, part.x, part.x)
        check_graph_structure(B, "B", g, 0, part.x, part.u)
        check_graph_structure(Q, "Q", g, 2, part.x, part.x)
        check_graph_structure(R, "R", g, 0, part.u, part.u)
        check_positive_definite(Q, "Q", semi=True)
        try:
            check_positive_definite(Q, "Q")
            q_pd = True
        except AssumptionError:
            q_pd = False
        s(self, "Q_positive_definite", q_pd)
        check_positive_definite(R, "R")
        check_positive_definite(Psi, "Psi")

        for k, v in (("A", A), ("B", B), ("Q", Q), ("R", R), ("Psi", Psi), ("Phi", Phi)):
            s(self, k, v)
        s(self, "sigma0", sigma0)

        if self.local_costs is None:
            Qs, Rs = default_local_costs(g, part, Q, R)
            s(self, "local_costs_source", "default split")
        else:
            Qs, Rs = self._validate_local_costs(self.local_costs, g, part, Q, R)
            s(self, "local_costs_source", "given")
        s(self, "local_Q", Qs)
        s(self, "local_R", Rs)
        s(self, "local_costs", (Qs, Rs))
        psd = all(_is_psd(Qs.compact(i)) for i in range(n))
        s(self, "local_costs_psd", bool(psd))

        if self.K0 is None:
            K0 = np.zeros((du, dx))
            K0.setflags(write=False)
        else:
            K0 = as_matrix(self.K0, "K0", (du, dx))
            check_magnitude(K0, "K0")
        s(self, "K0", K0)

        split = None
        if self.check_stabilizable and not q_pd and not blocks_full_row_rank(B, part, 1e-9):
            split = schur_split(A)                  # one Schur form serves both tests
        if self.check_stabilizable:
            bad = uncontrollable_modes(A, B, part=part, split=split)
            if bad:
                raise AssumptionError(
                    f"(A, B) is not stabilizable: the eigenvalue {bad[0]:.6g} of A (|lambda| >= 1) is "
                    f"not controllable", culprit="A", modes=bad)
        if not q_pd:
            bad = unobservable_modes(A, Q, split=split)
            if bad:
                lam = bad[0]
                shown = f"{lam.real:.6g}" if lam.imag == 0 else f"{lam:.6g}"
                raise InputError(
                    f"(Q^(1/2), A) is not detectable: the eigenvalue {shown} of A (|lambda| = {abs(lam):.6g} "
                    f">= 1) is unobservable through Q (Q v = 0 for its eigenvector v), so the cost does not "
                    f"see it; a positive semidefinite Q needs every mode with |lambda| >= 1 observable"
                    + (f" ({len(bad)} such modes)" if len(bad) > 1 else ""),
                    culprit="Q", modes=bad, eigenvalue=lam, modulus=abs(lam))
        s(self, "meta", dict(self.meta))

    @staticmethod
    def _validate_local_costs(lc: Any, g: NetworkGraph, part: BlockPartition, Q: np.ndarray, R: np.ndarray):
        if isinstance(lc, (str, bytes, dict)) or not isinstance(lc, (Sequence, np.ndarray)) or len(lc) != 2:
            raise InputError("local_costs must be a pair (list of Q_i, list of R_i)", culprit="local_costs")
        Qs_in, Rs_in = lc
        n = g.n
        for key, mats in (("Q", Qs_in), ("R", Rs_in)):
            if isinstance(mats, np.ndarray):
                ok = mats.ndim == 3
            else:
                ok = isinstance(mats, Sequence) and not isinstance(mats, (str, bytes))
            if not ok:
                what = f"an array with {mats.ndim} dimensions" if isinstance(mats, np.ndarray) \
                    else type(mats).__name__
                raise InputError(f"local_costs.{key} must be a list of {n} matrices {key}_i (one per agent), "
                                 f"got {what}", culprit=f"local_costs.{key}")
        if len(Qs_in) != n or len(Rs_in) != n:
            raise InputError(f"local_costs must give {n} matrices Q_i and {n} matrices R_i, got "
                             f"{len(Qs_in)} and {len(Rs_in)}", culprit="local_costs")
        Qs, Rs = [], []
        near = g.within(1)
        for i in range(n):
            Qi = as_matrix(Qs_in[i], f"local_costs.Q[{i}]", Q.shape)
            Ri = as_matrix(Rs_in[i], f"local_costs.R[{i}]", R.shape)
            check_magnitude(Qi, f"local_costs.Q[{i}]")
            check_magnitude(Ri, f"local_costs.R[{i}]")
            Qi = check_symmetric(Qi, f"local_costs.Q[{i}]", part)
            Ri = check_symmetric(Ri, f"local_costs.R[{i}]", part, "u")
            bad = _nonzero_blocks(Qi, part.x, part.x) & ~(near[i][:, None] & near[i][None, :])
            if bad.any():
                j, k = np.argwhere(bad)[0]
                raise InputError(f"local_costs.Q[{i}] has nonzero block ({j}, {k}) outside N_{i} x N_{i}",
                                 culprit=f"local_costs.Q[{i}]")
            rn = _nonzero_blocks(Ri, part.u, part.u)
            rn[i, i] = False
            if rn.any():
                j, k = np.argwhere(rn)[0]
                raise InputError(f"local_costs.R[{i}] has nonzero block ({j}, {k}); R_i lives on block ({i}, {i})",
                                 culprit=f"local_costs.R[{i}]")
            Qs.append(Qi)
            Rs.append(Ri)
        for name, parts, total in (("Q", Qs, Q), ("R", Rs, R)):
            avg = sum(parts) / n
            err = np.abs(avg - total).max()
            if err > 1e-10 * max(np.abs(total).max(), 1.0):
                raise InputError(f"local costs do not average to {name}: max |(1/n) sum {name}_i - {name}| = "
                                 f"{err:.3g}", culprit="local_costs")
        xs = [part.x_index(np.flatnonzero(near[i])) for i in range(n)]
        us = [np.arange(part.u_offsets[i], part.u_offsets[i + 1]) for i in range(n)]
        return _compact(Qs, xs, part.d_x), _compact(Rs, us, part.d_u)

    # ----------------------------------------------------------------- views
    @property
    def n(self) -> int:
        """Number of agents."""
        return self.graph.n

    @property
    def d_x(self) -> int:
        return self.partition.d_x

    @property
    def is_sparse(self) -> bool:
        """Whether the operators are stored as ``scipy.sparse`` CSR arrays (:mod:`netlqr_theory.system_sparse`)."""
        return not isinstance(self.A, np.ndarray)

    @property
    def d_u(self) -> int:
        return self.partition.d_u

    @property
    def d(self) -> int:
        """``d = max(d_x, d_u)`` (Section IV-B)."""
        return max(self.d_x, self.d_u)

    def mask(self, r: float) -> np.ndarray:
        """Entry mask of ``M^r`` for controllers (rows: inputs, columns: states)."""
        return mask(self.graph, r, self.partition.u, self.partition.x)

    def project(self, K: np.ndarray, r: float) -> np.ndarray:
        """``P_{M^r}(K)`` for a ``d_u x d_x`` matrix."""
        return np.where(self.mask(r), np.asarray(K, float), 0.0)

    def with_(self, **changes: Any) -> "NetworkedSystem":
        """A copy with some fields changed (re-validated)."""
        kw = dict(graph=self.graph, A=self.A, B=self.B, Q=self.Q, R=self.R, sigma0=self.sigma0,
                  state_dims=self.state_dims, input_dims=self.input_dims, K0=self.K0, name=self.name,
                  meta=self.meta)
        if self.Phi is not None:
            kw["Phi"] = self.Phi
        else:
            kw["Psi"] = self.Psi
        if self.local_costs_source == "given":
            kw["local_costs"] = self.local_costs
        if "Psi" in changes:
            kw.pop("Phi", None)
        if "Phi" in changes:
            kw.pop("Psi", None)
        kw.update(changes)
        return NetworkedSystem(**kw)

    def __repr__(self) -> str:
        nm = f"{self.name!r}, " if self.name else ""
        return (f"NetworkedSystem({nm}n={self.n}, d_x={self.d_x}, d_u={self.d_u}, "
                f"graph={self.graph.describe()}, sigma0={self.sigma0})")


__all__ = ["NetworkedSystem", "MAX_MAGNITUDE", "as_matrix", "check_magnitude", "check_symmetric", "check_positive_definite",
           "check_graph_structure", "default_local_costs", "uncontrollable_modes", "unobservable_modes",
           "LocalCostMatrices", "UNSTABLE_MARGIN"]
