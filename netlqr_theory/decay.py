"""The Exponential Decay Property and its sufficient conditions, checked on controllers.

What is checked (each as printed, readings kept apart; see
``docs/theory/exponential_decay.md``):

* ``lem:conditionsForLQR1`` (:func:`lemma1_check`): over ``t = 1..t_max`` and
  every ``j`` and ``i, i'`` at ``kappa`` and ``kappa + 1`` hops of ``j``, the
  smallest ``rho`` with ``||[(A-BK)^t]_i'j|| <= rho ||[(A-BK)^t]_ij||``, or a
  certified witness ``(t, j, i, i', both norms)`` that no ``rho < 1`` works.
* ``lem:conditionsForLQR2`` (:func:`lemma2_check`): the walk-count condition
  in ``G(r)`` with the constants of ``tab:theoretical_bound`` and with the
  tightest constants found (:mod:`netlqr_theory.walks`), and the
  interaction condition ``overline[A - BK] * D <= 1``.
* The property itself, measured directly (:func:`measure_ed`).  ``Q_K^i`` is
  quadratic, ``Q_K^i(z) = z^T H^i z + const`` with ``z = (x, u)``, so for
  ``z, z'`` equal on the coordinates of ``N_i^kappa``

      |Q_K^i(z) - Q_K^i(z')| <= eps_i(kappa) ||z + z'||_2 ||z - z'||_2,
      eps_i(kappa) = || H^i[:, out_i(kappa)] ||_2,

  with ``out_i(kappa)`` the state and input coordinates of the agents outside
  ``N_i^kappa``; ``eps_i(kappa)`` is the smallest such constant (derived here).
* The localized gradient error ``||h_i(K) - grad_{K_i} C(K)||_F`` versus
  ``kappa`` (:func:`gradient_error_profile`, via
  :func:`netlqr_theory.localized.localized_gradient_errors`).

:func:`analyze_controller` runs all of them on one controller,
:func:`report_section` is the ``decay`` section of ``netlqr verify`` and
:func:`write_docs` regenerates ``docs/decay/<family>.md``
(``python -m netlqr_theory.decay --docs docs/decay``).

Verdict words: ``"holds"``, ``"violated"``, ``"vacuous"`` (the hypotheses
fail, so a statement says nothing here), ``"inconclusive"``.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> s = paper_system("line", n=8)
>>> l1 = lemma1_check(s, s.K0, t_max=4)
>>> l1.verdict, l1.witness["t"], l1.witness["norm_i"]     # [A]_jj = 0 < [A]_i'j
('violated', 1, 0.0)
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import InputError, UnstableControllerError
from .sed import (SEDFit, block_norm_bounds, closed_loop_error, closed_loop_powers, controller_sed, envelope_fit,
                  power_sed, sparse_operand)

VERDICTS = ("holds", "violated", "vacuous", "inconclusive")
LEMMA1_READINGS = ("exact", "within", "literal")

__all__ = [
    "VERDICTS", "LEMMA1_READINGS", "Lemma1Check", "lemma1_check", "ConditionCheck", "Lemma2Check",
    "lemma2_check", "EDMeasurement", "q_dependence", "measure_ed", "GradientErrorProfile",
    "gradient_error_profile", "ControllerDecay", "analyze_controller", "decay_controllers",
    "representative_agents", "report_section", "write_docs",
]


# ----------------------------------------------------------------- helpers
def _K(system: Any, K: Any) -> np.ndarray:
    from .system import as_matrix

    return as_matrix(K, "K", (system.d_u, system.d_x))


def _int(v: Any, name: str, lo: int = 0) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise InputError(f"{name} must be an integer >= {lo}, got {v!r}", culprit=name)
    return int(v)


def _dmax(graph: Any) -> int:
    D = graph.dist
    return int(D[np.isfinite(D)].max())


def _kappa_list(kappas: Sequence[int] | None, default: Sequence[int], name: str = "kappas") -> tuple[int, ...]:
    if kappas is None:
        return tuple(int(k) for k in default)
    out = tuple(sorted({_int(k, name) for k in kappas}))
    return out


def _json(x: Any) -> Any:
    """Plain JSON value: python floats (non-finite -> None), ints, lists, dicts."""
    if isinstance(x, dict):
        return {str(k): _json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if np.isfinite(x) else None
    return x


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
        all that is claimed); ``"inconclusive"``: neither decided.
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
        return _json({"verdict": self.verdict, "rho": self.rho, "rho_upper": self.rho_upper,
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
    t_max = _int(t_max, "t_max", 1)
    K = _K(system, K)
    g = system.graph
    D = g.dist
    dmax = _dmax(g)
    kap = _kappa_list(kappas, range(max(dmax, 0)))
    x = system.partition.x
    n = g.n
    kap = tuple(k for k in kap if k + 1 <= dmax)
    if not kap:
        return Lemma1Check("holds", 0.0, 0.0, None, None, (), (), t_max, (), reading, certify,
                           "no pair (i, i') at kappa, kappa + 1 hops: the hypothesis holds vacuously")
    seg = _DistanceSegments(D, dmax)
    cum_s = reading != "exact"          # S = {dist(i, j) <= kappa}
    cum_p = reading == "literal"        # P = {dist(i', j) <= kappa + 1}
    rho_t: list[float] = []
    rho_k = {k: 0.0 for k in kap}
    best_est = (-1.0, None)
    best_up = 0.0
    witness = None
    undecided = None
    for t, M, E in powers if powers is not None else closed_loop_powers(system.A, system.B, K, t_max,
                                                                         error_bounds=certify):
        if t > t_max:
            break
        if certify:
            est, lo, hi = block_norm_bounds(M, x, x, abs_error=E)
        else:
            from .blocks import block_norms

            est = block_norms(M, x, x)
            lo = hi = est
        r_t = 0.0
        scale = 1e3 * np.finfo(float).eps * float(est.max())
        # per (distance d, column j): extreme block norms over the rows i at distance d from j
        est_max, est_min = seg.extremes(est, cum_p, cum_s)
        if certify:
            hi_max, hi_min = seg.extremes(hi, cum_p, cum_s)
            lo_max, lo_min = seg.extremes(lo, cum_p, cum_s)
        else:
            hi_max, hi_min, lo_max, lo_min = est_max, est_min, est_max, est_min
        lo_max_s = seg.reduce(lo, np.maximum, True) if reading == "literal" else None
        for k in kap:
            cols = seg.has(k + 1, cum_p) & seg.has(k, cum_s)
            if not cols.any():
                continue
            js = np.flatnonzero(cols)
            num_est, den_est = est_max[k + 1, js], est_min[k, js]
            num_hi, den_lo = hi_max[k + 1, js], lo_min[k, js]
            num_lo, den_hi = lo_max[k + 1, js], hi_min[k, js]
            r_est = _ratios(num_est, den_est)
            r_up = _ratios(num_hi, den_lo)
            m_est = float(r_est.max())
            r_t = max(r_t, m_est)
            rho_k[k] = max(rho_k[k], m_est)
            best_up = max(best_up, float(r_up.max()))
            if m_est > best_est[0]:
                j = int(js[int(np.argmax(r_est))])
                ip, ii = seg.arg(est, j, k + 1, cum_p, np.argmax), seg.arg(est, j, k, cum_s, np.argmin)
                best_est = (m_est, {"t": t, "kappa": k, "j": j, "i": ii, "i_prime": ip,
                                    "norm_i": float(est[ii, j]), "norm_i_prime": float(est[ip, j])})
            if witness is not None:
                continue
            certain = (num_lo > 0) & (num_lo >= den_hi)
            literal = np.zeros_like(certain)
            if reading == "literal":
                # i' = i is allowed: any block provably non-zero within kappa violates
                literal = ~certain & (lo_max_s[k, js] > 0)
            hit = np.flatnonzero(certain | literal)
            first = int(hit[0]) if hit.size else js.size
            if undecided is None:
                und = np.flatnonzero(r_up[:first] >= 1)
                if und.size:
                    undecided = {"t": t, "kappa": k, "j": int(js[int(und[0])])}
            if hit.size:
                j = int(js[first])
                if certain[first]:
                    ip, ii = seg.arg(lo, j, k + 1, cum_p, np.argmax), seg.arg(hi, j, k, cum_s, np.argmin)
                else:
                    ip = ii = seg.arg(lo, j, k, True, np.argmax)
                witness = {"t": t, "kappa": k, "j": j, "i": ii, "i_prime": ip,
                           "norm_i": float(est[ii, j]), "norm_i_prime": float(est[ip, j]),
                           "norm_i_bounds": [float(lo[ii, j]), float(hi[ii, j])],
                           "norm_i_prime_bounds": [float(lo[ip, j]), float(hi[ip, j])],
                           "certified": bool(certify),
                           "norm_i_at_rounding_level": bool(0 < est[ii, j] <= scale)}
        rho_t.append(float(r_t))
    rho = best_est[0] if best_est[0] >= 0 else 0.0
    if witness is not None:
        verdict = "violated"
        note = None if certify else "floating point, uncertified"
    elif best_up < 1:
        verdict = "holds"
        note = f"checked for t = 1..{t_max} only; the lemma asks for every t"
    else:
        verdict = "inconclusive"
        note = f"a ratio could not be decided below 1 (first at {undecided})"
    return Lemma1Check(verdict, rho if np.isfinite(rho) else None,
                       best_up if (certify and np.isfinite(best_up)) else None, witness, best_est[1],
                       tuple(v if np.isfinite(v) else None for v in rho_t),
                       tuple(rho_k[k] if np.isfinite(rho_k[k]) else None for k in kap),
                       t_max, kap, reading, bool(certify), note)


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
        return _json(d)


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
        return _json(d)


def _both(*verdicts: str) -> str:
    if any(v == "violated" for v in verdicts):
        return "violated"
    if all(v == "holds" for v in verdicts):
        return "holds"
    return "inconclusive"


def _overline_bounds(system: Any, K: np.ndarray) -> tuple[float, float, float]:
    """``overline[A - BK]``: float value and rigorous bounds (rounding of ``A - BK`` included)."""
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
    from .sed import _float_up

    v_lo = -_float_up(-dn.lower()) if dn.is_finite() else None
    v_hi = _float_up(up.upper()) if up.is_finite() else None
    consts = {"D": Df, "D_enclosure": [-_float_up(-Da.lower()), _float_up(Da.upper())],
              "overline_A_minus_BK": est, "overline_A_minus_BK_enclosure": [lo, hi], "source": source}
    return ConditionCheck(verdict, value, 1.0 - value, consts, None, None,
                          None if v_lo is None or v_hi is None else (v_lo, v_hi))


def _walk_check(graph: Any, r: int, C: Any, D: Any, rho: Any, t_max: int, kappa_max: int, pairs: str,
                source: str, tmin: int = 0) -> ConditionCheck:
    from . import walks

    res = walks.check_bound(graph, r, C, D, rho, tmax=t_max, kappamax=kappa_max, pairs=pairs, tmin=tmin)
    value = None if res.tightness is None else (0.0 if res.tightness == math.inf else 1.0 / res.tightness)
    if res.tightness is None:
        value = 0.0
    wit = res.violations[0] if res.violations else res.tightness_at
    sources = getattr(res, "sources", None)
    consts = {"C": float(C), "D": float(D), "rho": float(rho), "source": source, "pairs": pairs,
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
    from . import walks

    fn = getattr(walks, "tightest_constants", None)
    if fn is None:
        return None, "walks.tightest_constants is not available"
    try:
        return fn(graph, r, tmax=t_max, kappamax=kappa_max), None
    except Exception as exc:          # the search may refuse a graph; report why
        return None, f"tightest_constants failed: {exc}"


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
    from .blocks import min_range

    K = _K(system, K)
    r = min_range(K, system.graph, system.partition.u, system.partition.x)
    return 0 if not np.isfinite(r) else int(r)


def lemma2_check(system: Any, K: Any, *, r: int | None = None, t_max: int = 20, kappa_max: int | None = None,
                 pairs: str = "dist==kappa") -> Lemma2Check:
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
    from . import walks as wb

    K = _K(system, K)
    g = system.graph
    dmax = _dmax(g)
    rK = control_range(system, K)
    r_used = max(1, rK) if r is None else _int(r, "r")
    kmax = min(20, dmax) if kappa_max is None else _int(kappa_max, "kappa_max")
    t_max = _int(t_max, "t_max")
    ov = _overline_bounds(system, K)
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
        walks = _walk_check(g, r_used, C, D, rho, t_max, kmax, pairs, src)
        inter = _interaction(ov, Da, src)
        w1 = _walk_check(g, r_used, C, D, rho, t_max, kmax, pairs, src + ", t >= 1", tmin=1)
        readings["t>=1"] = {"walks": w1.to_dict(), "interaction": inter.to_dict()}
        for name in row.readings:
            if name == row.default_reading:
                continue
            C2, D2, rho2 = wb.paper_constants(g, name)
            w2 = _walk_check(g, r_used, C2, D2, rho2, t_max, kmax, pairs,
                             f"tab:theoretical_bound ({g.family}, reading {name!r})")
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
        wt = _walk_check(g, r_used, Cb, Db, rb, t_max, kmax, pairs, src)
        it = _interaction(ov, Db, src)
    verdict = _both(walks.verdict, inter.verdict)
    return Lemma2Check(r_used, walks, inter, wt, it, readings, verdict, rho_tab, "; ".join(notes) or None,
                       _both(wt.verdict, it.verdict), wt.constants.get("rho"))


# ===================================================== the direct measurement
def _out_coordinates(system: Any, i: int, kappa: int) -> np.ndarray:
    part = system.partition
    comp = system.graph.complement(i, kappa)
    return np.concatenate([part.x_index(comp), part.d_x + part.u_index(comp)]).astype(int)


def q_dependence(system: Any, K: Any, i: int, kappa: int, *, H: np.ndarray | None = None) -> float:
    """``eps_i(kappa) = ||H^i[:, out_i(kappa)]||_2``: how much ``Q_K^i`` depends on the coordinates
    outside ``N_i^kappa`` (derived here; ``docs/theory/exponential_decay.md``).

    ``H^i`` is the matrix of the quadratic ``Q_K^i(z) = z^T H^i z + const``
    (:func:`netlqr_theory.lqr.local_q_function`), ``z = (x, u)``; ``out_i(kappa)``
    the state and input coordinates of the agents at distance ``> kappa`` from
    ``i``.  It is the smallest constant with

        |Q_K^i(z) - Q_K^i(z')| <= eps ||z + z'||_2 ||z - z'||_2

    for all ``z, z'`` equal on the coordinates of ``N_i^kappa``.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import local_q_function
    >>> s = paper_system("line", n=6)
    >>> q = local_q_function(s, s.K0, 2)
    >>> eps = q_dependence(s, s.K0, 2, 1, H=q.H)
    >>> rng = np.random.default_rng(0)
    >>> z, z2 = rng.normal(size=12), rng.normal(size=12)
    >>> out = _out_coordinates(s, 2, 1); z2[np.setdiff1d(np.arange(12), out)] = z[np.setdiff1d(np.arange(12), out)]
    >>> lhs = abs(q(z[:6], z[6:]) - q(z2[:6], z2[6:]))
    >>> bool(lhs <= eps * np.linalg.norm(z + z2) * np.linalg.norm(z - z2) * (1 + 1e-12))
    True
    """
    if H is None:
        from .lqr import local_q_function

        H = local_q_function(system, K, i).H
    out = _out_coordinates(system, int(i), int(kappa))
    if out.size == 0:
        return 0.0
    return float(np.linalg.norm(H[:, out], 2))


def _eps_all(system: Any, H: np.ndarray, i: int, kappas: Sequence[int]) -> list[float]:
    """``eps_i(kappa)`` for several ``kappa`` from one Gram matrix ``H^T H`` (``H`` symmetric).

    ``(H[:, out]^T H[:, out]) = (H H)[out, out]``; each entry is a dot product of
    two columns, so its rounding error is relative to those (small) columns.
    """
    import scipy.linalg as sla

    G = H.T @ H
    res = []
    for k in kappas:
        out = _out_coordinates(system, i, k)
        if out.size == 0:
            res.append(0.0)
            continue
        sub = G[np.ix_(out, out)]
        m = sub.shape[0]
        lam = sla.eigvalsh(sub, subset_by_index=[m - 1, m - 1]) if m > 1 else np.array([sub[0, 0]])
        res.append(float(np.sqrt(max(float(lam[-1]), 0.0))))
    return res


@dataclass(frozen=True)
class EDMeasurement:
    """The measured dependence of the localized Q functions on far coordinates.

    Attributes
    ----------
    kappas : tuple of int
    agents : tuple of int
    epsilon : ndarray, shape (len(agents), len(kappas))
        ``eps_i(kappa)`` (:func:`q_dependence`).
    max_epsilon : tuple of float
        ``max_i eps_i(kappa)`` per ``kappa``.
    C, rho : float or None
        The envelope ``max_i eps_i(kappa) <= C rho^(kappa + 1)``
        (:func:`netlqr_theory.sed.envelope_fit` in ``kappa + 1``) over the ``kappa`` whose value
        exceeds :data:`NOISE_FLOOR` times the largest one; ``rho`` None when all are 0.
    rho_step : float or None
        ``max_{i, kappa} eps_i(kappa + 1) / eps_i(kappa)`` over consecutive ``kappas`` (both above the
        noise floor): the smallest per-hop decay factor.
    normalization : str
    note : str or None
    """

    kappas: tuple[int, ...]
    agents: tuple[int, ...]
    epsilon: np.ndarray
    max_epsilon: tuple[float, ...]
    C: float
    rho: float | None
    rho_step: float | None
    normalization: str
    note: str | None = None

    def C_at(self, rho: float) -> float:
        """The smallest ``C`` with ``max_i eps_i(kappa) <= C rho^(kappa + 1)`` on the measured range."""
        if not 0 < rho < 1:
            raise InputError(f"rho must lie in (0, 1), got {rho!r}", culprit="rho")
        return float(max((e / rho ** (k + 1) for k, e in zip(self.kappas, self.max_epsilon)), default=0.0))

    def to_dict(self) -> dict:
        d = {"rho": self.rho, "C": self.C, "rho_step": self.rho_step, "normalization": self.normalization,
             "kappas": list(self.kappas), "agents": list(self.agents), "max_epsilon": list(self.max_epsilon)}
        if self.note:
            d["note"] = self.note
        return _json(d)


#: Relative level below which ``eps_i(kappa)`` (and gradient errors) are rounding noise and not fitted.
NOISE_FLOOR = 1e-12

NORMALIZATION = ("|Q_K^i(z) - Q_K^i(z')| <= eps_i(kappa) ||z + z'||_2 ||z - z'||_2 for z = (x, u), z' equal on "
                 "N_i^kappa; fit max_i eps_i(kappa) <= C rho^(kappa+1)")


def representative_agents(graph: Any, k: int = 6) -> tuple[int, ...]:
    """Up to ``k`` agents spread over the (eccentricity, degree) classes: the most peripheral and the most
    central always included.

    >>> from netlqr_theory.graphs import line
    >>> representative_agents(line(9), 3)       # centre, half-way, end
    (4, 6, 8)
    """
    k = _int(k, "k", 1)
    D = np.where(np.isfinite(graph.dist), graph.dist, -1)
    ecc = D.max(axis=1)
    deg = graph.adjacency.sum(axis=1)
    order = sorted(range(graph.n), key=lambda a: (ecc[a], -deg[a], a))
    if graph.n <= k:
        return tuple(order)
    idx = np.unique(np.round(np.linspace(0, graph.n - 1, k)).astype(int))
    return tuple(order[i] for i in idx)


#: Largest number of coordinates of ``z = (x, u)`` for which :func:`measure_ed` takes dense eigenvalues
#: of the Gram matrix ``H^i H^i``; above it, batched Lanczos iterations on ``H^i[:, out]``
#: (:func:`_ed_lanczos`), which never form ``H^i``.
ED_DENSE_MAX = 1000

#: Relative accuracy of the Lanczos path: iterations stop when the Ritz residual bound of the
#: largest eigenvalue of ``H[:, out]^T H[:, out]`` is below this times the value.
ED_LANCZOS_TOL = 1e-10

#: ``kappa`` values measured per batch of the Lanczos path.
ED_BATCH = 12


def measure_ed(system: Any, K: Any, *, kappas: Sequence[int] | None = None,
               agents: Sequence[int] | None = None, method: str = "auto",
               progress: Any = None, evaluation: Any = None) -> EDMeasurement:
    """Measure ``eps_i(kappa)`` for the given agents (default: all) and ``kappas`` (default ``0..d_max-1``)
    and fit ``(C, rho)`` (``def: Exponential Decay Property``, normalization of :data:`NORMALIZATION`).

    ``method``: ``"dense"`` (largest eigenvalue of ``(H^i H^i)[out, out]`` by LAPACK), ``"lanczos"``
    (batched Lanczos on ``H^i[:, out]`` to relative accuracy :data:`ED_LANCZOS_TOL`, ``O(n^2)`` per
    iteration) or ``"auto"`` (dense up to :data:`ED_DENSE_MAX` coordinates).  On the Lanczos path
    with the default ``kappas``, the ``kappa`` after which every agent's ``eps_i`` is below
    :data:`NOISE_FLOOR` times its ``eps_i(0)`` are not measured: ``eps_i`` is non-increasing in
    ``kappa`` (a sub-matrix of fewer columns), so they are rounding noise that is never fitted.

    Raises
    ------
    UnstableControllerError
        If ``K`` does not stabilize (``Q_K^i`` is undefined).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=7)
    >>> m = measure_ed(s, s.K0)
    >>> bool(0 < m.rho < 1 and all(a >= b for a, b in zip(m.max_epsilon, m.max_epsilon[1:])))
    True
    >>> l = measure_ed(s, s.K0, method="lanczos")
    >>> bool(np.allclose(l.epsilon, m.epsilon, rtol=1e-8, atol=1e-12 * m.epsilon.max()))
    True
    """
    from .lqr import evaluate, local_q_function

    if method not in ("auto", "dense", "lanczos"):
        raise InputError(f"method must be 'auto', 'dense' or 'lanczos', got {method!r}", culprit="method")
    K = _K(system, K)
    ev = _evaluation(system, K, evaluation)          # raises UnstableControllerError early
    g = system.graph
    dmax = _dmax(g)
    kap = _kappa_list(kappas, range(max(dmax, 1)))
    ags = tuple(range(g.n)) if agents is None else tuple(sorted({_int(a, "agents") for a in agents}))
    if any(a >= g.n for a in ags):
        raise InputError(f"agents must be in 0..{g.n - 1}, got {list(ags)}", culprit="agents")
    if method == "auto":
        method = "dense" if system.d_x + system.d_u <= ED_DENSE_MAX else "lanczos"
    say = progress or (lambda m: None)
    truncated = None
    if method == "dense":
        eps = np.zeros((len(ags), len(kap)))
        for r, i in enumerate(ags):
            H = local_q_function(system, K, i).H
            eps[r] = _eps_all(system, H, i, kap)
    else:
        eps, kap, truncated = _ed_lanczos(system, K, ev, ags, kap, stop_early=kappas is None, say=say)
    mx = tuple(float(v) for v in eps.max(axis=0)) if ags else tuple(0.0 for _ in kap)
    # H^i comes from Lyapunov solves with absolute errors ~ eps ||H^i||: smaller values are noise
    floor = NOISE_FLOOR * max(mx, default=0.0)
    note = None
    fit = [(k, v) for k, v in zip(kap, mx) if v > floor]
    if fit:
        C, rho, interior = envelope_fit(np.array([k for k, _ in fit]) + 1.0, np.array([v for _, v in fit]))
        if not interior:
            note = "no decay with kappa: the tightest envelope has rho -> 1"
        if len(fit) < len(kap) and any(0 < v <= floor for v in mx):
            note = (note + "; " if note else "") + (f"values below {NOISE_FLOOR:g} max eps (the accuracy of "
                                                     "the Lyapunov solves) are not fitted")
    else:
        C, rho = 0.0, None
        note = "Q_K^i does not depend on the coordinates outside N_i^kappa for any kappa measured"
    if method == "lanczos":
        extra = f"eps_i by Lanczos iterations (relative accuracy {ED_LANCZOS_TOL:g})"
        if truncated is not None:
            extra += (f"; kappa > {truncated} not measured: every eps_i is non-increasing in kappa and was "
                      f"below {NOISE_FLOOR:g} eps_i(0) by then")
        note = (note + "; " if note else "") + extra
    steps = []
    for a, b in zip(range(len(kap)), range(1, len(kap))):
        if kap[b] != kap[a] + 1:
            continue
        for r in range(len(ags)):
            if eps[r, a] > floor and eps[r, b] > floor:
                steps.append(eps[r, b] / eps[r, a])
    rho_step = max(steps) if steps else None
    eps.setflags(write=False)
    return EDMeasurement(tuple(kap), ags, eps, mx, float(C), rho, rho_step, NORMALIZATION, note)


def _evaluation(system: Any, K: np.ndarray, evaluation: Any = None) -> Any:
    """``evaluation`` if it is the floating evaluation of this ``K``, else ``lqr.evaluate(system, K)``."""
    from .lqr import evaluate

    if evaluation is not None and np.array_equal(getattr(evaluation, "K", None), K):
        return evaluation
    return evaluate(system, K)


def _local_cost_parts(system: Any, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(x support, Q_i on it, u support, R_i on it)`` of agent ``i``'s local costs."""
    LQ, LR = system.local_Q, system.local_R
    if hasattr(LQ, "compact") and hasattr(LR, "compact"):
        return LQ.support(i), LQ.compact(i), LR.support(i), LR.compact(i)
    Qi, Ri = np.asarray(LQ[i], float), np.asarray(LR[i], float)
    xs = np.flatnonzero(np.any(Qi != 0, axis=0) | np.any(Qi != 0, axis=1))
    us = np.flatnonzero(np.any(Ri != 0, axis=0) | np.any(Ri != 0, axis=1))
    return xs, Qi[np.ix_(xs, xs)], us, Ri[np.ix_(us, us)]


