"""Bad and edge-case input of the walk commands: ``walks count``, ``table walks``, ``figure walks``.

Each refusal is one line ``error: ...`` on stderr naming the argument, exit code 2; the edge cases that
have an answer get the exact one.
"""
import json
import time

import pytest

from netlqr_theory.cli import main
from netlqr_theory.errors import InputError
from netlqr_theory.graphs import family_size, grid, line, parse_graph_spec, tree


def refused(capsys, args, culprit):
    rc = main(args)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert culprit in lines[0], err
    return lines[0]


# 1. one-node graphs ---------------------------------------------------------------------------------
@pytest.mark.parametrize("args", [["--family", "line", "--n", "1"], ["--graph", "line:1"],
                                  ["--graph", "grid:1x1"], ["--graph", "tree:2:0"]])
def test_single_node_table_reports_vacuous_walks(capsys, args):
    assert main(["table", "walks", *args, "--tmax", "4", "--kappamax", "3", "--format", "json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert len(rows) == 1
    row = rows[0]
    assert row["n"] == 1 and row["holds"] in ("holds", "violated")
    # the only walk: length 0 from the node to itself; C >= 1 decides the verdict
    assert row["holds"] == ("holds" if row["C"] >= 1 else "violated")
    tt = row["tightest"]
    assert tt["best"] is None and tt["front"] == [] and tt["spectral_radius"] == 0
    assert "any D > 0" in tt["best_note"] and tt["D_C1"] is None
    assert any("single node" in note for note in row["notes"])


def test_single_node_walk_counts_exact(capsys):
    assert main(["walks", "count", "--graph", "line:1", "--t", "0", "--source", "0"]) == 0
    assert capsys.readouterr().out.split() == ["0", "1"]
    assert main(["walks", "count", "--graph", "grid:1x1", "--t", "5", "--source", "0"]) == 0
    assert capsys.readouterr().out.split() == ["0", "0"]


# 2. size caps before construction ---------------------------------------------------------------------
@pytest.mark.parametrize("spec", ["line:40000", "grid:100000x100000", "tree:2:40", "tree:2:" + "9" * 5000,
                                  "tree:10000:1", "cycle:10001"])
def test_graph_spec_too_large_is_refused_at_once(capsys, spec):
    t0 = time.perf_counter()
    msg = refused(capsys, ["walks", "count", "--graph", spec, "--t", "3", "--source", "0"], "--graph")
    assert "10000" in msg and time.perf_counter() - t0 < 5


def test_family_size_exact_and_limit():
    assert family_size("tree", 2, 12) == 2 ** 13 - 1 and family_size("tree", 2, 13) is None
    assert family_size("tree", 1, 9999) == 10000 and family_size("grid", 100, 100) == 10000
    assert family_size("tree", 3, 10 ** 18) is None          # no power is formed
    assert parse_graph_spec("tree:9999:1").n == 10000
    with pytest.raises(InputError):
        tree(2, 13)
    with pytest.raises(InputError):
        grid(101, 100)
    with pytest.raises(InputError):
        line(10001)


def test_table_and_figure_sizes_capped(capsys):
    refused(capsys, ["table", "walks", "--family", "line", "--n", "1000000000"], "--n")
    refused(capsys, ["figure", "walks", "--rows", "100000", "--cols", "5", "--out", "x"], "--rows")


# 3. numeric arguments -----------------------------------------------------------------------------------
@pytest.mark.parametrize("extra,culprit", [(["--t", "-1"], "--t"), (["--kappa", "-5", "--tmax", "-3"], "--"),
                                           (["--tmax", "-1"], "--tmax"), (["--kappa", "-1"], "--kappa"),
                                           (["--r", "0"], "--r"), (["--rows", "0"], "--rows"),
                                           (["--source", "25"], "--source")])
def test_figure_numeric_arguments(capsys, tmp_path, extra, culprit):
    refused(capsys, ["figure", "walks", "--rows", "5", "--cols", "5", "--out", str(tmp_path / "f"), *extra],
            culprit)


@pytest.mark.parametrize("args,culprit", [(["--t", "-1", "--source", "0"], "--t"),
                                          (["--t", "3", "--source", "0", "--r", "-1"], "--r"),
                                          (["--t", "3", "--source", "5"], "--source"),
                                          (["--t", "3", "--source", "0", "--target", "-1"], "--target")])
def test_walks_count_numeric_arguments(capsys, args, culprit):
    refused(capsys, ["walks", "count", "--graph", "line:5", *args], culprit)


@pytest.mark.parametrize("extra,culprit", [(["--tmax", "-1"], "--tmax"), (["--kappamax", "-2"], "--kappamax"),
                                           (["--r", "0"], "--r"), (["--r", "-1"], "--r"), (["--n", "0"], "--n")])
def test_table_numeric_arguments(capsys, extra, culprit):
    base = ["--family", "line", "--n", "5"] if "--n" not in extra else ["--family", "line"]
    refused(capsys, ["table", "walks", *base, *extra], culprit)


# 4. no hang on tiny inputs ------------------------------------------------------------------------------
@pytest.mark.parametrize("args,culprit", [
    (["walks", "count", "--graph", "line:5", "--t", "200000", "--source", "0"], "--t"),
    (["walks", "count", "--graph", "line:5", "--t", str(10 ** 20), "--source", "0"], "--t"),
    (["walks", "count", "--graph", "grid:100x100", "--t", "10000", "--source", "0"], "--t"),
    (["table", "walks", "--graph", "line:5", "--kappamax", "100000"], "--kappamax"),
    (["table", "walks", "--graph", "line:5", "--tmax", "100000"], "--tmax"),
    (["figure", "walks", "--rows", "5", "--cols", "5", "--t", "100000", "--out", "x"], "--t"),
    (["figure", "walks", "--rows", "5", "--cols", "5", "--tmax", "100000", "--out", "x"], "--tmax"),
])
def test_long_ranges_are_refused_fast(capsys, args, culprit):
    t0 = time.perf_counter()
    msg = refused(capsys, args, culprit)
    assert time.perf_counter() - t0 < 5 and ("limit" in msg or "longest" in msg or "at most" in msg)


def test_range_beyond_diameter_acts_as_diameter(capsys):
    t0 = time.perf_counter()
    assert main(["table", "walks", "--graph", "line:5", "--tmax", "4", "--kappamax", "3", "--r", str(10 ** 20),
                 "--format", "json"]) == 0
    row = json.loads(capsys.readouterr().out)["rows"][0]
    assert time.perf_counter() - t0 < 10
    assert row["r"] == 10 ** 20 and row["r_effective"] == 4 and "acts as r = 4" in row["notes"][0]
    assert main(["table", "walks", "--graph", "line:5", "--tmax", "4", "--kappamax", "3", "--r", "4",
                 "--format", "json"]) == 0
    same = json.loads(capsys.readouterr().out)["rows"][0]
    assert same["violations"] == row["violations"] and same["tightest"]["front"] == row["tightest"]["front"]
    # walk counts in G(r) for r beyond the diameter: G(4) on line:5 is the complete graph K5
    assert main(["walks", "count", "--graph", "line:5", "--r", str(10 ** 20), "--t", "3", "--source", "0",
                 "--target", "1"]) == 0
    assert int(capsys.readouterr().out) == (4 ** 3 - (-1) ** 3) // 5     # [J - I]^3 off-diagonal


def test_long_exact_count_prints_all_digits(capsys):
    # more than 4300 digits (Python's default limit of int -> str); line:3 from the middle: 2^(t/2) closed
    # walks of even length t; K3 = cycle:3: [(J - I)^t]_00 = (2^t + 2 (-1)^t) / 3
    assert main(["walks", "count", "--graph", "line:3", "--t", "10000", "--source", "1", "--target", "1"]) == 0
    assert int(capsys.readouterr().out) == 2 ** 5000
    assert main(["walks", "count", "--graph", "cycle:3", "--t", "10000", "--source", "0", "--target", "0",
                 "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["count"] == (2 ** 10000 + 2) // 3


# 5. output names of figure walks ------------------------------------------------------------------------
@pytest.mark.parametrize("out", ["", "dir/", "/dev/null/x", "FILE/x", "missing/x"])
def test_figure_out_refused(capsys, tmp_path, out, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "FILE").write_text("x")
    refused(capsys, ["figure", "walks", "--rows", "3", "--cols", "3", "--t", "2", "--kappa", "2", "--tmax", "2",
                     "--out", out], "--out")
    assert not (tmp_path / "missing").exists() and not (tmp_path / "dir").exists()


def test_figure_files_match_names(capsys, tmp_path):
    prefix = str(tmp_path / "w")
    assert main(["figure", "walks", "--rows", "3", "--cols", "3", "--t", "2", "--kappa", "2", "--tmax", "2",
                 "--out", prefix, "--format", "json"]) == 0
    files = json.loads(capsys.readouterr().out)["files"]
    assert files == [prefix + ".png", prefix + ".pdf", prefix + ".csv"]
    assert open(files[0], "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    assert open(files[1], "rb").read(5) == b"%PDF-"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.csv", "w.pdf", "w.png", "w.provenance.json"]


# 6. empty selections and non-ASCII digits ---------------------------------------------------------------
@pytest.mark.parametrize("args,culprit", [(["--family", "", "--n", "5"], "--family"),
                                          (["--family", ",", "--n", "5"], "--family"),
                                          (["--family", "line", "--n", ","], "--n"),
                                          (["--family", "line", "--n", "\u0665"], "--n"),
                                          (["--graph", "line:\u0665"], "--graph"),
                                          (["--graph", "line:5", "--r", ","], "--r"),
                                          (["--graph", "line:5", "--r", "\u0661"], "--r")])
def test_empty_selection_and_non_ascii(capsys, args, culprit):
    msg = refused(capsys, ["table", "walks", *args], culprit)
    assert "binary tree" not in msg


def test_non_ascii_graph_spec_refused_in_library():
    with pytest.raises(InputError, match="ASCII"):
        parse_graph_spec("line:\u0665")
    with pytest.raises(InputError, match="ASCII"):
        parse_graph_spec("grid:3x\uff13")          # a fullwidth digit
    assert parse_graph_spec("line:007").n == 7
