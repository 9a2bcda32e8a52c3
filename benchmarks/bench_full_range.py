"""Algorithm 1 at kappa >= diameter: one step against one ``lqr.gradient`` plus projection.

    NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_full_range.py

When ``kappa`` reaches the diameter the localized estimator is the exact projected
gradient (an identity), and :class:`netlqr_theory.localized.LocalizedGradient`
short-circuits to :func:`netlqr_theory.lqr.evaluate` (method ``"exact:<lqr method>"``).
Candidates, timed at the same iterate, interleaved, minimum CPU time over repeats:

* ``grad+proj``: ``system.project(lqr.gradient(system, K), r)``, the target's baseline;
* ``estimator``: ``LocalizedGradient(system, diameter, r).evaluate(K)`` (``h``, the cost,
  ``P``, ``Xi``, the exact and projected gradients, the per-agent errors; ``rho`` not read);
* ``est+rho``: the same plus its ``spectral_radius`` (one ``eigvals`` after ``lqr``'s doubling);
* ``step``: ``evaluate(K, rho=True).spectral_radius``, what one recorded step of
  :func:`netlqr_theory.algorithm.run_algorithm` computes (``rho(A - B K(t))`` is recorded): for a
  non-symmetric closed loop the real eigenbasis, which gives ``rho`` with ``P``, ``Xi`` and the
  gradient (method ``"exact:eig*"``), because ``est+rho`` was measured slower;
* ``old step``: what the evaluator did before the shortcut for a non-symmetric closed loop
  (the real eigenbasis of ``A - B K`` and the spectral products, ``_RealEigenbasis.of`` +
  ``_spectral``; ``rho`` from the same decomposition);
* ``eigvals``: ``numpy.linalg.eigvals(A - B K)`` alone (the price of ``rho`` off the eigh path);
* ``run step``: one step of :func:`netlqr_theory.algorithm.run_algorithm` itself from the iterate,
  ``record_rho=False`` (``rho`` only at ``K(0)`` and the last iterate): the CPU time of ``T = 11``
  minus that of ``T = 1``, divided by 10 (``step_size_check=None``, ``optimal`` given);
* ``run step+rho``: the same with ``record_rho=True`` (the default: ``rho`` at every iterate).

Iterates: the r-sweep of the figure (line, n = 99, kappa = diameter = 98, r = 2 and 10) at
t = 30 and 300 steps of ``eta = 0.001`` from ``K = 0``; the 11x11 grid (kappa = r = 20) at a
random ``K`` (``0.03 N(0, 1)``, complex spectrum) and after 50 localized steps.
The load average is printed: other processes slow every candidate; compare ratios of one run.
"""
from __future__ import annotations

import argparse
import os

import numpy as np
from _common import cpu_seconds, load_average  # noqa: E402  (benchmarks/_common.py)


def cases():
    from netlqr_theory.examples import paper_system
    from netlqr_theory.localized import LocalizedGradient

    out = []
    line = paper_system("line")
    diam = line.graph.diameter
    for r in (2, 10):
        op = LocalizedGradient(line, diam, r)
        K = np.zeros((line.d_u, line.d_x))
        for t in range(301):
            if t in (30, 300):
                out.append((f"line r={r} t={t}", line, r, K.copy()))
            K = K - 0.001 * op.evaluate(K).localized
    grid = paper_system("grid", n=11)
    out.append(("grid random", grid, np.inf, 0.03 * np.random.default_rng(0).standard_normal((121, 121))))
    warm = LocalizedGradient(grid, 2, np.inf)
    K = np.zeros((121, 121))
    for _ in range(50):
        K = K - 0.001 * warm(K)
    out.append(("grid iterate-50", grid, np.inf, K))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=25)
    args = ap.parse_args()

    from netlqr_theory import lqr
    from netlqr_theory.algorithm import run_algorithm
    from netlqr_theory.localized import LocalizedGradient, _RealEigenbasis

    print(f"threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS', '(unset: 1)')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')} "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}; load average {load_average()}")
    print(f"{'case':<18} {'rho':>6} {'method':<15} {'grad+proj':>9} {'estimator':>9} {'est+rho':>7} {'step':>7} "
          f"{'old step':>8} {'eigvals':>7} {'run':>6} {'run+rho':>7} | {'est/g':>6} {'e+r/g':>6} {'step/g':>6} "
          f"{'old/g':>6} {'step/old':>8} {'run/g':>6} {'run+rho/g':>9}")
    for label, system, r, K in cases():
        op = LocalizedGradient(system, system.graph.diameter, r)
        F = system.A - system.B @ K

        def old():
            eb = _RealEigenbasis.of(F)
            return op._spectral(K, F, eb).spectral_radius

        opt = lqr.optimal_controller(system)

        def run(T, rec):
            return run_algorithm(system, kappa=system.graph.diameter, r=r, eta=1e-4, T=T, K0=K,
                                 step_size_check=None, optimal=opt, record_rho=rec)

        cands = {"grad+proj": lambda: system.project(lqr.gradient(system, K), r),
                 "estimator": lambda: op.evaluate(K),
                 "est+rho": lambda: op.evaluate(K).spectral_radius,
                 "step": lambda: op.evaluate(K, rho=True).spectral_radius,
                 "old step": old,
                 "eigvals": lambda: np.linalg.eigvals(F),
                 "run 1": lambda: run(1, False), "run 11": lambda: run(11, False),
                 "run+rho 1": lambda: run(1, True), "run+rho 11": lambda: run(11, True)}
        for f in cands.values():
            f()
        res = {k: [] for k in cands}
        for _ in range(args.repeats):
            for k, f in cands.items():
                res[k].append(cpu_seconds(f))
        b = {k: 1e3 * min(v) for k, v in res.items()}
        b["run step"] = (b["run 11"] - b["run 1"]) / 10
        b["run step+rho"] = (b["run+rho 11"] - b["run+rho 1"]) / 10
        ev = op.evaluate(K)
        g = b["grad+proj"]
        print(f"{label:<18} {ev.spectral_radius:6.3f} {ev.method:<15} {g:9.2f} {b['estimator']:9.2f} {b['est+rho']:7.2f} "
              f"{b['step']:7.2f} {b['old step']:8.2f} {b['eigvals']:7.2f} {b['run step']:6.2f} {b['run step+rho']:7.2f} | "
              f"{b['estimator'] / g:6.2f} {b['est+rho'] / g:6.2f} {b['step'] / g:6.2f} {b['old step'] / g:6.2f} "
              f"{b['step'] / b['old step']:8.2f} {b['run step'] / g:6.2f} {b['run step+rho'] / g:9.2f}")
    print(f"(CPU ms, minimum of {args.repeats} interleaved repeats; load average at the end {load_average()})")


if __name__ == "__main__":
    main()
