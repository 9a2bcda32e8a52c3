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
import dataclasses

from proofs_check.model import SEVERITIES, Conclusion, Decision, Entry, Hypothesis, Instances, Mutant, decide_le, scale
from proofs_check.model import stmt as param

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
    assert res.verdict == "inconclusive" and res.evidence["reason"].startswith(mutation.CANNOT_FAIL)
    assert res.evidence["unmutated"]["instances_with_hypotheses"] == 2
    assert res.mutants == ()


@pytest.mark.parametrize("claim", [
    lambda x: decide_le(0.0, 1.0 * scale()),                  # 0 <= 1
    lambda x: decide_le(x, (x + 1e6) * scale()),              # x <= x + 1e6
    lambda x: decide_le(abs(x - x), 0.0 * scale()),           # |x - x| <= 0
])
def test_the_issues_claims_cannot_fail(claim):
    """Run through run_entry with the constant halved and divided by 10 (declared before any data), each of
    these claims holds on every instance and so does every mutant: "cannot fail", never "holds"."""
    e = dataclasses.replace(_toy(claim, explicit=lambda: [0.0, 1.0, -3.0, 250.0]), constant="the right side")
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "inconclusive" and res.evidence["reason"].startswith("cannot fail"), res.evidence
    assert [m["verdict"] for m in res.mutants] == ["holds", "holds"]
    s = runner.summary([res])["mutation"]
    assert s == {"holds": 0, "holds_with_statement_mutant_killed": 0, "cannot_fail": 1}


def test_a_sharp_check_holds_with_its_mutants_killed_and_reports_its_tightness():
    e = dataclasses.replace(_toy(lambda x: decide_le(x, 1.5 * x * scale()), explicit=lambda: [1.0, 3.0]),
                            constant="the factor 1.5")
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "holds"
    assert [m["verdict"] for m in res.mutants] == ["violated", "violated"]
    assert all(m["kind"] == "statement" for m in res.mutants)
    assert res.evidence["tightness"]["text"].startswith("tight")
    assert res.evidence["min_relative_margin"] == pytest.approx(1 / 3)


def test_the_ladder_says_how_loose_a_bound_is():
    """x <= 50 x on x in [1, 3]: x <= 25 x and x <= 5 x hold, x <= 0.5 x fails: loose by more than 10x (fails at
    100x); the exponent mutant (x <= 50 x^0) is what kills it."""
    e = dataclasses.replace(_toy(lambda x: decide_le(x, 50 * x ** param("power", 1) * scale()),
                                 explicit=lambda: [1.5, 300.0], mutants=[Mutant("x^1 printed x^0", {"power": 0})]),
                            constant="the factor 50")
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "holds"
    assert res.evidence["tightness"]["text"] == "loose by more than 10x (fails at 100x)"
    assert [m["verdict"] for m in res.mutants] == ["holds", "holds", "violated"]


def test_mutants_do_not_depend_on_the_data():
    """The same declared mutants are evaluated whatever the instances; nothing is derived from margins."""
    e = dataclasses.replace(_toy(lambda x: decide_le(x, 2 * x * scale()), explicit=lambda: [1.0]), constant="2")
    d1 = [m.params for m in e.statement_mutants]
    runner.run_entry(e, budget=0)
    e2 = dataclasses.replace(e, instances=Instances(explicit=lambda: [1e6, 3.0]))
    assert [m.params for m in e2.statement_mutants] == d1 == [{"constant": 0.5}, {"constant": 0.1}]


def test_a_mutant_parameter_the_check_never_reads_is_flagged():
    e = _toy(lambda x: decide_le(x, 2 * x), explicit=lambda: [1.0], mutants=[Mutant("typo", {"nowhere": 3})])
    res = runner.run_entry(e, budget=0)
    assert res.mutants[0]["verdict"] == "not applicable" and res.verdict == "inconclusive"


def test_an_explicit_mutant_rescues_a_boolean_check():
    ok = Mutant("the value must exceed 5", test=lambda x: Decision(x > 5))
    res = runner.run_entry(_toy(lambda x: Decision(x > 0), explicit=lambda: [1.0], mutants=[ok]), budget=0)
    assert res.verdict == "holds" and res.mutants[-1]["verdict"] == "violated" and res.mutants[-1]["killed_on"] == "1.0"


