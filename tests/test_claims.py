"""Verdicts that carry their assumptions, the headline, and the report that fits a screen, on systems outside
the paper's families (tests/nonfamily_systems.py): one test per rule of netlqr_theory.report.claims."""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

import netlqr_theory as nt
from netlqr_theory.report.claims import Assumption, Claim, conclusion, propagate

sys.path.insert(0, __file__.rsplit("/", 1)[0])
import nonfamily_systems as ns  # noqa: E402


# ------------------------------------------------------------------ the rules, on claims alone
def _c(key, verdict, deps=(), assumes=(), certified=True, contradicts=()):
    return Claim(key, f"label:{key}", f"statement {key}", verdict, f"reason {key}", depends_on=deps, assumes=assumes,
                 certified=certified, contradicts=contradicts)


def test_rule_a_claim_on_a_failed_claim_is_vacuous_with_the_root_reason():
    out = {c.key: c for c in propagate([_c("a", "violated"), _c("b", "holds", ("a",)), _c("c", "holds", ("b",))])}
    assert out["b"].verdict == out["c"].verdict == "vacuous"
    assert out["c"].reason == "rests on label:a [a], violated: reason a" and out["c"].cause == "a"
    # its own failure stands with its own reason
    own = {c.key: c for c in propagate([_c("a", "violated"), _c("b", "vacuous", ("a",))])}
    assert own["b"].reason == "reason b" and own["b"].cause == "b"


def test_rule_a_refuted_assumption_makes_its_users_vacuous():
    A = {"ed.C": Assumption("ed.C", "the given ED constant C = 0.001", "given")}
    out = {c.key: c for c in propagate([_c("use", "holds", assumes=("ed.C",)),
                                        _c("check", "violated", contradicts=("ed.C",))], A)}
    assert out["use"].verdict == "vacuous"
    assert out["use"].reason.startswith("the given ED constant C = 0.001 is contradicted: reason check")
    assert out["check"].verdict == "violated"           # the check itself is not rewritten


def test_rule_holds_on_inconclusive_is_inconclusive_and_assumptions_are_said():
    A = {"ed.C": Assumption("ed.C", "C = 3 fitted at K(0)", "fitted")}
    out = {c.key: c for c in propagate([_c("a", "inconclusive"), _c("b", "holds", ("a",)),
                                        _c("f", "holds", assumes=("ed.C",)), _c("g", "holds", ("f",))], A)}
    assert out["b"].verdict == "inconclusive" and "rests on label:a [a], inconclusive" in out["b"].reason
    assert out["g"].verdict == "holds" and out["g"].assumes == ("ed.C",)          # inherited
    assert out["g"].verdict_text == "holds, assuming C = 3 fitted at K(0)"
    assert out["f"].certified is False and out["g"].certified is False              # a fit is not a proof


def test_rule_certified_only_if_everything_below_is():
    out = {c.key: c for c in propagate([_c("a", "holds", certified=False), _c("b", "holds", ("a",)),
                                        _c("c", "holds"), _c("d", "holds", ("c",))])}
    assert (out["b"].certified, out["d"].certified) == (False, True)


def test_headline_verdicts():
    ok = propagate([_c("a", "holds"), _c("b", "holds", ("a",))])
    assert conclusion(ok, ["a", "b"], "s").verdict == "established"
    bad = propagate([_c("a", "vacuous"), _c("b", "holds", ("a",))])
    c = conclusion(bad, ["b", "a"], "s")
    assert c.verdict == "not established" and c.chain == ("b", "a") and c.reason.startswith("label:a [a]")
    assert conclusion(propagate([_c("a", "inconclusive")]), ["a"], "s").verdict == "undecided"
    A = {"x": Assumption("x", "x fitted", "fitted")}
    assert conclusion(propagate([_c("a", "holds", assumes=("x",))], A), ["a"], "s", A).verdict == \
        "established, assuming"
    from netlqr_theory.errors import InputError

    with pytest.raises(InputError):
        propagate([_c("a", "holds", ("b",)), _c("b", "holds", ("a",))])


# ------------------------------------------------------------------ the rules on the systems
@pytest.fixture(scope="module")
def singular():
    return ns.singular_q()


@pytest.fixture(scope="module")
def singular_report(singular):
    return nt.verify(singular, iterates=10)


