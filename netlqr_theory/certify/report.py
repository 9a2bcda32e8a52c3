"""Deprecated alias of :mod:`netlqr_theory.certify.section`, removed in the next release.

The certification post-hook of ``netlqr verify`` is the certify package's report section, named
like the sections of the other packages (``bounds.section``, ``decay.section``, ``sdp.section``).
This module re-exports its public names and warns with a ``DeprecationWarning`` on import.
"""
from __future__ import annotations

import warnings

from .section import ASSUMPTIONS, METHODS, enclose_report

warnings.warn("netlqr_theory.certify.report is deprecated and will be removed in the next release; import the "
              "same names from netlqr_theory.certify.section", DeprecationWarning, stacklevel=2)

__all__ = ["enclose_report", "ASSUMPTIONS", "METHODS"]
