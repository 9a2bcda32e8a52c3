"""The result of a verification: :class:`Report`.

A report holds the summary (one :class:`~.context.SummaryEntry` per statement
checked), the settings the theorem was checked at, the provenance, the
sections' data, and the errors met on the way.  It renders as JSON, text,
markdown (a document) and LaTeX (the summary table).

JSON layout (other tools read it): top-level ``summary`` (a list of
``{"label", "statement", "verdict", "reason", "section"}``), ``settings``
(``kappa``, ``r``, ``eta``, ``T``, ``epsilon``, ``sigma0``, ``ed_constants``:
``{"source", "C", "rho"}``, ...), ``provenance`` (``command``, ``version``,
``spec_sha256``, ``created``), one object per section, ``errors`` and
``timings``.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from .. import __version__
from ..serialize import dumps, jsonable
from .context import VERDICTS


@dataclass(frozen=True, eq=False)
class Report:
    """What :func:`netlqr_theory.verify` returns (see the module docstring).

    Attributes
    ----------
    summary : tuple of SummaryEntry
    settings : dict
    provenance : dict
    sections : dict
        Section name -> its JSON data.
    certified : bool
    errors : tuple of dict
    timings : dict
    sdp_solves : int
        How many SDPs the run solved (at most one).
    """

    summary: tuple
    settings: dict
    provenance: dict
    sections: dict
    certified: bool = True
    errors: tuple = ()
    timings: dict = field(default_factory=dict)
    sdp_solves: int = 0

    def __getitem__(self, name: str) -> Any:
        """``report["bounds"]``: a section's data (or ``"summary"``, ``"settings"``, ``"provenance"``)."""
        return self.to_dict()[name] if name in ("summary", "settings", "provenance", "errors") \
            else self.sections[name]

    @property
    def counts(self) -> dict[str, int]:
        """Number of summary lines by verdict (every verdict word present, zeros included)."""
        c = Counter(e.verdict for e in self.summary)
        return {v: c.get(v, 0) for v in VERDICTS}

    def entry(self, label: str) -> list:
        """The summary entries of one paper label."""
        return [e for e in self.summary if e.label == label]

    def to_dict(self) -> dict:
        """Plain JSON data (non-finite numbers as ``null`` with a note, or as strings in lists)."""
        out: dict[str, Any] = {
            "netlqr_version": __version__,
            "summary": [e.to_dict() for e in self.summary],
            "counts": self.counts,
            "settings": self.settings,
            "provenance": self.provenance,
            "certified": self.certified,
        }
        out.update(self.sections)
        out["errors"] = list(self.errors)
        out["timings"] = dict(self.timings)
        return jsonable(out)

    def to_json(self, *, indent: int | None = 2) -> str:
        return dumps(self.to_dict(), indent=indent)

    def to_text(self) -> str:
        from .render import render_text

        return render_text(self.to_dict())

    def to_markdown(self) -> str:
        from .render import render_markdown

        return render_markdown(self.to_dict())

    def to_latex(self) -> str:
        from .render import render_latex

        return render_latex(self.to_dict())

    def __repr__(self) -> str:
        c = self.counts
        name = self.settings.get("system_name") or ""
        return (f"<Report{(' ' + repr(name)) if name else ''}: {len(self.summary)} statements "
                f"({', '.join(f'{v} {k}' for k, v in c.items() if v)}); sections {', '.join(self.sections)}; "
                f"kappa={self.settings.get('kappa')}, r={self.settings.get('r')}, eta={self.settings.get('eta')}, "
                f"T={self.settings.get('T')}>")

    def __str__(self) -> str:
        return self.to_text()
