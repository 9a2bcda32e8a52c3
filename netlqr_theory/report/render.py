"""Renderings of a report: text (the headline and the summary; the details on request), markdown and
LaTeX (documents that open with the same headline).

Every format opens with the headline: whether the main theorem's guarantee is
established for this system at these settings, and the one chain of reasons
that decides it (``report["conclusion"]``).  The summary follows: one entry per
statement with its verdict (worded "holds, assuming ..." where it rests on an
assumption), its label, the statement and the reason.  The text form stops
there, with one line saying how to see the rest; ``details=True`` (``netlqr
verify --details``) adds every section.  Text lines are wrapped at ``width``
columns (the terminal's width, at most 100 when the output is not a terminal).
Markdown and LaTeX carry the details; the LaTeX form is a complete document
(booktabs, longtable) that compiles, with every ``$`` balanced.
"""
from __future__ import annotations

import math
import textwrap
from typing import Any

from ..bounds.settings import PAPER_SETTINGS
from ..display import format_number
from ..latex import escape, math_text
from .context import VERDICTS

_HIDDEN = ("_enclosure", "_note")
_META = ("netlqr_version", "summary", "counts", "settings", "provenance", "certified", "errors", "timings",
         "conclusion", "assumptions")
#: Widest text line when the output is not a terminal.
MAX_WIDTH = 100
#: The line that says how to see the rest of a text report.
DETAILS_POINTER = "details: add --details (every section), or --format markdown | json | latex (a document)"


def _fmt(v: Any) -> str:
    """The details' printed form (:func:`netlqr_theory.display.format_number`, 10 digits; ``-`` for null)."""
    return "-" if v is None else format_number(v, 10)


class _Notes:
    """Numbered notes, each said once."""

    def __init__(self) -> None:
        self.items: dict[str, int] = {}

    def ref(self, text: str) -> str:
        if text not in self.items:
            self.items[text] = len(self.items) + 1
        return f"[{self.items[text]}]"


def _settings_line(s: dict) -> list[str]:
    if not s:
        return []
    ed = s.get("ed_constants") or {}
    defaults = set(s.get("defaults") or [])
    eps = s.get("epsilon")

    def tag(k: str) -> str:
        return " (default)" if k in defaults else ""

    lines = [f"settings: kappa = {s.get('kappa')}{tag('kappa')}, r = {s.get('r')}{tag('r')}, "
             f"eta = {_fmt(s.get('eta'))}{tag('eta')}, T = {s.get('T')}{tag('T')}, "
             f"epsilon = {'1e-3 C(K*)' if eps is None else _fmt_short(eps)}"
             f"{' (1e-3 C(K*))' if 'default' in str(s.get('epsilon_rule', '')) else ''}, "
             f"sigma0 = {_fmt(s.get('sigma0'))}",
             _ed_line(ed)]
    if s.get("paper_settings"):
        lines.append("these are the paper's system and settings (Section V-A)")
    else:
        p = PAPER_SETTINGS
        said = {"kappa": f"kappa = {p['kappa']} (the smallest of the paper's list)",
                "r": f"r = {p['r']} (the smallest of the paper's list)",
                "eta": f"eta = {p['eta']:g} (the paper's)", "T": f"T = {p['T']} (the paper's)"}
        left = [said[k] for k in ("kappa", "r", "eta", "T") if k in defaults]
        if left:
            lines.append("defaults used: " + ", ".join(left))
    if s.get("sections_note"):
        lines.append(f"sections: {s['sections_note']}")
    return lines


def _provenance_lines(p: dict) -> list[str]:
    """Every key of the provenance record, one ``key: value`` each (nested records flattened)."""
    out = []
    for k, v in p.items():
        if isinstance(v, dict):
            out += [f"{k}.{a}: {_fmt(b)}" for a, b in v.items()]
        else:
            out.append(f"{k}: {_fmt(v)}")
    return out


def _name(report: dict) -> str:
    return (report.get("settings") or {}).get("system_name") or (report.get("system") or {}).get("name") \
        or "an unnamed system"


def _summary_rows(report: dict) -> list[dict]:
    return list(report.get("summary") or [])


def _counts_line(report: dict) -> str:
    c = report.get("counts") or {}
    return ", ".join(f"{c.get(v, 0)} {v}" for v in VERDICTS)


