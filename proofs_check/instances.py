"""Instances the entries are checked on: the four paper systems and generated cases.

A :class:`Case` is a networked system with a controller ``K`` and the ranges
``r`` (control) and ``kappa`` (communication), plus a step size ``eta``; the
exact LQR quantities are computed once, on first use.  Paper cases are built
from :func:`netlqr_theory.examples.paper_system` (cached per process);
generated cases come from the public strategies of
:mod:`netlqr_theory.strategies`, so a shrunk counterexample is a small system
with its matrices written out.

Examples
--------
>>> c = paper_cases(sizes="small")[0]
>>> c.name, c.system.n, bool(c.ev.spectral_radius < 1)
('paper line (shrunk to n = 9) K0', 9, True)
"""
from __future__ import annotations

from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from netlqr_theory import lqr
from netlqr_theory.examples import KINDS, PAPER_PARAMETERS, paper_system
from netlqr_theory.system import NetworkedSystem

#: Whether generated cases include the stress systems by default (the sheet: yes; tests of the runner's
#: own search may switch it off for speed).
STRESS = True

#: Reduced sizes for the checks that cost more than a few Lyapunov solves
#: (the same construction as the paper's, with fewer agents).
SMALL_SIZES = {"line": 9, "cycle": 9, "tree": 3, "grid": 3}

#: The paper's simulation values (Section V-A; :data:`netlqr_theory.examples.PAPER_PARAMETERS`): ``eta``, ``T``
#: and the smallest ``kappa`` and ``r`` of its lists, the defaults of every check that runs at them.
PAPER_ETA = PAPER_PARAMETERS["eta"]
PAPER_T = PAPER_PARAMETERS["T"]
PAPER_KAPPA = min(PAPER_PARAMETERS["kappa_values"])
PAPER_R = min(PAPER_PARAMETERS["r_values"])


class Case:
    """A system, a controller and the ranges one statement is checked at.

    Attributes are computed lazily: ``ev`` (the exact evaluation of ``K``, or
    None when ``K`` does not stabilize), ``opt`` (the centralized optimum),
    ``local`` (local costs and gradients).
    """

    def __init__(self, system: NetworkedSystem, K: np.ndarray, *, r: int = 1, kappa: int = 1,
                 eta: float | None = None, name: str | None = None, paper: bool = False,
                 extra: dict | None = None) -> None:
        self.system = system
        self.K = np.asarray(K, float)
        self.r = int(r)
        self.kappa = int(kappa)
        self.eta = eta
        self.paper = paper
        self.extra = dict(extra or {})     # keys starting with "_" are caches, not described
        self.name = name or f"generated n={system.n}"

    @cached_property
    def ev(self) -> lqr.Evaluation | None:
        try:
            return lqr.evaluate(self.system, self.K)
        except lqr.UnstableControllerError:
            return None

    @cached_property
    def opt(self) -> lqr.OptimalController:
        """The centralized optimum (carried in ``extra["_opt"]`` by cases built on one system, else solved)."""
        hit = self.extra.get("_opt")
        if hit is None:
            hit = self.extra["_opt"] = lqr.optimal_controller(self.system)
        return hit

    @cached_property
    def local(self) -> lqr.LocalEvaluation:
        return lqr.local_evaluation(self.system, self.K)

    @cached_property
    def projected_gradient(self) -> np.ndarray:
        return self.system.project(self.ev.gradient, self.r)

    def cost(self, K: np.ndarray) -> float:
        return lqr.cost(self.system, K)

    def describe(self) -> dict:
        s = self.system
        out: dict[str, Any] = {"name": self.name, "graph": s.graph.describe(), "n": s.n, "r": self.r,
                               "kappa": self.kappa}
        if self.eta is not None:
            out["eta"] = self.eta
        if self.paper:
            out["system"] = s.name
            out["controller"] = self.extra.get("controller", "K0")
        else:
            out.update(edges=[list(e) for e in s.graph.edges], state_dims=list(s.state_dims),
                       input_dims=list(s.input_dims), A=s.A.tolist(), B=s.B.tolist(), Q=s.Q.tolist(),
                       R=s.R.tolist(), Psi=s.Psi.tolist(), sigma0=s.sigma0, K=self.K.tolist())
            if s.Phi is not None:
                out["Phi"] = s.Phi.tolist()
            if s.local_costs_source == "given":
                out["local_Q"] = [X.tolist() for X in s.local_Q]
                out["local_R"] = [X.tolist() for X in s.local_R]
        out.update({k: v for k, v in self.extra.items() if k != "controller" and not k.startswith("_")})
        return out

    def __repr__(self) -> str:
        return f"Case({self.name!r}, r={self.r}, kappa={self.kappa})"


