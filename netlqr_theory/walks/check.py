"""The check of a walk-count bound against the exact counts, and the walk profile it reads.

Lemma ``lem:conditionsForLQR2`` asks for constants ``C > 0``, ``D > 0`` and
``rho in (0, 1)`` with

.. math::  |W^t_{i \\to j}(r)| \\le C D^t \\rho^\\kappa

for agents ``i, j`` that are "kappa-hop neighbours".  :func:`walk_profile`
computes the largest exact count ``M(t, kappa)`` over the pairs of a reading
(with the counts of :mod:`netlqr_theory.walks.counts`) and :func:`check_bound`
compares a bound with it, cell by cell, through the certified floors of
:mod:`netlqr_theory.walks.certified`.

"kappa-hop neighbours" has two readings, both implemented (argument
``pairs``): ``"dist==kappa"`` (``j`` at distance exactly ``kappa``; the default,
as in ``lem:conditionsForLQR1`` where ``i, i'`` are "kappa, kappa+1-hop
neighbours" and in the paper's comment that the count "decreases with the
distance kappa between i and j") and ``"dist<=kappa"`` (``j`` in ``N_i^kappa``).
Since ``rho < 1`` the reading ``dist >= kappa`` is equivalent to
``dist == kappa`` (the largest admissible ``kappa`` binds), while under
``dist <= kappa`` a pair at distance 0 must satisfy ``C D^t rho^kappa >= count``
for every ``kappa``, which fails for large ``kappa`` on every graph.

Examples
--------
>>> from netlqr_theory.graphs import grid
>>> from netlqr_theory.walks.paper import paper_row
>>> res = check_bound(grid(11, 11), 1, *paper_row("grid").constants(), tmax=10, kappamax=10)
>>> res.verdict, res.violations
('holds', [])
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..errors import InputError
from ..graphs import NetworkGraph, as_graph
from ..validate import options_of
from .certified import CertifiedBound
from .counts import limb_steps, limbs_needed, spread_sources, work_per_source

PAIR_READINGS = ("dist==kappa", "dist<=kappa")


# ---------------------------------------------------------------- the check
@dataclass(frozen=True)
class WalkBoundCheck:
    """Result of checking ``|W^t_{i->j}(r)| <= C D^t rho^kappa`` on one graph (``lem:conditionsForLQR2``).

    Attributes
    ----------
    verdict : str
        ``"holds"`` (every comparison decided and satisfied), ``"violated"``
        (at least one certified violation), ``"inconclusive"`` (no violation but
        some comparison undecided, or only a subset of the pairs checked:
        see ``sources``) or ``"vacuous"`` (no pair of the reading in the range).
    violations : list of dict
        One entry per violated ``(t, kappa)``: the worst pair ``i -> j`` (largest
        count), ``count`` (exact int), ``bound`` (float value of
        ``C D^t rho^kappa``), ``floor`` (exact ``floor(bound)``), ``dist``
        (``dist(i, j)``) and ``n_pairs`` (number of ordered pairs violating).
    tightness : float or None
        ``min bound / count`` over the ``(t, kappa)`` with a positive count;
        below 1 exactly when violated.
    tightness_at : dict or None
        Where it is attained (``t``, ``kappa``, ``i``, ``j``, ``count``).
    n_checked : int
        Number of ``(t, kappa, i, j)`` comparisons (ordered pairs).
    n_undecided : int
        ``(t, kappa)`` cells whose comparison could not be certified.
    reading : str
        Pair reading: ``"dist==kappa"`` or ``"dist<=kappa"``.
    r, tmin, tmax, kappamin, kappamax : int
        The range checked (``t in [tmin, tmax]``, ``kappa in [kappamin, kappamax]``).
    graph : str
        ``graph.describe()``.
    sources : tuple of int or None
        ``None``: every ordered pair was checked.  Otherwise the work budget
        restricted the check to the pairs ``(i, j)`` with ``j`` in ``sources``
        (:attr:`WalkProfile.sources`): a violation found is a violation of the
        graph (with its witness), ``n_pairs`` and ``n_checked`` count the
        checked pairs only, and no violation gives ``"inconclusive"``, not
        ``"holds"`` (``holds_on_sources`` then says whether every checked
        comparison held).
    holds_on_sources : bool or None
        With ``sources``: True when every checked comparison was decided and
        held (the bound holds on the checked pairs); None for a full check.
    """

    verdict: str
    violations: list
    tightness: float | None
    n_checked: int
    reading: str
    tightness_at: dict | None = None
    n_undecided: int = 0
    r: int = 1
    tmin: int = 0
    tmax: int = 20
    kappamax: int = 20
    graph: str = ""
    kappamin: int = 0
    sources: tuple | None = None
    holds_on_sources: bool | None = None

    def to_dict(self) -> dict:
        """Plain JSON data."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def check_pairs(pairs: str) -> str:
    if pairs not in PAIR_READINGS:
        raise InputError(f"pairs must be one of {list(PAIR_READINGS)}, got {pairs!r}", culprit="pairs")
    return pairs


