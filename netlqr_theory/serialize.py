"""One conversion of results to plain JSON data.

:func:`jsonable` turns numpy scalars and arrays, tuples, dataclass-like result
objects with ``to_dict()`` and non-finite floats into data that ``json.dumps``
writes without loss of meaning: ``inf``, ``-inf`` and ``nan`` become the strings
``"inf"``, ``"-inf"`` and ``"nan"`` (JSON has no such numbers), dictionary keys
become strings.

Where a field's note already says why a number is missing (the bounds section's
``put``, the brackets of :mod:`netlqr_theory.structured`), ``nonfinite="null"``
writes non-finite floats as ``None`` (JSON ``null``) instead.

>>> import numpy as np
>>> jsonable({"a": np.float64(1.5), "b": np.arange(2), 3: float("inf"), "c": (np.bool_(True),)})
{'a': 1.5, 'b': [0, 1], '3': 'inf', 'c': [True]}
>>> jsonable([np.float64("nan"), -float("inf"), 2], nonfinite="null")
[None, None, 2]
"""
from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from .errors import InputError

__all__ = ["jsonable", "json_number", "dumps"]


def jsonable(obj: Any, *, nonfinite: str = "string") -> Any:
    """``obj`` as plain JSON data (see the module docstring); ``nonfinite`` is ``"string"``
    (``"inf"``, ``"-inf"``, ``"nan"``) or ``"null"`` (``None``)."""
    if nonfinite not in ("string", "null"):
        raise InputError(f"nonfinite must be 'string' or 'null', got {nonfinite!r}", culprit="nonfinite")
    if isinstance(obj, dict):
        return {str(k): jsonable(v, nonfinite=nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, nonfinite=nonfinite) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), nonfinite=nonfinite)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        obj = float(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        if nonfinite == "null":
            return None
        return "inf" if obj > 0 else ("-inf" if obj < 0 else "nan")
    to_dict = getattr(obj, "to_dict", None)
    if callable(to_dict) and not isinstance(obj, type):
        return jsonable(to_dict(), nonfinite=nonfinite)
    return obj


def json_number(x: Any) -> float | None:
    """A real number as JSON: ``float(x)``, or ``None`` when ``x`` is ``None`` or not finite (the
    scalar case of ``jsonable(float(x), nonfinite="null")``, always a ``float``).

    >>> json_number(np.int64(3)), json_number(float("inf")), json_number(None)
    (3.0, None, None)
    """
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def dumps(obj: Any, *, indent: int | None = 2) -> str:
    """``json.dumps(jsonable(obj))`` (strict: no NaN literals)."""
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False)
