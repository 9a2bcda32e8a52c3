"""The options of the one validator family (validate) and the one serializer (serialize) change what they say."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from netlqr_theory.errors import InputError
from netlqr_theory.serialize import jsonable
from netlqr_theory.validate import check_int, check_range, check_real


def test_accept_strings_takes_text_only_when_asked():
    with pytest.raises(InputError, match="--T must be an integer, got '12'"):
        check_int("12", "--T")
    assert check_int(" +12 ", "--T", accept_strings=True) == 12
    for bad in ("1e3", "12x", "1" * 13, "١٢"):                # not a short ASCII decimal integer
        with pytest.raises(InputError) as exc:
            check_int(bad, "--T", accept_strings=True)
        assert exc.value.culprit == "--T"
    with pytest.raises(InputError, match="must be a finite real number"):
        check_real("0.5", "--eta")
    assert check_real("0.5", "--eta", accept_strings=True) == 0.5
    for bad in ("nan", "inf", "x"):
        with pytest.raises(InputError):
            check_real(bad, "--eta", accept_strings=True)


def test_one_sided_and_open_ranges_read_as_inequalities():
    with pytest.raises(InputError, match=r"C must be >= 0, got -1"):
        check_real(-1.0, "C", minimum=0.0)
    with pytest.raises(InputError, match=r"x must be < 2, got 2"):
        check_real(2, "x", maximum=2.0, open_interval=True)
    with pytest.raises(InputError, match=r"rho must lie in \(0, 1\), got 1"):
        check_real(1.0, "rho", minimum=0.0, maximum=1.0, open_interval=True)


def test_check_range_is_an_int_or_inf():
    assert check_range(np.int64(3), "r") == 3 and type(check_range(3.0, "r")) is int
    assert check_range(math.inf, "kappa") == math.inf
    for bad in (-1, 0.5, -math.inf, math.nan, True, "2"):
        with pytest.raises(InputError):
            check_range(bad, "r")


def test_nonfinite_null_writes_null_and_default_writes_strings():
    data = {"a": [np.float64(np.inf), -math.inf, math.nan, 1.5, np.int32(2)], "b": np.array([np.nan])}
    assert jsonable(data) == {"a": ["inf", "-inf", "nan", 1.5, 2], "b": ["nan"]}
    null = jsonable(data, nonfinite="null")
    assert null == {"a": [None, None, None, 1.5, 2], "b": [None]}
    json.dumps(null, allow_nan=False)
    with pytest.raises(InputError):
        jsonable(1.0, nonfinite="zero")


def test_sdp_memory_limit_from_the_environment_is_checked(monkeypatch):
    from netlqr_theory.sdp.routes import default_memory_limit_mb
    monkeypatch.setenv("NETLQR_SDP_MEMORY_MB", "512")
    assert default_memory_limit_mb() == 512.0
    for bad in ("nan", "-3", "abc"):
        monkeypatch.setenv("NETLQR_SDP_MEMORY_MB", bad)
        with pytest.raises(InputError) as exc:
            default_memory_limit_mb()
        assert exc.value.culprit == "NETLQR_SDP_MEMORY_MB"
