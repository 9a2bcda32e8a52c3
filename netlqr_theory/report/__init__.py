"""Verify the paper's conditions for a system: :func:`verify` and its :class:`Report`.

>>> import netlqr_theory as nt
>>> rep = nt.verify(nt.paper_system("line", n=5), sections=["initial"], certify=False)
>>> [(e.label, e.verdict) for e in rep.summary]
[('theorem:main theorem', 'holds')]
>>> rep.settings["kappa"], rep.settings["eta"]
(2, 0.001)

The sections, in order: ``system``, ``optimal`` (the DARE optimum), ``initial``
(``K0``), ``sdp`` (with ``sdp=True``), ``algorithm`` (a run of Algorithm 1 at
``kappa``, ``r``, ``eta``), ``decay`` (Lemma 1, Lemma 2, the Exponential Decay
Property, SED) and ``bounds`` (the theorem's constants and conditions at ``K0``
and along the run).  See docs/tutorial.md.
"""
from __future__ import annotations

import os
from typing import Any, Callable, Sequence

from ..progress import stderr_progress
from ..provenance import provenance as _provenance
from ..system import NetworkedSystem
from ..validate import options_of
from .build import SECTION_NAMES, SECTIONS, build_report, run_section, run_verification
from .certification import UNCERTIFIED, Given, label_uncertified
from .context import (ED_SOURCES, MAX_ITERATES, STABILIZE_HINT, VERDICTS, SummaryEntry, VerifyContext,
                      VerifySettings, stabilize_hint)
from .render import render_latex, render_markdown, render_text
from .result import Report
from .sections import algorithm_section, initial_section, optimal_section, system_section


def verify(system: NetworkedSystem, settings: VerifySettings | None = None, *, sections: Sequence[str] | None = None,
           certify: bool = True, progress: Callable[[str], None] | None = None,
           spec_path: str | os.PathLike | None = None, command: str | None = None, **options: Any) -> Report:
    """Check the paper's statements for ``system`` at ``kappa``, ``r``, ``eta``, ``T``.

    Parameters
    ----------
    system : NetworkedSystem
    settings : VerifySettings, optional
        What the theorem is checked at, validated once (default ``VerifySettings()``: the paper's
        values).  Its fields may be given one by one instead, as ``options``:

        ``kappa, r`` (int)
            Communication and control ranges (default 2, the smallest of the paper's lists).
        ``eta`` (float)
            Step size (default the paper's 0.001).
        ``T`` (int)
            Number of steps the theorem speaks of (default the paper's 4000).
        ``epsilon`` (float, optional)
            Target accuracy of ``result:performance of C(K(T))`` (default ``1e-3 C(K*)``).
        ``ed_constants`` ({"auto", "table", "walks", "fitted", "given"}), ``ed_C``, ``ed_rho``
            Where the exponential-decay constants ``(C, rho)`` come from: the paper's row of
            ``tab:theoretical_bound`` (its graph families only), the walk-count constants the library
            certifies for this graph's ``G(r)`` (any graph), the decay measured at ``K0`` (a lower bound
            of what the theorem needs uniformly: everything built on it is labelled conditional), or
            ``ed_C``/``ed_rho`` as given.  ``auto``: given if given, else table where it applies, else walks.
        ``iterates`` (int, optional)
            Steps of the Algorithm 1 run whose iterates are checked (default 100 up to 200 agents, else 0).
        ``sdp``, ``sdp_route``, ``sdp_time_limit``
            Solve the SDP for the optimal controller once, with this route and time limit.
    sections : list of str, optional
        Sections to run (default all but ``sdp``); the sections they need run too.
    certify : bool
        Certified enclosures (default); ``False`` labels every number uncertified.
    progress : callable, optional
        ``progress(message)``; :func:`~netlqr_theory.progress.stderr_progress` prints to stderr.
    spec_path : path, optional
        The spec file the system came from: its SHA-256 goes into the provenance (else the hash of
        the canonical system).
    command : str, optional
        The command recorded in the provenance (default: this process's command line).
    **options
        Fields of :class:`VerifySettings` (above); they replace those of ``settings``.

    Returns
    -------
    Report
        ``.summary`` (one :class:`SummaryEntry` per statement), ``.settings``, ``.provenance``,
        ``.sections``, ``.to_json()``, ``.to_markdown()``, ``.to_latex()``.

    Raises
    ------
    InputError
        A setting out of range or of the wrong type (the message names it).
    TypeError
        An option that is not a field of :class:`VerifySettings`.
    """
    settings = options_of(VerifySettings, settings, options)
    prov = _provenance(system=system if spec_path is None else None, spec_path=spec_path, command=command)
    return run_verification(system, settings, certify=certify, sections=sections, progress=progress,
                            provenance=prov)


__all__ = ["verify", "Report", "SummaryEntry", "VerifySettings", "VerifyContext", "VERDICTS", "ED_SOURCES",
           "SECTIONS", "SECTION_NAMES", "build_report", "run_verification", "run_section", "render_text", "render_markdown",
           "render_latex", "stderr_progress", "label_uncertified", "Given", "UNCERTIFIED", "MAX_ITERATES",
           "STABILIZE_HINT", "stabilize_hint", "system_section", "optimal_section", "initial_section",
           "algorithm_section"]
