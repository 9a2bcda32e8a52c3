"""Lemma 1, Lemma 2, the exact ED quantity and the localized gradient error."""
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netlqr_theory import decay
from netlqr_theory import strategies as nst
from netlqr_theory.blocks import block_norms
from netlqr_theory.errors import InputError, UnstableControllerError
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import line
from netlqr_theory.lqr import local_q_function, optimal_controller
from netlqr_theory.system import NetworkedSystem


# ------------------------------------------------------------------ Lemma 1
def _lemma1_brute(system, K, t_max, reading):
    """max ||[F^t]_i'j|| / ||[F^t]_ij|| by plain loops (0/0 = 0, x/0 = inf)."""
    F = system.A - system.B @ K
    D = system.graph.dist
    x = system.partition.x
    dmax = int(D.max())
    worst = 0.0
    P = np.eye(F.shape[0])
    for t in range(1, t_max + 1):
        P = F @ P
        N = block_norms(P, x, x)
        for kappa in range(dmax):
            for j in range(system.n):
                for i in range(system.n):
                    if not (D[i, j] == kappa if reading == "exact" else D[i, j] <= kappa):
                        continue
                    for ip in range(system.n):
                        if D[ip, j] != kappa + 1:
                            continue
                        if N[ip, j] == 0:
                            continue
                        worst = max(worst, math.inf if N[i, j] == 0 else N[ip, j] / N[i, j])
    return worst


@given(nst.systems_with_controllers(r=1, max_agents=5), st.sampled_from(["exact", "within"]))
@settings(max_examples=15)
def test_lemma1_rho_matches_brute_force(pair, reading):
    system, K = pair
    c = decay.lemma1_check(system, K, t_max=4, reading=reading, certify=False)
    brute = _lemma1_brute(system, K, 4, reading)
    if math.isinf(brute):
        assert c.rho is None
    else:
        assert c.rho == pytest.approx(brute, rel=1e-12, abs=0)
    cc = decay.lemma1_check(system, K, t_max=4, reading=reading, certify=True)
    if cc.verdict == "violated":                  # a certified witness is a real violation
        w = cc.witness
        F = system.A - system.B @ K
        N = block_norms(np.linalg.matrix_power(F, w["t"]), system.partition.x, system.partition.x)
        assert N[w["i_prime"], w["j"]] >= N[w["i"], w["j"]] * (1 - 1e-9) and N[w["i_prime"], w["j"]] > 0
        assert system.graph.dist[w["i_prime"], w["j"]] == w["kappa"] + 1
    if cc.verdict == "holds":
        assert brute < 1


def _weakly_coupled_line(n=6, a=0.5, b=0.05):
    g = line(n)
    A = 0.3 * g.adjacency.astype(float)
    F = a * np.eye(n) + b * g.adjacency
    I = np.eye(n)
    return NetworkedSystem(g, A, I, I, I, Psi=I, K0=A - F), F


def test_lemma1_holds_for_weak_coupling():
    s, F = _weakly_coupled_line()
    c = decay.lemma1_check(s, s.K0, t_max=5)
    # to first order in b/a, ||[F^t]_{j+1,j}|| / ||[F^t]_jj|| = t b / a = 0.5 at t = 5
    assert c.verdict == "holds"
    assert c.rho == pytest.approx(_lemma1_brute(s, s.K0, 5, "exact"), rel=1e-12)
    assert 0.4 < c.rho < 0.5 <= c.rho * (1 + 2 * 0.05 / 0.5) and c.rho_upper >= c.rho
    # for large t the ratios tend to ratios of the Perron vector, which grows away from the ends
    late = decay.lemma1_check(s, s.K0, t_max=20)
    assert late.verdict == "violated" and late.witness["t"] == 13 and late.witness["j"] in (0, 5)
    assert decay.lemma1_check(s, s.K0, t_max=3, reading="literal").verdict == "violated"


def test_lemma1_paper_systems_violated_by_parity():
    s = paper_system("grid", n=4)
    for K in (s.K0, optimal_controller(s).K):
        c = decay.lemma1_check(s, K, t_max=6)
        assert c.verdict == "violated" and c.witness["t"] >= 1
        F = s.A - s.B @ K
        N = np.abs(np.linalg.matrix_power(F, c.witness["t"]))
        w = c.witness
        assert N[w["i_prime"], w["j"]] >= N[w["i"], w["j"]]


