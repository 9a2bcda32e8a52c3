"""Where the Exponential Decay constants ``C`` and ``rho`` come from, for any graph.

``lem:gradient_approximation`` (b) needs ``||h_i(K) - grad_{K_i} C(K)|| <= C L_i rho^(kappa+1)``
at every iterate.  Four sources (docs/theory/exponential_decay.md, section 8, derived here):

``table``
    ``rho`` of ``tab:theoretical_bound`` for the graph's family (the paper's route:
    walk counts of the family, then ``lem:conditionsForLQR2``); only for the
    line, cycle, f-ary tree and grid.
``walks``
    ``rho`` from walk-count constants that this module proves for the graph's
    own ``G(r)`` with a self-loop at every agent (:func:`walk_potential_bound`:
    ``|W^t_{i->j}(r)| <= D(rho)^t rho^dist(i,j)`` for every ``t``, any graph; the
    diagonal blocks of ``A - BK`` make walks that stay at an agent), the smallest
    ``rho`` for which ``lem:conditionsForLQR2``'s interaction hypothesis
    ``overline[A - BK] D(rho) <= 1`` holds at ``K0``; where it holds for no ``rho``,
    no rate is offered.
``fitted``
    ``C`` and ``rho`` of the controller's one ED fit
    (:func:`netlqr_theory.decay.fitted_decay`: every agent, or a stated sample on a
    large system), the fit the decay section and ``netlqr figure decay`` show.
``given``
    The user's ``C`` and ``rho``.

No proof gives ``C``: the paper's route to it goes through ``C_{Q_K^i}`` of its
unavailable supplementary.  With ``table`` and ``walks`` the constant ``C`` is
fitted at ``K0`` (:func:`~netlqr_theory.bounds.ed.fit_C`) and called fitted.  A
fitted ``C`` is a lower bound of the uniform constant the theorem needs, so
every statement built on it holds only *assuming* it (the report words it
"holds, assuming ..."); given constants are assumptions too, and the report
checks them against the errors measured at ``K0``.  ``ResolvedED.details["kinds"]``
says which kind each constant is (``given``, ``fitted``, ``table``, ``proved``).

``auto`` picks ``given`` when given, else ``table`` for a family of the table
(this reproduces the paper), else ``walks``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

import numpy as np

from ..display import summary_repr
from ..blocks import block_norms
from ..errors import InputError, NetlqrError
from ..sed import block_norm_bounds, closed_loop_error
from ..system import NetworkedSystem
from ..walks.potential import POTENTIAL_MAX_WORK, WalkPotential, walk_potential_bound
from .ed import EDConstants, ed_constants, table_rho

#: Significant digits of the rounded-up ``rho`` of the walks source, and of the reported ``D``
#: (rounded up; the interaction condition itself is decided with the exact ``D``).
DIGITS = 4
D_DIGITS = 8


def _decimal_up(x: float, digits: int = DIGITS) -> Fraction:
    if x <= 0:
        return Fraction(0)
    e = math.floor(math.log10(x)) - digits + 1
    q = Fraction(10) ** e if e >= 0 else Fraction(1, 10 ** (-e))
    m = math.ceil(Fraction(x) / q)
    return m * q


def _overline(system: NetworkedSystem, K: np.ndarray) -> tuple[float, float, str]:
    """``overline[A - BK]`` (largest block spectral norm): ``(value, rigorous upper bound, method)``."""
    F = system.A - system.B @ K
    x = system.partition.x
    try:
        est, _lo, hi = block_norm_bounds(F, x, x, abs_error=closed_loop_error(system.A, system.B, K, F))
        return float(est.max()), float(hi.max()), "certified upper bound (netlqr_theory.sed.block_norm_bounds)"
    except (NetlqrError, np.linalg.LinAlgError, ArithmeticError) as exc:     # pragma: no cover - float only
        v = float(block_norms(F, x, x).max())
        return v, v, f"floating point, uncertified (the rigorous bound failed: {type(exc).__name__}: {exc})"


@dataclass(frozen=True)
class WalkRate:
    """The walks source's rate: ``rho`` (``None``: not offered), the proved walk-count bound
    ``|W^t_ij(r)| <= D^t rho^dist(i,j)`` with the self-loop walks counted, and Lemma 2's interaction."""

    __repr__ = summary_repr

    rho: float | None
    C_walk: int
    D: float
    lemma2_interaction: str          # holds / violated
    overline: float
    overline_upper: float
    product: float
    exact_potential: bool
    note: str

    def to_dict(self) -> dict:
        return {"C": self.C_walk, "D": self.D, "rho": self.rho, "r": None, "self_loops": True,
                "bound": "|W^t_{i->j}(r)| <= C D^t rho^dist(i,j) for every t >= 0, walks that stay at an agent "
                         "(the diagonal blocks of A - BK) counted (proved, derived here)",
                "exact_per_target": self.exact_potential,
                "lemma2_interaction": {"verdict": self.lemma2_interaction, "overline_A_minus_BK": self.overline,
                                       "overline_upper": self.overline_upper, "product_upper": self.product,
                                       "at": "K0"},
                "note": self.note}


