"""The figure ``fig: relative performance gap with kappa and r`` (Section V-A), recomputed.

For each paper graph (:func:`netlqr_theory.examples.paper_system`) Algorithm 1
runs ``T = 4000`` steps with ``eta = 0.001`` from ``K(0) = 0`` and the relative
cost error ``(C(K(T)) - C(K*)) / C(K*)`` is reported

* against ``kappa in {2, 3, 5, 10, 20}`` with ``r`` maximal (the diameter:
  no truncation of the controller), the left panel, and
* against ``r in {2, 3, 5, 10, 20}`` with ``kappa`` maximal (exact gradients:
  plain projected gradient descent), the right panel.

The estimator of the left panel is a parameter: ``"localized"`` (default; the
exact truncated gradient of ``lem:gradient_approximation``) or the paper's
``"surrogate"`` (exact gradient plus Gaussian error).  Values at or beyond the
diameter are the untruncated computation and are drawn hollow.

Per graph and panel, the decay rate ``gamma`` is fitted by least squares to
``log rel_gap = a + x log gamma`` over the points with ``x`` below the diameter
(``x = kappa + 1`` or ``r``; the exponents of ``result:performance of C(K(T))``)
and compared with the theory's ``rho`` (the walk table, ``tab:theoretical_bound``)
and with the measured SED rates of ``K*`` and of ``grad C(K(0))``
(:func:`netlqr_theory.sed.controller_sed` profiles, fitted over the distances whose
block norms are above roundoff, :data:`RESOLVED`).

Any system can be drawn: a graph of :data:`GRAPHS` is the paper's system on it
(:func:`~netlqr_theory.examples.paper_system`, sizes by ``sizes``), and every
other name is a sweep system string: ``example:KIND[:N]`` or a spec file
(JSON or NPZ, :mod:`netlqr_theory.spec`; its own ``K0``, ``sigma0`` and
graph, which must be connected).  Graphs outside the paper's families have
no row of ``tab:theoretical_bound``: their fit reports no table ``rho``.

Runs go through :mod:`netlqr_theory.sweep` (parallel, optionally resumable
with a database).  :func:`plot` draws the panels (``ax=None``: a new figure;
it returns the ``Figure`` and writes nothing).  ``netlqr figure gap`` writes
the files, each carrying :func:`figure_provenance`: the CSV files a leading
``# provenance: {...}`` line, the PNG a ``provenance`` text chunk and the PDF
its ``Subject`` (both the same JSON).  Its default prefix is ``netlqr_gap`` in
the working directory; an existing file tracked by git (the committed
``docs/figures/gap_figure.*``) is not overwritten without ``--force``.

Examples
--------
>>> rows = gap_rows(graphs=["line"], sweeps=["r"], values=[2, 3], T=20, sizes={"line": 9}, progress=False)
>>> [(r["r"], r["kappa"], r["status"]) for r in rows]
[(2, 8, 'completed'), (3, 8, 'completed')]
>>> bool(rows[0]["rel_gap"] > rows[1]["rel_gap"] > 0)
True
"""
from __future__ import annotations

import csv
import math
import os
import tempfile
from typing import Any, Sequence

import numpy as np

from ._output import figure_axes
from .errors import InputError
from .examples import KINDS, PAPER_PARAMETERS

GRAPHS = tuple(KINDS)
SWEEPS = ("kappa", "r")
#: The paper's ``kappa`` list (Section V-A; its ``r`` list is the same): the values of both sweeps.
VALUES = tuple(PAPER_PARAMETERS["kappa_values"])
#: Columns of the figure's CSV / JSON rows.
ROW_FIELDS = ("graph", "sweep", "kappa", "r", "rel_gap", "final_cost", "optimal_cost", "initial_cost",
              "diameter", "truncated", "estimator", "T", "eta", "status", "iterations", "max_spectral_radius",
              "max_estimator_error", "wall_time", "key", "floor_gap")
FIT_FIELDS = ("graph", "sweep", "rate", "points", "r_squared", "first_rate", "excess_rates", "theory_rho",
              "theory_source",
              "sed_rate_K_star", "sed_rate_grad_C0", "exponent", "floor_gap")
