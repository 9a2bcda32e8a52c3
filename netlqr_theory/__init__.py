"""netlqr-theory: executable, certified checks of the theory of distributed
policy gradient for networked LQR (Yan & Shen, arXiv:2403.03055).

The top-level names are imported lazily so that ``import netlqr_theory`` (and
``netlqr --help``) stays fast.  Importing the library leaves the process's BLAS
thread pools alone; ``nt.limit_threads()`` limits them (the ``netlqr`` command
line does, to ``NETLQR_NUM_THREADS``, default 1; see :mod:`netlqr_theory._threads`).

>>> import netlqr_theory as nt
>>> sys = nt.paper_system("line", n=9)
>>> opt = nt.optimal_controller(sys)
>>> bool(nt.cost(sys, opt.K) <= nt.cost(sys, sys.K0))
True
"""
from __future__ import annotations

import importlib
import logging
from typing import Any


def _read_version() -> str:
    """The version, from one source: the repository (setuptools-scm writes ``_version.py`` when the
    package is built or installed; an installed distribution's metadata says the same)."""
    try:
        from ._version import version
        return str(version)
    except ImportError:
        pass
    try:
        from importlib.metadata import PackageNotFoundError, version as dist_version
        try:
            return dist_version("netlqr-theory")
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    return "0.0.0+unknown"      # a source tree never built nor installed


__version__ = _read_version()

#: The library's logger (progress and fallbacks); silent unless the application configures logging.
logger = logging.getLogger("netlqr_theory")
logger.addHandler(logging.NullHandler())

_LAZY = {
    "NetworkedSystem": "netlqr_theory.system",
    "NetworkGraph": "netlqr_theory.graphs",
    "BlockPartition": "netlqr_theory.blocks",
    "cost": "netlqr_theory.lqr",
    "gradient": "netlqr_theory.lqr",
    "projected_gradient": "netlqr_theory.lqr",
    "evaluate": "netlqr_theory.lqr",
    "optimal_controller": "netlqr_theory.lqr",
    "local_costs": "netlqr_theory.lqr",
    "paper_system": "netlqr_theory.examples",
    "load_system": "netlqr_theory.spec",
    "save_system": "netlqr_theory.spec",
    "verify": "netlqr_theory.report",
    "Report": "netlqr_theory.report",
    "stabilizing_controller": "netlqr_theory.stabilize",
    "limit_threads": "netlqr_theory._threads",
    "code_identity": "netlqr_theory.provenance",
}

__all__ = sorted(_LAZY) + ["__version__", "logger"]


def __getattr__(name: str) -> Any:
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'netlqr_theory' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