def test_singular_q_headline_names_sigma1(singular, singular_report):
    assert singular.Q_positive_definite is False
    c = singular_report.conclusion
    assert c["verdict"] == "not established" and c["chain"][0] == "step@K0"
    assert "sigma_1(Q) = 0" in c["reason"]
    step = {e.key: e for e in singular_report.summary}["step@K0"]
    assert step.verdict == "vacuous" and "sigma_1(Q) = 0" in step.reason
    # the headline is the first thing of every format
    text = singular_report.to_text()
    assert text.splitlines()[1].strip().startswith("NOT ESTABLISHED")
    assert singular_report.to_markdown().splitlines()[2].startswith("**Not established**")
    assert "\\paragraph{Not established.}" in singular_report.to_latex()


def test_singular_q_latex_compiles(singular_report, tmp_path):
    tex = singular_report.to_latex()
    assert tex.count("$") % 2 == 0 and "Q_{\\mathrm{positive}}_" not in tex and "$2's$" not in tex
    if shutil.which("pdflatex") is None:
        pytest.skip("no pdflatex on this machine")
    (tmp_path / "r.tex").write_text(tex)
    p = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "r.tex"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout[-3000:]


@pytest.fixture(scope="module")
def contradicted():
    # eta so small that the step-size condition holds on its own with the given constants
    return nt.verify(ns.noisy_ring(), ed_C=1e-3, ed_rho=0.05, eta=1e-9, kappa=3, iterates=5, certify=False)


def test_given_constants_contradicted_make_what_uses_them_vacuous(contradicted):
    lines = {e.key: e for e in contradicted.summary}
    check = lines["ed.given"]
    assert check.verdict == "violated" and "agent" in check.reason
    for key in ("step@K0", "kappa@K0", "performance", "step@run"):
        e = lines[key]
        assert e.verdict == "vacuous", (key, e.reason)
        assert "ed." in "".join(e.assumes)
    assert lines["step@K0"].reason.startswith("the given ED constant")
    assert "is contradicted" in lines["step@K0"].reason and "agent" in lines["step@K0"].reason
    assert lines["T"].verdict in ("holds", "violated")                # T does not use the ED constants
    assert contradicted.conclusion["verdict"] == "not established"
    assert contradicted["bounds"]["ed"]["conditional"] is True         # given constants are an assumption


def test_given_constants_that_hold_say_holds_assuming():
    s = ns.noisy_ring()
    from netlqr_theory.decay import gradient_error_profile
    from netlqr_theory.bounds import ed_constants

    L = np.asarray(ed_constants(s, r=2, C=1.0, rho=0.9).L)
    prof = gradient_error_profile(s, s.K0, kappas=(2, 3), r=2)
    C = 10 * max(float(np.max(prof.errors[:, c] / (L * 0.9 ** (k + 1)))) for c, k in enumerate(prof.kappas))
    rep = nt.verify(s, ed_C=C, ed_rho=0.9, eta=1e-12, kappa=50, iterates=0, certify=False,
                    sections=["initial", "bounds"])
    lines = {e.key: e for e in rep.summary}
    assert lines["ed.given"].verdict == "holds"
    assert lines["kappa@K0"].verdict == "holds" and lines["kappa@K0"].assumes == ("ed.C", "ed.rho")
    held = [e for e in rep.summary if e.verdict == "holds" and e.assumes]
    assert held, [(e.key, e.verdict, e.reason) for e in rep.summary]
    for e in held:
        assert e.verdict_text.startswith("holds, assuming the given ED constant")
        assert e.certified is False or all(rep.assumptions[a]["kind"] == "given" for a in e.assumes)
    assert set(rep.assumptions) == {"ed.C", "ed.rho"} and rep.assumptions["ed.C"]["kind"] == "given"


def test_hypotheses_are_worded_as_hypotheses(contradicted):
    for e in contradicted.summary:
        if e.key in ("step@K0", "kappa@K0", "T", "K0", "step@run", "kappa@run"):
            assert e.statement.startswith("hypothesis"), e.statement
        if e.key == "performance":
            assert e.statement.startswith("result:")
        if e.key == "stable@run":
            assert e.statement.startswith("observed:")
    # nothing of a hypothesis claims an outcome ("reach epsilon")
    assert not any("reach" in e.statement for e in contradicted.summary)


