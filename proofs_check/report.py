"""The verification sheet: markdown for a reader of the paper, JSON for programs.

JSON layout::

    {"command": "...", "version": "...", "budget": N,
     "summary": {"holds": .., "violated": .., "vacuous": .., "inconclusive": ..,
                 "by_severity": {"substantive": .., "presentational": .., "reading": ..},
                 "mutation": {"entries": .., "killed": .., "holds": .., "holds_killed": .., "demoted": ..}},
     "entries": [{"label", "kind", "reading", "statement", "verdict", "evidence", "hypotheses",
                  "conclusion", "finding", "derivation", "counts", "seconds",
                  "mutants": [{"description", "verdict"}, ...], "severity" (violated entries, else null),
                  "norm" (where the inequality has one), "consequence" (violated entries),
                  "instances": ["name (source)", ...]}, ...]}

Examples
--------
>>> from proofs_check.runner import EntryResult
>>> r = EntryResult("demo", "lemma", "as printed", "x >= 0", "holds", {"min_margin": 1.0}, ("x real",), "x >= 0")
>>> doc = to_json([r], command="python -m proofs_check", budget=1)
>>> doc["entries"][0]["verdict"], doc["summary"]["holds"]
('holds', 1)
>>> "| demo |" in to_markdown([r], command="python -m proofs_check", budget=1)
True
"""
from __future__ import annotations

import json
import math
from typing import Any, Sequence

from .runner import EntryResult, summary

VERDICT_MARK = {"holds": "holds", "violated": "**violated**", "vacuous": "vacuous", "inconclusive": "inconclusive"}


def _jsonable(obj: Any) -> Any:
    """Plain JSON data; objects without a JSON form become their ``repr``."""
    from netlqr_theory.cli._common import jsonable

    return json.loads(json.dumps(jsonable(obj), default=repr))


def to_json(results: Sequence[EntryResult], *, command: str, budget: int, seconds: float | None = None,
            not_applicable: Sequence[dict] | None = None) -> dict:
    """The JSON document (plain data: numbers, strings, lists, dicts; non-finite floats as strings).

    ``not_applicable`` (``netlqr proofs --spec``): the entries that do not apply to the user's system,
    each ``{"label", "reading", "reason"}``.
    """
    from netlqr_theory import __version__

    doc = {"command": command, "version": __version__, "budget": budget, "summary": summary(results),
           "entries": [r.as_dict() for r in results]}
    if not_applicable is not None:
        doc["not_applicable"] = list(not_applicable)
    if seconds is not None:
        doc["seconds"] = round(seconds, 1)
    return _jsonable(doc)


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return f"{x:.4g}"
    return str(x)


def one_line(r: EntryResult) -> str:
    """A one-line summary of the evidence."""
    ev = r.evidence
    if r.verdict == "violated":
        ce = ev.get("counterexample")
        where = ce.get("name") if isinstance(ce, dict) and "name" in ce else _short(ce)
        detail = ev.get("detail") or {}
        failed = detail.get("failed") if isinstance(detail, dict) else None
        src = ev.get("source", "")
        bits = [f"counterexample ({src}): {where}"]
        if failed:
            bits.append(f"fails: {failed}")
        if ev.get("margin") is not None:
            bits.append(f"margin {_fmt(ev['margin'])}")
        return "; ".join(bits)
    if r.verdict == "holds":
        m = ev.get("min_margin")
        return (f"{ev.get('instances_with_hypotheses', '?')} instances; smallest margin "
                f"{_fmt(m) if m is not None else 'n/a'} at {ev.get('min_margin_at')}")
    if r.verdict == "vacuous":
        return f"hypothesis never held: {ev.get('failing_hypothesis')}"
    reason = ev.get("reason", "")
    und = ev.get("undecided") or []
    if und:
        first = und[0]
        reason += f" ({first.get('instance', first.get('source'))}: {first.get('reason') or first.get('error')})"
    return reason


def _short(x: Any, n: int = 80) -> str:
    s = json.dumps(_jsonable(x)) if not isinstance(x, str) else x
    return s if len(s) <= n else s[: n - 3] + "..."


def _evidence_block(r: EntryResult) -> list[str]:
    ev = _jsonable(r.evidence)
    text = json.dumps(ev, indent=1)
    if len(text) > 4000:
        text = text[:4000] + "\n... (truncated; the JSON report has the full evidence)"
    return ["<details><summary>evidence</summary>", "", "```json", text, "```", "", "</details>"]


SEVERITY_ORDER = {"substantive": 0, "presentational": 1, "reading": 2}


def _cell(text: str) -> str:
    """A markdown table cell: a '|' in the text (norms ||.||) is escaped."""
    return str(text).replace("|", "\\|")


def _mutants_line(r: EntryResult) -> str:
    if not r.mutants:
        return "none run"
    k = sum(m.get("verdict") == "violated" for m in r.mutants)
    return f"{k} of {len(r.mutants)} killed (" + "; ".join(
        f"{m['description'].split(' (')[0]}: {m['verdict']}" for m in r.mutants) + ")"


