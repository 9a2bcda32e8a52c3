"""Benchmark: ``netlqr_theory.gradient`` against the naive formula a user would write.

The baseline is two calls of ``scipy.linalg.solve_discrete_lyapunov`` and the
formula ``2 [(R + B^T P B) K - B^T P A] Xi``.  Both run in the same process,
interleaved, on one BLAS thread (the ``--threads`` section compares 1 and 2).

Systems (K0 = 0, B = Q = R = I, Psi = 0.5 I, the paper's recipe):

* symmetric, paper-like: A = 0.9^m * adjacency of the line (99, 1000 nodes)
  or grid (11x11, 21x21) -- the closed loop stays symmetric along the whole
  gradient path from K0 = 0;
* non-symmetric: A uniform in [-1, 1] on the pattern of M^1 of a grid
  (9x11, 11x11, 21x21, 25x40), scaled to rho(A) = 0.9, seeded.

Each is measured at K0 and at gradient-descent iterates t = 1 and t = 10
(eta = 0.001, the paper's step); at n = 1000 the baseline runs once per point.

Run:  python benchmarks/bench_gradient.py            (about 2 minutes on an idle core)
      python benchmarks/bench_gradient.py --sizes 99,121 --no-threads
      python benchmarks/bench_gradient.py --old OLD [--repeats 3] [--sizes 99,121,441]

``--old OLD`` (a checkout of earlier code): the table's library times of the old and of this checkout,
alternately in fresh processes, medians over ``--repeats`` runs, the ratio new / old per row; the
baseline (scipy, the same code in both) shows the noise of the session.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

from _common import alternate, child_code, load_average, median  # noqa: E402  (benchmarks/_common.py)

NEW = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, child_code(sys.argv) or NEW)   # run from a checkout (a child of --old: the code it is given)

for _v in ("NETLQR_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402
from threadpoolctl import threadpool_info, threadpool_limits  # noqa: E402

import netlqr_theory as nt  # noqa: E402
from netlqr_theory import lqr  # noqa: E402
from netlqr_theory.examples import scaled_adjacency  # noqa: E402
from netlqr_theory.graphs import grid, line  # noqa: E402
from netlqr_theory.system import NetworkedSystem  # noqa: E402

ETA = 0.001
SYMMETRIC = {99: ("line:99", lambda: line(99)), 121: ("grid:11x11", lambda: grid(11, 11)),
             441: ("grid:21x21", lambda: grid(21, 21)), 1000: ("line:1000", lambda: line(1000))}
NONSYM = {99: (9, 11), 121: (11, 11), 441: (21, 21), 1000: (25, 40)}


def naive_gradient(system: NetworkedSystem, K: np.ndarray) -> np.ndarray:
    """What a user would write: two scipy Lyapunov solves and the formula."""
    A, B, Q, R, Psi = system.A, system.B, system.Q, system.R, system.Psi
    F = A - B @ K
    P = sla.solve_discrete_lyapunov(F.T, Q + K.T @ R @ K)
    Xi = sla.solve_discrete_lyapunov(F, Psi)
    return 2 * ((R + B.T @ P @ B) @ K - B.T @ P @ A) @ Xi


def _build(g, A, name):
    I = np.eye(g.n)
    return NetworkedSystem(g, A, I, I, I, Psi=0.5 * I, name=name)


def paper_like(n: int):
    name, make = SYMMETRIC[n]
    g = make()
    A, _ = scaled_adjacency(g)
    return _build(g, A, f"paper-like {name}")


def nonsymmetric(n: int, seed: int = 0, rho: float = 0.9):
    rows, cols = NONSYM[n]
    g = grid(rows, cols)
    rng = np.random.default_rng(seed)
    A = rng.uniform(-1.0, 1.0, (g.n, g.n)) * g.within(1)
    A *= rho / np.abs(np.linalg.eigvals(A)).max()
    return _build(g, A, f"random M^1 grid:{rows}x{cols}")


#: Timer of the table: CPU time of this process (one BLAS thread, so it is the compute time; the
#: shared machine's load changes wall times by factors of several).  ``--wall`` switches to wall time.
CLOCK = time.process_time


def best_of(f, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = CLOCK()
        f()
        best = min(best, CLOCK() - t0)
    return best



def interleaved(f_fast, f_naive, repeats: int) -> tuple[float, float]:
    """Best-of times, alternating the two so that a change of machine load hits both."""
    tf = tn = float("inf")
    for _ in range(repeats):
        tf = min(tf, best_of(f_fast, 3))
        tn = min(tn, best_of(f_naive, 1))
    return tf, tn


def iterates(system: NetworkedSystem, ts: list[int]) -> list[tuple[int, np.ndarray]]:
    out, K = [], system.K0.copy()
    for t in range(max(ts) + 1):
        if t in ts:
            out.append((t, K.copy()))
        K = K - ETA * nt.gradient(system, K)
    return out


def run_table(sizes: list[int]) -> list[dict]:
    rows = []
    print(f"{'system':<26}{'n':>6}{'t':>4}  {'method':<9}{'fast [ms]':>11}{'naive [ms]':>12}{'ratio':>8}"
          f"{'max rel diff':>14}{'err fast':>10}{'err naive':>11}")
    for n in sizes:
        for system in (paper_like(n), nonsymmetric(n)):
            big = n >= 1000
            reps = 1 if big else (2 if n > 300 else 5)
            for t, K in iterates(system, [0, 1] if big else [0, 1, 10]):
                G = nt.gradient(system, K)
                G0 = naive_gradient(system, K)
                diff = float(np.abs(G - G0).max() / np.abs(G0).max())
                ef = en = float("nan")
                if n <= 121:
                    Gr = lqr.reference_gradient(system, K)
                    ef, en = (float(np.abs(X - Gr).max() / np.abs(Gr).max()) for X in (G, G0))
                if big:   # the baseline once
                    tf = best_of(lambda: nt.gradient(system, K), 2)
                    tn = best_of(lambda: naive_gradient(system, K), 1)
                else:
                    tf, tn = interleaved(lambda: nt.gradient(system, K), lambda: naive_gradient(system, K), reps)
                method = lqr.closed_loop_solver(system, K).method
                rows.append(dict(system=system.name, n=n, t=t, method=method, fast=tf, naive=tn, diff=diff))
                print(f"{system.name:<26}{n:>6}{t:>4}  {method:<9}{tf * 1e3:>11.2f}{tn * 1e3:>12.1f}"
                      f"{tn / tf:>8.1f}{diff:>14.1e}{ef:>10.1e}{en:>11.1e}", flush=True)
    return rows


def run_threads(sizes: list[int]) -> None:
    global CLOCK
    CLOCK = time.perf_counter       # threads: wall time is the point
    print("\nBLAS threads: netlqr_theory.gradient, best-of wall time [ms] with 1 and 2 threads per pool")
    print(f"{'system':<26}{'n':>6}{'1 thread':>11}{'2 threads':>11}{'2/1':>7}")
    for n in sizes:
        for system in (paper_like(n), nonsymmetric(n)):
            K = iterates(system, [1])[0][1]
            res = []
            for k in (1, 2):
                with threadpool_limits(limits=k, user_api="blas"):
                    nt.gradient(system, K)
                    res.append(best_of(lambda: nt.gradient(system, K), 2 if n >= 1000 else 7))
            print(f"{system.name:<26}{n:>6}{res[0] * 1e3:>11.2f}{res[1] * 1e3:>11.2f}{res[1] / res[0]:>7.2f}",
                  flush=True)


def run_loop(n: int = 121, steps: int = 200) -> None:
    print(f"\nGradient descent loop (eta = {ETA}): {steps} steps, per-step time and the 4000-step estimate")
    for system in (paper_like(n), nonsymmetric(n)):
        K = system.K0.copy()
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            K = K - ETA * nt.gradient(system, K)
        dt, dc = (time.perf_counter() - t0) / steps, (time.process_time() - c0) / steps
        print(f"  {system.name:<26} n={n}: {dc * 1e3:.2f} ms/step CPU ({dt * 1e3:.2f} wall), "
              f"4000 steps = {4000 * dc:.1f} s CPU")


def compare(old: str, sizes: list[int], repeats: int) -> None:
    """The library and baseline times of the table, old and new alternately (see the module docstring)."""
    print(f"threads: {', '.join(f'{v}={os.environ.get(v)}' for v in ('NETLQR_NUM_THREADS', 'OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS'))}; "
          f"load average at start {load_average()}")
    runs = alternate(os.path.abspath(__file__), old, NEW, ["--sizes", ",".join(map(str, sizes))], repeats)
    keys = [(r["system"], r["n"], r["t"]) for r in runs["new"][0]]
    print(f"\nbench_gradient, old = {old}, new = {NEW}: CPU ms, best of each run, median over {repeats} runs "
          f"each, alternating; load average at end {load_average()}")
    print(f"{'system':<26}{'n':>6}{'t':>4}{'old':>9}{'new':>9}{'ratio':>7}{'scipy old':>11}{'scipy new':>11}{'ratio':>7}")
    ratios, controls = [], []
    for c, (name, n, t) in enumerate(keys):
        m = {v: (median([r[c]["fast"] for r in runs[v]]), median([r[c]["naive"] for r in runs[v]]))
             for v in ("old", "new")}
        ratios.append(m["new"][0] / m["old"][0])
        controls.append(m["new"][1] / m["old"][1])
        print(f"{name:<26}{n:>6}{t:>4}{1e3 * m['old'][0]:>9.2f}{1e3 * m['new'][0]:>9.2f}{ratios[-1]:>7.2f}"
              f"{1e3 * m['old'][1]:>11.1f}{1e3 * m['new'][1]:>11.1f}{controls[-1]:>7.2f}")
    print(f"median ratio new / old: library {median(ratios):.2f} (range {min(ratios):.2f} - {max(ratios):.2f}); "
          f"scipy baseline (same code) {median(controls):.2f} (range {min(controls):.2f} - {max(controls):.2f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="99,121,441,1000")
    ap.add_argument("--no-threads", action="store_true", help="skip the 1-vs-2 thread comparison")
    ap.add_argument("--wall", action="store_true", help="time the table by wall clock instead of CPU time")
    ap.add_argument("--old", help="a checkout of earlier code: compare old and new in this session")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each version with --old (default 3)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--code", help=argparse.SUPPRESS)
    args = ap.parse_args()
    global CLOCK
    if args.wall:
        CLOCK = time.perf_counter
    sizes = [int(s) for s in args.sizes.split(",")]
    threadpool_limits(limits=1, user_api="blas")
    if args.old:
        compare(args.old, sizes, args.repeats)
        return
    if args.child:
        import json

        rows = run_table(sizes)
        print(json.dumps([{k: r[k] for k in ("system", "n", "t", "fast", "naive")} for r in rows]))
        return
    pools = [(p["internal_api"], p["num_threads"]) for p in threadpool_info() if p["user_api"] == "blas"]
    print(f"netlqr-theory {nt.__version__}, numpy {np.__version__}, scipy {__import__('scipy').__version__}; "
          f"BLAS pools (api, threads): {pools}; os.cpu_count() = {os.cpu_count()}")
    print(f"load average at start: {os.getloadavg()[0]:.2f}\n")
    print(f"times: best of several, {'wall clock' if args.wall else 'process CPU time'}; 'max rel diff' = "
          f"max|G - G_naive| / max|G_naive|; 'err' = the same against an extended-precision reference (n <= 121)")
    rows = run_table(sizes)
    for label, sym in (("symmetric", True), ("non-symmetric", False)):
        rs = [r for r in rows if (r["method"] == "eigh") == sym]
        if rs:
            print(f"min ratio, {label} closed loops: {min(r['naive'] / r['fast'] for r in rs):.1f}; "
                  f"max rel diff {max(r['diff'] for r in rs):.1e}")
    run_loop()
    if not args.no_threads:
        run_threads([s for s in sizes if s in (121, 1000)] or sizes[:1])
    print(f"\nload average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
