"""The theorem's hypotheses along a converging run, and the constants it needs uniformly.

``theorem:main theorem`` assumes ``condition:stepsizecondition`` and ``condition:kappa low limit``
at every iterate (its proof applies ``corollary: large enough kappa`` at each ``K(t)``) and the
Exponential Decay Property "during the process", i.e. uniformly on the sub-level set
``S = {K : C(K) <= C(K(0))}``.  The entries here check:

* the hypotheses chosen to hold at ``K(0)`` at every iterate of a converging run of Algorithm 1
  (:func:`netlqr_theory.bounds.trajectory.check_trajectory`), with the iterate where they first fail
  on each paper system at the paper's sizes;
* the growth law of the kappa lower limit as the projected gradient vanishes (derived here);
* the "universal lower bound" on the step-size condition that the paper says monotonicity gives;
* the uniform constants (:mod:`netlqr_theory.bounds.uniform`): the fit at ``K(0)`` against the
  sample ``{K(0), iterates, K*, K_sdp}``, the bounds built on them, and the bounds over ``S``
  derived here.

Instances: the paper systems with ``sigma0 = 0.1`` and ``r = 2`` (the first value of the paper's
list); the run is Algorithm 1 with the localized gradient at the chosen ``kappa`` and the paper's
``eta = 0.001`` (a converging run; the theorem's hypotheses are evaluated at its iterates, they do
not depend on the step that produced them).
"""
from __future__ import annotations

import math
from functools import cached_property, lru_cache

import numpy as np

from netlqr_theory import lqr
from netlqr_theory.examples import KINDS, paper_system

from ..instances import PAPER_ETA, SMALL_SIZES
from ..model import Decision, Hypothesis, Mutant, all_of, decide_close, decide_le, decide_lt, scale
from ..model import stmt as param
from .common import make

REQ = ("netlqr_theory.bounds.trajectory", "netlqr_theory.bounds.uniform", "netlqr_theory.localized",
       "netlqr_theory.algorithm")
SIGMA0 = 0.1
R_RANGE = 2
#: Iterates of the run at the paper's sizes (the first failures occur within the first dozen).
T_PAPER = 30
#: Iterates of the run at the shrunk sizes used for the uniform constants.
T_SMALL = 40


