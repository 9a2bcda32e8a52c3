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


@dataclass(frozen=True)
class DecaySettings:
    """The ranges of the decay checks of one controller (:func:`analyze_controller`).

    Attributes
    ----------
    t_max : int
        Powers ``t = 1..t_max`` of ``A - B K`` for Lemma 1.
    walk_t_max : int
        Walk lengths ``t = 0..walk_t_max`` for Lemma 2.
    powers : tuple of int
        The powers whose SED is fitted.
    certify : bool
        Rigorous rounding bounds for the block norms (Lemma 1, the interaction condition, the SED fits).
    lemma1_kappas, ed_kappas, gradient_kappas : tuple of int or None
        The ``kappa`` checked (``None``: each check's default range).
    lemma1_reading : str
        One of :data:`~netlqr_theory.decay.common.LEMMA1_READINGS`.
    ed_agents, gradient_agents : tuple of int or None
        The agents of the ED measurement and of the gradient errors (``None``: all).

    >>> DecaySettings(t_max=5).powers
    (1, 2, 5, 10)
    """

    t_max: int = 20
    walk_t_max: int = 20
    powers: tuple[int, ...] = (1, 2, 5, 10)
    certify: bool = True
    lemma1_kappas: tuple[int, ...] | None = None
    lemma1_reading: str = "exact"
    ed_kappas: tuple[int, ...] | None = None
    ed_agents: tuple[int, ...] | None = None
    gradient_kappas: tuple[int, ...] | None = None
    gradient_agents: tuple[int, ...] | None = None


@dataclass(frozen=True)
class SharedResults:
    """What other parts of a run already computed for one controller, used instead of computing it again.

    Attributes
    ----------
    evaluation : lqr.Evaluation or None
        The floating evaluation of ``K``.
    certified : certify.CertifiedEvaluation or None
        Makes the SED fits of ``P_K``, ``Xi_K`` and ``grad C`` certified.
    ed : EDMeasurement or None
        The controller's one ED fit (:func:`~netlqr_theory.decay.measurement.fitted_decay`).
    solver : mateqn.LyapunovSolver or None
        The closed-loop solver of ``K`` (:func:`netlqr_theory.lqr.closed_loop_solver`) that the per-agent
        measurements share (the ED fit's, when it was made with it).
    """

    evaluation: Any = None
    certified: Any = None
    ed: EDMeasurement | None = None
    solver: Any = None


def _evaluation(system: Any, K: np.ndarray, given: Any) -> tuple[Any, float]:
    """``(evaluation or None, rho(A - B K))``: the given evaluation of this ``K``, else a new one (which
    decides stability and gives rho without a separate eigvals)."""
    if given is not None and np.array_equal(getattr(given, "K", None), K):
        return given, float(given.spectral_radius)
    try:
        ev = evaluate(system, K)
        return ev, float(ev.spectral_radius)
    except UnstableControllerError:
        return None, spectral_radius(closed_loop(system, K))


def analyze_controller(system: Any, K: Any, name: str = "K", settings: DecaySettings | None = None, *,
                       shared: SharedResults | None = None, progress: Any = None) -> ControllerDecay:
    """All decay checks of one controller.

    Lemma 1 and Lemma 2 need no stability; the ED measurement, the gradient
    error and the SED fits of ``P_K``, ``Xi_K``, ``grad C`` need a stabilizing
    ``K`` (``None`` otherwise).  ``statements`` records the implication of each
    lemma on this instance (:func:`_statement`).  ``settings`` gives the ranges
    (:class:`DecaySettings`); ``shared`` what is already computed for ``K``
    (:class:`SharedResults`); ``progress(message)`` is called before each check.

    One pass over the powers of ``A - B K`` serves Lemma 1, the SED fits of the powers, the
    interaction condition and the SED fit of ``A - B K`` (the rounding bound of ``fl(A - B K)`` is
    computed once).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=6)
    >>> a = analyze_controller(s, s.K0, "K0", DecaySettings(t_max=5))
    >>> a.lemma1.verdict, a.statements["lemma1"]["verdict"], a.ed.rho < 1
    ('violated', 'vacuous', True)
    """
    t0 = time.perf_counter()
    st = settings if settings is not None else DecaySettings()
    sh = shared if shared is not None else SharedResults()
    K = as_controller(system, K)
    ev, rho_cl = _evaluation(system, K, sh.evaluation)
    stable = ev is not None and rho_cl < 1
    say = progress or (lambda m: None)
    say(f"{name}: Lemma 1 (powers t = 1..{st.t_max})")
    kept: dict[int, tuple] = {}
    l1 = lemma1_check(system, K, t_max=st.t_max, kappas=st.lemma1_kappas, certify=st.certify,
                      reading=st.lemma1_reading, powers=_kept_powers(system, K, st, kept))
    say(f"{name}: Lemma 2 (walk counts)")
    F1, E1 = kept.get(1, (None, None))
    l2 = lemma2_check(system, K, t_max=st.walk_t_max, closed_loop=(F1, E1) if st.certify and F1 is not None else None)
    ed = ge = None
    sed: dict = {}
    if stable:
        say(f"{name}: exponential decay of Q_K^i")
        solver = sh.solver
        if solver is None and (sh.ed is None or st.gradient_agents is not None):
            solver = closed_loop_solver(system, K)        # one per controller, shared by the per-agent checks
        ed = sh.ed if sh.ed is not None else measure_ed(system, K, kappas=st.ed_kappas, agents=st.ed_agents,
                                                        progress=lambda m: say(f"{name}: {m}"), solver=solver)
        say(f"{name}: localized gradient errors")
        ge = gradient_error_profile(system, K, kappas=st.gradient_kappas, agents=st.gradient_agents, evaluation=ev,
                                    solver=solver)
        say(f"{name}: SED fits")
        E_cl = E1 if F1 is not None and np.array_equal(F1, ev.closed_loop) else None
        sed = dict(controller_sed(system, K, evaluation=ev, certified=sh.certified, certify=st.certify,
                                  closed_loop_bound=E_cl))
    if st.powers:
        sed["powers"] = power_sed(system, K, st.powers, certify=st.certify,
                                  powers={t: v for t, v in kept.items() if t in st.powers})
    l1_rho = l1.rho if (l1.rho is not None and l1.rho < 1) else None
    statements = {"lemma1": _statement(l1.verdict, l1_rho, ed), "lemma2": _statement(l2.verdict, l2.rho, ed),
                  "lemma2_tightest": _statement(l2.verdict_tightest, l2.rho_tightest, ed)}
    return ControllerDecay(name, float(rho_cl), bool(stable), l1, l2, ed, ge, sed, statements,
                           time.perf_counter() - t0)


def _kept_powers(system: Any, K: np.ndarray, st: DecaySettings, kept: dict):
    """The powers of ``A - B K`` for Lemma 1, keeping ``t = 1`` and the SED powers in ``kept``."""
    keep = {1} | {int(t) for t in st.powers or ()}
    for t, M, E in closed_loop_powers(system.A, system.B, K, st.t_max, error_bounds=st.certify):
        if t in keep:
            kept[t] = (M, E)
        yield t, M, E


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

__all__ = ["ControllerDecay", "DecaySettings", "SharedResults", "analyze_controller", "decay_controllers"]
