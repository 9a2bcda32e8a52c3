"""Provenance of every report, table, figure and sweep export.

A result a reader can cite says how it was made: the command, the code that
made it, the SHA-256 of what was checked, the time and the numerical stack.
The code is named by :func:`code_identity`: the version (from the repository,
setuptools-scm) and the SHA-256 of the installed source files of the
distribution's packages (``netlqr_theory`` and ``proofs_check``), read from
where they were imported, so it works alike from a checkout, an editable
install or a wheel, and changes with any edit of a source file even when the
version does not.  The stack is :func:`environment`: Python, numpy, scipy,
python-flint, cvxpy, Clarabel, SCS and the BLAS libraries loaded
(threadpoolctl: their implementation, version and thread count).  What was checked is a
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
['code', 'command', 'created', 'environment', 'spec_sha256', 'version']
>>> ident = code_identity()
>>> ident["version"] == __version__ and len(ident["source_sha256"]) == 64
True
"""
from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import importlib.util
import json
import logging
import os
import platform
import shlex
import sys
from pathlib import Path
from typing import Any

from . import __version__

__all__ = ["canonical_system_json", "system_sha256", "file_sha256", "utc_now", "current_command", "provenance",
           "SOURCE_PACKAGES", "source_files", "source_sha256", "code_identity", "environment", "STACK"]

logger = logging.getLogger(__name__)

#: The packages of the distribution whose source files name the code (:func:`source_sha256`).
SOURCE_PACKAGES = ("netlqr_theory", "proofs_check")
#: Suffixes of the files hashed: the code and the package data it reads.
_SOURCE_SUFFIXES = (".py", ".json")
#: Generated at build time from the repository (it holds the version, recorded on its own).
_GENERATED = ("netlqr_theory/_version.py",)
#: The numerical stack recorded by :func:`environment`: distribution names as pip knows them.
STACK = ("numpy", "scipy", "python-flint", "cvxpy", "clarabel", "scs", "threadpoolctl")


def source_files(packages: tuple[str, ...] = SOURCE_PACKAGES) -> dict[str, Path]:
    """``{path relative to the packages' parent, as posix: file}`` of every source file of ``packages``,
    found where Python imports them from (not imported; a package not found is left out)."""
    out: dict[str, Path] = {}
    for name in packages:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            logger.info("code identity: the package %s is not installed; its files are not hashed", name)
            continue
        for root in spec.submodule_search_locations:
            base = Path(root)
            for path in base.rglob("*"):
                if path.suffix in _SOURCE_SUFFIXES and path.is_file() and "__pycache__" not in path.parts:
                    rel = f"{name}/{path.relative_to(base).as_posix()}"
                    if rel not in _GENERATED:
                        out[rel] = path
    return dict(sorted(out.items()))


def source_sha256(packages: tuple[str, ...] = SOURCE_PACKAGES) -> str:
    """SHA-256 (hex) over the source files of ``packages``: each file's relative path and the SHA-256
    of its bytes, in path order.  Any edit, addition, removal or rename of a source file changes it."""
    h = hashlib.sha256()
    for rel, path in source_files(packages).items():
        h.update(f"{rel}\0{file_sha256(path)}\n".encode())
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def _identity() -> tuple[str, str]:
    return __version__, source_sha256()


def code_identity() -> dict:
    """The code that makes a result: ``{"version", "source_sha256"}`` (see the module docstring).

    Hashed once per process (the code a process runs is the code it imported).  It is part of every
    sweep run's key, of ``reproduce.json`` and of every :func:`provenance` record.
    """
    version, digest = _identity()
    return {"version": version, "source_sha256": digest}


def _dist_version(name: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return None


def _blas() -> list[dict]:
    """The BLAS libraries loaded (numpy's and scipy's), as threadpoolctl sees them."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        logger.warning("threadpoolctl is not installed: the provenance records no BLAS library")
        return []
    import numpy  # noqa: F401  (load the BLAS libraries first)
    import scipy.linalg  # noqa: F401

    keys = ("internal_api", "version", "num_threads", "threading_layer", "architecture")
    return [{**{k: info.get(k) for k in keys}, "library": os.path.basename(str(info.get("filepath", "")))}
            for info in threadpool_info() if info.get("user_api") == "blas"]


def environment() -> dict:
    """The numerical stack of this process: ``{"python", "platform", "packages": {name: version},
    "blas": [{internal_api, version, num_threads, threading_layer, architecture, library}]}``
    (a package not installed has version ``None``)."""
    return {"python": platform.python_version(), "platform": platform.platform(),
            "packages": {name: _dist_version(name) for name in STACK}, "blas": _blas()}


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
    """The provenance record ``{"command", "version", "code", "environment", "spec_sha256", "created"}``.

    ``code`` is :func:`code_identity`, ``environment`` :func:`environment`.  ``spec_sha256`` is the
    hash of the file at ``spec_path`` when one is given, else of the canonical ``system`` (``None``
    when neither is given, for results that check no system).  ``created`` is the UTC time in
    ISO 8601, to the second.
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
            "code": code_identity(), "environment": environment(), "spec_sha256": digest, "created": created}
