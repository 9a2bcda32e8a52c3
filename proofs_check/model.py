"""The data model of a checked statement.

A paper statement becomes an :class:`Entry`: its ``\\label`` (or slug), its
kind, the reading it is checked in, its hypotheses and its conclusion as
data (:class:`Hypothesis`, :class:`Conclusion`), and where its instances come
from (:class:`Instances`).  Each hypothesis and the conclusion is a predicate
on one instance returning a three-valued :class:`Decision`; the one rule that
combines them is :meth:`Entry.check` (an instance whose hypotheses fail says
nothing about the conclusion), and the one runner that decides entries over
many instances is :func:`proofs_check.runner.run_entry`.

Examples
--------
>>> e = Entry(label="demo", kind="lemma", reading="as printed", statement="x >= 0 implies x^2 >= 0",
...           hypotheses=(Hypothesis("x >= 0", lambda x: decide_le(0.0, x)),),
...           conclusion=Conclusion("x^2 >= 0", lambda x: decide_le(0.0, x * x)))
>>> e.check(2.0).status, e.check(-1.0).status
('holds', 'hypothesis failed')
"""
from __future__ import annotations

import contextvars
import math
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

KINDS = ("definition", "lemma", "corollary", "theorem", "condition", "table", "setup", "figure")
VERDICTS = ("holds", "violated", "vacuous", "inconclusive")
#: How much a violated entry matters (issue 15): a constant, condition or conclusion the paper uses is
#: wrong; a typo / notation / domain as printed with an obvious intended statement; or a failure only under
#: a literal reading the paper evidently does not intend.
SEVERITIES = ("substantive", "presentational", "reading")


# ------------------------------------------------------------------ mutations
@dataclass(frozen=True)
class Mutation:
    """A perturbation of an entry's conclusion, applied while its conclusion is re-evaluated.

    ``kind``:

    * ``"factor"`` -- every bound the conclusion compares against is tightened by ``factor``
      (``lhs <= rhs`` becomes ``lhs <= rhs / factor`` for ``rhs > 0``, ``lhs <= factor rhs`` for
      ``rhs < 0``); every target of an equality is scaled by ``1 + 1/factor``; a constant the check
      reads through :func:`mutated_constant` is divided by ``factor``; a range read through
      :func:`mutated_range` is lowered by one;
    * ``"shift"`` -- every inequality's side is moved past its tolerance by ``shift`` (the smallest
      margin seen on the instances), so the tightest instance must fail; an equality's target is moved
      past its failure threshold.

    A mutant that still comes out "holds" on the instances is *not killed*: the check could not tell
    the perturbed statement from the true one there.
    """

    kind: str
    description: str
    factor: float = 2.0
    shift: float = 0.0


_ACTIVE: contextvars.ContextVar[Mutation | None] = contextvars.ContextVar("proofs_check_mutation", default=None)


def active_mutation() -> Mutation | None:
    """The mutation being applied to the conclusion under evaluation (None normally)."""
    return _ACTIVE.get()


class mutating:
    """Context manager: evaluate conclusions under ``mutation``."""

    def __init__(self, mutation: Mutation | None) -> None:
        self.mutation = mutation
        self._token = None

    def __enter__(self) -> Mutation | None:
        self._token = _ACTIVE.set(self.mutation)
        return self.mutation

    def __exit__(self, *exc: Any) -> None:
        _ACTIVE.reset(self._token)


def mutated_constant(value: float, *, upper: bool = True) -> float:
    """A constant of a bound as the active mutation perturbs it.

    ``upper``: the constant enters an upper bound (a smaller value is a stronger claim), else a lower
    bound.  Unchanged when no mutation is active.

    >>> with mutating(Mutation("factor", "demo", factor=4.0)):
    ...     mutated_constant(8.0), mutated_constant(8.0, upper=False)
    (2.0, 32.0)
    >>> mutated_constant(8.0)
    8.0
    """
    m = _ACTIVE.get()
    if m is None:
        return value
    f = m.factor if m.kind == "factor" else 1.0 + 1e-3 + abs(m.shift)
    return value / f if upper else value * f


