"""The Simulation section's systems (Section V-A of the paper).

``A`` is the graph's adjacency matrix scaled by ``0.9`` until ``rho(A) < 1``
(that is, ``A = 0.9^m * adjacency`` with the smallest such ``m``), ``B = I``,
``Q = R = I``, ``Psi = 0.5 I``, ``K(0) = 0`` and, since the paper does not
state it, ``sigma0 = 0`` unless asked (``sigma0 > 0`` adds ``sigma0^2 tr R``
to every cost).  Sizes: line and cycle with 99 nodes, the full binary tree with
127 nodes, the 11x11 grid.

The paper's stated parameters are recorded in ``system.meta["paper"]`` and the
statements that contradict each other (or the sizes) in
``system.meta["paper_flags"]``.

Examples
--------
>>> sys = paper_system("grid")
>>> sys.n, sys.meta["scale_exponent"]
(121, 13)
>>> from netlqr_theory.lqr import spectral_radius
>>> bool(spectral_radius(sys.A) < 1 <= spectral_radius(sys.A / 0.9))
True
"""
from __future__ import annotations

import numpy as np

from .errors import AssumptionError, InputError
from .graphs import MAX_FAMILY_NODES, NetworkGraph, cycle, grid, line, tree
from .system import NetworkedSystem, as_sigma0
from .validate import check_int

KINDS = ("line", "cycle", "tree", "grid")

#: Parameters stated in Section V-A.
PAPER_PARAMETERS = {
    "eta": 0.001,
    "T": 4000,
    "kappa_values": [2, 3, 5, 10, 20],
    "r_values": [2, 3, 5, 10, 20],
    "Psi": "0.5 I",
    "Q": "I",
    "R": "I",
    "B": "I",
    "K0": "0",
    "sizes": {"line": 99, "cycle": 99, "tree": 127, "grid": "11x11"},
}


def scaled_adjacency(graph: NetworkGraph, factor: float = 0.9) -> tuple[np.ndarray, int]:
    """``factor^m * adjacency`` with the smallest ``m >= 0`` giving spectral radius < 1."""
    Adj = graph.adjacency.astype(float)
    if not graph.edges:
        lam = 0.0
    elif graph.n <= 400:
        lam = float(np.abs(np.linalg.eigvalsh(Adj)).max())
    else:
        # the adjacency matrix is non-negative: its spectral radius is its largest eigenvalue (Perron)
        from scipy.sparse import csr_matrix
        from scipy.sparse.linalg import eigsh

        lam = float(eigsh(csr_matrix(Adj), k=1, which="LA", tol=1e-14, return_eigenvectors=False)[0])
    m = 0
    while lam * factor ** m >= 1.0:
        m += 1
    return factor ** m * Adj, m


#: Largest number of agents of a built-in example (its matrices are dense ``n x n``: 10,000 agents
#: need 0.8 GB each).
MAX_EXAMPLE_AGENTS = MAX_FAMILY_NODES
#: Smallest size parameter of each example (a single agent, except the cycle).
MIN_SIZE = {"line": 1, "cycle": 3, "tree": 0, "grid": 1}
#: Smallest sizes the command line and sweep system strings accept (at least two agents).
COMMAND_MIN_SIZE = {"line": 2, "cycle": 3, "tree": 1, "grid": 2}


def check_size(kind: str, n, name: str = "n", minimum: dict | None = None) -> None:
    """Refuse a size parameter ``n`` of example ``kind`` that is not an integer, too small, or too large.

    ``n`` counts nodes of the line and cycle, the depth of the tree and the side of the grid; the
    number of agents it gives may be at most :data:`MAX_EXAMPLE_AGENTS`.  ``name`` is the culprit
    named in the error (for example ``"--size"``); ``minimum`` replaces :data:`MIN_SIZE`.

    >>> check_size("tree", 12)
    >>> check_size("tree", 13)
    Traceback (most recent call last):
    ...
    netlqr_theory.errors.InputError: n = 13 gives 16383 agents; at most 10000 are supported (the system's matrices are dense n x n)
    """
    if kind not in KINDS:
        raise InputError(f"unknown example {kind!r}: choose one of {', '.join(KINDS)}", culprit="example")
    low = (minimum or MIN_SIZE)[kind]
    n = check_int(n, name)
    if n < low:
        raise InputError(f"{name} must be at least {low} for the {kind}, got {n}", culprit=name)
    agents = {"tree": 2 ** (min(n, 64) + 1) - 1, "grid": n * n}.get(kind, n)
    if agents > MAX_EXAMPLE_AGENTS:
        what = f"{agents} agents" if agents < 2 ** 64 else "more than 2^64 agents"
        raise InputError(f"{name} = {n} gives {what}; at most {MAX_EXAMPLE_AGENTS} are supported "
                         "(the system's matrices are dense n x n)", culprit=name)


