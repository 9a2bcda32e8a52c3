"""Section III-B and the LQR facts the proofs cite: the Markov chain, P_K, Xi_K, the
Q-functions, the policy gradient theorem, sub-level sets, and the appendix's
one-step bounds that need no supplementary constant."""
from __future__ import annotations

import math

import numpy as np

from netlqr_theory import lqr

from ..instances import cases, paper_cases
from ..model import Decision, Hypothesis, Mutant, all_of, decide_close, decide_le, decide_lt, scale
from ..model import stmt as param
from .common import IN_MR, STABLE, diagonal_case, make, norm2, rng_for, sig1, spectral_radius, z_test
from .structure import SIGMA_POS


def _phi(s) -> np.ndarray:
    return s.Phi if s.Phi is not None else s.Psi - s.sigma0 ** 2 * s.B @ s.B.T


def _phi_psd(c) -> Decision:
    lam = sig1(_phi(c.system))
    return decide_le(-lam, 0.0, atol=1e-12 * max(1.0, norm2(c.system.Psi)), sigma_1_Phi=lam)


def _q_pd(c) -> Decision:
    q = sig1(c.system.Q)
    return Decision(q > 1e-14 * max(1.0, norm2(c.system.Q)), q, {"sigma_1(Q)": q},
                    reason=None if q > 0 else "Q is singular: sigma_1(Q) = 0 and the bound divides by it")


Q_PD = Hypothesis("sigma_1(Q) > 0 (the bound divides by sigma_1(Q))", _q_pd)

PHI_PSD = Hypothesis("Phi = Psi - sigma0^2 B B^T is positive semidefinite (a process-noise covariance)", _phi_psd)


def _doubling_sum(F: np.ndarray, C: np.ndarray, *, transpose_left: bool, tol: float = 1e-15) -> np.ndarray:
    """sum_t F^t C F^tT (or F^tT C F^t) by doubling: independent of the Lyapunov solvers."""
    G = F.T if transpose_left else F
    S = C.copy()
    Gk = G.copy()
    for _ in range(64):
        inc = Gk @ S @ Gk.T
        S = S + inc
        Gk = Gk @ Gk
        if np.linalg.norm(inc) <= tol * np.linalg.norm(S) or not np.isfinite(S).all():
            break
    return 0.5 * (S + S.T)


# ---------------------------------------------------------- equ: markov chain
def _chain(c) -> Decision:
    """Monte Carlo of the original dynamics x+ = A x + B u + w with u ~ pi_K, x ~ N(0, Xi_K)."""
    s, ev = c.system, c.ev
    rng = rng_for("markov", s.n, s.d_x, c.r)
    N = 20000 if s.d_x <= 20 else 4000
    Lx = np.linalg.cholesky(ev.Xi + 1e-300 * np.eye(s.d_x))
    Phi = _phi(s)
    w_lam, w_V = np.linalg.eigh(Phi)
    Lw = w_V * np.sqrt(np.clip(w_lam, 0, None))
    x = rng.standard_normal((N, s.d_x)) @ Lx.T
    u = -x @ c.K.T + s.sigma0 * rng.standard_normal((N, s.d_u))
    x1 = x @ s.A.T + u @ s.B.T + rng.standard_normal((N, s.d_x)) @ Lw.T
    S = x1.T @ x1 / N
    Xi = ev.Xi
    se = np.sqrt((np.outer(np.diag(Xi), np.diag(Xi)) + Xi ** 2) / N)
    mc = z_test(S, se, Xi * param("target", 1.0), samples=N)
    return all_of([("Cov(x(t+1)) = Xi_K when x(t) ~ N(0, Xi_K) (Monte Carlo)", mc),
                   ("Psi = Phi + sigma0^2 B B^T", decide_close(Phi + s.sigma0 ** 2 * s.B @ s.B.T, s.Psi, rtol=1e-12))])


def _xi(c) -> Decision:
    ev = c.ev
    F = ev.closed_loop
    series = _doubling_sum(F, c.system.Psi, transpose_left=param("transposed", False))
    return all_of([("Xi_K = sum_t F^t Psi F^tT (the stationary covariance)", decide_close(ev.Xi, series, rtol=1e-8)),
                   ("Xi_K positive definite", decide_lt(0.0, sig1(ev.Xi), rtol=0)),
                   ("unique: 1 - rho(F)^2 > 0", decide_lt(0.0, 1 - ev.spectral_radius ** 2, rtol=0))])


def _p(c) -> Decision:
    s, ev = c.system, c.ev
    F = ev.closed_loop
    M = s.Q + c.K.T @ s.R @ c.K
    series = _doubling_sum(F, M, transpose_left=not param("transposed", False))
    noise = s.sigma0 ** 2 * float(np.trace(s.R))
    return all_of([("P_K = sum_t F^tT (Q + K^T R K) F^t", decide_close(ev.P, series, rtol=1e-8)),
                   ("P_K positive definite (P_K >= Q)", decide_lt(0.0, sig1(ev.P - s.Q) + sig1(s.Q), rtol=0)),
                   ("unique: 1 - rho(F)^2 > 0", decide_lt(0.0, 1 - ev.spectral_radius ** 2, rtol=0)),
                   ("C(K) = tr(P_K Psi) + sigma0^2 tr R = tr((Q + K^T R K) Xi_K) + sigma0^2 tr R",
                    decide_close(float(np.sum(series * s.Psi)) + noise, float(np.sum(M * ev.Xi)) + noise, rtol=1e-8))])


