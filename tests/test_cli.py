"""The ``netlqr`` command line: verify on the paper systems, JSON keys, lazy imports."""
import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg as sla

from netlqr_theory.examples import paper_system


def run_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "netlqr_theory.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_help_imports_no_heavy_library():
    code = ("import sys; from netlqr_theory.cli import build_parser; build_parser().format_help(); "
            "print(sorted(m for m in ('numpy', 'scipy', 'cvxpy', 'sympy', 'networkx', 'flint', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_help_lists_verify():
    proc = run_cli("--help")
    assert proc.returncode == 0 and "verify" in proc.stdout


@pytest.mark.parametrize("kind", ["line", "cycle", "tree", "grid"])
def test_verify_prints_optimal_cost_of_each_paper_system(kind):
    proc = run_cli("verify", "--example", kind, "--format", "json", "--quiet", "--sections", "system,optimal,initial")
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(proc.stdout)
    s = paper_system(kind)
    # independent reference: scipy's DARE, cost tr(P Psi) (sigma0 = 0)
    P = sla.solve_discrete_are(s.A, s.B, s.Q, s.R)
    assert np.isclose(rep["optimal"]["cost"], np.trace(P @ s.Psi), rtol=1e-10)
    assert rep["system"]["n_agents"] == s.n and rep["system"]["d_x"] == s.d_x and rep["system"]["d_u"] == s.d_u
    assert rep["optimal"]["riccati_residual"] < 1e-12
    assert 0 < rep["optimal"]["spectral_radius"] < 1
    assert rep["initial"]["stable"] in (True, None)
    # K0 = 0: C(K0) = tr(Xi_0), Xi_0 = Psi + A Xi_0 A^T
    Xi0 = sla.solve_discrete_lyapunov(s.A, s.Psi)
    assert np.isclose(rep["initial"]["cost"], np.trace(Xi0), rtol=1e-10)


def test_verify_default_is_grid_and_formats():
    proc = run_cli("verify", "--format", "markdown", "--quiet", "--sections", "system,optimal")
    assert proc.returncode == 0 and "| `n_agents` | 121 |" in proc.stdout
    proc = run_cli("verify", "--example", "line", "--quiet", "--sections", "system,optimal")
    assert proc.returncode == 0 and "cost" not in proc.stdout and "--details" in proc.stdout   # headline, summary
    proc = run_cli("verify", "--example", "line", "--quiet", "--sections", "system,optimal", "--details")
    assert proc.returncode == 0 and "cost" in proc.stdout


def test_verify_sigma0_adds_trace_R():
    a = json.loads(run_cli("verify", "--example", "line", "--format", "json", "--quiet",
                           "--sections", "optimal").stdout)
    b = json.loads(run_cli("verify", "--example", "line", "--sigma0", "0.5", "--format", "json", "--quiet",
                           "--sections", "optimal").stdout)
    assert np.isclose(b["optimal"]["cost"] - a["optimal"]["cost"], 0.25 * 99, rtol=1e-10)


def test_example_size():
    """``--size`` builds the paper system of another size (the 5x5 grid: 25 agents)."""
    out = json.loads(run_cli("verify", "--example", "grid", "--size", "5", "--sections", "system,optimal",
                             "--format", "json", "--quiet").stdout)
    assert out["system"]["n_agents"] == 25 and out["system"]["graph"]["diameter"] == 8
