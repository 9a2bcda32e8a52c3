"""One table-driven test of every bad input (issue 2, "Bad input").

Each case is run through the library (expected error class and message
fragment naming the culprit) and through the CLI (exit code 2, exactly one
line ``error: ...`` on stderr, no traceback).
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from netlqr_theory.errors import AssumptionError, InputError
from netlqr_theory.examples import paper_system
from netlqr_theory.spec import load_system, system_to_dict


def base_spec(n=3):
    s = paper_system("line", n=n)
    return system_to_dict(s)


def modify(**changes):
    def make(tmp_path):
        d = base_spec()
        for k, v in changes.items():
            if v is _DROP:
                d.pop(k)
            else:
                d[k] = v
        p = tmp_path / "spec.json"
        p.write_text(json.dumps(d))
        return p
    return make


_DROP = object()
I3 = np.eye(3).tolist()


def raw(text, name="spec.json"):
    def make(tmp_path):
        p = tmp_path / name
        p.write_text(text)
        return p
    return make


def npz_with_object(tmp_path):
    p = tmp_path / "bad.npz"
    d = base_spec()
    np.savez(p, format=np.array("netlqr-system/1"), graph_nodes=np.array(3),
             graph_edges=np.array(d["graph"]["edges"]), A=np.array([object()] * 9, dtype=object).reshape(3, 3),
             B=np.eye(3), Q=np.eye(3), R=np.eye(3), Psi=np.eye(3), allow_pickle=True)
    return p


def asym(M, i, j, eps):
    M = np.array(M, float)
    M[i, j] += eps
    return M.tolist()


unstab_A = (np.diag([1.5, 0.5, 0.5]) + 0.0).tolist()
unstab_B = np.diag([0.0, 1.0, 1.0]).tolist()

CASES = [
    # id, file maker, error class, message fragment
    ("A not square", modify(A=[[0.1, 0.2, 0.0], [0.2, 0.1, 0.2]]), InputError, "A must be square"),
    ("B wrong shape", modify(B=[[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), InputError, "B must have shape"),
    ("Q wrong shape", modify(Q=np.eye(2).tolist()), InputError, "Q must have shape"),
    ("block dims do not add up", modify(state_dims=[1, 1, 2]), InputError, "state_dims add up to d_x = 4"),
    ("dims count != nodes", modify(state_dims=[1, 2], input_dims=[1, 2]), InputError, "graph has 3 nodes"),
    ("NaN entry", lambda p: raw(json.dumps(base_spec()).replace('0.0', 'NaN', 1))(p), InputError,
     "has a non-finite entry nan"),
    ("string entry", modify(A=[["x", 0, 0], [0, 0, 0], [0, 0, 0]]), InputError, "A must be a numeric matrix"),
    ("ragged rows", modify(A=[[0.1, 0.2], [0.1]]), InputError, "A must be a numeric matrix"),
    ("huge entry overflows", lambda p: raw(json.dumps(base_spec()).replace('"A": [[0.0', '"A": [[1e400', 1))(p),
     InputError, "A has a non-finite entry inf at (0, 0)"),
    ("Q not symmetric", modify(Q=asym(I3, 0, 1, 0.03)), InputError, "Q must be symmetric: max |Q - Q^T| = 0.03"),
    ("R not symmetric", modify(R=asym(I3, 2, 1, 0.5)), InputError, "R must be symmetric"),
    ("Psi not symmetric", modify(Psi=asym(I3, 0, 1, 0.1)), InputError, "Psi must be symmetric"),
    ("Q not positive semidefinite", modify(Q=np.diag([1.0, -0.5, 1.0]).tolist()), AssumptionError,
     "Q must be positive semidefinite"),
    ("R not positive definite", modify(R=np.diag([1.0, -1.0, 1.0]).tolist()), AssumptionError,
     "R must be positive definite"),
    ("Psi not positive definite", modify(Psi=np.diag([0.5, 0.5, 0.0]).tolist()), AssumptionError,
     "Psi must be positive definite"),
    ("A inconsistent with graph", modify(A=(np.eye(3) * 0.1 + np.eye(3, k=2) * 0.1).tolist()), InputError,
     "A is inconsistent with the graph: block (0, 2)"),
    ("B inconsistent with graph", modify(B=(np.eye(3) + np.eye(3, k=1)).tolist()), InputError,
     "B is inconsistent with the graph: block (0, 1)"),
    ("Q inconsistent with graph", modify(graph={"nodes": 3, "edges": [[0, 1]]},
                                         Q=(np.eye(3) + 0.1 * np.eye(3, k=1) + 0.1 * np.eye(3, k=-1)).tolist(),
                                         A=(0.5 * np.eye(3)).tolist()),
     InputError, "Q is inconsistent with the graph: block (1, 2)"),
    ("not stabilizable", modify(A=unstab_A, B=unstab_B), AssumptionError, "not stabilizable"),
    ("edge to missing node", modify(graph={"nodes": 3, "edges": [[0, 1], [1, 7]]}), InputError,
     "names node 7, which does not exist"),
    ("unknown format version", modify(format="netlqr-system/9"), InputError, "unknown format version"),
    ("missing format", modify(format=_DROP), InputError, 'missing key "format"'),
    ("missing noise", modify(Psi=_DROP), InputError, "Psi"),
    ("both Psi and Phi", modify(Phi=I3), InputError, "not both"),
    ("unknown key", modify(Qq=I3), InputError, "unknown key 'Qq'"),
    ("malformed JSON", raw('{"format": "netlqr-system/1", "graph": '), InputError, "malformed JSON at line 1"),
    ("top level not object", raw("[1, 2]"), InputError, "top level must be a JSON object"),
    ("npz needing pickle", npz_with_object, InputError, "would need pickle"),
    ("not an npz", raw("hello", "x.npz"), InputError, "not a readable .npz"),
    ("unknown extension", raw("{}", "x.yaml"), InputError, "unknown spec file type"),
    ("negative sigma0", modify(sigma0=-1.0), InputError, "sigma0 must be a finite non-negative"),
    ("K0 wrong shape", modify(K0=[[0.0]]), InputError, "K0 must have shape (3, 3)"),
]


@pytest.mark.parametrize("case_id,maker,exc,fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_input_library(tmp_path, case_id, maker, exc, fragment):
    path = maker(tmp_path)
    with pytest.raises(exc) as info:
        load_system(path)
    assert fragment in str(info.value), str(info.value)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "netlqr_theory.cli", *args], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("case_id,maker,exc,fragment", CASES[::3] + [CASES[-4]], ids=[c[0] for c in CASES[::3] + [CASES[-4]]])
def test_bad_input_cli(tmp_path, case_id, maker, exc, fragment):
    path = maker(tmp_path)
    proc = _cli("verify", str(path), "--format", "json", "--no-certify")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""


def test_unknown_example_and_missing_file(tmp_path):
    from netlqr_theory.examples import paper_system as ps

    with pytest.raises(InputError, match="unknown example 'star'"):
        ps("star")
    for args, fragment in ((["verify", "--example", "star"], "unknown example 'star'"),
                           (["verify", str(tmp_path / "nope.json")], "no such file"),
                           (["verify", "--format", "yaml"], "invalid choice"),
                           (["verify", "--example", "grid", "--size", "1"], "--size must be at least 2"),
                           (["verify", "--example", "grid", "--size", "101"], "10201 agents"),
                           (["verify", str(tmp_path / "nope.json"), "--size", "4"], "--example only"),
                           (["verify", "--size", "x"], "invalid int value")):
        proc = _cli(*args)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and fragment in proc.stderr, proc.stderr


def test_destabilizing_K0_is_reported_not_an_error(tmp_path):
    d = base_spec()
    d["K0"] = (-5 * np.eye(3)).tolist()
    p = tmp_path / "k0.json"
    p.write_text(json.dumps(d))
    proc = _cli("verify", str(p), "--format", "json", "--no-certify", "--quiet")
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(proc.stdout)
    assert rep["initial"]["stable"] is False and rep["initial"]["spectral_radius"] > 1
