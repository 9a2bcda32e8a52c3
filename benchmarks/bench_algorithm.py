"""Cost of one localized-gradient step of Algorithm 1 against one exact-gradient step.

    NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_algorithm.py [--n 11]

System: the paper's grid (side ``--n``, default 11, so n = 121 agents), at five
controllers whose closed loops ``A - B K`` take different paths of both sides:

* ``iterate-3`` / ``iterate-50``: ``K`` after 3 / 50 localized steps from 0 (real
  spectrum, not symmetric; the iterates of a localized run);
* ``random``: ``0.03 N(0, 1)`` entries, seed 0 (complex eigenvalues);
* ``zero``: ``K = 0`` (the exactly symmetric ``A``; where every run starts);
* ``optimal``: ``K*`` from the Riccati equation (symmetric up to rounding).

Candidates, timed in the same run and interleaved (every repeat times each
candidate once; the minimum over repeats is reported as CPU time, so that a
loaded machine slows all candidates alike):

* ``exact``: ``lqr.evaluate(system, K)`` with its ``spectral_radius`` (what one
  recorded step of exact projected gradient descent needs);
* ``lqr.gradient``: ``grad C(K)`` alone (the issue's "one exact-gradient step";
  column ``/ grad``);
* ``scipy exact``: the gradient a user would write first, from two
  ``scipy.linalg.solve_discrete_lyapunov`` calls (column ``/ scipy``);
* ``localized kappa=k``: :class:`netlqr_theory.localized.LocalizedGradient`
  (includes the cost, ``rho``, the exact gradient and the per-agent errors it
  also returns).  At ``kappa`` = the diameter (20) it is the exact evaluation;
* ``naive localized``: one Lyapunov solve per agent for ``S_i``
  (``LocalizedGradient._reference``; two repeats only).

The load average is printed with each table: other processes on the machine
slow every candidate, so compare the ratios of one run.

``--old OLD`` (a checkout of earlier code): every candidate's time of the old and of this checkout,
alternately in fresh processes (``--repeats`` runs of each, each run the minimum of ``--inner``
repeats), medians and the ratio new / old per controller and candidate; ``scipy exact`` is the same
code in both and shows the noise of the session.
"""
from __future__ import annotations

import argparse
import os
import sys

from _common import alternate, child_code, cpu_seconds, load_average, median  # noqa: E402  (benchmarks/_common.py)

NEW = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
if child_code(sys.argv):
    sys.path.insert(0, child_code(sys.argv))     # a child of --old runs the code it is given

import numpy as np  # noqa: E402


