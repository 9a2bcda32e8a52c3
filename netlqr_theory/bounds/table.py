"""The paper-ready table of the theorem's constants (``netlqr table bounds``).

One row per system: the bound, then its empirical counterpart beside it.
Columns are listed in :data:`TABLE_COLUMNS` as ``(key, header, description)``.
"""
from __future__ import annotations

import csv
import io
import json
import math
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .. import lqr
from ..errors import InputError
from ..examples import PAPER_PARAMETERS
from ..latex import booktabs_table
from ..system import NetworkedSystem
from .constants import oracle_kappa_min, theorem_constants
from .empirical import empirical_smoothness, final_gap, largest_descent_step
from .primitives import primitives

#: (key, header, description)
TABLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("system", "system", "system name"),
    ("n", "n", "agents"),
    ("sigma0", "sigma0", "policy noise"),
    ("C0", "C(K0)", "initial cost"),
    ("C_star", "C(K*)", "optimal cost"),
    ("L_bar_as_printed", "L-bar (printed)", "equ:bar L, sigma_n = largest eigenvalue"),
    ("L_bar_natural", "L-bar (1/sigma_1(Q))", "equ:bar L with 1/sigma_1(Q) (derived here)"),
    ("L_empirical", "max Hessian", "largest restricted Hessian norm observed in S_C(K0) (lower bound on L)"),
    ("step_as_printed", "eta-bound (printed)", "min of the six terms, as printed"),
    ("binding_as_printed", "binds (printed)", "binding term, as printed"),
    ("step_derived", "eta-bound (derived)", "min of the six terms, derived here"),
    ("binding_derived", "binds (derived)", "binding term, derived here"),
    ("step_kappa_free", "ED-free bound", "min(xi_perturbation, convergence, 1/L-bar, 1), derived"),
    ("step_oracle", "eta-bound (oracle)", "derived, exact gradient error for the ED bound"),
    ("largest_descent_step", "largest descent step", "first eta with C(K0 - eta P grad) >= C(K0)"),
    ("eta_paper", "eta", "the step size compared (default the paper's 0.001)"),
    ("kappa_lower_limit", "kappa lower limit", "condition:kappa low limit, as printed"),
    ("ed_source", "ED source", "where C and rho come from: table, walks, fitted or given (docs/theory/exponential_decay.md)"),
    ("ed_C", "ED C", "the ED constant C (fitted at K0 unless given)"),
    ("ed_rho", "ED rho", "the ED rate rho"),
    ("kappa_oracle", "kappa (oracle)", "smallest kappa of the paper's list, kappa and the largest distance with "
                                       "varpi_0 > 0 for the exact gradient error"),
    ("T_min", "T_min", "condition:T condition at eta, epsilon (default 1e-3 C(K*))"),
    ("T_paper", "T", "the number of steps compared (default the paper's 4000)"),
    ("transient_rel", "transient at T / C*", "(1 - eta mu^2 sigma_1(R)/||Xi*||)^T (C(K0) - C*) / C(K*)"),
    ("gap_bound_rel", "gap bound / C*", "result:performance of C(K(T)) / C(K*) (ED bound)"),
    ("gap_bound_oracle_rel", "gap bound (oracle) / C*", "same with the exact gradient errors"),
    ("gap_actual_rel", "actual gap / C*", "(C(K(T)) - C*) / C* of exact projected gradient descent, paper's eta, T"),
)


