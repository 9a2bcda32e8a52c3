"""tab:theoretical_bound as printed, certified checks against exact counts, tightest and analytic constants."""
import csv
import io
import json
import math
import subprocess
import sys
from fractions import Fraction

import flint
import pytest
import sympy as sp
from hypothesis import given, strategies as st

from netlqr_theory import strategies as nst
from netlqr_theory.errors import InputError
from netlqr_theory.graphs import cycle, grid, line, tree
from netlqr_theory.walks import (PAIR_READINGS, analytic_bound, check_bound, figure_data, format_table,
                                 kappa_sym, n_sym, f_sym, paper_constants, paper_constants_arb,
                                 paper_row, smallest_D, t_sym, table_rows, tightest_constants,
                                 walk_profile)
from netlqr_theory.walks import walk_count, walk_count_matrix

E = math.e


# ------------------------------------------------------------------ the rows
def test_rows_as_printed_and_their_consistency():
    expected = {  # (C, D, rho column, rho of the Bound column) in floats, from the printed LaTeX
        "line": (E, (1.5 * E) ** 1.5, E ** -0.5, E ** -0.5),
        "cycle": (E / (2 * 99), 1.5 * E**2, E ** -0.5, E ** -1),
        "tree": (1.0, 2 * E**2 * 3**0.5, E**-1 * 3**-0.5, E**-1 * 3**-0.5),
        "grid": (E / 2, 2.5 * E**2, E**-1, E**-1),
    }
    subs = {n_sym: 99, f_sym: 3}
    for fam, (C, D, rho_col, rho_bound) in expected.items():
        row = paper_row(fam)
        assert float(row.C.subs(subs)) == pytest.approx(C, rel=1e-14)
        assert float(row.D.subs(subs)) == pytest.approx(D, rel=1e-14)
        assert float(row.rho.subs(subs)) == pytest.approx(rho_col, rel=1e-14)
        # the Bound column evaluated at a point equals C D^t rho_bound^kappa
        val = float(row.bound.subs(subs).subs({t_sym: 7, kappa_sym: 3}))
        assert val == pytest.approx(C * D**7 * rho_bound**3, rel=1e-12)
        assert row.consistent == (rho_col == rho_bound)
    assert sorted(paper_row("cycle").readings) == ["bound", "columns"]
    assert paper_row("cycle").default_reading == "bound"
    assert all(len(paper_row(f).readings) == 1 for f in ("line", "tree", "grid"))


def test_paper_constants_floats_and_enclosures():
    for g in (line(99), cycle(99), tree(2, 6), grid(11, 11)):
        row = paper_row(g.family)
        for reading in row.readings:
            fl = paper_constants(g, reading)
            ab = paper_constants_arb(g, reading, prec=200)
            for x, a in zip(fl, ab):
                assert abs(float(a.mid()) - x) <= 4e-16 * x and float(a.rad()) < 1e-50 * x
    with pytest.raises(InputError):
        paper_constants(cycle(9), "printed")
    with pytest.raises(InputError):
        paper_constants(nst_graph_without_family())


def nst_graph_without_family():
    from netlqr_theory.graphs import NetworkGraph

    return NetworkGraph(3, ((0, 1), (1, 2)))


# ----------------------------------------------------- certified comparisons
def brute_force_violations(g, r, C, D, rho, tmax, kappamax, pairs):
    """Independent reference: exact matrix powers, every pair, rational bound compared exactly."""
    out = set()
    for t in range(tmax + 1):
        M = walk_count_matrix(g, r, t)
        for k in range(kappamax + 1):
            b = Fraction(C) * Fraction(D) ** t * Fraction(rho) ** k
            for i in range(g.n):
                for j in range(g.n):
                    d = g.dist[i, j]
                    if (d == k if pairs == "dist==kappa" else d <= k) and int(M[i, j]) > b:
                        out.add((t, k, i, j))
    return out


@pytest.mark.parametrize("pairs", PAIR_READINGS)
def test_too_small_bound_is_found_violated_with_correct_witnesses(pairs):
    g, r = cycle(9), 1
    C, D, rho = Fraction(1), Fraction(3, 2), Fraction(9, 10)       # D < 2 = growth rate: must fail
    res = check_bound(g, r, C, D, rho, tmax=14, kappamax=5, pairs=pairs)
    ref = brute_force_violations(g, r, C, D, rho, 14, 5, pairs)
    assert res.verdict == "violated" and ref
    assert {(v["t"], v["kappa"]) for v in res.violations} == {(t, k) for t, k, _, _ in ref}
    for v in res.violations:
        assert v["count"] == walk_count(g, r, v["t"], v["i"], v["j"])
        assert v["count"] > C * D ** v["t"] * rho ** v["kappa"] >= v["floor"]
        assert v["n_pairs"] == sum(1 for t, k, _, _ in ref if (t, k) == (v["t"], v["kappa"]))
        d = g.dist[v["i"], v["j"]]
        assert (d == v["kappa"]) if pairs == "dist==kappa" else (d <= v["kappa"])
    assert res.tightness < 1


