"""The smaller points of the verify report and its commands: --T as any positive integer, epsilon in JSON,
the LaTeX of identifiers, the saved controller's method, the walks figure on a small graph."""
from __future__ import annotations

import csv
import json

import pytest

from netlqr_theory.cli import main
from netlqr_theory.latex import math_text


@pytest.mark.parametrize("text, value", [("1e9", 10**9), ("200000000000000", 2 * 10**14)])
def test_cli_T_accepts_any_positive_integer(text, value, capsys):
    assert main(["verify", "--example", "line", "--size", "4", "--T", text, "--sections", "initial,bounds",
                 "--iterates", "0", "--no-certify", "--quiet", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["settings"]["T"] == value and isinstance(d["settings"]["epsilon"], float)
    assert d["bounds"]["T_min"]["T"] == value


@pytest.mark.parametrize("text", ["2.5", "1e-2", "ten"])
def test_cli_T_refuses_what_is_not_an_integer(text, capsys):
    with pytest.raises(SystemExit) as e:                 # argparse refuses it: exit code 2, one line
        main(["verify", "--example", "line", "--size", "4", "--T", text, "--quiet"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--T" in err


@pytest.mark.parametrize("text", ["0", "-4"])
def test_cli_T_refuses_what_is_not_positive(text, capsys):
    assert main(["verify", "--example", "line", "--size", "4", "--T", text, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--T" in err


def test_latex_of_identifiers_and_possessives_is_balanced():
    for text in ("sigma_1(Q) = 0 (system.Q_positive_definite = False)", "Lemma 2's interaction holds",
                 "the K2_stabilizing term(s) are not real numbers", "rho^(kappa+1) and T_min = 3"):
        out = math_text(text)
        assert out.count("$") % 2 == 0 and "}_{" not in out and "$2's$" not in out and "($s$)" not in out
    assert "\\rho^{\\kappa+1}" in math_text("rho^(kappa+1)")


def test_figure_walks_default_kappa_fits_a_small_graph(tmp_path, capsys):
    out = tmp_path / "w"
    assert main(["figure", "walks", "--graph", "cycle:8", "--out", str(out), "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["kappa"] == 4 and any("largest distance" in n for n in d["notes"])
    rows = list(csv.DictReader(line for line in open(f"{out}.csv") if not line.startswith("#")))
    right = [r for r in rows if r.get("panel") == "right"]
    assert right and any(float(r["max_count"]) > 0 for r in right)        # the right panel is not empty


def test_saved_controller_names_a_tie():
    from types import SimpleNamespace as NS

    from netlqr_theory.cli.controllers import tie_note

    b = NS(best_method="sdp+pgd", candidates=[NS(method="sdp+pgd", cost=5.0), NS(method="truncation+pgd", cost=5.0)])
    assert "tie" in tie_note(b, "truncation+pgd", 5.0)
    assert "lowest cost" in tie_note(b, "truncation+pgd", 4.0)
    assert tie_note(b, "sdp+pgd", 5.0) is None
