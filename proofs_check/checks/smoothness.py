"""Smoothness (``equ:bar L``), the exact-gradient descent step and ``corollary:K' Stabilizing`` at
``eta = 1/L-bar``, and the chain bounding ``||K'' - K'||`` (Sections IV-B, IV-C and the appendix).

L-bar is evaluated by :func:`netlqr_theory.bounds.theorem_constants` in each reading of ``sigma_n``
(``docs/theory/smoothness.md``); a system on which L-bar is infinite (``sigma_1(Q) = 0``) makes
``eta = 1/L-bar = 0`` and is vacuous for these entries, never a finding.
"""
from __future__ import annotations

import math

import numpy as np

from netlqr_theory import lqr

from ..instances import PAPER_ETA, cases, paper_cases
from ..model import Decision, Degenerate, Hypothesis, Mutant, all_of, decide_le, decide_lt, scale
from ..model import stmt as param
from .common import IN_MR, STABLE, make, norm2
from .theorem import TheoremCase

BOUNDS = ("netlqr_theory.bounds",)


# ------------------------------------------------- L-bar, the exact-gradient descent step
def _lbar(c, reading: str) -> float:
    """L-bar in a reading; :class:`Degenerate` when it is not a positive finite number (then eta = 1/L-bar is
    zero or undefined and the statement says nothing)."""
    L = c.tc.L_bar[reading].value
    if not (math.isfinite(L) and L > 0):
        q = float(np.linalg.eigvalsh(c.system.Q)[0])
        why = f"sigma_1(Q) = {q:.3g} (Q is singular)" if q <= 1e-14 * max(1.0, norm2(c.system.Q)) else \
            "a term of the formula is not finite"
        raise Degenerate(f"L-bar ({reading} reading) is {L:g}: {why}, so eta = 1/L-bar = "
                         f"{(1 / L if L else 0.0):g}")
    return L


def _lbar_vs_empirical(reading: str):
    def test(c) -> Decision:
        from netlqr_theory import bounds

        key = "_emp_smooth"
        if key not in c.extra:
            c.extra[key] = bounds.empirical_smoothness(c.system, c.system.K0, r=c.r, path_points=3, samples=2)
        emp = c.extra[key]
        L = _lbar(c, reading)
        return decide_le(emp.value, L * scale(), rtol=1e-6, empirical=emp.value, L_bar=L)
    return test


def _segment_stable(c) -> Decision:
    g = c.projected_gradient
    h = 1e-4 * max(c.eta, 1e-12)
    ts = np.concatenate([np.linspace(0.0, c.eta, 33) - h, np.linspace(0.0, c.eta, 33) + h])
    rho = max(float(np.abs(np.linalg.eigvals(c.system.A - c.system.B @ (c.K - t * g))).max()) for t in ts)
    return decide_lt(rho, 1.0, rtol=0, max_rho=rho, eta=c.eta)


def _phi2(c, K: np.ndarray, g: np.ndarray, eta: float, points: int = 33) -> float:
    """Largest second derivative of s -> C(K - s g) on [0, eta] (central differences of exact gradients)."""
    s_ = c.system
    best = -math.inf
    for sv in np.linspace(0.0, eta, points):
        h = 1e-4 * max(eta, 1e-12)
        d = []
        for t in (sv - h, sv + h):
            G = lqr.gradient(s_, K - t * g)
            d.append(-float(np.sum(G * g)))
        best = max(best, (d[1] - d[0]) / (2 * h))
    return best


def _descent_segment(c) -> Decision:
    s_ = c.system
    g = c.projected_gradient
    gn2 = float(np.sum(g * g))
    eta = c.eta
    L = max(_phi2(c, c.K, g, eta) / gn2, 0.0)
    actual = lqr.cost(s_, c.K - eta * g) - c.ev.cost
    Lm = L * scale()
    return decide_le(actual, -(eta - Lm / 2 * eta ** 2) * gn2, rtol=1e-7, atol=1e-12 * c.ev.cost, L_segment=L, eta=eta)