def walk_rate(system: NetworkedSystem, K: Any, r: int) -> WalkRate:
    """The smallest ``rho`` (4 digits, rounded up) with ``overline[A - BK] D(rho) <= 1`` (Lemma 2's
    interaction) where ``D(rho)`` bounds the walks of ``G(max(1, r))`` *with a self-loop at every agent*:
    ``[(A - BK)^t]_ij`` sums products of blocks along sequences that may stay at an agent (the diagonal
    blocks), so those walks are counted: ``D(rho) = 1 + D_G(r)(rho)`` (:func:`walk_potential_bound`).
    When no ``rho`` in ``(0, 1)`` satisfies the condition, no rate is offered (``rho = None``).

    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.graphs import line
    >>> import numpy as np
    >>> s = paper_system("line", n=40).with_(A=0.3 * (np.eye(40) + line(40).adjacency), K0=np.zeros((40, 40)))
    >>> w = walk_rate(s, s.K0, 1)         # 0.3 (1 + 1/rho + rho) <= 1: rho = 0.5657...
    >>> w.rho, w.lemma2_interaction
    (0.5658, 'holds')
    """
    rr = max(1, min(int(r), max(_largest_distance(system), 1)))     # G(r) = G(largest distance) beyond it
    K = np.asarray(K, float)
    wp = walk_potential_bound(system.graph, rr)
    ov, ov_hi, how = _overline(system, K)
    if wp.rows.size == 0:
        ok = ov_hi <= 1.0
        return WalkRate(0.5 if ok else None, 1, 1.0, "holds" if ok else "violated", ov, ov_hi, ov_hi, True,
                        "G(r) has no edge: the only walks stay at an agent; "
                        + ("any rho works (0.5 reported)" if ok else "overline[A - BK0] > 1: no rate offered"))
    lo, hi = math.log(1e-6), math.log(0.9999)
    f = lambda s: 1.0 + wp.D(math.exp(s))              # convex in s = log rho; + 1: the self-loops
    a, b = lo, hi
    for _ in range(200):                                # golden-section search of the minimum
        m1, m2 = a + (b - a) * 0.382, a + (b - a) * 0.618
        if f(m1) <= f(m2):
            b = m2
        else:
            a = m1
    s_star = 0.5 * (a + b)
    if ov_hi * f(s_star) > 1.0:
        note = (f"overline[A - BK0] = {ov:.6g} ({how}); overline[A - BK0] D(rho) > 1 for every rho in (0, 1) "
                f"(at least {ov_hi * f(s_star):.4g}, at rho = {math.exp(s_star):.4g}, self-loop walks counted): "
                "lem:conditionsForLQR2 gives no rate at K0, so none is offered")
        return WalkRate(None, 1, float(f(s_star)), "violated", ov, ov_hi, ov_hi * f(s_star), wp.exact, note)
    a, b = lo, s_star                                  # smallest s with ov_hi D(e^s) <= 1
    if ov_hi * f(a) <= 1.0:
        b = a
    for _ in range(200):
        mid = 0.5 * (a + b)
        if ov_hi * f(mid) <= 1.0:
            b = mid
        else:
            a = mid
    rho_q = _decimal_up(math.exp(b))
    if rho_q >= 1:
        rho_q = Fraction(9999, 10000)
    D_exact = 1 + wp.D_exact(rho_q)
    D_q = _decimal_up(float(D_exact) * (1 + 1e-12), D_DIGITS)
    if D_q < D_exact:                                  # pragma: no cover - rounding guard
        D_q = _decimal_up(float(D_exact) * (1 + 1e-9), D_DIGITS)
    prod = float(Fraction(ov_hi) * D_exact)            # exact D times the rigorous upper bound of overline
    verdict = "holds" if Fraction(ov_hi) * D_exact <= 1 else "violated"
    note = (f"overline[A - BK0] = {ov:.6g} ({how}); the smallest rho with overline[A - BK0] D(rho) <= 1, "
            "self-loop walks counted: the strongest rate lem:conditionsForLQR2 gives at K0")
    return WalkRate(float(rho_q) if verdict == "holds" else None, 1, float(D_q), verdict, ov, ov_hi, prod,
                    wp.exact, note)


