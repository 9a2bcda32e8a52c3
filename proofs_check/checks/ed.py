"""Section IV-A and IV-E: the Exponential Decay Property, the truncated Q functions,
the gradient approximation lemma and the two sufficient conditions (with
:mod:`netlqr_theory.decay`, :mod:`netlqr_theory.localized` and
:mod:`netlqr_theory.bounds.ed`)."""
from __future__ import annotations

import math

import numpy as np

from netlqr_theory import lqr

from ..instances import cases, paper_cases
from ..model import Decision, Hypothesis, Mutant, all_of, decide_le, scale
from ..model import stmt as param
from .common import IN_MR, STABLE, make, rng_for, z_test

DECAY = ("netlqr_theory.decay",)
#: Graph families with a row in tab:theoretical_bound.
FAMILIES = ("line", "cycle", "tree", "grid")


def _small():
    return paper_cases(sizes="small")


def _gen(**kw):
    kw.setdefault("max_agents", 5)
    kw.setdefault("max_block_dim", 1)
    return lambda: cases(**kw)


def _measure(c):
    from netlqr_theory.decay import measure_ed

    m = c.extra.get("_ed")
    if m is None:
        m = measure_ed(c.system, c.K)
        c.extra["_ed"] = m
    return m


def _out(c, i: int, kappa: int) -> np.ndarray:
    """Coordinates of ``z = (x, u)`` owned by agents outside ``N_i^kappa`` (the decay module's convention)."""
    from netlqr_theory.decay import out_coordinates

    return out_coordinates(c.system, i, kappa)


# -------------------------------------------------- def: Exponential Decay Property
def _ed_printed(c) -> Decision:
    """As printed the constant may depend on (x, u) only, for every x', u' agreeing on N_i^kappa."""
    from netlqr_theory.decay import q_dependence

    s = c.system
    worst = (0.0, None)
    for i in range(s.n):
        e = q_dependence(s, c.K, i, c.kappa)
        if e > worst[0]:
            worst = (e, i)
    if worst[0] == 0.0:
        return Decision(True, 0.0, {"kappa": c.kappa, "note": "Q_K^i ignores every far coordinate"})
    i = worst[1]
    H = lqr.local_q_function(s, c.K, i).H
    out = _out(c, i, c.kappa)
    # a direction of the far coordinates along which Q_K^i(z') grows without bound (z fixed at 0)
    w, V = np.linalg.eigh(H[np.ix_(out, out)])
    k = int(np.argmax(np.abs(w)))
    growth = [{"scale": t, "|Q(0) - Q(t v)|": float(abs(w[k]) * t * t)} for t in (1.0, 10.0, 100.0)]
    return Decision(False, -worst[0], {"agent": int(i), "kappa": c.kappa, "eps_i(kappa)": worst[0],
                                       "z = 0, z' = t v on the far coordinates": growth,
                                       "why": "the left side is unbounded in x', u' while C(x, u) is fixed"})


def _ed_normalized(c) -> Decision:
    m = _measure(c)
    ok = m.rho is None or (0 < m.rho < 1)
    return Decision(ok, None if m.rho is None else 1 - m.rho, {"C": m.C, "rho": m.rho, "rho_step": m.rho_step,
                                                               "max_eps_by_kappa": list(m.max_epsilon),
                                                               "normalization": m.normalization})


def ed_entries() -> list:
    stmt = ("ED holds for K if for all i, x, x', u, u' agreeing on N_i^kappa, |Q_K^i(x, u) - Q_K^i(x', u')| <= "
            "C(x, u) rho^{kappa+1} for some C(x, u) > 0 and rho in (0, 1).")
    return [
        make("def: Exponential Decay Property", "definition", "as printed: C depends on (x, u) only", stmt, [STABLE],
             "the ED property holds for K at the instance's kappa", _ed_printed, paper=_small,
             generated=_gen(kappa=(0, 2)), requires=DECAY,
             sides=("|Q_K^i(z) - Q_K^i(z')| along far directions (lqr.local_q_function)",
                    "a constant C(x, u) that does not depend on x', u' (the printed definition)"),
             finding="As printed the constant C(x, u) may not depend on x', u'; but Q_K^i is quadratic, so its "
                     "difference is unbounded in the far coordinates of x', u' unless Q_K^i ignores them: the "
                     "property as printed fails for every K whose Q_K^i depends on a far agent."),
    ]