#: Largest ``tmax`` and ``kappamax`` of a walk profile or bound check, and the largest number of
#: ``(t, kappa)`` cells ``(tmax + 1) (kappamax + 1)``: every cell is an exact comparison with a certified
#: floor of the bound, so the cells bound the time (about 0.3 ms each, several times over for the
#: tightest constants).
MAX_TMAX = 200
MAX_KAPPAMAX = 1000
MAX_CELLS = 10_000


def range_limits_text(tname: str = "tmax", kname: str = "kappamax") -> str:
    """The limits of :func:`check_range`, in words (for error messages and help texts)."""
    return (f"{tname} <= {MAX_TMAX}, {kname} <= {MAX_KAPPAMAX} and ({tname} + 1)({kname} + 1) <= {MAX_CELLS}")


def check_range(tmax: Any, kappamax: Any, *, tname: str = "tmax", kname: str = "kappamax",
                tmin: Any = 0) -> tuple[int, int]:
    """Refuse a range ``t = 0..tmax``, ``kappa = 0..kappamax`` that is negative, not integer or too large.

    Limits: :data:`MAX_TMAX`, :data:`MAX_KAPPAMAX` and at most :data:`MAX_CELLS`
    cells ``(tmax + 1)(kappamax + 1)``.  ``tname`` and ``kname`` are the
    culprits named in the errors (for example ``"--tmax"``).

    >>> check_range(20, 20)
    (20, 20)
    >>> check_range(100000, 3, tname="--tmax")
    Traceback (most recent call last):
    ...
    netlqr_theory.errors.InputError: --tmax = 100000 exceeds the limit 200 (--tmax <= 200, ...)
    """
    for name, v in ((tname, tmax), (kname, kappamax), ("tmin", tmin)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"{name} must be a non-negative integer, got {v!r}", culprit=name)
    tmax, kappamax = int(tmax), int(kappamax)
    limits = range_limits_text(tname, kname)
    if tmax > MAX_TMAX:
        raise InputError(f"{tname} = {tmax} exceeds the limit {MAX_TMAX} ({limits})", culprit=tname)
    if kappamax > MAX_KAPPAMAX:
        raise InputError(f"{kname} = {kappamax} exceeds the limit {MAX_KAPPAMAX} ({limits}); distances "
                         "beyond the graph's diameter have no pairs", culprit=kname)
    if (tmax + 1) * (kappamax + 1) > MAX_CELLS:
        raise InputError(f"{tname} = {tmax} with {kname} = {kappamax} gives {(tmax + 1) * (kappamax + 1)} "
                         f"(t, kappa) cells; at most {MAX_CELLS} are supported ({limits})", culprit=tname)
    return tmax, kappamax


def check_t_range(tmin: Any, tmax: Any, kappamax: Any) -> tuple[int, int, int]:
    tmax, kappamax = check_range(tmax, kappamax, tmin=tmin)
    if tmin > tmax:
        raise InputError(f"tmin = {tmin} exceeds tmax = {tmax}", culprit="tmin")
    return int(tmin), tmax, kappamax


