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
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

KINDS = ("definition", "lemma", "corollary", "theorem", "condition", "table", "setup", "figure")
VERDICTS = ("holds", "violated", "vacuous", "inconclusive")
#: How much a violated entry matters (issue 15): a constant, condition or conclusion the paper uses is
#: wrong; a typo / notation / domain as printed with an obvious intended statement; or a failure only under
#: a literal reading the paper evidently does not intend.
SEVERITIES = ("substantive", "presentational", "reading")


# ------------------------------------------------------------------ statement parameters
_PARAMS: contextvars.ContextVar[dict | None] = contextvars.ContextVar("proofs_check_statement", default=None)
_READS: contextvars.ContextVar[set | None] = contextvars.ContextVar("proofs_check_reads", default=None)

#: The parameter a declared ladder scales (:attr:`Entry.constant`): 1 as printed; a factor below 1 makes the
#: statement's constant smaller (a stronger upper bound, a weaker lower bound is never used).
CONSTANT = "constant"
#: The fixed ladder of factors a "holds" is tested at (declared here, before any data): tightness is the
#: largest rung at which the statement with its constant divided by the rung still holds.
LADDER = (2.0, 10.0, 100.0)


def stmt(name: str, default: Any) -> Any:
    """A constant, exponent or range of the statement: ``default`` as printed, or the value a declared
    :class:`Mutant` sets while it is evaluated.

    >>> stmt("C", 2.0)
    2.0
    >>> with statement({"C": 1.0}):
    ...     stmt("C", 2.0)
    1.0
    """
    reads = _READS.get()
    if reads is not None:
        reads.add(name)
    p = _PARAMS.get()
    if p is None or name not in p:
        return default
    return p[name]


def scale() -> float:
    """The factor of the statement's constant (:data:`CONSTANT`): 1 as printed, ``1/2`` when a mutant halves it."""
    return float(stmt(CONSTANT, 1.0))


class statement:
    """Context manager: evaluate checks with the statement parameters ``params`` (a mutated statement);
    ``reads`` (a set) collects the parameter names the check read."""

    def __init__(self, params: dict | None, reads: set | None = None) -> None:
        self.params, self.reads = params, reads
        self._tokens: tuple = ()

    def __enter__(self) -> "statement":
        self._tokens = (_PARAMS.set(self.params), _READS.set(self.reads))
        return self

    def __exit__(self, *exc: Any) -> None:
        _PARAMS.reset(self._tokens[0])
        _READS.reset(self._tokens[1])


class Degenerate(Exception):
    """Raised by a check when a hypothesis of the statement makes a quantity infinite, zero or undefined on
    this instance (L-bar = inf, eta = 1/L-bar = 0, sigma0 = 0 ...): the instance is vacuous with this reason,
    never a finding."""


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
    relative_margin: float | None = None


def _rel(margin: float, a: float, b: float) -> float | None:
    """``margin / max(|a|, |b|)`` (None when both sides are zero or not finite)."""
    s = max(abs(a), abs(b))
    if not (math.isfinite(margin) and math.isfinite(s)) or s == 0:
        return None
    return margin / s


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
    d["tolerance"] = tol
    return Decision(lhs <= rhs + tol, rhs - lhs, d, relative_margin=_rel(rhs - lhs, lhs, rhs))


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
    d["tolerance"] = tol
    rel = _rel(rhs - lhs, lhs, rhs)
    if lhs >= rhs:
        return Decision(False, rhs - lhs, d, relative_margin=rel)
    if lhs < rhs - tol:
        return Decision(True, rhs - lhs, d, relative_margin=rel)
    return Decision(None, rhs - lhs, d, reason="within rounding of equality", relative_margin=rel)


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
    d = dict(detail, discrepancy=err, scale=scale, tolerance=tol)
    if not math.isfinite(err):
        return Decision(None, None, d, reason="non-finite values")
    rel = _rel(tol - err, scale, 0.0)
    if err <= tol:
        return Decision(True, tol - err, d, relative_margin=rel)
    if err > fail_factor * tol:
        return Decision(False, tol - err, d, relative_margin=rel)
    return Decision(None, tol - err, d, reason="discrepancy between the tolerance and its failure threshold",
                    relative_margin=rel)


