"""Tests of the fast certified evaluation: the shortcuts it takes must enclose the exact values.

The certified evaluation of a paper system reuses the floating residual products of
``lqr.evaluate_with_products`` (eigh path), tracks exactly symmetric centers, adds diagonal data on the
diagonal only and bounds the rounding of ``A - B K`` on the support of a sparse ``A``.
References: exact rationals (``fractions.Fraction``) and python-flint ``arb`` balls.
"""
from __future__ import annotations

from fractions import Fraction as Fr

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from netlqr_theory import lqr
from netlqr_theory.certify import evaluation as cev
from netlqr_theory.certify.fast import Ball, abs_norm2_upper, ball_matmul, ball_product, two_diff
from netlqr_theory.certify.lyapunov import _ball_residual
from netlqr_theory.examples import paper_system

from test_certify import amat, arb_lqr, arb_precision, encloses


def exact(X: np.ndarray) -> list[list[Fr]]:
    return [[Fr(float(v)) for v in row] for row in np.atleast_2d(X)]


def fro2_minus(Xe: list[list[Fr]], c: np.ndarray) -> Fr:
    """``||Xe - c||_F^2`` exactly."""
    return sum(((Xe[i][j] - Fr(float(c[i, j]))) ** 2 for i in range(c.shape[0]) for j in range(c.shape[1])), Fr(0))


def matmul_exact(A, B):
    n, k, m = len(A), len(B), len(B[0])
    return [[sum((A[i][t] * B[t][j] for t in range(k)), Fr(0)) for j in range(m)] for i in range(n)]


square = st.integers(1, 5).flatmap(lambda n: hnp.arrays(np.float64, (n, n), elements=st.floats(-4, 4)))


# ------------------------------------------------------------------ primitives
@given(square)
@settings(max_examples=40)
def test_symmetric_abs_norm_bound_dominates_the_norm_and_equals_the_general_one(M):
    S = M + M.T
    b = abs_norm2_upper(S, symmetric=True)
    assert b >= np.linalg.norm(np.abs(S), 2) * (1 - 1e-15)
    assert b <= abs_norm2_upper(S) * (1 + 1e-12) + 1e-300


@given(square, square)
@settings(max_examples=40)
def test_products_with_a_given_center_and_ghost_operands_contain_the_exact_product(A, B):
    n = min(A.shape[0], B.shape[0])
    A, B = A[:n, :n], B[:n, :n]
    a, b = Ball.exact(A), Ball.exact(B)
    direct = ball_matmul(a, b)
    given_c = ball_product(a, b, A @ B)
    assert given_c.rad == direct.rad and given_c.absbound() == direct.absbound()
    # (A B) A with the middle product not kept: a ghost ball carries its bounds
    ghost = ball_product(a, b, None)
    assert ghost.c is None and ghost.shape == (n, n) and ghost.rad == direct.rad
    second = (A @ B) @ A
    out = ball_product(ghost, a, second)
    exact_abA = matmul_exact(matmul_exact(exact(A), exact(B)), exact(A))
    assert fro2_minus(exact_abA, second) <= Fr(out.rad) ** 2 * n


@given(square, st.booleans(), st.booleans())
@settings(max_examples=40)
def test_fused_residual_contains_the_exact_residual(F, transpose_left, diagonal):
    n = F.shape[0]
    rng = np.random.default_rng(n)
    X = rng.normal(size=(n, n))
    X = X + X.T                                         # exactly symmetric
    if diagonal:
        d = rng.normal(size=n)
        C, c_diag = np.diag(d), d
    else:
        C = rng.normal(size=(n, n))
        C = C + C.T
        c_diag = None
    Fb, Cb, Xb = Ball.exact(F), Ball.exact(C), Ball(X, 0.0, sym=True)
    res, prod = _ball_residual(Fb, Cb, Xb, transpose_left=transpose_left, c_diag=c_diag)
    assert res.sym and np.array_equal(res.c, res.c.T)
    Fe, Xe, Ce = exact(F), exact(X), exact(C)
    Ft = [list(r) for r in zip(*Fe)]
    T = matmul_exact(Ft, matmul_exact(Xe, Fe)) if transpose_left else matmul_exact(matmul_exact(Fe, Xe), Ft)
    R = [[Ce[i][j] - Xe[i][j] + T[i][j] for j in range(n)] for i in range(n)]
    assert fro2_minus(R, res.c) <= Fr(res.rad) ** 2 * n
    first = matmul_exact(Xe, Fe) if transpose_left else matmul_exact(Fe, Xe)
    assert fro2_minus(first, prod.c) <= Fr(prod.rad) ** 2 * n
    # the same with both products handed over (the second is overwritten)
    P1 = X @ F if transpose_left else F @ X
    P2 = F.T @ P1 if transpose_left else P1 @ F.T
    res2, _ = _ball_residual(Fb, Cb, Xb, transpose_left=transpose_left, c_diag=c_diag, given=(None, P2.copy()))
    assert np.array_equal(res2.c, res.c) and res2.rad == res.rad


def test_symmetric_part_of_a_symmetric_center_keeps_the_radius():
    S = np.array([[2.0, 0.1], [0.1, 3.0]])
    b = Ball(S.copy(), 1e-3)
    sp = b.symmetric_part()
    assert sp.sym and sp.rad == 1e-3 and sp.symmetric_part() is sp and sp.T is sp
    N = Ball(np.array([[2.0, 0.3], [0.1, 3.0]]), 1e-3).symmetric_part()
    assert N.sym and np.array_equal(N.c, N.c.T) and N.rad > 1e-3