#: ``record_rho`` of the figure's runs (:func:`netlqr_theory.algorithm.run_algorithm`): ``rho(A - B K(t))``
#: every 100th iterate, the last one, and wherever it is free (below full range every iterate);
#: ``max_spectral_radius`` is the largest recorded.  At full range (the ``r`` sweep) ``rho`` is a step's
#: only eigenvalue problem; stability is proved at every iterate either way.
RECORD_RHO = 100
#: Default output prefix (in the working directory; never a committed figure).
DEFAULT_PREFIX = "netlqr_gap"
#: Suffixes of the files ``netlqr figure gap`` writes after ``PREFIX``.
SUFFIXES = (".png", ".pdf", ".csv", "_fits.csv")
#: Points within this factor of the untruncated run's gap are at the finite-T floor and not fitted.
FLOOR_FACTOR = 10.0


def _system_name(graph: str, sizes: dict | None) -> str:
    """The sweep system string of a figure graph: a paper family (sized by ``sizes``), else the
    name itself (``example:KIND[:N]`` or a spec file, see :func:`netlqr_theory.sweep.load_run_system`)."""
    if graph in GRAPHS:
        n = (sizes or {}).get(graph)
        return f"example:{graph}" if n is None else f"example:{graph}:{int(n)}"
    return graph if graph.startswith("example:") else os.path.abspath(graph)


def _check_graph(graph: Any, sizes: dict | None, options: dict) -> None:
    """Refuse a figure graph that names no system, or whose graph has no diameter (disconnected)."""
    from . import sweep as sw

    if not isinstance(graph, str) or not graph.strip():
        raise InputError(f"a figure graph must be a name ({', '.join(GRAPHS)}), example:KIND[:N] or a spec file, "
                         f"got {graph!r}", culprit="--graphs")
    if graph not in GRAPHS and not graph.startswith("example:") and not os.path.exists(graph):
        raise InputError(f"unknown graph {graph!r}: choose from {', '.join(GRAPHS)}, example:KIND[:N] or a spec "
                         f"file (JSON or NPZ; no such file)", culprit="--graphs")
    if sizes and graph in sizes and graph not in GRAPHS:
        raise InputError(f"a size applies to the paper's graphs ({', '.join(GRAPHS)}), not to {graph!r}",
                         culprit="--size")
    try:
        system = sw.load_run_system(_system_name(graph, sizes), options)
    except InputError as exc:
        raise InputError(f"--graphs {graph}: {exc.message}", culprit="--graphs") from None
    if not math.isfinite(system.graph.diameter):
        raise InputError(f"--graphs {graph}: the graph is disconnected (no diameter); the figure's ranges run up "
                         f"to the diameter, so it needs a connected graph", culprit="--graphs")


def figure_provenance(graphs: Sequence[str], sizes: dict | None = None, options: dict | None = None, *,
                      command: str | None = None) -> dict:
    """:func:`netlqr_theory.provenance.provenance` of a figure over ``graphs``.

    ``systems`` lists each graph with the SHA-256 of what it ran: the bytes of a spec file (as
    ``sha256sum``), else the canonical system (:func:`~netlqr_theory.provenance.system_sha256`).
    ``spec_sha256`` is that hash when the figure has one system, else the SHA-256 of the
    ``systems`` list's canonical JSON.
    """
    import hashlib
    import json

    from . import sweep as sw
    from .provenance import file_sha256, provenance, system_sha256

    systems = []
    for g in graphs:
        name = _system_name(g, sizes)
        if name.startswith("example:"):
            systems.append({"graph": g, "system": name,
                            "spec_sha256": system_sha256(sw.load_run_system(name, options or {}))})
        else:
            systems.append({"graph": g, "system": name, "spec_sha256": file_sha256(name)})
    rec = provenance(command=command)
    rec["spec_sha256"] = (systems[0]["spec_sha256"] if len(systems) == 1 else
                          hashlib.sha256(json.dumps(systems, sort_keys=True, separators=(",", ":"))
                                         .encode()).hexdigest())
    rec["systems"] = systems
    return rec


def _configs(graphs, sweeps, values, T, eta, estimator, sizes, options):
    from . import sweep as sw

    out = []
    for g in graphs:
        spec = _system_name(g, sizes)
        system = sw.load_run_system(spec, options)
        diam = float(system.graph.diameter)
        for s in sweeps:
            for v in values:
                if s == "kappa":
                    # beyond the diameter the localized gradient is exact (one run); the
                    # surrogate's noise still scales with rho^(kappa+1), so kappa is kept
                    kappa = float(v) if estimator == "surrogate" else min(float(v), diam)
                    r, est = diam, estimator
                else:
                    kappa, r, est = diam, min(float(v), diam), "localized"
                cfg = sw.RunConfig(spec, kappa, r, float(eta), int(T), est, 0, dict(options))
                out.append((g, s, int(v), diam, cfg))
    return out