# ----------------------------------------------------------- Q-functions
def _q_series(c, x: np.ndarray, u: np.ndarray) -> float:
    """The defining series sum_t E[c(t) - C(K) | x(0) = x, u(0) = u], u(t) ~ pi_K for t >= 1."""
    s, ev = c.system, c.ev
    F = ev.closed_loop
    M = s.Q + c.K.T @ s.R @ c.K
    C = ev.cost
    total = float(x @ s.Q @ x + u @ s.R @ u) - C
    m = s.A @ x + s.B @ u                      # E x(1)
    D = _phi(s) - ev.Xi                         # Cov x(1) - Xi
    scale = abs(total) + abs(C) + 1.0
    for _ in range(200000):
        term = float(m @ M @ m) + float(np.sum(M * D))   # E c(t) - C, t >= 1: m^T M m + tr(M (S_t - Xi))
        total += term
        m = F @ m
        D = F @ D @ F.T
        if abs(term) < 1e-15 * scale and float(m @ m) + float(np.abs(D).sum()) < 1e-14 * scale:
            break
    return total


def _qfun(c) -> Decision:
    s = c.system
    Qf = lqr.q_function(s, c.K)
    rng = rng_for("qfun", s.n, s.d_x)
    parts = []
    for k in range(3):
        x = rng.standard_normal(s.d_x)
        u = rng.standard_normal(s.d_u)
        parts.append((f"Q_K(x, u) closed form = defining series, point {k}",
                      decide_close(Qf(x, u), _q_series(c, x, u) * param("target", 1.0), rtol=1e-7)))
    return all_of(parts)


def _qavg(c) -> Decision:
    s = c.system
    Qf = lqr.q_function(s, c.K)
    locs = [lqr.local_q_function(s, c.K, i) for i in range(s.n)]
    n = s.n if param("average", True) else 1
    H = sum(q.H for q in locs) / n
    off = sum(q.offset for q in locs) / n
    return all_of([("H = (1/n) sum H_i", decide_close(H, Qf.H, rtol=1e-8)),
                   ("offset = (1/n) sum offset_i", decide_close(off, Qf.offset, rtol=1e-8))])


# ----------------------------------------------- lem:policy gradient theorem
def _fd_estimate(s, K, D, h):
    """Fourth-order central difference of C along D (second order where K +- 2hD is not stabilizing)."""
    if lqr.is_stabilizing(s, K + 2 * h * D) and lqr.is_stabilizing(s, K - 2 * h * D):
        return (-lqr.cost(s, K + 2 * h * D) + 8 * lqr.cost(s, K + h * D) - 8 * lqr.cost(s, K - h * D)
                + lqr.cost(s, K - 2 * h * D)) / (12 * h)
    return (lqr.cost(s, K + h * D) - lqr.cost(s, K - h * D)) / (2 * h)


def _fd(c) -> Decision:
    """Directional derivatives by finite differences, the step refined until two successive estimates agree
    (ill-conditioned, near-marginal and non-normal systems have large higher derivatives: a fixed step is then
    off by more than its tolerance, which is a failure of the difference, not of the closed form)."""
    s, ev = c.system, c.ev
    G = ev.gradient * param("factor", 1.0)
    rng = rng_for("fd", s.n, s.d_x)
    parts = []
    scale = max(1.0, float(np.abs(c.K).max()))
    for k in range(3):
        D = rng.standard_normal(G.shape)
        D /= np.linalg.norm(D)
        h = 1e-5 * scale
        while h > 1e-12 and not (lqr.is_stabilizing(s, c.K + h * D) and lqr.is_stabilizing(s, c.K - h * D)):
            h /= 10
        exact = float(np.sum(G * D))
        fd = _fd_estimate(s, c.K, D, h)
        for _ in range(6):             # refine while the estimate still moves by more than 1e-7 of the gradient
            fd2 = _fd_estimate(s, c.K, D, h / 4)
            settled = abs(fd2 - fd) <= 1e-7 * (abs(fd2) + np.linalg.norm(G)) + 1e-9 * ev.cost / h
            h, fd = h / 4, fd2
            if settled:
                break
        tol = 1e-6 * (abs(exact) + np.linalg.norm(G)) + 1e-9 * ev.cost / h
        parts.append((f"direction {k}: (C(K + hD) - C(K - hD)) / 2h = <grad C, D>",
                      decide_close(fd, exact, atol=tol, rtol=0, h=h)))
    return all_of(parts)