def all_of(decisions: Iterable[tuple[str, Decision]]) -> Decision:
    """Conjunction: False if any part fails, None if any is undecided, else True.

    The margin is the smallest part margin (the relative margin likewise); the detail names each part,
    and ``detail['failed']`` the first failing part.
    """
    parts = list(decisions)
    detail: dict = {}
    margin = math.inf
    rel = math.inf
    value: bool | None = True
    reason = None
    for name, d in parts:
        detail[name] = {"value": d.value, "margin": d.margin, **d.detail}
        if d.reason:
            detail[name]["reason"] = d.reason
        if d.margin is not None and d.margin < margin:
            margin = d.margin
        if d.relative_margin is not None and d.relative_margin < rel:
            rel = d.relative_margin
        if d.value is False and value is not False:
            value = False
            detail["failed"] = name
            reason = d.reason
        elif d.value is None and value is True:
            value = None
            reason = f"{name}: {d.reason}"
    return Decision(value, None if margin == math.inf else margin, detail, reason,
                    relative_margin=None if rel == math.inf else rel)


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
    """A mutated *statement*, declared with the entry before any data is seen.

    A plausible misprint of the statement: a constant halved or divided by 10, an exponent moved by one,
    a term dropped, a hypothesis dropped, the norm replaced, the relation reversed.  It is evaluated by
    the same check code on the same instances as the statement (:mod:`proofs_check.mutation`):

    * ``params`` -- statement parameters the check reads through :func:`stmt` (for example
      ``{"constant": 0.5}``: the constant halved; ``{"exponent": 2}``: rho^(kappa+1) -> rho^(kappa+2));
    * ``drop`` -- texts of hypotheses dropped (the mutated statement claims the conclusion without them);
    * ``test`` -- a replacement conclusion, where the mutation is not a parameter of the check.

    A mutant never depends on observed margins or counterexamples: it is data on the entry.  It is
    *killed* when it comes out violated on the instances.
    """

    description: str
    params: dict = field(default_factory=dict)
    test: Callable[[Any], Decision] | None = None
    drop: tuple[str, ...] = ()
    kind: str = "statement"


