"""The constants the theorem needs uniformly over the sub-level set ``S = {K : C(K) <= C(K0)}``.

``theorem:main theorem`` applies ``lem:gradient_approximation`` (b) (the ED
constant ``C``, the rate ``rho`` and the score bounds ``L_i``) and the SED
constant ``C_grad`` of the gradient at *every* iterate, so it needs them
uniformly over ``S`` (every iterate stays in ``S``).  A constant fitted at one
controller is a lower bound on the uniform one; every bound built on it (the
third step-size term, the kappa lower limit, ``M_1 F_1``, ``M_2 F_2``, the gap
bound) is then not an upper bound.

:func:`uniform_constants` reports, for each such constant,

* its value at ``K0``, the maximum over the iterates of a run, at ``K*`` and at
  the structured SDP controller ``K_sdp`` (:func:`netlqr_theory.sdp.structured_sdp_controller`;
  small systems only unless given), and the maximum over that sample;
* the bounds built on the sample maximum, each labelled
  :data:`SAMPLE_LABEL` ("conditional on the sample {K0, iterates, K*, K_sdp}");
* a certified upper bound over ``S`` where one is derived here
  (``docs/theory/uniform_constants.md``): ``||Xi_K||``, ``||P_K||``,
  ``||E_K||_F``, ``||K||``, ``||grad C(K)||_F``, ``C_grad`` (weak:
  ``rho^(-diameter)``), ``L_i`` and ``sum_i L_i``, the closed-loop decay
  ``||(A - BK)^t|| <= c q^t``, and a lower bound on the ED-free part of the
  step-size condition; and says plainly where none is known (the ED constant
  ``C`` and rate ``rho``; the kappa lower limit, whose supremum over ``S`` is
  ``+inf``).

Numbers are floating point, uncertified, unless ``certify=True`` (the uniform
bounds are then enclosed from the certified scalars at ``K0``; ``rho`` and the
graph data are taken as exact).

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> sys = paper_system("line", n=5, sigma0=0.2)
>>> uc = uniform_constants(sys, r=1, kappa=1, sdp=False)
>>> s = uc.summary("norm_Xi")
>>> bool(s["max_over_sample"] <= uc.uniform["norm_Xi"].value)        # the derived bound holds on the sample
True
>>> uc.to_dict()["bounds"]["kappa_lower_limit"]["sample_max"]["label"]
'conditional on the sample {K0, iterates, K*, K_sdp}'
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .. import lqr
from ..certify.enclosure import Enclosure
from ..errors import InputError, NetlqrError, UnstableControllerError
from ..serialize import json_number
from ..system import NetworkedSystem
from ..validate import options_of
from ._arith import BALL, FLOAT
from .constants import (M2F2, E_of, L_bar, Space, TheoremOptions, convergence, evaluate, gradient_sed_constant,
                        theorem_constants, xi_perturbation)
from .ed import EDConstants, ed_constants, expected_chi, policy_score_bounds, table_rho
from .primitives import UNCERTIFIED, check_range, controller, norm2, primitives

SAMPLE_LABEL = "conditional on the sample {K0, iterates, K*, K_sdp}"
AT_K0_LABEL = "fitted at K0 only: a lower bound on the uniform constant, so not an upper bound"
UNIFORM_L_LABEL = "L_i replaced by its certified uniform bound on S, C refitted to it: " + SAMPLE_LABEL
DERIVED = "derived here (docs/theory/uniform_constants.md)"

#: The constants of the theorem that must hold uniformly on S, and what each is.
UNIFORM_CONSTANTS = {
    "ed_C": "ED constant C of lem:gradient_approximation (b) at the rate rho (fitted at the point, with its L_i)",
    "ed_rate": "decay rate of max_i ||h_i - [P grad C]_i||_F / L_i in kappa (log-linear fit; a measurement)",
    "L_max": "max_i L_i, L_i = E||grad_{K_i} log pi_{K_i}|| (Gaussian policy)",
    "sum_L": "sum_i L_i",
    "ed_C_sum_L": "C sum_i L_i, the product the bounds use",
    "C_grad": "SED constant of grad C(K) at the rate rho: max_ij ||[grad C]_ij||_F rho^-dist(i,j)",
}
#: Further quantities with a certified uniform bound on S (derived here); measured at the sample for comparison.
NORMS = {
    "norm_Xi": "||Xi_K||",
    "norm_P": "||P_K||",
    "norm_E_F": "||E_K||_F, E_K = (R + B^T P_K B) K - B^T P_K A",
    "norm_K": "||K||",
    "norm_grad_F": "||grad C(K)||_F",
}
#: The bounds built on the ED constants and C_grad.
BUILT_BOUNDS = ("K2_stabilizing", "kappa_lower_limit", "M1F1", "M2F2", "gap_bound")
#: How each built bound moves when the constants under it grow (so which way the sample value errs).
BOUND_DIRECTION = {
    "K2_stabilizing": "an upper limit on eta, decreasing in C sum_i L_i: the uniform value is at most the sample's",
    "kappa_lower_limit": "increasing in C sum_i L_i: the uniform value is at least the sample's",
    "M1F1": "increasing in C sum_i L_i: the uniform value is at least the sample's",
    "M2F2": "increasing in C_grad: the uniform value is at least the sample's",
    "gap_bound": "increasing in both: the uniform value is at least the sample's",
}


@dataclass(frozen=True)
class SamplePoint:
    """One controller of the sample: ``name`` (``K0``, ``K(t)``, ``K*``, ``K_sdp``), ``t`` for iterates,
    its cost, and whether it lies in ``S`` and in ``M^r``."""

    name: str
    t: int | None
    cost: float
    in_sublevel_set: bool
    in_Mr: bool


@dataclass(frozen=True, eq=False)
class UniformConstants:
    """Constants over the sample and certified bounds over ``S`` (see the module docstring).

    Attributes
    ----------
    r, kappa, rho : float
        Control range, communication range and the rate at which ``C`` and ``C_grad`` are measured.
    points : tuple of SamplePoint
    values : dict name -> ndarray
        Each constant of :data:`UNIFORM_CONSTANTS` and :data:`NORMS` at every point (aligned with ``points``).
    uniform : dict name -> Enclosure or None
        Upper bound over ``S`` derived here (``None``: none known; :attr:`uniform_notes` says why).
    uniform_notes : dict name -> str
    bounds : dict name -> dict
        For each of :data:`BUILT_BOUNDS`: ``at_K0`` (the ED constant fitted at ``K0`` exactly as at the
        other points), ``given`` (with the ``ed`` passed in, when one is), ``sample_max`` and
        ``uniform_L`` (``L_i`` replaced by its certified bound over S), each an :class:`Enclosure`.
    step_size_ed_free : Enclosure
        Lower bound over ``S`` of the four ED-free terms of ``condition:stepsizecondition``.
    notes : tuple of str
    """

    r: float
    kappa: float
    rho: float | None
    points: tuple
    values: dict
    uniform: dict
    uniform_notes: dict
    bounds: dict
    step_size_ed_free: Enclosure
    certified: bool
    notes: tuple = field(default_factory=tuple)

    def __repr__(self) -> str:
        n_it = sum(p.t is not None for p in self.points)
        known = sorted(k for k, v in self.uniform.items() if v is not None)
        return (f"UniformConstants(points={len(self.points)} (iterates {n_it}), r={self.r:g}, kappa={self.kappa:g}, "
                f"rho={self.rho if self.rho is None else round(self.rho, 6)}, uniform bounds for {known})")

    def summary(self, name: str) -> dict:
        """``at_K0``, ``max_over_iterates`` (with ``argmax_iterate``), ``at_K_star``, ``at_K_sdp``,
        ``max_over_sample`` and ``max_over_sample / at_K0`` of one constant (floats, ``nan`` when missing)."""
        v = self.values[name]
        names = [p.name for p in self.points]
        its = [i for i, p in enumerate(self.points) if p.t is not None]
        out: dict[str, Any] = {"at_K0": float(v[0])}
        if its:
            vi = v[its]
            j = int(np.nanargmax(vi)) if np.isfinite(vi).any() or np.isinf(vi).any() else 0
            out["max_over_iterates"] = float(np.nanmax(vi)) if not np.isnan(vi).all() else math.nan
            out["argmax_iterate"] = self.points[its[j]].t
        else:
            out["max_over_iterates"] = math.nan
            out["argmax_iterate"] = None
        ext = [i for i, p in enumerate(self.points) if p.t is None and p.name not in ("K0", "K*", "K_sdp")]
        if ext:
            out["max_over_extra"] = float(np.nanmax(v[ext])) if not np.isnan(v[ext]).all() else math.nan
        out["at_K_star"] = float(v[names.index("K*")]) if "K*" in names else math.nan
        out["at_K_sdp"] = float(v[names.index("K_sdp")]) if "K_sdp" in names else math.nan
        ins = [i for i, p in enumerate(self.points) if p.in_sublevel_set]
        vs = v[ins]
        out["max_over_sample"] = float(np.nanmax(vs)) if vs.size and not np.isnan(vs).all() else math.nan
        out["ratio_max_to_K0"] = (out["max_over_sample"] / out["at_K0"]
                                  if out["at_K0"] and math.isfinite(out["at_K0"]) else math.nan)
        return out

    def to_dict(self) -> dict:
        """Plain JSON (infinite values ``null`` with a note)."""
        consts: dict[str, Any] = {}
        for name in list(UNIFORM_CONSTANTS) + list(NORMS):
            s = self.summary(name)
            d: dict[str, Any] = {"what": UNIFORM_CONSTANTS.get(name) or NORMS[name]}
            notes = []
            for k, x in s.items():
                if k == "argmax_iterate":
                    d[k] = x
                    continue
                d[k] = json_number(x)
                if x is not None and isinstance(x, float) and math.isinf(x):
                    notes.append(f"{k} is {'+inf' if x > 0 else '-inf'}")
            u = self.uniform.get(name)
            d["uniform_upper_bound"] = None if u is None else _number_json(u)
            d["uniform_note"] = self.uniform_notes.get(name)
            d["sample_label"] = SAMPLE_LABEL
            if u is not None and math.isfinite(u.value) and math.isfinite(s["max_over_sample"]):
                d["sample_within_uniform_bound"] = bool(s["max_over_sample"] <= u.value)
            if notes:
                d["note"] = "; ".join(notes) + " (stored as null)"
            consts[name] = d
        extra = {k: _number_json(v) for k, v in self.uniform.items() if k not in consts and v is not None}
        bounds = {}
        for name, b in self.bounds.items():
            bounds[name] = {k: dict(_number_json(v), label=v.note.split(";")[0]) for k, v in b.items()}
            bounds[name]["direction"] = BOUND_DIRECTION[name]
        return {
            "settings": {"r": json_number(self.r), "kappa": json_number(self.kappa), "rho": json_number(self.rho)},
            "sample": [{"name": p.name, "t": p.t, "cost": json_number(p.cost), "in_sublevel_set": p.in_sublevel_set,
                        "in_Mr": p.in_Mr} for p in self.points],
            "sample_label": SAMPLE_LABEL,
            "constants": consts,
            "uniform_extra": extra,
            "uniform_notes": {k: v for k, v in self.uniform_notes.items() if k not in consts},
            "step_size_ed_free_lower_bound": _number_json(self.step_size_ed_free),
            "bounds": bounds,
            "certified": bool(self.certified),
            "certified_note": ("uniform bounds enclosed from certified scalars at K0 (rho and graph data exact); "
                               "sample values floating point, uncertified") if self.certified else UNCERTIFIED,
            "notes": list(self.notes),
        }


# ---------------------------------------------------------------- helpers
def _number_json(n: Enclosure) -> dict:
    out: dict[str, Any] = {"value": json_number(n.value), "enclosure": n.as_list(),
                           "reading": n.reading}
    notes = [] if n.note is None else [n.note]
    if not math.isfinite(n.value):
        notes.insert(0, "undefined (not a real number)" if math.isnan(n.value) else
                     ("+inf" if n.value > 0 else "-inf"))
    if not n.certified and not any(UNCERTIFIED in x for x in notes):
        notes.append(UNCERTIFIED)
    out["note"] = "; ".join(notes)
    return out


# uniform bounds over S, written once for both number systems (docs/theory/uniform_constants.md)
def _X(q: Space) -> Any:
    """``(C(K0) - sigma0^2 tr R) / sigma_1(Q) >= tr Xi_K >= ||Xi_K||`` on S."""
    return (q.C0 - q.noise) / q.q_min


def _Pb(q: Space) -> Any:
    """``(C(K0) - sigma0^2 tr R) / mu >= tr P_K >= ||P_K||`` on S."""
    return (q.C0 - q.noise) / q.mu


def _E0(q: Space) -> Any:
    """``E(C(K0)) >= ||E_K||_F`` on S (:func:`.constants.E_of` at ``C(K0)``)."""
    return E_of(q, q.C0, q.norm_Rc0)


def _Kb(q: Space) -> Any:
    """``(E(C(K0)) + ||B|| ||A|| P-bound) / sigma_1(R) >= ||K||`` on S (``K = R_K^{-1}(E_K + B^T P_K A)``)."""
    return (_E0(q) + q.norm_B * q.norm_A * _Pb(q)) / q.r_min


def _Gb(q: Space) -> Any:
    """``2 E(C(K0)) X >= ||grad C(K)||_F = ||2 E_K Xi_K||_F`` on S."""
    return q.c(2.0) * _E0(q) * _X(q)


def _step_ed_free(q: Space) -> Any:
    """The ED-free terms (xi_perturbation, convergence) of :mod:`.constants`, read at their bounds over S:
    ``C(K) <= C(K0)``, ``||P grad C|| <= ||grad C||_F``, ``||A - BK|| <= ||A|| + ||B|| ||K||``,
    ``||R + B^T P_K B|| <= ||R + (C(K0)/mu) B^T B||``."""
    ups = q.norm_A + q.norm_B * _Kb(q)                   # >= ||A - B K||
    xi = xi_perturbation(q.with_values(C=q.C0, grad_proj_2=_Gb(q), norm_AK=ups))
    conv = convergence(q.with_values(C=q.C0, norm_RK=q.norm_Rc0))
    return xi, conv


def _localized_profile(system: NetworkedSystem, K: np.ndarray, kappas: Sequence[int], r: float,
                       ev: lqr.Evaluation) -> np.ndarray | None:
    try:
        from ..decay import gradient_error_profile
    except ImportError:
        return None
    prof = gradient_error_profile(system, K, kappas=list(kappas), r=r, evaluation=ev)
    return np.asarray(prof.errors, float)


def _fit(errs: np.ndarray, L: np.ndarray, rho: float, kappas: Sequence[int]) -> float:
    """Smallest ``C`` with ``errs[i, c] <= C L_i rho^(kappa_c + 1)`` (the fit of :func:`.ed.fit_C`)."""
    best = 0.0
    for c, k in enumerate(kappas):
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(errs[:, c] > 0, errs[:, c] / (L * rho ** (k + 1)), 0.0)
        best = max(best, float(np.max(ratio)))
    return best


def _rate(errs: np.ndarray, L: np.ndarray, kappas: Sequence[int]) -> float:
    """``exp`` of the least-squares slope of ``log max_i errs[i, kappa] / L_i`` against ``kappa``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.max(errs / L[:, None], axis=0)
    k = np.asarray(kappas, float)
    ok = np.isfinite(m) & (m > 0)
    if ok.sum() < 2:
        return math.nan
    return float(math.exp(np.polyfit(k[ok], np.log(m[ok]), 1)[0]))


