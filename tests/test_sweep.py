"""Sweeps: grid expansion, SQLite records, resume after SIGKILL, Dask equals local, export."""
from __future__ import annotations

import csv
import io
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from netlqr_theory import sweep
from netlqr_theory.errors import InputError

REPO = Path(__file__).resolve().parents[1]
VOLATILE = {"wall_time", "finished_at", "host"}


def _stable(rows):
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def _same_traces(db1, db2, keys):
    for k in keys:
        a, b = sweep.load_traces(db1, k), sweep.load_traces(db2, k)
        assert a.keys() == b.keys()
        for name in a:
            assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_expand_is_the_cartesian_product_with_max_resolved():
    cfg = {"systems": ["example:line:6", "example:cycle:8"], "kappa": [1, "max"], "r": [2, "inf"],
           "eta": [0.001, 0.002], "seed": [0, 1]}
    runs = sweep.expand(cfg)
    assert len(runs) == 2 * 2 * 2 * 2 * 2
    assert {c.kappa for c in runs if c.system == "example:line:6"} == {1.0, 5.0}      # diameter of line(6)
    assert {c.kappa for c in runs if c.system == "example:cycle:8"} == {1.0, 4.0}
    assert {c.r for c in runs if c.system == "example:line:6"} == {2.0, 5.0}           # inf acts as 5
    assert len({c.key for c in runs}) == len(runs)
    assert len(sweep.expand({"systems": ["example:line:6"], "kappa": [5, 20, "inf", "max"]})) == 1
    # the same run listed twice is one run; the key ignores how a number is written
    assert len(sweep.expand({"systems": ["example:line:6"], "kappa": [2, 2.0], "r": [3]})) == 1
    c = runs[0]
    assert sweep.RunConfig.from_canonical(c.canonical()) == c


@pytest.mark.parametrize("cfg, fragment", [
    ({"kappa": [1]}, "systems"),
    ({"systems": ["example:line:5"], "kapa": [1]}, "unknown"),
    ({"systems": ["example:line:5"], "kappa": ["lots"]}, "kappa"),
    ({"systems": ["example:line:5"], "eta": [0]}, "eta"),
    ({"systems": ["example:line:5"], "T": [1.5]}, "T"),
    ({"systems": ["example:line:5"], "estimator": ["magic"]}, "estimator"),
    ({"systems": ["example:moebius"]}, "moebius"),
    ({"systems": ["example:line:x"]}, "integer"),
    ({"systems": ["/nonexistent/spec.json"]}, "no such file"),
    ({"systems": ["example:line:5"], "options": []}, "options"),
    # found by feeding malformed configurations to `netlqr sweep`: each used to end in a traceback
    ({"systems": [{"example": "line", "n": 6}]}, "non-empty string"),
    ({"systems": ["example:line:5"], "options": {"sigma0": [0.1]}}, "sigma0"),
    ({"systems": ["example:line:5"], "options": {"sigma0": -1}}, "sigma0"),
    ({"systems": ["example:line:5"], "options": {"bogus": 1}}, "unknown sweep option"),
    ({"systems": ["example:line:5"], "estimator": ["surrogate"], "options": {"noise_scale": "x"}}, "noise_scale"),
    ({"systems": ["example:line:5"], "estimator": ["surrogate"], "options": {"noise_scale": None}}, "noise_scale"),
    ({"systems": ["example:line:5"], "estimator": ["surrogate"], "options": {"noise_law": "wild"}}, "law"),
    ({"systems": ["example:line:5"], "estimator": ["surrogate"], "options": {"noise_rho": 1.5}}, "rho"),
    ({"systems": ["example:line:5"], "estimator": ["montecarlo"], "options": {"sigma0": 0.5, "montecarlo": 3}},
     "JSON object"),
    ({"systems": ["example:line:5"], "estimator": ["montecarlo"],
      "options": {"sigma0": 0.5, "montecarlo": {"a": 1}}}, "unknown options.montecarlo"),
    ({"systems": ["example:line:5"], "estimator": ["montecarlo"],
      "options": {"sigma0": 0.5, "montecarlo": {"samples": 0}}}, "samples"),
    ({"systems": ["example:line:5"], "estimator": ["montecarlo"]}, "options.sigma0"),
    ({"systems": ["example:line:5"], "T": 2 ** 70}, "larger than"),
    ({"systems": ["example:line:5"], "seed": [2 ** 70]}, "larger than"),
    ({"systems": ["example:line:5"], "seed": [10 ** 400]}, "401 digits"),
    ({"systems": ["example:line:5"], "options": {"noise_law": "rho"}}, "apply to the surrogate estimator"),
    ({"systems": ["example:line:5"], "T": float("inf")}, "T"),
    ({"systems": ["example:tree:30"]}, "2147483647 agents"),
    ({"systems": ["example:grid:1"]}, "N must be at least 2"),
])
def test_bad_configurations(cfg, fragment):
    with pytest.raises(InputError, match=fragment):
        sweep.expand(cfg)


