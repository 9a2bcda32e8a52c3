"""Algorithm 1 with local work per agent, against netlqr_theory.localized and algorithm; Dask runs."""
from __future__ import annotations

import numpy as np
import pytest

from netlqr_theory.algorithm import run_algorithm
from netlqr_theory.errors import InputError
from netlqr_theory.examples import paper_system
from netlqr_theory.localized import localized_gradient
from netlqr_theory.sparse import SparseSettings
from netlqr_theory.sparse.engine import densified
from netlqr_theory.sparse.examples import random_geometric_system
from netlqr_theory.sparse.local import ball, local_localized_gradient, run_local_algorithm
from netlqr_theory.system_sparse import adjacency_csr

#: Fine truncation of Xi_K, for comparisons with the dense path at rounding level.
FINE = SparseSettings(threshold=1e-14, max_fill=1.0)


def test_ball_is_the_hop_neighbourhood():
    system = paper_system("grid", n=7)
    adj = adjacency_csr(system.graph)
    for i in (0, 10, 24):
        for r in (0, 1, 3):
            assert np.array_equal(ball(adj, i, r), system.graph.neighbourhood(i, r))


@pytest.mark.parametrize("kappa,r", [(1, 1), (2, 1), (3, 2)])
def test_local_gradient_equals_the_localized_gradient_within_its_error_bound(kappa, r):
    system = paper_system("grid", n=9)
    K = system.project(0.005 * np.ones((81, 81)), r)
    ref = localized_gradient(system, K, kappa, r)
    lg = local_localized_gradient(system, K, kappa, r, radius=3, settings=FINE)
    D = lg.h.toarray() - ref
    assert np.all(np.linalg.norm(D, axis=1) <= lg.errors)
    big = local_localized_gradient(system, K, kappa, r, radius=20, evaluation=lg.evaluation)   # the whole graph
    assert np.abs(big.h.toarray() - ref).max() <= 1e-9 * np.abs(ref).max()
    assert np.all(lg.h.toarray()[np.logical_not(system.mask(r))] == 0)       # h lies in M^r


def test_local_gradient_on_blocks_of_several_dimensions():
    system = densified(random_geometric_system(60, seed=4))
    rng = np.random.default_rng(0)
    K = system.project(0.05 * rng.normal(size=(60, 60)), 1)
    ref = localized_gradient(system, K, 2, 1)
    lg = local_localized_gradient(system, K, 2, 1, radius=30, settings=FINE)
    assert np.abs(lg.h.toarray() - ref).max() <= 1e-8 * np.abs(ref).max()


def test_the_local_algorithm_follows_the_dense_algorithm():
    system = paper_system("grid", n=8)
    run = run_algorithm(system, kappa=2, r=1, eta=0.002, T=3, step_size_check=None)
    local = run_local_algorithm(system, kappa=2, r=1, eta=0.002, T=3, radius=20, settings=FINE)
    assert local.status == "completed"
    assert np.abs(local.K_final.toarray() - run.K_final).max() <= 1e-9 * np.abs(run.K_final).max()
    assert np.allclose(local.cost, run.cost[:4], rtol=1e-9)
    # the enclosures are of the exact costs of the local iterates, which differ from the dense ones by rounding
    assert all(e.lo - 1e-11 * c <= c <= e.hi + 1e-11 * c for e, c in zip(local.cost_enclosures, run.cost[:4]))
    assert local.cost[-1] < local.cost[0]


def test_local_algorithm_refuses_bad_arguments():
    system = paper_system("line", n=5)
    with pytest.raises(InputError, match="eta"):
        run_local_algorithm(system, kappa=1, r=1, eta=-1.0, T=1)
    with pytest.raises(InputError, match="radius"):
        local_localized_gradient(system, system.K0, 1, 1, radius=-2)
    with pytest.raises(InputError, match="kappa"):
        local_localized_gradient(system, system.K0, -1, 1)


def test_dask_and_in_process_runs_are_identical():
    distributed = pytest.importorskip("distributed")
    system = paper_system("grid", n=10)
    K = system.project(0.02 * np.ones((100, 100)), 1)
    alone = local_localized_gradient(system, K, 2, 1, radius=3)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        on_dask = local_localized_gradient(system, K, 2, 1, radius=3, scheduler=cluster.scheduler_address)
        run_d = run_local_algorithm(system, kappa=2, r=1, eta=0.002, T=2, radius=3, scheduler=cluster.scheduler_address)
    run_a = run_local_algorithm(system, kappa=2, r=1, eta=0.002, T=2, radius=3)
    assert (on_dask.h != alone.h).nnz == 0 and np.array_equal(on_dask.errors, alone.errors)
    assert (run_d.K_final != run_a.K_final).nnz == 0 and np.array_equal(run_d.cost, run_a.cost)