@given(g=nst.connected_graphs(min_nodes=2, max_nodes=7), r=st.integers(1, 2),
       D=st.fractions(Fraction(1, 2), Fraction(6)), rho=st.fractions(Fraction(1, 10), Fraction(9, 10)))
def test_check_agrees_with_brute_force(g, r, D, rho):
    for pairs in PAIR_READINGS:
        res = check_bound(g, r, 2, D, rho, tmax=6, kappamax=4, pairs=pairs)
        ref = brute_force_violations(g, r, 2, D, rho, 6, 4, pairs)
        assert (res.verdict == "violated") == bool(ref)
        assert res.verdict in ("holds", "violated")
        assert {(v["t"], v["kappa"]) for v in res.violations} == {(t, k) for t, k, _, _ in ref}


def test_dist_le_reading_is_the_stronger_claim():
    g = grid(6, 6)
    C, D, rho = paper_constants(g)
    eq = check_bound(g, 1, C, D, rho, pairs="dist==kappa")
    le = check_bound(g, 1, C, D, rho, pairs="dist<=kappa")
    assert {(v["t"], v["kappa"]) for v in eq.violations} <= {(v["t"], v["kappa"]) for v in le.violations}
    assert eq.verdict == "holds" and le.verdict == "violated"
    # under dist<=kappa a node and itself (t = 2, deg >= 2 walks) break any bound once rho^kappa is small
    assert any(v["dist"] == 0 for v in le.violations)


def test_exact_equality_is_decided_and_holds():
    # tree row at t = kappa = 0: bound = 1 = count exactly
    res = check_bound(tree(2, 4), 1, *paper_row("tree").constants(), tmax=0, kappamax=0)
    assert res.verdict == "holds" and res.tightness == 1.0


def test_vacuous_and_inconclusive_verdicts():
    assert check_bound(line(5), 1, 1, 3, Fraction(1, 2), kappamin=10, kappamax=12).verdict == "vacuous"
    fuzzy = flint.arb(1, 0.25)       # C in [0.75, 1.25]: is one walk <= C? undecidable
    res = check_bound(line(5), 1, fuzzy, 3, Fraction(1, 2), tmax=0, kappamax=0)
    assert res.verdict == "inconclusive" and res.n_undecided == 1


@pytest.mark.parametrize("kwargs,culprit", [
    ({"C": 0, "D": 2, "rho": Fraction(1, 2)}, "C"),
    ({"C": 1, "D": -1, "rho": Fraction(1, 2)}, "D"),
    ({"C": 1, "D": 2, "rho": 1}, "rho"),
    ({"C": 1, "D": 2, "rho": "0.5"}, "rho"),
    ({"C": 1, "D": 2, "rho": Fraction(1, 2), "pairs": "dist<kappa"}, "pairs"),
    ({"C": 1, "D": 2, "rho": Fraction(1, 2), "tmax": -1}, "tmax"),
    ({"C": sp.Symbol("x"), "D": 2, "rho": Fraction(1, 2)}, "C"),
])
def test_check_bound_bad_input(kwargs, culprit):
    kw = dict(kwargs)
    C, D, rho = kw.pop("C"), kw.pop("D"), kw.pop("rho")
    with pytest.raises(InputError) as exc:
        check_bound(line(5), 1, C, D, rho, **kw)
    assert exc.value.culprit == culprit


# --------------------------------------------------------- the paper's table
def test_paper_table_verdicts_and_cycle_witness():
    rows = table_rows(tightest=False)
    verdict = {(row["graph"], row["reading"]): row["holds"] for row in rows}
    assert verdict == {("line:99", "printed"): "holds", ("cycle:99", "bound"): "violated",
                       ("cycle:99", "columns"): "violated", ("tree:2:6", "printed"): "holds",
                       ("grid:11x11", "printed"): "holds", ("grid:21x21", "printed"): "holds"}
    cyc = [row for row in rows if row["family"] == "cycle"]
    for row in cyc:
        assert row["holds_t_ge_1"] == "violated"
        for v in row["violations"]:
            # e/(2n) (3/2 e^2)^t rho^kappa below one walk; recompute independently
            rho = E**-1 if row["reading"] == "bound" else E**-0.5
            assert v["count"] == walk_count(cycle(99), 1, v["t"], v["i"], v["j"])
            assert v["count"] > E / 198 * (1.5 * E**2) ** v["t"] * rho ** v["kappa"]
        # t = 1, kappa = 1: a single walk (the edge) against 3e^2/(4n) rho^1 ... < 1
        assert any(v["t"] == 1 and v["kappa"] == 1 and v["count"] == 1 for v in row["violations"])
    for row in rows:
        assert row["other_pairs"]["holds"] == "violated"     # the dist<=kappa reading fails everywhere
        assert set(row) >= {"family", "n", "r", "C", "D", "rho", "holds", "violations", "tightness"}