def test_bad_files(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match="malformed JSON"):
        sweep.load_config(bad)
    with pytest.raises(InputError, match="no such"):
        sweep.load_config(tmp_path / "missing.json")
    with pytest.raises(InputError, match="directory"):
        sweep.run_sweep(sweep.expand({"systems": ["example:line:4"], "T": 1}), database=tmp_path, progress=False)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not a database at all" * 100)
    with pytest.raises(InputError, match="not a sweep database"):
        sweep.read_rows(junk)
    with pytest.raises(InputError, match="jobs"):
        sweep.run_sweep([], database=tmp_path / "x.sqlite", jobs=0)


def test_rows_record_the_run_and_the_traces(tmp_path):
    from netlqr_theory.algorithm import run_algorithm
    from netlqr_theory.examples import paper_system

    db = tmp_path / "s.sqlite"
    cfg = {"systems": ["example:cycle:7"], "kappa": [1], "r": [2], "eta": [0.002], "T": 40, "seed": [4]}
    res = sweep.run_sweep(sweep.expand(cfg), database=db, progress=False)
    (row,) = res.rows
    run = run_algorithm(paper_system("cycle", n=7), kappa=1, r=2, eta=0.002, T=40, seed=4)
    assert row["rel_gap"] == run.rel_gap and row["final_cost"] == run.final_cost
    assert row["seed"] == 4 and row["version"] == run.version and row["status"] == "completed"
    tr = sweep.load_traces(db, row["key"])
    assert np.array_equal(tr["cost"], run.cost) and np.array_equal(tr["K_final"], run.K_final)
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 1


def test_export_csv_and_json(tmp_path):
    db = tmp_path / "e.sqlite"
    cfg = {"systems": ["example:line:5"], "kappa": [1, "inf"], "r": ["inf"], "eta": [0.001], "T": 10}
    sweep.run_sweep(sweep.expand(cfg), database=db, progress=False)
    text = sweep.export(db, "csv")
    first, _, body = text.partition("\n")
    prov = json.loads(first.removeprefix("# provenance: "))
    rows = list(csv.DictReader(io.StringIO(body)))
    assert len(rows) == 2 and set(rows[0]) == set(sweep.EXPORT_COLUMNS)
    assert {r["kappa"] for r in rows} == {"1.0", "4.0"}
    data = json.loads(sweep.export(db, "json"))
    assert len(data["rows"]) == 2 and {r["r"] for r in data["rows"]} == {4.0}
    # provenance: the canonical content hash of the one system both runs used
    from netlqr_theory.examples import paper_system
    from netlqr_theory.provenance import system_sha256

    h = system_sha256(paper_system("line", n=5))
    assert prov["spec_sha256"] == data["provenance"]["spec_sha256"] == h == rows[0]["system_sha256"]
    assert set(prov) >= {"command", "version", "spec_sha256", "created"}
    with pytest.raises(InputError, match="format"):
        sweep.export(db, "xml")


def _config_file(tmp_path, T=400):
    cfg = {"systems": ["example:cycle:15"], "kappa": [1, 2, 3, 4], "r": [2, 3], "eta": [0.001], "T": T}
    path = tmp_path / "kill.json"
    path.write_text(json.dumps(cfg))
    return path, cfg


def _count(db):
    if not Path(db).exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=1) as con:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


