"""Verdicts that carry their assumptions: the propagation rules and the headline, in one place.

A *claim* is one statement the report checked (:class:`Claim`): a paper label,
the statement (a hypothesis is worded as a hypothesis, an observation as an
observation), a verdict (holds / violated / vacuous / inconclusive) with its
reason, the keys of the claims it uses (``depends_on``), the inputs it takes on
trust (``assumes``: keys of :class:`Assumption`, such as given or fitted
exponential-decay constants), whether its own evidence is certified, and the
assumptions its violation refutes (``contradicts``).

:func:`propagate` applies the rules once, in dependency order:

0. a claim violated or vacuous on its own evidence keeps its verdict and reason
   (its ``cause`` is itself);
1. a claim that depends on a violated or vacuous claim is ``vacuous``, with the
   reason of the claim the failure comes from ("rests on
   lem:gradient_approximation [ed.given], violated: ..."; ``cause`` its key);
2. a claim resting on an assumption that another claim refutes is ``vacuous``
   ("the given ED constants are contradicted at K(0), agent 3 ...");
3. a claim that holds on an inconclusive claim is ``inconclusive``;
4. ``assumes`` is inherited from the claims depended on; a claim that holds and
   assumes something says so in ``verdict_text`` ("holds, assuming ...");
5. ``certified`` is true only if the claim's own evidence and that of every
   claim it depends on are certified, and nothing is assumed but given data.

:func:`conclusion` reads the propagated claims of the main theorem's chain and
returns the headline: ``{"verdict", "statement", "reason", "chain"}`` with
``verdict`` one of :data:`CONCLUSIONS`.

>>> a = Claim("k0", "theorem:main theorem", "K(0) stabilizing", "holds", "rho = 0.9", certified=True)
>>> b = Claim("step", "condition:stepsizecondition", "eta meets the step-size condition", "holds",
...           "eta < 0.01", depends_on=("k0",), assumes=("ed.C",), certified=True)
>>> c = Claim("given", "lem:gradient_approximation", "ED bound with the given C, rho", "violated",
...           "err / bound = 3 at agent 3", contradicts=("ed.C",))
>>> out = propagate([a, b, c], {"ed.C": Assumption("ed.C", "the given ED constant C", "given")})
>>> [(x.key, x.verdict) for x in out]
[('k0', 'holds'), ('step', 'vacuous'), ('given', 'violated')]
>>> out[1].reason
'the given ED constant C is contradicted: err / bound = 3 at agent 3 (lem:gradient_approximation)'
>>> conclusion(out, ["k0", "step"], "the guarantee").to_dict()["verdict"]
'not established'
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Iterable, Mapping, Sequence

from ..errors import InputError

VERDICTS = ("holds", "violated", "vacuous", "inconclusive")
#: Headline verdicts: the guarantee is established, established only under assumptions the report
#: states, not established (a link fails), or undecided (a link is inconclusive).
CONCLUSIONS = ("established", "established, assuming", "not established", "undecided")


@dataclass(frozen=True)
class Assumption:
    """An input taken on trust: ``key``, the text said in verdicts, and its ``kind`` (given, fitted,
    reading).  ``certified`` is true for inputs that are exact data the user chose (a given constant
    is exact; whether it is *true* is what the assumption is about)."""

    key: str
    text: str
    kind: str = "given"

    def to_dict(self) -> dict:
        return {"key": self.key, "text": self.text, "kind": self.kind}


@dataclass(frozen=True)
class Claim:
    """One statement checked; see the module docstring for the fields."""

    key: str
    label: str
    statement: str
    verdict: str
    reason: str
    depends_on: tuple[str, ...] = ()
    assumes: tuple[str, ...] = ()
    certified: bool = False
    contradicts: tuple[str, ...] = ()
    section: str = ""
    verdict_text: str = ""
    cause: str = ""

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise InputError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}", culprit="verdict")
        for name in ("depends_on", "assumes", "contradicts"):
            object.__setattr__(self, name, tuple(getattr(self, name)))


def _order(claims: Sequence[Claim]) -> list[Claim]:
    """Claims in dependency order (a claim after every claim it depends on; unknown keys ignored)."""
    by_key = {c.key: c for c in claims}
    done: dict[str, Claim] = {}
    seen: set[str] = set()

    def visit(c: Claim) -> None:
        if c.key in done:
            return
        if c.key in seen:
            raise InputError(f"claims depend on each other in a cycle through {c.key!r}", culprit="depends_on")
        seen.add(c.key)
        for d in c.depends_on:
            if d in by_key:
                visit(by_key[d])
        done[c.key] = c

    for c in claims:
        visit(c)
    return list(done.values())


def propagate(claims: Iterable[Claim], assumptions: Mapping[str, Assumption] | None = None) -> list[Claim]:
    """The claims with the rules of the module docstring applied (same order as given)."""
    claims = list(claims)
    keys = [c.key for c in claims]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise InputError(f"two claims share the key {dup!r}", culprit="key")
    assumptions = dict(assumptions or {})
    refuted: dict[str, Claim] = {}
    for c in claims:
        if c.verdict == "violated":
            for a in c.contradicts:
                refuted.setdefault(a, c)
    out: dict[str, Claim] = {}
    root: dict[str, Claim] = {}                 # key -> the original claim its failure comes from
    for c in _order(claims):
        deps = [out[d] for d in c.depends_on if d in out]
        assumes = tuple(dict.fromkeys([*c.assumes, *(a for d in deps for a in d.assumes)]))
        verdict, reason = c.verdict, c.reason
        failed = next((d for d in deps if d.verdict in ("violated", "vacuous")), None)
        refuting = next(((a, refuted[a]) for a in assumes if a in refuted and refuted[a].key != c.key), None)
        cause = ""
        if c.verdict in ("violated", "vacuous"):       # its own finding: it stands, with its own reason
            cause = c.key
        elif failed is not None:
            origin = root.get(failed.key, failed)
            root[c.key] = origin
            cause = origin.key
            verdict = "vacuous"
            reason = f"rests on {_name(origin)}, {origin.verdict}: {origin.reason}"
        elif refuting is not None:
            a, by = refuting
            root[c.key] = by
            cause = by.key
            verdict = "vacuous"
            reason = f"{_text(a, assumptions)} is contradicted: {by.reason} ({by.label})"
        elif verdict == "holds":
            undecided = next((d for d in deps if d.verdict == "inconclusive"), None)
            if undecided is not None:
                verdict = "inconclusive"
                reason = f"{reason}; but it rests on {_name(undecided)}, inconclusive: {undecided.reason}"
        trusted = all(assumptions.get(a, Assumption(a, a, "fitted")).kind == "given" for a in assumes)
        certified = bool(c.certified and all(d.certified for d in deps) and trusted)
        text = verdict
        if verdict == "holds" and assumes:
            text = "holds, assuming " + "; ".join(_text(a, assumptions) for a in assumes)
        out[c.key] = replace(c, verdict=verdict, reason=reason, assumes=assumes, certified=certified,
                             verdict_text=text, cause=cause)
    return [out[k] for k in keys]


def _text(key: str, assumptions: Mapping[str, Assumption]) -> str:
    a = assumptions.get(key)
    return a.text if a is not None else key


def _name(c: Claim) -> str:
    return f"{c.label} [{c.key}]"


@dataclass(frozen=True)
class Conclusion:
    """The headline: whether the main theorem's guarantee is established here, and why."""

    verdict: str
    statement: str
    reason: str
    chain: tuple[str, ...] = field(default_factory=tuple)
    assumes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"verdict": self.verdict, "statement": self.statement, "reason": self.reason,
                "chain": list(self.chain), "assumes": list(self.assumes)}


