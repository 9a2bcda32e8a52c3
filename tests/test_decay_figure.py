"""The decay figure: what it draws is what decay measures; files, provenance, options, refusals."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import netlqr_theory as nt
from netlqr_theory import decay
from netlqr_theory.decay_figure import csv_rows, decay_data
from netlqr_theory.errors import UnstableControllerError

from test_stabilize import rgg_system

REPO = Path(__file__).resolve().parents[1]


def _read_csv(path):
    lines = Path(path).read_text().splitlines()
    assert lines[0].startswith("# provenance: ")
    prov = json.loads(lines[0][len("# provenance: "):])
    return prov, list(csv.DictReader(lines[1:]))


def test_data_is_the_measurement_and_curves_are_envelopes():
    s = nt.paper_system("line", n=7)
    d = decay_data(s, s.K0, controller="K0", t_max=10)
    m = decay.measure_ed(s, s.K0)
    assert np.array_equal(d.ed.epsilon, m.epsilon) and d.ed.max_epsilon == m.max_epsilon
    floor = decay.NOISE_FLOOR * max(m.max_epsilon)
    for k, f, v in zip(d.ed.kappas, d.fit_curve, m.max_epsilon):
        assert f == pytest.approx(d.ed.C * d.ed.rho ** (k + 1), rel=1e-12)
        if v > floor:
            assert f >= v * (1 - 1e-9)                         # the fit is an envelope of the fitted points
    l1 = decay.lemma1_check(s, s.K0, t_max=10)
    assert d.lemma_bounds[0].verdict == l1.verdict and "t <= 10" in d.lemma_bounds[0].note
    for b in d.lemma_bounds:
        if b.drawn:                                            # through the smallest C: touches, never below
            ratios = [v / c for v, c in zip(m.max_epsilon, b.curve(d.ed.kappas))]
            assert max(ratios) == pytest.approx(1.0, rel=1e-9)
        else:
            assert b.curve(d.ed.kappas) is None and (b.verdict == "violated" or not (b.rho and 0 < b.rho < 1))
    g = decay.gradient_error_profile(s, s.K0)
    assert d.gradient.max_error == g.max_error
    rows = csv_rows(d)
    assert [float(r["value"]) for r in rows if r["series"] == "max_epsilon"] == list(m.max_epsilon)
    assert "DecayFigureData(" in repr(d) and "array" not in repr(d)


def test_unstable_controller_is_refused_naming_the_way_out():
    s = nt.paper_system("cycle", n=5)
    with pytest.raises(UnstableControllerError, match="netlqr controllers SPEC --save"):
        decay_data(s, s.K0 - 2.0 * np.eye(5))


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    s = rgg_system(n=6, seed=4)
    res = nt.stabilizing_controller(s, 1, sdp=False)
    p = tmp_path_factory.mktemp("decay") / "rgg6.json"
    nt.save_system(s.with_(K0=res.K), p)
    return p


def test_cli_writes_files_with_provenance(spec, tmp_path, capsys):
    from PIL import Image

    from netlqr_theory.cli import main
    from netlqr_theory.provenance import file_sha256

    out = tmp_path / "dec"
    assert main(["figure", "decay", str(spec), "--out", str(out), "--format", "png,csv", "--t-max", "8"]) == 0
    text = capsys.readouterr().out
    assert "wrote" in text and "uncertified" in text
    assert (tmp_path / "dec.png").exists() and (tmp_path / "dec.csv").exists()
    assert not (tmp_path / "dec.pdf").exists()                 # --format chooses the files
    prov, rows = _read_csv(tmp_path / "dec.csv")
    assert prov["spec_sha256"] == file_sha256(spec) and {"command", "version", "created"} <= set(prov)
    png = json.loads(Image.open(tmp_path / "dec.png").text["provenance"])
    assert png == prov
    s = nt.load_system(spec)
    m = decay.measure_ed(s, s.K0)
    got = [float(r["value"]) for r in rows if r["series"] == "max_epsilon"]
    assert np.allclose(got, m.max_epsilon, rtol=1e-12, atol=0)
    # --controller K_star draws another controller's decay
    assert main(["figure", "decay", str(spec), "--out", str(tmp_path / "star"), "--format", "csv",
                 "--controller", "K_star", "--t-max", "8"]) == 0
    _, rows_star = _read_csv(tmp_path / "star.csv")
    ks = nt.optimal_controller(s).K
    want = decay.measure_ed(s, ks).max_epsilon
    got_star = [float(r["value"]) for r in rows_star if r["series"] == "max_epsilon"]
    assert np.allclose(got_star, want, rtol=1e-9) and not np.allclose(got_star, got)


@pytest.mark.parametrize("args,fragment", [
    (["--out", str(REPO / "docs" / "figures" / "gap_figure"), "--format", "png"], "tracked by git"),
    (["--format", "svg"], "--format"),
    (["--format", "csv", "--controller", "K_star", "--K0", "x.json"], "--K0"),
    (["--out", "/nonexistent-dir/x"], "does not exist"),
    (["--t-max", "0"], "--t-max"),
])
def test_cli_refusals_are_one_line(spec, args, fragment, capsys):
    from netlqr_theory.cli import main

    assert main(["figure", "decay", str(spec), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err


def test_cli_unstable_K0_points_to_controllers_save(spec, tmp_path, capsys):
    from netlqr_theory.cli import main

    s = rgg_system(n=6, seed=4)                                # K0 = 0, open loop unstable
    p = tmp_path / "open.json"
    nt.save_system(s, p)
    assert main(["figure", "decay", str(p), "--out", str(tmp_path / "x"), "--format", "csv"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "netlqr controllers SPEC --save K0.json" in err
    assert not (tmp_path / "x.csv").exists()
    # --K0 FILE takes the controller from another spec (here the stabilized one)
    assert main(["figure", "decay", str(p), "--K0", str(spec), "--out", str(tmp_path / "x"), "--format", "csv",
                 "--t-max", "3", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["t_max"] == 3 and all("t <= 3" in b["note"] for b in summary["lemma_bounds"])
    _, rows = _read_csv(tmp_path / "x.csv")
    want = decay.measure_ed(s, nt.load_system(spec).K0).max_epsilon
    assert np.allclose([float(r["value"]) for r in rows if r["series"] == "max_epsilon"], want, rtol=1e-12)


def test_lemma_rate_is_drawn_unless_the_hypotheses_are_violated():
    from netlqr_theory.decay_figure import _lemma_bound

    s = nt.paper_system("line", n=7)
    m = decay.measure_ed(s, s.K0)
    for verdict in ("holds", "inconclusive"):
        b = _lemma_bound("lem:conditionsForLQR2: test", verdict, 0.6, m)
        assert b.drawn and b.C == pytest.approx(m.C_at(0.6))
        curve = b.curve(m.kappas)
        assert all(c >= v * (1 - 1e-12) for c, v in zip(curve, m.max_epsilon))
        assert max(v / c for v, c in zip(m.max_epsilon, curve)) == pytest.approx(1.0)
    for verdict, rho in (("violated", 0.6), ("holds", 1.5), ("holds", None)):
        b = _lemma_bound("x: y", verdict, rho, m)
        assert not b.drawn and b.curve(m.kappas) is None
