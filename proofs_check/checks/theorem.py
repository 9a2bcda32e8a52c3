"""The main theorem, its conditions and the corollaries of Sections IV-C and IV-D.

Symbolic-algebra entries (the cubic descent bound, the fifth step-size term,
the kappa limit, the induction) are checked on numbers: explicit tuples and
hypothesis-generated floats (a shrunk counterexample is then a handful of
numbers).  Entries that need the supplementary's constants use
:func:`netlqr_theory.bounds.theorem_constants` (derived here by the bounds
module; each reading says which) and the exact localized gradient of
:mod:`netlqr_theory.localized`.
"""
from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np

from netlqr_theory import lqr

from ..instances import PAPER_ETA, PAPER_T, Case, cases, paper_cases
from ..model import Decision, Hypothesis, Mutant, all_of, decide_le, decide_lt, scale
from ..model import stmt as param
from .common import IN_MR, STABLE, diagonal_case, make, norm2

BOUNDS = ("netlqr_theory.bounds",)
LOCAL = ("netlqr_theory.bounds", "netlqr_theory.localized")
ALG = ("netlqr_theory.bounds", "netlqr_theory.localized", "netlqr_theory.algorithm")


class Numbers:
    """A tuple of named real numbers (a symbolic statement checked at one point)."""

    def __init__(self, name: str | None = None, **values: float) -> None:
        self.values = {k: float(v) for k, v in values.items()}
        self.name = name or ", ".join(f"{k}={v:.6g}" for k, v in self.values.items())

    def __getattr__(self, key: str) -> float:
        try:
            return self.__dict__["values"][key]
        except KeyError:
            raise AttributeError(key) from None

    def describe(self) -> dict:
        return dict(self.values)


def _numbers(**ranges):
    from hypothesis import strategies as st

    return lambda: st.fixed_dictionaries({k: st.floats(lo, hi, allow_nan=False, allow_infinity=False)
                                          for k, (lo, hi) in ranges.items()}).map(lambda d: Numbers(**d))


# ------------------------------------------------------------- the cubic bound
def _printed_rhs(v: Numbers) -> float:
    """-eta (varpi_2 eta^2 + varpi_1 eta + varpi_0) with the printed varpi."""
    g, L, eta, p = v.g, v.L, v.eta, v.rho_k
    w2 = -v.f3 * p ** 3
    w1 = -v.f2 * p ** 2 + L / 2 * g
    w0 = g - v.f1 * p
    return -eta * (w2 * eta ** 2 + w1 * eta + w0)


def _derived_rhs(v: Numbers) -> float:
    """The sum of the two corollaries' bounds: -(eta - L eta^2/2) g^2 + eta f1 p + eta^2 f2 p^2 + eta^3 f3 p^3."""
    g, L, eta, p = v.g, v.L, v.eta, v.rho_k
    return -(eta - L / 2 * eta ** 2) * g * g + eta * v.f1 * p + eta ** 2 * v.f2 * p ** 2 + eta ** 3 * v.f3 * p ** 3


def _derived_varpi_rhs(v: Numbers) -> float:
    g, L, eta, p = v.g, v.L, v.eta, v.rho_k
    w2 = -v.f3 * p ** 3
    w1 = -v.f2 * p ** 2 - L / 2 * g * g
    w0 = g * g - v.f1 * p
    return -eta * (w2 * eta ** 2 + w1 * eta + w0)


_ETA_SMALL = Hypothesis("0 < eta <= 2 / L-bar (the descent lemma's range)",
                        lambda v: decide_le(v.eta * v.L, 2.0, rtol=0))

_CUBIC = _numbers(g=(0.01, 10.0), L=(0.01, 100.0), eta=(1e-4, 0.02), rho_k=(0.0, 0.9), f1=(0.0, 5.0), f2=(0.0, 5.0),
                  f3=(0.0, 5.0))


def _exact_gradient_printed(c: Case) -> Decision:
    """kappa >= diameter: K'' = K' and the f-terms vanish; the printed bound reads C(K') - C(K) <= -eta ||g|| - ..."""
    from .lqr_facts import eta_computable

    s = c.system
    eta = eta_computable(c)
    g = c.projected_gradient
    actual = lqr.cost(s, c.K - eta * g) - c.ev.cost
    gn = norm2(g)
    # any L-bar >= 0 makes the printed right side at most -eta ||g||: decide against the weakest one
    return decide_le(actual, -eta * gn, rtol=1e-9, eta=eta, norm_P_grad=gn)


