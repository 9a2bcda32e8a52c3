"""The block-sparse spec form (``netlqr-blocks/1``) for large systems, in JSON and in ``.npz``.

JSON: the graph and dimensions as in ``netlqr-system/1``, and every operator as a list of blocks::

    {"format": "netlqr-blocks/1",
     "graph": {"nodes": N, "edges": [[i, j], ...]},
     "state_dims": [...], "input_dims": [...],              # optional, default all 1
     "A":   [[i, j, [[...]]], ...],      # A_ij (d_x^i x d_x^j), i == j or an edge; absent blocks are 0
     "B":   [[i, [[...]]], ...],         # B_ii (d_x^i x d_u^i)
     "Q":   [[i, j, [[...]]], ...],      # Q_ij for i <= j, dist(i, j) <= 2; Q_ji = Q_ij^T is implied
     "R":   [[i, [[...]]], ...],         # R_ii (symmetric)
     "Psi": [[i, j, [[...]]], ...]  or  "Phi": [...],   # like Q (i <= j)
     "sigma0": 0.0, "K0": [[i, j, [[...]]], ...], "name": "...", "description": "...", "provenance": {...}}

``.npz``: ``format`` (0-d string ``"netlqr-blocks/1"``), ``graph_nodes``, ``graph_edges``,
``state_dims``, ``input_dims``, ``sigma0``, ``name``, and each operator ``X`` as coordinate triplets in
global coordinates, ``X_rows``, ``X_cols`` (integer) and ``X_vals`` (real) of one length (``Q``,
``Psi``/``Phi``: both triangles).  Arrays are read with ``allow_pickle=False``.

Validation names the culprit as the dense form does (``A[3]``: the fourth block of ``A``), then
:class:`~netlqr_theory.system.NetworkedSystem` validates the assembled sparse operators (structure,
symmetry, definiteness) with its usual errors.  Nothing of size ``d_x^2`` is formed.

Examples
--------
>>> spec = {"format": FORMAT, "graph": {"nodes": 3, "edges": [[0, 1], [1, 2]]},
...         "A": [[0, 0, [[0.5]]], [0, 1, [[0.1]]], [1, 1, [[0.5]]], [2, 2, [[0.5]]]],
...         "B": [[i, [[1.0]]] for i in range(3)], "Q": [[i, i, [[1.0]]] for i in range(3)],
...         "R": [[i, [[1.0]]] for i in range(3)], "Psi": [[i, i, [[0.5]]] for i in range(3)]}
>>> sys = system_from_blocks(spec)
>>> sys.is_sparse, sys.A.toarray()[0].tolist()
(True, [0.5, 0.1, 0.0])
>>> back = system_from_blocks(system_to_blocks(sys))
>>> bool(abs(back.A - sys.A).max() == 0)
True
"""
from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from .blocks import BlockPartition
from .errors import InputError
from .graphs import NetworkGraph
from .system import NetworkedSystem, as_matrix

FORMAT = "netlqr-blocks/1"
KNOWN_KEYS = {"format", "name", "description", "graph", "state_dims", "input_dims", "A", "B", "Q", "R",
              "Psi", "Phi", "sigma0", "K0", "provenance"}
REQUIRED = ("format", "graph", "A", "B", "Q", "R")
#: operator -> (kind of rows, kind of columns, pair blocks?, symmetric given by its upper triangle?)
OPERATORS = {"A": ("x", "x", True, False), "B": ("x", "u", False, False), "Q": ("x", "x", True, True),
             "R": ("u", "u", False, False), "Psi": ("x", "x", True, True), "Phi": ("x", "x", True, True),
             "K0": ("u", "x", True, False)}
NPZ_KEYS = ({"format", "name", "graph_nodes", "graph_edges", "state_dims", "input_dims", "sigma0"}
            | {f"{k}_{p}" for k in OPERATORS for p in ("rows", "cols", "vals")})


