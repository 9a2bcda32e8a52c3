"""proofs_check: meta-tests of the registry against the paper, the runner's verdict rule, the report,
and, for every entry kind, a deliberately false variant of a statement found violated."""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import strategies as st

from proofs_check import labels, registry, report, runner
from proofs_check.model import KINDS, Conclusion, Decision, Entry, Hypothesis, Instances, decide_le

ENTRIES = registry.entries()


# ------------------------------------------------------------------ meta-tests
def test_every_statement_label_has_an_entry():
    """Every label has an entry, a check in the test suite (an identity of the library) or an alias."""
    items = labels.load()
    have = registry.covered_labels()
    missing = [x for x in items.statement_labels() if x not in have]
    assert not missing, f"labels without a registry entry: {missing}"
    assert set(registry.ALIASES.values()) <= {e.label for e in ENTRIES}


def test_every_unlabeled_statement_has_a_slug_and_an_entry():
    items = labels.load()
    have = registry.covered_labels()
    for u in items.unlabeled:
        assert u.slug is not None, f"unlabeled {u.env} #{u.ordinal} (line {u.line}) has no documented slug"
        assert u.slug in have, f"slug {u.slug} has no entry"
    assert "setup:simulation" in have


def test_every_entry_names_a_real_label_or_a_documented_slug():
    names = labels.load().all_names() | labels.known_slugs()
    bad = sorted({e.label for e in ENTRIES} - names)
    assert not bad, f"entries naming neither a label nor a documented slug: {bad}"


def test_entries_are_well_formed():
    keys = [e.key for e in ENTRIES]
    assert len(keys) == len(set(keys))
    for e in ENTRIES:
        assert e.kind in KINDS and e.reading and e.statement and e.conclusion.text
        assert all(e.sides), f"{e.key}: no sides"
        assert all(m.kind == "statement" for m in e.statement_mutants)


def _code_path(side: str) -> str | None:
    import re

    m = re.search(r"\(([^()]*)\)\s*$", side)
    return m.group(1).strip() if m else None


def test_no_entry_compares_one_code_path_with_itself():
    """An entry whose two sides name the same code path checks the library, not the paper: it belongs in the
    test suite (registry.IN_TESTS), not on the sheet."""
    same = [e.key for e in ENTRIES if _code_path(e.sides[0]) and _code_path(e.sides[0]) == _code_path(e.sides[1])]
    assert not same, same


def test_ambiguous_statements_have_one_entry_per_reading():
    def readings(label):
        return [e.reading for e in registry.by_label(label)]

    assert any("'iff'" in r for r in readings("def:Mr")) and any("'if'" in r for r in readings("def:Mr"))
    fifth = readings("condition:stepsizecondition")
    assert any("4 varpi_1 varpi_2" in r for r in fifth)
    # the derived discriminant's reading is an identity of the library (a root of its own quadratic): tests
    assert any("large enough kappa's discriminant" in t[1] for t in registry.IN_TESTS)
    assert {"as_printed", "natural", "decreasing_order"} <= {r.split(":")[0] for r in readings("equ:bar L")}
    cyc = [r for r in readings("tab:theoretical_bound") if r.startswith("cycle")]
    assert any("(bound)" in r for r in cyc) and any("(columns)" in r for r in cyc)
    assert sum("8-layer" in r for r in readings("setup:simulation")) == 2


def test_parser_and_committed_copy_agree(tmp_path):
    fallback = labels.load(tmp_path / "missing.txt")
    assert fallback.source.endswith("labels.json")
    if labels.PAPER_PATH.exists():
        live = labels.load()
        assert [x.name for x in live.labels] == [x.name for x in fallback.labels]
        assert [(u.env, u.ordinal) for u in live.unlabeled] == [(u.env, u.ordinal) for u in fallback.unlabeled]


def test_parser_classifies_environments():
    items = labels.load()
    kinds = {x.name: x.kind for x in items.labels}
    assert kinds["def:Mr"] == "definition" and kinds["tab:theoretical_bound"] == "table"
    assert kinds["condition:stepsizecondition"] == "equation"    # inside an equation inside a figure*
    assert kinds["fig:illustrate"] == "figure" and kinds["sec:introduction"] == "section"
    assert kinds["condition:kappa low limit"] == "equation"