@pytest.mark.parametrize("jobs", [1, 2])
def test_resume_after_sigkill_loses_and_redoes_nothing(tmp_path, jobs):
    path, cfg = _config_file(tmp_path)
    db = tmp_path / "kill.sqlite"
    env = dict(os.environ, PYTHONPATH=str(REPO), NETLQR_NUM_THREADS="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "netlqr_theory.cli", "sweep", str(path), "--database", str(db),
           "--jobs", str(jobs), "--no-progress"]
    total = len(sweep.expand(cfg))
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 240
        while _count(db) < 1 and proc.poll() is None and time.time() < deadline:
            time.sleep(0.05)
        killed_at = _count(db)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert 1 <= killed_at < total, "the sweep finished before it could be interrupted"
    before = {r["key"]: r for r in sweep.read_rows(db)}
    # restart: only the missing runs are executed
    res = sweep.run_sweep(sweep.expand(sweep.load_config(path)), database=db, progress=False)
    assert res.skipped == len(before) >= killed_at and res.ran == total - len(before)
    with sqlite3.connect(db) as con:
        keys = [k for (k,) in con.execute("SELECT key FROM runs")]
    assert len(keys) == len(set(keys)) == total
    after = {r["key"]: r for r in sweep.read_rows(db)}
    for k, r in before.items():                     # finished runs were kept, not redone
        assert after[k]["finished_at"] == r["finished_at"] and after[k]["wall_time"] == r["wall_time"]
    ref_db = tmp_path / "ref.sqlite"
    ref = sweep.run_sweep(sweep.expand(cfg), database=ref_db, progress=False)
    assert _stable(sweep.read_rows(db)) == _stable(sweep.read_rows(ref_db))
    _same_traces(db, ref_db, [r["key"] for r in ref.rows])