def _ed_line(ed: dict) -> str:
    """Where the ED constants came from, each with its kind (given, fitted, table, proved)."""
    src = ed.get("source")
    if ed.get("C") is None and ed.get("rho") is None and not ed.get("rho_source"):
        return f"ED constants: {src}" + (" (resolved by the bounds section, which did not run)" if src == "auto" else "")
    kinds = ed.get("kinds") or {}
    word = {"given": "given", "fitted": "fitted at K(0), assumed", "table": "tab:theoretical_bound, assumed",
            "proved": "Lemma 2 at K(0), proved", None: "not available"}

    def one(name: str) -> str:
        v = ed.get(name)
        k = kinds.get(name)
        return f"{name} = {_fmt_short(v)} ({word.get(k, k)})" if v is not None else f"{name} not available"

    line = f"ED constants ({src}): {one('rho')}, {one('C')}"
    if src == "walks" and ed.get("rho") is None:
        line += ("; the walks source offers no rate (Lemma 2's interaction fails at K(0)): --ed-constants fitted "
                 "or --ed-C/--ed-rho give constants, taken as assumptions")
    return line


def _fmt_short(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) and math.isfinite(v) else _fmt(v)


def headline(report: dict) -> list[str]:
    """The first lines of every format: the conclusion, its reason and its chain (plain text)."""
    c = report.get("conclusion") or {}
    if not c:
        return ["(no conclusion: the report has no headline)"]
    out = [f"{str(c.get('verdict', 'undecided')).upper()}: {c.get('statement', '')}",
           f"because {c.get('reason', '')}"]
    if c.get("chain"):
        out.append("chain: " + " -> ".join(c["chain"]))
    return out


def _wrap(text: str, width: int, indent: str, first: str = "") -> list[str]:
    return textwrap.wrap(text, width=max(width, 40), initial_indent=first or indent, subsequent_indent=indent,
                         break_long_words=True, break_on_hyphens=False) or [first or indent]


def summary_lines(report: dict, width: int = MAX_WIDTH) -> list[str]:
    """The summary, one entry per statement, wrapped at ``width``: the verdict as said, the label and
    the statement, then the reason (every entry that does not hold has one)."""
    rows = _summary_rows(report)
    out = [f"SUMMARY ({_counts_line(report)})"]
    if not rows:
        return out + ["  (no statement checked by the chosen sections)"]
    for r in rows:
        said = r.get("verdict_text") or r["verdict"]
        head = f"{r['verdict']:<12} {r['label']}: {r['statement']}"
        out += _wrap(head, width, " " * 15, "  ")
        reason = r.get("reason") or ("(no reason given)" if r["verdict"] != "holds" else "")
        if said != r["verdict"]:
            reason = f"[{said}] {reason}"
        if reason:
            out += _wrap(reason, width, " " * 15)
    return out


def render_text(report: dict, *, details: bool = False, width: int = MAX_WIDTH) -> str:
    """Text: the headline, the settings, the summary and a pointer to the details (``details=False``),
    or all that followed by every section (``details=True``); lines wrapped at ``width``."""
    name = _name(report)
    out = [f"netlqr verify: {name}"]
    out += [ln for line in headline(report) for ln in _wrap(line, width, "  ", "")]
    out += [ln for line in _settings_line(report.get("settings") or {}) for ln in _wrap(line, width, "  ", "")]
    out += [""] + summary_lines(report, width)
    errors = report.get("errors") or []
    if errors:
        out += [""] + _wrap(f"{len(errors)} error(s) met and recorded (each turned a number into 'uncertified' or a "
                            "verdict into 'inconclusive'; see the details)", width, "  ", "")
    if not details:
        out += ["", *_wrap(DETAILS_POINTER, width, "  ", "")]
        return "\n".join(out) + "\n"
    out += ["", "PROVENANCE"] + [f"  {x}" for x in _provenance_lines(report.get("provenance") or {})]
    if errors:
        out += ["", "ERRORS met and recorded:"]
        out += [f"  [{e['section']}] {e['what']}: {e['error']}" for e in errors]
    notes = _Notes()
    out += ["", "DETAILS"]
    for key, value in report.items():
        if key in _META or not isinstance(value, dict):
            continue
        out += ["", f"[{key}]"]
        _walk_text(value, 2, out, notes)
    if notes.items:
        out += ["", "NOTES"]
        out += [f"  [{i}] {t}" for t, i in notes.items.items()]
    return "\n".join(out) + "\n"


