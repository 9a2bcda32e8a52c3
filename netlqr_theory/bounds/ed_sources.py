"""Where the Exponential Decay constants ``C`` and ``rho`` come from, for any graph.

``lem:gradient_approximation`` (b) needs ``||h_i(K) - grad_{K_i} C(K)|| <= C L_i rho^(kappa+1)``
at every iterate.  Four sources (docs/theory/exponential_decay.md, section 8, derived here):

``table``
    ``rho`` of ``tab:theoretical_bound`` for the graph's family (the paper's route:
    walk counts of the family, then ``lem:conditionsForLQR2``); only for the
    line, cycle, f-ary tree and grid.
``walks``
    ``rho`` from walk-count constants that this module proves for the graph's
    own ``G(r)`` (:func:`walk_potential_bound`: ``|W^t_{i->j}(r)| <= D(rho)^t
    rho^dist(i,j)`` for every ``t``, any graph), the smallest ``rho`` for which
    ``lem:conditionsForLQR2``'s interaction hypothesis ``overline[A - BK] D(rho) <= 1``
    holds at ``K0`` (when it holds for none: the reference rate ``1/e``, stated as not backed by the lemma).
``fitted``
    ``rho`` of the envelope of the measured localized-gradient errors at ``K0``.
``given``
    The user's ``C`` and ``rho``.

In the first three the constant ``C`` is fitted at ``K0`` (:func:`~netlqr_theory.bounds.ed.fit_C`):
the paper's route to ``C`` goes through ``C_{Q_K^i}`` of its unavailable
supplementary, so the walk counts give the *rate* and not the constant.  A fitted
``C`` is a lower bound of the uniform constant the theorem needs, so every
statement built on it is *conditional*: a violation stays a violation (a larger
``C`` only lowers the ED terms and raises the kappa limit), while "holds" is not
proven (reported ``inconclusive``).

``auto`` picks ``given`` when given, else ``table`` for a family of the table
(this reproduces the paper), else ``walks``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

import numpy as np

from ..decay import gradient_error_profile
from ..display import summary_repr
from ..blocks import block_norms
from ..errors import InputError, NetlqrError
from ..sed import block_norm_bounds, closed_loop_error
from ..system import NetworkedSystem
from .ed import EDConstants, ed_constants, fit_C, table_rho

#: Work limit (edges of ``G(r)`` times targets) of the exact per-target potential; beyond it the
#: coarser bound ``max_u sum_{v ~ u} rho^-dist(u, v)`` (valid as well) is used and stated.
POTENTIAL_MAX_WORK = 4.0e7

#: The rate reported when Lemma 2's interaction fails for every ``rho`` (the reference rate ``1/e`` that
#: :func:`netlqr_theory.walks.tightest_constants` uses for graphs outside the paper's families).
REFERENCE_RHO = math.exp(-1.0)

#: Significant digits of the rounded-up ``rho`` and ``D`` of the walks source.
DIGITS = 4


# --------------------------------------------------------------- walk potential
@dataclass(frozen=True)
class WalkPotential:
    """``|W^t_{i->j}(r)| <= D(rho)^t rho^dist(i,j)`` for every ``t >= 0`` and every pair (derived here).

    For a target ``j`` the weight ``phi_j(u) = rho^dist(u, j)`` satisfies
    ``(A_r phi_j)(u) <= D phi_j(u)`` with
    ``D = max_{j, u} sum_{v ~_r u} rho^(dist(v,j) - dist(u,j))``, so by induction
    ``[A_r^t]_{ij} = [A_r^t]_{ij} phi_j(j) <= (A_r^t phi_j)(i) <= D^t rho^dist(i,j)``.
    ``D(rho) = max_c sum_e c_e rho^e`` over the integer rows ``c`` of :attr:`rows`
    (``c_e``: neighbours ``v`` of ``u`` in ``G(r)`` with ``dist(v,j) - dist(u,j) = e``).

    Attributes
    ----------
    r : int
    rows : ndarray (m, 2r+1) of int
        The distinct count rows (exponents ``-r..r``).
    exact : bool
        ``False`` when the work limit replaced the per-target rows by the coarser
        ``dist(v, j) - dist(u, j) >= -dist(u, v)`` bound (still valid for every pair).
    """

    __repr__ = summary_repr

    r: int
    rows: np.ndarray
    exact: bool

    def D(self, rho: float) -> float:
        """``D(rho)`` in floating point."""
        if self.rows.size == 0:
            return 0.0
        e = np.arange(-self.r, self.r + 1, dtype=float)
        return float(np.max(self.rows @ (float(rho) ** e)))

    def D_exact(self, rho: Fraction) -> Fraction:
        """``D(rho)`` exactly for a rational ``rho``."""
        rho = Fraction(rho)
        best = Fraction(0)
        powers = [rho ** e for e in range(-self.r, self.r + 1)]
        for row in self.rows:
            v = sum((int(c) * p for c, p in zip(row, powers) if c), Fraction(0))
            best = max(best, v)
        return best


def walk_potential_bound(graph: Any, r: int) -> WalkPotential:
    """The count rows of :class:`WalkPotential` for ``G(r)`` of any graph (components handled separately).

    >>> from netlqr_theory.graphs import grid
    >>> wp = walk_potential_bound(grid(5, 5), 1)
    >>> round(wp.D(0.5), 12) == 2 * (0.5 + 2.0)      # two neighbours closer, two farther: 2(rho + 1/rho)
    True
    """
    r = int(r)
    n = graph.n
    if r <= 0 or n <= 1:
        return WalkPotential(max(r, 0), np.zeros((0, 2 * max(r, 0) + 1), dtype=np.int64), True)
    dist = graph.dist
    W = (dist <= r) & (dist >= 1)
    U, V = np.nonzero(W)
    if U.size == 0:
        return WalkPotential(r, np.zeros((0, 2 * r + 1), dtype=np.int64), True)
    width = 2 * r + 1
    if float(U.size) * n > POTENTIAL_MAX_WORK:
        duv = dist[U, V].astype(np.int64)
        counts = np.zeros((n, width), dtype=np.int64)
        np.add.at(counts, (U, r - duv), 1)
        return WalkPotential(r, np.unique(counts, axis=0), False)
    rows = []
    chunk = max(1, int(2e6 // max(U.size, 1)))
    base = int(np.bincount(U, minlength=n).max()) + 1            # every count is at most the degree in G(r)
    encode = width * math.log2(base) < 62
    weights = base ** np.arange(width, dtype=np.int64) if encode else None
    for j0 in range(0, n, chunk):
        dj = dist[:, j0:j0 + chunk]                                # (n, c)
        fin = np.isfinite(dj[U])                                    # (m, c): same component
        with np.errstate(invalid="ignore"):
            e = np.where(fin, dj[V] - dj[U], 0.0).astype(np.int64) + r  # in 0..2r
        c = dj.shape[1]
        key = (U[:, None] * c + np.arange(c)[None, :]) * width + e
        cnt = np.bincount(key[fin], minlength=n * c * width).reshape(n * c, width)
        rows.append(_distinct_rows(cnt, weights))
    allrows = _distinct_rows(np.concatenate(rows, axis=0), weights)
    return WalkPotential(r, allrows, True)


def _distinct_rows(cnt: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
    """The distinct rows of a small non-negative integer matrix (one integer code per row when it fits)."""
    if weights is None:                   # one byte string per row
        c = np.ascontiguousarray(cnt, dtype=np.int32 if cnt.max(initial=0) < 2**31 else np.int64)
        v = c.view(np.dtype((np.void, c.dtype.itemsize * c.shape[1]))).ravel()
        _, idx = np.unique(v, return_index=True)
        return cnt[idx]
    _, idx = np.unique(cnt @ weights, return_index=True)
    return cnt[idx]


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
    """The walks source's rate: ``rho``, the proved walk constants ``(1, D, rho)`` and Lemma 2's interaction."""

    __repr__ = summary_repr

    rho: float
    C_walk: int
    D: float
    lemma2_interaction: str          # holds / violated
    overline: float
    overline_upper: float
    product: float
    exact_potential: bool
    note: str

    def to_dict(self) -> dict:
        return {"C": self.C_walk, "D": self.D, "rho": self.rho, "r": None,
                "bound": "|W^t_{i->j}(r)| <= C D^t rho^dist(i,j) for every t >= 0 (proved, derived here)",
                "exact_per_target": self.exact_potential,
                "lemma2_interaction": {"verdict": self.lemma2_interaction, "overline_A_minus_BK": self.overline,
                                       "overline_upper": self.overline_upper, "product_upper": self.product,
                                       "at": "K0"},
                "note": self.note}


def walk_rate(system: NetworkedSystem, K: Any, r: int) -> WalkRate:
    """The smallest ``rho`` (4 digits, rounded up) with ``overline[A - BK] D(rho) <= 1`` (Lemma 2's
    interaction, with the proved ``D(rho)`` of :func:`walk_potential_bound` on ``G(max(1, r))``); when
    no ``rho`` in ``(0, 1)`` satisfies it, the reference rate ``1/e`` (:data:`REFERENCE_RHO`, rounded up;
    Lemma 2 vacuous, stated).

    >>> from netlqr_theory.examples import paper_system
    >>> w = walk_rate(paper_system("line", n=8), paper_system("line", n=8).K0, 1)
    >>> 0 < w.rho < 1 and w.lemma2_interaction in ("holds", "violated")
    True
    """
    rr = max(1, min(int(r), max(_largest_distance(system), 1)))     # G(r) = G(largest distance) beyond it
    K = np.asarray(K, float)
    wp = walk_potential_bound(system.graph, rr)
    ov, ov_hi, how = _overline(system, K)
    if wp.rows.size == 0:
        return WalkRate(0.5, 1, 0.0, "holds", ov, ov_hi, 0.0, True,
                        "G(r) has no edge: no walk of length t >= 1, any rho works (0.5 reported)")
    lo, hi = math.log(1e-6), math.log(0.9999)
    f = lambda s: wp.D(math.exp(s))                     # convex in s = log rho
    a, b = lo, hi
    for _ in range(200):                                # golden-section search of the minimum
        m1, m2 = a + (b - a) * 0.382, a + (b - a) * 0.618
        if f(m1) <= f(m2):
            b = m2
        else:
            a = m1
    s_star = 0.5 * (a + b)
    if ov_hi * f(s_star) <= 1.0:
        a, b = lo, s_star                              # smallest s with ov_hi D(e^s) <= 1
        if ov_hi * f(a) <= 1.0:
            b = a
        for _ in range(200):
            mid = 0.5 * (a + b)
            if ov_hi * f(mid) <= 1.0:
                b = mid
            else:
                a = mid
        rho_f, verdict = math.exp(b), "holds"
    else:
        rho_f, verdict = REFERENCE_RHO, "violated"
    rho_q = _decimal_up(rho_f)
    if rho_q >= 1:
        rho_q = Fraction(9999, 10000)
    D_q = _decimal_up(float(wp.D_exact(rho_q)) * (1 + 1e-12))
    if D_q < wp.D_exact(rho_q):                        # pragma: no cover - rounding guard
        D_q = _decimal_up(float(wp.D_exact(rho_q)) * (1 + 1e-9))
    prod = ov_hi * float(D_q)
    if verdict == "holds" and prod > 1.0:              # rounding up pushed it over: still report honestly
        verdict = "violated"
    note = (f"overline[A - BK0] = {ov:.6g} ({how}); "
            + ("the smallest rho with overline[A - BK0] D(rho) <= 1: the strongest rate lem:conditionsForLQR2 gives"
               if verdict == "holds" else
               f"overline[A - BK0] D(rho) > 1 for every rho in (0, 1) (at least {ov_hi * f(s_star):.4g}, at "
               f"rho = {math.exp(s_star):.4g}): lem:conditionsForLQR2 is vacuous at K0; the reference rate 1/e "
               f"(rounded up) is reported with its proved D, not backed by the lemma"))
    return WalkRate(float(rho_q), 1, float(D_q), verdict, ov, ov_hi, prod, wp.exact, note)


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
               fit_kappas: Any = None) -> ResolvedED:
    """The ED constants of the chosen source (``settings``: a :class:`~.settings.BoundsSettings`).

    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.bounds.settings import BoundsSettings
    >>> s = paper_system("line", n=6, sigma0=0.2)
    >>> res = resolve_ed(s, s.K0, r=1, settings=BoundsSettings(ed_C=3.0, ed_rho=0.4))
    >>> res.source, res.ed.C, res.ed.rho, res.conditional
    ('given', 3.0, 0.4, False)
    """
    source, why = resolve_source(system, settings.ed_constants)
    K = np.asarray(system.K0 if K is None else K, float)
    details: dict[str, Any] = {}
    cond_note = ("C is fitted at K0, a lower bound of the uniform constant that lem:gradient_approximation (b) "
                 "needs (C_{Q_K^i} is in the unavailable supplementary): a violation built on it stands, "
                 "'holds' is not proven")
    if source == "given":
        ed = ed_constants(system, K, r=r, C=settings.ed_C, rho=settings.ed_rho, evaluation=evaluation)
        return ResolvedED(_tag(ed, "given"), source, why, False,
                          "holds with the given C and rho (the user's assumption that the ED bound holds uniformly)",
                          details)
    if source == "table":
        ed = ed_constants(system, K, r=r, evaluation=evaluation, fit_kappas=fit_kappas)
        details["rho_source"] = "tab:theoretical_bound (graph family)"
    elif source == "walks":
        rw = max(1, min(int(math.ceil(r)) if math.isfinite(r) else system.n, max(_largest_distance(system), 1)))
        w = walk_rate(system, K, rw)
        wd = w.to_dict()
        wd["r"] = rw
        wd["r_note"] = "G(max(1, r)), with r beyond the largest distance acting as the largest distance"
        details["walk_constants"] = wd
        ed = ed_constants(system, K, r=r, rho=w.rho, evaluation=evaluation, fit_kappas=fit_kappas)
        ed = replace(ed, source_rho=f"walks: {w.note}")
        if ed.C is not None and ed.source_C == "given":
            ed = replace(ed, source_C="fitted at K0 at the walks rho")
        if w.lemma2_interaction != "holds":
            cond_note += "; and Lemma 2's interaction hypothesis fails at K0, so the rate itself is not backed"
    else:  # fitted
        ed, extra = _fitted(system, K, r=r, evaluation=evaluation, fit_kappas=fit_kappas)
        details.update(extra)
        cond_note = ("C and rho are the envelope of the errors measured at K0: lower bounds of the uniform "
                     "constants lem:gradient_approximation (b) needs; a violation built on them stands, 'holds' "
                     "is not proven")
    return ResolvedED(_tag(ed, source), source, why, True, cond_note, details)


def _tag(ed: EDConstants, source: str) -> EDConstants:
    try:
        return replace(ed, source=source)
    except TypeError:                    # an EDConstants without the field
        return ed


def _fitted(system: NetworkedSystem, K: np.ndarray, *, r: float, evaluation: Any, fit_kappas: Any
            ) -> tuple[EDConstants, dict]:
    base = ed_constants(system, K, r=r, rho=0.5, evaluation=evaluation, fit_kappas=fit_kappas)
    dmax = _largest_distance(system)
    kap = tuple(range(0, max(dmax, 1))) if fit_kappas is None else tuple(sorted({int(k) for k in fit_kappas}))
    prof = gradient_error_profile(system, K, kappas=kap, r=r)
    L = np.asarray(base.L, float)
    errs = np.asarray(prof.errors, float)
    scale = L if np.all(np.isfinite(L)) and np.all(L > 0) else np.ones_like(L)
    e = [float(np.max(errs[:, c] / scale)) for c in range(errs.shape[1])]
    pts = [(k, v) for k, v in zip(prof.kappas, e) if v > 0]
    rho = _envelope_rho(pts)
    info = {"fitted_profile": {"kappas": list(prof.kappas), "max_error_over_L": e, "r": r}}
    if rho is None:
        ed = replace(base, rho=None, C=None, source_rho="not fitted: fewer than two kappa with a positive error",
                     source_C="not fitted: no rho")
        return ed, info
    if not np.all(np.isfinite(L)):
        ed = replace(base, rho=rho, C=None, source_rho="fitted: envelope of the measured gradient errors at K0",
                     source_C="not fitted: L_i is infinite (sigma0 = 0)")
        return ed, info
    C, src = fit_C(system, K, r=r, rho=rho, L=L, kappas=kap)
    ed = replace(base, rho=rho, C=C, source_rho="fitted: envelope of max_i err_i(kappa)/L_i at K0 (mean-log fit)",
                 source_C=src)
    return ed, info


def _envelope_rho(pts: list[tuple[int, float]]) -> float | None:
    """The rho in (0, 1) of the tightest envelope ``C rho^(k+1) >= e_k`` in the mean-log sense
    (the objective is convex piecewise linear in ``log rho``; its minimum is at a pairwise slope)."""
    if len(pts) < 2:
        return None
    ks = np.array([p[0] for p in pts], float)
    le = np.log(np.array([p[1] for p in pts], float))
    cands = set()
    for a in range(len(pts)):
        for b in range(a + 1, len(pts)):
            s = (le[b] - le[a]) / (ks[b] - ks[a])
            if s < 0:
                cands.add(float(s))
    if not cands:
        return None

    def obj(s: float) -> float:
        c = np.max(le - s * (ks + 1))
        return float(np.mean(c + s * (ks + 1) - le))

    s = min(cands, key=obj)
    return float(min(math.exp(s), 1 - 1e-12))


def _largest_distance(system: NetworkedSystem) -> int:
    d = system.graph.dist
    fin = d[np.isfinite(d)]
    return int(fin.max()) if fin.size else 0


__all__ = ["WalkPotential", "walk_potential_bound", "WalkRate", "walk_rate", "resolve_source", "ResolvedED",
           "resolve_ed", "POTENTIAL_MAX_WORK"]