def mutated_range(k: int) -> int:
    """A range (hops) as the active mutation perturbs it: one hop less under any mutation."""
    return k - 1 if _ACTIVE.get() is not None else k


def _tighten_le(lhs: float, rhs: float, tol: float, m: Mutation) -> float:
    """The right side of ``lhs <= rhs`` under the mutation ``m``."""
    if m.kind == "factor":
        if rhs > 0:
            return rhs / m.factor
        if rhs < 0:
            return rhs * m.factor
        return rhs
    return rhs - (max(m.shift, 0.0) + 2.0 * tol + 1e-12 * max(abs(lhs), abs(rhs), 1e-300))


@dataclass(frozen=True)
class Decision:
    """A three-valued answer with its evidence.

    ``value`` is True (holds), False (fails) or None (undecided);
    ``margin`` is the slack (positive when it holds, negative when it fails)
    in the units of ``detail`` or relative when ``relative`` is set.
    """

    value: bool | None
    margin: float | None = None
    detail: dict = field(default_factory=dict)
    reason: str | None = None
    relative: bool = False


def _finite(x: float) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def decide_le(lhs: float, rhs: float, *, rtol: float = 1e-9, atol: float = 0.0, **detail: Any) -> Decision:
    """Decide ``lhs <= rhs`` up to the rounding tolerance ``atol + rtol * max(|lhs|, |rhs|)``.

    It holds when ``lhs <= rhs + tol`` and fails when ``lhs > rhs + tol``; a
    non-finite side (other than a harmless ``-inf`` / ``+inf``) is undecided.
    The margin is ``rhs - lhs``.

    >>> decide_le(1.0, 2.0).value, decide_le(2.0, 1.0).value, decide_le(1.0, 1.0 - 1e-12).value
    (True, False, True)
    """
    lhs, rhs = float(lhs), float(rhs)
    d = dict(detail, lhs=lhs, rhs=rhs)
    if math.isnan(lhs) or math.isnan(rhs):
        return Decision(None, None, d, reason="a side is NaN")
    if lhs == -math.inf or rhs == math.inf:
        return Decision(True, math.inf, d)
    if not (_finite(lhs) and _finite(rhs)):
        return Decision(False if (lhs == math.inf and _finite(rhs)) else None, None, d,
                        reason=None if lhs == math.inf and _finite(rhs) else "non-finite side")
    tol = atol + rtol * max(abs(lhs), abs(rhs))
    m = _ACTIVE.get()
    if m is not None:
        rhs = _tighten_le(lhs, rhs, tol, m)
        d["mutated_rhs"] = rhs
    d["tolerance"] = tol
    return Decision(lhs <= rhs + tol, rhs - lhs, d)


def decide_lt(lhs: float, rhs: float, *, rtol: float = 1e-9, atol: float = 0.0, **detail: Any) -> Decision:
    """Decide the strict ``lhs < rhs``: holds beyond the tolerance, fails at or past ``rhs``,
    undecided inside the tolerance band below ``rhs``.

    >>> decide_lt(1.0, 2.0).value, decide_lt(2.0, 2.0).value, decide_lt(2.0 - 1e-13, 2.0).value
    (True, False, None)
    """
    lhs, rhs = float(lhs), float(rhs)
    d = dict(detail, lhs=lhs, rhs=rhs)
    if math.isnan(lhs) or math.isnan(rhs):
        return Decision(None, None, d, reason="a side is NaN")
    if lhs == -math.inf and rhs > -math.inf or rhs == math.inf and lhs < math.inf:
        return Decision(True, math.inf, d)
    if not (_finite(lhs) and _finite(rhs)):
        return Decision(False if lhs >= rhs else None, None, d, reason="non-finite side")
    tol = atol + rtol * max(abs(lhs), abs(rhs))
    m = _ACTIVE.get()
    if m is not None:
        rhs = _tighten_le(lhs, rhs, tol, m)
        d["mutated_rhs"] = rhs
    d["tolerance"] = tol
    if lhs >= rhs:
        return Decision(False, rhs - lhs, d)
    if lhs < rhs - tol:
        return Decision(True, rhs - lhs, d)
    return Decision(None, rhs - lhs, d, reason="within rounding of equality")