def bounds_table(systems: Iterable[NetworkedSystem], *, r: int = 2, kappa: int = 2,
                 eta: float | None = None, T: int | None = None, final_gap_T: int | None = None,
                 final_gap_r: float | None = None, certify: bool = True, empirical: bool = True,
                 epsilon: float | None = None, ed_constants: str = "auto", ed_C: float | None = None,
                 ed_rho: float | None = None,
                 progress: Callable[[str], None] | None = None) -> list[dict]:
    """One row of :data:`TABLE_COLUMNS` per system (plain JSON data; ``None`` = not finite/not computed,
    with the reason in ``notes``).

    Parameters
    ----------
    systems : iterable of NetworkedSystem
    r, kappa : int
        Ranges at which the constants are evaluated (default 2, the paper's smallest).
    eta, T : optional
        Step size and number of steps compared (default the paper's 0.001 and 4000).
    epsilon, ed_constants, ed_C, ed_rho : optional
        As in :class:`~netlqr_theory.bounds.settings.BoundsSettings` (validated by it); the ED source is
        resolved per system (``auto``: given, else the table for a paper family, else walks).
    final_gap_T : int, optional
        Run exact projected gradient descent for this many steps (``None``: skip) at
        ``final_gap_r`` (default the diameter) to fill ``gap_actual_rel``.
    certify, empirical : bool
        Certify the primitives; compute the empirical smoothness and descent step.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> rows = bounds_table([paper_system("line", n=5)], r=1, kappa=1, certify=False)
    >>> rows[0]["binding_as_printed"], rows[0]["step_as_printed"] <= 0
    ('K2_stabilizing', True)
    """
    from .ed_sources import resolve_ed, resolve_source
    from .settings import BoundsSettings

    st = BoundsSettings(kappa=kappa, r=r, eta=PAPER_PARAMETERS["eta"] if eta is None else eta,
                        T=PAPER_PARAMETERS["T"] if T is None else T, epsilon=epsilon, ed_constants=ed_constants,
                        ed_C=ed_C, ed_rho=ed_rho)
    systems = list(systems)
    for system in systems:                       # refuse an inapplicable source before any work
        resolve_source(system, st.ed_constants)
    eta, T, r, kappa = st.eta, st.T, st.r, st.kappa
    say = progress or (lambda m: None)
    rows = []
    for system in systems:
        name = system.name or system.graph.describe()
        say(f"table bounds: {name}")
        opt = lqr.optimal_controller(system)
        ev0 = lqr.evaluate(system, system.K0)
        p = primitives(system, system.K0, r=r, optimal=opt, evaluation=ev0, certify=certify)
        from .section import largest_distance

        dmax = largest_distance(system)
        fit_k = sorted({k for k in PAPER_PARAMETERS["kappa_values"] if k < max(dmax, 1)}
                       | {min(kappa, max(dmax - 1, 0))})
        res = resolve_ed(system, system.K0, r=r, settings=st, evaluation=ev0, fit_kappas=fit_k or None)
        ed = res.ed
        tc = theorem_constants(system, system.K0, r=r, kappa=kappa, ed=ed, eta=eta, epsilon=st.epsilon, optimal=opt,
                               prims=p)
        notes: dict[str, str] = {}

        def val(key, num):
            v = num.value if hasattr(num, "value") else num
            if v is None or not math.isfinite(v):
                notes[key] = (getattr(num, "note", None) or "") + (" [+inf]" if v is not None and v > 0 and
                                                                  math.isinf(v) else "")
                return None
            return float(v)

        row: dict[str, Any] = {"system": name, "n": system.n, "sigma0": system.sigma0,
                               "C0": val("C0", p["C0"]), "C_star": val("C_star", opt.cost),
                               "L_bar_as_printed": val("L_bar_as_printed", tc.L_bar["as_printed"]),
                               "L_bar_natural": val("L_bar_natural", tc.L_bar["natural"])}
        for reading in ("as_printed", "derived"):
            s = tc.step_size[reading]
            row[f"step_{reading}"] = val(f"step_{reading}", s.value)
            row[f"binding_{reading}"] = s.binding
            if s.status != "ok":
                notes[f"step_{reading}"] = s.value.note or s.status
        sd = tc.step_size["derived"]
        free = min(sd.terms[k].value for k in ("xi_perturbation", "convergence", "K1_stabilizing", "one"))
        row["step_kappa_free"] = val("step_kappa_free", free)
        so = tc.step_size.get("derived_oracle")
        row["step_oracle"] = val("step_oracle", so.value) if so is not None else None
        row["eta_paper"] = eta
        row["kappa_lower_limit"] = val("kappa_lower_limit", tc.kappa_lower_limit["as_printed"])
        row["ed_source"] = res.source
        row["ed_C"] = val("ed_C", ed.C if ed.C is not None else math.nan)
        row["ed_rho"] = val("ed_rho", ed.rho if ed.rho is not None else math.nan)
        if res.conditional:
            notes["ed_source"] = res.conditional_note or "conditional"
        row["kappa_oracle"] = oracle_kappa_min(system, tc, kappas=sorted(
            {k for k in PAPER_PARAMETERS["kappa_values"] if k <= dmax} | {min(kappa, dmax), dmax}))
        row["T_min"] = val("T_min", tc.T_min)
        row["T_paper"] = T
        row["transient_rel"] = val("transient_rel", tc.epsilon_at(T).value / opt.cost)
        row["gap_bound_rel"] = val("gap_bound_rel", tc.performance["derived"]["relative_bound"])
        po = tc.performance.get("derived_oracle")
        row["gap_bound_oracle_rel"] = val("gap_bound_oracle_rel", po["relative_bound"]) if po else None
        row["L_empirical"] = None
        row["largest_descent_step"] = None
        if empirical:
            say(f"table bounds: {name}: empirical smoothness")
            emp = empirical_smoothness(system, system.K0, r=r, level=p["C0"], progress=say)
            row["L_empirical"] = emp.value
            g = system.project(ev0.gradient, r)
            gn = float(np.linalg.norm(g))
            if gn > 0:
                row["largest_descent_step"] = val("largest_descent_step", largest_descent_step(
                    system, system.K0, g, hint=1.0 / gn, cost0=ev0.cost))
        row["gap_actual_rel"] = None
        if final_gap_T:
            rr = float(dmax) if final_gap_r is None else float(final_gap_r)
            say(f"table bounds: {name}: {final_gap_T} steps of projected gradient descent (r = {rr:g})")
            fg = final_gap(system, r=rr, eta=eta, T=int(final_gap_T), optimal=opt)
            row["gap_actual_rel"] = fg.relative_gap
            notes["gap_actual_rel"] = f"exact gradient (kappa >= diameter), r = {rr:g}, T = {final_gap_T}"
        row["notes"] = {k: v.strip() for k, v in notes.items() if v}
        rows.append(row)
    return rows


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        if v == 0:
            return "0"
        s = f"{v:.3g}"
        if "e" in s:
            m, e = s.split("e")
            s = f"{m}e{int(e)}"
        return s
    return str(v)