def test_formats_parse():
    rows = table_rows(["line:9", "cycle:7"], tmax=6, kappamax=4)
    data = json.loads(format_table(rows, "json"))
    assert [r["graph"] for r in data["rows"]] == ["line:9", "cycle:7", "cycle:7"]
    table = list(csv.reader(io.StringIO(format_table(rows, "csv").split("\n\n")[0])))
    assert table[0][:3] == ["graph", "n", "r"] and len(table) == 4
    md = format_table(rows, "markdown")
    assert md.count("| line:9 |") == 2
    tex = format_table(rows, "latex")
    assert tex.count(r"\begin{tabular}") == 2
    with pytest.raises(InputError):
        format_table(rows, "html")


# ------------------------------------------------------ analytic and tightest
@pytest.mark.parametrize("g", [line(30), cycle(13), cycle(16), tree(2, 5), tree(3, 3), grid(7, 8)])
@pytest.mark.parametrize("r", [1, 2, 3])
def test_analytic_bounds_hold(g, r):
    for rho in (Fraction(1, 5), Fraction(1, 2), sp.exp(-1), Fraction(9, 10)):
        b = analytic_bound(g, r, rho)
        res = check_bound(g, r, *b.constants(), tmax=18, kappamax=12)
        assert res.verdict == "holds", (g.describe(), r, rho, res.violations[:1])


def test_analytic_r1_closed_forms():
    rho = sp.Rational(1, 3)
    assert analytic_bound(line(5), 1, rho).D == rho + 1 / rho
    assert analytic_bound(grid(3, 3), 1, rho).D == 2 * (rho + 1 / rho)
    assert analytic_bound(tree(4, 2), 1, rho).D == rho + 4 / rho
    assert analytic_bound(cycle(7), 1, rho).C == (1 + rho) / (1 - rho**7)
    assert analytic_bound(cycle(8), 1, rho).C == 2 / (1 - rho**8)


