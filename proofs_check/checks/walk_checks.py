"""Walks (Appendix A) and the walk-count table ``tab:theoretical_bound`` (Section V-B),
with the exact counts of :mod:`netlqr_theory.walks` and the certified comparisons of
:mod:`netlqr_theory.walks.check`."""
from __future__ import annotations

import math

import numpy as np

from netlqr_theory.graphs import NetworkGraph, cycle, grid, line, tree

from ..instances import cases
from ..model import Decision, Hypothesis, Mutant, all_of, decide_le, scale
from ..model import stmt as param
from .common import IN_MR, STABLE, make, rng_range

WALKS = ("netlqr_theory.walks", "netlqr_theory.walks.check")


class GraphCase:
    """A graph with the walk range ``r`` and the ranges of ``t`` and ``kappa`` checked."""

    def __init__(self, graph: NetworkGraph, *, r: int = 1, tmax: int = 20, kappamax: int = 20, name: str | None = None):
        self.graph, self.r, self.tmax, self.kappamax = graph, int(r), int(tmax), int(kappamax)
        self.name = name or f"{graph.describe()} r={r}"

    def describe(self) -> dict:
        return {"name": self.name, "graph": self.graph.describe(), "n": self.graph.n, "r": self.r,
                "t": [1, self.tmax], "kappa": [0, self.kappamax]}


PAPER_GRAPHS = {"line": [line(99)], "cycle": [cycle(99)], "tree": [tree(2, 6)], "grid": [grid(11, 11), grid(21, 21)]}


#: The ranges r the table is checked at: 1, 2, 3 and the experiments' r (Section V-A: r = 2 and the sweep
#: r in [2, 3, 5, 10, 20]).
TABLE_R = (1, 2, 3, 5, 10, 20)


def _family_graphs(family: str, r: int = 1):
    from hypothesis import strategies as st

    if family == "line":
        g = st.integers(2, 40).map(line)
    elif family == "cycle":
        g = st.integers(3, 40).map(cycle)
    elif family == "tree":
        g = st.tuples(st.integers(2, 6), st.integers(1, 3)).map(lambda fd: tree(*fd))
    else:
        g = st.tuples(st.integers(2, 7), st.integers(2, 7)).map(lambda rc: grid(*rc))
    return g.map(lambda gr: GraphCase(gr, r=r, tmax=12, kappamax=12 * r))


def _table_check(family: str, reading: str, pairs: str):
    def test(c: GraphCase) -> Decision:
        from netlqr_theory import walks as wb

        import sympy as sp

        C, D, rho = wb.paper_row(family).constants(reading)
        # a mutated statement: C scaled (exactly, as a rational), rho^kappa moved to rho^(kappa + e)
        C = C * sp.Rational(str(scale())) * rho ** int(param("exponent", 0))
        D = D * sp.Rational(str(param("D_factor", 1.0)))
        res = wb.check_bound(c.graph, c.r, C, D, rho, tmax=c.tmax, kappamax=min(c.kappamax, int(c.graph.diameter)),
                             pairs=pairs, tmin=1)
        d = {"tightness": res.tightness, "tightness_at": res.tightness_at, "n_checked": res.n_checked,
             "pairs": pairs, "constants": [str(C), str(D), str(rho)]}
        if res.verdict == "holds":
            return Decision(True, (res.tightness - 1) if res.tightness is not None else None, d)
        if res.verdict == "violated":
            d["witness"] = res.violations[0]
            d["violated_cells"] = len(res.violations)
            return Decision(False, (res.tightness - 1) if res.tightness is not None else None, d)
        return Decision(None, None, d, reason=f"walks.check_bound: {res.verdict}")
    return test


_ROWS = [("line", "printed", "Line: e [(3e/2)^{3/2}]^t [e^{-1/2}]^kappa; C = e, D = (3e/2)^{3/2}, rho = e^{-1/2}"),
         ("cycle", "bound", "Cycle, Bound column: (e/2n) (3e^2/2)^t e^{-kappa} (rho = e^{-1})"),
         ("cycle", "columns", "Cycle, C/D/rho columns: C = e/(2n), D = 3e^2/2, rho = e^{-1/2}"),
         ("tree", "printed", "f-ary tree: (2 e^2 f^{1/2})^t (e^{-1} f^{-1/2})^kappa; C = 1"),
         ("grid", "printed", "4-regular grid: (e/2) (5e^2/2)^t (e^{-1})^kappa")]

_CYCLE = ("The Cycle row is internally inconsistent: its Bound column has e^{-kappa} (rho = e^{-1}) while its rho "
          "column says e^{-1/2}; and C = e/(2n) shrinks with n while a walk along the geodesic always exists, so the "
          "bound fails at t = kappa on large cycles.")


def _use(r: int) -> str:
    """What a verdict at range r does to the paper's use of the table."""
    if r == 1:
        return "r = 1: walks of G itself (the table's derivation)"
    if r == 2:
        return "r = 2: the paper's own control range (Section V-A), where Lemma 2 is applied to the experiments"
    if r in (3, 5, 10, 20):
        return f"r = {r}: a range of the paper's r sweep [2, 3, 5, 10, 20] (the gap figure)"
    return f"r = {r}"


