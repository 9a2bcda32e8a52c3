"""The summary lines of a verification, derived from the sections' results.

The sections compute; this module reads their verdicts and says, for each
statement, what it rests on: the claims it uses (``depends_on``) and the
inputs it takes on trust (``assumes``: the exponential-decay constants, with
their source).  :func:`claims_of` builds the :class:`~.claims.Claim` list,
:func:`assumptions_of` the assumptions, and
:func:`~netlqr_theory.report.claims.propagate` applies the rules once.

The keys of the claims (``SummaryEntry.key`` in the report, the elements of
``depends_on`` and of ``conclusion.chain``):

===================  ===========================================================
``K0``               ``theorem:main theorem``: K(0) stabilizing and in ``M^r``
``ed.walks``         ``lem:conditionsForLQR2``: the walks rate's interaction condition at K(0)
``ed.given``         ``lem:gradient_approximation``: the given C, rho against the errors at K(0)
``ed.finite``        ``lem:gradient_approximation``: finite ``L_i`` (``sigma0 > 0``)
``step@K0``          ``condition:stepsizecondition`` at K(0)
``kappa@K0``         ``condition:kappa low limit`` at K(0)
``T``                ``condition:T condition``
``performance``      ``result:performance of C(K(T))`` against a run of T steps
``step@run``         the step-size condition at every iterate of the run
``kappa@run``        the kappa limit at every iterate of the run
``stable@run``       every iterate of the run stabilizing (observed)
``lemma1``           ``lem:conditionsForLQR1`` over the controllers checked
``lemma2.table``     ``lem:conditionsForLQR2`` with the table's constants
``lemma2.tightest``  ``lem:conditionsForLQR2`` with the tightest constants found
===================  ===========================================================
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from .claims import Assumption, Claim
from .context import stabilize_hint

#: The main theorem's chain, in the order a reader checks it.
CHAIN = ("K0", "step@K0", "kappa@K0", "T", "ed.finite", "ed.given", "ed.walks", "step@run", "kappa@run",
         "stable@run")
#: The ED assumption keys.
ED_KEYS = ("ed.C", "ed.rho")


def _g(x: Any) -> str:
    return f"{x:.4g}" if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


def exact_gradient(data: Mapping[str, Any], settings: Mapping[str, Any]) -> bool:
    """Whether ``kappa`` reaches the largest distance of the graph: the localized gradient is then the exact
    gradient, and the kappa limit is not needed by the conclusion."""
    b = data.get("bounds") if isinstance(data.get("bounds"), dict) else {}
    g = (b or {}).get("graph") or {}
    dmax = g.get("diameter") if g.get("diameter") is not None else g.get("largest_distance")
    kappa = settings.get("kappa")
    return isinstance(dmax, int) and isinstance(kappa, int) and kappa >= dmax


def chain_of(data: Mapping[str, Any], settings: Mapping[str, Any]) -> tuple[str, ...]:
    """The keys the headline reads (:data:`CHAIN`, without the kappa limit when the gradient is exact)."""
    if exact_gradient(data, settings):
        return tuple(k for k in CHAIN if k not in ("kappa@K0", "kappa@run"))
    return CHAIN


def required_of(data: Mapping[str, Any], settings: Mapping[str, Any]) -> tuple[str, ...]:
    """The hypotheses without which the guarantee cannot be established: ``K(0)``, the step size, ``T``,
    and the kappa limit unless the gradient is exact."""
    base = ("K0", "step@K0", "T")
    return base if exact_gradient(data, settings) else (*base, "kappa@K0")


def assumptions_of(data: Mapping[str, Any]) -> dict[str, Assumption]:
    """The ED constants the bounds section used, as assumptions (none for a rate that is proved)."""
    ed = ((data.get("bounds") or {}).get("ed") or {}) if isinstance(data.get("bounds"), dict) else {}
    if not ed:
        return {}
    out: dict[str, Assumption] = {}
    kinds = ed.get("kinds") or {}
    for key, what in (("ed.C", "C"), ("ed.rho", "rho")):
        kind = kinds.get(what)
        value = ed.get(what)
        if value is None or kind in (None, "proved"):
            continue
        text = {"given": f"the given ED constant {what} = {_g(value)}",
                "fitted": f"{what} = {_g(value)} fitted at K(0) (a measurement, not a proof)",
                "table": f"{what} = {_g(value)} from tab:theoretical_bound (the paper's row for its graph family)",
                }.get(kind, f"{what} = {_g(value)} ({kind})")
        out[key] = Assumption(key, text, "given" if kind == "given" else "fitted" if kind == "fitted" else "reading")
    return out


def _verdict(d: Any) -> tuple[str, str, bool] | None:
    if not isinstance(d, Mapping) or d.get("verdict") not in ("holds", "violated", "vacuous", "inconclusive"):
        return None
    return d["verdict"], str(d.get("reason") or ""), bool(d.get("certified", False))


def _initial_claim(data: Mapping[str, Any], settings: Mapping[str, Any], in_Mr: bool, certify: bool) -> list[Claim]:
    ini = data.get("initial")
    if not isinstance(ini, dict):
        return []
    r = settings.get("r")
    rho = ini.get("spectral_radius")
    rho_txt = f"rho(A - B K0) = {rho:.6g}" if isinstance(rho, float) and math.isfinite(rho) else "rho(A - B K0)"
    stable = ini.get("stable")
    cert = bool(certify and ini.get("stable_basis") == "verified Lyapunov certificate")
    basis = "certified" if cert else "floating point, uncertified"
    statement = f"hypothesis: K(0) stabilizing and in M^r (r = {r})"
    if stable is False:
        v, why = "violated", f"{rho_txt} >= 1 ({basis}); {stabilize_hint(r)}"
    elif not in_Mr:
        v, why = "violated", f"K0 acts on states more than r = {r} hops away; {stabilize_hint(r)}"
    elif stable is None:
        v, why = "inconclusive", f"stability undecided: {ini.get('stable_reason', 'no certificate')}"
    else:
        v, why = "holds", f"{rho_txt} < 1 ({basis})"
    return [Claim("K0", "theorem:main theorem", statement, v, why, certified=cert and v != "inconclusive",
                  section="initial")]


def _bounds_claims(b: Mapping[str, Any], settings: Mapping[str, Any], ed_assumed: tuple[str, ...]) -> list[Claim]:
    out: list[Claim] = []
    if "step_size" in b and "ed" not in b:            # K0 does not stabilize: nothing computed
        return out
    eta, kappa, T = settings.get("eta"), settings.get("kappa"), settings.get("T")
    g = b.get("graph") or {}
    dmax = g.get("diameter") if g.get("diameter") is not None else g.get("largest_distance")
    exact = exact_gradient({"bounds": b}, settings)
    ed_keys: list[str] = []
    for v in (b.get("ed") or {}).get("verdicts") or []:
        key = v.get("key")
        vv = _verdict(v)
        if not key or vv is None:
            continue
        ed_keys.append(key)
        contra = tuple(v.get("contradicts") or ())
        out.append(Claim(key, v.get("label", ""), v.get("statement", ""), vv[0], vv[1], depends_on=("K0",),
                         certified=vv[2], contradicts=contra, section="bounds"))
    # the ED checks that decide whether a rate or a finite L_i exists are dependencies; the check of given
    # constants is not: it refutes the assumption they are (contradicts), which rule 2 of claims applies
    base = ("K0", *(k for k in ed_keys if k != "ed.given"))
    step = _verdict((b.get("step_size") or {}).get("verdict"))
    if step:
        out.append(Claim("step@K0", "condition:stepsizecondition",
                         f"hypothesis: eta = {_g(eta)} meets the step-size condition at K(0)", step[0], step[1],
                         depends_on=base, assumes=ed_assumed, certified=step[2], section="bounds"))
    kl = _verdict((b.get("kappa_lower_limit") or {}).get("verdict"))
    if kl:
        reason = kl[1]
        if exact:
            reason += (f"; not needed: kappa = {kappa} >= the largest distance {dmax}, so the localized gradient "
                       "is the exact gradient")
        out.append(Claim("kappa@K0", "condition:kappa low limit",
                         f"hypothesis: kappa = {kappa} above its lower limit at K(0)", kl[0], reason,
                         depends_on=base, assumes=ed_assumed, certified=kl[2], section="bounds"))
    tv = _verdict((b.get("T_min") or {}).get("verdict"))
    if tv:
        eps = (b.get("T_min") or {}).get("epsilon")
        out.append(Claim("T", "condition:T condition", f"hypothesis: T = {T} >= T_min(epsilon = {_g(eps)})",
                         tv[0], tv[1], depends_on=("K0",), certified=tv[2], section="bounds"))
    pv = _verdict((b.get("performance_gap") or {}).get("verdict"))
    if pv:
        deps = ["step@K0", "T"] + ([] if exact else ["kappa@K0"])
        out.append(Claim("performance", "result:performance of C(K(T))",
                         "result: C(K(T)) - C(K*) within the bound, against a run of T steps", pv[0], pv[1],
                         depends_on=tuple(d for d in deps if any(c.key == d for c in out)), assumes=ed_assumed,
                         section="bounds"))
    tr = ((b.get("trajectory") or {}).get("verdicts") or {})
    for cond, key, dep in (("step_size", "step@run", "step@K0"), ("kappa_lower_limit", "kappa@run", "kappa@K0"),
                           ("stability", "stable@run", "K0")):
        v = _verdict(tr.get(cond))
        if v is None:
            continue
        reason = v[1]
        if cond == "kappa_lower_limit" and exact:
            reason += f"; not needed: kappa = {kappa} >= the largest distance {dmax}"
        out.append(Claim(key, tr[cond].get("label", ""), tr[cond].get("statement", ""), v[0], reason,
                         depends_on=(dep,), assumes=() if cond == "stability" else ed_assumed, certified=False,
                         section="bounds"))
    return out


#: Verdicts over several controllers: the strongest finding decides (one violation violates).
_ORDER = ("violated", "inconclusive", "holds", "vacuous")


def _combine(verdicts: Mapping[str, str]) -> str:
    present = set(verdicts.values())
    return next((v for v in _ORDER if v in present), "inconclusive")


def _by_verdict(verdicts: Mapping[str, str]) -> str:
    groups: dict[str, list[str]] = {}
    for name, v in verdicts.items():
        groups.setdefault(v, []).append(name)
    return "; ".join(f"{v} for {', '.join(names)}" for v, names in sorted(groups.items(),
                                                                         key=lambda kv: _ORDER.index(kv[0])))


def _get(c: Any, path: tuple[str, ...]) -> Any:
    for p in path:
        c = c.get(p) if isinstance(c, dict) else None
    return c


def _decay_claims(dec: Mapping[str, Any]) -> list[Claim]:
    """Each lemma's statement over the controllers the decay section checked."""
    ctrls = dec.get("controllers") or {}
    if not ctrls:
        return []
    names = ", ".join(ctrls)
    out: list[Claim] = []

    def verdicts(path: tuple[str, ...]) -> dict[str, str]:
        return {n: _get(c, path)["verdict"] for n, c in ctrls.items()
                if isinstance(_get(c, path), dict) and _get(c, path).get("verdict") in _ORDER}

    v1 = verdicts(("lemma1", "statement"))
    if v1:
        hyp = {n: (c.get("lemma1") or {}).get("verdict") for n, c in ctrls.items()}
        failed = [n for n, h in hyp.items() if h == "violated"]
        w = ((ctrls[failed[0]].get("lemma1") or {}).get("witness") or {}) if failed else {}
        where = f" (first: {failed[0]} at t = {w.get('t')}, kappa = {w.get('kappa')})" if w else ""
        rest = {n: v for n, v in v1.items() if n not in failed}
        reason = (f"the hypothesis ||[(A-BK)^t]_i'j|| <= rho ||[(A-BK)^t]_ij|| fails for {', '.join(failed)}{where}"
                  if failed else "")
        if rest:
            reason = "; ".join(x for x in (reason, _by_verdict(rest)) if x)
        out.append(Claim("lemma1", "lem:conditionsForLQR1", f"ratio hypothesis => ED ({names})", _combine(v1),
                         reason, section="decay"))
    for key, what, ckey in (("statement", "the table's constants", "lemma2.table"),
                            ("statement_tightest", "the tightest constants", "lemma2.tightest")):
        v2 = verdicts(("lemma2", key))
        no_row = all("has no row" in str(_get(c, ("lemma2", "walks", "note")) or "") for c in ctrls.values())
        if not v2 or (key == "statement" and no_row):      # no table row: that reading does not apply
            continue
        sub = "interaction" if key == "statement" else "interaction_tightest"
        vals = {n: _get(c, ("lemma2", sub, "value")) for n, c in ctrls.items()}
        worst = max(((v, n) for n, v in vals.items() if isinstance(v, (int, float))), default=None)
        reason = _by_verdict(v2)
        if worst is not None:
            reason += f"; largest overline[A - BK] D = {worst[0]:.4g} ({worst[1]}; the lemma needs <= 1)"
        out.append(Claim(ckey, "lem:conditionsForLQR2", f"walks and interaction => ED, {what}", _combine(v2),
                         reason, section="decay"))
    return out


def claims_of(data: Mapping[str, Any], settings: Mapping[str, Any], *, in_Mr: bool, certify: bool,
              assumptions: Mapping[str, Assumption]) -> list[Claim]:
    """Every claim of a report (before propagation), section by section."""
    ed_assumed = tuple(k for k in ED_KEYS if k in assumptions)
    out = _initial_claim(data, settings, in_Mr, certify)
    b = data.get("bounds")
    if isinstance(b, dict):
        out += _bounds_claims(b, settings, ed_assumed)
    dec = data.get("decay")
    if isinstance(dec, dict):
        out += _decay_claims(dec)
    return out


__all__ = ["CHAIN", "ED_KEYS", "assumptions_of", "claims_of", "chain_of", "exact_gradient", "required_of"]