# ------------------------------------------------------------------ closed loop, sparse A
@pytest.mark.parametrize("kind, n", [("line", 20), ("grid", 6)])
def test_sparse_support_rounding_of_the_closed_loop_matches_twosum(kind, n):
    system = paper_system(kind, n=n)
    facts = cev.system_facts(system)
    assert facts.a_support is not None
    rng = np.random.default_rng(3)
    K = 0.1 * rng.normal(size=(system.d_u, system.d_x))
    F, RK = cev.closed_loop_ball(system, K)
    c, e = two_diff(np.asarray(system.A, float), K)      # the dense reference (B = I)
    assert np.array_equal(F.c, c)
    assert F.rad >= np.linalg.norm(e, 2)
    dense = float(abs_norm2_upper(e))
    assert F.rad == pytest.approx(dense, rel=1e-12)


# ------------------------------------------------------------------ the eigh path end to end
def _controllers(system):
    g0 = lqr.evaluate(system, system.K0).gradient
    opt = lqr.optimal_controller(system)
    rng = np.random.default_rng(7)
    return {"K0": system.K0, "K_path": system.K0 - 1e-3 * g0, "K*": opt.K,
            "K*+noise": opt.K + 1e-3 * rng.normal(size=opt.K.shape)}


@pytest.mark.parametrize("kind, n", [("line", 4), ("cycle", 5), ("grid", 2)])
def test_certified_evaluation_with_reused_products_contains_arb_reference(kind, n):
    system = paper_system(kind, n=n)
    for name, K in _controllers(system).items():
        ev, products = lqr.evaluate_with_products(system, K)
        # a generic perturbation leaves the eigh path (no products: every product is computed)
        assert (products is not None) == (ev.method == "eigh") and (ev.method == "eigh") == (name != "K*+noise")
        if products is not None:     # the products are reused only for the same closed-loop center
            assert np.array_equal(cev.closed_loop_ball(system, K)[0].c, ev.closed_loop)
        ce = cev.certified_evaluation(system, K)
        assert ce.stable is True, name
        with arb_precision(200):
            cost, G, P = arb_lqr(system, K)
            assert encloses(ce.cost, cost), name
            m = P.nrows()
            for enc, ref in ((ce.P, P), (ce.gradient, G)):
                d = sum(((ref[i, j] - flint.arb(float(enc.center[i, j]))) ** 2
                         for i in range(m) for j in range(m)), flint.arb(0))
                assert bool(d <= flint.arb(enc.radius) ** 2 * m), name
        # the same numbers as when every product is recomputed
        again = cev.certified_evaluation(system, K, evaluation=lqr.evaluate(system, K))
        assert (again.cost.lo, again.cost.hi) == (ce.cost.lo, ce.cost.hi)
        assert again.P.radius == ce.P.radius and again.Xi.radius == ce.Xi.radius
        assert again.gradient.radius == ce.gradient.radius and again.rho.hi == ce.rho.hi


def test_residual_products_of_evaluate_are_the_plain_products():
    system = paper_system("grid", n=3)
    K = lqr.optimal_controller(system).K
    ev, (PF, FtPF, FXiFt, M) = lqr.evaluate_with_products(system, K)
    F = ev.closed_loop
    assert np.array_equal(M, system.Q + K.T @ K)          # R = I
    assert np.array_equal(PF, ev.P @ F)
    assert np.array_equal(FtPF, F.T @ (ev.P @ F))
    assert np.array_equal(FXiFt, (F @ ev.Xi) @ F.T)
    assert ev.residual_P == lqr.evaluate(system, K).residual_P


def test_reused_products_with_dense_weights_and_a_scaled_R_contain_arb_reference():
    """Dense Q and Psi, R = 3 I: the products are reused, M is recomputed, nothing is added on a diagonal."""
    base = paper_system("line", n=4)
    n = base.d_x
    rng = np.random.default_rng(11)
    W = 0.05 * rng.normal(size=(n, n))
    Q = np.eye(n) + 0.05 * np.asarray(base.A)            # graph-local, not diagonal
    Psi = 0.5 * np.eye(n) + 0.5 * (W @ W.T)
    system = base.with_(Q=Q, R=3.0 * np.eye(base.d_u), Psi=Psi)
    facts = cev.system_facts(system)
    assert facts.q_diag is None and facts.psi_diag is None and facts.R.kind == "diag"
    for K in (system.K0, 0.01 * np.eye(n)):
        ev, products = lqr.evaluate_with_products(system, K)
        assert products is not None and np.array_equal(cev.closed_loop_ball(system, K)[0].c, ev.closed_loop)
        ce = cev.certified_evaluation(system, K)
        assert ce.stable is True
        with arb_precision(200):
            cost, G, P = arb_lqr(system, K)
            assert encloses(ce.cost, cost)
            for enc, ref in ((ce.P, P), (ce.gradient, G)):
                d = sum(((ref[i, j] - flint.arb(float(enc.center[i, j]))) ** 2
                         for i in range(n) for j in range(n)), flint.arb(0))
                assert bool(d <= flint.arb(enc.radius) ** 2 * n)
        again = cev.certified_evaluation(system, K, evaluation=lqr.evaluate(system, K))
        assert (again.cost.lo, again.cost.hi, again.gradient.radius) == (ce.cost.lo, ce.cost.hi, ce.gradient.radius)