class _LocalQOperator:
    """``Z -> H^i Z`` for the matrix ``H^i = diag(Q_i, R_i) + W^T P_K^i W`` of ``Q_K^i``, ``W = [A B]``,
    without forming ``H^i`` (or ``P_K^i`` on the eigh path, where ``P_K^i = V Y V^T``)."""

    def __init__(self, system: Any, K: np.ndarray, solver: Any, i: int, A: Any, B: Any) -> None:
        self.dx = system.d_x
        self.A, self.B = A, B
        xs, Qc, us, Rc = _local_cost_parts(system, i)
        self.xs, self.Qc, self.us, self.Rc = xs, Qc, us, Rc
        if _eigh_solver(solver):
            V = solver.V
            Vx = V[xs]
            KV = K[us] @ V
            Ct = Vx.T @ (Qc @ Vx) + KV.T @ (Rc @ KV)
            self.V, self.Y, self.P = V, solver.divide(0.5 * (Ct + Ct.T)), None
        else:
            Ci = np.zeros((system.d_x, system.d_x))
            Ci[np.ix_(xs, xs)] += Qc
            Ku = K[us]
            Ci += Ku.T @ Rc @ Ku
            self.P = solver.solve_left(0.5 * (Ci + Ci.T))

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        dx = self.dx
        out = np.zeros_like(Z)
        out[self.xs] += self.Qc @ Z[self.xs]
        out[dx + self.us] += self.Rc @ Z[dx + self.us]
        w = np.asarray(self.A @ Z[:dx]) + np.asarray(self.B @ Z[dx:])            # W z
        Pw = self.P @ w if self.P is not None else self.V @ (self.Y @ (self.V.T @ w))
        out[:dx] += np.asarray(self.A.T @ Pw)
        out[dx:] += np.asarray(self.B.T @ Pw)
        return out


