"""Labels of the numbers a report does not certify, and the summary lines of the core sections.

A number is a measurement unless its type says otherwise: integers are exact
(counts, sizes, ranges), :class:`Given` marks a real number the user gave (a
setting such as ``sigma0`` or ``eta``), and sub-objects named ``settings`` hold
the settings of a computation.  Every other real number without a certified
enclosure gets ``x_enclosure: null``, and the section says once what ``null``
means.
"""
from __future__ import annotations

import math
from .context import VerifyContext, stabilize_hint

UNCERTIFIED = "floating point, uncertified"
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


def summarize_core(ctx: VerifyContext, data: dict) -> None:
    """Summary lines of the report's own sections: the theorem's hypothesis on ``K(0)``."""
    ini = data.get("initial")
    if not isinstance(ini, dict):
        return
    s = ctx.settings
    ctx.section = "initial"
    stable = ini.get("stable")
    rho = ini.get("spectral_radius")
    rho_txt = f"rho(A - B K0) = {rho:.6g}" if isinstance(rho, float) and math.isfinite(rho) else "rho(A - B K0)"
    basis = "certified" if ctx.certify else "floating point, uncertified"
    in_Mr = bool((ctx.system.project(ctx.system.K0, s.r) == ctx.system.K0).all())
    statement = f"K(0) stabilizes and lies in M^r (r = {s.r})"
    if stable is False:
        ctx.summarize("theorem:main theorem", statement, "violated",
                      f"{rho_txt} >= 1 ({basis}); {stabilize_hint(ctx.settings.r)}")
    elif not in_Mr:
        ctx.summarize("theorem:main theorem", statement, "violated",
                      f"K0 acts on states more than r = {s.r} hops away; {stabilize_hint(ctx.settings.r)}")
    elif stable is None:
        ctx.summarize("theorem:main theorem", statement, "inconclusive",
                      f"stability undecided: {ini.get('stable_reason', 'no certificate')}")
    else:
        ctx.summarize("theorem:main theorem", statement, "holds", f"{rho_txt} < 1 ({basis})")


__all__ = ["Given", "UNCERTIFIED", "label_uncertified", "summarize_core"]
