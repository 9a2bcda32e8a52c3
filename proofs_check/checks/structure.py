"""Block structure: ``def:Mr`` in its readings, the model's sparsity claims, products
of structured matrices, the shapes in ``equ:def of K'`` / ``equ:def of K''``."""
from __future__ import annotations

from dataclasses import KW_ONLY, dataclass
from typing import Any

import numpy as np

from netlqr_theory import blocks
from netlqr_theory.graphs import NetworkGraph, line

from ..instances import PAPER_ETA, cases, paper_cases, paper_systems
from ..model import Decision, Hypothesis, Mutant, all_of, decide_close
from ..model import stmt as param
from .common import IN_MR, STABLE, make, rng_for, rng_range


@dataclass(eq=False)
class MatrixCase:
    """Block matrices on a graph: ``X, Y`` drawn in ``M^kappa``, ``Z`` arbitrary (default 0), a scalar
    ``a`` (default 0); keyword-only: a ``name`` (default from the graph), the range ``kappa_y`` of ``Y``
    (default ``kappa``) and the ``inner`` block sizes of a product (default ``cols``)."""

    graph: NetworkGraph
    rows: tuple
    cols: tuple
    kappa: int
    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray | None = None
    a: float = 0.0
    _: KW_ONLY
    name: str | None = None
    kappa_y: int | None = None
    inner: tuple | None = None

    def __post_init__(self) -> None:
        self.name = self.name or f"generated {self.graph.describe()} kappa={self.kappa}"
        self.rows, self.cols, self.kappa = tuple(self.rows), tuple(self.cols), int(self.kappa)
        self.kappa_y = self.kappa if self.kappa_y is None else int(self.kappa_y)
        self.inner = tuple(self.inner) if self.inner is not None else self.cols
        self.X, self.Y = np.asarray(self.X, float), np.asarray(self.Y, float)
        self.Z = np.zeros_like(self.X) if self.Z is None else np.asarray(self.Z, float)
        self.a = float(self.a)

    def describe(self) -> dict:
        return {"name": self.name, "graph": self.graph.describe(), "edges": [list(e) for e in self.graph.edges],
                "rows": list(self.rows), "cols": list(self.cols), "kappa": self.kappa, "kappa_y": self.kappa_y,
                "X": self.X.tolist(), "Y": self.Y.tolist(), "Z": self.Z.tolist(), "a": self.a}


def _matrix_cases(*, square: bool = False, two_ranges: bool = False):
    from hypothesis import strategies as st

    from netlqr_theory import strategies as nst

    @st.composite
    def build(draw):
        g = draw(nst.connected_graphs(min_nodes=2, max_nodes=5))
        dims = st.lists(st.integers(1, 2), min_size=g.n, max_size=g.n)
        rows = tuple(draw(dims))
        cols = rows if square else tuple(draw(dims))
        kx = draw(st.integers(0, 3))
        ky = draw(st.integers(0, 3)) if two_ranges else kx
        X = draw(nst.block_matrices_in_M(g, rows, cols, kappa=kx))
        Y = draw(nst.block_matrices_in_M(g, cols if two_ranges else rows, cols, kappa=ky))
        Z = draw(nst.block_matrices_in_M(g, rows, cols, kappa=g.n))
        a = draw(st.floats(-2, 2))
        return MatrixCase(g, rows, cols, kx, X, Y, Z, a, kappa_y=ky)

    return build()


def _paper_matrix_cases():
    out = []
    for s in paper_systems():
        p = s.partition
        ev_grad = np.ones((s.d_x, s.d_x))
        out.append(MatrixCase(s.graph, p.x, p.x, 2, s.A, s.Q, ev_grad, -0.5, name=f"paper {s.meta['example']}: X=A, Y=Q"))
    return out