def cubic_entries() -> list:
    stmt = ("C(K'') - C(K) <= -eta (varpi_2 eta^2 + varpi_1 eta + varpi_0), varpi_2 = -f_1^3 rho^{3(kappa+1)}, "
            "varpi_1 = -f_1^2 rho^{2(kappa+1)} + (L-bar/2) ||P grad C||, varpi_0 = ||P grad C|| - f_1^1 rho^{kappa+1}")
    finding = ("The printed varpi_1 and varpi_0 do not follow from the two corollaries they combine: the descent lemma "
               "contributes -(eta - L-bar eta^2/2) ||P grad C||^2, so varpi_0 needs ||P grad C||^2 and varpi_1 needs "
               "-(L-bar/2) ||P grad C||^2 (sign and power differ). The printed bound mixes ||g|| and ||g||^2 and is "
               "not invariant under rescaling the cost; with the exact gradient (f-terms 0) it claims a decrease of "
               "eta ||g||, false whenever ||g|| < 1.")
    return [
        make("equ:error between C(K) and C(K'')", "condition", "as printed: follows from the two corollaries", stmt,
             [_ETA_SMALL], "printed right side >= the sum of the right sides of corollary:diff between C(K') and "
             "C(K) and corollary:diff between C(K'') and C(K') (for every admissible g, L-bar, eta, f_1^j >= 0)",
             lambda v: decide_le(_derived_rhs(v), _printed_rhs(v), rtol=1e-9),
             explicit=lambda: [Numbers("||g|| = 0.5, L = 1, eta = 0.01, f = 0", g=0.5, L=1.0, eta=0.01, rho_k=0.0,
                                       f1=0.0, f2=0.0, f3=0.0)], generated=_CUBIC, finding=finding,
             sides=("the sum of the two corollaries' right sides (the check's algebra)", "the printed cubic bound")),
        make("equ:error between C(K) and C(K'')", "condition",
             "as printed, exact gradient (kappa >= diameter: K'' = K', the f-terms are zero), on actual steps", stmt,
             [STABLE, IN_MR], "C(K') - C(K) <= -eta ||P grad C(K)|| (the printed right side for any L-bar >= 0)",
             _exact_gradient_printed, paper=paper_cases, generated=lambda: cases(max_agents=4), finding=finding,
             explicit=lambda: [diagonal_case(0.5, 1.0, offset=0.05)],
             sides=("the exact C(K') - C(K) (lqr.cost)", "the printed right side -eta ||P grad C|| (lqr.evaluate)")),
    ]


# ------------------------------------------------------ the fifth step-size term
def _poly(v: Numbers, eta: float) -> float:
    return v.w2 * eta ** 2 + v.w1 * eta + v.w0


def _fifth(printed: bool):
    def test(v: Numbers) -> Decision:
        disc = v.w1 ** 2 - (4 * v.w1 * v.w2 if printed else 4 * v.w2 * v.w0)
        if disc < 0:
            return Decision(False, disc, {"discriminant": disc}, reason=None)
        eta = (-v.w1 - math.sqrt(disc)) / (2 * v.w2)
        val = _poly(v, eta)
        d = all_of([("the term is a positive step size", decide_lt(0.0, eta, rtol=0, eta5=eta)),
                    ("varpi_2 eta^2 + varpi_1 eta + varpi_0 >= 0 at eta = the term (so C(K'') <= C(K))",
                     decide_le(0.0, val, atol=1e-9 * (abs(v.w0) + abs(v.w1 * eta) + abs(v.w2) * eta ** 2), value=val))])
        return d
    return test


_W_HYP = [Hypothesis("varpi_0 > 0 (kappa above its lower limit)", lambda v: decide_lt(0.0, v.w0, rtol=0)),
          Hypothesis("varpi_2 < 0", lambda v: decide_lt(v.w2, 0.0, rtol=0))]
_W = _numbers(w0=(1e-3, 10.0), w1=(-10.0, 10.0), w2=(-10.0, -1e-3))


def _step_case_hyps(reading: str) -> list:
    def varpi(c, key: str):
        return c.tc.varpi[reading][key].value

    return [Hypothesis(ED_TEXT, lambda c: _ed_finite(c)),
            Hypothesis(f"varpi_0 > 0 ({reading} reading: kappa above its lower limit)",
                       lambda c: decide_lt(0.0, varpi(c, "varpi_0"), rtol=0, varpi_0=varpi(c, "varpi_0"))),
            Hypothesis(f"varpi_2 < 0 ({reading} reading: the gradient-error bound is positive, kappa below the "
                       "range where it vanishes)", lambda c: decide_lt(varpi(c, "varpi_2"), 0.0, rtol=0,
                                                                       varpi_2=varpi(c, "varpi_2")))]


ED_TEXT = "the ED constants are finite (C and rho available; L_i < inf, which needs sigma0 > 0)"


def _ed_finite(c) -> Decision:
    """The ED constants the bound uses are finite; otherwise the failure says which one is not (never a
    hypothesis the instance meets, such as sigma0 > 0 when sigma0 = 0.1)."""
    tc = c.tc
    ok = tc.ed.finite
    status = tc.ed.status()
    return Decision(ok, None, {"ed": status, "sigma0": c.system.sigma0}, reason=None if ok else status)


def _kappa_ok(c, reading: str) -> Decision:
    tc = c.tc
    lim = tc.kappa_lower_limit["as_printed"].value
    return decide_lt(lim, c.kappa, rtol=0, kappa_lower_limit=lim)


def _stable_root(w0: float, w1: float, w2: float, printed: bool) -> float:
    """The fifth term without cancellation: the root formula multiplied by its conjugate."""
    disc = w1 * w1 - (4 * w1 * w2 if printed else 4 * w2 * w0)
    if not disc >= 0:
        return math.nan
    num = 4 * w1 * w2 if printed else 4 * w2 * w0          # w1^2 - disc
    den = 2 * w2 * (-w1 + math.sqrt(disc))
    if den == 0:
        return (-w1 - math.sqrt(disc)) / (2 * w2)
    return num / den


