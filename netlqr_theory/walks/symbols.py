"""The symbols of ``tab:theoretical_bound`` and their substitution for one graph.

``t`` (walk length), ``kappa`` (distance), ``n`` (number of nodes) and ``f``
(tree arity) as sympy symbols; :func:`substitute` puts a graph's ``n`` and
``f`` into an expression of the table.

>>> from netlqr_theory.graphs import tree
>>> substitute(n_sym * f_sym, tree(2, 2))
14
"""
from __future__ import annotations

import sympy as sp

from ..graphs import NetworkGraph

#: Symbols of the table: walk length, distance, number of nodes, tree arity.
t_sym = sp.Symbol("t", integer=True, nonnegative=True)
kappa_sym = sp.Symbol("kappa", integer=True, nonnegative=True)
n_sym = sp.Symbol("n", integer=True, positive=True)
f_sym = sp.Symbol("f", integer=True, positive=True)


def substitute(expr: sp.Expr, graph: NetworkGraph) -> sp.Expr:
    subs = {n_sym: graph.n}
    if graph.family == "tree":
        subs[f_sym] = graph.params["f"]
    return expr.subs(subs)

__all__ = ["t_sym", "kappa_sym", "n_sym", "f_sym", "substitute"]