class RunCase:
    """A paper system, the hypotheses chosen at ``K(0)`` and a converging run of Algorithm 1.

    ``kappa_star`` is the smallest integer above the kappa lower limit at ``K(0)`` and ``eta_star``
    half the derived step-size bound there (so both hypotheses hold at ``K(0)``); the run uses
    ``kappa_star``, ``r = 2`` and the paper's ``eta = 0.001``.
    """

    def __init__(self, kind: str, *, small: bool = False, T: int = T_PAPER) -> None:
        self.kind, self.small, self.T = kind, small, int(T)
        self.system = paper_system(kind, n=SMALL_SIZES[kind] if small else None, sigma0=SIGMA0)
        size = f"shrunk to n = {self.system.n}" if small else f"paper size, n = {self.system.n}"
        self.name = f"paper {kind} ({size}), sigma0 = {SIGMA0}, r = {R_RANGE}, {self.T} iterates"

    # ---------------------------------------------------------------- shared data
    @cached_property
    def opt(self) -> lqr.OptimalController:
        return lqr.optimal_controller(self.system)

    @cached_property
    def ev0(self) -> lqr.Evaluation:
        return lqr.evaluate(self.system, self.system.K0)

    @cached_property
    def ed(self):
        from netlqr_theory.bounds import ed_constants

        dm = int(self.system.graph.diameter)
        fit = [k for k in (2, 3, 5, 10) if k < dm] or [0]
        return ed_constants(self.system, r=R_RANGE, evaluation=self.ev0, fit_kappas=fit)

    def constants_at_K0(self, kappa: float, eta: float = 1e-3):
        from netlqr_theory.bounds import theorem_constants

        return theorem_constants(self.system, r=R_RANGE, kappa=kappa, ed=self.ed, eta=eta, optimal=self.opt,
                                 evaluation=self.ev0, certify=False, oracle=False)

    @cached_property
    def kappa_limit_K0(self) -> float:
        return float(self.constants_at_K0(R_RANGE).kappa_lower_limit["as_printed"].value)

    @cached_property
    def kappa_star(self) -> int:
        kl = self.kappa_limit_K0
        return int(math.floor(kl)) + 1 if math.isfinite(kl) else -1

    @cached_property
    def bound_K0(self) -> float:
        s = self.constants_at_K0(self.kappa_star).step_size["derived"]
        return float(s.value.value) if s.status == "ok" else math.nan

    @cached_property
    def eta_star(self) -> float:
        return 0.5 * self.bound_K0

    @cached_property
    def run(self):
        from netlqr_theory.algorithm import run_algorithm

        return run_algorithm(self.system, kappa=self.kappa_star, r=R_RANGE, eta=PAPER_ETA, T=self.T, keep_every=1,
                             step_size_check=None, optimal=self.opt)

    def trajectory(self, kappa: float, eta: float, *, first_only: bool = False):
        """The trajectory check at ``(kappa, eta)`` (cached); ``first_only``: ``K(0)`` alone first, the whole
        run only when ``K(0)`` passes (a mutant usually fails there)."""
        key = (float(kappa), float(eta))
        cache = self.__dict__.setdefault("_traj", {})
        if key in cache:
            return cache[key]
        from netlqr_theory.bounds.trajectory import check_trajectory

        if first_only:
            one = check_trajectory(self.system, self.run.snapshots[:1], kappa=kappa, r=R_RANGE, eta=eta, ed=self.ed,
                                   optimal=self.opt, reading="derived")
            if one.first_failure is not None:
                return one
        tr = check_trajectory(self.system, self.run, kappa=kappa, r=R_RANGE, eta=eta, ed=self.ed, optimal=self.opt,
                              reading="derived")
        cache[key] = tr
        return tr

    @cached_property
    def chosen(self):
        return self.trajectory(self.kappa_star, self.eta_star)

    def describe(self) -> dict:
        return {"name": self.name, "system": self.system.name, "n": self.system.n, "sigma0": SIGMA0, "r": R_RANGE,
                "kappa_chosen": self.kappa_star, "eta_chosen": self.eta_star, "run_eta": 1e-3, "iterates": self.T,
                "ed_source": f"C {self.ed.source_C}; rho {self.ed.source_rho}"}

    def __repr__(self) -> str:
        return f"RunCase({self.name!r})"


@lru_cache(maxsize=None)
def _run_case(kind: str, small: bool, T: int) -> RunCase:
    return RunCase(kind, small=small, T=T)


def paper_runs() -> list[RunCase]:
    """The four paper systems at the paper's sizes."""
    return [_run_case(k, False, T_PAPER) for k in KINDS]


def small_runs() -> list[RunCase]:
    """The four paper systems shrunk (:data:`proofs_check.instances.SMALL_SIZES`)."""
    return [_run_case(k, True, T_SMALL) for k in KINDS]


# -------------------------------------------------------------- hypotheses
def _ed_finite(c: RunCase) -> Decision:
    ok = bool(c.ed.finite)
    return Decision(ok, None, {"ed": c.ed.status()}, reason=None if ok else c.ed.status())


def _chosen_ok_at_K0(c: RunCase) -> Decision:
    """Both hypotheses hold at K(0) for the chosen (kappa, eta): derived step-size bound positive, kappa above."""
    b = c.bound_K0
    return all_of([("kappa above the lower limit at K(0)", decide_lt(c.kappa_limit_K0, float(c.kappa_star), rtol=0,
                                                                     kappa=c.kappa_star)),
                   ("the derived step-size bound at K(0) is positive", decide_lt(0.0, b, rtol=0, bound=b))])


