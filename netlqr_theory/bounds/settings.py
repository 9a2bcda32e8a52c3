"""The parameters of ``theorem:main theorem`` that a user chooses, checked in one place.

:class:`BoundsSettings` holds ``kappa``, ``r``, ``eta``, ``T``, ``epsilon`` and
the choice of the Exponential Decay constants (``ed_constants``, ``ed_C``,
``ed_rho``).  Its constructor validates every value and raises
:class:`~netlqr_theory.errors.InputError` naming the parameter (``kappa``,
``ed_rho``, ...) with one line of text; the command line reads its flags with the
same validators under the flag's name (``--kappa``), so a bad value gets the same
message everywhere, naming what the user wrote.

Defaults are the paper's simulation values (Section V-A): ``kappa = r = 2``
(the smallest entries of its lists), ``eta = 0.001``, ``T = 4000``;
``epsilon = None`` means ``1e-3 C(K*)`` (a relative gap of 1e-3).

``ed_constants`` (the source of ``C`` and ``rho``; see
:mod:`netlqr_theory.bounds.ed_sources` and docs/theory/exponential_decay.md, section 8):

``"auto"`` (default)
    ``"given"`` when ``ed_C`` and ``ed_rho`` are given, else ``"table"`` when the
    graph is a family of ``tab:theoretical_bound``, else ``"walks"``.
``"table"``, ``"walks"``, ``"fitted"``, ``"given"``
    That source (``"given"`` needs both ``ed_C`` and ``ed_rho``; giving either
    without naming a source implies ``"given"``).

Examples
--------
>>> s = BoundsSettings(kappa=3, eta=0.01)
>>> s.kappa, s.r, s.T, s.ed_constants
(3, 2, 4000, 'auto')
>>> BoundsSettings(ed_C=2.0, ed_rho=0.5).ed_constants
'given'
>>> BoundsSettings(kappa=-1)
Traceback (most recent call last):
...
netlqr_theory.errors.InputError: kappa must be at least 0, got -1
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from decimal import Decimal, InvalidOperation
from typing import Any

from ..errors import InputError
from ..examples import PAPER_PARAMETERS
from ..validate import check_choice, check_int, check_real

#: The ED sources, strongest first after ``given`` (see the module docstring).
ED_SOURCES = ("auto", "table", "walks", "fitted", "given")

#: The paper's values (Section V-A) of the settings that have one, read from
#: :data:`netlqr_theory.examples.PAPER_PARAMETERS` (the one place they are written): ``kappa`` and ``r``
#: the smallest entries of its lists.
PAPER_SETTINGS = {"kappa": min(PAPER_PARAMETERS["kappa_values"]), "r": min(PAPER_PARAMETERS["r_values"]),
                  "eta": PAPER_PARAMETERS["eta"], "T": PAPER_PARAMETERS["T"]}

#: Largest accepted ``kappa`` and ``r`` (a range beyond the diameter acts as the diameter).  ``T`` has
#: no upper limit: any positive integer a user writes (``1e9``, ``200000000000000``) is accepted.
MAX_RANGE = 10**9
MAX_T = None


def parse_count(value: Any, name: str, *, minimum: int, maximum: int | None = None) -> int:
    """A count or range given as a number or as text: ``3``, ``"3"``, ``"1e9"``, ``"2.0e14"``,
    ``"200000000000000"``: any decimal or scientific notation whose value is an integer, exactly
    (read with :class:`decimal.Decimal`, never through a float).  ``name`` is the culprit named by
    the error (the parameter's name in Python, the flag on the command line).

    >>> parse_count("1e9", "T", minimum=1), parse_count("200000000000000", "T", minimum=1)
    (1000000000, 200000000000000)
    >>> parse_count("2.5", "T", minimum=1)
    Traceback (most recent call last):
    ...
    netlqr_theory.errors.InputError: T must be an integer, got '2.5'
    """
    if isinstance(value, str):
        text = value.strip().replace("_", "")
        try:
            d = Decimal(text)
        except InvalidOperation:
            raise InputError(f"{name} must be an integer, got {value!r}", culprit=name) from None
        if not d.is_finite() or d != d.to_integral_value():
            raise InputError(f"{name} must be an integer, got {value!r}", culprit=name)
        value = int(d)
    return check_int(value, name, minimum=minimum, maximum=maximum)


def _integer(value: Any, name: str, *, minimum: int, maximum: int | None) -> int:
    """A count or range (:func:`parse_count`)."""
    return parse_count(value, name, minimum=minimum, maximum=maximum)


def _positive(value: Any, name: str, *, below_one: bool = False) -> float:
    """A positive finite real (in ``(0, 1)`` if ``below_one``), given as a number or as text."""
    if below_one:
        return check_real(value, name, minimum=0.0, maximum=1.0, open_interval=True, accept_strings=True)
    return check_real(value, name, positive=True, accept_strings=True)


@dataclass(frozen=True)
class BoundsSettings:
    """The user's parameters of the theorem, validated on construction (see the module docstring).

    Attributes
    ----------
    kappa, r : int
        Communication and control range (non-negative integers).
    eta : float
        Step size (positive, finite).
    T : int
        Number of iterations (positive integer).
    epsilon : float or None
        Target of ``condition:T condition``; ``None``: ``1e-3 C(K*)``.
    ed_constants : str
        One of :data:`ED_SOURCES`; ``"auto"`` is resolved per system by
        :func:`netlqr_theory.bounds.ed_sources.resolve_source`.
    ed_C, ed_rho : float or None
        The given ED constants (``C > 0``, ``0 < rho < 1``).

    Raises
    ------
    InputError
        With the parameter's name as ``culprit`` (``kappa``, ``ed_rho``, ...).
    """

    kappa: int = PAPER_SETTINGS["kappa"]
    r: int = PAPER_SETTINGS["r"]
    eta: float = PAPER_SETTINGS["eta"]
    T: int = PAPER_SETTINGS["T"]
    epsilon: float | None = None
    ed_constants: str = "auto"
    ed_C: float | None = None
    ed_rho: float | None = None

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "kappa", _integer(self.kappa, "kappa", minimum=0, maximum=MAX_RANGE))
        put(self, "r", _integer(self.r, "r", minimum=0, maximum=MAX_RANGE))
        put(self, "eta", _positive(self.eta, "eta"))
        put(self, "T", _integer(self.T, "T", minimum=1, maximum=MAX_T))
        if self.epsilon is not None:
            put(self, "epsilon", _positive(self.epsilon, "epsilon"))
        src = self.ed_constants if self.ed_constants is not None else "auto"
        check_choice(src, "ed_constants", ED_SOURCES)
        if self.ed_C is not None:
            put(self, "ed_C", _positive(self.ed_C, "ed_C"))
        if self.ed_rho is not None:
            put(self, "ed_rho", _positive(self.ed_rho, "ed_rho", below_one=True))
        given = (self.ed_C is not None, self.ed_rho is not None)
        if any(given) and src == "auto":
            src = "given"
        if any(given) and src != "given":
            raise InputError(f"ed_C/ed_rho give the ED constants; they contradict ed_constants = {src!r}",
                             culprit="ed_constants")
        if src == "given" and not all(given):
            missing = "ed_C" if not given[0] else "ed_rho"
            raise InputError(f"ed_constants = 'given' needs both ed_C and ed_rho ({missing} is missing)",
                             culprit=missing)
        put(self, "ed_constants", src)

    @property
    def at_paper_values(self) -> bool:
        """Whether ``kappa``, ``r``, ``eta`` and ``T`` are all the paper's values."""
        return all(getattr(self, k) == v for k, v in PAPER_SETTINGS.items())

    def to_dict(self) -> dict:
        """Plain JSON data (integers stay integers)."""
        return asdict(self)


def check_settings(**kwargs: Any) -> BoundsSettings:
    """Validate the bounds parameters (keyword arguments of :class:`BoundsSettings`) and return them.

    >>> check_settings(T="100").T
    100
    """
    unknown = set(kwargs) - set(BoundsSettings.__dataclass_fields__)
    if unknown:
        raise InputError(f"unknown bounds setting(s): {', '.join(sorted(unknown))}", culprit=sorted(unknown)[0])
    return BoundsSettings(**kwargs)


__all__ = ["BoundsSettings", "check_settings", "parse_count", "ED_SOURCES", "PAPER_SETTINGS"]