def _cost_estimate(cfg) -> float:
    """Relative work of a run: ``T d^3``, doubled for a truncated kappa, tiny on the modal path."""
    from .algorithm import modal_structure
    from .sweep import load_run_system

    system = load_run_system(cfg.system, cfg.options)
    if cfg.estimator == "localized" and modal_structure(system, system.K0, cfg.kappa, cfg.r) is not None:
        return cfg.T * system.n
    truncated = not system.graph.within(cfg.kappa).all()
    return cfg.T * system.d_x ** 3 * (2.0 if truncated else 1.0)


def gap_rows(*, graphs: Sequence[str] = GRAPHS, sweeps: Sequence[str] = SWEEPS, values: Sequence[int] = VALUES,
             kappas: Sequence[int] | None = None, rs: Sequence[int] | None = None, T: int = PAPER_PARAMETERS["T"],
             eta: float = PAPER_PARAMETERS["eta"], estimator: str = "localized", sizes: dict | None = None,
             options: dict | None = None, jobs: int = 1, database: str | None = None,
             scheduler: Any = None, progress: bool = True) -> list[dict]:
    """Run (or read back) the figure's runs and return one row per (graph, sweep, value).

    Parameters
    ----------
    graphs : names
        Paper graphs (``"line"``, ``"cycle"``, ``"tree"``, ``"grid"``), ``example:KIND[:N]`` strings
        or spec files (a connected graph each); a row's ``graph`` is the name as given.
    sweeps : subset of ``("kappa", "r")``
    values : ints
        The ``kappa`` and ``r`` values (default ``2, 3, 5, 10, 20``);
        ``kappas`` / ``rs`` override them per sweep.
    T, eta : the paper's (:data:`netlqr_theory.examples.PAPER_PARAMETERS`, ``4000`` and ``0.001``) by default.
    estimator : {"localized", "surrogate"}
        Estimator of the ``kappa`` sweep (the ``r`` sweep uses exact gradients).
    sizes : dict, optional
        Size overrides per graph (as in :func:`~netlqr_theory.examples.paper_system`).
    options : dict, optional
        Sweep options (for example ``{"noise_rho": 0.5}`` for the surrogate); ``record_rho`` defaults
        to :data:`RECORD_RHO`.
    jobs, scheduler : parallelism (see :func:`netlqr_theory.sweep.run_sweep`).
    database : str, optional
        SQLite file to keep (and resume) the runs; a temporary one otherwise.

    Returns
    -------
    list of dict with the keys :data:`ROW_FIELDS`.

    Raises
    ------
    InputError
        Unknown graph, sweep or estimator; bad values.
    """
    from . import sweep as sw

    options = dict(options or {})
    options.setdefault("record_rho", RECORD_RHO)
    for g in graphs:
        _check_graph(g, sizes, options)
    for s in sweeps:
        if s not in SWEEPS:
            raise InputError(f"unknown sweep {s!r}: choose kappa or r", culprit="--sweep")
    if estimator not in ("localized", "surrogate"):
        raise InputError(f"the figure's kappa sweep uses 'localized' or 'surrogate', got {estimator!r}",
                         culprit="--estimator")
    for v in list(values) + list(kappas or []) + list(rs or []):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"kappa and r values must be non-negative integers, got {v!r}", culprit="values")
    items = []
    for s in sweeps:
        vals = (kappas if s == "kappa" else rs) or values
        items += _configs(graphs, [s], vals, T, eta, estimator, sizes, options)
    # the untruncated run (kappa = r = diameter) of each graph: its gap is the finite-T transient
    # (the epsilon of result:performance of C(K(T))), the floor under every truncated point
    floors = {}
    for g in graphs:
        for *_, cfg in _configs([g], ["r"], [10 ** 9], T, eta, estimator, sizes, options):
            floors[g] = cfg
    configs = list({c.key: c for c in [c for *_, c in items] + list(floors.values())}.values())
    configs.sort(key=lambda c: -_cost_estimate(c))        # longest first: better balance across workers
    tmp = None
    if database is None:
        tmp = tempfile.TemporaryDirectory(prefix="netlqr-gap-")
        database = os.path.join(tmp.name, "gap.sqlite")
    try:
        res = sw.run_sweep(configs, database=database, jobs=jobs, scheduler=scheduler, progress=progress)
    finally:
        if tmp is not None:
            tmp.cleanup()
    by_key = {r["key"]: r for r in res.rows}
    out = []
    for g, s, v, diam, cfg in items:
        row = by_key[cfg.key]
        floor = by_key[floors[g].key]
        kappa = v if s == "kappa" else int(diam)
        r = int(diam) if s == "kappa" else v
        out.append({
            "graph": g, "sweep": s, "kappa": kappa, "r": r, "rel_gap": row["rel_gap"],
            "final_cost": row["final_cost"], "optimal_cost": row["optimal_cost"],
            "initial_cost": row["initial_cost"], "diameter": int(diam), "truncated": bool(v < diam),
            "estimator": row["estimator"], "T": row["T"], "eta": row["eta"], "status": row["status"],
            "iterations": row["iterations"], "max_spectral_radius": row["max_spectral_radius"],
            "max_estimator_error": row["max_estimator_error"], "wall_time": row["wall_time"], "key": row["key"],
            "floor_gap": floor["rel_gap"],
        })
    return out


