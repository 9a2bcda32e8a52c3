"""proofs_check: every statement of the paper, machine-checked.

* :mod:`proofs_check.labels` -- the paper's labels (parsed from its LaTeX source) and the slugs of
  unlabeled statements;
* :mod:`proofs_check.model` -- an entry's hypotheses and conclusion as data, three-valued decisions;
* :mod:`proofs_check.registry` -- one entry per statement and reading (the checks live in
  :mod:`proofs_check.checks`);
* :mod:`proofs_check.runner` -- the one runner: paper systems, fixed and generated instances,
  verdicts holds / violated / vacuous / inconclusive with evidence;
* :mod:`proofs_check.mutation` -- the statement mutants every "holds" must kill;
* :mod:`proofs_check.classify` -- findings and their severity, by written rules;
* :mod:`proofs_check.claim` -- :func:`check_claim`, the same harness for a user's own claim;
* :mod:`proofs_check.report` -- markdown and JSON.

``python -m proofs_check`` (or ``netlqr proofs``) prints the verification sheet.

>>> from proofs_check import entries, run_entry
>>> e = [x for x in entries() if x.label == "def:Mr" and "iff" in x.reading][0]
>>> run_entry(e, budget=2).verdict
'violated'
"""
from __future__ import annotations

import importlib
from typing import Any

# Lazy: ``netlqr --help`` imports this package's command-line module, which must not
# pull in numpy and the registry.
_LAZY = {
    "entries": "proofs_check.registry", "by_label": "proofs_check.registry",
    "run": "proofs_check.runner", "run_entry": "proofs_check.runner", "EntryResult": "proofs_check.runner",
    "Entry": "proofs_check.model", "Hypothesis": "proofs_check.model", "Conclusion": "proofs_check.model",
    "Instances": "proofs_check.model", "Decision": "proofs_check.model", "Mutant": "proofs_check.model",
    "check_claim": "proofs_check.claim", "ClaimResult": "proofs_check.claim",
}

__all__ = ["entries", "by_label", "run", "run_entry", "EntryResult", "Entry", "Hypothesis", "Conclusion",
           "Instances", "Decision", "Mutant", "check_claim", "ClaimResult"]


_limited = False


def __getattr__(name: str) -> Any:
    """Load a public name on first use; the first load limits the BLAS pools as the command line does
    (:func:`netlqr_theory.limit_threads`, ``NETLQR_NUM_THREADS``, default 1), once."""
    global _limited
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'proofs_check' has no attribute {name!r}")
    if not _limited:
        from netlqr_theory import limit_threads

        _limited = True
        limit_threads()
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value
