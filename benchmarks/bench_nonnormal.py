"""Near-marginal, non-normal closed loops: accuracy and time of the exact gradient, in one run.

    NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_nonnormal.py [--n 300]

Closed loop ``F = A - B K = U (D + N) U^T``: ``U`` a random orthogonal matrix, ``D`` diagonal with
``rho = 0.99999`` and the other eigenvalues uniform in ``[-0.9, 0.99]``, ``N`` strictly upper
triangular ``s N(0, 1) / sqrt(n)`` (``s = 0.5``: mildly non-normal, ``s = 1``: strongly non-normal).
The system has ``n`` agents on the complete graph (``A`` dense), ``B = Q = R = Psi = I`` and
``K = 0.1 N(0, 1)``, so ``A = F + K``.

Gradient ``grad C(K) = 2 (R K - B^T P_K F) Xi_K`` from:

* ``library``: :func:`netlqr_theory.lqr.evaluate` (the solver it chose, and why, are printed:
  ``Evaluation.method``, ``Evaluation.solver_reason``; ``"schur"`` is the library's own
  Bartels-Stewart on the complex Schur form, :func:`netlqr_theory.mateqn._schur_stein`);
* ``doubling``: the doubling solver forced (``LyapunovSolver(F, method="doubling")``, with its
  residual refinement), what the library used before choosing by the power growth;
* ``scipy schur``: two ``scipy.linalg.solve_discrete_lyapunov(..., method="bilinear")`` calls;
* ``slycot``: ``control.dlyap`` (python-control with slycot's ``SB03MD``), if installed;
* the reference: the ``scipy schur`` solutions refined three times with the residual computed in
  ``numpy.longdouble`` (64-bit mantissa) and the correction solved in binary64, then the gradient
  in ``longdouble``.

Printed: wall seconds (one run each) and the relative Frobenius error of the gradient against
the reference, with its ratio to the Schur solver's error.  Load average printed.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
import scipy.linalg as sla
from _common import load_average  # noqa: E402  (benchmarks/_common.py)


def closed_loop(n: int, s: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lam = np.concatenate([[0.99999], rng.uniform(-0.9, 0.99, n - 1)])
    N = np.triu(rng.standard_normal((n, n)), 1) * (s / np.sqrt(n))
    U = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return U @ (np.diag(lam) + N) @ U.T


def reference(F, M, Psi, P0, X0):
    L = np.longdouble
    FL = F.astype(L)

    def refine(X, C, left):
        XL = X.astype(L)
        CL = C.astype(L)
        for _ in range(3):
            R = CL + (FL.T @ XL @ FL if left else FL @ XL @ FL.T) - XL
            XL = XL + sla.solve_discrete_lyapunov(F.T if left else F, R.astype(float), method="bilinear").astype(L)
        return XL
    return refine(P0, M, True), refine(X0, Psi, False)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--scales", default="0.5,1.0")
    args = ap.parse_args()

    from netlqr_theory import lqr, mateqn
    from netlqr_theory.graphs import NetworkGraph
    from netlqr_theory.system import NetworkedSystem

    print(f"threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS', '(unset: 1)')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')} "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}; load average {load_average()}")
    try:
        import control
    except ImportError:  # pragma: no cover
        control = None
    n = args.n
    g = NetworkGraph(n, tuple((i, j) for i in range(n) for j in range(i + 1, n)))
    I = np.eye(n)
    for s in (float(v) for v in args.scales.split(",")):
        F = closed_loop(n, s)
        K = 0.1 * np.random.default_rng(1).standard_normal((n, n))
        system = NetworkedSystem(g, F + K, I, I, I, Psi=I)
        M = I + K.T @ K
        rows = {}

        def grad(P, X):
            return 2.0 * (K - P @ F) @ X

        t = time.perf_counter()
        ev = lqr.evaluate(system, K)
        rows["library"] = (time.perf_counter() - t, ev.gradient, f"{ev.method}: {ev.solver_reason}")
        t = time.perf_counter()
        sol = mateqn.LyapunovSolver(F, method="doubling")
        P, X = sol.solve_left(M), sol.solve_right(I)
        rows["doubling"] = (time.perf_counter() - t, grad(P, X), f"{sol.steps} squarings, growth {sol.growth:.3g}")
        t = time.perf_counter()
        Ps = sla.solve_discrete_lyapunov(F.T, M, method="bilinear")
        Xs = sla.solve_discrete_lyapunov(F, I, method="bilinear")
        rows["scipy schur"] = (time.perf_counter() - t, grad(Ps, Xs), "bilinear + Bartels-Stewart")
        if control is not None:
            try:
                t = time.perf_counter()
                Pc = np.asarray(control.dlyap(F.T, M))
                Xc = np.asarray(control.dlyap(F, I))
                rows["slycot"] = (time.perf_counter() - t, grad(Pc, Xc), "control.dlyap (SB03MD)")
            except Exception as exc:  # noqa: BLE001 - reported, not fatal
                print(f"slycot unavailable: {exc}")
        t = time.perf_counter()
        PL, XL = reference(F, M, I, Ps, Xs)
        L = np.longdouble
        GL = 2 * (K.astype(L) - PL @ F.astype(L)) @ XL
        t_ref = time.perf_counter() - t
        nG = float(np.linalg.norm(GL.astype(float)))
        errs = {k: float(np.linalg.norm((v[1].astype(L) - GL).astype(float))) / nG for k, v in rows.items()}
        rho = float(np.abs(np.linalg.eigvals(F)).max())
        dep = np.linalg.norm(F @ F.T - F.T @ F) / np.linalg.norm(F) ** 2
        print(f"\nn = {n}, s = {s}: rho(F) = {rho:.7f}, ||F F^T - F^T F||_F / ||F||_F^2 = {dep:.2f} "
              f"(reference {t_ref:.1f} s); load {load_average()}")
        print(f"{'solver':<12} {'seconds':>8} {'rel. grad error':>16} {'/ schur error':>14}  note")
        for k, (sec, _, note) in rows.items():
            print(f"{k:<12} {sec:8.3f} {errs[k]:16.3e} {errs[k] / errs['scipy schur']:14.2f}  {note}")


if __name__ == "__main__":
    main()