@dataclass(frozen=True, eq=False)
class SublevelBounds:
    """Certified upper bounds over ``S = {K : C(K) <= C(K0)}`` (derived here; :func:`sublevel_bounds`).

    Attributes
    ----------
    bounds : dict name -> Enclosure or None
        ``norm_Xi``, ``norm_P``, ``norm_E_F``, ``norm_K``, ``norm_grad_F``, ``C_grad``, ``L_max``,
        ``sum_L``, ``closed_loop_decay_constant``, ``closed_loop_decay_rate`` (``None``: none known here).
    notes : dict name -> str
        Why a bound is missing (and the kappa lower limit, whose supremum over S is infinite).
    step_size_ed_free : Enclosure
        A lower bound over S of the four ED-free terms of ``condition:stepsizecondition``.
    certified : bool
    primitives0 : Primitives
        The scalars at ``K0`` the bounds are built from.
    """

    bounds: dict
    notes: dict
    step_size_ed_free: Enclosure
    certified: bool
    primitives0: Any

    def __repr__(self) -> str:
        return (f"SublevelBounds({sorted(k for k, v in self.bounds.items() if v is not None)}, "
                f"certified={self.certified})")


def sublevel_bounds(system: NetworkedSystem, *, r: float, rho: float | None = None,
                    optimal: lqr.OptimalController | None = None, certify: bool = False) -> SublevelBounds:
    """Upper bounds over ``S = {K stabilizing : C(K) <= C(K0)}`` from the scalars at ``K0`` (derived here,
    ``docs/theory/uniform_constants.md``); cheap: one evaluation of ``K0`` (certified with ``certify``).

    ``rho`` is the rate of ``C_grad`` (no ``C_grad`` bound without it); ``r`` the range of ``L_i``.

    >>> from netlqr_theory.examples import paper_system
    >>> sb = sublevel_bounds(paper_system("grid", n=3, sigma0=0.1), r=1, rho=0.5)
    >>> sb.bounds["norm_Xi"].value > 0, sb.bounds["closed_loop_decay_rate"].value < 1
    (True, True)
    """
    r = check_range(r, "r")
    opt = optimal if optimal is not None else lqr.optimal_controller(system)
    K0 = controller(system, None)
    ev0 = lqr.evaluate(system, K0)
    p0 = primitives(system, K0, r=r, optimal=opt, evaluation=ev0, certify=bool(certify))
    fq, bq = _sublevel_spaces(system, p0, bool(certify))
    qpos = p0.values["q_min"] > 0
    unif, un = _norm_bounds(fq, bq, qpos)
    _decay_bounds(system, (fq, bq), (r, rho, qpos), unif, un)
    un["kappa_lower_limit"] = ("sup over S is +inf (derived here): S intersected with M^r is compact and contains a "
                               "minimizer of C over M^r, where P_{M^r} grad C = 0 and the limit is infinite")
    return SublevelBounds(unif, un, _ed_free_lower_bound(fq, bq, qpos), bool(bq is not None), p0)


