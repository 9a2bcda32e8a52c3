"""Enclosures of real numbers and three-valued comparisons: the library's one scalar certified number.

An :class:`Enclosure` ``[lo, hi]`` is a claim about an exact real number ``x``
(for example ``C(K)`` for the exact matrices stored in binary64): when
``certified`` is true, ``lo <= x <= hi`` is proven, with ``lo`` and ``hi``
rounded outward.  ``estimate`` is the plain floating-point value, kept for
display; it is not part of the claim.  The same type carries every scalar the
library reports with its provenance: the theorem's constants
(:mod:`netlqr_theory.bounds.constants`; ``method`` is then the reading of the
formula, also named :attr:`Enclosure.reading`, and ``note`` what the number rests
on), the certified facts of :mod:`netlqr_theory.certify`, and a number no
enclosure backs (:meth:`Enclosure.uncertified`: floating point, uncertified).
Matrix enclosures are another kind of thing and have their own types
(:class:`~netlqr_theory.certify.fast.MidRad` entrywise,
:class:`~netlqr_theory.certify.fast.Ball` in the spectral norm).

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
from dataclasses import dataclass, replace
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


#: What the comparisons and the arithmetic take: a real number or an enclosure.
Operand = Union[float, int, "Enclosure"]

#: The note of a number no enclosure backs.
UNCERTIFIED = "floating point, uncertified"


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
        How the bounds were obtained (for example ``"fast-residual"``); for a constant of the theorem,
        the reading of its formula ("as printed", "derived here", ...; also :attr:`reading`).
    reason : str or None
        Why certification failed (``None`` when certified).
    note : str or None
        What the number rests on or why it says nothing (``"enclosure conditional on the ED inputs"``,
        ``"vacuous: ..."``); the ``x_note`` of the JSON reports.
    """

    lo: float
    hi: float
    estimate: float
    certified: bool
    method: str
    reason: str | None = None
    note: str | None = None

    # ------------------------------------------------------------ construction
    @classmethod
    def from_bounds(cls, lo: float, hi: float, *, estimate: float | None = None, method: str = "",
                    reason: str | None = None, note: str | None = None) -> "Enclosure":
        """A certified enclosure ``[lo, hi]``; falls back to undecided on NaN or ``lo > hi``."""
        lo, hi = float(lo), float(hi)
        est = 0.5 * (lo + hi) if estimate is None else float(estimate)
        if math.isnan(lo) or math.isnan(hi) or lo > hi:
            return cls.undecided(est, f"invalid bounds [{lo!r}, {hi!r}]", method=method, note=note)
        return cls(lo, hi, est, True, method, reason, note)

    @classmethod
    def from_midrad(cls, mid: float, rad: float, *, estimate: float | None = None, method: str = "") -> "Enclosure":
        """The certified enclosure ``[mid - rad, mid + rad]``, rounded outward."""
        return cls.from_bounds(add_down(mid, -rad), add_up(mid, rad),
                               estimate=mid if estimate is None else estimate, method=method)

    @classmethod
    def exact(cls, x: float, method: str = "exact", note: str | None = None) -> "Enclosure":
        """The point enclosure of a binary64 number."""
        x = float(x)
        return cls(x, x, x, True, method, None, note)

    @classmethod
    def undecided(cls, estimate: float, reason: str, *, method: str = "", note: str | None = None) -> "Enclosure":
        """The uncertified enclosure ``[-inf, +inf]`` with the reason."""
        return cls(-_INF, _INF, float(estimate), False, method, reason, note)

    @classmethod
    def uncertified(cls, value: float, method: str = "", note: str | None = None) -> "Enclosure":
        """A floating-point number no enclosure backs (every comparison on it undecided); the reason is
        its ``note``, else :data:`UNCERTIFIED`.

        >>> x = Enclosure.uncertified(2.5, "derived here", "fitted at K0")
        >>> x.value, x.certified, x.as_list(), x.lt(3.0), x.note
        (2.5, False, None, None, 'fitted at K0')
        """
        return cls(-_INF, _INF, float(value), False, method, note or UNCERTIFIED, note)

    @classmethod
    def minimum(cls, items: "list[Enclosure]", *, method: str = "", note: str | None = None) -> "Enclosure":
        """The enclosure of ``min_i x_i``: ``[min lo_i, min hi_i]``, certified when every item is (the
        estimate is the smallest estimate).

        >>> m = Enclosure.minimum([Enclosure.from_bounds(1, 2), Enclosure.from_bounds(0.5, 3)])
        >>> m.as_list(), m.estimate
        ([0.5, 2.0], 1.5)
        """
        est = min(float(e.estimate) for e in items)
        if all(e.certified for e in items):
            return cls(min(e.lo for e in items), min(e.hi for e in items), est, True, method, None, note)
        return cls.uncertified(est, method, note)

    def with_note(self, note: str | None, *, method: str | None = None) -> "Enclosure":
        """The same number with another note (and, when given, another method or reading)."""
        return replace(self, note=note, method=self.method if method is None else method)

    # -------------------------------------------------------- the number it stands for
    @property
    def value(self) -> float:
        """The floating-point value (:attr:`estimate`; may be ``inf`` or ``nan``)."""
        return self.estimate

    @property
    def reading(self) -> str:
        """The reading of the formula that gave the number (:attr:`method`)."""
        return self.method

    @property
    def status(self) -> str:
        """``"finite"`` (and positive), ``"infinite"``, ``"nonpositive"`` or ``"undefined"`` (nan)."""
        v = self.estimate
        if math.isnan(v):
            return "undefined"
        if math.isinf(v):
            return "infinite"
        return "finite" if v > 0 else "nonpositive"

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

    def contains(self, x: Operand) -> bool:
        """Whether ``x`` (a number, or every number of an enclosure) lies in ``[lo, hi]``."""
        a, b = _bounds(x)
        return self.lo <= a and b <= self.hi

    def as_list(self) -> list[float] | None:
        """``[lo, hi]`` for JSON, or ``None`` when not certified."""
        return [self.lo, self.hi] if self.certified else None

    # -------------------------------------------------------- three-valued order
    def lt(self, x: Operand) -> bool | None:
        """``self < x``: True, False or None (undecided)."""
        a, b = _bounds(x)
        if self.hi < a:
            return True
        if self.lo >= b:
            return False
        return None

    def le(self, x: Operand) -> bool | None:
        """``self <= x``: True, False or None (undecided)."""
        a, b = _bounds(x)
        if self.hi <= a:
            return True
        if self.lo > b:
            return False
        return None

    def gt(self, x: Operand) -> bool | None:
        """``self > x``: True, False or None (undecided)."""
        a, b = _bounds(x)
        if self.lo > b:
            return True
        if self.hi <= a:
            return False
        return None

    def ge(self, x: Operand) -> bool | None:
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
        return Enclosure(lo, hi, self.estimate, True, method, None, self.note)

    # ---------------------------------------------------------------- arithmetic
    def __add__(self, other: Operand) -> "Enclosure":
        a, b = _bounds(other)
        est = self.estimate + (other.estimate if isinstance(other, Enclosure) else float(other))
        return _combine(add_down(self.lo, a), add_up(self.hi, b), est, self, other)

    __radd__ = __add__

    def __neg__(self) -> "Enclosure":
        return Enclosure(-self.hi, -self.lo, -self.estimate, self.certified, self.method, self.reason, self.note)

    def __sub__(self, other: Operand) -> "Enclosure":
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


def _bounds(x: Operand) -> tuple[float, float]:
    if isinstance(x, Enclosure):
        return x.lo, x.hi
    v = float(x)
    return v, v


def _combine(lo: float, hi: float, est: float, a: Enclosure, b: Operand | None) -> Enclosure:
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


__all__ = ["Enclosure", "UNCERTIFIED", "three_valued_and", "round_up", "round_down", "add_up", "add_down", "mul_up",
           "mul_down", "div_up", "div_down", "sqrt_up", "sqrt_down"]
