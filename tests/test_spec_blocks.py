"""The block-sparse spec form and NetworkedSystem with sparse operators: round trips and named errors."""
from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
import scipy.sparse as sp

from netlqr_theory.errors import AssumptionError, InputError
from netlqr_theory.examples import paper_system
from netlqr_theory.graphs import line
from netlqr_theory.spec import load_system, save_system
from netlqr_theory.spec_blocks import FORMAT, system_from_blocks, system_to_blocks
from netlqr_theory.sparse.engine import densified
from netlqr_theory.sparse.examples import random_geometric_system, sparse_paper_system
from netlqr_theory.system import NetworkedSystem


def _two_dim_system():
    """Four agents on a line with state dimensions (2, 1, 2, 1) and inputs (1, 1, 2, 1), nonsymmetric A."""
    g = line(4)
    xd, ud = (2, 1, 2, 1), (1, 1, 2, 1)
    rng = np.random.default_rng(0)
    dx, du = sum(xd), sum(ud)
    xo = np.r_[0, np.cumsum(xd)]
    uo = np.r_[0, np.cumsum(ud)]
    A = np.zeros((dx, dx))
    B = np.zeros((dx, du))
    for i in range(4):
        for j in range(4):
            if abs(i - j) <= 1:
                A[xo[i]:xo[i + 1], xo[j]:xo[j + 1]] = 0.2 * rng.normal(size=(xd[i], xd[j]))
        B[xo[i]:xo[i + 1], uo[i]:uo[i + 1]] = rng.normal(size=(xd[i], ud[i])) + 1.0
    L = np.eye(dx) + 0.1 * (np.abs(A) > 0)
    Q = L @ L.T
    Q = np.where(np.abs(A @ A.T) > 0, Q, 0.0)
    Q = Q + dx * np.eye(dx)
    R = np.diag(rng.uniform(1, 2, du))
    return NetworkedSystem(g, A, B, Q, R, Psi=np.eye(dx), state_dims=xd, input_dims=ud, check_stabilizable=False)


@pytest.mark.parametrize("ext", ["json", "npz"])
def test_block_spec_round_trip_keeps_every_number(tmp_path, ext):
    dense = _two_dim_system()
    path = tmp_path / f"s.{ext}"
    save_system(dense, path, blocks=True)
    back = load_system(path)
    assert back.is_sparse and back.state_dims == dense.state_dims and back.input_dims == dense.input_dims
    for k in ("A", "B", "Q", "R", "Psi"):
        assert np.array_equal(getattr(back, k).toarray(), getattr(dense, k)), k
    assert back.graph.edges == dense.graph.edges


def test_a_sparse_system_is_saved_in_the_block_form_by_default(tmp_path):
    system = random_geometric_system(500, seed=2)
    save_system(system, tmp_path / "r.npz")
    save_system(system, tmp_path / "r.json")
    assert json.loads((tmp_path / "r.json").read_text())["format"] == FORMAT
    for f in ("r.npz", "r.json"):
        back = load_system(tmp_path / f)
        assert abs(back.A - system.A).max() == 0 and abs(back.Q - system.Q).max() == 0


def test_dense_specs_still_load_as_dense(tmp_path):
    system = paper_system("line", n=5)
    save_system(system, tmp_path / "d.json")
    save_system(system, tmp_path / "d.npz")
    assert not load_system(tmp_path / "d.json").is_sparse and not load_system(tmp_path / "d.npz").is_sparse


def test_sparse_and_dense_systems_agree_on_the_default_local_costs():
    dense = _two_dim_system()
    sparse = system_from_blocks(system_to_blocks(dense))
    for i in range(4):
        assert np.array_equal(sparse.local_Q.support(i), dense.local_Q.support(i))
        assert np.allclose(sparse.local_Q.compact(i), dense.local_Q.compact(i), rtol=1e-15, atol=0)
        assert np.allclose(sparse.local_R.compact(i), dense.local_R.compact(i), rtol=1e-15, atol=0)
    assert np.allclose(sparse.local_Q.total().toarray(), dense.local_Q.total())
    assert sparse.Q_positive_definite == dense.Q_positive_definite


def test_the_sparse_paper_system_equals_the_dense_one():
    a, b = sparse_paper_system("grid", n=12), paper_system("grid", n=12)
    d = densified(a)
    for k in ("A", "B", "Q", "R", "Psi"):
        assert np.array_equal(getattr(d, k), getattr(b, k))
    assert "proven" in a.meta["sparse_checks"]["stabilizability"]


def _spec(**changes):
    base = {"format": FORMAT, "graph": {"nodes": 3, "edges": [[0, 1], [1, 2]]},
            "A": [[0, 0, [[0.5]]], [0, 1, [[0.1]]], [1, 1, [[0.5]]], [2, 2, [[0.5]]]],
            "B": [[i, [[1.0]]] for i in range(3)], "Q": [[i, i, [[1.0]]] for i in range(3)],
            "R": [[i, [[1.0]]] for i in range(3)], "Psi": [[i, i, [[0.5]]] for i in range(3)]}
    base.update(changes)
    return {k: v for k, v in base.items() if v is not None}


