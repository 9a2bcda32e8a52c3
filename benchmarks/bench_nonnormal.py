"""Near-marginal, non-normal closed loops: accuracy and time of the exact gradient, against a certified
reference, every solver given the same input.

    NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_nonnormal.py [--n 300]

Closed loop ``F = U (D + N) U^T``: ``U`` a random orthogonal matrix, ``D`` diagonal with ``rho = 0.99999``
and the other eigenvalues uniform in ``[-0.9, 0.99]``, ``N`` strictly upper triangular
``s N(0, 1) / sqrt(n)`` (``s = 0.5``: mildly non-normal, ``s = 1``: strongly non-normal).  The system has
``n`` agents on the complete graph, ``A = F``, ``B = Q = R = Psi = I`` and ``K = 0``: every solver gets the
same matrix ``F`` (with ``K != 0`` the library would form ``fl(A - K)``, one rounding away from the ``F``
another solver is handed, and on this closed loop one rounding of ``F`` moves the solution by more than
the errors ranked).  The gradient is ``grad C(0) = -2 P F X`` with ``P = I + F^T P F`` and
``X = I + F X F^T``.

Candidates:

* ``library``: :func:`netlqr_theory.lqr.evaluate` (the solver it chose and why are printed);
* ``doubling``: the doubling solver forced (``LyapunovSolver(F, method="doubling")``);
* ``scipy schur``: two ``scipy.linalg.solve_discrete_lyapunov(..., method="bilinear")`` calls;
* ``slycot``: ``control.dlyap`` (python-control with slycot's ``SB03MD``), if installed;
* ``long double``: the previous reference of this benchmark (scipy's solutions refined three times with
  the residual in ``numpy.longdouble``), now ranked like the others.

The reference is certified with python-flint ``arb`` balls at 256 bits: ``P`` and ``X`` are refined
(residual in ``arb``, correction from scipy in binary64) until the residual stops falling; then
``||P - P*||_2 <= delta ||P||_2 / (1 - delta)`` with ``delta = ||R_P||_F`` (the residual enclosed in
``arb``), valid once ``P`` is certified positive definite (so ``rho(F) < 1`` by Lyapunov's theorem;
:func:`_error_bound`).  The gradient's certified error bound
follows; the benchmark refuses to rank (exit status 1) unless that bound is below 1e-3 times the
smallest error it ranks.  Printed: wall seconds (one run each), the relative Frobenius error of each
gradient against the reference, and the reference's certified bound.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import scipy.linalg as sla
from _common import load_average  # noqa: E402  (benchmarks/_common.py)

PREC = 256


def closed_loop(n: int, s: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lam = np.concatenate([[0.99999], rng.uniform(-0.9, 0.99, n - 1)])
    N = np.triu(rng.standard_normal((n, n)), 1) * (s / np.sqrt(n))
    U = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return U @ (np.diag(lam) + N) @ U.T


def longdouble_reference(F: np.ndarray, P0: np.ndarray, X0: np.ndarray) -> np.ndarray:
    """The benchmark's previous reference: three refinements with the residual in numpy.longdouble."""
    L = np.longdouble
    FL, I = F.astype(L), np.eye(F.shape[0], dtype=L)

    def refine(X, left):
        XL = X.astype(L)
        for _ in range(3):
            R = I + (FL.T @ XL @ FL if left else FL @ XL @ FL.T) - XL
            XL = XL + sla.solve_discrete_lyapunov(F.T if left else F, R.astype(float), method="bilinear").astype(L)
        return XL
    PL, XL = refine(P0, True), refine(X0, False)
    return (-2 * PL @ FL @ XL).astype(float)


# ----------------------------------------------------------------- the certified reference
def _mid(M) -> np.ndarray:
    return np.array([[float(M[i, j].mid()) for j in range(M.ncols())] for i in range(M.nrows())])


def _fro_upper(M) -> float:
    """A certified upper bound of the Frobenius norm of an arb or acb matrix."""
    import flint

    s = flint.arb(0)
    for i in range(M.nrows()):
        for j in range(M.ncols()):
            s += abs(M[i, j]).upper() ** 2      # a ball around 0 would make sqrt undefined: square the upper bound
    return float(s.sqrt().upper())


def _refine(F: np.ndarray, Fa, left: bool, X0: np.ndarray, C: np.ndarray, steps: int = 12):
    """X = C + F^T X F (left) or X = C + F X F^T, refined in arb (kept symmetric); returns the arb matrix
    and its residual R = C + F^T X F - X (an arb matrix)."""
    import flint

    I = flint.arb_mat(C.tolist())
    Ft = Fa.transpose()
    X = flint.arb_mat((0.5 * (X0 + X0.T)).tolist())
    last = np.inf
    for _ in range(steps):
        R = I + (Ft * X * Fa if left else Fa * X * Ft) - X
        r = _fro_upper(R)
        if r >= 0.5 * last:           # the residual stopped falling: the arithmetic's floor
            break
        last = r
        D = sla.solve_discrete_lyapunov(F.T if left else F, _mid(R), method="bilinear")
        X = X + flint.arb_mat((0.5 * (D + D.T)).tolist())
    X = (X + X.transpose()) * flint.arb(0.5)
    return X, I + (Ft * X * Fa if left else Fa * X * Ft) - X


