"""The theorem's constants: independent evaluation of every term, and every derived inequality
checked on hypothesis-generated systems (with the paper's printed inequalities that fail shown by
explicit counterexamples).

Each test computes its reference directly from the definitions (scipy Lyapunov solves, numpy
eigenvalues and norms), never from stored numbers.
"""
from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from netlqr_theory import lqr
from netlqr_theory import strategies as nst
from netlqr_theory.bounds import (EDConstants, ed_constants, expected_gaussian_norm, hessian_vector_product,
                                  one_step_descent, policy_score_bounds, primitives, restricted_hessian_norm,
                                  theorem_constants)
from netlqr_theory.bounds.ed import expected_chi
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import line
from netlqr_theory.system import NetworkedSystem

SMALL = dict(max_agents=4, max_block_dim=2)


# --------------------------------------------------------------- independent reference
class Ref:
    """Straightforward evaluation of every scalar from the definitions (no library code but the system)."""

    def __init__(self, s: NetworkedSystem, K: np.ndarray, r: float) -> None:
        A, B, Q, R, Psi = s.A, s.B, s.Q, s.R, s.Psi
        F = A - B @ K
        self.F = F
        self.P = sla.solve_discrete_lyapunov(F.T, Q + K.T @ R @ K)
        self.Xi = sla.solve_discrete_lyapunov(F, Psi)
        self.C = float(np.trace(self.P @ Psi) + s.sigma0 ** 2 * np.trace(R))
        self.RK = R + B.T @ self.P @ B
        self.E = self.RK @ K - B.T @ self.P @ A
        self.G = 2 * self.E @ self.Xi
        X = sla.solve_discrete_are(A, B, Q, R)
        Ks = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A)
        Fs = A - B @ Ks
        self.Cs = float(np.trace(X @ Psi) + s.sigma0 ** 2 * np.trace(R))
        self.Xis = sla.solve_discrete_lyapunov(Fs, Psi)
        ev = np.linalg.eigvalsh
        self.q1, self.qn = ev(Q)[0], ev(Q)[-1]
        self.r1, self.rn = ev(R)[0], ev(R)[-1]
        self.mu = ev(Psi)[0]
        n2 = lambda M: np.linalg.norm(M, 2)
        self.nA, self.nB, self.nAK = n2(A), n2(B), n2(F)
        Gp = s.project(self.G, r)
        self.g2, self.gF = n2(Gp), np.linalg.norm(Gp)
        self.nRK, self.nBPA = n2(self.RK), n2(B.T @ self.P @ A)
        self.nRc = n2(R + self.C / self.mu * B.T @ B)
        self.d = max(s.d_x, s.d_u)


def _system_K0(pair):
    s, K = pair
    return s.with_(K0=K)


# ------------------------------------------------------------------ the six terms
@settings(max_examples=20)
@given(nst.systems_with_controllers(r=1, sigma0=(0.05, 0.5), **SMALL), st.floats(0.2, 0.9),
       st.floats(0.01, 5.0), st.integers(0, 3))
