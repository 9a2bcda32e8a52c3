"""The computational paths of :class:`netlqr_theory.localized.LocalizedGradient` against each other.

Every path (real spectrum, genuine complex pairs, numerically repeated eigenvalues returned as
pairs with a tiny imaginary part, the full-range shortcut through ``lqr.evaluate``) is compared
with the per-agent reference (one Lyapunov solve per agent) and with the exact gradient; the
per-thread scratch buffers must never leak into returned results.
"""
from __future__ import annotations

import threading

import numpy as np
import pytest

from netlqr_theory import lqr
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import line
from netlqr_theory.localized import LocalizedGradient, _RealEigenbasis
from netlqr_theory.system import NetworkedSystem


def _rel(a, b):
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def _rotation_system(n=6):
    """A line whose closed loop at K = 0 has genuine complex pairs (A = 0.2 adjacency + 0.25 skew part)."""
    g = line(n)
    adj = g.adjacency.astype(float)
    skew = np.triu(adj, 1) - np.tril(adj, -1)
    A = 0.2 * adj + 0.25 * skew
    I = np.eye(n)
    return NetworkedSystem(g, A, I, I, I, Psi=0.5 * I)


def test_stein_solves_with_complex_pairs_satisfy_their_equations():
    rng = np.random.default_rng(3)
    F = rng.standard_normal((9, 9))
    F *= 0.9 / np.abs(np.linalg.eigvals(F)).max()
    eb = _RealEigenbasis.of(F)
    assert eb.c > 0 and eb.method == "eig-complex"
    V, W = eb.V, eb.W
    assert np.abs(V @ np.diag(np.ones(9)) @ W - np.eye(9)).max() < 1e-12
    C = rng.standard_normal((3, 9, 9))                           # batched, not symmetric
    X = eb.left(C.copy())
    Y = eb.right(C.copy())
    D = W @ F @ V                                                # block diagonal in this basis
    for k in range(3):
        assert np.abs(C[k] + D.T @ X[k] @ D - X[k]).max() < 1e-12 * np.abs(X[k]).max()
        assert np.abs(C[k] + D @ Y[k] @ D.T - Y[k]).max() < 1e-12 * np.abs(Y[k]).max()
    Z = rng.standard_normal((9, 4))
    assert np.abs(eb.times_D(Z) - D @ Z).max() < 1e-12


def test_symmetric_batch_solve_is_the_stein_solution():
    """The in-place batch solve of symmetric right-hand sides (pair rows as a transpose) equals the
    general solve and satisfies ``X = C + D^T X D``."""
    from netlqr_theory.localized import _Workspace
    rng = np.random.default_rng(11)
    F = rng.standard_normal((11, 11))
    F *= 0.95 / np.abs(np.linalg.eigvals(F)).max()
    eb = _RealEigenbasis.of(F)
    assert eb.c >= 2 and eb.dR >= 1
    C = rng.standard_normal((4, 11, 11))
    C = C + np.swapaxes(C, 1, 2)
    X = eb.solve_symmetric_batch(C.copy(), _Workspace())
    D = eb.W @ F @ eb.V
    for k in range(4):
        assert np.abs(C[k] + D.T @ X[k] @ D - X[k]).max() < 1e-12 * np.abs(X[k]).max()
        assert np.abs(X[k] - X[k].T).max() < 1e-12 * np.abs(X[k]).max()
    assert _rel(X, eb.left(C.copy())) < 1e-14


@pytest.mark.parametrize("kind, n, kappa", [("grid", 5, 2), ("tree", 3, 1), ("line", 9, 3)])
def test_symmetric_closed_loops_use_the_prepared_solver(kind, n, kappa):
    """K = 0 (the exactly symmetric A, through lqr's cached eigenbasis) and K* (a closed loop
    symmetric only up to rounding) take the eigh path and agree with the per-agent reference."""
    system = paper_system(kind, n=n)
    op = LocalizedGradient(system, kappa, np.inf)
    for K in (np.zeros((system.d_u, system.d_x)), lqr.optimal_controller(system).K):
        F = system.A - system.B @ K
        ev = op.evaluate(K)
        assert ev.method == "eigh"
        ref = op._reference(K, ev.spectral_radius)
        assert _rel(ev.localized, ref.localized) < 1e-10
        G = lqr.reference_gradient(system, K)
        scale = np.linalg.norm(G) + np.linalg.norm(K) * np.linalg.norm(ev.Xi)   # grad C(K*) = 0
        assert np.linalg.norm(ev.gradient - G) < 1e-11 * scale
        assert abs(ev.spectral_radius - np.abs(np.linalg.eigvals(F)).max()) < 1e-12
        assert ev.residual_P < 1e-12 and ev.residual_Xi < 1e-12