def _sublevel_spaces(system: NetworkedSystem, p0: Any, certify: bool) -> tuple[Space, Space | None]:
    """The scalars at ``K0`` and the noise ``sigma0^2 tr R``, in floats and (certified) arb balls."""
    R = system.R
    s0 = system.sigma0
    fv = {k: np.float64(v) for k, v in p0.values.items()}
    fv["noise"] = np.float64(s0 ** 2 * float(np.trace(R)))
    fq = Space(fv, FLOAT)
    bq = None
    if certify and p0.certified:
        from flint import arb

        bv = dict(p0.balls)
        trR = arb(0)
        for x in np.diag(R):
            trR += arb(float(x))
        bv["noise"] = arb(float(s0)) ** 2 * trR
        bq = Space(bv, BALL)
    return fq, bq


def _norm_bounds(fq: Space, bq: Space | None, qpos: bool) -> tuple[dict, dict]:
    """``||Xi_K||``, ``||P_K||``, ``||E_K||_F``, ``||K||`` over S (and why one is missing)."""
    unif: dict[str, Enclosure | None] = {}
    un: dict[str, str] = {}
    if qpos:
        unif["norm_Xi"] = evaluate(_X, fq, bq, DERIVED, "||Xi_K|| <= tr Xi_K <= (C(K) - sigma0^2 tr R)/sigma_1(Q) "
                               "(Fazel et al. 2018, Lemma 13), C(K) <= C(K0)")
    else:
        unif["norm_Xi"] = None
        un["norm_Xi"] = "none known here: sigma_1(Q) = 0"
    unif["norm_P"] = evaluate(_Pb, fq, bq, DERIVED, "||P_K|| <= tr P_K <= (C(K) - sigma0^2 tr R)/mu (Fazel et al. "
                          "2018, Lemma 13)")
    unif["norm_E_F"] = evaluate(_E0, fq, bq, DERIVED, "||E_K||_F^2 <= ||R + B^T P_K B|| (C(K) - C*)/mu (Fazel et al. "
                            "2018, Lemma 11) and B^T P_K B <= (C(K)/mu) B^T B; increasing in C(K)")
    unif["norm_K"] = evaluate(_Kb, fq, bq, DERIVED, "K = (R + B^T P_K B)^{-1}(E_K + B^T P_K A), "
                          "||(R + B^T P_K B)^{-1}|| <= 1/sigma_1(R) (the bound on ||K|| of appen:equ:bound A-BK')")
    return unif, un