def decide_close(a: Any, b: Any, *, rtol: float = 1e-8, atol: float = 0.0, fail_factor: float = 100.0,
                 **detail: Any) -> Decision:
    """Decide ``a == b`` (arrays allowed) in floating point.

    Holds when ``max|a - b| <= tol = atol + rtol * max(|a|, |b|)``; fails when
    the discrepancy exceeds ``fail_factor * tol``; undecided in between.
    The margin is ``tol - max|a - b|``.

    >>> decide_close(1.0, 1.0 + 1e-12).value, decide_close(1.0, 1.1).value
    (True, False)
    """
    import numpy as np

    a = np.asarray(a, float)
    b = np.asarray(b, float)
    err = float(np.max(np.abs(a - b))) if a.size else 0.0
    scale = float(max(np.max(np.abs(a)) if a.size else 0.0, np.max(np.abs(b)) if b.size else 0.0))
    tol = atol + rtol * scale
    m = _ACTIVE.get()
    if m is not None and math.isfinite(err):
        if m.kind == "factor":
            b = b * (1.0 + 1.0 / m.factor)
        else:
            b = b + (2.0 * fail_factor * tol + 2.0 * err + 1e-12 * max(scale, 1e-300))
        err = float(np.max(np.abs(a - b))) if a.size else 0.0
    d = dict(detail, discrepancy=err, scale=scale, tolerance=tol)
    if not math.isfinite(err):
        return Decision(None, None, d, reason="non-finite values")
    if err <= tol:
        return Decision(True, tol - err, d)
    if err > fail_factor * tol:
        return Decision(False, tol - err, d)
    return Decision(None, tol - err, d, reason="discrepancy between the tolerance and its failure threshold")


def all_of(decisions: Iterable[tuple[str, Decision]]) -> Decision:
    """Conjunction: False if any part fails, None if any is undecided, else True.

    The margin is the smallest part margin; the detail names each part, and
    ``detail['failed']`` the first failing part.
    """
    parts = list(decisions)
    detail: dict = {}
    margin = math.inf
    value: bool | None = True
    reason = None
    for name, d in parts:
        detail[name] = {"value": d.value, "margin": d.margin, **d.detail}
        if d.reason:
            detail[name]["reason"] = d.reason
        if d.margin is not None and d.margin < margin:
            margin = d.margin
        if d.value is False and value is not False:
            value = False
            detail["failed"] = name
            reason = d.reason
        elif d.value is None and value is True:
            value = None
            reason = f"{name}: {d.reason}"
    return Decision(value, None if margin == math.inf else margin, detail, reason)


@dataclass(frozen=True)
class Hypothesis:
    """A hypothesis of a statement: a name and a predicate on an instance."""

    text: str
    test: Callable[[Any], Decision]


@dataclass(frozen=True)
class Conclusion:
    """The conclusion of a statement: a text and a predicate on an instance."""

    text: str
    test: Callable[[Any], Decision]


@dataclass(frozen=True)
class Mutant:
    """An explicit mutant of a conclusion: a perturbed statement that must come out violated.

    ``test`` replaces the conclusion's predicate on the instances whose hypotheses held.
    """

    description: str
    test: Callable[[Any], Decision]


@dataclass(frozen=True)
class Instances:
    """Where the instances of an entry come from.

    paper : callable returning an iterable of instances
        The four paper systems (or objects built from them), cheap enough for
        every run.
    generated : callable returning a hypothesis strategy, or None
        Generated instances, searched for a counterexample (and shrunk).
    explicit : callable returning an iterable of instances
        Fixed instances (symbolic values, the paper's own numbers).
    known : bool or None
        Whether the registry of known instances (:mod:`proofs_check.known`: the library's own
        counterexamples, ill-conditioned and near-marginal cases) applies.  ``None`` (default):
        it applies when the entry's instances are :class:`~proofs_check.instances.Case` objects.
    """

    paper: Callable[[], Iterable[Any]] | None = None
    generated: Callable[[], Any] | None = None
    explicit: Callable[[], Iterable[Any]] | None = None
    known: bool | None = None