ED_FINITE = Hypothesis("the ED constants are finite (C and rho available; L_i < inf, which needs sigma0 > 0)",
                       _ed_finite)
CHOSEN_OK = Hypothesis("kappa = the smallest integer above the kappa lower limit at K(0) and eta = half the derived "
                       "step-size bound at K(0) satisfy both conditions at K(0)", _chosen_ok_at_K0)


# -------------------------------------------------------------- (a) hypotheses along the run
def _along(c: RunCase, kappa: float | None = None, eta: float | None = None, *, first_only: bool = False) -> Decision:
    kap = c.kappa_star + int(param("kappa_shift", 0)) if kappa is None else kappa
    et = c.eta_star / scale() if eta is None else eta
    tr = c.trajectory(kap, et, first_only=first_only or kap != c.kappa_star or et != c.eta_star)
    ff = tr.first_failure
    paper_tc = c.constants_at_K0(2)
    detail = {"kappa": kap, "eta": et, "iterates_checked": tr.iterates_checked, "status": tr.status,
              "reason": tr.reason, "kappa_lower_limit": tr.to_dict()["kappa_lower_limit"],
              "growth": tr.growth.get("statement"),
              "with the paper's eta = 0.001, kappa = 2": (
                  f"step size: {paper_tc.step_size['derived'].status}, bound "
                  f"{paper_tc.step_size['derived'].value.value:.3g}; kappa lower limit "
                  f"{paper_tc.kappa_lower_limit['as_printed'].value:.4g}: both fail at K(0)")}
    if ff is None:
        return Decision(True if tr.status == "holds" else None, float(tr.iterates_checked), detail,
                        reason=None if tr.status == "holds" else tr.reason)
    detail["first_failure"] = ff.to_dict()
    detail["first_failing_iterate"] = ff.iterate
    return Decision(False, -float(tr.iterates_checked - ff.iterate), detail, reason=tr.reason)


def _mutant_eta_above(c: RunCase) -> Decision:
    """eta just above the derived step-size bound at K(0): must fail at K(0)."""
    return _along(c, c.kappa_star, c.bound_K0 * (1 + 1e-6), first_only=True)


def _mutant_kappa_below(c: RunCase) -> Decision:
    """kappa one below the chosen one (at or below the limit at K(0)): must fail at K(0)."""
    return _along(c, c.kappa_star - 1, c.eta_star, first_only=True)


# -------------------------------------------------------------- (b) growth law of the kappa limit
def _growth_law(c: RunCase) -> Decision:
    """kappa_min(K(T)) - kappa_min(K(0)) against the closed form from independently computed scalars."""
    s = c.system
    tr = c.chosen
    kl = tr.kappa_limits()
    ok = np.flatnonzero(np.isfinite(kl))
    if ok.size < 2:
        return Decision(None, None, {}, reason="the kappa lower limit is not finite on the run")
    i0, i1 = int(ok[0]), int(ok[-1])
    t0, t1 = int(tr.t[i0]), int(tr.t[i1])
    snaps = dict(c.run.snapshots)
    mu = float(np.linalg.eigvalsh(s.Psi).min())
    BtB = s.B.T @ s.B

    def num_and_g(K):
        ev = lqr.evaluate(s, K)
        C = ev.cost
        E = math.sqrt((C - c.opt.cost) * float(np.linalg.norm(s.R + (C / mu) * BtB, 2)) / mu)
        g = float(np.linalg.norm(s.project(ev.gradient, R_RANGE)))
        return C * E, g

    n0, g0 = num_and_g(snaps[t0])
    n1, g1 = num_and_g(snaps[t1])
    lr = -math.log(c.ed.rho)
    predicted = (math.log(n1 / n0) + param("gradient_power", 2.0) * math.log(g0 / g1)) / lr
    growth = tr.growth
    ex = growth.get("exceeds_kappa_from")
    return all_of([
        ("kappa_min(K(T)) - kappa_min(K(0)) = [log(C E(C))|_0^T + 2 log(||g_0|| / ||g_T||)] / (-log rho)",
         decide_close(kl[i1] - kl[i0], predicted, rtol=1e-7, gradient_part=2.0 * math.log(g0 / g1) / lr,
                      cost_part=math.log(n1 / n0) / lr, iterates=[t0, t1])),
        ("the limit exceeds the kappa chosen at K(0) within the run",
         Decision(True if ex is not None else None, None, {"exceeds_kappa_from": ex, "kappa": c.kappa_star,
                                                           "statement": growth.get("statement")},
                  reason=None if ex is not None else "not within the iterates run")),
    ])


