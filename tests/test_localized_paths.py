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
    assert ev.method == "exact:eigh" and ev.full_range
    assert np.array_equal(ev.gradient, ex.gradient)
    assert np.array_equal(ev.localized, system.project(ex.gradient, 2))
    assert np.array_equal(ev.localized, ev.projected_gradient) and ev.errors.max() == 0.0
    assert ev.spectral_radius == pytest.approx(lqr.spectral_radius(system.A - K), rel=1e-14)


def test_full_range_with_a_non_symmetric_closed_loop_is_exact():
    system = _rotation_system()
    K = 0.05 * system.project(np.ones((6, 6)), 1)
    ev = LocalizedGradient(system, system.graph.diameter, np.inf).evaluate(K)
    assert ev.method == "exact:doubling" and ev.full_range and ev.errors.max() == 0.0
    assert "_rho" in ev.__dict__ and not isinstance(ev._rho, float)      # rho not computed yet
    assert ev.spectral_radius == pytest.approx(lqr.spectral_radius(system.A - K), rel=1e-14)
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


def _random_networked(seed, graph, dx=(1, 3), du=(1, 2)):
    """A random system on ``graph``: A in M^1, B and R in M^0, dense Q in M^2, mixed block sizes."""
    from netlqr_theory.blocks import mask

    rng = np.random.default_rng(seed)
    n = graph.n
    sd = tuple(int(v) for v in rng.integers(dx[0], dx[1] + 1, n))
    ud = tuple(int(v) for v in rng.integers(du[0], du[1] + 1, n))
    A = rng.standard_normal((sum(sd), sum(sd))) * mask(graph, 1, sd, sd)
    A *= 0.8 / np.abs(np.linalg.eigvals(A)).max()
    B = rng.standard_normal((sum(sd), sum(ud))) * mask(graph, 0, sd, ud)
    Cq = rng.standard_normal((sum(sd), sum(sd))) * mask(graph, 1, sd, sd)
    Q = Cq @ Cq.T + np.eye(sum(sd))                     # in M^2
    R = np.eye(sum(ud))
    return NetworkedSystem(graph, A, B, Q, R, Psi=np.eye(sum(sd)), state_dims=sd, input_dims=ud)


def _forced_localized(op):
    """The same evaluator with the truncated machinery forced (eigenbasis, prefix sums over N_i^kappa)."""
    from netlqr_theory.localized import _prefix_plan

    forced = LocalizedGradient(op.system, 0, op.r)
    forced.kappa, forced._near = op.kappa, op._near
    forced._plan = _prefix_plan(op.system, op._near, forced._st)
    return forced


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_full_range_shortcut_equals_the_localized_path_on_random_systems(seed):
    from netlqr_theory.graphs import NetworkGraph

    rng = np.random.default_rng(100 + seed)
    n = 7
    edges = [(i, i + 1) for i in range(n - 1)] + [tuple(int(v) for v in rng.choice(n, 2, replace=False))
                                                  for _ in range(3)]
    system = _random_networked(seed, NetworkGraph(n, tuple(edges)))
    diam = system.graph.diameter
    r = max(diam - 1, 1)
    K = 0.05 * system.project(rng.standard_normal((system.d_u, system.d_x)), r)
    op = LocalizedGradient(system, diam, r)
    short = op.evaluate(K)
    assert short.full_range and short.method.startswith("exact:") and np.all(short.errors == 0.0)
    full = _forced_localized(op).evaluate(K)
    assert not full.full_range and not full.method.startswith("exact:")
    ref = op._reference(K, short.spectral_radius)                  # one Lyapunov solve per agent
    scale = np.linalg.norm(ref.localized)
    for other in (full, ref):
        assert np.linalg.norm(short.localized - other.localized) <= 1e-11 * scale
        assert abs(short.cost - other.cost) <= 1e-12 * abs(other.cost)
    assert short.spectral_radius == pytest.approx(full.spectral_radius, rel=1e-12)
    assert np.abs(full.errors).max() <= 1e-11 * scale            # the identity, up to rounding


def test_full_range_shortcut_on_a_disconnected_graph():
    from netlqr_theory.graphs import NetworkGraph

    g = NetworkGraph(6, ((0, 1), (1, 2), (3, 4), (4, 5)))      # two lines of 3: largest distance 2
    system = _random_networked(5, g)
    rng = np.random.default_rng(9)
    K = 0.05 * system.project(rng.standard_normal((system.d_u, system.d_x)), 2)
    op = LocalizedGradient(system, 2, 2)
    ev = op.evaluate(K)
    assert ev.full_range and np.all(ev.errors == 0.0)
    ref = op._reference(K, ev.spectral_radius)
    assert np.linalg.norm(ev.localized - ref.localized) <= 1e-11 * np.linalg.norm(ref.localized)
    # a K coupling the two components breaks the identity: the per-agent path is used instead
    K2 = K.copy()
    K2[0, -1] = 0.05
    ev2 = LocalizedGradient(system, 2, np.inf).evaluate(K2)
    assert not ev2.full_range and ev2.method == "reference"
    loc = lqr.local_evaluation(system, K2)
    near = system.graph.within(2)
    part = system.partition
    for i in range(system.n):
        h_i = sum(loc.gradients[j][part.u_slice(i)] for j in np.flatnonzero(near[i])) / system.n
        assert np.allclose(ev2.localized[part.u_slice(i)], h_i, rtol=1e-9, atol=1e-12)


def test_run_records_the_full_range_shortcut():
    from netlqr_theory.algorithm import run_algorithm

    system = _rotation_system()
    run = run_algorithm(system, kappa=system.graph.diameter, r=2, eta=0.01, T=5,
                        K0=0.05 * system.project(np.ones((6, 6)), 1))
    assert set(run.methods) == {"exact:eig-complex"} and run.methods["exact:eig-complex"] == 6
    assert np.all(run.estimator_error == 0.0)
    assert np.all(np.diff(run.cost) < 0) and np.all(run.spectral_radius < 1)


def test_full_range_with_rho_takes_the_eigenbasis_and_agrees():
    system = _rotation_system()
    K = 0.05 * system.project(np.ones((6, 6)), 1)
    op = LocalizedGradient(system, system.graph.diameter, 2)
    a, b = op.evaluate(K), op.evaluate(K, rho=True)
    assert a.method == "exact:doubling" and b.method == "exact:eig-complex"
    assert a.full_range and b.full_range and np.all(b.errors == 0.0)
    assert np.linalg.norm(a.localized - b.localized) <= 1e-12 * np.linalg.norm(a.localized)
    assert a.cost == pytest.approx(b.cost, rel=1e-13)
    assert a.spectral_radius == pytest.approx(b.spectral_radius, rel=1e-13)
    with pytest.raises(Exception, match="does not stabilize"):
        op.evaluate(-2.0 * np.eye(6) * system.project(np.ones((6, 6)), 0), rho=True)
