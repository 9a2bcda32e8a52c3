"""Check your own claim with the harness the sheet uses: instances, statement mutants, an honest verdict.

:func:`check_claim` turns ``lhs(x) <relation> rhs(x)`` over a list of instances (or a hypothesis
strategy, searched and shrunk) into a one-off :class:`~proofs_check.model.Entry` and decides it with
:func:`proofs_check.runner.run_entry`, the runner of the verification sheet: the same rounding
tolerance, the same hypothesis search, the same statement mutants.  A claim that held on every instance
says "holds" only when one of its mutated statements was violated on the same instances; otherwise it
says "inconclusive" with a reason starting ``cannot fail`` (``0 <= 1`` cannot fail, whatever the
instances).

Default mutants (``mutants=None``), fixed by the relation before any instance is seen:

==========  =========================================
relation    mutated statements
==========  =========================================
``<=, <``   ``rhs`` times 1/2; ``rhs`` times 1/10
``>=, >``   ``rhs`` times 2; ``rhs`` times 10
``==``      ``rhs`` times 1.5
==========  =========================================

User mutants are ``(description, lhs, rhs)`` triples, evaluated the same way.  ``lhs`` and ``rhs`` may
return floats or certified enclosures (:class:`netlqr_theory.certify.enclosure.Enclosure`, a python-flint
``arb``, or a ``(lo, hi)`` pair); with an enclosure the comparison is decided only when the enclosures
separate, else the instance is undecided.

Floating point decides a point comparison only inside :data:`SAFE_RANGE` (nonzero magnitudes from
1.5e-154 to 1.3e154, where squares and products neither underflow nor overflow): an instance holding
numbers outside it, or whose computed sides fall outside it, is degenerate for the check and skipped
with that reason (hypothesis's float strategies draw such numbers often; ``numpy.linalg.norm`` of a
matrix of 1e-200 entries is 0, which would otherwise be reported as a counterexample to a true
inequality).  Return enclosures to decide such instances.

Examples
--------
>>> import numpy as np
>>> mats = [np.array([[0.0, 2.0], [0.0, 0.0]]), np.diag([1.0, 0.5]), np.array([[1.0, 1.0], [-1.0, 1.0]])]
>>> res = check_claim(lambda M: max(abs(np.linalg.eigvals(M))), lambda M: np.linalg.norm(M), mats)
>>> res.verdict, [m["verdict"] for m in res.mutants]
('holds', ['violated', 'violated'])
>>> check_claim(lambda x: 0.0, lambda x: 1.0, [1, 2, 3]).reason.startswith("cannot fail")
True
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .model import Conclusion, Decision, Degenerate, Entry, Instances, Mutant, decide_close, decide_le, decide_lt, scale, short_name
from .model import stmt as param

RELATIONS = ("<=", "<", ">=", ">", "==")
#: The default mutated statements of each relation: (description, factor of rhs).
DEFAULT_MUTANTS: dict[str, tuple[tuple[str, float], ...]] = {
    "<=": (("rhs x 1/2", 0.5), ("rhs x 1/10", 0.1)), "<": (("rhs x 1/2", 0.5), ("rhs x 1/10", 0.1)),
    ">=": (("rhs x 2", 2.0), ("rhs x 10", 10.0)), ">": (("rhs x 2", 2.0), ("rhs x 10", 10.0)),
    "==": (("rhs x 1.5", 1.5),),
}


@dataclass(frozen=True)
class ClaimResult:
    """The verdict on a claim, with its evidence.

    verdict : str
        ``"holds"``, ``"violated"``, ``"vacuous"`` or ``"inconclusive"``.
    reason : str
        One sentence: why (a counterexample, "cannot fail: ...", an undecided instance).
    mutants : list of dict
        Each mutated statement: ``{"description", "kind": "statement", "verdict", ...}``.
    counterexample : Any
        The instance violating the claim (shrunk by hypothesis when generated), when violated.
    evidence : dict
        The runner's evidence (smallest margin, tightness, counts).
    """

    verdict: str
    reason: str
    mutants: list = field(default_factory=list)
    counterexample: Any = None
    evidence: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        from .report import plain_json

        return plain_json({"verdict": self.verdict, "reason": self.reason, "mutants": list(self.mutants),
                          "counterexample": self.counterexample, "evidence": self.evidence})


def _bounds(x: Any) -> tuple[float, float]:
    """``(lo, hi)`` of a float, an Enclosure (``lo``/``hi``), a python-flint arb (``lower()``/``upper()``) or a pair."""
    if isinstance(x, (tuple, list)) and len(x) == 2:
        return float(x[0]), float(x[1])
    if hasattr(x, "lo") and hasattr(x, "hi"):
        return float(x.lo), float(x.hi)
    if callable(getattr(x, "lower", None)) and callable(getattr(x, "upper", None)) and not isinstance(x, str):
        return float(x.lower()), float(x.upper())
    v = float(x)
    return v, v


def _times(b: tuple[float, float], f: float) -> tuple[float, float]:
    lo, hi = b[0] * f, b[1] * f
    return (lo, hi) if lo <= hi else (hi, lo)


def _decide(relation: str, a: tuple[float, float], b: tuple[float, float]) -> Decision:
    """``a <relation> b`` for enclosures (points when lo == hi; floats get the sheet's rounding tolerance)."""
    if relation in (">=", ">"):
        relation, a, b = {">=": "<=", ">": "<"}[relation], b, a
    if a[0] == a[1] and b[0] == b[1]:
        if relation == "<=":
            return decide_le(a[0], b[0])
        if relation == "<":
            return decide_lt(a[0], b[0])
        return decide_close(a[0], b[0])
    if any(math.isnan(v) for v in a + b):
        return Decision(None, reason="an enclosure is NaN")
    detail = {"lhs": list(a), "rhs": list(b)}
    if relation == "==":
        if a[1] < b[0] or b[1] < a[0]:
            return Decision(False, None, detail)
        return Decision(None, None, detail, reason="the enclosures overlap: equality cannot be certified")
    strict = relation == "<"
    if (a[1] < b[0]) if strict else (a[1] <= b[0]):
        return Decision(True, b[0] - a[1], detail)
    if (a[0] >= b[1]) if strict else (a[0] > b[1]):
        return Decision(False, b[1] - a[0], detail)
    return Decision(None, None, detail, reason="the enclosures overlap")


#: Where binary64 decides a claim: nonzero magnitudes between the square roots of the smallest normal and
#: the largest finite number, so that a product or a square of two of them neither underflows nor
#: overflows (``sqrt(2.2e-308) = 1.5e-154``, ``sqrt(1.8e308) = 1.3e154``).  Outside it a computed side can
#: be wrong by 100 % (``numpy.linalg.norm`` of a matrix of 1e-200 entries is 0), so such an instance is
#: degenerate for the check: it is reported as such, never as a counterexample.
SAFE_RANGE = (math.sqrt(sys.float_info.min), math.sqrt(sys.float_info.max))


def _unsafe(v: float) -> bool:
    a = abs(v)
    return math.isfinite(a) and a != 0.0 and not (SAFE_RANGE[0] <= a <= SAFE_RANGE[1])


def _unsafe_instance(x: Any, depth: int = 0) -> bool:
    """Whether a float, a real array or a (nested, short) list/tuple of them holds a number outside
    :data:`SAFE_RANGE`."""
    if isinstance(x, float):
        return _unsafe(x)
    if isinstance(x, np.ndarray) and x.dtype.kind == "f":
        a = np.abs(x[np.isfinite(x)])
        return bool(np.any((a > 0) & ((a < SAFE_RANGE[0]) | (a > SAFE_RANGE[1]))))
    if isinstance(x, (list, tuple)) and depth < 3 and len(x) <= 10_000:
        return any(_unsafe_instance(y, depth + 1) for y in x)
    return False


def _unsafe_sides(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Point values outside :data:`SAFE_RANGE` (enclosures carry their own error bounds)."""
    if a[0] != a[1] or b[0] != b[1]:
        return False
    return _unsafe(a[0]) or _unsafe(b[0])


def _conclusion(lhs: Callable, rhs: Callable, relation: str) -> Callable[[Any], Decision]:
    def test(x: Any) -> Decision:
        if _unsafe_instance(x):
            raise Degenerate("the instance holds numbers outside [1.5e-154, 1.3e154], where squares "
                             "underflow or overflow in binary64: floating point, not the claim, would decide it")
        a = _bounds(lhs(x))
        b = _times(_bounds(rhs(x)), scale() * float(param("rhs_factor", 1.0)))
        if _unsafe_sides(a, b):
            raise Degenerate(f"a side lies outside [1.5e-154, 1.3e154] (lhs = {a[0]:.3g}, rhs = {b[0]:.3g}): "
                             "floating point cannot decide the claim here")
        return _decide(relation, a, b)
    return test


def check_claim(lhs: Callable[[Any], Any], rhs: Callable[[Any], Any], instances: Iterable[Any] | Any,
                relation: str = "<=", budget: int = 50,
                mutants: Sequence[tuple[str, Callable, Callable]] | None = None) -> ClaimResult:
    """Decide ``lhs(x) <relation> rhs(x)`` for every instance ``x`` (see the module docstring).

    Parameters
    ----------
    lhs, rhs : callable of one instance
        Each returns a float or a certified enclosure.
    instances : list of instances, or a hypothesis strategy
        A strategy is searched for a counterexample (``budget`` examples, derandomized) and a
        counterexample is shrunk.
    relation : str
        One of ``"<="``, ``"<"``, ``">="``, ``">"``, ``"=="``.
    budget : int
        Examples drawn from a strategy.
    mutants : sequence of (description, lhs, rhs), optional
        Mutated statements; default: :data:`DEFAULT_MUTANTS` for the relation.

    Returns
    -------
    ClaimResult

    Raises
    ------
    netlqr_theory.errors.InputError
        On an unknown relation, a non-callable side, a negative budget or a malformed mutant.
    """
    from netlqr_theory.errors import InputError

    from .runner import run_entry

    if relation not in RELATIONS:
        raise InputError(f"relation must be one of {RELATIONS}, got {relation!r}", culprit="relation")
    if not (callable(lhs) and callable(rhs)):
        raise InputError("lhs and rhs must be callables of one instance", culprit="lhs" if not callable(lhs) else "rhs")
    if not isinstance(budget, int) or budget < 0:
        raise InputError(f"budget must be a non-negative integer, got {budget!r}", culprit="budget")
    if mutants is None:
        muts = tuple(Mutant(f"{d} (the default mutant of '{relation}')", {"rhs_factor": f})
                     for d, f in DEFAULT_MUTANTS[relation])
    else:
        muts = []
        for k, m in enumerate(mutants):
            if not (isinstance(m, (tuple, list)) and len(m) == 3 and callable(m[1]) and callable(m[2])):
                raise InputError(f"mutants[{k}] must be a (description, lhs, rhs) triple", culprit="mutants")
            muts.append(Mutant(str(m[0]), test=_conclusion(m[1], m[2], relation)))
        muts = tuple(muts)
    text = f"lhs(x) {relation} rhs(x)"
    if hasattr(instances, "example") and hasattr(instances, "map"):       # a hypothesis strategy
        inst = Instances(generated=lambda: instances, known=False)
    else:
        items = list(instances)
        inst = Instances(explicit=lambda: items, known=False)
    entry = Entry("user claim", "lemma", "as given", text, (), Conclusion(text, _conclusion(lhs, rhs, relation)),
                  inst, mutants=muts, sides=("lhs (the user's callable)", "rhs (the user's callable)"))
    res = run_entry(entry, budget=budget)
    ev = dict(res.evidence)
    if res.verdict == "violated":
        reason = f"violated: counterexample ({ev.get('source', '')}): {short_name(res.witness)}"
    elif res.verdict == "holds":
        t = (ev.get("tightness") or {}).get("text", "")
        reason = (f"holds on {ev.get('instances_with_hypotheses')} instances; a mutated statement was violated "
                  f"({next(m['description'] for m in res.mutants if m['verdict'] == 'violated')})"
                  + (f"; {t}" if t and not t.startswith("no constant") else ""))
    else:
        reason = str(ev.get("reason", res.verdict))
    return ClaimResult(res.verdict, reason, [dict(m) for m in res.mutants], res.witness, ev)


__all__ = ["check_claim", "ClaimResult", "RELATIONS", "DEFAULT_MUTANTS"]