# ------------------------------------------------------------------ resolution
def resolve_source(system: NetworkedSystem, requested: str) -> tuple[str, str]:
    """``(source, why)`` for a requested source (``"auto"`` resolved; see the module docstring).

    >>> from netlqr_theory.examples import paper_system
    >>> resolve_source(paper_system("grid", n=3), "auto")[0]
    'table'
    """
    fam_rho = table_rho(system)
    if requested == "auto":
        if fam_rho is not None:
            return "table", (f"auto: the graph is a {system.graph.family} of tab:theoretical_bound, so the paper's "
                             "row applies (no --ed-C/--ed-rho given)")
        return "walks", ("auto: the graph is not a family of tab:theoretical_bound and no --ed-C/--ed-rho were "
                         "given, so the walk-count constants of its own G(r)")
    if requested == "table" and fam_rho is None:
        raise InputError(f"--ed-constants table: the graph ({system.graph.describe()}) is not a family of "
                         "tab:theoretical_bound (line, cycle, f-ary tree, grid); use walks, fitted or given",
                         culprit="--ed-constants")
    return requested, f"requested: --ed-constants {requested}"


@dataclass(frozen=True)
class ResolvedED:
    """The resolved ED constants and what they rest on."""

    __repr__ = summary_repr

    ed: EDConstants
    source: str
    why: str
    conditional: bool
    conditional_note: str | None
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = {"source": self.source, "why": self.why, "conditional": self.conditional}
        if self.conditional_note:
            out["conditional_note"] = self.conditional_note
        out.update(self.details)
        return out


def resolve_ed(system: NetworkedSystem, K: Any, *, r: float, settings: Any, evaluation: Any = None,
               fit_kappas: Any = None, ed_fit: Any = None) -> ResolvedED:
    """The ED constants of the chosen source (``settings``: a :class:`~.settings.BoundsSettings`).

    ``details["kinds"]`` says where ``C`` and ``rho`` come from: ``given``, ``fitted`` (a measurement
    at ``K``), ``table`` (the paper's row), ``proved`` (Lemma 2's interaction verified at ``K``), or
    ``None`` (not available).  ``ed_fit``: the controller's one ED fit
    (:func:`netlqr_theory.decay.fitted_decay`), used by the ``fitted`` source (computed when not given).

    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.bounds.settings import BoundsSettings
    >>> s = paper_system("line", n=6, sigma0=0.2)
    >>> res = resolve_ed(s, s.K0, r=1, settings=BoundsSettings(ed_C=3.0, ed_rho=0.4))
    >>> res.source, res.ed.C, res.ed.rho, res.details["kinds"]
    ('given', 3.0, 0.4, {'C': 'given', 'rho': 'given'})
    """
    source, why = resolve_source(system, settings.ed_constants)
    K = np.asarray(system.K0 if K is None else K, float)
    details: dict[str, Any] = {}
    cond_note = ("C is fitted at K0, a lower bound of the uniform constant that lem:gradient_approximation (b) "
                 "needs (C_{Q_K^i} is in the unavailable supplementary, so no proof gives C): every statement "
                 "built on it holds only assuming it")
    if source == "given":
        ed = ed_constants(system, K, r=r, C=settings.ed_C, rho=settings.ed_rho, evaluation=evaluation)
        details["kinds"] = {"C": "given", "rho": "given"}
        return ResolvedED(_tag(ed, "given"), source, why, True,
                          "the given C and rho are the user's assumption that the ED bound holds uniformly", details)
    if source == "table":
        ed = ed_constants(system, K, r=r, evaluation=evaluation, fit_kappas=fit_kappas)
        ed = replace(ed, source_rho="table: tab:theoretical_bound (graph family)",
                     source_C=_fitted_C_text(ed.source_C, "the table's rho"))
        details["kinds"] = {"C": "fitted" if ed.C is not None else None, "rho": "table"}
    elif source == "walks":
        rw = max(1, min(int(math.ceil(r)) if math.isfinite(r) else system.n, max(_largest_distance(system), 1)))
        w = walk_rate(system, K, rw)
        wd = w.to_dict()
        wd["r"] = rw
        wd["r_note"] = "G(max(1, r)), with r beyond the largest distance acting as the largest distance"
        details["walk_constants"] = wd
        if w.rho is None:
            base = ed_constants(system, K, r=r, rho=0.5, C=0.0, evaluation=evaluation)
            ed = replace(base, rho=None, C=None, source_rho=f"walks: not offered: {w.note}",
                         source_C="not available: the walks source offers no rate")
            details["kinds"] = {"C": None, "rho": None}
        else:
            ed = ed_constants(system, K, r=r, rho=w.rho, evaluation=evaluation, fit_kappas=fit_kappas)
            ed = replace(ed, source_rho=f"walks: {w.note}", source_C=_fitted_C_text(ed.source_C, "the walks rho"))
            details["kinds"] = {"C": "fitted" if ed.C is not None else None, "rho": "proved"}
    else:  # fitted
        ed, extra = _fitted(system, K, r=r, evaluation=evaluation, ed_fit=ed_fit)
        details.update(extra)
        details["kinds"] = {"C": "fitted" if ed.C is not None else None,
                            "rho": "fitted" if ed.rho is not None else None}
        cond_note = ("C and rho are the envelope of the decay measured at K0 (one fit per controller, shared "
                     "with the decay section and netlqr figure decay): lower bounds of the uniform constants "
                     "lem:gradient_approximation (b) needs; every statement built on them holds only assuming them")
    return ResolvedED(_tag(ed, source), source, why, True, cond_note, details)