def _step_satisfiable(reading: str):
    def test(c) -> Decision:
        s = c.tc.step_size[reading]
        w = c.tc.varpi[reading]
        terms = {k: t.value for k, t in s.terms.items()}
        # recompute the fifth term: the bounds module's formula loses every digit when varpi_1^2 >> |varpi_2 varpi_0|
        terms["descent (bounds module)"] = terms.pop("descent")
        terms["descent"] = _stable_root(w["varpi_0"].value, w["varpi_1"].value, w["varpi_2"].value,
                                        printed=(reading == "as_printed") or bool(param("printed_discriminant", False)))
        binding = min((k for k in terms if k != "descent (bounds module)"), key=lambda k: terms[k]
                      if math.isfinite(terms[k]) else -math.inf)
        d = all_of([(f"term {k} is a positive number", decide_lt(0.0, v, rtol=0) if math.isfinite(v) else
                     Decision(False, None, {"value": v})) for k, v in terms.items() if k != "descent (bounds module)"])
        return Decision(d.value, d.margin, {"terms": terms, "binding": binding, "bounds module status": s.status,
                                            "parts": d.detail}, d.reason)
    return test


def fifth_entries() -> list:
    stmt = ("fifth term of condition:stepsizecondition: (-varpi_1 - sqrt(varpi_1^2 - 4 varpi_1 varpi_2)) / (2 varpi_2), "
            "'to guarantee C(K'') <= C(K)'")
    out = [
        make("condition:stepsizecondition", "condition", "fifth term as printed: discriminant varpi_1^2 - 4 varpi_1 varpi_2",
             stmt, _W_HYP, "the fifth term is a positive step at which the cubic bound is <= 0", _fifth(True),
             explicit=lambda: [Numbers("varpi = (1, 1, -1)", w0=1.0, w1=1.0, w2=-1.0)], generated=_W,
             sides=("the cubic's value at the printed term (the check's algebra)", "0"),
             finding="The fifth term's discriminant varpi_1^2 - 4 varpi_1 varpi_2 is not that of varpi_2 eta^2 + "
                     "varpi_1 eta + varpi_0 (corollary: large enough kappa has varpi_1^2 - 4 varpi_2 varpi_0); with "
                     "varpi_1 < 0 it is even negative (no real step)."),
    ]
    for reading in ("as_printed", "derived", "derived_oracle"):
        out.append(make(
            "condition:stepsizecondition", "condition",
            f"the six terms evaluated ({reading} reading of netlqr_theory.bounds), kappa above its lower limit",
            "eta < min{xi_perturbation, convergence, K2_stabilizing, 1/L-bar, descent, 1}", _step_case_hyps(reading),
            "some eta > 0 satisfies the condition (every term is a positive number)", _step_satisfiable(reading),
            paper=_theorem_paper_cases, generated=_theorem_cases, requires=LOCAL,
            sides=("the six terms (bounds.theorem_constants; the fifth recomputed without cancellation)", "0"),
            mutants=() if reading == "as_printed" else [
                Mutant("the fifth term with the printed discriminant varpi_1^2 - 4 varpi_1 varpi_2",
                       {"printed_discriminant": True})]))
    return out


# --------------------------------------------------------- theorem cases
class TheoremCase(Case):
    """A case with the theorem's constants (``tc``) at its ``K``, ``r`` and ``kappa``."""

    @cached_property
    def tc(self):
        from netlqr_theory import bounds

        return bounds.theorem_constants(self.system, self.K, r=self.r, kappa=self.kappa, certify=False,
                                        optimal=self.opt, evaluation=self.ev)

    def describe(self) -> dict:
        out = super().describe()
        out["kappa_rule"] = self.extra.get("kappa_rule", "given")
        return out


def _above_limit(c: TheoremCase) -> TheoremCase:
    """Move kappa just above the printed lower limit (when finite), keeping the rest."""
    lim = c.tc.kappa_lower_limit["as_printed"].value
    if math.isfinite(lim):
        k = max(c.kappa, int(math.floor(lim)) + 1)
        out = TheoremCase(c.system, c.K, r=c.r, kappa=k, eta=c.eta, name=c.name, paper=c.paper,
                          extra=dict(c.extra, kappa_rule="just above the kappa lower limit"))
        return out
    return c


def _theorem_paper_cases() -> list:
    base = paper_cases(sizes="small", sigma0=0.1)
    return [_above_limit(TheoremCase(c.system, c.K, r=c.r, kappa=c.kappa, eta=c.eta,
                                     name=c.name + " sigma0=0.1", paper=True, extra=dict(c.extra)))
            for c in base]


def _theorem_paper_as_stated() -> list:
    return [TheoremCase(c.system, c.K, r=c.r, kappa=c.kappa, eta=c.eta, name=c.name, paper=True, extra=dict(c.extra))
            for c in paper_cases(sizes="small")]


def _theorem_cases():
    return cases(max_agents=4, sigma0=(0.1, 0.5), r=(0, 2), kappa=(0, 3)).map(
        lambda c: _above_limit(TheoremCase(c.system, c.K, r=c.r, kappa=c.kappa, eta=c.eta)))


def _eta_safe(c: TheoremCase, reading: str = "derived") -> float | None:
    """Half the smallest positive of the stabilizing terms (xi, convergence, K2, K1, 1) of a reading."""
    s = c.tc.step_size[reading]
    vals = [s.terms[k].value for k in ("xi_perturbation", "convergence", "K2_stabilizing", "K1_stabilizing", "one")]
    if not all(math.isfinite(v) and v > 0 for v in vals):
        return None
    return 0.5 * min(vals)


def _k2(c: TheoremCase, eta: float) -> np.ndarray:
    from netlqr_theory.localized import localized_gradient

    return c.K - eta * localized_gradient(c.system, c.K, c.kappa, c.r)