def table_entries() -> list:
    out = []
    for family, reading, text in _ROWS:
        # "for kappa-hop neighbours i, j" is read as dist(i, j) = kappa: pairs within kappa hops fail at small t
        # by construction (a reading the paper does not intend; docs/proofs_changes.md)
        for r in TABLE_R:
            finding = _CYCLE if family == "cycle" else (
                "" if r == 1 else f"Lemma 2 needs |W^t_(i->j)(r)| for K in M^r; {_use(r)}.")
            out.append(make(
                "tab:theoretical_bound", "table", f"{family} row ({reading}), pairs at distance exactly kappa, "
                f"r = {r}, t >= 1",
                f"|W^t_(i->j)(r)| <= C D^t rho^kappa for kappa-hop neighbours i, j: {text}", [],
                f"every exact walk count of G({r}) is within the bound (t = 1..20 and every kappa a walk can reach, "
                f"up to min(20 r, diameter); generated members of the family, f-ary trees with f up to 6: t <= 12)",
                _table_check(family, reading, "dist==kappa"),
                paper=lambda family=family, r=r: [GraphCase(g, r=r, kappamax=20 * r, name=f"paper {g.describe()} r={r}")
                                                  for g in PAPER_GRAPHS[family]],
                generated=lambda family=family, r=r: _family_graphs(family, r), requires=WALKS, finding=finding,
                explicit=(lambda r=r: [GraphCase(tree(5, 2), r=r, kappamax=20 * r, name=f"tree(5, 2) r={r}")])
                if family == "tree" else None,
                sides=(f"exact integer walk counts of G({r}) (walks.check_bound)", "the table's row C D^t rho^kappa "
                       "(walks.paper_row, exact sympy constants)"),
                constant="the row's C",
                mutants=[Mutant("rho^kappa moved to rho^(kappa+1)", {"exponent": 1}),
                         Mutant("D halved", {"D_factor": 0.5})]))
    return out


# -------------------------------------------------------------- walk definitions
def _literal_walks(c: GraphCase) -> Decision:
    """As printed (no adjacency between consecutive nodes): every sequence i, n_1, ..., n_{t-1}, j is a walk."""
    n = c.graph.n
    t = 3
    counts = {int(d): n ** (t - 1) for d in np.unique(c.graph.dist[0][np.isfinite(c.graph.dist[0])])}
    dists = sorted(counts)
    far, near = dists[-1], dists[0]
    decreasing = counts[far] < counts[near]
    return Decision(decreasing, None, {"t": t, "count by dist(0, j)": counts,
                                       "why": "the count n^{t-1} does not depend on the distance"})


def _adjacent_walks(c: GraphCase) -> Decision:
    from netlqr_theory import walks

    g = c.graph
    parts = []
    for t in (1, 2, 3, 4):
        counts = walks.walk_counts_from(g, c.r, t, 0)
        bad = [j for j in range(g.n) if g.dist[0, j] > t * rng_range("range", c.r) and counts[j] != 0]
        parts.append((f"t = {t}: no walk from 0 to nodes farther than t r", Decision(not bad, None,
                                                                                      {"offending": bad[:3]})))
    return all_of(parts)


def _monotone_walks(c: GraphCase) -> Decision:
    from netlqr_theory import walks

    g = c.graph
    for t in (1, 2, 3, 4):
        counts = walks.walk_counts_from(g, c.r, t, 0)
        by = {}
        for j in range(g.n):
            d = int(g.dist[0, j])
            by[d] = max(by.get(d, 0), int(counts[j]))
        ds = sorted(by)
        for a, b in zip(ds, ds[1:]):
            if by[b] > by[a]:
                return Decision(False, None, {"t": t, "max count by distance": by,
                                              "increase": {"from": a, "to": b}})
    return Decision(True, None, {})


def _graph_cases():
    from hypothesis import strategies as st

    from netlqr_theory import strategies as nst

    return st.tuples(nst.connected_graphs(min_nodes=2, max_nodes=8), st.integers(1, 2)).map(
        lambda gr: GraphCase(gr[0], r=gr[1], tmax=4, kappamax=4))


def _walk_expansion(self_loops: bool):
    """||[(A - BK)^t]_ij|| <= |W^t_{i->j}| overline[A - BK]^t, the bound Lemma 2's argument needs (derived here)."""
    def test(c) -> Decision:
        from netlqr_theory import walks
        from netlqr_theory.blocks import block_norms

        s = c.system
        F = s.A - s.B @ c.K
        rr = max(1, c.r)
        p = s.partition
        ov = float(block_norms(F, p.x, p.x).max())
        Ft = np.eye(s.d_x)
        parts = []
        mats = [walks.walk_count_matrix(s.graph, rr, k) for k in range(0, 5)]
        for t in range(1, 5):
            Ft = Ft @ F
            N = block_norms(Ft, p.x, p.x)
            if self_loops:   # walks in G(r) with a loop at every node: sum_k binom(t, k) W^k
                W = np.array([[sum(math.comb(t, k) * int(mats[k][i, j]) for k in range(t + 1)) for j in range(s.n)]
                              for i in range(s.n)], dtype=float)
            else:
                W = np.array([[int(mats[t][i, j]) for j in range(s.n)] for i in range(s.n)], dtype=float)
            worst = float(np.max(N - W * ov ** t * scale()))
            parts.append((f"t = {t}", decide_le(worst, 0.0, atol=1e-12 * max(1.0, ov ** t))))
        return all_of(parts)
    return test


