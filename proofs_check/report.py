"""The verification sheet: markdown for a reader of the paper, JSON for programs.

JSON layout::

    {"command": "...", "version": "...", "budget": N,
     "summary": {"holds": .., "violated": .., "vacuous": .., "inconclusive": ..,
                 "by_severity": {"substantive": .., "presentational": .., "reading": ..},   (violated entries)
                 "findings": {"substantive": .., "presentational": .., "reading": .., "distinct": ..},
                 "mutation": {"holds": .., "holds_with_statement_mutant_killed": .., "cannot_fail": ..}},
     "findings": [{"id", "severity", "basis", "rule", "title", "consequence", "entries": [key, ...]}, ...],
     "in_tests": [{"label", "reading", "why", "test"}, ...], "aliases": {label: label},
     "entries": [{"label", "kind", "reading", "statement", "verdict", "evidence", "hypotheses",
                  "conclusion", "finding", "derivation", "counts", "seconds",
                  "mutants": [{"description", "kind": "statement", "verdict", "params"?}, ...],
                  "sides": {"lhs", "rhs"}, "finding_id" (violated entries),
                  "severity" (violated entries, else null),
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


def plain_json(obj: Any) -> Any:
    """Plain JSON data; objects without a JSON form become their ``repr``."""
    from netlqr_theory.serialize import jsonable

    return json.loads(json.dumps(jsonable(obj), default=repr))


def to_json(results: Sequence[EntryResult], *, command: str, budget: int, seconds: float | None = None,
            not_applicable: Sequence[dict] | None = None, cpu_seconds: float | None = None) -> dict:
    """The JSON document (plain data: numbers, strings, lists, dicts; non-finite floats as strings).

    ``not_applicable`` (``netlqr proofs --spec``): the entries that do not apply to the user's system,
    each ``{"label", "reading", "reason"}``.
    """
    from netlqr_theory import __version__

    from .classify import distinct_findings
    from .registry import ALIASES, IN_TESTS

    doc = {"command": command, "version": __version__, "budget": budget, "summary": summary(results),
           "findings": distinct_findings(results), "entries": [r.as_dict() for r in results],
           "in_tests": [{"label": a, "reading": b, "why": c, "test": d} for a, b, c, d in IN_TESTS],
           "aliases": dict(ALIASES)}
    if not_applicable is not None:
        doc["not_applicable"] = list(not_applicable)
    if seconds is not None:
        doc["seconds"] = round(seconds, 1)
    if cpu_seconds is not None:
        doc["cpu_seconds"] = round(cpu_seconds, 1)
    return plain_json(doc)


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
        n = ev.get("instances_with_hypotheses", "?")
        if m is None:           # a yes/no conclusion (membership, a count): no margin to report
            return f"{n} instances, every one satisfies the conclusion (a yes/no check: no margin)"
        return f"{n} instances; smallest margin {_fmt(m)} at {ev.get('min_margin_at')}"
    if r.verdict == "vacuous":
        why = (ev.get("example") or {}).get("reason")
        return f"hypothesis never held: {ev.get('failing_hypothesis')}" + (f" ({why})" if why else "")
    reason = ev.get("reason", "")
    und = ev.get("undecided") or []
    if und:
        first = und[0]
        reason += f" ({first.get('instance', first.get('source'))}: {first.get('reason') or first.get('error')})"
    return reason


def _short(x: Any, n: int = 80) -> str:
    s = json.dumps(plain_json(x)) if not isinstance(x, str) else x
    return s if len(s) <= n else s[: n - 3] + "..."


def _evidence_block(r: EntryResult) -> list[str]:
    ev = plain_json(r.evidence)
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
        return "none declared"
    k = sum(m.get("verdict") == "violated" for m in r.mutants)
    return f"{k} of {len(r.mutants)} killed (" + "; ".join(f"{m['description']}: {m['verdict']}" for m in r.mutants) + ")"


def _tightness_line(r: EntryResult) -> str:
    ev = r.evidence
    t = (ev.get("tightness") or {}).get("text")
    rel = ev.get("min_relative_margin")
    bits = [t] if t and not t.startswith("no constant") else []
    if rel is not None:
        bits.append(f"smallest relative margin {_fmt(rel)}")
    if not bits and r.verdict == "holds":
        return "no constant to scale and no margin (a yes/no conclusion)"
    return "; ".join(bits)


def severity_rules() -> list[str]:
    """The severity rules, as the preamble states them (:data:`proofs_check.classify.RULES`)."""
    from .classify import RULES

    by: dict = {}
    for basis, (sev, rule) in RULES.items():
        by.setdefault(sev, []).append(rule)
    return [f"* **{sev}** -- " + "; or ".join(rules) + "." for sev, rules in by.items()]


def _preamble(s: dict, n: int, command: str, budget: int, seconds: float | None,
              cpu_seconds: float | None = None) -> list[str]:
    from netlqr_theory import __version__

    bs, mu, fs = s["by_severity"], s["mutation"], s["findings"]
    return [
        "# Verification sheet: every statement of the paper, machine-checked",
        "",
        f"Generated by `{command}` (netlqr-theory {__version__}, {budget} generated examples per entry, "
        "derandomized" + (f"; the run took {seconds:.0f} s" if seconds is not None else "")
        + (f" wall clock, {cpu_seconds:.0f} s of CPU" if cpu_seconds is not None else "") + "); do not edit by hand.",
        "",
        "Paper: Yan & Shen, *Distributed Policy Gradient for Linear Quadratic Networked Control with Limited "
        "Communication Range* (arXiv:2403.03055). Each statement is cited by its `\\label` (or a documented slug "
        "for unlabeled statements) and checked **as printed**; an ambiguous statement appears once per natural "
        "reading (a norm the paper leaves open is a reading; the paper's own notation, line 75, makes an unnamed "
        "matrix norm the induced l2 norm). Verdicts: **holds** (every instance whose hypotheses held satisfies the "
        "conclusion, within the stated rounding tolerance, *and* some mutated statement declared with the entry "
        "was violated on the same instances), **violated** (a counterexample, shrunk by hypothesis when "
        "generated), **vacuous** (the hypotheses never held on the instances, or the instance is degenerate: "
        "L-bar infinite, eta = 0, sigma0 = 0, each with its reason), **inconclusive** (machinery missing, an "
        "instance undecided, or \"cannot fail\": no mutated statement was violated).",
        "",
        "Mutants: each entry declares, before any data is seen, mutated statements (a constant halved or divided "
        "by 10, an exponent moved by one, a term or a hypothesis dropped, the Lyapunov convention swapped, ...), "
        "evaluated by the same check code on the same instances (`proofs_check.mutation`); none depends on an "
        "observed margin or counterexample. Each \"holds\" reports its tightness: the statement's constant divided "
        "by the fixed ladder 2, 10, 100 until it fails (\"loose by more than 10x\"), and its smallest relative "
        "margin. Each entry names how its two sides are computed (`sides`); checks whose two sides are one code "
        "path of the library are in the test suite, listed at the end.",
        "",
        "Instances: the four paper systems of Section V-A (checks that cost more use the same construction "
        "shrunk, named `shrunk to n = ...`), the known instances of `proofs_check.known` (the library's own "
        "counterexamples, ill-conditioned, near-marginal and non-normal cases) wherever an entry takes a system, "
        "fixed instances, and instances generated by the strategies of `netlqr_theory.strategies`, steered by "
        "hypothesis `target()` toward the smallest margin. Quantities the paper defers to its unavailable "
        "supplementary are the ones *derived here* by the library; each reading says which.",
        "",
        "Severity (applied mechanically by `proofs_check.classify`: a violated entry belongs to one finding, the "
        "finding has one basis, the basis fixes the severity, so one root cause has one severity everywhere; "
        "the readings of one finding are grouped under it and counted once):",
        "",
        *severity_rules(),
        "",
        f"**Summary:** {s['holds']} holds, {s['violated']} violated entries, {s['vacuous']} vacuous, "
        f"{s['inconclusive']} inconclusive ({n} entries). **Distinct findings:** {fs['distinct']} "
        f"({fs['substantive']} substantive, {fs['presentational']} presentational, {fs['reading']} reading); the "
        f"violated entries by severity: {bs['substantive']} substantive, {bs['presentational']} presentational, "
        f"{bs['reading']} reading.",
        "",
        f"**Statement mutants:** {mu['holds_with_statement_mutant_killed']} of the {mu['holds']} entries that say "
        f"\"holds\" have a mutated statement killed; {mu['cannot_fail']} entries held on every instance but could "
        "not fail (no mutated statement violated) and say \"inconclusive: cannot fail\".",
        "",
    ]


def _findings_section(results: Sequence[EntryResult]) -> list[str]:
    from .classify import distinct_findings

    out = ["## Findings", ""]
    found = distinct_findings(results)
    if not found:
        return out + ["None.", ""]
    by_key = {r.key: r for r in results}
    for k, f in enumerate(found, 1):
        out.append(f"{k}. **{f['title']}** ({f['severity']}; {f['rule']}). {f['consequence']}")
        for key in f["entries"]:
            r = by_key[key]
            out.append(f"   * `{r.label}` ({r.reading}): {one_line(r).replace('|', '/')}")
    return out + [""]


def _walk_table_section(results: Sequence[EntryResult]) -> list[str]:
    """tab:theoretical_bound row by row and r by r, rows failing at the paper's own r = 2 first."""
    import re

    rows: dict = {}
    for r in results:
        m = re.match(r"(\w+) row \((\w+)\), .*r = (\d+), t >= 1", r.reading) if r.label == "tab:theoretical_bound" else None
        if m:
            rows.setdefault(f"{m.group(1)} ({m.group(2)})", {})[int(m.group(3))] = r
    if not rows:
        return []
    rs = sorted({k for v in rows.values() for k in v})

    def rank(item):
        v = item[1]
        first = min((k for k, r in v.items() if r.verdict == "violated"), default=99)
        return (first, item[0])

    out = ["## tab:theoretical_bound at each r", "",
           "Lemma 2 needs |W^t_(i->j)(r)| for K in M^r; the paper's experiments use r = 2 and the sweep r in "
           "[2, 3, 5, 10, 20]. Rows are ranked by the smallest r at which they fail (a row failing at r = 2 fails "
           "where the paper applies it). `netlqr table walks --r R` gives the same for any graph.", "",
           "| row | " + " | ".join(f"r = {k}" for k in rs) + " | first witness where it fails |",
           "|---|" + "---|" * len(rs) + "---|"]
    for name, v in sorted(rows.items(), key=rank):
        cells = [v[k].verdict if k in v else "" for k in rs]
        bad = next((v[k] for k in rs if k in v and v[k].verdict == "violated"), None)
        wit = ""
        if bad is not None:
            det = bad.evidence.get("detail") or {}
            w = det.get("witness") if isinstance(det, dict) else None
            if isinstance(w, dict):
                wit = (f"r = {bad.reading.split('r = ')[1].split(',')[0]}: {_cell(bad.evidence.get('source', ''))} "
                       f"t = {w.get('t')}, kappa = {w.get('kappa')}, pair {w.get('i')} -> {w.get('j')}: "
                       f"{w.get('count')} walks > bound {_fmt(w.get('bound'))}")
        out.append(f"| {name} | " + " | ".join(cells) + f" | {wit} |")
    return out + [""]


