"""Stabilizability and detectability of ``(A, B, Q)``: the unstable modes that no input reaches
or no cost sees.

``(A, B)`` is stabilizable exactly when every eigenvalue of ``A`` with ``|lambda| >= 1`` is
controllable (PBH: ``[A - lambda I, B]`` has full row rank), and ``(Q^{1/2}, A)`` is detectable
exactly when every such eigenvalue is observable through ``Q^{1/2}``.  Only the unstable modes are
tested: an ordered real Schur form of ``A`` (:func:`schur_split`) isolates them, and the
orthogonal controllability staircase decides the reduced pair; the per-eigenvalue PBH test
(:func:`pbh_each_eigenvalue`) remains the fallback when LAPACK cannot reorder the Schur form.
:class:`netlqr_theory.system.NetworkedSystem` runs these tests at construction; every public name
here is also importable from :mod:`netlqr_theory.system`.

Examples
--------
>>> import numpy as np
>>> A = np.diag([1.5, 0.5, 2.0]); B = np.array([[1.0], [1.0], [0.0]])
>>> uncontrollable_modes(A, B)                 # 2.0 is unstable and not actuated
[(2+0j)]
"""
from __future__ import annotations

import numpy as np

from .blocks import BlockPartition


#: Eigenvalues with ``|lambda| >= 1 - UNSTABLE_MARGIN`` count as "unstable" in the stabilizability and
#: detectability tests.
UNSTABLE_MARGIN = 1e-12


def schur_split(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, int] | None:
    """``(T, Z, s)``: the real Schur form ``A = Z T Z^T`` with the ``s`` eigenvalues of modulus
    ``< 1 - UNSTABLE_MARGIN`` first, or ``None`` if LAPACK could not reorder (then the
    per-eigenvalue test is used).

    With ``Z = [Z1, Z2]``: every left eigenvector of ``A`` for an eigenvalue of the trailing block
    ``T22 = T[s:, s:]`` is ``Z2 y`` with ``y^H T22 = lambda y^H`` (:func:`uncontrollable_modes`);
    :func:`_unstable_first` reorders the same form so that the unstable block leads, whose columns
    of ``Z`` then span the right invariant subspace (:func:`unobservable_modes`)."""
    import scipy.linalg as sla

    thr = (1.0 - UNSTABLE_MARGIN) ** 2
    try:
        T, Z, sdim = sla.schur(A, output="real", sort=lambda re, im: re * re + im * im < thr)
    except (ValueError, np.linalg.LinAlgError):
        return None
    return T, Z, int(sdim)


def _unstable_first(split: tuple[np.ndarray, np.ndarray, int]) -> tuple[np.ndarray, np.ndarray] | None:
    """From :func:`schur_split`'s form, ``(T11, Z1)`` with the unstable block first (LAPACK ``dtrsen``):
    ``A Z1 = Z1 T11``, so every right eigenvector of an unstable eigenvalue is ``Z1 y``, ``T11 y = lambda y``."""
    from scipy.linalg import lapack

    T, Z, s = split
    d = T.shape[0]
    k = d - s
    if k == 0 or s == 0:
        return T[:k, :k] if s else T, Z[:, :k] if s else Z
    select = np.zeros(d, dtype=np.int32)
    select[s:] = 1
    ts, qs, _, _, m, _, _, info = lapack.dtrsen(select, T, Z, job="N")
    if info != 0 or m != k:
        return None
    return ts[:k, :k], qs[:, :k]