def _descent_lbar(reading: str):
    def test(c) -> Decision:
        s_ = c.system
        L = _lbar(c, reading)
        eta = 1.0 / L
        g = c.projected_gradient
        gn2 = float(np.sum(g * g))
        actual = lqr.cost(s_, c.K - eta * g) - c.ev.cost
        Lm = L * scale()
        return decide_le(actual, -(eta - Lm / 2 * eta ** 2) * gn2, rtol=1e-9, atol=1e-14 * c.ev.cost, eta=eta,
                         L_bar=L)
    return test


def _kprime_in_sublevel(reading: str):
    def test(c) -> Decision:
        s_ = c.system
        eta = 1.0 / (_lbar(c, reading) * scale())
        K1 = c.K - eta * c.projected_gradient
        rho = float(np.abs(np.linalg.eigvals(s_.A - s_.B @ K1)).max())
        C1 = lqr.cost(s_, K1)
        return all_of([("K' stabilizing", decide_lt(rho, 1.0, rtol=0)),
                       ("C(K') < C(K)", decide_lt(C1, c.ev.cost, rtol=0, eta=eta)),
                       ("K' in M^r", Decision(bool(np.all(np.where(s_.mask(c.r), 0.0, K1) == 0))))])
    return test


def _resolvable(reading: str) -> Hypothesis:
    """The step eta = 1/L-bar must change C(K) by more than its rounding for a comparison to say anything
    (L-bar of 1e16 makes K' = K in floating point): a limit of the check, not a hypothesis of the paper."""
    def test(c) -> Decision:
        L = _lbar(c, reading)
        g = c.projected_gradient
        dec = float(np.sum(g * g)) / L
        return decide_lt(1e-10 * c.ev.cost, dec, rtol=0, predicted_decrease=dec, L_bar=L)
    return Hypothesis(f"the step 1/L-bar ({reading}) is resolvable in floating point: ||P grad C||_F^2 / L-bar > "
                      "1e-10 C(K) (a limit of the check, not a hypothesis of the paper)", test)


def _in_s0(c) -> Decision:
    C0 = lqr.cost(c.system, c.system.K0)
    return decide_le(c.ev.cost, C0, rtol=1e-12, C_K=c.ev.cost, C_K0=C0)


IN_S0 = Hypothesis("K in the sub-level set S_{C(K(0))} (L-bar is a constant on that set)", _in_s0)


def _theorem_cases_any_sigma():
    return cases(max_agents=4, sigma0=None, r=(0, 2), kappa=(0, 2)).map(
        lambda c: TheoremCase(c.system, c.K, r=c.r, kappa=c.kappa, eta=c.eta))


def _paper_tc() -> list:
    return [TheoremCase(c.system, c.K, r=c.r, kappa=c.kappa, eta=c.eta, name=c.name, paper=True,
                        extra=dict(c.extra)) for c in paper_cases(sizes="small")]


