"""The structured covariance-form SDP: block-diagonal ``Sigma`` and ``L in M^r``.

Restricting the covariance-form SDP (:mod:`netlqr_theory.sdp.covariance`) to

* ``Sigma = diag(Sigma_1, ..., Sigma_n)`` block diagonal over the agents'
  state blocks, and
* ``L`` with the sparsity pattern of ``M^r`` (``def:Mr``, "if" reading),

gives ``K = L Sigma^{-1}`` with the same pattern as ``L`` (``Sigma^{-1}`` is
block diagonal), hence ``K in M^r``.  Any feasible point gives a stabilizing
``K`` with ``C(K) <= `` the SDP value (Lyapunov LMI as in the centralized
form), so the structured SDP yields a feasible, stabilizing controller in
``M^r`` for every ``r`` together with an upper bound on its cost.  It is a
conservative restriction (the optimal structured controller's covariance is
not block diagonal), so its controller is generally *not* the best one in
``M^r``; :mod:`netlqr_theory.structured` improves it by projected gradient.

Cost term without the big cost LMI: with ``R = F^T F`` block diagonal
(``R in M^0``), ``W = F L`` is in ``M^r`` too and

    tr(R L Sigma^{-1} L^T) = sum_j tr(W_j Sigma_j^{-1} W_j^T),

``W_j`` the nonzero rows of the columns of agent ``j``.  For a scalar state
block (``d_x^j = 1``) the term is ``||W_j||^2 / s_j``, one rotated
second-order cone (``quad_over_lin``); for larger blocks it is the small LMI
``[[Sigma_j, W_j^T], [W_j, Y_j]] >= 0`` with ``tr(Y_j)`` in the objective.  The
Lyapunov LMI stays one ``2 d_x x 2 d_x`` matrix whose sparsity pattern
(block-diagonal ``Sigma``, ``A Sigma - B L in M^max(1, r)``) Clarabel's chordal
decomposition exploits.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.examples import paper_system
>>> s = paper_system("line", n=4)
>>> m = build_structured_sdp(s.A, s.B, s.Q, s.R, s.Psi, s.mask(1), s.state_dims)
>>> Sig = np.diag([2.0, 3.0, 4.0, 5.0]); Lm = s.project(np.ones((4, 4)), 1)
>>> m.set_point(Sig, Lm)
>>> off = s.A @ Sig - s.B @ Lm
>>> bool(np.allclose(m.lyapunov_lmi.value, np.block([[Sig - s.Psi, off], [off.T, Sig]])))
True
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse as sp

from ..display import summary_repr
from ..errors import InputError
from .covariance import check_shapes, load_cvxpy, cholesky_factor


def _offsets(dims: Sequence[int]) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(np.asarray(dims, int))])


@dataclass(frozen=True, eq=False)
class StructuredModel:
    """The structured SDP as cvxpy objects.

    Attributes
    ----------
    problem : cvxpy.Problem
    sigma_vars, l_vars : cvxpy.Variable
        Free entries of ``Sigma`` (upper triangles of the diagonal blocks) and
        of ``L`` (the ``M^r`` pattern, row-major order of ``mask``).
    Sigma, L : cvxpy.Expression
        The assembled ``(d_x, d_x)`` and ``(d_u, d_x)`` matrices.
    lyapunov_lmi : cvxpy.Expression
        ``[[Sigma - Psi, A Sigma - B L], [(A Sigma - B L)^T, Sigma]]``.
    cost_terms : list of cvxpy.Expression
        One upper bound of ``tr(W_j Sigma_j^{-1} W_j^T)`` per agent ``j``.
    mask : ndarray of bool
        The pattern of ``L`` (and ``K``).
    x_dims : tuple of int
    """

    __repr__ = summary_repr

    problem: object
    sigma_vars: object
    l_vars: object
    Sigma: object
    L: object
    lyapunov_lmi: object
    cost_terms: list
    mask: np.ndarray
    x_dims: tuple
    _sigma_index: tuple
    _l_index: tuple

    def set_point(self, Sigma: np.ndarray, L: np.ndarray) -> None:
        """Give the variables the values of a block-diagonal ``Sigma`` and an ``L`` in the pattern.

        Auxiliary variables of the cost LMIs (blocks of size > 1) are left unset.
        """
        Sigma = np.asarray(Sigma, float)
        L = np.asarray(L, float)
        self.sigma_vars.value = Sigma[self._sigma_index]
        self.l_vars.value = L[self._l_index]


def build_structured_sdp(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, Psi: np.ndarray,
                         mask: np.ndarray, x_dims: Sequence[int], sigma0: float = 0.0) -> StructuredModel:
    """Build the structured SDP (module docstring).

    Parameters
    ----------
    A, B, Q, R, Psi : ndarray
        As in :func:`~netlqr_theory.sdp.covariance.build_covariance_sdp`;
        ``R`` must be block diagonal compatible with ``mask`` (``R in M^0``).
    mask : (d_u, d_x) bool array
        Allowed entries of ``L`` (for ``M^r``: ``system.mask(r)``).
    x_dims : sequence of int
        The agents' state dimensions ``d_x^j`` (the blocks of ``Sigma``).
    sigma0 : float

    Returns
    -------
    StructuredModel

    Raises
    ------
    InputError
        Inconsistent shapes, or ``F L`` leaving the pattern (``R`` not block diagonal).
    """
    cp = load_cvxpy()
    d, m = check_shapes(A, B, Q, R, Psi)
    A, B, Q, R, Psi = (np.asarray(X, float) for X in (A, B, Q, R, Psi))
    mask = np.asarray(mask, bool)
    if mask.shape != (m, d):
        raise InputError(f"mask must have shape ({m}, {d}), got {mask.shape}", culprit="mask")
    xo = _offsets(x_dims)
    if xo[-1] != d:
        raise InputError(f"x_dims add up to {xo[-1]}, not d_x = {d}", culprit="x_dims")
    F = cholesky_factor(R)
    # F L must keep the pattern of L: every row of F mixes only rows with equal column patterns.
    Fnz = np.abs(F) > 0
    if np.any((Fnz.astype(int) @ mask.astype(int) > 0) & ~mask):
        raise InputError("R's Cholesky factor mixes rows with different patterns (R must be block diagonal)",
                         culprit="R")

    # --- Sigma: free entries (p, q), p <= q, inside each diagonal block
    sig_rows, sig_cols, entries = [], [], []
    for j in range(len(x_dims)):
        for p in range(xo[j], xo[j + 1]):
            for q in range(p, xo[j + 1]):
                k = len(entries)
                entries.append((p, q))
                sig_rows.append(q * d + p); sig_cols.append(k)     # column-major position of (p, q)
                if p != q:
                    sig_rows.append(p * d + q); sig_cols.append(k)
    nv = len(entries)
    Ts = sp.csc_matrix((np.ones(len(sig_rows)), (sig_rows, sig_cols)), shape=(d * d, nv))
    sv = cp.Variable(nv, name="sigma")
    Sigma = cp.reshape(Ts @ sv, (d, d), order="F")

    # --- L: entries of the pattern
    lr, lc = np.nonzero(mask)
    Tl = sp.csc_matrix((np.ones(len(lr)), (lc * m + lr, np.arange(len(lr)))), shape=(m * d, len(lr)))
    lv = cp.Variable(len(lr), name="l")
    L = cp.reshape(Tl @ lv, (m, d), order="F")

    off = sp.csr_matrix(A) @ Sigma - sp.csr_matrix(B) @ L
    lyap = cp.bmat([[Sigma - Psi, off], [off.T, Sigma]])
    constraints = [lyap >> 0]

    W = sp.csr_matrix(F) @ L
    terms = []
    for j in range(len(x_dims)):
        cols = np.arange(xo[j], xo[j + 1])
        rows = np.nonzero(mask[:, cols].any(axis=1))[0]
        if rows.size == 0:
            continue
        if len(cols) == 1:
            c = int(cols[0])
            terms.append(cp.quad_over_lin(W[rows, c], Sigma[c, c]))
        else:
            k = rows.size
            Wj = W[rows][:, cols]
            Sj = Sigma[cols][:, cols]
            Yj = cp.Variable((k, k), symmetric=True, name=f"Y{j}")
            constraints.append(cp.bmat([[Sj, Wj.T], [Wj, Yj]]) >> 0)
            terms.append(cp.trace(Yj))
    objective = cp.trace(sp.csr_matrix(Q) @ Sigma) + (cp.sum(cp.hstack(terms)) if terms else 0.0) \
        + float(sigma0) ** 2 * float(np.trace(R))
    problem = cp.Problem(cp.Minimize(objective), constraints)
    ent = np.array(entries, int).reshape(-1, 2)
    return StructuredModel(problem, sv, lv, Sigma, L, lyap, terms, mask, tuple(int(v) for v in x_dims),
                           (ent[:, 0], ent[:, 1]), (lr, lc))


def controller_from_block_diagonal(L: np.ndarray, Sigma: np.ndarray, x_dims: Sequence[int]) -> np.ndarray:
    """``K = L Sigma^{-1}`` for block-diagonal ``Sigma``, inverted block by block.

    Only the diagonal blocks of ``Sigma`` are used, so ``K`` has exactly the
    column-block pattern of ``L`` (zeros stay exact zeros).

    >>> import numpy as np
    >>> K = controller_from_block_diagonal(np.array([[2.0, 0.0]]), np.diag([4.0, 1.0]), (1, 1))
    >>> K.tolist()
    [[0.5, 0.0]]
    """
    L = np.asarray(L, float)
    Sigma = np.asarray(Sigma, float)
    xo = _offsets(x_dims)
    K = np.zeros_like(L)
    for j in range(len(x_dims)):
        sl = slice(xo[j], xo[j + 1])
        Sj = 0.5 * (Sigma[sl, sl] + Sigma[sl, sl].T)
        K[:, sl] = np.linalg.solve(Sj, L[:, sl].T).T
    return K


__all__ = ["StructuredModel", "build_structured_sdp", "controller_from_block_diagonal"]
