"""SED and L-SED (Appendix A), the SED algebra lemmas, and the SED projection corollary of Section IV-D.

The algebra lemmas are checked on matrices: generated ``(x, gamma)``-SED
matrices (:func:`netlqr_theory.strategies.sed_matrices`) and the extremal
matrices :func:`netlqr_theory.sed.algebra_counterexample` builds; the block
norms of the sum or product are computed directly and compared with the
constant of each reading.
"""
from __future__ import annotations

import math
from dataclasses import KW_ONLY, dataclass

import numpy as np

from netlqr_theory.blocks import block_norms, mask
from netlqr_theory.graphs import NetworkGraph, line

from ..instances import PAPER_ETA, cases, paper_cases
from ..model import Decision, Hypothesis, Mutant, all_of, decide_le, scale
from ..model import stmt as param
from .common import IN_MR, STABLE, make
from .structure import MatrixCase

SED = ("netlqr_theory.sed",)


def _sed_constant(X, g: NetworkGraph, rows, cols, gamma: float) -> float:
    N = block_norms(X, rows, cols)
    D = g.dist
    fin = np.isfinite(D)
    if np.any(~fin & (N > 0)):
        return math.inf
    with np.errstate(over="ignore"):
        return float(np.max(np.where(fin, N * gamma ** (-np.where(fin, D, 0.0)), 0.0)))


@dataclass(eq=False)
class SEDCase(MatrixCase):
    """Two SED (or one SED and one M^kappa) matrices on a graph, with their constants: ``X`` is
    ``(x, gamma)``-SED, ``Y`` ``(y, gamma)``-SED or in ``M^kappa`` with ``y`` its largest block norm."""

    _: KW_ONLY
    x: float
    y: float
    gamma: float

    def __post_init__(self) -> None:
        super().__post_init__()
        self.x, self.y, self.gamma = float(self.x), float(self.y), float(self.gamma)

    def describe(self) -> dict:
        d = super().describe()
        d.update(x=self.x, y=self.y, gamma=self.gamma)
        d.pop("Z", None)
        d.pop("a", None)
        return d


def _sed_pairs(connected: bool = False):
    from hypothesis import strategies as st

    from netlqr_theory import strategies as nst

    @st.composite
    def build(draw):
        g = draw(nst.connected_graphs(min_nodes=2, max_nodes=5))
        dims = tuple(draw(st.lists(st.integers(1, 2), min_size=g.n, max_size=g.n)))
        gamma = draw(st.floats(0.05, 0.95))
        x = draw(st.floats(0.1, 3.0))
        X = draw(nst.sed_matrices(g, dims, dims, c=x, gamma=gamma))
        if connected:
            k = draw(st.integers(0, 3))
            Y = draw(nst.block_matrices_in_M(g, dims, dims, kappa=k))
            ybar = float(block_norms(Y, dims, dims).max())
            return SEDCase(g, dims, dims, k, X, Y, x=x, y=max(ybar, 1e-300), gamma=gamma)
        y = draw(st.floats(0.1, 3.0))
        Y = draw(nst.sed_matrices(g, dims, dims, c=y, gamma=gamma))
        return SEDCase(g, dims, dims, 0, X, Y, x=x, y=y, gamma=gamma)

    return build()


def _hyp_sed(which: str) -> Hypothesis:
    def test(c: SEDCase) -> Decision:
        M, cst = (c.X, c.x) if which == "X" else (c.Y, c.y)
        v = _sed_constant(M, c.graph, c.rows, c.cols, c.gamma)
        return decide_le(v, cst, rtol=1e-9)
    return Hypothesis(f"{which} is ({'x' if which == 'X' else 'y'}, gamma)-SED", test)


def _hyp_conn() -> list:
    def inM(c: SEDCase) -> Decision:
        out = float(np.abs(np.where(mask(c.graph, c.kappa, c.rows, c.cols), 0.0, c.Y)).max())
        return Decision(out == 0.0, -out)

    def ybar(c: SEDCase) -> Decision:
        v = float(block_norms(c.Y, c.rows, c.cols).max())
        return decide_le(v, c.y, rtol=1e-9)

    return [_hyp_sed("X"), Hypothesis("Y in M^kappa", inM), Hypothesis("max_ij ||[Y]_ij|| = ybar (at most)", ybar)]


def _conclude(op: str, const):
    def test(c: SEDCase) -> Decision:
        M = c.X + c.Y if op == "sum" else c.X @ c.Y
        need = _sed_constant(M, c.graph, c.rows, c.cols, c.gamma)
        have = const(c) * scale()
        return decide_le(need, have, rtol=1e-9, constant=have, needed=need)
    return test


