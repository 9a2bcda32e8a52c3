"""netlqr_theory.verify and netlqr verify: settings, summary, provenance, renderings, one SDP solve."""
import hashlib
import json
import subprocess
import sys

import numpy as np
import pytest

import netlqr_theory as nt
from netlqr_theory.errors import InputError
from netlqr_theory.provenance import system_sha256
from netlqr_theory.report import VERDICTS, Report, VerifySettings


def _system():
    return nt.paper_system("line", n=6)


@pytest.mark.parametrize("kw, culprit", [
    ({"kappa": -1}, "kappa"), ({"kappa": 2.5}, "kappa"), ({"kappa": True}, "kappa"), ({"r": "two"}, "r"),
    ({"eta": 0.0}, "eta"), ({"eta": float("nan")}, "eta"), ({"T": 0}, "T"), ({"epsilon": -1.0}, "epsilon"),
    ({"ed_constants": "guess"}, "ed_constants"), ({"ed_constants": "given", "ed_C": 1.0}, "ed_rho"),
    ({"ed_C": 1.0, "ed_rho": 1.0}, "ed_rho"), ({"ed_C": 1.0, "ed_rho": 0.5, "ed_constants": "walks"},
                                                 "ed_constants"),
    ({"iterates": -3}, "iterates"), ({"sdp_time_limit": 0.0}, "sdp_time_limit"),
])
def test_bad_settings_are_refused_naming_the_culprit(kw, culprit):
    with pytest.raises(InputError) as e:
        VerifySettings(**kw)
    assert e.value.culprit == culprit and "--" not in str(e.value)    # the parameter, not a flag


def test_settings_are_exact_and_defaults_named():
    s = VerifySettings(kappa=3, eta=0.01)
    d = s.to_dict(_system())
    assert d["kappa"] == 3 and isinstance(d["kappa"], int) and d["r"] == 2 and d["T"] == 4000
    assert set(s.defaults) == {"r", "T", "epsilon", "ed_constants"}
    assert d["paper_settings"] is False                         # eta = 0.01 is not the paper's
    assert VerifySettings().is_paper_settings(_system()) is True
    assert VerifySettings(kappa=4).is_paper_settings(_system()) is False   # 4 is not in the paper's lists
    assert VerifySettings(ed_C=3.0, ed_rho=0.5).ed_constants == "given"


def test_verify_returns_a_report_with_summary_settings_and_provenance():
    s = _system()
    rep = nt.verify(s, kappa=3, r=2, eta=0.002, T=50, iterates=5, sections=["initial", "algorithm"],
                    certify=False, command="test")
    assert isinstance(rep, Report) and "Report" in repr(rep) and len(repr(rep)) < 400
    d = json.loads(rep.to_json())
    assert set(d["settings"]) >= {"kappa", "r", "eta", "T", "epsilon", "sigma0", "ed_constants"}
    assert d["settings"]["kappa"] == 3 and d["settings"]["eta"] == 0.002
    assert set(d["provenance"]) == {"command", "version", "code", "environment", "spec_sha256", "created"}
    assert d["provenance"]["spec_sha256"] == system_sha256(s) and d["provenance"]["command"] == "test"
    for e in d["summary"]:
        assert set(e) >= {"label", "statement", "verdict", "reason"} and e["verdict"] in VERDICTS
    # the run is made at the user's kappa, r, eta and checked iterate by iterate: compare with a hand-written run
    alg = d["algorithm"]
    assert alg["settings"]["kappa"] == 3 and alg["settings"]["eta"] == 0.002 and alg["iterations"] == 5
    K = s.K0.copy()
    from netlqr_theory.localized import localized_gradient
    for _ in range(5):
        K = K - 0.002 * localized_gradient(s, K, kappa=3, r=2)
    assert np.isclose(alg["final_cost"], nt.cost(s, K), rtol=1e-10)


def test_a_destabilizing_K0_is_violated_and_points_to_a_stabilizing_controller():
    s = _system()
    bad = s.with_(K0=-2.0 * np.eye(s.d_u, s.d_x))
    rep = nt.verify(bad, sections=["initial"], certify=True)
    (e,) = rep.entry("theorem:main theorem")
    assert e.verdict == "violated" and "netlqr controllers" in e.reason
    # the same check on the stabilizing K0 holds: it can tell the two apart
    (e0,) = nt.verify(s, sections=["initial"], certify=True).entry("theorem:main theorem")
    assert e0.verdict == "holds"