# ------------------------------------------------------------- runner semantics
def _toy(conclusion, *, hyp=None, gen=None, explicit=None, requires=()):
    hyps = () if hyp is None else (Hypothesis("hypothesis", hyp),)
    return Entry("toy", "lemma", "test", "toy statement", hyps, Conclusion("toy conclusion", conclusion),
                 Instances(generated=gen, explicit=explicit), requires=requires)


def test_violation_is_shrunk_to_the_minimal_counterexample():
    e = _toy(lambda n: decide_le(n, 99), gen=lambda: st.integers(0, 10 ** 6))
    res = runner.run_entry(e, budget=50)
    assert res.verdict == "violated" and res.evidence["counterexample"] == 100


def test_vacuous_names_the_failing_hypothesis():
    e = _toy(lambda n: decide_le(0, n), hyp=lambda n: Decision(n < 0), gen=lambda: st.integers(0, 10))
    res = runner.run_entry(e, budget=20)
    assert res.verdict == "vacuous" and res.evidence["failing_hypothesis"] == "hypothesis"


def test_missing_machinery_is_inconclusive():
    e = _toy(lambda n: decide_le(0, n), explicit=lambda: [1], requires=("netlqr_theory.not_a_module",))
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "inconclusive" and "not_a_module" in res.evidence["reason"]


def test_undecided_or_raising_checks_are_inconclusive_never_holds():
    e = _toy(lambda n: Decision(None, reason="cannot tell"), explicit=lambda: [1, 2])
    assert runner.run_entry(e, budget=0).verdict == "inconclusive"
    e = _toy(lambda n: 1 / 0, explicit=lambda: [1])
    res = runner.run_entry(e, budget=0)
    # a named reason, never Python exception text
    text = json.dumps(res.evidence)
    assert res.verdict == "inconclusive" and "division by zero" in text and "ZeroDivisionError" not in text


def test_holds_reports_the_smallest_margin():
    from proofs_check.model import scale

    e = dataclasses.replace(_toy(lambda n: decide_le(n, 10 * scale()), explicit=lambda: [3, 7]), constant="10")
    res = runner.run_entry(e, budget=0)
    assert res.verdict == "holds" and res.evidence["min_margin"] == 3
    assert res.evidence["min_relative_margin"] == pytest.approx(0.3)
    # 7 <= 5 fails: tight within 2x
    assert res.evidence["tightness"]["text"].startswith("tight")


def test_report_json_and_markdown():
    import jsonschema

    res = [runner.run_entry(e, budget=3) for e in registry.by_label("sigma_K")]
    doc = report.to_json(res, command="python -m proofs_check --select sigma_K", budget=3)
    schema = {"type": "object", "required": ["command", "summary", "entries"],
              "properties": {"entries": {"type": "array", "items": {
                  "type": "object", "required": ["label", "reading", "verdict", "evidence"],
                  "properties": {"verdict": {"enum": ["holds", "violated", "vacuous", "inconclusive"]}}}}}}
    jsonschema.validate(doc, schema)
    json.dumps(doc, allow_nan=False)
    md = report.to_markdown(res, command="python -m proofs_check --select sigma_K", budget=3)
    assert "`python -m proofs_check --select sigma_K`" in md.splitlines()[2]


