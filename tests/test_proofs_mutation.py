"""The verdict sheet a referee would sign (issue 15): every check able to fail (the mutation harness), the
library's own counterexamples as instances, severity, norms, figures, ``--spec`` and one source of truth."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import find, settings
from hypothesis import strategies as st

from proofs_check import classify, known, mutation, registry, runner
from proofs_check.model import SEVERITIES, Conclusion, Decision, Entry, Hypothesis, Instances, Mutant, decide_le

ENTRIES = registry.entries()


def _one(label: str, part: str) -> Entry:
    hits = [e for e in ENTRIES if e.label == label and part == e.reading] or \
        [e for e in ENTRIES if e.label == label and part in e.reading]
    assert len(hits) == 1, [e.reading for e in hits]
    return hits[0]


def _toy(conclusion, *, explicit, mutants=()):
    return Entry("toy", "lemma", "test", "toy", (), Conclusion("toy", conclusion), Instances(explicit=explicit),
                 mutants=tuple(mutants))


# ---------------------------------------------------------------- the harness
def test_a_check_that_cannot_fail_does_not_say_holds():
    res = runner.run_entry(_toy(lambda x: Decision(math.isfinite(x)), explicit=lambda: [1.0, 2.0]), budget=0)
    assert res.verdict == "inconclusive" and res.evidence["reason"] == mutation.CANNOT_FAIL
    assert res.evidence["unmutated"]["instances_with_hypotheses"] == 2
    assert res.mutants and all(m["verdict"] == "holds" for m in res.mutants)


def test_a_sharp_check_holds_with_its_mutants_killed():
    res = runner.run_entry(_toy(lambda x: decide_le(x, 1.5 * x), explicit=lambda: [1.0, 3.0]), budget=0)
    assert res.verdict == "holds"
    assert [m["verdict"] for m in res.mutants] == ["violated", "violated"]


def test_the_shift_mutant_moves_the_side_by_the_smallest_margin():
    """x <= x + 10 holds with margin 10 everywhere; a factor 2 does not break it at x = 1 (1 <= 5.5) but
    the side moved by the smallest margin does."""
    res = runner.run_entry(_toy(lambda x: decide_le(x, x + 10.0), explicit=lambda: [1.0]), budget=0)
    assert res.verdict == "holds" and res.evidence["min_margin"] == 10.0
    assert [m["verdict"] for m in res.mutants] == ["holds", "violated"]


def test_an_explicit_mutant_rescues_a_boolean_check():
    ok = Mutant("the value must exceed 5", lambda x: Decision(x > 5))
    res = runner.run_entry(_toy(lambda x: Decision(x > 0), explicit=lambda: [1.0], mutants=[ok]), budget=0)
    assert res.verdict == "holds" and res.mutants[-1] == {"description": ok.description, "verdict": "violated",
                                                          "killed_on": "1.0"}


def test_vacuous_entries_report_their_mutants_vacuous():
    e = Entry("toy", "lemma", "test", "toy", (Hypothesis("never", lambda x: Decision(False)),),
              Conclusion("toy", lambda x: decide_le(x, 2 * x)), Instances(explicit=lambda: [1.0]))
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "vacuous" and {m["verdict"] for m in res.mutants} == {"vacuous"}


FAST = [("sigma_K", "as printed"), ("setup:local-costs", "as printed"), ("def:Mr", "'if' reading"),
        ("condition:T condition", "on numbers"), ("setup:r-diameter-centralized", "diameter"),
        ("definition:walk", "consecutive nodes adjacent in G(r)"), ("appen:lem:SEDplusSEDandSEDtimesSED", "X + Y")]


@pytest.mark.parametrize("label,part", FAST)
def test_mutation_harness_fast_sample(label, part):
    """A sample of the registry (fast): each entry decides, and every "holds" has a killed mutant."""
    res = runner.run_entry(_one(label, part), budget=3)
    assert res.verdict in ("holds", "violated"), (res.verdict, res.evidence)
    assert mutation.killed(res.mutants), res.mutants
    assert res.instances


@pytest.mark.slow
def test_mutation_harness_over_the_whole_registry():
    results = runner.run(budget=4)
    s = runner.summary(results)
    assert s["mutation"]["holds_killed"] == s["mutation"]["holds"] == s["holds"]
    for r in results:
        if r.verdict == "holds":
            assert mutation.killed(r.mutants), r.key
        if r.verdict == "violated":
            assert r.severity in SEVERITIES, r.key
        assert all(set(m) >= {"description", "verdict"} for m in r.mutants)


# --------------------------------------------------- known instances and the two false "holds"
def test_the_printed_L_bar_is_violated_on_the_smoothness_counterexample():
    case = known.known_cases()[0]
    assert case.name.startswith("smoothness counterexample")
    e = _one("equ:bar L", "as_printed")
    res = runner.run_entry(e, budget=0, paper=False)          # explicit + known instances
    assert res.verdict == "violated" and res.evidence["source"] == "known"
    d = res.evidence["detail"]
    assert d["empirical"] == pytest.approx(252.4, abs=0.5) and d["L_bar"] == pytest.approx(85.7, abs=0.05)
    assert res.severity == "substantive" and res.consequence
    nat = runner.run_entry(_one("equ:bar L", "natural"), budget=0, paper=False)
    assert nat.verdict == "holds"


def test_the_descent_step_with_the_printed_L_bar_is_violated():
    res = runner.run_entry(_one("corollary:diff between C(K') and C(K)", "as_printed"), budget=0, paper=False)
    assert res.verdict == "violated" and res.evidence["source"] == "known"
    d = res.evidence["detail"]
    assert d["lhs"] == pytest.approx(-1.9e-4, rel=0.05) and d["rhs"] == pytest.approx(-2.6e-4, rel=0.05)


def test_known_instances_are_what_they_say():
    cs = {k.name.split(" (")[0]: c for k, c in zip(known.KNOWN, known.known_cases())}
    assert np.linalg.cond(cs["ill-conditioned Q and R"].system.Q) == pytest.approx(1e6)
    F = cs["near-marginal closed loop"].system.A
    assert max(abs(np.linalg.eigvals(F))) == pytest.approx(0.995)
    N = cs["non-normal closed loop"].system.A
    assert np.linalg.norm(N, 2) > 4 * max(abs(np.linalg.eigvals(N)))


@pytest.mark.parametrize("kind", ["ill_conditioned", "near_marginal", "non_normal"])
def test_stress_strategies(kind):
    from netlqr_theory import strategies as nst

    from hypothesis import Phase

    cfg = settings(max_examples=200, derandomize=True, database=None, deadline=None, phases=[Phase.generate])
    if kind == "ill_conditioned":
        s = find(nst.stress_systems(kind, max_agents=3), lambda s: np.linalg.cond(s.Q) > 1e3, settings=cfg)
        assert np.linalg.cond(s.Q) > 1e3
    elif kind == "near_marginal":
        s = find(nst.stress_systems(kind, max_agents=3), lambda s: True, settings=cfg)
        assert 0.97 - 1e-12 <= max(abs(np.linalg.eigvals(s.A))) <= 0.989 + 1e-12
    else:
        s = find(nst.stress_systems(kind, max_agents=3), lambda s: s.n >= 2, settings=cfg)
        rho = max(abs(np.linalg.eigvals(s.A)))
        assert np.linalg.norm(s.A, 2) > 10 * rho and rho < 1


def test_the_generated_search_is_steered_toward_the_smallest_margin():
    """hypothesis target(): with a budget that random draws rarely meet, the steered search finds the
    only violations (x within 1e-3 of the top of its range)."""
    e = Entry("toy", "lemma", "test", "x <= 0.999", (), Conclusion("x <= 0.999", lambda x: decide_le(x, 0.999)),
              Instances(generated=lambda: st.integers(0, 10 ** 6).map(lambda k: k / 10 ** 6)))
    assert runner.run_entry(e, budget=200).verdict == "violated"


# ------------------------------------------------------------ severity, norms, removed claims
def test_every_violated_entry_of_the_registry_is_classified():
    """Every entry that is violated on the committed sheet has a classification (not the default)."""
    from proofs_check.docs_sync import SHEET, parse_sheet

    sheet = parse_sheet(SHEET.read_text())
    by_key = {(e.label, e.reading): e for e in ENTRIES}
    unclassified = [k for k, v in sheet.items() if v == "violated" and k in by_key
                    and not classify.classified(by_key[k])]
    assert not unclassified, unclassified


def test_the_norm_of_bound_on_CKbf_is_two_readings():
    spec = _one("equ: bound on CKbf", "spectral norm")
    frob = _one("equ: bound on CKbf", "Frobenius norm")
    r1 = runner.run_entry(spec, budget=0, paper=False, known=False)
    r2 = runner.run_entry(frob, budget=0, paper=False, known=False)
    assert r1.verdict == "violated" and r1.severity == "reading" and "spectral" in r1.norm
    assert r2.verdict == "holds" and "Frobenius" in r2.norm


def test_claims_the_paper_does_not_make_are_not_entries():
    readings = [(e.label, e.reading) for e in ENTRIES]
    assert not any("tightness" in r for _, r in readings)
    assert not any("within kappa hops" in r for lab, r in readings if lab == "tab:theoretical_bound")
    assert not any("on other systems" in r for lab, r in readings if lab == "alg:main")
    assert not any(lab == "lem:gradient_approximation" and "ED fit" in r and r.startswith("(b)") for lab, r in readings)
    assert not any("closed range" in r for lab, r in readings if lab == "corollary: large enough kappa")


def test_lemma2_rate_reading_is_inconclusive_not_violated():
    res = runner.run_entry(_one("lem:conditionsForLQR2", "tightest constants found, rate reading"), budget=0,
                           known=False)
    assert res.verdict == "inconclusive"
    assert "no contradiction is proved" in json.dumps(res.evidence)


def test_figures_have_entries_read_from_the_committed_data():
    res = runner.run_entry(_one("fig:number of walks in 4-regular graph", "as printed"), budget=0)
    assert res.verdict == "holds" and mutation.killed(res.mutants)
    assert "n = 441" in res.instances[0]
    gap = runner.run_entry(_one("fig: relative performance gap with kappa and r", "straight line"), budget=0)
    assert gap.verdict == "violated" and gap.severity == "substantive"
    assert len(gap.evidence["counterexample"]["sha256"]) == 64


# -------------------------------------------------------------- interfaces
def test_json_interface_fields():
    from proofs_check import report

    res = [runner.run_entry(_one("sigma_K", "as printed"), budget=0),
           runner.run_entry(_one("def:Mr", "'iff' reading"), budget=0)]
    doc = report.to_json(res, command="test", budget=0)
    for e in doc["entries"]:
        assert {"label", "reading", "verdict", "evidence", "mutants", "severity", "instances"} <= set(e)
        assert all(set(m) >= {"description", "verdict"} for m in e["mutants"])
    assert doc["entries"][1]["severity"] == "reading" and doc["entries"][0]["severity"] is None
    assert set(doc["summary"]["by_severity"]) == set(SEVERITIES)
    assert {"entries", "killed"} <= set(doc["summary"]["mutation"])
    json.dumps(doc, allow_nan=False)


def test_proofs_spec_runs_the_entries_that_apply(capsys, tmp_path):
    from netlqr_theory.cli import main

    assert main(["proofs", "--spec", "examples/tutorial_rgg12.json", "--select", "sigma_K", "--format", "json",
                 "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [e["verdict"] for e in doc["entries"]] == ["holds"]
    assert doc["entries"][0]["instances"][0].startswith("examples/tutorial_rgg12.json (n = 12")
    assert main(["proofs", "--spec", "examples/tutorial_rgg12.json", "--select", "tab:theoretical_bound",
                 "--format", "json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert not doc["entries"] and doc["not_applicable"] and "table rows" in doc["not_applicable"][0]["reason"]
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["proofs", "--spec", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert main(["proofs", "--kappa", "3", "--quiet"]) == 2


# ---------------------------------------------------------- one source of truth
def test_docs_and_the_sheet_agree():
    from proofs_check.docs_sync import disagreements

    assert disagreements() == []


def test_docs_sync_detects_a_divergence():
    from proofs_check.docs_sync import SHEET, disagreements

    text = SHEET.read_text().replace("<!-- verdict: equ:bar L [as_printed", "<!-- verdict: XX [as_printed")
    assert any("equ:bar L" in d for d in disagreements(text))
