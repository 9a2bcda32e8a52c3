"""The table ``tab:theoretical_bound`` checked on instances (:func:`table_rows`) and its rendering.

:func:`paper_graphs` builds the paper's instances, :func:`table_rows` checks
each row of the table on them (with the tightest constants found and the
analytic bound) as plain JSON data, :func:`format_table` renders the rows as
markdown, LaTeX, CSV or JSON.
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

import numpy as np
import sympy as sp

from .. import __version__
from ..errors import InputError
from ..graphs import NetworkGraph, as_graph, cycle, grid, line, tree
from ..latex import booktabs_table, math_text
from .analytic import analytic_bound, implied_for_all_t
from .check import PAIR_READINGS, WalkRange, check_bound, max_distance
from .paper import FAMILIES, FAMILY_ALIASES, paper_constants_exact, paper_row
from .potential import walk_potential_bound
from .tightest import smallest_D, tightest_constants


# ------------------------------------------------------------------ the library's constants
#: The ``rho`` of :func:`library_constants`: ``1/e`` rounded up to 4 digits (the reference rate of
#: :func:`~netlqr_theory.walks.tightest_constants` outside the paper's families), rational so that ``D``
#: is exact.
LIBRARY_RHO = __import__("fractions").Fraction(3679, 10000)


def library_constants(graph, r: int, rho: Any = LIBRARY_RHO) -> dict:
    """Walk-count constants the library proves for ``G(r)`` of *any* graph, for every ``t`` (derived here).

    ``|W^t_{i->j}(r)| <= D(rho)^t rho^dist(i,j)`` with ``C = 1`` and ``D(rho)`` the exact rational of
    :func:`netlqr_theory.walks.potential.walk_potential_bound` (the weight ``rho^dist(., j)``
    argument; docs/theory/exponential_decay.md).  Returned as exact ``Fraction`` ``C, D, rho``
    with the method and whether the per-target rows were exact (``False``: the coarser rows of the
    work limit, still valid).
    """
    from fractions import Fraction

    rho = Fraction(rho)
    wp = walk_potential_bound(as_graph(graph), int(r))
    D = wp.D_exact(rho)
    return {"C": Fraction(1), "D": D if D > 0 else Fraction(1), "rho": rho, "exact_rows": bool(wp.exact),
            "method": "potential rho^dist(., j) on G(r) (derived here; every t, this graph)"}


# ------------------------------------------------------------------ the table
def paper_graphs(families: Sequence[str] | None = None, sizes: Sequence[int] | None = None) -> list[NetworkGraph]:
    """Instances of the table's families.

    Without ``sizes``: the sizes of the paper's experiments (line 99, cycle 99,
    binary tree 127 = ``tree(2, 6)``, grid 11x11 and 21x21).  With ``sizes``
    (numbers of nodes, each used for every family): ``line(n)``, ``cycle(n)``,
    the full binary tree with ``n = 2**(depth+1) - 1`` nodes and the square
    grid with ``n = side**2``.

    Raises
    ------
    InputError
        For an unknown family or a size the family cannot have.

    Examples
    --------
    >>> [g.describe() for g in paper_graphs()]
    ['line:99', 'cycle:99', 'tree:2:6', 'grid:11x11', 'grid:21x21']
    >>> [g.describe() for g in paper_graphs(["line", "grid"], [49])]
    ['line:49', 'grid:7x7']
    """
    fams = list(FAMILIES) if families is None else [FAMILY_ALIASES.get(str(f).lower(), f) for f in families]
    for f in fams:
        if f not in FAMILIES:
            raise InputError(f"unknown family {f!r}; choose from {list(FAMILIES)}", culprit="family")
    if sizes is None:
        default = {"line": [line(99)], "cycle": [cycle(99)], "tree": [tree(2, 6)],
                   "grid": [grid(11, 11), grid(21, 21)]}
        return [g for f in fams for g in default[f]]
    out = []
    for f in fams:
        for n in sizes:
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
                raise InputError(f"sizes must be positive integers, got {n!r}", culprit="n")
            n = int(n)
            if f == "line":
                out.append(line(n))
            elif f == "cycle":
                out.append(cycle(n))
            elif f == "tree":
                depth = (n + 1).bit_length() - 2
                if 2 ** (depth + 1) - 1 != n:
                    raise InputError(f"a full binary tree has 2**(depth+1) - 1 nodes, not {n}; "
                                     "use --graph tree:F:DEPTH for other trees", culprit="n")
                out.append(tree(2, depth))
            else:
                side = math.isqrt(n)
                if side * side != n:
                    raise InputError(f"a square grid has side**2 nodes, not {n}; use --graph grid:RxC",
                                     culprit="n")
                out.append(grid(side, side))
    return out


def _fmt_fraction(q: Any) -> float | None:
    return None if q is None else float(q)


def table_rows(graphs: Iterable | None = None, *, r: int | Sequence[int] = 1, tmax: int = 20,
               kappamax: int = 20, pairs: str = "dist==kappa", tightest: bool = True) -> list[dict]:
    """The rows of ``tab:theoretical_bound`` checked on instances, with the tightest constants found.

    One row per graph, ``r`` and reading of the family's row (the Cycle row
    has two).  A graph outside the paper's families (no row of the table) has one row of reading
    ``"library"``: the constants of :func:`library_constants`, proved for every ``t`` on that
    graph, checked against its exact counts like a printed row.  Plain JSON data: the verdict in ``"holds"`` (a verdict word)
    for the pair reading ``pairs``, every violated ``(t, kappa)`` with its worst
    pair in ``"violations"``, the tightness (least bound/count), the verdict
    for ``t >= 1`` only and for the other pair reading, and under
    ``"tightest"`` the least ``D`` with the printed ``C`` and ``rho``, with
    ``C = 1``, and the analytic ``D`` valid for all ``t`` (derived here).

    Parameters
    ----------
    graphs : iterable of NetworkGraph or spec strings, optional
        Default :func:`paper_graphs`.
    r : int or sequence of int
    tmax, kappamax : int
    pairs : str
    tightest : bool
        Also compute the tightest constants (the "as printed vs tightest" table).

    Returns
    -------
    list of dict

    Examples
    --------
    >>> rows = table_rows(["cycle:21"], tmax=8, kappamax=8, tightest=False)
    >>> [(row["reading"], row["holds"]) for row in rows]
    [('bound', 'violated'), ('columns', 'violated')]
    >>> v = rows[0]["violations"][0]
    >>> v["count"] > v["bound"]
    True
    """
    gs, rs = _check_selection(graphs, r, tightest)
    within = WalkRange.of(pairs=pairs, tmax=tmax, kappamax=kappamax)
    rows = []
    for g in gs:
        graph_rows = [row for r_req in rs for row in _rows_at(g, int(r_req), within, tightest)]
        if tightest:
            _add_fronts(graph_rows, g, within)
        rows += graph_rows
    return rows


def _check_selection(graphs: Iterable | None, r: int | Sequence[int], tightest: bool) -> tuple[list, list]:
    """The graphs (default :func:`paper_graphs`) and ranges of :func:`table_rows`, checked."""
    gs = paper_graphs() if graphs is None else [as_graph(g) for g in graphs]
    if not gs:
        raise InputError("no graph selected: give at least one graph", culprit="graphs")
    rs = [r] if isinstance(r, (int, np.integer)) and not isinstance(r, bool) else list(r)
    if not rs:
        raise InputError("no range selected: give at least one r", culprit="r")
    for rr in rs:
        low = 1 if tightest else 0
        if isinstance(rr, bool) or not isinstance(rr, (int, np.integer)) or rr < low:
            raise InputError(f"r must be an integer >= {low}, got {rr!r}"
                             + ("" if not tightest else " (the analytic bound of the tightest constants needs "
                                "r >= 1; skip the tightest constants for r = 0)"), culprit="r")
    return gs, rs


def _range_notes(g: NetworkGraph, r_req: int, rr: int, maxd: int, kappamax: int) -> list[str]:
    """What a row must say about its range: ``r`` beyond the largest distance, an edgeless ``G(r)``,
    ``kappa`` beyond the largest distance."""
    notes = []
    if rr != r_req:
        notes.append(f"r = {r_req} acts as r = {rr}: no two nodes are farther apart than {maxd}, "
                     f"so G(r) = G({rr}); everything in this row is computed with r = {rr}")
    if g.n == 1:
        notes.append("a single node: the only walk is the one of length 0 from the node to itself "
                     "(count 1 at t = 0, kappa = 0); there is no walk of length t >= 1")
    elif rr == 0:
        notes.append("G(0) has no edges: the only walks are those of length 0")
    if kappamax > maxd:
        notes.append(f"kappa > {maxd} (the largest distance) has no pair at distance kappa; under "
                     "dist<=kappa those kappa repeat the pairs of kappa = "
                     f"{maxd} against a smaller bound")
    return notes


def _rows_at(g: NetworkGraph, r_req: int, within: WalkRange, tightest: bool) -> list[dict]:
    """The rows of one graph at one requested range: one per reading of the family's row (the library's
    constants for a graph outside the paper's families)."""
    row_def = paper_row(g.family) if g.family in FAMILIES else None
    maxd = max_distance(g)
    # no two nodes are farther apart than maxd: G(r) = G(maxd) for r >= maxd (G(1) for one node)
    rr = min(r_req, max(maxd, 1)) if r_req >= 1 else 0
    notes = _range_notes(g, r_req, rr, maxd, within.kappamax)
    lib = None
    if row_def is None:
        lib = library_constants(g, max(rr, 1))
        readings = {"library": (lib["C"], lib["D"], lib["rho"])}
        notes.append(f"{g.describe()} is not a family of tab:theoretical_bound: no printed row; the row "
                     f"'library' checks the constants the library proves for every t on this graph "
                     f"({lib['method']})")
    else:
        readings = {reading: None for reading in row_def.readings}
    rows = []
    for reading, consts in readings.items():
        C, D, rho = consts if consts is not None else paper_constants_exact(g, reading)
        row, res = _checked_row(g, (r_req, rr), reading, (C, D, rho), row_def, within, notes)
        if tightest and row_def is None:
            _library_tightest(row, res, g, rr, (C, D, rho), within, lib)
        elif tightest:
            _family_tightest(row, res, g, (r_req, rr), (C, D, rho), within)
        rows.append(row)
    return rows


