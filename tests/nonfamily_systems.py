"""Systems outside the paper's graph families, for the tests of the verdicts, the headline and the
exponential-decay sources (built here, each for one rule).

* :func:`line40`: 40 agents on a path given by its edges (no family), ``A = 0.3 (I + adjacency)``,
  ``K0 = 0``: Lemma 2's interaction fails without the self-loop walks' count being an issue for the
  loop-free count (``0.3 (1/rho + rho) <= 1`` at ``rho = 1/3``) but the measured per-hop decay is
  slower (about 0.44), so a rate from loop-free walks is too optimistic.
* :func:`singular_q`: 6 agents on a ring with a chord, state dimensions 2 and 1, an unstable open loop,
  a singular detectable ``Q`` and a stabilizing ``K0`` in ``M^2``.
* :func:`noisy_ring`: 10 agents on a ring with a chord, ``sigma0 = 0.2`` (finite ``L_i``), for given
  ED constants that the measured errors contradict.
"""
from __future__ import annotations

import numpy as np

from netlqr_theory.graphs import NetworkGraph
from netlqr_theory.system import NetworkedSystem


def _path_edges(n: int) -> list[tuple[int, int]]:
    return [(i, i + 1) for i in range(n - 1)]


def line40(n: int = 40, a: float = 0.3, sigma0: float = 0.2) -> NetworkedSystem:
    g = NetworkGraph(n, _path_edges(n))
    A = a * (np.eye(n) + g.adjacency)
    return NetworkedSystem(g, A=A, B=np.eye(n), Q=np.eye(n), R=np.eye(n), Psi=0.5 * np.eye(n), sigma0=sigma0,
                           K0=np.zeros((n, n)), name=f"path{n}-A{a:g}(I+adj)")


def _ring_chord(n: int) -> NetworkGraph:
    return NetworkGraph(n, [(i, (i + 1) % n) for i in range(n)] + [(0, n // 2)])


def singular_q(seed: int = 3) -> NetworkedSystem:
    from netlqr_theory import stabilizing_controller

    rng = np.random.default_rng(seed)
    n = 6
    g = _ring_chord(n)
    sx = [2, 1, 2, 1, 2, 1]
    off = np.cumsum([0, *sx])
    dx = int(off[-1])
    A = np.zeros((dx, dx))
    for i in range(n):
        for j in range(n):
            if i == j or g.adjacency[i, j]:
                A[off[i]:off[i + 1], off[j]:off[j + 1]] = rng.normal(scale=0.4, size=(sx[i], sx[j]))
    A *= 1.1 / max(abs(np.linalg.eigvals(A)))            # unstable open loop: rho(A) = 1.1
    B = np.zeros((dx, n))
    for i in range(n):
        B[off[i]:off[i + 1], i] = 1.0
    q = np.ones(dx)
    q[[1, 4, 7]] = 0.0                                      # singular Q; detectable through the other states
    s = NetworkedSystem(g, A=A, B=B, Q=np.diag(q), R=np.eye(n), Psi=0.5 * np.eye(dx), sigma0=0.1,
                        state_dims=sx, input_dims=[1] * n, name="ring6-singular-Q")
    return s.with_(K0=stabilizing_controller(s, 2).K)


def noisy_ring(n: int = 10, sigma0: float = 0.2) -> NetworkedSystem:
    g = _ring_chord(n)
    A = 0.25 * (np.eye(n) + g.adjacency)
    return NetworkedSystem(g, A=A, B=np.eye(n), Q=np.eye(n), R=np.eye(n), Psi=0.5 * np.eye(n), sigma0=sigma0,
                           K0=np.zeros((n, n)), name=f"ring{n}-chord")