# ------------------------------------------------------------------ def:Mr
def _subspace_if(c: MatrixCase) -> Decision:
    g, rows, cols = c.graph, c.rows, c.cols
    k = rng_range("range", c.kappa)
    if k < 0:
        return Decision(not np.any(c.X) and not np.any(c.Y), None, {"kappa": k})
    S = c.X + c.a * c.Y
    PZ = blocks.project(c.Z, g, k, rows, cols)
    inner = float(np.sum((c.Z - PZ) * c.X))
    return all_of([
        ("0 in M^kappa", Decision(blocks.in_M(np.zeros_like(c.X), g, k, rows, cols))),
        ("X + a Y in M^kappa", Decision(blocks.in_M(S, g, k, rows, cols))),
        ("P(P(Z)) = P(Z)", decide_close(blocks.project(PZ, g, k, rows, cols), PZ, rtol=0)),
        ("<Z - P(Z), X> = 0", decide_close(inner, 0.0, atol=1e-12 * (1 + np.abs(c.Z).sum() * np.abs(c.X).max()))),
    ])


def _subspace_iff(c: MatrixCase) -> Decision:
    g, rows, cols, k = c.graph, c.rows, c.cols, c.kappa
    zero = np.zeros_like(c.X)
    return all_of([
        ("0 in M^kappa (iff)", Decision(blocks.in_M_iff(zero, g, k, rows, cols),
                                        detail={"blocks that must be nonzero": int(g.within(k).sum())})),
        ("X - X in M^kappa (iff)", Decision(blocks.in_M_iff(c.X - c.X, g, k, rows, cols))),
    ])


_USES = [  # (where, kappa) every use of M^kappa / N^kappa with a literal range in the paper
    ("B in M^0 (Section III-A)", 0), ("R in M^0 (Section III-A)", 0), ("A in M^2 (Section III-A)", 2),
    ("Q in M^2 (Section III-A)", 2), ("x_i(t+1) depends on N_i = N_i^1 (Section III-A)", 1),
    ("K in M^r, r = 2 (Section V-A)", 2), ("kappa in [2, 3, 5, 10, 20] (Section V-A)", 2),
    ("Lemma SEDplusConn: Y in M^kappa, any kappa >= 0", 0),
]


class Use:
    def __init__(self, where: str, kappa: int) -> None:
        self.name, self.kappa = where, kappa

    def describe(self) -> dict:
        return {"use": self.name, "kappa": self.kappa}


def _domain(u: Use) -> Decision:
    return Decision(u.kappa > 1, float(u.kappa - 1), {"kappa": u.kappa})


def def_Mr_entries() -> list:
    stmt = ("For any integer kappa > 1 and an n-by-n block matrix M, M^kappa = {M : [M]_ij = 0 i.f.f. "
            "dist(i, j) > kappa}; M_i^kappa likewise for one block row.")
    return [
        make("def:Mr", "definition", "'if' reading: [M]_ij = 0 whenever dist(i, j) > kappa", stmt, [],
             "M^kappa is a linear subspace (contains 0, closed under X + aY) and P_{M^kappa} (zeroing the far "
             "blocks) is its Frobenius-orthogonal projection, as equ:def of K' uses it", _subspace_if,
             paper=_paper_matrix_cases, generated=_matrix_cases,
             sides=("block norms of X + aY, P(P(Z)) and <Z - P(Z), X> (numpy on the matrices)",
                    "the definition's zero pattern dist(i, j) > kappa (graph distances, blocks.in_M)"),
             mutants=[Mutant("M^kappa read as M^{kappa-1} (one hop less)", {"range": -1})]),
        make("def:Mr", "definition", "'iff' reading, literally: [M]_ij = 0 exactly when dist(i, j) > kappa", stmt, [],
             "M^kappa is a subspace (equ:def of K' projects onto 'the sub-space M^r'): 0 is a member and "
             "X - X is a member", _subspace_iff, paper=_paper_matrix_cases, generated=_matrix_cases,
             sides=("the zero matrix and X - X (numpy)", "the 'iff' zero pattern (graph distances, blocks.in_M_iff)"),
             finding="In the literal 'iff' reading M^kappa is not a subspace: the zero matrix is not a member "
                     "(its near blocks are zero), so the projection P_{M^r} of equ:def of K' is undefined; "
                     "only the 'if' reading makes the paper's argument work."),
        make("def:Mr", "definition", "domain as printed: the definition covers only integer kappa > 1", stmt, [],
             "every literal range at which the paper uses M^kappa or N^kappa is inside the definition's domain "
             "kappa > 1", _domain, explicit=lambda: [Use(w, k) for w, k in _USES],
             sides=("every literal range the paper uses M^kappa with (the paper's text)", "the printed domain kappa > 1"),
             finding="The definition (and N_i^kappa in the notation section) is stated for integer kappa > 1, but "
                     "the paper uses M^0 (B, R) and N_i^1 (the dynamics): those uses are outside the defined "
                     "range; the natural extension to kappa >= 0 is what the library implements."),
    ]


