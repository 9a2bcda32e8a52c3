"""Time and memory of the sparse certified engine against n, and sparse against dense at 2,500 agents.

Run:  NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_scale.py \
          [--sides 50,71,100,141,200,316] [--compare 50] [--optimal] [--spec-rgg 10000] \
          [--widths 50] [--dask 50] [--plot docs/figures]

Each measurement runs in a fresh subprocess (``--one``), so its peak resident memory (``ru_maxrss``)
is its own.  For the paper's grid ``paper_system("grid", n=side)`` built with sparse operators
(:func:`netlqr_theory.sparse.examples.sparse_paper_system`) it times

* ``C(K0)``: :func:`netlqr_theory.sparse.sparse_certified_evaluation` at ``K0 = 0`` with the default
  settings (certified relative accuracy 1e-8 on C, gradient on M^1), and with ``--optimal``
* ``K*``: :func:`netlqr_theory.sparse.optimal.sparse_optimal_controller` (Newton–Kleinman with
  truncation and its certified bracket of ``C(K*)``),

prints the wall time, the peak memory, the certified relative widths and the stored entries, and fits
the log-log slope of time against n over the sizes measured.  ``--compare SIDE`` runs the dense certified
path (``certify.certified_evaluation`` and ``lqr.optimal_controller`` + ``certify.optimal_cost_bracket``)
and the sparse one in one run on the same system, and prints both enclosures, whether they overlap and
the speed ratio.  ``--spec-rgg N`` writes a random geometric system of N agents to a block ``.npz`` spec
and times loading plus certifying it.  ``--widths SIDE`` prints (and with ``--plot`` draws) the certified
widths against the truncation threshold.  ``--dask SIDE`` times one step's local gradients (Algorithm 1,
``kappa = 2``, ``r = 1``) in process and on a local Dask cluster of two worker processes.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from _common import load_average, thread_setting  # noqa: E402


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def one(kind: str, side: int, optimal: bool) -> dict:
    from netlqr_theory.sparse import sparse_certified_evaluation
    from netlqr_theory.sparse.examples import sparse_paper_system
    from netlqr_theory.sparse.optimal import sparse_optimal_controller

    t0 = time.perf_counter()
    system = sparse_paper_system(kind, n=side)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    ev = sparse_certified_evaluation(system, r=1)
    t_c = time.perf_counter() - t0
    out = {"n": system.n, "t_build": t_build, "t_cost": t_c, "cost": [ev.cost.lo, ev.cost.hi],
           "cost_rel_width": ev.cost.rel_width, "grad_radius_F": ev.gradient.radius_F, "nnz_P": ev.P.center.nnz,
           "rho_upper": ev.rho.hi, "threshold": ev.threshold, "reason": ev.reason}
    if optimal:
        t0 = time.perf_counter()
        opt = sparse_optimal_controller(system)
        out.update(t_opt=time.perf_counter() - t0, opt=[opt.bracket.lo, opt.bracket.hi],
                   opt_rel_width=opt.bracket.rel_width, opt_iterations=opt.iterations, nnz_K=opt.K.nnz,
                   opt_reason=opt.reason)
    out["peak_mb"] = _peak_mb()
    return out


def compare(side: int) -> dict:
    from netlqr_theory import lqr
    from netlqr_theory.certify import certified_evaluation, optimal_cost_bracket
    from netlqr_theory.examples import paper_system
    from netlqr_theory.sparse import sparse_certified_evaluation
    from netlqr_theory.sparse.optimal import sparse_optimal_controller

    system = paper_system("grid", n=side)
    t0 = time.perf_counter()
    de = certified_evaluation(system, system.K0)
    t_dc = time.perf_counter() - t0
    t0 = time.perf_counter()
    opt = lqr.optimal_controller(system)
    db = optimal_cost_bracket(system, opt)
    t_do = time.perf_counter() - t0
    t0 = time.perf_counter()
    se = sparse_certified_evaluation(system, system.K0, r=1)
    t_sc = time.perf_counter() - t0
    t0 = time.perf_counter()
    so = sparse_optimal_controller(system)
    t_so = time.perf_counter() - t0

    def ov(a, b):
        return bool(max(a.lo, b.lo) <= min(a.hi, b.hi))

    return {"n": system.n, "dense_cost": [de.cost.lo, de.cost.hi], "sparse_cost": [se.cost.lo, se.cost.hi],
            "cost_overlap": ov(de.cost, se.cost), "stable_both": bool(de.stable and se.stable),
            "t_dense_cost": t_dc, "t_sparse_cost": t_sc, "dense_opt": [db.lo, db.hi], "sparse_opt": [so.bracket.lo,
                                                                                                   so.bracket.hi],
            "opt_overlap": ov(db, so.bracket), "t_dense_opt": t_do, "t_sparse_opt": t_so,
            "ratio_cost": t_dc / t_sc, "ratio_opt": t_do / t_so, "peak_mb": _peak_mb()}


def spec_rgg(n: int) -> dict:
    from netlqr_theory.spec import load_system, save_system
    from netlqr_theory.sparse import sparse_certified_evaluation
    from netlqr_theory.sparse.examples import random_geometric_system
    from netlqr_theory.sparse.optimal import sparse_optimal_controller

    d = tempfile.mkdtemp()
    path = os.path.join(d, "rgg.npz")
    save_system(random_geometric_system(n, seed=0), path)
    t0 = time.perf_counter()
    system = load_system(path)
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    ev = sparse_certified_evaluation(system, r=1)
    t_c = time.perf_counter() - t0
    t0 = time.perf_counter()
    opt = sparse_optimal_controller(system)
    t_o = time.perf_counter() - t0
    return {"n": n, "file_bytes": os.path.getsize(path), "t_load": t_load, "t_cost": t_c,
            "cost_rel_width": ev.cost.rel_width, "t_opt": t_o, "opt_rel_width": opt.bracket.rel_width,
            "peak_mb": _peak_mb()}


def widths(side: int) -> list[dict]:
    import numpy as np

    from netlqr_theory.sparse import SparseSettings, sparse_certified_evaluation
    from netlqr_theory.sparse.examples import sparse_paper_system

    system = sparse_paper_system("grid", n=side)
    rows = []
    for k in range(2, 11):
        th = 10.0 ** -k
        t0 = time.perf_counter()
        ev = sparse_certified_evaluation(system, r=1, settings=SparseSettings(threshold=th, accuracy=math.inf,
                                                                              max_fill=1.0))
        g = float(np.linalg.norm(ev.gradient.center.data))
        rows.append({"threshold": th, "cost_rel_width": ev.cost.rel_width, "P_radius": ev.P.radius,
                     "grad_rel_radius": ev.gradient.radius_F / max(g, 1e-300), "nnz_P": ev.P.center.nnz,
                     "time": time.perf_counter() - t0})
    return rows


def dask_local(side: int) -> dict:
    """One step's local gradients (kappa = 2, r = 1, truncation radius 4) in process and on a local Dask
    cluster of two worker processes (one thread each); the engine's Xi_K is computed once and shared."""
    import numpy as np
    from distributed import LocalCluster

    from netlqr_theory.sparse import sparse_certified_evaluation
    from netlqr_theory.sparse.examples import sparse_paper_system
    from netlqr_theory.sparse.local import LOCAL_SETTINGS, local_localized_gradient

    system = sparse_paper_system("grid", n=side)
    ev = sparse_certified_evaluation(system, settings=LOCAL_SETTINGS, gradient=False)
    t0 = time.perf_counter()
    alone = local_localized_gradient(system, system.K0, 2, 1, radius=4, evaluation=ev)
    t_alone = time.perf_counter() - t0
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        t0 = time.perf_counter()
        on = local_localized_gradient(system, system.K0, 2, 1, radius=4, evaluation=ev,
                                      scheduler=cluster.scheduler_address)
        t_dask = time.perf_counter() - t0
    same = bool((on.h != alone.h).nnz == 0 and np.array_equal(on.errors, alone.errors))
    return {"n": system.n, "t_alone": t_alone, "t_dask": t_dask, "speedup": t_alone / t_dask, "identical": same,
            "max_error": float(alone.errors.max())}