# -------------------------------------------------------------- (c) universal lower bound of the step size
def _universal_lower_bound(c: RunCase) -> Decision:
    tr = c.trajectory(c.kappa_star, c.eta_star)
    b = tr.bounds("derived")
    st = [s.status for s in tr.step_size["derived"]]
    m = float(np.nanmin(b)) if b.size else math.nan
    j = int(np.nanargmin(b)) if b.size else 0
    d = decide_lt(0.0, m, rtol=0, min_bound=m, at_iterate=int(tr.t[j]), statuses={k: st.count(k) for k in set(st)})
    return d


def _ed_free_universal(c: RunCase) -> Decision:
    """The derived lower bound over S of the ED-free terms is below those terms at every iterate."""
    from netlqr_theory.bounds.uniform import sublevel_bounds

    sb = sublevel_bounds(c.system, r=R_RANGE, rho=c.ed.rho, optimal=c.opt)
    lb = sb.step_size_ed_free.value
    tr = c.trajectory(c.kappa_star, c.eta_star)
    free = np.array([min(s.terms[k].value for k in ("xi_perturbation", "convergence", "K1_stabilizing", "one"))
                     for s in tr.step_size["derived"]])
    j = int(np.argmin(free))
    return decide_le(lb / scale(), float(free[j]), rtol=1e-12, lower_bound=lb, smallest_term=float(free[j]),
                     at_iterate=int(tr.t[j]), ratio=float(free[j] / lb) if lb > 0 else None)


# -------------------------------------------------------------- (d) uniform constants
#: Random points of S in M^r added to the sample by the readings that say so.
N_RANDOM = 6


@lru_cache(maxsize=None)
def _uniform(kind: str, random: bool):
    from netlqr_theory.bounds.uniform import random_sublevel_points, uniform_constants

    c = _run_case(kind, True, T_SMALL)
    dm = int(c.system.graph.diameter)
    fit = [k for k in (2, 3, 5, 10) if k < dm] or [0]        # the kappas of the ED fit at K(0) (RunCase.ed)
    extra = random_sublevel_points(c.system, r=R_RANGE, count=N_RANDOM, seed=1) if random else ()
    return uniform_constants(c.system, iterates=c.run, optimal=c.opt, r=R_RANGE, kappa=max(c.kappa_star, 0),
                             ed=c.ed, kappas=fit, max_iterates=9, sdp=True, certify=True, extra=extra)


class UniformCase:
    """A shrunk paper system with its :class:`~netlqr_theory.bounds.uniform.UniformConstants`."""

    def __init__(self, kind: str, random: bool = False) -> None:
        self.kind, self.random = kind, bool(random)
        self.run_case = _run_case(kind, True, T_SMALL)
        more = f", {N_RANDOM} random points of S in M^{R_RANGE}" if random else ""
        self.name = (f"paper {kind} (shrunk to n = {self.run_case.system.n}), sigma0 = {SIGMA0}, r = {R_RANGE}, "
                     f"sample {{K0, 9 of {T_SMALL} iterates, K*, K_sdp{more}}}")

    @property
    def uc(self):
        return _uniform(self.kind, self.random)

    def describe(self) -> dict:
        uc = self.uc
        return {"name": self.name, "n": self.run_case.system.n, "sample": [p.name for p in uc.points],
                "rho": uc.rho, "seed of the random points": 1 if self.random else None}

    def __repr__(self) -> str:
        return f"UniformCase({self.name!r})"