def _mc_gradient(c, *, factor: float = 1.0) -> Decision:
    """Monte Carlo of E[grad_K log pi_K(u|x) Q_K(x, u)], x ~ nu_K = N(0, Xi_K), u ~ pi_K(.|x)."""
    s, ev = c.system, c.ev
    rng = rng_for("pg-mc", s.n, s.d_x, s.sigma0)
    Qf = lqr.q_function(s, c.K)
    sig = s.sigma0
    L = np.linalg.cholesky(ev.Xi)
    G = ev.gradient * factor
    N, batches = 20000, 10
    acc = np.zeros((batches,) + G.shape)
    for b in range(batches):
        x = rng.standard_normal((N, s.d_x)) @ L.T
        zeta = rng.standard_normal((N, s.d_u))
        u = -x @ c.K.T + sig * zeta
        z = np.hstack([x, u])
        q = np.einsum("ij,jk,ik->i", z, Qf.H, z) + Qf.offset
        # grad_K log pi = (u + K x) x^T / sigma0^2 = zeta x^T / sigma0 (the sign of the mean -K x)
        score_q = (zeta * q[:, None]).T @ x / (sig * N)
        acc[b] = -score_q
    mean = acc.mean(axis=0)
    se = acc.std(axis=0, ddof=1) / math.sqrt(batches)
    return z_test(mean, se, G, samples=N * batches, batches=batches)


def pg_entries(mc_factor: float = 1.0) -> list:
    stmt_closed = "grad_K C(K) = 2 [(R + B^T P_K B) K - B^T P_K A] Xi_K"
    stmt_exp = "grad_K C(K) = E_{x ~ nu_K, u ~ pi_K(.|x)} [grad_K log pi_K(u | x) Q_K(x, u)]"
    return [
        make("lem:policy gradient theorem", "lemma", "closed form (2 E_K Xi_K) against central finite differences of C",
             stmt_closed, [STABLE], "the closed form equals the directional derivatives of C", _fd,
             paper=paper_cases, generated=lambda: cases(max_agents=4),
             sides=("central finite differences of the exact cost (lqr.cost)", "the closed form 2 E_K Xi_K "
                    "(lqr.evaluate)"), mutants=[Mutant("the factor 2 dropped: grad C = E_K Xi_K", {"factor": 0.5})]),
        make("lem:policy gradient theorem", "lemma",
             "expectation form against Monte Carlo (sigma0 > 0; Q_K the closed form of Section III-B)",
             stmt_exp, [STABLE, SIGMA_POS],
             "the Monte-Carlo mean of grad log pi * Q_K agrees with 2 E_K Xi_K within its standard error",
             lambda c: _mc_gradient(c, factor=mc_factor * param("factor", 1.0)), paper=paper_cases,
             generated=lambda: cases(max_agents=3, max_block_dim=1, sigma0=(0.3, 0.8)),
             sides=("Monte Carlo of grad log pi_K Q_K (numpy sampling)", "the closed form 2 E_K Xi_K (lqr.evaluate)"),
             mutants=[Mutant("the factor 2 dropped: grad C = E_K Xi_K", {"factor": 0.5})],
             derivation="Derived here (exact Gaussian moments): with u = -Kx + sigma0 z, grad_K log pi = z x^T / sigma0 "
                        "up to the sign convention of the mean; only the term 2 sigma0 x^T (H_xu - K^T H_uu) z of "
                        "Q_K(x, -Kx + sigma0 z) survives the expectation, giving -2 (H_xu - K^T H_uu)^T Xi_K = "
                        "2 E_K Xi_K. On the paper systems sigma0 is not stated (0 here): the expectation form needs "
                        "sigma0 > 0."),
    ]


# ------------------------------------------ corollary:K' Stabilizing (compactness)
def _grad_nonzero(c) -> Decision:
    g = float(np.linalg.norm(c.projected_gradient))
    return decide_lt(0.0, g, rtol=0, atol=1e-10 * (1 + c.ev.cost), norm=g)


GRAD_NZ = Hypothesis("P_{M^r}(grad C(K)) != 0 (K is not a stationary point in M^r)", _grad_nonzero)


def _strict_not_closed(c) -> Decision:
    """S = {K': C(K') < C(K), ...}: K - eps g is in S for small eps, the limit K is not."""
    s = c.system
    g = c.projected_gradient / np.linalg.norm(c.projected_gradient)
    C = c.ev.cost
    seq = []
    for eps in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        Ck = lqr.cost(s, c.K - eps * g)
        seq.append({"eps": eps, "C": Ck, "in S": bool(Ck < C)})
    tail_in = all(p["in S"] for p in seq[1:])
    detail = {"sequence K - eps g / ||g||": seq, "limit K in S": False, "C(K)": C}
    if tail_in:   # a sequence in S converging to a point outside S: S is not closed
        return Decision(False, None, detail)
    return Decision(None, None, detail, reason="the descent sequence was not resolved in floating point")


