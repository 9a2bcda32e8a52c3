"""Exception hierarchy, by meaning.

``NetlqrError`` is the base.  ``InputError`` (a ``ValueError``) means the caller
gave something malformed; ``AssumptionError`` means the input is well formed
but violates a hypothesis of the theory (for example a controller that does not
stabilize); ``SolverError`` means a numerical or convex solver failed or was
inaccurate; ``NotCertifiedError`` means a rigorous enclosure could not be
established.  Every exception keeps the data it names as attributes.
"""
from __future__ import annotations

from typing import Any


class NetlqrError(Exception):
    """Base class of every error raised by netlqr-theory."""

    def __init__(self, message: str, **data: Any) -> None:
        super().__init__(message)
        self.message = message
        self.data = data
        for key, value in data.items():
            setattr(self, key, value)


class InputError(NetlqrError, ValueError):
    """Malformed input: wrong shape, non-finite entries, bad file, unknown name.

    ``culprit`` names the offending argument (for example ``"Q"`` or
    ``"graph.edges[3]"``).
    """

    def __init__(self, message: str, culprit: str | None = None, **data: Any) -> None:
        super().__init__(message, culprit=culprit, **data)


class AssumptionError(NetlqrError, ValueError):
    """Well-formed input that violates a hypothesis of the theory."""


class UnstableControllerError(AssumptionError):
    """A controller K with rho(A - B K) >= 1 where a stabilizing one is needed."""


class NoStabilizingControllerError(AssumptionError):
    """No controller in ``M^r`` was proven to stabilize; ``tried`` lists the candidates, ``fixed_modes``
    eigenvalues of ``A`` that none of them moved (:func:`netlqr_theory.stabilize.stabilizing_controller`)."""


class SolverError(NetlqrError, RuntimeError):
    """A matrix-equation or convex solver failed, or returned an inaccurate answer."""


class NotCertifiedError(NetlqrError, ArithmeticError):
    """A rigorous enclosure could not be established; ``reason`` says why."""


__all__ = [
    "NetlqrError",
    "InputError",
    "AssumptionError",
    "UnstableControllerError",
    "NoStabilizingControllerError",
    "SolverError",
    "NotCertifiedError",
]
