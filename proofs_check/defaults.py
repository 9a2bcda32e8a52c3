"""Defaults shared by the runner and the command line (kept import-light)."""

#: Generated examples per entry by default (derandomized).
DEFAULT_BUDGET = 12
#: Largest ``--budget`` accepted (examples per entry; the default suite uses DEFAULT_BUDGET).
MAX_BUDGET = 10_000