# ------------------------------------------------------------------ Lemma 2
def test_lemma2_conditions_on_the_paper_grid():
    s = paper_system("grid", n=5)
    c = decay.lemma2_check(s, s.K0, t_max=10)
    assert c.r == 1
    from netlqr_theory.blocks import overline
    from netlqr_theory.walks import paper_constants

    D = paper_constants(s.graph)[1]
    assert c.interaction.value == pytest.approx(overline(s.A, s.partition.x, s.partition.x) * D)
    assert c.interaction.verdict == ("holds" if c.interaction.value <= 1 else "violated")
    assert c.walks.verdict in decay.VERDICTS and c.verdict in decay.VERDICTS


def _lemma2_system(n=8, a=0.1):
    """A line whose A satisfies the interaction condition with the table's D: a (3e/2)^(3/2) <= 1."""
    g = line(n)
    A = a * g.adjacency.astype(float)
    I = np.eye(n)
    return NetworkedSystem(g, A, I, I, I, Psi=I)


def test_system_built_for_lemma2_shows_the_property():
    s = _lemma2_system()
    c = decay.lemma2_check(s, s.K0, t_max=20)
    assert c.walks.verdict == "holds" and c.interaction.verdict == "holds" and c.verdict == "holds"
    rho = c.rho
    assert rho == pytest.approx(math.exp(-0.5))
    m = decay.measure_ed(s, s.K0)
    # measured decay is at least the lemma's rate: per hop and as an envelope
    assert m.rho <= rho and m.rho_step <= rho
    for k, e in zip(m.kappas, m.max_epsilon):
        assert e <= m.C_at(rho) * rho ** (k + 1) * (1 + 1e-12)
    a = decay.analyze_controller(s, s.K0, "K0", decay.DecaySettings(t_max=5))
    assert a.statements["lemma2"]["verdict"] == "holds"


# ------------------------------------------------------- the exact ED quantity
def _rollout_difference(system, K, i, z, z2, horizon=400):
    """Q_K^i(z) - Q_K^i(z') by noise-free rollouts of the local cost (no use of H).

    The noise adds the same amount to both, so only the deterministic parts differ.
    """
    dx = system.d_x
    Qi, Ri = system.local_Q[i], system.local_R[i]
    x, u = z[:dx].copy(), z[dx:].copy()
    y, v = z2[:dx].copy(), z2[dx:].copy()
    total = 0.0
    for _ in range(horizon):
        total += x @ Qi @ x + u @ Ri @ u - (y @ Qi @ y + v @ Ri @ v)
        x = system.A @ x + system.B @ u
        y = system.A @ y + system.B @ v
        u, v = -K @ x, -K @ y
    return total


@given(nst.systems_with_controllers(r=1, max_agents=5, target_spectral_radius=(0.2, 0.6)), st.data())
@settings(max_examples=12)
def test_ed_quantity_against_brute_force(pair, data):
    system, K = pair
    i = data.draw(st.integers(0, system.n - 1))
    kappa = data.draw(st.integers(0, max(int(system.graph.diameter) - 1, 0)))
    q = local_q_function(system, K, i)
    eps = decay.q_dependence(system, K, i, kappa, H=q.H)
    out = decay.out_coordinates(system, i, kappa)
    inside = np.setdiff1d(np.arange(system.d_x + system.d_u), out)
    rng = np.random.default_rng(data.draw(st.integers(0, 2 ** 31)))
    # the rollout is truncated: its error is about rho^(2 horizon) for the closed loop's rho
    # (the strategy sets rho(A); rho(A - BK) can be near 1)
    rho = float(np.abs(np.linalg.eigvals(system.A - system.B @ K)).max())
    horizon = int(min(50_000, max(400, 20.0 / max(-math.log(rho), 1e-6))))
    worst = 0.0
    for _ in range(30):
        z = rng.uniform(-1, 1, system.d_x + system.d_u)
        z2 = rng.uniform(-1, 1, system.d_x + system.d_u)
        z2[inside] = z[inside]
        diff = _rollout_difference(system, K, i, z, z2, horizon=horizon)
        assert diff == pytest.approx(q(z[:system.d_x], z[system.d_x:]) - q(z2[:system.d_x], z2[system.d_x:]),
                                     rel=1e-7, abs=1e-9)
        bound = eps * np.linalg.norm(z + z2) * np.linalg.norm(z - z2)
        assert abs(diff) <= bound * (1 + 1e-7) + 1e-12
        if bound > 0:
            worst = max(worst, abs(diff) / bound)
    if out.size:
        # the constant is attained: s, delta from the top singular pair of H[:, out]
        U, S, Vt = np.linalg.svd(q.H[:, out])
        s = U[:, 0]
        delta = np.zeros_like(s)
        delta[out] = Vt[0]
        z, z2 = (s + delta) / 2, (s - delta) / 2
        diff = _rollout_difference(system, K, i, z, z2, horizon=horizon)
        assert abs(diff) == pytest.approx(eps * np.linalg.norm(z + z2) * np.linalg.norm(z - z2), rel=1e-6)
    assert worst <= 1 + 1e-7


