"""The one runner that decides entries.

For an :class:`~proofs_check.model.Entry` the runner checks

1. the explicit instances and the instances built from the four paper
   systems (:mod:`proofs_check.instances`), then
2. generated instances: ``hypothesis.find`` searches the entry's strategy
   for an instance whose hypotheses hold and whose conclusion fails, with a
   derandomized profile of ``budget`` examples; a counterexample is shrunk by
   hypothesis before it is reported,

and returns one verdict:

* ``violated`` — some instance satisfies the hypotheses and not the
  conclusion (evidence: the counterexample, shrunk when generated);
* ``vacuous`` — on no instance did the hypotheses hold (evidence: which
  hypothesis failed, how often);
* ``inconclusive`` — the machinery is missing, or some instance could not be
  decided (evidence: the reason);
* ``holds`` — every instance whose hypotheses held satisfies the conclusion,
  with at least one such instance and none undecided (evidence: the smallest
  margin and where, and the margin on each paper instance).

Examples
--------
>>> from hypothesis import strategies as st
>>> from proofs_check.model import Entry, Hypothesis, Conclusion, Instances, decide_le
>>> e = Entry("demo", "lemma", "false variant", "x^2 >= x for x >= 0", (Hypothesis("x >= 0",
...           lambda x: decide_le(0, x)),), Conclusion("x^2 >= x", lambda x: decide_le(x, x * x)),
...           Instances(generated=lambda: st.floats(-10, 10)))
>>> res = run_entry(e, budget=50)
>>> res.verdict, 0 < res.evidence["counterexample"] < 1
('violated', True)
"""
from __future__ import annotations

import dataclasses
import importlib
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

from .model import Entry, Outcome, short_name

#: Default number of generated examples per entry (derandomized).
from .defaults import DEFAULT_BUDGET  # noqa: E402


@dataclass(frozen=True)
class EntryResult:
    """The verdict on one entry with its evidence (plain JSON data)."""

    label: str
    kind: str
    reading: str
    statement: str
    verdict: str
    evidence: dict
    hypotheses: tuple[str, ...]
    conclusion: str
    finding: str = ""
    derivation: str = ""
    counts: dict = field(default_factory=dict)
    seconds: float = 0.0
    mutants: tuple = ()
    severity: str | None = None
    consequence: str = ""
    norm: str = ""
    instances: tuple = ()
    sides: tuple = ("", "")
    finding_id: str = ""
    #: the violating instance itself (the smallest found), not serialized
    witness: Any = field(default=None, compare=False, repr=False)

    @property
    def key(self) -> str:
        return f"{self.label} [{self.reading}]"

    def as_dict(self) -> dict:
        out = {"label": self.label, "kind": self.kind, "reading": self.reading, "statement": self.statement,
               "verdict": self.verdict, "evidence": self.evidence, "hypotheses": list(self.hypotheses),
               "conclusion": self.conclusion, "finding": self.finding, "derivation": self.derivation,
               "counts": self.counts, "seconds": round(self.seconds, 3), "mutants": [dict(m) for m in self.mutants],
               "severity": self.severity, "instances": list(self.instances),
               "sides": {"lhs": self.sides[0], "rhs": self.sides[1]}}
        if self.finding_id:
            out["finding_id"] = self.finding_id
        if self.norm:
            out["norm"] = self.norm
        if self.consequence:
            out["consequence"] = self.consequence
        return out


def describe(instance: Any) -> Any:
    """JSON-able description of an instance (its ``describe()`` if it has one)."""
    from netlqr_theory.serialize import jsonable

    if hasattr(instance, "describe") and callable(instance.describe):
        try:
            return jsonable(instance.describe())
        except Exception as exc:  # describing must never hide a verdict
            return f"<{type(instance).__name__}: describe() failed: {exc}>"
    return jsonable(instance) if isinstance(instance, (int, float, str, list, tuple, dict)) else repr(instance)