def _eigh_solver(solver: Any) -> bool:
    return getattr(solver, "method", None) == "eigh" and getattr(solver, "V", None) is not None


_SOLVER_CACHE: dict = {}


def _closed_loop_solver(system: Any, K: np.ndarray) -> Any:
    """:func:`netlqr_theory.lqr.closed_loop_solver`, kept for the last controller (the decay checks of one
    controller share it)."""
    from .lqr import closed_loop_solver

    hit = _SOLVER_CACHE.get("entry")
    if hit is not None and hit[0] is system and np.array_equal(hit[1], K):
        return hit[2]
    solver = closed_loop_solver(system, K)
    _SOLVER_CACHE["entry"] = (system, K.copy(), solver)
    return solver


def _ed_lanczos(system: Any, K: np.ndarray, ev: Any, agents: Sequence[int], kappas: Sequence[int], *,
                stop_early: bool, say: Any) -> tuple[np.ndarray, list[int], int | None]:
    solver = _closed_loop_solver(system, K)
    A, B = sparse_operand(system.A, min_n=0), sparse_operand(system.B, min_n=0)
    kap = list(kappas)
    values: dict[int, dict[int, float]] = {}
    stops: dict[int, int] = {}
    for c, i in enumerate(agents):
        say(f"ED: agent {i} ({c + 1}/{len(agents)})")
        op = _LocalQOperator(system, K, solver, int(i), A, B)
        vals: dict[int, float] = {}
        pos = 0
        while pos < len(kap):
            chunk = kap[pos:pos + ED_BATCH]
            for k, v in zip(chunk, _top_singular_values(system, op, int(i), chunk)):
                vals[k] = v
            pos += len(chunk)
            first = vals.get(kap[0], 0.0)
            if stop_early and kap[0] == 0 and vals[chunk[-1]] <= NOISE_FLOOR * first:
                break
        values[i] = vals
        stops[i] = pos
    need = max(stops.values(), default=0)
    for i in agents:              # agents that stopped early: measure up to the common range
        if stops[i] < need:
            op = _LocalQOperator(system, K, solver, int(i), A, B)
            rest = kap[stops[i]:need]
            for p in range(0, len(rest), ED_BATCH):
                ch = rest[p:p + ED_BATCH]
                values[i].update(zip(ch, _top_singular_values(system, op, int(i), ch)))
    used = kap[:need]
    eps = np.array([[values[i][k] for k in used] for i in agents]).reshape(len(agents), len(used))
    truncated = used[-1] if need < len(kap) else None
    return eps, used, truncated