def to_markdown(results: Sequence[EntryResult], *, command: str, budget: int, seconds: float | None = None,
                not_applicable: Sequence[dict] | None = None) -> str:
    """The markdown verification sheet: the command, the counts by verdict and severity, the substantive
    findings with their consequence, a table (violated entries first, by severity), then each entry."""
    from netlqr_theory import __version__

    s = summary(results)
    bs, mu = s["by_severity"], s["mutation"]
    out = [
        "# Verification sheet: every statement of the paper, machine-checked",
        "",
        f"Generated by `{command}` (netlqr-theory {__version__}, {budget} generated examples per entry, "
        "derandomized" + (f", {seconds:.0f} s" if seconds is not None else "") + "); do not edit by hand.",
        "",
        "Paper: Yan & Shen, *Distributed Policy Gradient for Linear Quadratic Networked Control with Limited "
        "Communication Range* (arXiv:2403.03055). Each statement is cited by its `\\label` (or a documented slug "
        "for unlabeled statements) and checked **as printed**; an ambiguous statement appears once per natural "
        "reading (a norm the paper leaves open is a reading). Verdicts: **holds** (every instance whose hypotheses "
        "held satisfies the conclusion, within the stated rounding tolerance, *and* some mutant of the conclusion "
        "was found violated on the same instances), **violated** (a counterexample, shrunk by hypothesis when "
        "generated), **vacuous** (the hypotheses never held on the instances), **inconclusive** (machinery "
        "missing, an instance undecided, or no mutant killed: \"the check could not fail on these instances\").",
        "",
        "Instances: the four paper systems of Section V-A (checks that cost more use the same construction "
        "shrunk, named `shrunk to n = ...`), the known instances of `proofs_check.known` (the library's own "
        "counterexamples, ill-conditioned, near-marginal and non-normal cases) wherever an entry takes a system, "
        "fixed instances, and instances generated by the strategies of `netlqr_theory.strategies`, steered by "
        "hypothesis `target()` toward the smallest margin. Quantities the paper defers to its unavailable "
        "supplementary are the ones *derived here* by the library; each reading says which.",
        "",
        "Severity of a violated entry: **substantive** (a constant, a condition or a conclusion the paper uses is "
        "wrong), **presentational** (typo, notation, domain as printed: the intended statement is obvious and "
        "nothing downstream changes), **reading** (fails only under a literal reading the paper evidently does "
        "not intend).",
        "",
        f"**Summary:** {s['holds']} holds, {s['violated']} violated ({bs['substantive']} substantive, "
        f"{bs['presentational']} presentational, {bs['reading']} reading), {s['vacuous']} vacuous, "
        f"{s['inconclusive']} inconclusive ({len(results)} entries).",
        "",
        f"**Mutation harness:** {mu['killed']} of {mu['entries']} entries that decided something have a mutant "
        f"killed; {mu['holds_killed']} of the {mu['holds']} entries that say \"holds\" (kill rate "
        f"{(mu['holds_killed'] / mu['holds'] * 100 if mu['holds'] else 100):.0f}%); {mu['demoted']} entries "
        "whose mutants all survived say \"inconclusive: the check could not fail on these instances\".",
        "",
        "## Substantive findings",
        "",
    ]
    subst = [r for r in results if r.verdict == "violated" and r.severity == "substantive"]
    if not subst:
        out += ["None.", ""]
    for r in subst:
        out.append(f"* `{r.label}` ({r.reading}): {one_line(r).replace('|', '/')}. *Consequence:* {r.consequence}")
    out += ["", "## All entries", "", "| label | kind | reading | verdict | severity | norm | evidence | mutants killed |",
            "|---|---|---|---|---|---|---|---|"]

    def order(r: EntryResult) -> tuple:
        return (0 if r.verdict == "violated" else 1, SEVERITY_ORDER.get(r.severity or "", 3))

    ordered = sorted(results, key=order)
    for r in ordered:
        k = sum(m.get("verdict") == "violated" for m in r.mutants)
        out.append(f"| {_cell(r.label)} | {r.kind} | {_cell(r.reading)} | {VERDICT_MARK[r.verdict]} | "
                   f"{r.severity or ''} | {_cell(r.norm)} | {_cell(one_line(r))} | {k}/{len(r.mutants)} |")
    out += ["", "## Entries", ""]
    for k, r in enumerate(ordered, 1):
        from .docs_sync import sheet_marker

        out += [f"### {k}. `{r.label}` — {r.reading}", "", sheet_marker(r.label, r.reading, r.verdict), "",
                f"*Kind:* {r.kind}. *Verdict:* {VERDICT_MARK[r.verdict]}."
                + (f" *Severity:* {r.severity}." if r.severity else ""), "",
                f"*Statement:* {r.statement}", ""]
        if r.hypotheses:
            out.append("*Hypotheses:* " + "; ".join(r.hypotheses) + ".")
            out.append("")
        out += [f"*Conclusion checked:* {r.conclusion}.", ""]
        if r.norm:
            out += [f"*Norm:* {r.norm}.", ""]
        out += [f"*Evidence:* {one_line(r)}", ""]
        if r.consequence:
            out += [f"*Consequence:* {r.consequence}", ""]
        out += [f"*Mutants:* {_mutants_line(r)}.", ""]
        if r.instances:
            out += ["*Instances:* " + "; ".join(r.instances) + ".", ""]
        if r.finding:
            out += [f"*Finding:* {r.finding}", ""]
        if r.derivation:
            out += [f"*Derivation:* {r.derivation}", ""]
        out += _evidence_block(r) + [""]
    if not_applicable:
        out += ["## Not applicable to this system", "", "| label | reading | reason |", "|---|---|---|"]
        out += [f"| {x['label']} | {x['reading']} | {x['reason']} |" for x in not_applicable]
        out.append("")
    return "\n".join(out) + "\n"


__all__ = ["to_json", "to_markdown", "one_line"]
