"""stabilizing_controller: certified rho(A - B K) < 1 for K in M^r, or a clear refusal; controllers --save."""
from __future__ import annotations

import json

import numpy as np
import pytest

import netlqr_theory as nt
from netlqr_theory.errors import InputError, NoStabilizingControllerError
from netlqr_theory.graphs import NetworkGraph
from netlqr_theory.stabilize import certify_controller, stabilizing_controller
from netlqr_theory.system import NetworkedSystem


def rgg_system(n: int = 8, seed: int = 0, radius: float = 0.45, coupling: float = 0.15) -> NetworkedSystem:
    """Agents at random points of the unit square, linked within ``radius`` (a random geometric graph,
    not one of the paper's families); 2 states and 1 input each, unstable local dynamics."""
    rng = np.random.default_rng(seed)
    while True:
        pts = rng.uniform(size=(n, 2))
        D = np.linalg.norm(pts[:, None] - pts[None], axis=2)
        edges = tuple((i, j) for i in range(n) for j in range(i + 1, n) if D[i, j] < radius)
        g = NetworkGraph(n, edges)
        if np.isfinite(g.dist).all():
            break
    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, n))
    for i in range(n):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = np.array([[1.0, 0.3], [-0.2, 0.95]]) + 0.1 * rng.standard_normal((2, 2))
        B[2 * i + 1, i] = 1.0
    for i, j in edges:
        A[2 * i:2 * i + 2, 2 * j:2 * j + 2] = coupling * rng.standard_normal((2, 2))
        A[2 * j:2 * j + 2, 2 * i:2 * i + 2] = coupling * rng.standard_normal((2, 2))
    return NetworkedSystem(g, A, B, np.eye(2 * n), np.eye(n), Phi=np.eye(2 * n), sigma0=0.1,
                           state_dims=(2,) * n, input_dims=(1,) * n, name=f"rgg{n}-{seed}")


def numpy_rho(system, K):
    return float(np.abs(np.linalg.eigvals(system.A - system.B @ K)).max())


@pytest.mark.parametrize("seed,r,sdp", [(0, 0, False), (1, 0, True), (2, 1, True), (3, 2, False)])
def test_random_geometric_systems_are_stabilized_in_Mr(seed, r, sdp):
    s = rgg_system(seed=seed)
    assert numpy_rho(s, np.zeros((s.d_u, s.d_x))) > 1          # unstable open loop
    assert s.graph.family is None
    res = stabilizing_controller(s, r, sdp=sdp)
    assert np.all(res.K[~s.mask(r)] == 0.0)                   # exactly in M^r
    rho = numpy_rho(s, res.K)                                  # independent check
    assert rho < 1
    assert res.rho.certified and res.rho.hi < 1
    assert res.rho.lo <= rho * (1 + 1e-12) and rho <= res.rho.hi * (1 + 1e-12)
    assert res.cost == pytest.approx(nt.cost(s, res.K), rel=1e-9)
    assert res.method == res.tried[-1].method or any(a.method == res.method and a.stable for a in res.tried)
    assert "rho in [" in repr(res) and "array" not in repr(res)


def test_stable_open_loop_gives_zero_first():
    s = nt.paper_system("line", n=6)
    res = stabilizing_controller(s, 1)
    assert res.method == "zero" and not np.any(res.K)
    assert len(res.tried) == 1
    best = stabilizing_controller(s, 1, best=True, sdp=False)   # best: every candidate, lowest cost wins
    assert best.cost <= res.cost and best.cost < nt.cost(s, np.zeros_like(s.K0))
    assert len(best.tried) > 1