@pytest.mark.parametrize("kappa", [0, 1, 2, 3])
def test_complex_spectrum_matches_the_reference(kappa):
    system = _rotation_system()
    K = 0.05 * system.project(np.ones((6, 6)), 1)
    F = system.A - system.B @ K
    assert _RealEigenbasis.of(F).method == "eig-complex"
    op = LocalizedGradient(system, kappa, np.inf)
    ev = op.evaluate(K)
    ref = op._reference(K, ev.spectral_radius)
    assert ev.method == "eig-complex"
    assert _rel(ev.localized, ref.localized) < 1e-11
    assert _rel(ev.gradient, lqr.gradient(system, K)) < 1e-11


@pytest.mark.parametrize("kind, n, kappa", [("tree", 4, 2), ("grid", 5, 2), ("cycle", 10, 3)])
def test_paper_iterates_with_repeated_eigenvalues_match_the_reference(kind, n, kappa):
    """Iterates of Algorithm 1 on graphs with repeated eigenvalues (LAPACK may split them into pairs
    with imaginary parts of order 1e-17): the basis keeps only pairs above the decomposition's
    backward error, and the result equals the per-agent reference."""
    system = paper_system(kind, n=n)
    op = LocalizedGradient(system, kappa, np.inf)
    K = np.zeros((system.d_u, system.d_x))
    for _ in range(10):
        K = K - 0.001 * op(K)
    F = system.A - system.B @ K
    eb = _RealEigenbasis.of(F)
    tol = system.d_x * np.finfo(float).eps * np.linalg.norm(F)
    assert np.all(np.abs(eb.lamC.imag) > tol)
    ev = op.evaluate(K)          # the cycle's iterates stay (numerically) symmetric: "eigh"
    forced = op._spectral(K, F, eb)                                # the LAPACK real-basis path itself
    assert forced is not None and forced.method in ("eig", "eig-complex")
    ref = op._reference(K, ev.spectral_radius)
    for out in (ev, forced):
        assert _rel(out.localized, ref.localized) < 1e-10
        assert _rel(out.gradient, lqr.reference_gradient(system, K)) < 1e-11
        assert out.residual_P < 1e-12 and out.residual_Xi < 1e-12


def test_full_range_with_a_symmetric_closed_loop_is_lqr_evaluate():
    system = paper_system("grid", n=4)
    diam = system.graph.diameter
    K = 0.02 * (system.A + system.A.T)                      # commutes with A: F symmetric
    op = LocalizedGradient(system, diam, 2)
    ev = op.evaluate(K)
    ex = lqr.evaluate(system, K)
    assert ev.method == "eigh"
    assert np.array_equal(ev.gradient, ex.gradient)
    assert np.array_equal(ev.localized, system.project(ex.gradient, 2))
    assert np.array_equal(ev.localized, ev.projected_gradient) and ev.errors.max() == 0.0
    assert ev.spectral_radius == pytest.approx(lqr.spectral_radius(system.A - K), rel=1e-14)


def test_full_range_with_a_non_symmetric_closed_loop_is_exact():
    system = _rotation_system()
    K = 0.05 * system.project(np.ones((6, 6)), 1)
    ev = LocalizedGradient(system, system.graph.diameter, np.inf).evaluate(K)
    assert ev.method == "eig-complex" and ev.errors.max() == 0.0
    assert _rel(ev.localized, lqr.reference_gradient(system, K)) < 1e-12


def test_results_do_not_alias_the_scratch_buffers():
    system = paper_system("grid", n=4)
    op = LocalizedGradient(system, 2, np.inf)
    K1 = np.zeros((16, 16))
    K2 = K1 - 0.001 * op(K1)
    a = op.evaluate(K2)
    h_copy = a.localized.copy()
    op.evaluate(K1)                                          # reuses the same buffers
    assert np.array_equal(a.localized, h_copy)
    assert np.array_equal(op.evaluate(K2).localized, h_copy)


def test_threads_share_an_evaluator():
    system = paper_system("grid", n=4)
    op = LocalizedGradient(system, 2, np.inf)
    Ks = [np.zeros((16, 16))]
    for _ in range(3):
        Ks.append(Ks[-1] - 0.001 * op(Ks[-1]))
    expected = [op.evaluate(K).localized.copy() for K in Ks]
    out = [None] * len(Ks)

    def work(i):
        for _ in range(5):
            out[i] = op.evaluate(Ks[i]).localized

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(Ks))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got, exp in zip(out, expected):
        assert np.array_equal(got, exp)


def test_blocks_of_sources_give_the_same_rows(monkeypatch):
    """Large systems process the sources in memory-bounded blocks; the result does not depend on it."""
    import netlqr_theory.localized as loc

    system = paper_system("grid", n=6)
    rng = np.random.default_rng(5)
    K = system.project(0.02 * rng.standard_normal((36, 36)), 3)
    one = LocalizedGradient(system, 2, np.inf)
    monkeypatch.setattr(loc, "BLOCK_DOUBLES", 2000)
    many = LocalizedGradient(system, 2, np.inf)
    assert len(one._plan.blocks) == 1 and len(many._plan.blocks) > 3
    a, b = one.evaluate(K).localized, many.evaluate(K).localized
    assert np.abs(a - b).max() <= 1e-13 * np.abs(a).max()