# ------------------------------------------------------- setup:structure
def _model(c) -> Decision:
    s, p, g = c.system, c.system.partition, c.system.graph
    near = g.within(1)
    parts = [("A in M^1 (x_i(t+1) depends on x_{N_i})", Decision(blocks.in_M(s.A, g, 1, p.x, p.x))),
             ("B in M^0 (x_i(t+1) depends on u_i only)", Decision(blocks.in_M(s.B, g, 0, p.x, p.u)))]
    ok_q = all(bool(((blocks.block_norms(Qi, p.x, p.x) > 0) & ~(near[i][:, None] & near[i][None, :])).sum() == 0)
               for i, Qi in enumerate(s.local_Q))
    def r_ok(i: int, Ri: np.ndarray) -> bool:
        bn = blocks.block_norms(Ri, p.u, p.u).copy()
        bn[i, i] = 0.0
        return bool((bn > 0).sum() == 0)

    ok_r = all(r_ok(i, Ri) for i, Ri in enumerate(s.local_R))
    parts.append(("each Q_i supported on N_i x N_i", Decision(ok_q)))
    parts.append(("each R_i supported on block (i, i)", Decision(ok_r)))
    return all_of(parts)


MODEL = Hypothesis("the model of Section III-A: x_i(t+1) = A_i x_{N_i} + B_i u_i + w_i, c_i depends on x_{N_i}, u_i",
                   _model)


def _member_at(member, X, g, k, rows, cols) -> bool:
    """``member(X, ..., k, ...)``, with ``M^k = {0}`` for a negative range (a mutant lowers ranges by one)."""
    if k < 0:
        return not np.any(np.asarray(X))
    return member(X, g, k, rows, cols)


def _structure(member) -> Any:
    def test(c) -> Decision:
        s, p, g = c.system, c.system.partition, c.system.graph
        return all_of([(f"{nm} in M^{k}", Decision(bool(_member_at(member, X, g, k, rw, cl))))
                       for nm, X, k, rw, cl in (("A", s.A, rng_range("range_A", 2), p.x, p.x),
                                                ("Q", s.Q, rng_range("range_Q", 2), p.x, p.x),
                                                ("B", s.B, 0, p.x, p.u), ("R", s.R, 0, p.u, p.u))])
    return test


def _tight(c) -> Decision:
    s, p, g = c.system, c.system.partition, c.system.graph
    rA = blocks.min_range(s.A, g, p.x, p.x)
    rQ = blocks.min_range(s.Q, g, p.x, p.x)
    return all_of([("smallest range of A is 2", Decision(rA == 2, rA - 2, {"min_range(A)": rA})),
                   ("smallest range of Q is at most 2", Decision(rQ <= 2, 2 - rQ, {"min_range(Q)": rQ}))])


def _struct_cases():
    return cases(r=(0, 1), kappa=(0, 0), max_agents=5)