def smoothness_entries() -> list:
    stmt_L = ("L-bar = (2 sigma_n(R) + 2 ||B||^2 C(K(0)) / sigma_1(Psi) + 4 sqrt(2) zeta ||B|| C(K(0)) / mu) "
              "C(K(0)) / sigma_n(Q) is a smoothness constant of C on the sub-level set S_{C(K(0))} in M^r")
    notes = {"as_printed": "sigma_n the largest eigenvalue (the paper's increasing order): lambda_max(R), lambda_max(Q)",
             "natural": "lambda_max(R) and 1/lambda_min(Q) (Bu et al. 2019; derived here)",
             "decreasing_order": "sigma_n read as the smallest eigenvalue: lambda_min(R), lambda_min(Q)"}
    out = []
    for reading, text in notes.items():
        out.append(make("equ:bar L", "condition", f"{reading}: {text}; zeta derived here (netlqr_theory.bounds)", stmt_L,
                        [STABLE], "L-bar >= the largest restricted Hessian norm observed in S_{C(K(0))} "
                        "(netlqr_theory.bounds.empirical_smoothness, a lower bound of the true constant)",
                        _lbar_vs_empirical(reading), paper=_paper_tc, generated=_theorem_cases_any_sigma,
                        requires=BOUNDS, constant="L-bar",
                        sides=("the largest restricted Hessian norm observed (bounds.empirical_smoothness, finite "
                               "differences of exact gradients)", "L-bar by the paper's formula (bounds.theorem_constants)")))
    stmt_d = ("If eta < 2 / L-bar, C(K') - C(K) <= -(eta - (L-bar/2) eta^2) ||P_{M^r}(grad C(K))||^2 (descent lemma)")
    out.append(make("corollary:diff between C(K') and C(K)", "corollary",
                    "L = the largest curvature of C on the segment [K, K'] (exact gradients, 33 points), Frobenius norm",
                    stmt_d, [STABLE, IN_MR, Hypothesis("the segment [K, K'] is stabilizing", _segment_stable)],
                    "the descent inequality holds with that L", _descent_segment,
                    paper=lambda: paper_cases(sizes="small", eta=0.01),
                    generated=lambda: cases(max_agents=4, eta=(1e-3, 0.3)), constant="L (the segment's curvature)",
                    sides=("the exact C(K') - C(K) (lqr.cost)",
                           "the descent-lemma bound with the curvature of the segment (central differences of lqr.gradient)")))
    for reading in ("as_printed", "natural", "decreasing_order"):
        out.append(make("corollary:diff between C(K') and C(K)", "corollary",
                        f"L-bar in the {reading} reading, eta = 1/L-bar, Frobenius norm", stmt_d,
                        [STABLE, IN_MR, IN_S0, _resolvable(reading)],
                        "the descent inequality holds at eta = 1/L-bar", _descent_lbar(reading), paper=_paper_tc,
                        generated=_theorem_cases_any_sigma, requires=BOUNDS, constant="L-bar in the bound",
                        sides=("the exact C(K') - C(K) (lqr.cost)", "-(eta - L-bar eta^2/2) ||P grad C||^2 with L-bar "
                               "by the paper's formula (bounds.theorem_constants)")))
        out.append(make("corollary:K' Stabilizing", "corollary", f"eta = 1/L-bar with L-bar in the {reading} reading",
                        "if eta <= 1/L-bar, K' = K - eta P_{M^r}(grad C(K)) stays in S_{C(K)}",
                        [STABLE, IN_MR, IN_S0, _resolvable(reading)],
                        "K' is stabilizing, in M^r, and C(K') < C(K)", _kprime_in_sublevel(reading), paper=_paper_tc,
                        generated=_theorem_cases_any_sigma, requires=BOUNDS, constant="L-bar (a step 1/L-bar larger)",
                        sides=("the spectral radius and exact cost at K' (numpy, lqr.cost)",
                               "C(K) and the step 1/L-bar (bounds.theorem_constants)")))
    return out


# --------------------------------------------------- ||K'' - K'|| and its chain
def _local_parts(c, eta: float):
    from netlqr_theory.localized import localized_gradient

    s_ = c.system
    h = localized_gradient(s_, c.K, c.kappa, c.r)
    PG = c.projected_gradient
    return h, PG, (c.K - eta * h) - (c.K - eta * PG)


def _diff_stacked(c) -> Decision:
    from ..model import decide_close

    eta = c.eta or PAPER_ETA
    h, PG, D = _local_parts(c, eta)
    at = 1e-13 * (float(np.linalg.norm(c.K)) + eta * float(np.linalg.norm(PG)) + 1e-300)
    return decide_close(norm2(D), eta * norm2(PG - h), rtol=1e-9, atol=at)


def _same_input_dims(c) -> Decision:
    u = c.system.partition.u
    return Decision(len(set(u)) == 1, None, {"input dims": list(u)})


def _diff_literal_sum(c) -> Decision:
    eta = c.eta or PAPER_ETA
    h, PG, D = _local_parts(c, eta)
    p = c.system.partition
    S = sum((PG - h)[p.u_slice(i)] for i in range(p.n))
    from ..model import decide_close

    at = 1e-13 * (float(np.linalg.norm(c.K)) + eta * float(np.linalg.norm(PG)) + 1e-300)
    return decide_close(norm2(D), eta * norm2(S), rtol=1e-9, atol=at, stacked=norm2(D), summed=eta * norm2(S))