def _decision_json(outcome: Outcome) -> dict:
    from netlqr_theory.serialize import jsonable

    out: dict = {}
    d = outcome.decision or outcome.hypothesis_decision
    if d is not None:
        out["margin"] = d.margin
        if d.detail:
            out["detail"] = d.detail
        if d.reason:
            out["reason"] = d.reason
    if outcome.failed_hypothesis:
        out["failed_hypothesis"] = outcome.failed_hypothesis
    if outcome.error:
        out["error"] = outcome.error
    return jsonable(out)


def missing_requirements(entry: Entry) -> list[str]:
    """The required modules that cannot be imported, each with the reason."""
    missing = []
    for mod in entry.requires:
        try:
            importlib.import_module(mod)
        except Exception as exc:
            missing.append(f"{mod} ({type(exc).__name__}: {exc})")
    return missing


class _Tally:
    def __init__(self) -> None:
        self.status: Counter = Counter()
        self.failed_hyp: Counter = Counter()
        self.first_failed_hyp: dict = {}
        self.undecided: list[dict] = []
        self.min_margin: float | None = None
        self.min_where: Any = None
        self.paper_margins: dict = {}
        self.violation: dict | None = None
        self.min_rel: float | None = None
        self.kept: list = []               # instances whose hypotheses held and whose conclusion held
        self.hyp_failed: list = []         # instances whose hypotheses failed (for mutants that drop one)
        self.violating: list = []          # instances found violating the conclusion
        self.names: list = []              # the fixed instances checked (explicit, paper, known)

    def add(self, outcome: Outcome, instance: Any, source: str) -> None:
        self.status[outcome.status] += 1
        if outcome.status == "holds" and len(self.kept) < KEEP:
            self.kept.append(instance)
        elif outcome.status == "violated" and len(self.violating) < 4:
            self.violating.append(instance)
        if source != "generated" and len(self.names) < 64:
            self.names.append(instance_name(instance, source))
        if outcome.status == "hypothesis failed":
            if len(self.hyp_failed) < KEEP // 2:
                self.hyp_failed.append(instance)
            self.failed_hyp[outcome.failed_hypothesis] += 1
            self.first_failed_hyp.setdefault(outcome.failed_hypothesis,
                                             {"instance": describe(instance), **_decision_json(outcome)})
        elif outcome.status == "undecided" and len(self.undecided) < 3:
            self.undecided.append({"source": source, "instance": _short(instance), **_decision_json(outcome)})
        elif outcome.status == "holds":
            m = outcome.decision.margin if outcome.decision else None
            if m is not None and (self.min_margin is None or m < self.min_margin):
                self.min_margin = m
                self.min_where = _short(instance)
            rel = outcome.decision.relative_margin if outcome.decision else None
            if rel is not None and (self.min_rel is None or rel < self.min_rel):
                self.min_rel = rel
        if source == "paper":
            name = _short(instance)
            self.paper_margins[name] = {"status": outcome.status, **_decision_json(outcome)}


#: Instances kept per entry for its mutants (those on which the conclusion held).
KEEP = 64


def instance_name(instance: Any, source: str = "") -> str:
    """An instance's name with its size (``n = ...`` agents where it has a system or a graph)."""
    name = _short(instance)
    n = None
    sys_ = getattr(instance, "system", None)
    if sys_ is not None and hasattr(sys_, "n"):
        n = sys_.n
    elif hasattr(getattr(instance, "graph", None), "n"):
        n = instance.graph.n
    if n is not None and f"n = {n}" not in name and f"n={n}" not in name:
        name += f" [n = {n}]"
    return f"{name} ({source})" if source else name


_short = short_name


def _settings(budget: int):
    from hypothesis import HealthCheck, Phase, settings

    return settings(max_examples=max(1, int(budget)), derandomize=True, database=None, deadline=None,
                    suppress_health_check=list(HealthCheck), phases=[Phase.generate, Phase.target, Phase.shrink],
                    report_multiple_bugs=False)