def _sublevel_bounded(c) -> Decision:
    """The closed sub-level set {C <= C(K)} in M^r: rays exit at C = C(K) with rho < 1, inside the norm bound."""
    s = c.system
    rng = rng_for("sublevel", s.n, s.d_x, c.r)
    C = c.ev.cost
    noise = s.sigma0 ** 2 * float(np.trace(s.R))
    bound = math.sqrt(max(C - noise, 0.0) / (sig1(s.R) * sig1(s.Psi)))
    bound *= scale()
    parts = []
    for k in range(4):
        D = rng.standard_normal(c.K.shape) * s.mask(c.r)
        D /= np.linalg.norm(D)
        lo, hi = 0.0, 1.0
        while lqr.cost(s, c.K + hi * D) <= C and hi < 1e6:
            lo, hi = hi, 2 * hi
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if lqr.cost(s, c.K + mid * D) <= C:
                lo = mid
            else:
                hi = mid
        Kb = c.K + lo * D
        rho = spectral_radius(s.A - s.B @ Kb)
        parts.append((f"ray {k}: exit point stabilizing", decide_lt(rho, 1.0, rtol=1e-12, t=lo)))
        parts.append((f"ray {k}: ||K'||_F <= sqrt((C(K) - sigma0^2 tr R) / (sigma_1(R) mu))",
                      decide_le(float(np.linalg.norm(Kb)), bound, rtol=1e-9)))
    return all_of(parts)


def kprime_stab_entries() -> list:
    stmt = ("If K is stabilizing, the sub-level set S_{C(K)} = {K' : C(K') < C(K), rho(A - B K') < 1, K' in M^r} is "
            "compact, C is L-bar-smooth on M^r, and eta <= 1/L-bar keeps K' = K - eta P_{M^r}(grad C(K)) in S_{C(K)}.")
    return [
        make("corollary:K' Stabilizing", "corollary", "compactness as printed (strict '<' in S_{C(K)})", stmt,
             [STABLE, IN_MR, GRAD_NZ], "S_{C(K)} is compact (in particular closed)", _strict_not_closed,
             paper=paper_cases, generated=lambda: cases(max_agents=4),
             sides=("costs along the descent sequence K - eps g (lqr.cost)", "the printed strict inequality C < C(K)"),
             finding="With the strict '<' the set is not closed: K - eps P(grad C(K)) lies in S_{C(K)} for small "
                     "eps and converges to K, which is not in S_{C(K)}; the sub-level set of Bu et al. uses '<='."),
        make("corollary:K' Stabilizing", "corollary", "compactness with '<=' (the sub-level set of Bu et al. 2019)",
             stmt, [STABLE, IN_MR], "along random rays in M^r the set {C <= C(K)} ends at a stabilizing K' with "
             "C(K') = C(K), inside the ball ||K'||_F <= sqrt((C(K) - sigma0^2 tr R)/(sigma_1(R) mu))",
             _sublevel_bounded, paper=lambda: paper_cases(sizes="small"), generated=lambda: cases(max_agents=4),
             sides=("the exit points of {C <= C(K)} along rays (bisection on lqr.cost)",
                    "the radius sqrt((C(K) - sigma0^2 tr R)/(sigma_1(R) mu)) (the check's formula)"),
             constant="the ball's radius",
             derivation="Derived here: C(K') - sigma0^2 tr R = tr((Q + K'^T R K') Xi_K') >= sigma_1(R) tr(K' Xi_K' K'^T) "
                        ">= sigma_1(R) mu ||K'||_F^2, since Xi_K' >= Psi >= mu I."),
    ]


# ----------------------------------------------------- corollary:Kh-descent
def ed_free_terms(c) -> dict[str, float]:
    """The first two terms of condition:stepsizecondition at the case's ``K`` (the formulas of
    :func:`netlqr_theory.bounds.constants.ed_free_terms`, read at this check's own numpy scalars)."""
    from netlqr_theory.bounds.constants import ed_free_terms as ed_free_terms_of

    s, ev = c.system, c.ev
    return ed_free_terms_of(q_min=sig1(s.Q), mu=sig1(s.Psi), C=ev.cost, norm_B=norm2(s.B),
                            grad_proj_2=norm2(c.projected_gradient), norm_AK=norm2(ev.closed_loop),
                            norm_RK=norm2(s.R + s.B.T @ ev.P @ s.B))


def eta_convergence(c) -> float:
    """The second term of condition:stepsizecondition, ``sigma_1(Q) / (32 C(K) ||R + B^T P_K B||)``."""
    return ed_free_terms(c)["convergence"]


def _case_eta(c, bound: float) -> float:
    frac = c.extra.get("eta_fraction", 1.0)
    return frac * bound


def _kh(c) -> Decision:
    s, ev, opt = c.system, c.ev, c.opt
    eta = _case_eta(c, eta_convergence(c))
    Kh = c.K - eta * ev.gradient
    Ch = lqr.cost(s, Kh)
    rate = eta * sig1(s.Psi) ** 2 * sig1(s.R) / norm2(opt.evaluation.Xi)
    return decide_le(Ch - ev.cost, -rate / scale() * (ev.cost - opt.cost), rtol=1e-9, eta=eta, rate=rate)


def _with_fraction(strategy_fn):
    def make_strategy():
        from hypothesis import strategies as st

        return st.tuples(strategy_fn(), st.sampled_from([1.0, 0.5, 0.1])).map(_set_fraction)
    return make_strategy


def _set_fraction(pair):
    c, f = pair
    c.extra["eta_fraction"] = f
    return c


