"""Provenance of every report, table, figure and sweep export.

A result a reader can cite says how it was made: the command, the library
version, the SHA-256 of what was checked and the time.  What was checked is a
spec file (its bytes are hashed, so the hash matches ``sha256sum SPEC``) or a
system built in memory (a built-in example or a system made in Python), whose
*canonical* form is hashed: the spec JSON of :func:`~netlqr_theory.spec.system_to_dict`
with sorted keys and no spaces (floats written by ``repr``, which round-trips),
so two systems hash equal exactly when their spec data are equal.

>>> from netlqr_theory.examples import paper_system
>>> a, b = paper_system("line", n=5), paper_system("line", n=5)
>>> system_sha256(a) == system_sha256(b)
True
>>> system_sha256(a) == system_sha256(a.with_(sigma0=0.5))
False
>>> sorted(provenance(system=a, command="netlqr verify --example line"))
['command', 'created', 'spec_sha256', 'version']
"""
from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import shlex
import sys
from typing import Any

from . import __version__

__all__ = ["canonical_system_json", "system_sha256", "file_sha256", "utc_now", "current_command", "provenance"]


def canonical_system_json(system: Any) -> str:
    """The canonical JSON text of ``system`` (what :func:`system_sha256` hashes)."""
    from .spec import system_to_dict

    return json.dumps(system_to_dict(system), sort_keys=True, separators=(",", ":"), allow_nan=False)


def system_sha256(system: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of ``system``."""
    return hashlib.sha256(canonical_system_json(system).encode("utf-8")).hexdigest()


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 (hex) of a file's bytes (equal to ``sha256sum PATH``)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def utc_now() -> str:
    """The UTC time now in ISO 8601, to the second (``2026-12-20T16:00:00Z``)."""
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def current_command() -> str:
    """The command line of this process as a user would type it (``netlqr verify ...``), or
    ``"python"`` plus the script name when the library is used from Python."""
    argv = list(sys.argv)
    prog = os.path.basename(argv[0]) if argv and argv[0] else "python"
    if prog in ("netlqr", "__main__.py") or prog.endswith("netlqr"):
        return shlex.join(["netlqr", *argv[1:]])
    return shlex.join(["python", *([a for a in argv if a] or ["-c"])])


def provenance(*, system: Any = None, spec_path: str | os.PathLike | None = None,
               command: str | None = None, created: str | None = None) -> dict:
    """The provenance record ``{"command", "version", "spec_sha256", "created"}``.

    ``spec_sha256`` is the hash of the file at ``spec_path`` when one is given, else of the
    canonical ``system`` (``None`` when neither is given, for results that check no system).
    ``created`` is the UTC time in ISO 8601, to the second.
    """
    if spec_path is not None:
        digest: str | None = file_sha256(spec_path)
    elif system is not None:
        digest = system_sha256(system)
    else:
        digest = None
    if created is None:
        created = utc_now()
    return {"command": command if command is not None else current_command(), "version": __version__,
            "spec_sha256": digest, "created": created}
