"""Stabilizability and detectability on the unstable modes only; positive semidefinite Q.

The staircase test on the ordered Schur form is compared with the per-eigenvalue PBH rank test;
singular ``Q = C^T C`` systems are solved against ``scipy.linalg.solve_discrete_are`` and their
certified enclosures must contain the floating values.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from netlqr_theory import lqr, mateqn
from netlqr_theory.errors import AssumptionError, InputError
from netlqr_theory.graphs import NetworkGraph, cycle, line
from netlqr_theory.system import (NetworkedSystem, _pbh_each_eigenvalue, uncontrollable_modes,
                                  unobservable_modes)


def _sorted(modes):
    return sorted((round(z.real, 7), round(z.imag, 7)) for z in modes)


def _pbh(A, B):
    scale = max(np.linalg.norm(np.hstack([A, B]), 2), 1.0)
    return _pbh_each_eigenvalue(A, B, 1e-9 * scale)


@pytest.mark.parametrize("seed", range(40))
def test_staircase_on_the_unstable_subspace_agrees_with_pbh(seed):
    rng = np.random.default_rng(seed)
    d, m = int(rng.integers(2, 10)), int(rng.integers(0, 3))
    A = rng.standard_normal((d, d)) * rng.uniform(0.3, 1.6)
    B = rng.standard_normal((d, m))
    if seed % 2 == 0:                        # a decoupled, unactuated part: uncontrollable modes
        h = d // 2
        A[:h, h:] = 0.0
        A[h:, :h] = 0.0
        B[h:] = 0.0
    T = np.linalg.qr(rng.standard_normal((d, d)))[0]          # hide the structure
    A, B = T @ A @ T.T, T @ B
    assert _sorted(uncontrollable_modes(A, B)) == _sorted(_pbh(A, B))
    Q = B @ B.T                               # the dual test on the same data
    assert _sorted(unobservable_modes(A.T, Q)) == _sorted(_pbh(A, B))


def test_repeated_and_complex_uncontrollable_modes():
    A = 1.2 * np.eye(4)                       # one input cannot steer four copies of 1.2
    B = np.ones((4, 1))
    assert _sorted(uncontrollable_modes(A, B)) == _sorted([1.2] * 3)
    rot = 1.1 * np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    A = sla.block_diag(rot, 0.5, rot)
    B = np.zeros((5, 1))
    B[:3, 0] = 1.0
    modes = uncontrollable_modes(A, B)
    assert len(modes) == 2 and all(abs(abs(z) - 1.1) < 1e-12 for z in modes)
    assert uncontrollable_modes(np.diag([0.5, 0.9]), np.zeros((2, 1))) == []    # stable: stabilizable


def test_construction_refuses_an_unstabilizable_pair_and_names_the_mode():
    g = line(3)
    A = np.diag([0.5, 1.5, 0.2])
    B = np.diag([1.0, 0.0, 1.0])
    with pytest.raises(AssumptionError, match="eigenvalue 1.5") as exc:
        NetworkedSystem(g, A, B, np.eye(3), np.eye(3), Psi=np.eye(3))
    assert _sorted(exc.value.modes) == _sorted([1.5])


def _singular_q_systems():
    out = []
    rng = np.random.default_rng(4)
    n = 6
    g = line(n)
    A = 0.6 * g.adjacency + np.diag(rng.uniform(0.5, 1.1, n))                   # unstable
    C = np.zeros((2, n))
    C[0, 0] = C[1, n - 1] = 1.0                                                 # Q sees the two ends only
    out.append(("line ends", NetworkedSystem(g, A, np.eye(n), C.T @ C, np.eye(n), Psi=np.eye(n))))
    g = cycle(5)
    A = 0.45 * g.adjacency + 0.3 * np.eye(5)
    C = rng.standard_normal((2, 5)) * np.array([[1, 1, 0, 0, 0], [0, 0, 0, 1, 1]])
    out.append(("cycle rank 2", NetworkedSystem(g, A, np.eye(5), C.T @ C, 2 * np.eye(5), Psi=0.5 * np.eye(5))))
    g = NetworkGraph(4, ((0, 1), (1, 2), (2, 3)))
    sd, ud = (2, 2, 2, 2), (1, 1, 1, 1)
    from netlqr_theory.blocks import mask

    A = rng.standard_normal((8, 8)) * mask(g, 1, sd, sd)
    A *= 1.15 / np.abs(np.linalg.eigvals(A)).max()
    B = rng.standard_normal((8, 4)) * mask(g, 0, sd, ud)
    C = np.zeros((4, 8))
    C[np.arange(4), [0, 2, 4, 6]] = 1.0                                         # first state of every agent
    out.append(("2-state agents", NetworkedSystem(g, A, B, C.T @ C, np.eye(4), Psi=np.eye(8), state_dims=sd,
                                                  input_dims=ud)))
    out.append(("Q = 0, stable A", NetworkedSystem(line(3), 0.3 * line(3).adjacency, np.eye(3), np.zeros((3, 3)),
                                                   np.eye(3), Psi=np.eye(3))))
    return out


@pytest.mark.parametrize("label,system", _singular_q_systems(), ids=lambda v: v if isinstance(v, str) else "")
def test_singular_q_against_scipy_riccati(label, system):
    assert system.Q_positive_definite is False
    assert np.linalg.eigvalsh(system.Q)[0] < 1e-12
    opt = lqr.optimal_controller(system)
    X = sla.solve_discrete_are(system.A, system.B, system.Q, system.R)
    scale = max(np.linalg.norm(X), 1.0)
    assert opt.stabilizing and opt.spectral_radius < 1
    assert opt.riccati_residual < 1e-12
    assert mateqn.dare_residual(opt.P, system.A, system.B, system.Q, system.R) < 1e-12
    assert np.linalg.norm(opt.P - X) <= 1e-9 * scale
    ev = opt.evaluation                                   # C(K*) two ways, and P_{K*} = the DARE solution
    assert ev.cost == pytest.approx(ev.cost_via_xi, rel=1e-10)
    assert np.linalg.norm(ev.P - X) <= 1e-9 * scale
    assert np.abs(lqr.gradient(system, opt.K)).max() <= 1e-9 * max(np.abs(ev.P).max(), 1.0)


def test_positive_definite_q_is_flagged():
    s = NetworkedSystem(line(3), 0.3 * line(3).adjacency, np.eye(3), np.eye(3), np.eye(3), Psi=np.eye(3))
    assert s.Q_positive_definite is True
    s2 = s.with_(Q=np.diag([1.0, 0.0, 1.0]))
    assert s2.Q_positive_definite is False


def test_undetectable_pair_is_refused_naming_the_mode():
    g = line(4)
    A = np.diag([0.5, 0.3, 0.2, 1.3])
    Q = np.diag([1.0, 1.0, 1.0, 0.0])
    with pytest.raises(InputError) as exc:
        NetworkedSystem(g, A, np.eye(4), Q, np.eye(4), Psi=np.eye(4))
    msg = str(exc.value)
    assert "not detectable" in msg and "eigenvalue 1.3 " in msg and "|lambda| = 1.3 " in msg
    assert exc.value.culprit == "Q" and _sorted(exc.value.modes) == _sorted([1.3])
    # a rotation of modulus 1 (on the unit circle) unseen by Q: refused with the complex pair
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    A = sla.block_diag(0.5, rot, 0.4)
    with pytest.raises(InputError, match=r"\|lambda\| = 1 ") as exc:
        NetworkedSystem(g, A, np.eye(4), np.diag([1.0, 0.0, 0.0, 1.0]), np.eye(4), Psi=np.eye(4))
    assert len(exc.value.modes) == 2
    # the same Q with the unseen modes stable is accepted
    ok = NetworkedSystem(g, sla.block_diag(0.5, 0.9 * rot, 0.4), np.eye(4), np.diag([1.0, 0.0, 0.0, 1.0]),
                         np.eye(4), Psi=np.eye(4))
    assert ok.Q_positive_definite is False


def test_indefinite_q_is_still_refused():
    with pytest.raises(AssumptionError, match="positive semidefinite"):
        NetworkedSystem(line(3), 0.3 * line(3).adjacency, np.eye(3), np.diag([1.0, -0.1, 1.0]), np.eye(3),
                        Psi=np.eye(3))


@pytest.mark.parametrize("label,system", _singular_q_systems()[:3], ids=lambda v: v if isinstance(v, str) else "")
def test_certified_enclosures_with_singular_q(label, system):
    from netlqr_theory.certify import certified_evaluation
    from netlqr_theory.certify.bracket import optimal_cost_bracket

    opt = lqr.optimal_controller(system)
    for tight in (False, True):
        ce = certified_evaluation(system, opt.K, tight=tight)
        assert ce.stable is True and ce.cost.certified
        assert ce.cost.contains(opt.cost)
        assert ce.cost.rel_width < 1e-8
    bracket = optimal_cost_bracket(system, opt)
    assert bracket.certified and bracket.contains(opt.cost)
    assert "Riccati LMI proven" in bracket.method and bracket.rel_width < 1e-8     # not the weak P* >= Q
    K0 = np.zeros((system.d_u, system.d_x))
    if lqr.is_stabilizing(system, K0):
        ce0 = certified_evaluation(system, K0, tight=True)
        assert ce0.cost.certified and ce0.cost.contains(lqr.cost(system, K0))


def test_bracket_with_a_singular_q_uses_the_shifted_certificate():
    """Q with one nonzero entry on an unstable two-area system: (1 - delta) P~ cannot be proven, P~ - t Y can."""
    import json
    from pathlib import Path

    from netlqr_theory.certify.bracket import optimal_cost_bracket
    from netlqr_theory.spec import load_system

    d = json.loads((Path(__file__).resolve().parents[1] / "examples" / "two_area.json").read_text())
    Q = np.zeros((6, 6))
    Q[0, 0] = 1.0
    d["Q"] = Q.tolist()
    d.pop("local_costs", None)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "psd.json"
        path.write_text(json.dumps(d))
        system = load_system(str(path))
    assert system.Q_positive_definite is False
    opt = lqr.optimal_controller(system)
    X = sla.solve_discrete_are(system.A, system.B, system.Q, system.R)
    assert np.linalg.norm(opt.P - X) <= 1e-9 * np.linalg.norm(X)
    b = optimal_cost_bracket(system, opt)
    assert b.certified and b.contains(opt.cost) and b.rel_width < 1e-9
    assert "P_K~ - t Y" in b.method
