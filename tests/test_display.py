"""Result objects print short summaries (netlqr_theory.display.summary_repr), never array dumps.

On a 50-agent system (d = 50, matrices 50 x 50) every result object of bounds, certify, sdp and
structured prints in at most MAX_REPR characters, and no repr contains the text numpy prints for an
array (``array(`` or a bracketed row of numbers).
"""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from netlqr_theory import bounds, certify
from netlqr_theory.examples import paper_system
from netlqr_theory.sdp import sdp_controller
from netlqr_theory.sdp.dual import optimal_cost_lower_bound
from netlqr_theory.structured import projected_gradient_descent, structured_bracket

MAX_REPR = 700
ARRAY_DUMP = re.compile(r"array\(|\[\s*-?\d+\.\d*(e[-+]\d+)?\s+-?\d")


@pytest.fixture(scope="module")
def results():
    s = paper_system("line", n=50)
    F = s.A - s.B @ s.K0
    tc = bounds.theorem_constants(s, r=1, kappa=1, certify=False)
    small = paper_system("line", n=4)
    sdp = sdp_controller(small, time_limit=30)
    big = np.arange(2500.0).reshape(50, 50)
    out = {
        "TheoremConstants": tc,
        "StepSize": tc.step_size["derived"],
        "Primitives": tc.primitives,
        "EDConstants": tc.ed,
        "HessianNorm": bounds.restricted_hessian_norm(s, s.K0, r=1, max_products=5),
        "CertifiedEvaluation": certify.certified_evaluation(s, s.K0),
        "StabilityCertificate": certify.certify_stability(F),
        "MatrixEnclosure": certify.lyapunov_enclosure(F, np.eye(s.d)),
        "BlockPartition": s.partition,
        "DescentResult": projected_gradient_descent(s, s.K0, 1, max_iter=2),
        # the SDP of a small system, with its arrays replaced by 50 x 50 ones (the printed form is the test)
        "SdpResult": dataclasses.replace(sdp, K=big) if sdp.K is not None else sdp,
        "DualBound": optimal_cost_lower_bound(s, certify=False),
        "StructuredBracket": structured_bracket(small, 1, sdp=False),
    }
    return out


@pytest.mark.parametrize("name", ["TheoremConstants", "StepSize", "Primitives", "EDConstants", "HessianNorm",
                                  "CertifiedEvaluation", "StabilityCertificate", "MatrixEnclosure",
                                  "BlockPartition", "DescentResult", "SdpResult", "DualBound",
                                  "StructuredBracket"])
def test_result_reprs_are_short_summaries(results, name):
    obj = results[name]
    assert type(obj).__name__ == name
    text = repr(obj)
    assert text.startswith(name + "(")
    assert len(text) <= MAX_REPR, f"{name}: {len(text)} characters: {text[:200]}..."
    assert not ARRAY_DUMP.search(text), text
    assert "\n" not in text


def test_summary_repr_shows_arrays_by_shape(results):
    assert "<array 50x50 float64>" in repr(results["MatrixEnclosure"])