def _checked_row(g: NetworkGraph, ranges: tuple[int, int], reading: str, consts: tuple, row_def: Any,
                 within: WalkRange, notes: list[str]) -> tuple[dict, Any]:
    """One row checked at the requested and effective ranges: the verdict for the pair reading of
    ``within``, for ``t >= 1`` and for the other pair reading; returns the row and the check."""
    r_req, rr = ranges
    C, D, rho = consts
    other = [p for p in PAIR_READINGS if p != within.pairs][0]
    res = check_bound(g, rr, C, D, rho, within)
    res1 = check_bound(g, rr, C, D, rho, within, tmin=min(1, within.tmax))
    oth = check_bound(g, rr, C, D, rho, within, pairs=other)
    sym = row_def.constants(reading) if row_def is not None else (sp.Rational(C), sp.Rational(D), sp.Rational(rho))
    row = {
        "family": g.family, "graph": g.describe(), "n": g.n, "r": r_req, "r_effective": rr,
        "reading": reading,
        "C": float(C), "D": float(D), "rho": float(rho),
        "C_expr": sp.latex(sym[0]), "D_expr": sp.latex(sym[1]), "rho_expr": sp.latex(sym[2]),
        "bound_printed": row_def.printed["Bound"] if row_def is not None else None,
        "row_consistent": row_def.consistent if row_def is not None else None,
        "pairs": within.pairs, "tmax": int(within.tmax), "kappamax": int(within.kappamax),
        "max_distance": max_distance(g),
        "holds": res.verdict,
        "violations": res.violations, "n_violations": len(res.violations),
        "tightness": res.tightness, "tightness_at": res.tightness_at, "n_checked": res.n_checked,
        "holds_t_ge_1": res1.verdict, "n_violations_t_ge_1": len(res1.violations),
        "other_pairs": {"pairs": other, "holds": oth.verdict, "n_violations": len(oth.violations),
                        "first_violation": oth.violations[0] if oth.violations else None},
        "notes": list(notes),
    }
    return row, res


