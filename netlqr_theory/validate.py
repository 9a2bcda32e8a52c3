"""One family of validators for the scalars users give (ranges, step sizes, counts, choices).

Every public entry point that takes a scalar from a user (the command line, a
spec file, the Python API) checks it with one of these, so the same mistake
gets the same message everywhere.  Each raises
:class:`~netlqr_theory.errors.InputError` naming the culprit, and returns the
value in its canonical type (``int`` for counts and ranges, ``float`` for real
numbers).  Booleans are never numbers here (``True`` is not ``1``).

Strings are numbers only where a caller asks (``accept_strings=True``, for
values that arrive as text from the command line or a settings dictionary):
:func:`check_int` then takes a decimal integer of at most 12 ASCII characters
(``"7"``, ``" +3 "``), :func:`check_real` any string ``float()`` reads.

The ranges ``r`` and ``kappa`` are integers everywhere a user gives them (checked
with :func:`check_int`, ``minimum=0``).  A few internal modules also take the
float ``math.inf`` for "no limit" (full communication range, every distance):
:func:`check_range` is the one check of that convention (a non-negative ``int``,
or ``math.inf``).  The command line and the spec files never give ``inf``; an
integer range at least the graph's largest distance acts as the full range.

>>> check_int(3, "kappa", minimum=0)
3
>>> check_real("1e-3", "eta", positive=True)
Traceback (most recent call last):
...
netlqr_theory.errors.InputError: eta must be a finite real number, got '1e-3'
>>> check_real(0.5, "rho", minimum=0, maximum=1, open_interval=True)
0.5
>>> check_real(-1, "C", minimum=0)
Traceback (most recent call last):
...
netlqr_theory.errors.InputError: C must be >= 0, got -1
>>> check_int("12", "--T", minimum=1, accept_strings=True)
12
>>> check_range(2.0, "r"), check_range(float("inf"), "kappa")
(2, inf)
>>> check_choice("walks", "ed_constants", ("auto", "table", "walks"))
'walks'
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any, Mapping, Sequence

from .errors import InputError

__all__ = ["check_int", "check_real", "check_range", "check_choice", "options_of"]


def check_int(value: Any, name: str, *, minimum: int | None = None, maximum: int | None = None,
              culprit: str | None = None, accept_strings: bool = False) -> int:
    """``value`` as an ``int`` if it is an integer (``int`` or a numpy integer, or a float with an
    integral value; a decimal digit string if ``accept_strings``) within ``[minimum, maximum]``;
    else :class:`InputError`."""
    culprit = culprit or name
    if accept_strings and isinstance(value, str):
        text = value.strip()
        if text.isascii() and text.lstrip("+-").isdigit() and len(text) <= 12:
            value = int(text)
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok and isinstance(value, float) and math.isfinite(value) and value == int(value):
        ok, value = True, int(value)
    if not ok:
        raise InputError(f"{name} must be an integer, got {value!r}", culprit=culprit)
    value = int(value)
    if minimum is not None and value < minimum:
        raise InputError(f"{name} must be at least {minimum}, got {value}", culprit=culprit)
    if maximum is not None and value > maximum:
        raise InputError(f"{name} must be at most {maximum}, got {value}", culprit=culprit)
    return value


def check_real(value: Any, name: str, *, positive: bool = False, minimum: float | None = None,
               maximum: float | None = None, open_interval: bool = False, culprit: str | None = None,
               accept_strings: bool = False) -> float:
    """``value`` as a finite ``float`` (``int``, ``float`` or a numpy real; a string only if
    ``accept_strings``; never a boolean), ``> 0`` if ``positive``, within ``[minimum, maximum]``
    (open ends if ``open_interval``)."""
    culprit = culprit or name
    if accept_strings and isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a finite real number, got {value!r}", culprit=culprit)
    try:
        x = float(value)
    except OverflowError:
        raise InputError(f"{name} must be a finite real number, got an integer of {len(str(value))} digits",
                         culprit=culprit) from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be a finite real number, got {x!r}", culprit=culprit)
    if positive and not x > 0:
        raise InputError(f"{name} must be positive, got {x:g}", culprit=culprit)
    lo_bad = minimum is not None and (x <= minimum if open_interval else x < minimum)
    hi_bad = maximum is not None and (x >= maximum if open_interval else x > maximum)
    if (lo_bad or hi_bad) and (minimum is None or maximum is None):       # one-sided: "C must be >= 0"
        op = (">" if minimum is not None else "<") + ("" if open_interval else "=")
        raise InputError(f"{name} must be {op} {minimum if minimum is not None else maximum:g}, got {x:g}",
                         culprit=culprit)
    if lo_bad or hi_bad:
        lb = "(" if open_interval else "["
        rb = ")" if open_interval else "]"
        lo = "-inf" if minimum is None else f"{minimum:g}"
        hi = "inf" if maximum is None else f"{maximum:g}"
        raise InputError(f"{name} must lie in {lb}{lo}, {hi}{rb}, got {x:g}", culprit=culprit)
    return x


def check_range(value: Any, name: str, *, culprit: str | None = None, accept_strings: bool = False) -> int | float:
    """A range (``r``, ``kappa``): a non-negative ``int`` (:func:`check_int`), or ``math.inf`` meaning
    "no limit" (the convention of the module docstring); else :class:`InputError`."""
    if isinstance(value, (float, numbers.Real)) and not isinstance(value, (bool, numbers.Integral)) \
            and float(value) == math.inf:
        return math.inf
    return check_int(value, name, minimum=0, culprit=culprit, accept_strings=accept_strings)


def check_choice(value: Any, name: str, choices: Sequence[str], *, culprit: str | None = None) -> str:
    """``value`` if it is one of ``choices`` (strings), else :class:`InputError` listing them."""
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"{name} must be one of {', '.join(choices)}; got {value!r}", culprit=culprit or name)
    return value


def options_of(cls: type, given: Any = None, fields: Mapping[str, Any] | None = None) -> Any:
    """The options object of a function that takes it whole or field by field: ``given`` (an instance of
    the frozen dataclass ``cls``; default ``cls()``) with the ``fields`` named replaced (validated again
    by ``cls``).

    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Opts:
    ...     tol: float = 1e-6
    ...     steps: int = 10
    >>> options_of(Opts, None, {"steps": 3}), options_of(Opts, Opts(tol=0.1), {})
    (Opts(tol=1e-06, steps=3), Opts(tol=0.1, steps=10))

    Raises
    ------
    TypeError
        For a field ``cls`` does not have (as for any unknown keyword argument), or a ``given`` that is
        not a ``cls``.
    """
    fields = dict(fields or {})
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(fields) - names)
    if unknown:
        raise TypeError(f"unexpected option(s) {', '.join(unknown)}: {cls.__name__} has {', '.join(sorted(names))}")
    if given is None:
        return cls(**fields)
    if not isinstance(given, cls):
        raise TypeError(f"expected a {cls.__name__}, got {type(given).__name__}")
    return dataclasses.replace(given, **fields) if fields else given
