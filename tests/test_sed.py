"""SED, L-SED and the SED algebra (appendix lemmas), checked on generated matrices and graphs."""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from netlqr_theory import sed
from netlqr_theory.sed import powers as sed_powers
from netlqr_theory import strategies as nst
from netlqr_theory.blocks import block_norms, in_M, overline
from netlqr_theory.errors import InputError
from netlqr_theory.graphs import cycle, grid, line, tree


def _dims(draw, n, max_dim=2):
    return tuple(draw(st.lists(st.integers(1, max_dim), min_size=n, max_size=n)))


def _scaled_block_norms(X, rows, cols):
    """Spectral block norms computed on scaled blocks (no underflow of squares)."""
    ro, co = np.cumsum((0,) + tuple(rows)), np.cumsum((0,) + tuple(cols))
    out = np.zeros((len(rows), len(cols)))
    for i in range(len(rows)):
        for j in range(len(cols)):
            B = X[ro[i]:ro[i + 1], co[j]:co[j + 1]]
            s = np.abs(B).max()
            out[i, j] = 0.0 if s == 0 else s * np.linalg.norm(B / s, 2)
    return out


def _frontier_brute(X, g, gamma, rows, cols):
    N = block_norms(X, rows, cols)
    best = 0.0
    for i in range(g.n):
        for j in range(g.n):
            if N[i, j] > 0:
                best = max(best, N[i, j] / gamma ** g.dist[i, j])
    return best


def _masked(draw, g, kappa, rows, cols, scale):
    """A matrix in M^kappa whose largest block spectral norm is exactly ``scale`` (non-zero)."""
    from netlqr_theory.blocks import mask

    M = mask(g, kappa, rows, cols)
    vals = draw(st.lists(st.floats(-1, 1, allow_nan=False), min_size=int(M.sum()), max_size=int(M.sum())))
    Y = np.zeros(M.shape)
    Y[M] = vals
    if not Y.any():
        Y[np.argwhere(M)[0][0], np.argwhere(M)[0][1]] = 1.0
    return Y * (scale / overline(Y, rows, cols))


# ------------------------------------------------------------------ frontier
@given(st.data())
def test_frontier_is_the_smallest_valid_constant(data):
    g = data.draw(nst.connected_graphs(max_nodes=7))
    rows, cols = _dims(data.draw, g.n), _dims(data.draw, g.n)
    gamma = data.draw(st.floats(0.05, 0.95))
    X = data.draw(nst.sed_matrices(g, rows, cols, c=2.0, gamma=data.draw(st.floats(0.05, 0.95))))
    c = sed.sed_constant(X, g, gamma, rows, cols)
    assert c == pytest.approx(_frontier_brute(X, g, gamma, rows, cols), rel=1e-12, abs=0)
    N = block_norms(X, rows, cols)
    assert (N <= c * gamma ** g.dist * (1 + 1e-12)).all()
    if c > 0:
        assert (N > 0.999 * c * gamma ** g.dist).any()      # a smaller c fails somewhere


@given(st.data())
def test_fit_is_a_valid_pair_and_recovers_exact_decay(data):
    g = data.draw(nst.connected_graphs(min_nodes=3, max_nodes=8))
    assume(g.diameter >= 2)
    c0 = data.draw(st.floats(0.1, 10))
    g0 = data.draw(st.floats(0.05, 0.9))
    X = c0 * g0 ** g.dist
    f = sed.sed_fit(X, g, accuracy=sed.EXACT)
    assert f.gamma == pytest.approx(g0, rel=1e-9)
    assert f.c == pytest.approx(c0, rel=1e-9)
    assert f.c_upper >= c0 * (1 - 1e-15)
    Y = data.draw(nst.sed_matrices(g, [1] * g.n, [1] * g.n, c=c0, gamma=g0))
    fy = sed.sed_fit(Y, g)
    if fy.gamma is not None:
        assert (np.abs(Y) <= fy.c * fy.gamma ** g.dist * (1 + 1e-12)).all()


