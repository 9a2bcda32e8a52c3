"""Identities of the library with itself, moved off the verification sheet (issue 22).

Each of these checks compares two sides computed by one code path (the projection is a mask, the
localized gradient at kappa = diameter *is* the exact one, a root of a quadratic makes it zero): they
test the library, not the paper, so they live here (``proofs_check.registry.IN_TESTS`` lists them with
the reason, and the sheet prints that list).  Each test runs the check function the sheet used on the
same kind of instances and asserts it holds."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from proofs_check import registry
from proofs_check.checks import ed, sed_checks, simulation, smoothness, structure, theorem
from proofs_check.checks.theorem import Numbers
from proofs_check.instances import cases, paper_cases

SMALL = paper_cases(sizes="small")
FAST = settings(max_examples=8, derandomize=True, database=None, deadline=None)


def _holds(fn, instances):
    for c in instances:
        d = fn(c)
        assert d.value is True, (getattr(c, "name", c), d.detail, d.reason)


def test_every_moved_entry_names_a_test_here():
    names = {n for n in globals() if n.startswith("test_")}
    for label, reading, why, test in registry.IN_TESTS:
        assert test.startswith("tests/test_proofs_identities.py::") and test.split("::")[1] in names, test
        assert why, label
    have = {e.key for e in registry.entries()}
    assert not any(f"{lab} [{rd}]" in have for lab, rd, _, _ in registry.IN_TESTS)


def test_projection_is_a_mask():
    _holds(structure.IDENTITIES["kprime"], paper_cases())


def test_local_shapes_fill_M_r():
    _holds(structure.IDENTITIES["shapes_local"], paper_cases())


def test_mask_at_the_diameter_is_full():
    _holds(structure.IDENTITIES["centralized"], paper_cases())


def test_gradient_approximation_a_on_its_fit():
    _holds(ed.IDENTITIES["grad_a"], SMALL)


def test_localized_gradient_exact_at_the_diameter():
    _holds(ed.IDENTITIES["grad_exact"], SMALL)
    _holds(simulation.IDENTITIES["kappa_max_exact"], SMALL)


def test_projection_at_the_diameter_is_the_identity():
    _holds(simulation.IDENTITIES["r_max_exact"], paper_cases())


def test_algorithm_at_the_diameter_is_projected_gradient_descent():
    _holds(simulation.IDENTITIES["alg_equals_pgd"], SMALL)


_W = st.builds(lambda w0, w1, w2: Numbers(w0=w0, w1=w1, w2=w2), st.floats(1e-3, 10.0), st.floats(-10.0, 10.0),
               st.floats(-10.0, -1e-3))


@FAST
@given(_W)
def test_fifth_term_is_a_root(v):
    assert theorem.IDENTITIES["fifth_derived"](v).value is True


@FAST
@given(_W)
def test_cubic_negative_below_its_root(v):
    assert theorem.IDENTITIES["open_range"](v).value is True


@FAST
@given(st.builds(lambda g, f1, rho, d: Numbers(g=g, f1=f1, rho=rho, d=d), st.floats(0.05, 20.0), st.floats(1.0, 1e4),
                 st.floats(0.05, 0.95), st.floats(1.0, 50.0)))
def test_kappa_limit_solves_its_inequality(v):
    assert theorem.IDENTITIES["kappa_squared"](v).value is True


@FAST
@given(st.builds(lambda g, L, eta, p, f1, f2, f3: Numbers(g=g, L=L, eta=eta, rho_k=p, f1=f1, f2=f2, f3=f3),
                 st.floats(0.01, 10.0), st.floats(0.01, 100.0), st.floats(1e-4, 0.02), st.floats(0.0, 0.9),
                 st.floats(0.0, 5.0), st.floats(0.0, 5.0), st.floats(0.0, 5.0)))
def test_derived_cubic_is_the_sum_of_the_corollaries(v):
    assert theorem.IDENTITIES["derived_cubic"](v).value is True


def test_stacked_difference():
    _holds(smoothness.IDENTITIES["diff_stacked"], SMALL)


def test_sed_fit_is_its_frontier():
    _holds(sed_checks.IDENTITIES["sed_def"], paper_cases())


def test_ed_fit_exists():
    _holds(ed.IDENTITIES["ed_normalized"], SMALL)


@FAST
@given(cases(max_agents=3, max_block_dim=1))
def test_localized_gradient_exact_at_the_diameter_generated(c):
    assert ed.IDENTITIES["grad_exact"](c).value is True


@pytest.mark.slow
def test_bounds_at_K0_against_the_sample_maximum():
    """The bounds built on the K(0) fit of the ED constants against the sample maximum (both bounds.uniform):
    on the paper systems with random points of S the K(0) fit is not the more pessimistic one for some bound,
    which is why the sheet labels those bounds conditional on the sample (finding uniform-at-K0)."""
    from proofs_check.checks import uniform

    ds = [uniform.IDENTITIES["built_on_K0_no_better"](c) for c in uniform.uniform_random_cases()]
    assert all(d.value is not None for d in ds)
    assert any(d.value is False for d in ds)
