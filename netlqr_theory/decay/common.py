"""What the decay checks share: verdict words, argument checks, JSON values.

``VERDICTS`` are the four verdict words; :func:`check_int`, :func:`kappa_list`
and :func:`as_controller` check the arguments of the checks; :func:`to_json`
turns a result into plain JSON values (non-finite floats become ``None``).

>>> to_json({"a": (1, float("inf"), np.float64(0.5))})
{'a': [1, None, 0.5]}
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..errors import InputError
from ..system import as_matrix

VERDICTS = ("holds", "violated", "vacuous", "inconclusive")
LEMMA1_READINGS = ("exact", "within", "literal")


# ----------------------------------------------------------------- helpers
def as_controller(system: Any, K: Any) -> np.ndarray:
    return as_matrix(K, "K", (system.d_u, system.d_x))


def check_int(v: Any, name: str, lo: int = 0) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise InputError(f"{name} must be an integer >= {lo}, got {v!r}", culprit=name)
    return int(v)


def max_distance(graph: Any) -> int:
    D = graph.dist
    return int(D[np.isfinite(D)].max())


def kappa_list(kappas: Sequence[int] | None, default: Sequence[int], name: str = "kappas") -> tuple[int, ...]:
    if kappas is None:
        return tuple(int(k) for k in default)
    out = tuple(sorted({check_int(k, name) for k in kappas}))
    return out


def to_json(x: Any) -> Any:
    """Plain JSON value: python floats (non-finite -> None), ints, lists, dicts."""
    if isinstance(x, dict):
        return {str(k): to_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_json(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if np.isfinite(x) else None
    return x

__all__ = ["VERDICTS", "LEMMA1_READINGS", "as_controller", "check_int", "max_distance", "kappa_list", "to_json"]
