"""Tests of the certification layer against exact and high-precision references.

References: exact rationals (``fractions.Fraction``) for rounding bounds, mpmath at
50 digits for eigenvalues and singular values, python-flint ``arb`` at 200 bits
for Lyapunov solutions, costs, gradients and the optimal cost (Kronecker
systems, Newton-Kleinman iteration).
"""
from __future__ import annotations

import json
import math
from contextlib import contextmanager
from fractions import Fraction as Fr

import flint
import mpmath
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from netlqr_theory import strategies as nst
from netlqr_theory.certify import (Enclosure, certify_stability, is_positive_definite, is_psd, max_eigenvalue,
                                   min_eigenvalue, spectral_norm, three_valued_and)
from netlqr_theory.certify.bracket import optimal_cost_bracket
from netlqr_theory.certify.evaluation import certified_evaluation
from netlqr_theory.certify.fast import Ball, MidRad, certify_pd
from netlqr_theory.certify.lyapunov import lyapunov_enclosure
from netlqr_theory.certify.primitives import exact_definiteness, spectral_radius_enclosure
from netlqr_theory.errors import InputError
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import NetworkGraph
from netlqr_theory.lqr import evaluate, optimal_controller
from netlqr_theory.system import NetworkedSystem


# ------------------------------------------------------------------ references
@contextmanager
def arb_precision(bits: int):
    old = flint.ctx.prec
    flint.ctx.prec = bits
    try:
        yield
    finally:
        flint.ctx.prec = old


def amat(X: np.ndarray) -> flint.arb_mat:
    """Exact conversion of a binary64 matrix."""
    X = np.atleast_2d(np.asarray(X, float))
    return flint.arb_mat([[flint.arb(float(v)) for v in row] for row in X])


def arb_lyapunov(F: flint.arb_mat, C: flint.arb_mat, *, transpose_left: bool) -> flint.arb_mat:
    """Solve ``X = C + F^T X F`` (or ``X = C + F X F^T``) by the Kronecker system, in ball arithmetic."""
    n = F.nrows()
    G = F.transpose() if transpose_left else F
    # vec(G X G^T) = (G kron G) vec(X), column-major vec
    N = n * n
    Mat = flint.arb_mat(N, N)
    for a in range(n):
        for b in range(n):
            for c in range(n):
                for d in range(n):
                    # row index (i, j) -> j * n + i ; entry G[i, c] G[j, d] for X[c, d]
                    Mat[b * n + a, d * n + c] = (1 if (a == c and b == d) else 0) - G[a, c] * G[b, d]
    rhs = flint.arb_mat(N, 1)
    for i in range(n):
        for j in range(n):
            rhs[j * n + i, 0] = C[i, j]
    v = Mat.solve(rhs)
    X = flint.arb_mat(n, n)
    for i in range(n):
        for j in range(n):
            X[i, j] = v[j * n + i, 0]
    return X


def arb_trace_product(X: flint.arb_mat, Y: flint.arb_mat) -> flint.arb:
    n = X.nrows()
    return sum((X[i, j] * Y[j, i] for i in range(n) for j in range(n)), flint.arb(0))


def arb_lqr(system: NetworkedSystem, K: np.ndarray):
    """(C(K), grad C(K)) of the exact data, at the current arb precision."""
    A, B, Q, R, Psi, Km = (amat(X) for X in (system.A, system.B, system.Q, system.R, system.Psi, K))
    F = A - B * Km
    M = Q + Km.transpose() * R * Km
    P = arb_lyapunov(F, M, transpose_left=True)
    Xi = arb_lyapunov(F, Psi, transpose_left=False)
    s0 = flint.arb(float(system.sigma0))
    noise = s0 * s0 * sum((R[i, i] for i in range(R.nrows())), flint.arb(0))
    cost = arb_trace_product(P, Psi) + noise
    E = (R + B.transpose() * P * B) * Km - B.transpose() * P * A
    G = 2 * E * Xi
    return cost, G, P