def test_frontier_special_cases():
    g = line(4)
    zero = np.zeros((4, 4))
    f = sed.sed_fit(zero, g)
    assert f.c == 0 and f.gamma is None
    A = g.adjacency * 0.3                         # only distance-1 blocks: every gamma works
    f = sed.sed_fit(A, g)
    assert f.gamma is None and f.c == pytest.approx(0.3)
    assert sed.sed_constant(A, g, 0.5) == pytest.approx(0.6)
    two = line(2)
    disc = tree(2, 0)
    assert disc.n == 1
    from netlqr_theory.graphs import NetworkGraph

    h = NetworkGraph(2, ())                      # two components
    assert sed.decay_profile(np.ones((2, 2)), h).frontier(0.5) == math.inf
    assert sed.decay_profile(np.eye(2), h).frontier(0.5) == 1.0
    assert sed.sed_fit(np.eye(2), two).gamma is None


# ---------------------------------------------------- rigorous block norms
def test_block_norm_bounds_on_an_anti_diagonal_block():
    """[[0, a], [b, 0]] has spectral norm max(|a|, |b|) exactly: the lower bound (the largest entry) is
    attained, the upper bound lies above it (a LAPACK estimate may come out an ulp below)."""
    X = np.zeros((4, 8))
    X[1, 4], X[2, 3] = 5.5390625, 1.25
    est, lo, hi = sed.block_norm_bounds(X, [1, 2, 1], [3, 2, 3])
    assert lo[1, 1] == 5.5390625 <= hi[1, 1] and abs(est[1, 1] - 5.5390625) <= 4 * np.spacing(5.5390625)
    assert (lo[np.arange(3) != 1] == 0).all() and (hi[np.arange(3) != 1] == 0).all()


@given(st.data())
def test_block_norm_bounds_enclose_every_perturbation(data):
    g = data.draw(nst.connected_graphs(max_nodes=5))
    rows, cols = _dims(data.draw, g.n, 3), _dims(data.draw, g.n, 3)
    X = np.array(data.draw(st.lists(st.floats(-10, 10, allow_nan=False, allow_subnormal=False), min_size=sum(rows) * sum(cols),
                                    max_size=sum(rows) * sum(cols)))).reshape(sum(rows), sum(cols))
    E = np.abs(X) * 1e-3 + 1e-6
    s = np.array(data.draw(st.lists(st.floats(-1, 1, allow_nan=False), min_size=X.size, max_size=X.size))
                 ).reshape(X.shape)
    est, lo, hi = sed.block_norm_bounds(X, rows, cols, abs_error=E)
    assert (lo <= est).all() and (est <= hi).all()
    true = _scaled_block_norms(X + s * E, rows, cols)
    assert (lo <= true * (1 + 1e-12)).all() and (true <= hi * (1 + 1e-12)).all()
    _, lo0, hi0 = sed.block_norm_bounds(X, rows, cols)
    exact = _scaled_block_norms(X, rows, cols)      # itself a float estimate (LAPACK), a few ulps off:
    assert (lo0 <= exact * (1 + 1e-12)).all() and (exact <= hi0 * (1 + 1e-12)).all()


def test_is_sed_three_valued():
    g = grid(3, 3)
    X = 0.5 ** g.dist
    assert sed.is_sed(X, g, 1.0, 0.5) is True                  # exact powers of 1/2: decided on the boundary
    assert sed.is_sed(X, g, 0.99, 0.5) is False
    assert sed.is_sed(X, g, 1.0, 0.5, accuracy=sed.Accuracy(radius=1e-3)) is None      # a perturbation could break it
    assert sed.is_sed(X, g, 2.0, 0.5, accuracy=sed.Accuracy(radius=1e-3)) is True


# --------------------------------------------------------------------- L-SED
@given(st.data())
def test_local_sed_profile(data):
    g = data.draw(nst.connected_graphs(min_nodes=2, max_nodes=7))
    i = data.draw(st.integers(0, g.n - 1))
    gam = data.draw(st.floats(0.1, 0.9))
    d = g.dist[:, i]
    X = 1.5 * gam ** np.add.outer(d, d)
    p = sed.local_decay_profile(X, g, i)
    assert p.frontier(gam) == pytest.approx(1.5, rel=1e-12)
    # an SED matrix is generally not L-SED with the same constants: the profile uses d(m,i) + d(i,n)
    N = np.abs(X)
    assert (N <= p.frontier(gam) * gam ** np.add.outer(d, d) * (1 + 1e-12)).all()