def _eta_hyp(reading: str) -> Hypothesis:
    def test(c) -> Decision:
        e = _eta_safe(c, reading)
        return Decision(e is not None, e, {"eta": e})
    return Hypothesis(f"the stabilizing terms of the step-size condition ({reading}) are positive numbers", test)


def _k2_stabilizing(reading: str):
    def test(c) -> Decision:
        eta = 0.99 * c.tc.step_size[reading].terms["K2_stabilizing"].value
        eta = min(eta, _eta_safe(c, reading) * 2 * 0.99) / scale()
        K2 = _k2(c, eta)
        rho = float(np.abs(np.linalg.eigvals(c.system.A - c.system.B @ K2)).max())
        return decide_lt(rho, 1.0, rtol=1e-12, eta=eta)
    return test


def _diff_k2_k1(reading: str):
    def test(c) -> Decision:
        tc = c.tc
        eta = _eta_safe(c, reading)
        s = c.system
        K1 = c.K - eta * c.projected_gradient
        K2 = _k2(c, eta)
        actual = lqr.cost(s, K2) - lqr.cost(s, K1)
        f = tc.f[reading]
        p = tc.ed.rho ** (c.kappa + 1)
        bound = eta * f["f1"].value * p + eta ** 2 * f["f2"].value * p ** 2 + eta ** 3 * f["f3"].value * p ** 3
        return decide_le(actual, bound * scale(), rtol=1e-9, eta=eta)
    return test


def _large_kappa_actual(c) -> Decision:
    tc = c.tc
    root = tc.step_size["derived"].terms["descent"].value
    eta = 0.5 * min(root, _eta_safe(c, "derived") * 2) / scale()
    K2 = _k2(c, eta)
    return decide_lt(lqr.cost(c.system, K2), c.ev.cost, rtol=1e-13, eta=eta, root=root)


def _resolvable(c) -> Decision:
    """The predicted decrease must exceed the rounding of C(K) for a floating-point comparison to decide it."""
    root = c.tc.step_size["derived"].terms["descent"].value
    eta = 0.5 * min(root, _eta_safe(c, "derived") * 2)
    g = c.projected_gradient
    dec = eta * float(np.sum(g * g))
    return decide_lt(1e-10 * c.ev.cost, dec, rtol=0, eta=eta, predicted_decrease=dec)


RESOLVABLE = Hypothesis("the step is resolvable in floating point: eta ||P grad C||_F^2 > 1e-10 C(K) (a limit of "
                        "the check, not a hypothesis of the paper)", _resolvable)


def _root_hyp(c) -> Decision:
    v = c.tc.step_size["derived"].terms["descent"].value
    return Decision(math.isfinite(v) and v > 0, v, {"descent root": v})


def _fazel_only(reading: str):
    return [Hypothesis(ED_TEXT, _ed_finite), _eta_hyp(reading)]


def corollary_entries() -> list:
    out = []
    for reading in ("as_printed", "derived", "derived_oracle"):
        out.append(make("corollary: Kbf'' stabilizing", "corollary", f"third term in the {reading} reading",
                        "If eta < sigma_1(Q) mu / (4 C(K) ||B|| (Upsilon(C(K)) + 1) C sqrt(d) sum_i L_i rho^{kappa+1}) "
                        "and K' is stabilizing, then K'' is stabilizing.", [STABLE, IN_MR] + _fazel_only(reading),
                        "K'' = K - eta h(K) (localized gradient) is stabilizing at eta = 0.99 x the third term",
                        _k2_stabilizing(reading), paper=_theorem_paper_cases, generated=_theorem_cases,
                        requires=LOCAL, constant="the third term's reciprocal (a step twice as large)",
                        sides=("the spectral radius at K'' (localized.localized_gradient, numpy eigenvalues)",
                               "the third term (bounds.theorem_constants)")))
    for label in ("corollary:diff between C(K'') and C(K')",):
        for reading in ("as_printed", "derived"):
            out.append(make(label, "corollary", f"f_1^j in the {reading} reading (derived here by netlqr_theory.bounds)",
                            "C(K'') - C(K') <= eta f_1^1 rho^{kappa+1} + eta^2 f_1^2 rho^{2(kappa+1)} + "
                            "eta^3 f_1^3 rho^{3(kappa+1)}", [STABLE, IN_MR] + _fazel_only(reading),
                            "the actual C(K'') - C(K') (K'' from the localized gradient) is within the polynomial",
                            _diff_k2_k1(reading), paper=_theorem_paper_cases, generated=_theorem_cases,
                            requires=LOCAL, constant="the polynomial",
                            sides=("the exact C(K'') - C(K') (localized.localized_gradient, lqr.cost)",
                                   "the polynomial in eta with f_1^j (bounds.theorem_constants)")))
    out.append(make("corollary: large enough kappa", "corollary",
                    "actual descent: kappa above the limit, eta half the root (derived reading)",
                    "If kappa > the lower limit, every eta in (0, (-varpi_1 - sqrt(varpi_1^2 - 4 varpi_2 varpi_0)) / "
                    "(2 varpi_2)] makes C decrease.", [STABLE, IN_MR, Hypothesis(ED_TEXT, _ed_finite),
                                                        _eta_hyp("derived"),
                                                        Hypothesis("the root is a positive number", _root_hyp),
                                                        RESOLVABLE],
                    "C(K'') < C(K) with K'' the localized-gradient step", _large_kappa_actual,
                    paper=_theorem_paper_cases, generated=_theorem_cases, requires=LOCAL,
                    constant="the range's end (a step past the root)",
                    sides=("the exact C(K'') (localized.localized_gradient, lqr.cost)",
                           "C(K) (lqr.evaluate) at the root of the derived cubic (bounds.theorem_constants)")))
    return out


