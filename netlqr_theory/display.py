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

__all__ = ["short", "summary_repr", "certified_digits", "format_number", "format_certified"]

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


# ------------------------------------------------------------------ numbers with their enclosures
#: Most significant digits a printed number carries.
MAX_DIGITS = 6
#: Significant digits of a number printed without an enclosure (floating point, uncertified).
FLOAT_DIGITS = 3


def _sig(x: float, digits: int) -> str:
    """``x`` to ``digits`` significant digits, in ``%g`` style with a short exponent (``1.2e-7``)."""
    t = f"{x:.{digits}g}"
    if "e" in t:
        m, e = t.split("e")
        t = f"{m}e{int(e)}"
    return t


def certified_digits(lo: float, hi: float, *, max_digits: int = MAX_DIGITS) -> str | None:
    """The decimal with the most significant digits (at most ``max_digits``) whose every digit the
    enclosure ``[lo, hi]`` certifies: the printed ``p`` with unit ``u`` in its last digit satisfies
    ``p - u/2 <= lo`` and ``hi <= p + u/2`` (every number of the enclosure rounds to ``p``); ``None``
    when not even one digit is certified.  The test is exact decimal arithmetic on the endpoints as
    they print (their shortest round-trip decimals, ``repr``), so ``[62.55, 62.65]`` certifies ``62.6``.

    >>> certified_digits(62.55, 62.65), certified_digits(62.5, 62.7), certified_digits(0.5, 2.5)
    ('62.6', '63', None)
    >>> certified_digits(133.02, 133.021), certified_digits(-1.2345e-7, -1.2344e-7)
    ('133.02', '-1.234e-7')
    """
    from decimal import Decimal

    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        return None
    L, H = Decimal(repr(float(lo))), Decimal(repr(float(hi)))
    mid = (L + H) / 2
    if mid == 0:
        return "0" if L == H else None
    best = None
    for d in range(1, max_digits + 1):
        p = Decimal(_sig(float(mid), d))
        exp = p.adjusted() if p != 0 else Decimal(mid).adjusted()
        u = Decimal(10) ** (exp - d + 1)
        if p - u / 2 <= L and H <= p + u / 2:
            best = p
            digits = d
        elif best is not None:
            break
    if best is None:
        return None
    if L == H:                                    # an exact number: its shortest form up to max_digits
        return _sig(lo, max_digits)
    return _sig(float(best), digits)


def format_number(v: Any, digits: int = FLOAT_DIGITS) -> str:
    """The one printed form of a plain value: ``None`` -> ``"—"``, booleans ``yes``/``no``, integers
    exact, floats to ``digits`` significant digits (default :data:`FLOAT_DIGITS`; ``inf``, ``-inf``,
    ``nan`` spelled out), short lists of numbers in brackets.

    >>> [format_number(x) for x in (None, True, 12, 0.000123456, float("inf"))]
    ['—', 'yes', '12', '0.000123', 'inf']
    >>> format_number([1, 0.5, "x"]), format_number(2 / 3, 10)
    ('[1, 0.5, x]', '0.6666666667')
    """
    if v is None:
        return "\u2014"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if not math.isfinite(x):
            return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
        return "0" if x == 0 else _sig(x, digits)
    if isinstance(v, list) and len(v) <= MAX_ITEMS and all(isinstance(x, (int, float, str)) for x in v):
        return "[" + ", ".join(x if isinstance(x, str) else format_number(x, digits) for x in v) + "]"
    return str(v)


def format_certified(value: Any, enclosure: Any = None, *, exact: bool = False,
                     max_digits: int = MAX_DIGITS) -> tuple[str, bool]:
    """``(text, certified)``: a number printed with the digits its enclosure certifies.

    With an enclosure ``[lo, hi]``, the digits :func:`certified_digits` gives (``certified``
    true); when not even one digit is certified, the enclosure itself ``[lo, hi]`` (3 digits each,
    rounded outward).  ``exact=True`` marks a given or integer value (printed whole, certified).
    Without an enclosure: :func:`format_number` and ``certified`` false (the caller marks it).

    >>> format_certified(62.6, (62.55, 62.65)), format_certified(0.1234, None)
    (('62.6', True), ('0.123', False))
    >>> format_certified(1.0, (0.5, 2.5))
    ('[0.5, 2.5]', True)
    """
    if isinstance(value, (bool, np.bool_)) or value is None or isinstance(value, str):
        return format_number(value), bool(exact)
    if isinstance(value, (int, np.integer)):
        return str(int(value)), True
    if exact:
        return _sig(float(value), 12), True
    if enclosure is not None:
        lo, hi = (float(enclosure[0]), float(enclosure[1]))
        t = certified_digits(lo, hi, max_digits=max_digits)
        if t is not None:
            return t, True
        if math.isfinite(lo) and math.isfinite(hi):
            lo_t = _sig(float(np.nextafter(lo, -np.inf)) if lo != 0 else 0.0, FLOAT_DIGITS)
            hi_t = _sig(float(np.nextafter(hi, np.inf)) if hi != 0 else 0.0, FLOAT_DIGITS)
            return f"[{_down(lo, lo_t)}, {_up(hi, hi_t)}]", True
    return format_number(value), False


def _down(x: float, t: str) -> str:
    """``t`` lowered in its last digit when it rounded above ``x`` (the printed bound stays below)."""
    from decimal import Decimal

    if Decimal(t) <= Decimal(x):
        return t
    return _sig(float(Decimal(t) - _ulp_of(t)), FLOAT_DIGITS)


def _up(x: float, t: str) -> str:
    from decimal import Decimal

    if Decimal(t) >= Decimal(x):
        return t
    return _sig(float(Decimal(t) + _ulp_of(t)), FLOAT_DIGITS)


def _ulp_of(t: str):
    from decimal import Decimal

    d = Decimal(t)
    return Decimal(1).scaleb(d.as_tuple().exponent)