def test_dask_cluster_gives_the_same_rows_as_a_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    cfg = {"systems": ["example:line:7"], "kappa": [1, "max"], "r": [2], "eta": [0.002], "T": 60,
           "estimator": ["localized", "surrogate"], "seed": [0, 3], "options": {"noise_rho": 0.5}}
    configs = sweep.expand(cfg)
    local_db, dask_db = tmp_path / "local.sqlite", tmp_path / "dask.sqlite"
    sweep.run_sweep(configs, database=local_db, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        res = sweep.run_sweep(configs, database=dask_db, scheduler=client, progress=False)
    assert res.ran == len(configs)
    assert _stable(sweep.read_rows(dask_db)) == _stable(sweep.read_rows(local_db))
    _same_traces(local_db, dask_db, [c.key for c in configs])


def test_cli_run_and_export(tmp_path, capsys):
    from netlqr_theory.cli import main

    path = tmp_path / "c.json"
    path.write_text(json.dumps({"systems": ["example:line:5"], "kappa": [1], "r": [2], "T": 5,
                                "database": "out.sqlite"}))
    assert main(["sweep", str(path), "--jobs", "1", "--no-progress", "--format", "json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["total"] == summary["ran"] == 1 and Path(summary["database"]) == tmp_path / "out.sqlite"
    assert main(["sweep", str(path), "--export", "json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["rows"]) == 1
    assert main(["sweep", "--export", "csv"]) == 2
    assert "database" in capsys.readouterr().err


# ------------------------------------------------------------------ the gap figure
def test_gap_rows_are_the_runs_of_both_sweeps(tmp_path):
    from netlqr_theory.algorithm import run_algorithm
    from netlqr_theory.examples import paper_system
    from netlqr_theory.gap_figure import ROW_FIELDS, gap_rows

    db = tmp_path / "gap.sqlite"
    kw = dict(graphs=["line", "cycle"], values=[1, 2, 20], T=60, eta=0.002, sizes={"line": 6, "cycle": 6},
              jobs=1, progress=False)
    rows = gap_rows(database=str(db), **kw)
    assert len(rows) == 2 * 2 * 3 and all(set(ROW_FIELDS) <= set(r) for r in rows)
    line_k = {r["kappa"]: r for r in rows if r["graph"] == "line" and r["sweep"] == "kappa"}
    assert {r["r"] for r in line_k.values()} == {5}                       # r maximal = diameter
    ref = run_algorithm(paper_system("line", n=6), kappa=2, r=5, eta=0.002, T=60)
    assert line_k[2]["rel_gap"] == ref.rel_gap and line_k[2]["truncated"]
    # kappa = 20 >= diameter: the untruncated run, whose gap is every row's floor
    assert not line_k[20]["truncated"] and line_k[20]["rel_gap"] == line_k[1]["floor_gap"]
    cyc_r = {r["r"]: r for r in rows if r["graph"] == "cycle" and r["sweep"] == "r"}
    assert {r["kappa"] for r in cyc_r.values()} == {3}
    exact = run_algorithm(paper_system("cycle", n=6), kappa=3, r=1, eta=0.002, T=60)
    assert cyc_r[1]["rel_gap"] == exact.rel_gap
    # the database makes the figure resumable: a second call runs nothing new
    before = sweep.read_rows(db)
    assert gap_rows(database=str(db), **kw) == rows and sweep.read_rows(db) == before


def test_fit_recovers_a_known_rate_and_ignores_the_floor():
    from netlqr_theory.gap_figure import fit_decay

    rows = [{"graph": "grid", "sweep": "kappa", "kappa": k, "r": 20, "rel_gap": 2.0 * 0.3 ** (k + 1) + 1e-12,
             "truncated": k < 20, "status": "completed", "floor_gap": 1e-12} for k in (2, 3, 5, 10, 20)]
    (fit,) = fit_decay(rows, with_sed=False)
    assert fit["points"] == 4 and fit["rate"] == pytest.approx(0.3, rel=1e-6)
    assert fit["first_rate"] == pytest.approx(0.3, rel=1e-9) and fit["r_squared"] > 0.999999
    from netlqr_theory.walks import paper_constants
    from netlqr_theory.graphs import grid
    assert fit["theory_rho"] == pytest.approx(paper_constants(grid(11, 11))[2])
    rows[1]["status"] = "destabilized"
    assert fit_decay(rows, with_sed=False)[0]["points"] == 3


def test_figure_cli_writes_plots_and_json(tmp_path, capsys):
    from netlqr_theory.cli import main

    prefix = tmp_path / "gap"
    assert main(["figure", "gap", "--graphs", "line", "--size", "line=6", "--T", "20", "--values", "1,2",
                 "--jobs", "1", "--no-progress", "--out", str(prefix), "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {r["sweep"] for r in out["rows"]} == {"kappa", "r"} and len(out["rows"]) == 4
    for ext in (".png", ".pdf", ".csv", "_fits.csv"):
        assert Path(f"{prefix}{ext}").stat().st_size > 0
    with open(f"{prefix}.csv") as fh:
        assert fh.readline().startswith("# provenance: {")
        assert len(list(csv.DictReader(fh))) == 4
    assert main(["figure", "gap", "--graphs", "moebius", "--no-plot", "--no-progress"]) == 2
    assert "moebius" in capsys.readouterr().err


# ------------------------------------------------------------------ the run key is the system's content
def _spec_sweep(tmp_path, sub="specs"):
    from netlqr_theory.examples import paper_system
    from netlqr_theory.spec import save_system

    d = tmp_path / sub
    d.mkdir()
    spec = d / "line.json"
    save_system(paper_system("line", n=4, sigma0=0.0), spec)
    cfg = tmp_path / "cfg" / "sweep.json"
    cfg.parent.mkdir()
    # relative to the configuration's folder, not to the working directory
    cfg.write_text(json.dumps({"systems": [f"../{sub}/line.json"], "kappa": [1], "r": [2], "T": 5,
                               "database": "runs.sqlite"}))
    return spec, cfg


def test_an_edited_spec_reruns_and_an_unchanged_one_does_not(tmp_path, monkeypatch, capsys):
    from netlqr_theory.cli import main
    from netlqr_theory.provenance import system_sha256
    from netlqr_theory.spec import load_system

    spec, cfg = _spec_sweep(tmp_path)
    monkeypatch.chdir(tmp_path)                           # a working directory where ../specs does not exist
    args = ["sweep", str(cfg), "--jobs", "1", "--no-progress", "--format", "json"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    assert (first["ran"], first["resumed"]) == (1, 0)
    sha_before = system_sha256(load_system(spec))
    assert main(args) == 0                                 # unchanged: nothing runs
    again = json.loads(capsys.readouterr().out)
    assert (again["ran"], again["resumed"]) == (0, 1)
    # edit sigma0 inside the spec file: the same configuration now names a different system
    data = json.loads(spec.read_text())
    data["sigma0"] = 0.5
    spec.write_text(json.dumps(data))
    assert main(args) == 0
    edited = json.loads(capsys.readouterr().out)
    assert (edited["ran"], edited["resumed"]) == (1, 0)
    rows = sweep.read_rows(tmp_path / "cfg" / "runs.sqlite")
    sha_after = system_sha256(load_system(spec))
    assert sha_after != sha_before and sorted(r["system_sha256"] for r in rows) == sorted([sha_before, sha_after])
    # the new run used the edited file: sigma0 enters the cost, so the recorded optimum moved
    new = next(r for r in rows if r["system_sha256"] == sha_after)
    old = next(r for r in rows if r["system_sha256"] == sha_before)
    assert new["optimal_cost"] > old["optimal_cost"]
    # the same content under another path (and the library version) is the same key
    copy = tmp_path / "copy.json"
    copy.write_bytes(spec.read_bytes())
    (a,) = sweep.expand({"systems": [str(spec)], "kappa": [1], "r": [2], "T": 5})
    (b,) = sweep.expand({"systems": [str(copy)], "kappa": [1], "r": [2], "T": 5})
    assert a.key == b.key and a.system != b.system
    assert f'"key_format":{sweep.KEY_FORMAT}' in a.key_text() and '"source_sha256":' in a.key_text()


def test_relative_spec_paths_resolve_from_the_configuration_folder(tmp_path, monkeypatch):
    spec, cfg = _spec_sweep(tmp_path)
    monkeypatch.chdir(tmp_path)
    (run,) = sweep.expand(sweep.load_config(cfg))        # the file's folder is the base
    assert run.system == str(spec.resolve())
    with pytest.raises(InputError, match="no such file"):  # a plain dict: the working directory
        sweep.expand(json.loads(cfg.read_text()))
    (same,) = sweep.expand(json.loads(cfg.read_text()), base=cfg.parent)
    assert same == run


def test_the_system_cache_sees_an_edited_file(tmp_path):
    spec, _ = _spec_sweep(tmp_path)
    s1 = sweep.load_run_system(str(spec))
    data = json.loads(spec.read_text())
    data["sigma0"] = 0.25
    spec.write_text(json.dumps(data))
    s2 = sweep.load_run_system(str(spec))
    assert s1.sigma0 == 0.0 and s2.sigma0 == 0.25
    assert sweep.load_run_system(str(spec)) is s2         # unchanged: the cached system


def test_a_file_changed_after_expand_is_refused_by_the_worker(tmp_path):
    spec, _ = _spec_sweep(tmp_path)
    (run,) = sweep.expand({"systems": [str(spec)], "kappa": [1], "r": [2], "T": 3})
    data = json.loads(spec.read_text())
    data["sigma0"] = 0.25
    spec.write_text(json.dumps(data))
    with pytest.raises(InputError, match="changed after the sweep was set up"):
        sweep.execute(run.canonical())


def test_rows_of_the_old_key_format_are_not_reused(tmp_path):
    """A database written before key format 2 (path-keyed, no system_sha256 column) is upgraded and
    its old rows never stand in for the current runs."""
    assert sweep.KEY_FORMAT == 3
    db = tmp_path / "old.sqlite"
    cfg = {"systems": ["example:line:4"], "kappa": [1], "r": [2], "T": 3}
    (run,) = sweep.expand(cfg)
    row = sweep.execute(run.canonical())
    old_cols = [c for c, _ in sweep.COLUMNS if c not in sweep.ADDED_COLUMNS]
    old_key = __import__("hashlib").sha256(json.dumps(
        {k: v for k, v in run.canonical().items() if k != "system_sha256"}, sort_keys=True,
        separators=(",", ":")).encode()).hexdigest()
    with sqlite3.connect(db) as con:
        con.execute(f"CREATE TABLE runs ({', '.join(f'{c} {t}' for c, t in sweep.COLUMNS if c in old_cols)})")
        con.execute(f"INSERT INTO runs ({', '.join(old_cols)}) VALUES ({', '.join('?' * len(old_cols))})",
                    [old_key if c == "key" else row.get(c) for c in old_cols])
    con.close()
    res = sweep.run_sweep([run], database=db, progress=False)
    assert (res.ran, res.skipped) == (1, 0)
    rows = sweep.read_rows(db)
    assert len(rows) == 2
    assert sorted((r["key_format"] or 0, bool(r["system_sha256"])) for r in rows) == [(0, False), (3, True)]


# ------------------------------------------------------------------ the code identity in the key
def test_a_run_recorded_by_other_code_is_not_reused(tmp_path, monkeypatch):
    """Editing a source file changes the code identity, hence every run's key: the stored run is not
    reused, it runs again, and both rows name the code that made them."""
    from netlqr_theory import provenance

    db = tmp_path / "s.sqlite"
    cfg = {"systems": ["example:line:4"], "kappa": [1], "r": [2], "T": 3}
    (before,) = sweep.expand(cfg)
    assert sweep.run_sweep([before], database=db, progress=False).ran == 1
    assert sweep.run_sweep(sweep.expand(cfg), database=db, progress=False).skipped == 1
    edited = dict(provenance.code_identity(), source_sha256="0" * 64)
    monkeypatch.setattr(provenance, "code_identity", lambda: dict(edited))
    (after,) = sweep.expand(cfg)
    assert after.code == edited and after.key != before.key
    res = sweep.run_sweep([after], database=db, progress=False)
    assert (res.ran, res.skipped) == (1, 0)
    assert sorted(r["source_sha256"] for r in sweep.read_rows(db)) == sorted(
        [before.code["source_sha256"], "0" * 64])
    # a worker running other code than the run was keyed on refuses it
    with pytest.raises(InputError, match="the code changed after the sweep was set up"):
        sweep.execute(before.canonical())


def test_editing_a_copied_source_file_changes_the_key(tmp_path):
    """The identity is computed from the files Python imports: a copy of the packages with one source
    file edited gives another key for the same run (a subprocess imports the copy)."""
    import shutil

    import netlqr_theory
    import proofs_check

    src = tmp_path / "src"
    for pkg in (netlqr_theory, proofs_check):
        shutil.copytree(Path(pkg.__file__).parent, src / pkg.__name__,
                        ignore=shutil.ignore_patterns("__pycache__"))
    code = ("import json; from netlqr_theory import sweep, provenance; "
            "(c,) = sweep.expand({'systems': ['example:line:4'], 'kappa': [1], 'r': [2], 'T': 3}); "
            "print(json.dumps([c.key, provenance.code_identity(), netlqr_theory_file()]))"
            ).replace("netlqr_theory_file()", "__import__('netlqr_theory').__file__")
    env = dict(os.environ, PYTHONPATH=str(src), NETLQR_NUM_THREADS="1")

    def key():
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                             cwd=tmp_path, timeout=300, check=True).stdout
        return json.loads(out)

    k1, id1, where = key()
    assert where.startswith(str(src))
    target = src / "netlqr_theory" / "algorithm.py"
    target.write_text(target.read_text() + "\n# edited\n")
    k2, id2, _ = key()
    assert id1["version"] == id2["version"] and id1["source_sha256"] != id2["source_sha256"]
    assert k1 != k2


def test_a_dask_sweep_without_dask_names_the_extra(tmp_path, monkeypatch, capsys):
    """Dask is an extra: without it a sweep on a scheduler fails with one line naming the extra."""
    import builtins

    real_import = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name == "distributed" or name.startswith(("distributed.", "dask")):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    configs = sweep.expand({"systems": ["example:line:4"], "kappa": [1], "r": [2], "T": 3})
    with pytest.raises(InputError, match=r"netlqr-theory\[dask\]"):
        sweep.run_sweep(configs, database=tmp_path / "s.sqlite", scheduler="tcp://127.0.0.1:1", progress=False)
    from netlqr_theory.cli import main

    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"systems": ["example:line:4"], "kappa": [1], "r": [2], "T": 3}))
    assert main(["sweep", str(cfg), "--database", str(tmp_path / "c.sqlite"), "--scheduler",
                 "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'netlqr-theory[dask]'" in err[0]


# ------------------------------------------------------------------ the store of systems and optima
def test_the_store_builds_each_entry_once_across_threads_and_stays_bounded():
    import threading

    store = sweep.SystemStore(maxsize=2)
    calls = []
    gate = threading.Event()

    def build():
        calls.append(1)
        gate.wait(5)
        return object()

    out = []
    threads = [threading.Thread(target=lambda: out.append(store.get("k", build))) for _ in range(4)]
    for t in threads:
        t.start()
    gate.set()
    for t in threads:
        t.join()
    assert len(calls) == 1 and len(out) == 4 and all(o is out[0] for o in out)
    store.get("a", object)
    store.get("b", object)
    assert len(store) == 2 and store.get("k", lambda: "rebuilt") == "rebuilt"      # the oldest went first
    kept = store.get("x", lambda: 1, keep=lambda v: False)
    assert kept == 1 and store.get("x", lambda: 2) == 2                               # not kept


def test_the_optimum_is_kept_by_content_not_by_object():
    from netlqr_theory.examples import paper_system
    from netlqr_theory.lqr import optimal_controller
    from netlqr_theory.provenance import system_sha256

    store = sweep.SystemStore()
    a, b = paper_system("line", n=4), paper_system("line", n=4)
    assert a is not b
    opt = store.optimum(a, system_sha256(a))
    assert store.optimum(b, system_sha256(b)) is opt                 # equal content: one optimum
    assert np.allclose(opt.K, optimal_controller(b).K)
    c = a.with_(sigma0=0.5)
    assert store.optimum(c, system_sha256(c)) is not opt
    system, digest = store.system("example:line:4", {})
    assert digest == system_sha256(a) and store.system("example:line:4", {})[0] is system
