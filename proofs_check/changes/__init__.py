"""What changed between two verification sheets: every entry whose verdict, severity or finding changed.

``python -m proofs_check.changes BEFORE.json AFTER.json`` prints a markdown table (one row per entry
that changed, appeared or left the sheet) with the reason, and the two tallies side by side.  The
reason comes from the entries themselves (moved to the test suite, an alias, "cannot fail" with the
mutants that survived, the finding and its rule) or from :data:`WHY` for the changes an entry cannot
explain by itself.

>>> row = explain({"verdict": "holds"}, {"verdict": "inconclusive", "evidence": {"reason": "cannot fail: x"}}, "k")
>>> row.startswith("no mutated statement")
True
"""
from __future__ import annotations

import json

#: Reasons for particular entries (key: "label [reading part]") that their new evidence does not state.
WHY: dict[str, str] = {
    "condition:T condition [on the paper systems": "at --budget 100 a generated system with a = 1e-9 made the "
    "naive (1 - a)^T lose 3e-8 of its digits and cross epsilon; the transient is now D exp(T log1p(-a)), the "
    "statement's own quantity, and holds at budget 100",
    "equ:bar L [decreasing_order": "a new known instance (one agent, B = 0.01 I, R = diag(1e-3, 10)): L-bar with "
    "lambda_min(R), lambda_min(Q) is 0.385 against a Hessian norm of 27.5",
    "corollary:diff between C(K') and C(K) [L-bar in the decreasing_order": "the same known instance: C rises at "
    "eta = 1/L-bar (2.558 > 2.548)",
    "corollary:K' Stabilizing [eta = 1/L-bar with L-bar in the decreasing_order": "the same known instance: "
    "C(K') > C(K) at eta = 1/L-bar",
    "equ: bound on CKbf [any K'' in M^r close to K' (here K' = K and a step inside Lemma 16's radius); ||K'' - K'|| "
    "the spectral": "the spectral norm is the paper's own notation (line 75: the induced l2 norm), not a reading: "
    "the failure of the printed sqrt(d) is a step the main proof uses",
    "remark:lemma2-stricter": "the remark's own text says the main proof does not use it (rule: presentational)",
    "fig: relative performance gap with kappa and r [as printed": "the kappa curves of the committed CSV used the "
    "localized estimator while the paper's kappa panel adds Gaussian error to the exact gradient (surrogate): they "
    "are another experiment and now fail the hypothesis 'the curve is the paper's experiment'; the r curves "
    "(kappa maximal, the paper's experiment) still fail",
}


def _key(e: dict) -> str:
    return f"{e['label']} [{e['reading']}]"


def _why(key: str) -> str | None:
    for k, v in WHY.items():
        if key.startswith(k):
            return v
    return None


def explain(old: dict | None, new: dict | None, key: str) -> str:
    """The reason one entry changed."""
    w = _why(key)
    if w:
        return w
    if new is None:
        return "left the sheet"
    if old is None:
        if key.startswith("tab:theoretical_bound") and ", r = 1," not in key:
            return "new: the table at the r the paper uses it with (Lemma 2 needs |W^t(r)| for K in M^r)"
        return "new entry"
    reason = str(new.get("evidence", {}).get("reason", ""))
    if new["verdict"] == "inconclusive" and reason.startswith("cannot fail"):
        return ("no mutated statement declared with the entry was violated on its instances (the margin-shift and "
                "factor-of-the-margin mutants that killed it before are gone): " + reason[len("cannot fail: "):])
    if old.get("verdict") == "violated" and new["verdict"] == "violated":
        return (f"severity by the finding `{new.get('finding_id', '')}` and its rule (one root cause, one "
                f"severity)")
    return f"{old.get('verdict')} -> {new['verdict']}"


def table(before: dict, after: dict) -> list[str]:
    """Markdown rows for every entry whose verdict, severity or finding changed."""
    from ..registry import ALIASES, IN_TESTS

    olds = {_key(e): e for e in before["entries"]}
    news = {_key(e): e for e in after["entries"]}
    rows = ["| entry | before | after | why |", "|---|---|---|---|"]

    def cell(e: dict | None) -> str:
        if e is None:
            return "(not on the sheet)"
        sev = f", {e['severity']}" if e.get("severity") else ""
        return f"{e['verdict']}{sev}"

    for key in sorted(set(olds) | set(news)):
        o, n = olds.get(key), news.get(key)
        if o and n and (o["verdict"], o.get("severity")) == (n["verdict"], n.get("severity")):
            continue
        why = explain(o, n, key)
        if n is None:
            hit = next(((c, d) for a, b, c, d in IN_TESTS if key.startswith(f"{a} [{b}")), None)
            label = key.split(" [")[0]
            if hit:
                why = f"moved to the test suite (`{hit[1]}`): {hit[0]}"
            elif label in ALIASES:
                why = f"one check, one label: `{label}` is the equation of `{ALIASES[label]}`, checked there"
        rows.append(f"| `{key}` | {cell(o)} | {cell(n)} | {why} |".replace("||", "\\|\\|"))
    return rows


def tallies(before: dict, after: dict) -> list[str]:
    b, a = before["summary"], after["summary"]
    out = ["| | before | after |", "|---|---|---|"]
    for k in ("holds", "violated", "vacuous", "inconclusive"):
        out.append(f"| {k} | {b.get(k)} | {a.get(k)} |")
    out.append(f"| entries | {len(before['entries'])} | {len(after['entries'])} |")
    for s in ("substantive", "presentational", "reading"):
        out.append(f"| violated entries, {s} | {b['by_severity'].get(s)} | {a['by_severity'].get(s)} |")
    fa = a.get("findings", {})
    for s in ("substantive", "presentational", "reading"):
        out.append(f"| distinct findings, {s} | (not counted) | {fa.get(s)} |")
    mb, ma = b.get("mutation", {}), a.get("mutation", {})
    out.append(f"| holds with a killed mutant | {mb.get('holds_killed', '?')} of {mb.get('holds', '?')} (margin-based "
               f"mutants) | {ma.get('holds_with_statement_mutant_killed')} of {ma.get('holds')} (statement mutants) |")
    out.append(f"| \"cannot fail\" | {mb.get('demoted', '?')} | {ma.get('cannot_fail')} |")
    out.append(f"| seconds (wall clock of the run that wrote each JSON) | {before.get('seconds')} | "
               f"{after.get('seconds')} |")
    return out


def read_sheet(path: str) -> dict:
    """A verification sheet written by ``python -m proofs_check --format json``.

    Raises
    ------
    InputError
        If the file cannot be read or is not JSON (the message names the file).
    """
    from netlqr_theory.errors import InputError

    try:
        with open(path, encoding="utf-8") as fh:
            return json.loads(fh.read())
    except (OSError, ValueError) as exc:
        why = getattr(exc, "strerror", None) or exc
        raise InputError(f"cannot read the sheet {path}: {why}", culprit=path) from None


def changes_markdown(before: dict, after: dict) -> str:
    """The two tallies side by side, then one row per entry that changed."""
    return "\n".join(tallies(before, after) + [""] + table(before, after))
