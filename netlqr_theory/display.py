"""Short printed forms of result objects: arrays by shape, long lists by length.

A result object of the library prints as a one-screen summary (``repr``), never
as the dump of its arrays: :func:`summary_repr` shows each field, with an array
as ``<array 121x121 float64>``, a sequence longer than 6 items by its length and
its first items, a float to 6 significant digits.  Result classes use it as
their ``__repr__``.

>>> from dataclasses import dataclass
>>> import numpy as np
>>> @dataclass
... class Result:
...     cost: float
...     K: np.ndarray
...     trace: list
...     __repr__ = summary_repr
>>> Result(1.23456789, np.zeros((3, 4)), list(range(10)))
Result(cost=1.23457, K=<array 3x4 float64>, trace=<list of 10: [0, 1, 2, ...]>)
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

__all__ = ["short", "summary_repr"]

#: Sequences up to this length print whole.
MAX_ITEMS = 6


def short(v: Any, depth: int = 0) -> str:
    """The short form of one value (see the module docstring)."""
    if isinstance(v, np.ndarray):
        if v.size <= MAX_ITEMS and v.ndim <= 1:
            return np.array2string(v, precision=6, separator=", ")
        return f"<array {'x'.join(map(str, v.shape)) or 'scalar'} {v.dtype}>"
    if hasattr(v, "toarray") and hasattr(v, "shape") and hasattr(v, "nnz"):          # a sparse matrix
        return f"<sparse {'x'.join(map(str, v.shape))}, {v.nnz} non-zeros>"
    if isinstance(v, (bool, np.bool_)) or v is None:
        return repr(v if v is None else bool(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return f"{x:.6g}" if math.isfinite(x) else repr(x)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, str):
        return repr(v) if len(v) <= 60 else repr(v[:57] + "...")
    if isinstance(v, (list, tuple)):
        if len(v) <= MAX_ITEMS and depth < 2:
            inner = ", ".join(short(x, depth + 1) for x in v)
            return f"[{inner}]" if isinstance(v, list) else f"({inner}{',' if len(v) == 1 else ''})"
        head = ", ".join(short(x, depth + 1) for x in v[:3])
        return f"<{type(v).__name__} of {len(v)}: [{head}, ...]>"
    if isinstance(v, dict):
        if len(v) <= MAX_ITEMS and depth < 2:
            return "{" + ", ".join(f"{k!r}: {short(x, depth + 1)}" for k, x in v.items()) + "}"
        return f"<dict of {len(v)} keys: {', '.join(map(str, list(v)[:4]))}, ...>"
    if depth >= 1:
        return f"<{type(v).__name__}>"
    text = repr(v)
    return text if len(text) <= 80 else f"<{type(v).__name__}>"


def summary_repr(self: Any) -> str:
    """``ClassName(field=short value, ...)`` over the dataclass fields shown in ``repr`` (else ``__dict__``)."""
    if dataclasses.is_dataclass(self):
        items = [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self) if f.repr]
    else:
        items = [(k, v) for k, v in vars(self).items() if not k.startswith("_")]
    return f"{type(self).__name__}(" + ", ".join(f"{k}={short(v, 1) if not isinstance(v, (np.ndarray, list, tuple, dict)) else short(v)}" for k, v in items) + ")"