def _walk_text(d: dict, indent: int, out: list[str], notes: _Notes) -> None:
    pad = " " * indent
    for k, v in d.items():
        if k.endswith(_HIDDEN) or k == "enclosure_note":
            if k == "enclosure_note":
                out.append(pad + f"(numbers without an enclosure: {notes.ref(str(v))})")
            continue
        if isinstance(v, dict):
            out.append(pad + f"{k}:")
            _walk_text(v, indent + 2, out, notes)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            out.append(pad + f"{k}:")
            for item in v:
                out.append(pad + "  - " + ", ".join(f"{a}={_fmt(b)}" for a, b in item.items()
                                                    if not a.endswith(_HIDDEN)))
        elif isinstance(v, list) and v and isinstance(v[0], str):
            out.append(pad + f"{k}:")
            out += [pad + f"  - {item}" for item in v]
        else:
            line = pad + f"{k}: {_fmt(v)}"
            enc = d.get(f"{k}_enclosure")
            if isinstance(enc, list) and len(enc) == 2 and all(isinstance(x, (int, float)) for x in enc):
                line += f"  in [{enc[0]:.12g}, {enc[1]:.12g}]"
            note = d.get(f"{k}_note")
            if note:
                line += f"  {notes.ref(str(note))}"
            out.append(line)


def render_markdown(report: dict) -> str:
    """Markdown: a document that opens with the headline and the summary table, then one section per
    part (tables where there are tables) and the provenance."""
    name = _name(report)
    out = [f"# Verification of {name}", ""]
    c = report.get("conclusion") or {}
    if c:
        out += [f"**{_md(str(c.get('verdict', '')).capitalize())}**: {_md(c.get('statement', ''))}", "",
                f"Because {_md(c.get('reason', ''))}", ""]
        if c.get("chain"):
            out += ["Chain: " + " → ".join(f"`{k}`" for k in c["chain"]), ""]
    out += [f"- {_md(line)}" for line in _settings_line(report.get("settings") or {})] + [""]
    out += ["## Summary", "", f"{_counts_line(report)}.", "",
            "| verdict | label | statement | reason | rests on | certified |", "|---|---|---|---|---|---|"]
    for r in _summary_rows(report):
        rests = ", ".join([*(f"`{d}`" for d in r.get("depends_on") or []),
                           *(f"assumes `{a}`" for a in r.get("assumes") or [])])
        out.append(f"| **{_md(r.get('verdict_text') or r['verdict'])}** | `{r['label']}` | {_md(r['statement'])} | "
                   f"{_md(r['reason'])} | {rests} | {'yes' if r.get('certified') else 'no'} |")
    assumptions = report.get("assumptions") or {}
    if assumptions:
        out += ["", "Assumptions taken on trust:", ""] + [f"- `{k}` ({a.get('kind')}): {_md(a.get('text'))}"
                                                           for k, a in assumptions.items()]
    errors = report.get("errors") or []
    if errors:
        out += ["", "## Errors met", ""] + [f"- {e['section']}: {e['what']}: `{_md(e['error'])}`" for e in errors]
    notes = _Notes()
    for key, value in report.items():
        if key in _META or not isinstance(value, dict):
            continue
        out += ["", f"## {key}", ""]
        _walk_md(value, 3, out, notes)
    if notes.items:
        out += ["", "## Notes", ""] + [f"{i}. {_md(t)}" for t, i in notes.items.items()]
    p = report.get("provenance") or {}
    if p:
        out += ["", "## Provenance", "", "| key | value |", "|---|---|"]
        out += [f"| `{_md(k)}` | {_md(v)} |" for line in _provenance_lines(p) for k, _, v in [line.partition(": ")]]
    return "\n".join(out) + "\n"


