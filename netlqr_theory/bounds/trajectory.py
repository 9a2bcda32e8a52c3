"""The theorem's hypotheses along a run: every iterate, not only ``K(0)``.

``theorem:main theorem`` assumes ``condition:stepsizecondition`` and
``condition:kappa low limit`` *at every iterate* ``K(t)`` of Algorithm 1 (the
proof applies ``corollary: large enough kappa`` and ``corollary: Kbf''
stabilizing`` at ``K = K(t)`` for ``t = 0, ..., T - 1``).  :func:`check_trajectory`
evaluates both, and stability, at every iterate of a run:

* the step-size condition under the readings ``as_printed`` and ``derived`` of
  :func:`~netlqr_theory.bounds.theorem_constants` (the same numbers: the
  constants are computed by that function at each iterate, with the scalars of
  :mod:`~netlqr_theory.bounds.primitives` recomputed only where they depend on ``K``);
* the lower limit on ``kappa`` (``condition:kappa low limit`` as printed, which
  equals the limit derived from ``varpi_0 > 0``);
* ``rho(A - B K(t)) < 1``.

The lower limit grows without bound as the projected gradient vanishes
(derived here, ``docs/theory/uniform_constants.md``).  With
``g = P_{M^r}(grad C(K))``,

    kappa_min(K) = [log(2 sqrt(d) C(K) E(C(K)) C sum_i L_i / sigma_1(Q)) - 2 log ||g||_F] / (-log rho) - 1,

and on the sub-level set ``C(K) <= C(K0)`` the first logarithm is bounded
above (``E`` is increasing in ``C``), so ``kappa_min -> +inf`` like
``2 log(1/||g||_F) / (-log rho)`` along any run that converges to a stationary
point of ``C`` on ``M^r``: for a fixed ``kappa`` the hypothesis fails at some
finite iterate of every such run, and with it the derived descent term
(``varpi_0 > 0`` is the same inequality).  :attr:`TrajectoryCheck.growth`
says where this happens on the run at hand.

Numbers are floating point, uncertified, unless ``certify=True`` (each iterate's
scalars enclosed by :mod:`netlqr_theory.certify`; the ED inputs are then taken
as exact).  Every verdict is conditional on the ED constants given (their
``source`` is recorded): a constant fitted at one controller is a lower bound on
the uniform constant the theorem needs (:mod:`~netlqr_theory.bounds.uniform`).

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory.algorithm import run_algorithm
>>> from netlqr_theory.bounds.ed import ed_constants
>>> sys = paper_system("line", n=5, sigma0=0.2)
>>> run = run_algorithm(sys, kappa=2, r=2, eta=1e-3, T=4, keep_every=1, step_size_check=None)
>>> tr = check_trajectory(sys, run.snapshots, kappa=2, r=2, eta=1e-3, ed=ed_constants(sys, r=2))
>>> tr.iterates_checked, tr.status
(5, 'violated')
>>> d = tr.to_dict()
>>> d["first_failure"]["iterate"], d["kappa_lower_limit"]["min"] <= d["kappa_lower_limit"]["last"]
(0, True)
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .. import lqr
from ..certify.enclosure import Enclosure
from ..errors import InputError, UnstableControllerError
from ..serialize import json_number, jsonable
from ..system import NetworkedSystem
from ..validate import check_real, options_of
from .constants import TERMS, StepSize, TheoremConstants, TheoremOptions, theorem_constants
from .ed import EDConstants, ed_constants
from .primitives import UNCERTIFIED, Primitives, check_range, controller, primitives
from .trajectory_records import TrajectoryRecorder, fast_primitives

#: The step-size readings evaluated at every iterate (``derived_oracle`` needs a localized gradient per iterate).
TRAJECTORY_READINGS = ("as_printed", "derived")
#: The conditions checked at every iterate, in the order they are reported at one iterate.
CONDITIONS = ("stability", "step_size", "kappa_lower_limit")
#: Labels of the paper statements each condition comes from.
CONDITION_LABELS = {"stability": "theorem:main theorem (K(t) stabilizing)",
                    "step_size": "condition:stepsizecondition",
                    "kappa_lower_limit": "condition:kappa low limit"}


# ---------------------------------------------------------------- results
@dataclass(frozen=True)
class Failure:
    """The first iterate at which one hypothesis fails.

    Attributes
    ----------
    iterate : int
        ``t`` of ``K(t)``.
    condition : str
        One of :data:`CONDITIONS`.
    value : float
        The quantity the condition constrains (``eta``, ``kappa`` or ``rho(A - B K)``).
    bound : float
        What it is compared with (the step-size bound, the kappa lower limit, 1).
    reading : str
    reason : str
        One sentence naming the binding quantity.
    vacuous : bool
        ``True`` when *no* value satisfies the condition there (a step-size term
        ``<= 0``, or an infinite kappa limit): the theorem says nothing at that iterate.
    certified : bool
        Whether the failure is decided on certified enclosures.
    """

    iterate: int
    condition: str
    value: float
    bound: float
    reading: str
    reason: str
    vacuous: bool = False
    certified: bool = False

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"iterate": int(self.iterate), "condition": self.condition,
                               "value": json_number(self.value), "bound": json_number(self.bound),
                               "reading": self.reading, "reason": self.reason, "vacuous": bool(self.vacuous),
                               "certified": bool(self.certified)}
        notes = [f"{k} is {_word(v)} (stored as null)" for k, v in (("value", self.value), ("bound", self.bound))
                 if not math.isfinite(v)]
        if notes:
            out["note"] = "; ".join(notes)
        return out


@dataclass(frozen=True, eq=False)
class TrajectoryCheck:
    """The theorem's hypotheses at every iterate of a run (see the module docstring).

    Attributes
    ----------
    iterates_checked : int
        Number of iterates evaluated (up to and including the first unstable one).
    t : ndarray of int
        The iteration numbers ``t`` of the iterates checked.
    kappa, r, eta : float
    reading : str
        The reading that decides :attr:`first_failure` and :attr:`status`.
    step_size : dict reading -> tuple of StepSize
        ``condition:stepsizecondition`` at each stable iterate.
    kappa_lower_limit : tuple of Enclosure
        ``condition:kappa low limit`` at each stable iterate.
    spectral_radius, cost, gradient_norm : ndarray
        ``rho(A - B K(t))`` (from the run's records when an ``AlgorithmRun`` is
        given, else where the evaluation has it for free, else ``nan``: stability
        itself is proved by the Lyapunov solve), ``C(K(t))`` and
        ``||P_{M^r} grad C(K(t))||_F`` (``nan`` for an unstable iterate).
    first_failure : Failure or None
        Under :attr:`reading`: the first iterate where some condition fails.
    failures_at_first : tuple of Failure
        Every condition failing at that iterate.
    first_failures : dict
        ``(condition, reading) -> Failure or None``, every combination.
    status, reason : str
        ``holds`` / ``violated`` / ``vacuous`` / ``inconclusive`` with a one-line reason.
    growth : dict
        Where the kappa lower limit grows and from which iterate it exceeds ``kappa``.
    certified : bool
    ed_source : str
    notes : tuple of str
    evaluated : ndarray of int
        The ``t`` at which the constants were evaluated (:attr:`step_size` and
        :attr:`kappa_lower_limit` are aligned with it): every stable iterate, except
        that with infinite ED inputs (``sigma0 = 0``) only ``K(0)`` is, the conditions
        being vacuous at every ``K`` (the other iterates are checked for stability).
    """

    iterates_checked: int
    t: np.ndarray
    kappa: float
    r: float
    eta: float
    reading: str
    step_size: dict
    kappa_lower_limit: tuple
    spectral_radius: np.ndarray
    cost: np.ndarray
    gradient_norm: np.ndarray
    first_failure: Failure | None
    failures_at_first: tuple
    first_failures: dict
    status: str
    reason: str
    growth: dict
    certified: bool
    ed_source: str
    notes: tuple = field(default_factory=tuple)
    evaluated: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    def __repr__(self) -> str:
        ff = "none" if self.first_failure is None else (
            f"{self.first_failure.condition} at t={self.first_failure.iterate}")
        kl = self.kappa_limits()
        rng = f"[{np.nanmin(kl):.4g}, {np.nanmax(kl):.4g}]" if kl.size and np.isfinite(kl).any() else (
            "inf" if kl.size and np.isinf(kl).all() else "n/a")
        return (f"TrajectoryCheck(iterates={self.iterates_checked}, status={self.status!r}, "
                f"first_failure={ff}, kappa={self.kappa:g}, kappa_lower_limit={rng}, eta={self.eta:g})")

    # ------------------------------------------------------------ arrays
    def bounds(self, reading: str | None = None) -> np.ndarray:
        """The step-size bound (minimum of the six terms) at each stable iterate under ``reading``."""
        return np.array([s.value.value for s in self.step_size[reading or self.reading]], float)

    def kappa_limits(self) -> np.ndarray:
        """The kappa lower limit at each stable iterate."""
        return np.array([k.value for k in self.kappa_lower_limit], float)

    # -------------------------------------------------------------- JSON
    def to_dict(self, *, per_iterate: bool = False) -> dict:
        """Plain JSON: ``iterates_checked``, ``first_failure``, ``kappa_lower_limit`` ``{min, max, last}``,
        ``step_size`` per reading ``{min, max, last, binding_last, ...}``, ``growth``, ``status``, ``reason``,
        ``certified``; infinite values are ``null`` with a note.  ``per_iterate=True`` adds the arrays."""
        out: dict[str, Any] = {
            "iterates_checked": int(self.iterates_checked),
            "constants_evaluated_at": int(self.evaluated.size),
            "first_failure": None if self.first_failure is None else self.first_failure.to_dict(),
            "failures_at_first": [f.to_dict() for f in self.failures_at_first],
            "kappa_lower_limit": _summary(self.kappa_limits(), "condition:kappa low limit as printed "
                                          "(= the limit derived from varpi_0 > 0)"),
            "status": self.status,
            "reason": self.reason,
            "reading": self.reading,
            "settings": {"kappa": json_number(self.kappa), "r": json_number(self.r), "eta": self.eta,
                         "iterates": [int(self.t[0]), int(self.t[-1])] if self.t.size else []},
            "ed_source": self.ed_source,
        }
        if self.evaluated.size < self.iterates_checked:
            extra = (f"evaluated at {self.evaluated.size} of the {self.iterates_checked} iterates: the ED inputs are "
                     "infinite, so the limit is +inf and the step-size condition vacuous at every K")
            kl = out["kappa_lower_limit"]
            kl["note"] = f"{kl['note']}; {extra}" if kl.get("note") else extra
        ss: dict[str, Any] = {}
        for rd, steps in self.step_size.items():
            vals = np.array([s.value.value for s in steps], float)
            d = _summary(vals, "min of the six terms of condition:stepsizecondition")
            d["binding_last"] = steps[-1].binding if steps else None
            d["status_counts"] = {k: int(sum(s.status == k for s in steps)) for k in ("ok", "vacuous", "undefined")}
            bind: dict[str, int] = {}
            for s in steps:
                if s.binding is not None:
                    bind[s.binding] = bind.get(s.binding, 0) + 1
            d["binding_counts"] = bind
            terms: dict[str, Any] = {}
            for name in TERMS:
                tv = np.array([s.terms[name].value for s in steps], float)
                terms[name] = _summary(tv, None)
            d["terms"] = terms
            ff = self.first_failures.get(("step_size", rd))
            d["first_failure"] = None if ff is None else ff.to_dict()
            d["eta_admitted_at"] = int(sum(_decide_step(s, self.eta)[0] is True for s in steps))
            ss[rd] = d
        out["step_size"] = ss
        out["first_failures"] = {f"{c}:{rd}": (None if f is None else f.to_dict())
                                 for (c, rd), f in self.first_failures.items()}
        unstable = self.first_failures.get(("stability", self.reading))
        rr = self.spectral_radius[np.isfinite(self.spectral_radius)]
        out["stability"] = {"max_spectral_radius": json_number(rr.max()) if rr.size else None,
                            "all_stable": unstable is None,
                            "note": "every checked iterate before a failure is proved stabilizing by its Lyapunov "
                                    "solve (doubling: ||F^(2^k)||_F < 1, or the eigen-decomposition); "
                                    "max_spectral_radius over the iterates whose rho is recorded"}
        idx = np.flatnonzero(np.isfinite(self.cost))
        cst = self.cost[idx]
        inc = np.flatnonzero(np.diff(cst) > 0)
        out["cost"] = {"first": json_number(cst[0]) if cst.size else None,
                       "last": json_number(cst[-1]) if cst.size else None,
                       "first_increase": int(self.t[idx[inc[0] + 1]]) if inc.size else None,
                       "note": "C(K(t)); the theorem's proof keeps every iterate in {C(K) <= C(K(0))}"}
        g = self.gradient_norm[np.isfinite(self.gradient_norm)]
        out["gradient_norm"] = {"first": json_number(g[0]) if g.size else None,
                                "last": json_number(g[-1]) if g.size else None,
                                "note": "||P_{M^r} grad C(K(t))||_F"}
        out["growth"] = jsonable(self.growth, nonfinite="null")
        out["certified"] = bool(self.certified)
        out["certified_note"] = ("certified enclosures of every scalar at every iterate (ED inputs taken as exact)"
                                 if self.certified else UNCERTIFIED)
        out["conditional_note"] = ("conditional on the ED constants (" + self.ed_source + "); a constant fitted at "
                                   "one controller is a lower bound on the uniform one the theorem needs")
        if self.notes:
            out["notes"] = list(self.notes)
        if per_iterate:
            out["per_iterate"] = {
                "t": [int(x) for x in self.t],
                "spectral_radius": [json_number(x) for x in self.spectral_radius],
                "cost": [json_number(x) for x in self.cost],
                "gradient_norm": [json_number(x) for x in self.gradient_norm],
                "t_evaluated": [int(x) for x in self.evaluated],
                "kappa_lower_limit": [json_number(x) for x in self.kappa_limits()],
                **{f"step_size_{rd}": [json_number(x) for x in self.bounds(rd)] for rd in self.step_size},
            }
        return out


# ---------------------------------------------------------------- helpers
def _word(v: float) -> str:
    return "undefined (nan)" if math.isnan(v) else ("+inf" if v > 0 else "-inf")


def _summary(vals: np.ndarray, what: str | None) -> dict:
    """``{min, max, last}`` of an array; non-finite values become ``null`` and are explained in ``note``."""
    out: dict[str, Any] = {}
    fin = vals[np.isfinite(vals)]
    if vals.size == 0:
        return {"min": None, "max": None, "last": None, "note": "no iterate"}
    notes = []
    n_inf, n_nan = int(np.isposinf(vals).sum()), int(np.isnan(vals).sum())
    out["min"] = float(fin.min()) if fin.size and not np.isneginf(vals).any() else None
    out["max"] = float(fin.max()) if fin.size and not n_inf else None
    out["last"] = json_number(vals[-1])
    if n_inf:
        notes.append(f"+inf at {n_inf} iterate(s): max is null")
    if np.isneginf(vals).any():
        notes.append("-inf at some iterate: min is null")
    if n_nan:
        notes.append(f"undefined (not a real number) at {n_nan} iterate(s)")
    if not math.isfinite(vals[-1]):
        notes.append(f"last is {_word(float(vals[-1]))}")
    if not fin.size and vals.size:
        if np.isposinf(vals).all():
            out["min"] = None
        notes.append("no finite value")
    if what:
        out["what"] = what
    if notes:
        out["note"] = "; ".join(notes)
    return out


def _decide_step(step: StepSize, eta: float) -> tuple[bool | None, str, bool, bool, float]:
    """``(ok, reason, vacuous, certified, bound)`` of ``eta < min(terms)``.

    A term ``<= 0`` makes the condition vacuous; a finite term ``<= eta`` decides a
    failure even when another term is not a real number; otherwise ``eta`` must be
    below every term (undecided if one is ``nan``).  With enclosures the decision is
    certified.
    """
    terms = step.terms
    vals = {k: t.value for k, t in terms.items()}
    nonpos = [k for k, v in vals.items() if not math.isnan(v) and v <= 0]
    if nonpos:
        k = min(nonpos, key=lambda k: vals[k])
        return (False, f"term {k} = {vals[k]:.6g} <= 0: no step size satisfies condition:stepsizecondition",
                True, terms[k].le(0.0) is True, vals[k])
    # certified failure: some term's enclosure lies at or below eta
    for k, t in terms.items():
        if t.le(eta) is True:
            return False, f"eta = {eta:.6g} >= term {k} = {t.value:.6g} (certified)", False, True, t.value
    fin_bad = [k for k, v in vals.items() if math.isfinite(v) and v <= eta]
    if fin_bad:
        k = min(fin_bad, key=lambda k: vals[k])
        return False, f"eta = {eta:.6g} >= term {k} = {vals[k]:.6g}", False, False, vals[k]
    nans = [k for k, v in vals.items() if math.isnan(v)]
    if nans:
        return None, f"term(s) {', '.join(nans)} not a real number: undecided", False, False, math.nan
    m = min(vals, key=lambda k: vals[k])
    cert = all(t.gt(eta) is True for t in terms.values())
    return True, f"eta = {eta:.6g} < {vals[m]:.6g} (binding term {m})", False, cert, vals[m]


def _decide_kappa(kl: Enclosure, kappa: float) -> tuple[bool | None, str, bool, bool]:
    """``(ok, reason, vacuous, certified)`` of ``kappa > kappa_min``."""
    v = kl.value
    if math.isnan(v):
        return None, f"the kappa lower limit is not a real number ({kl.note})", False, False
    if v == math.inf:
        return False, f"the kappa lower limit is +inf ({kl.note}): no communication range suffices", True, False
    cert = kl.lt(kappa)
    if cert is True:
        return True, f"kappa = {kappa:g} > {v:.6g} (certified)", False, True
    if cert is False:
        return False, f"kappa = {kappa:g} <= kappa lower limit {v:.6g} (certified)", False, True
    if kappa > v:
        return True, f"kappa = {kappa:g} > {v:.6g}", False, False
    return False, f"kappa = {kappa:g} <= kappa lower limit {v:.6g}", False, False


def as_iterates(iterates: Any) -> list[tuple[int, Any]]:
    snaps = getattr(iterates, "snapshots", None)
    if snaps is not None and not isinstance(iterates, (list, tuple, np.ndarray)):
        if not snaps:
            raise InputError("the run kept no iterates: run_algorithm(..., keep_every=1) keeps every K(t)",
                             culprit="iterates")
        iterates = snaps
    if isinstance(iterates, np.ndarray) and iterates.ndim == 3:
        iterates = list(iterates)
    try:
        items = list(iterates)
    except TypeError:
        raise InputError(f"iterates must be a sequence of (t, K) pairs or of arrays, got "
                         f"{type(iterates).__name__}", culprit="iterates") from None
    out: list[tuple[int, Any]] = []
    for i, it in enumerate(items):
        if isinstance(it, tuple) and len(it) == 2 and not isinstance(it[0], np.ndarray):
            t, K = it
            if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or t < 0:
                raise InputError(f"iterates[{i}]: t must be a non-negative integer, got {t!r}", culprit="iterates")
            out.append((int(t), K))
        else:
            out.append((i, it))
    ts = [t for t, _ in out]
    if any(b <= a for a, b in zip(ts, ts[1:])):
        raise InputError("iterates: the iteration numbers t must increase", culprit="iterates")
    return out


# ---------------------------------------------------------------- main
@dataclass(frozen=True, eq=False)
class TrajectoryOptions:
    """What :func:`check_trajectory` is given besides the iterates and ``(kappa, r, eta)`` (see its
    parameters)."""

    ed: EDConstants | None = None
    epsilon: float | None = None
    optimal: lqr.OptimalController | None = None
    certify: bool = False
    reading: str = "as_printed"
    records: TrajectoryRecorder | None = None


def check_trajectory(system: NetworkedSystem, iterates: Any, options: TrajectoryOptions | None = None, *,
                     kappa: int, r: int, eta: float, progress: Callable[[str], None] | None = None,
                     **fields: Any) -> TrajectoryCheck:
    """The step-size condition, the kappa lower limit and stability at every iterate of a run.

    Parameters
    ----------
    system : NetworkedSystem
    iterates : sequence of (t, K) pairs, sequence of arrays, or an AlgorithmRun
        The run's iterates, ``K(0)`` first (``AlgorithmRun.snapshots`` of
        ``run_algorithm(..., keep_every=1)``); bare arrays are numbered ``0, 1, ...``.
        ``K(0)`` is the first iterate: ``C(K(0))`` enters ``L-bar`` and ``zeta``.
    options : TrajectoryOptions, optional
        The ED inputs, ``epsilon``, the optimum, certification, the deciding reading and the run's
        records; its fields may be given one by one (``ed=..., certify=True``):

    ed : EDConstants
        The ED inputs ``(C, rho, L_i)`` used at every iterate (``None``:
        :func:`~netlqr_theory.bounds.ed.ed_constants` at ``K(0)``).
    epsilon : float, optional
        Passed to :func:`~netlqr_theory.bounds.theorem_constants`.
    optimal : OptimalController, optional
        Reused ``K*``.
    certify : bool
        Enclose every scalar at every iterate (one certified evaluation per
        iterate: costly); otherwise floating point, uncertified.
    reading : {"as_printed", "derived"}
        The step-size reading that decides :attr:`TrajectoryCheck.first_failure`
        and :attr:`TrajectoryCheck.status` (both are evaluated and reported).
    records : TrajectoryRecorder, optional
        The recorder the run was made with: its iterates are not evaluated again (``K(0)``
        and unrecorded iterates are).  Ignored with ``certify``, or (with a note) when it was
        made for another system or another ``r``.
    kappa, r : int
        Communication and control range of the theorem.
    eta : float
        The step size, ``> 0``.
    progress : callable(str), optional

    Returns
    -------
    TrajectoryCheck

    Raises
    ------
    InputError
        Bad ``kappa``, ``r``, ``eta``, ``reading`` or iterates (wrong shape, non-increasing ``t``).
    UnstableControllerError
        If ``K(0)`` does not stabilize (a later unstable iterate is reported as a failure).

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.bounds import theorem_constants
    >>> from netlqr_theory.bounds.ed import ed_constants
    >>> sys = paper_system("line", n=4, sigma0=0.2)
    >>> ed = ed_constants(sys, r=1)
    >>> tr = check_trajectory(sys, [sys.K0], kappa=3, r=1, eta=1e-9, ed=ed)
    >>> tc = theorem_constants(sys, r=1, kappa=3, ed=ed, certify=False, oracle=False)
    >>> bool(tr.bounds("derived")[0] == tc.step_size["derived"].value.value)
    True
    """
    o = options_of(TrajectoryOptions, options, fields)
    if not isinstance(system, NetworkedSystem):
        raise InputError(f"system must be a NetworkedSystem, got {type(system).__name__}", culprit="system")
    kappa = check_range(kappa, "kappa")
    r = check_range(r, "r")
    eta = check_real(eta, "eta", positive=True)
    if o.reading not in TRAJECTORY_READINGS:
        raise InputError(f"reading must be one of {', '.join(TRAJECTORY_READINGS)}, got {o.reading!r}",
                         culprit="reading")
    say = progress or (lambda m: None)
    items = as_iterates(iterates)
    Ks = [(t, controller(system, K)) for t, K in items]
    opt = o.optimal if o.optimal is not None else lqr.optimal_controller(system)
    w = _Walk(system, len(Ks), (kappa, r, eta), dataclasses.replace(o, optimal=opt))
    records = o.records
    if records is not None and (records.r != r or records.system is not system):
        w.notes.append(f"records ignored: made for {'another system' if records.system is not system else f'r = {records.r:g}'}"
                       f", not this check's (r = {r:g}); every iterate evaluated")
    run = _RunRecords.of(iterates)
    for i, (t, K) in enumerate(Ks):
        w.ts.append(t)
        if i > 0 and w.ed is not None and not math.isfinite(w.ed.sum_L) and not o.certify:
            if not _stability_only(w, i, (t, K), run):
                break
            continue
        rec = None if (records is None or o.certify or i == 0 or records.r != r
                       or records.system is not system) else records.records.get(t)
        if rec is not None:
            _recorded(w, i, (t, K), run, rec)
            continue
        if not _evaluated(w, i, (t, K), run):
            break
        if w.n > 10 and (i + 1) % max(1, w.n // 10) == 0:
            say(f"trajectory: iterate {i + 1}/{w.n}")
    return _result(w, o.reading)


@dataclass(frozen=True)
class _RunRecords:
    """What an :class:`~netlqr_theory.algorithm.AlgorithmRun` recorded per step (reused, not recomputed):
    ``rho(A - B K(t))``, ``C(K(t))`` and ``||P grad C(K(t))||_F``; all ``None`` for bare iterates."""

    rho: Any = None
    cost: Any = None
    g: Any = None

    @classmethod
    def of(cls, iterates: Any) -> "_RunRecords":
        run_rho = getattr(iterates, "spectral_radius", None) if hasattr(iterates, "snapshots") else None
        if run_rho is None:
            return cls()
        return cls(run_rho, getattr(iterates, "cost", None), getattr(iterates, "projected_gradient_norm", None))

    def at(self, name: str, t: int) -> float | None:
        v = getattr(self, name)
        return float(v[t]) if v is not None and t < len(v) else None


class _Walk:
    """The state of :func:`check_trajectory` along the iterates: what was decided at each, the first
    failure of each condition and reading, the arrays of the result."""

    def __init__(self, system: NetworkedSystem, n: int, theorem: tuple, o: TrajectoryOptions) -> None:
        self.system, self.n = system, n
        self.kappa, self.r, self.eta = theorem
        self.epsilon, self.opt, self.certify = o.epsilon, o.optimal, bool(o.certify)
        self.ed = o.ed
        self.steps: dict[str, list[StepSize]] = {rd: [] for rd in TRAJECTORY_READINGS}
        self.kls: list[Enclosure] = []
        self.rho, self.cost, self.g = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
        self.ts: list[int] = []
        self.t_eval: list[int] = []
        self.first: dict[tuple[str, str], Failure | None] = {(c, rd): None for c in CONDITIONS
                                                            for rd in TRAJECTORY_READINGS}
        self.undecided: dict[str, int | None] = {rd: None for rd in TRAJECTORY_READINGS}
        self.all_cert = self.certify
        self.p0: Primitives | None = None
        self.notes: list[str] = []
        self.skip_note: str | None = None

    def fail(self, key: tuple[str, str], f: Failure) -> None:
        if self.first[key] is None:
            self.first[key] = f

    def unstable(self, t: int, rho: float) -> None:
        """``K(t)`` does not stabilize: a failure of every reading, and the walk stops."""
        for rd in TRAJECTORY_READINGS:
            self.fail(("stability", rd), Failure(t, "stability", rho, 1.0, rd,
                                                 f"K({t}) is not stabilizing: rho(A - B K) = {rho:.6g} >= 1"))
        self.notes.append(f"K({t}) is not stabilizing; the iterates after it are not checked")

    def constants(self, K: np.ndarray, p: Primitives, certify: bool) -> TheoremConstants:
        return theorem_constants(self.system, K, TheoremOptions(ed=self.ed, eta=self.eta, epsilon=self.epsilon,
                                                                optimal=self.opt, certify=certify, oracle=False,
                                                                prims=p, prims0=self.p0),
                                 r=self.r, kappa=self.kappa)

    def decide(self, tc: TheoremConstants, t: int) -> None:
        """The kappa limit and the step-size condition (every reading) at ``K(t)``."""
        kl = tc.kappa_lower_limit["as_printed"]
        self.kls.append(kl)
        okk, why, vac, cert = _decide_kappa(kl, self.kappa)
        if okk is False:
            for rd in TRAJECTORY_READINGS:
                self.fail(("kappa_lower_limit", rd), Failure(t, "kappa_lower_limit", self.kappa, kl.value,
                                                             "as_printed", why, vac, cert))
        elif okk is None:
            for rd in TRAJECTORY_READINGS:
                self.undecided[rd] = t if self.undecided[rd] is None else self.undecided[rd]
        self.all_cert = self.all_cert and cert
        for rd in TRAJECTORY_READINGS:
            s = tc.step_size[rd]
            self.steps[rd].append(s)
            ok, why, vac, cert, bnd = _decide_step(s, self.eta)
            self.all_cert = self.all_cert and cert
            if ok is False:
                self.fail(("step_size", rd), Failure(t, "step_size", self.eta, s.value.value if s.status != "undefined"
                                                     else bnd, rd, why, vac, cert))
            elif ok is None and self.undecided[rd] is None:
                self.undecided[rd] = t


def _stability_only(w: _Walk, i: int, tK: tuple, run: _RunRecords) -> bool:
    """An iterate after ``K(0)`` with infinite ED inputs (sigma0 = 0): ``K2_stabilizing = 0`` and the kappa
    limit is ``+inf`` at every ``K``, whatever ``K`` is, so both conditions are vacuous without evaluating
    anything but stability.  False when ``K(t)`` does not stabilize (the walk stops)."""
    t, K = tK
    system = w.system
    w.skip_note = ("the ED inputs are infinite (" + w.ed.status() + "): at every iterate after K(0) the "
                   "step-size condition is vacuous (K2_stabilizing = 0) and the kappa lower limit is +inf "
                   "independently of K, so only stability is checked there (no Lyapunov solve)")
    rho = run.at("rho", t)
    if rho is not None:
        stable = not rho >= 1.0         # nan: not recorded (record_rho); the run kept K(t), so stabilizing
    else:
        stable = lqr.is_stabilizing(system, K)
        rho = math.nan if stable else lqr.spectral_radius(lqr.closed_loop(system, K))
    w.rho[i] = rho
    if run.rho is not None:
        c, g = run.at("cost", t), run.at("g", t)
        if c is not None:
            w.cost[i] = c
        if g is not None:
            w.g[i] = g
    if not stable:
        w.unstable(t, rho)
        return False
    return True


def _recorded(w: _Walk, i: int, tK: tuple, run: _RunRecords, rec: dict) -> None:
    """An iterate the run's recorder evaluated already: its scalars, not a new evaluation."""
    t, K = tK
    w.rho[i] = run.at("rho", t) if run.at("rho", t) is not None else math.nan
    w.cost[i] = rec["C"]
    p = fast_primitives(w.system, K, None, w.p0, w.r, values_K=rec)
    w.g[i] = rec["grad_proj_F"]
    w.t_eval.append(t)
    w.decide(w.constants(K, p, False), t)


