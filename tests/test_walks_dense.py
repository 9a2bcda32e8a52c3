"""Dense G(r) (complement products), limb-wise maxima and violating-pair counts, source blocks:
all against exact fmpz_mat powers of the adjacency of G(r)."""
from fractions import Fraction

import flint
import networkx as nx
import numpy as np
import pytest

from netlqr_theory.graphs import as_graph, cycle, grid, line, tree
from netlqr_theory.walks import check as walk_check
from netlqr_theory.walks import check_bound, iter_walk_counts, tightest, walk_profile
from netlqr_theory.walks.counts import limbs_needed, product_plan, work_per_source


def adjacency(g, r):
    D = g.dist
    return ((D >= 1) & (D <= r)).astype(int)


def exact_powers(g, r, tmax):
    A = flint.fmpz_mat(adjacency(g, r).tolist())
    P = flint.fmpz_mat(g.n, g.n, [int(i == j) for i in range(g.n) for j in range(g.n)])
    out = [P]
    for _ in range(tmax):
        P = P * A
        out.append(P)
    return [[[int(M[i, j]) for j in range(g.n)] for i in range(g.n)] for M in out]


def reference_profile(g, r, tmax, kmax):
    """Per (t, d): the largest count over pairs at distance d, and the first (i, j) in row-major order."""
    mats = exact_powers(g, r, tmax)
    counts, wit = [], []
    for M in mats:
        rc, rw = [], []
        for d in range(kmax + 1):
            best, at = 0, None
            for i in range(g.n):
                for j in range(g.n):
                    if g.dist[i, j] == d and (at is None or M[i][j] > best):
                        best, at = M[i][j], (i, j)
            rc.append(best)
            rw.append(at)
        counts.append(tuple(rc))
        wit.append(tuple(rw))
    return tuple(counts), tuple(wit), mats


def two_components():
    return as_graph(nx.disjoint_union(nx.path_graph(2), nx.cycle_graph(9)))


CASES = [  # (graph, r, expected plan)
    (grid(4, 5), 7, "complement"),     # r = diameter: complete
    (grid(4, 5), 5, "complement"),     # complement with missing pairs
    (grid(4, 5), 2, "sparse"),
    (cycle(9), 4, "complement"),
    (line(7), 6, "complement"),
    (tree(2, 3), 5, "complement"),
    (two_components(), 4, "complement"),   # complete on each component, nothing across
    (two_components(), 1, "sparse"),
]


@pytest.mark.parametrize("g,r,kind", CASES)
def test_counts_match_exact_powers(g, r, kind):
    assert product_plan(g, r).kind == kind
    tmax = 18
    mats = exact_powers(g, r, tmax)
    limbs = 1
    for w in iter_walk_counts(g, r, tmax):
        assert w.to_object_array().tolist() == mats[w.t]
        limbs = max(limbs, w.limbs.shape[1])
    src = [g.n - 1, 0, 2]
    for w in iter_walk_counts(g, r, tmax, sources=src, tmin=5):
        for c, s in enumerate(src):
            assert w.column(c) == [mats[w.t][i][s] for i in range(g.n)]
    if kind == "complement" and g.n >= 20:
        assert limbs >= 2               # the counts pass one limb: carries are exercised


@pytest.mark.parametrize("g,r,kind", CASES)
@pytest.mark.parametrize("block", [None, 3])
def test_profile_and_violating_pairs_match_reference(g, r, kind, block, monkeypatch):
    if block is not None:        # tiny source blocks: every block boundary is crossed
        monkeypatch.setattr(walk_check, "_BLOCK_ELEMENTS", block * g.n * limbs_needed(g, r, 14))
        walk_check._distance_profile.cache_clear()
        walk_check._violation_memo.cache_clear()
        assert len(walk_check._source_blocks(g, r, 14)) > 1
    tmax, kmax = 14, 4
    counts, wit, mats = reference_profile(g, r, tmax, kmax)
    prof = walk_profile(g, r, tmax=tmax, kappamax=kmax)
    assert prof.counts == counts and prof.witness == wit
    for pairs in ("dist==kappa", "dist<=kappa"):
        near = (lambda d, k: d == k) if pairs == "dist==kappa" else (lambda d, k: d <= k)
        low = walk_profile(g, r, tmax=tmax, kappamax=kmax, pairs=pairs).minima
        assert low == tuple(tuple(min((M[i][j] for i in range(g.n) for j in range(g.n) if near(g.dist[i, j], k)),
                                      default=None) for k in range(kmax + 1)) for M in mats)
    shortcut = passes = 0
    # a bound violated almost everywhere: every violating pair is counted exactly
    C, D, rho = Fraction(1), Fraction(3, 2), Fraction(1, 2)
    for pairs in ("dist==kappa", "dist<=kappa"):
        res = check_bound(g, r, C, D, rho, tmax=tmax, kappamax=kmax, pairs=pairs)
        assert res.verdict == "violated"
        for v in res.violations:
            t, k, fl = v["t"], v["kappa"], v["floor"]
            assert fl == (C * D ** t * rho ** k).__floor__()
            near = (lambda d: d == k) if pairs == "dist==kappa" else (lambda d: d <= k)
            n_ref = sum(1 for i in range(g.n) for j in range(g.n) if near(g.dist[i, j]) and mats[t][i][j] > fl)
            assert v["n_pairs"] == n_ref
            every = n_ref == sum(1 for i in range(g.n) for j in range(g.n) if near(g.dist[i, j]))
            shortcut, passes = shortcut + every, passes + (not every)
    assert shortcut and passes        # both routes: every pair (from the minima) and the counting pass
    walk_check._distance_profile.cache_clear()
    walk_check._violation_memo.cache_clear()