def test_terms_agree_with_independent_evaluation(pair, rho, Ced, kappa):
    s = _system_K0(pair)
    K = s.K0
    r = 1
    ref = Ref(s, K, r)
    L = policy_score_bounds(s, K, r=r)
    ed = EDConstants(Ced, rho, tuple(L), s.sigma0, "given", "given", "derived")
    tc = theorem_constants(s, K, r=r, kappa=kappa, ed=ed, certify=False, oracle=False)
    C, Cs, mu, q1, qn, r1, rn, d = ref.C, ref.Cs, ref.mu, ref.q1, ref.qn, ref.r1, ref.rn, ref.d
    # K at the optimum within rounding (C(K) - C(K*) at rounding level, possibly negative): the
    # formulas' sqrt(C - C*) is then not a comparison of two evaluations but of two roundings.
    assume(C - Cs > 1e-9 * abs(C))
    delta = math.sqrt(d) * Ced * float(np.sum(L)) * rho ** (kappa + 1)
    eK = math.sqrt(ref.nRK * (C - Cs) / mu)
    E = math.sqrt((C - Cs) * ref.nRc / mu)
    ups_p = ref.nA + math.sqrt(d) * ref.nB / r1 * (eK + ref.nBPA) + ref.nB * C / q1 * eK
    ups_d = ref.nA + ref.nB / r1 * (eK + ref.nBPA) + 2 * ref.nB * C / q1 * eK
    zeta = math.sqrt(2) * E / q1
    Lp = (2 * rn + 2 * ref.nB ** 2 * C / mu + 4 * math.sqrt(2) * zeta * ref.nB * C / mu) * C / qn
    Ln = Lp * qn / q1
    expect = {
        "xi_perturbation": (q1 * mu / C) ** 2 / (16 * ref.nB * ref.g2 * (1 + ref.nAK)),
        "convergence": q1 / (32 * C * ref.nRK),
        "one": 1.0,
    }
    for reading, ups, Lb, printed in (("as_printed", ups_p, Lp, True), ("derived", ups_d, Ln, False)):
        a = 4 * (C / q1) ** 2 * ref.nB * (ups + 1) / mu
        c1, c2, c3 = 2 * C / q1 * E, C / q1 * ref.nRc + 2 * a * E, a * ref.nRc
        if printed:
            c1, c2, c3 = (math.sqrt(d) * c for c in (c1, c2, c3))
            w0, w1 = ref.gF - c1 * delta, -c2 * delta ** 2 + Lb / 2 * ref.gF
        else:
            w0, w1 = ref.gF ** 2 - c1 * delta, -c2 * delta ** 2 - Lb / 2 * ref.gF ** 2
        w2 = -c3 * delta ** 3
        # the printed formula, evaluated in 50-digit arithmetic (no cancellation in the reference)
        with mpmath.workdps(50):
            mw0, mw1, mw2 = mpmath.mpf(w0), mpmath.mpf(w1), mpmath.mpf(w2)
            mdisc = mw1 * mw1 - 4 * mw1 * mw2 if printed else mw1 * mw1 - 4 * mw2 * mw0
            root = float((-mw1 - mpmath.sqrt(mdisc)) / (2 * mw2)) if mdisc >= 0 else math.nan
        want = dict(expect, K2_stabilizing=q1 * mu / (4 * C * ref.nB * (ups + 1) * delta), K1_stabilizing=1 / Lb,
                    descent=root)
        got = tc.step_size[reading].terms
        for name, v in want.items():
            g = got[name].value
            if math.isnan(v):
                assert math.isnan(g), (reading, name)
            else:
                assert g == pytest.approx(v, rel=1e-7, abs=1e-300), (reading, name)
        vals = [t.value for t in got.values()]
        if not any(math.isnan(v) for v in vals):
            assert tc.step_size[reading].value.value == min(vals)
    assert tc.L_bar["natural"].value == pytest.approx(Ln, rel=1e-9)
    assert tc.zeta.value == pytest.approx(zeta, rel=1e-9)
    # kappa lower limit as printed
    kl = math.log(2 * math.sqrt(d) * C * E * Ced * float(np.sum(L)) / (ref.gF ** 2 * q1)) / (-math.log(rho)) - 1
    assert tc.kappa_lower_limit["as_printed"].value == pytest.approx(kl, rel=1e-9, abs=1e-9)
    # T condition
    eta, eps = tc.eta, tc.epsilon
    C0 = C
    Tm = np.linalg.norm(ref.Xis, 2) / (eta * mu ** 2 * r1) * math.log((C0 - Cs) / eps)
    assert tc.T_min.value == pytest.approx(Tm, rel=1e-7)


def test_paper_system_sigma0_zero_is_vacuous():
    s = paper_system("grid", n=3)
    tc = theorem_constants(s, r=1, kappa=1, certify=False, oracle=False)
    for reading in ("as_printed", "derived"):
        st_ = tc.step_size[reading]
        assert st_.terms["K2_stabilizing"].value == 0.0
        assert st_.status == "vacuous" and st_.admits(1e-12) is False
    assert math.isinf(tc.kappa_lower_limit["as_printed"].value)
    assert math.isinf(tc.performance["derived"]["bound"].value)
    assert math.isinf(sum(tc.ed.L))