def _moved_section() -> list[str]:
    from .registry import ALIASES, IN_TESTS

    out = ["## Checks of the library against itself (in the test suite, not on the sheet)", "",
           "| label | reading | why both sides are one code path | test |", "|---|---|---|---|"]
    out += [f"| {_cell(a)} | {_cell(b)} | {_cell(c)} | `{d}` |" for a, b, c, d in IN_TESTS]
    out += ["", "Labels checked under another label's entry: " + "; ".join(
        f"`{a}` (the equation of `{b}`)" for a, b in ALIASES.items()) + ".", ""]
    return out


def to_markdown(results: Sequence[EntryResult], *, command: str, budget: int, seconds: float | None = None,
                not_applicable: Sequence[dict] | None = None, cpu_seconds: float | None = None) -> str:
    """The markdown verification sheet: the command, the rules, the counts, the distinct findings with the
    entries grouped under each, the walk table by r, a table (violated entries first, by severity), each
    entry, and the checks kept in the test suite."""
    s = summary(results)
    out = _preamble(s, len(results), command, budget, seconds, cpu_seconds)
    out += _findings_section(results)
    out += _walk_table_section(results)
    out += ["## All entries", "", "| label | kind | reading | verdict | severity | norm | evidence | tightness | "
            "mutants killed |", "|---|---|---|---|---|---|---|---|---|"]

    def order(r: EntryResult) -> tuple:
        return (0 if r.verdict == "violated" else 1, SEVERITY_ORDER.get(r.severity or "", 3))

    ordered = sorted(results, key=order)
    for r in ordered:
        k = sum(m.get("verdict") == "violated" for m in r.mutants)
        out.append(f"| {_cell(r.label)} | {r.kind} | {_cell(r.reading)} | {VERDICT_MARK[r.verdict]} | "
                   f"{r.severity or ''} | {_cell(r.norm)} | {_cell(one_line(r))} | {_cell(_tightness_line(r))} | "
                   f"{k}/{len(r.mutants)} |")
    out += ["", "## Entries", ""]
    for k, r in enumerate(ordered, 1):
        out += _entry_block(k, r)
    if not_applicable:
        out += ["## Not applicable to this system", "", "| label | reading | reason |", "|---|---|---|"]
        out += [f"| {x['label']} | {x['reading']} | {x['reason']} |" for x in not_applicable]
        out.append("")
    else:
        out += _moved_section()
    return "\n".join(out) + "\n"


