"""The theorem's hypotheses along a run (netlqr_theory.bounds.trajectory)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from netlqr_theory import lqr
from netlqr_theory.algorithm import run_algorithm
from netlqr_theory.bounds import theorem_constants
from netlqr_theory.bounds.ed import ed_constants
from netlqr_theory.bounds.trajectory import check_trajectory
from netlqr_theory.errors import InputError, UnstableControllerError
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import NetworkGraph
from netlqr_theory.system import NetworkedSystem


def _kite() -> NetworkedSystem:
    """Six agents on a graph of no paper family (a triangle with a tail and a pendant), unstable open loop,
    block-diagonal stabilizing K0."""
    g = NetworkGraph(6, [(0, 1), (1, 2), (0, 2), (2, 3), (3, 4), (1, 5)])
    A = 0.35 * g.adjacency + 0.5 * np.eye(6)
    I = np.eye(6)
    return NetworkedSystem(g, A, I, I, 2.0 * I, Psi=I, sigma0=0.3, K0=0.6 * I)


@pytest.fixture(scope="module")
def kite_run():
    s = _kite()
    opt = lqr.optimal_controller(s)
    run = run_algorithm(s, kappa=1, r=1, eta=0.02, T=12, keep_every=1, step_size_check=None, optimal=opt)
    return s, opt, run


def test_bound_at_every_iterate_equals_theorem_constants(kite_run):
    s, opt, run = kite_run
    ed = ed_constants(s, r=1, C=1e-7, rho=0.4)
    tr = check_trajectory(s, run.snapshots, kappa=3, r=1, eta=1e-9, ed=ed, optimal=opt)
    assert tr.iterates_checked == len(run.snapshots) == 13
    for i, (t, K) in list(enumerate(run.snapshots))[::3]:
        # theorem_constants measures L-bar from system.K0: the run starts there
        tc = theorem_constants(s, K, r=1, kappa=3, ed=ed, eta=1e-9, optimal=opt, certify=False, oracle=False)
        for rd in ("as_printed", "derived"):
            a, b = tr.bounds(rd)[i], tc.step_size[rd].value.value
            assert a == b or (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-12 * abs(b)
            for name, term in tc.step_size[rd].terms.items():
                v = tr.step_size[rd][i].terms[name].value
                assert v == term.value or abs(v - term.value) <= 1e-12 * abs(term.value)
        kl = tc.kappa_lower_limit["as_printed"].value
        assert abs(tr.kappa_limits()[i] - kl) <= 1e-12 * abs(kl)


def test_first_failure_is_found_and_flips_with_eta(kite_run):
    s, opt, run = kite_run
    ed = ed_constants(s, r=1, C=1e-7, rho=0.4)
    base = check_trajectory(s, run.snapshots, kappa=3, r=1, eta=1e-12, ed=ed, optimal=opt, reading="derived")
    b = base.bounds("derived")
    assert np.all(b > 0), "the constructed case needs a positive bound at every iterate"
    lo = float(b.min())
    ok = check_trajectory(s, run.snapshots, kappa=3, r=1, eta=lo * (1 - 1e-6), ed=ed, optimal=opt,
                          reading="derived")
    assert ok.status == "holds" and ok.first_failure is None
    # eta just above the smallest bound: violated, first at the first iterate whose bound is <= eta
    eta = lo * (1 + 1e-6)
    bad = check_trajectory(s, run.snapshots, kappa=3, r=1, eta=eta, ed=ed, optimal=opt, reading="derived")
    assert bad.status == "violated"
    expect = next(t for (t, K) in run.snapshots
                  if theorem_constants(s, K, r=1, kappa=3, ed=ed, eta=eta, optimal=opt, certify=False,
                                       oracle=False).step_size["derived"].value.value <= eta)
    ff = bad.first_failure
    assert (ff.iterate, ff.condition, ff.reading) == (expect, "step_size", "derived")
    assert ff.value == eta and ff.bound <= eta
    d = bad.to_dict()
    assert d["first_failure"]["iterate"] == expect and d["status"] == "violated"


def test_kappa_just_below_the_limit_fails_there(kite_run):
    s, opt, run = kite_run
    ed = ed_constants(s, r=1, C=1e3, rho=0.4)
    tr = check_trajectory(s, run.snapshots, kappa=100, r=1, eta=1e-12, ed=ed, optimal=opt)
    kl = tr.kappa_limits()
    j = int(np.argmax(kl))
    kap = int(np.floor(kl[j]))                       # the largest integer at or below the largest limit
    assert kl.min() > 0 and kap <= kl[j]
    tr2 = check_trajectory(s, run.snapshots, kappa=kap, r=1, eta=1e-12, ed=ed, optimal=opt)
    first = int(np.flatnonzero(kl >= kap)[0])
    f = tr2.first_failures[("kappa_lower_limit", "as_printed")]
    assert f is not None and f.iterate == run.snapshots[first][0] and f.bound == kl[first]
    assert tr2.growth["exceeds_kappa_from"] == run.snapshots[first][0]


def test_kappa_limit_grows_as_the_gradient_vanishes_closed_form():
    s = _kite()
    opt = lqr.optimal_controller(s)
    # r = 1 < diameter: the run converges to a stationary point of C on M^1 with C > C(K*)
    run = run_algorithm(s, kappa=10, r=1, eta=0.05, T=40, keep_every=1, step_size_check=None, optimal=opt)
    ed = ed_constants(s, r=1, C=0.5, rho=0.4)
    tr = check_trajectory(s, run, kappa=30, r=1, eta=1e-12, ed=ed, optimal=opt)
    kl, g = tr.kappa_limits(), tr.gradient_norm
    assert g[-1] < 1e-4 * g[0] and run.cost[-1] > opt.cost * (1 + 1e-3)
    # closed form: kappa_min = [log(2 sqrt(d) C E(C) C_ED sum L / sigma_1(Q)) - 2 log ||g||_F] / (-log rho) - 1
    mu = np.linalg.eigvalsh(s.Psi).min()
    q1 = np.linalg.eigvalsh(s.Q).min()
    BtB = s.B.T @ s.B
    lr = -math.log(0.4)
    for i, (t, K) in enumerate(run.snapshots):
        C = lqr.evaluate(s, K).cost
        E = math.sqrt((C - opt.cost) * np.linalg.norm(s.R + C / mu * BtB, 2) / mu)
        num = 2 * math.sqrt(s.d) * C * E * 0.5 * ed.sum_L / q1
        assert kl[i] == pytest.approx((math.log(num) - 2 * math.log(g[i])) / lr - 1, rel=1e-9)
    # the cost part of the logarithm stays bounded: the growth is that of -2 log ||g|| / (-log rho)
    assert abs((kl[-1] - kl[0]) - 2 * math.log(g[0] / g[-1]) / lr) < 0.1 * (kl[-1] - kl[0])
    assert kl[-1] > 30 > kl[0]
    gr = tr.growth
    assert gr["grows_without_bound"] is True
    assert gr["limit_change_from_gradient"] == pytest.approx(2 * math.log(g[0] / g[-1]) / lr)
    assert gr["limit_change"] == pytest.approx(kl[-1] - kl[0])
    assert "grows like 2 log(1/||P grad||_F)" in gr["statement"]
    # the run's own records were reused: spectral radius and cost
    assert np.array_equal(tr.spectral_radius, run.spectral_radius)


def test_sigma0_zero_is_vacuous_and_json_has_no_infinities():
    s = paper_system("line", n=5)
    run = run_algorithm(s, kappa=2, r=2, eta=1e-3, T=3, keep_every=1, step_size_check=None)
    tr = check_trajectory(s, run.snapshots, kappa=2, r=2, eta=1e-3, ed=ed_constants(s, r=2))
    d = tr.to_dict(per_iterate=True)
    text = json.dumps(d, allow_nan=False)            # raises on inf / nan
    assert tr.status == "vacuous" and d["first_failure"]["vacuous"] is True
    assert d["kappa_lower_limit"]["max"] is None and "+inf" in d["kappa_lower_limit"]["note"]
    assert d["certified"] is False and d["certified_note"] == "floating point, uncertified"
    assert set(d) >= {"iterates_checked", "first_failure", "kappa_lower_limit", "growth", "status", "reason"}
    assert set(d["kappa_lower_limit"]) >= {"min", "max", "last"}
    assert set(d["first_failure"]) >= {"iterate", "condition", "value", "bound", "reading", "reason"}
    assert "array(" not in repr(tr) and len(repr(tr)) < 300 and "Infinity" not in text


def test_unstable_iterate_is_a_stability_failure():
    s = _kite()
    K0 = s.K0
    bad = K0 - 3.0 * np.eye(6)                       # rho(A - B K) = rho(A + 3 I) > 1
    tr = check_trajectory(s, [(0, K0), (5, bad), (6, K0)], kappa=2, r=1, eta=1e-3,
                          ed=ed_constants(s, r=1, C=1.0, rho=0.5))
    f = tr.first_failures[("stability", "as_printed")]
    assert f.iterate == 5 and f.bound == 1.0 and f.value > 1
    assert tr.iterates_checked == 2
    with pytest.raises(UnstableControllerError):
        check_trajectory(s, [bad], kappa=2, r=1, eta=1e-3, ed=None)


@pytest.mark.parametrize("kw, culprit", [
    ({"eta": 0.0}, "eta"), ({"eta": math.inf}, "eta"), ({"kappa": -1}, "kappa"), ({"r": "2"}, "r"),
    ({"reading": "derived_oracle"}, "reading"), ({"iterates": [(3, None), (1, None)]}, "iterates"),
    ({"iterates": [np.zeros((2, 2))]}, "K"), ({"iterates": 5}, "iterates"),
])
def test_bad_input(kw, culprit):
    s = _kite()
    args = dict(iterates=[s.K0], kappa=2, r=1, eta=1e-3, ed=None)
    args.update(kw)
    if culprit == "iterates" and isinstance(args["iterates"], list):
        args["iterates"] = [(t, s.K0) for t, _ in args["iterates"]]
    with pytest.raises(InputError) as exc:
        check_trajectory(s, args.pop("iterates"), **args)
    assert exc.value.culprit == culprit


def test_infinite_ed_inputs_skip_the_solves_but_not_stability():
    """sigma0 = 0: the conditions are vacuous at every K, so only K(0) is evaluated; an unstable later
    iterate is still found."""
    s = paper_system("cycle", n=6)
    run = run_algorithm(s, kappa=2, r=2, eta=1e-3, T=4, keep_every=1, step_size_check=None)
    ed = ed_constants(s, r=2)
    tr = check_trajectory(s, run, kappa=2, r=2, eta=1e-3, ed=ed)
    assert tr.iterates_checked == 5 and list(tr.evaluated) == [0]
    assert np.allclose(tr.cost, run.cost, rtol=1e-12) and np.array_equal(tr.spectral_radius, run.spectral_radius)
    assert tr.status == "vacuous" and any("vacuous" in n for n in tr.notes)
    bad = s.K0 - 3.0 * np.eye(6)
    tr2 = check_trajectory(s, list(run.snapshots[:2]) + [(7, bad)], kappa=2, r=2, eta=1e-3, ed=ed)
    f = tr2.first_failures[("stability", "as_printed")]
    assert f is not None and f.iterate == 7 and f.value >= 1
    d = tr2.to_dict(per_iterate=True)
    assert d["constants_evaluated_at"] == 1 and d["per_iterate"]["t_evaluated"] == [0]


def test_recorder_gives_the_same_check_without_solving_again(kite_run):
    """A run made with TrajectoryRecorder: the same bounds and limits (up to rounding: the run's evaluation
    is the localized module's), with only K(0) and the last iterate evaluated again."""
    from netlqr_theory.bounds.trajectory import TrajectoryRecorder

    s, opt, _ = kite_run
    rec = TrajectoryRecorder(s, r=1)
    run = run_algorithm(s, kappa=1, r=1, eta=0.02, T=12, keep_every=1, step_size_check=rec, optimal=opt)
    assert sorted(rec.records) == list(range(12))
    ed = ed_constants(s, r=1, C=1e-7, rho=0.4)
    a = check_trajectory(s, run, kappa=3, r=1, eta=1e-9, ed=ed, optimal=opt, records=rec)
    b = check_trajectory(s, run, kappa=3, r=1, eta=1e-9, ed=ed, optimal=opt)
    for rd in ("as_printed", "derived"):
        x, y = a.bounds(rd), b.bounds(rd)
        assert np.allclose(x, y, rtol=1e-9, equal_nan=True)
    assert np.allclose(a.kappa_limits(), b.kappa_limits(), rtol=1e-9)
    assert a.status == b.status
    c = check_trajectory(s, run, kappa=3, r=2, eta=1e-9, ed=ed, optimal=opt, records=rec)   # another r: ignored
    assert any("records ignored" in n for n in c.notes)
    assert np.allclose(c.bounds("derived"), check_trajectory(s, run, kappa=3, r=2, eta=1e-9, ed=ed,
                                                             optimal=opt).bounds("derived"), rtol=1e-12)


def test_fast_spectral_norm_matches_the_svd():
    from netlqr_theory.bounds.trajectory_records import norm2_eigh as _norm2

    rng = np.random.default_rng(2)
    for shape in [(7, 7), (5, 9), (9, 4), (1, 1)]:
        M = rng.standard_normal(shape) * 1e150           # the scaling avoids overflow of M^T M
        assert _norm2(M) == pytest.approx(np.linalg.norm(M, 2), rel=1e-13)
    S = rng.standard_normal((6, 6))
    S = S @ S.T + np.eye(6)
    assert _norm2(S, psd=True) == pytest.approx(np.linalg.norm(S, 2), rel=1e-13)
    assert _norm2(np.zeros((3, 3))) == 0.0 and _norm2(np.diag([1.0, -4.0])) == 4.0


def test_certify_decides_on_enclosures_and_progress_is_reported(kite_run):
    s, opt, run = kite_run
    ed = ed_constants(s, r=1, C=1e-7, rho=0.4)
    base = check_trajectory(s, run.snapshots[:4], kappa=3, r=1, eta=1e-12, ed=ed, optimal=opt, reading="derived")
    lo = float(base.bounds("derived").min())
    msgs = []
    ok = check_trajectory(s, run.snapshots[:4], kappa=3, r=1, eta=0.5 * lo, ed=ed, optimal=opt, reading="derived",
                          certify=True)
    bad = check_trajectory(s, run.snapshots[:4], kappa=3, r=1, eta=2.0 * lo, ed=ed, optimal=opt, reading="derived",
                           certify=True)
    assert ok.status == "holds" and ok.certified and ok.to_dict()["certified_note"].startswith("certified")
    assert bad.status == "violated" and bad.first_failure.certified
    assert all(st.value.certified for st in ok.step_size["derived"])
    check_trajectory(s, run, kappa=3, r=1, eta=1e-12, ed=ed, optimal=opt, progress=msgs.append)
    assert msgs and all(m.startswith("trajectory: iterate") for m in msgs)


def test_a_run_without_recorded_rho_is_checked_the_same():
    """record_rho=False leaves rho nan between the ends: stability is not taken from it (every kept
    iterate is stabilizing); the bounds and the verdicts equal those of the same iterates given as a
    list, and the sigma0 = 0 shortcut (stability only) still passes every iterate."""
    k = _kite()
    W = k.graph.adjacency
    A = 0.5 * np.eye(6) + 0.45 * np.triu(W) + 0.25 * np.tril(W)         # unequal directions: not symmetric
    s = NetworkedSystem(k.graph, A, np.eye(6), np.eye(6), 2.0 * np.eye(6), Psi=np.eye(6), sigma0=0.3,
                        K0=0.6 * np.eye(6))
    opt = lqr.optimal_controller(s)
    run = run_algorithm(s, kappa=100, r=1, eta=0.02, T=12, keep_every=1, step_size_check=None, optimal=opt,
                        record_rho=False)
    assert np.isnan(run.spectral_radius[1:-1]).all() and np.isfinite(run.spectral_radius[[0, -1]]).all()
    ed = ed_constants(s, r=1, C=1e-7, rho=0.4)
    a = check_trajectory(s, run, kappa=3, r=1, eta=1e-9, ed=ed, optimal=opt)
    b = check_trajectory(s, run.snapshots, kappa=3, r=1, eta=1e-9, ed=ed, optimal=opt)
    assert a.status == b.status and a.first_failures[("stability", "as_printed")] is None
    assert a.iterates_checked == b.iterates_checked == 13
    assert np.allclose(a.bounds("derived"), b.bounds("derived"), rtol=1e-12, equal_nan=True)
    s0 = s.with_(sigma0=0.0)
    run0 = run_algorithm(s0, kappa=100, r=1, eta=0.02, T=6, keep_every=1, step_size_check=None, record_rho=False)
    assert np.isnan(run0.spectral_radius[1:-1]).all()
    tr0 = check_trajectory(s0, run0, kappa=3, r=1, eta=1e-3, ed=ed_constants(s0, r=1))
    assert tr0.iterates_checked == 7 and tr0.first_failures[("stability", "as_printed")] is None