def _kk_chain(equality: bool):
    def test(c) -> Decision:
        from ..model import decide_close

        eta = c.eta or PAPER_ETA
        h, PG, D = _local_parts(c, eta)
        p = c.system.partition
        E = PG - h
        rows = [E[p.u_slice(i)] for i in range(p.n)]
        fro_sum = sum(float(np.linalg.norm(r)) for r in rows)
        spec_sum = sum(norm2(r) for r in rows)
        d = c.system.d
        # forming K'' - K' from the two iterates costs rounding of the size of the iterates
        at = 1e-13 * (float(np.linalg.norm(c.K)) + eta * float(np.linalg.norm(PG)) + 1e-300)
        line3 = (decide_close(eta * float(np.linalg.norm(E)), eta * fro_sum, rtol=1e-9, atol=1e-15) if equality
                 else decide_le(eta * float(np.linalg.norm(E)), eta * fro_sum, rtol=1e-9))
        return all_of([
            ("||K'' - K'|| = eta ||P grad C - hat h||", decide_close(norm2(D), eta * norm2(E), rtol=1e-9, atol=at)),
            ("<= eta ||P grad C - hat h||_F", decide_le(norm2(D), eta * float(np.linalg.norm(E)), rtol=1e-9, atol=at)),
            ("= eta sum_i ||grad_{K_i} C - hat h_i||_F" if equality else "<= eta sum_i ||...||_F", line3),
            ("<= eta sqrt(d) sum_i ||grad_{K_i} C - hat h_i||",
             decide_le(fro_sum, math.sqrt(d) ** param("sqrt_d", 1) * spec_sum, rtol=1e-9)),
        ])
    return test


def kk_entries() -> list:
    stmt = "||K'' - K'|| = eta || sum_{i=1}^n grad_{K_i} C(K) - hat h_i(K) ||"
    stmt_a = ("||K'' - K'|| = eta ||P grad C - hat h|| <= eta ||P grad C - hat h||_F = eta sum_i ||grad_{K_i} C - "
              "hat h_i||_F <= eta sqrt(d) sum_i ||grad_{K_i} C - hat h_i|| <= eta C sqrt(d) sum_i L_i rho^{kappa+1}")
    gen = lambda: cases(max_agents=4, eta=(1e-4, 1e-2), kappa=(0, 2))  # noqa: E731
    return [
        make("equ:difference between K'' and K'", "condition", "the sum over i taken literally (equal input dimensions)",
             stmt, [STABLE, IN_MR, Hypothesis("all agents have the same d_u^i (the sum is defined)", _same_input_dims)],
             "||K'' - K'|| = eta ||sum_i ([P grad C]_i - hat h_i)||", _diff_literal_sum,
             paper=lambda: paper_cases(sizes="small"), generated=gen, requires=("netlqr_theory.localized",),
             sides=("||K'' - K'|| from the two iterates (localized.localized_gradient)",
                    "eta ||sum_i of the agents' error rows|| (the literal sum)"),
             finding="Summing the agents' row blocks adds different agents' gradients together; the equation only "
                     "holds when the sum means stacking the block rows."),
        make("appen:equ:K'-K''", "lemma", "as printed, with '=' in the third line", stmt_a, [STABLE, IN_MR],
             "the first four lines hold (the last needs the ED constants: lem:gradient_approximation (b))",
             _kk_chain(True), paper=lambda: paper_cases(sizes="small"), generated=gen,
             requires=("netlqr_theory.localized",),
             sides=("the norms of the localized-gradient error (localized.localized_gradient)",
                    "each printed line's right side"),
             finding="||X||_F = (sum_i ||X_i||_F^2)^{1/2} <= sum_i ||X_i||_F, with equality only when at most one "
                     "agent's error is nonzero: the third line's '=' is a '<='."),
        make("appen:equ:K'-K''", "lemma", "with '<=' in the third line", stmt_a, [STABLE, IN_MR],
             "the first four lines hold", _kk_chain(False), paper=lambda: paper_cases(sizes="small"), generated=gen,
             requires=("netlqr_theory.localized",),
             sides=("the norms of the localized-gradient error (localized.localized_gradient)",
                    "each printed line's right side"),
             mutants=[Mutant("line 4 without sqrt(d)", {"sqrt_d": 0})]),
    ]


def entries() -> list:
    return smoothness_entries() + kk_entries()


#: Identities of the library with itself, checked in tests/test_proofs_identities.py.
IDENTITIES = {"diff_stacked": _diff_stacked}

__all__ = ["entries", "IDENTITIES"]