@lru_cache(maxsize=None)
def _paper_optimal(sizes: str, sigma0: float, index: int) -> lqr.OptimalController:
    """The optimum of the ``index``-th paper system (cached on its hashable description)."""
    return lqr.optimal_controller(paper_systems(sizes, sigma0)[index])


@lru_cache(maxsize=None)
def paper_systems(sizes: str = "paper", sigma0: float = 0.0) -> tuple[NetworkedSystem, ...]:
    """The four Simulation-section systems (``sizes="small"`` for the reduced sizes)."""
    if sizes == "paper":
        return tuple(paper_system(k, sigma0=sigma0) for k in KINDS)
    return tuple(paper_system(k, n=SMALL_SIZES[k], sigma0=sigma0) for k in KINDS)


@lru_cache(maxsize=None)
def paper_cases(*, sizes: str = "paper", controller: str = "K0", r: int = PAPER_R, kappa: int = PAPER_KAPPA,
                eta: float | None = PAPER_ETA, sigma0: float = 0.0) -> tuple[Case, ...]:
    """One case per paper system.

    ``controller``: ``"K0"`` (the paper's ``K(0) = 0``), ``"K*"`` (the
    centralized optimum) or ``"P(K*)"`` (its projection onto ``M^r`` when it
    stabilizes, else ``K0``).  ``eta`` defaults to the paper's 0.001.
    """
    out = []
    for idx, s in enumerate(paper_systems(sizes, sigma0)):
        kind = s.meta.get("example", s.name)
        opt = _paper_optimal(sizes, sigma0, idx)
        size = "" if sizes == "paper" else f" (shrunk to n = {s.n})"
        if controller == "K0":
            K = s.K0
        elif controller == "K*":
            K = opt.K
        elif controller == "P(K*)":
            K = s.project(opt.K, r)
            if not lqr.is_stabilizing(s, K):
                K = s.K0
        else:
            raise ValueError(f"unknown controller {controller!r}")
        out.append(Case(s, K, r=r, kappa=kappa, eta=eta, name=f"paper {kind}{size} {controller}", paper=True,
                        extra={"controller": controller, "_opt": opt}))
    return tuple(out)


def cases(*, r: tuple[int, int] = (0, 2), kappa: tuple[int, int] = (0, 3), max_agents: int = 5,
          max_block_dim: int = 2, sigma0: float | tuple[float, float] | None = 0.0,
          eta: tuple[float, float] | None = None, controller: str = "stabilizing",
          stable: bool = True, families: tuple[str, ...] | None = None, stress: bool | None = None) -> Any:
    """A strategy of generated :class:`Case` objects.

    ``controller``: ``"stabilizing"`` (a stabilizing ``K in M^r``, drawn
    around a known one), ``"zero"`` or ``"optimal"`` (``K*``); ``families``
    restricts the graphs (for example to the families of ``tab:theoretical_bound``).
    ``stress``: besides the ordinary systems, draw the hard cases of
    :func:`netlqr_theory.strategies.stress_systems` (ill-conditioned ``Q`` and ``R``,
    near-marginal and non-normal closed loops; stable open loops on any graph only); default
    :data:`STRESS` (read when the strategy is built).
    """
    if stress is None:
        stress = STRESS
    from hypothesis import strategies as st

    from netlqr_theory import strategies as nst

    @st.composite
    def build(draw):
        graphs = None if families is None else nst.connected_graphs(min_nodes=2, max_nodes=max_agents,
                                                                     families=families)
        plain = nst.networked_systems(max_agents=max_agents, max_block_dim=max_block_dim, sigma0=sigma0,
                                      stable=stable, graphs=graphs)
        if stress and stable and families is None:
            plain = st.one_of(plain, *(nst.stress_systems(k, max_agents=max_agents, max_block_dim=max_block_dim,
                                                          sigma0=sigma0) for k in nst.STRESS_KINDS))
        system = draw(plain)
        rr = draw(st.integers(r[0], r[1]))
        kk = draw(st.integers(kappa[0], kappa[1]))
        if controller == "stabilizing":
            K = draw(nst.stabilizing_controllers(system, r=rr))
        elif controller == "zero":
            K = np.zeros((system.d_u, system.d_x))
        elif controller == "optimal":
            K = lqr.optimal_controller(system).K
        else:
            raise ValueError(controller)
        e = draw(st.floats(eta[0], eta[1])) if eta is not None else None
        return Case(system, K, r=rr, kappa=kk, eta=e)

    return build()


__all__ = ["Case", "STRESS", "SMALL_SIZES", "paper_systems", "paper_cases", "cases"]