def kh_entries() -> list:
    return [
        make("corollary:Kh-descent", "corollary", "as printed: only the stated step-size bound, C(K) with sigma0^2 tr R",
             "If eta <= sigma_1(Q) / (32 C(K) ||R + B^T P_K B||), then C(K^h) - C(K) <= -eta mu^2 sigma_1(R) / "
             "||Xi_{K*}|| (C(K) - C(K*)), K^h = K - eta grad C(K).", [STABLE],
             "the unprojected step K^h descends at least at the stated rate (eta at the bound, half and a tenth of it)",
             _kh, paper=paper_cases, generated=_with_fraction(lambda: cases(max_agents=4)),
             sides=("the exact cost after the step (lqr.cost)", "the paper's rate times C(K) - C(K*) "
                    "(lqr.optimal_controller)"), constant="the rate's reciprocal (a decrease at a rate twice as fast)"),
    ]


# --------------------------------------------------- appendix one-step bounds
def eta_computable(c) -> float:
    """The computable terms of condition:stepsizecondition (1st, 2nd and the constant 1), times the
    case's ``eta_fraction``."""
    t = ed_free_terms(c)
    return _case_eta(c, min(t["xi_perturbation"], t["convergence"], 1.0))


def _step(c, eta: float) -> np.ndarray:
    return c.K - eta * c.projected_gradient


def _xi_perturbation(c) -> Decision:
    s, ev = c.system, c.ev
    C, q, mu = ev.cost, sig1(s.Q), sig1(s.Psi)
    radius = q * mu / (4 * C * norm2(s.B) * (norm2(ev.closed_loop) + 1))
    rng = rng_for("xi-pert", s.n, s.d_x)
    D = rng.standard_normal(c.K.shape) * s.mask(c.r)
    D /= norm2(D)
    frac = c.extra.get("eta_fraction", 1.0)
    K1 = c.K + frac * radius * D
    ev1 = lqr.evaluate(s, K1)
    lhs = norm2(ev1.Xi - ev.Xi)
    rhs = 4 * (C / q) ** 2 * norm2(s.B) * (norm2(ev.closed_loop) + 1) / mu * norm2(K1 - c.K) * scale()
    return decide_le(lhs, rhs, rtol=1e-9, radius=radius)


def _ball_stabilizing(c) -> Decision:
    s, ev = c.system, c.ev
    C, q, mu = ev.cost, sig1(s.Q), sig1(s.Psi)
    radius = q * mu / (4 * C * norm2(s.B) * (norm2(ev.closed_loop) + 1)) / scale()
    rng = rng_for("ball", s.n, s.d_x)
    parts = []
    for k in range(4):
        D = rng.standard_normal(c.K.shape) * s.mask(c.r)
        D /= norm2(D)
        rho = spectral_radius(s.A - s.B @ (c.K + radius * D))
        parts.append((f"direction {k}: rho(A - B K'') < 1 at ||K'' - K'|| = radius", decide_lt(rho, 1.0, rtol=1e-12)))
    return all_of(parts)


def _xi_bound(c) -> Decision:
    s, ev = c.system, c.ev
    eta = eta_computable(c)
    K1 = _step(c, eta)
    ev1 = lqr.evaluate(s, K1)
    q = sig1(s.Q)
    return all_of([("||Xi_K'|| <= C(K')/sigma_1(Q)", decide_le(norm2(ev1.Xi), ev1.cost / q * scale())),
                   ("C(K')/sigma_1(Q) <= C(K)/sigma_1(Q)", decide_le(ev1.cost / q, ev.cost / q, eta=eta))])


def _ek_bound(c) -> Decision:
    s, ev, opt = c.system, c.ev, c.opt
    eta = eta_computable(c)
    ev1 = lqr.evaluate(s, _step(c, eta))
    mu = sig1(s.Psi)
    rhs = math.sqrt(max(ev.cost - opt.cost, 0.0) * norm2(s.R + (ev.cost / mu) * s.B.T @ s.B) / mu)
    return decide_le(norm2(ev1.E), rhs * scale(), rtol=1e-9, eta=eta)


def _upsilon_printed(c) -> float:
    s, ev, opt = c.system, c.ev, c.opt
    q, r1, mu = sig1(s.Q), sig1(s.R), sig1(s.Psi)
    root = math.sqrt(norm2(s.R + s.B.T @ ev.P @ s.B) * max(ev.cost - opt.cost, 0.0) / mu)
    d = s.d
    return (norm2(s.A) + math.sqrt(d) * norm2(s.B) / r1 * (root + norm2(s.B.T @ ev.P @ s.A))
            + norm2(s.B) * ev.cost / q * root)


