"""Every decay check on one controller (:func:`analyze_controller`) and the controllers checked.

:func:`decay_controllers` gives ``K0`` (if it stabilizes), ``K_star`` (DARE),
``K_sdp`` (optional) and extra controllers by name.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import NetlqrError, UnstableControllerError
from ..lqr import closed_loop, closed_loop_solver, evaluate, optimal_controller, spectral_radius
from ..sed import SEDFit, closed_loop_powers, controller_sed, power_sed
from .common import as_controller, to_json
from .gradient import GradientErrorProfile, gradient_error_profile
from .lemma1 import Lemma1Check, lemma1_check
from .lemma2 import Lemma2Check, lemma2_check
from .measurement import EDMeasurement, measure_ed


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
        return to_json({"spectral_radius": self.spectral_radius, "stabilizing": self.stabilizing,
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
    if hyp == "vacuous":
        return {"verdict": "vacuous", "note": "the hypotheses constrain nothing on this graph (no pair at kappa "
                                              "and kappa + 1 hops): the lemma promises no particular rate"}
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
                       progress: Any = None, ed: EDMeasurement | None = None) -> ControllerDecay:
    """All decay checks of one controller.

    Lemma 1 and Lemma 2 need no stability; the ED measurement, the gradient
    error and the SED fits of ``P_K``, ``Xi_K``, ``grad C`` need a stabilizing
    ``K`` (``None`` otherwise).  ``statements`` records the implication of each
    lemma on this instance (:func:`_statement`).  ``gradient_agents`` restricts
    the gradient errors to those agents (default: all); ``progress(message)``
    is called before each check; ``ed`` is an ED measurement of ``K`` already made
    (:func:`~netlqr_theory.decay.measurement.fitted_decay`), used instead of measuring again.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=6)
    >>> a = analyze_controller(s, s.K0, "K0", t_max=5)
    >>> a.lemma1.verdict, a.statements["lemma1"]["verdict"], a.ed.rho < 1
    ('violated', 'vacuous', True)
    """
    t0 = time.perf_counter()
    K = as_controller(system, K)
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
    given_ed, ed, ge = ed, None, None
    sed: dict = {}
    if stable:
        say(f"{name}: exponential decay of Q_K^i")
        # the closed-loop solver of K, owned here and shared by the two per-agent measurements (large systems)
        solver = closed_loop_solver(system, K) if (ed_agents is not None or gradient_agents is not None) else None
        ed = given_ed if given_ed is not None else measure_ed(system, K, kappas=ed_kappas, agents=ed_agents,
                                                              progress=lambda m: say(f"{name}: {m}"), evaluation=ev,
                                                              solver=solver)
        say(f"{name}: localized gradient errors")
        ge = gradient_error_profile(system, K, kappas=gradient_kappas, agents=gradient_agents, evaluation=ev,
                                    solver=solver)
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
        out[str(k)] = as_controller(system, v)
    return out


def _sdp_controller(system: Any, result: Any = None) -> np.ndarray | None:
    """``K_sdp`` of :func:`netlqr_theory.sdp.sdp_controller` (optional: ``None`` when the module is missing,
    the solve fails or ``K_sdp`` does not stabilize).  ``result`` reuses an existing ``SdpResult``."""
    if result is None:
        try:
            from ..sdp import sdp_controller
        except ImportError:
            return None
        try:
            result = sdp_controller(system)
        except (NetlqrError, np.linalg.LinAlgError):   # reported by the sdp section; here K_sdp is just absent
            return None
    if not getattr(result, "solved", False) or getattr(result, "K", None) is None:
        return None
    return np.asarray(result.K, float)

__all__ = ["ControllerDecay", "analyze_controller", "decay_controllers"]
