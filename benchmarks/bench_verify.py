"""Per-section times of ``netlqr verify --example grid`` (11x11) and of a 50x50 grid system (n = 2,500).

Run:  NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_verify.py [--big]

* 11x11: ``build_report`` with every default section (target: at most 30 s in total); the
  ``bounds`` section is timed on the same context even if it is not registered yet.
* ``--big``: the same on the 50x50 grid (target: at most 10 minutes), with progress on stderr.
* Baseline in the same run (11x11 and 5x5 grids, ``bounds`` smoothness): the restricted Hessian norm
  by Lanczos on closed-form Hessian-vector products (the library) against the dense restricted
  Hessian from central finite differences of the gradient (what a user would write), as a ratio
  baseline / library, with the relative difference of the two norms.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402
from _common import thread_setting  # noqa: E402  (benchmarks/_common.py)


def local_cost_bytes(side: int) -> int:
    """Memory that ``NetworkedSystem`` needs for its ``n`` dense local costs ``Q_i, R_i`` (each ``d x d``)."""
    n = side * side
    return 2 * n * n * n * 8


def available_bytes() -> int:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def verify_timings(side: int, *, progress: bool) -> tuple[dict, float]:
    from netlqr_theory import report as rep
    from netlqr_theory.examples import paper_system

    t0 = time.perf_counter()
    system = paper_system("grid", n=side)
    say = rep.stderr_progress if progress else None
    t_build = time.perf_counter() - t0
    out = rep.build_report(system, progress=say)
    total = time.perf_counter() - t0
    timings = dict(out["timings"])
    timings["(system construction)"] = t_build
    if "bounds" not in out:
        # the section is not registered in report.SECTIONS yet: time it on a fresh context
        ctx = rep.VerifyContext(system, progress=say)
        t1 = time.perf_counter()
        ctx.optimal, ctx.initial
        t2 = time.perf_counter()
        rep.run_section("bounds", ctx)
        timings["bounds (unregistered; own context)"] = time.perf_counter() - t2
        timings["(optimum + K0 for that context)"] = t2 - t1
        total += time.perf_counter() - t1
    return timings, total


def hessian_baseline(side: int, r: float = 2) -> tuple[float, float, float]:
    """(library seconds, baseline seconds, relative difference of the norms)."""
    from netlqr_theory import lqr
    from netlqr_theory.bounds import restricted_hessian_norm
    from netlqr_theory.examples import paper_system

    s = paper_system("grid", n=side)
    rng = np.random.default_rng(0)
    K = 0.01 * np.where(s.mask(r), rng.standard_normal((s.d_u, s.d_x)), 0.0)    # a non-symmetric K
    ev = lqr.evaluate(s, K)
    t0 = time.perf_counter()
    lib = restricted_hessian_norm(s, K, r=r, evaluation=ev).value
    t_lib = time.perf_counter() - t0
    idx = np.flatnonzero(s.mask(r).ravel())
    t0 = time.perf_counter()
    h = 1e-6
    cols = []
    for j in idx:
        D = np.zeros(K.size)
        D[j] = h
        D = D.reshape(K.shape)
        g = (lqr.gradient(s, K + D) - lqr.gradient(s, K - D)) / (2 * h)
        cols.append(g.ravel()[idx])
    H = np.array(cols).T
    base = float(np.abs(np.linalg.eigvalsh(0.5 * (H + H.T))).max())
    t_base = time.perf_counter() - t0
    return t_lib, t_base, abs(lib - base) / base


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--big", action="store_true", help="also run the 50x50 grid (n = 2,500)")
    ap.add_argument("--side", type=int, default=50, help="side of the big grid (default 50)")
    args = ap.parse_args()
    from netlqr_theory import limit_threads

    limit_threads()          # NETLQR_NUM_THREADS (default 1), as the command line does
    print(f"threads: {thread_setting()}")
    for side in (5, 11):
        t_lib, t_base, rel = hessian_baseline(side)
        print(f"restricted Hessian norm, {side}x{side} grid, r = 2: Lanczos+HVP {t_lib:.2f} s, "
              f"finite-difference dense Hessian {t_base:.2f} s, ratio {t_base / t_lib:.1f}x, "
              f"relative difference {rel:.1e}")
    runs = [(11, False)] + ([(args.side, True)] if args.big else [])
    for side, progress in runs:
        need, have = local_cost_bytes(side), available_bytes()
        if have and need > have // 2:
            print(f"\ngrid {side}x{side} (n = {side * side}): skipped -- NetworkedSystem stores the n local costs "
                  f"Q_i, R_i as dense d x d matrices, {need / 2**30:.0f} GiB, more than half of the "
                  f"{have / 2**30:.0f} GiB available")
            continue
        timings, total = verify_timings(side, progress=progress)
        target = 30.0 if side == 11 else 600.0
        print(f"\nnetlqr verify --example grid (grid {side}x{side}, n = {side * side}); target {target:.0f} s")
        print(f"{'section':44s} {'seconds':>9s}")
        for k, v in timings.items():
            print(f"{k:44s} {v:9.2f}")
        print(f"{'total':44s} {total:9.2f}  ({'within' if total <= target else 'OVER'} target)")


if __name__ == "__main__":
    main()
