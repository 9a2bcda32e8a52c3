"""Exact walk counts |W^t_{i->j}(r)| (appen:def:walk number): closed forms, symmetry, G(r), exact powers."""
from math import comb

import flint
import networkx as nx
import numpy as np
import pytest
from hypothesis import given, strategies as st

from netlqr_theory import strategies as nst
from netlqr_theory.errors import InputError
from netlqr_theory.graphs import NetworkGraph, cycle, grid, line, tree
from netlqr_theory.walks import iter_walk_counts, walk_count, walk_count_matrix, walk_counts_from


def cycle_walks(n: int, t: int, k: int) -> int:
    """Walks of length t on the n-cycle from 0 to k: lifts to Z, sum over the endpoints k + m n."""
    total = 0
    for m in range(-(t // n) - 2, t // n + 3):
        s = k + m * n
        if abs(s) <= t and (t + s) % 2 == 0:
            total += comb(t, (t + s) // 2)
    return total


def test_cycle_closed_form_past_int64():
    n = 11
    for t in (0, 1, 2, 7, 30, 75, 90):
        out = walk_counts_from(cycle(n), 1, t, 0)
        assert out == [cycle_walks(n, t, k) for k in range(n)]
    assert walk_count(cycle(n), 1, 90, 0, 0) > 2**63


def test_cycle_eigen_formula():
    # |W^t_{0->k}| = (1/n) sum_m (2 cos(2 pi m / n))^t cos(2 pi m k / n), evaluated in certified arithmetic
    n, t = 9, 70
    with flint.ctx.workprec(400):
        for k in range(n):
            total = flint.arb(0)
            for m in range(n):
                x = flint.arb(2 * m) / n
                total += (2 * x.cos_pi()) ** t * (x * k).cos_pi()
            value = total / n
            assert value.contains(walk_count(cycle(n), 1, t, 0, k))


@pytest.mark.parametrize("n,t", [(5, 64), (7, 60), (12, 40)])
def test_complete_graph_closed_form(n, t):
    # G(r) of the path with r >= n - 1 is the complete graph K_n
    K = line(n)
    off = ((n - 1) ** t - (-1) ** t) // n
    diag = ((n - 1) ** t + (n - 1) * (-1) ** t) // n
    assert off > 2**63
    M = walk_count_matrix(K, n - 1, t)
    assert all(int(M[i, j]) == (diag if i == j else off) for i in range(n) for j in range(n))
    # the same graph given as networkx's complete graph
    assert walk_count(NetworkGraph.from_networkx(nx.complete_graph(n)), 1, t, 0, n - 1) == off


def test_networkx_int64_wraps_where_exact_counts_do_not():
    n, t = 7, 40
    exact = ((n - 1) ** t - (-1) ** t) // n
    A = nx.to_numpy_array(nx.complete_graph(n), dtype=np.int64)
    wrapped = int(np.linalg.matrix_power(A, t)[0, 1])
    assert exact > 2**63 and wrapped != exact          # fixed-width arithmetic overflowed silently
    assert walk_count(line(n), n - 1, t, 0, 1) == exact


@given(g=nst.connected_graphs(min_nodes=2, max_nodes=8), r=st.integers(0, 3), t=st.integers(0, 60),
       data=st.data())
def test_counts_are_entries_of_the_exact_adjacency_power(g, r, t, data):
    D = g.dist
    A = flint.fmpz_mat([[1 if 1 <= D[i, j] <= r else 0 for j in range(g.n)] for i in range(g.n)])
    P = A ** t if t > 0 else flint.fmpz_mat([[int(i == j) for j in range(g.n)] for i in range(g.n)])
    assert walk_count_matrix(g, r, t) == P
    i = data.draw(st.integers(0, g.n - 1))
    assert walk_counts_from(g, r, t, i) == [int(P[i, j]) for j in range(g.n)]
    j = data.draw(st.integers(0, g.n - 1))
    assert walk_count(g, r, t, i, j) == walk_count(g, r, t, j, i) == int(P[i, j])


@given(g=nst.connected_graphs(min_nodes=2, max_nodes=8), r=st.integers(1, 3))
def test_expanded_graph_against_networkx_distances(g, r):
    lengths = dict(nx.all_pairs_shortest_path_length(g.to_networkx()))
    M = walk_count_matrix(g, r, 1)
    for i in range(g.n):
        for j in range(g.n):
            assert int(M[i, j]) == int(1 <= lengths[i].get(j, np.inf) <= r)


def test_symmetry_on_the_paper_tree_and_grid():
    for g, r, t in ((tree(2, 6), 2, 25), (grid(7, 9), 3, 30)):
        M = walk_count_matrix(g, r, t)
        assert M == M.transpose()


def test_iter_walk_counts_matches_powers_and_sources():
    g = grid(6, 6)
    A = flint.fmpz_mat(g.adjacency.tolist())
    P = flint.fmpz_mat([[int(i == j) for j in range(g.n)] for i in range(g.n)])
    for w in iter_walk_counts(g, 1, 45):
        assert w.to_fmpz_mat() == P
        P = P * A
    srcs = [3, 17]
    last = None
    for w in iter_walk_counts(g, 2, 33, sources=srcs, tmin=33):
        last = w
    assert last.t == 33 and not last.fits_int64()
    for c, s in enumerate(srcs):
        assert last.column(c) == walk_counts_from(g, 2, 33, s)
        assert last[5, s] == last[s, 5] == walk_count(g, 2, 33, 5, s)


def test_grid21_counts_past_two_to_the_63():
    g = grid(21, 21)
    # counts from the centre in G(3), t = 40, against 40 exact matrix-vector products
    A = flint.fmpz_mat(g.expanded(3).adjacency.tolist())
    v = walk_counts_from(g, 3, 40, 220)
    assert max(v) > 2**150
    col = flint.fmpz_mat([[int(i == 220)] for i in range(g.n)])
    for _ in range(40):
        col = A * col
    assert v == [int(col[i, 0]) for i in range(g.n)]


def test_to_int64_decides_exactly():
    g = grid(21, 21)
    ws = {w.t: w for w in iter_walk_counts(g, 3, 16, tmin=15)}
    assert not ws[15].fits_int64()                      # two limbs, yet below 2^63
    big = ws[15].to_object_array()
    assert big.max() < 2**63 and (ws[15].to_int64() == big).all()
    with pytest.raises(InputError):
        ws[16].to_int64()
    assert ws[16].to_object_array().max() >= 2**63


@pytest.mark.parametrize("call,culprit", [
    (lambda: walk_count(line(4), 1, -1, 0, 1), "t"),
    (lambda: walk_count(line(4), -1, 2, 0, 1), "r"),
    (lambda: walk_count(line(4), 1, 2, 0, 4), "target j"),
    (lambda: walk_counts_from(line(4), 1, 2, -1), "source i"),
    (lambda: walk_count(line(4), 1.5, 2, 0, 1), "r"),
    (lambda: list(iter_walk_counts(line(4), 1, 2, tmin=3)), "tmin"),
    (lambda: list(iter_walk_counts(line(4), 1, 2, sources=[9])), "source"),
])
def test_bad_input_names_the_culprit(call, culprit):
    with pytest.raises(InputError) as exc:
        call()
    assert exc.value.culprit == culprit


def test_the_grid_row_fails_at_r_2_on_the_papers_grid():
    """Issue 22: at r = 2 (the paper's control range) the 11 x 11 grid has 127,492 walks of length 8 between
    agents 12 hops apart, above the Grid row's bound e/2 (5e^2/2)^8 e^-12 = 113,230.25 (exact integers)."""
    import sympy as sp

    from netlqr_theory.graphs import grid
    from netlqr_theory.walks import check_bound, paper_row, walk_count_matrix

    g = grid(11, 11)
    W = walk_count_matrix(g, 2, 8)
    far = [(i, j) for i in range(g.n) for j in range(g.n) if g.dist[i, j] == 12]
    assert max(int(W[i, j]) for i, j in far) == 127_492
    C, D, rho = paper_row("grid").constants()
    assert int(sp.floor(C * D ** 8 * rho ** 12)) == 113_230
    res = check_bound(g, 2, C, D, rho, tmax=8, kappamax=12, tmin=8)
    cell = [v for v in res.violations if (v["t"], v["kappa"]) == (8, 12)]
    assert res.verdict == "violated" and cell and cell[0]["count"] == 127_492 and cell[0]["floor"] == 113_230
    assert g.dist[cell[0]["i"], cell[0]["j"]] == 12


def test_table_walks_cli_at_r_2_names_the_witness(capsys):
    import json

    from netlqr_theory.cli import main

    assert main(["table", "walks", "--graph", "grid:11x11", "--r", "2", "--no-tightest", "--format", "json"]) == 0
    out = capsys.readouterr().out
    doc = json.loads(out[out.index("{"):] if not out.lstrip().startswith(("[", "{")) else out)
    rows = doc["rows"] if isinstance(doc, dict) and "rows" in doc else doc
    row = rows[0]
    assert row["r"] == 2 and row["holds"] == "violated"
    w = row["violations"][0]
    assert {"t", "kappa", "i", "j", "count", "floor"} <= set(w) and w["count"] > w["floor"]
