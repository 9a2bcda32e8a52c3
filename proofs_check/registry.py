"""The registry: one entry per statement of the paper, per reading.

Every ``\\label`` of a definition, lemma, corollary, theorem, equation and
table of the paper (:mod:`proofs_check.labels`), every unlabeled corollary and
definition (by its documented slug), and the Simulation section's set-up has
at least one :class:`~proofs_check.model.Entry`; an ambiguous statement has one
entry per natural reading.  The entries live in :mod:`proofs_check.checks`,
grouped by topic; this module only assembles them.

Examples
--------
>>> es = entries()
>>> len({e.label for e in es}) > 40
True
>>> sorted({e.reading for e in es if e.label == "def:Mr"})[0]
"'if' reading: [M]_ij = 0 whenever dist(i, j) > kappa"
"""
from __future__ import annotations

import importlib
from functools import lru_cache

from .model import Entry

#: Check modules, in the paper's order of topics.
MODULES = ("structure", "lqr_facts", "ed", "theorem", "sed_checks", "walk_checks", "simulation", "figures", "uniform")


@lru_cache(maxsize=1)
def _all() -> tuple[Entry, ...]:
    out: list[Entry] = []
    for name in MODULES:
        try:
            mod = importlib.import_module(f"{__package__}.checks.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__package__}.checks.{name}":
                continue
            raise
        out.extend(mod.entries())
    keys = [e.key for e in out]
    dup = {k for k in keys if keys.count(k) > 1}
    if dup:
        raise RuntimeError(f"duplicate registry entries: {sorted(dup)}")
    return tuple(out)


def entries() -> list[Entry]:
    """Every registered entry."""
    return list(_all())


def by_label(label: str) -> list[Entry]:
    """The entries (one per reading) of one label or slug."""
    return [e for e in _all() if e.label == label]


__all__ = ["entries", "by_label", "MODULES"]
