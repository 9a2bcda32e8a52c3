"""One source of truth: the verdict statements of docs/ against the verification sheet.

The sheet (docs/proofs_report.md, generated) carries one machine-readable line per entry::

    <!-- verdict: LABEL [READING] -> VERDICT -->

and every verdict statement in docs/ (decay/, bounds.md, walks.md, theory/) carries a marker next to it::

    <!-- verdict: LABEL | A PART OF THE READING -> VERDICT -->

naming exactly one entry.  The generated decay pages (``docs/decay/*.md``) are read through their rows
(:data:`DECAY_ROWS`).  :func:`disagreements` lists every marker whose verdict differs from the sheet's,
every marker naming no entry or several, and every decay row contradicting the sheet;
``tests/test_proofs_sync.py`` fails on any of them.

>>> parse_doc_markers("text <!-- verdict: equ:bar L | as_printed -> violated --> more")
[('equ:bar L', 'as_printed', 'violated', 1)]
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHEET = ROOT / "docs" / "proofs_report.md"
#: The docs whose verdict statements are kept in step with the sheet.
DOCS = ("docs/bounds.md", "docs/walks.md", "docs/theory/*.md", "docs/decay/*.md", "docs/proofs_changes.md")

_SHEET_RE = re.compile(r"<!-- verdict: (.+?) \[(.*)\] -> (holds|violated|vacuous|inconclusive) -->")
_DOC_RE = re.compile(r"<!-- verdict: (.+?) \| (.+?) -> (holds|violated|vacuous|inconclusive) -->")

#: Rows of the generated decay pages and the sheet entry each one speaks for (K0 sections only):
#: (row prefix, entry label, reading part).  A "vacuous" row says nothing and agrees with any verdict.
DECAY_ROWS = (
    ("| lem:conditionsForLQR2 (tightest) statement", "lem:conditionsForLQR2", "tightest constants found, rate"),
)


#: Verdict sentences of generated pages that carry no marker (regenerating them would drop it):
#: (file, phrase, entry label, reading part, the verdict the phrase states).
PHRASES = (
    ("docs/bounds.md", "so every ED-dependent quantity (third term, descent term, kappa limit, performance bound) "
     "is vacuous", "theorem:main theorem", "with the paper's simulation parameters", "vacuous"),
)


def sheet_marker(label: str, reading: str, verdict: str) -> str:
    return f"<!-- verdict: {label} [{reading}] -> {verdict} -->"


def parse_sheet(text: str) -> dict[tuple[str, str], str]:
    return {(m.group(1), m.group(2)): m.group(3) for m in _SHEET_RE.finditer(text)}


def parse_doc_markers(text: str) -> list[tuple[str, str, str, int]]:
    out = []
    for k, line in enumerate(text.splitlines(), 1):
        for m in _DOC_RE.finditer(line):
            out.append((m.group(1).strip(), m.group(2).strip(), m.group(3), k))
    return out


def _doc_files() -> list[Path]:
    files: list[Path] = []
    for pat in DOCS:
        files += sorted(ROOT.glob(pat))
    return [f for f in files if f.exists()]


def _decay_rows(text: str) -> list[tuple[str, str, str, int]]:
    out = []
    section = None
    for k, line in enumerate(text.splitlines(), 1):
        if line.startswith("## "):
            section = line[3:].strip()
        if section != "K0":
            continue
        for prefix, label, part in DECAY_ROWS:
            if line.startswith(prefix):
                cells = [c.strip() for c in line.strip().strip("|").split("|")]
                verdict = cells[2] if len(cells) > 2 else ""
                out.append((label, part, verdict, k))
    return out


def disagreements(sheet_text: str | None = None) -> list[str]:
    """Every place where docs/ and the sheet disagree (empty when they agree)."""
    text = SHEET.read_text() if sheet_text is None else sheet_text
    sheet = parse_sheet(text)
    if not sheet:
        return [f"{SHEET.relative_to(ROOT)} carries no verdict markers (regenerate it)"]
    bad = []
    for f in _doc_files():
        body = f.read_text()
        items = parse_doc_markers(body)
        if f.parent.name == "decay":
            items += [x for x in _decay_rows(body) if x[2] != "vacuous"]
        rel = str(f.relative_to(ROOT))
        for fname, phrase, label, part, verdict in PHRASES:
            if fname == rel and phrase in body:
                items.append((label, part, verdict, body[:body.index(phrase)].count("\n") + 1))
        for label, part, verdict, line in items:
            hits = [(k, v) for k, v in sheet.items() if k[0] == label and part in k[1]]
            where = f"{f.relative_to(ROOT)}:{line}"
            if len(hits) != 1:
                bad.append(f"{where}: '{label} | {part}' names {len(hits)} sheet entries (it must name one)")
            elif hits[0][1] != verdict:
                bad.append(f"{where}: says {verdict} for {label} [{hits[0][0][1]}], the sheet says {hits[0][1]}")
    return bad


__all__ = ["SHEET", "DOCS", "DECAY_ROWS", "PHRASES", "sheet_marker", "parse_sheet", "parse_doc_markers", "disagreements"]
