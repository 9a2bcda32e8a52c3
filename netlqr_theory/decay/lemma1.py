"""``lem:conditionsForLQR1`` checked on a controller (:func:`lemma1_check`).

Over ``t = 1..t_max`` and every ``j`` and ``i, i'`` at ``kappa`` and
``kappa + 1`` hops of ``j``: the smallest ``rho`` with
``||[(A-BK)^t]_i'j|| <= rho ||[(A-BK)^t]_ij||``, or a certified witness
``(t, j, i, i', both norms)`` that no ``rho < 1`` works.  The readings of the
pairs are ``LEMMA1_READINGS``.

>>> from netlqr_theory.examples import paper_system
>>> s = paper_system("line", n=8)
>>> l1 = lemma1_check(s, s.K0, t_max=4)
>>> l1.verdict, l1.witness["t"], l1.witness["norm_i"]     # [A]_jj = 0 < [A]_i'j
('violated', 1, 0.0)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..blocks import block_norms
from ..errors import InputError
from ..sed import block_norm_bounds, closed_loop_powers
from .common import LEMMA1_READINGS, as_controller, check_int, kappa_list, max_distance, to_json


# ================================================================= Lemma 1
@dataclass(frozen=True)
class Lemma1Check:
    """The hypothesis of ``lem:conditionsForLQR1`` on one controller, over a finite range.

    Attributes
    ----------
    verdict : str
        ``"violated"``: a certified pair with ``||[F^t]_i'j|| >= ||[F^t]_ij|| > 0``
        or ``||[F^t]_ij|| = 0 < ||[F^t]_i'j||`` (no ``rho < 1`` works);
        ``"holds"``: every ratio is certified below 1 for ``t <= t_max`` and the
        ``kappas`` checked (the lemma quantifies over every ``t``: this range is
        all that is claimed); ``"vacuous"``: no pair at ``kappa`` and ``kappa + 1`` hops
        exists for the ``kappas`` checked (a graph without edges, or every ``kappa``
        at least the largest distance ``d_max``), so the condition is satisfied by every
        ``rho`` and nothing was tested; ``"inconclusive"``: neither decided.
    rho : float or None
        ``max ||[F^t]_i'j|| / ||[F^t]_ij||`` over the range (float; ``None`` if infinite).
        The smallest ``rho`` that works is this value (when it is below 1).
    rho_upper : float or None
        Rigorous upper bound of ``rho`` (``None`` when unbounded or not certified).
    witness : dict or None
        For ``"violated"``: ``t, kappa, j, i, i_prime, norm_i, norm_i_prime`` and
        their bounds, the first in ``(t, kappa)`` order.  The bounds are for
        the controller as given (its float entries are exact numbers);
        ``norm_i_at_rounding_level`` flags a denominator below ``1000 eps
        max_ij ||[F^t]_ij||``, where a controller computed in floating point
        (such as ``K*`` on a bipartite graph) usually has a structural zero,
        for which the pair violates all the same.
    worst : dict or None
        Where ``rho`` is attained.
    rho_by_t, rho_by_kappa : tuple
        The largest ratio at each ``t`` (the "per t" reading: at time ``t`` some
        ``rho_t < 1`` must exist) and at each ``kappa`` (``None`` = infinite).
    t_max : int
    kappas : tuple of int
    reading : str
        ``"exact"``: ``dist(i, j) = kappa``, ``dist(i', j) = kappa + 1``;
        ``"within"``: ``dist(i, j) <= kappa``, ``dist(i', j) = kappa + 1``;
        ``"literal"``: ``dist(i, j) <= kappa``, ``dist(i', j) <= kappa + 1``
        (then ``i' = i`` is allowed and any non-zero block violates).
    certified : bool
        Whether the norms carry the rigorous rounding bounds of
        :func:`netlqr_theory.sed.closed_loop_powers`.
    note : str or None
    """

    verdict: str
    rho: float | None
    rho_upper: float | None
    witness: dict | None
    worst: dict | None
    rho_by_t: tuple
    rho_by_kappa: tuple
    t_max: int
    kappas: tuple[int, ...]
    reading: str
    certified: bool
    note: str | None = None

    def to_dict(self) -> dict:
        return to_json({"verdict": self.verdict, "rho": self.rho, "rho_upper": self.rho_upper,
                      "witness": self.witness, "worst": self.worst, "reading": self.reading,
                      "t_range": [1, self.t_max], "kappa_range": [min(self.kappas), max(self.kappas)]
                      if self.kappas else None, "rho_by_t": list(self.rho_by_t),
                      "rho_by_kappa": list(self.rho_by_kappa), "certified": self.certified,
                      **({"note": self.note} if self.note else {})})


def _ratios(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``num / den`` elementwise, with ``0 / x = 0`` and ``x / 0 = inf`` for ``x > 0``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(den > 0, num / np.where(den > 0, den, 1.0), math.inf)
    return np.where(num == 0, 0.0, out)


class _DistanceSegments:
    """Column-wise reductions of an ``n x n`` array over the rows at each distance from the column's node.

    ``reduce(X, np.maximum)[d, j] = max {X[i, j] : dist(i, j) = d}`` for ``d = 0..d_max``
    (``-inf``/``+inf`` when no row is at that distance; unreachable rows are ignored), in
    ``O(n^2)`` per call with one sort of the distances done up front.  ``cumulative`` reduces over
    ``dist(i, j) <= d`` instead.
    """

    def __init__(self, D: np.ndarray, dmax: int) -> None:
        n = D.shape[0]
        self.n, self.dmax, self.D = n, dmax, D
        Dc = np.where(np.isfinite(D), D, dmax + 1).astype(np.int64).T      # row j: distances from node j
        self.order = np.argsort(Dc, axis=1, kind="stable")
        Ds = np.take_along_axis(Dc, self.order, axis=1)
        w = dmax + 2
        counts = np.bincount((np.arange(n)[:, None] * w + Ds).ravel(), minlength=n * w).reshape(n, w)
        self.counts = counts[:, : dmax + 1].T                               # (d, j)
        self._cum = np.cumsum(self.counts, axis=0) > 0                      # (d, j): a row within d
        starts = np.zeros((n, dmax + 2), dtype=np.int64)
        starts[:, 1:] = np.cumsum(counts, axis=1)[:, :-1]
        self._nz = counts > 0                 # the unreachable class d_max + 1 included, so that
        self._idx = (starts + (np.arange(n) * n)[:, None])[self._nz]    # every segment ends where the next starts
        # X.T[j, order[j, p]] = X[order[j, p], j]: one gather from the C-ordered X
        self._gather = (self.order * n + np.arange(n)[:, None]).ravel()

    def has(self, d: int, cumulative: bool = False) -> np.ndarray:
        """Columns with at least one row at distance ``d`` (``<= d`` when cumulative)."""
        if d > self.dmax:
            return np.zeros(self.n, dtype=bool)
        return self._cum[d] if cumulative else self.counts[d] > 0

    def reduce(self, X: np.ndarray, op: Any, cumulative: bool = False) -> np.ndarray:
        return self._reduce(self._sorted(X), op, cumulative)

    def extremes(self, X: np.ndarray, cum_max: bool, cum_min: bool) -> tuple[np.ndarray, np.ndarray]:
        """``(reduce(X, np.maximum, cum_max), reduce(X, np.minimum, cum_min))`` from one gather."""
        Xs = self._sorted(X)
        return self._reduce(Xs, np.maximum, cum_max), self._reduce(Xs, np.minimum, cum_min)

    def _sorted(self, X: np.ndarray) -> np.ndarray:
        return np.take(np.ascontiguousarray(X, dtype=float).ravel(), self._gather)

    def _reduce(self, Xs: np.ndarray, op: Any, cumulative: bool) -> np.ndarray:
        fill = -np.inf if op is np.maximum else np.inf
        out = np.full((self.n, self.dmax + 2), fill)
        if self._idx.size:
            out[self._nz] = op.reduceat(Xs, self._idx)
        out = out[:, : self.dmax + 1]
        if cumulative:
            out = op.accumulate(out, axis=1)
        return out.T

    def arg(self, X: np.ndarray, j: int, d: int, cumulative: bool, fn: Any) -> int:
        """The first row ``i`` (in index order) attaining ``fn`` (``np.argmax``/``np.argmin``) of
        ``X[i, j]`` over the rows at distance ``d`` (``<= d`` when cumulative) from ``j``."""
        dist = self.D[:, j]
        mask = (dist <= d) if cumulative else (dist == d)
        fill = -np.inf if fn is np.argmax else np.inf
        return int(fn(np.where(mask, X[:, j], fill)))


def lemma1_check(system: Any, K: Any, *, t_max: int = 20, kappas: Sequence[int] | None = None,
                 reading: str = "exact", certify: bool = True, powers: Any = None) -> Lemma1Check:
    """Check the hypothesis of ``lem:conditionsForLQR1`` for ``t = 1..t_max``.

    For ``F = A - B K``, every ``t``, every ``kappa`` in ``kappas`` (default
    ``0 .. d_max - 1``), every ``j`` and every pair ``(i, i')`` of the reading,
    the ratio ``||[F^t]_i'j|| / ||[F^t]_ij||`` (spectral norms of blocks).  The
    smallest ``rho`` with the lemma's inequality is the largest ratio.  With
    ``certify`` the block norms are bracketed rigorously
    (:func:`netlqr_theory.sed.closed_loop_powers` and
    :func:`netlqr_theory.sed.block_norm_bounds`), so a witness is a proof.

    Parameters
    ----------
    system : NetworkedSystem
    K : (d_u, d_x) array
        Any controller (the hypothesis does not need stability).
    t_max : int
    kappas : sequence of int, optional
    reading : {"exact", "within", "literal"}
    certify : bool
    powers : iterable of ``(t, M_t, E_t)``, optional
        The powers of ``A - B K`` as :func:`netlqr_theory.sed.closed_loop_powers` yields them
        (with error bounds when ``certify``); computed when omitted.

    Returns
    -------
    Lemma1Check

    Raises
    ------
    InputError
        Bad ``t_max``, ``kappas`` or ``reading``.

    Examples
    --------
    A controller that makes ``A - BK`` diagonal has no off-diagonal blocks, so every ratio is 0:

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("cycle", n=5)
    >>> c = lemma1_check(s, s.A - 0.5 * np.eye(5), t_max=3)     # A - BK = 0.5 I
    >>> c.verdict, c.rho
    ('holds', 0.0)
    """
    if reading not in LEMMA1_READINGS:
        raise InputError(f"reading must be one of {list(LEMMA1_READINGS)}, got {reading!r}", culprit="reading")
    t_max = check_int(t_max, "t_max", 1)
    K = as_controller(system, K)
    dmax = max_distance(system.graph)
    kap = tuple(k for k in kappa_list(kappas, range(max(dmax, 0))) if k + 1 <= dmax)
    if not kap:
        return Lemma1Check("vacuous", 0.0, 0.0, None, None, (), (), t_max, (), reading, certify,
                           "no pair (i, i') at kappa, kappa + 1 hops: the ratio condition constrains nothing "
                           "(it is satisfied by every rho, so nothing was tested)")
    scan = _RatioScan(_DistanceSegments(system.graph.dist, dmax), kap, reading, certify)
    x = system.partition.x
    for t, M, E in powers if powers is not None else closed_loop_powers(system.A, system.B, K, t_max,
                                                                         error_bounds=certify):
        if t > t_max:
            break
        if certify:
            scan.add(t, *block_norm_bounds(M, x, x, abs_error=E))
        else:
            est = block_norms(M, x, x)
            scan.add(t, est, est, est)
    return scan.result(t_max)


class _RatioScan:
    """The ratios ``||[F^t]_i'j|| / ||[F^t]_ij||`` of :func:`lemma1_check`, one power ``t`` at a time:
    the largest ratio (float and rigorous upper bound), where it is attained, and the first certified
    violation (the witness) or the first ratio not decided below 1."""

    def __init__(self, seg: _DistanceSegments, kappas: tuple[int, ...], reading: str, certify: bool) -> None:
        self.seg, self.kappas, self.reading, self.certify = seg, kappas, reading, certify
        self.cum_s = reading != "exact"          # S = {dist(i, j) <= kappa}
        self.cum_p = reading == "literal"        # P = {dist(i', j) <= kappa + 1}
        self.rho_t: list[float] = []
        self.rho_k = {k: 0.0 for k in kappas}
        self.best_est: tuple[float, dict | None] = (-1.0, None)
        self.best_up = 0.0
        self.witness: dict | None = None
        self.undecided: dict | None = None

    def add(self, t: int, est: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """The block norms of ``F^t``: float values and rigorous bounds (all three equal when uncertified)."""
        seg, cp, cs = self.seg, self.cum_p, self.cum_s
        # per (distance d, column j): extreme block norms over the rows i at distance d from j
        ext = {"est": seg.extremes(est, cp, cs)}
        ext["hi"], ext["lo"] = (seg.extremes(hi, cp, cs), seg.extremes(lo, cp, cs)) if self.certify else \
            (ext["est"], ext["est"])
        lo_max_s = seg.reduce(lo, np.maximum, True) if self.reading == "literal" else None
        r_t = 0.0
        for k in self.kappas:
            js = np.flatnonzero(seg.has(k + 1, cp) & seg.has(k, cs))
            if js.size:
                r_t = max(r_t, self._kappa(t, k, js, (est, lo, hi), ext, lo_max_s))
        self.rho_t.append(float(r_t))

    def _kappa(self, t: int, k: int, js: np.ndarray, norms: tuple, ext: dict, lo_max_s: Any) -> float:
        est, lo, hi = norms
        seg, cp, cs = self.seg, self.cum_p, self.cum_s
        r_est = _ratios(ext["est"][0][k + 1, js], ext["est"][1][k, js])
        r_up = _ratios(ext["hi"][0][k + 1, js], ext["lo"][1][k, js])
        m_est = float(r_est.max())
        self.rho_k[k] = max(self.rho_k[k], m_est)
        self.best_up = max(self.best_up, float(r_up.max()))
        if m_est > self.best_est[0]:
            j = int(js[int(np.argmax(r_est))])
            ip, ii = seg.arg(est, j, k + 1, cp, np.argmax), seg.arg(est, j, k, cs, np.argmin)
            self.best_est = (m_est, {"t": t, "kappa": k, "j": j, "i": ii, "i_prime": ip,
                                     "norm_i": float(est[ii, j]), "norm_i_prime": float(est[ip, j])})
        if self.witness is None:
            self._look_for_witness(t, k, js, norms, ext, (r_up, lo_max_s))
        return m_est

    def _look_for_witness(self, t: int, k: int, js: np.ndarray, norms: tuple, ext: dict, extra: tuple) -> None:
        est, lo, hi = norms
        r_up, lo_max_s = extra
        seg, cp, cs = self.seg, self.cum_p, self.cum_s
        num_lo, den_hi = ext["lo"][0][k + 1, js], ext["hi"][1][k, js]
        certain = (num_lo > 0) & (num_lo >= den_hi)
        literal = np.zeros_like(certain)
        if self.reading == "literal":
            # i' = i is allowed: any block provably non-zero within kappa violates
            literal = ~certain & (lo_max_s[k, js] > 0)
        hit = np.flatnonzero(certain | literal)
        first = int(hit[0]) if hit.size else js.size
        if self.undecided is None:
            und = np.flatnonzero(r_up[:first] >= 1)
            if und.size:
                self.undecided = {"t": t, "kappa": k, "j": int(js[int(und[0])])}
        if not hit.size:
            return
        j = int(js[first])
        if certain[first]:
            ip, ii = seg.arg(lo, j, k + 1, cp, np.argmax), seg.arg(hi, j, k, cs, np.argmin)
        else:
            ip = ii = seg.arg(lo, j, k, True, np.argmax)
        scale = 1e3 * np.finfo(float).eps * float(est.max())
        self.witness = {"t": t, "kappa": k, "j": j, "i": ii, "i_prime": ip,
                        "norm_i": float(est[ii, j]), "norm_i_prime": float(est[ip, j]),
                        "norm_i_bounds": [float(lo[ii, j]), float(hi[ii, j])],
                        "norm_i_prime_bounds": [float(lo[ip, j]), float(hi[ip, j])],
                        "certified": bool(self.certify),
                        "norm_i_at_rounding_level": bool(0 < est[ii, j] <= scale)}

    def result(self, t_max: int) -> Lemma1Check:
        rho = self.best_est[0] if self.best_est[0] >= 0 else 0.0
        if self.witness is not None:
            verdict = "violated"
            note = None if self.certify else "floating point, uncertified"
        elif self.best_up < 1:
            verdict = "holds"
            note = f"checked for t = 1..{t_max} only; the lemma asks for every t"
        else:
            verdict = "inconclusive"
            note = f"a ratio could not be decided below 1 (first at {self.undecided})"
        fin = (lambda v: v if np.isfinite(v) else None)
        return Lemma1Check(verdict, fin(rho), fin(self.best_up) if self.certify else None, self.witness,
                           self.best_est[1], tuple(fin(v) for v in self.rho_t),
                           tuple(fin(self.rho_k[k]) for k in self.kappas), t_max, self.kappas, self.reading,
                           bool(self.certify), note)

__all__ = ["Lemma1Check", "lemma1_check"]