def _counterexamples(kind: str):
    """Extremal matrices from netlqr_theory.sed.algebra_counterexample (when it has one)."""
    def make_list():
        from netlqr_theory import sed

        out = []
        for gamma in (0.3, 0.5):
            for kappa in (1, 2):
                g = line(6)
                if kind == "times":
                    res = sed.sed_times_connected(1.0, 1.0, gamma, kappa, g)
                else:
                    res = sed.sed_plus_connected(1.0, 1.0, gamma, kappa, g)
                ce = sed.algebra_counterexample(res, g)
                if ce is None:
                    continue
                X, Y = np.asarray(ce["X"], float), np.asarray(ce["Y"], float)
                dims = (1,) * g.n
                out.append(SEDCase(g, dims, dims, kappa, X, Y, x=1.0, y=float(block_norms(Y, dims, dims).max()),
                                   gamma=gamma, name=f"sed.algebra_counterexample line(6) gamma={gamma} "
                                                     f"kappa={kappa}"))
        return out
    return make_list


def algebra_entries() -> list:
    stmt1 = ("X (x, gamma)-SED and Y (y, gamma)-SED n-by-n block matrices: X + Y is (x + y, gamma)-SED and XY is "
             "(n x y, gamma)-SED.")
    stmt2 = ("X (x, gamma)-SED, Y in M^kappa with max_ij ||[Y]_ij|| = ybar: XY is (n x ybar e^{gamma kappa}, gamma)-SED "
             "and X + Y is (x + yhat / e^{-gamma kappa}, gamma)-SED.")
    n = lambda c: c.graph.n  # noqa: E731
    sed_gen = lambda: _sed_pairs(False)  # noqa: E731
    conn_gen = lambda: _sed_pairs(True)  # noqa: E731
    finding2 = ("The printed factor e^{gamma kappa} is smaller than the factor gamma^{-kappa} the proof needs "
                "(||[Y]_kj|| = 0 unless dist(k, j) <= kappa, so gamma^{dist(i,k)} <= gamma^{dist(i,j) - kappa}) "
                "whenever gamma < 0.567 (gamma e^gamma < 1); 'yhat' is undefined (read as ybar).")
    return [
        make("appen:lem:SEDplusSEDandSEDtimesSED", "lemma", "X + Y, as printed", stmt1,
             [_hyp_sed("X"), _hyp_sed("Y")], "X + Y is (x + y, gamma)-SED", _conclude("sum", lambda c: c.x + c.y),
             generated=sed_gen, sides=("the block norms of the result (numpy)", "the lemma's SED constant (the check's formula)"), constant="the lemma's constant"),
        make("appen:lem:SEDplusSEDandSEDtimesSED", "lemma", "XY, as printed", stmt1,
             [_hyp_sed("X"), _hyp_sed("Y")], "XY is (n x y, gamma)-SED",
             _conclude("product", lambda c: n(c) * c.x * c.y),
             generated=sed_gen, sides=("the block norms of the result (numpy)", "the lemma's SED constant (the check's formula)"), constant="the lemma's constant"),
        make("appen:lem:SEDplusConnandSEDtimesConn", "lemma", "XY, as printed (e^{gamma kappa})", stmt2, _hyp_conn(),
             "XY is (n x ybar e^{gamma kappa}, gamma)-SED",
             _conclude("product", lambda c: n(c) * c.x * c.y * math.exp(c.gamma * c.kappa)),
             explicit=_counterexamples("times"), generated=conn_gen, requires=SED, finding=finding2, sides=("the block norms of the result (numpy)", "the lemma's SED constant (the check's formula)"), constant="the lemma's constant"),
        make("appen:lem:SEDplusConnandSEDtimesConn", "lemma", "XY, derived here (gamma^{-kappa})", stmt2, _hyp_conn(),
             "XY is (n x ybar gamma^{-kappa}, gamma)-SED",
             _conclude("product", lambda c: n(c) * c.x * c.y * c.gamma ** (-c.kappa - param("exponent", 0))),
             explicit=_counterexamples("times"), generated=conn_gen, requires=SED, sides=("the block norms of the result (numpy)", "the lemma's SED constant (the check's formula)"), constant="the lemma's constant",
             mutants=[Mutant("gamma^{-kappa} printed gamma^{-(kappa-1)}", {"exponent": -1})]),
        make("appen:lem:SEDplusConnandSEDtimesConn", "lemma", "X + Y, as printed (yhat read as ybar, e^{gamma kappa})",
             stmt2, _hyp_conn(), "X + Y is (x + ybar e^{gamma kappa}, gamma)-SED",
             _conclude("sum", lambda c: c.x + c.y * math.exp(c.gamma * c.kappa)),
             explicit=_counterexamples("plus"), generated=conn_gen, requires=SED, finding=finding2, sides=("the block norms of the result (numpy)", "the lemma's SED constant (the check's formula)"), constant="the lemma's constant"),
        make("appen:lem:SEDplusConnandSEDtimesConn", "lemma", "X + Y, derived here (gamma^{-kappa})", stmt2,
             _hyp_conn(), "X + Y is (x + ybar gamma^{-kappa}, gamma)-SED",
             _conclude("sum", lambda c: c.x + c.y * c.gamma ** (-c.kappa - param("exponent", 0))), explicit=_counterexamples("plus"),
             generated=conn_gen, requires=SED, sides=("the block norms of the result (numpy)", "the lemma's SED constant (the check's formula)"), constant="the lemma's constant",
             mutants=[Mutant("gamma^{-kappa} printed gamma^{-(kappa-1)}", {"exponent": -1})]),
    ]


