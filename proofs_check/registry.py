"""The registry: one entry per statement of the paper, per reading.

Every ``\\label`` of a definition, lemma, corollary, theorem, equation and
table of the paper (:mod:`proofs_check.labels`), every unlabeled corollary and
definition (by its documented slug), and the Simulation section's set-up has
at least one :class:`~proofs_check.model.Entry`; an ambiguous statement has one
entry per natural reading.  The entries live in :mod:`proofs_check.checks`,
grouped by topic; this module only assembles them.

Two kinds of statement are not on the sheet:

* :data:`IN_TESTS` -- checks whose two sides come from the same code path of the library (the projection
  is a mask, the localized gradient at kappa = diameter *is* the exact one, a root of a quadratic makes it
  zero): they test the library, not the paper, and live in ``tests/test_proofs_identities.py``;
* :data:`ALIASES` -- a label of an equation inside a statement that has its own entry (one check, one
  label).

Examples
--------
>>> es = entries()
>>> len({e.label for e in es}) > 40
True
>>> sorted({e.reading for e in es if e.label == "def:Mr"})[0]
"'if' reading: [M]_ij = 0 whenever dist(i, j) > kappa"
"""
from __future__ import annotations

import importlib
from functools import lru_cache

from .model import Entry

#: Check modules, in the paper's order of topics.
MODULES = ("structure", "lqr_facts", "ed", "theorem", "smoothness", "sed_checks", "walk_checks", "simulation", "figures",
           "uniform")

_T = "tests/test_proofs_identities.py::"
#: (label, reading, why it is an identity of the library, the test that checks it)
IN_TESTS: tuple[tuple[str, str, str, str], ...] = (
    ("equ:def of K'", "as printed, P_{M^r} the Frobenius-orthogonal projection",
     "the projection is a mask, so <grad C - P grad C, D> = 0 exactly for D in M^r", _T + "test_projection_is_a_mask"),
    ("equ:def of K''", "Section III-A's shapes", "the mask of M^r and the neighbourhoods N_i^r are both read from the "
     "graph distances", _T + "test_local_shapes_fill_M_r"),
    ("setup:r-diameter-centralized", "r = diameter of the (connected) graph", "mask(diameter) is all ones by the "
     "definition of the diameter", _T + "test_mask_at_the_diameter_is_full"),
    ("lem:gradient_approximation", "(a) with C(z, z') = C ||z + z'|| ||z - z'|| and the ED fit's (C, rho)", "the fit's C is the largest ratio eps_i(kappa) "
     "it is fitted to: Cauchy-Schwarz on eps's own definition", _T + "test_gradient_approximation_a_on_its_fit"),
    ("lem:gradient_approximation", "(b) at kappa = r = diameter", "the localized evaluation is the exact one there",
     _T + "test_localized_gradient_exact_at_the_diameter"),
    ("setup:simulation", "'kappa maximal: the gradient approximation is accurate'", "as the previous: the localized "
     "gradient at kappa = diameter is the exact one", _T + "test_localized_gradient_exact_at_the_diameter"),
    ("setup:simulation", "'r maximal: no gradient truncation'", "P_{M^diameter} is the identity mask",
     _T + "test_projection_at_the_diameter_is_the_identity"),
    ("alg:main", "Jacobi update (every agent uses hat h_i at K(t-1)), kappa = diameter", "Algorithm 1 with exact truncated Q functions is projected gradient "
     "descent by construction", _T + "test_algorithm_at_the_diameter_is_projected_gradient_descent"),
    ("condition:stepsizecondition", "fifth term with corollary: large enough kappa's discriminant", "the term is "
     "a root of the quadratic it is evaluated at", _T + "test_fifth_term_is_a_root"),
    ("corollary: large enough kappa", "open range (0, root)", "the sign of a quadratic between its roots",
     _T + "test_cubic_negative_below_its_root"),
    ("condition:kappa low limit", "equivalent to varpi_0 > 0 with varpi_0 = ||g||^2 - f_1^1 rho^{kappa+1}",
     "kappa set to the limit + 1e-6 solves the limit's own inequality", _T + "test_kappa_limit_solves_its_inequality"),
    ("equ:error between C(K) and C(K'')", "derived here: varpi_0 = ||g||^2 - f_1^1 rho^{kappa+1}", "two library formulas of the same "
     "polynomial", _T + "test_derived_cubic_is_the_sum_of_the_corollaries"),
    ("equ:difference between K'' and K'", "the sum over i read as stacking the agents' block rows", "(K - eta h) - "
     "(K - eta P grad C) = eta (P grad C - h) up to rounding", _T + "test_stacked_difference"),
    ("appen:defin:spatially exponential decaying (SED)", "as printed (spectral norms of the blocks), applied to grad C(K)", "the fitted c is the "
     "frontier max ||[X]_ij|| gamma^-dist by definition", _T + "test_sed_fit_is_its_frontier"),
    ("def: Exponential Decay Property", "C(z, z') = C ||z + z'|| ||z - z'||", "a fit of the measured eps_i(kappa) "
     "always exists on a finite graph (the decay module against itself)", _T + "test_ed_fit_exists"),
    ("theorem:main theorem", "the bounds built on the ED constants (K2_stabilizing, kappa lower limit, M1F1, M2F2, gap "
     "bound) with the K(0) fit",
     "both sides are bounds.uniform at different points", _T + "test_bounds_at_K0_against_the_sample_maximum"),
)

#: label -> the label whose entry checks it (an equation inside that statement).
ALIASES = {"appen:equ: C(K'')-C(K')": "corollary:diff between C(K'') and C(K')"}


@lru_cache(maxsize=1)
def _all() -> tuple[Entry, ...]:
    out: list[Entry] = []
    for name in MODULES:
        try:
            mod = importlib.import_module(f"{__package__}.checks.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__package__}.checks.{name}":
                continue
            raise
        out.extend(mod.entries())
    keys = [e.key for e in out]
    dup = {k for k in keys if keys.count(k) > 1}
    if dup:
        raise RuntimeError(f"duplicate registry entries: {sorted(dup)}")
    return tuple(out)


def entries() -> list[Entry]:
    """Every registered entry."""
    return list(_all())


def by_label(label: str) -> list[Entry]:
    """The entries (one per reading) of one label or slug (an alias: those of the label it points to)."""
    label = ALIASES.get(label, label)
    return [e for e in _all() if e.label == label]


def covered_labels() -> set[str]:
    """Labels with an entry, a check in the test suite (:data:`IN_TESTS`) or an alias."""
    return {e.label for e in _all()} | {t[0] for t in IN_TESTS} | set(ALIASES)


__all__ = ["entries", "by_label", "covered_labels", "MODULES", "IN_TESTS", "ALIASES"]