def _evaluated(w: _Walk, i: int, tK: tuple, run: _RunRecords) -> bool:
    """An iterate evaluated here (certified with ``certify``); False when it does not stabilize."""
    t, K = tK
    system, r = w.system, w.r
    try:
        ev = lqr.evaluate(system, K)
    except UnstableControllerError as exc:
        if i == 0:
            raise
        rho = float(getattr(exc, "spectral_radius", math.nan))
        w.rho[i] = rho
        w.unstable(t, rho)
        return False
    rho = run.at("rho", t)
    if rho is not None and not math.isnan(rho):
        w.rho[i] = rho
    elif ev.spectral_radius_computed is not None:          # free on the eigh path
        w.rho[i] = ev.spectral_radius_computed
    w.cost[i] = ev.cost
    if i == 0:
        w.p0 = primitives(system, K, r=r, optimal=w.opt, evaluation=ev, evaluation0=ev, certify=w.certify)
        if w.ed is None:
            w.ed = ed_constants(system, K, r=r, evaluation=ev)
        p = w.p0
    elif w.certify:
        p = primitives(system, K, r=r, optimal=w.opt, evaluation=ev, evaluation0=w.p0.evaluation, certify=True)
    else:
        p = fast_primitives(system, K, ev, w.p0, r)
    w.g[i] = p.values["grad_proj_F"]
    w.t_eval.append(t)
    w.decide(w.constants(K, p, w.certify), t)
    return True