#: Block norms below this fraction of the largest are at roundoff level and left out of the SED rates.
RESOLVED = 1e-10


def _resolved_rate(fit) -> float | None:
    """Envelope rate of an SED profile over the distances whose block norms are above roundoff."""
    from .sed import envelope_fit

    d = np.array(fit.profile.distance, float)
    m = np.array(fit.profile.max_norm, float)
    keep = m > RESOLVED * m.max() if m.size and m.max() > 0 else np.zeros(0, bool)
    if keep.sum() < 2:
        return None
    _, gamma, interior = envelope_fit(d[keep], m[keep])
    return float(gamma) if interior else None


def _sed_rates(graph: str, sizes: dict | None, options: dict | None) -> tuple[float | None, float | None]:
    from . import lqr
    from .sed import controller_sed
    from .sweep import load_run_system

    system = load_run_system(_system_name(graph, sizes), options or {})
    opt = lqr.optimal_controller(system)
    fk = controller_sed(system, opt.K, evaluation=opt.evaluation)["K"]
    fg = controller_sed(system, system.K0)["grad_C"]
    return _resolved_rate(fk), _resolved_rate(fg)


def fit_decay(rows: Sequence[dict], *, sizes: dict | None = None, options: dict | None = None,
              with_sed: bool = True) -> list[dict]:
    """Fitted decay rate per (graph, sweep), compared with the theory's ``rho``.

    The fit is least squares of ``log rel_gap`` on ``x`` (``kappa + 1`` for the
    ``kappa`` sweep, ``r`` for the ``r`` sweep) over the completed, truncated
    points whose gap exceeds :data:`FLOOR_FACTOR` times the untruncated run's
    gap (``floor_gap``, the finite-``T`` transient); ``rate = exp(slope)``.
    ``rate`` is ``None`` with fewer than two such points.  ``first_rate`` is the
    rate between the first two fitted points (the decay is not always a
    straight line); ``excess_rates`` lists the per-unit rates of
    ``rel_gap - floor_gap`` between successive points with ``rel_gap > 2 floor_gap``.

    Examples
    --------
    >>> rows = [{"graph": "line", "sweep": "r", "r": r, "kappa": 98, "rel_gap": 3 * 0.5 ** r,
    ...          "truncated": True, "status": "completed"} for r in (2, 3, 5)]
    >>> fit = fit_decay(rows, with_sed=False)[0]
    >>> round(fit["rate"], 12), fit["points"], fit["exponent"]
    (0.5, 3, 'r')
    """
    from .algorithm import family_rho
    from .sweep import load_run_system

    out = []
    keys = list(dict.fromkeys((r["graph"], r["sweep"]) for r in rows))
    sed_cache: dict = {}
    for g, s in keys:
        sel = [r for r in rows if r["graph"] == g and r["sweep"] == s]
        floor = next((r.get("floor_gap") for r in sel if r.get("floor_gap") is not None), None)
        cut = FLOOR_FACTOR * floor if floor is not None and floor > 0 else 0.0
        pts = [r for r in sel if r.get("truncated", True) and r.get("status") == "completed"
               and r.get("rel_gap") is not None and r["rel_gap"] > cut]
        pts.sort(key=lambda r: r[s])
        x = np.array([(r["kappa"] + 1) if s == "kappa" else r["r"] for r in pts], float)
        y = np.log(np.array([r["rel_gap"] for r in pts], float)) if pts else np.zeros(0)
        rate = r2 = first = None
        if len(pts) >= 2 and np.ptp(x) > 0:
            slope, icpt = np.polyfit(x, y, 1)
            rate = float(np.exp(slope))
            first = float(np.exp((y[1] - y[0]) / (x[1] - x[0]))) if x[1] > x[0] else None
            resid = y - (slope * x + icpt)
            ss = float(((y - y.mean()) ** 2).sum())
            r2 = float(1 - (resid ** 2).sum() / ss) if ss > 0 else 1.0
        rho = None
        try:
            rho = family_rho(load_run_system(_system_name(g, sizes), options or {}))
        except InputError:
            rho = None
        sk = sg = None
        if with_sed:
            if g not in sed_cache:
                sed_cache[g] = _sed_rates(g, sizes, options)
            sk, sg = sed_cache[g]
        # successive rates of the excess over the floor, where the excess is resolved (gap > 2 floor)
        res = [r for r in sel if r.get("truncated", True) and r.get("status") == "completed"
               and r.get("rel_gap") is not None and r["rel_gap"] > 2 * (floor or 0.0)]
        res.sort(key=lambda r: r[s])
        steps = []
        for a, b in zip(res, res[1:]):
            xa = (a["kappa"] + 1) if s == "kappa" else a["r"]
            xb = (b["kappa"] + 1) if s == "kappa" else b["r"]
            ea, eb = a["rel_gap"] - (floor or 0.0), b["rel_gap"] - (floor or 0.0)
            if xb > xa and ea > 0 and eb > 0:
                steps.append(f"{a[s]}-{b[s]}:{(eb / ea) ** (1.0 / (xb - xa)):.3g}")
        out.append({"graph": g, "sweep": s, "rate": rate, "points": len(pts), "r_squared": r2, "first_rate": first,
                    "excess_rates": "; ".join(steps),
                    "floor_gap": floor, "theory_rho": rho,
                    "theory_source": ("tab:theoretical_bound (walk table) rho of the family" if rho is not None
                                      else "none: the graph is not a family of tab:theoretical_bound"),
                    "sed_rate_K_star": sk, "sed_rate_grad_C0": sg,
                    "exponent": "kappa+1" if s == "kappa" else "r"})
    return out