def test_ed_measurement_vanishes_outside_and_fits():
    s = paper_system("line", n=7)
    m = decay.measure_ed(s, s.K0, kappas=range(0, 7))
    assert m.max_epsilon[-1] == 0.0             # kappa = 6 = diameter: nothing outside
    assert all(e > 0 for e in m.max_epsilon[:-1])
    for k, e in zip(m.kappas, m.max_epsilon):
        assert e <= m.C * m.rho ** (k + 1) * (1 + 1e-12)
    with pytest.raises(UnstableControllerError):
        decay.measure_ed(s, -10 * np.eye(7))


# ---------------------------------------------------------- gradient error
@given(nst.systems_with_controllers(r=1, max_agents=6))
@settings(max_examples=10)
def test_gradient_error_vanishes_at_the_diameter(pair):
    system, K = pair
    d = int(system.graph.diameter)
    p = decay.gradient_error_profile(system, K)
    assert p.kappas[-1] == d
    from netlqr_theory.lqr import gradient

    scale = max(1.0, float(np.linalg.norm(gradient(system, K))))
    assert p.max_error[-1] <= 1e-9 * scale
    # dropping costs can only matter below the diameter; the profile is reported for every kappa
    assert len(p.max_error) == d + 1


def test_gradient_error_decreases_on_the_paper_line():
    s = paper_system("line", n=9)
    p = decay.gradient_error_profile(s, s.K0)
    assert p.max_error[0] > p.max_error[4] > p.max_error[-1] == pytest.approx(0, abs=1e-12)
    assert 0 < p.rho < 1


# ---------------------------------------------------------- report section
def test_report_section_keys_and_json():
    from netlqr_theory.report import VerifyContext, run_section

    s = paper_system("cycle", n=7)
    ctx = VerifyContext(s, certify=True)
    out = run_section("decay", ctx)
    json.dumps(out, allow_nan=False)
    for name in ("K0", "K_star"):
        c = out["controllers"][name]
        assert c["lemma1"]["verdict"] in decay.VERDICTS
        assert c["lemma2"]["walks"]["verdict"] in decay.VERDICTS
        assert c["lemma2"]["interaction"]["verdict"] in decay.VERDICTS
        assert isinstance(c["lemma2"]["interaction"]["value"], float)
        assert c["ed"]["rho"] is None or 0 < c["ed"]["rho"] < 1
        assert "c" in c["sed"]["K"] and "gamma" in c["sed"]["K"]
        if c["lemma1"]["verdict"] == "violated":
            assert isinstance(c["lemma1"]["witness"]["t"], int)


@pytest.mark.parametrize("call, err, fragment", [
    (lambda s: decay.lemma1_check(s, s.K0, reading="maybe"), InputError, "reading"),
    (lambda s: decay.lemma1_check(s, s.K0, t_max=0), InputError, "t_max"),
    (lambda s: decay.lemma1_check(s, np.zeros((2, 2))), InputError, "K"),
    (lambda s: decay.measure_ed(s, s.K0, agents=[99]), InputError, "agents"),
    (lambda s: decay.gradient_error_profile(s, 5 * np.eye(5)), UnstableControllerError, "stabilize"),
    (lambda s: decay.measure_ed(s, s.K0).C_at(1.5), InputError, "rho"),
])
def test_bad_input(call, err, fragment):
    s = paper_system("line", n=5)
    with pytest.raises(err, match=fragment):
        call(s)


def test_optional_controllers_sdp_and_iterates():
    pytest.importorskip("cvxpy")
    from netlqr_theory.report import VerifyContext, VerifySettings, run_section

    s = paper_system("cycle", n=6)
    K_iter = 0.5 * s.project(optimal_controller(s).K, 1)        # e.g. an iterate of the algorithm
    ctx = VerifyContext(s, settings=VerifySettings(sdp=True))
    ctx.controllers["K_iter_5"] = K_iter
    out = run_section("decay", ctx)
    assert sorted(out["controllers"]) == ["K0", "K_iter_5", "K_sdp", "K_star"]
    Ks = decay.decay_controllers(s, sdp=True)["K_sdp"]
    assert np.abs(Ks - optimal_controller(s).K).max() < 1e-3       # the SDP recovers K* (inexactly)
    assert out["controllers"]["K_iter_5"]["lemma2"]["r"] == 1