def _known_for(entry: Entry) -> list:
    """The known instances (:mod:`proofs_check.known`) in the form the entry's checks take, when they apply."""
    from . import known as known_mod
    from .instances import Case

    flag = entry.instances.known
    if flag is False:
        return []
    proto = None
    for fn in (entry.instances.paper, entry.instances.explicit):
        if fn is None:
            continue
        try:
            proto = next((x for x in fn() if isinstance(x, Case)), None)
        except Exception:   # noqa: BLE001 - recorded by run_entry, which builds the same instances
            proto = None
        if proto is not None:
            break
    if proto is None and flag is not True:
        return []
    cls = type(proto) if proto is not None else Case
    return [known_mod.adapt(k, cls, proto) for k in known_mod.known_cases()]


def run_entry(entry: Entry, *, budget: int = DEFAULT_BUDGET, paper: bool = True, generated: bool = True,
              known: bool = True, mutants: bool = True, only: Sequence[Any] | None = None) -> EntryResult:
    """Decide one entry (see the module docstring for the rule).

    ``known``: also check the known instances (:mod:`proofs_check.known`) where they apply;
    ``mutants``: run the mutation harness (:mod:`proofs_check.mutation`); ``only``: check exactly these
    instances instead of the entry's own (``netlqr proofs --spec``).
    """
    t0 = time.perf_counter()
    base = dict(label=entry.label, kind=entry.kind, reading=entry.reading, statement=entry.statement,
                hypotheses=tuple(h.text for h in entry.hypotheses), conclusion=entry.conclusion.text,
                finding=entry.finding, derivation=entry.derivation, norm=entry.norm,
                sides=tuple(entry.sides))
    if only is not None:
        entry = dataclasses.replace(entry, instances=dataclasses.replace(
            entry.instances, explicit=lambda: list(only), paper=None, generated=None, known=False))
        paper = False
    missing = missing_requirements(entry)
    if missing:
        return EntryResult(verdict="inconclusive",
                           evidence={"reason": "the machinery this check needs has not landed: " + "; ".join(missing)},
                           seconds=time.perf_counter() - t0, **base)
    tally = _Tally()
    sources: list[tuple[str, Callable[[], Iterable[Any]] | None]] = [("explicit", entry.instances.explicit)]
    if paper:
        sources.append(("paper", entry.instances.paper))
    if known and only is None:
        sources.append(("known", lambda: _known_for(entry)))
    for source, fn in sources:
        if fn is None:
            continue
        try:
            items = list(fn())
        except Exception as exc:
            tally.undecided.append({"source": source, "error": f"building instances failed: "
                                                                f"{type(exc).__name__}: {exc}"})
            tally.status["undecided"] += 1
            continue
        for inst in items:
            out = entry.check(inst)
            tally.add(out, inst, source)
            if out.status == "violated" and tally.violation is None:
                tally.violation = {"source": source, "counterexample": describe(inst), **_decision_json(out)}
    if generated and entry.instances.generated is not None and budget > 0:
        _search(entry, budget, tally)
    return _verdict(entry, tally, base, t0, mutants)


def _aim(out: Outcome) -> None:
    """Steer the search toward the smallest margin (hypothesis ``target``): a scale-free score of the
    conclusion's slack, larger when the instance comes closer to violating it."""
    from hypothesis import target

    d = out.decision
    if out.status != "holds" or d is None or d.margin is None or not math.isfinite(d.margin):
        return
    lhs, rhs = d.detail.get("lhs"), d.detail.get("rhs")
    scale = max(abs(lhs), abs(rhs)) if isinstance(lhs, float) and isinstance(rhs, float) else 0.0
    m = d.margin / scale if scale > 0 and math.isfinite(scale) else d.margin
    try:
        target(float(-math.copysign(math.log1p(abs(m)), m)), label="closeness to violation")
    except Exception:      # outside a hypothesis run (or a non-finite score): no steering
        pass