# ---------------------------------------------------------- definitions
def _sed_def(c) -> Decision:
    from netlqr_theory import sed

    s = c.system
    G = c.ev.gradient
    fit = sed.sed_fit(G, s.graph, s.partition.u, s.partition.x)
    if fit.gamma is None:    # zero, or blocks at one distance only: SED for every gamma
        return Decision(True, None, {"c": fit.c, "gamma": "any"})
    ok = fit.c is not None and math.isfinite(fit.c) and 0 < fit.gamma < 1
    via = _sed_constant(G, s.graph, s.partition.u, s.partition.x, fit.gamma) if ok else math.inf
    return all_of([("grad C(K) is (c, gamma)-SED for the fitted (c, gamma), 0 < gamma < 1", Decision(ok, None, {
                        "c": fit.c, "gamma": fit.gamma})),
                   ("the fitted c is at least the frontier c(gamma) = max ||[X]_ij|| gamma^-dist",
                    decide_le(via, fit.c if ok else -1.0, rtol=1e-9))])


def _lsed_implies_sed(c: SEDCase) -> Decision:
    i = c.kappa  # the agent index is stored in kappa for these cases
    N = block_norms(c.X, c.rows, c.cols)
    D = c.graph.dist
    # L-SED of agent i with (x, gamma) implies SED with the same constants (dist(m, i) + dist(i, n) >= dist(m, n))
    need = _sed_constant(c.X, c.graph, c.rows, c.cols, c.gamma)
    _ = (N, D)
    return decide_le(need, c.x * scale(), rtol=1e-9, agent=i)


def _lsed_cases():
    from hypothesis import strategies as st

    from netlqr_theory import strategies as nst

    @st.composite
    def build(draw):
        g = draw(nst.connected_graphs(min_nodes=2, max_nodes=5))
        i = draw(st.integers(0, g.n - 1))
        gamma = draw(st.floats(0.05, 0.95))
        x = draw(st.floats(0.1, 3.0))
        X = np.zeros((g.n, g.n))
        D = g.dist
        for m in range(g.n):
            for k in range(g.n):
                X[m, k] = draw(st.floats(-1, 1)) * x * gamma ** (D[m, i] + D[i, k])
        return SEDCase(g, (1,) * g.n, (1,) * g.n, i, X, np.zeros_like(X), x=x, y=0.0, gamma=gamma)

    return build()


def _hyp_lsed(c: SEDCase) -> Decision:
    i = c.kappa
    N = block_norms(c.X, c.rows, c.cols)
    D = c.graph.dist
    allowed = c.x * c.gamma ** (D[:, [i]] + D[[i], :])
    v = float(np.max(N - allowed))
    return decide_le(v, 0.0, atol=1e-12 * c.x)


def def_entries() -> list:
    return [
        make("appen:defin:local spatially exponential decaying (L-SED)", "definition",
             "as printed, with the block indices m, n (the name 'n' is also the number of agents)",
             "X_i is (c_i, gamma_i)-L-SED if ||[X_i]_mn|| <= c_i gamma_i^{dist(m, i) + dist(i, n)}",
             [Hypothesis("X is (x, gamma)-L-SED for agent i", _hyp_lsed)],
             "X is then (x, gamma)-SED (by the triangle inequality dist(m, i) + dist(i, n) >= dist(m, n))",
             _lsed_implies_sed, generated=_lsed_cases,
             sides=("the SED constant of the L-SED matrix (block norms, graph distances)", "the L-SED constant x"),
             constant="the constant x"),
    ]


