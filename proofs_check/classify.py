"""Severity, consequence and norm of each entry, where the entry itself does not set them.

Severity (issue 15) of a violated entry:

* ``substantive`` -- a constant, a condition or a conclusion that the paper uses is wrong;
* ``presentational`` -- a typo, notation or a domain as printed; the intended statement is obvious and
  nothing downstream changes;
* ``reading`` -- fails only under a literal reading the paper evidently does not intend.

``TABLE`` maps ``(label, a part of the reading)`` to the annotations; the first match wins.  An entry
may set its own (``Entry.severity``, ``Entry.consequence``, ``Entry.norm``), which take precedence.  A
violated entry found nowhere is ``substantive`` (a violation counts as a real error until it is
classified) and its result says it is unclassified.
"""
from __future__ import annotations

from .model import Entry


def _s(consequence: str, norm: str = "") -> dict:
    return {"severity": "substantive", "consequence": consequence, **({"norm": norm} if norm else {})}


def _p(why: str, norm: str = "") -> dict:
    return {"severity": "presentational", "consequence": why, **({"norm": norm} if norm else {})}


def _r(why: str, norm: str = "") -> dict:
    return {"severity": "reading", "consequence": why, **({"norm": norm} if norm else {})}


#: (label, reading part) -> {"severity", "consequence", "norm"}
TABLE: list[tuple[str, str, dict]] = [
    # ---- substantive: a constant, condition or conclusion the paper uses is wrong
    ("equ:bar L", "as_printed", _s(
        "L-bar as printed (1/sigma_n(Q) = 1/lambda_max(Q) in the paper's order) is not a smoothness constant: the "
        "step eta <= 1/L-bar of corollary:K' Stabilizing and the descent corollary may be too large; the "
        "theorem's first step-size term must use 1/sigma_1(Q) (the natural reading, which holds).",
        "||D||_F (Frobenius) for the Hessian's argument")),
    ("corollary:diff between C(K') and C(K)", "as_printed", _s(
        "with the printed L-bar and eta = 1/L-bar the exact step decreases C by less than the descent lemma "
        "claims, so the descent inequality the proof of the main theorem starts from is false as printed.",
        "||P_{M^r} grad C(K)||_F (Frobenius)")),
    ("def: Exponential Decay Property", "as printed", _s(
        "as printed (C depending on (x, u) only) no controller whose Q_K^i depends on a far agent has the ED "
        "property, so lem:gradient_approximation and every constant built on the ED constant (kappa lower limit, "
        "M_1 F_1) rest on an unsatisfiable definition; the normalization C ||z + z'|| ||z - z'|| repairs it "
        "(derived here).")),
    ("remark:lemma2-stricter", "", _s(
        "Lemma 2's hypotheses hold where Lemma 1's fail, so Lemma 2 cannot inherit Lemma 1's proof; Lemma 2 is the "
        "one the paper's examples use. Not used by the main theorem's proof.")),
    ("equ:error between C(K) and C(K'')", "", _s(
        "the cubic descent bound as printed (varpi_0 = ||g|| - f_1^1 rho^{kappa+1}) is false; the step-size "
        "condition's fifth term is built on it. The derived varpi (||g||^2) holds.",
        "||P_{M^r} grad C(K)||_F (Frobenius)")),
    ("setup:simulation", "eta = 0.001 meets", _s(
        "the paper's simulations run outside the theorem's hypotheses: eta = 0.001 exceeds the step-size bound by "
        "orders of magnitude, so the figures do not illustrate the theorem's regime.")),
    ("appen:lem:SEDplusConnandSEDtimesConn", "as printed", _s(
        "the SED algebra as printed (e^{gamma kappa}) is false; the SED constants of P_K, Xi_K and grad C "
        "(hence C_grad, M_2 F_2 and the r-term of the gap bound) must use gamma^{-kappa} (derived here).",
        "spectral norm of each block")),
    ("tab:theoretical_bound", "cycle row", _s(
        "the Cycle row's constants do not bound the walk counts, so lem:conditionsForLQR2's first hypothesis is "
        "not established for the cycle example by the table.")),
    ("setup:simulation", "'r = 20 equates", _s(
        "r = 20 is not centralized on the line, cycle and grid (diameter above 20): the r = 20 runs are not the "
        "centralized baseline the text says they are.")),
    ("fig: relative performance gap with kappa and r", "as printed", _s(
        "the figure's straight lines are not reproduced: the library's full-size runs reach a finite-T floor near "
        "5e-10 (T = 4000) by kappa = 5 and r = 10, so the figure's evidence for exponential decay rests on the "
        "2-3 points above the floor; the theorem's own epsilon + X / a predicts such a floor.")),
    # ---- presentational: typo, notation, domain as printed
    ("def:Mr", "domain as printed", _p("kappa > 1 as printed, while the paper itself uses M^0 and M^1.")),
    ("equ:def of K''", "as printed", _p("the block shapes d_u^i x d_x^i are a typo for d_u^i x sum_{N_i^r} d_x^j "
                                        "(Section III-A's shapes, which hold).")),
    ("corollary:K' Stabilizing", "compactness as printed", _p(
        "the strict '<' makes S_{C(K)} open; the cited Bu et al. set uses '<=', which holds.")),
    ("appen:equ:bound A-BK'", "each line", _p(
        "an intermediate line drops the factor 2 of grad C = 2 E_K Xi_K; the final bound, the one the proof uses, "
        "holds.", "spectral norm")),
    ("condition:stepsizecondition", "fifth term as printed", _p(
        "the discriminant varpi_1^2 - 4 varpi_1 varpi_2 is a typo for corollary: large enough kappa's "
        "varpi_1^2 - 4 varpi_2 varpi_0, which holds.")),
    ("condition:kappa low limit", "printed varpi_0", _p(
        "the printed varpi_0 = ||g|| - ... disagrees with the kappa limit's ||g||^2; the limit (and the derived "
        "varpi_0) is the consistent one.", "||P_{M^r} grad C(K)||_F (Frobenius)")),
    ("condition:kappa low limit", "f_1^1 from the printed", _p(
        "equ: bound on CKbf's linear term carries sqrt(d) twice (2 d ...), the kappa limit once; the limit's "
        "constant is the one derived.")),
    ("appen:subsec:iteration results", "as printed", _p(
        "the unrolled recursion has sum_tau (1 - a)^tau, not the product; the final bound X / a is unchanged.")),
    ("appen:equ:K'-K''", "as printed", _p("'=' in the third line is '<=' (the triangle inequality); the bound "
                                          "holds.", "Frobenius norm of each block row")),
    ("definition:walk", "as printed", _p("consecutive nodes of a walk must be adjacent (in G(r)); the definition "
                                         "omits it.")),
    ("setup:simulation", "'8-layer'", _p("the binary tree with the stated 127 nodes has 7 levels (depth 6), not "
                                         "8 layers in either reading; the size is right.")),
    # ---- reading: fails only under a literal reading the paper does not intend
    ("def:Mr", "'iff' reading", _r("'i.f.f.' read literally makes M^kappa not a subspace and contradicts "
                                   "A in M^2; the paper uses the 'if' reading, which holds.")),
    ("setup:structure", "'iff' reading", _r("as def:Mr's 'iff' reading; the 'if' reading holds.")),
    ("appen:lem:ConnplusConnandConntimesConn", "'iff' reading", _r("as def:Mr's 'iff' reading; the 'if' reading "
                                                                   "holds.")),
    ("equ: bound on CKbf", "spectral norm", _r(
        "fails with the spectral norm of K'' - K' and holds with the Frobenius norm, the one appen:equ:K'-K'' "
        "bounds and the proof feeds in.", "spectral norms throughout (||K'' - K'||_2)")),
    ("equ:difference between K'' and K'", "taken literally", _r(
        "a sum of block rows of different shapes is read as stacking them (which holds).",
        "Frobenius norm")),
    ("definition:walk", "read as monotone", _r("'decrease with the distance' read as monotone in every "
                                               "distance; the paper means the exponential envelope.")),
    ("appen:def:walk number", "without self-loops", _r("G(r) without self-loops; N_i^r includes i, so the "
                                                       "expanded graph has them (that reading holds).")),
    ("definition:expanded-graph", "without self-loops", _r("as appen:def:walk number: the self-loop reading "
                                                           "holds.")),
    ("setup:simulation", "'4-regular grid' read literally", _r(
        "a finite grid has boundary nodes of degree 2 and 3; '4-regular' means the 4-neighbour lattice (holds).")),
]