def _index(v: Any, n: int, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise InputError(f"{where}: agent index must be an integer, got {v!r:.40}", culprit=where)
    if not 0 <= int(v) < n:
        raise InputError(f"{where}: agent {int(v)} does not exist (agents are 0..{n - 1})", culprit=where)
    return int(v)


def _assemble(key: str, blocks: Any, part: BlockPartition, source: str) -> sp.csr_array:
    rk, ck, pair, upper = OPERATORS[key]
    rs, cs = (part.x if rk == "x" else part.u), (part.x if ck == "x" else part.u)
    ro, co = np.concatenate([[0], np.cumsum(rs)]), np.concatenate([[0], np.cumsum(cs)])
    if not isinstance(blocks, list):
        raise InputError(f"{source}: {key} must be a list of blocks [{'i, j' if pair else 'i'}, matrix], got "
                         f"{type(blocks).__name__}", culprit=key)
    n = part.n
    rows, cols, vals = [], [], []
    seen: dict[tuple[int, int], int] = {}
    for k, item in enumerate(blocks):
        where = f"{key}[{k}]"
        size = 3 if pair else 2
        if not isinstance(item, (list, tuple)) or len(item) != size:
            raise InputError(f"{source}: {where} must be [{'i, j' if pair else 'i'}, matrix]", culprit=where)
        i = _index(item[0], n, where)
        j = _index(item[1], n, where) if pair else i
        if upper and i > j:
            raise InputError(f"{source}: {where} gives block ({i}, {j}) below the diagonal; give the symmetric "
                             f"{key} by its blocks with i <= j", culprit=where)
        if (i, j) in seen:
            raise InputError(f"{source}: {where} repeats block ({i}, {j}) of {key} (first given as {key}"
                             f"[{seen[(i, j)]}])", culprit=where)
        seen[(i, j)] = k
        M = as_matrix(item[-1], where, (rs[i], cs[j]))
        r, c = np.nonzero(M)
        rows.append(ro[i] + r)
        cols.append(co[j] + c)
        vals.append(M[r, c])
        if upper and i != j:
            rows.append(co[j] + c)
            cols.append(ro[i] + r)
            vals.append(M[r, c])
        elif upper:
            if not np.allclose(M, M.T, rtol=0, atol=1e-10 * max(float(np.abs(M).max(initial=0)), 1e-300)):
                raise InputError(f"{source}: {where}, the diagonal block ({i}, {i}) of {key}, must be symmetric",
                                 culprit=where)
    r = np.concatenate(rows) if rows else np.zeros(0, int)
    c = np.concatenate(cols) if cols else np.zeros(0, int)
    v = np.concatenate(vals) if vals else np.zeros(0)
    return sp.csr_array((v, (r, c)), shape=(int(ro[-1]), int(co[-1])))


def _graph_and_partition(data: dict, source: str) -> tuple[NetworkGraph, BlockPartition]:
    g = data["graph"]
    if not isinstance(g, dict) or "nodes" not in g:
        raise InputError(f'{source}: "graph" must be an object {{"nodes": N, "edges": [[i, j], ...]}}',
                         culprit="graph")
    unknown = sorted(set(g) - {"nodes", "edges"})
    if unknown:
        raise InputError(f"{source}: unknown key graph.{unknown[0]}", culprit=f"graph.{unknown[0]}")
    edges = g.get("edges", [])
    if not isinstance(edges, list):
        raise InputError(f"{source}: graph.edges must be a list of [i, j] pairs", culprit="graph.edges")
    graph = NetworkGraph(g["nodes"], tuple(tuple(e) if isinstance(e, list) else e for e in edges))
    dims = {}
    for key in ("state_dims", "input_dims"):
        v = data.get(key, [1] * graph.n)
        if not isinstance(v, list) or any(type(x) is not int for x in v):
            raise InputError(f"{source}: {key} must be a list of positive integers", culprit=key)
        dims[key] = tuple(v)
    part = BlockPartition(dims["state_dims"], dims["input_dims"])
    if part.n != graph.n:
        raise InputError(f"{source}: state_dims/input_dims describe {part.n} agents but the graph has {graph.n} "
                         f"nodes", culprit="state_dims")
    return graph, part


def system_from_blocks(data: Any, *, source: str = "spec") -> NetworkedSystem:
    """Build a validated sparse-operator system from the parsed JSON object of a block spec."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: the top level must be a JSON object, got {type(data).__name__}", culprit="spec")
    if data.get("format") != FORMAT:
        raise InputError(f'{source}: unknown format version {data.get("format")!r}; expected "{FORMAT}"',
                         culprit="format")
    unknown = sorted(set(data) - KNOWN_KEYS)
    if unknown:
        raise InputError(f"{source}: unknown key {unknown[0]!r} (known: {', '.join(sorted(KNOWN_KEYS))})",
                         culprit=unknown[0])
    for key in REQUIRED:
        if key not in data:
            raise InputError(f"{source}: missing key {key!r}", culprit=key)
    if ("Psi" in data) == ("Phi" in data):
        raise InputError(f'{source}: give exactly one of "Psi" and "Phi"', culprit="Psi")
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise InputError(f"{source}: {key} must be a string", culprit=key)
    if "provenance" in data and not isinstance(data["provenance"], dict):
        raise InputError(f"{source}: provenance must be an object", culprit="provenance")
    sigma0 = data.get("sigma0", 0.0)
    if isinstance(sigma0, bool) or not isinstance(sigma0, (int, float)):
        raise InputError(f"{source}: sigma0 must be a number, got {sigma0!r:.40}", culprit="sigma0")
    graph, part = _graph_and_partition(data, source)
    ops = {k: _assemble(k, data[k], part, source) for k in OPERATORS if k in data}
    return NetworkedSystem(graph, ops["A"], ops["B"], ops["Q"], ops["R"], Psi=ops.get("Psi"), Phi=ops.get("Phi"),
                           sigma0=sigma0, state_dims=part.x, input_dims=part.u, K0=ops.get("K0"),
                           name=data.get("name"),
                           meta={"source": source, "description": data.get("description"),
                                 **({"provenance": data["provenance"]} if "provenance" in data else {})})


def _blocks_of(X: sp.csr_array, rs, cs, *, pair: bool, upper: bool) -> list:
    ro, co = np.concatenate([[0], np.cumsum(rs)]), np.concatenate([[0], np.cumsum(cs)])
    orow, ocol = np.repeat(np.arange(len(rs)), rs), np.repeat(np.arange(len(cs)), cs)
    C = sp.coo_array(X)
    bi, bj = orow[C.row], ocol[C.col]
    keep = bi <= bj if upper else np.ones(bi.size, bool)
    bi, bj, r, c, v = bi[keep], bj[keep], C.row[keep], C.col[keep], C.data[keep]
    order = np.lexsort((bj, bi))
    bi, bj, r, c, v = bi[order], bj[order], r[order], c[order], v[order]
    starts = np.flatnonzero(np.r_[True, (bi[1:] != bi[:-1]) | (bj[1:] != bj[:-1])]) if bi.size else np.zeros(0, int)
    ends = np.r_[starts[1:], bi.size]
    out = []
    for a, b in zip(starts.tolist(), ends.tolist()):
        i, j = int(bi[a]), int(bj[a])
        M = np.zeros((rs[i], cs[j]))
        M[r[a:b] - ro[i], c[a:b] - co[j]] = v[a:b]
        out.append([i, j, M.tolist()] if pair else [i, M.tolist()])
    return out


def system_to_blocks(system: NetworkedSystem) -> dict:
    """The JSON object of a block spec (inverse of :func:`system_from_blocks`); works for dense systems too."""
    part = system.partition
    out: dict[str, Any] = {"format": FORMAT}
    if system.name:
        out["name"] = system.name
    out["graph"] = {"nodes": system.n, "edges": [list(e) for e in system.graph.edges]}
    out["state_dims"], out["input_dims"] = list(part.x), list(part.u)
    noise = "Phi" if system.Phi is not None else "Psi"
    for key in ("A", "B", "Q", "R", noise, "K0"):
        rk, ck, pair, upper = OPERATORS[key]
        X = sp.csr_array(getattr(system, key))
        if key == "K0" and not X.nnz:
            continue
        out[key] = _blocks_of(X, part.x if rk == "x" else part.u, part.x if ck == "x" else part.u, pair=pair,
                              upper=upper)
    out["sigma0"] = system.sigma0
    return out


def system_to_block_arrays(system: NetworkedSystem) -> dict[str, np.ndarray]:
    """The arrays of a block ``.npz`` (coordinate triplets; no object arrays)."""
    out: dict[str, np.ndarray] = {"format": np.array(FORMAT), "graph_nodes": np.array(system.n),
                                  "graph_edges": np.array(system.graph.edges, dtype=np.int64).reshape(-1, 2),
                                  "state_dims": np.array(system.state_dims), "input_dims": np.array(system.input_dims),
                                  "sigma0": np.array(system.sigma0)}
    if system.name:
        out["name"] = np.array(system.name)
    noise = "Phi" if system.Phi is not None else "Psi"
    for key in ("A", "B", "Q", "R", noise, "K0"):
        C = sp.coo_array(getattr(system, key))
        if key == "K0" and not C.nnz:
            continue
        out[f"{key}_rows"], out[f"{key}_cols"], out[f"{key}_vals"] = (C.row.astype(np.int64),
                                                                      C.col.astype(np.int64), C.data.astype(float))
    return out


def system_from_block_arrays(arrays: dict[str, np.ndarray], *, source: str = "spec") -> NetworkedSystem:
    """Build a validated system from the arrays of a block ``.npz`` (already read without pickle)."""
    unknown = sorted(set(arrays) - NPZ_KEYS)
    if unknown:
        raise InputError(f"{source}: unknown array {unknown[0]!r} (known: {', '.join(sorted(NPZ_KEYS))})",
                         culprit=unknown[0])
    nodes = arrays.get("graph_nodes")
    if nodes is None or nodes.ndim != 0 or nodes.dtype.kind not in "iu":
        raise InputError(f"{source}: 'graph_nodes' must be a 0-d integer array", culprit="graph_nodes")
    edges = arrays.get("graph_edges", np.zeros((0, 2), dtype=np.int64))
    if edges.size and (edges.ndim != 2 or edges.shape[1] != 2 or edges.dtype.kind not in "iu"):
        raise InputError(f"{source}: 'graph_edges' must be an integer array of shape (E, 2)", culprit="graph_edges")
    graph = NetworkGraph(int(nodes), tuple(map(tuple, edges.reshape(-1, 2).tolist())))
    dims = {}
    for key in ("state_dims", "input_dims"):
        v = arrays.get(key)
        if v is not None and (v.ndim != 1 or v.dtype.kind not in "iu"):
            raise InputError(f"{source}: {key!r} must be a 1-D integer array", culprit=key)
        dims[key] = tuple(v.tolist()) if v is not None else (1,) * graph.n
    part = BlockPartition(dims["state_dims"], dims["input_dims"])
    if part.n != graph.n:
        raise InputError(f"{source}: state_dims/input_dims describe {part.n} agents but the graph has {graph.n} "
                         f"nodes", culprit="state_dims")
    sizes = {"x": part.d_x, "u": part.d_u}
    ops = {}
    for key, (rk, ck, _, _) in OPERATORS.items():
        names = [f"{key}_{p}" for p in ("rows", "cols", "vals")]
        have = [nm in arrays for nm in names]
        if not any(have):
            continue
        if not all(have):
            missing = names[have.index(False)]
            raise InputError(f"{source}: {key} needs {', '.join(names)}; {missing!r} is missing", culprit=missing)
        r, c, v = (arrays[nm] for nm in names)
        for nm, a, kinds in ((names[0], r, "iu"), (names[1], c, "iu"), (names[2], v, "iuf")):
            if a.ndim != 1 or a.dtype.kind not in kinds:
                what = "integer" if kinds == "iu" else "real"
                raise InputError(f"{source}: {nm!r} must be a 1-D {what} array, got shape {a.shape} of {a.dtype}",
                                 culprit=nm)
        if not (r.size == c.size == v.size):
            raise InputError(f"{source}: {names[0]}, {names[1]}, {names[2]} must have one length, got {r.size}, "
                             f"{c.size}, {v.size}", culprit=names[0])
        shape = (sizes[rk], sizes[ck])
        for nm, a, m in ((names[0], r, shape[0]), (names[1], c, shape[1])):
            if a.size and (a.min() < 0 or a.max() >= m):
                bad = int(a[(a < 0) | (a >= m)][0])
                raise InputError(f"{source}: {nm!r} holds the index {bad}, outside 0..{m - 1}", culprit=nm)
        keys = r.astype(np.int64) * shape[1] + c
        u, counts = np.unique(keys, return_counts=True)
        if (counts > 1).any():
            k = int(u[counts > 1][0])
            raise InputError(f"{source}: entry ({k // shape[1]}, {k % shape[1]}) of {key} is given twice",
                             culprit=f"{key}_rows")
        ops[key] = sp.csr_array((v.astype(float), (r, c)), shape=shape)
    for key in REQUIRED[2:]:
        if key not in ops:
            raise InputError(f"{source}: missing arrays {key}_rows, {key}_cols, {key}_vals", culprit=f"{key}_rows")
    if ("Psi" in ops) == ("Phi" in ops):
        raise InputError(f"{source}: give exactly one of Psi and Phi", culprit="Psi_rows")
    sigma0 = 0.0
    if "sigma0" in arrays:
        s0 = arrays["sigma0"]
        if s0.ndim != 0 or s0.dtype.kind not in "iuf":
            raise InputError(f"{source}: 'sigma0' must be a 0-d real array", culprit="sigma0")
        sigma0 = float(s0)
    name = None
    if "name" in arrays:
        if arrays["name"].dtype.kind != "U" or arrays["name"].ndim != 0:
            raise InputError(f"{source}: 'name' must be a 0-d string array", culprit="name")
        name = str(arrays["name"])
    return NetworkedSystem(graph, ops["A"], ops["B"], ops["Q"], ops["R"], Psi=ops.get("Psi"), Phi=ops.get("Phi"),
                           sigma0=sigma0, state_dims=part.x, input_dims=part.u, K0=ops.get("K0"), name=name,
                           meta={"source": source})


__all__ = ["FORMAT", "NPZ_KEYS", "system_from_blocks", "system_to_blocks", "system_from_block_arrays",
           "system_to_block_arrays"]