def walk_def_entries() -> list:
    stmt_w = "i -> n_1 -> n_2 -> ... -> n_{t-1} -> j is a walk of length t from i to j, where n_1, ..., n_{t-1} in N"
    stmt_g = "G(r) = (N, E(r)): in G(r), agent i is connected to all its r-hop neighbours defined in G"
    claim = ("'with a fixed t, the number of the available walks |W^t_{i->j}| is supposed to decrease "
             "exponentially with the growth of the distance kappa between i and j' (Section IV-E)")
    return [
        make("definition:walk", "definition", "as printed: consecutive nodes need not be adjacent", stmt_w, [],
             "the walk count decreases with the distance (the use in Section IV-E)", _literal_walks,
             generated=_graph_cases, explicit=lambda: [GraphCase(line(4), name="line(4)")],
             sides=("the number of node sequences of length t (n^{t-1})", "a count decreasing with the distance"),
             finding="As printed a walk is any sequence of nodes (no edge between consecutive nodes is required), "
                     "so |W^t| = n^{t-1} for every pair: it cannot decay with the distance. Adjacency in G(r) is "
                     "what appen:def:walk number implies."),
        make("definition:walk", "definition", "consecutive nodes adjacent in G(r)", stmt_w, [],
             "no walk of length t joins nodes farther apart than t r", _adjacent_walks, generated=_graph_cases,
             requires=WALKS, sides=("exact walk counts of G(r) (walks.walk_counts_from, powers of the adjacency)",
                                    "breadth-first distances (graph.dist)"),
             mutants=[Mutant("no walk joins nodes farther apart than t (r - 1)", {"range": -1})]),
        make("definition:walk", "definition", "consecutive nodes adjacent in G(r); 'decrease with the distance' read as "
             "monotone", stmt_w + "; " + claim, [], "for fixed t the largest count at distance d does not increase "
             "with d", _monotone_walks, generated=_graph_cases, explicit=lambda: [GraphCase(line(5), name="line(5)")],
             requires=WALKS, sides=("exact walk counts by distance (walks.walk_counts_from)", "monotone in the distance"),
             finding="On bipartite graphs (lines, even cycles, trees, grids) walks of length t only join nodes at "
                     "distances of the parity of t, so the counts are not monotone in the distance: the decrease "
                     "holds only for an upper envelope."),
        make("appen:def:walk number", "definition", "walks in G(r) without self-loops (1 <= dist <= r), as implemented",
             "W^t_{i->j}(r) contains all the walks from i to j with length t in the graph E(r)", [STABLE, IN_MR],
             "||[(A - BK)^t]_ij|| <= |W^t_{i->j}(max(1, r))| overline[A - BK]^t (the bound Lemma 2 rests on)",
             _walk_expansion(False), paper=lambda: [], generated=lambda: cases(max_agents=5, r=(1, 2)),
             requires=WALKS, sides=("the block norms of (A - BK)^t (numpy)", "walk counts without loops times "
                                    "overline[A - BK]^t (walks.walk_count_matrix)"),
             finding="Without self-loops the walk count misses the diagonal blocks of A - BK (a step that stays at "
                     "an agent): already at t = 1, [A - BK]_ii != 0 while W^1_{i->i} = 0. The expanded graph must "
                     "include i in its own neighbourhood (N_i^r contains i) for the walk expansion to bound the powers."),
        make("definition:expanded-graph", "definition", "with a self-loop at every agent (N_i^r includes i)", stmt_g,
             [STABLE, IN_MR], "||[(A - BK)^t]_ij|| <= |W^t_{i->j}(max(1, r))| overline[A - BK]^t with loops",
             _walk_expansion(True), generated=lambda: cases(max_agents=5, r=(1, 2)), requires=WALKS,
             sides=("the block norms of (A - BK)^t (numpy)", "walk counts with loops times overline[A - BK]^t "
                    "(walks.walk_count_matrix)"), constant="the walk bound"),
        make("definition:expanded-graph", "definition", "without self-loops (1 <= dist <= r)", stmt_g,
             [STABLE, IN_MR], "||[(A - BK)^t]_ij|| <= |W^t_{i->j}(max(1, r))| overline[A - BK]^t",
             _walk_expansion(False), generated=lambda: cases(max_agents=5, r=(1, 2)), requires=WALKS,
             sides=("the block norms of (A - BK)^t (numpy)", "walk counts without loops times overline[A - BK]^t "
                    "(walks.walk_count_matrix)")),
    ]


def entries() -> list:
    return table_entries() + walk_def_entries()


__all__ = ["entries", "GraphCase"]
_ = Hypothesis
