"""netlqr reproduce: parts run once, are skipped when finished and unchanged, rerun when their files
are missing or changed, failures are recorded and retried; reproduce.json carries times and provenance."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from netlqr_theory.cli import reproduce as rp
from netlqr_theory.provenance import file_sha256


def _writer(name: str, files, text: str = "x", rc: int = 0) -> rp.Part:
    """A cheap part: a Python one-liner that writes ``files`` (in the working directory given as argv[1])."""
    code = ("import sys, pathlib; d = pathlib.Path(sys.argv[1]); "
            f"[(d / f).write_text({text!r} + f) for f in {list(files)!r}]; sys.exit({rc})")
    return rp.Part(name, ("-c", code), tuple(files))


def _parts(out: Path, rc_b: int = 0):
    a = _writer("a", ["a.txt"])
    b = _writer("b", ["b1.txt", "b2.txt"], rc=rc_b)
    # argv[1] of the one-liner is the output directory
    return [rp.Part(p.name, p.argv + (str(out),), p.files) for p in (a, b)]


def test_parts_run_once_and_are_skipped_when_finished(tmp_path):
    logs = []
    first = rp.reproduce(tmp_path, _parts(tmp_path), log=logs.append, command="netlqr reproduce --out X")
    assert first["ran"] == ["a", "b"] and first["skipped"] == [] and first["failed"] == []
    state = json.loads((tmp_path / rp.STATE_FILE).read_text())
    assert state["parts"]["b"]["files"] == {f: file_sha256(tmp_path / f) for f in ("b1.txt", "b2.txt")}
    assert state["parts"]["a"]["seconds"] >= 0 and state["provenance"]["command"] == "netlqr reproduce --out X"
    assert set(state["provenance"]) >= {"command", "version", "spec_sha256", "created"}
    logs.clear()
    again = rp.reproduce(tmp_path, _parts(tmp_path), log=logs.append)
    assert again["ran"] == [] and again["skipped"] == ["a", "b"]
    assert all("already finished" in m and "skipped" in m for m in logs)
    assert again["parts"]["a"]["finished_at"] == first["parts"]["a"]["finished_at"]     # the record is kept
    # --redo runs them again
    assert rp.reproduce(tmp_path, _parts(tmp_path), redo=True)["ran"] == ["a", "b"]


def test_a_missing_or_changed_file_reruns_only_its_part(tmp_path):
    rp.reproduce(tmp_path, _parts(tmp_path))
    (tmp_path / "b2.txt").write_text("edited by hand")
    logs = []
    res = rp.reproduce(tmp_path, _parts(tmp_path), log=logs.append)
    assert res["ran"] == ["b"] and res["skipped"] == ["a"] and any("b2.txt changed" in m for m in logs)
    assert (tmp_path / "b2.txt").read_text() == "xb2.txt"
    (tmp_path / "a.txt").unlink()
    res = rp.reproduce(tmp_path, _parts(tmp_path), log=logs.append)
    assert res["ran"] == ["a"] and any("a.txt is missing" in m for m in logs)
    # a changed command is a different part
    changed = _parts(tmp_path)
    changed[0] = rp.Part("a", changed[0].argv + ("extra",), changed[0].files)
    assert rp.reproduce(tmp_path, changed)["ran"] == ["a"]


def test_a_part_made_by_other_code_runs_again(tmp_path, monkeypatch):
    """Each part records the code identity that ran it; after a source file is edited (another
    source hash) a finished part with unchanged files is not taken as done."""
    from netlqr_theory import provenance

    first = rp.reproduce(tmp_path, _parts(tmp_path))
    assert first["parts"]["a"]["code"] == provenance.code_identity() == first["code"]
    assert first["provenance"]["code"] == first["code"]
    assert {"numpy", "scipy", "python-flint", "cvxpy", "clarabel", "scs"} <= set(
        first["provenance"]["environment"]["packages"])
    edited = dict(provenance.code_identity(), source_sha256="f" * 64)
    monkeypatch.setattr(provenance, "code_identity", lambda: dict(edited))
    logs = []
    res = rp.reproduce(tmp_path, _parts(tmp_path), log=logs.append)
    assert res["ran"] == ["a", "b"] and res["skipped"] == []
    assert any("made by other code" in m for m in logs)
    assert res["parts"]["b"]["code"] == edited
    assert rp.reproduce(tmp_path, _parts(tmp_path))["skipped"] == ["a", "b"]     # the same code again: done


def test_a_failed_part_is_recorded_the_rest_runs_and_a_retry_runs_only_it(tmp_path):
    parts = _parts(tmp_path, rc_b=3)
    parts = [parts[1], parts[0]]                          # the failing one first
    res = rp.reproduce(tmp_path, parts)
    assert res["failed"] == ["b"] and res["ran"] == ["a"]
    assert res["parts"]["b"]["status"] == "failed" and res["parts"]["b"]["returncode"] == 3
    res = rp.reproduce(tmp_path, _parts(tmp_path))
    assert res["ran"] == ["b"] and res["skipped"] == ["a"] and res["failed"] == []


def test_exit_code_zero_without_the_files_is_a_failure(tmp_path):
    part = rp.Part("quiet", ("-c", "pass"), ("never.txt",))
    res = rp.reproduce(tmp_path, [part])
    assert res["failed"] == ["quiet"] and "never.txt not written" in res["parts"]["quiet"]["message"]


def test_stdout_parts_are_written_whole_or_not_at_all(tmp_path):
    ok = rp.Part("ok", ("-c", "print('table')"), ("t.md",), stdout="t.md")
    bad = rp.Part("bad", ("-c", "print('half'); raise SystemExit(2)"), ("u.md",), stdout="u.md")
    res = rp.reproduce(tmp_path, [ok, bad])
    assert (tmp_path / "t.md").read_text() == "table\n" and not (tmp_path / "u.md").exists()
    assert not list(tmp_path.glob(".*.partial")) and res["failed"] == ["bad"]


def test_default_parts_keep_the_gap_database_inside_dir(tmp_path):
    parts = {p.name: p for p in rp.default_parts(tmp_path, jobs=2)}
    assert list(parts) == list(rp.PART_NAMES) == ["table-walks", "table-bounds", "figure-walks", "figure-gap",
                                                  "proofs"]
    gap = parts["figure-gap"].argv
    assert gap[gap.index("--database") + 1] == str(tmp_path / "gap.sqlite") and "--force" not in gap
    assert gap[gap.index("--jobs") + 1] == "2"
    assert parts["proofs"].argv[:2] == ("-m", "proofs_check")
    assert "--force" in {p.name: p for p in rp.default_parts(tmp_path, force=True)}["figure-gap"].argv


def test_cli_summary_resume_and_errors(tmp_path, capsys, monkeypatch):
    from netlqr_theory.cli import main

    out = tmp_path / "repro"
    monkeypatch.setattr(rp, "default_parts", lambda d, jobs=None, force=False: [
        rp.Part("table-walks", ("-c", "print('walks')"), ("table_walks.md",), stdout="table_walks.md"),
        rp.Part("proofs", ("-c", "print('proofs')"), ("proofs_report.md",), stdout="proofs_report.md")])
    assert main(["reproduce", "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "[reproduce 1/2] table-walks" in cap.err and "done in" in cap.err
    assert "table-walks" in cap.out and "finished" in cap.out
    assert main(["reproduce", "--out", str(out), "--parts", "proofs", "--format", "json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["skipped"] == ["proofs"] and "already finished" in cap.err
    for argv, fragment in ([["--out", str(out), "--parts", "nope"], "unknown part"],
                           [["--out", str(out / rp.STATE_FILE)], "not a directory"],
                           [["--out", str(tmp_path / "no" / "such")], "does not exist"],
                           [["--out", str(out), "--jobs", "0"], "--jobs"]):
        assert main(["reproduce", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err


@pytest.mark.slow
def test_real_table_parts_resume(tmp_path, capsys):
    from netlqr_theory.cli import main

    assert main(["reproduce", "--out", str(tmp_path), "--parts", "table-walks"]) == 0
    text = (tmp_path / "table_walks.md").read_text()
    assert "Grid" in text or "grid" in text
    capsys.readouterr()
    assert main(["reproduce", "--out", str(tmp_path), "--parts", "table-walks"]) == 0
    assert "skipped" in capsys.readouterr().out


def _waiter(name: str, out: Path, wait_for: str, timeout: float) -> rp.Part:
    """A background part that writes its file only once ``wait_for`` exists (exit 4 after ``timeout`` s)."""
    code = ("import sys, time, pathlib; d = pathlib.Path(sys.argv[1]); t = time.time() + float(sys.argv[2])\n"
            f"while not (d / {wait_for!r}).exists():\n"
            "    time.sleep(0.02)\n"
            "    if time.time() > t: sys.exit(4)\n"
            f"(d / {name + '.txt'!r}).write_text('seen')")
    return rp.Part(name, ("-c", code, str(out), str(timeout)), (name + ".txt",), background=True)


def test_the_background_part_runs_beside_the_others(tmp_path):
    """The background part (listed first) finishes only if the part after it runs meanwhile."""
    a = _parts(tmp_path)[0]
    res = rp.reproduce(tmp_path, [_waiter("g", tmp_path, "a.txt", 60), a])
    assert res["ran"] == ["g", "a"] and res["failed"] == [] and res["concurrent"] == ["g"]
    assert (tmp_path / "g.txt").read_text() == "seen"
    other = tmp_path / "seq"
    other.mkdir()
    res = rp.reproduce(other, [_waiter("g", other, "a.txt", 1.0), _parts(other)[0]], concurrent=False)
    assert res["failed"] == ["g"] and res["ran"] == ["a"] and res["concurrent"] == []


def test_json_summary_is_alone_on_stdout_when_a_part_prints(tmp_path, capfd, monkeypatch):
    """A part without an output file (the walk figure prints the files it wrote) prints to standard error:
    ``--format json`` on standard output stays one JSON document."""
    from netlqr_theory.cli import main

    out = tmp_path / "repro"
    code = "import sys, pathlib; print('wrote', sys.argv[1]); pathlib.Path(sys.argv[1]).write_text('x')"
    monkeypatch.setattr(rp, "default_parts", lambda d, jobs=None, force=False: [
        rp.Part("figure-walks", ("-c", code, str(Path(d) / "w.txt")), ("w.txt",))])
    assert main(["reproduce", "--out", str(out), "--format", "json"]) == 0
    cap = capfd.readouterr()
    assert json.loads(cap.out)["ran"] == ["figure-walks"] and "wrote" in cap.err