def render_table(rows: Sequence[dict], fmt: str, *, columns: Sequence[str] | None = None) -> str:
    """Render rows of :func:`bounds_table` as ``"latex"``, ``"markdown"``, ``"csv"`` or ``"json"``.

    >>> print(render_table([{"system": "s", "n": 3}], "csv", columns=["system", "n"]).strip())
    system,n
    s,3
    """
    cols = list(columns) if columns is not None else [c[0] for c in TABLE_COLUMNS]
    heads = {k: h for k, h, _ in TABLE_COLUMNS}
    if fmt == "json":
        return json.dumps([{k: r.get(k) for k in cols + ["notes"] if k in r} for r in rows], indent=2) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if r.get(k) is None else r.get(k) for k in cols])
        return buf.getvalue()
    if fmt == "markdown":
        out = ["| " + " | ".join(heads.get(k, k) for k in cols) + " |",
               "|" + "|".join("---" for _ in cols) + "|"]
        for r in rows:
            out.append("| " + " | ".join(_fmt(r.get(k)).replace("|", "/") for k in cols) + " |")
        return "\n".join(out) + "\n"
    if fmt == "latex":
        # transposed: one column per system, the quantities as rows (the table is wide otherwise);
        # the library's one LaTeX style (netlqr_theory.latex: booktabs, math in math mode)
        body = [[heads.get(k, k)] + [_fmt(r.get(k)) if r.get(k) is not None else "---" for r in rows]
                for k in cols if k != "system"]
        return booktabs_table(["quantity"] + [str(r.get("system")) for r in rows], body,
                              align="l" + "r" * len(rows)) + "\n"
    raise InputError(f"unknown format {fmt!r}: choose latex, markdown, csv or json", culprit="--format")


DOCS_COMMAND = "python -m netlqr_theory.bounds.table --docs docs/bounds.md"

