"""Labels of the numbers a report does not certify.

A number is a measurement unless its type says otherwise: integers are exact
(counts, sizes, ranges), :class:`Given` marks a real number the user gave (a
setting such as ``sigma0`` or ``eta``), and sub-objects named ``settings`` hold
the settings of a computation.  Every other real number without a certified
enclosure gets ``x_enclosure: null``, and the section says once what ``null``
means.
"""
from __future__ import annotations

from ..certify.enclosure import UNCERTIFIED

SKIP_SUFFIXES = ("_enclosure", "_note", "_reason", "_method")
#: Durations of the computation, not quantities of the system.
DURATION_SUFFIXES = ("seconds", "_time")


class Given(float):
    """A real number given by the user, exact as stored (never labelled uncertified).

    >>> x = Given(0.1)
    >>> x == 0.1, isinstance(x, float)
    (True, True)
    """

    __slots__ = ()


def label_uncertified(report: dict, *, certify: bool) -> None:
    """Give every measured real number that has no enclosure the sibling ``x_enclosure: null``
    (see the module docstring); each section that gained such labels gets one ``enclosure_note``."""
    reason = "--no-certify" if not certify else "no certified method for this quantity"

    def walk(d: dict) -> bool:
        added = False
        for key in list(d.keys()):
            v = d[key]
            if key == "settings" or key.endswith(SKIP_SUFFIXES) or key.endswith(DURATION_SUFFIXES):
                continue
            if isinstance(v, dict):
                added |= walk(v)
            elif isinstance(v, list):
                for item in v:
                    if isinstance(item, dict):
                        added |= walk(item)
            elif (isinstance(v, float) and not isinstance(v, Given) and f"{key}_enclosure" not in d):
                d[f"{key}_enclosure"] = None
                added = True
        return added

    for value in report.values():
        if isinstance(value, dict) and walk(value):
            value.setdefault("enclosure_note", f"x_enclosure null: {UNCERTIFIED} ({reason})")


__all__ = ["Given", "UNCERTIFIED", "label_uncertified"]
