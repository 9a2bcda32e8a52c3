"""The sparse certified engine against the dense certified path and against exact references."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp

from netlqr_theory import lqr
from netlqr_theory.certify import certified_evaluation, optimal_cost_bracket
from netlqr_theory.examples import paper_system
from netlqr_theory.sparse import SparseSettings, sparse_certified_evaluation, stein_bound
from netlqr_theory.sparse.engine import certified_evaluation_auto, choose_engine, densified
from netlqr_theory.sparse.examples import random_geometric_system, sparse_paper_system
from netlqr_theory.sparse.matrices import abs_norm2_upper, fro_upper, product_error, truncate
from netlqr_theory.sparse.optimal import sparse_optimal_controller


def _random_sparse(rng, m, n, density=0.2, scale=1.0):
    X = sp.random_array((m, n), density=density, rng=rng, format="csr")
    X.data = scale * rng.normal(size=X.nnz)
    return sp.csr_array(X)


# ------------------------------------------------------------------ rounding and truncation bounds
@pytest.mark.parametrize("seed", range(5))
def test_product_error_bounds_the_rounding_of_a_sparse_product(seed):
    rng = np.random.default_rng(seed)
    X = _random_sparse(rng, 40, 30, scale=10.0 ** rng.integers(-3, 3))
    Y = _random_sparse(rng, 30, 50)
    Z = (X @ Y).toarray()
    exact = X.toarray().astype(np.longdouble) @ Y.toarray().astype(np.longdouble)
    D = (Z - exact).astype(float)
    e2, eF = product_error(X, Y)
    assert np.linalg.norm(D, 2) <= e2
    assert np.linalg.norm(D) <= eF
    assert e2 < 1e-12 * abs_norm2_upper(X) * abs_norm2_upper(Y)      # and it is small


@pytest.mark.parametrize("seed", range(4))
def test_truncation_splits_exactly_and_bounds_what_it_dropped(seed):
    rng = np.random.default_rng(seed)
    X = _random_sparse(rng, 60, 60, density=0.3)
    kept, e2, eF = truncate(X, 0.8)
    dropped = X.toarray() - kept.toarray()
    assert np.all((dropped == 0) | (np.abs(X.toarray()) < 0.8))
    assert np.all(np.abs(kept.data) >= 0.8)
    assert np.linalg.norm(dropped, 2) <= e2 and np.linalg.norm(dropped) <= eF
    assert abs_norm2_upper(X) >= np.linalg.norm(X.toarray(), 2) and fro_upper(X) >= np.linalg.norm(X.toarray())


# ------------------------------------------------------------------ the Stein bound
@pytest.mark.parametrize("seed", range(6))
def test_stein_bound_dominates_the_series_and_rho(seed):
    rng = np.random.default_rng(seed)
    F = rng.normal(size=(12, 12)) * (rng.random((12, 12)) < 0.4)
    rho = np.abs(np.linalg.eigvals(F)).max()
    F = F * (rng.uniform(0.3, 0.9) / max(rho, 1e-12))
    b = stein_bound(sp.csr_array(F), 0.0)
    assert b.stable is True
    series = sum(np.linalg.norm(np.linalg.matrix_power(F, t), 2) ** 2 for t in range(3000))
    assert b.S >= series
    assert b.rho_upper >= np.abs(np.linalg.eigvals(F)).max()


def test_stein_bound_never_claims_stability_of_an_unstable_matrix():
    F = sp.csr_array(np.array([[1.01, 0.0], [0.3, 0.2]]))
    b = stein_bound(F, 0.0, max_power=200)
    assert b.stable is None and b.S == math.inf and "too close to 1" in b.reason


def test_stein_bound_accounts_for_the_error_of_F():
    F = sp.csr_array(np.diag([0.9, 0.5]))
    b0 = stein_bound(F, 0.0)
    b1 = stein_bound(F, 0.05)           # every F within 0.05: rho up to 0.95
    assert b1.S > b0.S and b1.rho_upper >= 0.95
    assert b0.S >= 1 / (1 - 0.81)


# ------------------------------------------------------------------ against the dense certified path
def _overlap(a, b):
    return max(a.lo, b.lo) <= min(a.hi, b.hi)


def _compare(system, K, r, settings=None):
    ce = sparse_certified_evaluation(system, K, settings=settings or SparseSettings(max_fill=1.0), r=r)
    de = certified_evaluation(system, K)
    assert ce.applicable and ce.stable is True and de.stable is True
    assert _overlap(ce.cost, de.cost), (ce.cost, de.cost)
    assert _overlap(ce.rho, de.rho)
    for s, d in ((ce.P, de.P), (ce.Xi, de.Xi)):
        gap = np.linalg.norm(s.center.toarray() - d.center, 2)
        assert gap <= s.radius + d.radius, (gap, s.radius, d.radius)
    Gd = system.project(de.gradient.center, r)
    gap = np.linalg.norm(ce.gradient.center.toarray() - Gd)
    assert gap <= ce.gradient.radius_F + math.sqrt(system.d_u) * de.gradient.radius
    return ce, de


@pytest.mark.parametrize("kind,size", [("grid", 20), ("line", 400), ("cycle", 400)])
def test_sparse_and_dense_enclosures_overlap_at_K0(kind, size):
    system = paper_system(kind, n=size)
    ce, de = _compare(system, system.K0, r=1)
    assert ce.cost.rel_width < 1e-8 and ce.gradient_pattern == "M^1"


def test_sparse_and_dense_enclosures_overlap_for_a_nonsymmetric_closed_loop():
    system = densified(random_geometric_system(400, seed=3))
    rng = np.random.default_rng(1)
    K = system.project(0.05 * rng.normal(size=(400, 400)), 1)
    ce, _ = _compare(system, K, r=1)
    assert ce.cost.rel_width < 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("kind,size", [("grid", 50), ("line", 2500)])
def test_sparse_and_dense_enclosures_overlap_at_2500_agents(kind, size):
    system = paper_system(kind, n=size)
    _compare(system, system.K0, r=2)


def test_the_floating_reference_lies_in_every_sparse_enclosure():
    system = paper_system("grid", n=15)
    K = system.project(0.02 * np.ones((225, 225)), 1)
    ce = sparse_certified_evaluation(system, K, settings=SparseSettings(max_fill=1.0, threshold=1e-5))
    ev = lqr.evaluate(system, K)
    assert ce.cost.contains(ev.cost)
    assert ce.P.contains(ev.P) and ce.Xi.contains(ev.Xi) and ce.gradient.contains(ev.gradient)
    assert np.linalg.norm(ce.E.center.toarray() - ev.E) <= ce.E.radius_F


def test_a_too_coarse_truncation_is_reported_uncertified_never_wrong():
    slow = paper_system("grid", n=10)              # rho = 0.975
    # powers truncated to their largest entries: the dropped mass grows, the Stein certificate cannot close
    bad = sparse_certified_evaluation(slow, settings=SparseSettings(max_fill=1.0, power_threshold=1.0))
    assert bad.stable is None and not bad.cost.certified and bad.cost.lt(1e300) is None
    assert "truncated too coarsely" in bad.reason
    good = sparse_certified_evaluation(slow, settings=SparseSettings(max_fill=1.0))
    assert good.stable and good.cost.contains(lqr.evaluate(slow, slow.K0).cost)
    system = paper_system("grid", n=20)
    exact = lqr.evaluate(system, system.K0).cost
    # centers truncated at a tenth of their largest entry, refinement forbidden: a wide but true enclosure
    coarse = sparse_certified_evaluation(system, settings=SparseSettings(max_fill=1.0, threshold=0.1,
                                                                         min_threshold=0.05))
    assert coarse.cost.certified and coarse.cost.contains(exact) and coarse.cost.rel_width > 1e-6
    assert not coarse.meets_accuracy and "accuracy" in coarse.reason


def test_a_too_coarse_graph_distance_truncation_is_never_wrong():
    system = paper_system("grid", n=20)
    exact = lqr.evaluate(system, system.K0).cost
    ce = sparse_certified_evaluation(system, settings=SparseSettings(max_fill=1.0, radius=1, min_threshold=1e-9))
    assert not ce.cost.certified or ce.cost.contains(exact)
    assert ce.P.center.nnz <= 5 * 400


def test_an_unstable_controller_is_not_certified():
    system = paper_system("grid", n=12)
    ce = sparse_certified_evaluation(system, -0.3 * np.eye(144), settings=SparseSettings(max_fill=1.0))
    assert ce.stable is None and not ce.cost.certified and ce.reason


def test_the_engine_declines_when_the_matrices_fill_up():
    system = paper_system("grid", n=10)             # rho = 0.975: P fills up at 100 agents
    ce = sparse_certified_evaluation(system)
    assert not ce.applicable and "effectively dense" in ce.reason and not ce.cost.certified


def test_block_norms_read_the_decay_per_agent_pair():
    system = sparse_paper_system("grid", n=30)
    ce = sparse_certified_evaluation(system, settings=SparseSettings(max_fill=1.0))
    N = ce.block_norms("P")
    assert N.shape == (900, 900)
    assert np.isclose(N[0, 0], abs(ce.P.center[0, 0]))
    # K0 = 0, A symmetric on a bipartite graph: P = sum_t A^(2t) couples only even distances, decaying
    assert N[0, 0] > N[0, 2] > N[0, 4] > N[0, 6] > 0 and N[0, 1] == N[0, 3] == 0


# ------------------------------------------------------------------ K*
def test_sparse_optimal_bracket_contains_the_dense_optimum():
    system = paper_system("grid", n=20)
    opt = sparse_optimal_controller(system, settings=SparseSettings(max_fill=1.0))
    dense = lqr.optimal_controller(system)
    assert opt.bracket.certified and opt.bracket.contains(dense.cost)
    assert _overlap(opt.bracket, optimal_cost_bracket(system, dense))
    assert opt.bracket.rel_width < 1e-7 and opt.evaluation.stable


def test_sparse_optimal_bracket_on_a_nonsymmetric_system():
    system = random_geometric_system(300, seed=5)
    opt = sparse_optimal_controller(system, settings=SparseSettings(max_fill=1.0))
    dense = lqr.optimal_controller(densified(system))
    assert opt.bracket.contains(dense.cost) and opt.bracket.rel_width < 1e-6


# ------------------------------------------------------------------ the engine choice
def test_engine_choice_and_its_reasons():
    small = paper_system("grid", n=10)
    assert choose_engine(small).engine == "dense"
    assert choose_engine(small, engine="sparse").reason == "requested"
    big = sparse_paper_system("grid", n=70)
    c = choose_engine(big)
    assert c.engine == "sparse" and "sparse operators" in c.reason
    from netlqr_theory.errors import InputError

    with pytest.raises(InputError, match="engine must be one of"):
        choose_engine(small, engine="fast")
    with pytest.raises(InputError, match="dense engine needs"):
        choose_engine(big, engine="dense")


def test_auto_engine_falls_back_to_dense_when_the_sparse_one_declines():
    system = paper_system("grid", n=10)
    res = certified_evaluation_auto(system, engine="auto")
    assert res.choice.engine == "dense" and res.evaluation.cost.certified
    res = certified_evaluation_auto(sparse_paper_system("grid", n=10))
    assert res.choice.engine == "dense" and "declined" in res.choice.reason
    assert _overlap(res.evaluation.cost, certified_evaluation(system, system.K0).cost)


def test_eigenvalue_bounds_of_the_sparse_enclosures_contain_the_exact_extremes():
    system = paper_system("grid", n=20)
    ce = sparse_certified_evaluation(system, settings=SparseSettings(max_fill=1.0))
    ev = lqr.evaluate(system, system.K0)
    for enc, X in ((ce.P, ev.P), (ce.Xi, ev.Xi)):
        lam = np.linalg.eigvalsh(X)
        lo, hi = enc.eigenvalue_bounds()
        assert lo.lo <= lam[0] <= lo.hi and hi.lo <= lam[-1] <= hi.hi
        assert hi.width < 0.25 * lam[-1]      # Gershgorin (above) and the all-ones Rayleigh quotient (below)


def test_a_warm_started_stein_solve_converges_within_the_fill_budget():
    from netlqr_theory.sparse.stein import solve_stein

    system = sparse_paper_system("grid", n=30)
    F = sp.csr_array(system.A)
    C = sp.csr_array(system.Q)
    cold = solve_stein(F, sp.csr_array(F.T), C, transpose_left=True, threshold=1e-6)
    other = sp.csr_array(0.9 * system.A)                        # a neighbouring closed loop's solution
    start = solve_stein(other, sp.csr_array(other.T), C, transpose_left=True, threshold=1e-6)
    warm = solve_stein(F, sp.csr_array(F.T), C, transpose_left=True, threshold=1e-6, X0=start.X,
                       max_nnz=int(1.5 * cold.X.nnz))
    assert cold.converged and warm.converged and warm.X.nnz <= 1.5 * cold.X.nnz
    assert abs(warm.X - cold.X).max() <= 1e-5 * abs(cold.X).max()
