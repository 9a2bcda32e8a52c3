"""Section V-A's stated set-up and Algorithm 1 (``alg:main``)."""
from __future__ import annotations

import numpy as np

from netlqr_theory import lqr
from netlqr_theory.graphs import tree

from ..instances import PAPER_ETA, cases, paper_cases, paper_systems
from ..model import Decision, Hypothesis, Mutant, all_of, decide_close, decide_le, decide_lt
from ..model import stmt as param
from .common import IN_MR, STABLE, make, sig1, spectral_radius


class Fact:
    """A stated fact of the set-up and the object it is about."""

    def __init__(self, name: str, obj, **info) -> None:
        self.name, self.obj, self.info = name, obj, info

    def describe(self) -> dict:
        return {"name": self.name, **self.info}


def _paper_facts():
    out = []
    for s in paper_systems():
        out.append(Fact(f"paper {s.meta['example']}", s, graph=s.graph.describe(), n=s.n,
                        diameter=s.graph.diameter))
    return out


def _scaling(f: Fact) -> Decision:
    s = f.obj
    rho = spectral_radius(s.A)
    rho_prev = spectral_radius(s.A / 0.9)
    I = np.eye(s.n)
    return all_of([
        ("rho(A) < 1 after scaling", decide_lt(rho, 1.0, rtol=0, rho=rho)),
        ("one scaling fewer would not do: rho(A / 0.9) >= 1", decide_le(1.0, rho_prev, rtol=0, rho_previous=rho_prev)),
        ("A is 0.9^m times the adjacency matrix", decide_close(s.A, 0.9 ** (s.meta["scale_exponent"] + param("scalings", 0)) * s.graph.adjacency,
                                                              rtol=1e-15)),
        ("K(0) = 0 is stabilizing", decide_lt(spectral_radius(s.A - s.B @ s.K0), 1.0, rtol=0)),
        ("B = Q = R = I, Psi = 0.5 I (positive definite)", all_of([
            ("B = I", decide_close(s.B, I, rtol=0)), ("Q = I", decide_close(s.Q, I, rtol=0)),
            ("R = I", decide_close(s.R, I, rtol=0)), ("Psi = 0.5 I", decide_close(s.Psi, 0.5 * I, rtol=0)),
            ("sigma_1(Psi) > 0", decide_lt(0.0, sig1(s.Psi), rtol=0))])),
    ])


def _sizes(f: Fact) -> Decision:
    s = f.obj
    want = {"line": 99, "cycle": 99, "tree": 127, "grid": 121}[s.meta["example"]]
    want += int(param("size_offset", 0))
    return Decision(s.n == want, float(s.n - want), {"nodes": s.n, "stated": want})


def _layers(reading: str):
    def test(f: Fact) -> Decision:
        g = f.obj
        depth = g.params["depth"]
        value = depth + 1 if reading == "levels" else depth
        return Decision(value == 8, float(value - 8), {"nodes": g.n, "depth (edges root-leaf)": depth,
                                                       "levels": depth + 1, f"layers ({reading})": value,
                                                       "nodes of an 8-level full binary tree": 2 ** 8 - 1})
    return test


def _degree(reading: str):
    def test(f: Fact) -> Decision:
        s = f.obj
        if s.meta["example"] != "grid":
            return Decision(True, None, {"note": "not the grid"})
        deg = s.graph.adjacency.sum(axis=1)
        rows = s.graph.params["rows"]
        cols = s.graph.params["cols"]
        if reading == "regular":
            bad = int(np.flatnonzero(deg != 4)[0]) if np.any(deg != 4) else None
            return Decision(bad is None, None, {"degrees present": sorted(set(int(d) for d in deg)),
                                                "first node of degree != 4": bad})
        interior = [i * cols + j for i in range(1, rows - 1) for j in range(1, cols - 1)]
        four = int(param("degree", 4))
        ok = bool(np.all(deg[interior] == four) and np.all(deg <= four))
        return Decision(ok, None, {"interior degree": sorted(set(int(deg[k]) for k in interior))})
    return test