@dataclass(frozen=True)
class Outcome:
    """One instance checked: ``status`` is ``holds``, ``violated``, ``hypothesis failed`` or ``undecided``."""

    status: str
    decision: Decision | None = None
    failed_hypothesis: str | None = None
    hypothesis_decision: Decision | None = None
    error: str | None = None


@dataclass(frozen=True)
class Entry:
    """One statement of the paper in one reading.

    Parameters
    ----------
    label : str
        The paper's ``\\label`` or a documented slug (:mod:`proofs_check.labels`).
    kind : str
        One of :data:`KINDS`.
    reading : str
        Which reading of the statement is checked ("as printed", or the
        alternative reading and why).
    statement : str
        The statement, paraphrased close to the print.
    hypotheses : tuple of Hypothesis
    conclusion : Conclusion
    instances : Instances
    requires : tuple of str
        Library modules the check needs; while one cannot be imported the
        entry is inconclusive.
    finding : str
        What the check shows about the paper, when it is a finding.
    derivation : str
        Any derivation "derived here" the check relies on.
    mutants : tuple of Mutant
        Explicit mutants of the conclusion, run besides the automatic ones
        (:class:`Mutation`); see :mod:`proofs_check.mutation`.
    severity : str
        For an entry found violated: one of :data:`SEVERITIES` (else looked up in
        :mod:`proofs_check.classify`).
    consequence : str
        What a violation means for the paper's theorem (substantive entries).
    norm : str
        The norm of the inequality checked, where it has one.
    """

    label: str
    kind: str
    reading: str
    statement: str
    hypotheses: tuple[Hypothesis, ...]
    conclusion: Conclusion
    instances: Instances = field(default_factory=Instances)
    requires: tuple[str, ...] = ()
    finding: str = ""
    derivation: str = ""
    mutants: tuple[Mutant, ...] = ()
    severity: str = ""
    consequence: str = ""
    norm: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"entry {self.label!r}: kind {self.kind!r} is not one of {KINDS}")
        if self.severity and self.severity not in SEVERITIES:
            raise ValueError(f"entry {self.label!r}: severity {self.severity!r} is not one of {SEVERITIES}")

    @property
    def key(self) -> str:
        return f"{self.label} [{self.reading}]"

    def check(self, instance: Any) -> Outcome:
        """Check one instance: hypotheses in order, then the conclusion.

        A hypothesis that fails (or cannot be decided) makes the instance say
        nothing; an exception inside a predicate makes it undecided with the
        error recorded (never a verdict).  Floating-point warnings are silenced:
        the predicates decide non-finite values explicitly.
        """
        import numpy as np

        with np.errstate(all="ignore"):
            return self._check(instance)

    def _check(self, instance: Any) -> Outcome:
        for h in self.hypotheses:
            try:
                d = h.test(instance)
            except Exception as exc:  # a predicate that cannot be evaluated decides nothing
                return Outcome("undecided", failed_hypothesis=h.text, error=_err(exc))
            if d.value is False:
                return Outcome("hypothesis failed", failed_hypothesis=h.text, hypothesis_decision=d)
            if d.value is None:
                return Outcome("undecided", failed_hypothesis=h.text, hypothesis_decision=d,
                               error=d.reason or "hypothesis undecided")
        try:
            d = self.conclusion.test(instance)
        except Exception as exc:
            return Outcome("undecided", error=_err(exc))
        if d.value is True:
            return Outcome("holds", d)
        if d.value is False:
            return Outcome("violated", d)
        return Outcome("undecided", d, error=d.reason or "conclusion undecided")


def _err(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" ({tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


__all__ = ["KINDS", "VERDICTS", "SEVERITIES", "Mutation", "Mutant", "mutating", "active_mutation",
           "mutated_constant", "mutated_range", "Decision", "decide_le", "decide_lt", "decide_close", "all_of", "Hypothesis",
           "Conclusion", "Instances", "Outcome", "Entry"]