class _StopShrinking(BaseException):
    """Raised inside the search to end shrinking at its time limit (hypothesis re-raises BaseException)."""


#: Seconds hypothesis may spend shrinking one counterexample; the smallest found so far is reported.
SHRINK_SECONDS = 2.0


def _search(entry: Entry, budget: int, tally: _Tally) -> None:
    from hypothesis import find
    from hypothesis.errors import NoSuchExample, Unsatisfiable

    state: dict = {"shrinking": False, "since": 0.0, "last": None, "calls": 0}

    def is_counterexample(inst: Any) -> bool:
        if state["shrinking"] and time.perf_counter() - state["since"] > SHRINK_SECONDS:
            raise _StopShrinking
        out = entry.check(inst)
        if not state["shrinking"]:
            tally.add(out, inst, "generated")
            _aim(out)
        else:
            state["calls"] += 1
        if out.status == "violated":
            if not state["shrinking"]:
                state["shrinking"], state["since"] = True, time.perf_counter()
            state["last"] = inst
            return True
        return False

    complete = True
    try:
        strategy = entry.instances.generated()
        minimal = find(strategy, is_counterexample, settings=_settings(budget))
    except (NoSuchExample, Unsatisfiable):
        return
    except _StopShrinking:
        minimal, complete = state["last"], False
    except Exception as exc:
        tally.status["undecided"] += 1
        tally.undecided.append({"source": "generated", "error": f"generation failed: {type(exc).__name__}: {exc}"})
        return
    out = entry.check(minimal)
    if out.status == "violated":
        tally.violating.insert(0, minimal)
    how = "generated, shrunk by hypothesis" + ("" if complete else
                                               f" (shrinking stopped after {SHRINK_SECONDS:g} s; smallest so far)")
    if out.status == "violated" and tally.violation is None:
        tally.violation = {"source": how, "counterexample": describe(minimal), **_decision_json(out)}
    elif out.status == "violated":
        tally.violation["generated_counterexample"] = {"source": how, "counterexample": describe(minimal),
                                                       **_decision_json(out)}


def _verdict(entry: Entry, tally: _Tally, base: dict, t0: float, mutants: bool = True) -> EntryResult:
    from . import classify, mutation

    counts = {k: int(v) for k, v in tally.status.items()}
    held = counts.get("holds", 0) + counts.get("violated", 0) + counts.get("undecided", 0)
    ev: dict
    if tally.violation is not None:
        verdict, ev = "violated", dict(tally.violation)
    elif counts.get("undecided", 0):
        verdict = "inconclusive"
        ev = {"reason": "some instances could not be decided", "undecided": tally.undecided}
        if counts.get("holds"):
            ev["holds_elsewhere"] = {"instances": counts["holds"], "min_margin": tally.min_margin}
    elif counts.get("holds", 0) == 0:
        if tally.failed_hyp:
            verdict = "vacuous"
            name, n = tally.failed_hyp.most_common(1)[0]
            ev = {"failing_hypothesis": name, "failures": dict(tally.failed_hyp),
                  "example": tally.first_failed_hyp[name]}
        else:
            verdict, ev = "inconclusive", {"reason": "no instance was checked"}
    else:
        verdict = "holds"
        ev = {"min_margin": tally.min_margin, "min_margin_at": tally.min_where,
              "instances_with_hypotheses": held}
        if tally.failed_hyp:
            ev["hypotheses_failed_on"] = dict(tally.failed_hyp)
    if tally.paper_margins:
        ev["paper"] = tally.paper_margins
    # statement mutants: a "holds" none of whose mutated statements is violated is not a verdict
    if not mutants:
        muts: list = []
    elif verdict == "holds":
        muts = mutation.run_mutants(entry, tally.kept, tally.hyp_failed)
        if not mutation.killed(muts):
            verdict = "inconclusive"
            ev = {"reason": mutation.cannot_fail_reason(entry, muts), "unmutated": ev}
            if entry.constant:
                ev["unmutated"]["tightness"] = mutation.tightness(entry, tally.kept, muts)
        else:
            ev["min_relative_margin"] = tally.min_rel
            ev["tightness"] = mutation.tightness(entry, tally.kept, muts)
    elif verdict == "violated" and tally.kept:
        # on the instances where the statement held (never on its own counterexamples)
        muts = mutation.run_mutants(entry, tally.kept, tally.hyp_failed)
    elif verdict == "violated":
        muts = mutation.not_run(entry, verdict, "the statement held on no instance: nothing to mutate against")
    else:
        muts = mutation.not_run(entry, verdict)
    sev = classify.severity(entry) if verdict == "violated" else None
    consequence = classify.consequence(entry) if verdict == "violated" else ""
    fid = classify.finding_id(entry) if verdict == "violated" else ""
    base = dict(base, norm=base.get("norm") or classify.norm(entry))
    return EntryResult(verdict=verdict, evidence=ev, counts=counts, seconds=time.perf_counter() - t0,
                       mutants=tuple(muts), severity=sev, consequence=consequence, finding_id=fid,
                       witness=tally.violating[0] if verdict == "violated" and tally.violating else None,
                       instances=tuple(tally.names) + _generated_names(tally), **base)


