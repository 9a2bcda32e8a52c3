"""Uniform constants over the sub-level set (netlqr_theory.bounds.uniform)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg as sla

from netlqr_theory import lqr
from netlqr_theory.algorithm import run_algorithm
from netlqr_theory.bounds import theorem_constants
from netlqr_theory.bounds.ed import ed_constants, fit_C, policy_score_bounds
from netlqr_theory.bounds.uniform import SAMPLE_LABEL, uniform_constants
from netlqr_theory.errors import InputError
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import NetworkGraph
from netlqr_theory.system import NetworkedSystem


def _kite(sigma0: float = 0.3) -> NetworkedSystem:
    g = NetworkGraph(6, [(0, 1), (1, 2), (0, 2), (2, 3), (3, 4), (1, 5)])
    A = 0.35 * g.adjacency + 0.5 * np.eye(6)
    I = np.eye(6)
    Q = np.diag([1.0, 0.5, 2.0, 1.0, 0.3, 1.0])
    return NetworkedSystem(g, A, I, Q, 2.0 * I, Psi=0.8 * I, sigma0=sigma0, K0=0.6 * I)


@pytest.fixture(scope="module")
def kite():
    s = _kite()
    opt = lqr.optimal_controller(s)
    run = run_algorithm(s, kappa=1, r=1, eta=0.05, T=20, keep_every=1, step_size_check=None, optimal=opt)
    uc = uniform_constants(s, iterates=run, optimal=opt, r=1, kappa=2, ed=ed_constants(s, r=1, rho=0.5),
                           sdp=False, certify=True, max_iterates=6)
    return s, opt, run, uc


def _random_in_S(s, r, rng, count):
    """Controllers in M^r with C(K) <= C(K0): K0 plus a random direction, shrunk until inside."""
    C0 = lqr.evaluate(s, s.K0).cost
    mask = s.mask(r)
    out = []
    while len(out) < count:
        D = np.where(mask, rng.standard_normal(s.K0.shape), 0.0)
        for scale in (2.0, 1.0, 0.5, 0.25, 0.1):
            K = s.K0 + scale * D
            if lqr.is_stabilizing(s, K) and lqr.evaluate(s, K).cost <= C0:
                out.append(K)
                break
    return out


def test_uniform_bounds_hold_on_the_sample_and_on_random_points_of_S(kite):
    s, opt, run, uc = kite
    assert uc.certified
    rng = np.random.default_rng(5)
    mu = np.linalg.eigvalsh(s.Psi).min()
    for K in _random_in_S(s, 1, rng, 5) + [opt.K]:
        ev = lqr.evaluate(s, K)
        # independent values: scipy's Lyapunov solver and numpy norms
        F = s.A - s.B @ K
        Xi = sla.solve_discrete_lyapunov(F, s.Psi)
        P = sla.solve_discrete_lyapunov(F.T, s.Q + K.T @ s.R @ K)
        E = (s.R + s.B.T @ P @ s.B) @ K - s.B.T @ P @ s.A
        got = {"norm_Xi": np.linalg.norm(Xi, 2), "norm_P": np.linalg.norm(P, 2), "norm_E_F": np.linalg.norm(E),
               "norm_K": np.linalg.norm(K, 2), "norm_grad_F": np.linalg.norm(2 * E @ Xi),
               "L_max": policy_score_bounds(s, K, r=1).max(), "sum_L": policy_score_bounds(s, K, r=1).sum()}
        for name, v in got.items():
            assert v <= uc.uniform[name].hi, name
        # uniform closed-loop decay ||F^t|| <= c q^t
        c, q = uc.uniform["closed_loop_decay_constant"].value, uc.uniform["closed_loop_decay_rate"].value
        Ft = np.eye(6)
        for t in range(40):
            assert np.linalg.norm(Ft, 2) <= c * q ** t * (1 + 1e-12)
            Ft = Ft @ F
        assert ev.cost <= lqr.evaluate(s, s.K0).cost
    for name in ("norm_Xi", "norm_P", "norm_E_F", "norm_K", "norm_grad_F", "L_max", "sum_L", "C_grad"):
        assert uc.summary(name)["max_over_sample"] <= uc.uniform[name].value
    # mu bound uses Psi's smallest eigenvalue, Xi bound the smallest of Q
    X = (lqr.evaluate(s, s.K0).cost - s.sigma0 ** 2 * np.trace(s.R)) / np.linalg.eigvalsh(s.Q).min()
    assert uc.uniform["norm_Xi"].value == pytest.approx(X)
    assert uc.uniform["closed_loop_decay_rate"].value == pytest.approx(math.sqrt(1 - mu / X))


def test_xi_bound_is_attained_in_closed_form():
    """Scalar system, K0 = 0: Xi = psi/(1 - a^2) and C0 - sigma0^2 r = q psi/(1 - a^2), so the bound
    (C0 - sigma0^2 tr R)/sigma_1(Q) on ||Xi_K|| is attained at K0: any tightening of it fails there."""
    a, b, q, rr, psi, s0 = 0.9, 1.0, 2.0, 0.5, 0.7, 0.2
    from netlqr_theory.graphs import line
    s = NetworkedSystem(line(1), [[a]], [[b]], [[q]], [[rr]], Psi=[[psi]], sigma0=s0, K0=[[0.0]])
    uc = uniform_constants(s, r=0, kappa=0, sdp=False, certify=True)
    xi0 = psi / (1 - a * a)
    assert uc.values["norm_Xi"][0] == pytest.approx(xi0, rel=1e-13)
    lo, hi = uc.uniform["norm_Xi"].as_list()
    assert lo <= xi0 * (1 + 1e-12) and xi0 <= hi
    assert not xi0 <= (1 - 1e-9) * lo                  # the bound moved by 1e-9 is violated at K0
    # the decay bound ||F^t|| = a^t <= c q^t with X/mu = 1/(1 - a^2): the rate q = a is exact, c = 1/sqrt(1 - a^2)
    c, qd = uc.uniform["closed_loop_decay_constant"].value, uc.uniform["closed_loop_decay_rate"].value
    assert qd == pytest.approx(a, rel=1e-12) and c == pytest.approx(1 / math.sqrt(1 - a * a), rel=1e-12)


def test_sample_values_agree_with_the_library_definitions(kite):
    s, opt, run, uc = kite
    ev0 = lqr.evaluate(s, s.K0)
    L0 = policy_score_bounds(s, s.K0, r=1, Xi=ev0.Xi)
    C_fit, _ = fit_C(s, s.K0, r=1, rho=0.5, L=L0)
    assert uc.values["ed_C"][0] == pytest.approx(C_fit, rel=1e-12)
    assert uc.values["sum_L"][0] == pytest.approx(L0.sum(), rel=1e-12)
    sm = uc.summary("ed_C")
    assert sm["max_over_sample"] >= sm["at_K0"] and sm["max_over_sample"] >= sm["max_over_iterates"]
    assert [p.name for p in uc.points][:2] == ["K0", "K(4)"] and uc.points[-1].name == "K*"   # 6 of 21 kept
    # the bounds at K0 are the theorem's constants at K0
    ed = ed_constants(s, r=1, rho=0.5)
    tc = theorem_constants(s, r=1, kappa=2, ed=ed, optimal=opt, certify=False, oracle=False)
    b = uc.bounds
    assert b["kappa_lower_limit"]["at_K0"].value == pytest.approx(tc.kappa_lower_limit["as_printed"].value)
    assert b["M2F2"]["at_K0"].value == pytest.approx(tc.M2F2["derived"].value, rel=1e-12)
    assert b["gap_bound"]["at_K0"].value == pytest.approx(tc.performance["derived"]["bound"].value, rel=1e-12)
    # the sample maximum moves every built bound the pessimistic way
    assert b["kappa_lower_limit"]["sample_max"].value >= b["kappa_lower_limit"]["at_K0"].value
    assert b["K2_stabilizing"]["sample_max"].value <= b["K2_stabilizing"]["at_K0"].value
    assert b["M1F1"]["sample_max"].value >= b["M1F1"]["at_K0"].value


def test_ed_free_step_size_lower_bound_is_below_the_terms_at_every_point(kite):
    s, opt, run, uc = kite
    lb = uc.step_size_ed_free.value
    assert 0 < lb < 1
    for t, K in run.snapshots[::7]:
        tc = theorem_constants(s, K, r=1, kappa=2, ed=ed_constants(s, r=1, rho=0.5), optimal=opt, certify=False,
                               oracle=False)
        terms = tc.step_size["derived"].terms
        free = min(terms[k].value for k in ("xi_perturbation", "convergence", "K1_stabilizing", "one"))
        assert lb <= free


def test_json_labels_and_unknown_uniform_constants(kite):
    s, opt, run, uc = kite
    d = uc.to_dict()
    json.dumps(d, allow_nan=False)
    for name in ("K2_stabilizing", "kappa_lower_limit", "M1F1", "M2F2", "gap_bound"):
        assert d["bounds"][name]["sample_max"]["label"] == SAMPLE_LABEL
        assert "not an upper bound" in d["bounds"][name]["at_K0"]["label"]
    for name in ("ed_C", "ed_rate", "ed_C_sum_L"):
        assert d["constants"][name]["uniform_upper_bound"] is None
        assert d["constants"][name]["uniform_note"].startswith("none known")
    assert "+inf" in d["uniform_notes"]["kappa_lower_limit"]
    assert len(repr(uc)) < 400 and "array" not in repr(uc)


def test_sigma0_zero_and_given_sdp_controller():
    s = paper_system("line", n=5)
    K_sdp = 0.1 * np.eye(5)
    uc = uniform_constants(s, r=1, kappa=1, sdp_K=K_sdp)
    assert uc.uniform["L_max"] is None and "sigma0 = 0" in uc.uniform_notes["L_max"]
    assert [p.name for p in uc.points] == ["K0", "K*", "K_sdp"]
    assert math.isnan(uc.values["ed_C"][0])
    assert uc.to_dict()["bounds"]["kappa_lower_limit"]["at_K0"]["value"] is None   # +inf at sigma0 = 0
    with pytest.raises(InputError):
        uniform_constants(s, r=-1, kappa=1, sdp=False)
    with pytest.raises(InputError):
        uniform_constants(s, iterates=[np.eye(3)], r=1, kappa=1, sdp=False)
    with pytest.raises(InputError):
        uniform_constants(s, r=1, kappa=1, sdp=False, max_iterates=1)


def test_extra_points_max_iterates_and_kappas_change_the_sample():
    from netlqr_theory.bounds.uniform import random_sublevel_points

    s = paper_system("line", n=5, sigma0=0.2)
    run = run_algorithm(s, kappa=1, r=1, eta=0.02, T=10, keep_every=1, step_size_check=None)
    pts = random_sublevel_points(s, r=1, count=3, seed=4)
    C0 = lqr.evaluate(s, s.K0).cost
    assert len(pts) == 3 and all(lqr.evaluate(s, K).cost <= C0 and np.all(K[~s.mask(1)] == 0) for _, K in pts)
    a = uniform_constants(s, iterates=run, r=1, kappa=1, sdp=False, max_iterates=4, extra=pts, kappas=[0, 1])
    names = [p.name for p in a.points]
    assert names[:1] == ["K0"] and sum(n.startswith("K(") for n in names) == 3      # K(0) is K0: 3 of 4 kept
    assert names[-3:] == ["random 1", "random 2", "random 3"]
    assert "max_over_extra" in a.summary("ed_C")
    b = uniform_constants(s, r=1, kappa=1, sdp=False, kappas=[1])
    assert a.values["ed_C"][0] >= b.values["ed_C"][0]                # a fit over more kappas is at least as large
    with pytest.raises(InputError):
        uniform_constants(s, r=1, kappa=1, sdp=False, extra=[("K*", s.K0)])