#: Why no ``D`` is needed, or none works, on the instance.
ANY_D = "any D > 0 works: G(r) has no edges, so there is no walk of length t >= 1"
NO_D = "no D works: C < 1 fails at t = 0 (one walk of length 0 from a node to itself)"


def _library_tightest(row: dict, res: Any, g: NetworkGraph, rr: int, consts: tuple, within: WalkRange,
                      lib: dict) -> None:
    """The tightest ``D`` against the library's constants (proved for every ``t`` on this graph)."""
    _C, D, rho = consts
    d_one = smallest_D(g, rr, 1, rho, within)
    row["holds_all_t"] = "violated" if res.verdict == "violated" else "holds"
    row["holds_all_t_reason"] = ("violated on the instance (the proof or its implementation is "
                                 "wrong)" if res.verdict == "violated" else
                                 f"proved for every t on this graph: {lib['method']}")
    row["tightest"] = {
        "D_same_C_rho": _fmt_fraction(d_one), "D_same_C_rho_note": None if d_one is not None else ANY_D,
        "D_C1": _fmt_fraction(d_one), "D_C1_note": None if d_one is not None else ANY_D,
        "analytic": {"C": 1.0, "D": float(D), "rho": float(rho), "C_expr": "1",
                     "D_expr": sp.latex(sp.Rational(D)), "method": lib["method"], "r": rr,
                     "valid": "all t >= 0, this graph"},
        "ratio_printed_over_tightest": None if d_one is None else float(D) / float(d_one),
    }