# ------------------------------------------------- large-system paths on small systems
@given(nst.systems_with_controllers(r=1, max_agents=6))
@settings(max_examples=10, deadline=None)
def test_lanczos_ed_equals_dense_eigenvalues(pair):
    system, K = pair
    try:
        dense = decay.measure_ed(system, K, method="dense")
    except UnstableControllerError:
        return
    lz = decay.measure_ed(system, K, method="lanczos")
    k = len(lz.kappas)
    assert lz.kappas == dense.kappas[:k]
    scale = max(float(dense.epsilon.max()), 1e-300)
    assert np.allclose(lz.epsilon, dense.epsilon[:, :k], rtol=1e-8, atol=1e-11 * scale)
    # kappas left out are below the noise floor of every agent (eps_i is non-increasing in kappa)
    assert np.all(dense.epsilon[:, k:] <= decay.NOISE_FLOOR * dense.epsilon[:, :1] * (1 + 1e-6) + 1e-11 * scale)


@given(nst.systems_with_controllers(r=1, max_agents=6), st.data())
@settings(max_examples=10, deadline=None)
def test_gradient_errors_of_selected_agents_equal_the_full_computation(pair, data):
    system, K = pair
    agents = data.draw(st.lists(st.integers(0, system.n - 1), min_size=1, max_size=3, unique=True))
    r = data.draw(st.sampled_from([None, 1.0]))
    try:
        full = decay.gradient_error_profile(system, K, r=r)
    except UnstableControllerError:
        return
    part = decay.gradient_error_profile(system, K, r=r, agents=agents)
    scale = max(float(full.errors.max()), 1e-300)
    assert np.allclose(part.errors, full.errors[sorted(agents)], rtol=1e-8, atol=1e-10 * scale)
    assert part.to_dict()["agents"] == sorted(agents)


def test_lemma1_without_pairs_is_vacuous_not_holds():
    """On a complete graph (diameter 1) no agent is kappa + 1 = 2 hops from anyone: kappa = 1 tests nothing."""
    import networkx as nx
    g = nx.complete_graph(3)
    I = np.eye(3)
    A = 0.5 * I + 0.2 * (np.ones((3, 3)) - I)
    s = NetworkedSystem(g, A, I, I, I, Psi=I, K0=np.zeros((3, 3)))
    c = decay.lemma1_check(s, s.K0, t_max=4, kappas=[1, 2])
    assert c.verdict == "vacuous" and "nothing was tested" in c.note
    # kappa = 0 (each agent against its neighbours) has pairs, so the check decides
    assert decay.lemma1_check(s, s.K0, t_max=4, kappas=[0]).verdict in ("holds", "violated")
    # the path of 3 has a pair at 1 and 2 hops, and the check decides kappa = 1
    g2 = nx.path_graph(3)
    s2 = NetworkedSystem(g2, 0.5 * I + 0.2 * nx.to_numpy_array(g2), I, I, I, Psi=I, K0=np.zeros((3, 3)))
    assert decay.lemma1_check(s2, s2.K0, t_max=4, kappas=[1]).verdict in ("holds", "violated")
    a = decay.analyze_controller(s, s.K0, settings=decay.DecaySettings(t_max=4, certify=False, lemma1_kappas=(1,)))
    assert a.statements["lemma1"]["verdict"] == "vacuous"


# ------------------------------------------- the all-agent ED measurement
def _eps_by_definition(system, K, kappas):
    """eps_i(kappa) = ||H^i[:, out_i(kappa)]||_2 from each agent's H^i (lqr.local_q_function): one SVD
    per pair, nothing shared."""
    out = np.zeros((system.n, len(kappas)))
    for i in range(system.n):
        H = local_q_function(system, K, i).H
        for c, k in enumerate(kappas):
            cols = decay.out_coordinates(system, i, k)
            out[i, c] = np.linalg.norm(H[:, cols], 2) if cols.size else 0.0
    return out


def _assert_same_eps(m, ref):
    # the floating H^i carries absolute errors of a few eps ||H^i|| (the Lyapunov solves), so values
    # are compared relative to the largest one, and relatively where they stand above that noise
    scale = max(float(ref.max()), 1e-300)
    assert np.all(np.abs(m.epsilon - ref) <= 1e-12 * scale + 1e-9 * ref)


