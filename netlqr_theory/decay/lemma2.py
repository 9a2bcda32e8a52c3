"""``lem:conditionsForLQR2`` checked on a controller (:func:`lemma2_check`).

The walk-count condition in ``G(r)`` with the constants of
``tab:theoretical_bound`` and with the tightest constants found
(:mod:`netlqr_theory.walks`), and the interaction condition
``overline[A - BK] * D <= 1``; :func:`control_range` is the range ``r`` of
a controller.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import walks as wb
from ..blocks import min_range
from ..errors import NetlqrError, InputError
from ..sed import block_norm_bounds, closed_loop_error
from ..sed.norms import float_up
from .common import as_controller, check_int, max_distance, to_json


# ================================================================= Lemma 2
@dataclass(frozen=True)
class ConditionCheck:
    """One inequality of a hypothesis: its value, verdict and margin.

    Attributes
    ----------
    verdict : str
    value : float or None
        For the walk count: ``max count / (C D^t rho^kappa)`` over the range
        (``<= 1`` means it holds); for the interaction: ``overline[A - BK] * D``.
    margin : float or None
        ``1 - value`` (positive when the condition holds).
    constants : dict
        ``C``, ``D``, ``rho`` used (and their source).
    witness : dict or None
        A violating ``(t, kappa, i, j, count, bound)``, or where the value is attained.
    note : str or None
    value_enclosure : (float, float) or None
        Rigorous bounds of ``value`` (interaction condition).
    """

    verdict: str
    value: float | None
    margin: float | None
    constants: dict
    witness: dict | None = None
    note: str | None = None
    value_enclosure: tuple[float, float] | None = None

    def to_dict(self) -> dict:
        d = {"verdict": self.verdict, "value": self.value, "margin": self.margin, "constants": self.constants,
             "witness": self.witness}
        if self.value_enclosure is not None:
            lo, hi = self.value_enclosure
            d["value_enclosure"] = [lo, hi]
            d["margin_enclosure"] = [1.0 - hi, 1.0 - lo]
        if self.note:
            d["note"] = self.note
        return to_json(d)


@dataclass(frozen=True)
class Lemma2Check:
    """The hypotheses of ``lem:conditionsForLQR2`` on one controller.

    Attributes
    ----------
    r : int
        The range of ``G(r)`` used.
    walks, interaction : ConditionCheck
        With the constants of ``tab:theoretical_bound`` (default reading of the row).
    walks_tightest, interaction_tightest : ConditionCheck
        With the tightest constants found on this graph (``walks.tightest_constants``):
        the point of the Pareto front with the smallest ``D``, then the smallest ``rho``.
    readings : dict
        Other readings: ``"t>=1"`` (walk lengths from 1; the lemma does not say whether ``t = 0``,
        the single walk ``i -> i``, is included, and a row with ``C < 1`` such as the Cycle's fails
        there) and the Cycle row's ``"bound"``/``"columns"``: name -> dict.
    verdict : str
        ``"holds"`` when both conditions hold with the table's constants,
        ``"violated"`` when one is violated, else ``"inconclusive"``.
    rho : float or None
        The table's ``rho`` (the decay rate the lemma then promises).
    note : str or None
    verdict_tightest, rho_tightest :
        The same with the tightest constants found.  On a finite range the walk
        condition holds for every ``rho`` with a large enough ``C``, so this
        reading can promise any rate: only uniformity in ``n`` gives it content.
    """

    r: int
    walks: ConditionCheck
    interaction: ConditionCheck
    walks_tightest: ConditionCheck
    interaction_tightest: ConditionCheck
    readings: dict
    verdict: str
    rho: float | None
    note: str | None = None
    verdict_tightest: str = "inconclusive"
    rho_tightest: float | None = None

    def to_dict(self) -> dict:
        d = {"verdict": self.verdict, "r": self.r, "rho": self.rho, "verdict_tightest": self.verdict_tightest,
             "rho_tightest": self.rho_tightest, "walks": self.walks.to_dict(),
             "interaction": self.interaction.to_dict(), "walks_tightest": self.walks_tightest.to_dict(),
             "interaction_tightest": self.interaction_tightest.to_dict()}
        if self.readings:
            d["readings"] = self.readings
        if self.note:
            d["note"] = self.note
        return to_json(d)


def _both(*verdicts: str) -> str:
    if any(v == "violated" for v in verdicts):
        return "violated"
    if all(v == "holds" for v in verdicts):
        return "holds"
    return "inconclusive"


def _overline_bounds(system: Any, K: np.ndarray, closed_loop: tuple | None = None) -> tuple[float, float, float]:
    """``overline[A - BK]``: float value and rigorous bounds (rounding of ``A - BK`` included).
    ``closed_loop``: ``(F, E)`` with ``F = fl(A - B K)`` and ``E >= |F - (A - B K)|`` already computed."""
    if closed_loop is not None and closed_loop[1] is not None:
        F, E1 = closed_loop
    else:
        F = system.A - system.B @ K
        E1 = closed_loop_error(system.A, system.B, K, F)
    x = system.partition.x
    est, lo, hi = block_norm_bounds(F, x, x, abs_error=E1)
    return float(est.max()), float(lo.max()), float(hi.max())


def _interaction(ov: tuple[float, float, float], D: Any, source: str) -> ConditionCheck:
    est, lo, hi = ov
    if D is None:
        return ConditionCheck("inconclusive", None, None, {"D": None, "source": source}, None,
                              "no constant D available")
    import flint

    Da = D if isinstance(D, flint.arb) else flint.arb(float(D))
    Df = float(Da.mid())
    value = est * Df
    up = flint.arb(hi) * Da
    dn = flint.arb(lo) * Da
    if up <= 1:
        verdict = "holds"
    elif dn > 1:
        verdict = "violated"
    else:
        verdict = "inconclusive"
    v_lo = -float_up(-dn.lower()) if dn.is_finite() else None
    v_hi = float_up(up.upper()) if up.is_finite() else None
    consts = {"D": Df, "D_enclosure": [-float_up(-Da.lower()), float_up(Da.upper())],
              "overline_A_minus_BK": est, "overline_A_minus_BK_enclosure": [lo, hi], "source": source}
    return ConditionCheck(verdict, value, 1.0 - value, consts, None, None,
                          None if v_lo is None or v_hi is None else (v_lo, v_hi))


@dataclass(frozen=True)
class _WalkRange:
    """The walk lengths ``tmin..t_max``, distances ``0..kappa_max`` and pairs of a walk-count check."""

    t_max: int
    kappa_max: int
    pairs: str
    tmin: int = 0

    def starting_at(self, tmin: int) -> "_WalkRange":
        return _WalkRange(self.t_max, self.kappa_max, self.pairs, tmin)


def _walk_check(graph: Any, r: int, constants: tuple, source: str, rng: _WalkRange) -> ConditionCheck:
    """The walk condition ``|W^t_{i->j}(r)| <= C D^t rho^kappa`` with ``constants = (C, D, rho)`` over ``rng``."""
    C, D, rho = constants
    res = wb.check_bound(graph, r, C, D, rho, tmax=rng.t_max, kappamax=rng.kappa_max, pairs=rng.pairs,
                         tmin=rng.tmin)
    value = None if res.tightness is None else (0.0 if res.tightness == math.inf else 1.0 / res.tightness)
    if res.tightness is None:
        value = 0.0
    wit = res.violations[0] if res.violations else res.tightness_at
    sources = getattr(res, "sources", None)
    consts = {"C": float(C), "D": float(D), "rho": float(rho), "source": source, "pairs": rng.pairs,
              "t_range": [res.tmin, res.tmax], "kappa_range": [0, res.kappamax],
              "sources": "all" if sources is None else
                         f"{len(sources)} of {graph.n} (work budget): {list(sources)}"}
    note = f"{len(res.violations)} violated (t, kappa) cells" if res.violations else None
    if sources is not None:
        extra = (f"only the pairs from {len(sources)} of {graph.n} sources checked (work budget)"
                 + ("; every checked comparison held" if getattr(res, "holds_on_sources", False) else ""))
        note = extra if note is None else f"{note}; {extra}"
    return ConditionCheck(res.verdict, value, None if value is None else 1.0 - value, consts,
                          None if wit is None else dict(wit), note)


def _tightest(graph: Any, r: int, t_max: int, kappa_max: int) -> tuple[Any, str | None]:
    try:
        return wb.tightest_constants(graph, r, tmax=t_max, kappamax=kappa_max), None
    except (NetlqrError, ValueError, ArithmeticError) as exc:   # the search may refuse a graph; report why
        return None, f"tightest_constants failed: {type(exc).__name__}: {exc}"


def _front(result: Any) -> list[tuple[float, float, float]]:
    """Normalise the tightest-constants result to a list of ``(C, D, rho)`` floats."""
    if result is None:
        return []
    items = getattr(result, "front", result)
    out = []
    for it in items:
        if isinstance(it, dict):
            c, d, r = it.get("C"), it.get("D"), it.get("rho")
        elif hasattr(it, "C"):
            c, d, r = it.C, it.D, it.rho
        else:
            c, d, r = it
        out.append((float(c), float(d), float(r)))
    return out


def control_range(system: Any, K: Any) -> int:
    """Smallest ``r`` with ``K in M^r`` (``0`` for a block-diagonal or zero ``K``).

    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=6)
    >>> control_range(s, s.K0), control_range(s, s.A)
    (0, 1)
    """
    K = as_controller(system, K)
    r = min_range(K, system.graph, system.partition.u, system.partition.x)
    return 0 if not np.isfinite(r) else int(r)


def lemma2_check(system: Any, K: Any, *, r: int | None = None, t_max: int = 20, kappa_max: int | None = None,
                 pairs: str = "dist==kappa", closed_loop: tuple | None = None) -> Lemma2Check:
    """Check the hypotheses of ``lem:conditionsForLQR2`` for one controller.

    Walk counts ``|W^t_{i->j}(r)|`` in ``G(r)`` against ``C D^t rho^kappa`` for
    ``t = 0..t_max``, ``kappa = 0..kappa_max`` (default ``min(20, d_max)``),
    exact integer counts and certified bounds
    (:func:`netlqr_theory.walks.check_bound`); the interaction
    ``overline[A - BK] * D <= 1`` with ``overline`` the largest block spectral
    norm, bracketed rigorously.  Both with the table's constants for
    ``graph.family`` and with the tightest constants found
    (``walks.tightest_constants``: the walk condition then holds by
    construction, and the interaction uses the smallest ``D`` on the front with ``rho < 1``).
    ``closed_loop``: ``(F, E)``, ``F = fl(A - B K)`` with its rounding bound ``E``
    (:func:`netlqr_theory.sed.closed_loop_powers` gives both at ``t = 1``), used instead of computing them.

    ``r`` defaults to ``max(1, control_range(K))``: ``K in M^r`` is what the
    lemma assumes, and ``A - BK`` lives in ``M^max(1, r)`` (``G(0)`` has no
    edges, so ``r = 0`` would count no walk at all).

    Returns
    -------
    Lemma2Check

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("grid", n=5)
    >>> c = lemma2_check(s, s.K0, t_max=8)
    >>> c.walks.verdict, c.interaction.verdict, c.interaction.value > 1
    ('holds', 'violated', True)
    """
    K = as_controller(system, K)
    g = system.graph
    dmax = max_distance(g)
    rK = control_range(system, K)
    r_used = max(1, rK) if r is None else check_int(r, "r")
    kmax = min(20, dmax) if kappa_max is None else check_int(kappa_max, "kappa_max")
    t_max = check_int(t_max, "t_max")
    ov = _overline_bounds(system, K, closed_loop)
    rng = _WalkRange(t_max, kmax, pairs)
    notes = []
    if r is None and rK < 1:
        notes.append(f"K is in M^{rK}; G(r) taken with r = 1 because A - BK is in M^1")
    readings: dict = {}
    rho_tab = None
    try:
        row = wb.paper_row(g.family) if g.family in wb.FAMILIES else None
    except InputError:
        row = None
    if row is None:
        walks = ConditionCheck("inconclusive", None, None, {"source": "tab:theoretical_bound"}, None,
                               f"tab:theoretical_bound has no row for the graph {g.describe()}")
        inter = _interaction(ov, None, "tab:theoretical_bound")
    else:
        C, D, rho = wb.paper_constants(g)
        Ca, Da, rhoa = wb.paper_constants_arb(g)
        rho_tab = rho
        src = f"tab:theoretical_bound ({g.family}, reading {row.default_reading!r})"
        walks = _walk_check(g, r_used, (C, D, rho), src, rng)
        inter = _interaction(ov, Da, src)
        w1 = _walk_check(g, r_used, (C, D, rho), src + ", t >= 1", rng.starting_at(1))
        readings["t>=1"] = {"walks": w1.to_dict(), "interaction": inter.to_dict()}
        for name in row.readings:
            if name == row.default_reading:
                continue
            C2, D2, rho2 = wb.paper_constants(g, name)
            w2 = _walk_check(g, r_used, (C2, D2, rho2), f"tab:theoretical_bound ({g.family}, reading {name!r})", rng)
            readings[name] = {"walks": w2.to_dict(),
                              "interaction": _interaction(ov, wb.paper_constants_arb(g, name)[1],
                                                          name).to_dict()}
    tight, why = _tightest(g, r_used, t_max, kmax)
    if tight is not None and getattr(tight, "sources", None) is not None:
        notes.append(f"tightest constants from {len(tight.sources)} of {g.n} sources (work budget): lower "
                     "bounds, not certified")
    front = [c for c in _front(tight) if c[2] < 1]
    if not front:
        wt = ConditionCheck("inconclusive", None, None, {"source": "tightest found"}, None,
                            why or "no tightest constants with rho < 1")
        it = _interaction(ov, None, "tightest found")
    else:
        # the interaction only sees D: take the smallest D, then (the strongest promise) the smallest rho
        Cb, Db, rb = min(front, key=lambda c: (c[1], c[2]))
        src = "tightest found (smallest D, then smallest rho < 1)"
        wt = _walk_check(g, r_used, (Cb, Db, rb), src, rng)
        it = _interaction(ov, Db, src)
    verdict = _both(walks.verdict, inter.verdict)
    return Lemma2Check(r_used, walks, inter, wt, it, readings, verdict, rho_tab, "; ".join(notes) or None,
                       _both(wt.verdict, it.verdict), wt.constants.get("rho"))

__all__ = ["ConditionCheck", "Lemma2Check", "lemma2_check", "control_range"]
