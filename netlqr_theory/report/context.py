"""The typed context of one ``netlqr verify`` run: its settings and the results sections share.

:class:`VerifySettings` holds what the user chose (``kappa``, ``r``, ``eta``,
``T``, ``epsilon``, the source of the exponential-decay constants, the run
length and the SDP options), validated once at the boundary with
:mod:`netlqr_theory.validate`.  :class:`VerifyContext` holds the system, the
settings and every result that more than one section reads, as named fields:
the DARE optimum, the evaluation of ``K0``, the Algorithm 1 run, the
controllers the decay section checks, the SDP solution (solved at most once,
with the user's route and time limit), the certified evaluations, the summary
lines and the errors met on the way.  Nothing passes between sections by
string keys.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Callable

import numpy as np

from ..bounds.settings import ED_SOURCES, PAPER_SETTINGS, BoundsSettings
from ..bounds.verdicts import stabilize_hint
from ..errors import InputError, UnstableControllerError
from ..system import NetworkedSystem
from ..validate import check_int, check_real

#: The verdict words of every check.
VERDICTS = ("holds", "violated", "vacuous", "inconclusive")
#: Largest number of Algorithm 1 steps the report's algorithm section runs (``netlqr verify --iterates``).
MAX_ITERATES = 100_000

#: The hint at the default r = 2.
STABILIZE_HINT = stabilize_hint(2)


@dataclass(frozen=True)
class VerifySettings:
    """What one verification checks the theorem at.

    Parameters
    ----------
    kappa, r : int
        Communication and control ranges (non-negative integers; default 2, the smallest value of
        the paper's lists).
    eta : float
        Step size (default the paper's 0.001).
    T : int
        Number of steps of the theorem (default the paper's 4000).
    epsilon : float or None
        Target accuracy of ``result:performance of C(K(T))``; ``None``: ``1e-3 C(K*)``.
    ed_constants : {"auto", "table", "walks", "fitted", "given"}
        Source of the exponential-decay constants ``(C, rho)``; ``given`` needs ``ed_C`` and ``ed_rho``
        (giving them implies ``given``).
    iterates : int or None
        Steps of the Algorithm 1 run that the decay and bounds sections check (``None``: 100 for up
        to 200 agents, else 0).
    sdp, sdp_route, sdp_time_limit
        Whether to solve the SDP for the optimal controller, with which route and time limit.

    >>> VerifySettings(kappa=3).kappa, VerifySettings().defaults
    (3, ('kappa', 'r', 'eta', 'T', 'epsilon', 'ed_constants'))
    >>> VerifySettings(ed_C=2.0, ed_rho=0.5).ed_constants
    'given'
    """

    kappa: int = PAPER_SETTINGS["kappa"]
    r: int = PAPER_SETTINGS["r"]
    eta: float = PAPER_SETTINGS["eta"]
    T: int = PAPER_SETTINGS["T"]
    epsilon: float | None = None
    ed_constants: str = "auto"
    ed_C: float | None = None
    ed_rho: float | None = None
    iterates: int | None = None
    sdp: bool = False
    sdp_route: str = "auto"
    sdp_time_limit: float = 60.0

    def __post_init__(self) -> None:
        put = object.__setattr__
        theorem = BoundsSettings(kappa=self.kappa, r=self.r, eta=self.eta, T=self.T, epsilon=self.epsilon,
                                 ed_constants=self.ed_constants, ed_C=self.ed_C, ed_rho=self.ed_rho)
        for k in ("kappa", "r", "eta", "T", "epsilon", "ed_constants", "ed_C", "ed_rho"):
            put(self, k, getattr(theorem, k))         # the theorem's parameters: one validator (BoundsSettings)
        if self.iterates is not None:
            put(self, "iterates", check_int(self.iterates, "iterates", minimum=0, maximum=MAX_ITERATES))
        if not isinstance(self.sdp, (bool, np.bool_)):
            raise _input(f"sdp must be True or False, got {self.sdp!r}", "sdp")
        put(self, "sdp_time_limit", check_real(self.sdp_time_limit, "sdp_time_limit", positive=True))

    @property
    def defaults(self) -> tuple[str, ...]:
        """The theorem's settings left at their defaults (the paper's values where the paper has one)."""
        d = VerifySettings.__dataclass_fields__
        return tuple(k for k in ("kappa", "r", "eta", "T", "epsilon", "ed_constants")
                     if getattr(self, k) == d[k].default)

    def is_paper_settings(self, system: NetworkedSystem) -> bool:
        """True exactly when ``system`` is one of the paper's systems and ``kappa``, ``r``, ``eta``, ``T``
        are values the paper uses (Section V-A)."""
        paper = system.meta.get("paper") if isinstance(system.meta, dict) else None
        if not paper:
            return False
        return (self.kappa in paper.get("kappa_values", ()) and self.r in paper.get("r_values", ())
                and self.eta == paper.get("eta") and self.T == paper.get("T"))

    def to_dict(self, system: NetworkedSystem | None = None) -> dict:
        """The JSON ``settings`` object (exact values: integers as integers)."""
        out = {"kappa": self.kappa, "r": self.r, "eta": self.eta, "T": self.T, "epsilon": self.epsilon,
               "ed_constants": {"source": self.ed_constants, "C": self.ed_C, "rho": self.ed_rho},
               "iterates": self.iterates, "defaults": list(self.defaults)}
        if system is not None:
            out["sigma0"] = system.sigma0
            out["paper_settings"] = self.is_paper_settings(system)
        return out


def _input(message: str, culprit: str):
    from ..errors import InputError

    return InputError(message, culprit=culprit)


@dataclass(frozen=True)
class SummaryEntry:
    """One line of a report's summary: a statement checked, its verdict and why, and what it rests on.

    ``key`` names the line (unique in a report; :mod:`netlqr_theory.report.lines` lists them),
    ``depends_on`` the keys of the lines it uses, ``assumes`` the keys of the inputs it takes on trust
    (``report.assumptions``), ``certified`` is true only if it and everything it depends on is certified,
    and ``verdict_text`` is the verdict as said ("holds, assuming ...").
    """

    label: str
    statement: str
    verdict: str
    reason: str
    section: str = ""
    key: str = ""
    depends_on: tuple = ()
    assumes: tuple = ()
    certified: bool = False
    verdict_text: str = ""

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise InputError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}", culprit="verdict")
        if not self.verdict_text:
            object.__setattr__(self, "verdict_text", self.verdict)

    @classmethod
    def from_claim(cls, c: Any) -> "SummaryEntry":
        """The line of a propagated :class:`~netlqr_theory.report.claims.Claim`."""
        return cls(c.label, c.statement, c.verdict, c.reason, c.section, c.key, tuple(c.depends_on),
                   tuple(c.assumes), bool(c.certified), c.verdict_text)

    def to_dict(self) -> dict:
        return {"label": self.label, "statement": self.statement, "verdict": self.verdict,
                "reason": self.reason, "section": self.section, "key": self.key,
                "depends_on": list(self.depends_on), "assumes": list(self.assumes), "certified": self.certified,
                "verdict_text": self.verdict_text}


@dataclass(frozen=True)
class RecordedError:
    """An exception a section met and turned into a label or a verdict: kept, and shown in the report."""

    section: str
    what: str
    error: str

    def to_dict(self) -> dict:
        return {"section": self.section, "what": self.what, "error": self.error}


@dataclass(eq=False)
class VerifyContext:
    """Shared state of one ``verify`` run (see the module docstring).

    Attributes
    ----------
    system : NetworkedSystem
    settings : VerifySettings
    certify : bool
        False with ``--no-certify``: sections skip certification and label their numbers uncertified.
    progress : callable or None
        ``progress(message)`` reports progress (handed as it is to the sections; :meth:`say` here).
    run : AlgorithmRun or None
        The algorithm section's Algorithm 1 run (every iterate kept), ``None`` if none was made.
    run_records : bounds.trajectory.TrajectoryRecorder or None
        The run's per-iterate scalars, when the run recorded them (``None`` on the modal fast path).
    controllers : dict
        Extra controllers (name -> K) the decay section checks (the run's last iterate ``K_alg``).
    errors : list of RecordedError
        Exceptions turned into labels or verdicts (:meth:`record_error`).
    budget : dict or None
        Overrides of the bounds section's empirical work (:data:`netlqr_theory.bounds.section.BUDGETS`).
    certification : certify.section.CertificationLog
        What the enclosures attached by the sections leave for the ``certification`` section.
    """

    system: NetworkedSystem
    settings: VerifySettings = field(default_factory=VerifySettings)
    certify: bool = True
    progress: Callable[[str], None] | None = None
    run: Any = None
    run_records: Any = None
    controllers: dict = field(default_factory=dict)
    errors: list = field(default_factory=list)
    section: str = ""
    budget: dict | None = None
    certification: Any = None
    _certified: dict = field(default_factory=dict, repr=False)
    _evaluations: dict = field(default_factory=dict, repr=False)
    _solvers: dict = field(default_factory=dict, repr=False)
    _ed_fits: dict = field(default_factory=dict, repr=False)
    _sdp: Any = field(default=None, repr=False)
    _sdp_solves: int = field(default=0, repr=False)

    def __post_init__(self) -> None:
        if self.certification is None:
            from ..certify.section import CertificationLog

            self.certification = CertificationLog()

    # --------------------------------------------------------------- reporting
    def say(self, message: str) -> None:
        """Report progress (nothing without a progress callable)."""
        if self.progress is not None:
            self.progress(message)

    def record_error(self, what: str, exc: BaseException) -> str:
        """Keep ``exc`` (met while computing ``what``) for the report; returns a one-line description."""
        text = f"{type(exc).__name__}: {exc}"
        self.errors.append(RecordedError(self.section, what, text))
        return text

    @property
    def paper_settings(self) -> bool:
        """True when the system is a paper system checked at the paper's settings."""
        return self.settings.is_paper_settings(self.system)

    # ----------------------------------------------------------- shared results
    @cached_property
    def optimal(self):
        """The DARE optimum (:class:`~netlqr_theory.lqr.OptimalController`)."""
        from ..lqr import optimal_controller

        return optimal_controller(self.system)

    @cached_property
    def initial(self):
        """:class:`~netlqr_theory.lqr.Evaluation` of ``K0``, or ``None`` if ``K0`` does not stabilize."""
        from ..lqr import evaluate

        try:
            return evaluate(self.system, self.system.K0)
        except UnstableControllerError:
            return None

    @cached_property
    def initial_spectral_radius(self) -> float:
        from ..lqr import closed_loop, spectral_radius

        if not np.any(self.system.K0):                # A - B 0 = A
            return open_loop_rho(self.system)
        return spectral_radius(closed_loop(self.system, self.system.K0))

    def evaluation(self, name: str, K: np.ndarray):
        """The floating evaluation (:func:`netlqr_theory.lqr.evaluate`) of the controller ``name``, made once
        and shared by the sections (``K0``'s and the optimum's are the ones the context holds); ``None``
        when ``K`` does not stabilize.  Its ``solver`` is the one closed-loop solver of the controller."""
        K = np.asarray(K, float)
        hit = self._evaluations.get(name)
        if hit is not None and np.array_equal(hit[0], K):
            return hit[1]
        ev = None
        if "optimal" in self.__dict__ and np.array_equal(K, self.optimal.K):
            ev = self.optimal.evaluation
        elif np.array_equal(K, self.system.K0):
            ev = self.initial
        else:
            from ..lqr import evaluate

            try:
                ev = evaluate(self.system, K)
            except UnstableControllerError:
                ev = None
        self._evaluations[name] = (K.copy(), ev)
        return ev

    def certified_evaluation(self, name: str, K: np.ndarray):
        """``certify.certified_evaluation(system, K)``, computed once per controller name and shared by
        the sections; ``None`` when certification failed, with the error recorded (:attr:`errors`)."""
        if name not in self._certified:
            from ..certify import certified_evaluation
            from ..errors import NetlqrError

            try:   # centred on the floating evaluation the context holds
                self._certified[name] = certified_evaluation(self.system, K, evaluation=self.evaluation(name, K))
            except (NetlqrError, ArithmeticError, np.linalg.LinAlgError) as exc:
                self.record_error(f"certified evaluation of {name}", exc)
                self._certified[name] = None
        return self._certified[name]

    def closed_loop_solver(self, name: str, K: np.ndarray):
        """The prepared solver of ``A - B K`` (:func:`netlqr_theory.lqr.closed_loop_solver`) of the controller
        ``name``, made once and shared by its per-agent measurements; ``None`` when ``K`` does not stabilize."""
        K = np.asarray(K, float)
        hit = self._solvers.get(name)
        if hit is None or not np.array_equal(hit[0], K):
            from ..lqr import closed_loop_solver

            try:
                hit = (K.copy(), closed_loop_solver(self.system, K))
            except UnstableControllerError:
                hit = (K.copy(), None)
            self._solvers[name] = hit
        return hit[1]

    def ed_fit(self, name: str, K: np.ndarray):
        """The one ED fit of a controller (:func:`netlqr_theory.decay.fitted_decay`), made once per
        controller name with the controller's one closed-loop solver (:meth:`closed_loop_solver`) and
        shared by the decay section and the bounds section's ``fitted`` source."""
        if name not in self._ed_fits:
            from ..decay import fitted_decay

            solver = self.closed_loop_solver(name, K)
            try:
                self._ed_fits[name] = None if solver is None else fitted_decay(self.system, K, solver=solver)
            except UnstableControllerError:            # no local Q function: nothing to fit
                self._ed_fits[name] = None
        return self._ed_fits[name]

    @cached_property
    def _optimal_bracket(self):
        from ..certify.bracket import optimal_cost_bracket

        opt = self.optimal
        return optimal_cost_bracket(self.system, opt, certified=self.certified_evaluation("K_star", opt.K))

    def optimal_bracket(self):
        """``certify.optimal_cost_bracket`` of the optimum, computed once."""
        return self._optimal_bracket

    def sdp_result(self):
        """The SDP-derived optimal controller (:func:`netlqr_theory.sdp.sdp_controller`) with the user's
        route and time limit, solved at most once per run (the sdp and decay sections share it)."""
        if self._sdp is None:
            from ..sdp import sdp_controller

            s = self.settings
            self.say(f"sdp: solving ({s.sdp_route}, {s.sdp_time_limit:g} s budget)")
            self._sdp_solves += 1
            self._sdp = sdp_controller(self.system, route=s.sdp_route, time_limit=s.sdp_time_limit)
        return self._sdp


def open_loop_rho(system: NetworkedSystem) -> float:
    """``rho(A)`` in floating point, from the eigen-decomposition of a symmetric ``A`` that the
    evaluations and the DARE share (computed once per system), else ``lqr.spectral_radius``."""
    from ..lqr import open_loop_spectral_radius

    return open_loop_spectral_radius(system)
