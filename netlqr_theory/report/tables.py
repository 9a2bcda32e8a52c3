"""Tables a paper can paste: the rows of :func:`netlqr_theory.bounds.bounds_table` rendered, and the
page docs/bounds.md.

Every number is printed with the digits its enclosure certifies
(:func:`netlqr_theory.display.format_certified`: ``62.6`` for ``[62.55, 62.65]``);
a number without an enclosure carries the mark ``*`` (floating point,
uncertified), said once in a footnote; a step-size bound that is zero or
negative is printed ``vacuous`` with its reason in a footnote, and a value that
is not a finite number ``—`` with its reason.  :data:`DEFAULT_COLUMNS` are
printed unless ``columns`` names others (``all_columns`` gives every one of
:data:`TABLE_COLUMNS`).  The LaTeX form is a ``table`` float with ``booktabs``
rules, a caption and the footnotes under the table; it compiles with
``\\usepackage{booktabs}``.

:func:`cell` is the one rule for a printed number with its enclosure; the walks
table and the verify summary use it too.
"""
from __future__ import annotations

import csv
import io
import json
import math
from typing import Any, Callable, Sequence

from ..bounds.settings import PAPER_SETTINGS as P
from ..bounds.table import BOUND_COLUMNS, DEFAULT_COLUMNS, EXACT_COLUMNS, TABLE_COLUMNS
from ..display import format_certified
from ..errors import InputError
from ..latex import escape, math_text
from .claims import Claim, conclusion, propagate

UNCERTIFIED_MARK = "*"
UNCERTIFIED_NOTE = "floating point, uncertified (no enclosure)"
FORMATS = ("latex", "markdown", "csv", "json")


class Footnotes:
    """Numbered footnotes, each text said once."""

    def __init__(self) -> None:
        self.items: dict[str, int] = {}

    def ref(self, text: str) -> int:
        if text not in self.items:
            self.items[text] = len(self.items) + 1
        return self.items[text]


def cell(value: Any, enclosure: Any = None, *, exact: bool = False, bound: bool = False, note: str | None = None,
         notes: Footnotes | None = None) -> tuple[str, int | None, bool]:
    """``(text, footnote, certified)`` of one printed number: the certified digits of its enclosure
    (:func:`~netlqr_theory.display.format_certified`), ``vacuous`` for a bound ``<= 0`` and ``—`` for a
    value that is not a finite number (each with the footnote of ``note``, numbered in ``notes``).
    ``certified`` false means the caller marks the number as floating point, uncertified.

    >>> cell(62.6, [62.55, 62.65])
    ('62.6', None, True)
    >>> n = Footnotes()
    >>> cell(-6.9e-10, None, bound=True, note="a term is <= 0", notes=n), n.items
    (('vacuous', 1, True), {'a term is <= 0': 1})
    """
    def foot(text: str | None) -> int | None:
        return notes.ref(text) if (notes is not None and text) else None

    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "\u2014", foot(note or "not a finite number"), True
    if bound and isinstance(value, (int, float)) and not isinstance(value, bool) and value <= 0:
        return "vacuous", foot(note or f"the bound is {value:.3g} <= 0: no step size satisfies it"), True
    text, certified = format_certified(value, enclosure, exact=exact)
    return text, foot(note) if note else None, certified


#: The hypotheses of a row: key -> (label, statement).
ROW_CLAIMS = {"step": ("condition:stepsizecondition", "eta meets the step-size condition at K(0)"),
              "kappa": ("condition:kappa low limit", "kappa above its lower limit at K(0)"),
              "T": ("condition:T condition", "T >= T_min")}


def row_verdict(row: dict) -> Claim | None:
    """The row's verdict: the main theorem's hypotheses at ``K0`` (step size, kappa limit, T) through
    the report's one propagation rule and headline (:mod:`netlqr_theory.report.claims`)."""
    vs = row.get("verdicts") or {}
    if not vs:
        return None
    assumes = tuple(row.get("assumes") or ())
    claims = [Claim(k, *ROW_CLAIMS[k], v["verdict"], v.get("reason", ""), assumes=assumes if k != "T" else (),
                    certified=bool(v.get("certified")))
              for k, v in vs.items() if k in ROW_CLAIMS and isinstance(v, dict) and v.get("verdict")]
    claims = propagate(claims)
    c = conclusion(claims, [c.key for c in claims], "the main theorem at K0")
    return Claim("verdict", "theorem:main theorem", c.statement,
                 {"established": "holds", "established, assuming": "holds", "not established": "violated",
                  "undecided": "inconclusive"}[c.verdict], c.reason, verdict_text=c.verdict)