def _fitted_C_text(src: str, at: str) -> str:
    if src.startswith("fitted"):
        return f"fitted at K0 at {at} (no proof gives C: C_{{Q_K^i}} is in the unavailable supplementary); {src}"
    return src


def _tag(ed: EDConstants, source: str) -> EDConstants:
    try:
        return replace(ed, source=source)
    except TypeError:                    # an EDConstants without the field
        return ed


def _fitted(system: NetworkedSystem, K: np.ndarray, *, r: float, evaluation: Any, ed_fit: Any = None
            ) -> tuple[EDConstants, dict]:
    """``(C, rho)`` of the controller's one ED fit (:func:`netlqr_theory.decay.fitted_decay`)."""
    from ..decay import fitted_decay

    m = ed_fit if ed_fit is not None else fitted_decay(system, K, evaluation=evaluation)
    base = ed_constants(system, K, r=r, rho=0.5, C=0.0, evaluation=evaluation)
    agents = "all agents" if len(m.agents) == system.n else f"agents {list(m.agents)} (a sample)"
    info = {"fitted_profile": {"kappas": list(m.kappas), "max_epsilon": list(m.max_epsilon), "agents": list(m.agents),
                               "normalization": m.normalization}}
    if m.rho is None or not 0 < m.rho < 1:
        ed = replace(base, rho=None, C=None, source_rho=f"fitted: no decay to fit ({m.note or 'rho not in (0, 1)'})",
                     source_C="not fitted: no rho")
        return ed, info
    if not np.all(np.isfinite(np.asarray(base.L, float))):
        ed = replace(base, rho=float(m.rho), C=None, source_rho=f"fitted: ED envelope at K0 over {agents}",
                     source_C="not fitted: L_i is infinite (sigma0 = 0)")
        return ed, info
    ed = replace(base, rho=float(m.rho), C=float(m.C),
                 source_rho=f"fitted: ED envelope max_i eps_i(kappa) <= C rho^(kappa+1) at K0 over {agents}",
                 source_C=f"fitted: the same envelope at K0 over {agents}")
    return ed, info


def _largest_distance(system: NetworkedSystem) -> int:
    d = system.graph.dist
    fin = d[np.isfinite(d)]
    return int(fin.max()) if fin.size else 0


__all__ = ["WalkPotential", "walk_potential_bound", "WalkRate", "walk_rate", "resolve_source", "ResolvedED",
           "resolve_ed", "POTENTIAL_MAX_WORK"]
