"""Cost of certification: certified C(K), grad C(K) and the rho certificate versus the floating evaluation.

Run:  NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_certify.py

For each paper grid system (n = 121 = 11x11 and n = 441 = 21x21 agents) and
controller (K0 = 0, one gradient step K0 - eta grad C(K0) with eta = 1e-3, the DARE optimum K*), it
times

* ``uncertified``: ``lqr.evaluate(system, K)`` (floating P_K, Xi_K, C(K), grad C(K); its
  solver decides stability by a sufficient floating test), the computation a user would
  write; and ``+rho``: the same plus the floating ``spectral_radius`` (one ``eigvals``
  unless the eigh path already has it);
* ``certified``: ``certify.certified_evaluation(system, K)``, which runs the same
  floating evaluation and then proves rho < 1 and encloses C(K) and grad C(K);

and prints the ratios certified / uncertified (best of 40 repeats at n = 121 and 12 at
n = 441, the three timings interleaved round by round in the same run) and the widths obtained: the relative width of the C(K) enclosure, the
spectral-norm radius of the grad C(K) ball next to ||grad C(K)||_2 (at K* the
gradient is rounding noise, so only the radius is meaningful there), and the
certified upper bound of rho next to the floating rho.  The per-system facts (lambda_min(Q),
lambda_min(Psi), proven once per system) are computed before timing and
reported separately.
"""
from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402


def best_of_interleaved(fs, repeat: int) -> tuple[list[float], list[object]]:
    """Best-of-``repeat`` times of each function, the functions run in turn in every round
    (so that a change of machine load hits the baseline and the candidate alike)."""
    best, out = [float("inf")] * len(fs), [None] * len(fs)
    for _ in range(repeat):
        for i, f in enumerate(fs):
            t0 = time.perf_counter()
            out[i] = f()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best, out


def main() -> None:
    from netlqr_theory import limit_threads

    limit_threads()          # NETLQR_NUM_THREADS (default 1), as the command line does
    from netlqr_theory.certify.evaluation import certified_evaluation, system_facts
    from netlqr_theory.examples import paper_system
    from netlqr_theory.lqr import evaluate, optimal_controller

    threads = {k: os.environ.get(k, "unset") for k in ("NETLQR_NUM_THREADS", "OMP_NUM_THREADS",
                                                       "OPENBLAS_NUM_THREADS")}
    print(f"threads: {threads}")
    header = (f"{'system':>10} {'K':>6} {'n':>4} {'uncert s':>9} {'+rho s':>9} {'cert s':>9} {'ratio':>6} "
              f"{'ratio+rho':>9} {'stable':>6} "
              f"{'rho_upper':>10} {'rho_float':>10} {'C relw':>9} {'grad rad':>9} {'|grad|_2':>9} {'facts s':>8}")
    print(header)
    print("-" * len(header))
    for side, repeat in ((11, 40), (21, 12)):
        system = paper_system("grid", n=side)
        t0 = time.perf_counter()
        system_facts(system)
        t_facts = time.perf_counter() - t0
        opt = optimal_controller(system)
        g0 = evaluate(system, system.K0).gradient
        Kpath = system.K0 - 1e-3 * g0                # one gradient step with the paper's eta
        for name, K in (("K0", system.K0), ("K_path", Kpath), ("K*", opt.K)):
            evaluate(system, K)                      # warm up
            certified_evaluation(system, K)
            (t_u, t_r, t_c), (ev, _, ce) = best_of_interleaved(
                (lambda: evaluate(system, K), lambda: evaluate(system, K).spectral_radius,
                 lambda: certified_evaluation(system, K)), repeat)
            gn = float(np.linalg.norm(ev.gradient, 2))
            rho_f = float(getattr(ev, "spectral_radius", float("nan")))
            print(f"{'grid':>6}{side}x{side:<2} {name:>6} {system.n:>4} {t_u:9.4f} {t_r:9.4f} {t_c:9.4f} "
                  f"{t_c / t_u:6.2f} {t_c / t_r:9.2f} "
                  f"{str(ce.stable):>6} {ce.rho.hi:10.6f} {rho_f:10.6f} {ce.cost.rel_width:9.2e} "
                  f"{ce.gradient.radius:9.2e} {gn:9.2e} {t_facts:8.3f}")


if __name__ == "__main__":
    main()