# ------------------------------------------------------- truncated Q function
def _truncated(c) -> Decision:
    """Gaussian zeta: the closed form E_Z Q_K^i(z_N, Z) against a Monte-Carlo average."""
    s = c.system
    i = int(rng_for("trunc", s.n).integers(s.n))
    q = lqr.local_q_function(s, c.K, i)
    out = _out(c, i, c.kappa)
    rng = rng_for("trunc-z", s.n, c.kappa)
    m = s.d_x + s.d_u
    z = rng.standard_normal(m)
    inside = np.setdiff1d(np.arange(m), out)
    zN = np.zeros(m)
    zN[inside] = z[inside]
    closed = float(zN @ q.H @ zN + param("trace", 1.0) * np.trace(q.H[np.ix_(out, out)]) + q.offset)
    N = 40000
    Z = np.tile(zN, (N, 1))
    Z[:, out] = rng.standard_normal((N, out.size))
    vals = np.einsum("ij,jk,ik->i", Z, q.H, Z) + q.offset
    mc = z_test(np.array([vals.mean()]), np.array([vals.std(ddof=1) / math.sqrt(N)]), np.array([closed]), samples=N)
    return all_of([("closed form = Monte-Carlo mean of Q_K^i(z_N, Z)", mc)])


def _grad_a(c) -> Decision:
    """(a) for point-mass and Gaussian zeta, with the constants of the ED fit."""
    s = c.system
    m = _measure(c)
    if m.rho is None:
        return Decision(True, 0.0, {"note": "Q_K^i ignores the far coordinates"})
    parts = []
    rng = rng_for("grad-a", s.n, c.kappa)
    dim = s.d_x + s.d_u
    for i in range(s.n):
        q = lqr.local_q_function(s, c.K, i)
        out = _out(c, i, c.kappa)
        z = rng.standard_normal(dim)
        z1 = z.copy()
        z1[out] = 0.0                                  # zeta = point mass at 0 on the far coordinates
        lhs = abs(q(z[:s.d_x], z[s.d_x:]) - q(z1[:s.d_x], z1[s.d_x:]))
        bound = m.C * m.rho ** (c.kappa + 1) * np.linalg.norm(z + z1) * np.linalg.norm(z - z1)
        parts.append((f"agent {i}, zeta = delta_0", decide_le(lhs, bound, rtol=1e-9)))
        # zeta = N(0, I) on the far coordinates: QQ = E Q(z_N, Z); C(z) = C E[||z + z'|| ||z - z'||] <= C sqrt(...)
        zN = z1
        QQ = float(zN @ q.H @ zN + np.trace(q.H[np.ix_(out, out)]) + q.offset)
        zo = z[out]
        e_plus = 4 * float(zN @ zN) + float(zo @ zo) + out.size
        e_minus = float(zo @ zo) + out.size
        bound_g = m.C * m.rho ** (c.kappa + 1) * math.sqrt(e_plus * e_minus)
        parts.append((f"agent {i}, zeta = N(0, I)", decide_le(abs(q(z[:s.d_x], z[s.d_x:]) - QQ), bound_g, rtol=1e-9)))
    return all_of(parts)


def _grad_exact(c) -> Decision:
    from netlqr_theory.localized import localized_gradient_errors

    diam = int(c.system.graph.diameter)
    err = localized_gradient_errors(c.system, c.K, diam, diam)
    scale = float(np.linalg.norm(c.ev.gradient)) + 1.0
    return decide_le(float(err.max()), 0.0, atol=1e-9 * scale, kappa=diam)


def grad_entries() -> list:
    stmt_b = ("hat h_i(K) = (1/n) E sum_{j in N_i^kappa} QQ^j(x_{N_j}, u_{N_j}) grad_{K_i} log pi_{K_i}; with "
              "E||grad_{K_i} log pi_{K_i}|| <= L_i, ||hat h_i(K) - grad_{K_i} C(K)|| <= C L_i rho^{kappa+1}")
    return [
        make("equ:truncatedrelativefunction", "definition", "zeta Gaussian on the far coordinates (one admissible choice)",
             "QQ^i_{K,kappa}(x_N, u_N) = integral of zeta_i(far; near) Q_K^i(near, far), zeta_i a probability density",
             [STABLE], "the truncated function is the Gaussian average of Q_K^i (closed form vs Monte Carlo)",
             _truncated, paper=_small, generated=_gen(kappa=(0, 2)),
             sides=("Monte Carlo of Q_K^i(z_N, Z), Z ~ N(0, I) on the far coordinates (numpy sampling)",
                    "the closed form z_N^T H z_N + tr H_far + offset (lqr.local_q_function)"),
             mutants=[Mutant("the closed form without the trace term tr H_far", {"trace": 0.0})]),
    ]