def _decay_bounds(system: NetworkedSystem, spaces: tuple, at: tuple, unif: dict, un: dict) -> None:
    """``||grad C||_F``, ``C_grad``, ``L_i``, ``sum_i L_i`` and the closed-loop decay over S (``at = (r, rho,
    sigma_1(Q) > 0)``), into ``unif`` (and why one is missing, into ``un``)."""
    fq, bq = spaces
    r, rho, qpos = at
    s0 = system.sigma0
    d_max = float(np.max(np.where(np.isfinite(system.graph.dist), system.graph.dist, 0.0)))
    if qpos:
        unif["norm_grad_F"] = evaluate(_Gb, fq, bq, DERIVED, "grad C = 2 E_K Xi_K: ||grad C||_F <= 2 ||E_K||_F ||Xi_K||")
        if rho is not None:
            def cg(q, dm=d_max, rh=rho):
                return _Gb(q) * q.c(rh) ** (-q.c(dm)) if q.ops is FLOAT else _Gb(q) / (q.c(rh) ** int(dm))
            unif["C_grad"] = evaluate(cg, fq, bq, DERIVED, f"every block ||[grad C]_ij||_F <= ||grad C||_F, times "
                                  f"rho^(-D) with D = {d_max:g} the largest finite distance: weak (grows like "
                                  "rho^-diameter); rho taken as exact")
        else:
            unif["C_grad"], un["C_grad"] = None, "no rate rho"
        ch = max(expected_chi(int(k)) for k in system.partition.u)
        m_r = int(system.graph.within(r).sum(axis=1).max())
        # each agent k's states lie in N_i^r for |{i : k in N_i^r}| = |N_k^r| <= m_r neighbourhoods
        if s0 > 0:
            def Lmax(q, ch=ch, s0=s0):
                return q.c(ch) * q.sqrt(_X(q)) / q.c(s0)

            def sumL(q, ch=ch, s0=s0, n=system.n, m=m_r):
                return q.c(ch) * q.sqrt(q.c(float(n * m)) * _X(q)) / q.c(s0)
            unif["L_max"] = evaluate(Lmax, fq, bq, DERIVED, "L_i = E||w_i|| E||x_{N_i^r}|| / sigma0 <= E||w_i|| "
                                 "sqrt(tr Xi_K) / sigma0 (Jensen); E||w|| from lgamma, taken as exact")
            unif["sum_L"] = evaluate(sumL, fq, bq, DERIVED, f"sum_i sqrt(tr [Xi]_(N_i^r)) <= sqrt(n m_r tr Xi_K), m_r = "
                                 f"max_k |N_k^r| = {m_r} (Cauchy-Schwarz)")
        else:
            unif["L_max"] = unif["sum_L"] = None
            un["L_max"] = un["sum_L"] = "none: sigma0 = 0, L_i is infinite at every K"

        def rate(q):
            return q.sqrt(1 - q.mu / _X(q))

        def const(q):
            return q.sqrt(_X(q) / q.mu)
        unif["closed_loop_decay_constant"] = evaluate(const, fq, bq, DERIVED, "||(A - BK)^t|| <= c q^t on S with "
                                                  "c = sqrt(X/mu), X = (C(K0) - sigma0^2 tr R)/sigma_1(Q)")
        unif["closed_loop_decay_rate"] = evaluate(rate, fq, bq, DERIVED, "q = sqrt(1 - mu/X): from "
                                              "(A-BK) Xi (A-BK)^T = Xi - Psi <= (1 - mu/||Xi||) Xi")
    else:
        for k in ("norm_grad_F", "C_grad", "L_max", "sum_L"):
            unif[k], un[k] = None, "none known here: sigma_1(Q) = 0"


