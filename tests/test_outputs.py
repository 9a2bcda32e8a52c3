"""Outputs that say what they are: no silent overwrite of committed files, readable progress in a
log, no silent reading of a directed graph, provenance in every written result."""
from __future__ import annotations

import csv
import io
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from netlqr_theory.errors import InputError
from netlqr_theory.provenance import file_sha256, system_sha256


def _star_spec(path: Path, n: int = 5, a: float = 0.3) -> Path:
    """A system on a star graph (no family of the walk table): x_i <- a * sum of its neighbours + u_i."""
    adj = np.zeros((n, n))
    adj[0, 1:] = adj[1:, 0] = 1.0
    eye = np.eye(n).tolist()
    path.write_text(json.dumps({"format": "netlqr-system/1", "name": "star", "graph": {
        "nodes": n, "edges": [[0, j] for j in range(1, n)]}, "state_dims": [1] * n, "input_dims": [1] * n,
        "A": (a * adj).tolist(), "B": eye, "Q": eye, "R": eye, "Psi": (0.5 * np.eye(n)).tolist(), "sigma0": 0.0}))
    return path


def _git_repo_with(tmp_path: Path, names) -> Path:
    repo = tmp_path / "repo"
    (repo / "figs").mkdir(parents=True)
    for name in names:
        (repo / "figs" / name).write_text("committed\n")
    run = lambda *a: subprocess.run(["git", "-C", str(repo), *a], check=True, capture_output=True)  # noqa: E731
    run("init", "-q")
    run("add", "figs")
    run("-c", "user.email=t@t", "-c", "user.name=t", "commit", "-q", "-m", "figures")
    return repo


# ------------------------------------------------------------------ tracked files are not overwritten
def test_check_overwrite_refuses_a_tracked_file_unless_forced(tmp_path):
    from netlqr_theory._output import check_overwrite, tracked_by_git

    repo = _git_repo_with(tmp_path, ["gap.png"])
    tracked, untracked = repo / "figs" / "gap.png", repo / "figs" / "new.png"
    untracked.write_text("x")
    assert tracked_by_git(tracked) and not tracked_by_git(untracked) and not tracked_by_git(tmp_path / "none")
    with pytest.raises(InputError, match="tracked by git.*--force"):
        check_overwrite([untracked, tracked])
    assert check_overwrite([tracked], force=True) == [str(tracked)]
    assert check_overwrite([untracked, repo / "figs" / "missing.png"]) == [str(untracked),
                                                                           str(repo / "figs" / "missing.png")]