def _a_bk_chain(c) -> Decision:
    s, ev, opt = c.system, c.ev, c.opt
    eta = eta_computable(c)
    K1 = _step(c, eta)
    q, r1, mu = sig1(s.Q), sig1(s.R), sig1(s.Psi)
    lhs = norm2(s.A - s.B @ K1)
    root = math.sqrt(norm2(s.R + s.B.T @ ev.P @ s.B) * max(ev.cost - opt.cost, 0.0) / mu)
    nb = norm2(s.B)
    pg = norm2(c.projected_gradient)
    g = norm2(ev.gradient)
    return all_of([
        ("line 2: ||A - BK'|| <= ||A - BK|| + eta ||B|| ||P(grad C)||",
         decide_le(lhs, norm2(ev.closed_loop) + eta * nb * pg)),
        ("line 3: ||P(grad C)|| <= sqrt(d) ||grad C||", decide_le(pg, math.sqrt(s.d) * g)),
        ("line 4 (Fazel et al., Lemma 13/25): ||grad C(K)|| <= (C(K)/sigma_1(Q)) sqrt(||R_K|| (C(K) - C*)/mu)",
         decide_le(g, ev.cost / q * root)),
        ("line 5 (Fazel et al., Lemma 25): ||K|| <= (1/sigma_1(R)) (sqrt(||R_K|| (C - C*)/mu) + ||B^T P_K A||)",
         decide_le(norm2(c.K), (root + norm2(s.B.T @ ev.P @ s.A)) / r1)),
        ("result: ||A - BK'|| <= Upsilon(C(K)) as printed", decide_le(lhs, _upsilon_printed(c) * scale(), eta=eta)),
    ])


def _upsilon_only(c) -> Decision:
    eta = eta_computable(c)
    K1 = _step(c, eta)
    return decide_le(norm2(c.system.A - c.system.B @ K1), _upsilon_printed(c) * scale(), eta=eta)


def _cost_diff_bound(c, dk_norm: str = "spectral") -> Decision:
    """equ: bound on CKbf with K' = K and K'' = K' + a perturbation in M^r; ``dk_norm`` is the norm of
    K'' - K' (the other norms spectral)."""
    s = c.system
    ev1 = c.ev
    rng = rng_for("ckbf", s.n, s.d_x)
    D = rng.standard_normal(c.K.shape) * s.mask(c.r)
    D /= norm2(D)
    step = c.extra.get("eta_fraction", 1.0) * 0.1 * sig1(s.Q) * sig1(s.Psi) / (
        4 * ev1.cost * norm2(s.B) * (norm2(ev1.closed_loop) + 1))
    K2 = c.K + step * D
    ev2 = lqr.evaluate(s, K2)
    dK = norm2(K2 - c.K) if dk_norm == "spectral" else float(np.linalg.norm(K2 - c.K))
    dXi = norm2(ev2.Xi - ev1.Xi)
    RK = norm2(s.R + s.B.T @ ev1.P @ s.B)
    E1 = norm2(ev1.E)
    rd = math.sqrt(s.d)
    rhs = (2 * rd * dXi * E1 * dK + 2 * rd * norm2(ev1.Xi) * E1 * dK + rd * dXi * RK * dK ** 2
           + rd * norm2(ev1.Xi) * RK * dK ** 2) * scale()
    lhs = ev2.cost - ev1.cost
    first = float(np.sum((ev2.P - ev1.P) * s.Psi))
    return all_of([("C(K'') - C(K') = E[x^T (P_K'' - P_K') x], x ~ N(0, Psi)", decide_close(lhs, first, rtol=1e-7,
                                                                                             atol=1e-12 * ev1.cost)),
                   ("C(K'') - C(K') <= the four-term bound", decide_le(lhs, rhs, rtol=1e-9, step=step,
                                                                        norm_of_dK=dk_norm))])