@dataclass(frozen=True)
class WalkRange:
    """Where a walk check looks: the options that travel together through :func:`check_bound`,
    :func:`~netlqr_theory.walks.tightest.smallest_D` and :func:`~netlqr_theory.walks.tightest.tightest_constants`.

    Validated once, on construction (:func:`check_t_range`, :func:`check_pairs`).

    Attributes
    ----------
    tmax, kappamax : int
        Lengths ``t <= tmax`` and distances ``kappa <= kappamax`` (limits: :func:`check_range`).
    pairs : str
        ``"dist==kappa"`` (default) or ``"dist<=kappa"``: the reading of "kappa-hop neighbours".
    tmin, kappamin : int
        The smallest length and distance checked (default 0).
    max_work : float, optional
        Work budget of the exact counts (:func:`walk_profile`).

    >>> WalkRange(tmax=8, kappamax=6).tmax, WalkRange.of(WalkRange(tmax=8), tmin=1).tmin
    (8, 1)
    """

    tmax: int = 20
    kappamax: int = 20
    pairs: str = "dist==kappa"
    tmin: int = 0
    kappamin: int = 0
    max_work: float | None = None

    def __post_init__(self) -> None:
        pairs = check_pairs(self.pairs)
        tmin, tmax, kappamax = check_t_range(self.tmin, self.tmax, self.kappamax)
        k = self.kappamin
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k:
            raise InputError(f"kappamin must be a non-negative integer, got {k!r}", culprit="kappamin")
        for name, v in (("pairs", pairs), ("tmin", tmin), ("tmax", tmax), ("kappamax", kappamax),
                        ("kappamin", int(k))):
            object.__setattr__(self, name, v)

    @classmethod
    def of(cls, within: "WalkRange | None" = None, **options: Any) -> "WalkRange":
        """``within`` (default :class:`WalkRange()`) with the fields named in ``options`` replaced
        (:func:`netlqr_theory.validate.options_of`: an unknown option is a ``TypeError``)."""
        return options_of(cls, within, options)


@dataclass(frozen=True)
class WalkProfile:
    """Largest walk counts by length and distance: ``M(t, kappa) = max |W^t_{i->j}(r)|``.

    The maximum runs over the ordered pairs of the reading ``pairs``
    (``dist(i, j) == kappa`` or ``dist(i, j) <= kappa``); a bound
    ``C D^t rho^kappa`` holds on the instance iff it exceeds every ``M(t, kappa)``.

    Attributes
    ----------
    counts : tuple of tuple of int
        ``counts[t][kappa]`` (exact; 0 when there is no pair or no walk).
    witness : tuple of tuple
        ``witness[t][kappa] = (i, j)`` attaining it (``None`` without pairs).
    n_pairs : tuple of int
        ``n_pairs[kappa]``: number of ordered pairs of the reading.
    graph : str
    r, tmax, kappamax : int
    pairs : str
    minima : tuple of tuple or None
        ``minima[t][kappa]``: the smallest count over the same pairs (``None``
        without pairs); a bound below it is exceeded by all ``n_pairs[kappa]``
        pairs, so violating pairs need no second pass over the counts.
    sources : tuple of int or None
        ``None``: every ordered pair was counted (exact all-pairs profile).
        Otherwise the work budget (``max_work``) restricted the pairs to those
        ``(i, j)`` with ``j`` in ``sources``: every count, maximum, minimum,
        witness and ``n_pairs`` is then exact *for those pairs*, so the maxima
        are lower bounds of the graph's.
    """

    counts: tuple
    witness: tuple
    n_pairs: tuple
    graph: str
    r: int
    tmax: int
    kappamax: int
    pairs: str
    minima: tuple | None = None
    sources: tuple | None = None


#: Largest number of int64 limbs held per array (128 MB) when the sources are processed in blocks.
_BLOCK_ELEMENTS = 1 << 24


#: Default work budget of one walk profile: estimated element operations
#: (:func:`netlqr_theory.walks.work_per_source` times the number of sources), about half a minute
#: on one core.  Above it the pairs are restricted to a stated subset of sources (``WalkProfile.sources``).
DEFAULT_MAX_WORK = 2e10