# ----------------------------------------------------------- derived inequalities
@settings(max_examples=30)
@given(nst.systems_with_controllers(r=1, sigma0=(0.0, 0.4), **SMALL))
def test_fazel_bounds_used_by_the_constants(pair):
    """On hypothesis systems, every elementary bound the constants rest on:

    * ``||P_K|| <= C/mu`` and ``||Xi_K|| <= tr Xi_K <= C/sigma_1(Q)`` (Fazel et al. 2018, Lemma 13);
    * ``||E_K||_F^2 <= ||R_K|| (C - C*)/mu``, hence ``||E_K||_F <= E(C(K))`` (appen:equ:EK' bound);
    * ``||K|| <= (sqrt(||R_K||(C-C*)/mu) + ||B^T P A||)/sigma_1(R)`` (Fazel Lemma 25);
    * ``||grad C||_F <= 2 (C/sigma_1(Q)) sqrt(||R_K||(C-C*)/mu)`` (derived; the printed form lacks the 2);
    * ``C - C* <= ||Xi_K*|| / (mu^2 sigma_1(R)) ||grad C||_F^2`` (gradient domination, Fazel Lemma 3).
    """
    s, K = pair
    ref = Ref(s, K, 1)
    tol = 1 + 1e-8
    assert np.linalg.norm(ref.P, 2) <= ref.C / ref.mu * tol
    assert np.linalg.norm(ref.Xi, 2) <= np.trace(ref.Xi) * tol
    assert np.trace(ref.Xi) <= ref.C / ref.q1 * tol
    e2 = float(np.sum(ref.E ** 2))
    gap = max(ref.C - ref.Cs, 0.0)
    assert e2 <= ref.nRK * gap / ref.mu * tol + 1e-12
    E = math.sqrt(gap * ref.nRc / ref.mu)
    assert math.sqrt(e2) <= E * tol + 1e-12
    tc = theorem_constants(s, K, r=1, kappa=1, ed=ed_constants(s, K, r=1, C=1.0, rho=0.5, L=np.ones(s.n)),
                           certify=False, oracle=False)
    assert tc.E.value == pytest.approx(E, rel=1e-7, abs=1e-10)
    eK = math.sqrt(ref.nRK * gap / ref.mu)
    assert np.linalg.norm(K, 2) <= (eK + ref.nBPA) / ref.r1 * tol + 1e-12
    assert np.linalg.norm(ref.G) <= 2 * ref.C / ref.q1 * eK * tol + 1e-12
    bound = np.linalg.norm(ref.Xis, 2) / (ref.mu ** 2 * ref.r1) * float(np.sum(ref.G ** 2))
    assert ref.C - ref.Cs <= bound * tol + 1e-10


def _scalar(a, b, q, r, psi=1.0, k=0.0):
    return NetworkedSystem(line(1), [[a]], [[b]], [[q]], [[r]], Psi=[[psi]], K0=[[k]])


def test_printed_gradient_bound_and_upsilon_fail_on_a_scalar_system():
    """Counterexample: the printed ||grad C(K)|| <= (C/sigma_1(Q)) sqrt(||R_K||(C-C*)/mu) (used for
    Upsilon in appen:equ:bound A-BK') misses the factor 2 of grad C = 2 E Xi; with eta = 1 (allowed by
    the term ``one``) the printed Upsilon is below ||A - B K'||.  The derived versions hold."""
    s = _scalar(0.9, 3.0, 10.0, 10.0)
    ref = Ref(s, s.K0, 0)
    eK = math.sqrt(ref.nRK * (ref.C - ref.Cs) / ref.mu)
    g = abs(ref.G[0, 0])
    assert g > 1.9 * (ref.C / ref.q1) * eK                  # printed bound violated (by ~2x)
    assert g <= 2 * (ref.C / ref.q1) * eK * (1 + 1e-9)      # derived bound holds
    tc = theorem_constants(s, r=0, kappa=0, ed=ed_constants(s, r=0, C=1.0, rho=0.5, L=[1.0]), certify=False,
                           oracle=False)
    for eta in (0.99, 1.0):
        Kp = s.K0 - eta * ref.G
        nAKp = abs(s.A[0, 0] - s.B[0, 0] * Kp[0, 0])
        assert nAKp > tc.upsilon["as_printed"].value
        assert nAKp <= tc.upsilon["derived"].value