def test_count_above_decides_at_limb_boundaries():
    bits = 5
    values = [0, 31, 32, 33, 1023, 1024, 1025, 32 * 32 * 7 + 3]
    L = 3
    X = np.array([[[(v >> (bits * k)) & 31] for v in values] for k in range(L)], dtype=np.int64)  # (L, n, 1)
    idx = np.arange(len(values))
    for thr in [0, 30, 31, 32, 33, 1023, 1024, 1025, 7170, 7171, 2**15 - 1, 2**15, 2**40]:
        assert walk_check._count_above(X, idx, bits, thr) == sum(v > thr for v in values)
    value, k, low = walk_check._lex_extremes(X, idx, bits)
    assert (value, k, low) == (max(values), values.index(max(values)), min(values))
    sub = idx[[1, 3, 4, 6]]
    assert walk_check._lex_extremes(X, sub, bits) == (1025, 3, 31)


def test_complete_graph_closed_form_and_spectral_radius():
    # G(r) for r >= diameter is K_n: A^t = ((n-1)^t - (-1)^t)/n J + (-1)^t I
    g = grid(7, 7)
    n, r = g.n, 12
    for w in iter_walk_counts(g, r, 25, sources=[0, 24], tmin=20):
        off = ((n - 1) ** w.t - (-1) ** w.t) // n
        col = w.column(1)
        assert col[24] == off + (-1) ** w.t and all(col[i] == off for i in range(n) if i != 24)
    assert tightest._spectral_radius(g, r) == pytest.approx(n - 1, rel=1e-12)


# ------------------------------------------------------------------ work budget
def test_budget_restricts_sources_and_stays_honest():
    import math

    from netlqr_theory.errors import InputError
    from netlqr_theory.walks import tightest_constants

    g, r, tmax, kmax = grid(6, 6), 2, 10, 5
    per = work_per_source(g, r, tmax)
    budget = 7.5 * per                                    # room for 7 of 36 sources
    full = walk_profile(g, r, tmax=tmax, kappamax=kmax, max_work=math.inf)
    part = walk_profile(g, r, tmax=tmax, kappamax=kmax, max_work=budget)
    assert full.sources is None and len(part.sources) == 7 and len(set(part.sources)) == 7
    assert 14 in part.sources or 21 in part.sources       # one of the central nodes (most walks)
    # exact on the pairs (i, j), j in the sources
    mats = exact_powers(g, r, tmax)
    for t in range(tmax + 1):
        for k in range(kmax + 1):
            vals = [(mats[t][i][j], i * g.n + j) for j in part.sources for i in range(g.n) if g.dist[i, j] == k]
            assert part.n_pairs[k] == len(vals)
            best = max(v for v, _ in vals)
            assert part.counts[t][k] == best and part.counts[t][k] <= full.counts[t][k]
            assert part.witness[t][k] == divmod(min(f for v, f in vals if v == best), g.n)
            assert part.minima[t][k] == min(v for v, _ in vals)
    # a bound that holds on the graph: only "inconclusive" on a subset, but held on it
    ok = check_bound(g, r, 1, 13, Fraction(1, 2), tmax=tmax, kappamax=kmax, max_work=budget)
    assert check_bound(g, r, 1, 13, Fraction(1, 2), tmax=tmax, kappamax=kmax).verdict == "holds"
    assert ok.verdict == "inconclusive" and ok.holds_on_sources is True and ok.sources == part.sources
    # a violated bound: still violated, with a true witness; n_pairs counts the checked pairs
    bad = check_bound(g, r, 1, 2, Fraction(1, 2), tmax=tmax, kappamax=kmax, max_work=budget)
    assert bad.verdict == "violated" and bad.holds_on_sources is False
    for v in bad.violations:
        assert mats[v["t"]][v["i"]][v["j"]] == v["count"] > v["floor"] and v["j"] in part.sources
        assert v["n_pairs"] == sum(1 for j in part.sources for i in range(g.n)
                                   if g.dist[i, j] == v["kappa"] and mats[v["t"]][i][j] > v["floor"])
    # tightest constants on a subset: not certified, and lower bounds of the graph's
    tf = tightest_constants(g, r, tmax=tmax, kappamax=kmax, rhos=[Fraction(1, 2)], max_work=math.inf)
    tp = tightest_constants(g, r, tmax=tmax, kappamax=kmax, rhos=[Fraction(1, 2)], max_work=budget)
    assert tf.certified and tf.sources is None
    assert not tp.certified and tp.sources == part.sources
    assert tp.best[0] == tf.best[0] == 1 and tp.best[1] <= tf.best[1]
    with pytest.raises(InputError) as exc:
        walk_profile(g, r, max_work=0)
    assert exc.value.culprit == "max_work"


def test_default_budget_keeps_the_paper_instances_exact():
    from netlqr_theory.walks.check import _profile_sources

    g = grid(50, 50)
    assert _profile_sources(g, 1, 20, None) is None          # K0: G(1)
    assert _profile_sources(g, 98, 20, None) is None         # K_star: G(diameter), complete
    mid = _profile_sources(g, 49, 20, None)                  # neither sparse nor nearly complete
    assert mid is not None and 0 < len(mid) < g.n


@pytest.mark.parametrize("r", [48, 30, 2])
def test_spectral_radius_above_600_nodes_without_forming_a_dense_graph(r):
    g = grid(25, 25)                                   # n = 625: the Lanczos route
    A = ((g.dist >= 1) & (g.dist <= r)).astype(float)
    assert tightest._spectral_radius(g, r) == pytest.approx(np.linalg.eigvalsh(A).max(), rel=1e-9)