#: The paragraph of docs/bounds.md on the verify section at the user's parameters.
BOUNDS_AT_USER_PARAMETERS = (
    "The `bounds` section of `netlqr verify` evaluates the same constants at the user's `kappa`, `r`,"
    ' `eta`, `T` and `epsilon` for any graph and gives each statement a verdict (holds / violated / '
    'vacuous / inconclusive) with a summary line: the step size and the kappa limit at `K(0)` and '
    "along the Algorithm 1 run (`bounds.trajectory`), `T_min`, the gap bound, and Lemma 2's "
    'hypotheses when the ED rate comes from the walk counts. With ED constants other than '
    '`--ed-C/--ed-rho`, `C` is fitted at `K0` (a lower bound of the uniform constant), so a violation'
    " stands and 'holds' is reported inconclusive. A singular `Q` makes every statement that needs "
    '`sigma_1(Q) > 0` vacuous.')


def docs_markdown(rows_paper: Sequence[dict], rows_noisy: Sequence[dict], *, sigma0: float, seconds: float) -> str:
    """The page ``docs/bounds.md``: both tables, the command that made them, the version and the notes.

    >>> page = docs_markdown([{"system": "s", "n": 3}], [{"system": "s", "n": 3}], sigma0=0.3, seconds=1.0)
    >>> page.startswith("# The theorem's constants") and DOCS_COMMAND in page
    True
    """
    from .. import __version__

    bound_cols = ["system", "n", "C0", "C_star", "L_bar_as_printed", "L_bar_natural", "L_empirical",
                  "step_as_printed", "binding_as_printed", "step_derived", "binding_derived", "step_kappa_free",
                  "step_oracle", "largest_descent_step", "eta_paper"]
    kappa_cols = ["system", "kappa_lower_limit", "kappa_oracle", "T_min", "T_paper", "transient_rel",
                  "gap_bound_rel", "gap_bound_oracle_rel", "gap_actual_rel"]
    out = ["# The theorem's constants on the four paper systems", "",
           f"Generated by `{DOCS_COMMAND}` (netlqr-theory {__version__}, {seconds:.0f} s). "
           "The same rows: `netlqr table bounds [--sigma0 S] [--final-gap] --format markdown|latex|csv|json`; "
           "any system and parameters: `netlqr table bounds SPEC... [--kappa K] [--r R] [--eta ETA] [--T T] "
           "[--epsilon E] [--ed-constants auto|table|walks|fitted|given] [--ed-C C --ed-rho RHO]` (the same "
           "options as `netlqr verify`, validated by `netlqr_theory.bounds.BoundsSettings`; the ED source of each "
           "row is in its `ED source` column, see `docs/theory/exponential_decay.md` section 8).", "",
           "Evaluated at `K0 = 0`, `r = kappa = 2` (the smallest values of the paper's lists), `eta = 0.001`, "
           "`T = 4000`, `epsilon = 1e-3 C(K*)`. Each bound stands beside its empirical counterpart: `L-bar` beside "
           "the largest restricted Hessian norm observed in the sub-level set (a lower bound on the true "
           "smoothness), the step-size bound beside the largest step that actually decreases the cost, the "
           "performance bound beside the actual gap after `T` steps of exact projected gradient descent "
           "(`kappa`, `r` = diameter). `—` marks a value that is not a finite number (vacuous or undefined; "
           "the JSON output gives the reason). Empirical numbers are floating point, uncertified; the bounds "
           "are certified where `netlqr_theory.certify` encloses their inputs (see `netlqr verify`).", "",
           "Columns: " + "; ".join(f"**{h}**: {d}" for k, h, d in TABLE_COLUMNS if k in set(bound_cols + kappa_cols)),
           "", "## The paper's set-up (sigma0 = 0)", "",
           "`L_i` is infinite at `sigma0 = 0`, so every ED-dependent quantity (third term, descent term, kappa "
           "limit, performance bound) is vacuous; the `oracle` columns replace the ED bound by the exact "
           "localized-gradient error.", "",
           render_table(rows_paper, "markdown", columns=bound_cols),
           render_table(rows_paper, "markdown", columns=kappa_cols),
           f"## With policy noise sigma0 = {sigma0}", "",
           "`L_i` finite; `C` fitted at `K0` with the `rho` of `tab:theoretical_bound` (see "
           "`docs/theory/supplementary_constants.md`). The actual gap is not rerun (same dynamics).", "",
           render_table(rows_noisy, "markdown", columns=bound_cols),
           render_table(rows_noisy, "markdown", columns=kappa_cols),
           "## Reading the table", "", *_reading(rows_paper), "",
           "## Your system, your parameters", "", BOUNDS_AT_USER_PARAMETERS, "",
           "Derivations and findings: `docs/theory/step_size.md`, `smoothness.md`, `kappa_lower_limit.md`, "
           "`T_and_performance.md`, `supplementary_constants.md`.", ""]
    return "\n".join(out)