@settings(max_examples=20)
@given(nst.systems_with_controllers(r=1, sigma0=(0.0, 0.4), **SMALL), st.floats(0.0, 1.0))
def test_upsilon_derived_bounds_closed_loop_norm(pair, eta):
    """Upsilon (derived) >= ||A - B K'|| for K' = K - eta P grad C(K), every eta in [0, 1]."""
    s, K = pair
    ref = Ref(s, K, 1)
    tc = theorem_constants(s.with_(K0=K), K, r=1, kappa=1, ed=ed_constants(s, K, r=1, C=1.0, rho=0.5,
                                                                           L=np.ones(s.n)),
                           certify=False, oracle=False)
    Kp = K - eta * s.project(ref.G, 1)
    assert np.linalg.norm(s.A - s.B @ Kp, 2) <= tc.upsilon["derived"].value * (1 + 1e-9)


@settings(max_examples=30)
@given(nst.systems_with_controllers(r=1, sigma0=(0.0, 0.4), **SMALL), st.floats(0.05, 1.0), st.integers(0, 2**31))
def test_fazel_lemma16_perturbation(pair, frac, seed):
    """||K'-K|| <= sigma_1(Q) mu / (4 C ||B|| (||A-BK||+1)) => K' stabilizing and
    ||Xi_K' - Xi_K|| <= 4 (C/sigma_1(Q))^2 ||B|| (||A-BK||+1)/mu ||K'-K||."""
    s, K = pair
    ref = Ref(s, K, 1)
    h = ref.q1 * ref.mu / (4 * ref.C * ref.nB * (ref.nAK + 1))
    D = np.random.default_rng(seed).standard_normal(K.shape)
    D *= frac * h / np.linalg.norm(D, 2)
    Kp = K + D
    assert lqr.spectral_radius(s.A - s.B @ Kp) < 1
    Xp = sla.solve_discrete_lyapunov(s.A - s.B @ Kp, s.Psi)
    bound = 4 * (ref.C / ref.q1) ** 2 * ref.nB * (ref.nAK + 1) / ref.mu * np.linalg.norm(D, 2)
    assert np.linalg.norm(Xp - ref.Xi, 2) <= bound * (1 + 1e-8)


@settings(max_examples=20)
@given(nst.systems_with_controllers(r=1, sigma0=(0.0, 0.4), **SMALL), st.floats(0.05, 1.0), st.integers(0, 2**31))
def test_cost_difference_and_derived_f_polynomial(pair, frac, seed):
    """The cost difference lemma (exact identity) and the derived bound
    C(K'') - C(K') <= c_1 x + c_2 x^2 + c_3 x^3 (x = ||K''-K'||_F, f_1^j = c_j s^j) of
    appen:equ: C(K'')-C(K'), for K'' within the Lemma 16 radius of K'."""
    from netlqr_theory.bounds.constants import _spaces, c_coefficients

    s, Kp = pair                      # K' := the drawn controller
    s = s.with_(K0=Kp)
    ref = Ref(s, Kp, 1)
    h = ref.q1 * ref.mu / (4 * ref.C * ref.nB * (ref.nAK + 1))
    D = np.random.default_rng(seed).standard_normal(Kp.shape)
    D *= frac * h / np.linalg.norm(D, 2)
    Kpp = Kp + D
    ref2 = Ref(s, Kpp, 1)
    ident = float(np.trace(ref2.Xi @ (2 * D.T @ ref.E + D.T @ ref.RK @ D)))
    assert ref2.C - ref.C == pytest.approx(ident, rel=1e-7, abs=1e-9 * ref.C)
    p = primitives(s, Kp, r=1, certify=False)
    ed = ed_constants(s, Kp, r=1, C=1.0, rho=0.5, L=np.ones(s.n))
    fs, _ = _spaces(p, ed, 1, 1e-3, 1.0)
    # Upsilon replaced by the actual ||A - B K'|| (the lemma at K' itself)
    c1, c2, c3 = (float(c) for c in c_coefficients(fs, np.float64(ref.nAK), False))
    x = float(np.linalg.norm(D))
    assert ref2.C - ref.C <= (c1 * x + c2 * x ** 2 + c3 * x ** 3) * (1 + 1e-9) + 1e-12 * ref.C


