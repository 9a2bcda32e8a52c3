"""The bounds section at the user's parameters: settings, ED sources for any graph, verdicts."""
from __future__ import annotations

import hashlib
import json
import math
from fractions import Fraction

import numpy as np
import pytest

from netlqr_theory.bounds import (BoundsSettings, check_settings, ed_constants, resolve_ed,
                                  theorem_constants, walk_potential_bound, walk_rate)
from netlqr_theory.bounds.ed_sources import resolve_source
from netlqr_theory.bounds.section import T_verdict, kappa_verdict, step_verdict
from netlqr_theory.cli import main
from netlqr_theory.errors import InputError
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import NetworkGraph
from netlqr_theory.report import VerifyContext, VerifySettings, run_section
from netlqr_theory.report.lines import assumptions_of, claims_of
from netlqr_theory.system import NetworkedSystem


def random_graph(n: int, p: float, seed: int, *, connected: bool = True) -> NetworkGraph:
    rng = np.random.default_rng(seed)
    while True:
        E = [(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < p]
        g = NetworkGraph(n, E)
        if g.is_connected or not connected:
            return g


def random_system(n=10, seed=3, sigma0=0.1, *, connected=True, K0=0.5):
    g = random_graph(n, 0.3, seed)
    if not connected:                            # two components: a random graph and a path
        h = random_graph(n - 4, 0.4, seed)
        g = NetworkGraph(n, list(h.edges) + [(n - 4, n - 3), (n - 3, n - 2), (n - 2, n - 1)])
    A = 0.9 * np.eye(n) + 0.05 * g.adjacency
    return NetworkedSystem(g, A, np.eye(n), np.eye(n), np.eye(n), Psi=0.5 * np.eye(n), sigma0=sigma0,
                           name="random", K0=K0 * np.eye(n))


def exact_counts_with_loops(g, r: int, tmax: int) -> list:
    """Exact counts of the walks of G(r) with a self-loop at every agent ((A_r + I)^t, Python ints)."""
    Ar = ((g.dist <= r) & (g.dist >= 0)).astype(object)
    M = np.eye(g.n, dtype=object)
    out = [M]
    for _ in range(tmax):
        M = M.dot(Ar)
        out.append(M)
    return out


def exact_counts(graph: NetworkGraph, r: int, tmax: int) -> list:
    """``[A_r^t]`` for ``t = 0..tmax`` as Python-integer matrices (exact walk counts in G(r))."""
    d = graph.dist
    Ar = ((d >= 1) & (d <= r)).astype(object) * 1
    M = np.eye(graph.n, dtype=int).astype(object)
    out = [M]
    for _ in range(tmax):
        M = M.dot(Ar)
        out.append(M)
    return out


# ------------------------------------------------------------------ settings
@pytest.mark.parametrize("kw, culprit", [
    ({"kappa": -1}, "kappa"), ({"kappa": 1.5}, "kappa"), ({"r": "x"}, "r"), ({"eta": 0}, "eta"),
    ({"eta": math.inf}, "eta"), ({"eta": math.nan}, "eta"), ({"T": 0}, "T"), ({"T": 2.5}, "T"),
    ({"epsilon": -1e-3}, "epsilon"), ({"ed_C": 0}, "ed_C"), ({"ed_rho": 1.0}, "ed_rho"),
    ({"ed_rho": 0.0}, "ed_rho"), ({"ed_constants": "given", "ed_C": 1.0}, "ed_rho"),
    ({"ed_constants": "walks", "ed_rho": 0.5}, "ed_constants"), ({"ed_constants": "best"}, "ed_constants"),
    ({"kappa": True}, "kappa"),
])
def test_settings_refused_with_the_parameter_named(kw, culprit):
    with pytest.raises(InputError) as exc:
        check_settings(**kw)
    assert exc.value.culprit == culprit and "\n" not in str(exc.value)
    assert "--" not in str(exc.value)                # the Python API names the parameter, not a flag


@pytest.mark.parametrize("text, value", [("1e9", 10**9), ("200000000000000", 2 * 10**14), ("2.0e14", 2 * 10**14),
                                         ("4000", 4000), (123456789012345678, 123456789012345678)])
def test_T_accepts_any_positive_integer_as_written(text, value):
    assert BoundsSettings(T=text).T == value


@pytest.mark.parametrize("text", ["2.5", "1e-3", "x", "inf", "0", "-4"])
def test_T_refuses_what_is_not_a_positive_integer(text):
    with pytest.raises(InputError) as exc:
        BoundsSettings(T=text)
    assert exc.value.culprit == "T"


def test_settings_exact_types_and_implied_given():
    s = BoundsSettings(kappa=3.0, r="4", T=10, eta=0.01)
    assert (s.kappa, s.r, s.T) == (3, 4, 10) and all(type(v) is int for v in (s.kappa, s.r, s.T))
    assert BoundsSettings(ed_C=1.5, ed_rho=0.25).ed_constants == "given"
    assert BoundsSettings().at_paper_values and not BoundsSettings(eta=0.002).at_paper_values
    assert json.loads(json.dumps(s.to_dict()))["kappa"] == 3


# --------------------------------------------------------- the walks source
@pytest.mark.parametrize("seed, r", [(0, 1), (1, 2), (2, 1), (5, 3)])
def test_walk_constants_bound_every_exact_walk_count(seed, r):
    g = random_graph(11, 0.25, seed, connected=(seed != 2))
    assert g.family not in ("line", "cycle", "tree", "grid")
    wp = walk_potential_bound(g, r)
    counts = exact_counts(g, r, 9)
    dist = g.dist
    for rho in (Fraction(1, 10), Fraction(3679, 10000), Fraction(9, 10)):
        D = wp.D_exact(rho)
        for t, M in enumerate(counts):
            for i in range(g.n):
                for j in range(g.n):
                    if M[i, j]:
                        assert math.isfinite(dist[i, j])
                        assert M[i, j] <= D ** t * rho ** int(dist[i, j]), (rho, t, i, j)
        # D is attained in the limit: the bound is not loose by more than the potential argument allows
        assert D >= Fraction(max(int(x) for x in counts[1].sum(axis=1))) * rho ** r
    # the constants the section reports (rounded up to decimals) also bound every count
    s = NetworkedSystem(g, 0.9 * np.eye(g.n) + 0.02 * g.adjacency, np.eye(g.n), np.eye(g.n), np.eye(g.n),
                        Psi=np.eye(g.n), K0=0.89 * np.eye(g.n))
    w = walk_rate(s, s.K0, r)
    assert w.lemma2_interaction == "holds", w.note
    rho, D = Fraction(str(w.rho)), Fraction(str(w.D))
    assert D >= 1 + wp.D_exact(rho) and w.C_walk == 1      # the self-loop walks counted
    for t, M in enumerate(exact_counts_with_loops(g, r, 9)):
        fin = np.isfinite(dist)
        for i, j in zip(*np.nonzero(fin)):
            assert M[i, j] <= D ** t * rho ** int(dist[i, j])


def test_walk_rate_meets_lemma2_interaction_when_it_can():
    s = random_system(K0=0.88)             # overline[A - BK0] = 0.05 (the off-diagonal), small
    w = walk_rate(s, s.K0, 1)
    assert w.lemma2_interaction == "holds" and w.product <= 1.0
    # a slightly smaller rho (4 digits) breaks it: the reported rho is the smallest (up to the rounding)
    wp = walk_potential_bound(s.graph, 1)
    smaller = Fraction(str(w.rho)) * Fraction(99, 100)
    assert w.overline_upper * float(1 + wp.D_exact(smaller)) > 1.0
    s2 = random_system(K0=0.5)             # overline = 0.4: no rho works
    w2 = walk_rate(s2, s2.K0, 2)
    assert w2.lemma2_interaction == "violated" and w2.rho is None and "none is offered" in w2.note


def test_auto_source_rule_and_table_refusal():
    assert resolve_source(paper_system("grid", n=3), "auto")[0] == "table"
    assert resolve_source(random_system(), "auto")[0] == "walks"
    with pytest.raises(InputError):
        resolve_source(random_system(), "table")


# ------------------------------------------------ what each option changes
@pytest.fixture(scope="module")
def sys_noise():
    return random_system(sigma0=0.2)


def test_given_constants_are_used_exactly_and_kappa_scales_the_ed_terms(sys_noise):
    s = sys_noise
    st = BoundsSettings(ed_C=2.0, ed_rho=0.6, kappa=1)
    res = resolve_ed(s, s.K0, r=2, settings=st)
    assert (res.source, res.ed.C, res.ed.rho, res.conditional) == ("given", 2.0, 0.6, True)
    assert res.details["kinds"] == {"C": "given", "rho": "given"}
    t1 = theorem_constants(s, r=2, kappa=1, ed=res.ed, certify=False, oracle=False)
    t4 = theorem_constants(s, r=2, kappa=4, ed=res.ed, certify=False, oracle=False)
    for name in ("as_printed", "derived"):
        a = t1.step_size[name].terms["K2_stabilizing"].value
        b = t4.step_size[name].terms["K2_stabilizing"].value
        # delta = sqrt(d) C sum L rho^(kappa+1): three more hops lower it by rho^3, and the term is 1/delta
        assert a / b == pytest.approx(0.6 ** 3, rel=1e-12)
        for k in ("xi_perturbation", "convergence", "K1_stabilizing"):
            assert t1.step_size[name].terms[k].value == t4.step_size[name].terms[k].value
    d1 = res.ed.error_bound(s.d, 1)
    assert res.ed.error_bound(s.d, 4) == pytest.approx(d1 * 0.6 ** 3, rel=1e-12)
    assert d1 == pytest.approx(math.sqrt(s.d) * 2.0 * res.ed.sum_L * 0.6 ** 2, rel=1e-12)


def test_sources_differ_as_documented(sys_noise):
    s = sys_noise
    out = {src: resolve_ed(s, s.K0, r=2, settings=BoundsSettings(ed_constants=src), fit_kappas=[0, 1, 2])
           for src in ("walks", "fitted")}
    w, f = out["walks"], out["fitted"]
    assert w.source == "walks" and w.ed.rho == w.details["walk_constants"]["rho"] and w.conditional
    assert f.source == "fitted" and f.conditional and 0 < f.ed.rho < 1
    assert f.details["kinds"] == {"C": "fitted", "rho": "fitted"} and f.ed.source_C.startswith("fitted")
    # fitted: the controller's one ED fit, the same numbers as decay.fitted_decay (and figure decay)
    from netlqr_theory.decay import fitted_decay, gradient_error_profile

    m = fitted_decay(s, s.K0)
    assert (f.ed.C, f.ed.rho) == (m.C, m.rho) and m.agents == tuple(range(s.n))
    if w.ed.rho is None:                 # Lemma 2's interaction fails here: the walks source offers no rate
        assert w.ed.C is None and w.details["kinds"] == {"C": None, "rho": None}
        return
    assert w.details["kinds"] == {"C": "fitted", "rho": "proved"} and "fitted" in w.ed.source_C
    # C is the smallest constant with err <= C L rho^(kappa+1) at K0 for the rho of the source
    prof = gradient_error_profile(s, s.K0, kappas=(0, 1, 2), r=2)
    L = np.asarray(w.ed.L)
    for res in (w,):
        ratio = max(float(np.max(prof.errors[:, c] / (L * res.ed.rho ** (k + 1)))) for c, k in enumerate(prof.kappas))
        assert res.ed.C == pytest.approx(ratio, rel=1e-9)


def test_verdict_functions_decide_by_the_numbers():
    from netlqr_theory.bounds.constants import StepSize
    from netlqr_theory.certify.enclosure import Enclosure

    terms = {k: Enclosure.uncertified(v, "x") for k, v in
             {"xi_perturbation": 0.01, "convergence": 0.02, "K2_stabilizing": 0.005, "K1_stabilizing": 0.1,
              "descent": 0.3, "one": 1.0}.items()}
    s = StepSize("derived", terms, Enclosure.uncertified(0.005, "x"), "K2_stabilizing", "ok")
    ed = ed_constants(paper_system("line", n=3, sigma0=0.3), r=1, C=1.0, rho=0.5)
    q = (True, "test")
    assert step_verdict(s, 0.001, conditional=False, cond_note=None, q_ok=q, ed=ed, name="d")["verdict"] == "holds"
    # with fitted constants the verdict is what the numbers say; the report attaches the assumption
    assert step_verdict(s, 0.001, conditional=True, cond_note="c", q_ok=q, ed=ed, name="d")["verdict"] == "holds"
    assert step_verdict(s, 0.006, conditional=True, cond_note="c", q_ok=q, ed=ed, name="d")["verdict"] == "violated"
    assert step_verdict(s, 0.001, conditional=False, cond_note=None, q_ok=(False, "Q singular"), ed=ed,
                        name="d")["verdict"] == "vacuous"
    kl = Enclosure.uncertified(3.2, "x")
    assert kappa_verdict(kl, 3, conditional=False, q_ok=q, ed=ed)["verdict"] == "violated"
    assert kappa_verdict(kl, 4, conditional=False, q_ok=q, ed=ed)["verdict"] == "holds"
    assert kappa_verdict(kl, 4, conditional=True, q_ok=q, ed=ed)["verdict"] == "holds"
    assert T_verdict(Enclosure.uncertified(1000.5, "x"), 1000)["verdict"] == "violated"
    assert T_verdict(Enclosure.uncertified(1000.5, "x"), 1001)["verdict"] == "holds"
    assert T_verdict(Enclosure.from_bounds(999.0, 1002.0, estimate=1000.5, method="x"), 1001)["verdict"] == "inconclusive"


class _Ctx(VerifyContext):
    """A verify context with the bounds section's empirical work cut down, no run, no certification;
    ``lines`` are the summary lines the report derives from what the section returned."""

    def __init__(self, system, **settings):
        super().__init__(system, settings=VerifySettings(**settings), certify=False,
                         budget={"samples": 0, "path_points": 1, "steps": False, "oracle_search": False})
        self.out = None

    @property
    def lines(self):
        claims = claims_of({"bounds": self.out}, self.settings.to_dict(), in_Mr=True, certify=False,
                           assumptions=assumptions_of({"bounds": self.out}))
        return [(c.label, c.statement, c.verdict, c.reason) for c in claims]


def report_section(ctx):
    ctx.out = run_section("bounds", ctx)
    return ctx.out


@pytest.fixture(scope="module")
def sections(sys_noise):
    out = {}
    for key, kw in {"base": {}, "eta": {"eta": 0.0005, "T": 123, "epsilon": 0.05},
                    "given": {"ed_C": 0.01, "ed_rho": 0.5, "kappa": 3}}.items():
        ctx = _Ctx(sys_noise, **kw)
        out[key] = (ctx, report_section(ctx))
    return out


def test_section_uses_the_settings(sections):
    (c0, b), (c1, e), (c2, g) = sections["base"], sections["eta"], sections["given"]
    assert json.loads(json.dumps(b, allow_nan=False)) == b
    assert b["settings"]["kappa"] == 2 and type(b["settings"]["kappa"]) is int and b["settings"]["paper_settings"] is False
    assert b["ed"]["source"] == "walks" and b["ed"]["requested"] == "auto" and "walk-count" in b["ed"]["why"]
    assert g["ed"]["source"] == "given" and (g["ed"]["C"], g["ed"]["rho"]) == (0.01, 0.5)
    assert g["settings"]["kappa"] == 3 and g["kappa_lower_limit"]["kappa"] == 3
    # eta: T_min * eta is a constant; epsilon enters as log((C0 - C*) / epsilon)
    assert e["T_min"]["eta"] == 0.0005 and e["T_min"]["T"] == 123 and e["settings"]["epsilon"] == 0.05
    fb, fe = b["T_min"]["factor"], e["T_min"]["factor"]
    assert fe * 0.0005 == pytest.approx(fb * 0.001, rel=1e-12)
    C0, Cs = c0.initial.cost, c0.optimal.cost
    assert e["T_min"]["value"] == pytest.approx(fe * math.log((C0 - Cs) / 0.05), rel=1e-12)
    assert e["T_min"]["verdict"]["verdict"] == ("holds" if 123 >= e["T_min"]["value"] else "violated")
    assert e["simulation"]["eta"] == 0.0005 and e["simulation"]["T"] == 123
    assert not any("the paper's" in f for f in b["findings"] + e["findings"])
    for out in (b, e, g):
        for key in ("step_size", "kappa_lower_limit", "T_min", "performance_gap"):
            v = out[key]["status"] if key == "step_size" else out[key]["verdict"]["verdict"]
            assert v in ("holds", "violated", "vacuous", "inconclusive")
    assert b["trajectory"] == {"iterates_checked": 0, "first_failure": None, "kappa_lower_limit": None,
                               "note": "no Algorithm 1 run (netlqr verify --iterates T)"}


def test_summary_lines(sections):
    ctx, out = sections["given"]
    labels = [l[0] for l in ctx.lines]
    for lab in ("condition:stepsizecondition", "condition:kappa low limit", "condition:T condition",
                "result:performance of C(K(T))", "lem:gradient_approximation"):
        assert lab in labels
    for label, statement, verdict, reason in ctx.lines:
        assert verdict in ("holds", "violated", "vacuous", "inconclusive")
        assert len(statement) <= 80 and reason and "\n" not in reason
    ed_line = [l for l in ctx.lines if l[0] == "lem:gradient_approximation"][0]
    ratio = [v for v in out["ed"]["verdicts"] if v["label"] == "lem:gradient_approximation"][0]["ratio"]
    assert ed_line[2] == ("holds" if ratio <= 1 else "violated")
    assert "condition:stepsizecondition" in [l[0] for l in sections["base"][0].lines]


def test_disconnected_graph_says_so():
    s = random_system(n=10, seed=11, connected=False)
    assert not s.graph.is_connected
    ctx = _Ctx(s, ed_constants="fitted")
    out = report_section(ctx)
    assert out["graph"]["diameter"] is None and "disconnected" in out["graph"]["note"]
    dmax = int(np.max(s.graph.dist[np.isfinite(s.graph.dist)]))
    assert out["graph"]["largest_distance"] == dmax and out["simulation"]["diameter"] is None
    assert out["simulation"]["by_kappa"][0]["r"] == dmax


def test_cli_table_bounds_options(tmp_path, capsys):
    from netlqr_theory.spec import system_to_dict

    p = tmp_path / "s.json"
    p.write_text(json.dumps(system_to_dict(random_system(sigma0=0.2))))
    rows = {}
    for key, extra in {"a": [], "b": ["--kappa", "4", "--eta", "0.0002", "--T", "77", "--ed-C", "0.5",
                                      "--ed-rho", "0.4"]}.items():
        assert main(["table", "bounds", str(p), "--no-empirical", "--no-certify", "--quiet", "--format", "json"]
                    + extra) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["provenance"]["spec_sha256"] == hashlib.sha256(p.read_bytes()).hexdigest()
        rows[key] = out["rows"][0]
    a, b = rows["a"], rows["b"]
    assert a["ed_source"] == "walks" and b["ed_source"] == "given"
    assert (b["ed_C"], b["ed_rho"], b["eta_paper"], b["T_paper"]) == (0.5, 0.4, 0.0002, 77)
    assert b["T_min"] == pytest.approx(a["T_min"] * 0.001 / 0.0002, rel=1e-9)
    assert main(["table", "bounds", str(p), "--ed-constants", "table", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tab:theoretical_bound" in err


def test_hypotheses_along_the_run(sys_noise):
    from netlqr_theory.algorithm import run_algorithm
    from netlqr_theory.bounds.trajectory import check_trajectory

    ctx = _Ctx(sys_noise, ed_C=0.01, ed_rho=0.5, T=5)
    ctx.run = run_algorithm(sys_noise, kappa=2, r=2, eta=1e-3, T=5, step_size_check=None, keep_every=1,
                            optimal=ctx.optimal)
    out = report_section(ctx)
    tr = out["trajectory"]
    assert tr["iterates_checked"] == 6 and set(tr["kappa_lower_limit"]) >= {"min", "max", "last"}
    ref = check_trajectory(sys_noise, ctx.run.snapshots, kappa=2, r=2, eta=1e-3,
                           ed=resolve_ed(sys_noise, sys_noise.K0, r=2, settings=ctx.settings).ed).to_dict()
    assert tr["first_failure"] == ref["first_failure"]
    assert tr["kappa_lower_limit"] == ref["kappa_lower_limit"]
    along = [l for l in ctx.lines if "along the run" in l[1] or "every iterate" in l[1]]
    assert len(along) == 3
    step_line = [l for l in along if l[0] == "condition:stepsizecondition"][0]
    ff = (tr["first_failures"] or {}).get("step_size:as_printed")
    assert step_line[2] == ("holds" if ff is None else ("vacuous" if ff["vacuous"] else "violated"))
    # the K(0) line and the first iterate of the run agree
    k0 = [l for l in ctx.lines if l[1].endswith("at K(0)") and l[0] == "condition:stepsizecondition"][0]
    if ff is not None and ff["iterate"] == 0:
        assert k0[2] in ("violated", "vacuous")


def test_singular_Q_makes_the_statements_that_need_it_vacuous():
    s = random_system(sigma0=0.2)
    Q = np.diag([1.0] * 5 + [0.0] * 5)
    try:
        s = s.with_(Q=Q)
    except Exception as exc:                     # pragma: no cover - positive semidefinite Q not accepted yet
        pytest.skip(f"this version refuses a singular Q: {exc}")
    ctx = _Ctx(s, ed_C=0.01, ed_rho=0.5)
    out = report_section(ctx)
    json.dumps(out, allow_nan=False)
    assert out["sigma1_Q_positive"]["value"] is False
    lines = {l[0]: l for l in ctx.lines}
    for lab in ("condition:stepsizecondition", "condition:kappa low limit"):
        assert lines[lab][2] == "vacuous" and "sigma_1(Q) = 0" in lines[lab][3]
    assert out["step_size"]["status"] == "vacuous"
    # T_min does not involve sigma_1(Q): it is still decided
    assert out["T_min"]["verdict"]["verdict"] in ("holds", "violated")


def test_distinct_rows_both_encodings():
    from netlqr_theory.walks.potential import _distinct_rows

    rng = np.random.default_rng(0)
    cnt = rng.integers(0, 4, size=(500, 6))
    ref = np.unique(cnt, axis=0)
    for w in (4 ** np.arange(6, dtype=np.int64), None):
        got = _distinct_rows(cnt, w)
        assert sorted(map(tuple, got)) == sorted(map(tuple, ref))


def test_findings_speak_of_the_paper_only_at_the_paper_settings():
    s = paper_system("line", n=6)
    at_paper = report_section(_Ctx(s))
    mine = report_section(_Ctx(s, eta=0.002))
    assert at_paper["settings"]["paper_settings"] is True and mine["settings"]["paper_settings"] is False
    eta_f = [f for f in at_paper["findings"] if "ED-free" in f]
    assert eta_f and eta_f[0].startswith("the paper's eta = 0.001")
    mine_f = [f for f in mine["findings"] if "ED-free" in f]
    assert mine_f and mine_f[0].startswith("eta = 0.002") and not any("the paper's" in f for f in mine["findings"])


@pytest.mark.parametrize("system, kw", [
    (paper_system("line", n=1, sigma0=0.2), {}),                          # one agent, K0 = K*: T_min = -inf
    (random_system(sigma0=0.2), {"kappa": 10**9, "r": 10**9}),           # ranges far beyond the largest distance
    (random_system(sigma0=0.2), {"kappa": 0, "r": 0}),
])
def test_extreme_settings_give_plain_json_and_verdicts(system, kw):
    ctx = _Ctx(system, **kw)
    out = report_section(ctx)
    assert json.loads(json.dumps(out, allow_nan=False)) == out
    assert ctx.lines and all(l[2] in ("holds", "violated", "vacuous", "inconclusive") for l in ctx.lines)
    if "walk_constants" in out["ed"]:
        assert out["ed"]["walk_constants"]["r"] <= max(1, int(np.max(system.graph.dist[np.isfinite(system.graph.dist)])))