def _centralized(f: Fact) -> Decision:
    s = f.obj
    m = s.mask(20)
    return Decision(bool(m.all()), None, {"diameter": s.graph.diameter, "fraction of M^20 free": float(m.mean())})


def _kappa_max_exact(c) -> Decision:
    from netlqr_theory.localized import localized_gradient

    diam = int(c.system.graph.diameter)
    h = localized_gradient(c.system, c.K, diam, diam)
    return decide_close(h, c.ev.gradient, rtol=1e-9, atol=1e-12 * (1 + np.abs(c.ev.gradient).max()))


def _r_max_exact(c) -> Decision:
    s = c.system
    G = c.ev.gradient
    return decide_close(s.project(G, s.graph.diameter), G, rtol=0)


def setup_entries() -> list:
    text = ("Section V-A: A is the adjacency matrix scaled by 0.9 until rho(A) < 1, K(0) = 0, B = I, Q = R = I, "
            "Psi = 0.5 I, eta = 0.001, T = 4000; line and circle with 99 nodes, a 2-ary tree with 127 nodes "
            "'to construct an 8-layer full binary tree', an 11 x 11 = 121-node 4-regular grid; 'r = 20 equates to "
            "a centralized LQR scenario'.")
    facts = _paper_facts
    tree_fact = lambda: [Fact("paper tree: tree(2, 6)", tree(2, 6), nodes=127)]  # noqa: E731
    return [
        make("setup:simulation", "setup", "the scaling of A and the stated matrices", text, [],
             "rho(A) < 1 with the smallest number of 0.9 scalings, K(0) = 0 stabilizing, the stated B, Q, R, Psi",
             _scaling, explicit=facts,
             sides=("the library's paper systems (examples.paper_system)", "the paper's stated construction"),
             mutants=[Mutant("A scaled by 0.9 one time fewer", {"scalings": -1})]),
        make("setup:simulation", "setup", "the stated sizes (99, 99, 127, 121 nodes)", text, [],
             "each paper system has the stated number of nodes", _sizes, explicit=facts,
             sides=("the library's paper graphs (examples.paper_system)", "the paper's stated sizes"),
             mutants=[Mutant("each stated size one more", {"size_offset": 1})]),
        make("setup:simulation", "setup", "'8-layer' read as levels (nodes on a root-to-leaf path)", text, [],
             "the 127-node full binary tree has 8 layers", _layers("levels"), explicit=tree_fact,
             sides=("the levels of the 127-node tree (graphs.tree)", "8"),
             finding="A full binary tree with 127 = 2^7 - 1 nodes has 7 levels (depth 6); 8 levels need 255 nodes."),
        make("setup:simulation", "setup", "'8-layer' read as depth (edges on a root-to-leaf path)", text, [],
             "the 127-node full binary tree has 8 layers", _layers("depth"), explicit=tree_fact,
             sides=("the depth of the 127-node tree (graphs.tree)", "8")),
        make("setup:simulation", "setup", "'4-regular grid' read literally (every node of degree 4)", text, [],
             "every node of the 11 x 11 grid has degree 4", _degree("regular"), explicit=facts,
             sides=("the degrees of the 11 x 11 grid (graphs.grid)", "4"),
             finding="An 11 x 11 grid is not 4-regular: boundary nodes have degree 3 and corners 2 (a torus would be)."),
        make("setup:simulation", "setup", "'4-regular grid' read as the 4-neighbour lattice", text, [],
             "interior nodes have degree 4 and no node more", _degree("lattice"), explicit=facts,
             sides=("the degrees of the 11 x 11 grid (graphs.grid)", "the 4-neighbour lattice"),
             mutants=[Mutant("a 3-neighbour lattice", {"degree": 3})]),
        make("setup:simulation", "setup", "'r = 20 equates to a centralized LQR scenario'", text, [],
             "M^20 is the whole space on each paper graph (diameter <= 20)", _centralized, explicit=facts,
             sides=("the mask of M^20 on each paper graph (system.mask)", "the whole space"),
             finding="On the 99-node line (diameter 98) and cycle (diameter 49) r = 20 is still a truncation; it is "
                     "centralized only on the tree (diameter 12) and the 11 x 11 grid (diameter 20)."),
    ]