def _root(v: Numbers) -> float:
    return (-v.w1 - math.sqrt(v.w1 ** 2 - 4 * v.w2 * v.w0)) / (2 * v.w2)


def _endpoint(v: Numbers) -> Decision:
    eta = _root(v)
    val = -eta * _poly(v, eta)
    scale = abs(v.w0) * eta + 1e-300
    # exactly zero in exact arithmetic: decide that the bound is not negative
    return Decision(False if abs(val) <= 1e-12 * scale else val < 0, -val, {"eta": eta, "bound at root": val})


# ------------------------------------------------------------- kappa limit
def _kappa_equiv(mode: str):
    """At kappa just above the printed limit, is varpi_0 > 0?"""
    def test(v: Numbers) -> Decision:
        g, f1, rho, d = v.g, v.f1, v.rho, v.d
        lim = math.log(f1 / g ** 2) / (-math.log(rho)) - 1        # the printed limit, f1 = 2 sqrt(d) C E C_ED sum L / s1(Q)
        kappa = lim + 1e-6 * (1 + abs(lim))
        p = rho ** (kappa + 1)
        if mode == "printed_varpi0":
            w0 = g - f1 * p
        elif mode == "squared_varpi0":
            w0 = g * g - f1 * p
        else:                                   # f_1^1 with the printed sqrt(d) of equ: bound on CKbf: 2 d ...
            w0 = g * g - math.sqrt(d) * f1 * p
        return decide_lt(0.0, w0, rtol=0, atol=0, kappa=kappa, varpi0=w0)
    return test


_KAP = _numbers(g=(0.05, 20.0), f1=(1.0, 1e4), rho=(0.05, 0.95), d=(1.0, 50.0))


def kappa_entries() -> list:
    stmt = ("kappa > (1/(-log rho)) log(2 sqrt(d) C(K) E(C(K)) C sum_i L_i / (||P grad C(K)||^2 sigma_1(Q))) - 1 "
            "(the first condition of corollary: large enough kappa: varpi_0 > 0)")
    return [
        make("condition:kappa low limit", "condition", "equivalent to varpi_0 > 0 with the printed varpi_0 = ||g|| - f_1^1 rho^{kappa+1}",
             stmt, [], "kappa just above the limit gives varpi_0 > 0", _kappa_equiv("printed_varpi0"),
             explicit=lambda: [Numbers("||g|| = 4, f = 100, rho = 0.5, d = 1", g=4.0, f1=100.0, rho=0.5, d=1.0)],
             generated=_KAP, sides=("the printed varpi_0 at kappa just above the limit", "0"),
             finding="The limit has ||P grad C||^2, consistent with varpi_0 = ||g||^2 - f rho^{kappa+1} (derived) and "
                     "not with the printed varpi_0 = ||g|| - f rho^{kappa+1}: for ||g|| > 1 the printed varpi_0 can "
                     "still be negative above the limit."),
        make("condition:kappa low limit", "condition",
             "with f_1^1 from the printed equ: bound on CKbf (its linear term carries sqrt(d) twice: 2 d ...)", stmt, [],
             "kappa just above the limit gives varpi_0 > 0", _kappa_equiv("cubic_sqrt_d"),
             explicit=lambda: [Numbers("d = 4", g=1.0, f1=10.0, rho=0.5, d=4.0)], generated=_KAP,
             sides=("varpi_0 with f_1^1 of equ: bound on CKbf (2 d ...)", "0"),
             finding="The linear term of equ: bound on CKbf is 2 sqrt(d) ||Xi_K'|| ||E_K'|| ||K''-K'|| with "
                     "||K''-K'|| <= eta C sqrt(d) sum L_i rho^{kappa+1}: its coefficient is 2 d (...), so the printed "
                     "limit (2 sqrt(d)) is short by log(sqrt d)/(-log rho)."),
    ]


# --------------------------------------------------------- T and the induction
def _T_implies(v: Numbers) -> Decision:
    a, D, eps = v.a, v.D, v.eps
    T = math.ceil(param("T_factor", 1.0) * math.log(D / eps) / a)
    val = (1 - a) ** T * D
    return decide_le(val, eps, rtol=1e-12, T=T)


def _T_hyp() -> list:
    return [Hypothesis("0 < a = eta mu^2 sigma_1(R) / ||Xi_K*|| < 1", lambda v: decide_lt(v.a, 1.0, rtol=0)),
            Hypothesis("C(K(0)) - C(K*) > epsilon > 0", lambda v: decide_lt(v.eps, v.D, rtol=0))]


def _T_paper(c) -> Decision:
    tc = c.tc
    T = math.ceil(tc.T_min.value * param("T_factor", 1.0))
    # (1 - a)^T D as D exp(T log1p(-a)): the naive power loses T * 1e-16 / a of its digits when a is tiny
    # (a = 1e-9, T = 1.4e9 moved it past epsilon by 3e-8 relative: a rounding of 1 - a, not of the statement)
    a = 1.0 / tc.T_factor.value
    D = tc.epsilon_at(0).value
    val = D * math.exp(T * math.log1p(-a))
    return decide_le(val, tc.epsilon, rtol=1e-9, T_min=tc.T_min.value, paper_T=PAPER_T, a=a,
                     naive_power=tc.epsilon_at(T).value)