def _entry_block(k: int, r: EntryResult) -> list[str]:
    from .docs_sync import sheet_marker

    out = [f"### {k}. `{r.label}` — {r.reading}", "", sheet_marker(r.label, r.reading, r.verdict), "",
           f"*Kind:* {r.kind}. *Verdict:* {VERDICT_MARK[r.verdict]}."
           + (f" *Severity:* {r.severity} (finding `{r.finding_id}`)." if r.severity else ""), "",
           f"*Statement:* {r.statement}", ""]
    if r.hypotheses:
        out += ["*Hypotheses:* " + "; ".join(r.hypotheses) + ".", ""]
    out += [f"*Conclusion checked:* {r.conclusion}.", ""]
    if any(r.sides):
        out += [f"*Sides:* {r.sides[0]} against {r.sides[1]}.", ""]
    if r.norm:
        out += [f"*Norm:* {r.norm}.", ""]
    out += [f"*Evidence:* {one_line(r)}", ""]
    if r.verdict == "holds":
        out += [f"*Tightness:* {_tightness_line(r)}.", ""]
    if r.consequence:
        out += [f"*Consequence:* {r.consequence}", ""]
    out += [f"*Mutants:* {_mutants_line(r)}.", ""]
    if r.instances:
        out += ["*Instances:* " + "; ".join(r.instances) + ".", ""]
    if r.finding:
        out += [f"*Finding:* {r.finding}", ""]
    if r.derivation:
        out += [f"*Derivation:* {r.derivation}", ""]
    return out + _evidence_block(r) + [""]


__all__ = ["to_json", "to_markdown", "one_line", "severity_rules"]