def _result(w: _Walk, reading: str) -> TrajectoryCheck:
    """The first failure under the deciding reading, the status and its reason, the growth of the limit."""
    ts, undecided = w.ts, w.undecided
    n_done = len(ts)
    if w.skip_note:
        w.notes.append(w.skip_note)
    kl_vals = np.array([k.value for k in w.kls], float)
    cands = [f for c in CONDITIONS for f in [w.first[(c, reading)]] if f is not None]
    ff = min(cands, key=lambda f: (f.iterate, CONDITIONS.index(f.condition))) if cands else None
    at_first = tuple(sorted((f for f in cands if ff is not None and f.iterate == ff.iterate),
                            key=lambda f: CONDITIONS.index(f.condition)))
    ed_src = _ed_source(w.ed)
    if n_done == 0:
        status, reason = "inconclusive", "no iterate given"
    elif ff is not None:
        vac = all(f.vacuous for f in at_first)
        status = "vacuous" if vac else "violated"
        where = f"at K({ff.iterate}), the {'first' if ff.iterate == ts[0] else f'iterate {ts.index(ff.iterate)}'} " \
                f"of {n_done} checked"
        reason = f"{CONDITION_LABELS[ff.condition]} fails {where}: {ff.reason}"
        if undecided[reading] is not None and undecided[reading] < ff.iterate:
            reason += f" (undecided earlier, from K({undecided[reading]}))"
    elif undecided[reading] is not None:
        status, reason = "inconclusive", (f"no hypothesis fails, but the {reading} step-size condition or the kappa "
                                          f"limit is undecided from K({undecided[reading]}) (a term is not a real "
                                          "number)")
    else:
        status = "holds"
        reason = (f"eta = {w.eta:g} and kappa = {w.kappa:g} satisfy condition:stepsizecondition ({reading}) and "
                  f"condition:kappa low limit at all {n_done} iterates; conditional on the ED constants ({ed_src})"
                  + ("" if w.all_cert else f"; {UNCERTIFIED}"))
    te_arr = np.array(w.t_eval, dtype=int)
    ev_idx = np.array([ts.index(x) for x in w.t_eval], dtype=int)
    growth = _growth(te_arr, w.g[ev_idx], kl_vals, w.kappa, w.ed, w.kls, w.cost[ev_idx], w.system)
    if w.skip_note:
        growth["statement"] = ("the kappa lower limit is +inf at every iterate (" + w.ed.status() + "): no "
                               "communication range satisfies condition:kappa low limit anywhere on this run")
    return TrajectoryCheck(n_done, np.array(ts, dtype=int), w.kappa, w.r, w.eta, reading,
                           {rd: tuple(v) for rd, v in w.steps.items()}, tuple(w.kls), w.rho[:n_done],
                           w.cost[:n_done], w.g[:n_done], ff, at_first, dict(w.first), status, reason, growth,
                           bool(w.certify and w.all_cert), ed_src, tuple(w.notes), te_arr)