BAD_BLOCKS = [
    (dict(Qq=[]), InputError, "unknown key 'Qq'"),
    (dict(format="netlqr-blocks/9"), InputError, "unknown format version"),
    (dict(R=None), InputError, "missing key 'R'"),
    (dict(Phi=[[0, 0, [[1.0]]]]), InputError, 'exactly one of "Psi" and "Phi"'),
    (dict(A=[[0, 3, [[0.1]]]]), InputError, "A[0]: agent 3 does not exist"),
    (dict(A=[[0, 0, [[0.1]]], [0, 0, [[0.2]]]]), InputError, "A[1] repeats block (0, 0)"),
    (dict(A=[[0, 2, [[0.1]]]]), InputError, "dist(0, 2) > 1"),
    (dict(A=[[0, 0, [[0.1, 0.2]]]]), InputError, "A[0] must have shape (1, 1)"),
    (dict(A=[[0, 0, [["0.1"]]]]), InputError, "is a string"),
    (dict(A=[[0, True, [[0.1]]]]), InputError, "agent index must be an integer"),
    (dict(A={"0": 1}), InputError, "A must be a list of blocks"),
    (dict(B=[[0, 1, [[1.0]]]]), InputError, "B[0] must be [i, matrix]"),
    (dict(Q=[[1, 0, [[0.1]]]] + [[i, i, [[1.0]]] for i in range(3)]), InputError, "below the diagonal"),
    (dict(Q=[[0, 0, [[-1.0]]], [1, 1, [[1.0]]], [2, 2, [[1.0]]]]), AssumptionError, "Q must be positive semidefinite"),
    (dict(R=[[0, [[1.0]]], [1, [[-1.0]]], [2, [[1.0]]]]), AssumptionError, "R must be positive definite"),
    (dict(Psi=[[0, 0, [[0.5]]], [1, 1, [[0.5]]]]), AssumptionError, "Psi must be positive definite"),
    (dict(A=[[0, 0, [[float("inf")]]]]), InputError, "non-finite"),
    (dict(A=[[0, 0, [[1e60]]]]), InputError, "at most 1e+50"),
    (dict(sigma0="0"), InputError, "sigma0 must be a number"),
    (dict(state_dims=[1, 1]), InputError, "state_dims has 2 agents but input_dims has 3"),
    (dict(state_dims=[1, 1], input_dims=[1, 1]), InputError, "describe 2 agents but the graph has 3"),
    (dict(Q=[[0, 0, [[1.0]]], [0, 2, [[0.1]]], [1, 1, [[1.0]]], [2, 2, [[1.0]]]]), None, None),   # dist 2: fine
    (dict(Q=[[i, i, [[1.0]]] for i in range(3)] + [[0, 1, [[0.1]]]]), None, None),
]


@pytest.mark.parametrize("changes,error,fragment", BAD_BLOCKS)
def test_block_spec_errors_name_the_culprit(changes, error, fragment):
    if error is None:
        assert system_from_blocks(_spec(**changes)).is_sparse
        return
    with pytest.raises(error) as exc:
        system_from_blocks(_spec(**changes))
    assert fragment in str(exc.value)


def _write_npz(path, arrays):
    np.savez(path, **arrays)


def _npz_arrays():
    from netlqr_theory.spec_blocks import system_to_block_arrays

    return system_to_block_arrays(system_from_blocks(_spec()))


@pytest.mark.parametrize("edit,fragment", [
    (lambda a: a.update(A_extra=np.zeros(2)), "unknown array 'A_extra'"),
    (lambda a: a.pop("A_vals"), "'A_vals' is missing"),
    (lambda a: a.update(A_rows=a["A_rows"][:-1]), "must have one length"),
    (lambda a: a.update(A_rows=a["A_rows"] + 7), "outside 0..2"),
    (lambda a: a.update(A_vals=a["A_vals"].astype(complex)), "must be a 1-D real array"),
    (lambda a: a.update(A_rows=np.r_[a["A_rows"], 0], A_cols=np.r_[a["A_cols"], 0], A_vals=np.r_[a["A_vals"], 1.0]),
     "entry (0, 0) of A is given twice"),
    (lambda a: a.update(Phi_rows=a["Psi_rows"], Phi_cols=a["Psi_cols"], Phi_vals=a["Psi_vals"]), "exactly one of"),
    (lambda a: [a.pop(k) for k in ("R_rows", "R_cols", "R_vals")], "missing arrays R_rows"),
    (lambda a: a.update(graph_nodes=np.array(3.0)), "0-d integer array"),
])
def test_block_npz_errors_name_the_culprit(tmp_path, edit, fragment):
    arrays = _npz_arrays()
    edit(arrays)
    _write_npz(tmp_path / "b.npz", arrays)
    with pytest.raises(InputError) as exc:
        load_system(tmp_path / "b.npz")
    assert fragment in str(exc.value)