def uniform_cases() -> list[UniformCase]:
    return [UniformCase(k) for k in KINDS]


def uniform_random_cases() -> list[UniformCase]:
    return [UniformCase(k, random=True) for k in KINDS]


_CONSTS = ("ed_C", "L_max", "sum_L", "ed_C_sum_L", "C_grad")


def _fit_at_K0_is_uniform(c: UniformCase) -> Decision:
    """Each constant fitted at K(0) is at least its value at every other point of the sample."""
    uc = c.uc
    parts = []
    for name in _CONSTS:
        s = uc.summary(name)
        v = uc.values[name]
        others = [float(v[i]) for i, p in enumerate(uc.points) if i > 0 and p.in_sublevel_set and math.isfinite(v[i])]
        if not others or not math.isfinite(s["at_K0"]):
            parts.append((name, Decision(None, None, {}, reason=f"{name} not finite on the sample")))
            continue
        j = int(np.argmax(others))
        where = [p.name for i, p in enumerate(uc.points) if i > 0 and p.in_sublevel_set and math.isfinite(v[i])][j]
        parts.append((f"max over the sample of {name} <= its value at K(0)",
                      decide_le(max(others), s["at_K0"] * scale(), rtol=1e-9, at_K0=s["at_K0"], max_elsewhere=max(others),
                                attained_at=where, at_K_star=s["at_K_star"], at_K_sdp=s["at_K_sdp"],
                                max_over_iterates=s["max_over_iterates"])))
    return all_of(parts)


def _built_on_K0_no_better(c: UniformCase) -> Decision:
    """The bounds built on the K(0) fit are as pessimistic as with the sample maximum."""
    b = c.uc.bounds
    if "sample_max" not in b.get("kappa_lower_limit", {}):
        return Decision(None, None, {}, reason="no sample maximum of the ED constants")
    parts = []
    for name, upper in (("kappa_lower_limit", True), ("M1F1", True), ("M2F2", True), ("gap_bound", True),
                        ("K2_stabilizing", False)):
        a, m = b[name]["at_K0"].value, b[name]["sample_max"].value
        d = decide_le(m, a, rtol=1e-9, at_K0=a, sample_max=m) if upper else decide_le(a, m, rtol=1e-9, at_K0=a,
                                                                                       sample_max=m)
        parts.append((f"{name}: at K(0) {'>=' if upper else '<='} with the sample maximum", d))
    return all_of(parts)


def _sublevel_bounds_hold(c: UniformCase) -> Decision:
    """Every certified bound over S (derived here) is at least the value at each point of the sample and at
    random points of S in M^r."""
    uc = c.uc
    s = c.run_case.system
    parts = []
    rng = np.random.default_rng(11)
    C0 = c.run_case.ev0.cost
    extra: list[np.ndarray] = []
    mask = s.mask(R_RANGE)
    Kstar = c.run_case.opt.K
    for _ in range(4):             # points of S: K(0) + a random direction toward K*'s scale, shrunk until inside S
        D = np.where(mask, rng.standard_normal(s.K0.shape), 0.0) * float(np.abs(Kstar).max())
        for sc in (1.0, 0.5, 0.25, 0.1):
            K = s.K0 + sc * D
            if lqr.is_stabilizing(s, K) and lqr.evaluate(s, K).cost <= C0:
                extra.append(K)
                break
    vals = {k: [float(x) for x in uc.values[k][[i for i, p in enumerate(uc.points) if p.in_sublevel_set]]]
            for k in ("norm_Xi", "norm_P", "norm_E_F", "norm_K", "norm_grad_F")}
    for K in extra:
        ev = lqr.evaluate(s, K)
        for k, v in (("norm_Xi", np.linalg.norm(ev.Xi, 2)), ("norm_P", np.linalg.norm(ev.P, 2)),
                     ("norm_E_F", np.linalg.norm(ev.E)), ("norm_K", np.linalg.norm(K, 2)),
                     ("norm_grad_F", np.linalg.norm(ev.gradient))):
            vals[k].append(float(v))
    for k, v in vals.items():
        u = uc.uniform.get(k)
        if u is None:
            continue
        hi = u.hi if u.certified else u.value
        parts.append((f"{k} <= its bound over S", decide_le(max(v), hi * scale(), rtol=1e-12, bound=hi, largest=max(v),
                                                           points=len(v))))
    return all_of(parts)


