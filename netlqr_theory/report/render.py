"""Renderings of a report: text (the verdict first), markdown (a document), LaTeX (the summary table).

All three open with the summary: one line per statement checked, with its
label, a short statement, the verdict and a one-line reason naming the binding
quantity.  The details follow, section by section; a note that several numbers
share is printed once, numbered, and referred to as ``[n]``.  Integers and the
user's settings are printed as exact values.
"""
from __future__ import annotations

import math
from typing import Any

from ..latex import booktabs_table, escape, math_text
from .context import VERDICTS

_HIDDEN = ("_enclosure", "_note")
_META = ("netlqr_version", "summary", "counts", "settings", "provenance", "certified", "errors", "timings")


def _fmt(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return {True: "yes", False: "no", None: "-"}[v]
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.10g}" if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    if isinstance(v, list) and len(v) <= 6 and all(isinstance(x, (int, float, str)) and not isinstance(x, bool)
                                                    for x in v):
        return "[" + ", ".join(_fmt(x) if not isinstance(x, str) else x for x in v) + "]"
    return str(v)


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
             f"epsilon = {'1e-3 C(K*)' if eps is None else _fmt(eps)}, sigma0 = {_fmt(s.get('sigma0'))}",
             f"ED constants: {ed.get('source')}" + (f" (C = {_fmt(ed.get('C'))}, rho = {_fmt(ed.get('rho'))})"
                                                    if ed.get("C") is not None else
                                                    " (resolved by the bounds section, which did not run)"
                                                    if ed.get("source") == "auto" else "")]
    if s.get("paper_settings"):
        lines.append("these are the paper's system and settings (Section V-A)")
    else:
        said = {"kappa": "kappa = 2 (the smallest of the paper's list)", "r": "r = 2 (the smallest of the paper's list)",
                "eta": "eta = 0.001 (the paper's)", "T": "T = 4000 (the paper's)"}
        left = [said[k] for k in ("kappa", "r", "eta", "T") if k in defaults]
        if left:
            lines.append("defaults used: " + ", ".join(left))
    if s.get("sections_note"):
        lines.append(f"sections: {s['sections_note']}")
    return lines


def _provenance_lines(p: dict) -> list[str]:
    if not p:
        return []
    return [f"command: {p.get('command')}", f"netlqr-theory {p.get('version')}; spec sha256 {p.get('spec_sha256')}; "
            f"created {p.get('created')}"]


def _name(report: dict) -> str:
    return (report.get("settings") or {}).get("system_name") or (report.get("system") or {}).get("name") \
        or "an unnamed system"


def _summary_rows(report: dict) -> list[dict]:
    return list(report.get("summary") or [])


def _counts_line(report: dict) -> str:
    c = report.get("counts") or {}
    return ", ".join(f"{c.get(v, 0)} {v}" for v in VERDICTS)


def render_text(report: dict) -> str:
    """Text: the summary, then the details of every section (one line per field, notes said once)."""
    rows = _summary_rows(report)
    name = _name(report)
    out = [f"netlqr verify: {name}"]
    out += _provenance_lines(report.get("provenance") or {})
    out += _settings_line(report.get("settings") or {})
    out += ["", f"SUMMARY ({_counts_line(report)})"]
    if rows:
        wl = max(len(r["label"]) for r in rows)
        ws = max(len(r["statement"]) for r in rows)
        for r in rows:
            out.append(f"  {r['verdict']:<12} {r['label']:<{wl}}  {r['statement']:<{ws}}  {r['reason']}")
    else:
        out.append("  (no statement checked by the chosen sections)")
    errors = report.get("errors") or []
    if errors:
        out += ["", "ERRORS met and recorded (each turned a number into 'uncertified' or a verdict into "
                    "'inconclusive'):"]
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
    """Markdown: a document with the summary table, then one section per part, tables where there are tables."""
    name = _name(report)
    out = [f"# Verification of {name}", ""]
    p = report.get("provenance") or {}
    if p:
        out += [f"Made by `{p.get('command')}` (netlqr-theory {p.get('version')}) on {p.get('created')}; "
                f"system SHA-256 `{p.get('spec_sha256')}`.", ""]
    out += [f"- {line}" for line in _settings_line(report.get("settings") or {})] + [""]
    out += ["## Summary", "", f"{_counts_line(report)}.", "", "| verdict | label | statement | reason |",
            "|---|---|---|---|"]
    for r in _summary_rows(report):
        out.append(f"| **{r['verdict']}** | `{r['label']}` | {_md(r['statement'])} | {_md(r['reason'])} |")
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


def render_latex(report: dict) -> str:
    """LaTeX: the summary table (booktabs; math in math mode), with the provenance as a comment."""
    p = report.get("provenance") or {}
    lines = [f"% {escape(p.get('command', ''))}; netlqr-theory {p.get('version')}; "
             f"spec sha256 {p.get('spec_sha256')}; created {p.get('created')}"] if p else []
    rows = [[r["verdict"], f"\\texttt{{{escape(r['label'])}}}", math_text(r["statement"]), math_text(r["reason"])]
            for r in _summary_rows(report)]
    body = booktabs_table(["verdict", "label", "statement", "reason"], [], align="llp{0.3\\linewidth}p{0.4\\linewidth}")
    head, tail = body.split("\\midrule\n")
    mid = "\n".join(" & ".join(r) + r" \\" for r in rows)
    lines.append(head + "\\midrule\n" + (mid + "\n" if mid else "") + tail)
    return "\n".join(lines) + "\n"


__all__ = ["render_text", "render_markdown", "render_latex"]