def _ed_free_lower_bound(fq: Space, bq: Space | None, qpos: bool) -> Enclosure:
    """A lower bound over S of the four ED-free terms of ``condition:stepsizecondition`` (1/L-bar, natural
    reading, is uniform by construction)."""
    inv_L = evaluate(lambda q: 1 / L_bar(q, "r_max", "q_min"), fq, bq, DERIVED)
    if qpos:
        xi_b = evaluate(lambda q: _step_ed_free(q)[0], fq, bq, DERIVED)
        cv_b = evaluate(lambda q: _step_ed_free(q)[1], fq, bq, DERIVED)
        parts = [xi_b, cv_b, inv_L, Enclosure.exact(1.0, "as printed")]
        certified = all(p.certified for p in parts)
        step_free = Enclosure.minimum(parts, method=DERIVED, note=(
            "min over S of xi_perturbation, convergence, 1/L-bar (natural) and 1, from the uniform bounds "
            "(||g|| <= ||grad C||_F, ||A - BK|| <= ||A|| + ||B|| ||K||)" + ("" if certified else f"; {UNCERTIFIED}")))
    else:
        step_free = Enclosure.uncertified(math.nan, DERIVED, "undefined: sigma_1(Q) = 0")
    return step_free


# ---------------------------------------------------------------- main
@dataclass(frozen=True, eq=False)
class UniformOptions:
    """What :func:`uniform_constants` samples and fits (see its parameters)."""

    iterates: Any = ()
    optimal: lqr.OptimalController | None = None
    sdp_K: Any = None
    eta: float | None = None
    ed: EDConstants | None = None
    kappas: Sequence[int] | None = None
    sdp: bool | None = None
    certify: bool = False
    max_iterates: int | None = None
    extra: Sequence[tuple[str, Any]] = ()


def uniform_constants(system: NetworkedSystem, options: UniformOptions | None = None, *, r: float, kappa: float,
                      progress: Callable[[str], None] | None = None, **fields: Any) -> UniformConstants:
    """The theorem's uniform constants over the sample ``{K0, iterates, K*, K_sdp}`` and over ``S``.

    Parameters
    ----------
    system : NetworkedSystem
    options : UniformOptions, optional
        The sample, the fits, ``eta`` and what to certify; its fields may be given one by one
        (``iterates=run, sdp=False``):

    iterates : sequence of (t, K) or arrays, or an AlgorithmRun
        Iterates of a run (``K(0)`` first; it is the system's ``K0`` here, the level of ``S``).
    optimal : OptimalController, optional
    sdp_K : array, optional
        A precomputed structured SDP controller (in ``M^r``).
    eta : float, optional
        Step size of ``M_1 F_1``, ``M_2 F_2`` and the gap bound (default 0.001).
    ed : EDConstants, optional
        Supplies the rate ``rho`` (default: ``tab:theoretical_bound`` for the graph family, else the
        rate fitted at ``K0``) and the ``at_K0`` constants (default: :func:`.ed.ed_constants` at ``K0``).
    kappas : sequence of int, optional
        The ``kappa`` values of each fit (default ``0, ..., diam - 1``).
    sdp : bool, optional
        Solve the structured SDP for ``K_sdp`` (default: only when ``d <= 40`` and ``sdp_K`` is not given).
    certify : bool
        Enclose the uniform bounds (:mod:`netlqr_theory.certify` at ``K0``).
    max_iterates : int, optional
        Use at most this many iterates (evenly spaced, first and last kept): each costs one localized
        gradient profile.
    extra : sequence of (name, K)
        Further points of the sample (for example :func:`random_sublevel_points`); the labels then
        name them.
    r, kappa : float
        Control and communication ranges.
    progress : callable, optional

    Returns
    -------
    UniformConstants

    Raises
    ------
    InputError
        Bad ranges, iterates of the wrong shape.
    UnstableControllerError
        If ``K0`` does not stabilize.
    """
    o = options_of(UniformOptions, options, fields)
    if not isinstance(system, NetworkedSystem):
        raise InputError(f"system must be a NetworkedSystem, got {type(system).__name__}", culprit="system")
    r = check_range(r, "r")
    kappa = check_range(kappa, "kappa")
    mi = o.max_iterates
    if mi is not None and (isinstance(mi, bool) or not isinstance(mi, int) or mi < 2):
        raise InputError(f"max_iterates must be an integer >= 2, got {mi!r}", culprit="max_iterates")
    say = progress or (lambda m: None)
    opt = o.optimal if o.optimal is not None else lqr.optimal_controller(system)
    K0 = controller(system, None)
    ev0 = lqr.evaluate(system, K0)
    notes: list[str] = []
    pts = _sample(system, o, (r, K0, opt), notes, say)
    kap, rho, rho_src = _rate_and_kappas(system, o)
    smp = _measure(system, pts, (r, kap, rho, rho_src), (K0, ev0), say)
    notes += smp.notes
    # ---- uniform bounds over S
    sb = sublevel_bounds(system, r=r, rho=smp.rho, optimal=opt, certify=o.certify)
    unif, un = dict(sb.bounds), dict(sb.notes)
    unif["ed_C"] = unif["ed_rate"] = unif["ed_C_sum_L"] = None
    un.update(NO_UNIFORM_BOUND)
    base = TheoremOptions(eta=o.eta, optimal=opt, certify=bool(o.certify), oracle=False, prims=sb.primitives0,
                          prims0=sb.primitives0)
    builds, ed0 = _builds(system, smp, (base, K0, ev0), (o.ed, unif, r, kappa), notes)
    bounds = _built_bounds(system, builds, ed0, smp.rho, r)
    if ed0 is not None and not ed0.finite:
        notes.append(f"ED constants at K0: {ed0.status()}")
    if o.extra:
        notes.append(f"the sample also holds {len(o.extra)} further point(s): " + ", ".join(nm for nm, _ in o.extra)
                     + f"; '{SAMPLE_LABEL}' then includes them")
    return UniformConstants(r, kappa, smp.rho, tuple(smp.points), smp.vals, unif, un, bounds, sb.step_size_ed_free,
                            bool(sb.certified), tuple(notes))