def _ed_source(ed: EDConstants | None) -> str:
    if ed is None:
        return "none"
    src = getattr(ed, "source", None)
    head = f"source {src}: " if src else ""
    return f"{head}C from {ed.source_C}; rho from {ed.source_rho}; L_i from {ed.source_L}"


def _growth(t: np.ndarray, g: np.ndarray, kl: np.ndarray, kappa: float, ed: EDConstants | None,
            kls: Sequence[Enclosure], cost: np.ndarray, system: NetworkedSystem) -> dict:
    """Where the kappa lower limit grows as ``||P grad||_F`` shrinks (see the module docstring)."""
    out: dict[str, Any] = {
        "formula": "kappa_min(K) = [log(2 sqrt(d) C(K) E(C(K)) C sum_i L_i / sigma_1(Q)) - 2 log ||P_{M^r} grad "
                   "C(K)||_F] / (-log rho) - 1",
        "grows_without_bound": None,
    }
    n = len(kl)
    if n == 0:
        out["statement"] = "no stable iterate"
        return out
    if np.isposinf(kl).all():
        out["statement"] = ("the kappa lower limit is +inf at every iterate (" + (kls[0].note or "") + "): no "
                            "communication range satisfies condition:kappa low limit anywhere on this run")
        out["exceeds_kappa_from"] = int(t[0])
        out["grows_without_bound"] = True
        return out
    if ed is None or ed.rho is None or not np.isfinite(kl).any():
        out["statement"] = "the kappa lower limit is not a real number on this run (ED constants undefined)"
        return out
    lr = -math.log(ed.rho)
    out["slope_per_unit_log_inverse_gradient"] = 2.0 / lr
    out["slope_note"] = ("d kappa_min / d log(1/||P grad||_F) = 2 / (-log rho) at a fixed C(K); on "
                         "{C(K) <= C(K(0))} the rest of the logarithm is bounded above (E(.) is increasing), "
                         "so kappa_min -> +inf as ||P grad||_F -> 0: derived here")
    out["grows_without_bound"] = True
    over = np.flatnonzero(~(kappa > kl))          # kappa <= limit (or nan)
    over = over[np.isfinite(kl[over]) | np.isposinf(kl[over])]
    out["exceeds_kappa_from"] = int(t[over[0]]) if over.size else None
    stays = over.size and np.all(~(kappa > kl[over[0]:]))
    out["exceeds_kappa_to_the_end"] = bool(stays) if over.size else False
    fin = np.isfinite(kl) & np.isfinite(g) & (g > 0)
    if fin.sum() >= 2:
        i0, i1 = np.flatnonzero(fin)[[0, -1]]
        # the exact change split into its two parts: the gradient and the rest (C(K), E(C(K)))
        dg = 2.0 * math.log(g[i0] / g[i1]) / lr
        out["limit_change"] = float(kl[i1] - kl[i0])
        out["limit_change_from_gradient"] = float(dg)
        out["limit_change_from_cost"] = float(kl[i1] - kl[i0] - dg)
        out["gradient_ratio_first_to_last"] = float(g[i0] / g[i1])
        # extrapolate with the geometric rate of ||P grad||_F over the second half of the run
        j = np.flatnonzero(fin)
        j = j[len(j) // 2:]
        pred = None
        if len(j) >= 2 and t[j[-1]] > t[j[0]]:
            slope_g = float(np.polyfit(t[j].astype(float), np.log(g[j]), 1)[0])   # d log g / dt
            out["gradient_log_rate_per_iterate"] = slope_g
            if slope_g < 0 and out["exceeds_kappa_from"] is None:
                per_it = -2.0 * slope_g / lr
                pred = int(t[j[-1]] + math.ceil((kappa - kl[j[-1]]) / per_it))
                out["limit_growth_per_iterate"] = per_it
            out["predicted_exceeds_kappa_at"] = pred
            out["prediction_note"] = ("extrapolated from the geometric decay of ||P grad||_F over the second half of "
                                      f"the run, C(K) held fixed; {UNCERTIFIED}")
    ex = out["exceeds_kappa_from"]
    lo, hi = float(np.nanmin(kl)), float(np.nanmax(kl))
    if ex is not None:
        where = (f"kappa = {kappa:g} <= kappa_min already at K({ex})" + (" and to the last iterate"
                                                                          if out["exceeds_kappa_to_the_end"] else ""))
    elif out.get("predicted_exceeds_kappa_at") is not None:
        where = f"kappa = {kappa:g} stays above it here; extrapolated to be exceeded at t ~ {out['predicted_exceeds_kappa_at']}"
    else:
        where = f"kappa = {kappa:g} stays above it on this run"
    gr = out.get("gradient_ratio_first_to_last")
    gtxt = f" while ||P grad||_F fell by a factor {gr:.3g}" if gr is not None and gr > 1 else ""
    out["statement"] = (f"the kappa lower limit grows like 2 log(1/||P grad||_F) / (-log rho) and is unbounded as "
                        f"the projected gradient vanishes; on this run it ranges over [{lo:.4g}, {hi:.4g}]{gtxt}; "
                        f"{where}")
    return out


__all__ = ["TRAJECTORY_READINGS", "CONDITIONS", "Failure", "TrajectoryCheck", "TrajectoryOptions", "TrajectoryRecorder",
           "as_iterates",
           "check_trajectory"]