def _T_case_hyp(c) -> Decision:
    tc = c.tc
    a = 1 / tc.T_factor.value
    return decide_lt(a, 1.0, rtol=0, a=a)


def _unroll(product: bool):
    def test(v: Numbers) -> Decision:
        a, X, e0, T = v.a, v.X, v.e0, int(v.T)
        e = e0
        for _ in range(T):                         # the recursion with equality (the worst case it allows)
            e = (1 - a) * e + X
        coeff = math.prod((1 - a) ** tau for tau in range(T)) if product else sum((1 - a) ** tau for tau in range(T))
        rhs = (1 - a) ** T * e0 + coeff * X * param("coefficient", 1.0)
        return all_of([("e_T <= (1-a)^T e_0 + (coefficient) X", decide_le(e, rhs, rtol=1e-10)),
                       ("coefficient <= 1/a", decide_le(coeff, 1 / a, rtol=1e-12))])
    return test


_UNROLL = _numbers(a=(0.01, 0.99), X=(0.0, 10.0), e0=(0.0, 10.0), T=(1.0, 30.0))


def _theorem_paper_params(c) -> Decision:  # the conclusion cannot be evaluated without running T_min steps
    return Decision(None, None, {}, reason="the conclusion is evaluated only when the hypotheses hold")


def _eta_meets(c) -> Decision:
    s = c.tc.step_size["derived"]
    ok = s.admits(PAPER_ETA)
    return Decision(ok, s.value.value - PAPER_ETA if math.isfinite(s.value.value) else None,
                    {"step-size bound": s.value.value, "binding": s.binding, "status": s.status, "eta": PAPER_ETA})


def _theorem_run(c) -> Decision:
    tc = c.tc
    T = math.ceil(tc.T_min.value) if math.isfinite(tc.T_min.value) else math.inf
    if not T <= PAPER_T:
        return Decision(None, None, {"T_min": tc.T_min.value},
                        reason=f"T >= T_min = {tc.T_min.value:.3g} steps of Algorithm 1 cannot be run here")
    from netlqr_theory.algorithm import run_algorithm

    run = run_algorithm(c.system, kappa=c.kappa, r=c.r, eta=tc.eta, T=T, K0=c.K, step_size_check=None,
                        optimal=c.opt)
    if run.status != "completed":
        return Decision(False, None, {"T": T, "message": run.message})
    gap = float(run.cost[-1]) - c.opt.cost
    return decide_le(gap, tc.performance["derived"]["bound"].value * scale(), rtol=1e-9, T=T)


def _theorem_hyps(c) -> Decision:
    s = c.tc.step_size["derived"]
    return Decision(s.admits(c.tc.eta) is True, None, {"eta": c.tc.eta, "step-size bound": s.value.value,
                                                       "status": s.status})


def _tc_eta_case(c: TheoremCase) -> TheoremCase:
    """A theorem case whose eta is half the derived step-size bound (when it is positive)."""
    s = c.tc.step_size["derived"]
    v = s.value.value
    if s.status == "ok" and math.isfinite(v) and v > 0:
        out = TheoremCase(c.system, c.K, r=c.r, kappa=c.kappa, eta=0.5 * v, name=c.name, paper=c.paper,
                          extra=dict(c.extra, eta_rule="half the derived step-size bound"))
        return out
    return c


class _EtaTheoremCase(TheoremCase):
    @cached_property
    def tc(self):
        from netlqr_theory import bounds

        return bounds.theorem_constants(self.system, self.K, r=self.r, kappa=self.kappa, certify=False,
                                        optimal=self.opt, evaluation=self.ev, eta=self.eta or PAPER_ETA)


def _theorem_eta_paper() -> list:
    out = []
    for c in _theorem_paper_cases():
        c2 = _tc_eta_case(c)
        out.append(_EtaTheoremCase(c2.system, c2.K, r=c2.r, kappa=c2.kappa, eta=c2.eta, name=c2.name, paper=True,
                                   extra=c2.extra))
    return out


def _theorem_eta_generated():
    return _theorem_cases().map(lambda c: _tc_eta_case(c)).map(
        lambda c: _EtaTheoremCase(c.system, c.K, r=c.r, kappa=c.kappa, eta=c.eta, name=c.name, extra=c.extra))


def _T_small(c) -> Decision:
    T = c.tc.T_min.value
    return decide_le(T, float(PAPER_T), rtol=0, T_min=T)


def _theorem_small_generated():
    """Two- and three-agent systems started at K(0) = 0 with a fast open loop: there T_min is a few thousand."""
    from netlqr_theory import strategies as nst

    lines = nst.connected_graphs(min_nodes=2, max_nodes=3, families=("line",))
    systems = nst.networked_systems(graphs=lines, max_block_dim=1, sigma0=(0.3, 0.7),
                                    target_spectral_radius=(0.05, 0.3))
    return systems.map(lambda s: _above_limit(TheoremCase(s, np.zeros((s.d_u, s.d_x)), r=1, kappa=30))).map(
        _tc_eta_case).map(lambda c: _EtaTheoremCase(c.system, c.K, r=c.r, kappa=c.kappa, eta=c.eta, name=c.name,
                                                    extra=c.extra))