def paper_graph(kind: str, n: int | None = None) -> NetworkGraph:
    """The graph of a paper system; ``n`` overrides the size (grid: side length, tree: depth).

    Raises
    ------
    InputError
        Unknown ``kind``, or a size refused by :func:`check_size`.
    """
    if n is not None:
        check_size(kind, n)
    if kind == "line":
        return line(99 if n is None else n)
    if kind == "cycle":
        return cycle(99 if n is None else n)
    if kind == "tree":
        return tree(2, 6 if n is None else n)
    if kind == "grid":
        side = 11 if n is None else n
        return grid(side, side)
    raise InputError(f"unknown example {kind!r}: choose one of {', '.join(KINDS)}", culprit="example")


def _flags(kind: str, graph: NetworkGraph) -> list[str]:
    flags = []
    diam = graph.diameter
    if kind == "tree":
        levels = graph.params["depth"] + 1
        flags.append(f"the paper calls the 127-node full binary tree '8-layer', but a full binary tree with "
                     f"127 = 2^7 - 1 nodes has {levels} levels (depth {graph.params['depth']}); 8 levels "
                     f"would need 255 nodes")
    for name in ("kappa_values", "r_values"):
        too_big = [v for v in PAPER_PARAMETERS[name] if v > diam]
        if too_big:
            flags.append(f"{name} {too_big} exceed the graph diameter {int(diam)}; they act as {int(diam)}")
    if 20 < diam:
        flags.append(f"the paper says r = 20 'equates to a centralized LQR scenario', but the diameter is "
                     f"{int(diam)} > 20, so r = 20 is still a truncation here")
    flags.append("the notation section requires integer kappa > 1, yet B, R in M^0 and the lists use "
                 "kappa, r >= 2 only; kappa = 0, 1 are outside the stated range")
    return flags


def paper_system(kind: str, *, n: int | None = None, sigma0: float = 0.0) -> NetworkedSystem:
    """Build one of the Simulation section's systems.

    Parameters
    ----------
    kind : {"line", "cycle", "tree", "grid"}
    n : int, optional
        Size override: number of nodes for line/cycle, depth for the tree,
        side length for the grid.  Default: the paper's sizes.
    sigma0 : float
        Policy noise (default 0; the paper does not state it).
    """
    if kind not in KINDS:
        raise InputError(f"unknown example {kind!r}: choose one of {', '.join(KINDS)}", culprit="example")
    g = paper_graph(kind, n)
    A, m = scaled_adjacency(g)
    meta = {
        "example": kind,
        "scale_exponent": m,
        "paper": PAPER_PARAMETERS,
        "paper_flags": _flags(kind, g),
        "sigma0_note": "sigma0 is not stated in the paper; 0 unless asked",
    }
    return _build(g, A, sigma0, kind, meta)


def _build(g: NetworkGraph, A: np.ndarray, sigma0: float, kind: str, meta: dict) -> NetworkedSystem:
    # Psi = 0.5 I is what the paper states; it is given directly, so sigma0 only
    # adds sigma0^2 tr R to the cost (the process noise Phi = (0.5 - sigma0^2) I is implicit).
    sigma0 = as_sigma0(sigma0)                 # a finite non-negative number before it is squared
    if sigma0 > 0.5 ** 0.5:
        raise AssumptionError(
            f"sigma0 = {sigma0} contradicts the stated Psi = 0.5 I: Psi = Phi + sigma0^2 B B^T with B = I "
            f"needs Phi = (0.5 - sigma0^2) I positive semidefinite, i.e. sigma0^2 <= 0.5", culprit="sigma0")
    I = np.eye(g.n)
    return NetworkedSystem(g, A, I, I, I, Psi=0.5 * I, sigma0=sigma0, name=f"paper-{kind}", meta=meta)


__all__ = ["paper_system", "paper_graph", "scaled_adjacency", "check_size", "PAPER_PARAMETERS", "KINDS",
           "MAX_EXAMPLE_AGENTS"]