def test_analytic_line_bound_is_asymptotically_tight():
    # on Z, max_kappa |W^t_{0->kappa}| rho^-kappa grows like (rho + 1/rho)^t up to polynomial factors
    rho, t = Fraction(1, 2), 400
    best = max(math.comb(t, (t + k) // 2) * 2**k for k in range(0, t + 1, 2))
    assert math.log(best) / t > math.log(2.5) - 0.02


def test_tightest_front_is_certified_minimal_and_pareto():
    g = grid(7, 7)
    tc = tightest_constants(g, 1, tmax=14, kappamax=12, rhos=[Fraction(1, 2), sp.exp(-1)])
    assert tc.certified and len(tc) >= 2
    for C, D, rho in tc:
        assert check_bound(g, 1, C, D, rho, tmax=14, kappamax=12).verdict == "holds"
        assert D >= tc.spectral_radius * (1 - 1e-12)
    for rho in (Fraction(1, 2), sp.exp(-1)):
        pts = sorted(tc.at(rho), key=lambda p: -p[1])
        assert pts[0][0] == 1                                # starts at C = 1
        assert all(a[0] <= b[0] for a, b in zip(pts, pts[1:]))  # C grows as D shrinks
    C, D, rho = tc.best
    assert C == 1
    # minimality: 0.2% less D is violated (D was rounded up to 4 significant digits)
    assert check_bound(g, 1, 1, D * Fraction(998, 1000), rho, tmax=14, kappamax=12).verdict == "violated"


def test_printed_rows_implied_for_all_t_where_the_analytic_bound_is_smaller():
    from netlqr_theory.walks import implied_for_all_t, paper_constants_exact

    for g in (line(7), grid(4, 9), tree(2, 3), tree(5, 2)):
        assert implied_for_all_t(g, 1, *paper_constants_exact(g)) is True
    # f >= 6: 2 e^2 sqrt(f) < e f^(3/2) + 1/(e sqrt f), not implied (not a violation either)
    assert implied_for_all_t(tree(6, 2), 1, *paper_constants_exact(tree(6, 2))) is False
    assert implied_for_all_t(cycle(99), 1, *paper_constants_exact(cycle(99))) is False


def test_smallest_D():
    g = line(40)
    D = smallest_D(g, 1, 1, Fraction(1, 2), tmax=16, kappamax=10)
    assert check_bound(g, 1, 1, D, Fraction(1, 2), tmax=16, kappamax=10).verdict == "holds"
    assert check_bound(g, 1, 1, D * Fraction(998, 1000), Fraction(1, 2), tmax=16, kappamax=10).verdict == "violated"
    assert D <= Fraction(5, 2)                               # the analytic rho + 1/rho is valid for all t
    assert smallest_D(cycle(99), 1, *paper_constants(cycle(99))[::2], tmax=4) is None   # C = e/198 < 1


def test_walk_profile_readings():
    g = line(20)
    eq = walk_profile(g, 1, tmax=9, kappamax=5)
    le = walk_profile(g, 1, tmax=9, kappamax=5, pairs="dist<=kappa")
    for t in range(10):
        for k in range(6):
            assert le.counts[t][k] == max(eq.counts[t][: k + 1])
            assert eq.counts[t][k] == (math.comb(t, (t + k) // 2) if (t - k) % 2 == 0 and t >= k else 0)


def test_figure_data_counts():
    d = figure_data(9, 9, t_fixed=8, kappa_fixed=8, tmax=12)
    for p in d["left"] + d["right"]:
        assert p["max_count"] >= (p["centre_count"] or 0)
        assert p["max_count"] <= p["bound_printed"] and p["max_count"] <= p["bound_analytic"]
        if p["max_count"]:
            i, j = p["max_i"], p["max_j"]
            assert walk_count(grid(9, 9), 1, p["t"], i, j) == p["max_count"]


# ------------------------------------------------------------------------ CLI
def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "netlqr_theory.cli", *args], capture_output=True, text=True,
                          timeout=300)


def test_cli_walks_count():
    proc = run_cli("walks", "count", "--graph", "cycle:11", "--t", "90", "--source", "0", "--target", "3",
                   "--format", "json")
    assert proc.returncode == 0, proc.stderr
    n, t, k = 11, 90, 3
    expected = sum(math.comb(t, (t + k + m * n) // 2) for m in range(-10, 11)
                   if abs(k + m * n) <= t and (t + k + m * n) % 2 == 0)
    assert json.loads(proc.stdout) == {"count": expected}
    proc = run_cli("walks", "count", "--graph", "grid:3x3", "--t", "2", "--source", "4", "--format", "json")
    assert json.loads(proc.stdout)["counts"] == [2, 0, 2, 0, 4, 0, 2, 0, 2]
    bad = run_cli("walks", "count", "--graph", "grid:3x3", "--t", "2", "--source", "9")
    assert bad.returncode == 2 and bad.stderr.startswith("error:") and "source" in bad.stderr
    bad = run_cli("walks", "count", "--graph", "hexagon:3", "--t", "2", "--source", "0")
    assert bad.returncode == 2 and "graph spec" in bad.stderr


def test_cli_walks_count_spec_file(tmp_path):
    from netlqr_theory.examples import paper_system
    from netlqr_theory.spec import save_system

    path = tmp_path / "line.json"
    save_system(paper_system("line", n=6), str(path))
    proc = run_cli("walks", "count", "--graph", str(path), "--t", "4", "--source", "0", "--target", "2",
                   "--format", "json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == {"count": walk_count(line(6), 1, 4, 0, 2)}


def test_cli_table_and_figure(tmp_path):
    proc = run_cli("table", "walks", "--family", "cycle,grid", "--n", "25", "--tmax", "8", "--kappamax", "6",
                   "--format", "json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)["rows"]
    assert [(r["graph"], r["holds"]) for r in rows] == [("cycle:25", "violated"), ("cycle:25", "violated"),
                                                        ("grid:5x5", "holds")]
    proc = run_cli("table", "walks", "--family", "tree", "--n", "12")
    assert proc.returncode == 2 and "binary tree" in proc.stderr
    prefix = tmp_path / "fig"
    proc = run_cli("figure", "walks", "--rows", "7", "--cols", "7", "--t", "6", "--kappa", "6", "--tmax", "10",
                   "--out", str(prefix))
    assert proc.returncode == 0, proc.stderr
    for ext in ("png", "pdf", "csv"):
        assert (tmp_path / f"fig.{ext}").stat().st_size > 0
    lines = (tmp_path / "fig.csv").read_text().splitlines()
    assert lines[0].startswith("panel,t,kappa,max_count") and len(lines) == 1 + 7 + 11