def _positive_definite(P) -> bool:
    """Certify that the symmetric arb matrix ``P`` is positive definite: with ``V, Lambda`` from ``eigh`` of
    its midpoint, ``V^T P V = Lambda + E1`` and ``V^T V = I + E2`` enclosed; ``||E2|| < 1`` makes ``V``
    nonsingular and ``min Lambda > ||E1||_F`` makes ``Lambda + E1`` positive definite, hence ``P``
    (Sylvester's law of inertia)."""
    import flint

    lam, V = np.linalg.eigh(_mid(P))
    Va = flint.arb_mat(V.tolist())
    Vt = Va.transpose()
    E1 = Vt * P * Va - flint.arb_mat(np.diag(lam).tolist())
    E2 = Vt * Va - flint.arb_mat(np.eye(len(lam)).tolist())
    return _fro_upper(E2) < 1 and float(lam.min()) > _fro_upper(E1)


def _error_bound(P, R, c: float) -> float:
    """A certified bound of ``||P - P*||_F`` from the residual ``R`` of ``P = C + G P G^T`` (``G = F^T`` or
    ``F``, ``C >= c I``): with ``delta = ||R||_F < c`` and ``P`` positive definite, ``P - G P G^T = C - R``
    is positive definite, so ``rho(F) < 1`` (Lyapunov) and ``P - P* = -sum_t G^t R G^tT``;
    ``-delta I <= R <= delta I`` and ``sum_t G^t G^tT <= P*/c`` give ``||P - P*||_2 <= delta ||P*||_2 / c``,
    so ``||P - P*||_2 <= delta ||P||_2 / (c - delta)``."""
    n = P.nrows()
    delta = _fro_upper(R)
    if not (delta < c and _positive_definite(P)):
        return float("inf")
    return float(np.sqrt(n)) * delta * _fro_upper(P) / (c - delta) * (1 + 1e-12)


def certified_reference(F: np.ndarray, P0: np.ndarray, X0: np.ndarray, Q: np.ndarray | None = None,
                        Psi: np.ndarray | None = None) -> tuple[np.ndarray, float, dict]:
    """The gradient at K = 0, ``-2 P F X`` (``B = I``, ``A = F``) with ``P = Q + F^T P F`` and
    ``X = Psi + F X F^T`` certified (``Q = Psi = I`` by default, positive definite); returns (gradient,
    certified relative error bound, notes)."""
    import flint

    flint.ctx.prec = PREC
    n = F.shape[0]
    Q = np.eye(n) if Q is None else Q
    Psi = np.eye(n) if Psi is None else Psi
    Fa = flint.arb_mat(F.tolist())
    P, RP = _refine(F, Fa, True, P0, Q)
    X, RX = _refine(F, Fa, False, X0, Psi)
    bP = _error_bound(P, RP, float(np.linalg.eigvalsh(Q)[0]) * (1 - 1e-12))
    bX = _error_bound(X, RX, float(np.linalg.eigvalsh(Psi)[0]) * (1 - 1e-12))
    G = (P * Fa * X) * (-2)
    nP, nX, nF = _fro_upper(P), _fro_upper(X), _fro_upper(Fa)
    dG = 2 * nF * (bP * nX + nP * bX + bP * bX) + _radius_fro(G)
    Gm = _mid(G)
    rel = dG / float(np.linalg.norm(Gm))
    return Gm, rel, {"error_P": bP, "error_X": bX, "residual_P": _fro_upper(RP), "residual_X": _fro_upper(RX)}


def _radius_fro(M) -> float:
    return float(np.sqrt(sum(float(M[i, j].rad()) ** 2 for i in range(M.nrows()) for j in range(M.ncols()))))