def _uncontrollable_part(A: np.ndarray, B: np.ndarray, tol: float) -> np.ndarray:
    """A square matrix whose eigenvalues are the uncontrollable modes of ``(A, B)`` (``(0, 0)`` if none).

    The orthogonal controllability staircase (Van Dooren 1981; SLICOT ``AB01ND`` computes the
    same form): the range of ``B`` (its singular values above ``tol``) is rotated to the leading
    coordinates by a Householder basis, ``Q^T A Q = [[A11, A12], [A21, A22]]``, and the pair
    ``(A22, A21)`` -- whose uncontrollable modes are those of ``(A, B)`` -- is treated the same
    way until its input matrix has rank 0 (then ``A22`` is the uncontrollable part) or fills
    the remaining state.  Each step costs ``O(k^2 r)`` (``k`` states left, ``r`` the rank found).
    """
    from scipy.linalg import lapack

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    while True:
        k = A.shape[0]
        if k == 0 or B.size == 0:
            return A
        U, sv, _ = np.linalg.svd(B, full_matrices=False)
        r = int(np.count_nonzero(sv > tol))
        if r == 0:
            return A
        if r >= k:
            return np.zeros((0, 0))
        qr, tau, _, info = lapack.dgeqrf(np.asfortranarray(U[:, :r]))
        lw = max(1, 64 * k)
        QtA, _, info1 = lapack.dormqr("L", "T", qr, tau, np.asfortranarray(A), lw)
        QtAQ, _, info2 = lapack.dormqr("R", "N", qr, tau, QtA, lw)
        if info or info1 or info2:         # pragma: no cover - LAPACK argument errors only
            raise RuntimeError("LAPACK dgeqrf/dormqr failed in the controllability staircase")
        B = QtAQ[r:, :r]
        A = QtAQ[r:, r:]


def _stability_tol(A: np.ndarray, B: np.ndarray, rtol: float) -> float:
    """``rtol * max(||[A, B]||_2, 1)`` (the largest eigenvalue of ``A A^T + B B^T`` only)."""
    import scipy.linalg as sla

    d = A.shape[0]
    G = A @ A.T + B @ B.T
    return rtol * max(float(np.sqrt(max(sla.eigvalsh(G, subset_by_index=[d - 1, d - 1])[0], 0.0))), 1.0)


def _modes_of(part: np.ndarray) -> list[complex]:
    if part.shape[0] == 0:
        return []
    return [complex(v) for v in sorted(np.linalg.eigvals(part), key=lambda z: -abs(z))]


def _unstable_uncontrollable(A: np.ndarray, B: np.ndarray, rtol: float, split=None) -> list[complex]:
    """Eigenvalues of ``A`` with ``|lambda| >= 1 - UNSTABLE_MARGIN`` that are uncontrollable from ``B``.

    The test runs on the unstable subspace only: with the ordered real Schur form of
    :func:`schur_split`, the left eigenvectors of those eigenvalues are ``Z2 y``, so they
    are uncontrollable for ``(A, B)`` exactly when they are for ``(T22, Z2^T B)``, which
    :func:`_uncontrollable_part` decides (rank tolerance ``rtol * ||[A, B]||_2``).  One Schur
    decomposition of ``A`` and ``O(k^3)`` for ``k`` unstable modes in all, instead of one SVD of the
    ``d x (d + m)`` matrix ``[A - lambda I, B]`` per unstable eigenvalue (which remains the fallback
    when LAPACK cannot reorder the Schur form).
    """
    if A.shape[0] == 0:
        return []
    tol = _stability_tol(A, B, rtol)
    split = schur_split(A) if split is None else split
    if split is None:
        return pbh_each_eigenvalue(A, B, tol)
    T, Z, s = split
    if s == A.shape[0]:
        return []
    return _modes_of(_uncontrollable_part(T[s:, s:], Z[:, s:].T @ B, tol))


def pbh_each_eigenvalue(A: np.ndarray, B: np.ndarray, tol: float) -> list[complex]:
    """The PBH rank test ``s_min([A - lambda I, B]) <= tol`` at every eigenvalue with ``|lambda| >= 1 - margin``."""
    lam = np.linalg.eigvals(A)
    out = []
    for l in lam[np.abs(lam) >= 1 - UNSTABLE_MARGIN]:
        Mx = np.hstack([A - l * np.eye(A.shape[0]), B])
        s = np.linalg.svd(Mx, compute_uv=False)
        if s[-1] <= tol:
            out.append(complex(l))
    return out