def _top_singular_values(system: Any, op: _LocalQOperator, i: int, kappas: Sequence[int]) -> list[float]:
    """``||H^i[:, out_i(kappa)]||_2`` for several ``kappa`` at once: Lanczos with full
    reorthogonalization on each ``(H H)[out, out]``, the operator applied to all columns in one product."""
    import scipy.linalg as sla

    N = system.d_x + system.d_u
    m = len(kappas)
    mask = np.zeros((N, m))
    for c, k in enumerate(kappas):
        mask[_out_coordinates(system, i, k), c] = 1.0
    sizes = mask.sum(axis=0)
    live = sizes > 0
    result = np.zeros(m)
    if not live.any():
        return result.tolist()
    rng = np.random.default_rng(12345 + i)
    q = rng.standard_normal((N, m)) * mask
    q[:, live] /= np.linalg.norm(q[:, live], axis=0)
    basis = [q]
    alphas, betas = [], []
    q_prev = np.zeros_like(q)
    b_prev = np.zeros(m)
    done = ~live
    theta = np.zeros(m)
    max_iter = int(min(N, 200))
    for it in range(max_iter):
        w = op(op(q * mask)) * mask
        a = np.einsum("ij,ij->j", q, w)
        w -= a * q + b_prev * q_prev
        for _ in range(2):                      # full reorthogonalization, twice
            for qq in basis:
                w -= qq * np.einsum("ij,ij->j", qq, w)
        b = np.linalg.norm(w, axis=0)
        alphas.append(a)
        betas.append(b)
        k = len(alphas)
        if k % 4 == 0 or k == max_iter or np.all((b <= 1e-300) | done):
            for c in np.flatnonzero(~done):
                al = np.array([x[c] for x in alphas])
                be = np.array([x[c] for x in betas])
                if k == 1:
                    th, res = al[0], abs(be[0])
                else:
                    lam, vec = sla.eigh_tridiagonal(al, be[:-1], select="i", select_range=(k - 1, k - 1))
                    th, res = float(lam[0]), abs(be[-1] * vec[-1, 0])
                theta[c] = th
                if res <= ED_LANCZOS_TOL * max(th, 0.0) or be[-1] <= 1e-300 or k >= sizes[c]:
                    done[c] = True
            if done.all():
                break
        safe = np.where(b > 0, b, 1.0)
        q_prev, q = q, w / safe
        q[:, b <= 0] = 0.0
        b_prev = b
        basis.append(q)
    result[live] = np.sqrt(np.maximum(theta[live], 0.0))
    return result.tolist()


