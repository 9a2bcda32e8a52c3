"""Small helpers shared by the checks (norms, eigenvalues, Monte-Carlo tests)."""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Iterable

import numpy as np

from ..model import Conclusion, Decision, Entry, Hypothesis, Instances, decide_lt, stmt

FAIL_Z = 2.0  # a Monte-Carlo z-score beyond FAIL_Z times the threshold is a failure; between: undecided


def norm2(M: np.ndarray) -> float:
    """Spectral norm (largest singular value)."""
    M = np.asarray(M, float)
    return float(np.linalg.norm(M, 2)) if M.size else 0.0


def sig1(S: np.ndarray) -> float:
    """``sigma_1``: the smallest eigenvalue of a symmetric matrix (the paper's order)."""
    return float(np.linalg.eigvalsh(0.5 * (S + S.T))[0])


def sign(S: np.ndarray) -> float:
    """``sigma_n``: the largest eigenvalue of a symmetric matrix."""
    return float(np.linalg.eigvalsh(0.5 * (S + S.T))[-1])


def rng_for(*keys: Any) -> np.random.Generator:
    """A generator seeded from the keys (checks are reproducible)."""
    import zlib

    seed = zlib.crc32("\x1f".join(str(k) for k in keys).encode())
    return np.random.default_rng(seed)


def spectral_radius(M: np.ndarray) -> float:
    return float(np.abs(np.linalg.eigvals(M)).max()) if np.asarray(M).size else 0.0


STABLE = Hypothesis("K stabilizes: rho(A - B K) < 1",
                    lambda c: decide_lt(spectral_radius(c.system.A - c.system.B @ c.K), 1.0, rtol=1e-12,
                                        what="rho(A - B K)"))


def in_Mr() -> Hypothesis:
    def test(c) -> Decision:
        out = float(np.abs(np.where(c.system.mask(c.r), 0.0, c.K)).max()) if c.K.size else 0.0
        return Decision(out == 0.0, -out, {"max entry outside M^r": out})
    return Hypothesis("K in M^r", test)


IN_MR = in_Mr()


def z_test(mean: np.ndarray, se: np.ndarray, target: np.ndarray, *, count: int | None = None,
           threshold: float | None = None, **detail: Any) -> Decision:
    """Monte-Carlo agreement: the largest ``|mean - target| / se`` against a Bonferroni-style threshold.

    Holds below the threshold (default ``sqrt(2 log(2 m / 1e-6))`` for ``m``
    entries, a family-wise false alarm below 1e-6), fails beyond
    ``FAIL_Z`` times it, undecided in between.
    """
    mean, se, target = (np.asarray(v, float).ravel() for v in (mean, se, target))
    m = count or mean.size
    thr = threshold or math.sqrt(2 * math.log(2 * m / 1e-6))
    # a standard error below rounding (a constant sample) is replaced by the rounding level
    se = np.maximum(se, 1e-12 * (np.abs(target) + np.abs(mean)) + 1e-300)
    z = np.abs(mean - target) / se
    zmax = float(z.max()) if z.size else 0.0
    k = int(np.argmax(z)) if z.size else 0
    d = dict(detail, max_z=zmax, threshold=thr, samples_entry=k,
             estimate=float(mean[k]) if z.size else None, target=float(target[k]) if z.size else None)
    if zmax <= thr:
        return Decision(True, thr - zmax, d)
    if zmax > FAIL_Z * thr:
        return Decision(False, thr - zmax, d)
    return Decision(None, thr - zmax, d, reason="Monte-Carlo z-score between the threshold and the failure level")


def diagonal_case(a: float = 0.5, b: float = 1.0, *, offset: float = 0.0, r: int = 0, name: str | None = None):
    """Two decoupled agents on a line: A = a I, B = b I, Q = R = Psi = I, K = K* + offset I (a fixed instance)."""
    from netlqr_theory.graphs import line
    from netlqr_theory.lqr import optimal_controller
    from netlqr_theory.system import NetworkedSystem

    from ..instances import Case

    I = np.eye(2)
    s = NetworkedSystem(line(2), a * I, b * I, I, I, Psi=I, name="two decoupled agents")
    K = optimal_controller(s).K + offset * I if offset else np.zeros((2, 2))
    return Case(s, K, r=r, kappa=0, name=name or f"line(2), A = {a} I, B = {b} I, Q = R = Psi = I, "
                f"K = {'K* + ' + str(offset) + ' I' if offset else '0'}")


def make(label: str, kind: str, reading: str, statement: str, hypotheses: Iterable[Hypothesis],
         conclusion_text: str, conclusion: Callable[[Any], Decision], **fields: Any) -> Entry:
    """Build an :class:`Entry`: the statement, its hypotheses and its conclusion, and by keyword the
    fields of :class:`~proofs_check.model.Instances` (``paper``, ``generated``, ``explicit``, ``known``)
    and of :class:`~proofs_check.model.Entry` (``requires``, ``finding``, ``derivation``, ``mutants``,
    ``severity``, ``consequence``, ``norm``, ``sides``, ``constant``), each with the dataclass's default.

    Raises
    ------
    TypeError
        For a keyword that is neither (a mistake in a registry module, not user input).
    """
    where = {k: fields.pop(k) for k in _INSTANCE_FIELDS if k in fields}
    for k in ("mutants", "sides"):
        if k in fields:
            fields[k] = tuple(fields[k])
    return Entry(label=label, kind=kind, reading=reading, statement=statement, hypotheses=tuple(hypotheses),
                 conclusion=Conclusion(conclusion_text, conclusion), instances=Instances(**where), **fields)


#: The keywords of :func:`make` that say where the instances come from.
_INSTANCE_FIELDS = tuple(f.name for f in dataclasses.fields(Instances))


def rng_range(name: str, k: int) -> int:
    """A range (hops) of the statement, ``k`` as printed or moved by the mutant parameter ``name``
    (``{"range": -1}``: one hop less)."""
    return k + int(stmt(name, 0))


__all__ = ["diagonal_case", "norm2", "sig1", "sign", "rng_for", "spectral_radius", "STABLE", "IN_MR", "z_test", "make", "FAIL_Z", "rng_range"]