# ------------------------------------------------------ powers with bounds
@given(nst.systems_with_controllers(r=1, max_agents=4))
@settings(max_examples=10)
def test_power_error_bounds_contain_the_exact_power(pair):
    import flint

    system, K = pair
    F_exact = flint.fmpq_mat(system.A.shape[0], system.A.shape[1],
                             [flint.fmpq(*v.as_integer_ratio()) for v in system.A.ravel()]) \
        - flint.fmpq_mat(system.B.shape[0], system.B.shape[1],
                         [flint.fmpq(*v.as_integer_ratio()) for v in system.B.ravel()]) \
        * flint.fmpq_mat(K.shape[0], K.shape[1], [flint.fmpq(*float(v).as_integer_ratio()) for v in K.ravel()])
    P = F_exact
    for t, M, E in sed.closed_loop_powers(system.A, system.B, K, 6):
        if t > 1:
            P = P * F_exact
        d = system.A.shape[0]
        for a in range(d):
            for b in range(d):
                diff = abs(flint.fmpq(*float(M[a, b]).as_integer_ratio()) - P[a, b])
                assert diff <= flint.fmpq(*float(E[a, b]).as_integer_ratio())


def test_controller_sed_certified_contains_float():
    from netlqr_theory.examples import paper_system
    from netlqr_theory.lqr import optimal_controller

    s = paper_system("cycle", n=9)
    fits = sed.controller_sed(s, optimal_controller(s).K, certify=True)
    for name in ("A", "A_minus_BK", "K"):
        f = fits[name]
        gam = 0.5 if f.gamma is None else f.gamma
        assert f.profile.frontier_upper(gam) >= f.profile.frontier(gam)
    assert 0 < fits["K"].gamma < 1 and fits["P_K"].gamma < 1


# ------------------------------------------------------------- SED algebra
@given(st.data())
def test_sed_sum_and_product_constants_hold(data):
    g = data.draw(nst.connected_graphs(max_nodes=7))
    rows, mid, cols = _dims(data.draw, g.n), _dims(data.draw, g.n), _dims(data.draw, g.n)
    gam = data.draw(st.floats(0.05, 0.95))
    x, y = data.draw(st.floats(0.1, 5)), data.draw(st.floats(0.1, 5))
    X = data.draw(nst.sed_matrices(g, rows, mid, c=x, gamma=gam))
    Y = data.draw(nst.sed_matrices(g, mid, cols, c=y, gamma=gam))
    Y2 = data.draw(nst.sed_matrices(g, rows, mid, c=y, gamma=gam))
    r = sed.sed_sum(x, y, gam, g)
    assert sed.sed_constant(X + Y2, g, gam, rows, mid) <= r.corrected().c * (1 + 1e-12)
    p = sed.sed_product(x, y, gam, g)
    c_xy = sed.sed_constant(X @ Y, g, gam, rows, cols)
    assert c_xy <= p.tight.c * (1 + 1e-12)
    assert p.tight.c <= p.derived.c * (1 + 1e-12) and p.printed_correct is True


@given(st.data())
def test_sed_with_connected_corrected_constants_hold(data):
    g = data.draw(nst.connected_graphs(max_nodes=7))
    rows, mid, cols = _dims(data.draw, g.n), _dims(data.draw, g.n), _dims(data.draw, g.n)
    gam = data.draw(st.floats(0.02, 0.95))
    kappa = data.draw(st.integers(0, 4))
    x, yb = data.draw(st.floats(0.1, 5)), data.draw(st.floats(0.1, 5))
    X = data.draw(nst.sed_matrices(g, rows, mid, c=x, gamma=gam))
    Y = _masked(data.draw, g, kappa, mid, cols, yb)
    assert in_M(Y, g, kappa, mid, cols)
    prod = sed.sed_times_connected(x, yb, gam, kappa, g)
    assert sed.sed_constant(X @ Y, g, gam, rows, cols) <= prod.tight.c * (1 + 1e-12)
    assert prod.tight.c <= prod.derived.c * (1 + 1e-12)
    Ys = _masked(data.draw, g, kappa, rows, mid, yb)
    plus = sed.sed_plus_connected(x, yb, gam, kappa, g)
    assert sed.sed_constant(X + Ys, g, gam, rows, mid) <= plus.tight.c * (1 + 1e-12)
    assert plus.tight.c <= plus.derived.c * (1 + 1e-12)