def controllers(system, which):
    """The benchmark's controllers by name (see the module docstring)."""
    from netlqr_theory import lqr
    from netlqr_theory.localized import LocalizedGradient

    n = system.d_x
    out = {}
    warm = LocalizedGradient(system, 2, np.inf)
    K = np.zeros((system.d_u, n))
    for t in range(1, 51):
        K = K - 0.001 * warm(K)
        if t in (3, 50):
            out[f"iterate-{t}"] = K.copy()
    out["random"] = 0.03 * np.random.default_rng(0).standard_normal((system.d_u, n))
    out["zero"] = np.zeros((system.d_u, n))
    out["optimal"] = lqr.optimal_controller(system).K
    return {k: out[k] for k in which}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=11, help="grid side (default 11: n = 121)")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--kappas", default="2,3,5,10,20")
    ap.add_argument("--controllers", default="iterate-3,iterate-50,random,zero,optimal")
    ap.add_argument("--old", help="a checkout of earlier code: compare old and new in this session")
    ap.add_argument("--runs", type=int, default=3, help="runs of each version with --old (default 3)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--code", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.old:
        compare(args)
        return

    import scipy.linalg as sla

    from netlqr_theory import limit_threads, lqr
    from netlqr_theory.examples import paper_system
    from netlqr_theory.localized import LocalizedGradient

    limit_threads()          # NETLQR_NUM_THREADS (default 1), as the command line does
    try:
        from threadpoolctl import threadpool_info
        blas = ", ".join(f"{i['internal_api']}={i['num_threads']}" for i in threadpool_info())
    except ImportError:  # pragma: no cover
        blas = "unknown"
    print(f"threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS', '(unset: 1)')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')} "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}; BLAS pools: {blas}")
    system = paper_system("grid", n=args.n)
    A, B, Q, R, Psi = system.A, system.B, system.Q, system.R, system.Psi
    kappas = [int(k) for k in args.kappas.split(",")]
    ops = {k: LocalizedGradient(system, k, np.inf) for k in kappas}
    summary = []
    measured: dict[str, dict[str, float]] = {}

    def scipy_gradient(K):
        F = A - B @ K
        P = sla.solve_discrete_lyapunov(F.T, Q + K.T @ R @ K)
        Xi = sla.solve_discrete_lyapunov(F, Psi)
        return 2.0 * ((R + B.T @ P @ B) @ K - B.T @ P @ A) @ Xi

    for label, K in controllers(system, args.controllers.split(",")).items():
        cands = {"exact": lambda: lqr.evaluate(system, K).spectral_radius,
                 "lqr.gradient": lambda: lqr.gradient(system, K),
                 "scipy exact": lambda: scipy_gradient(K)}
        for k, op in ops.items():
            cands[f"localized kappa={k}"] = (lambda op=op: op.evaluate(K))
        for f in cands.values():
            f()
        res = {name: [] for name in cands}
        for _ in range(args.repeats):
            for name, f in cands.items():
                res[name].append(cpu_seconds(f))
        best = {name: min(v) for name, v in res.items()}
        if args.child:
            measured[label] = best
            continue
        naive = min(cpu_seconds(lambda: ops[kappas[0]]._reference(K, 0.0)) for _ in range(2))
        ev = ops[kappas[0]].evaluate(K)
        base, grad, sp = best["exact"], best["lqr.gradient"], best["scipy exact"]
        print(f"\ngrid {args.n}x{args.n} (n = {system.n}), K = {label}: rho(A - BK) = {ev.spectral_radius:.3f}, "
              f"localized method {ev.method}, exact method {lqr.evaluate(system, K).method}; "
              f"load average {load_average()}")
        print(f"{'candidate':<22} {'cpu ms':>9} {'/ exact':>8} {'/ grad':>8} {'/ scipy':>8}")
        for name, c in list(best.items()) + [(f"naive kappa={kappas[0]}", naive)]:
            print(f"{name:<22} {1e3 * c:9.2f} {c / base:8.2f} {c / grad:8.2f} {c / sp:8.2f}")
        trunc = [best[f"localized kappa={k}"] for k in kappas if not ops[k].full_range]
        if trunc:
            summary.append((label, ev.method, min(trunc) / grad, max(trunc) / grad, max(trunc) / sp))
    if args.child:
        import json

        print(json.dumps(measured))
        return
    print("\nlocalized (truncated kappa) per step, range over kappa:")
    print(f"{'K':<12} {'method':<12} {'/ lqr.gradient':>18} {'/ scipy exact':>14}")
    for label, method, lo, hi, hs in summary:
        print(f"{label:<12} {method:<12} {lo:8.2f} - {hi:5.2f}  {hs:13.2f}")


def compare(args) -> None:
    """Every candidate, old and new alternately (see the module docstring)."""
    print(f"threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')} "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; load average at start {load_average()}")
    child = ["--n", str(args.n), "--repeats", str(args.repeats), "--kappas", args.kappas,
             "--controllers", args.controllers]
    runs = alternate(os.path.abspath(__file__), args.old, NEW, child, args.runs)
    print(f"\nbench_algorithm, grid {args.n}x{args.n}, old = {args.old}, new = {NEW}: CPU ms (minimum of "
          f"{args.repeats} repeats per run), median over {args.runs} runs each, alternating; load average at end "
          f"{load_average()}")
    print(f"{'K':<12} {'candidate':<22} {'old':>9} {'new':>9} {'ratio':>7}")
    ratios, controls = [], []
    for label, cands in runs["new"][0].items():
        for name in cands:
            o, n = (median([r[label][name] for r in runs[v]]) for v in ("old", "new"))
            (controls if name == "scipy exact" else ratios).append(n / o)
            print(f"{label:<12} {name:<22} {1e3 * o:9.2f} {1e3 * n:9.2f} {n / o:7.2f}")
    print(f"median ratio new / old: library {median(ratios):.2f} (range {min(ratios):.2f} - {max(ratios):.2f}); "
          f"scipy exact (same code) {median(controls):.2f} (range {min(controls):.2f} - {max(controls):.2f})")


if __name__ == "__main__":
    main()