def test_sections_pull_in_what_they_need_and_say_so():
    rep = nt.verify(_system(), sections=["algorithm"], certify=False, iterates=2)
    assert list(rep.sections) == ["initial", "algorithm"]
    assert rep.settings["sections_added"] == ["initial"] and "algorithm needs initial" in rep.settings["sections_note"]


def test_renderings_open_with_the_headline():
    rep = nt.verify(_system(), sections=["initial"], certify=False)
    text = rep.to_text()
    assert text.splitlines()[1].lstrip().startswith(rep.conclusion["verdict"].upper())
    assert text.index("SUMMARY") < text.index("details:") and "DETAILS" not in text
    full = rep.to_text(details=True)
    assert full.index("SUMMARY") < full.index("DETAILS") and full.startswith(text.split("\n  details:")[0][:200])
    md = rep.to_markdown()
    assert md.index(f"**{rep.conclusion['verdict'].capitalize()}**") < md.index("## Summary")
    assert "| verdict | label | statement | reason | rests on | certified |" in md and "| `field` |" not in md
    tex = rep.to_latex()
    assert "\\toprule" in tex and "\\midrule" in tex and "\\bottomrule" in tex and "\\texttt{theorem:main theorem}" in tex
    assert tex.count("$") % 2 == 0 and "\\begin{document}" in tex and tex.rstrip().endswith("\\end{document}")


def test_uncertified_labels_follow_the_value_types():
    rep = nt.verify(_system(), sections=["system", "initial"], certify=False).to_dict()
    assert "n_agents_enclosure" not in rep["system"]              # integers are exact
    assert rep["initial"]["cost_enclosure"] is None              # a floating measurement
    assert "x_enclosure null" in rep["initial"]["enclosure_note"]


def test_the_sdp_is_solved_once_with_the_users_route_and_limit(monkeypatch):
    pytest.importorskip("cvxpy")
    import netlqr_theory.sdp as sdp

    calls = []
    real = sdp.sdp_controller

    def counting(system, **kw):
        calls.append(kw)
        return real(system, **kw)

    monkeypatch.setattr(sdp, "sdp_controller", counting)
    s = nt.paper_system("line", n=4)
    rep = nt.verify(s, sections=["sdp", "decay"], sdp=True, sdp_route="clarabel-covariance", sdp_time_limit=30.0,
                    certify=False, iterates=0)
    assert len(calls) == 1 and rep.sdp_solves == 1
    assert calls[0]["route"] == "clarabel-covariance" and calls[0]["time_limit"] == 30.0
    assert "K_sdp" in rep.sections["decay"]["controllers"]


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "netlqr_theory.cli", *args], capture_output=True, text=True,
                          timeout=600, **kw)


@pytest.mark.parametrize("args, culprit", [(["--kappa", "-1"], "--kappa"), (["--eta", "0"], "eta"),
                                           (["--ed-rho", "2", "--ed-C", "1"], "ed"),
                                           (["--ed-constants", "given"], "--ed-")])
def test_cli_refuses_bad_settings_in_one_line(args, culprit):
    p = _cli("verify", "--example", "line", "--size", "5", *args)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and culprit in p.stderr
    assert "Traceback" not in p.stderr


def test_cli_provenance_hash_is_the_spec_files(tmp_path):
    from netlqr_theory.spec import save_system

    path = tmp_path / "sys.json"
    save_system(_system(), path)
    p = _cli("verify", str(path), "--sections", "initial", "--no-certify", "--format", "json", "--quiet")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["provenance"]["spec_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert d["provenance"]["command"].startswith("netlqr verify")


def test_table_constants_on_a_graph_outside_the_table_are_refused_before_any_work():
    from netlqr_theory.graphs import NetworkGraph

    g = NetworkGraph(4, [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)])       # not a line, cycle, tree or grid
    s = nt.paper_system("line", n=4)
    from netlqr_theory.spec import system_from_dict, system_to_dict

    d = system_to_dict(s)
    d["graph"] = {"nodes": 4, "edges": [list(e) for e in g.edges]}
    s2 = system_from_dict(d)
    with pytest.raises(InputError) as e:
        nt.verify(s2, ed_constants="table", certify=False)
    assert e.value.culprit == "--ed-constants"