def _family_tightest(row: dict, res: Any, g: NetworkGraph, ranges: tuple[int, int], consts: tuple,
                     within: WalkRange) -> None:
    """The tightest ``D`` (same ``C`` and ``rho``, and ``C = 1``) and the analytic bound of a family row."""
    r_req, rr = ranges
    C, D, rho = consts
    edgeless = g.n == 1 or rr == 0
    an = analytic_bound(g, rr, rho)
    d_same = smallest_D(g, rr, C, rho, within)
    d_one = smallest_D(g, rr, 1, rho, within)
    implied = implied_for_all_t(g, rr, C, D, rho)
    scope = ("every t, every size" if rr == r_req else
             f"every t on this instance (G({r_req}) = G({rr}) here)")
    row["holds_all_t"] = ("violated" if res.verdict == "violated" else
                          "holds" if implied else "inconclusive")
    row["holds_all_t_reason"] = (
        "violated on the instance" if res.verdict == "violated" else
        f"C >= C_an and D >= D_an of the analytic bound (derived here): {scope}"
        if implied else "not implied by the analytic bound; checked for t <= tmax only")
    row["tightest"] = {
        "D_same_C_rho": _fmt_fraction(d_same),
        "D_same_C_rho_note": None if d_same is not None else (ANY_D if edgeless and float(C) >= 1 else NO_D),
        "D_C1": _fmt_fraction(d_one),
        "D_C1_note": None if d_one is not None else ANY_D,
        "analytic": {"C": float(an.C), "D": float(an.D), "rho": float(rho),
                     "C_expr": sp.latex(sp.nsimplify(an.C)), "D_expr": sp.latex(an.D),
                     "method": an.method, "r": rr,
                     "valid": "all t >= 0, every size of the family" if rr == r_req else
                     f"all t >= 0, every size of the family at range {rr}, and this "
                     f"instance at range {r_req} (G({r_req}) = G({rr}) here)"},
        "ratio_printed_over_tightest": None if d_same is None else float(D) / float(d_same),
    }


def _add_fronts(rows: list[dict], g: NetworkGraph, within: WalkRange) -> None:
    """The Pareto front of the tightest constants (:func:`tightest_constants`), once per effective range."""
    done: dict = {}
    for row in rows:
        if "tightest" not in row or "front" in row["tightest"]:
            continue
        rr = row["r_effective"]
        if rr not in done:
            done[rr] = tightest_constants(g, rr, within)
        tc = done[rr]
        row["tightest"]["front"] = [[float(c), float(d), float(q)] for c, d, q in tc.front]
        row["tightest"]["best"] = None if tc.best is None else [float(x) for x in tc.best]
        if tc.best is None:
            row["tightest"]["best_note"] = ("C = 1 and any D > 0: G(r) has no edges, so no walk of "
                                            "length t >= 1 exists" if tc.spectral_radius == 0 else
                                            "no point of the front could be certified")
        row["tightest"]["spectral_radius"] = tc.spectral_radius
        row["tightest"]["certified"] = tc.certified


