"""Building a system (every check) against solving it (``optimal_controller``), in one run.

    NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_system.py [--agents 100]

System: ``--agents`` agents (default 100) with 5 states and 1 input each (``d_x = 500``) on the
complete graph, so ``A`` is dense; ``A`` is ``N(0, 1)`` scaled to ``rho(A) = 1.2`` (about a third
of its eigenvalues outside the unit circle), ``B`` block diagonal with ``N(0, 1)`` 5x1 blocks
(not of full row rank, so the stabilizability test has to run), ``Q = I``, ``R = I``, ``Psi = I``.
A second variant has the singular ``Q = C^T C`` (``C`` the first 3 states of every agent), so the
detectability test runs too.

Timed (wall seconds; every candidate once per repeat, interleaved; minimum over repeats):

* ``build``: ``NetworkedSystem(...)`` with every check (stabilizability of ``(A, B)`` on the
  unstable modes only: an ordered Schur form and a staircase);
* ``build (no stab. test)``: the same with ``check_stabilizable=False``;
* ``optimal_controller``: the DARE and the exact evaluation of ``K*`` (the target's unit);
* ``old test``: the previous stabilizability test (one SVD of ``[A - lambda I, B]`` per
  eigenvalue with ``|lambda| >= 1``), once, for the record (``--old`` to include it).

The ratio ``build / optimal_controller`` is the target (at most 0.5).  Load average printed.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
from _common import load_average  # noqa: E402  (benchmarks/_common.py)


def _wall(f) -> float:
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def data(agents: int, seed: int = 0):
    from netlqr_theory.graphs import NetworkGraph

    rng = np.random.default_rng(seed)
    dx = 5 * agents
    g = NetworkGraph(agents, tuple((i, j) for i in range(agents) for j in range(i + 1, agents)))
    A = rng.standard_normal((dx, dx))
    A *= 1.2 / np.abs(np.linalg.eigvals(A)).max()
    B = np.zeros((dx, agents))
    for i in range(agents):
        B[5 * i:5 * i + 5, i] = rng.standard_normal(5)
    sel = np.concatenate([np.arange(5 * i, 5 * i + 3) for i in range(agents)])
    C = np.eye(dx)[sel]
    return g, A, B, np.eye(dx), C.T @ C, np.eye(agents), np.eye(dx)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--agents", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--old", action="store_true", help="also time the previous per-eigenvalue SVD test once")
    args = ap.parse_args()

    from netlqr_theory import lqr
    from netlqr_theory.system import NetworkedSystem, _pbh_each_eigenvalue

    print(f"threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS', '(unset: 1)')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')} "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}; load average {load_average()}")
    g, A, B, Q, Qpsd, R, Psi = data(args.agents)
    sd, ud = (5,) * args.agents, (1,) * args.agents
    unstable = int(np.count_nonzero(np.abs(np.linalg.eigvals(A)) >= 1))
    print(f"d_x = {A.shape[0]}, d_u = {B.shape[1]}, eigenvalues with |lambda| >= 1: {unstable}")

    def build(Qm, check=True):
        return NetworkedSystem(g, A, B, Qm, R, Psi=Psi, state_dims=sd, input_dims=ud, check_stabilizable=check)

    sys_pd, sys_psd = build(Q), build(Qpsd)
    cands = {
        "build (Q = I)": lambda: build(Q),
        "build (Q = I, no stab. test)": lambda: build(Q, False),
        "build (Q = C^T C, singular)": lambda: build(Qpsd),
        "optimal_controller (Q = I)": lambda: lqr.optimal_controller(sys_pd),
        "optimal_controller (Q = C^T C)": lambda: lqr.optimal_controller(sys_psd),
    }
    res = {k: [] for k in cands}
    for _ in range(args.repeats):
        for k, f in cands.items():
            res[k].append(_wall(f))
    best = {k: min(v) for k, v in res.items()}
    for k, v in best.items():
        print(f"{k:<34} {v:8.3f} s")
    print(f"build / optimal_controller: Q = I {best['build (Q = I)'] / best['optimal_controller (Q = I)']:.3f}, "
          f"Q = C^T C {best['build (Q = C^T C, singular)'] / best['optimal_controller (Q = C^T C)']:.3f} "
          f"(target <= 0.5)")
    if args.old:
        scale = max(np.linalg.norm(np.hstack([A, B]), 2), 1.0)
        t_old = _wall(lambda: _pbh_each_eigenvalue(A, B, 1e-9 * scale))
        print(f"old stabilizability test (one SVD per unstable eigenvalue): {t_old:.3f} s "
              f"({t_old / best['optimal_controller (Q = I)']:.2f} x optimal_controller)")
    print(f"load average at the end {load_average()}")


if __name__ == "__main__":
    main()