# ---------------------------------------------------------------- smoothness
def _dense_hessian(s, K):
    ev = lqr.evaluate(s, K)
    m = K.size
    H = np.empty((m, m))
    for j in range(m):
        D = np.zeros(m)
        D[j] = 1
        H[:, j] = hessian_vector_product(s, K, D.reshape(K.shape), evaluation=ev).ravel()
    return H


@settings(max_examples=20)
@given(nst.systems_with_controllers(r=1, sigma0=(0.0, 0.4), max_agents=3, max_block_dim=2),
       st.integers(0, 2**31))
def test_hessian_vector_product_is_symmetric_and_matches_finite_differences(pair, seed):
    s, K = pair
    rng = np.random.default_rng(seed)
    D1, D2 = rng.standard_normal(K.shape), rng.standard_normal(K.shape)
    H1 = hessian_vector_product(s, K, D1)
    H2 = hessian_vector_product(s, K, D2)
    assert np.sum(D2 * H1) == pytest.approx(np.sum(D1 * H2), rel=1e-7, abs=1e-9 * np.abs(H1).max())
    # second directional derivative of the cost: central differences of the gradient along D1 with
    # Richardson extrapolation (second differences of the cost lose too many digits when C(K) is large)
    h = 1e-4 / max(1.0, np.linalg.norm(D1))
    g = lambda t: float(np.sum(D1 * lqr.gradient(s, K + t * D1)))
    d1, d2 = (g(h) - g(-h)) / (2 * h), (g(h / 2) - g(-h / 2)) / h
    fd = (4 * d2 - d1) / 3
    assert fd == pytest.approx(np.sum(D1 * H1), rel=1e-5, abs=1e-6 * max(1.0, abs(fd)))


@settings(max_examples=20)
@given(nst.systems_with_controllers(r=1, sigma0=(0.0, 0.4), max_agents=3, max_block_dim=2))
def test_smoothness_bound_dominates_true_hessian(pair):
    """||nabla^2 C(K)|| <= L(C(K)) (derived here, reading 'natural'); L-bar is L(C(K0)).
    The restricted norm is below the full one."""
    s, K = pair
    s = s.with_(K0=K)
    H = _dense_hessian(s, K)
    full = float(np.abs(np.linalg.eigvalsh(0.5 * (H + H.T))).max())
    tc = theorem_constants(s, K, r=1, kappa=1, ed=ed_constants(s, K, r=1, C=1.0, rho=0.5, L=np.ones(s.n)),
                           certify=False, oracle=False)
    assert full <= tc.L_bar["natural"].value * (1 + 1e-9)
    restricted = restricted_hessian_norm(s, K, r=1).value
    assert restricted <= full * (1 + 1e-8)


def test_as_printed_L_bar_is_violated_by_a_two_state_system():
    """Counterexample: with 1/sigma_n(Q) read as 1/lambda_max(Q) (the paper's increasing order),
    L-bar is below the true Hessian norm at K0; the natural reading 1/sigma_1(Q) holds."""
    A = np.array([[-0.9, -0.37], [0.16, -0.01]])
    s = NetworkedSystem(line(1), A, 0.3 * np.eye(2), np.diag([0.003, 0.08]), np.diag([1.4, 6.0]),
                        Psi=5 * np.eye(2), state_dims=(2,), input_dims=(2,))
    H = _dense_hessian(s, s.K0)
    true = float(np.abs(np.linalg.eigvalsh(0.5 * (H + H.T))).max())
    tc = theorem_constants(s, r=0, kappa=0, ed=ed_constants(s, r=0, C=1.0, rho=0.5, L=[1.0]), certify=False,
                           oracle=False)
    assert true > 2 * tc.L_bar["as_printed"].value
    assert true <= tc.L_bar["natural"].value
    assert restricted_hessian_norm(s, r=0).value == pytest.approx(true, rel=1e-9)