def conclusion(claims: Sequence[Claim], chain: Sequence[str], statement: str,
               assumptions: Mapping[str, Assumption] | None = None, *,
               required: Sequence[str] = ()) -> Conclusion:
    """The headline over the (propagated) claims whose keys are ``chain`` (the theorem's hypotheses,
    in the order a reader checks them).  Keys absent from ``claims`` are skipped (a section that did
    not run), but when a key of ``required`` is absent the guarantee cannot be established: the
    verdict is then ``undecided`` (unless a present link already fails)."""
    assumptions = dict(assumptions or {})
    by_key = {c.key: c for c in claims}
    links = [by_key[k] for k in chain if k in by_key]
    keys = tuple(c.key for c in links)
    if not links:
        return Conclusion("undecided", statement, "no hypothesis of the theorem was checked (the sections that "
                          "check them did not run)", keys)
    bad = next((c for c in links if c.verdict in ("violated", "vacuous")), None)
    if bad is not None:
        path = [bad.key] + ([bad.cause] if bad.cause and bad.cause != bad.key and bad.cause in by_key else [])
        root = by_key[path[-1]]
        return Conclusion("not established", statement,
                          f"{root.label} [{root.key}] ({root.statement}) is {root.verdict}: {root.reason}",
                          tuple(path))
    missing = [k for k in required if k not in by_key]
    if missing:
        return Conclusion("undecided", statement, f"not checked: {', '.join(missing)} (the sections that check "
                          "them did not run, or stopped early)", tuple(missing))
    open_ = next((c for c in links if c.verdict == "inconclusive"), None)
    if open_ is not None:
        path = [open_.key] + ([open_.cause] if open_.cause and open_.cause != open_.key else [])
        return Conclusion("undecided", statement, f"{open_.label} [{open_.key}] ({open_.statement}) is inconclusive: "
                          f"{open_.reason}", tuple(path))
    assumes = tuple(dict.fromkeys(a for c in links for a in c.assumes))
    if assumes:
        return Conclusion("established, assuming", statement,
                          "every hypothesis holds, assuming " + "; ".join(_text(a, assumptions) for a in assumes),
                          keys, assumes)
    basis = "certified" if all(c.certified for c in links) else "some links in floating point"
    return Conclusion("established", statement, f"every hypothesis holds ({basis})", keys)


__all__ = ["Assumption", "Claim", "Conclusion", "CONCLUSIONS", "VERDICTS", "propagate", "conclusion"]