def _generated_names(tally: _Tally) -> tuple:
    n = tally.status.total() - len(tally.names)
    if n <= 0:
        return ()
    sizes = sorted({getattr(getattr(x, "system", None), "n", None) for x in tally.kept + tally.violating} - {None})
    size = f", n = {sizes[0]}..{sizes[-1]}" if sizes else ""
    return (f"{n} generated (derandomized hypothesis search{size})",)


def run(entries: Sequence[Entry] | None = None, *, budget: int = DEFAULT_BUDGET, select: str | None = None,
        progress: Callable[[str], None] | None = None) -> list[EntryResult]:
    """Decide every entry (or those whose label or reading contains ``select``)."""
    from .registry import entries as all_entries

    todo = list(all_entries() if entries is None else entries)
    if select:
        s = select.lower()
        todo = [e for e in todo if s in e.label.lower() or s in e.reading.lower()]
    out = []
    for k, e in enumerate(todo, 1):
        if progress:
            progress(f"[{k}/{len(todo)}] {e.key}")
        out.append(run_entry(e, budget=budget))
    return out


#: Why an entry does not apply to a user's system, by the type of its own instances.
NOT_APPLICABLE = {
    "Numbers": "a statement about numbers (an algebraic step), checked on symbolic values, not on a system",
    "GraphCase": "a statement about a graph family's walk counts (paper-family table rows, definitions of walks)",
    "MatrixCase": "a statement about block matrices on a graph, checked on generated matrices",
    "SEDCase": "a statement about SED matrices, checked on generated matrices",
    "Fact": "a statement about the paper's own Section V systems and settings",
    "Use": "a statement about where the paper itself uses a definition",
}


def applicability(entry: Entry) -> tuple[type | None, str]:
    """``(case class, "")`` when the entry's instances are systems with a controller, else ``(None, reason)``."""
    from .instances import Case

    if entry.instances.known is False:
        return None, "a statement about the paper's own systems and settings (Section V)"
    proto = None
    for fn in (entry.instances.paper, entry.instances.explicit):
        if fn is None:
            continue
        try:
            items = list(fn())
        except Exception as exc:
            return None, f"its instances could not be built ({type(exc).__name__}: {exc})"
        proto = next((x for x in items if isinstance(x, Case)), None)
        if proto is not None:
            return type(proto), ""
        if items:
            kind = type(items[0]).__name__
            return None, NOT_APPLICABLE.get(kind, f"its instances are {kind} objects, not systems")
    if entry.instances.generated is not None:
        kind, error = _generated_kind(entry)
        if kind is not None and issubclass(kind, Case):
            return kind, ""
        if kind is None:
            return None, f"its generated instances could not be drawn ({error})"
        name = kind.__name__
        return None, NOT_APPLICABLE.get(name, f"its instances are generated {name} objects, not systems")
    return None, "it has no instances that model a system"


