"""Malformed command lines: one ``error:`` line on stderr and exit code 2, checked before any work.

Each case here was found by feeding malformed arguments to ``netlqr``; before the fixes they ended in
a traceback, exited 0 with a silently wrong or empty result, or failed only after the computation.
"""
from __future__ import annotations

import json
import sqlite3

import pytest

from netlqr_theory.cli import main
from netlqr_theory.examples import paper_system
from netlqr_theory.spec import save_system


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "line5.json"
    save_system(paper_system("line", n=5), path)
    return str(path)


def _fails(capsys, argv, fragment, code=2):
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == code, (argv, err)
    assert len(err) == 1 and err[0].startswith("error:"), err
    assert fragment in err[0], err[0]


E5 = ["--example", "line", "--size", "5"]


@pytest.mark.parametrize("argv, fragment", [
    (["walks"], "needs a sub-command: count"),
    (["table"], "needs a sub-command: bounds, walks"),
    (["verify", "--example", "", "--size", "3"], "--example is empty"),
    (["verify", "", "--size", "3"], "empty file name"),
    (["verify", *E5, "--sections", "bogus"], "unknown section(s) ['bogus']"),
    (["verify", *E5, "--sections", ","], "no section named"),
    (["verify", *E5, "--iterates", "-1"], "--iterates must be at least 0"),
    (["verify", *E5, "--iterates", "100000000"], "--iterates must be at most 100000"),
    (["verify", *E5, "--sdp", "--sdp-time-limit", "0"], "--sdp-time-limit"),
    (["verify", *E5, "--sdp-route", "bogus"], "--sdp-route 'bogus'"),
    (["verify", *E5, "--sdp-route", "clarabel-structured"], "--sdp-route"),
    (["verify", *E5, "--sigma0", "1e200"], "sigma0 = 1e+200 is too large"),
    (["verify", *E5, "--sigma0", "0.8"], "contradicts the stated Psi"),
    (["verify", *E5, "--sigma0", "inf"], "sigma0 must be a finite non-negative number"),
    (["verify", *E5, "--sigma0", "-1"], "sigma0 must be a finite non-negative number"),
    (["controllers", *E5, "--no-sdp", "--sdp-route", "bogus"], "--sdp-route 'bogus'"),
    (["table", "bounds", "--example", ","], "names no system"),
    (["table", "bounds", "--example", "line", "--final-gap", "0"], "--final-gap"),
    (["table", "bounds", "--example", "line", "--final-gap", "100000000"], "--final-gap"),
    (["figure", "gap", "--graphs", ","], "names no graph"),
    (["figure", "gap", "--graphs", "line", "--size", "cycle=5", "--no-plot"], "not among --graphs"),
    (["figure", "gap", "--graphs", "line", "--size", "line=x", "--no-plot"], "GRAPH=N"),
    (["figure", "gap", "--graphs", "line", "--size", "line=1", "--no-plot"], "at least 2"),
    (["figure", "gap", "--graphs", "line", "--noise-rho", "0.5", "--no-plot"], "--estimator surrogate only"),
    (["figure", "gap", "--graphs", "line", "--estimator", "surrogate", "--noise-rho", "nan", "--no-plot"],
     "--noise-rho must be in [0, 1)"),
    (["figure", "gap", "--graphs", "line", "--out", ""], "must name the output files"),
    (["figure", "gap", "--graphs", "line", "--jobs", "0", "--no-plot"], "--jobs must be at least 1"),
    (["figure", "gap", "--graphs", "line", "--values", "\u0665", "--no-plot"], "in ASCII digits"),
    (["proofs", "--budget", "100000000"], "--budget must be an integer from 0 to"),
    (["table", "walks", "--graph", "line:5", "--family", "bogus"], "not both"),
])
def test_refused_before_any_work(capsys, argv, fragment):
    _fails(capsys, argv, fragment)


def test_spec_options_that_do_not_apply(capsys, spec):
    _fails(capsys, ["verify", spec, "--sigma0", "0.3"], "--sigma0 applies to --example only")
    _fails(capsys, ["controllers", spec, "--sigma0", "0.3"], "--sigma0 applies to --example only")
    _fails(capsys, ["table", "bounds", spec, "--sigma0", "0.3"], "--sigma0 applies to the paper systems")


def test_output_paths_are_checked_before_the_work(capsys, tmp_path):
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"systems": ["example:line:4"], "kappa": [1], "r": [2], "T": 3}))
    db = tmp_path / "c.sqlite"
    for out in (str(tmp_path / "missing" / "out.txt"), str(tmp_path), ""):
        _fails(capsys, ["sweep", str(cfg), "--database", str(db), "--no-progress", "--output", out], "--output")
    assert not db.exists()                                         # nothing ran
    _fails(capsys, ["proofs", "--select", "Lemma", "--budget", "0", "--output", str(tmp_path / "no" / "x.md")],
           "does not exist")
    _fails(capsys, ["figure", "gap", "--graphs", "line", "--out", str(tmp_path) + "/"], "not a file prefix")
    _fails(capsys, ["figure", "gap", "--graphs", "line", "--out", str(tmp_path / "no" / "fig")], "does not exist")


@pytest.mark.parametrize("content, fragment", [
    ("[1, 2]", "must be a JSON object"),
    ('"x"', "must be a JSON object"),
    ("null", "must be a JSON object"),
    ('{"systems": ["example:line:4"], "database": 5}', "'database' must be a file name"),
    ('{"systems": ["example:line:4"], "kappa": []}', "kappa: an empty list gives no runs"),
    ('{"systems": ["example:line:4"], "eta": [' + "9" * 400 + "]}", "too large"),
    ('{"systems": ["example:line:4"], "T": [' + "9" * 5000 + "]}", "unreadable JSON number"),
    ("[" * 100000 + "]" * 100000, "nested too deeply"),
    ('{"systems": ["example:line:4"], "estimator": ["montecarlo"], '
     '"options": {"sigma0": 0.1, "montecarlo": {"trajectories": 1000000000000}}}', "stored numbers"),
])
def test_bad_sweep_configurations(capsys, tmp_path, content, fragment):
    cfg = tmp_path / "c.json"
    cfg.write_text(content)
    _fails(capsys, ["sweep", str(cfg), "--no-progress"], fragment)


def test_a_foreign_database_is_refused(capsys, tmp_path):
    db = tmp_path / "x.sqlite"
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE runs (x INTEGER)")
    con.commit()
    con.close()
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"systems": ["example:line:4"], "kappa": [1], "r": [2], "T": 3}))
    _fails(capsys, ["sweep", str(cfg), "--database", str(db), "--no-progress"], "not a sweep database")
    _fails(capsys, ["sweep", "--export", "csv", "--database", str(db)], "not a sweep database")
    _fails(capsys, ["sweep", str(cfg), "--database", str(db), "--jobs", "0"], "--jobs must be at least 1")


def test_an_unwritable_standard_output_is_one_error_line(capsys, monkeypatch):
    import sys

    class Full:
        def write(self, text):
            raise OSError(28, "No space left on device")

        def flush(self):
            pass

    monkeypatch.setattr(sys, "stdout", Full())
    rc = main(["walks", "count", "--graph", "line:5", "--t", "2", "--source", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and err == ["error: No space left on device"]