@given(st.data())
def test_false_printed_constants_have_counterexamples(data):
    """Whenever a printed constant is false on a graph, the extremal construction breaks it, and
    the construction meets the hypotheses; the tight constant is attained (so it is the exact supremum)."""
    g = data.draw(nst.connected_graphs(max_nodes=8))
    gam = data.draw(st.floats(0.01, 0.95))
    kappa = data.draw(st.integers(0, 3))
    x, yb = data.draw(st.floats(0.01, 5)), data.draw(st.floats(0.01, 5))
    for res in (sed.sed_times_connected(x, yb, gam, kappa, g), sed.sed_plus_connected(x, yb, gam, kappa, g)):
        assert res.printed_correct == (res.tight.c <= res.printed.c * (1 + 1e-12))
        ce = sed.algebra_counterexample(res, g)
        if res.printed_correct:
            assert ce is None
            continue
        assert ce is not None and ce["lhs"] > ce["rhs"]
        assert sed.is_sed(ce["X"], g, x * (1 + 1e-12), gam) is not False
        assert in_M(ce["Y"], g, kappa, [1] * g.n, [1] * g.n)
        assert overline(ce["Y"], [1] * g.n, [1] * g.n) == pytest.approx(yb)
        assert sed.sed_constant(ce["Z"], g, gam) == pytest.approx(res.tight.c, rel=1e-9)
    if gam < sed.OMEGA and 1 <= kappa <= g.diameter:
        # gamma^-kappa > e^(gamma kappa) here, and the sum's supremum is x + ybar gamma^-kappa
        assert sed.sed_plus_connected(x, yb, gam, kappa, g).printed_correct is False


def test_printed_product_counterexample_from_the_derivation():
    g = line(4)
    res = sed.sed_times_connected(1.0, 1.0, 0.01, 1, g)
    ce = sed.algebra_counterexample(res, g)
    # [XY]_03 >= gamma^2 while n e^(gamma) gamma^3 = 4.04e-6
    assert ce["lhs"] >= 0.01 ** 2 > res.printed.c * 0.01 ** 3
    # above the omega constant the printed factor is the larger one, so it holds
    assert sed.sed_times_connected(1.0, 1.0, 0.6, 3, g).printed_correct is True


@given(st.data())
def test_connected_product_support_and_norm(data):
    g = data.draw(nst.connected_graphs(max_nodes=7))
    rows, mid, cols = _dims(data.draw, g.n), _dims(data.draw, g.n), _dims(data.draw, g.n)
    kx, ky = data.draw(st.integers(0, 3)), data.draw(st.integers(0, 3))
    xb, yb = data.draw(st.floats(0.1, 3)), data.draw(st.floats(0.1, 3))
    X = _masked(data.draw, g, kx, rows, mid, xb)
    Y = _masked(data.draw, g, ky, mid, cols, yb)
    r = sed.connected_product(xb, kx, yb, ky, g)
    Z = X @ Y
    assert in_M(Z, g, r.printed.support, rows, cols)
    assert overline(Z, rows, cols) <= r.tight.c * (1 + 1e-12) and r.tight.c <= r.derived.c
    s = sed.connected_sum(xb, kx, yb, ky, g)
    X2 = _masked(data.draw, g, ky, rows, mid, yb)
    assert in_M(X + X2, g, s.derived.support, rows, mid)
    assert overline(X + X2, rows, mid) <= s.derived.c * (1 + 1e-12)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("call, fragment", [
    (lambda: sed.sed_constant(np.eye(3), line(3), 1.5), "gamma"),
    (lambda: sed.sed_constant(np.eye(4), line(3), 0.5), "shape"),
    (lambda: sed.sed_constant(np.eye(3), line(3), 0.5, rows=(1, 1)), "rows"),
    (lambda: sed.decay_profile(np.full((3, 3), np.nan), line(3)), "non-finite"),
    (lambda: sed.sed_times_connected(1.0, -1.0, 0.5, 1), "ybar"),
    (lambda: sed.sed_plus_connected(1.0, 1.0, 0.5, -1), "kappa"),
    (lambda: sed.local_decay_profile(np.eye(3), line(3), 7), "agent"),
    (lambda: list(sed.closed_loop_powers(np.eye(2), np.eye(2), np.eye(2), 0)), "t_max"),
    (lambda: sed.envelope_fit([0, 1], [1.0]), "equal length"),
])
def test_bad_input(call, fragment):
    with pytest.raises(InputError, match=fragment):
        call()


