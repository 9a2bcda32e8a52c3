"""The constants of ``theorem:main theorem``, as printed and as derived here.

One controller ``K`` (default ``K0``), a control range ``r`` and a
communication range ``kappa`` determine

* the six terms of ``condition:stepsizecondition`` -- ``xi_perturbation``,
  ``convergence``, ``K2_stabilizing``, ``K1_stabilizing`` (``1 / L-bar``),
  ``descent`` and ``one`` -- their minimum and which one binds;
* ``L-bar`` (``equ:bar L``) and ``zeta``;
* ``Upsilon`` (``appen:equ:bound A-BK'``), ``E(.)`` (``appen:equ:EK' bound``),
  ``f_1^1, f_1^2, f_1^3`` (``appen:equ: C(K'')-C(K')``) and ``varpi_0..2``
  (``equ:error between C(K) and C(K'')``);
* the lower limit on ``kappa`` (``condition:kappa low limit``), the number of
  steps ``T`` (``condition:T condition``) and the final bound
  (``result:performance of C(K(T))``) with ``M_1 F_1`` and ``M_2 F_2``.

Readings.  Where the paper is ambiguous or a printed formula cannot be right,
each natural reading is computed and every number says which one it uses:

``as_printed``
    The formulas exactly as printed.  ``sigma_n`` is the *largest* eigenvalue
    (the paper's notation: ``sigma_1`` smallest), so ``L-bar`` divides by
    ``sigma_n(Q) = lambda_max(Q)``; ``Upsilon`` as printed in
    ``appen:equ:bound A-BK'``; ``varpi_0 = ||P grad|| - f_1^1 rho^(kappa+1)`` and
    ``varpi_1 = -f_1^2 rho^(2(kappa+1)) + (L-bar/2) ||P grad||`` as printed; the
    fifth term's root ``(-varpi_1 - sqrt(varpi_1^2 - 4 varpi_1 varpi_2)) / (2 varpi_2)``
    as printed in ``condition:stepsizecondition``.  The quantities the paper defers
    to its supplementary (``E``, ``zeta``, ``f_1^j``) are the ones derived here, with
    the extra ``sqrt(d)`` factors of the printed ``equ: bound on CKbf``.
``derived``
    Every formula re-derived from the cited lemmas (docs/theory/): ``L-bar``
    divides by ``sigma_1(Q)`` (Bu et al. 2019's ``lambda_1(Q)``); ``Upsilon`` with
    the factor 2 of ``grad C = 2 E Xi`` and without the misplaced ``sqrt(d)``;
    ``varpi_0 = ||P grad||_F^2 - f_1^1 rho^(kappa+1)``,
    ``varpi_1 = -f_1^2 rho^(2(kappa+1)) - (L-bar/2) ||P grad||_F^2``; the root
    ``(-varpi_1 - sqrt(varpi_1^2 - 4 varpi_2 varpi_0)) / (2 varpi_2)`` of
    ``corollary: large enough kappa``.
``derived_oracle``
    As ``derived`` but with the exact localized-gradient error
    ``||h(K) - P_{M^r} grad C(K)||_F`` in place of its ED bound
    ``sqrt(d) C sum_i L_i rho^(kappa+1)`` (what the theorem would give if the
    Exponential Decay bound were tight); needs :mod:`netlqr_theory.localized`.

Every number is a :class:`~netlqr_theory.certify.enclosure.Enclosure` (the library's one scalar
certified-number type): certified, ``[lo, hi]``, when all its inputs are enclosed by
:mod:`netlqr_theory.certify` (ED inputs are then taken as exact, as stated in ``note``); otherwise
undecided and "floating point, uncertified".  ``reading`` says which formula gave it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from ..certify.enclosure import Enclosure
from ..display import summary_repr
from ..examples import PAPER_PARAMETERS
from .. import lqr
from ..system import NetworkedSystem
from ..validate import check_real, options_of
from ._arith import BALL, FLOAT, ball_from_float, enclosure_of_ball
from .ed import EDConstants, ed_constants
from .exact_errors import gradient_error, gradient_sed_constant
from .primitives import UNCERTIFIED, Primitives, check_range, controller, primitives

#: The six terms of ``condition:stepsizecondition``, in the paper's order.
TERMS = ("xi_perturbation", "convergence", "K2_stabilizing", "K1_stabilizing", "descent", "one")

#: What each term guarantees (the paper's underbraces).
TERM_PURPOSE = {
    "xi_perturbation": "to bound ||Xi_K' - Xi_K||",
    "convergence": "to guarantee the convergence",
    "K2_stabilizing": "to guarantee that K'' is stabilizing",
    "K1_stabilizing": "1 / L-bar: to guarantee that K' is stabilizing",
    "descent": "C(K'') <= C(K)",
    "one": "eta < 1",
}

READINGS = ("as_printed", "derived", "derived_oracle")

#: ``L-bar`` readings: which eigenvalues stand for ``sigma_n(R)`` and ``sigma_n(Q)``.
L_BAR_READINGS = {
    "as_printed": ("r_max", "q_max", "sigma_n = largest eigenvalue (the paper's increasing order): "
                   "2 sigma_n(R) uses lambda_max(R), C(K0)/sigma_n(Q) uses lambda_max(Q)"),
    "natural": ("r_max", "q_min", "Bu et al. 2019 / derived here: lambda_max(R) and 1/lambda_min(Q) "
                "(||Xi_K|| <= C(K)/sigma_1(Q))"),
    "decreasing_order": ("r_min", "q_min", "sigma_n read as the smallest eigenvalue (decreasing order): "
                         "lambda_min(R) and lambda_min(Q)"),
}

AS_PRINTED = "as printed"
DERIVED = "derived here"


# -------------------------------------------------------------------- numbers
class _Missing(Exception):
    pass



class Space:
    """Attribute access to the primitive scalars in one number system (floats or arb balls): the one
    evaluator of the theorem's formulas, used here, by :mod:`netlqr_theory.bounds.uniform` and by the trajectory
    checks.

    >>> q = Space({"C0": 2.0, "C_star": 1.0, "norm_Rc0": 4.0, "mu": 1.0}, FLOAT)
    >>> float(E_of(q, q.C0, q.norm_Rc0)), float(E_of(q.with_values(C0=5.0), 5.0, q.norm_Rc0))
    (2.0, 4.0)
    """

    def __init__(self, mapping: Mapping[str, Any], ops: Any) -> None:
        self._m = dict(mapping)
        self.ops = ops

    def with_values(self, **values: Any) -> "Space":
        """The same space with some scalars replaced (a formula read at other inputs, e.g. a bound over S)."""
        return Space({**self._m, **values}, self.ops)

    def __getattr__(self, name: str) -> Any:
        try:
            v = self._m[name]
        except KeyError:
            raise AttributeError(name) from None
        if v is None:
            raise _Missing(name)
        return v

    def c(self, x: float) -> Any:
        """A constant in this number system."""
        if self.ops is FLOAT:
            return np.float64(x)
        return ball_from_float(x)

    def sqrt(self, x: Any) -> Any:
        return self.ops.sqrt(x)

    def log(self, x: Any) -> Any:
        return self.ops.log(x)


def evaluate(formula: Callable[["Space"], Any], fspace: "Space", bspace: "Space | None",
             reading: str, note: str | None = None) -> Enclosure:
    """A formula in both number systems: the float value and, with ``bspace``, the enclosure
    (uncertified, with the reason in ``note``, when an input is not enclosed)."""
    with np.errstate(all="ignore"):
        v = float(formula(fspace))
    why = "certification not available"
    if bspace is not None:
        try:
            out = enclosure_of_ball(formula(bspace), v, method=reading, note=note)
            if out.certified:
                return out
            why = "the enclosure is not finite"
        except _Missing as exc:
            why = f"input {exc.args[0]} is not enclosed"
        except (AttributeError, TypeError) as exc:
            why = f"an input is not enclosed ({exc})"
        except (ZeroDivisionError, ValueError) as exc:  # pragma: no cover - defensive
            why = str(exc)
    extra = f"{UNCERTIFIED}: {why}"
    return Enclosure.uncertified(v, reading, extra if note is None else f"{note}; {extra}")


# ------------------------------------------------------------ the formulas
# Every formula reads the scalars of a Space; d, n, and the ED products are
# put into the space by _spaces().

def E_of(q: Space, C: Any, norm_Rc: Any) -> Any:
    """``E(C) = sqrt((C - C*) ||R + (C/mu) B^T B|| / mu)`` (``appen:equ:EK' bound``)."""
    return q.sqrt((C - q.C_star) * norm_Rc / q.mu)


def E_at_K(q: Space) -> Any:
    """``sqrt(||R + B^T P_K B|| (C(K) - C*) / mu)`` (Fazel et al. 2018 bound on ``||E_K||_F`` at ``K``)."""
    return q.sqrt(q.norm_RK * (q.C - q.C_star) / q.mu)


def upsilon_as_printed(q: Space) -> Any:
    """``Upsilon(C(K))`` exactly as printed in ``appen:equ:bound A-BK'``."""
    e = E_at_K(q)
    return q.norm_A + q.sqrt(q.d) * q.norm_B / q.r_min * (e + q.norm_BPA) + q.norm_B * (q.C / q.q_min) * e


def upsilon_derived(q: Space) -> Any:
    """``||A|| + ||B|| ||K||_bound + 2 ||B|| (C/sigma_1(Q)) ||E||_bound`` (derived here, ``eta <= 1``)."""
    e = E_at_K(q)
    return q.norm_A + q.norm_B / q.r_min * (e + q.norm_BPA) + q.c(2.0) * q.norm_B * (q.C / q.q_min) * e


def zeta(q: Space) -> Any:
    """``zeta = sqrt(2) E(C(K0)) / sigma_1(Q)`` (derived here; the constant in ``equ:bar L``)."""
    return q.sqrt(q.c(2.0)) * E_of(q, q.C0, q.norm_Rc0) / q.q_min


def L_bar(q: Space, rsig: str, qsig: str) -> Any:
    """``equ:bar L`` with the chosen eigenvalues for ``sigma_n(R)`` and ``sigma_n(Q)``."""
    Rn, Qn = getattr(q, rsig), getattr(q, qsig)
    return (q.c(2.0) * Rn + q.c(2.0) * q.norm_B ** 2 * q.C0 / q.mu
            + q.c(4.0) * q.sqrt(q.c(2.0)) * zeta(q) * q.norm_B * q.C0 / q.mu) * q.C0 / Qn


def xi_perturbation(q: Space) -> Any:
    """First term: ``(1/16) (sigma_1(Q) mu / C(K))^2 / (||B|| ||P grad C|| (1 + ||A - BK||))``."""
    return q.c(1 / 16) * (q.q_min * q.mu / q.C) ** 2 / (q.norm_B * q.grad_proj_2 * (1 + q.norm_AK))


def convergence(q: Space) -> Any:
    """Second term: ``sigma_1(Q) / (32 C(K) ||R + B^T P_K B||)``."""
    return q.q_min / (q.c(32.0) * q.C * q.norm_RK)


def ed_free_terms(*, q_min: float, mu: float, C: float, norm_B: float, grad_proj_2: float, norm_AK: float,
                  norm_RK: float) -> dict[str, float]:
    """The first two terms of ``condition:stepsizecondition`` from plain numbers, in floating point.

    ``xi_perturbation`` (:func:`xi_perturbation`) and ``convergence`` (:func:`convergence`): the one
    home of the two formulas, read at the given scalars (``q_min = sigma_1(Q)``, ``mu = sigma_1(Psi)``,
    ``C = C(K)``, ``norm_B = ||B||``, ``grad_proj_2 = ||P_{M^r} grad C(K)||``,
    ``norm_AK = ||A - B K||``, ``norm_RK = ||R + B^T P_K B||``).  A zero projected gradient gives
    ``xi_perturbation = inf``.

    >>> t = ed_free_terms(q_min=1.0, mu=0.5, C=2.0, norm_B=1.0, grad_proj_2=1.0, norm_AK=1.0, norm_RK=1.0)
    >>> t["convergence"] == 1 / 64, t["xi_perturbation"] == (1 / 16) * (0.5 / 2.0) ** 2 / 2
    (True, True)
    """
    values = {"q_min": q_min, "mu": mu, "C": C, "norm_B": norm_B, "grad_proj_2": grad_proj_2, "norm_AK": norm_AK,
              "norm_RK": norm_RK}
    q = Space({k: np.float64(v) for k, v in values.items()}, FLOAT)
    with np.errstate(all="ignore"):
        return {"xi_perturbation": float(xi_perturbation(q)), "convergence": float(convergence(q))}


def K2_stabilizing(q: Space, ups: Any, delta: Any) -> Any:
    """Third term: ``sigma_1(Q) mu / (4 C(K) ||B|| (Upsilon + 1) delta)``, ``delta`` the bound on ``||K''-K'||/eta``."""
    return q.q_min * q.mu / (q.c(4.0) * q.C * q.norm_B * (ups + 1) * delta)


def a_xi(q: Space, ups: Any) -> Any:
    """``4 (C/sigma_1(Q))^2 ||B|| (Upsilon + 1) / mu``: Fazel et al. 2018 Lemma 16 at ``K'`` with ``||A-BK'|| <= Upsilon``."""
    return q.c(4.0) * (q.C / q.q_min) ** 2 * q.norm_B * (ups + 1) / q.mu


def c_coefficients(q: Space, ups: Any, printed: bool) -> tuple[Any, Any, Any]:
    """``(c_1, c_2, c_3)`` with ``C(K'') - C(K') <= c_1 x + c_2 x^2 + c_3 x^3`` for ``x >= ||K'' - K'||_F``.

    Derived here from the cost difference lemma:
    ``C(K'') - C(K') <= ||Xi_K''|| (2 ||E_K'||_F x + ||R + B^T P_K' B|| x^2)`` and
    ``||Xi_K''|| <= C/sigma_1(Q) + a_xi x``.  ``printed=True`` multiplies by the
    ``sqrt(d)`` factors of the printed ``equ: bound on CKbf``.
    """
    E = E_of(q, q.C, q.norm_Rc)
    a = a_xi(q, ups)
    xi = q.C / q.q_min
    c1 = q.c(2.0) * xi * E
    c2 = xi * q.norm_Rc + q.c(2.0) * a * E
    c3 = a * q.norm_Rc
    if printed:
        s = q.sqrt(q.d)
        return s * c1, s * c2, s * c3
    return c1, c2, c3


def varpi(q: Space, L: Any, c: tuple[Any, Any, Any], delta: Any, printed: bool) -> tuple[Any, Any, Any]:
    """``(varpi_0, varpi_1, varpi_2)`` with ``f_1^j rho^(j(kappa+1)) = c_j delta^j``.

    ``printed=True``: as printed (``||P grad||`` to the first power, ``+ (L/2) ||P grad||``);
    otherwise derived from ``-(eta - L eta^2/2) ||P grad||_F^2 + sum_j eta^j c_j delta^j``.
    """
    g = q.grad_proj_F
    t1, t2, t3 = c[0] * delta, c[1] * delta ** 2, c[2] * delta ** 3
    if printed:
        return g - t1, -t2 + L / 2 * g, -t3
    return g * g - t1, -t2 - L / 2 * g * g, -t3


def _smallest_positive_root(q: Space, a: Any, b: Any, disc: Any, c: Any) -> Any:
    """``(-b - sqrt(disc)) / (2 a)``, evaluated without cancellation: when ``b <= 0`` the equal form
    ``2 c / (-b + sqrt(disc))`` (valid when ``disc = b^2 - 4 a c``) is used; ``a = 0`` gives ``-c / b``."""
    if float(a) == 0:                  # exact gradient (varpi_2 = 0): the root of the linear b x + c
        return -c / b
    root = q.sqrt(disc)
    if float(b) <= 0:
        return q.c(2.0) * c / (-b + root)
    return (-b - root) / (q.c(2.0) * a)


def root_condition(q: Space, w: tuple[Any, Any, Any]) -> Any:
    """Fifth term as printed in ``condition:stepsizecondition``: ``(-w1 - sqrt(w1^2 - 4 w1 w2)) / (2 w2)``
    (the root of ``w2 x^2 + w1 x + w1``)."""
    w0, w1, w2 = w
    return _smallest_positive_root(q, w2, w1, w1 * w1 - q.c(4.0) * w1 * w2, w1)


def root_corollary(q: Space, w: tuple[Any, Any, Any]) -> Any:
    """The root of ``corollary: large enough kappa``: ``(-w1 - sqrt(w1^2 - 4 w2 w0)) / (2 w2)``."""
    w0, w1, w2 = w
    return _smallest_positive_root(q, w2, w1, w1 * w1 - q.c(4.0) * w2 * w0, w0)


def kappa_limit(q: Space, power: int) -> Any:
    """``condition:kappa low limit``: ``log(2 sqrt(d) C E(C) C_ED sum L / (||P grad||^power sigma_1(Q))) / (-log rho) - 1``.

    ``power = 2`` as printed (and as derived from ``varpi_0 > 0``); ``power = 1``
    is what the printed ``varpi_0 = ||P grad|| - f_1^1 rho^(kappa+1)`` would give.
    """
    E = E_of(q, q.C, q.norm_Rc)
    num = q.c(2.0) * q.sqrt(q.d) * q.C * E * q.ed_CL
    return q.log(num / (q.grad_proj_F ** power * q.q_min)) / (-q.log(q.ed_rho)) - 1


def T_factor(q: Space) -> Any:
    """``||Xi_K*|| / (eta mu^2 sigma_1(R))`` (``condition:T condition``)."""
    return q.norm_Xi_star / (q.eta * q.mu ** 2 * q.r_min)


def T_min(q: Space) -> Any:
    """``condition:T condition``: ``||Xi_K*|| / (eta mu^2 sigma_1(R)) log((C(K0) - C*) / epsilon)``."""
    return T_factor(q) * q.log((q.C0 - q.C_star) / q.epsilon)


def first_term_at_T(q: Space) -> Any:
    """``(1 - eta mu^2 sigma_1(R) / ||Xi_K*||)^T (C(K0) - C*)``: the transient of the induction at ``T = q.T``."""
    return (1 - q.eta * q.mu ** 2 * q.r_min / q.norm_Xi_star) ** q.T * (q.C0 - q.C_star)


# ------------------------------------------------------------------ results
@dataclass(frozen=True)
class StepSize:
    """``condition:stepsizecondition`` under one reading.

    Attributes
    ----------
    reading : str
    terms : dict name -> Enclosure
        The six terms, keyed by :data:`TERMS`.
    value : Enclosure
        Their minimum (``eta`` must be strictly smaller).
    binding : str or None
        The term that attains the minimum (``None`` when undefined).
    status : str
        ``"ok"`` (some ``eta > 0`` satisfies the condition), ``"vacuous"`` (some
        term is ``<= 0``: no step size satisfies it) or ``"undefined"`` (a term is ``nan``).
    """

    __repr__ = summary_repr

    reading: str
    terms: dict[str, Enclosure]
    value: Enclosure
    binding: str | None
    status: str

    def admits(self, eta: float) -> bool | None:
        """Three-valued: does ``eta`` satisfy the condition?"""
        if self.status == "vacuous":
            return False
        if self.status == "undefined":
            return None
        cert = self.value.gt(eta)
        if cert is not None:
            return cert
        return bool(eta < self.value.value)


@dataclass(frozen=True, eq=False)
class TheoremConstants:
    """Every constant of ``theorem:main theorem`` at one ``(K, r, kappa)``; see the module docstring.

    Attributes
    ----------
    r, kappa : float
    eta : float
        Step size used where a formula needs one (``T``, the performance bound, ``M_1 F_1``).
    epsilon : float
        The ``epsilon`` of ``condition:T condition``.
    ed : EDConstants
    primitives : Primitives
        Scalars at ``K``; ``primitives0`` at ``K0`` (the same object when ``K = K0``).
    step_size : dict reading -> StepSize
    L_bar : dict reading -> Enclosure
        Readings of :data:`L_BAR_READINGS`.
    zeta, E, E0 : Enclosure
        ``zeta``, ``E(C(K))`` and ``E(C(K0))``.
    upsilon : dict {"as_printed", "derived"} -> Enclosure
    f : dict reading -> dict {"f1","f2","f3"} -> Enclosure
        ``f_1^j(C(K))`` (``c_j s^j`` with ``s = sqrt(d) C sum L_i``).
    varpi : dict reading -> dict {"varpi_0","varpi_1","varpi_2"} -> Enclosure
    descent_variants : dict
        All four combinations of (printed / derived ``varpi``) x (condition / corollary root).
    kappa_lower_limit : dict -> Enclosure
    oracle : dict
        ``delta`` (the exact ``||h - P grad||_F``) and the oracle's smallest good kappa.
    T_min, T_factor : Enclosure
    performance : dict reading -> dict of Enclosure
    M1F1, M2F2 : dict reading -> Enclosure
    C_grad : Enclosure
        SED constant of ``grad C(K0)`` at rate ``rho`` (max_ij ||[grad]_ij||_F rho^-dist).
    findings : list of str
    """

    __repr__ = summary_repr

    r: float
    kappa: float
    eta: float
    epsilon: float
    ed: EDConstants
    primitives: Primitives
    primitives0: Primitives = field(repr=False)
    step_size: dict[str, StepSize]
    L_bar: dict[str, Enclosure]
    zeta: Enclosure = field(repr=False)
    E: Enclosure = field(repr=False)
    E0: Enclosure = field(repr=False)
    upsilon: dict[str, Enclosure] = field(repr=False)
    f: dict[str, dict[str, Enclosure]] = field(repr=False)
    varpi: dict[str, dict[str, Enclosure]] = field(repr=False)
    descent_variants: dict[str, Enclosure] = field(repr=False)
    kappa_lower_limit: dict[str, Enclosure] = field(repr=False)
    oracle: dict[str, Any] = field(repr=False)
    T_min: Enclosure
    T_factor: Enclosure = field(repr=False)
    performance: dict[str, dict[str, Enclosure]] = field(repr=False)
    M1F1: dict[str, Enclosure] = field(repr=False)
    M2F2: dict[str, Enclosure] = field(repr=False)
    C_grad: Enclosure = field(repr=False)
    findings: list[str] = field(default_factory=list)

    def epsilon_at(self, T: int) -> Enclosure:
        """The transient ``(1 - eta mu^2 sigma_1(R)/||Xi*||)^T (C(K0) - C*)`` after ``T`` steps."""
        fs, bs = _spaces(self.primitives0, self.ed, self.kappa, self.eta, self.epsilon, T=T)
        return evaluate(first_term_at_T, fs, bs, AS_PRINTED)


def _spaces(p: Primitives, ed: EDConstants, kappa: float, eta: float, epsilon: float, *,
            delta_oracle: float | None = None, T: int | None = None) -> tuple[Space, Space | None]:
    fv: dict[str, Any] = {k: np.float64(v) for k, v in p.values.items()}
    fv["d"] = np.float64(p.d)
    fv["eta"] = np.float64(eta)
    fv["epsilon"] = np.float64(epsilon)
    fv["T"] = np.float64(T if T is not None else 0)
    CL = (ed.C * ed.sum_L) if (ed.C is not None) else math.nan
    fv["ed_CL"] = np.float64(CL)
    fv["ed_rho"] = np.float64(ed.rho if ed.rho is not None else math.nan)
    fv["delta_ed"] = np.float64(ed.error_bound(p.d, kappa))
    fv["delta_oracle"] = np.float64(delta_oracle if delta_oracle is not None else math.nan)
    fs = Space(fv, FLOAT)
    if not p.certified:
        return fs, None
    bv: dict[str, Any] = dict(p.balls)
    for k in ("d", "eta", "epsilon", "T"):
        bv[k] = ball_from_float(fv[k])
    bv["ed_CL"] = ball_from_float(CL) if math.isfinite(CL) else None
    bv["ed_rho"] = ball_from_float(ed.rho) if ed.rho is not None else None
    if ed.finite and math.isfinite(kappa):
        from flint import arb
        bv["delta_ed"] = (arb(p.d).sqrt() * ball_from_float(ed.C) * ball_from_float(ed.sum_L)
                          * ball_from_float(ed.rho) ** (arb(kappa) + 1))
    else:
        bv["delta_ed"] = None
    bv["delta_oracle"] = None      # floating point: the localized gradient is not enclosed
    return fs, Space(bv, BALL)


def _step_status(terms: dict[str, Enclosure]) -> tuple[Enclosure, str | None, str]:
    vals = {k: t.value for k, t in terms.items()}
    nonpos = [k for k, v in vals.items() if not math.isnan(v) and v <= 0]
    nans = [k for k, v in vals.items() if math.isnan(v)]
    if nonpos:
        k = min(nonpos, key=lambda k: vals[k])
        t = terms[k]
        return t.with_note(f"vacuous: term {k} is {t.value:.6g} <= 0, so no step size satisfies the condition"), k, \
            "vacuous"
    if nans:
        return Enclosure.uncertified(math.nan, terms[nans[0]].reading,
                                     f"undefined: term(s) {', '.join(nans)} are not real numbers"), None, "undefined"
    k = min(vals, key=lambda k: vals[k])
    certified = all(t.certified for t in terms.values())
    note = None if certified else f"{UNCERTIFIED}: some term is not enclosed"
    return Enclosure.minimum(list(terms.values()), method=terms[k].reading, note=note), k, "ok"


@dataclass(frozen=True, eq=False)
class TheoremOptions:
    """What :func:`theorem_constants` is given besides the system, ``K`` and the ranges: they travel
    together (a caller builds one and varies the ED inputs or the ranges).

    Attributes
    ----------
    ed : EDConstants, optional
        ED inputs (default :func:`~netlqr_theory.bounds.ed.ed_constants` at ``K``).
    eta : float, optional
        Step size for ``T`` and the performance bound (default: the paper's 0.001).
    epsilon : float, optional
        Target of ``condition:T condition`` (default ``1e-3 C(K*)``: a relative gap of 1e-3).
    optimal, evaluation : optional
        Precomputed optimum and evaluation of ``K``.
    certify : bool
        Enclose the numbers with :mod:`netlqr_theory.certify` when available.
    oracle : bool
        Compute the ``derived_oracle`` reading (needs :mod:`netlqr_theory.localized`).
    prims, prims0 : Primitives, optional
        Precomputed scalars at ``K`` and at ``K0``.
    """

    ed: EDConstants | None = None
    eta: float | None = None
    epsilon: float | None = None
    optimal: lqr.OptimalController | None = None
    evaluation: lqr.Evaluation | None = None
    certify: bool = True
    oracle: bool = True
    prims: Primitives | None = None
    prims0: Primitives | None = None


def theorem_constants(system: NetworkedSystem, K: Any = None, options: TheoremOptions | None = None, *,
                      r: float, kappa: float, **fields: Any) -> TheoremConstants:
    """Evaluate every constant of ``theorem:main theorem`` at ``(K, r, kappa)``.

    Parameters
    ----------
    system : NetworkedSystem
    K : array (d_u, d_x), optional
        Stabilizing controller at which the step-size condition is evaluated (default ``K0``).
    options : TheoremOptions, optional
        The ED inputs, ``eta`` and ``epsilon``, what is already computed, what to certify; its fields
        may be given one by one (``ed=..., eta=..., certify=False``).
    r, kappa : float
        Control and communication ranges.

    Returns
    -------
    TheoremConstants

    Raises
    ------
    UnstableControllerError
        If ``K`` or ``K0`` does not stabilize.
    InputError
        If ``eta`` or ``epsilon`` is not positive.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=5, sigma0=0.2)
    >>> tc = theorem_constants(sys, r=2, kappa=2, certify=False)
    >>> s = tc.step_size["derived"]
    >>> s.value.value == min(t.value for t in s.terms.values())
    True
    >>> tc.step_size["derived"].terms["K1_stabilizing"].value == 1 / tc.L_bar["natural"].value
    True
    """
    o = options_of(TheoremOptions, options, fields)
    r = check_range(r, "r")
    kappa = check_range(kappa, "kappa")
    eta = PAPER_PARAMETERS["eta"] if o.eta is None else check_real(o.eta, "eta", positive=True)
    K = controller(system, K)
    opt = o.optimal if o.optimal is not None else lqr.optimal_controller(system)
    p = o.prims if o.prims is not None else primitives(system, K, r=r, optimal=opt, evaluation=o.evaluation,
                                                         certify=o.certify)
    if o.prims0 is not None:
        p0 = o.prims0
    elif np.array_equal(K, system.K0):
        p0 = p
    else:
        p0 = primitives(system, system.K0, r=r, optimal=opt, evaluation=p.evaluation0, certify=o.certify)
    epsilon = check_real(1e-3 * opt.cost if o.epsilon is None else o.epsilon, "epsilon", positive=True)
    ed = o.ed if o.ed is not None else ed_constants(system, K, r=r, evaluation=p.evaluation)
    delta_or = gradient_error(system, K, kappa, r, p.evaluation.gradient) if o.oracle else None
    c = _Evaluation(_spaces(p, ed, kappa, eta, epsilon, delta_oracle=delta_or),
                    _spaces(p0, ed, kappa, eta, epsilon, delta_oracle=delta_or), ed, kappa)
    mixed = "as printed (deferred parts derived here)"
    Lb = {name: c.ev(lambda q, a=a, b=b: L_bar(q, a, b), mixed if name == "as_printed" else DERIVED, desc)
          for name, (a, b, desc) in L_BAR_READINGS.items()}
    ups = {"as_printed": c.ev(upsilon_as_printed, AS_PRINTED), "derived": c.ev(upsilon_derived, DERIVED)}
    steps, fdict, wdict = _step_sizes(c, delta_or is not None)
    perf, M1, M2, C_grad = _performance(system, c, (p0, r), delta_or is not None)
    orc: dict[str, Any] = {"delta": delta_or,
                           "note": "exact ||h(K) - P_{M^r} grad C(K)||_F = ||K'' - K'||_F / eta "
                                   "(floating point, uncertified)" if delta_or is not None
                           else "netlqr_theory.localized not available"}
    tc = TheoremConstants(r, kappa, eta, epsilon, ed, p, p0, steps, Lb, c.ev(zeta, DERIVED),
                          c.ev(lambda q: E_of(q, q.C, q.norm_Rc), AS_PRINTED,
                               "appen:equ:EK' bound at C(K); identified with E(.)"),
                          c.ev(lambda q: E_of(q, q.C0, q.norm_Rc0), AS_PRINTED, "appen:equ:EK' bound at C(K0)"),
                          ups, fdict, wdict, _descent_variants(c), _kappa_limits(c), orc,
                          c.ev(T_min, AS_PRINTED, zero=True), c.ev(T_factor, AS_PRINTED, zero=True), perf, M1, M2,
                          C_grad)
    tc.findings.extend(_findings(tc))
    return tc


#: The note of an enclosure that takes the ED inputs as exact.
COND_NOTE = "enclosure conditional on the ED inputs (C, rho, L_i) taken as exact"

#: The three readings of the step-size condition: Upsilon, the L-bar eigenvalues, printed or derived
#: varpi and f-terms, the root, the gradient-error bound ``delta`` and the reading's label.
READING_SPECS = {
    "as_printed": dict(ups=upsilon_as_printed, L=("r_max", "q_max"), printed=True, root=root_condition,
                       delta="delta_ed", reading="as printed (deferred parts derived here)"),
    "derived": dict(ups=upsilon_derived, L=("r_max", "q_min"), printed=False, root=root_corollary,
                    delta="delta_ed", reading=DERIVED),
    "derived_oracle": dict(ups=upsilon_derived, L=("r_max", "q_min"), printed=False, root=root_corollary,
                           delta="delta_oracle", reading=DERIVED + " (exact gradient error for the ED bound)"),
}


@dataclass(frozen=True, eq=False)
class _Evaluation:
    """The two pairs of number spaces of one :func:`theorem_constants` call (at ``K`` and at ``K0``: floats
    and, when certified, arb balls), the ED inputs and ``kappa``; :meth:`ev` evaluates a formula in them."""

    at_K: tuple
    at_K0: tuple
    ed: EDConstants
    kappa: float

    @property
    def ed_note(self) -> str | None:
        return None if self.ed.finite else self.ed.status()

    def ev(self, fn: Callable[[Space], Any], reading: str, note: str | None = None, *, zero: bool = False
           ) -> Enclosure:
        fs, bs = self.at_K0 if zero else self.at_K
        return evaluate(fn, fs, bs, reading, note)


def _step_sizes(c: _Evaluation, oracle: bool) -> tuple[dict, dict, dict]:
    """The six terms of ``condition:stepsizecondition`` per reading, with its ``f_1^j`` and ``varpi_j``."""
    steps: dict[str, StepSize] = {}
    fdict: dict[str, dict[str, Enclosure]] = {}
    wdict: dict[str, dict[str, Enclosure]] = {}
    for name, sp in READING_SPECS.items():
        if name == "derived_oracle" and not oracle:
            continue
        dname = sp["delta"]
        note_ed = (COND_NOTE if dname == "delta_ed" else "floating point: exact localized gradient error")
        if dname == "delta_ed" and c.ed_note:
            note_ed = c.ed_note

        def delta(q, dname=dname):
            return getattr(q, dname)

        def Lf(q, sp=sp):
            return L_bar(q, *sp["L"])

        def cs(q, sp=sp):
            return c_coefficients(q, sp["ups"](q), sp["printed"])

        def ws(q, sp=sp, delta=delta, Lf=Lf, cs=cs):
            return varpi(q, Lf(q), cs(q), delta(q), sp["printed"])

        terms = {
            "xi_perturbation": c.ev(xi_perturbation, AS_PRINTED),
            "convergence": c.ev(convergence, AS_PRINTED),
            "K2_stabilizing": c.ev(lambda q, sp=sp, delta=delta: K2_stabilizing(q, sp["ups"](q), delta(q)),
                                   sp["reading"], note_ed),
            "K1_stabilizing": c.ev(lambda q, Lf=Lf: 1 / Lf(q), sp["reading"]),
            "descent": c.ev(lambda q, sp=sp, ws=ws: sp["root"](q, ws(q)), sp["reading"], note_ed),
            "one": Enclosure.exact(1.0, AS_PRINTED),
        }
        val, binding, status = _step_status(terms)
        steps[name] = StepSize(name, terms, val, binding, status)
        # f_1^j = c_j s^j with s = delta / rho^(kappa+1); for the oracle only f_1^j rho^(j(kappa+1)) exists
        if dname == "delta_ed":
            def fj(q, j, cs=cs):
                s = q.delta_ed / q.ed_rho ** (q.c(c.kappa) + 1)
                return cs(q)[j - 1] * s ** j
            fdict[name] = {f"f{j}": c.ev(lambda q, j=j, fj=fj: fj(q, j), sp["reading"], note_ed) for j in (1, 2, 3)}
        else:
            fdict[name] = {f"f{j}_rho{j}": c.ev(lambda q, j=j, cs=cs, delta=delta: cs(q)[j - 1] * delta(q) ** j,
                                                sp["reading"], note_ed) for j in (1, 2, 3)}
        wdict[name] = {f"varpi_{j}": c.ev(lambda q, j=j, ws=ws: ws(q)[j], sp["reading"], note_ed) for j in (0, 1, 2)}
    return steps, fdict, wdict


def _descent_variants(c: _Evaluation) -> dict[str, Enclosure]:
    """The fifth term in all four combinations of (printed / derived ``varpi``) x (condition / corollary root)."""
    variants = {}
    for vp in ("printed", "derived"):
        for rt, fn in (("condition", root_condition), ("corollary", root_corollary)):
            def w(q, vp=vp):
                if vp == "printed":
                    return varpi(q, L_bar(q, "r_max", "q_max"), c_coefficients(q, upsilon_as_printed(q), True),
                                 q.delta_ed, True)
                return varpi(q, L_bar(q, "r_max", "q_min"), c_coefficients(q, upsilon_derived(q), False),
                             q.delta_ed, False)
            variants[f"{vp}_varpi__{rt}_root"] = c.ev(lambda q, fn=fn, w=w: fn(q, w(q)),
                                                      "as printed (deferred parts derived here)",
                                                      c.ed_note or COND_NOTE)
    return variants


def _kappa_limits(c: _Evaluation) -> dict[str, Enclosure]:
    """``condition:kappa low limit`` as printed and from the printed ``varpi_0`` (``+inf`` without finite ``L_i``)."""
    kl = {"as_printed": c.ev(lambda q: kappa_limit(q, 2), AS_PRINTED + " (E(.) derived here; equals the limit "
                             "derived from varpi_0 > 0)", c.ed_note or COND_NOTE),
          "from_printed_varpi0": c.ev(lambda q: kappa_limit(q, 1), "from the printed varpi_0 = ||P grad|| - f_1^1 "
                                      "rho^(kappa+1)", c.ed_note or COND_NOTE)}
    if not math.isfinite(c.ed.sum_L):
        kl = {k: Enclosure.uncertified(math.inf, v.reading, c.ed.status()) for k, v in kl.items()}
    return kl


def M1F1(q: Space, x: Any) -> Any:
    """``M_1 F_1(C(K0)) rho^(kappa+1) = c_1 x + c_2 x^2 + c_3 x^3`` (derived here; ``x = eta delta`` the bound
    on ``||K'' - K'||_F``, or a function of the space that gives it)."""
    c = c_coefficients(q, upsilon_derived(q), False)
    x = x(q) if callable(x) else x
    return c[0] * x + c[1] * x ** 2 + c[2] * x ** 3


def M2F2(q: Space, x: Any) -> Any:
    """``M_2 F_2(C(K0)) rho^r = C/sigma_1(Q) (2 E(C) x + ||R + (C/mu) B^T B|| x^2)`` (derived here; ``x`` the
    bound on ``||K' - K^h||_F``, or a function of the space that gives it)."""
    E_ = E_of(q, q.C, q.norm_Rc)
    x = x(q) if callable(x) else x
    return q.C / q.q_min * (q.c(2.0) * E_ * x + q.norm_Rc * x * x)


def _performance(system: NetworkedSystem, c: _Evaluation, at: tuple, oracle: bool) -> tuple:
    """``result:performance of C(K(T))`` at ``K0`` (``F_1``, ``F_2`` are functions of ``C(K(0))``) in the
    derived readings: the bound, the relative bound, ``M_1 F_1``, ``M_2 F_2``, and ``C_grad``."""
    p0, r = at
    fs0, bs0 = c.at_K0
    ed, rho = c.ed, c.ed.rho
    C_grad = Enclosure.uncertified(math.nan, DERIVED, "rho not available")
    if rho is not None:
        C_grad = Enclosure.uncertified(gradient_sed_constant(system, p0.evaluation.gradient, rho), DERIVED,
                                       f"SED constant of grad C(K0) at rate rho (evaluated at K0, a lower bound on "
                                       f"a uniform constant); {UNCERTIFIED}")
    n_out = int((~system.graph.within(r)).sum(axis=1).max())
    perf: dict[str, dict[str, Enclosure]] = {}
    M1: dict[str, Enclosure] = {}
    M2: dict[str, Enclosure] = {}
    for name, dname, d2 in (("derived", "delta_ed", "ed"), ("derived_oracle", "delta_oracle", "oracle")):
        if name == "derived_oracle" and not oracle:
            continue
        if d2 == "ed":
            x2 = (system.n * n_out * C_grad.value * rho ** r) if rho is not None else math.nan
            x2_note = "n max_i |N_i^{-r}| C_grad rho^r (the printed chain)"
        else:
            x2 = p0.values["grad_out_F"]
            x2_note = "exact ||grad C(K0) - P_{M^r} grad C(K0)||_F"
        fs0._m["x2"] = np.float64(x2)
        if bs0 is not None:
            bs0._m["x2"] = p0.balls["grad_out_F"] if d2 == "oracle" else None

        def m1(q, dname=dname):
            return M1F1(q, lambda q: q.eta * getattr(q, dname))

        def m2(q):
            return M2F2(q, lambda q: q.eta * q.x2)

        note_p = (c.ed_note or COND_NOTE) if d2 == "ed" else "floating point: exact errors"
        M1[name] = evaluate(m1, fs0, bs0, DERIVED, "M_1 F_1(C(K0)) rho^(kappa+1): the bound on C(K'')-C(K') at "
                             "eta; " + note_p)
        M2[name] = evaluate(m2, fs0, bs0, DERIVED, f"M_2 F_2(C(K0)) rho^r with ||K'-K^h||_F <= eta x, x = {x2_note}")

        def gap(q, m1=m1, m2=m2):
            return q.epsilon + T_factor(q) * (m1(q) + m2(q))

        def gap_rel(q, gap=gap):
            return gap(q) / q.C_star

        perf[name] = {"bound": evaluate(gap, fs0, bs0, AS_PRINTED + " (M_1 F_1, M_2 F_2 derived here)", note_p),
                      "relative_bound": evaluate(gap_rel, fs0, bs0, "bound / C(K*)", note_p)}
        if d2 == "ed" and not math.isfinite(ed.sum_L):
            perf[name] = {k: Enclosure.uncertified(math.inf, v.reading, ed.status()) for k, v in perf[name].items()}
            M1[name] = Enclosure.uncertified(math.inf, DERIVED, ed.status())
    return perf, M1, M2, C_grad


def oracle_kappa_min(system: NetworkedSystem, tc: TheoremConstants, *, kappas: Any = None) -> int | None:
    """Smallest ``kappa`` with ``varpi_0 > 0`` when the exact gradient error replaces the ED bound
    (derived reading: ``||P grad||_F^2 > c_1 ||h - P grad||_F``), over ``kappas`` (default
    ``0, ..., diam``); ``None`` if none qualifies or without the localized gradient.

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=6)
    >>> tc = theorem_constants(sys, r=5, kappa=1, certify=False)
    >>> oracle_kappa_min(sys, tc, kappas=[5])     # kappa = diameter: the error is 0
    5
    """
    p = tc.primitives
    fs, _ = _spaces(p, tc.ed, tc.kappa, tc.eta, tc.epsilon)
    with np.errstate(all="ignore"):
        c1 = float(c_coefficients(fs, upsilon_derived(fs), False)[0])
    g2 = p.values["grad_proj_F"] ** 2
    if kappas is None:
        diam = system.graph.diameter
        kappas = range(0, (int(diam) if math.isfinite(diam) else system.n) + 1)
    for kap in sorted({int(k) for k in kappas}):
        e = gradient_error(system, p.K, kap, tc.r, p.evaluation.gradient)
        if e is None:
            return None
        if g2 > c1 * e:
            return kap
    return None


def _findings(tc: TheoremConstants) -> list[str]:
    out = []
    for name, s in tc.step_size.items():
        if s.status != "ok":
            out.append(f"step size ({name}): {s.value.note}")
    a, b = tc.L_bar["as_printed"].value, tc.L_bar["natural"].value
    if a != b:
        out.append(f"L-bar readings differ: as printed (1/sigma_n(Q)) {a:.6g} vs natural (1/sigma_1(Q)) {b:.6g}")
    d = tc.descent_variants
    vals = {k: v.value for k, v in d.items()}
    bad = [k for k, v in vals.items() if math.isnan(v) or v <= 0]
    if bad:
        out.append("descent term: readings " + ", ".join(bad) + " are not positive real numbers")
    if not math.isfinite(tc.ed.sum_L):
        out.append(tc.ed.status())
    return out


__all__ = ["TERMS", "TERM_PURPOSE", "READINGS", "L_BAR_READINGS", "StepSize", "TheoremConstants", "TheoremOptions", "Space",
           "evaluate", "E_of", "xi_perturbation", "convergence", "ed_free_terms", "L_bar", "M1F1", "M2F2",
           "theorem_constants", "gradient_error", "gradient_sed_constant", "oracle_kappa_min"]