# ============================================================= gradient error
TRUNCATION = ("h_i(K) = P_{M^r}[(1/n) sum_{j in N_i^kappa} grad_{K_i} C_j(K)] (exact local gradients of the costs "
              "of the agents within kappa hops; those outside are dropped), netlqr_theory.localized; error "
              "||h_i(K) - [P_{M^r} grad C(K)]_i||_F")


@dataclass(frozen=True)
class GradientErrorProfile:
    """The localized gradient error versus ``kappa`` (``lem:gradient_approximation`` (b)).

    Attributes
    ----------
    kappas : tuple of int
    r : float
        Control range of the projection (default: the diameter, so no truncation of ``K``).
    errors : ndarray, shape (n, len(kappas)) or (len(agents), len(kappas))
        ``||h_i(K) - [P_{M^r} grad C(K)]_i||_F``.
    max_error : tuple of float
        ``max_i`` per ``kappa`` (over ``agents`` when given).
    relative : tuple of float or None
        ``max_error / ||P_{M^r} grad C(K)||_F`` (``None`` at a stationary ``K`` such as ``K*``,
        where ``||grad C(K)|| <= 1e-9 max(1, C(K))`` and the ratio is meaningless).
    C, rho : float or None
        Envelope ``max_error(kappa) <= C rho^(kappa + 1)`` over the ``kappa`` with a positive error.
    truncation : str
    agents : tuple of int or None
        The agents measured (``None``: all).
    """

    kappas: tuple[int, ...]
    r: float
    errors: np.ndarray
    max_error: tuple[float, ...]
    relative: tuple[float, ...]
    C: float
    rho: float | None
    truncation: str
    agents: tuple[int, ...] | None = None

    def to_dict(self) -> dict:
        d = {"kappas": list(self.kappas), "r": self.r, "max_error": list(self.max_error),
             "relative": list(self.relative), "C": self.C, "rho": self.rho, "truncation": self.truncation}
        if self.agents is not None:
            d["agents"] = list(self.agents)
            d["agents_note"] = (f"errors of {len(self.agents)} representative agents only: max_error is a lower "
                                "bound of the maximum over all agents")
        return _json(d)


def gradient_error_profile(system: Any, K: Any, *, kappas: Sequence[int] | None = None,
                           r: float | None = None, agents: Sequence[int] | None = None,
                           evaluation: Any = None) -> GradientErrorProfile:
    """``||h_i(K) - grad_{K_i} C(K)||_F`` for each agent and ``kappa`` (default ``0..d_max``).

    Uses :func:`netlqr_theory.localized.localized_gradient_errors` with the
    truncation stated in :data:`TRUNCATION`; the error vanishes once ``kappa``
    reaches the diameter.  With ``agents``, only those agents' errors are
    computed, each from the value matrix of the costs outside (or inside)
    ``N_i^kappa`` (:func:`_agent_gradient_errors`: ``O(|N| n^2)`` per agent on a
    symmetric closed loop instead of ``O(n^3)`` for all agents at once).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("cycle", n=9)
    >>> p = gradient_error_profile(s, s.K0)
    >>> p.kappas[-1], p.max_error[-1] < 1e-12, p.max_error[0] > 1e-6
    (4, True, True)
    >>> q = gradient_error_profile(s, s.K0, agents=[0, 4])
    >>> bool(np.allclose(q.errors, p.errors[[0, 4]], rtol=1e-9, atol=1e-12))
    True
    """
    from . import localized
    from .lqr import evaluate

    K = _K(system, K)
    ev = _evaluation(system, K, evaluation)
    g = system.graph
    dmax = _dmax(g)
    kap = _kappa_list(kappas, range(dmax + 1))
    rr = float(dmax) if r is None else float(r)
    pg = system.project(ev.gradient, rr)
    ref = float(np.linalg.norm(pg))
    ags = None if agents is None else tuple(sorted({_int(a, "agents") for a in agents}))
    if ags is not None and any(a >= g.n for a in ags):
        raise InputError(f"agents must be in 0..{g.n - 1}, got {list(ags)}", culprit="agents")
    if ags is None:
        errs = np.zeros((g.n, len(kap)))
        for c, k in enumerate(kap):
            errs[:, c] = localized.localized_gradient_errors(system, K, k, rr)
    else:
        errs = _agent_gradient_errors(system, K, ev, ags, kap, rr)
    mx = tuple(float(v) for v in errs.max(axis=0)) if errs.size else tuple(0.0 for _ in kap)
    stationary = not ref > 1e-9 * max(1.0, abs(ev.cost))
    rel = tuple(None if stationary else v / ref for v in mx)
    # only errors well above rounding are fitted
    floor = NOISE_FLOOR * max(max(mx, default=0.0), ref)
    keep = [(k, e) for k, e in zip(kap, mx) if e > floor]
    if keep:
        C, rho, _ = envelope_fit([k + 1.0 for k, _ in keep], [e for _, e in keep])
    else:
        C, rho = 0.0, None
    errs.setflags(write=False)
    return GradientErrorProfile(kap, rr, errs, mx, rel, float(C), rho, TRUNCATION, ags)