def _profile_sources(graph: NetworkGraph, r: int, tmax: int, max_work: Any) -> tuple | None:
    """``None`` (all sources) if the all-pairs profile fits the work budget, else the sources to use."""

    if max_work is None:
        budget = DEFAULT_MAX_WORK
    elif isinstance(max_work, bool) or not isinstance(max_work, (int, float, np.integer, np.floating)) \
            or not max_work > 0:
        raise InputError(f"max_work must be a positive number, got {max_work!r}", culprit="max_work")
    else:
        budget = float(max_work)
    per = work_per_source(graph, r, tmax)
    if per * graph.n <= budget:
        return None
    return spread_sources(graph, r, max(1, int(budget // per)))


def _source_blocks(graph: NetworkGraph, r: int, tmax: int, sources: tuple | None = None) -> list[tuple]:
    """The sources (default all nodes) cut in blocks such that ``n * L * len(block)`` stays within
    ``_BLOCK_ELEMENTS``."""

    n = graph.n
    src = tuple(range(n)) if sources is None else tuple(sources)
    per_col = max(1, n * limbs_needed(graph, r, tmax))
    m = max(1, min(max(len(src), 1), _BLOCK_ELEMENTS // per_col))
    return [src[c0:c0 + m] for c0 in range(0, len(src), m)]


def _block_classes(graph: NetworkGraph, block: tuple, kmax: int) -> list[np.ndarray]:
    """Flat positions ``i * m + col`` (``m = len(block)``, ascending) of the pairs ``(i, block[col])`` at
    distance ``d``, ``d = 0..kmax``."""
    flat = graph.dist[:, list(block)].ravel()
    return [np.flatnonzero(flat == d) for d in range(kmax + 1)]


def _lex_argmax(X: np.ndarray, idx: np.ndarray, bits: int) -> tuple[int, int]:
    """Largest count among the entries ``idx`` of the limb-major counts ``X`` (``(L, n, m)``, normalised)
    and its first position in ``idx``.

    Limbs are compared from the top one down (the counts are normalised, so
    the lexicographic order of the limbs is the order of the integers); only
    the entries tied so far are read again.
    """
    value, pos, _ = _lex_extremes(X, idx, bits, minimum=False)
    return value, pos


def _lex_extremes(X: np.ndarray, idx: np.ndarray, bits: int,
                  minimum: bool = True) -> tuple[int, int, int | None]:
    """``(largest count, first position in idx attaining it, smallest count or None)``, as :func:`_lex_argmax`."""
    pos = None
    value = 0
    lo = None                    # candidates for the minimum (None: the same entries as for the maximum)
    low = 0 if minimum else None
    for k in range(X.shape[0] - 1, -1, -1):
        limb = X[k].reshape(-1)
        v = limb.take(idx)
        mx = int(v.max())
        value |= mx << (bits * k)
        if minimum:
            w = v if lo is None else limb.take(lo)
            mn = int(w.min())
            low |= mn << (bits * k)
            if lo is not None or mn != mx:         # the two searches part here
                if lo is None:
                    lo = idx
                keep_lo = w == mn
                if not keep_lo.all():
                    lo = lo[keep_lo]
        if k == 0:                                 # last limb: the first maximum among the ties
            first = int(np.argmax(v))
            return value, first if pos is None else int(pos[first]), low
        keep = v == mx
        if not keep.all():
            sel = np.flatnonzero(keep)
            idx = idx[sel]
            pos = sel if pos is None else pos[sel]
    return value, 0 if pos is None else int(pos[0]), low


def _count_above(X: np.ndarray, idx: np.ndarray, bits: int, threshold: int) -> int:
    """Number of entries ``idx`` of the limb-major counts ``X`` (normalised) exceeding ``threshold >= 0``."""
    L = X.shape[0]
    if threshold >> (bits * L):
        return 0
    mask = (1 << bits) - 1
    gt = np.zeros(idx.size, dtype=bool)
    eq = np.ones(idx.size, dtype=bool)
    for k in range(L - 1, -1, -1):
        v = X[k].reshape(-1).take(idx)
        f = (threshold >> (bits * k)) & mask
        gt |= eq & (v > f)
        eq &= v == f
        if not eq.any():
            break
    return int(np.count_nonzero(gt))


@lru_cache(maxsize=8)
def _distance_profile(graph: NetworkGraph, r: int, tmax: int, kappamax: int, sources: tuple | None = None):
    """Per ``(t, d)``: the largest count over pairs at distance exactly ``d``, and its first pair.

    "First" is the smallest ``i * n + j`` among the pairs attaining the maximum.
    The sources (default all; else the pairs ``(i, j)`` with ``j`` in
    ``sources``) are processed in column blocks (:func:`_source_blocks`); the
    maxima are found on the limbs, without forming Python integers.
    """

    n = graph.n
    K = min(kappamax, max_distance(graph)) + 1     # no pair lies farther apart: the rest is padding
    best: list[list] = [[None] * K for _ in range(tmax + 1)]
    low: list[list] = [[None] * K for _ in range(tmax + 1)]
    npairs = [0] * K
    for block in _source_blocks(graph, r, tmax, sources):
        classes = _block_classes(graph, block, K - 1)
        m = len(block)
        for d, idx in enumerate(classes):
            npairs[d] += int(idx.size)
        for t, X, bits in limb_steps(graph, r, tmax, block):
            row, lrow = best[t], low[t]
            for d, idx in enumerate(classes):
                if idx.size == 0:
                    continue
                value, k, mn = _lex_extremes(X, idx, bits)
                i, col = divmod(int(idx[k]), m)
                flat = i * n + block[col]
                cur = row[d]
                if cur is None or value > cur[0] or (value == cur[0] and flat < cur[1]):
                    row[d] = (value, flat)
                if lrow[d] is None or mn < lrow[d]:
                    lrow[d] = mn
    pad = kappamax + 1 - K
    counts = tuple(tuple(0 if c is None else c[0] for c in row) + (0,) * pad for row in best)
    wit = tuple(tuple(None if c is None else divmod(c[1], n) for c in row) + (None,) * pad for row in best)
    return (counts, wit, tuple(npairs) + (0,) * pad,
            tuple(tuple(lrow) + (None,) * pad for lrow in low))


@lru_cache(maxsize=16)
def max_distance(graph: NetworkGraph) -> int:
    """The largest finite hop distance of the graph (its diameter when connected; 0 for one node)."""
    D = graph.dist
    finite = D[np.isfinite(D)]
    return int(finite.max()) if finite.size else 0


def walk_profile(graph, r: int, *, tmax: int = 20, kappamax: int = 20,
                 pairs: str = "dist==kappa", max_work: float | None = None) -> WalkProfile:
    """The largest exact walk count ``M(t, kappa)`` for each length and distance (``lem:conditionsForLQR2``).

    Parameters
    ----------
    graph : NetworkGraph or spec string
    r : int
        Range of ``G(r)``.
    tmax, kappamax : int
        ``t = 0..tmax``, ``kappa = 0..kappamax``.
    pairs : str
        ``"dist==kappa"`` (default) or ``"dist<=kappa"``.
    max_work : float, optional
        Work budget in estimated element operations (default
        :data:`DEFAULT_MAX_WORK`; ``math.inf`` for no budget).  When the exact
        all-pairs profile would exceed it, only the pairs ``(i, j)`` with ``j``
        in a deterministic subset of sources are counted (half the nodes with
        the most walks, half evenly spaced), recorded in
        :attr:`WalkProfile.sources`.

    Returns
    -------
    WalkProfile

    Examples
    --------
    On a long path the most walks of length ``t`` between nodes at distance
    ``kappa`` are ``binomial(t, (t + kappa)/2)`` (pairs far from the ends):

    >>> from math import comb
    >>> from netlqr_theory.graphs import line
    >>> prof = walk_profile(line(41), 1, tmax=8, kappamax=4)
    >>> prof.counts[8][2] == comb(8, 5), prof.counts[8][3]
    (True, 0)
    """
    graph = as_graph(graph)
    pairs = check_pairs(pairs)
    _, tmax, kappamax = check_t_range(0, tmax, kappamax)
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 0:
        raise InputError(f"r must be a non-negative integer, got {r!r}", culprit="r")
    sources = _profile_sources(graph, int(r), tmax, max_work)
    counts, wit, npairs, low = _distance_profile(graph, int(r), tmax, kappamax, sources)
    if pairs == "dist<=kappa":
        cum_c, cum_w, cum_l = [], [], []
        for t in range(tmax + 1):
            best, at, mn, rc, rw, rl = 0, None, None, [], [], []
            for k in range(kappamax + 1):
                if wit[t][k] is not None and (at is None or counts[t][k] > best):
                    best, at = counts[t][k], wit[t][k]
                if low[t][k] is not None and (mn is None or low[t][k] < mn):
                    mn = low[t][k]
                rc.append(best)
                rw.append(at)
                rl.append(mn)
            cum_c.append(tuple(rc))
            cum_w.append(tuple(rw))
            cum_l.append(tuple(rl))
        counts, wit, low = tuple(cum_c), tuple(cum_w), tuple(cum_l)
        npairs = tuple(int(sum(npairs[: k + 1])) for k in range(kappamax + 1))
    return WalkProfile(counts, wit, npairs, graph.describe(), int(r), tmax, kappamax, pairs, low, sources)


@lru_cache(maxsize=8)
def _violation_memo(graph: NetworkGraph, r: int, sources: tuple | None) -> dict:
    """The answers known for one graph, range and sources: ``{(t, d, floor): pairs above the floor}`` (a
    mutable record owned by this cache entry, keyed by the hashable graph)."""
    return {}


def clear_caches() -> None:
    """Forget the distance profiles and the violation answers kept per graph (for timing a cold run)."""
    _distance_profile.cache_clear()
    _violation_memo.cache_clear()


def _violating_pairs(graph: NetworkGraph, r: int, pairs: str, cells: dict, kappamax: int,
                     sources: tuple | None = None) -> dict:
    """Number of ordered pairs violating, per violated ``(t, kappa)`` (``cells`` maps it to the floor).

    One pass over the walk counts (up to the largest ``t`` needed) answers
    every ``(t, d, floor)`` not already known; the answers are kept per graph,
    ``r`` and sources (the checks of one instance ask for the same cells
    again, e.g. the ``t >= 1`` reading of the same bound).  With ``sources``,
    only the pairs ``(i, j)``, ``j`` in ``sources``, are counted.
    """

    known = _violation_memo(graph, int(r), sources)
    need: dict[int, set] = {}
    for (t, k), fl in cells.items():
        members = [k] if pairs == "dist==kappa" else range(k + 1)
        for d in members:
            if (t, d, fl) not in known:
                need.setdefault(t, set()).add((d, fl))
    if need:
        tmax = max(need)
        dmax = max(d for s in need.values() for d, _ in s)
        found = {(t, d, fl): 0 for t, s in need.items() for d, fl in s}
        for block in _source_blocks(graph, r, tmax, sources):
            classes = _block_classes(graph, block, dmax)
            for t, X, bits in limb_steps(graph, r, tmax, block):
                for d, fl in need.get(t, ()):
                    if classes[d].size:
                        found[(t, d, fl)] += _count_above(X, classes[d], bits, fl)
        known.update(found)
    out = {}
    for (t, k), fl in cells.items():
        members = [k] if pairs == "dist==kappa" else range(k + 1)
        out[(t, k)] = int(sum(known[(t, d, fl)] for d in members))
    return out


def check_bound(graph, r: int, C: Any, D: Any, rho: Any, within: WalkRange | None = None,
                **options: Any) -> WalkBoundCheck:
    """Check ``|W^t_{i->j}(r)| <= C D^t rho^kappa`` for every ``t``, ``kappa`` and pair in range.

    The condition of ``lem:conditionsForLQR2`` on one graph, for
    ``t = tmin..tmax`` and ``kappa = 0..kappamax``, over the ordered pairs
    ``(i, j)`` that are "kappa-hop neighbours" in the reading ``pairs``
    (``"dist==kappa"``: ``dist(i, j) = kappa``; ``"dist<=kappa"``:
    ``dist(i, j) <= kappa``; distances in the underlying graph ``G``).  Counts
    are exact integers; each comparison ``count <= bound`` is decided
    exactly as ``count <= floor(bound)`` with ``floor(bound)`` certified
    (exact rational arithmetic when ``C, D, rho`` are rational, else ``arb``
    balls at increasing precision).

    Parameters
    ----------
    graph : NetworkGraph or spec string
    r : int
        Range of the expanded graph ``G(r)``.
    C, D, rho : number or sympy expression
        ``C > 0``, ``D > 0``, ``0 < rho < 1``; int, Fraction, float (its exact
        binary value), sympy expressions (``n`` and ``f`` are replaced by the
        graph's values) or ``flint.arb`` balls.
    within : WalkRange, optional
        The range ``tmin <= t <= tmax``, ``kappamin <= kappa <= kappamax``, the pair reading
        ``pairs`` (``"dist==kappa"``, default, or ``"dist<=kappa"``) and the work budget ``max_work`` of
        the exact counts (:func:`walk_profile`; above it only a stated subset of sources is checked,
        :attr:`WalkBoundCheck.sources`).
    **options
        Fields of :class:`WalkRange` given one by one (``tmax=12, kappamax=11``): they replace
        those of ``within``.

    Returns
    -------
    WalkBoundCheck

    Raises
    ------
    InputError
        For constants outside the lemma's ranges, an unknown reading or a bad range.

    Examples
    --------
    On a path, ``|W^t_{i->j}| <= (rho + 1/rho)^t rho^kappa`` (derived here,
    :func:`analytic_bound`); a bound too small by a factor 2 is caught with a witness:

    >>> from fractions import Fraction
    >>> from netlqr_theory.graphs import line
    >>> check_bound(line(12), 1, 1, Fraction(5, 2), Fraction(1, 2), tmax=12, kappamax=11).verdict
    'holds'
    >>> bad = check_bound(line(12), 1, Fraction(1, 2), Fraction(5, 2), Fraction(1, 2), tmax=12)
    >>> v = bad.violations[0]
    >>> bad.verdict, (v["t"], v["kappa"], v["count"], v["floor"])
    ('violated', (0, 0, 1, 0))
    """
    graph = as_graph(graph)
    w = WalkRange.of(within, **options)
    bound = CertifiedBound(C, D, rho, graph)
    prof = walk_profile(graph, r, tmax=w.tmax, kappamax=w.kappamax, pairs=w.pairs, max_work=w.max_work)
    return decide(graph, prof, bound, w.tmin, kappamin=w.kappamin)


def decide(graph: NetworkGraph, prof: WalkProfile, bound: "CertifiedBound", tmin: int,
            count_pairs: bool = True, kappamin: int = 0) -> WalkBoundCheck:
    violations: list[dict] = []
    cells: dict = {}
    best: tuple[float, dict] | None = None
    n_checked = 0
    n_undecided = 0
    for t in range(tmin, prof.tmax + 1):
        for kappa in range(kappamin, prof.kappamax + 1):
            if prof.n_pairs[kappa] == 0:
                continue
            n_checked += prof.n_pairs[kappa]
            mx = prof.counts[t][kappa]
            if mx == 0:
                continue
            i, j = prof.witness[t][kappa]
            ratio = bound.ratio(t, kappa, mx)
            if best is None or ratio < best[0]:
                best = (ratio, {"t": t, "kappa": kappa, "i": i, "j": j, "count": mx})
            fl = bound.floor(t, kappa)
            if fl is None:
                n_undecided += 1
                continue
            if mx > fl:
                low = None if prof.minima is None else prof.minima[t][kappa]
                every = low is not None and low > fl       # even the smallest count exceeds the bound
                if not every:
                    cells[(t, kappa)] = fl
                violations.append({"t": t, "kappa": kappa, "i": i, "j": j, "count": mx,
                                   "bound": bound.as_float(t, kappa), "floor": fl,
                                   "dist": int(graph.dist[i, j]),
                                   "n_pairs": prof.n_pairs[kappa] if (every and count_pairs) else None})
    if cells and count_pairs:
        npairs = _violating_pairs(graph, prof.r, prof.pairs, cells, prof.kappamax, prof.sources)
        for v in violations:
            if (v["t"], v["kappa"]) in cells:
                v["n_pairs"] = npairs[(v["t"], v["kappa"])]
    partial = prof.sources is not None
    if violations:
        verdict = "violated"
    elif n_undecided or partial:
        verdict = "inconclusive"
    elif n_checked == 0:
        verdict = "vacuous"
    else:
        verdict = "holds"
    return WalkBoundCheck(verdict=verdict, violations=violations, tightness=None if best is None else best[0],
                          n_checked=n_checked, reading=prof.pairs, tightness_at=None if best is None else best[1],
                          n_undecided=n_undecided, r=prof.r, tmin=tmin, tmax=prof.tmax,
                          kappamax=prof.kappamax, graph=graph.describe(), kappamin=kappamin,
                          sources=prof.sources,
                          holds_on_sources=(not violations and not n_undecided) if partial else None)

__all__ = ["clear_caches", "check_bound", "WalkRange", "WalkBoundCheck", "walk_profile", "WalkProfile", "check_range", "check_t_range",
           "check_pairs", "range_limits_text", "max_distance", "decide", "PAIR_READINGS", "MAX_TMAX",
           "MAX_KAPPAMAX", "MAX_CELLS", "DEFAULT_MAX_WORK"]