def arb_optimal_cost(system: NetworkedSystem) -> flint.arb:
    """C(K*) by Newton-Kleinman (policy iteration) in 200-bit balls, started at the floating K*."""
    A, B, Q, R, Psi = (amat(X) for X in (system.A, system.B, system.Q, system.R, system.Psi))
    K = amat(optimal_controller(system).K)
    for _ in range(4):
        F = A - B * K
        P = arb_lyapunov(F, Q + K.transpose() * R * K, transpose_left=True)
        K = (R + B.transpose() * P * B).solve(B.transpose() * P * A)
        # drop the radius growth: K is only an iterate, the last Lyapunov solve is what is bounded
        K = flint.arb_mat([[flint.arb(K[i, j].mid()) for j in range(K.ncols())] for i in range(K.nrows())])
    F = A - B * K
    P = arb_lyapunov(F, Q + K.transpose() * R * K, transpose_left=True)
    s0 = flint.arb(float(system.sigma0))
    noise = s0 * s0 * sum((R[i, i] for i in range(R.nrows())), flint.arb(0))
    return arb_trace_product(P, Psi) + noise


def encloses(e: Enclosure, ref: flint.arb) -> bool:
    """Whether every number of the ball ``ref`` lies in ``[e.lo, e.hi]``."""
    return e.certified and bool(ref - flint.arb(e.lo) >= 0) and bool(flint.arb(e.hi) - ref >= 0)


def complete_graph(n: int) -> NetworkGraph:
    return NetworkGraph(n, tuple((i, j) for i in range(n) for j in range(i + 1, n)))


# ------------------------------------------------------------------ Enclosure
@pytest.mark.parametrize("lo, hi, x, lt, le, gt, ge", [
    (1.0, 2.0, 3.0, True, True, False, False),
    (1.0, 2.0, 0.5, False, False, True, True),
    (1.0, 2.0, 1.5, None, None, None, None),
    (1.0, 2.0, 2.0, None, True, False, None),
    (1.0, 2.0, 1.0, False, None, None, True),
    (1.0, 1.0, 1.0, False, True, False, True),
])
def test_three_valued_comparisons(lo, hi, x, lt, le, gt, ge):
    e = Enclosure.from_bounds(lo, hi, method="t")
    assert (e.lt(x), e.le(x), e.gt(x), e.ge(x)) == (lt, le, gt, ge)
    other = Enclosure.from_bounds(x, x)
    assert (e.lt(other), e.le(other), e.gt(other), e.ge(other)) == (lt, le, gt, ge)


def test_undecided_enclosure_never_decides():
    e = Enclosure.undecided(1.0, "ill-conditioned")
    for x in (-1e300, 0.0, 1.0, 1e300):
        assert (e.lt(x), e.le(x), e.gt(x), e.ge(x)) == (None, None, None, None)
    assert e.as_list() is None and e.width == math.inf and e.reason == "ill-conditioned"
    assert (e + 1.0).certified is False
    assert three_valued_and(True, e.lt(2.0)) is None


def test_invalid_bounds_become_undecided():
    assert Enclosure.from_bounds(2.0, 1.0).certified is False
    assert Enclosure.from_bounds(float("nan"), 1.0).certified is False


@given(st.floats(-1e6, 1e6), st.floats(0, 1e3), st.floats(-1e6, 1e6), st.floats(-1e3, 1e3))
def test_enclosure_arithmetic_is_outward_rounded(a, ra, b, s):
    x = Enclosure.from_midrad(a, ra)
    y = Enclosure.exact(b)
    lo_x, hi_x = Fr(a) - Fr(ra), Fr(a) + Fr(ra)
    z = x + y
    assert Fr(z.lo) <= lo_x + Fr(b) and hi_x + Fr(b) <= Fr(z.hi)
    w = x.scale(s)
    ends = sorted([lo_x * Fr(s), hi_x * Fr(s)])
    assert Fr(w.lo) <= ends[0] and ends[1] <= Fr(w.hi)


# ------------------------------------------------------------------ rounding bounds
small_matrices = hnp.arrays(np.float64, st.tuples(st.integers(1, 5), st.integers(1, 5)),
                            elements=st.one_of(st.floats(-4, 4, allow_subnormal=True),
                                               st.floats(-1e-300, 1e-300, allow_subnormal=True)))


@given(small_matrices, st.data())
def test_midrad_and_ball_products_contain_the_exact_product(Am, data):
    k = Am.shape[1]
    Bm = data.draw(hnp.arrays(np.float64, (k, data.draw(st.integers(1, 5))),
                              elements=st.floats(-4, 4, allow_subnormal=True)))
    exact = [[sum((Fr(Am[i, t]) * Fr(Bm[t, j]) for t in range(k)), Fr(0)) for j in range(Bm.shape[1])]
             for i in range(Am.shape[0])]
    P = MidRad.exact(Am) @ MidRad.exact(Bm)
    D = np.array([[float(abs(exact[i][j] - Fr(P.c[i, j]))) for j in range(Bm.shape[1])]
                  for i in range(Am.shape[0])])
    r = P.radius_array()
    for i in range(Am.shape[0]):
        for j in range(Bm.shape[1]):
            assert abs(exact[i][j] - Fr(P.c[i, j])) <= Fr(float(r[i, j]))
    Pb = Ball.exact(Am) @ Ball.exact(Bm)
    # ||exact - c||_2 <= ||exact - c||_F, checked with an upward margin on the float Frobenius norm
    assert float(np.linalg.norm(D)) * (1 + 1e-12) <= Pb.rad * (1 + 1e-9) + 1e-300