def _sub(args: list[str]) -> dict | list:
    res = subprocess.run([sys.executable, os.path.abspath(__file__), *args], capture_output=True, text=True,
                         check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--sides", default="50,71,100")
    p.add_argument("--optimal", action="store_true")
    p.add_argument("--compare", type=int, default=0)
    p.add_argument("--spec-rgg", type=int, default=0)
    p.add_argument("--widths", type=int, default=0)
    p.add_argument("--dask", type=int, default=0)
    p.add_argument("--plot", default="")
    p.add_argument("--one", nargs=3)
    a = p.parse_args()
    if a.one:
        kind, side, opt = a.one
        print(json.dumps({"compare": lambda: compare(int(side)), "rgg": lambda: spec_rgg(int(side)),
                          "widths": lambda: widths(int(side)), "dask": lambda: dask_local(int(side))}.get(kind, lambda: one(kind, int(side), opt == "1"))()))
        return
    print(f"threads: {thread_setting()}; load average at start: {load_average()}")
    rows = []
    for side in [int(s) for s in a.sides.split(",") if s]:
        r = _sub(["--one", "grid", str(side), "1" if a.optimal else "0"])
        rows.append(r)
        line = (f"grid {side}x{side} (n = {r['n']}): C(K0) {r['t_cost']:.1f} s, rel width {r['cost_rel_width']:.2e}, "
                f"nnz(P) {r['nnz_P']}, rho <= {r['rho_upper']:.4f}")
        if a.optimal:
            line += (f"; K* {r['t_opt']:.1f} s, bracket rel width {r['opt_rel_width']:.2e}, "
                     f"{r['opt_iterations']} Newton steps, nnz(K) {r['nnz_K']}")
        print(line + f"; peak {r['peak_mb']:.0f} MB; load {load_average()}", flush=True)
    if len(rows) >= 2:
        import numpy as np

        n = np.log([r["n"] for r in rows])
        for key in ("t_cost",) + (("t_opt",) if a.optimal else ()):
            slope = np.polyfit(n, np.log([r[key] for r in rows]), 1)[0]
            print(f"log-log slope of {key} against n: {slope:.2f}")
        slope = np.polyfit(n, np.log([r["peak_mb"] for r in rows]), 1)[0]
        print(f"log-log slope of the peak memory against n: {slope:.2f}")
    if a.compare:
        c = _sub(["--one", "compare", str(a.compare), "0"])
        print(f"n = {c['n']}: dense C(K0) {c['dense_cost']} in {c['t_dense_cost']:.1f} s, sparse {c['sparse_cost']} "
              f"in {c['t_sparse_cost']:.1f} s, overlap {c['cost_overlap']}, ratio {c['ratio_cost']:.1f}x")
        print(f"n = {c['n']}: dense C(K*) bracket {c['dense_opt']} in {c['t_dense_opt']:.1f} s, sparse "
              f"{c['sparse_opt']} in {c['t_sparse_opt']:.1f} s, overlap {c['opt_overlap']}, ratio "
              f"{c['ratio_opt']:.1f}x; both stable: {c['stable_both']}; peak {c['peak_mb']:.0f} MB")
    if a.spec_rgg:
        g = _sub(["--one", "rgg", str(a.spec_rgg), "0"])
        print(f"random geometric spec, n = {g['n']} ({g['file_bytes']} bytes): load {g['t_load']:.1f} s, C(K0) "
              f"{g['t_cost']:.1f} s (rel width {g['cost_rel_width']:.2e}), K* {g['t_opt']:.1f} s (bracket rel width "
              f"{g['opt_rel_width']:.2e}); peak {g['peak_mb']:.0f} MB")
    if a.dask:
        d = _sub(["--one", "dask", str(a.dask), "0"])
        print(f"local gradients, n = {d['n']} (kappa 2, r 1, radius 4): in process {d['t_alone']:.1f} s, Dask (2 local "
              f"workers) {d['t_dask']:.1f} s, speed-up {d['speedup']:.2f}x, identical: {d['identical']}, largest "
              f"per-agent error bound {d['max_error']:.2e}")
    wrows = []
    if a.widths:
        wrows = _sub(["--one", "widths", str(a.widths), "0"])
        for w in wrows:
            print(f"threshold {w['threshold']:.0e}: C rel width {w['cost_rel_width']:.2e}, ||P - P~||_2 <= "
                  f"{w['P_radius']:.2e}, grad F radius / ||G~||_F {w['grad_rel_radius']:.2e}, nnz(P) {w['nnz_P']}, "
                  f"{w['time']:.1f} s")
    if a.plot:
        _plot(a.plot, rows, wrows, a.optimal, a.widths)


def _plot(folder: str, rows, wrows, optimal: bool, side: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(folder, exist_ok=True)
    if rows:
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
        n = [r["n"] for r in rows]
        ax[0].loglog(n, [r["t_cost"] for r in rows], "o-", label="certified C(K0)")
        if optimal:
            ax[0].loglog(n, [r["t_opt"] for r in rows], "s-", label="certified C(K*) bracket")
        ax[0].loglog(n, [rows[0]["t_cost"] * x / n[0] for x in n], "k:", label="slope 1")
        ax[0].set_xlabel("agents n")
        ax[0].set_ylabel("wall time [s]")
        ax[0].legend()
        ax[1].loglog(n, [r["peak_mb"] for r in rows], "o-")
        ax[1].set_xlabel("agents n")
        ax[1].set_ylabel("peak memory [MB]")
        fig.suptitle("sparse certified engine, paper grid, one BLAS thread")
        fig.tight_layout()
        fig.savefig(os.path.join(folder, "bench_scale.png"), dpi=110)
    if wrows:
        fig, ax = plt.subplots(figsize=(5, 3.5))
        th = [w["threshold"] for w in wrows]
        ax.loglog(th, [w["cost_rel_width"] for w in wrows], "o-", label="C(K0): relative width")
        ax.loglog(th, [w["grad_rel_radius"] for w in wrows], "s-", label="grad C on M^1: F radius / ||G~||_F")
        ax.loglog(th, [w["P_radius"] for w in wrows], "^-", label="||P - P~||_2 bound")
        ax.set_xlabel("truncation threshold (relative)")
        ax.set_ylabel("certified width")
        ax.set_title(f"grid {side}x{side}, K0 = 0")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(folder, "sparse_widths.png"), dpi=110)


if __name__ == "__main__":
    main()
