"""Per-section times of ``netlqr verify --example grid`` (11x11) and of a 50x50 grid system (n = 2,500).

Run:  NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_verify.py [--big]
      ... python benchmarks/bench_verify.py --old OLD [--repeats 5]

* ``--old OLD`` (a checkout of earlier code, e.g. ``git worktree add /tmp/old 5d16347``): the 11x11
  verify of the old and of this checkout alternately in fresh processes (``--repeats`` times each),
  medians of the wall and CPU seconds per section and in total, and the ratio new / old, with the
  thread setting and the load average.  Work that moved between sections (the DARE optimum and the
  enclosures of ``K*`` and ``K0`` were made in ``algorithm`` and ``enclose_report`` before, in
  ``optimal``, ``initial`` and ``certification`` now) is also compared grouped.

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

from _common import alternate, child_code, load_average, median, thread_setting  # noqa: E402  (benchmarks/_common.py)

HERE = os.path.dirname(os.path.abspath(__file__))
NEW = os.path.abspath(os.path.join(HERE, ".."))
sys.path.insert(0, child_code(sys.argv) or NEW)          # a child of --old runs the code it is given

import numpy as np  # noqa: E402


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


def child_timings() -> dict:
    """One 11x11 verify (every default section): wall seconds per section as the report times them, CPU
    seconds per section (each section function wrapped), and the totals with building the system."""
    import time as _time

    from netlqr_theory import limit_threads
    from netlqr_theory import report as rep
    from netlqr_theory.examples import paper_system
    from netlqr_theory.report import build

    limit_threads()
    cpu: dict[str, float] = {}

    def timed(name, fn):
        def run(ctx):
            c = _time.process_time()
            try:
                return fn(ctx)
            finally:
                cpu[name] = _time.process_time() - c
        return run

    build.SECTIONS[:] = [(n, timed(n, f), on, deps) for n, f, on, deps in build.SECTIONS]
    t0, c0 = _time.perf_counter(), _time.process_time()
    out = rep.build_report(paper_system("grid", n=11))
    return {"wall": dict(out["timings"]), "cpu": cpu, "total_wall": _time.perf_counter() - t0,
            "total_cpu": _time.process_time() - c0}


def compare(old: str, repeats: int) -> None:
    """Old and new alternately; medians and ratios (see the module docstring)."""
    print(f"threads: {thread_setting()}; load average at start {load_average()}")
    runs = alternate(os.path.abspath(__file__), old, NEW, [], repeats)
    names = list(dict.fromkeys([k for r in runs["old"] + runs["new"] for k in r["wall"]]))
    rows = [(name, *(_med(runs, v, name) for v in ("old", "new"))) for name in names]
    rows.append(("[everything but decay and bounds]", *(_med(runs, v, None) for v in ("old", "new"))))
    rows.append(("total (with building the system)", *(_med(runs, v, "total") for v in ("old", "new"))))
    print(f"\nnetlqr verify --example grid (11x11), old = {old}, new = {NEW}; medians of {repeats} runs each, "
          f"alternating; load average at end {load_average()}")
    print(f"{'section':40s} {'old wall':>9s} {'new wall':>9s} {'ratio':>6s} {'old cpu':>8s} {'new cpu':>8s} {'ratio':>6s}")
    for name, (ow, oc), (nw, nc) in rows:
        print(f"{name:40s} {_s(ow):>9s} {_s(nw):>9s} {_r(nw, ow):>6s} {_s(oc):>8s} {_s(nc):>8s} {_r(nc, oc):>6s}")


def _med(runs: dict, version: str, name: str | None) -> tuple[float | None, float | None]:
    """Median (wall, cpu) of a section, of the total (``"total"``) or of everything but decay and bounds
    (``None``: the work that moved between the other sections, compared as one)."""
    def one(r: dict, key: str) -> float | None:
        if name == "total":
            return r[f"total_{key}"]
        if name is None:
            return r[f"total_{key}"] - r[key].get("decay", 0.0) - r[key].get("bounds", 0.0)
        return r[key].get(name)
    out = []
    for key in ("wall", "cpu"):
        vals = [v for v in (one(r, key) for r in runs[version]) if v is not None]
        out.append(median(vals) if vals else None)
    return out[0], out[1]


def _s(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def _r(new: float | None, old: float | None) -> str:
    return "-" if not new or not old or old < 0.005 else f"{new / old:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--big", action="store_true", help="also run the 50x50 grid (n = 2,500)")
    ap.add_argument("--side", type=int, default=50, help="side of the big grid (default 50)")
    ap.add_argument("--old", help="a checkout of earlier code: compare old and new in this session")
    ap.add_argument("--repeats", type=int, default=5, help="runs of each version with --old (default 5)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--code", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        import json

        print(json.dumps(child_timings()))
        return
    if args.old:
        compare(args.old, args.repeats)
        return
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