#: Norms of entries that are not violated (the table above gives those of violated ones).
NORMS: list[tuple[str, str, str]] = [
    ("equ:bar L", "", "||D||_F (Frobenius) for the Hessian's argument"),
    ("corollary:diff between C(K') and C(K)", "", "||P_{M^r} grad C(K)||_F (Frobenius)"),
    ("corollary:Kh-descent", "", "||grad C(K)||_F (Frobenius)"),
    ("appen:xi-perturbation", "", "spectral norm"),
    ("appen:K''-ball-stabilizing", "", "spectral norm"),
    ("appen:equ:bound of XiK'", "", "spectral norm"),
    ("appen:equ:EK' bound", "", "spectral norm"),
    ("appen:equ:bound A-BK'", "", "spectral norm"),
    ("lem:gradient_approximation", "", "Frobenius norm of each block row"),
    ("equ:difference between K'' and K'", "", "Frobenius norm"),
    ("appen:equ:K'-K''", "", "Frobenius norm of each block row"),
    ("appen:defin:spatially exponential decaying (SED)", "", "spectral norm of each block"),
    ("appen:defin:local spatially exponential decaying (L-SED)", "", "spectral norm of each block"),
    ("appen:lem:SEDplusSEDandSEDtimesSED", "", "spectral norm of each block"),
    ("appen:lem:SEDplusConnandSEDtimesConn", "", "spectral norm of each block"),
    ("corollary:projection-SED", "", "Frobenius norm (of grad C - P grad C and of its blocks)"),
    ("condition:kappa low limit", "", "||P_{M^r} grad C(K)||_F (Frobenius)"),
    ("equ:one-step-gap", "", "||.||_F (Frobenius) for the gradient terms"),
]


def _lookup(entry: Entry) -> dict:
    for label, part, ann in TABLE:
        if entry.label == label and part in entry.reading:
            return ann
    return {}


def severity(entry: Entry) -> str:
    return entry.severity or _lookup(entry).get("severity", "substantive")


def classified(entry: Entry) -> bool:
    return bool(entry.severity or _lookup(entry).get("severity"))


def consequence(entry: Entry) -> str:
    return entry.consequence or _lookup(entry).get("consequence", "" if classified(entry) else
                                                     "not classified yet: counted as substantive")


def norm(entry: Entry) -> str:
    if entry.norm:
        return entry.norm
    n = _lookup(entry).get("norm")
    if n:
        return n
    for label, part, text in NORMS:
        if entry.label == label and part in entry.reading:
            return text
    return ""


__all__ = ["TABLE", "NORMS", "severity", "classified", "consequence", "norm"]