def _md(s: Any) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def _walk_md(d: dict, level: int, out: list[str], notes: _Notes) -> None:
    scalars = [(k, v) for k, v in d.items() if not isinstance(v, (dict, list)) or
               (isinstance(v, list) and not (v and isinstance(v[0], (dict, str))))]
    scalars = [(k, v) for k, v in scalars if not k.endswith(_HIDDEN) and k != "enclosure_note"]
    if scalars:
        out += ["| quantity | value | enclosure |", "|---|---|---|"]
        for k, v in scalars:
            enc = d.get(f"{k}_enclosure")
            note = d.get(f"{k}_note")
            if isinstance(enc, list) and len(enc) == 2 and all(isinstance(x, (int, float)) for x in enc):
                e = f"[{enc[0]:.12g}, {enc[1]:.12g}]"
            elif f"{k}_enclosure" in d:
                e = f"uncertified {notes.ref(str(note or d.get('enclosure_note', 'floating point, uncertified')))}"
            else:
                e = "exact" if isinstance(v, int) and not isinstance(v, bool) else ""
            if note and "uncertified" not in e:
                e += f" {notes.ref(str(note))}"
            out.append(f"| `{k}` | {_md(_fmt(v))} | {e.strip()} |")
        out.append("")
    for k, v in d.items():
        if k.endswith(_HIDDEN):
            continue
        if isinstance(v, dict):
            out += [f"{'#' * min(level, 6)} {k}", ""]
            _walk_md(v, level + 1, out, notes)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            cols = [c for c in dict.fromkeys(c for item in v for c in item) if not c.endswith(_HIDDEN)]
            out += [f"{'#' * min(level, 6)} {k}", "", "| " + " | ".join(cols) + " |",
                    "|" + "---|" * len(cols)]
            for item in v:
                out.append("| " + " | ".join(_md(_fmt(item.get(c))) for c in cols) + " |")
            out.append("")
        elif isinstance(v, list) and v and isinstance(v[0], str):
            out += [f"**{k}**", ""] + [f"- {_md(x)}" for x in v] + [""]


LATEX_PREAMBLE = (r"\documentclass[10pt]{article}", r"\usepackage[margin=2cm,landscape]{geometry}",
                  r"\usepackage{booktabs}", r"\usepackage{longtable}", r"\usepackage{array}",
                  r"\usepackage[T1]{fontenc}", r"\usepackage{lmodern}")


def render_latex(report: dict, *, standalone: bool = True) -> str:
    """LaTeX: a document with the headline, the settings, the summary (a booktabs longtable; math in
    math mode) and the assumptions; the provenance as comments.  ``standalone=False`` gives the body
    only (to ``\\input`` into a paper)."""
    p = report.get("provenance") or {}
    lines = [f"% {escape(x)}" for x in _provenance_lines(p)]
    body: list[str] = []
    c = report.get("conclusion") or {}
    body.append(r"\section*{Verification of " + escape(_name(report)) + "}")
    if c:
        body += [r"\paragraph{" + escape(str(c.get("verdict", "")).capitalize()) + ".} " + math_text(c.get("statement", "")),
                 "", "Because " + math_text(c.get("reason", "")), ""]
        if c.get("chain"):
            body += ["Chain: " + r" $\rightarrow$ ".join(r"\texttt{" + escape(k) + "}" for k in c["chain"]) + ".", ""]
    body += [r"\begin{itemize}"] + [r"\item " + math_text(x) for x in _settings_line(report.get("settings") or {})]
    body += [r"\end{itemize}", "", escape(_counts_line(report)) + ".", ""]
    body += [r"\begin{longtable}{>{\raggedright}p{0.12\linewidth}>{\raggedright}p{0.16\linewidth}"
             r">{\raggedright}p{0.25\linewidth}>{\raggedright\arraybackslash}p{0.38\linewidth}}",
             r"\toprule", r"verdict & label & statement & reason \\", r"\midrule", r"\endhead"]
    for r in _summary_rows(report):
        body.append(" & ".join([escape(r.get("verdict_text") or r["verdict"]), r"\texttt{" + escape(r["label"]) + "}",
                                math_text(r["statement"]), math_text(r["reason"])]) + r" \\")
    body += [r"\bottomrule", r"\end{longtable}"]
    assumptions = report.get("assumptions") or {}
    if assumptions:
        body += ["", r"\paragraph{Assumptions taken on trust.}", r"\begin{itemize}"]
        body += [r"\item \texttt{" + escape(k) + "} (" + escape(a.get("kind", "")) + "): " + math_text(a.get("text", ""))
                 for k, a in assumptions.items()]
        body += [r"\end{itemize}"]
    if not standalone:
        return "\n".join(lines + body) + "\n"
    return "\n".join([*lines, *LATEX_PREAMBLE, r"\begin{document}", *body, r"\end{document}"]) + "\n"


__all__ = ["render_text", "render_markdown", "render_latex", "headline", "summary_lines", "MAX_WIDTH",
           "DETAILS_POINTER"]