def test_unstabilizable_in_M0_raises_with_the_fixed_mode():
    # agent 0 has no actuator of its own: x0+ = 2 x0 + x1; agent 1: x1+ = 0.5 x1 + u1.  A block-diagonal K
    # leaves A - B K upper triangular with the eigenvalue 2; u1 = -k x0 (r = 1) stabilizes.
    g = NetworkGraph(2, ((0, 1),))
    A = np.array([[2.0, 1.0], [0.0, 0.5]])
    B = np.array([[0.0, 0.0], [0.0, 1.0]])
    s = NetworkedSystem(g, A, B, np.eye(2), np.eye(2), Psi=np.eye(2))
    with pytest.raises(NoStabilizingControllerError) as exc:
        stabilizing_controller(s, 0, sdp=False)
    e = exc.value
    assert isinstance(e, nt.errors.AssumptionError)
    assert "M^0" in str(e) and "truncation" in str(e) and "fixed mode" in str(e)
    assert e.r == 0 and e.tried and any(abs(l - 2.0) < 1e-9 for l in e.fixed_modes)
    res = stabilizing_controller(s, 1, sdp=False)
    assert numpy_rho(s, res.K) < 1 <= numpy_rho(s, s.project(res.K, 0))


def test_options_change_the_candidates():
    s = rgg_system(seed=1)
    with pytest.raises(NoStabilizingControllerError) as exc:
        stabilizing_controller(s, 0, sdp=False, descent=False)
    methods = [a.method for a in exc.value.tried]
    assert "sdp" not in methods and "discounted pgd" not in methods and "truncation" in methods
    res = stabilizing_controller(s, 0, sdp=False)
    assert res.method == "discounted pgd"
    K = res.K.copy()
    via_extra = stabilizing_controller(s, 0, sdp=False, descent=False, extra={"mine": K})
    assert via_extra.method == "mine" and np.array_equal(via_extra.K, K)


def test_certify_controller_refuses_unstable_and_bad_r():
    s = nt.paper_system("cycle", n=5)
    ok, rho = certify_controller(s, s.K0 - 2.0 * np.eye(5))
    assert ok is False and rho.lo > 1
    for bad in (-1, 1.5, True, "1"):
        with pytest.raises(InputError):
            stabilizing_controller(s, bad)


def test_controllers_save_writes_a_spec_verify_accepts(tmp_path, capsys):
    from netlqr_theory.cli import main
    from netlqr_theory.provenance import file_sha256

    s = rgg_system(n=6, seed=4)
    spec = tmp_path / "sys.json"
    nt.save_system(s, spec)
    out = tmp_path / "K0.json"
    assert main(["controllers", str(spec), "--r", "1,2", "--no-sdp", "--save", str(out)]) == 0
    text = capsys.readouterr().out
    assert "saved" in text and "certified" in text
    back = nt.load_system(out)
    K0 = np.asarray(back.K0)
    assert np.all(K0[~s.mask(1)] == 0) and numpy_rho(s, K0) < 1
    assert np.array_equal(back.A, s.A) and back.sigma0 == s.sigma0 and back.graph.edges == s.graph.edges
    data = json.loads(out.read_text())
    prov = data["provenance"]
    assert prov["spec_sha256"] == file_sha256(spec)
    assert {"command", "version", "created"} <= set(prov) and prov["K0"]["r"] == 1
    assert prov["K0"]["rho_enclosure"][1] < 1
    # the saved file is a spec that verify reads; its K0 is the one that stabilizes
    assert main(["verify", str(out), "--sections", "initial", "--format", "json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["initial"]["stable"] is True
    # refused before any work: the input itself, a non-JSON name, a missing directory
    for bad in (str(spec), str(tmp_path / "K0.npz"), str(tmp_path / "nope" / "K0.json")):
        assert main(["controllers", str(spec), "--save", bad]) == 2
        assert capsys.readouterr().err.count("\n") == 1


def test_controllers_save_unstabilizable_is_one_error_line(tmp_path, capsys):
    from netlqr_theory.cli import main

    g = NetworkGraph(2, ((0, 1),))
    s = NetworkedSystem(g, np.array([[2.0, 1.0], [0.0, 0.5]]), np.array([[0.0, 0.0], [0.0, 1.0]]), np.eye(2),
                        np.eye(2), Psi=np.eye(2))
    spec = tmp_path / "fixed.json"
    nt.save_system(s, spec)
    assert main(["controllers", str(spec), "--r", "0", "--no-sdp", "--save", str(tmp_path / "K0.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: no controller in M^0") and err.count("\n") == 1
    assert not (tmp_path / "K0.json").exists()
