"""The ``bounds`` verify section, ``netlqr table bounds``, the empirical instruments and bad inputs."""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math

import numpy as np
import pytest

from netlqr_theory import lqr
from netlqr_theory.bounds import (TERMS, EDConstants, at_range, ed_constants, final_gap, largest_descent_step,
                                  largest_stable_step, primitives,
                                  simulation_comparison, theorem_constants)
from netlqr_theory.bounds.table import DEFAULT_COLUMNS, TABLE_COLUMNS
from netlqr_theory.report.tables import render_table
from netlqr_theory.cli import main
from netlqr_theory.errors import InputError, UnstableControllerError
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import line
from netlqr_theory.report import VerifyContext, run_section
from netlqr_theory.system import NetworkedSystem


def _walk_numbers(d, path=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _walk_numbers(v, f"{path}{k}.")
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield f"{path}{k}", v


@pytest.fixture(scope="module")
def grid_section():
    s = paper_system("grid", n=3, sigma0=0.2)
    ctx = VerifyContext(s, certify=False)
    return s, run_section("bounds", ctx)


def test_section_keys_and_json(grid_section):
    s, out = grid_section
    text = json.dumps(out, allow_nan=False)          # plain JSON, no NaN/inf, no numpy scalars
    assert json.loads(text) == out
    for key in ("step_size", "smoothness", "kappa_lower_limit", "T_min", "performance_gap", "simulation",
                "supplementary", "empirical", "findings"):
        assert key in out
    st = out["step_size"]
    assert set(TERMS) <= set(st["terms"])
    vals = [st["terms"][t] for t in TERMS]
    if all(v is not None for v in vals):
        assert st["value"] == min(vals)
        assert st["terms"][st["binding"]] == st["value"]
    for name, num in _walk_numbers(out):
        assert isinstance(num, (int, float)) and math.isfinite(num), name
    # every number carries an enclosure sibling (possibly null with a note) or is a setting
    terms = st["terms"]
    for t in TERMS:
        assert f"{t}_enclosure" in terms


def test_section_values_match_the_library(grid_section):
    s, out = grid_section
    tc = theorem_constants(s, r=2, kappa=2, ed=ed_constants(s, r=2, fit_kappas=[0, 1, 2, 3]), certify=False,
                           oracle=False)
    got = out["step_size"]["readings"]["derived"]["terms"]
    for t in ("xi_perturbation", "convergence", "K1_stabilizing", "one"):
        assert got[t] == pytest.approx(tc.step_size["derived"].terms[t].value, rel=1e-12)
    # the empirical smoothness is below the derived L-bar, and L-bar dominates it in the comparison
    emp = out["smoothness"]["empirical"]["max_hessian_norm"]
    assert emp <= out["smoothness"]["readings"]["natural"]["value"]
    assert out["smoothness"]["comparison"]["natural"]["dominates"] is True
    # the one-step rows compare the actual change with the descent lemma
    for row in out["empirical"]["one_step"]:
        assert row["holds_L_natural"] is (row["actual"] <= row["bound_L_natural"] + 1e-9 * abs(row["bound_L_natural"]))


def test_section_vacuous_when_K0_unstable():
    s = paper_system("line", n=4)
    s = s.with_(K0=-2.0 * np.eye(4))
    ctx = VerifyContext(s, certify=False)
    out = run_section("bounds", ctx)
    assert out["verdict"] == "vacuous"


def test_simulation_comparison_decides_eta():
    s = paper_system("line", n=5, sigma0=0.3)
    p = primitives(s, r=4, certify=False)
    L = ed_constants(s, r=4, C=1.0, rho=0.5).L
    tiny = EDConstants(1e-12, 0.5, L, 0.3, "given", "given", "derived")
    big = simulation_comparison(s, p, tiny, eta=10.0, T=10)
    assert big["eta_satisfies_condition"]["derived"] is False
    small = simulation_comparison(s, p, tiny, eta=1e-14, T=10 ** 18)
    rows = small["by_kappa"] + small["by_r"]
    assert all(r_["eta_ok_derived"] for r_ in rows)
    assert small["eta_satisfies_condition"]["derived"] is True
    assert small["T_sufficient"] is True


def test_at_range_only_changes_the_projection():
    s = paper_system("cycle", n=7)
    p = primitives(s, r=1, certify=False)
    for r in (0, 2, 3):
        q = at_range(p, s, r)
        direct = primitives(s, r=r, certify=False)
        for k in p.values:
            assert q[k] == pytest.approx(direct[k], rel=1e-12, abs=1e-300), (r, k)


# ------------------------------------------------------------------ empirical instruments
def _scalar(a, b, q, r, psi=1.0, k=0.0):
    return NetworkedSystem(line(1), [[a]], [[b]], [[q]], [[r]], Psi=[[psi]], K0=[[k]])


def test_bisection_steps_on_a_scalar_system():
    # C(k) = psi (q + r k^2) / (1 - (a - b k)^2): stable iff |a - b k| < 1
    a, b = 0.5, 2.0
    s = _scalar(a, b, 1.0, 1.0)
    # along -D with D = -1: k = t, stable iff |0.5 - 2 t| < 1, i.e. t < 0.75
    t = largest_stable_step(s, 0.0, np.array([[-1.0]]), rel_tol=1e-10)
    assert t == pytest.approx(0.75, rel=1e-8)
    # descent along -D from k = 0: first t > 0 with C(t) = C(0), solved directly
    C = lambda k: (1 + k * k) / (1 - (a - b * k) ** 2)
    t_desc = largest_descent_step(s, 0.0, np.array([[-1.0]]), rel_tol=1e-10)
    assert C(t_desc) == pytest.approx(C(0.0), rel=1e-7)
    ks = np.linspace(1e-6, t_desc * (1 - 1e-6), 200)
    assert all(C(k) < C(0.0) for k in ks)


def test_final_gap_matches_an_independent_scalar_iteration():
    a, b, q, r, psi = 0.6, 1.0, 1.0, 1.0, 1.0
    s = _scalar(a, b, q, r, psi)
    eta, T = 0.05, 60
    k = 0.0
    for _ in range(T):
        f = a - b * k
        P = (q + r * k * k) / (1 - f * f)
        xi = psi / (1 - f * f)
        k -= eta * 2 * ((r + b * b * P) * k - b * P * a) * xi
    f = a - b * k
    CT = psi * (q + r * k * k) / (1 - f * f)
    fg = final_gap(s, r=0, eta=eta, T=T)
    Cs = lqr.optimal_controller(s).cost
    assert fg.gap == pytest.approx(CT - Cs, rel=1e-8, abs=1e-13)
    assert fg.monotone


# ------------------------------------------------------------------ the CLI table
@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    from netlqr_theory.spec import save_system

    p = tmp_path_factory.mktemp("bounds") / "line5.json"
    save_system(paper_system("line", n=5, sigma0=0.2), p)
    return p


@pytest.mark.parametrize("fmt", ["csv", "json", "markdown", "latex"])
def test_cli_table_bounds_formats(spec_file, fmt, capsys):
    rc = main(["table", "bounds", str(spec_file), "--format", fmt, "--no-empirical", "--no-certify", "--quiet",
               "--r", "1", "--kappa", "1"])
    assert rc == 0
    out = capsys.readouterr().out
    cols = list(DEFAULT_COLUMNS)
    digest = hashlib.sha256(spec_file.read_bytes()).hexdigest()
    if fmt == "json":
        data = json.loads(out)
        assert data["provenance"]["spec_sha256"] == digest
        rows = data["rows"]
        assert len(rows) == 1 and rows[0]["n"] == 5 and rows[0]["eta_paper"] == 0.001
        return
    head, body = out.split("\n", 1)                # the provenance comment, then the table
    comment = {"csv": "# provenance: ", "markdown": "<!-- provenance: ", "latex": "% provenance: "}[fmt]
    assert head.startswith(comment) and digest in head
    if fmt == "csv":
        rows = list(csv.reader(io.StringIO(body)))
        assert rows[0] == cols and len(rows) == 2
    elif fmt == "markdown":
        lines = body.strip().splitlines()
        assert lines[0].count("|") == len(cols) + 1 and len(cols) <= 9
        assert all(ln.startswith("[") or ln.startswith("*") for ln in lines[3:] if ln)   # the footnotes
    else:
        assert body.startswith(r"\begin{table}") and "\\toprule" in body and "\\caption{" in body
        assert body.rstrip().endswith(r"\end{table}") and body.count("$") % 2 == 0


def test_cli_table_bounds_bad_example(capsys):
    assert main(["table", "bounds", "--example", "torus", "--quiet"]) == 2
    assert "torus" in capsys.readouterr().err


# ------------------------------------------------------------------ invalid input table
_S = paper_system("line", n=4)

BAD = [
    (lambda: theorem_constants(_S, r=-1, kappa=1, certify=False), InputError, "r must be"),
    (lambda: theorem_constants(_S, r=1, kappa="two", certify=False), InputError, "kappa must be"),
    (lambda: theorem_constants(_S, r=1, kappa=1, eta=0.0, certify=False), InputError, "eta must be positive"),
    (lambda: theorem_constants(_S, r=1, kappa=1, epsilon=-1.0, certify=False), InputError, "epsilon"),
    (lambda: theorem_constants(_S, np.ones((3, 3)), r=1, kappa=1, certify=False), InputError, "K must have shape"),
    (lambda: theorem_constants(_S, 5 * np.eye(4), r=1, kappa=1, certify=False), UnstableControllerError,
     "does not stabilize"),
    (lambda: ed_constants(_S, r=1, rho=1.5), InputError, "rho must lie in (0, 1)"),
    (lambda: ed_constants(_S, r=1, C=-1.0), InputError, "C must be >= 0"),
    (lambda: ed_constants(_S, r=1, L=[1.0, 2.0]), InputError, "L must be n = 4"),
    (lambda: render_table([], "html"), InputError, "unknown format"),
]


@pytest.mark.parametrize("call, err, fragment", BAD)
def test_bad_inputs(call, err, fragment):
    with pytest.raises(err) as exc:
        call()
    assert fragment in str(exc.value)


def test_certified_enclosures_contain_the_float_values():
    from netlqr_theory import certify

    if getattr(certify, "certified_evaluation", None) is None:
        pytest.skip("certify.certified_evaluation not available")
    s = paper_system("grid", n=3, sigma0=0.2)
    p = primitives(s, r=1)
    from netlqr_theory.bounds._arith import interval_of_ball

    enclosed = [k for k, b in p.balls.items() if b is not None]
    assert {"C", "q_min", "mu", "norm_B"} <= set(enclosed)
    for k in enclosed:
        lo, hi = interval_of_ball(p.balls[k])
        assert lo <= p[k] <= hi, k
    tc = theorem_constants(s, r=1, kappa=1, prims=p, oracle=False)
    for t in ("xi_perturbation", "convergence"):
        num = tc.step_size["as_printed"].terms[t]
        assert num.certified and num.lo <= num.value <= num.hi


# ---------------------------------------------------------- a table a paper can paste
def _printed_unit(text: str):
    """The unit in the last printed digit of a decimal such as 62.6, 1.2e-7, 133."""
    from decimal import Decimal

    d = Decimal(text)
    return d, Decimal(1).scaleb(d.as_tuple().exponent)


@pytest.fixture(scope="module")
def certified_rows():
    from netlqr_theory.bounds import bounds_table

    return bounds_table([paper_system("line", n=6, sigma0=0.3), paper_system("cycle", n=5)], empirical=False)


def test_every_printed_digit_is_certified_by_its_enclosure(certified_rows):
    """Each number printed without the uncertified mark lies, with its whole enclosure, within half a unit of
    its last printed digit; the marked ones have no enclosure."""
    from decimal import Decimal

    cols = [c[0] for c in TABLE_COLUMNS]
    md = render_table(certified_rows, "markdown", all_columns=True)
    body = [ln for ln in md.splitlines() if ln.startswith("| paper")]
    checked = 0
    for row, line in zip(certified_rows, body):
        cells = [c.strip() for c in line.strip("|").split("|")]
        for key, text in zip(cols, cells):
            num = text.split(" [")[0]
            enc = (row.get("enclosures") or {}).get(key)
            if num.endswith("*"):
                assert enc is None, (key, text)
                continue
            try:
                p, u = _printed_unit(num)
            except Exception:
                continue                           # a word: vacuous, a dash, a verdict, a name
            if key in ("n", "T_paper") or enc is None:
                continue
            lo, hi = Decimal(repr(enc[0])), Decimal(repr(enc[1]))
            assert p - u / 2 <= lo and hi <= p + u / 2, (key, text, enc)
            checked += 1
    assert checked >= 4


def test_table_defaults_columns_all_and_vacuous_footnotes(certified_rows):
    md = render_table(certified_rows, "markdown")
    head = md.splitlines()[0]
    assert head.count("|") - 1 == len(DEFAULT_COLUMNS) <= 9
    full = render_table(certified_rows, "markdown", all_columns=True)
    assert full.splitlines()[0].count("|") - 1 == len(TABLE_COLUMNS)
    picked = render_table(certified_rows, "markdown", columns=["system", "C0", "C_star"])
    assert picked.splitlines()[0] == "| system | C(K0) | C(K*) |"
    # a step-size bound <= 0 prints as vacuous with its reason in a numbered footnote
    for row, line in zip(certified_rows, [ln for ln in full.splitlines() if ln.startswith("| paper")]):
        if row["step_as_printed"] is not None and row["step_as_printed"] <= 0:
            assert "vacuous [" in line
            n = line.split("vacuous [")[1].split("]")[0]
            assert any(ln.startswith(f"[{n}] ") for ln in full.splitlines())
    with pytest.raises(InputError, match="unknown column"):
        render_table(certified_rows, "markdown", columns=["nope"])


def test_table_C0_and_C_star_differ_in_print_when_their_enclosures_do(certified_rows):
    r = certified_rows[0]
    picked = render_table([r], "markdown", columns=["C0", "C_star"]).splitlines()[2]
    a, b = [c.strip() for c in picked.strip("|").split("|")]
    lo0, hi0 = r["enclosures"]["C0"]
    lo1, hi1 = r["enclosures"]["C_star"]
    if hi1 < lo0:                                   # the enclosures are disjoint: the printed values differ
        assert a != b


def test_table_latex_compiles(certified_rows, tmp_path):
    import shutil
    import subprocess

    tex = render_table(certified_rows, "latex", all_columns=True, caption="Constants, kappa = 2")
    assert tex.count("$") % 2 == 0 and "\\caption{" in tex and "\\toprule" in tex
    if shutil.which("pdflatex") is None:
        pytest.skip("no pdflatex on this machine")
    (tmp_path / "t.tex").write_text("\\documentclass{article}\\usepackage{booktabs}"
                                    "\\usepackage[landscape,margin=1cm]{geometry}\\begin{document}\\tiny\n"
                                    + tex + "\\end{document}\n")
    p = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "t.tex"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout[-2000:]


def test_cli_table_bounds_unstable_K0_says_how_to_fix(tmp_path, capsys):
    from netlqr_theory.spec import save_system

    p = tmp_path / "unstable.json"
    save_system(paper_system("line", n=4).with_(K0=-2.0 * np.eye(4)), p)
    assert main(["table", "bounds", str(p), "--quiet", "--no-empirical"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "netlqr controllers" in err and "stabilizing_controller" in err


def test_cli_table_bounds_size_and_columns(capsys):
    assert main(["table", "bounds", "--example", "line", "--size", "5", "--quiet", "--no-empirical", "--no-certify",
                 "--columns", "system,n,T_min", "--format", "csv"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1] == "system,n,T_min" and out[2].startswith("paper-line,5,")
    assert main(["table", "bounds", "--example", "line", "--size", "5", "--quiet", "--columns", "bogus"]) == 2
    assert "--columns" in capsys.readouterr().err


def test_one_scalar_certified_number_type_and_the_json_keys():
    """The theorem's constants are certify.Enclosure (no second number type); put() writes x, x_enclosure
    and x_note from it, the enclosure containing the value when certified."""
    from netlqr_theory.bounds.section import put
    from netlqr_theory.certify.enclosure import UNCERTIFIED, Enclosure

    s = paper_system("line", n=5, sigma0=0.2)
    tc = theorem_constants(s, r=1, kappa=1, certify=True, oracle=False)
    nums = [tc.zeta, tc.E, tc.E0, tc.T_min, tc.T_factor, *tc.L_bar.values(), *tc.kappa_lower_limit.values()]
    nums += [t for st in tc.step_size.values() for t in st.terms.values()] + [st.value for st in tc.step_size.values()]
    assert all(type(n) is Enclosure for n in nums)
    cert = tc.L_bar["natural"]
    assert cert.certified and cert.lo <= cert.value <= cert.hi
    d: dict = {}
    put(d, "L", cert)
    put(d, "u", Enclosure.uncertified(2.5, "derived here"))
    put(d, "inf", Enclosure.uncertified(math.inf, "derived here", "vacuous: L_i infinite"))
    assert d["L"] == cert.value and d["L_enclosure"] == [cert.lo, cert.hi] and d["L_note"] == cert.note
    assert d["u"] == 2.5 and d["u_enclosure"] is None and d["u_note"] == UNCERTIFIED
    assert d["inf"] is None and d["inf_note"] == "+inf; vacuous: L_i infinite"