#: Why the ED constant, its rate and their product have no bound over S here.
NO_UNIFORM_BOUND = {
    "ed_C": ("none known: lem:gradient_approximation (b) states a positive constant C without a formula; "
             "the sample maximum is a lower bound on the uniform constant. The ingredient a walk-count "
             "argument would need, a uniform closed-loop decay on S, is derived here "
             "(closed_loop_decay_constant, closed_loop_decay_rate) but the ED constant is not"),
    "ed_rate": "none known: the rate is measured at the sample points, not bounded over S",
    "ed_C_sum_L": "none known: needs a uniform ED constant C",
}


def _sample(system: NetworkedSystem, o: UniformOptions, at: tuple, notes: list[str],
            say: Callable[[str], None]) -> list[tuple[str, int | None, np.ndarray]]:
    """The sample ``{K0, iterates, K*, extra, K_sdp}`` as ``(name, t, K)`` (``at = (r, K0, optimum)``)."""
    from .trajectory import as_iterates

    r, K0, opt = at
    items = as_iterates(o.iterates) if not (isinstance(o.iterates, tuple) and not o.iterates) else []
    if items and o.max_iterates is not None and len(items) > o.max_iterates:
        idx = sorted(set(np.linspace(0, len(items) - 1, o.max_iterates).round().astype(int).tolist()))
        items = [items[i] for i in idx]
        notes.append(f"{len(idx)} of the run's iterates used (evenly spaced, max_iterates = {o.max_iterates})")
    pts: list[tuple[str, int | None, np.ndarray]] = [("K0", None, K0)]
    for t, K in items:
        Kc = controller(system, K)
        if t == 0 and np.array_equal(Kc, K0):
            continue
        pts.append((f"K({t})", t, Kc))
    pts.append(("K*", None, np.asarray(opt.K, float)))
    for nm, K in o.extra:
        if not isinstance(nm, str) or nm in ("K0", "K*", "K_sdp") or nm.startswith("K("):
            raise InputError(f"extra point names must be new strings, got {nm!r}", culprit="extra")
        pts.append((nm, None, controller(system, K)))
    if o.sdp_K is not None:
        pts.append(("K_sdp", None, controller(system, o.sdp_K)))
    elif o.sdp or (o.sdp is None and system.d <= 40):
        try:
            from ..sdp import structured_sdp_controller

            say("uniform: structured SDP controller")
            res = structured_sdp_controller(system, int(r) if math.isfinite(r) else system.n)
            if res.K is not None and res.stable:
                pts.append(("K_sdp", None, np.asarray(res.K, float)))
            else:
                notes.append(f"structured SDP gave no stabilizing controller (status {res.status})")
        except (NetlqrError, np.linalg.LinAlgError, ImportError) as exc:   # optional: reported, not raised
            notes.append(f"structured SDP not available: {type(exc).__name__}: {exc}")
    else:
        notes.append("K_sdp not in the sample (sdp=False, or d > 40 without sdp_K)")
    return pts


def _rate_and_kappas(system: NetworkedSystem, o: UniformOptions) -> tuple[tuple, float | None, str | None]:
    """The ``kappa`` values of each fit and the rate ``rho`` (the given ED constants', else the table's)."""
    diam = system.graph.diameter
    top = int(diam) if math.isfinite(diam) else system.n
    kap = tuple(range(0, max(top, 1))) if o.kappas is None else tuple(sorted({int(k) for k in o.kappas}))
    rho = None if o.ed is None else o.ed.rho
    rho_src = "the given ED constants" if rho is not None else None
    if rho is None:
        rho = table_rho(system)
        rho_src = "tab:theoretical_bound (graph family)" if rho is not None else None
    return kap, rho, rho_src


@dataclass(eq=False)
class _Measured:
    """The constants at every point of the sample (:func:`_measure`)."""

    points: list
    vals: dict
    profiles: list
    Ls: list
    rho: float | None
    kappas: tuple
    notes: list


