"""Exact all-pairs walk counts |W^t_{i->j}(r)| on the 21x21 grid, r = 1, 2, 3 and every t = 0..40.

Run:  NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_walks.py

Compared in the same run (ratio = baseline time / library time):

* ``library``: ``walks.iter_walk_counts(grid, r, 40)``, which yields the exact
  matrix A_r^t for every t (sparse products on base-2^B limbs);
* ``library + fmpz_mat``: the same, converting every matrix to a ``flint.fmpz_mat``
  (what ``walk_count_matrix`` returns);
* ``fmpz_mat powers``: the exact baseline a user would write with python-flint,
  ``P = P * A`` for t = 1..40;
* ``numpy object``: Python-int matrix powers with numpy object arrays (``P @ A``),
  timed on 2 products and extrapolated to 40 (marked ``*``);
* ``networkx``: ``nx.number_of_walks(G_r, t)``, timed at t = 40 and multiplied by 40
  (marked ``*``; int64: it wraps past 2^63, and the number of wrong entries at t = 40
  is printed).

All exact routes are checked to agree at t = 10, 20, 30, 40 (outside the timings).

``--scale``: the walk part of ``decay.lemma2_check`` at the decay section's sizes
(issue #7): on the 30x30 and 50x50 grids, ``r = 1`` (the range of K0 = 0 is taken as 1)
and ``r = diameter`` (the range of K_star: G(r) is complete), a cold all-pairs
``walk_profile`` (t <= 20, kappa <= 20), the Grid row checked with ``check_bound``
(t >= 0 and t >= 1) and ``tightest_constants`` with the check of its point.
"""
from __future__ import annotations

import os
import sys
import time
import timeit

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


TMAX = 40


def timed(f, repeat: int = 1):
    """(best wall time over ``repeat`` runs, the result of the last run)."""
    times = timeit.repeat(f, number=1, repeat=repeat)
    return min(times), f() if repeat > 1 else None


def main() -> None:
    import flint
    import networkx as nx

    from netlqr_theory import limit_threads
    from netlqr_theory.graphs import grid
    from netlqr_theory.walks import iter_walk_counts

    limit_threads()          # NETLQR_NUM_THREADS (default 1), as the command line does
    g = grid(21, 21)
    print(f"threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS', '1 (default)')}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
          f"python-flint {flint.__version__}, networkx {nx.__version__}")
    print(f"graph {g.describe()} (n = {g.n}), all pairs, t = 0..{TMAX}")
    head = f"{'r':>2} {'max bits':>8} {'library':>9} {'+fmpz_mat':>10} {'fmpz powers':>12} {'ratio':>7} " \
           f"{'numpy obj':>10} {'ratio':>8} {'networkx':>9} {'nx wrong@40':>12}"
    print(head)
    total_lib = 0.0
    for r in (1, 2, 3):
        A_np = g.expanded(r).adjacency
        A = flint.fmpz_mat(A_np.tolist())

        def lib():
            last = None
            for w in iter_walk_counts(g, r, TMAX):
                last = w
            return last

        def lib_fmpz():
            return [w.to_fmpz_mat() for w in iter_walk_counts(g, r, TMAX)]

        def fmpz_powers():
            P = flint.fmpz_mat(g.n, g.n, [int(i == j) for i in range(g.n) for j in range(g.n)])
            keep = {}
            for t in range(1, TMAX + 1):
                P = P * A
                if t % 10 == 0:
                    keep[t] = P
            return keep

        t_lib, last = timed(lib, 3)
        t0 = time.perf_counter()
        mats = lib_fmpz()
        t_lib_fmpz = time.perf_counter() - t0
        t0 = time.perf_counter()
        keep = fmpz_powers()
        t_fmpz = time.perf_counter() - t0
        for t in (10, 20, 30, 40):
            assert mats[t] == keep[t], f"mismatch at r={r}, t={t}"

        Aobj = A_np.astype(object)
        P = Aobj.copy()
        t0 = time.perf_counter()
        for _ in range(2):
            P = P @ Aobj
        t_obj = (time.perf_counter() - t0) / 2 * (TMAX - 1)
        assert all(int(P[i, 0]) == int(mats[3][i, 0]) for i in range(g.n))

        G = nx.from_numpy_array(A_np)
        t0 = time.perf_counter()
        nxw = nx.number_of_walks(G, TMAX)
        t_nx = (time.perf_counter() - t0) * TMAX
        exact40 = mats[TMAX]
        wrong = sum(1 for i in range(g.n) for j in range(g.n) if nxw[i][j] != int(exact40[i, j]))
        bits = max(int(v).bit_length() for v in last.column(g.n // 2))
        total_lib += t_lib
        print(f"{r:>2} {bits:>8} {t_lib:>8.3f}s {t_lib_fmpz:>9.3f}s {t_fmpz:>11.3f}s {t_fmpz / t_lib:>6.1f}x "
              f"{t_obj:>9.1f}s* {t_obj / t_lib:>7.0f}x {t_nx:>8.1f}s* {wrong:>11}")
    print(f"library total for r = 1, 2, 3: {total_lib:.3f} s (target: under 2 s)")
    print("* numpy obj: extrapolated from 2 products of 441x441 Python-int matrices; "
          "networkx: one call at t = 40, times 40")

    from netlqr_theory.walks import table_rows

    t0 = time.perf_counter()
    table_rows()
    print(f"netlqr table walks (paper sizes, r = 1, t, kappa <= 20, with tightest constants): "
          f"{time.perf_counter() - t0:.2f} s")


def scale() -> None:
    from netlqr_theory import limit_threads, walks
    from netlqr_theory.graphs import grid
    from netlqr_theory.walks import check as walk_check
    from netlqr_theory.walks.counts import product_plan

    limit_threads()          # NETLQR_NUM_THREADS (default 1), as the command line does
    print(f"{'graph':>12} {'r':>3} {'plan':>10} {'profile':>8} {'checks':>7} {'tightest':>9} {'total':>7}  verdict")
    for side in (30, 50):
        g = grid(side, side)
        for r in (1, 2 * side - 2):
            walk_check.clear_caches()
            C, D, rho = walks.paper_constants_exact(g)
            t0 = time.perf_counter()
            prof = walks.walk_profile(g, r, tmax=20, kappamax=20)
            t1 = time.perf_counter()
            res = walks.check_bound(g, r, C, D, rho, tmax=20, kappamax=20)
            walks.check_bound(g, r, C, D, rho, tmax=20, kappamax=20, tmin=1)
            t2 = time.perf_counter()
            tc = walks.tightest_constants(g, r, tmax=20, kappamax=20)
            walks.check_bound(g, r, *min(tc.front, key=lambda c: (c[1], c[2])), tmax=20, kappamax=20)
            t3 = time.perf_counter()
            src = "all sources" if prof.sources is None else f"{len(prof.sources)} of {g.n} sources"
            print(f"{g.describe():>12} {r:>3} {product_plan(g, r).kind:>10} {t1 - t0:>7.2f}s {t2 - t1:>6.2f}s "
                  f"{t3 - t2:>8.2f}s {t3 - t0:>6.2f}s  {res.verdict} ({len(res.violations)} cells, {src})")


if __name__ == "__main__":
    if "--scale" in sys.argv[1:]:
        scale()
    else:
        main()