def csv_text(rows: Sequence[dict], fields: Sequence[str] = ROW_FIELDS, *, provenance: dict | None = None) -> str:
    """Rows (the figure's data) as CSV text, after a ``# provenance: {json}`` line when ``provenance``
    is given (skip it with ``comment="#"`` in pandas)."""
    import io
    import json

    out = io.StringIO()
    if provenance is not None:
        out.write("# provenance: " + json.dumps(provenance, sort_keys=True) + "\n")
    w = csv.DictWriter(out, fieldnames=list(fields), lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in fields})
    return out.getvalue()


_COLORS = {"line": "tab:blue", "cycle": "tab:orange", "tree": "tab:green", "grid": "tab:red"}
_MARKERS = {"line": "o", "cycle": "s", "tree": "^", "grid": "D"}
_MORE_COLORS = ("tab:purple", "tab:brown", "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def _styles(names: Sequence[str]) -> tuple[dict, dict]:
    """A colour and a marker per graph: the paper's four first, then a cycle for the others."""
    colors, markers = dict(_COLORS), dict(_MARKERS)
    for k, g in enumerate(g for g in names if g not in _COLORS):
        colors[g] = _MORE_COLORS[k % len(_MORE_COLORS)]
        markers[g] = "PXv<>ph"[k % 7]
    return colors, markers


def _panel(ax: Any, rows: Sequence[dict], fitmap: dict, s: str, names: Sequence[str], styles: tuple) -> None:
    """One sweep's panel: the gap of each graph against ``kappa`` or ``r``."""
    colors, markers = styles
    for g in names:
        pts = [r for r in rows if r["graph"] == g and r["sweep"] == s and r["rel_gap"] is not None
               and r["rel_gap"] > 0]
        if not pts:
            continue
        xs = [r[s] for r in pts]
        ys = [r["rel_gap"] for r in pts]
        f = fitmap.get((g, s))
        lab = g
        if f and f["rate"] is not None:
            th = f", table rho {f['theory_rho']:.2f}" if f.get("theory_rho") else ""
            lab = f"{g}: fitted rate {f['rate']:.3g} ({f['points']} points{th})"
        ax.semilogy(xs, ys, "-", color=colors[g], lw=1.2, label=lab)
        fl = pts[0].get("floor_gap")
        if fl is not None and fl > 0:
            ax.axhline(fl, color=colors[g], lw=0.8, ls=":", alpha=0.8)
        for r, x, y in zip(pts, xs, ys):
            if r["status"] != "completed":       # stopped early: the gap of the last stabilizing iterate
                ax.semilogy([x], [y], "x", color=colors[g], ms=9, mew=2)
                continue
            ax.semilogy([x], [y], markers[g], color=colors[g], ms=6, mfc=colors[g] if r["truncated"] else "white")
    ax.set_xlabel(r"communication range $\kappa$ ($r$ maximal)" if s == "kappa"
                  else r"control range $r$ ($\kappa$ maximal)")
    ax.set_ylabel(r"$(C(K(T)) - C(K^*)) / C(K^*)$")
    ax.set_xticks(sorted({r[s] for r in rows if r["sweep"] == s}))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="best")
    est = {r["estimator"] for r in rows if r["sweep"] == s}
    T = {r["T"] for r in rows}
    eta = {r["eta"] for r in rows}
    ax.set_title(f"{'kappa' if s == 'kappa' else 'r'} sweep, estimator {', '.join(sorted(est))}, "
                 f"T={', '.join(map(str, sorted(T)))}, eta={', '.join(f'{e:g}' for e in sorted(eta))}",
                 fontsize=8.5)


