"""Findings, their severity, and the norm of each entry, where the entry itself does not set them.

A violated entry belongs to one *finding* (:data:`FINDINGS`): one root cause in the paper.  The readings
of one finding (the cycle row's two readings, the printed L-bar and the descent step that uses it, ...)
are grouped under it and counted once.  The severity belongs to the finding, so the same root cause has
the same severity everywhere, and it follows mechanically from the finding's ``basis``
(:data:`RULES`, written out in the sheet's preamble):

* ``substantive`` -- the main theorem's conclusion, a table's or a figure's claim, or a step the main
  proof uses does not follow, and the paper prints no correct form of it;
* ``presentational`` -- fails as printed, but the main proof does not use the statement, or the intended
  statement is printed elsewhere in the paper (a typo, notation, a domain): nothing the main proof needs
  changes;
* ``reading`` -- fails only under a literal reading the paper evidently does not intend (its own
  notation or use says otherwise), while the intended reading holds.

``TABLE`` maps ``(label, a part of the reading)`` to a finding; the first match wins.  A violated entry
found nowhere is its own finding, ``substantive`` (a violation counts as a real error until it is
classified) and says it is unclassified.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from .model import Entry

#: basis -> (severity, the rule as written in the preamble)
RULES: dict[str, tuple[str, str]] = {
    "conclusion": ("substantive", "the main theorem's conclusion does not follow"),
    "table": ("substantive", "a table's or a figure's claim does not hold"),
    "proof step": ("substantive", "a step the main proof uses does not follow, and the paper prints no correct "
                                  "form of it"),
    "unused": ("presentational", "the statement fails as printed, but the main proof does not use it"),
    "typo": ("presentational", "a typo, notation or domain as printed; the intended statement is printed elsewhere "
                               "in the paper or is the only one that makes sense, and nothing the main proof needs "
                               "changes"),
    "reading": ("reading", "fails only under a literal reading the paper evidently does not intend (its notation "
                           "or its own use says otherwise), while the intended reading holds"),
}


@dataclass(frozen=True)
class Finding:
    """One root cause in the paper: its basis (a key of :data:`RULES`), a title and the consequence."""

    id: str
    basis: str
    title: str
    consequence: str

    @property
    def severity(self) -> str:
        return RULES[self.basis][0]


_F = [
    Finding("lbar-printed", "proof step", "L-bar as printed is not a smoothness constant",
            "L-bar as printed (1/sigma_n(Q) = 1/lambda_max(Q) in the paper's increasing order) is below the Hessian "
            "norm: the step eta <= 1/L-bar of corollary:K' Stabilizing and the descent corollary may be too large, "
            "so the descent inequality the main proof starts from is false as printed; the first step-size term "
            "must use 1/sigma_1(Q) (the natural reading, which holds)."),
    Finding("lbar-decreasing", "reading", "L-bar with sigma_n read as the smallest eigenvalue",
            "reading sigma_n as the smallest eigenvalue (against the paper's increasing order, line 75) gives an "
            "L-bar that is not a smoothness constant either: the descent step and K' Stabilizing fail at "
            "eta = 1/L-bar; the natural reading (lambda_max(R), 1/lambda_min(Q)) holds."),
    Finding("ed-definition", "proof step", "the ED property as printed is unsatisfiable",
            "as printed (C depending on (x, u) only) no controller whose Q_K^i depends on a far agent has the ED "
            "property, so lem:gradient_approximation and every constant built on the ED constant rest on an "
            "unsatisfiable definition; the normalization C ||z + z'|| ||z - z'|| repairs it (derived here)."),
    Finding("lemma2-stricter", "unused", "Lemma 2's hypotheses do not imply Lemma 1's",
            "remark:lemma2-stricter is false (Lemma 2's hypotheses hold where Lemma 1's fail), so Lemma 2 cannot "
            "inherit Lemma 1's proof; the remark itself says the main proof does not use it."),
    Finding("varpi-printed", "proof step", "the printed varpi_0, varpi_1 of the cubic descent bound",
            "the cubic descent bound as printed (varpi_0 = ||g|| - f_1^1 rho^{kappa+1}) does not follow from the two "
            "corollaries it combines and is false on actual steps; the step-size condition's fifth term and the "
            "kappa limit are built on it. The derived varpi (||g||^2) holds."),
    Finding("ckbf-sqrt-d", "proof step", "sqrt(d) in equ: bound on CKbf is too small in the paper's spectral norm",
            "with the paper's norm (line 75: the induced l2 norm) the linear term of equ: bound on CKbf needs the "
            "factor d, not sqrt(d); corollary:diff between C(K'') and C(K') and the kappa limit's f_1^1 rest on it. "
            "The bound holds with ||K'' - K'||_F (derived here)."),
    Finding("fifth-discriminant", "typo", "the fifth step-size term's discriminant",
            "varpi_1^2 - 4 varpi_1 varpi_2 is a typo for corollary: large enough kappa's varpi_1^2 - 4 varpi_2 "
            "varpi_0, which the paper prints and which holds."),
    Finding("sed-connected", "proof step", "e^{gamma kappa} in the SED algebra with a range-kappa matrix",
            "the SED algebra as printed (e^{gamma kappa}) is false; the SED constants of P_K, Xi_K and grad C "
            "(hence C_grad, M_2 F_2 and the r-term of the gap bound) must use gamma^{-kappa} (derived here)."),
    Finding("table-cycle", "table", "the Cycle row of tab:theoretical_bound",
            "the Cycle row's constants do not bound the walk counts (its Bound and rho columns also disagree), so "
            "lem:conditionsForLQR2's first hypothesis is not established for the cycle example by the table."),
    Finding("table-r", "table", "tab:theoretical_bound holds only at r = 1",
            "Lemma 2 needs |W^t_(i->j)(r)| for K in M^r and the experiments run r >= 2; the table's rows bound the "
            "walks of G(1) only, so for r >= 2 the table does not establish lem:conditionsForLQR2's first "
            "hypothesis (the rows and the r at which they fail are in the sheet)."),
    Finding("eta-outside", "table", "the simulations run outside the theorem's step-size hypothesis",
            "the paper's eta = 0.001 exceeds the step-size bound by orders of magnitude, so the figures do not "
            "illustrate the theorem's regime."),
    Finding("r20-centralized", "table", "'r = 20 equates to a centralized LQR scenario'",
            "r = 20 is not centralized on the line and the cycle (diameter above 20): the r = 20 runs are not the "
            "centralized baseline the figure's text says they are."),
    Finding("gap-figure", "table", "the gap figure's straight lines",
            "the figure's straight lines are not reproduced on the panel the library runs as the paper does (the "
            "r sweep, kappa maximal): the runs reach a finite-T floor, so the figure's evidence for exponential "
            "decay rests on the points above the floor."),
    Finding("trajectory", "conclusion", "the theorem's hypotheses cannot hold along a converging run",
            "the theorem's hypotheses cannot hold at every iterate of a converging run with a fixed kappa (the "
            "kappa lower limit grows like 2 log(1/||P grad C||_F)/(-log rho)), and no positive universal lower "
            "bound of the step size exists with kappa fixed: the theorem covers only the iterates before that."),
    Finding("uniform-at-K0", "reading", "the constants fitted at K(0) read as uniform on S",
            "the library's bounds section fits the ED constants at K(0); points of S have larger ones, so the bounds "
            "built on the K(0) fit are conditional on the sample, not upper bounds (a reading of the library, the "
            "paper's 'holds during the process' is the uniform statement)."),
    Finding("mr-domain", "typo", "def:Mr's domain kappa > 1", "kappa > 1 as printed, while the paper itself uses "
            "M^0 and M^1; the extension to kappa >= 0 is the only one that makes sense."),
    Finding("kpp-shapes", "typo", "the block shapes of equ:def of K''", "d_u^i x d_x^i is a typo for "
            "d_u^i x sum_{N_i^r} d_x^j (Section III-A's shapes, which hold)."),
    Finding("strict-sublevel", "typo", "'<' in the sub-level set S_{C(K)}", "the strict '<' makes S_{C(K)} open; "
            "the cited Bu et al. set uses '<=', which holds."),
    Finding("factor-two-line", "typo", "an intermediate line of appen:equ:bound A-BK'", "an intermediate line drops "
            "the factor 2 of grad C = 2 E_K Xi_K; the final bound, the one the proof uses, holds."),
    Finding("product-for-sum", "typo", "the product in appen:subsec:iteration results", "the unrolled recursion has "
            "sum_tau (1 - a)^tau, not the product; the final bound X / a is unchanged."),
    Finding("equals-for-leq", "typo", "'=' for '<=' in appen:equ:K'-K''", "'=' in the third line is '<=' (the "
            "triangle inequality); the bound holds."),
    Finding("walk-adjacency", "typo", "definition:walk omits adjacency", "consecutive nodes of a walk must be "
            "adjacent (in G(r)); appen:def:walk number implies it."),
    Finding("eight-layer", "typo", "'8-layer' binary tree", "the binary tree with the stated 127 nodes has 7 levels "
            "(depth 6), not 8 layers in either reading; the size is right."),
    Finding("iff-reading", "reading", "'i.f.f.' in def:Mr read literally", "'i.f.f.' read literally makes M^kappa "
            "not a subspace and contradicts A in M^2; the paper uses the 'if' reading, which holds."),
    Finding("sum-stacking", "reading", "the sum over agents in equ:difference between K'' and K'", "a sum of block "
            "rows of different shapes is read as stacking them (which holds)."),
    Finding("walk-monotone", "reading", "'decrease with the distance' read as monotone", "the paper means the "
            "exponential envelope, which holds."),
    Finding("self-loops", "reading", "G(r) without self-loops", "N_i^r includes i, so the expanded graph has "
            "self-loops (that reading holds)."),
    Finding("four-regular", "reading", "'4-regular grid' read literally", "a finite grid has boundary nodes of "
            "degree 2 and 3; '4-regular' means the 4-neighbour lattice (holds)."),
]
FINDINGS: dict[str, Finding] = {f.id: f for f in _F}

#: (label, reading part, finding id): the first match wins.
TABLE: list[tuple[str, str, str]] = [
    ("equ:bar L", "as_printed", "lbar-printed"),
    ("corollary:diff between C(K') and C(K)", "as_printed", "lbar-printed"),
    ("corollary:K' Stabilizing", "as_printed", "lbar-printed"),
    ("equ:bar L", "decreasing_order", "lbar-decreasing"),
    ("corollary:diff between C(K') and C(K)", "decreasing_order", "lbar-decreasing"),
    ("corollary:K' Stabilizing", "decreasing_order", "lbar-decreasing"),
    ("def: Exponential Decay Property", "as printed", "ed-definition"),
    ("remark:lemma2-stricter", "", "lemma2-stricter"),
    ("equ:error between C(K) and C(K'')", "", "varpi-printed"),
    ("condition:kappa low limit", "printed varpi_0", "varpi-printed"),
    ("equ: bound on CKbf", "spectral norm", "ckbf-sqrt-d"),
    ("condition:kappa low limit", "f_1^1 from the printed", "ckbf-sqrt-d"),
    ("corollary:diff between C(K'') and C(K')", "as_printed", "ckbf-sqrt-d"),
    ("condition:stepsizecondition", "fifth term as printed", "fifth-discriminant"),
    ("appen:lem:SEDplusConnandSEDtimesConn", "as printed", "sed-connected"),
    ("tab:theoretical_bound", "cycle row", "table-cycle"),
    ("tab:theoretical_bound", "", "table-r"),
    ("setup:simulation", "eta = 0.001 meets", "eta-outside"),
    ("setup:simulation", "'r = 20 equates", "r20-centralized"),
    ("fig: relative performance gap with kappa and r", "as printed", "gap-figure"),
    ("theorem:main theorem", "as the proof needs it", "trajectory"),
    ("condition:stepsizecondition", "'universal lower bound' over the iterates", "trajectory"),
    ("theorem:main theorem", "the bounds section's reading", "uniform-at-K0"),
    ("theorem:main theorem", "the bounds built on the ED constants", "uniform-at-K0"),
    ("def:Mr", "domain as printed", "mr-domain"),
    ("equ:def of K''", "as printed", "kpp-shapes"),
    ("corollary:K' Stabilizing", "compactness as printed", "strict-sublevel"),
    ("appen:equ:bound A-BK'", "each line", "factor-two-line"),
    ("appen:subsec:iteration results", "as printed", "product-for-sum"),
    ("appen:equ:K'-K''", "as printed", "equals-for-leq"),
    ("definition:walk", "as printed", "walk-adjacency"),
    ("setup:simulation", "'8-layer'", "eight-layer"),
    ("def:Mr", "'iff' reading", "iff-reading"),
    ("setup:structure", "'iff' reading", "iff-reading"),
    ("appen:lem:ConnplusConnandConntimesConn", "'iff' reading", "iff-reading"),
    ("equ:difference between K'' and K'", "taken literally", "sum-stacking"),
    ("definition:walk", "read as monotone", "walk-monotone"),
    ("appen:def:walk number", "without self-loops", "self-loops"),
    ("definition:expanded-graph", "without self-loops", "self-loops"),
    ("setup:simulation", "'4-regular grid' read literally", "four-regular"),
]

#: Norms of the inequalities checked (label, reading part, norm); an entry's own ``norm`` wins.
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
    ("equ:error between C(K) and C(K'')", "", "||P_{M^r} grad C(K)||_F (Frobenius)"),
    ("equ:one-step-gap", "", "||.||_F (Frobenius) for the gradient terms"),
]


def lookup(entry: Entry) -> Finding | None:
    """The finding a violated entry belongs to (None: unclassified)."""
    for label, part, fid in TABLE:
        if entry.label == label and part in entry.reading:
            return FINDINGS[fid]
    return None


def finding_id(entry: Entry) -> str:
    f = lookup(entry)
    return f.id if f is not None else f"unclassified: {entry.key}"


def severity(entry: Entry) -> str:
    if entry.severity:
        return entry.severity
    f = lookup(entry)
    return f.severity if f is not None else "substantive"


def classified(entry: Entry) -> bool:
    return bool(entry.severity or lookup(entry) is not None)


def consequence(entry: Entry) -> str:
    if entry.consequence:
        return entry.consequence
    f = lookup(entry)
    return f.consequence if f is not None else "not classified yet: counted as substantive"


def norm(entry: Entry) -> str:
    if entry.norm:
        return entry.norm
    for label, part, text in NORMS:
        if entry.label == label and part in entry.reading:
            return text
    return ""


def distinct_findings(results: Sequence) -> list[dict]:
    """The distinct findings among violated results, each with its severity, rule and the entries (readings)
    grouped under it; an unclassified violated entry is its own finding."""
    out: dict[str, dict] = {}
    for r in results:
        if r.verdict != "violated":
            continue
        fid = getattr(r, "finding_id", "") or f"unclassified: {r.key}"
        f = FINDINGS.get(fid)
        rec = out.setdefault(fid, {"id": fid, "severity": f.severity if f else (r.severity or "substantive"),
                                   "basis": f.basis if f else "unclassified",
                                   "rule": RULES[f.basis][1] if f else "not classified yet: counted as substantive",
                                   "title": f.title if f else r.key, "consequence": f.consequence if f else "",
                                   "entries": []})
        rec["entries"].append(r.key)
    order = {"substantive": 0, "presentational": 1, "reading": 2}
    return sorted(out.values(), key=lambda x: (order.get(x["severity"], 3), x["id"]))


__all__ = ["RULES", "Finding", "FINDINGS", "TABLE", "NORMS", "lookup", "finding_id", "severity", "classified",
           "consequence", "norm", "distinct_findings"]