def test_figure_gap_refuses_to_overwrite_a_committed_figure(tmp_path, capsys, monkeypatch):
    from netlqr_theory.cli import main

    repo = _git_repo_with(tmp_path, ["gap.csv"])
    args = ["figure", "gap", "--graphs", "line", "--size", "line=4", "--T", "3", "--values", "1", "--sweep", "r",
            "--jobs", "1", "--no-progress", "--out", str(repo / "figs" / "gap")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tracked by git" in err and "--force" in err
    assert (repo / "figs" / "gap.csv").read_text() == "committed\n"        # refused before any run
    assert main(args + ["--force"]) == 0
    assert (repo / "figs" / "gap.csv").read_text().startswith("# provenance: ")
    # the default prefix is a new name in the working directory, not docs/figures
    monkeypatch.chdir(tmp_path)
    assert main(["figure", "gap", "--graphs", "line", "--size", "line=4", "--T", "3", "--values", "1",
                 "--sweep", "r", "--jobs", "1", "--no-progress"]) == 0
    capsys.readouterr()
    assert all((tmp_path / f"netlqr_gap{s}").stat().st_size > 0 for s in (".png", ".pdf", ".csv", "_fits.csv"))


# ------------------------------------------------------------------ progress in a log file
def _sweep_stderr(capsys, monkeypatch, tty: bool) -> str:
    import sys

    from netlqr_theory import progress, sweep

    monkeypatch.setattr(progress, "stderr_is_terminal", lambda: tty)
    cfg = {"systems": ["example:line:4"], "kappa": [1, 2], "r": [1], "T": 3}
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        sweep.run_sweep(sweep.expand(cfg), database=Path(d) / "p.sqlite", progress=True)
    sys.stderr.flush()
    return capsys.readouterr().err


def test_progress_on_a_file_is_plain_lines(capsys, monkeypatch):
    log = _sweep_stderr(capsys, monkeypatch, tty=False)
    assert "\r" not in log and "\x1b" not in log
    lines = log.splitlines()
    assert lines[0] == "sweep: 2 runs, 0 already recorded" and lines[-1].startswith("sweep: 2/2 runs")
    assert len(lines) <= 3
    # on a terminal the same call draws tqdm bars (carriage returns): the switch is the terminal
    assert "\r" in _sweep_stderr(capsys, monkeypatch, tty=True)


# ------------------------------------------------------------------ directed graphs
def test_a_directed_networkx_graph_is_refused_naming_to_undirected():
    nx = pytest.importorskip("networkx")
    from netlqr_theory.graphs import NetworkGraph, as_graph

    D = nx.DiGraph([(0, 1), (1, 2)])
    for make in (NetworkGraph.from_networkx, as_graph):
        with pytest.raises(InputError, match=r"directed graph \(DiGraph\).*to_undirected\(\)"):
            make(D)
    with pytest.raises(InputError, match="MultiDiGraph"):
        as_graph(nx.MultiDiGraph([(0, 1)]))
    g = as_graph(D.to_undirected())                     # the conversion it names works
    assert g.n == 3 and g.edges == ((0, 1), (1, 2)) and float(g.diameter) == 2.0
    # one direction only: reciprocal=True keeps no edge, and says so by the graph it gives
    assert as_graph(D.to_undirected(reciprocal=True)).edges == ()


# ------------------------------------------------------------------ the gap figure on any system, with provenance
def test_gap_figure_on_a_spec_file_records_the_file_hash(tmp_path):
    from PIL import Image

    from netlqr_theory.algorithm import run_algorithm
    from netlqr_theory.cli.figure_gap import write_gap_figure
    from netlqr_theory.gap_figure import make_figure
    from netlqr_theory.spec import load_system

    spec = _star_spec(tmp_path / "star.json")
    prefix = str(tmp_path / "fig")
    out = make_figure(graphs=[str(spec)], values=[1, 2], T=30, eta=0.01, jobs=1, progress=False,
                      with_sed=False, command="netlqr figure gap --graphs star.json")
    assert sorted(a.get_yscale() for a in out["figure"].axes) == ["log", "log"]
    assert write_gap_figure(out, prefix) == [prefix + s for s in (".png", ".pdf", ".csv", "_fits.csv")]
    rows = out["rows"]
    assert {r["graph"] for r in rows} == {str(spec)} and {r["diameter"] for r in rows} == {2}
    ref = run_algorithm(load_system(spec), kappa=2, r=1, eta=0.01, T=30)       # kappa = diameter, r = 1
    (r1,) = [r for r in rows if r["sweep"] == "r" and r["r"] == 1]
    assert r1["rel_gap"] == ref.rel_gap and r1["truncated"]
    assert all(f["theory_rho"] is None and f["theory_source"].startswith("none") for f in out["fits"])
    prov = out["provenance"]
    assert prov["spec_sha256"] == file_sha256(spec) == prov["systems"][0]["spec_sha256"]
    for suffix in (".csv", "_fits.csv"):
        with open(prefix + suffix) as fh:
            assert json.loads(fh.readline().removeprefix("# provenance: ")) == prov
            assert len(list(csv.DictReader(fh))) == (len(rows) if suffix == ".csv" else len(out["fits"]))
    with Image.open(prefix + ".png") as im:
        assert json.loads(im.text["provenance"]) == prov
    assert file_sha256(spec).encode() in Path(prefix + ".pdf").read_bytes()


def test_gap_figure_provenance_of_an_example_is_the_canonical_system(tmp_path):
    from netlqr_theory.examples import paper_system
    from netlqr_theory.gap_figure import figure_provenance

    p = figure_provenance(["line"], {"line": 6}, command="x")
    assert p["spec_sha256"] == system_sha256(paper_system("line", n=6)) and p["command"] == "x"
    both = figure_provenance(["line", "cycle"], {"line": 6, "cycle": 6})
    assert both["spec_sha256"] not in {s["spec_sha256"] for s in both["systems"]} and len(both["systems"]) == 2


@pytest.mark.parametrize("graphs, fragment", [
    (["nowhere.json"], "no such file"),
    (["moebius"], "unknown graph"),
    ([""], "must be a name"),
])
def test_gap_figure_bad_graphs(graphs, fragment):
    from netlqr_theory.gap_figure import gap_rows

    with pytest.raises(InputError, match=fragment):
        gap_rows(graphs=graphs, values=[1], T=2, progress=False)


def test_gap_figure_refuses_a_disconnected_spec(tmp_path):
    from netlqr_theory.gap_figure import gap_rows

    spec = tmp_path / "two.json"
    eye = np.eye(2).tolist()
    spec.write_text(json.dumps({"format": "netlqr-system/1", "graph": {"nodes": 2, "edges": []},
                                "state_dims": [1, 1], "input_dims": [1, 1], "A": (0.5 * np.eye(2)).tolist(),
                                "B": eye, "Q": eye, "R": eye, "Psi": eye, "sigma0": 0.0}))
    with pytest.raises(InputError, match="disconnected"):
        gap_rows(graphs=[str(spec)], values=[1], T=2, progress=False)


def test_figure_gap_cli_size_of_a_spec_is_refused(tmp_path, capsys):
    from netlqr_theory.cli import main

    spec = _star_spec(tmp_path / "star.json")
    assert main(["figure", "gap", "--graphs", str(spec), "--size", f"{spec}=5", "--no-plot"]) == 2
    assert "paper's graphs" in capsys.readouterr().err


# ------------------------------------------------------------------ walk table and figure on any graph
def _random_graph(n=9, p=0.35, seed=3):
    from netlqr_theory.graphs import NetworkGraph

    rng = np.random.default_rng(seed)
    edges = [(i, i + 1) for i in range(n - 1)]                     # connected
    edges += [(i, j) for i in range(n) for j in range(i + 2, n) if rng.random() < p]
    return NetworkGraph(n, tuple(edges))


@pytest.mark.parametrize("r", [1, 2])
def test_library_constants_bound_every_exact_walk_count(r):
    from fractions import Fraction

    from netlqr_theory.walks.table import library_constants

    g = _random_graph()
    lib = library_constants(g, r)
    C, D, rho = lib["C"], lib["D"], lib["rho"]
    assert C == 1 and isinstance(D, Fraction) and lib["exact_rows"]
    dist = g.dist.astype(int)
    A = ((dist >= 1) & (dist <= r)).astype(np.int64)                # adjacency of G(r), counted independently
    W = np.eye(g.n, dtype=np.int64)
    for t in range(0, 9):
        for i in range(g.n):
            for j in range(g.n):
                assert int(W[i, j]) <= C * D ** t * rho ** int(dist[i, j]), (t, i, j)
        W = W @ A
    # the grid at r = 1: two neighbours one step closer, two one step farther: D = 2 (rho + 1/rho)
    from netlqr_theory.graphs import grid

    assert library_constants(grid(5, 5), 1)["D"] == 2 * (rho + 1 / rho)


def test_table_walks_takes_a_spec_file_outside_the_families(tmp_path, capsys):
    from netlqr_theory.cli import main

    spec = _star_spec(tmp_path / "star.json", n=7)
    assert main(["table", "walks", "--graph", str(spec), "--tmax", "6", "--kappamax", "3", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    (row,) = data["rows"]
    assert row["reading"] == "library" and row["family"] is None and row["holds"] == "holds"
    # the star's centre: toward a leaf j one neighbour is closer (j) and five are farther: D = 1/rho + 5 rho
    rho = row["rho"]
    assert row["D"] == pytest.approx(1 / rho + 5 * rho, rel=1e-12) and row["C"] == 1.0
    assert row["tightest"]["D_C1"] <= row["D"] and row["holds_all_t"] == "holds"
    assert data["provenance"]["spec_sha256"] == file_sha256(spec)
    assert main(["table", "walks", "--graph", str(spec), "--graph", "line:5", "--tmax", "4", "--kappamax", "2"]) == 0
    md = capsys.readouterr().out
    first = json.loads(md.splitlines()[0].removeprefix("<!-- provenance: ").removesuffix(" -->"))
    assert [x["sha256"] for x in first["inputs"]][0] == file_sha256(spec) and "| library |" in md


def test_figure_walks_on_a_spec_file_with_provenance(tmp_path, capsys):
    from PIL import Image

    from netlqr_theory.cli import main

    spec = _star_spec(tmp_path / "star.json", n=7)
    prefix = str(tmp_path / "w")
    assert main(["figure", "walks", "--graph", str(spec), "--t", "6", "--kappa", "2", "--tmax", "8",
                 "--out", prefix, "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["source"] == 0 and any("not a family" in n for n in out["notes"])
    with open(prefix + ".csv") as fh:
        pts = list(csv.DictReader(fh))
    assert len(pts) == 3 + 9
    for p in pts:
        assert p["bound_printed"] == "" and p["bound_analytic"] == ""
        assert int(p["max_count"] or 0) <= float(p["bound_library"])
    side = json.loads(Path(prefix + ".provenance.json").read_text())
    assert side["provenance"]["spec_sha256"] == file_sha256(spec) == out["provenance"]["spec_sha256"]
    assert side["files"] == {f"w.{e}": file_sha256(f"{prefix}.{e}") for e in ("png", "pdf", "csv")}
    with Image.open(prefix + ".png") as im:
        assert json.loads(im.text["provenance"]) == side["provenance"]
    # a family graph keeps the printed and analytic bounds
    assert main(["figure", "walks", "--graph", "grid:5x5", "--t", "4", "--kappa", "4", "--tmax", "6",
                 "--out", str(tmp_path / "g")]) == 0
    capsys.readouterr()
    with open(tmp_path / "g.csv") as fh:
        assert all(p["bound_printed"] and p["bound_analytic"] for p in csv.DictReader(fh))
    assert main(["figure", "walks", "--graph", "line:5", "--rows", "3", "--out", str(tmp_path / "x")]) == 2
    assert "not both" in capsys.readouterr().err


def test_figure_walks_refuses_to_overwrite_a_committed_figure(tmp_path, capsys):
    from netlqr_theory.cli import main

    repo = _git_repo_with(tmp_path, ["walks.pdf"])
    args = ["figure", "walks", "--rows", "3", "--cols", "3", "--t", "2", "--kappa", "2", "--tmax", "2",
            "--out", str(repo / "figs" / "walks")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tracked by git" in err
    assert (repo / "figs" / "walks.pdf").read_text() == "committed\n"
    assert main(args + ["--force"]) == 0
    assert (repo / "figs" / "walks.pdf").read_bytes()[:5] == b"%PDF-"
