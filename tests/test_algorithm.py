"""Algorithm 1 (``alg:main``): the update rule, the records and the three estimators.

References are independent of the code under test: plain projected gradient
descent written with :func:`netlqr_theory.lqr.gradient`, brute-force local
gradients, and statistics of repeated seeded draws.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from netlqr_theory import lqr
from netlqr_theory.algorithm import (MeasuredSmoothnessCheck, MonteCarloGradient, StepSizeVerdict, SurrogateNoise,
                                     family_rho, run_algorithm)
from netlqr_theory.errors import InputError, UnstableControllerError
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import line
from netlqr_theory.localized import localized_gradient, localized_gradient_errors
from netlqr_theory.system import NetworkedSystem


def _small_stochastic_system():
    g = line(4)
    I = np.eye(4)
    return NetworkedSystem(g, 0.4 * g.adjacency, I, I, I, Phi=0.5 * I, sigma0=0.5)


def test_full_range_is_plain_projected_gradient_descent():
    system = paper_system("grid", n=4)
    eta, T, r = 0.005, 12, 2
    run = run_algorithm(system, kappa=math.inf, r=r, eta=eta, T=T)
    K = np.zeros((16, 16))
    costs = [lqr.cost(system, K)]
    for _ in range(T):
        K = K - eta * system.project(lqr.gradient(system, K), r)
        costs.append(lqr.cost(system, K))
    assert np.allclose(run.K_final, K, rtol=1e-11, atol=1e-13)
    assert np.allclose(run.cost, costs, rtol=1e-11)
    assert np.all(run.estimator_error == 0)
    assert run.status == "completed" and run.iterations == T


@pytest.mark.parametrize("kind, n", [("grid", 4), ("tree", 2), ("cycle", 7)])
def test_modal_fast_path_equals_the_general_iteration(kind, n):
    system = paper_system(kind, n=n)
    kw = dict(kappa=math.inf, r=math.inf, eta=0.004, T=60, keep_every=30)
    fast = run_algorithm(system, **kw)
    slow = run_algorithm(system, fast_path=False, **kw)
    assert fast.methods == {"modal": 61} and "modal" not in slow.methods
    assert np.allclose(fast.K_final, slow.K_final, rtol=1e-10, atol=1e-13)
    assert np.allclose(fast.cost, slow.cost, rtol=1e-12)
    assert np.allclose(fast.spectral_radius, slow.spectral_radius, rtol=1e-11)
    assert np.allclose(fast.projected_gradient_norm, slow.projected_gradient_norm, rtol=1e-9)
    assert np.array_equal(fast.step_size_ok, slow.step_size_ok)
    assert np.allclose(fast.step_size_bound[1:], slow.step_size_bound[1:], rtol=1e-6)
    assert [t for t, _ in fast.snapshots] == [0, 30, 60]
    K = np.zeros_like(system.A)
    for _ in range(60):
        K = K - 0.004 * lqr.gradient(system, K)
    assert np.allclose(fast.K_final, K, rtol=1e-10, atol=1e-13)


def test_modal_structure_applies_only_when_it_should():
    from netlqr_theory.algorithm import modal_structure

    system = paper_system("line", n=5)
    assert modal_structure(system, system.K0, 4, 4) is not None
    assert modal_structure(system, system.K0, 3, 4) is None            # kappa below the diameter
    assert modal_structure(system, system.K0, 4, 3) is None            # r below the diameter
    assert modal_structure(system, 0.1 * np.eye(5) + 0.1 * system.A, 4, 4) is not None
    assert modal_structure(system, np.diag([0.1, 0, 0, 0, 0]), 4, 4) is None
    assert modal_structure(system.with_(Q=np.diag([1.0, 2, 1, 1, 1])), system.K0, 4, 4) is None


def test_localized_run_uses_h_and_records_exact_quantities():
    system = paper_system("cycle", n=8)
    eta, kappa, r = 0.002, 1, 2
    run = run_algorithm(system, kappa=kappa, r=r, eta=eta, T=3)
    K = np.zeros((8, 8))
    for t in range(3):
        e = localized_gradient_errors(system, K, kappa, r)
        assert run.estimator_error[t] == pytest.approx(np.linalg.norm(e), rel=1e-9)
        assert run.projected_gradient_norm[t] == pytest.approx(
            np.linalg.norm(system.project(lqr.gradient(system, K), r)), rel=1e-10)
        K = K - eta * localized_gradient(system, K, kappa, r)
        assert run.cost[t + 1] == pytest.approx(lqr.cost(system, K), rel=1e-11)
        assert run.spectral_radius[t + 1] == pytest.approx(
            np.abs(np.linalg.eigvals(system.A - system.B @ K)).max(), rel=1e-10)
    assert np.allclose(run.K_final, K, rtol=1e-11, atol=1e-13)
    assert run.rel_gap == pytest.approx((run.cost[-1] - lqr.optimal_controller(system).cost)
                                        / lqr.optimal_controller(system).cost)


def test_small_steps_decrease_the_cost_and_approach_the_optimum():
    system = paper_system("line", n=9)
    run = run_algorithm(system, eta=0.01, T=400)
    assert np.all(np.diff(run.cost) < 0)
    assert 0 < run.rel_gap < 1e-3 * (run.cost[0] - run.optimal_cost) / run.optimal_cost


def test_destabilizing_iterate_stops_with_a_report():
    system = paper_system("cycle", n=6)
    run = run_algorithm(system, eta=5.0, T=10)
    assert run.status == "destabilized"
    assert run.destabilized_at == run.iterations + 1
    assert "not stabilizing" in run.message and f"K({run.iterations + 1})" in run.message
    assert run.cost.size == run.iterations + 1 == run.spectral_radius.size
    assert np.all(run.spectral_radius < 1)
    assert run.estimator_error.size == run.iterations + 1
    assert np.abs(np.linalg.eigvals(system.A - system.B @ run.K_final)).max() < 1


def test_unstable_K0_raises():
    system = paper_system("line", n=4)
    with pytest.raises(UnstableControllerError):
        run_algorithm(system, K0=-3 * np.eye(4), T=2)


def test_measured_smoothness_check_is_the_secant_of_the_projected_gradient():
    system = paper_system("tree", n=2)
    eta, r = 0.003, 1
    run = run_algorithm(system, r=r, eta=eta, T=4)
    K0 = np.zeros((7, 7))
    g0 = system.project(lqr.gradient(system, K0), r)
    K1 = K0 - eta * g0
    g1 = system.project(lqr.gradient(system, K1), r)
    L1 = np.linalg.norm(g1 - g0) / np.linalg.norm(K1 - K0)
    assert run.step_size_ok[0] == -1 and math.isnan(run.step_size_bound[0])
    assert run.step_size_bound[1] == pytest.approx(1 / L1, rel=1e-8)
    assert run.step_size_ok[1] == int(eta * L1 <= 1)


def test_custom_step_size_check_is_called_every_iterate():
    calls = []

    def check(t, K, ev, eta):
        calls.append((t, ev.cost))
        return StepSizeVerdict(t % 2 == 0, 1.0)

    run = run_algorithm(paper_system("line", n=4), eta=0.001, T=5, step_size_check=check)
    assert [c[0] for c in calls] == list(range(5))
    assert np.allclose([c[1] for c in calls], run.cost[:5])
    assert run.step_size_ok.tolist() == [1, 0, 1, 0, 1]


def test_surrogate_noise_scale_law_and_reproducibility():
    system = paper_system("cycle", n=7)
    rho, kappa, r = 0.6, 1, 2
    kw = dict(kappa=kappa, r=r, eta=1e-4, T=300, estimator="surrogate", surrogate=SurrogateNoise(rho=rho))
    a = run_algorithm(system, seed=11, **kw)
    b = run_algorithm(system, seed=11, **kw)
    c = run_algorithm(system, seed=12, **kw)
    assert np.array_equal(a.K_final, b.K_final) and not np.array_equal(a.K_final, c.K_final)
    # E ||E||_F^2 = (rho^(kappa+1) ||P grad||_F)^2: the mean ratio over 300 draws is 1 within 5 %
    ratio = (a.estimator_error / (rho ** (kappa + 1) * a.projected_gradient_norm)) ** 2
    assert abs(ratio.mean() - 1) < 0.05


def test_surrogate_truncation_law_matches_estimator_a_error_in_mean():
    system = paper_system("line", n=9)
    kappa, r = 1, 3
    run = run_algorithm(system, kappa=kappa, r=r, eta=1e-7, T=300, estimator="surrogate",
                        surrogate=SurrogateNoise(law="truncation"), seed=5)
    e = localized_gradient_errors(system, system.K0, kappa, r)
    # the iterates barely move (eta T = 3e-5): the target norm is ||e(K0)|| throughout
    ratio = (run.estimator_error / np.linalg.norm(e)) ** 2
    assert abs(ratio.mean() - 1) < 0.1


def test_family_rho_is_the_walk_table_value():
    from netlqr_theory.walks import paper_constants

    system = paper_system("tree", n=3)
    assert family_rho(system) == pytest.approx(paper_constants(system.graph)[2])
    assert family_rho(_small_stochastic_system().with_(graph=line(4))) == pytest.approx(
        paper_constants(line(4))[2])


def test_monte_carlo_is_unbiased_within_a_confidence_interval():
    system = _small_stochastic_system()
    K = system.project(0.1 * np.ones((4, 4)), 1)
    mask = system.mask(1)
    exact = {k: localized_gradient(system, K, k, 1) for k in (0, 1)}
    for kappa in (0, 1):
        mc = MonteCarloGradient(system, kappa, 1, trajectories=100, samples=50, horizon=30, burn_in=40)
        draws = np.array([mc.estimate(K, np.random.default_rng(1000 * kappa + s)) for s in range(40)])
        mean = draws.mean(axis=0)
        se = draws.std(axis=0, ddof=1) / np.sqrt(len(draws))
        z = np.abs(mean - exact[kappa])[mask] / se[mask]
        assert z.max() < 4.0                   # 7 entries, Bonferroni 4-sigma
        assert np.all(draws[:, ~mask] == 0)
        other = exact[1 - kappa]               # power: the other kappa's gradient is rejected
        assert (np.abs(mean - other)[mask] / se[mask]).max() > 6.0


def test_monte_carlo_run_is_reproducible_and_descends():
    system = _small_stochastic_system()
    kw = dict(kappa=1, r=1, eta=0.05, T=15, estimator="montecarlo",
              montecarlo=dict(trajectories=50, samples=40, horizon=25, burn_in=30))
    a = run_algorithm(system, seed=2, **kw)
    b = run_algorithm(system, seed=2, **kw)
    assert np.array_equal(a.K_final, b.K_final)
    assert a.cost[-1] < a.cost[0]
    assert a.options["montecarlo"]["horizon"] == 25


def test_keep_every_snapshots():
    run = run_algorithm(paper_system("line", n=4), eta=0.001, T=6, keep_every=3)
    assert [t for t, _ in run.snapshots] == [0, 3, 6]
    assert np.array_equal(run.snapshots[-1][1], run.K_final)
    s = run.summary()
    assert s["iterations"] == 6 and s["status"] == "completed" and s["kappa"] == "inf"


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(eta=0), "eta"), (dict(eta=float("nan")), "eta"), (dict(T=-1), "T"), (dict(T=2.5), "T"),
    (dict(estimator="magic"), "estimator"), (dict(seed=-1), "seed"), (dict(kappa=-1), "kappa"),
    (dict(r="2"), "r"), (dict(K0=np.ones((4, 4)), r=1), "K0"), (dict(keep_every=-2), "keep_every"),
    (dict(step_size_check="bogus"), "step_size_check"),
    (dict(estimator="montecarlo"), "sigma0"),
])
def test_bad_input(kwargs, fragment):
    with pytest.raises(InputError, match=fragment):
        run_algorithm(paper_system("line", n=4), **{"T": 1, **kwargs})


@pytest.mark.parametrize("make, fragment", [
    (lambda: SurrogateNoise(law="laplace"), "law"),
    (lambda: SurrogateNoise(scale=-1.0), "scale"),
    (lambda: SurrogateNoise(rho=1.5), "rho"),
    (lambda: MonteCarloGradient(_small_stochastic_system(), 1, 1, horizon=0), "horizon"),
    (lambda: MonteCarloGradient(paper_system("line", n=4, sigma0=0.5).with_(sigma0=0.8), 1, 1), "sigma0"),
])
def test_bad_estimator_options(make, fragment):
    with pytest.raises(InputError, match=fragment):
        make()


def test_theorem_step_size_check_is_the_bounds_condition_at_the_evaluated_iterates():
    from netlqr_theory import bounds
    from netlqr_theory.bounds import TheoremStepSizeCheck

    system = paper_system("line", n=5, sigma0=0.2)
    eta = 1e-3
    run = run_algorithm(system, kappa=2, r=2, eta=eta, T=3, keep_every=1,
                        step_size_check=TheoremStepSizeCheck(system, r=2, kappa=2, every=2))
    assert run.step_size_ok[1] == -1 and math.isnan(run.step_size_bound[1])
    for t in (0, 2):
        K = run.snapshots[t][1]
        step = bounds.theorem_constants(system, K, r=2, kappa=2, eta=eta, certify=False,
                                        oracle=False).step_size["derived"]
        assert run.step_size_bound[t] == pytest.approx(step.value.value, rel=1e-12)
        expected = step.admits(eta)
        assert run.step_size_ok[t] == (-1 if expected is None else int(expected))


def test_example_sizes_and_run_lengths_are_bounded():
    """Sizes that would build more than MAX_EXAMPLE_AGENTS agents, and runs whose records would not
    fit in memory, are refused up front with the culprit named (they used to hang or fail late)."""
    from netlqr_theory.errors import InputError
    from netlqr_theory.examples import MAX_EXAMPLE_AGENTS, check_size, paper_graph

    assert paper_graph("tree", 12).n == 2 ** 13 - 1 <= MAX_EXAMPLE_AGENTS
    for kind, n, fragment in (("tree", 13, "16383 agents"), ("tree", 10 ** 6, r"more than 2\^64"),
                              ("grid", 101, "10201 agents"), ("line", 0, "at least 1"),
                              ("cycle", 2, "at least 3"), ("grid", 2.5, "integer"), ("line", True, "integer")):
        with pytest.raises(InputError, match=fragment):
            paper_graph(kind, n)
    with pytest.raises(InputError, match="--size") as info:
        check_size("grid", 200, "--size")
    assert info.value.culprit == "--size"
    system = paper_system("line", n=4)
    with pytest.raises(InputError, match="T must be an integer from 0"):
        run_algorithm(system, T=10 ** 9)


def _nonsymmetric_line(n=6):
    """A line whose A has unequal weights on each edge's two directions: a non-symmetric closed loop
    (complex spectrum), so at full range rho is not free from any evaluation."""
    g = line(n)
    A = 0.5 * np.eye(n) + 0.4 * np.eye(n, k=1) - 0.2 * np.eye(n, k=-1)
    I = np.eye(n)
    return NetworkedSystem(g, A, I, I, I, Psi=I)


@pytest.mark.parametrize("record_rho, recorded", [
    (True, range(13)), (5, [0, 5, 10, 12]), (False, [0, 12]),
])
def test_record_rho_records_exactly_the_requested_iterates(record_rho, recorded):
    """At full range on a non-symmetric closed loop rho costs an eigenvalue problem: record_rho picks
    the iterates that pay it (and the last); the iterates are the same whatever it is."""
    system = _nonsymmetric_line()
    full = run_algorithm(system, kappa=math.inf, r=2, eta=0.01, T=12, keep_every=1)
    run = run_algorithm(system, kappa=math.inf, r=2, eta=0.01, T=12, keep_every=1, record_rho=record_rho)
    assert np.flatnonzero(np.isfinite(run.spectral_radius)).tolist() == list(recorded)
    for t in recorded:
        K = run.snapshots[t][1]
        assert run.spectral_radius[t] == pytest.approx(
            np.abs(np.linalg.eigvals(system.A - system.B @ K)).max(), rel=1e-12)
    assert np.allclose(run.K_final, full.K_final, rtol=1e-10, atol=1e-14)
    assert np.allclose(run.cost, full.cost, rtol=1e-12)
    assert run.summary()["max_spectral_radius"] == pytest.approx(np.nanmax(full.spectral_radius[list(recorded)]))
    assert run.options.get("record_rho", 1) == {True: 1, False: 0}.get(record_rho, record_rho)
    if record_rho is False:                  # no eigenbasis: every step after K(0) is one lqr evaluation
        assert sum(v for k, v in run.methods.items() if k.startswith("exact:eig")) <= 1


def test_record_rho_never_hides_a_destabilizing_step():
    system = paper_system("cycle", n=6)
    run = run_algorithm(system, eta=5.0, T=10, record_rho=False, fast_path=False)
    assert run.status == "destabilized" and "not stabilizing" in run.message
    assert np.isfinite(run.spectral_radius[[0, -1]]).all() and np.all(run.spectral_radius[[0, -1]] < 1)


@pytest.mark.parametrize("value", ["often", 0, -3, 2.5, None])
def test_record_rho_bad_values(value):
    with pytest.raises(InputError, match="record_rho"):
        run_algorithm(paper_system("line", n=4), T=1, record_rho=value)