# ------------------------------------------------------------------ eigenvalues
symmetric_matrices = hnp.arrays(np.float64, st.integers(1, 6).map(lambda n: (n, n)),
                                elements=st.floats(-10, 10)).map(lambda X: X + X.T)


@given(symmetric_matrices)
@settings(max_examples=30)
def test_extreme_eigenvalues_contain_mpmath_reference(S):
    mpmath.mp.dps = 50
    ev = mpmath.eigsy(mpmath.matrix(S.tolist()), eigvals_only=True)
    vals = sorted(ev[i] for i in range(S.shape[0]))
    lo, hi = min_eigenvalue(S), max_eigenvalue(S)
    assert lo.certified and hi.certified
    assert mpmath.mpf(lo.lo) <= vals[0] <= mpmath.mpf(lo.hi)
    assert mpmath.mpf(hi.lo) <= vals[-1] <= mpmath.mpf(hi.hi)


@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 5), st.integers(1, 5)), elements=st.floats(-10, 10)))
@settings(max_examples=30)
def test_spectral_norm_contains_mpmath_reference(M):
    mpmath.mp.dps = 50
    sv = mpmath.svd_r(mpmath.matrix(M.tolist()), compute_uv=False)
    ref = max(sv[i] for i in range(len(sv))) if len(sv) else mpmath.mpf(0)
    e = spectral_norm(M)
    assert e.certified and mpmath.mpf(e.lo) <= ref <= mpmath.mpf(e.hi)


def test_eigenvalue_widths_are_small_on_a_well_conditioned_matrix():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(60, 60))
    S = X @ X.T / 60 + np.eye(60)
    S = 0.5 * (S + S.T)
    assert min_eigenvalue(S).rel_width < 1e-9 and max_eigenvalue(S).rel_width < 1e-11


@pytest.mark.parametrize("S, pd, psd", [
    (np.eye(3), True, True),
    (np.array([[1.0, 1.0], [1.0, 1.0]]), False, True),                 # exactly singular PSD
    (np.array([[1.0, 1.0], [1.0, 1.0 + 2.0 ** -50]]), True, True),      # det = 2^-50 > 0 (exact path)
    (np.array([[1.0, 1.0], [1.0, 1.0 - 2.0 ** -50]]), False, False),    # det < 0 (exact path)
    (np.zeros((3, 3)), False, True),
    (-np.eye(2), False, False),
    (np.diag([1.0, -1e-300]), False, False),
])
def test_definiteness_verdicts_are_exact(S, pd, psd):
    assert is_positive_definite(S) is pd
    assert is_psd(S) is psd
    assert exact_definiteness(S) == (psd, pd)


def test_definiteness_undecided_for_a_large_nearly_singular_matrix():
    n = 60
    v = np.ones(n)
    S = np.outer(v, v)                       # rank one, PSD, too large for the exact path
    S[0, 0] += 2.0 ** -60
    assert is_positive_definite(S) in (None, False)   # never a wrong True
    assert is_psd(S) in (None, True)                   # it is PSD: never a wrong False


def test_certify_pd_refuses_an_indefinite_matrix_hidden_in_the_radius():
    S = MidRad(np.eye(2), np.full((2, 2), 1.5))        # contains [[1, 1.5], [1.5, 1]], indefinite
    assert certify_pd(S)[0] is False


# ------------------------------------------------------------------ invalid input
@pytest.mark.parametrize("call, fragment", [
    (lambda: min_eigenvalue(np.array([[1.0, 2.0], [0.0, 1.0]])), "symmetric"),
    (lambda: min_eigenvalue(np.ones((2, 3))), "square"),
    (lambda: is_psd(np.array([[np.nan, 0], [0, 1.0]])), "non-finite"),
    (lambda: certify_stability(np.ones(3)), "square"),
    (lambda: lyapunov_enclosure(np.eye(2) * 0.5, np.eye(3)), "shape"),
    (lambda: spectral_norm("abc"), "numeric"),
])
def test_invalid_input(call, fragment):
    with pytest.raises(InputError, match=fragment):
        call()