def _agent_gradient_errors(system: Any, K: np.ndarray, ev: Any, agents: Sequence[int], kappas: Sequence[int],
                           r: float) -> np.ndarray:
    """``||h_i(K) - [P_{M^r} grad C(K)]_i||_F`` for the given agents only (derived here).

    With ``S = N_i^kappa``, ``P^S`` the value matrix of ``sum_{j in S} (Q_j + K^T R_j K)`` and
    ``n P_K = P^S + P^{S^c}``, the localized gradient of :data:`TRUNCATION` differs from the exact one
    by ``h_i - grad_i = (2/n) [B^T P^{S^c} A_K Xi_K]_i`` (the ``R K Xi_K`` terms agree), so each
    error needs one row block of ``P^{S^c}`` -- or of ``n P_K - P^S`` when ``S`` is the smaller
    set.  On a symmetric closed loop ``A_K = V diag(lambda) V^T`` (the eigh solver),
    ``P^S = V ((V^T C_S V) / (1 - lambda_a lambda_b)) V^T`` with ``V^T C_S V`` of rank the support
    of ``C_S``; otherwise ``P^S`` is one Lyapunov solve.
    """
    n = system.n
    part = system.partition
    solver = _closed_loop_solver(system, K)
    eig = _eigh_solver(solver)
    F = np.asarray(ev.closed_loop, float)
    FXi = sparse_operand(F, min_n=0) @ np.asarray(ev.Xi, float)
    Bs = sparse_operand(system.B, min_n=0)
    P = np.asarray(ev.P, float)
    if eig:
        V = solver.V
        VtFXi = V.T @ FXi
        BtV = np.asarray(Bs.T @ V)
    mask = system.mask(r)
    parts = [_local_cost_parts(system, j) for j in range(n)]
    within = system.graph.within
    errs = np.zeros((len(agents), len(kappas)))
    for a, i in enumerate(agents):
        ui = part.u_index([i])
        bi = np.asarray(Bs[:, ui].todense()) if hasattr(Bs, "todense") else Bs[:, ui]
        full_row = None
        for c, k in enumerate(kappas):
            near = within(k)[i]
            inside = np.flatnonzero(near)
            outside = np.flatnonzero(~near)
            if outside.size == 0:
                continue                                   # h_i is the exact gradient
            use = outside if outside.size <= inside.size else inside
            xs = np.unique(np.concatenate([parts[j][0] for j in use]))
            us = np.unique(np.concatenate([parts[j][2] for j in use]))
            Qs = np.zeros((xs.size, xs.size))
            Rs = np.zeros((us.size, us.size))
            for j in use:
                px = np.searchsorted(xs, parts[j][0])
                pu = np.searchsorted(us, parts[j][2])
                Qs[np.ix_(px, px)] += parts[j][1]
                Rs[np.ix_(pu, pu)] += parts[j][3]
            if eig:
                Vx = V[xs]
                KV = K[us] @ V
                Ct = Vx.T @ (Qs @ Vx) + KV.T @ (Rs @ KV)
                Y = solver.divide(0.5 * (Ct + Ct.T))
                row = (BtV[ui] @ Y) @ VtFXi                # [B^T P^use A_K Xi]_i
            else:
                C = np.zeros((system.d_x, system.d_x))
                C[np.ix_(xs, xs)] += Qs
                C += K[us].T @ Rs @ K[us]
                Puse = solver.solve_left(0.5 * (C + C.T))
                row = bi.T @ (Puse @ FXi)
            if use is inside:
                if full_row is None:
                    full_row = n * ((bi.T @ P) @ FXi)
                row = full_row - row
            d = (2.0 / n) * row * mask[ui]
            errs[a, c] = float(np.linalg.norm(d))
    return errs


# ================================================================ controllers
@dataclass(frozen=True)
class ControllerDecay:
    """Every decay check of one controller (:func:`analyze_controller`).

    Attributes
    ----------
    name : str
    spectral_radius : float
    stabilizing : bool
    lemma1 : Lemma1Check
    lemma2 : Lemma2Check
    ed : EDMeasurement or None
    gradient_error : GradientErrorProfile or None
    sed : dict
        name -> :class:`netlqr_theory.sed.SEDFit` (``A``, ``A_minus_BK``, ``K``, ``P_K``, ``Xi_K``,
        ``grad_C``) and ``powers``: ``t -> SEDFit`` of ``(A - BK)^t``.
    statements : dict
        ``"lemma1"`` / ``"lemma2"`` -> verdict of the implication on this instance (see
        :func:`analyze_controller`).
    seconds : float
    """

    name: str
    spectral_radius: float
    stabilizing: bool
    lemma1: Lemma1Check
    lemma2: Lemma2Check
    ed: EDMeasurement | None
    gradient_error: GradientErrorProfile | None
    sed: dict
    statements: dict
    seconds: float = 0.0

    def to_dict(self) -> dict:
        sed = {k: v.as_dict() for k, v in self.sed.items() if isinstance(v, SEDFit)}
        if "powers" in self.sed:
            sed["powers"] = [{"t": t, **f.as_dict()} for t, f in sorted(self.sed["powers"].items())]
        return _json({"spectral_radius": self.spectral_radius, "stabilizing": self.stabilizing,
                      "lemma1": {**self.lemma1.to_dict(), "statement": self.statements.get("lemma1")},
                      "lemma2": {**self.lemma2.to_dict(), "statement": self.statements.get("lemma2"),
                                 "statement_tightest": self.statements.get("lemma2_tightest")},
                      "ed": None if self.ed is None else self.ed.to_dict(),
                      "gradient_error": None if self.gradient_error is None else self.gradient_error.to_dict(),
                      "sed": sed})


def _statement(hyp: str, hyp_rho: float | None, ed: EDMeasurement | None) -> dict:
    """The implication "hypotheses => ED with rate rho" on one instance.

    ``vacuous`` when the hypotheses fail; with hypotheses holding, ``holds`` when
    the measured envelope rate is at most the promised ``rho`` and
    ``inconclusive`` otherwise (the lemma's constant ``C_{Q_K^i}`` is in the
    unavailable supplementary, and on one finite instance any rate can be met
    by a large enough ``C``).
    """
    if hyp == "violated":
        return {"verdict": "vacuous", "note": "hypotheses violated: the lemma says nothing here"}
    if hyp != "holds":
        return {"verdict": "inconclusive", "note": "hypotheses undecided"}
    if ed is None:
        return {"verdict": "inconclusive", "note": "ED not measured (K not stabilizing)"}
    if ed.rho is None or (hyp_rho is not None and ed.rho <= hyp_rho):
        return {"verdict": "holds", "promised_rho": hyp_rho, "measured_rho": ed.rho,
                "C_at_promised_rho": None if hyp_rho is None or not 0 < hyp_rho < 1 else ed.C_at(hyp_rho)}
    return {"verdict": "inconclusive", "promised_rho": hyp_rho, "measured_rho": ed.rho,
            "note": "measured decay slower than promised; C_{Q_K^i} is not stated, so no contradiction is proved"}


def analyze_controller(system: Any, K: Any, name: str = "K", *, t_max: int = 20,
                       lemma1_kappas: Sequence[int] | None = None, ed_kappas: Sequence[int] | None = None,
                       ed_agents: Sequence[int] | None = None, gradient_kappas: Sequence[int] | None = None,
                       powers: Sequence[int] = (1, 2, 5, 10), certify: bool = True, certified: Any = None,
                       walk_t_max: int = 20, lemma1_reading: str = "exact", gradient_agents: Sequence[int] | None = None,
                       progress: Any = None) -> ControllerDecay:
    """All decay checks of one controller.

    Lemma 1 and Lemma 2 need no stability; the ED measurement, the gradient
    error and the SED fits of ``P_K``, ``Xi_K``, ``grad C`` need a stabilizing
    ``K`` (``None`` otherwise).  ``statements`` records the implication of each
    lemma on this instance (:func:`_statement`).  ``gradient_agents`` restricts
    the gradient errors to those agents (default: all); ``progress(message)``
    is called before each check.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=6)
    >>> a = analyze_controller(s, s.K0, "K0", t_max=5)
    >>> a.lemma1.verdict, a.statements["lemma1"]["verdict"], a.ed.rho < 1
    ('violated', 'vacuous', True)
    """
    from .lqr import closed_loop, evaluate, spectral_radius

    t0 = time.perf_counter()
    K = _K(system, K)
    try:                        # the evaluation decides stability and gives rho without a separate eigvals
        ev = evaluate(system, K)
        rho_cl = float(ev.spectral_radius)
    except UnstableControllerError:
        ev = None
        rho_cl = spectral_radius(closed_loop(system, K))
    stable = ev is not None and rho_cl < 1
    # one pass over the powers of A - B K serves Lemma 1 and the SED fits of the powers
    keep = {int(t) for t in powers or ()}
    kept: dict[int, tuple] = {}

    def _powers():
        for t, M, E in closed_loop_powers(system.A, system.B, K, t_max, error_bounds=certify):
            if t in keep:
                kept[t] = (M, E)
            yield t, M, E

    say = progress or (lambda m: None)
    say(f"{name}: Lemma 1 (powers t = 1..{t_max})")
    l1 = lemma1_check(system, K, t_max=t_max, kappas=lemma1_kappas, certify=certify, reading=lemma1_reading,
                      powers=_powers())
    say(f"{name}: Lemma 2 (walk counts)")
    l2 = lemma2_check(system, K, t_max=walk_t_max)
    ed = ge = None
    sed: dict = {}
    if stable:
        say(f"{name}: exponential decay of Q_K^i")
        ed = measure_ed(system, K, kappas=ed_kappas, agents=ed_agents,
                        progress=lambda m: say(f"{name}: {m}"), evaluation=ev)
        say(f"{name}: localized gradient errors")
        ge = gradient_error_profile(system, K, kappas=gradient_kappas, agents=gradient_agents, evaluation=ev)
        say(f"{name}: SED fits")
        sed = dict(controller_sed(system, K, evaluation=ev, certified=certified, certify=certify))
    if powers:
        sed["powers"] = power_sed(system, K, powers, certify=certify, powers=kept)
    l1_rho = l1.rho if (l1.rho is not None and l1.rho < 1) else None
    statements = {"lemma1": _statement(l1.verdict, l1_rho, ed), "lemma2": _statement(l2.verdict, l2.rho, ed),
                  "lemma2_tightest": _statement(l2.verdict_tightest, l2.rho_tightest, ed)}
    return ControllerDecay(name, float(rho_cl), bool(stable), l1, l2, ed, ge, sed, statements,
                           time.perf_counter() - t0)