def theorem_entries() -> list:
    stmt_T = ("T >= ||Xi_K*|| / (eta mu^2 sigma_1(R)) log((C(K(0)) - C(K*)) / epsilon) makes the transient "
              "(1 - eta mu^2 sigma_1(R)/||Xi_K*||)^T (C(K(0)) - C(K*)) at most epsilon")
    stmt_thm = ("Under the ED property along the process, eta satisfying condition:stepsizecondition and kappa above "
                "condition:kappa low limit, T >= condition:T condition gives C(K(T)) - C(K*) <= epsilon + "
                "||Xi_K*|| / (eta mu^2 sigma_1(R)) [M_1 F_1 rho^{kappa+1} + M_2 F_2 rho^r].")
    hyps_thm = [STABLE, Hypothesis(ED_TEXT, _ed_finite),
                Hypothesis("kappa above the lower limit", lambda c: _kappa_ok(c, "as_printed")),
                Hypothesis("eta satisfies condition:stepsizecondition (derived reading)", _theorem_hyps)]
    return [
        make("condition:T condition", "condition", "as printed, on numbers", stmt_T, _T_hyp(),
             "(1 - a)^T D <= epsilon at T = ceil((1/a) log(D/epsilon))", _T_implies,
             generated=_numbers(a=(1e-4, 0.999), D=(1e-3, 1e4), eps=(1e-6, 1.0)),
             sides=("(1 - a)^T D computed directly", "epsilon"),
             mutants=[Mutant("T half as long: T >= (1/(2a)) log(D/epsilon)", {"T_factor": 0.5})]),
        make("condition:T condition", "condition", "on the paper systems (derived constants, the paper's eta = 0.001)",
             stmt_T, [STABLE, Hypothesis("0 < a < 1", _T_case_hyp)], "the transient at T = T_min is at most epsilon",
             _T_paper, paper=_theorem_paper_cases, generated=_theorem_cases, requires=BOUNDS, known=False,
             sides=("the transient D exp(T log1p(-a)) at T = T_min (the check's own formula)",
                    "epsilon (bounds.theorem_constants)"), mutants=[Mutant("T half as long", {"T_factor": 0.5})]),
        make("appen:subsec:iteration results", "theorem", "as printed: the coefficient of X is prod_tau (1 - a)^tau",
             "e_t <= (1 - a) e_{t-1} + X for all t implies e_T <= (1 - a)^T e_0 + prod_{tau=0}^{T-1} (1 - a)^tau X <= "
             "(1 - a)^T e_0 + X / a", [Hypothesis("0 < a < 1", lambda v: decide_lt(v.a, 1.0, rtol=0))],
             "both inequalities hold for the recursion taken with equality", _unroll(True), generated=_UNROLL,
             explicit=lambda: [Numbers("a = 0.5, X = 1, e0 = 0, T = 2", a=0.5, X=1.0, e0=0.0, T=2.0)],
             sides=("the recursion iterated with equality", "the printed closed form"),
             finding="Unrolling the recursion gives sum_{tau} (1 - a)^tau X, not the product: the printed middle "
                     "line is false (the final bound X / a is still right)."),
        make("appen:subsec:iteration results", "theorem", "with the sum sum_tau (1 - a)^tau",
             "e_T <= (1 - a)^T e_0 + sum_{tau=0}^{T-1} (1 - a)^tau X <= (1 - a)^T e_0 + X / a",
             [Hypothesis("0 < a < 1", lambda v: decide_lt(v.a, 1.0, rtol=0))],
             "both inequalities hold for the recursion taken with equality", _unroll(False), generated=_UNROLL,
             sides=("the recursion iterated with equality", "the closed form with the sum"),
             mutants=[Mutant("the coefficient of X halved", {"coefficient": 0.5})]),
        make("result:performance of C(K(T))", "theorem", "as the consequence of the recursion and condition:T condition",
             "C(K(T)) - C(K*) <= epsilon + (1/a) X, X = M_1 F_1(C(K(0))) rho^{kappa+1} + M_2 F_2(C(K(0))) rho^r",
             [Hypothesis("0 < a < 1", lambda v: decide_lt(v.a, 1.0, rtol=0))],
             "with e_0 = D and T = ceil((1/a) log(D/epsilon)), the recursion e_t = (1-a) e_{t-1} + X ends below "
             "epsilon + X / a", _performance_numbers,
             generated=_numbers(a=(0.01, 0.99), X=(0.0, 10.0), D=(1e-2, 1e3), eps=(1e-4, 1.0)),
             sides=("the recursion iterated T times", "epsilon + X / a"),
             mutants=[Mutant("the 1/a dropped: C(K(T)) - C(K*) <= epsilon + X", {"a_power": 0})]),
        make("setup:simulation", "setup", "the paper's eta = 0.001 meets condition:stepsizecondition (derived "
             "reading, sigma0 = 0.1, K(0), kappa above its limit, r = 2)",
             "Section V-A: 'We set step size eta = 0.001.' (the theorem needs eta below the step-size bound)",
             [STABLE], "eta = 0.001 < the step-size bound", _eta_meets, paper=_theorem_paper_cases, requires=BOUNDS,
             known=False, sides=("the paper's eta = 0.001", "the derived step-size bound (bounds.theorem_constants)"),
             finding="The paper's step size exceeds the theorem's step-size bound by orders of magnitude, so the "
                     "simulations are outside the theorem's hypotheses."),
        make("theorem:main theorem", "theorem", "with the paper's simulation parameters (eta = 0.001, sigma0 as stated: 0)",
             stmt_thm, hyps_thm, "C(K(T)) - C(K*) <= the performance bound", _theorem_paper_params,
             paper=_theorem_paper_as_stated, requires=LOCAL, known=False,
             sides=("C(K(T)) - C(K*) of Algorithm 1 (algorithm.run_algorithm)", "the performance bound "
                    "(bounds.theorem_constants)")),
        make("theorem:main theorem", "theorem", "hypotheses met on the paper systems (sigma0 = 0.1, derived constants, "
             "eta half the step-size bound, kappa above its limit)", stmt_thm, hyps_thm,
             "C(K(T_min)) - C(K*) <= the performance bound (derived reading), Algorithm 1 run for T_min steps",
             _theorem_run, paper=_theorem_eta_paper, requires=ALG, known=False, constant="the performance bound",
             sides=("C(K(T_min)) - C(K*) of Algorithm 1 (algorithm.run_algorithm)", "the performance bound "
                    "(bounds.theorem_constants)")),
        make("theorem:main theorem", "theorem", "hypotheses met on small systems where T_min <= 4000 (2-3 agents, "
             "K(0) = 0, derived constants, eta half the step-size bound, kappa above its limit)", stmt_thm,
             hyps_thm + [Hypothesis("T_min <= 4000 (the run is affordable)", _T_small)],
             "C(K(T_min)) - C(K*) <= the performance bound (derived reading), Algorithm 1 run for T_min steps",
             _theorem_run, generated=_theorem_small_generated, requires=ALG, constant="the performance bound",
             sides=("C(K(T_min)) - C(K*) of Algorithm 1 (algorithm.run_algorithm)", "the performance bound "
                    "(bounds.theorem_constants)")),
    ]