def _mutant_fit_halved(c: UniformCase) -> Decision:
    """The K(0) fit of C halved: must be below the sample maximum (K(0) itself is in the sample)."""
    v = c.uc.values["ed_C"]
    fin = v[np.isfinite(v)]
    return decide_le(float(fin.max()), 0.5 * float(v[0]), rtol=1e-9)  # noqa: kept for the tests


# ------------------------------------------------------------------ the entries
_STMT_ALONG = ("theorem:main theorem: for eta satisfying condition:stepsizecondition and kappa above condition:kappa "
               "low limit (both evaluated at K = K(t): the proof applies corollary: large enough kappa at every "
               "iterate) and T >= condition:T condition, C(K(T)) - C(K*) <= epsilon + ...")
_CONSEQUENCE_ALONG = ("The theorem's hypotheses cannot hold at every iterate of a converging run with a fixed kappa: the "
                      "kappa lower limit grows like 2 log(1/||P grad C(K(t))||_F)/(-log rho) and the derived descent term "
                      "turns negative with it; the theorem covers only the iterates before that, not T -> infinity.")
_FINDING_ALONG = ("Chosen to hold at K(0) (kappa the smallest integer above the limit at K(0), eta half the derived "
                  "step-size bound there), the hypotheses fail within a few iterates of Algorithm 1 on every paper "
                  "system: the kappa lower limit rises above kappa as ||P grad C|| falls, and with it the derived "
                  "descent term becomes negative (varpi_0 > 0 is the same inequality). With the paper's own "
                  "eta = 0.001 and kappa = 2 both already fail at K(0) (setup:simulation).")
_STMT_GROWTH = ("After corollary: large enough kappa: 'as the descent of the objective function, ||P(grad C(K))|| may "
                "decrease, and the required low limit for kappa ... may increase accordingly'")
_DERIVATION_GROWTH = ("derived here: kappa_min(K) = [log(2 sqrt(d) C(K) E(C(K)) C sum L_i / sigma_1(Q)) - 2 log ||g||_F] / "
                      "(-log rho) - 1; on S = {C(K) <= C(K0)} the first logarithm is bounded above (E is increasing in C), "
                      "so kappa_min -> +inf as ||g||_F -> 0 (at least at rate 1/(-log rho) even when the run converges to "
                      "K*, where C - C* is of order ||g||^2); docs/theory/uniform_constants.md")
_STMT_UNIVERSAL = ("Section IV-A: 'while the step-size condition ... appears to be contingent upon K and varies over time "
                   "with each update iteration, it is feasible to establish a universal lower bound through the principle "
                   "of monotonicity'")
_STMT_ED_UNIFORM = ("theorem:main theorem assumes that the 'Exponential Decay Property holds during the process': the ED "
                    "constant C, the rate rho, the L_i of lem:gradient_approximation (b) and C_grad hold uniformly on "
                    "the sub-level set {C(K) <= C(K(0))} that the iterates stay in")
_LABEL_NOTE = ("Each bound built on these constants (third step-size term, kappa lower limit, M1F1, M2F2, gap "
               "bound) is conditional on the sample {K0, iterates, K*, K_sdp}: a constant fitted at points of S "
               "is a lower bound on the uniform one.")


