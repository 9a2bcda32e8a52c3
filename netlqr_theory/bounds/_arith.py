"""Two number systems for one set of formulas: floats and certified balls.

Every formula of :mod:`netlqr_theory.bounds.constants` is written once, in
terms of ``+ - * /`` and the two functions ``ops.sqrt`` and ``ops.log``.
Evaluated with :data:`FLOAT` on ``numpy.float64`` inputs it gives the
floating-point estimate (division by zero gives ``inf``, the square root of a
negative number ``nan``); evaluated with :data:`BALL` on ``flint.arb`` balls
it gives a rigorous enclosure (a ball that provably contains the exact value
of the formula at every point of the input balls).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np


@dataclass(frozen=True)
class _Ops:
    name: str
    sqrt: Callable[[Any], Any]
    log: Callable[[Any], Any]


FLOAT = _Ops("float", np.sqrt, np.log)


def _ball_sqrt(x: Any) -> Any:
    return x.sqrt()


def _ball_log(x: Any) -> Any:
    return x.log()


BALL = _Ops("ball", _ball_sqrt, _ball_log)


def ball_from_interval(lo: float, hi: float) -> Any:
    """The arb ball containing ``[lo, hi]`` (``None`` if an end is not finite)."""
    from flint import arb

    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        return None
    return arb(lo).union(arb(hi))


def ball_from_float(x: float) -> Any:
    """The exact float ``x`` as a zero-radius ball (``None`` if not finite)."""
    from flint import arb

    x = float(x)
    return arb(x) if math.isfinite(x) else None


def interval_of_ball(x: Any) -> tuple[float, float] | None:
    """Outward-rounded float ends ``[lo, hi]`` of a ball, or ``None`` if it is not finite."""
    from flint import arb

    if x is None or not x.is_finite():
        return None
    lo = float(x.lower())
    hi = float(x.upper())
    for _ in range(8):
        if arb(lo) <= x:
            break
        lo = float(np.nextafter(lo, -np.inf))
    for _ in range(8):
        if arb(hi) >= x:
            break
        hi = float(np.nextafter(hi, np.inf))
    if not (arb(lo) <= x and arb(hi) >= x):  # pragma: no cover - defensive
        return None
    return lo, hi


def enclosure_of_ball(x: Any, estimate: float, *, method: str = "", note: str | None = None) -> Any:
    """The :class:`~netlqr_theory.certify.enclosure.Enclosure` of a ball around the float ``estimate``
    (outward-rounded ends; uncertified when the ball is ``None`` or not finite): where a ball's
    interval becomes a certified number."""
    from ..certify.enclosure import Enclosure

    iv = interval_of_ball(x)
    if iv is None:
        return Enclosure.uncertified(estimate, method, note)
    return Enclosure.from_bounds(iv[0], iv[1], estimate=estimate, method=method, note=note)


__all__ = ["FLOAT", "BALL", "ball_from_interval", "ball_from_float", "interval_of_ball", "enclosure_of_ball"]