def _one_step_gap(reading: str):
    def test(c) -> Decision:
        from netlqr_theory.localized import localized_gradient

        tc = c.tc
        M1, M2 = tc.M1F1.get(reading), tc.M2F2.get(reading)
        if M1 is None or M2 is None:
            return Decision(None, None, {}, reason=f"M_1 F_1, M_2 F_2 not available in the {reading} reading")
        eta = tc.eta
        K2 = c.K - eta * localized_gradient(c.system, c.K, c.kappa, c.r)
        lhs = lqr.cost(c.system, K2) - c.ev.cost
        rhs = -(1.0 / tc.T_factor.value) * (c.ev.cost - c.opt.cost) + (M1.value + M2.value) * scale()
        return decide_le(lhs, rhs, rtol=1e-9, eta=eta, M1F1=M1.value, M2F2=M2.value)
    return test


def _at_k0(c) -> Decision:
    return Decision(bool(np.array_equal(c.K, c.system.K0)), None, {"note": "M_1 F_1, M_2 F_2 are evaluated at K(0)"})


def one_step_entries() -> list:
    stmt = ("C(K'') - C(K) <= -eta mu^2 sigma_1(R) / ||Xi_K*|| (C(K) - C(K*)) + M_1 F_1(C(K)) rho^{kappa+1} + "
            "M_2 F_2(C(K)) rho^r")
    hyps = [STABLE, IN_MR, Hypothesis("K = K(0) (where the bounds module evaluates M_1 F_1 and M_2 F_2)", _at_k0),
            Hypothesis(ED_TEXT, _ed_finite),
            Hypothesis("eta satisfies condition:stepsizecondition (derived reading)", _theorem_hyps)]
    gen = lambda: _theorem_eta_generated()  # noqa: E731
    return [make("equ:one-step-gap", "corollary", f"M_1 F_1 and M_2 F_2 derived here ({reading} reading), eta half "
                 "the step-size bound, kappa above its limit", stmt, hyps,
                 "the actual one-step change with the localized gradient is within the bound", _one_step_gap(reading),
                 paper=_theorem_eta_paper, generated=gen, requires=LOCAL, constant="M_1 F_1 + M_2 F_2",
                 sides=("the exact C(K'') - C(K) (localized.localized_gradient, lqr.cost)",
                        "the rate term and M_1 F_1 + M_2 F_2 (bounds.theorem_constants)"))
            for reading in ("derived", "derived_oracle")]


def _performance_numbers(v: Numbers) -> Decision:
    a, X, D, eps = v.a, v.X, v.D, v.eps
    T = max(1, math.ceil(math.log(max(D / eps, 1.0 + 1e-12)) / a))
    e = D
    for _ in range(min(T, 200000)):
        e = (1 - a) * e + X
    return decide_le(e, eps + X / a ** param("a_power", 1), rtol=1e-10, T=T)


def entries() -> list:
    return (cubic_entries() + fifth_entries() + corollary_entries() + kappa_entries() + theorem_entries()
            + one_step_entries())


__all__ = ["entries", "Numbers", "TheoremCase"]
_ = Any

#: Identities of the library with itself (both sides one code path), checked in tests/test_proofs_identities.py.
IDENTITIES = {
    "derived_cubic": lambda v: decide_le(abs(_derived_rhs(v) - _derived_varpi_rhs(v)), 0.0,
                                         atol=1e-12 * (1 + abs(_derived_rhs(v)))),
    "fifth_derived": _fifth(False),
    "open_range": lambda v: all_of([(f"eta = {f} root", decide_lt(-_poly(v, f * _root(v)) * f * _root(v), 0.0,
                                                                   rtol=0)) for f in (0.5, 0.999)]),
    "kappa_squared": _kappa_equiv("squared_varpi0"),
}