# ------------------------------------------------------------------ alg:main
def _run(c, steps: int, *, kappa: float | None = None, r: float | None = None):
    """Algorithm 1 as implemented by netlqr_theory.algorithm (estimator (a), exact truncated Q functions)."""
    from netlqr_theory.algorithm import run_algorithm

    e = c.eta if c.eta is not None else PAPER_ETA
    return run_algorithm(c.system, kappa=c.kappa if kappa is None else kappa, r=c.r if r is None else r, eta=e,
                         T=steps, K0=c.K, step_size_check=None, optimal=c.opt)


def _pgd_stable(c) -> Decision:
    s = c.system
    e = c.eta if c.eta is not None else PAPER_ETA
    Kp = c.K.copy()
    for _ in range(3):
        Kp = Kp - e * s.project(lqr.gradient(s, Kp), c.r)
        if not lqr.is_stabilizing(s, Kp):
            return Decision(False, None, {"eta": e})
    return Decision(True)


_PGD_STABLE = Hypothesis("three projected-gradient steps stay stabilizing", _pgd_stable)


def _alg_equals_pgd(c) -> Decision:
    s = c.system
    diam = int(s.graph.diameter)
    e = c.eta if c.eta is not None else PAPER_ETA
    K = _run(c, 3, kappa=diam).K_final
    Kp = c.K.copy()
    for _ in range(3):
        Kp = Kp - e * s.project(lqr.gradient(s, Kp), c.r)
    return decide_close(K, Kp, rtol=1e-9, atol=1e-12)


def _alg_paper_run(c) -> Decision:
    steps = 10
    run = _run(c, steps)
    costs, rhos = [float(v) for v in run.cost], [float(v) for v in run.spectral_radius]
    outside = float(np.abs(np.where(c.system.mask(c.r + int(param("range", 0))), 0.0, run.K_final)).max())
    dec = all(b <= a * (1 + 1e-12) for a, b in zip(costs, costs[1:]))
    return all_of([("the run completed", Decision(run.status == "completed", None, {"message": run.message})),
                   ("every iterate stabilizing", decide_lt(max(rhos), 1.0, rtol=0, max_rho=max(rhos))),
                   ("the final iterate in M^r", Decision(outside == 0.0, None, {"max entry outside M^r": outside})),
                   ("C(K(t)) nonincreasing", Decision(dec, costs[0] - costs[-1], {"C(K(0))": costs[0],
                                                                                   f"C(K({steps}))": costs[-1]}))])


def alg_entries() -> list:
    stmt = ("Algorithm 1: for t = 1..T, every agent i evaluates QQ^i within kappa hops, computes hat h_i(t-1) and sets "
            "K_i(t) = K_i(t-1) - eta hat h_i(t-1).")
    return [
        make("alg:main", "definition", "as run in Section V (eta = 0.001, kappa = r = 2, K(0) = 0), first 10 steps, "
             "on the paper systems", stmt, [STABLE, IN_MR],
             "the iterates stay stabilizing and in M^r and C(K(t)) does not increase", _alg_paper_run,
             paper=paper_cases, requires=("netlqr_theory.algorithm",), known=False,
             sides=("Algorithm 1's iterates (algorithm.run_algorithm)", "stability, M^r and monotone cost"),
             mutants=[Mutant("the iterates stay in M^{r-1}", {"range": -1})]),
    ]


def entries() -> list:
    return setup_entries() + alg_entries()


#: Identities of the library with itself, checked in tests/test_proofs_identities.py.
IDENTITIES = {"kappa_max_exact": _kappa_max_exact, "r_max_exact": _r_max_exact, "alg_equals_pgd": _alg_equals_pgd}

__all__ = ["entries", "IDENTITIES"]