def decay_controllers(system: Any, *, optimal: Any = None, extra: Mapping[str, Any] | None = None,
                      sdp: Any = False) -> dict[str, np.ndarray]:
    """The controllers to analyse: ``K0`` (if stabilizing), ``K_star`` (DARE), ``K_sdp`` and any ``extra``
    name -> K (for example iterates of the algorithm).

    ``sdp``: False (no SDP), True (solve with :func:`netlqr_theory.sdp.sdp_controller`) or an existing
    ``SdpResult``; ``K_sdp`` is included only for a solved SDP with a stabilizing controller.

    >>> from netlqr_theory.examples import paper_system
    >>> sorted(decay_controllers(paper_system("line", n=5)))
    ['K0', 'K_star']
    """
    from .lqr import closed_loop, optimal_controller, spectral_radius

    out: dict[str, np.ndarray] = {}
    if spectral_radius(closed_loop(system, system.K0)) < 1:
        out["K0"] = np.asarray(system.K0, float)
    opt = optimal if optimal is not None else optimal_controller(system)
    out["K_star"] = np.asarray(opt.K, float)
    if sdp:
        Ks = _sdp_controller(system, None if sdp is True else sdp)
        if Ks is not None:
            out["K_sdp"] = Ks
    for k, v in (extra or {}).items():
        out[str(k)] = _K(system, v)
    return out


def _sdp_controller(system: Any, result: Any = None) -> np.ndarray | None:
    """``K_sdp`` of :func:`netlqr_theory.sdp.sdp_controller` (optional: ``None`` when the module is missing,
    the solve fails or ``K_sdp`` does not stabilize).  ``result`` reuses an existing ``SdpResult``."""
    if result is None:
        try:
            from .sdp import sdp_controller
        except ImportError:
            return None
        try:
            result = sdp_controller(system)
        except Exception:          # a failed solve is reported by the sdp section; here it is just absent
            return None
    if not getattr(result, "solved", False) or getattr(result, "K", None) is None:
        return None
    return np.asarray(result.K, float)


# ============================================================ report section
#: Default ranges of the ``decay`` section (kept small enough for ``verify`` on the 11x11 grid).
#: Above this many coordinates (``d_x + d_u``) the decay section measures the localized gradient
#: errors of the representative agents only (the ED measurement always uses them).
LARGE_SYSTEM = 1000

SECTION_DEFAULTS = {"t_max": 20, "walk_t_max": 20, "ed_agents": 6, "powers": (1, 2, 5, 10),
                    "gradient_kappas": (0, 1, 2, 3, 5, 10, 20)}


def report_section(ctx: Any) -> dict:
    """The ``decay`` section of ``netlqr verify``: every check for ``K0``, ``K_star``, ``K_sdp`` (with
    ``--sdp``; reuses ``ctx.cache["sdp_result"]`` when a section stored one) and extra controllers from
    ``ctx.cache["controllers"]`` (name -> K, for example iterates of the algorithm).

    Keys: ``settings`` (ranges used), ``controllers.<name>.lemma1.verdict`` / ``.witness``,
    ``controllers.<name>.lemma2.walks.verdict``, ``controllers.<name>.lemma2.interaction.verdict`` /
    ``.value``, ``controllers.<name>.ed.rho``, ``controllers.<name>.sed.K.c`` / ``.gamma``, and more
    (see :meth:`ControllerDecay.to_dict`).
    """
    system = ctx.system
    opts = dict(SECTION_DEFAULTS)
    opts.update({k: v for k, v in (ctx.options or {}).get("decay", {}).items()} if isinstance(
        (ctx.options or {}).get("decay"), dict) else {})
    g = system.graph
    dmax = _dmax(g)
    agents = representative_agents(g, int(opts["ed_agents"]))
    large = system.d_x + system.d_u > LARGE_SYSTEM
    grad_agents = agents if large else None
    gk = tuple(sorted({k for k in opts["gradient_kappas"] if k <= dmax} | {dmax}))
    extra = ctx.cache.get("controllers") if isinstance(ctx.cache.get("controllers"), dict) else None
    want_sdp = bool((ctx.options or {}).get("sdp"))
    sdp_arg = (ctx.cache.get("sdp_result") or True) if want_sdp else False
    ctrls = decay_controllers(system, optimal=ctx.optimal, extra=extra, sdp=sdp_arg)
    certified = {}
    out: dict = {"settings": {
        "lemma1": {"t_range": [1, int(opts["t_max"])], "kappa_range": [0, max(dmax - 1, 0)],
                   "reading": "exact (dist(i,j) = kappa, dist(i',j) = kappa + 1)"},
        "lemma2": {"t_range": [0, int(opts["walk_t_max"])], "kappa_range": [0, min(20, dmax)],
                   "pairs": "dist==kappa"},
        "ed": {"agents": list(agents), "kappa_range": [0, max(dmax - 1, 0)], "normalization": NORMALIZATION},
        "gradient_error": {"kappas": list(gk), "r": dmax, "truncation": TRUNCATION,
                           "agents": "all" if grad_agents is None else list(grad_agents)},
        "sed_powers": list(opts["powers"]),
        "certified": bool(ctx.certify)},
        "controllers": {}}
    for name, K in ctrls.items():
        ctx.progress(f"decay: {name}")
        cert = _certified_evaluation(ctx, name, K) if ctx.certify else None
        a = analyze_controller(system, K, name, t_max=int(opts["t_max"]), ed_agents=agents, gradient_kappas=gk,
                               powers=tuple(opts["powers"]), certify=bool(ctx.certify), certified=cert,
                               walk_t_max=int(opts["walk_t_max"]), gradient_agents=grad_agents,
                               progress=lambda m: ctx.progress(f"decay: {m}"))
        out["controllers"][name] = a.to_dict()
        certified[name] = cert is not None
    out["settings"]["certified_P_Xi_grad"] = certified
    if "K0" not in ctrls:
        out["notes"] = ["K0 does not stabilize: omitted"]
    return _json(out)


def _certified_evaluation(ctx: Any, name: str, K: np.ndarray) -> Any:
    """The certified evaluation of ``K``, shared with other sections (:meth:`VerifyContext.certified_evaluation`)."""
    return ctx.certified_evaluation(name, K)