def uncontrollable_modes(A: np.ndarray, B: np.ndarray, *, rtol: float = 1e-9,
                         part: BlockPartition | None = None, split=None) -> list[complex]:
    """Eigenvalues of ``A`` with ``|lambda| >= 1`` that are not controllable from ``B`` (PBH), largest first.

    ``(A, B)`` is stabilizable exactly when the list is empty.  Only the unstable modes are
    tested: an ordered real Schur form of ``A`` gives an orthonormal basis of the subspace that
    holds their left eigenvectors, and the orthogonal controllability staircase of the reduced
    pair finds its uncontrollable part (:func:`_unstable_uncontrollable`; rank decisions with
    tolerance ``rtol * ||[A, B]||_2``).

    With a block partition and a block-diagonal ``B`` whose diagonal blocks all
    have full row rank, ``[A - lambda I, B]`` has full row rank for every
    ``lambda`` and no decomposition is needed.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.diag([1.5, 0.5, 2.0]); B = np.array([[1.0], [1.0], [0.0]])
    >>> uncontrollable_modes(A, B)                 # 2.0 is unstable and not actuated; 0.5 is stable
    [(2+0j)]
    """
    if part is not None and blocks_full_row_rank(B, part, rtol):
        return []
    return _unstable_uncontrollable(np.asarray(A, float), np.asarray(B, float), rtol, split)


def unobservable_modes(A: np.ndarray, Q: np.ndarray, *, rtol: float = 1e-9, split=None) -> list[complex]:
    """Eigenvalues of ``A`` with ``|lambda| >= 1`` not observable through ``Q^{1/2}`` (PBH), largest first.

    ``(Q^{1/2}, A)`` is detectable exactly when the list is empty.  A mode is unobservable when
    ``Q v = 0`` for an eigenvector ``v`` (``A v = lambda v``); by duality these are the uncontrollable
    unstable modes of ``(A^T, Q^{1/2})`` (:func:`uncontrollable_modes`), with ``Q^{1/2}`` from the
    symmetric eigendecomposition of ``Q`` (eigenvalues below ``d eps ||Q||`` count as 0).

    Examples
    --------
    >>> import numpy as np
    >>> A = np.diag([1.2, 0.5]); Q = np.diag([0.0, 1.0])
    >>> unobservable_modes(A, Q)                   # the unstable state 1.2 costs nothing
    [(1.2+0j)]
    """
    A = np.asarray(A, float)
    Q = np.asarray(Q, float)
    lam, U = np.linalg.eigh(0.5 * (Q + Q.T))
    top = float(np.abs(lam).max()) if lam.size else 0.0
    keep = lam > Q.shape[0] * np.finfo(float).eps * max(top, np.finfo(float).tiny)
    C_t = U[:, keep] * np.sqrt(lam[keep])                      # Q^{1/2} restricted to its range: Q = C_t C_t^T
    if A.shape[0] == 0:
        return []
    split = schur_split(A) if split is None else split
    lead = _unstable_first(split) if split is not None else None
    tol = _stability_tol(A.T, C_t, rtol)
    if lead is None:
        return pbh_each_eigenvalue(A.T, C_t, tol)
    T11, Z1 = lead
    # right eigenvectors Z1 y (T11 y = lambda y) with C Z1 y = 0: the uncontrollable modes of (T11^T, Z1^T C^T)
    return _modes_of(_uncontrollable_part(T11.T, Z1.T @ C_t, tol))


def blocks_full_row_rank(B: np.ndarray, part: BlockPartition, rtol: float) -> bool:
    scale = max(float(np.abs(B).max()), np.finfo(float).tiny)
    for i in range(part.n):
        blk = B[part.x_slice(i), part.u_slice(i)]
        if blk.shape[0] > blk.shape[1]:
            return False
        sv = np.linalg.svd(blk, compute_uv=False)
        if sv[-1] <= rtol * scale:
            return False
    return True


__all__ = ["UNSTABLE_MARGIN", "schur_split", "pbh_each_eigenvalue", "blocks_full_row_rank",
           "uncontrollable_modes", "unobservable_modes"]