def _cells(rows: Sequence[dict], cols: Sequence[str], notes: Footnotes) -> list[list[tuple[str, int | None, bool]]]:
    out = []
    for r in rows:
        enc = r.get("enclosures") or {}
        rn = r.get("notes") or {}
        line = []
        for k in cols:
            if k == "verdict":
                v = row_verdict(r)
                line.append(("\u2014", None, True) if v is None else
                            (v.verdict_text, notes.ref(v.reason) if v.verdict != "holds" else None, True))
                continue
            v = r.get(k)
            if isinstance(v, str) or isinstance(v, bool):
                line.append((str(v), None, True))
                continue
            line.append(cell(v, enc.get(k), exact=k in EXACT_COLUMNS, bound=k in BOUND_COLUMNS,
                             note=rn.get(k) if (v is None or k in BOUND_COLUMNS and isinstance(v, float) and v <= 0)
                             else None, notes=notes))
        out.append(line)
    return out


def choose_columns(columns: Sequence[str] | None = None, *, all_columns: bool = False) -> list[str]:
    """The columns to print: ``columns`` (validated), every column with ``all_columns``, else
    :data:`DEFAULT_COLUMNS`."""
    known = [c[0] for c in TABLE_COLUMNS]
    if all_columns:
        return known
    if columns is None:
        return list(DEFAULT_COLUMNS)
    cols = [c.strip() for c in columns if c.strip()]
    bad = [c for c in cols if c not in known]
    if bad or not cols:
        raise InputError(f"unknown column(s) {bad}: choose from {', '.join(known)}" if bad else
                         f"no column named: choose from {', '.join(known)}", culprit="columns")
    return cols