def appendix_entries() -> list:
    gen = _with_fraction(lambda: cases(max_agents=4))
    return [
        make("appen:xi-perturbation", "lemma", "within the radius of Lemma 16 of Fazel et al. (K' = K + Delta, "
             "||Delta|| <= sigma_1(Q) mu / (4 C(K) ||B|| (||A - BK|| + 1)))",
             "||Xi_K' - Xi_K|| <= 4 (C(K)/sigma_1(Q))^2 ||B|| (||A - BK|| + 1) / mu ||K' - K||", [STABLE, IN_MR, Q_PD],
             "the perturbation bound holds", _xi_perturbation, paper=paper_cases, generated=gen,
             sides=("exact Xi_K' - Xi_K (two Lyapunov solves, lqr.evaluate)", "Fazel et al.'s bound (the check's "
                    "formula)"), constant="the bound's constant 4"),
        make("appen:K''-ball-stabilizing", "lemma", "as printed (Lemma 16 of Fazel et al.), K' = K",
             "||K'' - K'|| <= sigma_1(Q) mu / (4 C(K) ||B|| (||A - BK'|| + 1)) and K' stabilizing imply K'' stabilizing",
             [STABLE, IN_MR, Q_PD], "every K'' on the boundary of that ball is stabilizing (random directions in M^r)",
             _ball_stabilizing, paper=paper_cases, generated=lambda: cases(max_agents=4),
             sides=("the spectral radius on the ball's boundary (numpy eigenvalues)", "the radius of Fazel et al.'s "
                    "Lemma 16 (the check's formula)"), constant="the radius's reciprocal (a ball twice as large)"),
        make("appen:equ:bound of XiK'", "lemma", "eta at the computable step-size terms (1st, 2nd, 1)",
             "||Xi_K'|| <= C(K')/sigma_1(Q) <= C(K)/sigma_1(Q)", [STABLE, IN_MR, Q_PD], "both inequalities hold",
             _xi_bound, paper=paper_cases, generated=gen,
             sides=("exact ||Xi_K'|| and C(K') (lqr.evaluate)", "C(K')/sigma_1(Q) and C(K)/sigma_1(Q)"),
             constant="the bound C(K')/sigma_1(Q)"),
        make("appen:equ:EK' bound", "lemma", "eta at the computable step-size terms (1st, 2nd, 1)",
             "||E_K'|| <= sqrt((C(K) - C(K*)) ||R + B^T (C(K)/sigma_1(Psi)) B|| / sigma_1(Psi))", [STABLE, IN_MR, Q_PD],
             "the bound holds at K' = K - eta P(grad C(K))", _ek_bound, paper=paper_cases, generated=gen,
             sides=("exact ||E_K'|| (lqr.evaluate)", "the printed bound with C(K*) (lqr.optimal_controller)"),
             constant="the bound"),
        make("appen:equ:bound A-BK'", "lemma", "each line of the printed chain, eta at the computable step-size terms",
             "||A - BK'|| <= ||A - BK|| + eta ||B|| ||P grad C|| <= ... <= Upsilon(C(K))", [STABLE, IN_MR, Q_PD],
             "every inequality of the chain holds", _a_bk_chain, paper=paper_cases, generated=gen,
             sides=("exact ||A - BK'||, ||grad C||, ||K|| (numpy on lqr.evaluate)", "each printed line's right side"),
             finding="Line 4 drops the factor 2 of grad C = 2 E_K Xi_K: the cited bound is ||grad C|| <= 2 ||Xi_K|| "
                     "||E_K||; whether the printed line fails depends on the slack of ||Xi_K|| <= C(K)/sigma_1(Q)."),
        make("appen:equ:bound A-BK'", "lemma", "the final bound only (what the proof uses): ||A - BK'|| <= Upsilon(C(K))",
             "Upsilon(C(K)) := ||A|| + sqrt(d) ||B|| (1/sigma_1(R)) (sqrt(||R_K|| (C - C*)/mu) + ||B^T P A||) + "
             "||B|| (C/sigma_1(Q)) sqrt(||R_K|| (C - C*)/mu)", [STABLE, IN_MR, Q_PD], "||A - BK'|| <= Upsilon(C(K))",
             _upsilon_only, paper=paper_cases, generated=gen,
             sides=("exact ||A - BK'|| (numpy)", "Upsilon(C(K)) as printed (the check's formula)"),
             constant="Upsilon(C(K))"),
        make("equ: bound on CKbf", "lemma", "any K'' in M^r close to K' (here K' = K and a step inside Lemma 16's "
             "radius); ||K'' - K'|| the spectral norm (as every other norm of the bound)",
             "C(K'') - C(K') = E[x^T (P_K'' - P_K') x] <= 2 sqrt(d) ||Xi'' - Xi'|| ||E_K'|| ||K'' - K'|| + 2 sqrt(d) "
             "||Xi'|| ||E_K'|| ||K'' - K'|| + sqrt(d) (||Xi'' - Xi'|| + ||Xi'||) ||R + B^T P' B|| ||K'' - K'||^2",
             [STABLE, IN_MR, Q_PD], "the identity and the bound hold", _cost_diff_bound,
             norm="spectral norms throughout (||K'' - K'||_2)", paper=paper_cases, generated=gen,
             sides=("exact C(K'') - C(K') (lqr.cost)", "the printed four-term bound (the check's formula)"),
             constant="the four-term bound",
             explicit=lambda: [diagonal_case(0.5, 1.5)],
             finding="The linear term needs |tr(Xi_K'' dK^T E_K')| <= ||Xi|| ||dK^T E||_* <= d ||Xi|| ||dK|| ||E|| "
                     "(spectral norms); the printed factor sqrt(d) is too small: on a 2-agent system with "
                     "E_K' = -I the printed four-term bound is exceeded."),
        make("equ: bound on CKbf", "lemma", "any K'' in M^r close to K' (here K' = K and a step inside Lemma 16's "
             "radius); ||K'' - K'|| the Frobenius norm (what appen:equ:K'-K'' bounds), the other norms spectral",
             "C(K'') - C(K') = E[x^T (P_K'' - P_K') x] <= 2 sqrt(d) ||Xi'' - Xi'|| ||E_K'|| ||K'' - K'|| + 2 sqrt(d) "
             "||Xi'|| ||E_K'|| ||K'' - K'|| + sqrt(d) (||Xi'' - Xi'|| + ||Xi'||) ||R + B^T P' B|| ||K'' - K'||^2",
             [STABLE, IN_MR, Q_PD], "the identity and the bound hold", lambda c: _cost_diff_bound(c, "frobenius"),
             norm="||K'' - K'||_F (Frobenius); ||Xi||, ||E_K'||, ||R + B^T P B|| spectral", paper=paper_cases,
             generated=gen, constant="the four-term bound",
             sides=("exact C(K'') - C(K') (lqr.cost)", "the four-term bound with ||K'' - K'||_F (the check's formula)"),
             explicit=lambda: [diagonal_case(0.5, 1.5)],
             finding="With ||K'' - K'||_F the printed sqrt(d) suffices: |tr(Xi dK^T E)| <= ||Xi|| ||E|| ||dK||_* "
                     "<= sqrt(d) ||Xi|| ||E|| ||dK||_F. The norm is not stated in the paper; this is the reading "
                     "under which the bound is right (derived here)."),
    ]


