"""Generate examples/tutorial_rgg12.json, the system of docs/tutorial.md.

Twelve agents placed uniformly at random in the unit square (seed 2403), linked when closer than
0.42: a random geometric graph, not one of the paper's families (line, cycle, tree, grid).  Each
agent has two states and one input: its own dynamics ``A_ii`` is a slightly unstable oscillator
(spectral radius about 1.03), the input drives the second state, and each neighbour couples in
through a small random ``A_ij``.  ``Q = I``, ``R = I``, process noise ``Phi = I`` and policy noise
``sigma0 = 0.1`` (so ``Psi = I + 0.01 B B^T``).  The open loop is unstable; ``K0`` is a
block-diagonal (``M^0``) controller with a certified ``rho(A - B K0) < 1``: the certified candidate
of lowest cost of ``netlqr_theory.stabilizing_controller(system, 0, best=True, sdp=False)`` (a
scaled truncation of the LQR gain, then projected gradient descent over ``M^0``).

Run from the repository root::

    python examples/make_tutorial_system.py            # writes examples/tutorial_rgg12.json
    python examples/make_tutorial_system.py OUT.json

The output is the same on every run (fixed seed; the controller search makes no random choices).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import netlqr_theory as nt
from netlqr_theory.graphs import NetworkGraph
from netlqr_theory.provenance import provenance
from netlqr_theory.spec import system_to_dict
from netlqr_theory.system import NetworkedSystem

SEED = 2403
N = 12
RADIUS = 0.42
COUPLING = 0.08
SIGMA0 = 0.1


def random_geometric_graph(n: int, radius: float, rng: np.random.Generator) -> NetworkGraph:
    """Points uniform in the unit square, an edge when closer than ``radius``; redrawn until connected."""
    while True:
        pts = rng.uniform(size=(n, 2))
        D = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
        edges = tuple((i, j) for i in range(n) for j in range(i + 1, n) if D[i, j] < radius)
        g = NetworkGraph(n, edges)
        if np.isfinite(g.dist).all():
            return g


def build() -> NetworkedSystem:
    rng = np.random.default_rng(SEED)
    g = random_geometric_graph(N, RADIUS, rng)
    A = np.zeros((2 * N, 2 * N))
    B = np.zeros((2 * N, N))
    for i in range(N):
        local = np.array([[1.0, 0.25], [-0.15, 0.97]]) + 0.03 * rng.standard_normal((2, 2))
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = np.round(local, 4)
        B[2 * i + 1, i] = 1.0
    for i, j in g.edges:
        A[2 * i:2 * i + 2, 2 * j:2 * j + 2] = np.round(COUPLING * rng.standard_normal((2, 2)), 4)
        A[2 * j:2 * j + 2, 2 * i:2 * i + 2] = np.round(COUPLING * rng.standard_normal((2, 2)), 4)
    system = NetworkedSystem(g, A, B, np.eye(2 * N), np.eye(N), Phi=np.eye(2 * N), sigma0=SIGMA0,
                             state_dims=(2,) * N, input_dims=(1,) * N, name="tutorial-rgg12")
    res = nt.stabilizing_controller(system, 0, best=True, sdp=False)
    return system.with_(K0=res.K), res


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).with_name("tutorial_rgg12.json")
    system, res = build()
    data = system_to_dict(system)
    rho_open = float(np.abs(np.linalg.eigvals(system.A)).max())
    data["description"] = (
        f"Tutorial system: {N} agents on a random geometric graph (seed {SEED}, radius {RADIUS}, "
        f"{len(system.graph.edges)} edges), 2 states and 1 input per agent, open loop rho(A) = {rho_open:.4f} "
        f"(unstable), K0 block diagonal ({res.method} of stabilizing_controller(system, 0, best=True, "
        f"sdp=False)), certified "
        f"rho(A - B K0) in [{res.rho.lo:.6f}, {res.rho.hi:.6f}], sigma0 = {SIGMA0}. Made by "
        "examples/make_tutorial_system.py.")
    prov = provenance(system=system, command="python examples/make_tutorial_system.py")
    del prov["created"]                      # keep the file byte-identical on every run
    data["provenance"] = prov
    out.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {out}: {system!r}; K0 {res!r}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