def test_a_dropped_hypothesis_mutant_runs_where_the_hypothesis_failed():
    e = Entry("toy", "lemma", "test", "x >= 0 implies sqrt(x)^2 = x", (Hypothesis("x >= 0", lambda x: decide_le(0, x)),),
              Conclusion("x = |x|", lambda x: decide_le(abs(abs(x) - x), 0.0)), Instances(explicit=lambda: [2.0, -1.0]),
              mutants=(Mutant("the hypothesis x >= 0 dropped", drop=("x >= 0",)),))
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "holds" and res.mutants[0]["verdict"] == "violated" and res.mutants[0]["killed_on"] == "-1.0"


def test_a_violated_entrys_mutants_never_run_on_its_counterexamples():
    e = dataclasses.replace(_toy(lambda x: decide_le(x, 2.0 * scale()), explicit=lambda: [1.0, 3.0]), constant="2")
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "violated"
    # on x = 1 only (where x <= 2 held): x <= 1 holds, x <= 0.2 is violated
    assert [m["verdict"] for m in res.mutants] == ["holds", "violated"]
    assert all(m.get("killed_on") != "3.0" for m in res.mutants)
    lone = dataclasses.replace(e, instances=Instances(explicit=lambda: [3.0]))
    assert {m["verdict"] for m in runner.run_entry(lone, budget=0).mutants} == {"not run"}


def test_vacuous_entries_do_not_run_their_mutants():
    e = Entry("toy", "lemma", "test", "toy", (Hypothesis("never", lambda x: Decision(False)),),
              Conclusion("toy", lambda x: decide_le(x, 2 * x * scale())), Instances(explicit=lambda: [1.0]),
              constant="2")
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "vacuous" and {m["verdict"] for m in res.mutants} == {"not run"}


def test_a_degenerate_instance_is_vacuous_with_its_reason():
    from proofs_check.model import Degenerate

    def concl(x):
        if x == 0:
            raise Degenerate("L-bar is infinite: sigma_1(Q) = 0")
        return decide_le(x, 2 * x)

    res = runner.run_entry(_toy(concl, explicit=lambda: [0]), budget=0)
    assert res.verdict == "vacuous" and "sigma_1(Q) = 0" in res.evidence["failing_hypothesis"]


FAST = [("sigma_K", "as printed"), ("setup:local-costs", "as printed"), ("def:Mr", "'if' reading"),
        ("condition:T condition", "on numbers"), ("tab:theoretical_bound", "grid row (printed), pairs at distance "
                                                                             "exactly kappa, r = 2,"),
        ("definition:walk", "consecutive nodes adjacent in G(r)"), ("appen:lem:SEDplusSEDandSEDtimesSED", "X + Y")]


@pytest.mark.parametrize("label,part", FAST)
def test_mutation_harness_fast_sample(label, part):
    """A sample of the registry (fast): each entry decides, and every "holds" has a killed mutant."""
    res = runner.run_entry(_one(label, part), budget=3)
    assert res.verdict in ("holds", "violated"), (res.verdict, res.evidence)
    if res.verdict == "holds":
        assert mutation.killed(res.mutants), res.mutants
    assert all(m["kind"] == "statement" and m["verdict"] != "not applicable" for m in res.mutants), res.mutants
    assert res.instances


@pytest.mark.slow
def test_mutation_harness_over_the_whole_registry():
    results = runner.run(budget=4)
    s = runner.summary(results)
    assert s["mutation"]["holds_with_statement_mutant_killed"] == s["mutation"]["holds"] == s["holds"]
    assert s["findings"]["distinct"] == sum(s["findings"][k] for k in SEVERITIES)
    for r in results:
        if r.verdict == "holds":
            assert mutation.killed(r.mutants), r.key
        if r.verdict == "violated":
            assert r.severity in SEVERITIES and r.finding_id and not r.finding_id.startswith("unclassified"), r.key
        assert all(set(m) >= {"description", "kind", "verdict"} and m["kind"] == "statement" for m in r.mutants)
        assert all(m["verdict"] != "not applicable" for m in r.mutants), (r.key, r.mutants)
        assert "Error:" not in json.dumps(r.evidence), r.key          # no Python exception text