def markov_entries() -> list:
    small = lambda: paper_cases(sizes="small")  # noqa: E731
    return [
        make("equ: markov chain", "definition", "as printed: u(t) ~ pi_K, Psi = Phi + sigma0^2 B B^T",
             "x(t+1) = (A - BK) x(t) + eps(t), eps ~ N(0, Psi), Psi = Phi + sigma0^2 B B^T; for rho(A - BK) < 1 the "
             "chain has the stationary distribution N(0, Xi_K)", [STABLE, PHI_PSD],
             "simulating x(t+1) = A x + B u + w from x ~ N(0, Xi_K) reproduces Cov = Xi_K (Monte Carlo), and "
             "Psi = Phi + sigma0^2 B B^T", _chain, paper=small, generated=lambda: cases(max_agents=3, sigma0=None),
             sides=("Monte Carlo of x(t+1) = A x + B u + w (numpy sampling)", "the Lyapunov solution Xi_K "
                    "(lqr.evaluate)"), mutants=[Mutant("the stationary covariance 1.5 Xi_K", {"target": 1.5})]),
        make("equ:definition of P_K in Bellman equation", "definition", "as printed",
             "P_K = (Q + K^T R K) + (A - BK)^T P_K (A - BK) has a unique positive definite solution when "
             "rho(A - BK) < 1", [STABLE], "the solution equals the value series, is positive definite and unique, and "
             "C(K) = tr(P_K Psi) + sigma0^2 tr R = tr((Q + K^T R K) Xi_K) + sigma0^2 tr R", _p,
             paper=paper_cases, generated=lambda: cases(max_agents=4, sigma0=None),
             sides=("the value series sum_t F^tT (Q + K^T R K) F^t (doubling, the check's own sum)",
                    "the Bellman/Lyapunov solve P_K (lqr.evaluate)"),
             mutants=[Mutant("the Lyapunov convention swapped: P_K = M + F P_K F^T", {"transposed": True})]),
        make("sigma_K", "definition", "as printed",
             "Xi_K = Psi + (A - BK) Xi_K (A - BK)^T has a unique positive definite solution, the stationary covariance",
             [STABLE], "Xi_K equals the series sum_t F^t Psi F^tT, is positive definite and unique", _xi,
             paper=paper_cases, generated=lambda: cases(max_agents=4),
             sides=("the series sum_t F^t Psi F^tT (doubling, the check's own sum)", "the Lyapunov solve Xi_K "
                    "(lqr.evaluate)"),
             mutants=[Mutant("the Lyapunov convention swapped: Xi_K = Psi + F^T Xi_K F", {"transposed": True})]),
        make("equ: definition of Q_K globally 1", "definition",
             "the closed form of Section III-B (Prop. 3.1 of Yang et al.) against the defining series",
             "Q_K(x, u) = sum_t E[c(t) - C(K) | x(0) = x, u(0) = u, u(t) ~ pi_K, t >= 1] = x^T (Q + A^T P A) x + "
             "2 x^T A^T P B u + u^T (R + B^T P B) u - tr(P_K Xi_K) - sigma0^2 tr(R + P_K B B^T)", [STABLE, PHI_PSD],
             "the closed form equals the series (exact means and covariances, summed until the tail vanishes)",
             _qfun, paper=small, generated=lambda: cases(max_agents=3, sigma0=None),
             sides=("the defining series (exact means and covariances, the check's own sum)", "the closed form "
                    "(lqr.q_function)"), mutants=[Mutant("Q_K scaled by 1.5", {"target": 1.5})],
             derivation="Derived here: E[c(t)] = m_t^T (Q + K^T R K) m_t + tr((Q + K^T R K) S_t) + sigma0^2 tr R with "
                        "m_1 = A x + B u, S_1 = Phi, m_{t+1} = F m_t, S_{t+1} = F S_t F^T + Psi; the series sums to "
                        "the closed form because Phi = Psi - sigma0^2 B B^T."),
        make("setup:Q-average", "setup", "as printed", "Q_K(x, u) = (1/n) sum_i Q_K^i(x, u)", [STABLE],
             "the quadratic forms and the constants of Q_K and of the average of the Q_K^i agree", _qavg,
             paper=small, generated=lambda: cases(max_agents=4, sigma0=None),
             sides=("the global Q-function (lqr.q_function)", "the mean of the local Q-functions "
                    "(lqr.local_q_function)"),
             mutants=[Mutant("the sum of the local Q-functions, not their average", {"average": False})]),
    ]


def entries() -> list:
    return markov_entries() + pg_entries() + kprime_stab_entries() + kh_entries() + appendix_entries()


__all__ = ["entries", "pg_entries", "ed_free_terms", "eta_convergence", "eta_computable"]