def _span(vals: list[float]) -> str:
    vals = [v for v in vals if v is not None and math.isfinite(v)]
    if not vals:
        return "—"
    lo, hi = min(vals), max(vals)
    return _fmt(lo) if _fmt(lo) == _fmt(hi) else f"{_fmt(lo)} to {_fmt(hi)}"


def _reading(rows: Sequence[dict]) -> list[str]:
    """Sentences computed from the rows (ranges over the systems)."""
    def ratio(a, b):
        return [r[a] / r[b] for r in rows if r.get(a) and r.get(b)]

    out = [f"* The paper's `eta` is {_span(ratio('eta_paper', 'step_kappa_free'))} times the ED-free part of the "
           f"step-size condition, and the largest step that actually decreases the cost is "
           f"{_span(ratio('largest_descent_step', 'eta_paper'))} times the paper's `eta`: the runs of the paper "
           "are outside the theorem, and the condition is far from what happens.",
           f"* `L-bar` (natural reading) is {_span(ratio('L_bar_natural', 'L_empirical'))} times the largest "
           "Hessian norm observed.",
           f"* `T = 4000` guarantees a transient of {_span([r.get('transient_rel') for r in rows])} `C(K*)`; "
           f"`T_min` for a relative gap of 1e-3 is {_span([r.get('T_min') for r in rows])}. The actual relative "
           f"gap after 4000 exact steps is {_span([r.get('gap_actual_rel') for r in rows])}.",
           f"* With the exact gradient errors, `varpi_0 > 0` first holds at kappa = "
           f"{_span([float(r['kappa_oracle']) for r in rows if r.get('kappa_oracle') is not None])} of the paper's list; "
           f"the oracle performance bound is {_span([r.get('gap_bound_oracle_rel') for r in rows])} `C(K*)`."]
    return out


def write_docs(path: str, *, sigma0: float = 0.3, final_gap_T: int = 4000,
               progress: Callable[[str], None] | None = None) -> str:
    """Regenerate ``docs/bounds.md`` (both tables; about 10 s to a few minutes); returns the markdown.

    The page is written by :func:`docs_markdown` (see its example).
    """
    import time

    from ..examples import KINDS, paper_system

    t0 = time.perf_counter()
    rows0 = bounds_table([paper_system(k) for k in KINDS], final_gap_T=final_gap_T, progress=progress)
    rows1 = bounds_table([paper_system(k, sigma0=sigma0) for k in KINDS], progress=progress)
    text = docs_markdown(rows0, rows1, sigma0=sigma0, seconds=time.perf_counter() - t0)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return text


def _main(argv: Sequence[str] | None = None) -> int:
    import argparse

    from ..progress import stderr_progress

    ap = argparse.ArgumentParser(prog="python -m netlqr_theory.bounds.table")
    ap.add_argument("--docs", required=True, metavar="PATH", help="write the bounds page (docs/bounds.md)")
    ap.add_argument("--sigma0", type=float, default=0.3)
    ap.add_argument("--final-gap", type=int, default=4000, metavar="T")
    args = ap.parse_args(argv)
    write_docs(args.docs, sigma0=args.sigma0, final_gap_T=args.final_gap, progress=stderr_progress)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main())


__all__ = ["TABLE_COLUMNS", "bounds_table", "render_table", "docs_markdown", "write_docs", "DOCS_COMMAND"]
