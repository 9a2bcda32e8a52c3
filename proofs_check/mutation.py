"""Statement mutants: every "holds" shows that its check could have failed.

Each entry declares, next to its statement, mutated statements (:class:`~proofs_check.model.Mutant`):
the paper's claim with a constant halved or divided by 10, an exponent moved by one, a term or a
hypothesis dropped, the norm replaced, the relation reversed.  They are data on the entry, fixed before
any instance is seen, and they are evaluated here by the *same* check code (:meth:`Entry.check` with the
mutant's statement parameters, :func:`~proofs_check.model.stmt`) on the *same* instances: those on which
the statement was checked and held (and, for a mutant that drops a hypothesis, those on which that
hypothesis failed).  Nothing here reads an observed margin or a counterexample.

A mutant is *killed* when it comes out "violated".  An entry none of whose mutants is killed may not say
"holds": the runner reports it "inconclusive" with a reason starting with :data:`CANNOT_FAIL`.

Each "holds" also reports its tightness: the statement's constant (:attr:`Entry.constant`) divided by
each rung of the fixed ladder :data:`~proofs_check.model.LADDER` (2, 10, 100) until it fails; "holds;
loose by more than 10x" means the claim with its constant divided by 10 still held on every instance.

Examples
--------
>>> from proofs_check.model import Entry, Conclusion, Decision, decide_le, scale
>>> sharp = Entry("demo", "lemma", "sharp", "x <= 1.5 x", (), Conclusion("x <= 1.5 x",
...               lambda x: decide_le(x, 1.5 * x * scale())), constant="the factor 1.5")
>>> [m["verdict"] for m in run_mutants(sharp, [1.0, 3.0])]
['violated', 'violated']
>>> blind = Entry("demo", "lemma", "blind", "x finite", (), Conclusion("x finite", lambda x: Decision(True)))
>>> run_mutants(blind, [1.0])
[]
"""
from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Sequence

from .model import CONSTANT, LADDER, Conclusion, Entry, Mutant, short_name, statement

#: How the reason of an entry whose mutants all survived (or that declares none) starts.
CANNOT_FAIL = "cannot fail"


def evaluate(entry: Entry, mutant: Mutant, instances: Iterable[Any]) -> dict:
    """The verdict of one mutated statement on ``instances``: ``violated`` (killed, with the instance),
    ``holds`` (survived), ``inconclusive`` (some instance undecided, none violated) or ``not applicable``
    (a declared parameter the check never reads: a defect of the entry, flagged by the tests)."""
    target = entry if mutant.test is None else dataclasses.replace(
        entry, conclusion=Conclusion(entry.conclusion.text, mutant.test))
    reads: set = set()
    held = undecided = 0
    out: dict = {"description": mutant.description, "kind": mutant.kind}
    if mutant.params:
        out["params"] = dict(mutant.params)
    if mutant.drop:
        out["dropped_hypotheses"] = list(mutant.drop)
    for inst in instances:
        with statement(dict(mutant.params), reads):
            res = target.check(inst, drop=mutant.drop)
        if res.status == "violated":
            return dict(out, verdict="violated", killed_on=short_name(inst))
        if res.status == "holds":
            held += 1
        elif res.status == "undecided":
            undecided += 1
    unread = sorted(set(mutant.params) - reads)
    if unread:
        return dict(out, verdict="not applicable", note=f"the check does not read the parameters {unread}")
    if undecided or not held:
        return dict(out, verdict="inconclusive", instances=held)
    return dict(out, verdict="holds", instances=held)


def run_mutants(entry: Entry, instances: Iterable[Any], failed: Iterable[Any] = ()) -> list[dict]:
    """Each declared mutant's description and verdict on ``instances`` (those on which the statement was
    checked and held); ``failed``: the instances whose hypotheses failed, added for mutants that drop one."""
    held, hyp_failed = list(instances), list(failed)
    return [evaluate(entry, m, held + hyp_failed if m.drop else held) for m in entry.statement_mutants]


def not_run(entry: Entry, verdict: str, why: str = "") -> list[dict]:
    """The mutants of an entry that decided nothing: they are not evaluated."""
    return [{"description": m.description, "kind": m.kind, "verdict": "not run",
             "note": why or f"the statement is {verdict} on these instances"} for m in entry.statement_mutants]


def killed(mutants: Sequence[dict]) -> bool:
    """Whether some statement mutant was killed."""
    return any(m.get("verdict") == "violated" and m.get("kind") == "statement" for m in mutants)


def cannot_fail_reason(entry: Entry, mutants: Sequence[dict]) -> str:
    """Why a statement that held on every instance is not reported "holds"."""
    if not entry.statement_mutants:
        return f"{CANNOT_FAIL}: no mutated statement is declared for this entry"
    verdicts = ", ".join(f"{m['description']}: {m['verdict']}" for m in mutants)
    return f"{CANNOT_FAIL}: none of the {len(mutants)} mutated statements was violated on these instances ({verdicts})"


def tightness(entry: Entry, instances: Sequence[Any], mutants: Sequence[dict]) -> dict:
    """The largest rung of :data:`LADDER` by which the statement's constant can be divided and still hold
    on ``instances``; reuses the verdicts of the mutants that are ladder rungs."""
    if not entry.constant:
        return {"text": "no constant to scale (the statement has no constant the ladder applies to)"}
    seen = {round(1 / m["params"][CONSTANT], 9): m["verdict"] for m in mutants
            if set(m.get("params", {})) == {CONSTANT} and not m.get("dropped_hypotheses")}
    rungs: dict = {}
    for f in LADDER:
        v = seen.get(round(f, 9)) or evaluate(entry, Mutant(f"constant / {f:g}", {CONSTANT: 1 / f}),
                                               instances)["verdict"]
        rungs[f"{f:g}"] = v
        if v != "holds":
            break
    holding = [f for f in LADDER if rungs.get(f"{f:g}") == "holds"]
    if not holding:
        first = next(iter(rungs.values()), "?")
        text = ("tight: fails with " + entry.constant + " halved" if first == "violated"
                else f"undecided with {entry.constant} halved")
        return {"text": text, "largest_factor_still_holding": 1, "ladder": rungs}
    big = max(holding)
    nxt = [f for f in LADDER if f > big]
    text = f"loose by more than {big:g}x" + (f" (fails at {nxt[0]:g}x)" if nxt and rungs.get(f"{nxt[0]:g}") ==
                                             "violated" else "")
    return {"text": text, "largest_factor_still_holding": big, "ladder": rungs}


__all__ = ["CANNOT_FAIL", "evaluate", "run_mutants", "not_run", "killed", "cannot_fail_reason", "tightness"]
