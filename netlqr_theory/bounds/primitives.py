"""The scalar inputs of the theorem's constants at one controller.

Every constant of ``theorem:main theorem`` (``condition:stepsizecondition``,
``equ:bar L``, ``condition:kappa low limit``, ``condition:T condition``,
``result:performance of C(K(T))``) is a closed-form expression in a short list
of scalars: costs, extreme eigenvalues and spectral/Frobenius norms.  This
module computes them once, in floating point, and, when the certification layer
(:mod:`netlqr_theory.certify`) is available, encloses each one in a ball that
provably contains the exact value.

Eigenvalue order (the paper's notation section): ``sigma_1`` is the smallest
eigenvalue and ``sigma_n`` the largest.  ``mu = sigma_1(Psi)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np
from scipy.sparse.linalg import ArpackError, svds

from .. import certify as cert
from .. import lqr, validate
from ..certify.enclosure import UNCERTIFIED
from ..certify.fast import gamma
from ..display import summary_repr
from ..errors import NetlqrError
from ..system import NetworkedSystem, as_matrix
from ..validate import options_of
from ._arith import ball_from_interval, interval_of_ball

#: Names of the primitive scalars and what they are (also the glossary in docs/_notation/bounds.md).
PRIMITIVES: dict[str, str] = {
    "C": "C(K), the cost of the controller K",
    "C0": "C(K(0)), the cost of the initial controller K0",
    "C_star": "C(K*), the centralized optimal cost",
    "q_min": "sigma_1(Q), smallest eigenvalue of Q",
    "q_max": "sigma_n(Q), largest eigenvalue of Q",
    "r_min": "sigma_1(R), smallest eigenvalue of R",
    "r_max": "sigma_n(R), largest eigenvalue of R",
    "mu": "mu = sigma_1(Psi), smallest eigenvalue of Psi",
    "norm_A": "||A||",
    "norm_B": "||B||",
    "norm_AK": "||A - B K||",
    "grad_proj_2": "||P_{M^r}(grad C(K))|| (spectral)",
    "grad_proj_F": "||P_{M^r}(grad C(K))||_F",
    "grad_out_F": "||grad C(K) - P_{M^r}(grad C(K))||_F",
    "norm_RK": "||R + B^T P_K B||",
    "norm_BPA": "||B^T P_K A||",
    "norm_Rc": "||R + (C(K)/mu) B^T B||",
    "norm_Rc0": "||R + (C(K0)/mu) B^T B||",
    "norm_Xi_star": "||Xi_{K*}||",
}


#: The failures of a rigorous enclosure that leave a number uncertified (its reason recorded) instead
#: of raising: the library's errors (NotCertifiedError, SolverError, InputError), LAPACK's, arithmetic
#: overflow or division by zero, and ValueError (python-flint's way of refusing an operand).  Any other
#: exception is a bug and propagates.
CERTIFICATE_FAILURES = (NetlqrError, np.linalg.LinAlgError, ArithmeticError, ValueError)


@dataclass(frozen=True, eq=False)
class Primitives:
    """The scalar inputs of the theorem's constants at a controller ``K``.

    Attributes
    ----------
    values : mapping str -> float
        Floating-point value of every name in :data:`PRIMITIVES`.
    balls : mapping str -> arb or None
        A ``flint.arb`` ball provably containing the exact value, or ``None``
        when the quantity is not certified (``reasons`` says why).
    reasons : mapping str -> str
        Why a quantity is not certified.
    d, n : int
        ``d = max(d_x, d_u)`` and the number of agents.
    r : float
        The control range of the projection ``P_{M^r}``.
    K : ndarray
        The controller.
    evaluation, evaluation0 : Evaluation
        Exact LQR quantities of ``K`` and of ``K0``.
    optimal : OptimalController
    certified : bool
        Whether certification was attempted and available.
    """

    __repr__ = summary_repr

    values: Mapping[str, float]
    balls: Mapping[str, Any]
    reasons: Mapping[str, str]
    d: int
    n: int
    r: float
    K: np.ndarray
    evaluation: lqr.Evaluation
    evaluation0: lqr.Evaluation
    optimal: lqr.OptimalController
    certified: bool = False
    extras: Mapping[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> float:
        return self.values[name]


# ------------------------------------------------------------ float helpers
_DENSE_LIMIT = 600


def norm2(M: np.ndarray) -> float:
    """Spectral norm (dense SVD for small matrices, ARPACK for large ones)."""
    M = np.asarray(M, float)
    if M.size == 0 or not M.any():
        return 0.0
    if M.shape[0] == M.shape[1] and not np.any(M - np.diag(np.diag(M))):
        return float(np.max(np.abs(np.diag(M))))             # diagonal (the identity B, a scalar R)
    if max(M.shape) <= _DENSE_LIMIT:
        return float(np.linalg.norm(M, 2))
    try:
        s = svds(M, k=1, return_singular_vectors=False, tol=1e-10, maxiter=5000)
        return float(s[0])
    except ArpackError:  # ARPACK did not converge (ArpackNoConvergence is a subclass): the dense value
        return float(np.linalg.norm(M, 2))


def extreme_eigenvalues(S: np.ndarray) -> tuple[float, float]:
    """``(sigma_1(S), sigma_n(S))``: smallest and largest eigenvalue of a symmetric ``S``."""
    S = np.asarray(S, float)
    if S.shape[0] <= _DENSE_LIMIT or np.count_nonzero(S - np.diag(np.diag(S))) == 0:
        if np.count_nonzero(S - np.diag(np.diag(S))) == 0:
            d = np.diag(S)
            return float(d.min()), float(d.max())
        w = np.linalg.eigvalsh(S)
        return float(w[0]), float(w[-1])
    from scipy.sparse.linalg import eigsh

    lo = eigsh(S, k=1, which="SA", return_eigenvectors=False, tol=1e-12, maxiter=10000)[0]
    hi = eigsh(S, k=1, which="LA", return_eigenvectors=False, tol=1e-12, maxiter=10000)[0]
    return float(lo), float(hi)


def controller(system: NetworkedSystem, K: Any) -> np.ndarray:
    """``K`` as a ``(d_u, d_x)`` float array (``None`` means ``K0``)."""
    if K is None:
        return np.asarray(system.K0, float)
    return as_matrix(K, "K", (system.d_u, system.d_x))


def check_range(value: Any, name: str) -> int | float:
    """A range (``kappa`` or ``r``): :func:`netlqr_theory.validate.check_range` (a non-negative ``int``,
    or ``math.inf`` for "no limit")."""
    return validate.check_range(value, name)


# ---------------------------------------------------------------- the values
@dataclass(frozen=True, eq=False)
class Precomputed:
    """What :func:`primitives` reuses instead of computing it again.

    Attributes
    ----------
    optimal, evaluation, evaluation0 : optional
        :func:`~netlqr_theory.lqr.optimal_controller`, :func:`~netlqr_theory.lqr.evaluate` of ``K`` and
        of ``K0``.
    certified : CertifiedEvaluation, optional
        ``certify.certified_evaluation(system, K)``.
    bracket : Enclosure, optional
        ``certify.optimal_cost_bracket(system, optimal)`` (for ``C_star``).
    """

    optimal: lqr.OptimalController | None = None
    evaluation: lqr.Evaluation | None = None
    evaluation0: lqr.Evaluation | None = None
    certified: Any = None
    bracket: Any = None


def primitives(system: NetworkedSystem, K: Any = None, given: Precomputed | None = None, *, r: float,
               certify: bool = True, **fields: Any) -> Primitives:
    """Compute every scalar of :data:`PRIMITIVES` at ``K`` (default ``K0``).

    Parameters
    ----------
    system : NetworkedSystem
    K : array (d_u, d_x), optional
        A stabilizing controller (default ``system.K0``).
    given : Precomputed, optional
        The optimum, the evaluations of ``K`` and ``K0``, the certified evaluation of ``K`` and the
        bracket on ``C(K*)`` already computed (reused, not recomputed); its fields may be given one by
        one (``optimal=..., evaluation=...``).
    r : float
        Control range: the gradient is projected onto ``M^r``.
    certify : bool
        Enclose every quantity with :mod:`netlqr_theory.certify` when available.

    Returns
    -------
    Primitives

    Raises
    ------
    UnstableControllerError
        If ``K`` or ``K0`` does not stabilize (the theorem needs a stabilizing start).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=6)
    >>> p = primitives(sys, r=1, certify=False)
    >>> bool(p["C_star"] <= p["C"] == p["C0"])
    True
    >>> bool(abs(p["mu"] - 0.5) < 1e-15 and p["norm_B"] == 1.0)
    True
    """
    g = options_of(Precomputed, given, fields)
    r = check_range(r, "r")
    K = controller(system, K)
    ev = g.evaluation if g.evaluation is not None else lqr.evaluate(system, K)
    if g.evaluation0 is not None:
        ev0 = g.evaluation0
    elif np.array_equal(K, system.K0):
        ev0 = ev
    else:
        ev0 = lqr.evaluate(system, system.K0)
    opt = g.optimal if g.optimal is not None else lqr.optimal_controller(system)
    A, B, Q, R = system.A, system.B, system.Q, system.R
    q_min, q_max = extreme_eigenvalues(Q)
    r_min, r_max = extreme_eigenvalues(R)
    mu = extreme_eigenvalues(system.Psi)[0]
    G = ev.gradient
    Gp = system.project(G, r)
    BtB = B.T @ B
    RK = R + B.T @ ev.P @ B
    values = {
        "C": ev.cost,
        "C0": ev0.cost,
        "C_star": opt.cost,
        "q_min": q_min, "q_max": q_max, "r_min": r_min, "r_max": r_max, "mu": mu,
        "norm_A": norm2(A),
        "norm_B": norm2(B),
        "norm_AK": norm2(ev.closed_loop),
        "grad_proj_2": norm2(Gp),
        "grad_proj_F": float(np.linalg.norm(Gp)),
        "grad_out_F": float(np.linalg.norm(G - Gp)),
        "norm_RK": norm2(RK),
        "norm_BPA": norm2(B.T @ ev.P @ A),
        "norm_Rc": norm2(R + (ev.cost / mu) * BtB),
        "norm_Rc0": norm2(R + (ev0.cost / mu) * BtB),
        "norm_Xi_star": norm2(opt.evaluation.Xi),
    }
    balls: dict[str, Any] = {k: None for k in values}
    reasons: dict[str, str] = {k: f"{UNCERTIFIED}: certification not requested" for k in values}
    done = False
    extras: dict[str, Any] = {}
    if certify:
        done = _certify(_Filler(system, balls, reasons), K, (ev, ev0, opt), r, extras,
                        replace(g, evaluation=ev, evaluation0=ev0, optimal=opt))
    return Primitives(values, balls, reasons, system.d, system.n, r, K, ev, ev0, opt, done, extras)


def at_range(p: Primitives, system: NetworkedSystem, r: float) -> Primitives:
    """The same primitives with the control range changed to ``r`` (only the projected-gradient
    norms depend on it; nothing else is recomputed).

    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=6)
    >>> p = primitives(sys, r=1, certify=False)
    >>> q = at_range(p, sys, 5)
    >>> bool(q["grad_out_F"] == 0.0 and q["grad_proj_F"] >= p["grad_proj_F"] and q["C"] == p["C"])
    True
    """
    r = check_range(r, "r")
    G = p.evaluation.gradient
    Gp = system.project(G, r)
    values = dict(p.values)
    values.update({"grad_proj_2": norm2(Gp), "grad_proj_F": float(np.linalg.norm(Gp)),
                   "grad_out_F": float(np.linalg.norm(G - Gp))})
    balls, reasons = dict(p.balls), dict(p.reasons)
    Gm = p.extras.get("gradient_enclosure")
    names = ("grad_proj_2", "grad_proj_F", "grad_out_F")
    for k in names:
        balls[k] = None
    if Gm is not None:
        _gradient_balls(cert, system, Gm, r, balls, reasons)
    return Primitives(values, balls, reasons, p.d, p.n, r, p.K, p.evaluation, p.evaluation0, p.optimal,
                      p.certified, p.extras)


# ------------------------------------------------------------ certification
class _Filler:
    """The balls of one :func:`primitives` call being filled from :mod:`netlqr_theory.certify`, with the
    reason of every one left empty."""

    def __init__(self, system: NetworkedSystem, balls: dict, reasons: dict) -> None:
        self.system, self.balls, self.reasons = system, balls, reasons

    def from_enc(self, name: str, enc: Any, widen: float = 0.0) -> None:
        """The ball of an enclosure (widened by ``widen``), or the reason it is missing."""
        if enc is None or not getattr(enc, "certified", False):
            self.reasons[name] = f"{UNCERTIFIED}: {getattr(enc, 'reason', None) or 'enclosure failed'}"
            return
        b = ball_from_interval(enc.lo - widen, enc.hi + widen)
        if b is None:
            self.reasons[name] = f"{UNCERTIFIED}: enclosure is not finite"
            return
        self.balls[name] = b
        self.reasons.pop(name, None)

    @staticmethod
    def safe(fn: Any, *args: Any, **kwargs: Any) -> Any:
        """``fn(*args, **kwargs)`` (``fn`` a name of :mod:`netlqr_theory.certify`), a failed certificate
        reported (its reason), never raised."""
        if isinstance(fn, str):
            name = fn
            fn = getattr(cert, name, None)
            if fn is None:
                return _Failed(f"netlqr_theory.certify.{name} is not available")
        try:
            try:
                return fn(*args, **kwargs)
            except TypeError:
                if not kwargs:
                    raise
                return fn(*args)
        except CERTIFICATE_FAILURES as exc:  # a failed certificate is reported (its reason), never raised
            return _Failed(f"{type(exc).__name__}: {exc}")


def _certify(f: _Filler, K: np.ndarray, evals: tuple, r: float, extras: dict, given: Precomputed) -> bool:
    """Fill the balls from :mod:`netlqr_theory.certify` (returns True: the package is always there);
    ``evals = (evaluation of K, of K0, optimum)``."""
    system = f.system
    ev, ev0, opt = evals
    for k in f.balls:
        f.reasons[k] = f"{UNCERTIFIED}: no certified method for this quantity"
    _matrix_facts(f, K, ev)
    ce = given.certified if given.certified is not None else f.safe("certified_evaluation", system, K, evaluation=ev)
    same0 = np.array_equal(K, system.K0)
    ce0 = ce if same0 else f.safe("certified_evaluation", system, system.K0, evaluation=ev0)
    f.from_enc("C", getattr(ce, "cost", ce))
    f.from_enc("C0", getattr(ce0, "cost", ce0))
    f.from_enc("C_star", given.bracket if given.bracket is not None else f.safe("optimal_cost_bracket", system, opt))
    f.reasons["norm_Xi_star"] = (f"{UNCERTIFIED}: ||Xi_K*|| is evaluated at the computed K*, whose distance "
                                 "to the exact K* is not enclosed")
    _value_matrix_norms(f, ce)
    Gm = getattr(ce, "gradient", None)
    if Gm is not None and getattr(Gm, "certified", False):
        extras["gradient_enclosure"] = Gm
        _gradient_balls(cert, system, Gm, r, f.balls, f.reasons)
    else:
        for k in ("grad_proj_2", "grad_proj_F", "grad_out_F"):
            f.reasons[k] = f"{UNCERTIFIED}: grad C(K) is not enclosed ({getattr(ce, 'reason', None)})"
    _weight_norms(f, same0)
    return True


def _matrix_facts(f: _Filler, K: np.ndarray, ev: lqr.Evaluation) -> None:
    """The extreme eigenvalues of ``Q``, ``R``, ``Psi``, the norms of ``A``, ``B`` and ``A - BK``."""
    system = f.system
    A, B, Q, R = system.A, system.B, system.Q, system.R
    for name, S, which in (("q_min", Q, "min"), ("q_max", Q, "max"), ("r_min", R, "min"),
                           ("r_max", R, "max"), ("mu", system.Psi, "min")):
        f.from_enc(name, f.safe("min_eigenvalue" if which == "min" else "max_eigenvalue", S))
    f.from_enc("norm_A", f.safe("spectral_norm", A))
    f.from_enc("norm_B", f.safe("spectral_norm", B))
    # ||A - BK||: the float matrix fl(A - B K) differs from the exact one by at most
    # gamma_{d_u+1} (|A| + |B||K|) entrywise (Higham, Thm. 3.5); add its Frobenius norm.
    err_AK = 2.0 * gamma(system.d_u + 1) * float(np.linalg.norm(np.abs(A) + np.abs(B) @ np.abs(K)))
    if np.array_equal(ev.closed_loop, A) and not K.any():
        f.balls["norm_AK"] = f.balls.get("norm_A")        # K = 0: A - BK is A exactly
        if f.balls["norm_AK"] is not None:
            f.reasons.pop("norm_AK", None)
    else:
        f.from_enc("norm_AK", f.safe("spectral_norm", ev.closed_loop), err_AK)


def _value_matrix_norms(f: _Filler, ce: Any) -> None:
    """``||R + B^T P_K B||`` and ``||B^T P_K A||`` from the enclosure of ``P_K``."""
    system, balls, reasons = f.system, f.balls, f.reasons
    A, B, R = system.A, system.B, system.R
    Pm = getattr(ce, "P", None)
    nB = balls.get("norm_B")
    nA = balls.get("norm_A")
    if Pm is not None and getattr(Pm, "certified", False) and nB is not None and nA is not None:
        Pc, rad = np.asarray(Pm.center, float), float(Pm.radius)
        RKc = R + B.T @ Pc @ B
        err = 2.0 * gamma(2 * system.d_x + 2) * float(np.linalg.norm(np.abs(R) + np.abs(B.T) @ np.abs(Pc) @ np.abs(B)))
        _norm_ball(cert, "norm_RK", RKc, err, (nB * nB) * rad, balls, reasons)
        BPAc = B.T @ Pc @ A
        err = 2.0 * gamma(2 * system.d_x + 2) * float(np.linalg.norm(np.abs(B.T) @ np.abs(Pc) @ np.abs(A)))
        _norm_ball(cert, "norm_BPA", BPAc, err, nB * nA * rad, balls, reasons)
    else:
        for k in ("norm_RK", "norm_BPA"):
            reasons[k] = f"{UNCERTIFIED}: P_K is not enclosed ({getattr(ce, 'reason', None)})"


def _weight_norms(f: _Filler, same0: bool) -> None:
    """``||R + (C/mu) B^T B||`` at ``C(K)`` and ``C(K0)``: increasing in ``c = C/mu >= 0``, so enclosed at the
    two ends of the ball of ``c``."""
    system, balls, reasons = f.system, f.balls, f.reasons
    B, R = system.B, system.R
    BtB = B.T @ B
    for name, cname in (("norm_Rc", "C"), ("norm_Rc0", "C0")):
        if name == "norm_Rc0" and same0 and balls.get("norm_Rc") is not None:
            balls[name] = balls["norm_Rc"]                # C(K) = C(K0): the same number
            reasons.pop(name, None)
            continue
        cb, mub = balls.get(cname), balls.get("mu")
        if cb is None or mub is None or not (mub > 0):
            reasons[name] = f"{UNCERTIFIED}: {cname} or mu is not enclosed"
            continue
        iv = interval_of_ball(cb / mub)
        if iv is None:
            reasons[name] = f"{UNCERTIFIED}: {cname}/mu is not finite"
            continue
        ends = []
        for c in (max(iv[0], 0.0), iv[1]):
            M = R + c * BtB
            err = 2.0 * gamma(system.d_x + 2) * float(np.linalg.norm(np.abs(R) + c * (np.abs(B.T) @ np.abs(B))))
            enc = f.safe("spectral_norm", M)
            if not getattr(enc, "certified", False):
                ends = None
                break
            ends.append((enc.lo - err, enc.hi + err))
        if ends is None:
            reasons[name] = f"{UNCERTIFIED}: spectral norm not certified"
            continue
        balls[name] = ball_from_interval(max(0.0, ends[0][0]), ends[1][1])
        reasons.pop(name, None)


def _gradient_balls(cert: Any, system: NetworkedSystem, Gm: Any, r: float, balls: dict, reasons: dict) -> None:
    """Balls of the projected-gradient norms from an enclosure ``||G - Gc||_2 <= radius``."""
    Gc, rad = np.asarray(Gm.center, float), float(Gm.radius)
    Gp = system.project(Gc, r)
    # ||P(G) - P(Gc)||_F <= ||G - Gc||_F <= sqrt(rank) ||G - Gc||_2
    spread = math.sqrt(min(system.d_u, system.d_x)) * rad
    gam = gamma(Gc.size + 2)
    for name, val in (("grad_proj_F", float(np.linalg.norm(Gp))), ("grad_out_F", float(np.linalg.norm(Gc - Gp)))):
        lo = max(0.0, val * (1 - 2 * gam) - spread)
        balls[name] = ball_from_interval(lo, val * (1 + 2 * gam) + spread)
        reasons.pop(name, None)
    _norm_ball(cert, "grad_proj_2", Gp, 0.0, spread, balls, reasons)


def _norm_ball(cert: Any, name: str, M: np.ndarray, err_formation: float, err_input: Any,
               balls: dict, reasons: dict) -> None:
    """Ball for ``||M_exact||`` where ``||M_exact - fl(M)|| <= err_formation + err_input``."""
    try:
        enc = getattr(cert, "spectral_norm")(M)
    except CERTIFICATE_FAILURES as exc:
        reasons[name] = f"{UNCERTIFIED}: {type(exc).__name__}: {exc}"
        return
    if not getattr(enc, "certified", False):
        reasons[name] = f"{UNCERTIFIED}: {getattr(enc, 'reason', 'spectral norm not certified')}"
        return
    if not isinstance(err_input, float):
        iv = interval_of_ball(err_input)
        if iv is None:
            reasons[name] = f"{UNCERTIFIED}: input radius not finite"
            return
        err_input = iv[1]
    w = err_formation + err_input
    balls[name] = ball_from_interval(max(0.0, enc.lo - w), enc.hi + w)
    reasons.pop(name, None)


@dataclass(frozen=True)
class _Failed:
    reason: str
    certified: bool = False


__all__ = ["PRIMITIVES", "Primitives", "Precomputed", "primitives", "at_range"]