def _measure(system: NetworkedSystem, pts: list, fit: tuple, at_K0: tuple, say: Callable[[str], None]) -> _Measured:
    """Each constant of :data:`UNIFORM_CONSTANTS` and :data:`NORMS` at every point (``fit = (r, kappas,
    rho, source of rho)``; without a rate, ``rho`` is fitted at ``K0``)."""
    r, kap, rho, rho_src = fit
    K0, ev0 = at_K0
    names = list(UNIFORM_CONSTANTS) + list(NORMS)
    vals = {k: np.full(len(pts), np.nan) for k in names}
    m = _Measured([], vals, [], [], rho, kap, [])
    mask = system.mask(r)
    C0 = ev0.cost
    for i, (name, t, K) in enumerate(pts):
        say(f"uniform: {name}")
        try:
            ev = ev0 if i == 0 else lqr.evaluate(system, K)
        except UnstableControllerError:
            m.notes.append(f"{name} is not stabilizing: left out of the sample")
            m.points.append(SamplePoint(name, t, math.inf, False, bool(np.all(K[~mask] == 0))))
            m.profiles.append(None)
            m.Ls.append(np.full(system.n, np.nan))
            continue
        m.points.append(SamplePoint(name, t, float(ev.cost), bool(ev.cost <= C0 * (1 + 1e-12)),
                                    bool(np.all(K[~mask] == 0))))
        L = policy_score_bounds(system, K, r=r, Xi=ev.Xi)
        m.Ls.append(L)
        _norms_at(vals, i, system, (K, ev, L), m.rho)
        prof = _localized_profile(system, K, kap, r, ev) if np.all(np.isfinite(L)) else None
        m.profiles.append(prof)
        if prof is not None:
            vals["ed_rate"][i] = _rate(prof, L, kap)
            if i == 0 and m.rho is None:
                m.rho = vals["ed_rate"][0] if 0 < vals["ed_rate"][0] < 1 else None
                rho_src = "fitted at K0 (log-linear)" if m.rho is not None else None
                if m.rho is not None:
                    vals["C_grad"][0] = gradient_sed_constant(system, ev.gradient, m.rho)
            if m.rho is not None:
                vals["ed_C"][i] = _fit(prof, L, m.rho, kap)
                vals["ed_C_sum_L"][i] = vals["ed_C"][i] * vals["sum_L"][i]
    if not math.isfinite(sum(float(np.sum(L)) for L in m.Ls[:1])):
        m.notes.append("sigma0 = 0: L_i is infinite at every point, the ED constant is not fitted")
    if m.rho is None:
        m.notes.append("no decay rate: the graph is not a family of tab:theoretical_bound, no rate in the given "
                       "ED constants, and none could be fitted at K0")
    else:
        m.notes.append(f"rho = {m.rho:.6g} from {rho_src}")
    outS = [p.name for p in m.points if not p.in_sublevel_set]
    if outS:
        m.notes.append(f"outside S = {{C(K) <= C(K0)}} (left out of the sample maxima): {', '.join(outS)}")
    return m


def _norms_at(vals: dict, i: int, system: NetworkedSystem, point: tuple, rho: float | None) -> None:
    """The score bounds, the norms and ``C_grad`` at one point of the sample (``point = (K, evaluation, L)``)."""
    K, ev, L = point
    vals["L_max"][i] = float(np.max(L))
    vals["sum_L"][i] = float(np.sum(L))
    vals["norm_Xi"][i] = norm2(ev.Xi)
    vals["norm_P"][i] = norm2(ev.P)
    vals["norm_E_F"][i] = float(np.linalg.norm(ev.E))
    vals["norm_K"][i] = norm2(K)
    vals["norm_grad_F"][i] = float(np.linalg.norm(ev.gradient))
    if rho is not None:
        vals["C_grad"][i] = gradient_sed_constant(system, ev.gradient, rho)


def _builds(system: NetworkedSystem, m: _Measured, base: tuple, given: tuple, notes: list[str]
            ) -> tuple[dict, EDConstants | None]:
    """The theorem's constants on which the bounds are built, with ``C_grad``: at ``K0`` (the same fit as
    at the other points), as given, at the sample maxima and with the uniform ``L_i``; and the ED
    constants as given (or their default at ``K0``)."""
    opts, K0, ev0 = base
    ed, unif, r, kappa = given
    rho, kap, vals, Ls, profiles = m.rho, m.kappas, m.vals, m.Ls, m.profiles
    tc_given = theorem_constants(system, K0, opts, r=r, kappa=kappa, ed=ed)
    if rho is not None and math.isfinite(vals["ed_C"][0]):
        ed_fit0 = ed_constants(system, K0, r=r, C=float(vals["ed_C"][0]), rho=rho, L=Ls[0], evaluation=ev0)
        builds: dict[str, Any] = {"at_K0": (theorem_constants(system, K0, opts, r=r, kappa=kappa, ed=ed_fit0),
                                            float(vals["C_grad"][0]))}
        if ed is not None:
            builds["given"] = (tc_given, tc_given.C_grad.value)
    else:
        builds = {"at_K0": (tc_given, tc_given.C_grad.value)}
    inS = [i for i, p in enumerate(m.points) if p.in_sublevel_set]
    if rho is not None and inS and np.isfinite(vals["ed_C"][inS]).any():
        uncert = dataclasses.replace(opts, certify=False)
        L_s = np.nanmax(np.array([Ls[i] for i in inS]), axis=0)
        C_s = max(_fit(profiles[i], L_s, rho, kap) for i in inS if profiles[i] is not None)
        ed_s = ed_constants(system, K0, r=r, C=C_s, rho=rho, L=L_s, evaluation=ev0)
        cg = float(np.nanmax(vals["C_grad"][inS]))
        builds["sample_max"] = (theorem_constants(system, K0, uncert, r=r, kappa=kappa, ed=ed_s), cg)
        if unif.get("L_max") is not None and unif.get("sum_L") is not None:
            # L_i replaced by the certified uniform bound (every agent: the max), C refitted to it
            Lu = np.full(system.n, unif["L_max"].value)
            C_u = max(_fit(profiles[i], Lu, rho, kap) for i in inS if profiles[i] is not None)
            ed_u = ed_constants(system, K0, r=r, C=C_u, rho=rho, L=Lu, evaluation=ev0)
            builds["uniform_L"] = (theorem_constants(system, K0, uncert, r=r, kappa=kappa, ed=ed_u), cg)
    else:
        notes.append("no sample maximum of the ED constant (sigma0 = 0, no rate, or no localized gradient): "
                     "the bounds built on it are given at K0 only")
    return builds, tc_given.ed