def render_table(rows: Sequence[dict], fmt: str, *, columns: Sequence[str] | None = None,
                 all_columns: bool = False, caption: str | None = None) -> str:
    """Render rows of :func:`~netlqr_theory.bounds.bounds_table` as ``"latex"``, ``"markdown"``, ``"csv"``
    or ``"json"`` (see the module docstring).  CSV and JSON carry the values, their enclosures and
    notes unrounded; JSON has every column unless ``columns`` names some.

    >>> print(render_table([{"system": "s", "n": 3}], "csv", columns=["system", "n"]).strip())
    system,n
    s,3
    >>> print(render_table([{"system": "s", "C_star": 62.6, "enclosures": {"C_star": [62.55, 62.65]}}],
    ...                    "markdown", columns=["system", "C_star"]).strip())
    | system | C(K*) |
    |---|---|
    | s | 62.6 |
    """
    if fmt not in FORMATS:
        raise InputError(f"unknown format {fmt!r}: choose latex, markdown, csv or json", culprit="format")
    cols = choose_columns(columns, all_columns=all_columns or (fmt == "json" and columns is None))
    heads = {k: h for k, h, _ in TABLE_COLUMNS}
    if fmt == "json":
        keep = [*cols, "notes", "enclosures", "verdicts", "assumes"]
        out = []
        for r in rows:
            d = {k: r.get(k) for k in keep if k in r}
            if "verdict" in cols:
                v = row_verdict(r)
                d["verdict"] = None if v is None else {"verdict": v.verdict_text, "reason": v.reason}
            out.append(d)
        return json.dumps(out, indent=2) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow([_csv_value(r, k) for k in cols])
        return buf.getvalue()
    notes = Footnotes()
    cells = _cells(rows, cols, notes)
    unc = any(not c[2] for line in cells for c in line)
    if fmt == "markdown":
        out = ["| " + " | ".join(heads.get(k, k) for k in cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
        for line in cells:
            out.append("| " + " | ".join(_md_cell(c) for c in line) + " |")
        foot = [f"[{i}] {t}" for t, i in notes.items.items()]
        if unc:
            foot.append(f"{UNCERTIFIED_MARK} {UNCERTIFIED_NOTE}")
        return "\n".join(out + ([""] + foot if foot else [])) + "\n"
    return _latex(rows, cols, cells, notes, unc, heads, caption)


def _csv_value(r: dict, k: str) -> Any:
    if k == "verdict":
        v = row_verdict(r)
        return "" if v is None else v.verdict_text
    return "" if r.get(k) is None else r.get(k)


def _md_cell(c: tuple[str, int | None, bool]) -> str:
    text, foot, certified = c
    return (text.replace("|", "/") + ("" if certified else UNCERTIFIED_MARK)
            + (f" [{foot}]" if foot is not None else ""))


def _latex(rows, cols, cells, notes, unc, heads, caption) -> str:
    def tex(c: tuple[str, int | None, bool], k: str) -> str:
        text, foot, certified = c
        if text == "\u2014":
            body = "---"
        elif k == "system" or not any(ch.isdigit() for ch in text) or text.startswith("["):
            body = escape(text)
        else:
            body = math_text(text)
        marks = ([] if certified else [UNCERTIFIED_MARK]) + ([str(foot)] if foot is not None else [])
        return body + (f"\\textsuperscript{{{','.join(marks)}}}" if marks else "")

    align = "l" + "r" * (len(cols) - 1)
    lines = [r"\begin{table}[htbp]", r"\centering",
             r"\caption{" + (math_text(caption) if caption else "The theorem's constants at $K_0$") + "}",
             f"\\begin{{tabular}}{{{align}}}", r"\toprule",
             " & ".join(escape(heads.get(k, k)) for k in cols) + r" \\", r"\midrule"]
    for line in cells:
        lines.append(" & ".join(tex(c, k) for c, k in zip(line, cols)) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    foot = [f"\\textsuperscript{{{i}}}~{math_text(t)}" for t, i in notes.items.items()]
    if unc:
        foot.append(f"\\textsuperscript{{{UNCERTIFIED_MARK}}}~{escape(UNCERTIFIED_NOTE)}")
    if foot:
        lines += [r"\par\smallskip", r"\begin{minipage}{0.95\linewidth}\footnotesize", *(f + r"\par" for f in foot),
                  r"\end{minipage}"]
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"


DOCS_COMMAND = "python -m netlqr_theory.cli.docs_bounds --docs docs/bounds.md"

#: The paragraph of docs/bounds.md on the verify section at the user's parameters.
BOUNDS_AT_USER_PARAMETERS = (
    "The `bounds` section of `netlqr verify` evaluates the same constants at the user's `kappa`, `r`,"
    ' `eta`, `T` and `epsilon` for any graph and gives each statement a verdict (holds / violated / '
    'vacuous / inconclusive) with a summary line: the step size and the kappa limit at `K(0)` and '
    "along the Algorithm 1 run (`bounds.trajectory`), `T_min`, the gap bound, and Lemma 2's "
    'hypotheses when the ED rate comes from the walk counts. Each line says what it rests on '
    '(`depends_on`) and what it takes on trust (`assumes`: given or fitted ED constants), and a line '
    'that holds only under an assumption says "holds, assuming ...". A singular `Q` makes every statement '
    'that needs `sigma_1(Q) > 0` vacuous.')


def _span(vals: list[float]) -> str:
    vals = [v for v in vals if v is not None and math.isfinite(v)]
    if not vals:
        return "\u2014"
    lo, hi = min(vals), max(vals)
    a, b = format_certified(lo)[0], format_certified(hi)[0]
    return a if a == b else f"{a} to {b}"


def _reading(rows: Sequence[dict]) -> list[str]:
    """Sentences computed from the rows (ranges over the systems)."""
    def ratio(a, b):
        return [r[a] / r[b] for r in rows if r.get(a) and r.get(b)]

    return [f"* The paper's `eta` is {_span(ratio('eta_paper', 'step_kappa_free'))} times the ED-free part of the "
            f"step-size condition, and the largest step that actually decreases the cost is "
            f"{_span(ratio('largest_descent_step', 'eta_paper'))} times the paper's `eta`: the runs of the paper "
            "are outside the theorem, and the condition is far from what happens.",
            f"* `L-bar` (natural reading) is {_span(ratio('L_bar_natural', 'L_empirical'))} times the largest "
            "Hessian norm observed.",
            f"* `T = {P['T']}` guarantees a transient of {_span([r.get('transient_rel') for r in rows])} `C(K*)`; "
            f"`T_min` for a relative gap of 1e-3 is {_span([r.get('T_min') for r in rows])}. The actual relative "
            f"gap after {P['T']} exact steps is {_span([r.get('gap_actual_rel') for r in rows])}.",
            f"* With the exact gradient errors, `varpi_0 > 0` first holds at kappa = "
            f"{_span([float(r['kappa_oracle']) for r in rows if r.get('kappa_oracle') is not None])} of the paper's "
            f"list; the oracle performance bound is {_span([r.get('gap_bound_oracle_rel') for r in rows])} `C(K*)`."]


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
                  "gap_bound_rel", "gap_bound_oracle_rel", "gap_actual_rel", "verdict"]
    out = ["# The theorem's constants on the four paper systems", "",
           f"Generated by `{DOCS_COMMAND}` (netlqr-theory {__version__}, {seconds:.0f} s). "
           "The same rows: `netlqr table bounds [--sigma0 S] [--final-gap] --all --format markdown|latex|csv|json`; "
           "any system and parameters: `netlqr table bounds SPEC... [--kappa K] [--r R] [--eta ETA] [--T T] "
           "[--epsilon E] [--ed-constants auto|table|walks|fitted|given] [--ed-C C --ed-rho RHO]` (the same "
           "options as `netlqr verify`, validated by `netlqr_theory.bounds.BoundsSettings`; the ED source of each "
           "row is in its `ED source` column, see `docs/theory/exponential_decay.md` section 8). By default the "
           "command prints the few columns an author carries (`--columns` picks others, `--all` gives these).", "",
           f"Evaluated at `K0 = 0`, `r = kappa = {P['r']}` (the smallest values of the paper's lists), "
           f"`eta = {P['eta']:g}`, `T = {P['T']}`, `epsilon = 1e-3 C(K*)`. Each bound stands beside its empirical counterpart: `L-bar` beside "
           "the largest restricted Hessian norm observed in the sub-level set (a lower bound on the true "
           "smoothness), the step-size bound beside the largest step that actually decreases the cost, the "
           "performance bound beside the actual gap after `T` steps of exact projected gradient descent "
           "(`kappa`, `r` = diameter). Every number is printed with the digits its enclosure certifies; `*` marks "
           "a floating-point number without an enclosure; `vacuous` a step-size bound that is zero or negative and "
           "`—` a value that is not a finite number, each with its reason in a numbered note under the table.", "",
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


def write_docs(path: str, *, sigma0: float = 0.3, final_gap_T: int | None = None,
               progress: Callable[[str], None] | None = None) -> str:
    """Regenerate ``docs/bounds.md`` (both tables; about 10 s to a few minutes); returns the markdown.

    ``final_gap_T``: the steps of exact projected gradient descent behind the actual gap (default the
    paper's ``T``)."""
    import time

    from ..bounds.table import bounds_table
    from ..examples import KINDS, PAPER_PARAMETERS, paper_system

    if final_gap_T is None:
        final_gap_T = PAPER_PARAMETERS["T"]

    t0 = time.perf_counter()
    rows0 = bounds_table([paper_system(k) for k in KINDS], final_gap_T=final_gap_T, progress=progress)
    rows1 = bounds_table([paper_system(k, sigma0=sigma0) for k in KINDS], progress=progress)
    text = docs_markdown(rows0, rows1, sigma0=sigma0, seconds=time.perf_counter() - t0)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return text


__all__ = ["render_table", "choose_columns", "cell", "row_verdict", "Footnotes", "docs_markdown", "write_docs",
           "DOCS_COMMAND", "UNCERTIFIED_MARK", "FORMATS"]