def _run_entries() -> list:
    """The hypotheses along a converging run: both conditions at every iterate, the growth of the kappa limit,
    the universal lower bound with kappa fixed."""
    return [
        make("theorem:main theorem", "theorem",
             "as the proof needs it: condition:stepsizecondition (derived) and condition:kappa low limit at every "
             "iterate of a converging run (kappa, eta chosen to hold at K(0); sigma0 = 0.1, r = 2; paper sizes)",
             _STMT_ALONG, [ED_FINITE, CHOSEN_OK],
             f"both conditions hold at K(t) for t = 0..{T_PAPER} (Algorithm 1, localized gradient, eta = 0.001)",
             _along, paper=paper_runs, requires=REQ, known=False, finding=_FINDING_ALONG,
             consequence=_CONSEQUENCE_ALONG,
             sides=("the conditions at every iterate (bounds.trajectory.check_trajectory on algorithm.run_algorithm)",
                    "the step-size bound and kappa lower limit (bounds.theorem_constants)"),
             mutants=[Mutant("eta just above the derived step-size bound at K(0)", test=_mutant_eta_above),
                      Mutant("kappa one below the chosen one (at or below the limit at K(0))", {"kappa_shift": -1})]),
        make("corollary: large enough kappa", "corollary",
             "along a converging run: the kappa lower limit grows like 2 log(1/||P grad C||_F)/(-log rho) and is "
             "unbounded as the projected gradient vanishes (derived here; paper sizes)",
             _STMT_GROWTH, [ED_FINITE, CHOSEN_OK],
             "kappa_min(K(T)) - kappa_min(K(0)) equals the closed form, and the limit exceeds the kappa chosen at "
             "K(0) within the run", _growth_law, paper=paper_runs, requires=REQ, known=False, derivation=_DERIVATION_GROWTH,
             sides=("the kappa lower limits along the run (bounds.trajectory)", "the closed form from C(K), E(C) and "
                    "||P grad C|| at two iterates (lqr.evaluate)"),
             mutants=[Mutant("the growth 1 log(1/||g||) instead of 2 log(1/||g||)", {"gradient_power": 1.0})],
             finding="The required communication range grows without bound along every run that converges to a "
                     "stationary point on M^r (the paper's remark says 'may increase'; it must): a fixed kappa "
                     "satisfies condition:kappa low limit only on an initial stretch of the run.",
             norm="Frobenius (||P_{M^r} grad C(K)||_F, as in condition:kappa low limit)"),
        make("condition:stepsizecondition", "condition",
             "the 'universal lower bound' over the iterates: the derived bound stays positive at every iterate of a "
             "converging run, kappa fixed at the smallest integer above its limit at K(0) (paper sizes)",
             _STMT_UNIVERSAL, [ED_FINITE, CHOSEN_OK], "min over the iterates of the derived step-size bound > 0",
             _universal_lower_bound, paper=paper_runs, requires=REQ, known=False,
             sides=("the derived step-size bound at every iterate (bounds.trajectory)", "0"),
             consequence=_CONSEQUENCE_ALONG,
             finding="No positive universal lower bound exists with kappa fixed: the descent term (the only one "
                     "tied to kappa and ||P grad C||) becomes <= 0 once the kappa lower limit passes kappa. The "
                     "ED-free terms do have one (next reading)."),
    ]


def _ed_free_entries() -> list:
    """The universal lower bound of the four ED-free terms over S (derived here)."""
    return [
        make("condition:stepsizecondition", "condition",
             "the 'universal lower bound' of the four ED-free terms (xi_perturbation, convergence, 1/L-bar, 1) "
             "over S = {C(K) <= C(K0)}, derived here from the uniform bounds, at every iterate (paper sizes)",
             _STMT_UNIVERSAL, [ED_FINITE, CHOSEN_OK], "the derived lower bound <= min of the ED-free terms at every iterate",
             _ed_free_universal, paper=paper_runs, requires=REQ, known=False,
             sides=("the ED-free step-size terms at every iterate (bounds.trajectory)",
                    "the derived lower bound over S (bounds.uniform.sublevel_bounds)"),
             constant="the lower bound's reciprocal (a lower bound twice as large)",
             derivation="derived here (docs/theory/uniform_constants.md): (sigma_1(Q) mu / C(K))^2 >= "
                        "(sigma_1(Q) mu / C(K0))^2, ||g|| <= 2 E(C(K0)) X, ||A - BK|| <= ||A|| + ||B|| K-bound, "
                        "||R + B^T P_K B|| <= ||R + (C(K0)/mu) B^T B||"),
    ]