def test_cycle_and_grid_examples():
    # K* of the paper's systems decays: fitted gamma well below 1
    from netlqr_theory.examples import paper_system
    from netlqr_theory.lqr import optimal_controller

    for kind in ("cycle", "grid"):
        s = paper_system(kind, n=9 if kind == "cycle" else 4)
        f = sed.sed_fit(optimal_controller(s).K, s.graph)
        assert f.decays and f.gamma < 0.6
    assert cycle(5).n == 5


def _fmpq_mat(X):
    import flint

    X = np.asarray(X, float)
    return flint.fmpq_mat(X.shape[0], X.shape[1], [flint.fmpq(*float(v).as_integer_ratio()) for v in X.ravel()])


@given(nst.systems_with_controllers(r=1, max_agents=4), st.booleans(), st.integers(0, 2**32 - 1))
@settings(max_examples=15)
def test_fast_closed_loop_error_contains_the_exact_error(pair, general_B, seed):
    """The float bound of |fl(A - BK) - (A - BK)| (used for large systems) against exact rationals."""
    import flint

    system, K = pair
    B = system.B
    if general_B:
        B = B + 1e-3 * np.random.default_rng(seed).normal(size=B.shape)
    F = system.A - B @ K
    exact = _fmpq_mat(system.A) - _fmpq_mat(B) * _fmpq_mat(K)
    for method in ("fast", "arb"):
        E = sed.closed_loop_error(system.A, B, K, F, method=method)
        for a in range(F.shape[0]):
            for b in range(F.shape[1]):
                assert abs(flint.fmpq(*float(F[a, b]).as_integer_ratio()) - exact[a, b]) \
                    <= flint.fmpq(*float(E[a, b]).as_integer_ratio())
    # the float bound is at most a few units of rounding of |A| + |B K| per entry
    E = sed.closed_loop_error(system.A, B, K, F, method="fast")
    assert (E <= 1e-13 * (np.abs(system.A) + np.abs(B) @ np.abs(K)) + 1e-300).all()


def test_sparse_power_path_bounds_contain_the_exact_power():
    """Large sparse closed loops take CSR products; the bounds still contain the exact powers (arb, 300 bits)."""
    import flint

    from netlqr_theory.examples import paper_system

    s = paper_system("line", n=220)
    rng = np.random.default_rng(3)
    K = np.diag(0.1 * rng.random(s.n))                      # F = A - K stays sparse
    assert sed_powers._sparse_enough(s.A - K)
    with flint.ctx.workprec(300):
        exact1 = flint.arb_mat(s.A.tolist()) - flint.arb_mat(K.tolist())
        P = exact1
        dense = list(sed.closed_loop_powers(s.A, s.B, K, 4))
        for t, M, E in dense:
            if t > 1:
                P = P * exact1
            D = flint.arb_mat(M.tolist()) - P
            for a in range(0, s.n, 7):
                for b in range(max(0, a - 5), min(s.n, a + 6)):
                    assert abs(D[a, b]).upper() <= flint.arb(float(E[a, b])), (t, a, b)