@settings(max_examples=25)
@given(nst.systems_with_controllers(r=1, sigma0=(0.0, 0.4), **SMALL), st.floats(0.01, 1.0))
def test_one_step_descent_lemma_against_actual_steps(pair, frac):
    """corollary:diff between C(K') and C(K): for eta <= 1/L-bar (natural reading) the actual step
    satisfies C(K') - C(K) <= -(eta - L-bar eta^2/2) ||P grad C(K)||_F^2, and K' stabilizes."""
    s, K = pair
    s = s.with_(K0=K)
    tc = theorem_constants(s, K, r=1, kappa=1, ed=ed_constants(s, K, r=1, C=1.0, rho=0.5, L=np.ones(s.n)),
                           certify=False, oracle=False)
    L = tc.L_bar["natural"].value
    eta = frac / L
    o = one_step_descent(s, K, r=1, eta=eta, L=L)
    assert math.isfinite(o.actual)
    assert o.holds, (o.actual, o.bound)
    # and independently of the library's comparison
    g = s.project(lqr.gradient(s, K), 1)
    assert lqr.cost(s, K - eta * g) - lqr.cost(s, K) <= -(eta - L * eta ** 2 / 2) * np.sum(g * g) + 1e-9 * lqr.cost(s, K)


# ------------------------------------------------------------- descent term and kappa
def test_descent_root_and_kappa_limit_are_consistent():
    """Derived reading: the corollary root solves varpi_2 eta^2 + varpi_1 eta + varpi_0 = 0 and is positive
    exactly when varpi_0 > 0, i.e. when kappa exceeds the lower limit; the condition's printed root
    (-varpi_1 - sqrt(varpi_1^2 - 4 varpi_1 varpi_2))/(2 varpi_2) is never a positive real number there."""
    s = paper_system("line", n=6, sigma0=0.3)
    L = policy_score_bounds(s, r=2)
    ed = EDConstants(100.0, 0.5, tuple(L), 0.3, "given", "given", "derived")
    tc0 = theorem_constants(s, r=2, kappa=0, ed=ed, certify=False, oracle=False)
    lim = tc0.kappa_lower_limit["as_printed"].value
    assert math.isfinite(lim)
    seen = set()
    for kappa in range(0, 16):
        tc = theorem_constants(s, r=2, kappa=kappa, ed=ed, certify=False, oracle=False)
        w = {k: v.value for k, v in tc.varpi["derived"].items()}
        eta = tc.descent_variants["derived_varpi__corollary_root"].value
        assert (w["varpi_0"] > 0) == (kappa > lim)
        seen.add(kappa > lim)
        if w["varpi_0"] > 0:
            assert eta > 0
            val = w["varpi_2"] * eta ** 2 + w["varpi_1"] * eta + w["varpi_0"]
            assert abs(val) <= 1e-6 * abs(w["varpi_0"])
        printed = tc.descent_variants["derived_varpi__condition_root"].value
        assert math.isnan(printed) or printed <= 0
    assert seen == {True, False}


# ------------------------------------------------------------------ ED inputs
def test_expected_gaussian_norm_closed_forms():
    for k in (1, 2, 3, 7):
        assert expected_gaussian_norm(4.0 * np.eye(k)) == pytest.approx(2 * expected_chi(k), rel=1e-9)
    assert expected_chi(2) == pytest.approx(math.sqrt(math.pi / 2), rel=1e-12)


def test_policy_score_bound_by_monte_carlo():
    """L_i = E||grad_{K_i} log pi|| for the Gaussian policy, against sampling (u, x) directly."""
    s = paper_system("line", n=4, sigma0=0.4)
    r = 1
    K = 0.1 * s.project(np.ones((4, 4)), r)
    ev = lqr.evaluate(s, K)
    L = policy_score_bounds(s, K, r=r)
    rng = np.random.default_rng(7)
    N = 100_000
    x = rng.multivariate_normal(np.zeros(4), ev.Xi, size=N)
    u = -(x @ K.T) + s.sigma0 * rng.standard_normal((N, 4))
    for i in range(4):
        cols = s.graph.neighbourhood(i, r)
        # grad_{K_i} log N(u_i; -K_i x_N, sigma0^2) = -(u_i + K_i x_N) x_N^T / sigma0^2
        res = u[:, i] + x[:, cols] @ K[i, cols]
        samples = np.abs(res) * np.linalg.norm(x[:, cols], axis=1) / s.sigma0 ** 2
        se = samples.std() / math.sqrt(N)
        assert abs(samples.mean() - L[i]) <= 4 * se