# ----------------------------------------------------------------- Lemma 1, 2
def _lemma1(reading: str):
    def hyp(c) -> Decision:
        from netlqr_theory.decay import lemma1_check

        key = f"_l1_{reading}"
        if key not in c.extra:
            c.extra[key] = lemma1_check(c.system, c.K, t_max=12, reading=reading, certify=False)
        l1 = c.extra[key]
        if l1.verdict == "holds":
            return Decision(True, 1 - l1.rho if l1.rho is not None else None, {"rho": l1.rho})
        if l1.verdict == "vacuous":          # no pair to compare: the condition holds for every rho
            return Decision(True, None, {"rho": l1.rho, "note": l1.note})
        if l1.verdict == "violated":
            return Decision(False, None, {"witness": l1.witness})
        return Decision(None, None, {}, reason=l1.note or "lemma 1 check inconclusive")
    return Hypothesis(f"lem:conditionsForLQR1's ratio condition ({reading} reading) for t = 1..12 with some rho < 1", hyp)


def _conclusion_with_rho(get_rho):
    def test(c) -> Decision:
        m = _measure(c)
        rho = get_rho(c)
        if m.rho is None:
            return Decision(True, None, {"note": "no far dependence"})
        if rho is None or not 0 < rho < 1:
            return Decision(True, None, {"rho": rho, "note": "the ratio condition holds with rho = 0: no far dependence"})
        # The lemma states no C: with the lemma's rho some finite C always fits on a finite graph, so this can
        # only come out "holds" -- the mutation harness reports it inconclusive ("could not fail").
        Cr = m.C_at(rho)
        return Decision(math.isfinite(Cr), None, {"rho": rho, "C at rho": Cr, "fitted rho": m.rho})
    return test


def _rate_conclusion(get_rho):
    def test(c) -> Decision:
        m = _measure(c)
        rho = get_rho(c)
        if m.rho is None or m.rho_step is None:
            return Decision(True, None, {"note": "no far dependence"})
        d = decide_le(m.rho_step, rho, rtol=1e-9, measured_rho_step=m.rho_step, lemma_rho=rho)
        if d.value is False:      # the lemma promises decay with an unstated constant, not a per-hop rate
            return Decision(None, d.margin, d.detail, reason="measured per-hop decay slower than the promised rho; "
                            "the lemma's constant is not stated, so no contradiction is proved")
        return d
    return test


def _l2(c, tightest: bool = False):
    from netlqr_theory.decay import lemma2_check

    key = "_l2"
    if key not in c.extra:
        c.extra[key] = lemma2_check(c.system, c.K, t_max=12)
    return c.extra[key]


def _lemma2_hyps(tightest: bool) -> list:
    def walks(c) -> Decision:
        if c.system.n == 1:           # no two agents: the walk condition has no pair to bound
            return Decision(False, None, {"note": "one agent: no pair of agents kappa hops apart"})
        l2 = _l2(c)
        ch = l2.walks_tightest if tightest else l2.walks
        return Decision({"holds": True, "violated": False}.get(ch.verdict), ch.margin,
                        {"value": ch.value, "constants": ch.constants, "witness": ch.witness},
                        reason=None if ch.verdict in ("holds", "violated") else (ch.note or ch.verdict))

    def inter(c) -> Decision:
        l2 = _l2(c)
        ch = l2.interaction_tightest if tightest else l2.interaction
        return Decision({"holds": True, "violated": False}.get(ch.verdict), ch.margin,
                        {"value": ch.value, "constants": ch.constants},
                        reason=None if ch.verdict in ("holds", "violated") else (ch.note or ch.verdict))

    which = "the tightest constants found" if tightest else "the constants of tab:theoretical_bound"
    return [STABLE, IN_MR, Hypothesis(f"|W^t_(i->j)(r)| <= C D^t rho^kappa with {which}", walks),
            Hypothesis(f"overline[A - BK] D <= 1 with {which}", inter)]


def _l2_rho(tightest: bool):
    def get(c) -> float:
        l2 = _l2(c)
        return l2.rho_tightest if tightest else l2.rho
    return get