@pytest.mark.slow
def test_every_holds_is_stable_when_the_budget_grows():
    """The sheet at --budget 100: no entry that the committed sheet (docs/proofs_report.md, default budget)
    reports "holds" turns violated."""
    from proofs_check.docs_sync import SHEET, parse_sheet

    committed = parse_sheet(SHEET.read_text())
    assert committed
    turned = [r.key for r in runner.run(budget=100)
              if committed.get((r.label, r.reading)) == "holds" and r.verdict == "violated"]
    assert not turned, turned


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

    # derandomized, but the draw sequence of find() depends on hypothesis's state left by earlier tests:
    # a budget that does not rest on the first 200 draws
    cfg = settings(max_examples=2000, derandomize=True, database=None, deadline=None, phases=[Phase.generate])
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
    # the paper's own notation (line 75: the induced l2 norm) makes the spectral norm the printed reading
    assert r1.verdict == "violated" and r1.severity == "substantive" and r1.finding_id == "ckbf-sqrt-d"
    assert "spectral" in r1.norm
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
    # the printed bound is ~1e15 above the counts: not even D halved is violated, so the check cannot fail
    assert res.verdict == "inconclusive" and res.evidence["reason"].startswith("cannot fail")
    assert res.evidence["unmutated"]["tightness"]["text"] == "loose by more than 100x"
    assert "n = 441" in res.instances[0]
    gap = runner.run_entry(_one("fig: relative performance gap with kappa and r", "straight line"), budget=0)
    assert gap.verdict == "violated" and gap.severity == "substantive"
    assert len(gap.evidence["counterexample"]["sha256"]) == 64
    # the kappa panel of the paper adds Gaussian error to the exact gradient (surrogate); the committed runs
    # used the localized estimator: those curves are another experiment and decide nothing
    assert gap.evidence["counterexample"]["sweep"] == "r"
    assert any("the curve is the paper's experiment" in h for h in gap.evidence.get("hypotheses_failed_on", {})) or \
        gap.counts.get("hypothesis failed", 0) > 0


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
    assert set(doc["summary"]["mutation"]) == {"holds", "holds_with_statement_mutant_killed", "cannot_fail"}
    assert set(doc["summary"]["findings"]) == set(SEVERITIES) | {"distinct"}
    assert all(m["kind"] == "statement" for e in doc["entries"] for m in e["mutants"])
    assert all(set(e["sides"]) == {"lhs", "rhs"} for e in doc["entries"])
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


def _spec_case(q_shift: float):
    from netlqr_theory.graphs import line
    from netlqr_theory.system import NetworkedSystem
    from proofs_check.instances import Case

    A = np.array([[0.5, 0.2, 0.0], [0.1, 0.4, 0.2], [0.0, 0.1, 0.3]])
    Q = np.diag([1.0, 0.0, 1.0]) + q_shift * np.eye(3)
    s = NetworkedSystem(line(3), A, np.eye(3), Q, np.eye(3), Psi=np.eye(3), sigma0=0.1, name="singular Q")
    return Case(s, s.K0, r=1, kappa=1, eta=0.001, name=f"line(3), Q = diag(1, 0, 1) + {q_shift} I")


def test_a_singular_Q_is_degenerate_not_a_finding():
    """Issue 22: with sigma_1(Q) = 0, L-bar is infinite and eta = 1/L-bar = 0; the entries that use it are
    vacuous on that instance with the reason, not findings, and no Python exception text reaches the
    evidence; the distinct findings match those of Q + 0.1 I."""
    res, _ = runner.run_on_case(_spec_case(0.0))
    reg, _ = runner.run_on_case(_spec_case(0.1))
    text = json.dumps([r.as_dict() for r in res], default=str)
    for word in ("Error", "Traceback", "a side is NaN", "None"):
        assert word not in text, word
    lbar = [r for r in res if r.label in ("equ:bar L", "corollary:diff between C(K') and C(K)",
                                          "corollary:K' Stabilizing") and "L-bar" in r.reading and "reading" in r.reading]
    assert lbar and all(r.verdict == "vacuous" and "sigma_1(Q) = 0" in r.evidence["failing_hypothesis"]
                        for r in lbar), [(r.key, r.verdict) for r in lbar]
    s1, s2 = runner.summary(res)["findings"], runner.summary(reg)["findings"]
    assert s1["substantive"] <= s2["substantive"]