# ========================================================== generated docs
def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not np.isfinite(v):
            return "inf"
        return f"{v:.{digits}g}"
    return str(v)


def _witness_text(w: dict | None) -> str:
    if not w:
        return "-"
    keys = [k for k in ("t", "kappa", "j", "i", "i_prime", "count", "bound", "norm_i", "norm_i_prime")
            if k in w]
    text = ", ".join(f"{k}={_fmt(w[k])}" for k in keys)
    if w.get("norm_i_at_rounding_level"):
        text += " (norm_i at rounding level: a structural zero of the exact controller, violated all the same)"
    return text


def docs_markdown(system: Any, *, command: str, analyses: Mapping[str, ControllerDecay] | None = None,
                  **kwargs: Any) -> str:
    """The markdown table of every condition's verdict, value and witness for one system."""
    from . import __version__

    ctrls = decay_controllers(system)
    if analyses is None:
        analyses = {}
        for k, K in ctrls.items():
            try:
                from .certify.evaluation import certified_evaluation

                cert = certified_evaluation(system, K)
            except Exception:        # uncertified fits are labelled as such in the table
                cert = None
            analyses[k] = analyze_controller(system, K, k, certified=cert, **kwargs)
    g = system.graph
    lines = [f"# Decay conditions: {system.name or g.describe()} ({g.describe()}, {g.n} agents, diameter "
             f"{_dmax(g)})", "",
             f"Generated by `{command}` (netlqr-theory {__version__}); do not edit by hand.", "",
             "Verdicts: holds / violated / vacuous (hypotheses fail, the statement says nothing) / inconclusive.",
             "Definitions and readings: `docs/theory/exponential_decay.md`.", ""]
    for name, a in analyses.items():
        l1, l2 = a.lemma1, a.lemma2
        lines += [f"## {name}", "", f"rho(A - BK) = {_fmt(a.spectral_radius, 6)}, K in M^{control_range(system, ctrls[name]) if name in ctrls else '?'}, "
                  f"computed in {a.seconds:.1f} s.", "",
                  "| condition | reading / constants | verdict | value | margin | witness |", "|---|---|---|---|---|---|"]
        lines.append(f"| lem:conditionsForLQR1 ratio | {l1.reading}, t = 1..{l1.t_max}, kappa = "
                     f"{min(l1.kappas) if l1.kappas else '-'}..{max(l1.kappas) if l1.kappas else '-'} | {l1.verdict} | "
                     f"rho needed = {'inf' if l1.rho is None else _fmt(l1.rho)} | "
                     f"{'-inf' if l1.rho is None else _fmt(1 - l1.rho)} | "
                     f"{_witness_text(l1.witness or l1.worst)} |")
        for label, c in (("lem:conditionsForLQR2 walks (table)", l2.walks),
                         ("lem:conditionsForLQR2 walks (tightest found)", l2.walks_tightest),
                         ("lem:conditionsForLQR2 interaction (table D)", l2.interaction),
                         ("lem:conditionsForLQR2 interaction (tightest D)", l2.interaction_tightest)):
            cons = c.constants
            ctext = ", ".join(f"{k}={_fmt(cons[k])}" for k in ("C", "D", "rho", "overline_A_minus_BK") if k in cons)
            lines.append(f"| {label} | r = {l2.r}; {ctext} | {c.verdict} | {_fmt(c.value)} | {_fmt(c.margin)} | "
                         f"{_witness_text(c.witness) if c.verdict != 'holds' or 'walks' in label else '-'} |")
        for rname, rd in l2.readings.items():
            for part in ("walks", "interaction"):
                c = rd[part]
                lines.append(f"| lem:conditionsForLQR2 {part} (table, reading {rname!r}) | r = {l2.r} | "
                             f"{c['verdict']} | {_fmt(c['value'])} | {_fmt(c['margin'])} | "
                             f"{_witness_text(c.get('witness'))} |")
        for lem, label in (("lemma1", "lem:conditionsForLQR1"), ("lemma2", "lem:conditionsForLQR2 (table)"),
                           ("lemma2_tightest", "lem:conditionsForLQR2 (tightest)")):
            st = a.statements[lem]
            lines.append(f"| {label} statement "
                         f"(hypotheses => ED) | promised rho = {_fmt(st.get('promised_rho'))} | {st['verdict']} | "
                         f"measured rho = {_fmt(st.get('measured_rho'))} | - | {st.get('note', '-')} |")
        if a.ed is not None:
            lines.append(f"| ED measured (def: Exponential Decay Property) | eps_i(kappa), {len(a.ed.agents)} agents, "
                         f"kappa = {min(a.ed.kappas)}..{max(a.ed.kappas)} | fit | C = {_fmt(a.ed.C)}, rho = "
                         f"{_fmt(a.ed.rho)} | - | per-hop rho = {_fmt(a.ed.rho_step)} |")
        if a.gradient_error is not None:
            ge = a.gradient_error
            lines.append(f"| gradient error (lem:gradient_approximation) | r = {_fmt(ge.r)} | fit | C = {_fmt(ge.C)}, "
                         f"rho = {_fmt(ge.rho)} | - | - |")
        lines.append("")
        if a.ed is not None:
            lines += ["ED: `max_i eps_i(kappa)` by kappa:", "",
                      "| kappa | " + " | ".join(str(k) for k in a.ed.kappas) + " |",
                      "|---|" + "---|" * len(a.ed.kappas),
                      "| eps | " + " | ".join(_fmt(v, 3) for v in a.ed.max_epsilon) + " |", ""]
        if a.gradient_error is not None:
            ge = a.gradient_error
            lines += ["Localized gradient error `max_i ||h_i - [grad C]_i||_F` (relative to `||grad C||_F`):", "",
                      "| kappa | " + " | ".join(str(k) for k in ge.kappas) + " |",
                      "|---|" + "---|" * len(ge.kappas),
                      "| error | " + " | ".join(_fmt(v, 3) for v in ge.max_error) + " |",
                      "| relative | " + " | ".join(_fmt(v, 3) for v in ge.relative) + " |", ""]
        rows = [(k, f) for k, f in a.sed.items() if isinstance(f, SEDFit)]
        rows += [(f"(A - BK)^{t}", f) for t, f in sorted(a.sed.get("powers", {}).items())]
        lines += ["SED fits (`||[X]_ij|| <= c gamma^dist(i,j)`; c_upper rigorous where given):", "",
                  "| matrix | c | gamma | c_upper | note |", "|---|---|---|---|---|"]
        for k, f in rows:
            lines.append(f"| {k} | {_fmt(f.c)} | {_fmt(f.gamma)} | {_fmt(f.c_upper)} | {f.note or ''} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def write_docs(directory: str, kinds: Sequence[str] = ("line", "cycle", "tree", "grid"), *,
               progress: Any = None) -> list[str]:
    """Regenerate ``<directory>/<kind>.md`` for the paper systems (all agents measured for ED).

    Returns the paths written.
    """
    from .examples import paper_system

    os.makedirs(directory, exist_ok=True)
    paths = []
    for kind in kinds:
        s = paper_system(kind)
        if progress:
            progress(f"{kind} ...")
        text = docs_markdown(s, command=f"python -m netlqr_theory.decay --docs {directory}")
        p = os.path.join(directory, f"{kind}.md")
        with open(p, "w") as fh:
            fh.write(text)
        paths.append(p)
    return paths


def _main(argv: Sequence[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m netlqr_theory.decay",
                                description="regenerate docs/decay/<family>.md")
    p.add_argument("--docs", metavar="DIR", required=True)
    p.add_argument("--kinds", default="line,cycle,tree,grid")
    args = p.parse_args(argv)
    for path in write_docs(args.docs, [k.strip() for k in args.kinds.split(",") if k.strip()],
                           progress=lambda m: sys.stderr.write(m + "\n")):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
