"""The system's operators as sparse arrays, and the proven per-system facts the sparse engine needs.

A :class:`~netlqr_theory.system.NetworkedSystem` holding dense matrices is converted once (the
stored binary64 numbers, so nothing changes); one holding sparse operators is used as it is.
Nothing of size ``d_x^2`` is formed here.

Facts (rigorous, outward rounded): a Gershgorin lower bound of ``lambda_min(Q)`` and of
``lambda_min(R)`` (``R`` block diagonal: Gershgorin on each block's rows), an upper bound of the
nuclear norm ``||Psi||_*`` (``tr Psi`` when Gershgorin proves ``Psi >= 0``, else the sum of the
column 2-norms, since ``Psi = sum_j (Psi e_j) e_j^T``), and ``sigma0^2 tr R``.
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..certify.enclosure import Enclosure, add_down, add_up, mul_down, mul_up
from ..certify.fast import gamma, inflate
from ..system import NetworkedSystem
from .matrices import abs_norm2_upper, as_csr


@dataclass(frozen=True, eq=False)
class SparseData:
    """The exact system matrices as CSR arrays with proven facts (see the module docstring)."""

    A: sp.csr_array
    B: sp.csr_array
    Bt: sp.csr_array
    Q: sp.csr_array
    R: sp.csr_array
    Psi: sp.csr_array
    q_lower: float          # lambda_min(Q) >= q_lower (may be -inf)
    r_lower: float          # lambda_min(R) >= r_lower
    psi_nuclear: float      # ||Psi||_* <= psi_nuclear
    noise: Enclosure        # sigma0^2 tr R
    b_abs2: float           # || |B| ||_2 upper bound


_CACHE: dict[int, SparseData] = {}


def gershgorin_lower(X: sp.csr_array) -> float:
    """A proven lower bound of ``lambda_min`` of the symmetric ``X``: ``min_i (x_ii - sum_{j != i} |x_ij|)``."""
    if X.shape[0] == 0:
        return math.inf
    d = X.diagonal()
    absX = abs(X)
    rows = np.asarray(absX.sum(axis=1)).ravel() - np.abs(d)      # off-diagonal absolute row sums
    m = int(np.diff(X.indptr).max()) if X.nnz else 1
    rows_up = inflate(np.maximum(rows, 0.0) + np.abs(d) * 2 * gamma(m + 2), m + 2)
    low = np.nextafter(d - rows_up, -np.inf)
    return float(low.min())


def sparse_data(system: NetworkedSystem) -> SparseData:
    """The :class:`SparseData` of ``system`` (cached for the system's lifetime)."""
    key = id(system)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    A, B, Q, R, Psi = (as_csr(getattr(system, k)) for k in ("A", "B", "Q", "R", "Psi"))
    Bt = sp.csr_array(B.T)
    q_lo = gershgorin_lower(Q)
    r_lo = gershgorin_lower(R)
    psi_lo = gershgorin_lower(Psi)
    diag = Psi.diagonal()
    if psi_lo >= 0:
        nuc = float(inflate(float(np.sum(np.abs(diag))), diag.size + 1))
    else:
        cols = np.bincount(Psi.indices, weights=Psi.data ** 2, minlength=Psi.shape[1])
        m = int(np.bincount(Psi.indices, minlength=Psi.shape[1]).max(initial=1))
        nuc = float(inflate(float(np.sum(np.sqrt(inflate(cols, m + 1)))), 2 * Psi.shape[1] + 2))
    s0 = float(system.sigma0)
    rd = R.diagonal()
    tr = float(np.sum(rd))
    e = float(inflate(float(np.sum(np.abs(rd))), rd.size + 1)) * gamma(rd.size + 1)
    s2lo, s2hi = (mul_down(s0, s0), mul_up(s0, s0)) if s0 else (0.0, 0.0)
    trlo, trhi = add_down(tr, -e), add_up(tr, e)
    noise = Enclosure.from_bounds(mul_down(s2lo, trlo) if trlo >= 0 else mul_down(s2hi, trlo),
                                  mul_up(s2hi, trhi) if trhi >= 0 else mul_up(s2lo, trhi),
                                  estimate=s0 * s0 * tr, method="exact")
    data = SparseData(A, B, Bt, Q, R, Psi, q_lo, r_lo, nuc, noise, abs_norm2_upper(B))
    _CACHE[key] = data
    weakref.finalize(system, _CACHE.pop, key, None)
    return data


__all__ = ["SparseData", "sparse_data", "gershgorin_lower"]