def structure_entries() -> list:
    stmt = "It is direct to see that A, B, Q, R and K are n-by-n block matrices and A, Q in M^2, B, R in M^0."
    return [
        make("setup:structure", "setup", "'if' reading of def:Mr", stmt, [MODEL],
             "A in M^2, Q in M^2, B in M^0, R in M^0", _structure(blocks.in_M),
             paper=paper_cases, generated=_struct_cases,
             sides=("the block norms of the system's A, B, Q, R (numpy)",
                    "the ranges the paper states (graph distances, blocks.in_M)"),
             mutants=[Mutant("Q in M^1 (Q's range printed one hop less)", {"range_Q": -1}),
                      Mutant("A in M^0 (A's range printed two hops less)", {"range_A": -2})]),
        make("setup:structure", "setup", "'iff' reading of def:Mr", stmt, [MODEL],
             "A in M^2, Q in M^2, B in M^0, R in M^0 with every block inside the range nonzero",
             _structure(blocks.in_M_iff), paper=paper_cases, generated=_struct_cases,
             sides=("the block norms of the system's A, B, Q, R (numpy)",
                    "the 'iff' zero pattern (graph distances, blocks.in_M_iff)"),
             finding="In the 'iff' reading A in M^2 is false whenever two agents are 2 hops apart: the dynamics "
                     "make those blocks of A zero."),
    ]


# ------------------------------------------------- local costs, factorization
def _local_costs(c) -> Decision:
    s = c.system
    loc = c.local
    n = s.n if param("average", True) else 1       # mutant: the sum, not the average
    return all_of([
        ("Q = (1/n) sum Q_i", decide_close(sum(s.local_Q) / n, s.Q, rtol=1e-12)),
        ("R = (1/n) sum R_i", decide_close(sum(s.local_R) / n, s.R, rtol=1e-12)),
        ("C(K) = (1/n) sum C_i(K)", decide_close(float(np.sum(loc.costs)) / n, c.ev.cost, rtol=1e-9)),
    ])


def _factorization(c) -> Decision:
    s, p = c.system, c.system.partition
    rng = rng_for("factorization", s.n, c.r)
    x = rng.standard_normal(s.d_x)
    u = rng.standard_normal(s.d_u)
    sig = s.sigma0

    def logpdf(v, mean):
        k = v.size
        return float(-0.5 * np.sum((v - mean) ** 2) / sig ** 2 - k * np.log(sig) - 0.5 * k * np.log(2 * np.pi))

    glob = logpdf(u, -c.K @ x)
    loc = 0.0
    rr = rng_range("range", c.r)
    for i in range(s.n):
        cols = p.x_index(s.graph.neighbourhood(i, rr) if rr >= 0 else [])
        Ki = c.K[p.u_slice(i)][:, cols]
        loc += logpdf(u[p.u_slice(i)], -Ki @ x[cols])
    return decide_close(glob, loc, rtol=1e-12, atol=1e-12)


def _sigma_positive(c) -> Decision:
    return Decision(c.system.sigma0 > 0, c.system.sigma0, {"sigma0": c.system.sigma0})


SIGMA_POS = Hypothesis("sigma0 > 0 (the policy is a nondegenerate Gaussian)", _sigma_positive)


def _centralized(c) -> Decision:
    g = c.system.graph
    m = c.system.mask(g.diameter)
    return Decision(bool(m.all()), float(m.mean()) - 1.0, {"diameter": g.diameter, "fraction free": float(m.mean())})


def _connected(c) -> Decision:
    return Decision(c.system.graph.is_connected)