def halved(what: str) -> tuple[Mutant, Mutant]:
    """The two default mutants of a statement with a constant: ``what`` halved and divided by 10."""
    return (Mutant(f"{what} halved", {CONSTANT: 0.5}), Mutant(f"{what} divided by 10", {CONSTANT: 0.1}))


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
        The mutated statements (:class:`Mutant`); with ``constant`` set, the two of :func:`halved` are
        added.  "holds" needs at least one killed (:mod:`proofs_check.mutation`).
    severity : str
        For an entry found violated: one of :data:`SEVERITIES` (else looked up in
        :mod:`proofs_check.classify`).
    consequence : str
        What a violation means for the paper's theorem (substantive entries).
    norm : str
        The norm of the inequality checked, where it has one.
    sides : tuple of two str
        How each side of the conclusion is computed, each naming its code path in parentheses
        (``"exact Lyapunov solve (lqr.evaluate)"``, ``"the paper's formula (bounds.constants)"``): an entry
        whose two sides name the same code path checks the library, not the paper.
    constant : str
        What the ladder (:data:`LADDER`) scales, when the statement has a constant the check reads
        through :func:`scale` (``"the bound C D^t rho^kappa"``); empty when it has none.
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
    sides: tuple[str, str] = ("", "")
    constant: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"entry {self.label!r}: kind {self.kind!r} is not one of {KINDS}")
        if self.severity and self.severity not in SEVERITIES:
            raise ValueError(f"entry {self.label!r}: severity {self.severity!r} is not one of {SEVERITIES}")

    @property
    def key(self) -> str:
        return f"{self.label} [{self.reading}]"

    @property
    def statement_mutants(self) -> tuple[Mutant, ...]:
        """The declared mutants, with the ladder's first two rungs when the entry has a constant."""
        return (halved(self.constant) if self.constant else ()) + tuple(self.mutants)

    def check(self, instance: Any, *, drop: tuple[str, ...] = ()) -> Outcome:
        """Check one instance: hypotheses in order (those named in ``drop`` skipped), then the conclusion.

        A hypothesis that fails (or cannot be decided) makes the instance say nothing; a
        :class:`Degenerate` raised by a predicate makes it a failed hypothesis with that reason (the
        instance is vacuous, never a finding); any other exception makes it undecided with a named reason
        (never a verdict).  Floating-point warnings are silenced: the predicates decide non-finite values
        explicitly.
        """
        import numpy as np

        with np.errstate(all="ignore"):
            return self._check(instance, drop)

    def _check(self, instance: Any, drop: tuple[str, ...]) -> Outcome:
        for h in self.hypotheses:
            if h.text in drop:
                continue
            try:
                d = h.test(instance)
            except Degenerate as exc:
                return Outcome("hypothesis failed", failed_hypothesis=f"{h.text} ({exc})",
                               hypothesis_decision=Decision(False, reason=str(exc)))
            except Exception as exc:  # a predicate that cannot be evaluated decides nothing
                return Outcome("undecided", failed_hypothesis=h.text, error=named_reason(exc))
            if d.value is False:
                return Outcome("hypothesis failed", failed_hypothesis=h.text, hypothesis_decision=d)
            if d.value is None:
                return Outcome("undecided", failed_hypothesis=h.text, hypothesis_decision=d,
                               error=d.reason or "hypothesis undecided")
        try:
            d = self.conclusion.test(instance)
        except Degenerate as exc:
            return Outcome("hypothesis failed", failed_hypothesis=f"the statement's quantities are defined ({exc})",
                           hypothesis_decision=Decision(False, reason=str(exc)))
        except Exception as exc:
            return Outcome("undecided", error=named_reason(exc))
        if d.value is True:
            return Outcome("holds", d)
        if d.value is False:
            return Outcome("violated", d)
        return Outcome("undecided", d, error=d.reason or "conclusion undecided")


#: Plain-words reasons for the exceptions a check can raise (no exception text reaches the evidence).
_REASONS = (
    ("UnstableControllerError", "a controller the statement evaluates is not stabilizing (its cost is infinite)"),
    ("ZeroDivisionError", "a quantity of the statement is undefined on this instance (a division by zero)"),
    ("LinAlgError", "a matrix of the statement is singular or not positive definite on this instance"),
    ("OverflowError", "a quantity of the statement overflows on this instance"),
    ("SolverError", "a solver the check needs did not converge on this instance"),
    ("NotCertifiedError", "a certified enclosure could not be computed on this instance"),
)


def short_name(instance: Any) -> str:
    """An instance's name (its ``name`` attribute, else its ``repr`` cut to 80 characters)."""
    name = getattr(instance, "name", None)
    if isinstance(name, str):
        return name
    s = repr(instance)
    return s if len(s) <= 80 else s[:77] + "..."


def named_reason(exc: BaseException) -> str:
    """A named reason for an exception raised inside a check, without its Python text.

    >>> named_reason(ZeroDivisionError("float division by zero"))
    'a quantity of the statement is undefined on this instance (a division by zero)'
    """
    names = {t.__name__ for t in type(exc).__mro__}
    for name, reason in _REASONS:
        if name in names:
            return reason
    return "the check could not be evaluated on this instance (an error of the check, not a verdict)"


__all__ = ["KINDS", "VERDICTS", "SEVERITIES", "CONSTANT", "LADDER", "stmt", "scale", "statement", "Degenerate",
           "Mutant", "halved", "Decision", "decide_le", "decide_lt", "decide_close", "all_of", "Hypothesis",
           "Conclusion", "Instances", "Outcome", "Entry", "named_reason", "short_name"]