# ---------------------------------------------------------- corollary:projection-SED
def _projection_chain(c) -> Decision:
    s = c.system
    G = c.ev.gradient
    PG = s.project(G, c.r)
    p = s.partition
    D = s.graph.dist
    out = ~s.graph.within(c.r)
    F = block_norms(G, p.u, p.x, ord="fro")
    lhs = float(np.linalg.norm(G - PG, 2))
    s1 = float(F[out].sum())
    rho = c.extra.get("rho", 0.5)
    Cg = _sed_constant(G, s.graph, p.u, p.x, rho)
    Cg_f = float(np.max(np.where(np.isfinite(D), F * rho ** (-np.where(np.isfinite(D), D, 0.0)), 0.0)))
    s2 = float((Cg_f * rho ** np.where(out, D, 0.0))[out].sum())
    nmax = int(out.sum(axis=1).max())
    s3 = s.n * nmax * Cg_f * rho ** c.r
    k = scale()
    return all_of([("||grad - P grad|| <= sum_i sum_{j far} ||[grad]_ij||_F", decide_le(lhs, s1 * k)),
                   ("<= sum_i sum_{j far} C_grad rho^dist(i,j) (C_grad: Frobenius SED constant)", decide_le(s1, s2 * k)),
                   ("<= n max_i |N_{-i}^r| C_grad rho^r", decide_le(s2, s3 * k, spectral_C_grad=Cg))])


def projection_entries() -> list:
    return [
        make("corollary:projection-SED", "corollary", "the proof's chain (N_i^{-r} read as N_{-i}^r, rho = 0.5)",
             "||grad C - P_{M^r}(grad C)|| <= sum_i sum_{j in N_i^{-r}} ||[grad C]_ij||_F <= sum C_grad rho^dist "
             "<= n max_i |N_i^{-r}| C_grad rho^r", [STABLE],
             "every inequality of the chain holds", _projection_chain, paper=paper_cases,
             generated=lambda: cases(max_agents=5, r=(0, 2)),
             sides=("the exact ||grad C - P grad C|| (lqr.evaluate)", "each line's right side (the check's formula)"),
             constant="each line's right side",
             finding="The chain uses the Frobenius block norm while SED is defined with the spectral norm; "
                     "N_i^{-r} is undefined (read as N_{-i}^r); the far agents are at distance > r, not 'at least r'."),
        make("corollary:projection-SED", "corollary", "the bound with M_2 F_2 derived here (netlqr_theory.bounds)",
             "C(K') - C(K^h) <= M_2 F_2(C(K)) rho^r", [STABLE, IN_MR, _AT_K0, _STEPS_STABLE],
             "C(K') - C(K^h) <= the derived M_2 F_2 bound at eta (exact ||grad - P grad||_F reading)", _m2f2,
             paper=lambda: paper_cases(sizes="small", sigma0=0.1),
             generated=lambda: cases(max_agents=4, sigma0=(0.1, 0.5), controller="zero"),
             requires=("netlqr_theory.bounds", "netlqr_theory.localized"),
             sides=("the exact C(K') - C(K^h) (lqr.cost)", "M_2 F_2 derived here (bounds.theorem_constants)"),
             constant="M_2 F_2"),
    ]


def _steps_stable(c) -> Decision:
    from netlqr_theory import lqr

    s = c.system
    G = c.ev.gradient
    ok = lqr.is_stabilizing(s, c.K - PAPER_ETA * s.project(G, c.r)) and lqr.is_stabilizing(s, c.K - PAPER_ETA * G)
    return Decision(ok)


_STEPS_STABLE = Hypothesis("K' and K^h (eta = 0.001, the bounds module's default) are stabilizing", _steps_stable)
_AT_K0 = Hypothesis("K = K(0) (M_2 F_2 is evaluated at K(0))",
                    lambda c: Decision(bool(np.array_equal(c.K, c.system.K0)), None, {}))


def _m2f2(c) -> Decision:
    from netlqr_theory import bounds, lqr

    tc = bounds.theorem_constants(c.system, c.K, r=c.r, kappa=c.kappa, certify=False, optimal=c.opt,
                                  evaluation=c.ev)
    eta = tc.eta
    M2 = tc.M2F2.get("derived_oracle")
    if M2 is None or not math.isfinite(M2.value):
        return Decision(None, None, {}, reason="M_2 F_2 not available")
    s = c.system
    G = c.ev.gradient
    actual = lqr.cost(s, c.K - eta * s.project(G, c.r)) - lqr.cost(s, c.K - eta * G)
    return decide_le(actual, M2.value * scale(), rtol=1e-9, eta=eta)


def entries() -> list:
    return def_entries() + algebra_entries() + projection_entries()


#: Identities of the library with itself, checked in tests/test_proofs_identities.py.
IDENTITIES = {"sed_def": _sed_def}

__all__ = ["entries", "SEDCase", "IDENTITIES"]