def test_cli_runs_a_selection(capsys):
    from netlqr_theory.cli import main

    assert main(["proofs", "--select", "local-costs", "--format", "json", "--budget", "2", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["entries"] and all(x["verdict"] == "holds" for x in doc["entries"])
    assert main(["proofs", "--select", "no such statement", "--quiet"]) == 2


# ------------------------------------------------- false variants, one per kind
@pytest.fixture(autouse=True)
def _plain_generated_cases(monkeypatch, request):
    """The false variants test the runner's search, not the hard cases: ordinary generated systems only
    (the sheet and tests/test_proofs_mutation.py keep the stress systems)."""
    if request.node.name.startswith("test_false_"):
        from proofs_check import instances

        monkeypatch.setattr(instances, "STRESS", False)


def _variant(label: str, reading_part: str, conclusion, **instances) -> Entry:
    base = next(e for e in registry.by_label(label) if reading_part in e.reading)
    inst = dataclasses.replace(base.instances, **instances) if instances else base.instances
    return dataclasses.replace(base, reading="FALSE VARIANT of " + base.reading,
                               conclusion=Conclusion("false variant", conclusion), instances=inst)


def _assert_violated(entry: Entry, budget: int = 10) -> dict:
    res = runner.run_entry(entry, budget=budget)
    assert res.verdict == "violated", (res.verdict, res.evidence)
    assert "counterexample" in res.evidence
    return res.evidence


def test_false_definition_transposed_lyapunov_convention():
    """Xi_K = sum_t F^tT Psi F^t (the wrong side) is refuted on a nonsymmetric closed loop."""
    from proofs_check.checks.lqr_facts import _doubling_sum
    from proofs_check.model import decide_close

    def wrong(c):
        return decide_close(c.ev.Xi, _doubling_sum(c.ev.closed_loop, c.system.Psi, transpose_left=True), rtol=1e-8)

    ev = _assert_violated(_variant("sigma_K", "as printed", wrong, paper=None))
    assert ev["source"].startswith("generated")


def test_false_lemma_policy_gradient_without_the_factor_two():
    from proofs_check.checks import lqr_facts

    e = next(x for x in lqr_facts.pg_entries(mc_factor=0.5) if "Monte Carlo" in x.reading)
    e = dataclasses.replace(e, instances=dataclasses.replace(e.instances, paper=None))
    _assert_violated(e, budget=6)


def test_false_corollary_kh_descent_rate_too_fast():
    from netlqr_theory import lqr
    from proofs_check.checks.lqr_facts import eta_convergence

    def fast(c):   # a claimed halving of the gap in one step of the stated size
        eta = eta_convergence(c)
        Ch = lqr.cost(c.system, c.K - eta * c.ev.gradient)
        return decide_le(Ch - c.ev.cost, -0.5 * (c.ev.cost - c.opt.cost))

    _assert_violated(_variant("corollary:Kh-descent", "as printed", fast))


def test_false_theorem_performance_without_the_one_over_a():
    def wrong(v):
        a, X, D, eps = v.a, v.X, v.D, v.eps
        T = max(1, math.ceil(math.log(max(D / eps, 1.0 + 1e-12)) / a))
        e = D
        for _ in range(T):
            e = (1 - a) * e + X
        return decide_le(e, eps + X, rtol=1e-10)     # X in place of X / a

    ev = _assert_violated(_variant("result:performance of C(K(T))", "consequence", wrong))
    assert set(ev["counterexample"]) == {"a", "X", "D", "eps"}


def test_false_condition_T_half_as_long():
    def wrong(v):
        T = math.ceil(0.5 * math.log(v.D / v.eps) / v.a)
        return decide_le((1 - v.a) ** T * v.D, v.eps, rtol=1e-12)

    _assert_violated(_variant("condition:T condition", "on numbers", wrong))


def test_false_table_row_with_a_smaller_constant():
    from netlqr_theory import walks as wb
    import sympy as sp

    def wrong(c):
        C, D, rho = wb.paper_row("line").constants("printed")
        res = wb.check_bound(c.graph, 1, C / 20, D, rho, tmax=8, kappamax=8, tmin=1)
        return Decision(res.verdict == "holds", None, {"witness": res.violations[:1]})

    e = _variant("tab:theoretical_bound", "line row (printed), pairs at distance exactly", wrong, paper=None)
    ev = _assert_violated(e)
    assert ev["counterexample"]["graph"].startswith("line:")
    _ = sp


def test_false_setup_costs_summed_not_averaged():
    from proofs_check.model import decide_close

    def wrong(c):
        return decide_close(sum(c.system.local_Q), c.system.Q, rtol=1e-12)

    ev = _assert_violated(_variant("setup:local-costs", "as printed", wrong, paper=None))
    assert ev["counterexample"]["n"] >= 2


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_has_entries(kind):
    assert any(e.kind == kind for e in ENTRIES)


@pytest.mark.slow
def test_full_registry_has_no_crashing_check():
    """The whole registry at a small budget: no entry is inconclusive because a check raised."""
    results = runner.run(budget=3)
    crashed = [r.key if hasattr(r, "key") else (r.label, r.reading) for r in results
               if r.verdict == "inconclusive" and "Error:" in json.dumps(r.evidence)]
    assert not crashed, crashed
