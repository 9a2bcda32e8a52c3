"""proofs_check.check_claim: the sheet's harness on a user's own claims (issue 22). The harness itself is
under test: claims that cannot fail must say so, true claims hold with a killed mutant, false claims are
violated with the counterexample."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from netlqr_theory.errors import InputError
from proofs_check import check_claim

# well-scaled square matrices (entries k/10, |k| <= 100): floating-point underflow is not the claim's business
MATRICES = st.integers(1, 4).flatmap(lambda n: hnp.arrays(float, (n, n), elements=st.integers(-100, 100).map(
    lambda k: k / 10)))


def _rho(M: np.ndarray) -> float:
    return float(np.abs(np.linalg.eigvals(M)).max())


@pytest.mark.parametrize("lhs,rhs,instances", [
    (lambda x: 0.0, lambda x: 1.0, [0.0, 1.0, 2.0]),
    (lambda x: abs(x - x), lambda x: 0.0, st.floats(-1e6, 1e6)),
    (lambda x: x, lambda x: x + 1e6, st.floats(-1e3, 1e3)),
])
def test_claims_that_cannot_fail_say_so(lhs, rhs, instances):
    res = check_claim(lhs, rhs, instances, budget=30)
    assert res.verdict == "inconclusive" and res.reason.startswith("cannot fail"), res.reason
    assert res.mutants and all(m["kind"] == "statement" and m["verdict"] == "holds" for m in res.mutants)


def test_spectral_radius_below_the_frobenius_norm_holds_with_a_killed_mutant():
    res = check_claim(_rho, lambda M: float(np.linalg.norm(M)), MATRICES, budget=60)
    assert res.verdict == "holds", res.reason
    killed = [m for m in res.mutants if m["verdict"] == "violated"]
    assert killed and killed[0]["description"].startswith("rhs x 1/2")
    # the mutant was killed on an instance where rho(M) > ||M||_F / 2, e.g. a 1 x 1 or a diagonal matrix
    assert res.evidence["instances_with_hypotheses"] >= 30


@pytest.mark.parametrize("elements", [st.floats(-5, 5), st.floats(-1e6, 1e6),
                                      st.floats(allow_nan=False, allow_infinity=False)])
def test_a_true_claim_holds_over_raw_float_matrices(elements):
    """Hypothesis's float strategies draw subnormal and huge numbers, where numpy's Frobenius norm of a
    matrix of 2.5e-237 entries underflows to 0 < rho: such instances are degenerate for floating point
    (outside SAFE_RANGE), never counterexamples of the true claim."""
    mats = hnp.arrays(np.float64, st.sampled_from([(2, 2), (3, 3)]), elements=elements)
    res = check_claim(_rho, lambda M: float(np.linalg.norm(M, "fro")), mats, budget=150)
    assert res.verdict == "holds", res.reason


def test_an_instance_outside_the_safe_range_is_degenerate_not_a_counterexample():
    tiny = np.full((3, 3), 2.5e-237)
    assert np.linalg.norm(tiny) == 0.0 < _rho(tiny)          # the computed claim fails here
    res = check_claim(_rho, lambda M: float(np.linalg.norm(M)), [tiny])
    assert res.verdict == "vacuous", res.reason
    assert "1.5e-154" in str(res.evidence)


def test_a_false_claim_is_violated_with_its_counterexample():
    """||M||_2 <= rho(M) fails on any non-normal matrix; hypothesis shrinks to a small one."""
    res = check_claim(lambda M: float(np.linalg.norm(M, 2)), _rho, MATRICES, budget=60)
    assert res.verdict == "violated" and res.reason.startswith("violated")
    M = np.asarray(res.counterexample, float)
    assert np.linalg.norm(M, 2) > _rho(M) * (1 + 1e-6)


def test_explicit_instances_user_mutants_and_relations():
    xs = [0.5, 1.0, 3.0]
    res = check_claim(lambda x: x * x, lambda x: x * x + 1.0, xs,
                      mutants=[("x^2 + 1 replaced by x^2", lambda x: x * x, lambda x: x * x - 0.5)])
    assert res.verdict == "holds" and res.mutants[0]["verdict"] == "violated"
    ge = check_claim(lambda x: 2 * x, lambda x: x, xs, relation=">=")
    # 2x >= 2x still holds (rhs x 2 survives); 2x >= 10x fails at x > 0 (rhs x 10 is killed)
    assert ge.verdict == "holds" and [m["verdict"] for m in ge.mutants] == ["holds", "violated"]
    eq = check_claim(lambda x: (x + 1) ** 2, lambda x: x * x + 2 * x + 1, xs, relation="==")
    assert eq.verdict == "holds" and eq.mutants[0]["description"].startswith("rhs x 1.5")
    d = eq.to_dict()
    assert d["verdict"] == "holds" and isinstance(d["mutants"], list)


def test_certified_enclosures():
    import flint

    res = check_claim(lambda x: flint.arb(x) ** 2, lambda x: flint.arb(x) ** 2 + 1, [0.5, 2.0])
    assert res.verdict == "holds"
    # overlapping enclosures are undecided, never "holds"
    und = check_claim(lambda x: (x - 1e-3, x + 1e-3), lambda x: (x, x), [1.0])
    assert und.verdict == "inconclusive" and "overlap" in str(und.evidence)


@pytest.mark.parametrize("kwargs,culprit", [
    ({"relation": "=<"}, "relation"), ({"budget": -1}, "budget"), ({"mutants": [("only a name",)]}, "mutants"),
])
def test_bad_arguments_name_the_culprit(kwargs, culprit):
    with pytest.raises(InputError) as err:
        check_claim(lambda x: 0.0, lambda x: 1.0, [1.0], **kwargs)
    assert err.value.culprit == culprit