def setup_entries() -> list:
    return [
        make("setup:local-costs", "setup", "as printed", "c(t) = (1/n) sum_i c_i(t), hence Q = (1/n) sum Q_i, "
             "R = (1/n) sum R_i and C(K) = (1/n) sum_i C_i(K)", [STABLE],
             "Q, R and C(K) are the averages of their local counterparts", _local_costs,
             paper=lambda: paper_cases(sizes="small"), generated=lambda: cases(max_agents=4),
             sides=("the global Q, R and the exact cost (lqr.evaluate)",
                    "the agents' local Q_i, R_i and local costs (lqr.local_evaluation)"),
             mutants=[Mutant("the sum of the local quantities, not their average (1/n dropped)", {"average": False})]),
        make("setup:policy-factorization", "setup", "as printed, for K in M^r",
             "pi_K(u | x) = prod_i pi_{K_i}(u_i | x_{N_i^r}) with K_i the i-th block row restricted to N_i^r",
             [IN_MR, SIGMA_POS], "the Gaussian log-densities agree", _factorization,
             paper=paper_cases, generated=lambda: cases(sigma0=(0.05, 0.5), max_agents=4),
             sides=("the global Gaussian log-density of u given x (numpy)",
                    "the sum of the agents' log-densities on N_i^r (graph.neighbourhood)"),
             mutants=[Mutant("each agent reads N_i^{r-1} (one hop less)", {"range": -1})]),
    ]


# -------------------------------------------- appen:lem:ConnplusConnandConntimesConn
def _hyp_members(member) -> list:
    def tx(c):
        return Decision(bool(member(c.X, c.graph, c.kappa, c.rows, c.inner)))

    def ty(c):
        return Decision(bool(member(c.Y, c.graph, c.kappa_y, c.inner, c.cols)))

    return [Hypothesis("X in M^{kappa_x}", tx), Hypothesis("Y in M^{kappa_y}", ty)]


def _product_member(member):
    def test(c) -> Decision:
        P = c.X @ c.Y
        k = c.kappa + c.kappa_y
        ok = bool(_member_at(member, P, c.graph, k + int(param("range", 0)), c.rows, c.cols))
        far = blocks.min_range(P, c.graph, c.rows, c.cols)
        return Decision(ok, None, {"kappa_x + kappa_y": k, "largest distance of a nonzero block of XY": far})
    return test


def _conn_cases():
    from hypothesis import strategies as st

    from netlqr_theory import strategies as nst

    @st.composite
    def build(draw):
        g = draw(nst.connected_graphs(min_nodes=2, max_nodes=5))
        dims = st.lists(st.integers(1, 2), min_size=g.n, max_size=g.n)
        rows, inner, cols = tuple(draw(dims)), tuple(draw(dims)), tuple(draw(dims))
        kx, ky = draw(st.integers(0, 2)), draw(st.integers(0, 2))
        sparse_vals = st.sampled_from([-1.0, 1.0, 0.5, 2.0])
        X = np.where(blocks.mask(g, kx, rows, inner), np.array(draw(st.lists(sparse_vals, min_size=sum(rows) * sum(inner),
                                                                             max_size=sum(rows) * sum(inner)))
                                                               ).reshape(sum(rows), sum(inner)), 0.0)
        Y = np.where(blocks.mask(g, ky, inner, cols), np.array(draw(st.lists(sparse_vals, min_size=sum(inner) * sum(cols),
                                                                             max_size=sum(inner) * sum(cols)))
                                                               ).reshape(sum(inner), sum(cols)), 0.0)
        return MatrixCase(g, rows, cols, kx, X, Y, np.zeros((sum(rows), sum(cols))), 0.0, kappa_y=ky, inner=inner)

    return build()


def _cancel_case() -> MatrixCase:
    X = np.array([[1.0, 1.0], [1.0, -1.0]])
    return MatrixCase(line(2), (1, 1), (1, 1), 1, X, X, np.zeros((2, 2)), 0.0, name="line(2), X = Y = [[1, 1], [1, -1]]")


def _paper_conn():
    out = []
    for s in paper_systems("small"):
        p = s.partition
        out.append(MatrixCase(s.graph, p.x, p.x, 1, s.A, s.Q, np.zeros_like(s.A), 0.0, kappa_y=2,
                              name=f"paper {s.meta['example']} (n={s.n}): X = A, Y = Q"))
    return out