def plot(rows: Sequence[dict], fits: Sequence[dict] = (), *, ax: Any = None, command: str | None = None) -> Any:
    """Semilog panels of the relative gap, one per sweep present in ``rows``; returns the
    :class:`matplotlib.figure.Figure`.

    ``ax``: the Axes to draw into, one per sweep (matplotlib's convention), or ``None`` for a new
    figure (made without pyplot: no backend is selected).  ``command`` is printed at the foot of a
    new figure.  Nothing is written: ``netlqr figure gap`` saves the figure with its provenance.

    >>> rows = gap_rows(graphs=["line"], sweeps=["r"], values=[2, 3], T=10, sizes={"line": 9}, progress=False)
    >>> fig = plot(rows)
    >>> [a.get_yscale() for a in fig.axes]
    ['log']
    """
    sweeps = [s for s in SWEEPS if any(r["sweep"] == s for r in rows)]
    fig, axes, own = figure_axes(ax, len(sweeps), (5.6 * len(sweeps), 4.4))
    names = list(dict.fromkeys(r["graph"] for r in rows))
    fitmap = {(f["graph"], f["sweep"]): f for f in fits}
    styles = _styles(names)
    for a, s in zip(axes, sweeps):
        _panel(a, rows, fitmap, s, names, styles)
    if own:
        fig.suptitle("Relative performance gap of Algorithm 1 (hollow: range at or beyond the diameter; "
                     "x: destabilized; dotted: the untruncated run's gap at T)", fontsize=9)
        if command:
            fig.text(0.01, 0.005, command, fontsize=6, color="0.4", family="monospace")
        fig.tight_layout(rect=(0, 0.03, 1, 0.95))
    return fig


def make_figure(*, command: str | None = None, with_sed: bool = True, plot_figure: bool = True,
                **kwargs: Any) -> dict:
    """The figure's rows (:func:`gap_rows`, which takes the keyword arguments), their fits
    (:func:`fit_decay`), the provenance (:func:`figure_provenance`) and the drawn figure.

    Nothing is written: ``netlqr figure gap`` writes ``PREFIX.png``, ``PREFIX.pdf``, ``PREFIX.csv``
    and ``PREFIX_fits.csv`` (:func:`csv_text`), each with the provenance.

    Returns
    -------
    dict with ``rows``, ``fits``, ``provenance`` and ``figure`` (``None`` without ``plot_figure``).
    """
    rows = gap_rows(**kwargs)
    fits = fit_decay(rows, sizes=kwargs.get("sizes"), options=kwargs.get("options"), with_sed=with_sed)
    prov = figure_provenance(kwargs.get("graphs", GRAPHS), kwargs.get("sizes"), kwargs.get("options"),
                             command=command)
    fig = plot(rows, fits, command=prov["command"]) if plot_figure and rows else None
    return {"rows": rows, "fits": fits, "provenance": prov, "figure": fig}


__all__ = ["GRAPHS", "SWEEPS", "VALUES", "ROW_FIELDS", "FIT_FIELDS", "DEFAULT_PREFIX", "SUFFIXES", "gap_rows",
           "fit_decay", "plot", "csv_text", "make_figure", "figure_provenance"]