def _generated_kind(entry: Entry) -> tuple[type | None, str]:
    """The type of the entry's generated instances (one draw, no shrinking) and ``""``, or ``None`` and the
    error that prevented the draw."""
    from hypothesis import HealthCheck, Phase, find, settings

    try:
        x = find(entry.instances.generated(), lambda _: True,
                 settings=settings(max_examples=1, phases=[Phase.generate], database=None, deadline=None,
                                   suppress_health_check=list(HealthCheck)))
    except Exception as exc:
        return None, f"{type(exc).__name__}: {exc}"
    return type(x), ""


def run_on_case(case: Any, *, select: str | None = None, progress: Callable[[str], None] | None = None
                ) -> tuple[list[EntryResult], list[dict]]:
    """Every entry that applies, run on one user case (``netlqr proofs --spec``), and those that do not,
    each with the reason: ``(results, [{"label", "reading", "reason"}])``."""
    from . import known as known_mod
    from .registry import entries as all_entries

    todo = list(all_entries())
    if select:
        sl = select.lower()
        todo = [e for e in todo if sl in e.label.lower() or sl in e.reading.lower()]
    results, skipped = [], []
    for k, e in enumerate(todo, 1):
        cls, reason = applicability(e)
        if cls is None:
            skipped.append({"label": e.label, "reading": e.reading, "reason": reason})
            continue
        if progress:
            progress(f"[{k}/{len(todo)}] {e.key}")
        results.append(run_entry(e, only=[known_mod.adapt(case, cls, cache=False)]))
    return results, skipped


def summary(results: Sequence[EntryResult]) -> dict:
    """Counts by verdict, violated entries by severity, distinct findings by severity, and the statement
    mutants' tally.

    ``mutation``: ``holds`` (entries that say "holds"), ``holds_with_statement_mutant_killed`` (those with
    a mutated statement violated: all of them, by the rule of :mod:`proofs_check.mutation`) and
    ``cannot_fail`` (entries that held on every instance but none of whose mutated statements was
    violated, reported inconclusive).  ``findings``: the distinct findings (:mod:`proofs_check.classify`;
    the readings of one finding counted once) by severity.
    """
    from .classify import distinct_findings
    from .model import SEVERITIES
    from .mutation import CANNOT_FAIL, killed

    c = Counter(r.verdict for r in results)
    out: dict = {v: int(c.get(v, 0)) for v in ("holds", "violated", "vacuous", "inconclusive")}
    sev = Counter(r.severity for r in results if r.verdict == "violated")
    out["by_severity"] = {k: int(sev.get(k, 0)) for k in SEVERITIES}
    holds = [r for r in results if r.verdict == "holds"]
    out["mutation"] = {"holds": len(holds),
                       "holds_with_statement_mutant_killed": sum(killed(r.mutants) for r in holds),
                       "cannot_fail": sum(str(r.evidence.get("reason", "")).startswith(CANNOT_FAIL)
                                          for r in results)}
    found = distinct_findings(results)
    fs = Counter(f["severity"] for f in found)
    out["findings"] = {k: int(fs.get(k, 0)) for k in SEVERITIES}
    out["findings"]["distinct"] = len(found)
    return out


__all__ = ["run_on_case", "applicability", "NOT_APPLICABLE", "SHRINK_SECONDS", "DEFAULT_BUDGET", "EntryResult", "run_entry", "run", "summary", "describe", "missing_requirements"]