# ------------------------------------------------------------------ stability near the unit circle
def _exact_matrix(F_fr: list[list[Fr]]) -> np.ndarray:
    """A binary64 matrix equal to the given rationals, or skip if one is not representable."""
    out = np.array([[float(v) for v in row] for row in F_fr])
    for i, row in enumerate(F_fr):
        for j, v in enumerate(row):
            assert Fr(out[i, j]) == v, "test construction must be exact in binary64"
    return out


def _frmat(X) -> list[list[Fr]]:
    return [[Fr(v) for v in row] for row in np.asarray(X, float)]


def _frmul(X, Y):
    return [[sum((X[i][t] * Y[t][j] for t in range(len(Y))), Fr(0)) for j in range(len(Y[0]))]
            for i in range(len(X))]


def _near_unit_closed_loop(sign: int, n: int, variant: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, K) in binary64 with A - B K exactly T D T^{-1}, rho = 1 + sign 2^-43.

    ``D`` is upper triangular (variant 0: the critical eigenvalue is real; variant 1:
    a rotation block with eigenvalues +- i (1 + sign 2^-43)); ``T`` is unimodular
    with small integer entries, so ``T^{-1}`` is integer and every product is exact.
    """
    lam = Fr(1) + sign * Fr(1, 2 ** 43)
    D = [[Fr(0)] * n for _ in range(n)]
    if variant == 0:
        D[0][0] = lam
        start = 1
    else:
        D[0][1], D[1][0] = -lam, lam
        start = 2
    for i in range(start, n):
        D[i][i] = Fr((-1) ** i * (i + 1), 16)       # dyadic, |.| < 1/2 for n <= 7
    for i in range(n):
        for j in range(i + 1, n):
            if not (variant == 1 and i == 0 and j == 1):
                D[i][j] = Fr(1, 4)
    T = [[Fr(1 if i == j else (1 if j == i + 1 else 0)) for j in range(n)] for i in range(n)]
    Tinv = [[Fr((-1) ** (j - i) if j >= i else 0) for j in range(n)] for i in range(n)]
    F = _frmul(_frmul(T, D), Tinv)
    K = [[Fr(((i + 2 * j) % 5) - 2, 8) for j in range(n)] for i in range(n)]
    B = [[Fr(2 if i == j else 0) for j in range(n)] for i in range(n)]
    A = [[F[i][j] + sum(B[i][t] * K[t][j] for t in range(n)) for j in range(n)] for i in range(n)]
    return _exact_matrix(A), _exact_matrix(B), _exact_matrix(K)


@pytest.mark.parametrize("n", [2, 3, 5])
@pytest.mark.parametrize("variant", [0, 1])
@pytest.mark.parametrize("sign", [-1, 1])
def test_rho_within_2_to_the_minus_43_of_one_gives_right_verdict_or_undecided(n, variant, sign):
    if variant == 1 and n < 2:
        pytest.skip("rotation block needs n >= 2")
    A, B, K = _near_unit_closed_loop(sign, n, variant)
    truth = sign < 0                                      # rho = 1 - 2^-43 is stable
    # the closed loop as the library forms it: its exact value is A - B K
    cert = certify_stability(A - B @ K)                   # B = 2 I: the float product is exact
    assert cert.stable in (truth, None)
    if cert.stable is not None:
        rho = Fr(1) + sign * Fr(1, 2 ** 43)
        assert Fr(cert.rho.lo) <= rho <= Fr(cert.rho.hi)
    system = NetworkedSystem(complete_graph(n), A, B, np.eye(n), np.eye(n), Psi=np.eye(n), K0=K)
    ce = certified_evaluation(system, K)
    assert ce.stable in (truth, None)
    if ce.stable is not True:
        assert not ce.cost.certified
    else:
        assert ce.cost.certified and ce.rho.hi <= 1   # hi may round to 1.0; the verdict is the claim


def test_near_unit_verdicts_are_decided_for_small_dense_cases():
    """The certificates are sharp enough to decide +- 2^-43 (not merely 'undecided')."""
    A, B, K = _near_unit_closed_loop(-1, 3, 0)
    assert certify_stability(A - B @ K).stable is True
    A, B, K = _near_unit_closed_loop(1, 3, 0)
    assert certify_stability(A - B @ K).stable is False


def test_scipy_lyapunov_solution_of_a_destabilizing_gain_is_refused():
    n = 4
    A = np.diag([0.5, 0.3, -0.2, 0.1]) + np.diag([0.25, 0.25, 0.25], 1)
    B = np.eye(n)
    K = -np.diag([1.0, 0.0, 0.0, 0.0])                   # A - B K has eigenvalue 1.5
    F = A - B @ K
    M = np.eye(n) + K.T @ K
    X = sla.solve_discrete_lyapunov(F.T, M)               # scipy returns a "solution" without complaint
    assert np.linalg.norm(M + F.T @ X @ F - X) <= 1e-10 * np.linalg.norm(X)
    assert certify_stability(F, Y=X).stable is False      # indefinite certificate: proven unstable
    enc = lyapunov_enclosure(F, M, transpose_left=True)
    assert not enc.certified and "refused" in enc.reason
    system = NetworkedSystem(complete_graph(n), A, B, np.eye(n), np.eye(n), Psi=np.eye(n), K0=K)
    ce = certified_evaluation(system, K)
    assert ce.stable is False and not ce.cost.certified and ce.rho.lo > 1


# ------------------------------------------------------------------ Lyapunov enclosures
@given(st.integers(1, 5).flatmap(lambda n: hnp.arrays(np.float64, (n, n), elements=st.floats(-1, 1))),
       st.floats(0.1, 0.97))
@settings(max_examples=25)
def test_lyapunov_enclosure_contains_arb_reference(F0, target):
    rho = float(np.abs(np.linalg.eigvals(F0)).max())
    F = F0 * (target / rho) if rho > 0 else F0
    n = F.shape[0]
    C = np.eye(n) + 0.25 * np.ones((n, n))
    enc = lyapunov_enclosure(F, C)
    if np.linalg.norm(F, 2) <= 2.0:
        assert enc.certified            # well conditioned: must be decided
    if not enc.certified:
        return                          # e.g. ||F|| = 4e9 with rho = 0.5: undecided is a correct answer
    with arb_precision(200):
        X = arb_lyapunov(amat(F), amat(C), transpose_left=False)
        # ||X - c||_2 <= ||X - c||_F <= sqrt(n) ||X - c||_2: compare squares (arb balls)
        fro2 = sum(((X[i, j] - flint.arb(float(enc.center[i, j]))) * (X[i, j] - flint.arb(float(enc.center[i, j])))
                    for i in range(n) for j in range(n)), flint.arb(0))
        r = flint.arb(enc.radius)
        assert bool(fro2 <= r * r * n)


# ------------------------------------------------------------------ certified evaluation
@given(nst.systems_with_controllers(r=1, max_agents=3, max_block_dim=2, sigma0=None))
@settings(max_examples=20)
def test_certified_cost_and_gradient_contain_arb_reference(pair):
    system, K = pair
    ce = certified_evaluation(system, K)
    assert ce.stable is True
    with arb_precision(200):
        cost, G, _ = arb_lqr(system, K)
        assert encloses(ce.cost, cost)
        g = ce.gradient
        d = [G[i, j] - flint.arb(float(g.center[i, j])) for i in range(G.nrows()) for j in range(G.ncols())]
        diff = sum((x * x for x in d), flint.arb(0))
        # ||D||_F <= sqrt(rank) ||D||_2 <= sqrt(rank) radius
        k = min(G.nrows(), G.ncols())
        r = flint.arb(g.radius)
        assert bool(diff <= r * r * k)
    e = evaluate(system, K)
    assert ce.rho.ge(e.spectral_radius * (1 - 1e-12)) is not False
    assert ce.rho.hi < 1


@given(nst.networked_systems(max_agents=3, max_block_dim=2, sigma0=None))
@settings(max_examples=10)
def test_optimal_cost_bracket_contains_arb_reference(system):
    b = optimal_cost_bracket(system)
    assert b.certified
    with arb_precision(200):
        ref = arb_optimal_cost(system)
        assert encloses(b, ref)


# ------------------------------------------------------------------ the four paper systems
@pytest.mark.parametrize("kind", ["line", "cycle", "tree", "grid"])
def test_relative_widths_on_the_paper_systems(kind):
    system = paper_system(kind)
    opt = optimal_controller(system)
    bracket = optimal_cost_bracket(system, opt)
    assert bracket.certified and bracket.rel_width <= 1e-8
    assert bracket.contains(opt.cost)
    ce0 = certified_evaluation(system, system.K0)
    assert ce0.stable is True and ce0.cost.rel_width <= 1e-8
    # C(K*) <= C(K0): a certified comparison
    assert bracket.le(ce0.cost) is True


def test_spectral_radius_enclosure_contains_mpmath_reference():
    rng = np.random.default_rng(5)
    mpmath.mp.dps = 50
    for _ in range(5):
        F = rng.normal(size=(5, 5))
        F *= 0.9 / np.abs(np.linalg.eigvals(F)).max()
        e = spectral_radius_enclosure(F)
        ev = mpmath.eig(mpmath.matrix(F.tolist()), left=False, right=False)
        ref = max(abs(v) for v in ev)
        assert e.certified and mpmath.mpf(e.lo) <= ref <= mpmath.mpf(e.hi) and e.rel_width < 1e-5


# ------------------------------------------------------------------ report hook
def _report(system, monkeypatch):
    from netlqr_theory import report as R

    return R.build_report(system, certify=True, sections=["system", "optimal", "initial"])


def test_report_hook_encloses_optimal_and_initial(monkeypatch):
    system = paper_system("line", n=7)
    rep = _report(system, monkeypatch)
    json.dumps(rep, allow_nan=False)
    for sec in ("optimal", "initial"):
        for key in ("cost", "spectral_radius", "cost_via_xi", "gradient_norm"):
            lo, hi = rep[sec][f"{key}_enclosure"]
            assert lo <= rep[sec][key] <= hi
    assert rep["initial"]["stable"] is True and rep["optimal"]["stabilizing"] is True
    assert rep["optimal"]["riccati_residual_enclosure"] is None
    assert rep["optimal"]["riccati_residual_note"].startswith("floating point, uncertified")
    cert = rep["certification"]
    assert cert["relative_widths"]["optimal.cost"] <= 1e-8 and cert["undecided"] == []
    # C(K*) < C(K0), decided on the enclosures
    assert rep["optimal"]["cost_enclosure"][1] < rep["initial"]["cost_enclosure"][0]


def test_report_hook_with_a_destabilizing_initial_gain(monkeypatch):
    system = paper_system("cycle", n=5)
    system = system.with_(K0=-2.0 * np.eye(5))
    rep = _report(system, monkeypatch)
    json.dumps(rep, allow_nan=False)
    ini = rep["initial"]
    assert ini["stable"] is False and "proven" in ini["stable_reason"]
    lo, hi = ini["spectral_radius_enclosure"]
    assert lo > 1 and lo <= ini["spectral_radius"] <= hi


@pytest.mark.parametrize("sign", [-1, 1])
def test_report_hook_near_the_unit_circle(monkeypatch, sign):
    A, B, K = _near_unit_closed_loop(sign, 3, 1)
    system = NetworkedSystem(complete_graph(3), A, B, np.eye(3), np.eye(3), Psi=np.eye(3), K0=K)
    rep = _report(system, monkeypatch)
    json.dumps(rep, allow_nan=False)
    ini = rep["initial"]
    assert ini["stable"] in (sign < 0, None)
    enc = ini.get("spectral_radius_enclosure")
    if enc is not None:
        rho = Fr(1) + sign * Fr(1, 2 ** 43)
        assert Fr(enc[0]) <= rho <= Fr(enc[1])
        if ini["stable"] is True:
            assert enc[1] < 1
        if ini["stable"] is False:
            assert enc[0] > 1


def test_large_system_rho_enclosure_of_a_nearly_symmetric_closed_loop():
    """The norm-bound path of the report's rho enclosure (used above n = 1000), forced on small systems."""
    from netlqr_theory.certify.evaluation import closed_loop_midrad
    from netlqr_theory.certify.section import _rho_enclosure
    from netlqr_theory.examples import paper_system
    from netlqr_theory.lqr import optimal_controller

    for kind in ("grid", "line", "tree"):
        s = paper_system(kind)
        opt = optimal_controller(s)
        F = closed_loop_midrad(s, opt.K)
        assert not np.array_equal(F.c, F.c.T)          # nearly, not exactly, symmetric
        e = _rho_enclosure(F, opt.spectral_radius, large_n=0)
        rho = float(np.max(np.abs(np.linalg.eigvals(F.c))))
        assert e.certified and e.lo <= rho <= e.hi and e.hi <= rho * (1 + 1e-9)
        assert e.lo >= rho * (1 - 1e-9) and "skew" in e.method and "continuity" in e.method
