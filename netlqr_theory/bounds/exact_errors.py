"""Exact quantities the theorem bounds: the localized gradient error and the SED constant of a gradient.

``gradient_error`` is ``||h(K) - P_{M^r} grad C(K)||_F`` (the exact ``||K'' - K'||_F / eta``
that the ED bound ``sqrt(d) C sum_i L_i rho^(kappa+1)`` of ``appen:equ:K'-K''`` majorizes);
``gradient_sed_constant`` the SED constant of ``appen:defin:spatially exponential decaying (SED)``
of a gradient at a given rate.  Used by the ``derived_oracle`` reading of
:mod:`netlqr_theory.bounds.constants` and by the performance bound.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .. import lqr
from ..blocks import block_norms
from ..localized import localized_gradient
from ..system import NetworkedSystem
from .primitives import controller


def gradient_error(system: NetworkedSystem, K: Any, kappa: float, r: float,
                   gradient: np.ndarray | None = None) -> float | None:
    """``||h(K) - P_{M^r} grad C(K)||_F`` (the exact ``||K'' - K'||_F / eta``), or ``None`` without
    :mod:`netlqr_theory.localized`.

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=5)
    >>> gradient_error(sys, sys.K0, 4, 4) < 1e-9 < gradient_error(sys, sys.K0, 0, 4)   # kappa = diameter: exact
    True
    """
    K = controller(system, K)
    G = lqr.gradient(system, K) if gradient is None else gradient
    h = localized_gradient(system, K, kappa, r)
    return float(np.linalg.norm(h - system.project(G, r)))


def gradient_sed_constant(system: NetworkedSystem, G: np.ndarray, rho: float) -> float:
    """``C_grad = max_ij ||[G]_ij||_F rho^(-dist(i, j))`` over pairs in one component (the SED
    constant of ``appen:defin:spatially exponential decaying (SED)`` for a given rate).

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=3)
    >>> G = np.array([[1.0, 0.5, 0.0], [0.5, 1.0, 0.5], [0.25, 0.5, 1.0]])
    >>> gradient_sed_constant(sys, G, 0.5)      # every block is <= 1 * 0.5^dist, with equality
    1.0
    """
    N = block_norms(G, system.partition.u, system.partition.x, ord="fro")
    dist = system.graph.dist
    fin = np.isfinite(dist)
    with np.errstate(over="ignore"):
        return float(np.max(np.where(fin, N * rho ** (-np.where(fin, dist, 0.0)), 0.0)))


__all__ = ["gradient_error", "gradient_sed_constant"]
