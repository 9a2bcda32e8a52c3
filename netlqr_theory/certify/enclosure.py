"""Enclosures of real numbers and three-valued comparisons.

An :class:`Enclosure` ``[lo, hi]`` is a claim about an exact real number ``x``
(for example ``C(K)`` for the exact matrices stored in binary64): when
``certified`` is true, ``lo <= x <= hi`` is proven, with ``lo`` and ``hi``
rounded outward.  ``estimate`` is the plain floating-point value, kept for
display; it is not part of the claim.

Comparisons are three-valued, like mpmath's interval comparisons: ``True``
when the relation holds for every number of the enclosure, ``False`` when it
fails for every number, ``None`` (undecided) otherwise.  An enclosure that
could not be certified is ``[-inf, +inf]``, so every comparison on it is
undecided and a failed certification can never turn into a verdict.

Examples
--------
>>> e = Enclosure.from_bounds(0.999, 1.001, estimate=1.0, method="example")
>>> e.lt(2.0), e.lt(1.0), e.gt(2.0)
(True, None, False)
>>> bool(e.contains(1.0)) and e.width > 0
True
>>> Enclosure.undecided(1.0, "ill-conditioned").le(5.0) is None
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Union


_INF = math.inf


def round_up(x: float) -> float:
    """The next binary64 number above ``x`` (an upper bound of any real within half an ulp of ``x``)."""
    return math.nextafter(float(x), _INF)


def round_down(x: float) -> float:
    """The next binary64 number below ``x``."""
    return math.nextafter(float(x), -_INF)


def add_up(a: float, b: float) -> float:
    """An upper bound of the exact ``a + b`` (round-to-nearest, then one ulp up)."""
    return round_up(a + b)


def add_down(a: float, b: float) -> float:
    """A lower bound of the exact ``a + b``."""
    return round_down(a + b)


def mul_up(a: float, b: float) -> float:
    """An upper bound of the exact ``a * b``, including the underflow range."""
    p = a * b
    return round_up(p + math.ulp(0.0)) if p >= 0 else round_up(p)


def mul_down(a: float, b: float) -> float:
    """A lower bound of the exact ``a * b``, including the underflow range."""
    p = a * b
    return round_down(p - math.ulp(0.0)) if p <= 0 else round_down(p)


def div_up(a: float, b: float) -> float:
    """An upper bound of the exact ``a / b`` for ``b > 0``."""
    q = a / b
    return round_up(q + math.ulp(0.0)) if q >= 0 else round_up(q)


def div_down(a: float, b: float) -> float:
    """A lower bound of the exact ``a / b`` for ``b > 0``."""
    q = a / b
    return round_down(q - math.ulp(0.0)) if q <= 0 else round_down(q)


def sqrt_up(a: float) -> float:
    """An upper bound of ``sqrt(a)`` for ``a >= 0`` (``+inf`` stays ``+inf``)."""
    return round_up(math.sqrt(max(a, 0.0))) if a < _INF else _INF


def sqrt_down(a: float) -> float:
    """A lower bound of ``sqrt(a)`` (``0`` for ``a <= 0``)."""
    return max(round_down(math.sqrt(a)), 0.0) if a > 0 else 0.0


Number = Union[float, int, "Enclosure"]


@dataclass(frozen=True)
class Enclosure:
    """A proven interval ``[lo, hi]`` around an exact real number.

    Attributes
    ----------
    lo, hi : float
        Outward-rounded bounds; the exact value lies in ``[lo, hi]`` when
        ``certified``.  ``-inf``/``+inf`` when certification failed.
    estimate : float
        The floating-point value (not part of the claim).
    certified : bool
        Whether ``lo <= x <= hi`` was proven.
    method : str
        How the bounds were obtained (for example ``"fast-residual"``).
    reason : str or None
        Why certification failed (``None`` when certified).
    """

    lo: float
    hi: float
    estimate: float
    certified: bool
    method: str
    reason: str | None = None

    # ------------------------------------------------------------ construction
    @classmethod
    def from_bounds(cls, lo: float, hi: float, *, estimate: float | None = None, method: str = "",
                    reason: str | None = None) -> "Enclosure":
        """A certified enclosure ``[lo, hi]``; falls back to undecided on NaN or ``lo > hi``."""
        lo, hi = float(lo), float(hi)
        est = 0.5 * (lo + hi) if estimate is None else float(estimate)
        if math.isnan(lo) or math.isnan(hi) or lo > hi:
            return cls.undecided(est, f"invalid bounds [{lo!r}, {hi!r}]", method=method)
        return cls(lo, hi, est, True, method, reason)

    @classmethod
    def from_midrad(cls, mid: float, rad: float, *, estimate: float | None = None, method: str = "") -> "Enclosure":
        """The certified enclosure ``[mid - rad, mid + rad]``, rounded outward."""
        return cls.from_bounds(add_down(mid, -rad), add_up(mid, rad),
                               estimate=mid if estimate is None else estimate, method=method)

    @classmethod
    def exact(cls, x: float, method: str = "exact") -> "Enclosure":
        """The point enclosure of a binary64 number."""
        x = float(x)
        return cls(x, x, x, True, method, None)

    @classmethod
    def undecided(cls, estimate: float, reason: str, *, method: str = "") -> "Enclosure":
        """The uncertified enclosure ``[-inf, +inf]`` with the reason."""
        return cls(-_INF, _INF, float(estimate), False, method, reason)

    # ------------------------------------------------------------------ measures
    @property
    def width(self) -> float:
        """``hi - lo`` (rounded up; ``inf`` when not certified)."""
        return add_up(self.hi, -self.lo) if self.certified else _INF

    @property
    def rel_width(self) -> float:
        """``(hi - lo) / min(|lo|, |hi|)``, or ``inf`` when the enclosure contains 0 or is not certified."""
        if not self.certified:
            return _INF
        if self.lo <= 0.0 <= self.hi:
            return 0.0 if self.lo == self.hi == 0.0 else _INF
        return div_up(self.width, min(abs(self.lo), abs(self.hi)))

    def contains(self, x: Number) -> bool:
        """Whether ``x`` (a number, or every number of an enclosure) lies in ``[lo, hi]``."""
        a, b = _bounds(x)
        return self.lo <= a and b <= self.hi

    def as_list(self) -> list[float] | None:
        """``[lo, hi]`` for JSON, or ``None`` when not certified."""
        return [self.lo, self.hi] if self.certified else None

    # -------------------------------------------------------- three-valued order
    def lt(self, x: Number) -> bool | None:
        """``self < x``: True, False or None (undecided)."""
        a, b = _bounds(x)
        if self.hi < a:
            return True
        if self.lo >= b:
            return False
        return None

    def le(self, x: Number) -> bool | None:
        """``self <= x``: True, False or None (undecided)."""
        a, b = _bounds(x)
        if self.hi <= a:
            return True
        if self.lo > b:
            return False
        return None

    def gt(self, x: Number) -> bool | None:
        """``self > x``: True, False or None (undecided)."""
        a, b = _bounds(x)
        if self.lo > b:
            return True
        if self.hi <= a:
            return False
        return None

    def ge(self, x: Number) -> bool | None:
        """``self >= x``: True, False or None (undecided)."""
        a, b = _bounds(x)
        if self.lo >= b:
            return True
        if self.hi < a:
            return False
        return None

    def intersect(self, other: "Enclosure") -> "Enclosure":
        """The intersection of two enclosures of the same number (each valid, so the intersection is).

        >>> Enclosure.from_bounds(0.0, 2.0).intersect(Enclosure.from_bounds(1.0, 3.0)).as_list()
        [1.0, 2.0]
        """
        if not other.certified:
            return self
        if not self.certified:
            return other
        lo, hi = max(self.lo, other.lo), min(self.hi, other.hi)
        if lo > hi:
            return Enclosure.undecided(self.estimate, "two enclosures of one number are disjoint (internal error)",
                                       method=self.method)
        method = self.method if (lo, hi) == (self.lo, self.hi) else f"{self.method} & {other.method}"
        return Enclosure(lo, hi, self.estimate, True, method, None)

    # ---------------------------------------------------------------- arithmetic
    def __add__(self, other: Number) -> "Enclosure":
        a, b = _bounds(other)
        est = self.estimate + (other.estimate if isinstance(other, Enclosure) else float(other))
        return _combine(add_down(self.lo, a), add_up(self.hi, b), est, self, other)

    __radd__ = __add__

    def __neg__(self) -> "Enclosure":
        return Enclosure(-self.hi, -self.lo, -self.estimate, self.certified, self.method, self.reason)

    def __sub__(self, other: Number) -> "Enclosure":
        return self + (-other if isinstance(other, Enclosure) else -float(other))

    def scale(self, c: float) -> "Enclosure":
        """``c * self`` for a binary64 ``c``, rounded outward."""
        c = float(c)
        lo, hi = (mul_down(c, self.lo), mul_up(c, self.hi)) if c >= 0 else (mul_down(c, self.hi), mul_up(c, self.lo))
        return _combine(lo, hi, c * self.estimate, self, None)

    def __repr__(self) -> str:
        if not self.certified:
            return f"Enclosure(undecided, estimate={self.estimate!r}, reason={self.reason!r})"
        return f"Enclosure([{self.lo!r}, {self.hi!r}], method={self.method!r})"


def _bounds(x: Number) -> tuple[float, float]:
    if isinstance(x, Enclosure):
        return x.lo, x.hi
    v = float(x)
    return v, v


def _combine(lo: float, hi: float, est: float, a: Enclosure, b: Number | None) -> Enclosure:
    ok = a.certified and (not isinstance(b, Enclosure) or b.certified)
    if not ok:
        reason = a.reason if not a.certified else b.reason  # type: ignore[union-attr]
        return Enclosure.undecided(est, reason or "operand not certified", method=a.method)
    return Enclosure.from_bounds(lo, hi, estimate=est, method=a.method)


def three_valued_and(*values: bool | None) -> bool | None:
    """Kleene conjunction: False if any is False, True if all are True, else None.

    >>> three_valued_and(True, None), three_valued_and(True, False, None), three_valued_and(True, True)
    (None, False, True)
    """
    if any(v is False for v in values):
        return False
    if all(v is True for v in values):
        return True
    return None


__all__ = ["Enclosure", "three_valued_and", "round_up", "round_down", "add_up", "add_down", "mul_up",
           "mul_down", "div_up", "div_down", "sqrt_up", "sqrt_down"]
