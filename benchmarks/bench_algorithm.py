"""Cost of one localized-gradient step of Algorithm 1 against one exact-gradient step.

    NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_algorithm.py [--n 11]

System: the paper's grid (side ``--n``, default 11, so n = 121 agents), at a
non-symmetric closed loop (``K`` after three localized steps from 0) and at
``K = 0`` (symmetric closed loop).  Candidates, timed in the same run and
interleaved (every repeat times each candidate once; the minimum over repeats
is reported, as CPU time and as wall time, so that a loaded machine slows all
candidates alike):

* ``exact``: ``lqr.evaluate(system, K)`` with its ``spectral_radius`` (what one
  step of plain projected gradient descent needs for the run's records);
* ``exact (no rho)``: ``lqr.gradient(system, K)`` (computing ``grad C(K)`` for
  the step: the issue's "one exact-gradient step"; column ``/ grad``);
* ``naive localized``: one Lyapunov solve per agent for ``S_i`` (the per-agent
  method a user would write first; ``LocalizedGradient._reference``, which shares
  one prepared closed-loop solver across the agents);
* ``localized kappa=k``: :class:`netlqr_theory.localized.LocalizedGradient`
  (one eigen-decomposition for all agents; includes the cost, ``rho``, the
  exact gradient and the per-agent errors it also returns).  At ``kappa`` = the
  diameter (20) it is the exact evaluation with ``rho``.

The load average is printed with each table: other processes on the machine
slow every candidate, so compare the ratios of one run.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def _timer(f, cpu: bool) -> float:
    clock = time.process_time if cpu else time.perf_counter
    t = clock()
    f()
    return clock() - t


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=11, help="grid side (default 11: n = 121)")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--kappas", default="2,3,5,10,20")
    args = ap.parse_args()

    from netlqr_theory import lqr
    from netlqr_theory.examples import paper_system
    from netlqr_theory.localized import LocalizedGradient

    try:
        from threadpoolctl import threadpool_info
        blas = ", ".join(f"{i['internal_api']}={i['num_threads']}" for i in threadpool_info())
    except ImportError:  # pragma: no cover
        blas = "unknown"
    print(f"threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS', '(unset: 1)')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')} "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}; BLAS pools: {blas}")
    system = paper_system("grid", n=args.n)
    n = system.n
    kappas = [int(k) for k in args.kappas.split(",")]
    K = np.zeros((n, n))
    warm = LocalizedGradient(system, 2, np.inf)
    for _ in range(3):
        K = K - 0.001 * warm(K)
    for label, KK in (("non-symmetric closed loop (K after 3 steps)", K), ("symmetric closed loop (K = 0)",
                                                                          np.zeros((n, n)))):
        ops = {k: LocalizedGradient(system, k, np.inf) for k in kappas}
        cands = {"exact": lambda: lqr.evaluate(system, KK).spectral_radius,
                 "exact (no rho)": lambda: lqr.gradient(system, KK)}
        for k, op in ops.items():
            cands[f"localized kappa={k}"] = (lambda op=op: op.evaluate(KK))
        for f in cands.values():
            f()
        res = {name: ([], []) for name in cands}
        for _ in range(args.repeats):
            for name, f in cands.items():
                res[name][0].append(_timer(f, True))
                res[name][1].append(_timer(f, False))
        naive_op = ops[kappas[0]]
        naive = [_timer(lambda: naive_op._reference(KK, 0.0), True) for _ in range(2)]
        base = min(res["exact"][0])
        grad = min(res["exact (no rho)"][0])
        print(f"\ngrid {args.n}x{args.n} (n = {n}), {label}; method {ops[kappas[0]].evaluate(KK).method}; "
              f"load average {_load()}")
        print(f"{'candidate':<22} {'cpu ms':>9} {'wall ms':>9} {'/ exact':>8} {'/ grad':>8}")
        for name, (c, w) in res.items():
            print(f"{name:<22} {1e3 * min(c):9.2f} {1e3 * min(w):9.2f} {min(c) / base:8.2f} {min(c) / grad:8.2f}")
        print(f"{'naive localized':<22} {1e3 * min(naive):9.2f} {'':>9} {min(naive) / base:8.2f} "
              f"{min(naive) / grad:8.2f}   "
              f"(kappa={kappas[0]}; {min(naive) / min(res[f'localized kappa={kappas[0]}'][0]):.0f}x the fast one)")


if __name__ == "__main__":
    main()