def _built_bounds(system: NetworkedSystem, builds: dict, ed0: EDConstants | None, rho: float | None,
                  r: float) -> dict:
    """Each bound of :data:`BUILT_BOUNDS` on each build, labelled with what it rests on (``ed0``: the ED
    constants as given, or their default at ``K0``)."""
    n_out = int((~system.graph.within(r)).sum(axis=1).max())
    src_C = ed0.source_C if ed0 is not None else "none"
    given_label = (f"the ED constants given (C: {src_C}): " + (AT_K0_LABEL if src_C.startswith("fitted") else
                                                               "not shown to hold uniformly on S"))
    k0_label = (f"ED constant C fitted at K0 with rho = {rho:.6g} and the kappas of the sample: {AT_K0_LABEL}"
                if "given" in builds else given_label)
    bounds: dict[str, dict[str, Enclosure]] = {}
    for key, (tc, cgrad) in builds.items():
        rd = "derived"
        M2 = _m2f2(system, tc, cgrad, n_out)
        gap = tc.epsilon + tc.T_factor.value * (tc.M1F1[rd].value + M2) if math.isfinite(M2) else math.nan
        lab = {"at_K0": k0_label, "given": given_label, "sample_max": SAMPLE_LABEL}.get(key, UNIFORM_L_LABEL)
        vals_b = {
            "K2_stabilizing": tc.step_size[rd].terms["K2_stabilizing"],
            "kappa_lower_limit": tc.kappa_lower_limit["as_printed"],
            "M1F1": tc.M1F1[rd],
            "M2F2": Enclosure.uncertified(M2, DERIVED, f"M_2 F_2 rho^r with C_grad = {cgrad:.6g}"),
            "gap_bound": Enclosure.uncertified(gap, "as printed (M_1 F_1, M_2 F_2 derived here)"),
        }
        for bname, num in vals_b.items():
            bounds.setdefault(bname, {})[key] = _labelled(num, lab, certified=key in ("at_K0", "given"))
    return bounds


def _labelled(num: Enclosure, label: str, *, certified: bool) -> Enclosure:
    """A bound built on the constants, with the label of what it rests on (its enclosure kept only where
    ``certified``: the bounds at ``K0`` and from the given constants)."""
    certified = certified and num.certified
    note = label if (num.note is None or not certified) else f"{label}; {num.note}"
    if not certified and UNCERTIFIED not in note:
        note += f"; {UNCERTIFIED}"
    return num.with_note(note) if certified else Enclosure.uncertified(num.value, num.reading, note)


def random_sublevel_points(system: NetworkedSystem, *, r: float, count: int, seed: int = 0,
                           scale: float | None = None) -> list[tuple[str, np.ndarray]]:
    """``count`` controllers of ``M^r`` inside ``S = {C(K) <= C(K0)}``: ``K0 + s D`` with ``D`` standard normal
    on the entries of ``M^r`` times ``scale`` (default: the largest entry of ``K*``, or 1), ``s`` halved from 1
    until ``K0 + s D`` stabilizes with ``C <= C(K0)`` (seeded, reproducible).

    >>> from netlqr_theory import lqr
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=5, sigma0=0.1)
    >>> pts = random_sublevel_points(sys, r=1, count=2, seed=3)
    >>> [nm for nm, K in pts], all(lqr.cost(sys, K) <= lqr.cost(sys, sys.K0) for _, K in pts)
    (['random 1', 'random 2'], True)
    """
    r = check_range(r, "r")
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        raise InputError(f"count must be a non-negative integer, got {count!r}", culprit="count")
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    K0 = controller(system, None)
    C0 = lqr.evaluate(system, K0).cost
    mask = system.mask(r)
    if scale is None:
        kmax = float(np.abs(lqr.optimal_controller(system).K).max())
        scale = kmax if kmax > 0 else 1.0
    out: list[tuple[str, np.ndarray]] = []
    tries = 0
    while len(out) < count and tries < 50 * max(count, 1):
        tries += 1
        D = np.where(mask, rng.standard_normal(K0.shape), 0.0) * scale
        s = 1.0
        for _ in range(30):
            K = K0 + s * D
            if lqr.is_stabilizing(system, K) and lqr.evaluate(system, K).cost <= C0:
                out.append((f"random {len(out) + 1}", K))
                break
            s *= 0.5
    return out


def _m2f2(system: NetworkedSystem, tc: Any, cgrad: float, n_out: int) -> float:
    """``M_2 F_2(C(K0)) rho^r`` (:func:`.constants.M2F2`, the derived reading of :func:`.theorem_constants`)
    with ``C_grad = cgrad``: ``x = eta n max_i |N_i^{-r}| C_grad rho^r``, in floating point."""
    rho = tc.ed.rho
    if rho is None or not math.isfinite(cgrad):
        return math.nan
    p = tc.primitives0.values
    x = tc.eta * system.n * n_out * cgrad * rho ** tc.r
    q = Space({k: np.float64(p[k]) for k in ("C_star", "mu", "q_min")} |
              {"C": np.float64(p["C0"]), "norm_Rc": np.float64(p["norm_Rc0"])}, FLOAT)
    with np.errstate(all="ignore"):
        return float(M2F2(q, np.float64(x)))


__all__ = ["SAMPLE_LABEL", "UNIFORM_CONSTANTS", "NORMS", "BUILT_BOUNDS", "SamplePoint", "UniformConstants",
           "UniformOptions",
           "uniform_constants", "SublevelBounds", "sublevel_bounds", "random_sublevel_points"]