@given(nst.systems_with_controllers(r=1, max_agents=6), st.data())
@settings(max_examples=25, deadline=None)
def test_ed_of_all_agents_equals_the_definition(pair, data):
    """Heterogeneous blocks, local costs over the neighbourhood (kappa = 0 reaches them), non-symmetric
    closed loops (the doubling solver)."""
    system, K = pair
    try:
        m = decay.measure_ed(system, K, method="dense")
    except UnstableControllerError:
        return
    _assert_same_eps(m, _eps_by_definition(system, K, m.kappas))
    agents = data.draw(st.lists(st.integers(0, system.n - 1), min_size=1, max_size=3, unique=True))
    sub = decay.measure_ed(system, K, agents=agents, kappas=m.kappas)
    assert sub.agents == tuple(sorted(agents))
    assert np.allclose(sub.epsilon, m.epsilon[sorted(agents)], rtol=1e-12, atol=1e-14 * max(m.epsilon.max(), 1e-300))


def _nonnormal_line(n=6):
    g = line(n)
    A = 0.5 * np.eye(n) + 4.0 * np.eye(n, k=1)             # transient growth: the Schur solver
    I = np.eye(n)
    return NetworkedSystem(g, A * (0.6 / 0.5), I, I, I, Psi=I)


@pytest.mark.parametrize("make, method", [
    (lambda: paper_system("grid", n=4), "eigh"),                       # symmetric A - BK at K0 = 0
    (lambda: _nonnormal_line(), "schur"),
])
def test_ed_of_all_agents_on_each_solver_path(make, method):
    from netlqr_theory.lqr import closed_loop_solver

    s = make()
    for K in (s.K0, optimal_controller(s).K):
        m = decay.measure_ed(s, K)
        if K is s.K0:
            assert closed_loop_solver(s, K).method == method
        _assert_same_eps(m, _eps_by_definition(s, K, m.kappas))


def test_ed_of_all_agents_across_components_and_for_a_singular_q():
    """Coordinates of another component are at infinite distance: outside N_i^kappa for every kappa."""
    from netlqr_theory.graphs import NetworkGraph
    from nonfamily_systems import singular_q

    g = NetworkGraph(5, [(0, 1), (1, 2), (3, 4)])
    A = 0.4 * np.eye(5) + 0.2 * g.adjacency
    I = np.eye(5)
    s = NetworkedSystem(g, A, I, I, I, Psi=I)
    assert {3, 4, 8, 9} <= set(decay.out_coordinates(s, 0, 5).tolist())   # x_3, x_4, u_3, u_4
    m = decay.measure_ed(s, s.K0, kappas=range(0, 3))
    assert m.epsilon[0, 0] > 0 and m.epsilon[0, 2] == 0.0  # agent 0: nothing couples it to 3, 4
    _assert_same_eps(m, _eps_by_definition(s, s.K0, m.kappas))
    sq = singular_q()
    m = decay.measure_ed(sq, sq.K0)
    _assert_same_eps(m, _eps_by_definition(sq, sq.K0, m.kappas))


def test_one_ed_measurement_and_one_evaluation_per_controller_in_a_report(monkeypatch):
    """The context makes each controller's floating evaluation and ED fit once; the decay section and the
    bounds section's fitted constants use them (no measurement or evaluation made twice)."""
    import netlqr_theory.decay.analysis as analysis
    import netlqr_theory.decay.measurement as measurement
    import netlqr_theory.lqr as lqr
    import netlqr_theory.report.context as context
    from netlqr_theory.report import VerifyContext, VerifySettings, run_section

    calls = {"ed": [], "evaluate": []}
    real_ed, real_eval = measurement.measure_ed, lqr.evaluate

    def counted_ed(system, K, **kw):
        calls["ed"].append(np.array(K))
        return real_ed(system, K, **kw)

    def counted_eval(system, K):
        calls["evaluate"].append(np.array(K))
        return real_eval(system, K)

    monkeypatch.setattr(measurement, "measure_ed", counted_ed)
    monkeypatch.setattr(analysis, "measure_ed", counted_ed)
    monkeypatch.setattr(lqr, "evaluate", counted_eval)
    monkeypatch.setattr(analysis, "evaluate", counted_eval)
    s = paper_system("cycle", n=7)
    ctx = VerifyContext(s, settings=VerifySettings(ed_constants="fitted", iterates=3), certify=False)
    for name in ("optimal", "initial", "algorithm", "decay", "bounds"):
        run_section(name, ctx)
    Ks = [s.K0, ctx.optimal.K, ctx.controllers["K_alg"]]
    for K in Ks:
        assert sum(np.array_equal(K, k) for k in calls["ed"]) == 1
    # K0 and K* come with the context's own evaluations; K_alg is evaluated once for all its checks
    assert sum(np.array_equal(ctx.controllers["K_alg"], k) for k in calls["evaluate"]) <= 1
    assert context.VerifyContext.evaluation(ctx, "K_alg", ctx.controllers["K_alg"]) is \
        ctx.evaluation("K_alg", ctx.controllers["K_alg"])