def test_the_run_line_rests_on_the_K0_line(contradicted):
    lines = {e.key: e for e in contradicted.summary}
    assert "step@K0" in lines["step@run"].depends_on and "kappa@K0" in lines["kappa@run"].depends_on
    order = {"holds": 0, "inconclusive": 1, "vacuous": 2, "violated": 2}
    assert order[lines["step@run"].verdict] >= min(order[lines["step@K0"].verdict], 2)


def test_kappa_at_the_diameter_says_the_limit_is_not_needed():
    s = ns.noisy_ring(n=6)
    d = int(s.graph.diameter)
    rep = nt.verify(s, kappa=d, r=d, ed_constants="fitted", iterates=0, certify=False,
                    sections=["initial", "bounds"])
    lines = {e.key: e for e in rep.summary}
    assert "not needed" in lines["kappa@K0"].reason and "exact gradient" in lines["kappa@K0"].reason
    assert "kappa@K0" not in lines["performance"].depends_on


# ------------------------------------------------------------------ honest ED sources
def test_walks_rate_counts_self_loops_and_is_not_too_optimistic():
    from netlqr_theory.bounds import walk_rate
    from netlqr_theory.decay import fitted_decay

    s = ns.line40()
    w = walk_rate(s, s.K0, 1)
    # overline[A - BK0] = 0.3 (the diagonal blocks); with the self-loop walks the condition is
    # 0.3 (1 + 1/rho + rho) <= 1, i.e. rho >= (7/3 - sqrt(49/9 - 4)) / 2 = 0.5657...
    exact = (7 / 3 - math.sqrt(49 / 9 - 4)) / 2
    assert w.lemma2_interaction == "holds" and exact <= w.rho <= exact + 1e-4
    loop_free = 1 / 3                               # 0.3 (1/rho + rho) <= 1 without them: the old, wrong rate
    m = fitted_decay(s, s.K0)
    assert loop_free < m.rho_step <= w.rho          # measured per-hop decay 0.437: the loop-free rate is beaten
    # the walk counts with self-loops are bounded by D^t rho^dist (exact integers)
    g = s.graph
    Ar = (g.dist <= 1).astype(object)
    M = np.eye(g.n, dtype=object)
    rho, D = Fraction(str(w.rho)), Fraction(str(w.D))
    for t in range(1, 12):
        M = M.dot(Ar)
        for i in (0, 7, 20):
            for j in range(g.n):
                assert M[i, j] <= D ** t * rho ** int(g.dist[i, j])


def test_walks_source_offers_no_rate_where_the_interaction_fails(singular):
    rep = nt.verify(singular, ed_constants="walks", iterates=0, certify=False, sections=["initial", "bounds"])
    ed = rep["bounds"]["ed"]
    assert ed["rho"] is None and ed["C"] is None and ed["rho_source"].startswith("walks: not offered")
    assert ed["kinds"] == {"C": None, "rho": None}
    lines = {e.key: e for e in rep.summary}
    assert lines["ed.walks"].verdict == "violated" and "offers no rate" in lines["ed.walks"].reason


def test_one_fit_per_controller_shared_by_verify_fitted_and_figure_decay():
    from netlqr_theory.decay import fitted_decay
    from netlqr_theory.decay_figure import decay_data

    s = ns.noisy_ring()
    rep = nt.verify(s, ed_constants="fitted", iterates=0, certify=False)
    m = fitted_decay(s, s.K0)
    dec = rep["decay"]["controllers"]["K0"]["ed"]
    assert (dec["C"], dec["rho"]) == (m.C, m.rho) and dec["agents"] == list(range(s.n))
    assert (rep["bounds"]["ed"]["C"], rep["bounds"]["ed"]["rho"]) == (m.C, m.rho)
    assert rep["bounds"]["ed"]["kinds"] == {"C": "fitted", "rho": "fitted"}
    fig = decay_data(s, s.K0)
    assert (fig.ed.C, fig.ed.rho) == (m.C, m.rho)
    assert rep["decay"]["settings"]["ed"]["agents"] == "all"
    header = rep.to_text().split("SUMMARY")[0]
    assert "fitted at K(0), assumed" in header


