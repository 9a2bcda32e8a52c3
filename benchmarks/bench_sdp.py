"""SDP routes: solve time and peak memory per size, and the largest size each route solves in 60 s.

Every solve runs in an isolated worker (``netlqr_theory.sdp.routes.solve_isolated``) under an
address-space cap, so an out-of-memory ends the worker, not this script.  Sizes: line systems of
the paper's construction for n = 30, 60, 99; the 11x11 grid (n = 121), the binary tree of depth 6
(n = 127) and the 21x21 grid (n = 441).  The baseline is what a user would write: the same
covariance-form cvxpy model solved with ``prob.solve(solver="CLARABEL")`` and default settings.

    NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_sdp.py
    ... python benchmarks/bench_sdp.py --largest          # also search the largest n per route (slow)
    ... python benchmarks/bench_sdp.py --structured       # structured SDP on the paper systems, r = 1..5

The machine is shared: run the heavy parts once.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

CENTRAL = ("clarabel-covariance", "clarabel-value", "scs-covariance", "scs-value")


def system_of_size(n: int):
    from netlqr_theory.examples import paper_system

    if n == 121:
        return "grid 11x11", paper_system("grid", n=11)
    if n == 441:
        return "grid 21x21", paper_system("grid", n=21)
    if n == 127:
        return "tree 2^7-1", paper_system("tree", n=6)
    return f"line {n}", paper_system("line", n=n)


def baseline_child(n: int) -> None:
    """Child process: the naive solve, printing JSON (time, peak RSS, exact cost error)."""
    import numpy as np

    from netlqr_theory.lqr import cost, optimal_controller
    from netlqr_theory.sdp.covariance import build_covariance_sdp

    _, s = system_of_size(n)
    t0 = time.perf_counter()
    m = build_covariance_sdp(s.A, s.B, s.Q, s.R, s.Psi)
    m.problem.solve(solver="CLARABEL")
    wall = time.perf_counter() - t0
    K = m.L.value @ np.linalg.inv(m.Sigma.value)
    c_opt = optimal_controller(s).cost
    print(json.dumps({"wall": wall, "status": m.problem.status,
                      "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                      "rel_err": (cost(s, K) - c_opt) / c_opt}))


def run_baseline(n: int, cap_mb: float, time_limit: float) -> dict:
    limit = int(cap_mb * 1024 * 1024)
    try:
        p = subprocess.run([sys.executable, __file__, "--baseline-child", str(n)], capture_output=True, text=True,
                           preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)),
                           timeout=time_limit * 3)
    except subprocess.TimeoutExpired:
        return {"status": "time_limit"}
    if p.returncode != 0:
        return {"status": f"failed (code {p.returncode})"}
    return json.loads(p.stdout.strip().splitlines()[-1])


def run_route(route: str, n: int, cap_mb: float, time_limit: float) -> dict:
    from netlqr_theory.lqr import optimal_controller
    from netlqr_theory.sdp import estimate, sdp_controller

    name, s = system_of_size(n)
    est = estimate(route, d_x=s.d_x, d_u=s.d_u)
    res = sdp_controller(s, route=route, time_limit=time_limit, memory_limit_mb=cap_mb, isolate=True)
    c_opt = optimal_controller(s).cost
    rel = (res.cost - c_opt) / c_opt if res.cost < float("inf") else float("inf")
    return {"route": route, "n": n, "system": name, "status": res.status, "wall": res.solve_time,
            "solver_time": res.solver_time, "peak_mb": res.peak_memory_mb, "rel_err": rel,
            "est_s": est.seconds, "est_mb": est.memory_mb, "message": res.message}


def fmt(x, spec=".3g"):
    if x is None:
        return "-"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def print_rows(rows: list[dict]) -> None:
    print(f"{'route':22s} {'n':>5s} {'system':12s} {'status':18s} {'wall s':>8s} {'solver s':>9s} "
          f"{'peak MB':>8s} {'est s':>8s} {'est MB':>8s} {'rel cost err':>12s}")
    for r in rows:
        print(f"{r['route']:22s} {r['n']:5d} {r['system']:12s} {r['status']:18s} {fmt(r['wall']):>8s} "
              f"{fmt(r['solver_time']):>9s} {fmt(r['peak_mb'], '.0f'):>8s} {fmt(r['est_s']):>8s} "
              f"{fmt(r['est_mb'], '.0f'):>8s} {fmt(r['rel_err'], '.1e'):>12s}")
        sys.stdout.flush()


def largest(route: str, cap_mb: float, time_limit: float, start: int, stop: int) -> tuple[int | None, list]:
    """Bisection on line systems: the largest n in [start, stop] with status optimal within the budget."""
    rows = []
    lo, hi = None, None
    n = start
    while True:
        r = run_route(route, n, cap_mb, time_limit)
        r["system"] = f"line {n}"
        rows.append(r)
        ok = r["status"] == "optimal" and r["wall"] is not None and r["wall"] <= time_limit
        if ok:
            lo = n
        else:
            hi = n
        if lo is not None and hi is not None and hi - lo <= max(2, lo // 20):
            break
        if hi is None:
            if n >= stop:
                break
            n = min(stop, int(n * 1.25) + 1)
        elif lo is None:
            if n <= 10:
                break
            n = max(10, int(n / 1.25))
        else:
            n = (lo + hi) // 2
    return lo, rows


def structured_table(time_limit: float, cap_mb: float) -> None:
    from netlqr_theory.examples import paper_system
    from netlqr_theory.lqr import optimal_controller
    from netlqr_theory.sdp import structured_sdp_controller

    print("\nstructured SDP on the paper systems (isolated, budget %g s)" % time_limit)
    print(f"{'system':8s} {'r':>2s} {'route':20s} {'status':16s} {'wall s':>8s} {'peak MB':>8s} {'rel gap':>10s}")
    for kind in ("line", "cycle", "tree", "grid"):
        s = paper_system(kind)
        c = optimal_controller(s).cost
        for r in (1, 2, 3, 5):
            for route in ("clarabel-structured", "scs-structured"):
                res = structured_sdp_controller(s, r, route=route, time_limit=time_limit, memory_limit_mb=cap_mb,
                                                isolate=True)
                gap = (res.cost - c) / c if res.cost < float("inf") else float("inf")
                print(f"{kind:8s} {r:2d} {route:20s} {res.status:16s} {fmt(res.solve_time):>8s} "
                      f"{fmt(res.peak_memory_mb, '.0f'):>8s} {fmt(gap, '.2e'):>10s}")
                sys.stdout.flush()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="30,60,99,121,441")
    ap.add_argument("--routes", default=",".join(CENTRAL))
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--memory-mb", type=float, default=4096.0)
    ap.add_argument("--largest", action="store_true")
    ap.add_argument("--structured", action="store_true")
    ap.add_argument("--no-table", action="store_true")
    ap.add_argument("--baseline-child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    from netlqr_theory import limit_threads

    limit_threads()          # NETLQR_NUM_THREADS (default 1), as the command line does
    if args.baseline_child is not None:
        baseline_child(args.baseline_child)
        return
    print(f"load average {os.getloadavg()}; threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS', '(unset: 1)')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')} "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; memory cap {args.memory_mb:.0f} MB; "
          f"budget {args.time_limit:g} s")
    sizes = [int(v) for v in args.sizes.split(",") if v]
    routes = [r for r in args.routes.split(",") if r]
    if not args.no_table:
        base = run_baseline(30, args.memory_mb, args.time_limit)
        print(f"baseline (cvxpy covariance model, prob.solve(solver='CLARABEL') defaults), line 30: {base}")
        rows = []
        for n in sizes:
            for route in routes:
                rows.append(run_route(route, n, args.memory_mb, args.time_limit))
                print_rows(rows[-1:])
        if base.get("wall"):
            for r in rows:
                if r["n"] == 30 and r["status"] == "optimal":
                    print(f"  n=30 {r['route']}: baseline wall / route wall = {base['wall'] / r['wall']:.2f}")
    if args.largest:
        start = {"clarabel-covariance": 40, "clarabel-value": 52, "scs-covariance": 170, "scs-value": 200}
        for route in routes:
            n, rows = largest(route, args.memory_mb, args.time_limit, start.get(route, 50), 1500)
            print_rows(rows)
            print(f"largest n solved within {args.time_limit:g} s by {route}: {n}")
    if args.structured:
        structured_table(args.time_limit, args.memory_mb)


if __name__ == "__main__":
    main()