def test_block_npz_object_arrays_are_refused_not_unpickled(tmp_path):
    arrays = _npz_arrays()
    arrays["A_vals"] = np.array([object()] * arrays["A_vals"].size, dtype=object)
    np.savez(tmp_path / "b.npz", **arrays)
    with pytest.raises(InputError, match="object array that would need pickle"):
        load_system(tmp_path / "b.npz")
    with zipfile.ZipFile(tmp_path / "b.npz") as zf:
        assert "A_vals.npy" in zf.namelist()


# ------------------------------------------------------------------ NetworkedSystem with sparse operators
def _sparse_line(**changes):
    g = line(4)
    I = sp.eye_array(4, format="csr")
    kw = dict(graph=g, A=sp.csr_array(0.3 * g.adjacency), B=I, Q=I, R=I, Psi=0.5 * I)
    kw.update(changes)
    return NetworkedSystem(**kw)


BAD_SPARSE = [
    (dict(Q=sp.csr_array(np.triu(np.ones((4, 4))) + 4 * np.eye(4))), InputError, "Q must be symmetric"),
    (dict(A=sp.csr_array(0.3 * np.ones((4, 4)))), InputError, "A is inconsistent with the graph"),
    (dict(B=sp.csr_array(np.ones((4, 4)))), InputError, "B is inconsistent with the graph"),
    (dict(R=sp.csr_array(np.diag([1.0, 1.0, 0.0, 1.0]))), AssumptionError, "R must be positive definite"),
    (dict(A=sp.csr_array(np.full((3, 3), 0.1))), InputError, "A is 3x3 but the state_dims add up to d_x = 4"),
    (dict(Psi=sp.csr_array(np.diag([1.0, np.nan, 1.0, 1.0]))), InputError, "non-finite"),
    (dict(Psi=sp.eye_array(4, format="csr"), Phi=sp.eye_array(4, format="csr")), InputError, "not both"),
    (dict(A=sp.csr_array(np.eye(4, dtype=complex))), InputError, "sparse complex matrix"),
    (dict(local_costs=([np.eye(4)] * 4, [np.eye(4)] * 4)), InputError, "explicit local_costs"),
]


@pytest.mark.parametrize("changes,error,fragment", BAD_SPARSE)
def test_sparse_system_errors_name_the_culprit(changes, error, fragment):
    with pytest.raises(error) as exc:
        _sparse_line(**changes)
    assert fragment in str(exc.value)


def test_a_general_sparse_psd_check_uses_the_factorization():
    # a tridiagonal Q (not block diagonal): positive definite iff all pivots are positive
    T = sp.diags_array([np.full(3, -0.9), np.full(4, 2.0), np.full(3, -0.9)], offsets=[-1, 0, 1], format="csr")
    assert _sparse_line(Q=T).Q_positive_definite
    singular = sp.diags_array([np.full(3, -1.0), np.array([1.0, 2, 2, 1]), np.full(3, -1.0)], offsets=[-1, 0, 1],
                              format="csr")                     # a path Laplacian: PSD, singular
    s = _sparse_line(Q=singular)
    assert not s.Q_positive_definite and "not checked" in s.meta["sparse_checks"]["detectability"]
    with pytest.raises(AssumptionError, match="positive semidefinite"):
        _sparse_line(Q=sp.csr_array(singular - 0.1 * sp.eye_array(4)))


def test_a_sparse_system_with_rank_deficient_B_says_stabilizability_was_not_checked():
    B = sp.csr_array(np.diag([1.0, 0.0, 1.0, 1.0]))
    s = _sparse_line(B=B)
    assert "not checked" in s.meta["sparse_checks"]["stabilizability"]


# ------------------------------------------------------------------ the JSON schema of the block form
def _schema():
    from pathlib import Path

    return json.loads((Path(__file__).parents[1] / "docs" / "spec" / "netlqr-blocks-1.schema.json").read_text())


def test_written_block_specs_follow_the_schema(tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    save_system(_two_dim_system(), tmp_path / "s.json", blocks=True)
    jsonschema.validate(json.loads((tmp_path / "s.json").read_text()), _schema())
    jsonschema.validate(_spec(), _schema())


@pytest.mark.parametrize("changes", [dict(Qq=[]), dict(format="netlqr-blocks/9"), dict(R=None),
                                     dict(Phi=[[0, 0, [[1.0]]]]), dict(A={"0": 1}), dict(B=[[0, 1, [[1.0]]]])])
def test_schema_and_loader_refuse_the_same_structural_errors(changes):
    jsonschema = pytest.importorskip("jsonschema")
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(_spec(**changes), _schema())
    with pytest.raises(InputError):
        system_from_blocks(_spec(**changes))


def test_load_system_can_make_a_small_block_spec_dense_and_refuses_a_large_one(tmp_path):
    small = sparse_paper_system("grid", n=5)
    save_system(small, tmp_path / "s.json")
    dense = load_system(tmp_path / "s.json", sparse=False)
    assert not dense.is_sparse and np.array_equal(dense.A, small.A.toarray())
    save_system(sparse_paper_system("grid", n=64), tmp_path / "big.npz")       # d_x = 4096
    with pytest.raises(InputError, match="big.npz: this needs the dense"):
        load_system(tmp_path / "big.npz", sparse=False)
    assert load_system(tmp_path / "big.npz").is_sparse
