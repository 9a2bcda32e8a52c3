"""The prefix-sum plan of the localized gradient: which sums of local value matrices each agent needs.

Agent ``i``'s localized gradient needs ``S_i = sum_{j in N_i^kappa} P_K^j`` (applied to a few rows
only).  With the sources ``j`` in some order and ``Pre_k`` the sum of the first ``k`` of them, the
sum over any set of positions is a signed sum of prefix sums at the ends of its runs of
consecutive positions (:func:`interval_ends`); each agent takes the cheaper of its neighbourhood
("near") and the full sum minus the outside ("far").  :func:`plan_for_order` counts the ends for
one order; :func:`prefix_plan` keeps the natural order or the reverse Cuthill--McKee order of the
graph, whichever needs fewer, and lays out the batched products of
:class:`netlqr_theory.localized.LocalizedGradient` (:class:`Plan`).

Examples
--------
>>> import numpy as np
>>> interval_ends(np.array([0, 1, 2, 5, 6]), 8, 1.0)     # (Pre_3 - Pre_0) + (Pre_7 - Pre_5), Pre_0 = 0
([(3, 1.0), (7, 1.0), (5, -1.0)], 0.0)
>>> near = np.array([[True, True, False], [True, True, True], [False, True, True]])    # a line of 3
>>> plan_for_order(near, np.arange(3))            # agent 1 takes the full sum, agent 2 the full sum - Pre_1
([([(2, 1.0)], 0.0), ([], 1.0), ([(1, -1.0)], 1.0)], 2)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .system import NetworkedSystem


@dataclass(frozen=True, eq=False)
class Plan:
    """Source order and prefix-sum plan of :meth:`netlqr_theory.localized.LocalizedGradient._rows` for one ``(system, kappa)``."""

    Ix: np.ndarray       # (n, mq) state indices of supp Q_j, sources in plan order (padding has zero weight)
    Iu: np.ndarray       # (n, mu) input indices of agent j
    Om: np.ndarray       # (n, m, m) blockdiag(Q_j, R_jj) on those indices, m = mq + mu
    om: Any              # (n, m) its diagonal when every Om is diagonal, else None
    blocks: tuple        # (s0, s1, slot slice, chunks, S) per block of consecutive sources: chunks are
                         # (start, stop, groups) relative to s0, a group is (selector of the chunk positions
                         # whose prefix is needed, lo, hi, (nk, rmax, d)) with rows lo:hi (relative to the
                         # block's slots) of the gathered W^T rows / products, rmax rows per end;
                         # S the sparse (d_x, block slots) signed scatter matrix
    rows: np.ndarray     # (slots,) state row of W^T gathered into each slot (0 for padding)
    base: np.ndarray     # (d_x,) coefficient of the full sum Pre_n (far mode) per state row
    slots: int


def interval_ends(positions: np.ndarray, n: int, sign: float) -> tuple[list[tuple[int, float]], float]:
    """Interval ends of a sorted set of positions: sum over the set = sum of sign * (Pre_b - Pre_a).

    Returns the ends ``(k, coefficient)`` with ``0 < k < n`` and the coefficient of ``Pre_n`` (the full sum).
    """
    out: list[tuple[int, float]] = []
    full = 0.0
    if positions.size == 0:
        return out, full
    breaks = np.flatnonzero(np.diff(positions) > 1)
    starts = np.concatenate([[positions[0]], positions[breaks + 1]])
    stops = np.concatenate([positions[breaks], [positions[-1]]]) + 1
    for a, b in zip(starts.tolist(), stops.tolist()):
        if b == n:
            full += sign
        else:
            out.append((b, sign))
        if a > 0:
            out.append((a, -sign))
    return out, full


def plan_for_order(near: np.ndarray, order: np.ndarray):
    n = near.shape[0]
    pos = np.empty(n, int)
    pos[order] = np.arange(n)
    plan = []
    total = 0
    for i in range(n):
        inside = np.sort(pos[near[i]])
        outside = np.sort(pos[~near[i]])
        e_in, f_in = interval_ends(inside, n, 1.0)
        e_out, f_out = interval_ends(outside, n, -1.0)
        # near mode: the sum over N_i^kappa; far mode: the full sum minus the outside
        if len(e_out) < len(e_in):
            plan.append((e_out, 1.0 + f_out))
            total += len(e_out)
        else:
            plan.append((e_in, f_in))
            total += len(e_in)
    return plan, total


def prefix_plan(system: NetworkedSystem, near: np.ndarray, st: Any, waste: float = 1.0, *, chunk: int,
                block_doubles: int) -> Plan:
    """Source order, padded supports, chunks and per-row base coefficients of :meth:`netlqr_theory.localized.LocalizedGradient._rows`.

    Sources are taken ``chunk`` at a time, and consecutive chunks form one block while its gathered
    factors and rows stay within ``block_doubles`` doubles each.
    """
    import scipy.sparse as sps
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    part = system.partition
    n = system.n
    natural = np.arange(n)
    plan, total = plan_for_order(near, natural)
    order = natural
    if system.graph.edges:
        rcm = np.asarray(reverse_cuthill_mckee(sps.csr_matrix(system.graph.adjacency), symmetric_mode=True))
        plan2, total2 = plan_for_order(near, rcm)
        if total2 < total:
            plan, total, order = plan2, total2, rcm
    base = np.zeros(system.d_x)
    by_end: dict[int, list[tuple[int, float]]] = {}
    for i, (ends, full) in enumerate(plan):
        xi = np.arange(*part.x_slice(i).indices(system.d_x))
        base[xi] = full
        for k, sgn in ends:
            by_end.setdefault(k, []).extend((int(p), sgn) for p in xi)
    # the local costs by their supports (as lqr stores them), padded to common sizes
    sup = st.local_supports(system)
    mq = max(max(s[0].size for s in sup), 1)
    mu = max(max(s[2].size for s in sup), 1)
    Ix = np.zeros((n, mq), int)
    Iu = np.zeros((n, mu), int)
    Om = np.zeros((n, mq + mu, mq + mu))
    for b, j in enumerate(order):
        xs, Qs, us, Rs, _ = sup[int(j)]
        Ix[b, :xs.size] = xs
        Iu[b, :us.size] = us
        Om[b, :xs.size, :xs.size] = Qs
        Om[b, mq:mq + us.size, mq:mq + us.size] = Rs
    diag = np.einsum("bii->bi", Om)
    om = diag.copy() if np.count_nonzero(Om) == np.count_nonzero(diag) else None
    chunks = []
    rows_all: list[int] = []
    ri, ci, vals = [], [], []
    for start in range(0, n, chunk):
        nb = min(chunk, n - start)
        # Pre_k with start < k <= start + nb is the chunk's cumulative sum at position k - start - 1;
        # ends with similar numbers of receiving rows share one padded batched product
        ks = sorted((k for k in range(start + 1, start + nb + 1) if k in by_end), key=lambda k: -len(by_end[k]))
        grouped: list[list[int]] = []
        for k in ks:
            if grouped and len(by_end[k]) >= waste * len(by_end[grouped[-1][0]]):
                grouped[-1].append(k)
            else:
                grouped.append([k])
        groups = []
        for g in grouped:
            g.sort()
            kpos = np.array([k - start - 1 for k in g], int)
            rmax = max(len(by_end[k]) for k in g)
            lo = len(rows_all)
            for b, k in enumerate(g):
                rows = [p for p, _ in by_end[k]]
                col = lo + b * rmax
                ri.extend(rows)
                ci.extend(range(col, col + len(rows)))
                vals.extend(sg for _, sg in by_end[k])
                rows_all.extend(rows + [0] * (rmax - len(rows)))
            hi = len(rows_all)
            if kpos.size == 1 or np.all(np.diff(kpos) == 1):
                sel = slice(int(kpos[0]), int(kpos[-1]) + 1)     # consecutive positions: a view
            else:
                sel = kpos
            groups.append((sel, lo, hi, (len(g), rmax, system.d_x)))
        chunks.append((start, start + nb, tuple(groups)))
    slots = len(rows_all)
    S = sps.csr_matrix((np.array(vals, float), (np.array(ri, int), np.array(ci, int))),
                       shape=(system.d_x, slots))
    # blocks of consecutive chunks whose gathered factors and rows stay within block_doubles each
    d = system.d_x
    blocks = []
    i = 0
    while i < len(chunks):
        j = i + 1
        while j < len(chunks):
            s_hi = chunks[j][1]
            sl_hi = max((g[2] for g in chunks[j][2]), default=0)
            sl_lo = min((g[1] for ch in chunks[i:j + 1] for g in ch[2]), default=sl_hi)
            if (s_hi - chunks[i][0]) * (mq + mu) * d > block_doubles or (sl_hi - sl_lo) * d > block_doubles:
                break
            j += 1
        s0, s1 = chunks[i][0], chunks[j - 1][1]
        his = [g[2] for ch in chunks[i:j] for g in ch[2]]
        los = [g[1] for ch in chunks[i:j] for g in ch[2]]
        lo, hi = (min(los), max(his)) if his else (0, 0)
        rel = tuple((a - s0, b - s0, tuple((sel, glo - lo, ghi - lo, shape) for sel, glo, ghi, shape in groups))
                    for a, b, groups in chunks[i:j])
        blocks.append((s0, s1, slice(lo, hi), rel, S[:, lo:hi].tocsr()))
        i = j
    return Plan(Ix, Iu, Om, om, tuple(blocks), np.array(rows_all, int), base, slots)


__all__ = ["Plan", "interval_ends", "plan_for_order", "prefix_plan"]