# ----------------------------------------------------------------- the candidates
def candidates(F: np.ndarray):
    from netlqr_theory import lqr, mateqn
    from netlqr_theory.graphs import NetworkGraph
    from netlqr_theory.system import NetworkedSystem

    n = F.shape[0]
    g = NetworkGraph(n, tuple((i, j) for i in range(n) for j in range(i + 1, n)))
    I = np.eye(n)
    system = NetworkedSystem(g, F, I, I, I, Psi=I)
    K = np.zeros((n, n))
    rows = {}
    t = time.perf_counter()
    ev = lqr.evaluate(system, K)
    rows["library"] = (time.perf_counter() - t, ev.gradient, f"{ev.method}: {ev.solver_reason}")
    t = time.perf_counter()
    sol = mateqn.LyapunovSolver(F, method="doubling")
    P, X = sol.solve_left(I), sol.solve_right(I)
    rows["doubling"] = (time.perf_counter() - t, -2 * P @ F @ X, f"{sol.steps} squarings, growth {sol.growth:.3g}")
    t = time.perf_counter()
    Ps = sla.solve_discrete_lyapunov(F.T, I, method="bilinear")
    Xs = sla.solve_discrete_lyapunov(F, I, method="bilinear")
    rows["scipy schur"] = (time.perf_counter() - t, -2 * Ps @ F @ Xs, "bilinear + Bartels-Stewart")
    try:
        import control

        t = time.perf_counter()
        Pc, Xc = np.asarray(control.dlyap(F.T, I)), np.asarray(control.dlyap(F, I))
        rows["slycot"] = (time.perf_counter() - t, -2 * Pc @ F @ Xc, "control.dlyap (SB03MD)")
    except Exception as exc:  # noqa: BLE001 - reported, not fatal
        print(f"slycot unavailable: {type(exc).__name__}")
    t = time.perf_counter()
    GL = longdouble_reference(F, Ps, Xs)
    rows["long double"] = (time.perf_counter() - t, GL, "the previous reference (3 long-double refinements)")
    return rows, Ps, Xs


def paper_systems_table() -> int:
    """The systems of benchmarks/bench_gradient.py at K0 = 0 (n = 99, 121): the library, the scipy baseline
    and the long-double reference ``lqr.reference_gradient``, ranked against the certified reference."""
    import bench_gradient as bg

    from netlqr_theory import lqr

    status = 0
    print(f"\n{'system':<28} {'library':>10} {'scipy':>10} {'long dbl':>10} {'reference bound':>16}")
    for make, n in ((bg.paper_like, 99), (bg.nonsymmetric, 99), (bg.paper_like, 121), (bg.nonsymmetric, 121)):
        system = make(n)
        A, Psi = np.asarray(system.A), np.asarray(system.Psi)
        assert np.array_equal(system.B, np.eye(n)) and np.array_equal(system.Q, np.eye(n))
        K = system.K0
        P0 = sla.solve_discrete_lyapunov(A.T, np.eye(n))
        X0 = sla.solve_discrete_lyapunov(A, Psi)
        G, bound, _ = certified_reference(A, P0, X0, np.eye(n), Psi)
        nG = float(np.linalg.norm(G))
        errs = [float(np.linalg.norm(x - G)) / nG for x in (lqr.gradient(system, K), bg.naive_gradient(system, K),
                                                            lqr.reference_gradient(system, K))]
        print(f"{system.name:<28} " + " ".join(f"{e:10.2e}" for e in errs) + f" {bound:16.1e}")
        if not bound < 1e-3 * min(e for e in errs if e > 0):
            print("  the reference's bound is not 1000 times below the smallest error: not ranked")
            status = 1
    return status


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--scales", default="0.5,1.0")
    ap.add_argument("--paper-systems", action="store_true",
                    help="also rank bench_gradient.py's systems (n = 99, 121, K0 = 0) against the certified reference")
    args = ap.parse_args()
    print(f"threads: NETLQR_NUM_THREADS={os.environ.get('NETLQR_NUM_THREADS', '(unset: 1)')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')} "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}; load average {load_average()}")
    status = 0
    for s in (float(v) for v in args.scales.split(",")):
        F = closed_loop(args.n, s)
        rows, Ps, Xs = candidates(F)
        t = time.perf_counter()
        G, bound, notes = certified_reference(F, Ps, Xs)
        t_ref = time.perf_counter() - t
        nG = float(np.linalg.norm(G))
        errs = {k: float(np.linalg.norm(v[1] - G)) / nG for k, v in rows.items()}
        rho = float(np.abs(np.linalg.eigvals(F)).max())
        dep = np.linalg.norm(F @ F.T - F.T @ F) / np.linalg.norm(F) ** 2
        print(f"\nn = {args.n}, s = {s}: rho(F) = {rho:.7f}, ||F F^T - F^T F||_F / ||F||_F^2 = {dep:.2f}; "
              f"certified reference ({PREC} bits, {t_ref:.1f} s): relative error <= {bound:.1e} "
              f"(||P - P*||_F <= {notes['error_P']:.1e}, ||X - X*||_F <= {notes['error_X']:.1e}; residuals "
              f"{notes['residual_P']:.1e}, {notes['residual_X']:.1e}); load {load_average()}")
        if not bound < 1e-3 * min(errs.values()):
            print(f"the reference's certified bound {bound:.1e} is not 1000 times below the smallest error "
                  f"ranked ({min(errs.values()):.1e}): not ranked")
            status = 1
            continue
        print(f"{'solver':<12} {'seconds':>8} {'rel. grad error':>16} {'/ schur error':>14}  note")
        for k, (sec, _, note) in sorted(rows.items(), key=lambda kv: errs[kv[0]]):
            print(f"{k:<12} {sec:8.3f} {errs[k]:16.3e} {errs[k] / errs['scipy schur']:14.2f}  {note}")
    if args.paper_systems:
        status |= paper_systems_table()
    return status


if __name__ == "__main__":
    sys.exit(main())