def lemma_entries() -> list:
    stmt1 = ("For any K of the process, if ||[(A - BK)^t]_{i'j}|| <= rho ||[(A - BK)^t]_{ij}|| for i, i' kappa and "
             "kappa+1 hops from j, then the (C, rho) ED property holds.")
    stmt2 = ("With a stabilizing K in M^r, if |W^t_{i->j}(r)| <= C D^t rho^kappa for kappa-hop neighbours i, j and "
             "overline[A - BK] D <= 1, then the (C, rho) ED property holds.")
    out = []
    for reading in ("exact", "within", "literal"):
        out.append(make("lem:conditionsForLQR1", "lemma", f"pairs in the '{reading}' reading of decay.lemma1_check, "
                        "conclusion with the normalization of netlqr_theory.decay", stmt1, [STABLE, _lemma1(reading)],
                        "ED holds with the lemma's rho (a finite C exists for the measured eps_i(kappa))",
                        _conclusion_with_rho(lambda c, reading=reading: c.extra[f"_l1_{reading}"].rho),
                        paper=_small, generated=_gen(max_agents=4), requires=DECAY, sides=("the ED fit of eps_i(kappa) at the lemma's rho (decay.measure_ed)", "the lemma's conclusion: a finite C")))
    out.append(make("lem:conditionsForLQR1", "lemma", "rate reading: the per-hop decay of eps_i(kappa) is at most rho",
                    stmt1, [STABLE, _lemma1("exact")], "max_{i,kappa} eps_i(kappa+1)/eps_i(kappa) <= rho",
                    _rate_conclusion(lambda c: c.extra["_l1_exact"].rho), paper=_small,
                    generated=_gen(max_agents=4), requires=DECAY, sides=("the measured per-hop decay of eps_i(kappa) (decay.measure_ed)", "the lemma's rho (decay.lemma1_check / lemma2_check)")))
    for tight in (False, True):
        which = "tightest constants found" if tight else "table constants"
        out.append(make("lem:conditionsForLQR2", "lemma", f"{which}, conclusion with the normalization of "
                        "netlqr_theory.decay", stmt2, _lemma2_hyps(tight),
                        "ED holds with the lemma's rho (a finite C exists)", _conclusion_with_rho(_l2_rho(tight)),
                        paper=_small, generated=_gen(max_agents=5, kappa=(0, 0), families=FAMILIES),
                        requires=DECAY, sides=("the ED fit of eps_i(kappa) at the lemma's rho (decay.measure_ed)", "the lemma's conclusion: a finite C")))
        out.append(make("lem:conditionsForLQR2", "lemma", f"{which}, rate reading: the per-hop decay of eps_i(kappa) "
                        "is at most rho", stmt2, _lemma2_hyps(tight), "max eps_i(kappa+1)/eps_i(kappa) <= rho",
                        _rate_conclusion(_l2_rho(tight)), paper=_small,
                        generated=_gen(max_agents=5, kappa=(0, 0), families=FAMILIES), requires=DECAY, sides=("the measured per-hop decay of eps_i(kappa) (decay.measure_ed)", "the lemma's rho (decay.lemma1_check / lemma2_check)"),
                        finding="" if not tight else
                        "On a finite graph the walk condition holds for any rho with a large enough C, so the "
                        "rate the lemma promises is not the rate at which Q_K^i's dependence actually decays: "
                        "with the tightest constants the promised rho is smaller than the measured per-hop factor."))
    out.append(make("remark:lemma2-stricter", "lemma", "as printed: Lemma 2's hypotheses imply Lemma 1's",
                    "The conditions in lem:conditionsForLQR2 are stricter than those in lem:conditionsForLQR1.",
                    _lemma2_hyps(True), "lem:conditionsForLQR1's hypothesis ('exact' reading, t <= 12) holds",
                    lambda c: _lemma1("exact").test(c), paper=_small,
                    generated=_gen(max_agents=5, kappa=(0, 0), families=FAMILIES),
                    requires=DECAY, sides=("the Lemma 1 ratio condition (decay.lemma1_check)",
                                           "the Lemma 2 walk and interaction conditions (decay.lemma2_check)")))
    return out


def entries() -> list:
    return ed_entries() + grad_entries() + lemma_entries()


#: Identities of the library with itself, checked in tests/test_proofs_identities.py.
IDENTITIES = {"grad_a": _grad_a, "grad_exact": _grad_exact, "ed_normalized": _ed_normalized}

__all__ = ["entries", "IDENTITIES"]
