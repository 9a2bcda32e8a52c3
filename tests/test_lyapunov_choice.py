"""The Lyapunov solver is chosen from the closed loop: doubling unless its powers grow (non-normal F).

Accuracy is measured against a long-double reference (the residual in ``numpy.longdouble``,
corrections in binary64, refined three times) and compared with scipy's Schur-based solver.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from netlqr_theory import lqr, mateqn
from netlqr_theory.graphs import NetworkGraph
from netlqr_theory.system import NetworkedSystem


def _closed_loop(n, s, seed=0, top=0.99999):
    rng = np.random.default_rng(seed)
    lam = np.concatenate([[top], rng.uniform(-0.9, 0.99, n - 1)])
    N = np.triu(rng.standard_normal((n, n)), 1) * (s / np.sqrt(n))
    U = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return U @ (np.diag(lam) + N) @ U.T


def _reference(F, C, X0, left):
    L = np.longdouble
    FL, CL, XL = F.astype(L), C.astype(L), X0.astype(L)
    for _ in range(3):
        R = CL + (FL.T @ XL @ FL if left else FL @ XL @ FL.T) - XL
        XL = XL + sla.solve_discrete_lyapunov(F.T if left else F, R.astype(float), method="bilinear").astype(L)
    return XL


def _err(X, XL):
    return float(np.linalg.norm((X.astype(np.longdouble) - XL).astype(float)) / np.linalg.norm(XL.astype(float)))


@pytest.mark.parametrize("s,expected", [(0.3, "doubling"), (2.0, "schur")])
def test_solver_choice_and_accuracy_against_long_double(s, expected):
    n = 60
    F = _closed_loop(n, s)
    M = np.eye(n) + 0.1 * np.ones((n, n))
    sol = mateqn.LyapunovSolver(F)
    assert sol.method == expected and sol.stable
    if expected == "schur":
        assert sol.growth > mateqn.NONNORMAL_GROWTH and "non-normal" in sol.reason
    else:
        assert sol.growth <= mateqn.NONNORMAL_GROWTH and "squarings" in sol.reason
    for left in (True, False):
        X = sol.solve_left(M) if left else sol.solve_right(M)
        Xs = sla.solve_discrete_lyapunov(F.T if left else F, M, method="bilinear")
        XL = _reference(F, M, Xs, left)
        e, es = _err(X, XL), _err(Xs, XL)
        assert e <= 10 * es + 1e-13, (left, e, es)            # never much worse than a Schur solver
    if expected == "schur":                                    # the forced doubling is much worse here
        d = mateqn.LyapunovSolver(F, method="doubling")
        Xd = d.solve_left(M)
        XL = _reference(F, M, sla.solve_discrete_lyapunov(F.T, M, method="bilinear"), True)
        assert _err(Xd, XL) > 10 * _err(sol.solve_left(M), XL)
    assert sol.spectral_radius == pytest.approx(np.abs(np.linalg.eigvals(F)).max(), rel=1e-9)


def test_evaluation_records_the_solver():
    n = 30
    F = _closed_loop(n, 2.5, seed=2)
    K = 0.1 * np.random.default_rng(3).standard_normal((n, n))
    g = NetworkGraph(n, tuple((i, j) for i in range(n) for j in range(i + 1, n)))
    I = np.eye(n)
    system = NetworkedSystem(g, F + K, I, I, I, Psi=I)
    ev = lqr.evaluate(system, K)
    assert ev.method == "schur" and "non-normal" in ev.solver_reason
    assert ev.residual_P < 1e-10 and ev.residual_Xi < 1e-10
    G = lqr.gradient(system, K)
    assert np.allclose(G, ev.gradient, rtol=0, atol=1e-12 * np.abs(G).max())
    from netlqr_theory.localized import LocalizedGradient

    loc = LocalizedGradient(system, 1, np.inf).evaluate(K)      # complete graph: diameter 1
    assert loc.method == "exact:schur" and loc.full_range
    mild = NetworkedSystem(g, _closed_loop(n, 0.2, seed=2, top=0.9) + K, I, I, I, Psi=I)
    ev2 = lqr.evaluate(mild, K)
    assert ev2.method == "doubling" and "squarings" in ev2.solver_reason


@pytest.mark.parametrize("n", [1, 2, 7, 25])
def test_schur_stein_solves_both_equations(n):
    rng = np.random.default_rng(n)
    F = rng.standard_normal((n, n))
    F *= 0.95 / np.abs(np.linalg.eigvals(F)).max()
    C = rng.standard_normal((n, n))
    T, U = mateqn._complex_schur(F)
    for left in (True, False):
        X = mateqn._schur_stein(T, U, C, left)
        R = C + (F.T @ X @ F if left else F @ X @ F.T) - X
        assert np.linalg.norm(R) <= 1e-12 * max(np.linalg.norm(X), 1.0)
    # an unstable F (no lambda_i lambda_j = 1): solve_lyapunov's non-stable path
    G = 1.3 * np.diag(np.linspace(0.9, 1.1, n)) + 0.05 * np.triu(rng.standard_normal((n, n)), 1)
    X = mateqn.solve_lyapunov(G, np.eye(n))
    assert np.allclose(X, np.eye(n) + G @ X @ G.T, atol=1e-9 * max(np.abs(X).max(), 1.0))