def conn_entries() -> list:
    stmt = ("Suppose X in M^{kappa_x} with max_ij ||[X]_ij|| = xbar, Y in M^{kappa_y} with max_ij ||[Y]_ij|| = ybar; "
            "then XY in M^{kappa_x + kappa_y}.")
    return [
        make("appen:lem:ConnplusConnandConntimesConn", "lemma", "'if' reading of def:Mr", stmt,
             _hyp_members(blocks.in_M), "XY in M^{kappa_x + kappa_y}", _product_member(blocks.in_M),
             paper=_paper_conn, generated=_conn_cases,
             sides=("the block pattern of the product XY (numpy)", "the range kappa_x + kappa_y (graph distances)"),
             mutants=[Mutant("XY in M^{kappa_x + kappa_y - 1}", {"range": -1})]),
        make("appen:lem:ConnplusConnandConntimesConn", "lemma", "'iff' reading of def:Mr", stmt,
             _hyp_members(blocks.in_M_iff), "XY in M^{kappa_x + kappa_y} ('iff': every block within range nonzero)",
             _product_member(blocks.in_M_iff), explicit=lambda: [_cancel_case()], generated=_conn_cases,
             sides=("the block pattern of the product XY (numpy)", "the 'iff' pattern of range kappa_x + kappa_y"),
             finding="With the 'iff' reading the lemma is false: products can cancel a block within range."),
    ]


# ---------------------------------------------------- equ:def of K', K''
def _kprime(c) -> Decision:
    s = c.system
    G = c.ev.gradient
    PG = s.project(G, c.r)
    eta = c.eta if c.eta is not None else PAPER_ETA
    K1 = c.K - eta * PG
    D = rng_for("kprime", s.n).standard_normal(G.shape) * s.mask(c.r)
    return all_of([("K' in M^r", Decision(bool(np.all(np.where(s.mask(c.r), 0.0, K1) == 0)))),
                   ("<grad C - P(grad C), D> = 0 for D in M^r", decide_close(float(np.sum((G - PG) * D)), 0.0,
                                                                             atol=1e-12 * (1 + np.abs(G).sum())))])


def _shapes_printed(c) -> Decision:
    p = c.system.partition
    free = int(c.system.mask(c.r).sum())
    printed = int(sum(p.u[i] * p.x[i] for i in range(p.n)))
    return Decision(free == printed, float(printed - free),
                    {"free entries of M^r": free, "entries of the printed blocks K_i'' in R^{d_u^i x d_x^i}": printed})


def _shapes_local(c) -> Decision:
    p, g = c.system.partition, c.system.graph
    free = int(c.system.mask(c.r).sum())
    rr = c.r
    local = int(sum(p.u[i] * int(sum(p.x[j] for j in (g.neighbourhood(i, rr) if rr >= 0 else ()))) for i in range(p.n)))
    return Decision(free == local, float(local - free), {"free entries of M^r": free,
                                                         "entries of K_i in R^{d_u^i x sum_{N_i^r} d_x^j}": local})


def kdef_entries() -> list:
    return [
        make("equ:def of K''", "definition", "as printed: the blocks K_i'' in R^{d_u^i x d_x^i}",
             "K_i'' = K_i - eta hat h_i(K); K'' in R^{d_u x d_x} cap M^r consists of all K_i'' in R^{d_u^i x d_x^i}", [],
             "matrices of the printed shapes fill exactly the free entries of M^r", _shapes_printed,
             paper=paper_cases, generated=lambda: cases(r=(1, 2), max_agents=4),
             sides=("the free entries of M^r (system.mask)", "the entries of the printed block shapes (the partition)"),
             finding="The printed block shape d_u^i x d_x^i only fits M^0; an agent acting on its r-hop "
                     "neighbourhood needs K_i in R^{d_u^i x sum_{j in N_i^r} d_x^j} (as in Section III-A)."),
    ]


def entries() -> list:
    return def_Mr_entries() + structure_entries() + setup_entries() + conn_entries() + kdef_entries()


#: Identities of the library with itself (both sides one code path), checked in tests/test_proofs_identities.py.
IDENTITIES = {"kprime": _kprime, "shapes_local": _shapes_local, "centralized": _centralized}

__all__ = ["entries", "MatrixCase", "IDENTITIES"]