def _uniform_entries() -> list:
    """The ED constants fitted at K(0) against the sample and random points of S, and the uniform bounds
    derived here."""
    return [
        make("theorem:main theorem", "theorem",
             "'Exponential Decay Property holds during the process': the ED constant C (rho of "
             "tab:theoretical_bound), L_i, C sum L_i and C_grad fitted at K(0) bound their values at every point of "
             "the sample {K0, iterates, K*, K_sdp} (shrunk sizes)",
             _STMT_ED_UNIFORM, [], "max over the sample <= the value at K(0), for each constant", _fit_at_K0_is_uniform,
             explicit=uniform_cases, requires=REQ, known=False, finding=_LABEL_NOTE,
             sides=("the ED constants fitted at each sample point (bounds.uniform.uniform_constants)",
                    "the same constants fitted at K(0)"), constant="the value at K(0)"),
        make("theorem:main theorem", "theorem",
             "the bounds section's reading: the ED constant C, L_i, C sum L_i and C_grad fitted at K(0) hold "
             f"uniformly on S, tested at {N_RANDOM} random points of S in M^r besides the run (shrunk sizes)",
             _STMT_ED_UNIFORM, [], "max over the sample <= the value at K(0), for each constant", _fit_at_K0_is_uniform,
             explicit=uniform_random_cases, requires=REQ, known=False,
             consequence="The constants the bounds section fits at K(0) are not uniform on S: every bound built on "
                         "them (third step-size term, kappa lower limit, M1F1, M2F2, gap bound) is conditional on the "
                         "points sampled, not an upper bound.",
             finding="Random points of the sub-level set have larger ED constants than K(0) (the fit at one "
                     "controller is a lower bound on the uniform constant the theorem needs). " + _LABEL_NOTE,
             sides=("the ED constants fitted at each sample point (bounds.uniform.uniform_constants)",
                    "the same constants fitted at K(0)"), constant="the value at K(0)"),
        make("theorem:main theorem", "theorem",
             "uniform constants derived here over S = {C(K) <= C(K0)}: ||Xi_K|| <= (C(K0) - sigma0^2 tr R)/sigma_1(Q), "
             "||P_K|| <= (C(K0) - sigma0^2 tr R)/mu, ||E_K||_F <= E(C(K0)), ||K||, ||grad C||_F (certified; at the "
             "sample and at random points of S in M^r; shrunk sizes)",
             _STMT_ED_UNIFORM, [], "every value <= its certified bound over S", _sublevel_bounds_hold, explicit=uniform_cases,
             sides=("||Xi_K||, ||P_K||, ||E_K||_F, ||K||, ||grad C||_F at sample points (lqr.evaluate)",
                    "the certified bounds over S (bounds.uniform)"), constant="each bound",
             requires=REQ, known=False,
             derivation="derived here from Fazel et al. 2018 (Lemmas 11 and 13) and the bound on ||K|| of "
                        "appen:equ:bound A-BK' (docs/theory/uniform_constants.md)",
             norm="spectral for Xi, P, K; Frobenius for E_K and grad C"),
    ]


def entries() -> list:
    """The entries of the uniform constants: along the run, the ED-free lower bound, the constants over S."""
    return _run_entries() + _ed_free_entries() + _uniform_entries()


#: Comparisons of the library with itself (both sides bounds.uniform), checked in tests/test_proofs_identities.py.
IDENTITIES = {"built_on_K0_no_better": _built_on_K0_no_better}

__all__ = ["entries", "IDENTITIES", "RunCase", "UniformCase", "paper_runs", "small_runs", "uniform_cases", "uniform_random_cases"]
