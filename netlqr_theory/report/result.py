"""The result of a verification: :class:`Report`.

A report holds the summary (one :class:`~.context.SummaryEntry` per statement
checked), the settings the theorem was checked at, the provenance, the
sections' data, and the errors met on the way.  It renders as JSON, text,
markdown (a document) and LaTeX (the summary table).

JSON layout (other tools read it; every key of earlier versions is kept):

``conclusion``
    The headline: ``{"verdict", "statement", "reason", "chain", "assumes"}``.
    ``verdict`` is ``established`` (every hypothesis of the main theorem holds
    on certified or floating evidence, nothing assumed), ``established,
    assuming`` (they hold, assuming what ``assumes`` lists), ``not established``
    (a link of the chain is violated or vacuous; ``reason`` names the deepest
    one) or ``undecided`` (a link is inconclusive).  ``chain`` lists the keys
    of the summary lines the verdict was read from, the deciding one first.
``summary``
    One entry per statement: ``label``, ``statement``, ``verdict`` (holds /
    violated / vacuous / inconclusive), ``reason``, ``section``, and
    ``key`` (unique; see :mod:`netlqr_theory.report.lines`), ``depends_on``
    (keys of the entries it uses), ``assumes`` (keys of ``assumptions``),
    ``certified`` (true only if it and everything it depends on is certified
    and nothing fitted is assumed) and ``verdict_text`` ("holds, assuming ...").
``assumptions``
    Key -> ``{"key", "text", "kind"}`` (``kind``: given, fitted, reading):
    the inputs taken on trust, such as the ED constants ``ed.C`` and ``ed.rho``.
``settings``
    ``kappa``, ``r``, ``eta``, ``T``, ``epsilon`` (the number used; ``epsilon_rule``
    says whether it was given or ``1e-3 C(K*)``), ``sigma0``, ``ed_constants``:
    ``{"source", "C", "rho", "C_source", "rho_source", "kinds"}``, ...
``provenance``
    Whatever the provenance record holds (``command``, ``version``, ``spec_sha256``,
    ``created``, ...).
``bounds.ed``
    ``source``, ``C``, ``rho``, ``C_source``, ``rho_source`` (where each constant
    came from, in words starting with its kind), ``kinds`` (``{"C", "rho"}``:
    given / fitted / table / proved / null).

Then one object per section, ``errors`` and ``timings``.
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
    conclusion : dict
        The headline (see the module docstring).
    assumptions : dict
        The inputs taken on trust, by key.
    """

    summary: tuple
    settings: dict
    provenance: dict
    sections: dict
    certified: bool = True
    errors: tuple = ()
    timings: dict = field(default_factory=dict)
    sdp_solves: int = 0
    conclusion: dict = field(default_factory=dict)
    assumptions: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> Any:
        """``report["bounds"]``: a section's data (or ``"summary"``, ``"settings"``, ``"provenance"``)."""
        return self.to_dict()[name] if name in ("summary", "settings", "provenance", "errors", "conclusion",
                                                "assumptions") \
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
            "conclusion": dict(self.conclusion),
            "summary": [e.to_dict() for e in self.summary],
            "assumptions": dict(self.assumptions),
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

    def to_text(self, *, details: bool = False, width: int | None = None) -> str:
        """The headline and the summary (``details=True``: every section too), wrapped at ``width``
        (default 100 columns)."""
        from .render import MAX_WIDTH, render_text

        return render_text(self.to_dict(), details=details, width=width or MAX_WIDTH)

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