# ------------------------------------------------------------------ JSON and the screen
def test_json_keys(contradicted):
    d = json.loads(contradicted.to_json())
    assert set(d["conclusion"]) >= {"verdict", "statement", "reason", "chain"}
    for e in d["summary"]:
        assert {"depends_on", "assumes", "certified", "key"} <= set(e)
        assert all(k in {x["key"] for x in d["summary"]} for k in e["depends_on"])
        assert all(a in d["assumptions"] for a in e["assumes"])
    assert isinstance(d["settings"]["epsilon"], float) and d["settings"]["epsilon"] > 0
    assert d["bounds"]["ed"]["C_source"] == "given" and d["bounds"]["ed"]["rho_source"] == "given"
    assert d["settings"]["ed_constants"]["C_source"] == "given"


def test_text_report_fits_when_piped(tmp_path):
    from netlqr_theory.spec import save_system

    p = tmp_path / "ring.json"
    save_system(ns.noisy_ring(), p)
    out = subprocess.run([sys.executable, "-m", "netlqr_theory.cli", "verify", str(p), "--quiet", "--iterates", "5"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert max(len(x) for x in lines) <= 100 and len(lines) <= 60
    assert lines[-1].strip().startswith("details:") and "--details" in lines[-1]
    assert "DETAILS" not in out.stdout
    # every line that does not hold has a reason under it
    rep = nt.verify(ns.noisy_ring(), iterates=5)
    assert all(e.reason for e in rep.summary if e.verdict != "holds")
    for width in (60, 80):
        assert max(len(x) for x in rep.to_text(width=width).splitlines()) <= width
    full = subprocess.run([sys.executable, "-m", "netlqr_theory.cli", "verify", str(p), "--quiet", "--iterates", "5",
                           "--details"], capture_output=True, text=True, timeout=600).stdout
    assert "DETAILS" in full and "[bounds]" in full and "PROVENANCE" in full


def test_provenance_keys_are_rendered_whatever_they_are(contradicted):
    d = contradicted.to_dict()
    d["provenance"] = dict(d["provenance"], code_identity="abc123", libraries={"numpy": "9.9"})
    from netlqr_theory.report.render import render_markdown, render_text

    assert "code_identity: abc123" in render_text(d, details=True) and "libraries.numpy: 9.9" in render_text(
        d, details=True)
    assert "`code_identity`" in render_markdown(d)


def test_established_assuming_fitted_constants_on_the_path():
    """kappa at the diameter, a tiny step, a long horizon: every hypothesis holds, but only with the
    decay fitted at K(0); the headline says so, and so does each line that uses the fit."""
    rep = nt.verify(ns.line40(), r=1, kappa=39, ed_constants="fitted", eta=1e-12, T=10**15, iterates=0,
                    sections=["initial", "bounds"])
    c = rep.conclusion
    assert c["verdict"] == "established, assuming" and set(c["assumes"]) == {"ed.C", "ed.rho"}
    assert "fitted at K(0)" in c["reason"]
    step = {e.key: e for e in rep.summary}["step@K0"]
    assert step.verdict == "holds" and step.verdict_text.startswith("holds, assuming C = ")
    assert step.certified is False                       # a fit is not a proof
    assert rep.to_text().splitlines()[1].strip().startswith("ESTABLISHED, ASSUMING")


def test_the_grid_report_fits_a_screen():
    """`netlqr verify --example grid`: headline, summary and the pointer in at most 60 lines of at most
    100 columns when piped (the report of earlier versions had 1,292 lines up to 581 columns wide)."""
    out = subprocess.run([sys.executable, "-m", "netlqr_theory.cli", "verify", "--example", "grid", "--quiet"],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) <= 60 and max(len(x) for x in lines) <= 100
    assert lines[1].strip().startswith(("ESTABLISHED", "NOT ESTABLISHED", "UNDECIDED"))
    assert "SUMMARY" in out.stdout and lines[-1].strip().startswith("details:")


def test_no_guarantee_from_a_report_that_did_not_check_the_hypotheses():
    rep = nt.verify(ns.noisy_ring(), sections=["initial"], certify=False)
    assert [e.key for e in rep.summary] == ["K0"] and rep.summary[0].verdict == "holds"
    c = rep.conclusion
    assert c["verdict"] == "undecided" and "not checked" in c["reason"] and "step@K0" in c["chain"]