def _g4(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return f"{x:.4g}"


def _witness(v: dict | None) -> str:
    if not v:
        return "-"
    return f"t={v['t']}, kappa={v['kappa']}, {v['i']}->{v['j']}: {v['count']} > {v['bound']:.3g}"


def _check_table(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    head = ["graph", "n", "r", "reading", "C", "D", "rho", "verdict", "violated (t,kappa)", "worst violation",
            "tightness", "verdict t>=1", "verdict dist<=kappa"]
    body = []
    for row in rows:
        body.append([row["graph"], str(row["n"]), str(row["r"]), row["reading"], _g4(row["C"]), _g4(row["D"]),
                     _g4(row["rho"]), row["holds"], str(row["n_violations"]),
                     _witness(max(row["violations"], key=lambda v: v["count"] / v["bound"], default=None)),
                     _g4(row["tightness"]), row["holds_t_ge_1"],
                     row["other_pairs"]["holds"] if row["other_pairs"]["pairs"] == "dist<=kappa" else row["holds"]])
    return head, body


def _compare_table(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    head = ["graph", "reading", "rho", "C printed", "D printed", "D* (same C, rho)", "D* (C=1)",
            "analytic C", "analytic D (all t)", "printed D / D*", "all t"]
    body = []
    for row in rows:
        tt = row.get("tightest")
        if not tt:
            continue
        body.append([row["graph"], row["reading"], _g4(row["rho"]), _g4(row["C"]), _g4(row["D"]),
                     _g4(tt["D_same_C_rho"]) if tt["D_same_C_rho"] is not None else
                     ("any D > 0" if str(tt.get("D_same_C_rho_note", "")).startswith("any") else "none (C<1)"),
                     _g4(tt["D_C1"]) if tt["D_C1"] is not None else "any D > 0", _g4(tt["analytic"]["C"]), _g4(tt["analytic"]["D"]),
                     _g4(tt["ratio_printed_over_tightest"]), row.get("holds_all_t", "-")])
    return head, body


def format_table(rows: list[dict], fmt: str = "markdown", *, command: str | None = None) -> str:
    """Render :func:`table_rows` as ``"markdown"``, ``"latex"``, ``"csv"`` or ``"json"``.

    Text formats hold two tables: the check of each row as printed, and "as
    printed vs tightest found" (when the rows carry ``"tightest"``).

    Examples
    --------
    >>> rows = table_rows(["line:9"], tmax=4, kappamax=4, tightest=False)
    >>> print(format_table(rows, "csv").splitlines()[0][:20])
    graph,n,r,reading,C,
    """
    import csv
    import io
    import json

    fmt = str(fmt).lower()
    if fmt == "json":
        return json.dumps({"rows": rows, "command": command, "version": __version__}, indent=2)
    tables = [_check_table(rows)]
    if any("tightest" in row for row in rows):
        tables.append(_compare_table(rows))
    notes, seen = [], set()
    for row in rows:
        for note in row.get("notes", ()):
            key = (row["graph"], row["r"], note)
            if key not in seen:
                seen.add(key)
                notes.append([row["graph"], str(row["r"]), note])
    if notes and fmt == "csv":
        tables.append((["graph", "r", "note"], notes))
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        for k, (head, body) in enumerate(tables):
            if k:
                buf.write("\n")
            w.writerow(head)
            w.writerows(body)
        return buf.getvalue()
    if fmt == "markdown":
        out = []
        for head, body in tables:
            out.append("| " + " | ".join(head) + " |")
            out.append("|" + "|".join("---" for _ in head) + "|")
            out += ["| " + " | ".join(c.replace("|", "\\|") for c in line) + " |" for line in body]
            out.append("")
        if notes:
            out += ["Notes:", ""] + [f"- {g}, r = {r_}: {note}" for g, r_, note in notes] + [""]
        return "\n".join(out)
    if fmt == "latex":              # the library's one LaTeX style (booktabs, math in math mode)
        out = []
        for head, body in tables:
            out += [booktabs_table([math_text(h) if h else h for h in head], body, header_math=True), ""]
        out += [f"% note: {g}, r = {r_}: {note}" for g, r_, note in notes]
        return "\n".join(out)
    raise InputError(f"format must be latex, markdown, csv or json, got {fmt!r}", culprit="format")

__all__ = ["paper_graphs", "table_rows", "format_table", "library_constants", "LIBRARY_RHO"]