def test_ed_constants_inputs_and_fit():
    s = paper_system("line", n=5, sigma0=0.2)
    ed = ed_constants(s, r=1)
    assert ed.source_rho.startswith("tab:theoretical_bound") and ed.rho == pytest.approx(math.exp(-0.5))
    assert ed.C is not None and ed.finite
    # the fitted C makes lem:gradient_approximation (b) hold at every fitted kappa, with equality somewhere
    from netlqr_theory.localized import localized_gradient_errors

    ratios = []
    for kappa in range(0, 4):
        err = localized_gradient_errors(s, s.K0, kappa, 1)
        bound = ed.C * np.array(ed.L) * ed.rho ** (kappa + 1)
        assert np.all(err <= bound * (1 + 1e-12))
        ratios.append(float(np.max(err / bound)))
    assert max(ratios) == pytest.approx(1.0, rel=1e-9)


def test_hessian_vector_product_on_a_large_sparse_closed_loop():
    """The CSR path (sparse A - BK, n >= 200) against central differences of the gradient."""
    from netlqr_theory import lqr
    from netlqr_theory.bounds.empirical import hessian_vector_product
    from netlqr_theory.examples import paper_system

    s = paper_system("line", n=220)
    rng = np.random.default_rng(5)
    D = s.project(rng.normal(size=(s.n, s.n)), 1)
    H = hessian_vector_product(s, s.K0, D)
    h = 1e-5
    fd = (lqr.gradient(s, s.K0 + h * D) - lqr.gradient(s, s.K0 - h * D)) / (2 * h)
    assert np.allclose(H, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_the_sheet_and_the_bounds_read_one_formula_of_the_first_two_step_size_terms():
    """bounds.constants.ed_free_terms is the one home of xi_perturbation and convergence: the sheet's
    one-step checks (proofs_check.checks.lqr_facts) and theorem_constants give the same numbers, and
    both agree with the closed forms written out here from an independent evaluation."""
    from netlqr_theory.bounds.constants import ed_free_terms
    from proofs_check.checks import lqr_facts
    from proofs_check.instances import Case

    s = paper_system("grid", n=3, sigma0=0.2)
    K = 0.1 * s.project(lqr.optimal_controller(s).K, 1)
    case = Case(s, K, r=1, kappa=1, eta=None, name="grid 3x3")
    tc = theorem_constants(s, K, r=1, kappa=1, certify=False, oracle=False)
    sheet = lqr_facts.ed_free_terms(case)
    for name in ("xi_perturbation", "convergence"):
        assert sheet[name] == pytest.approx(tc.step_size["derived"].terms[name].value, rel=1e-10)
    F = s.A - s.B @ K
    P = sla.solve_discrete_lyapunov(F.T, s.Q + K.T @ s.R @ K)
    Xi = sla.solve_discrete_lyapunov(F, s.Psi)
    C = float(np.trace(P @ s.Psi)) + s.sigma0 ** 2 * float(np.trace(s.R))
    G = 2 * ((s.R + s.B.T @ P @ s.B) @ K - s.B.T @ P @ s.A) @ Xi
    q, mu = np.linalg.eigvalsh(s.Q)[0], np.linalg.eigvalsh(s.Psi)[0]
    nB, nRK = np.linalg.norm(s.B, 2), np.linalg.norm(s.R + s.B.T @ P @ s.B, 2)
    xi = (q * mu / C) ** 2 / (16 * nB * np.linalg.norm(s.project(G, 1), 2) * (1 + np.linalg.norm(F, 2)))
    assert sheet["xi_perturbation"] == pytest.approx(xi, rel=1e-9)
    assert sheet["convergence"] == pytest.approx(q / (32 * C * nRK), rel=1e-9)
    plain = ed_free_terms(q_min=q, mu=mu, C=C, norm_B=nB, grad_proj_2=0.0, norm_AK=1.0, norm_RK=nRK)
    assert plain["xi_perturbation"] == float("inf")          # a stationary point: no first-term limit
