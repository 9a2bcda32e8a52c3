"""The mutation harness: every check proves it can fail.

For each entry the runner re-evaluates the conclusion, on the same instances whose hypotheses held,
under perturbations of the statement that are false wherever the check is sharp:

* ``factor`` -- the bound tightened by a factor 2 (see :class:`~proofs_check.model.Mutation`);
* ``shift`` -- the inequality's side moved by the smallest margin seen, past the rounding tolerance;
* the entry's explicit :class:`~proofs_check.model.Mutant` objects (a constant perturbed, a range
  lowered, a reading swapped), written where a conclusion is not an inequality.

A mutant is *killed* when it comes out "violated" on those instances.  An entry none of whose
mutants is killed may not say "holds": the runner reports it "inconclusive: the check could not fail
on these instances" (:func:`proofs_check.runner.run_entry`).

Examples
--------
>>> from proofs_check.model import Entry, Conclusion, Decision, decide_le
>>> sharp = Entry("demo", "lemma", "sharp", "x <= 1.5 x", (), Conclusion("x <= 1.5 x", lambda x: decide_le(x, 1.5 * x)))
>>> [m["verdict"] for m in run_mutants(sharp, [1.0, 3.0], min_margin=1.0)]
['violated', 'violated']
>>> blind = Entry("demo", "lemma", "blind", "x finite", (), Conclusion("x finite", lambda x: Decision(True)))
>>> [m["verdict"] for m in run_mutants(blind, [1.0], min_margin=None)]
['holds', 'holds']
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

from .model import Decision, Entry, Mutation, mutating

#: The reason an entry whose mutants all survived gives instead of "holds".
CANNOT_FAIL = "inconclusive: the check could not fail on these instances"


def automatic_mutations(min_margin: float | None) -> list[Mutation]:
    """The two automatic mutations of a conclusion (factor 2; shift by the smallest margin seen)."""
    m = 0.0 if min_margin is None or not math.isfinite(min_margin) else max(float(min_margin), 0.0)
    return [Mutation("factor", "the bound tightened by a factor 2 (an equality's target scaled by 1.5, a constant "
                               "the check reads divided by 2, a range one hop less)", factor=2.0),
            Mutation("shift", f"the inequality's side moved by the smallest margin seen ({m:.4g}) past its "
                              "rounding tolerance (an equality's target past its failure threshold)", shift=m)]


def _evaluate(test, instances: Sequence[Any], mutation: Mutation | None) -> dict:
    import numpy as np

    seen_true = 0
    undecided = 0
    errors: list[str] = []
    for inst in instances:
        try:
            with np.errstate(all="ignore"), mutating(mutation):
                d: Decision = test(inst)
        except Exception as exc:  # a mutant that cannot be evaluated decides nothing; the error is kept
            undecided += 1
            if len(errors) < 3:
                errors.append(f"{type(exc).__name__}: {exc}")
            continue
        if d.value is False:
            from .runner import _short

            return {"verdict": "violated", "killed_on": _short(inst)}
        if d.value is True:
            seen_true += 1
        else:
            undecided += 1
    if seen_true and not undecided:
        return {"verdict": "holds"}
    if not undecided:
        return {"verdict": "holds"}
    return {"verdict": "inconclusive", "errors": errors} if errors else {"verdict": "inconclusive"}


def run_mutants(entry: Entry, instances: Iterable[Any], *, min_margin: float | None) -> list[dict]:
    """Each mutant's description and verdict on ``instances`` (those whose hypotheses held)."""
    insts = list(instances)
    out = []
    for mut in automatic_mutations(min_margin):
        out.append({"description": mut.description, **_evaluate(entry.conclusion.test, insts, mut)})
    for mut in entry.mutants:
        out.append({"description": mut.description, **_evaluate(mut.test, insts, None)})
    return out


def not_run(entry: Entry, verdict: str) -> list[dict]:
    """The mutants of an entry that decided nothing (vacuous or inconclusive): they decide nothing either."""
    descs = [m.description for m in automatic_mutations(None)] + [m.description for m in entry.mutants]
    return [{"description": d, "verdict": verdict} for d in descs]


def killed(mutants: Sequence[dict]) -> bool:
    return any(m.get("verdict") == "violated" for m in mutants)


__all__ = ["CANNOT_FAIL", "automatic_mutations", "run_mutants", "not_run", "killed"]
