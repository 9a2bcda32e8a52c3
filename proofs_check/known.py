"""Known instances: the library's own counterexamples and the hard cases, run by every entry that applies.

Each :class:`Known` names where it comes from (a page of ``docs/`` or a test), what makes it hard,
and builds a :class:`~proofs_check.instances.Case`.  The runner adds them to every entry whose
instances are cases (:func:`proofs_check.runner.run_entry`, ``Instances.known``); an entry whose
hypotheses fail on one says so in its counts, never silently.

* ``smoothness counterexample`` -- docs/theory/smoothness.md: one agent, two states, ill-conditioned
  ``Q = diag(0.003, 0.08)``; the Hessian norm of C at K0 is 252.4, L-bar as printed 85.7;
* ``ill-conditioned Q and R`` -- a 3-agent line with ``cond(Q) = 1e6`` and ``cond(R) = 1e4``;
* ``near-marginal closed loop`` -- a 3-agent line with ``rho(A - BK) = 0.995``;
* ``non-normal closed loop`` -- a 2-agent line whose closed loop is a scaled Jordan-like block
  (transient growth ``||(A - BK)^t|| >> rho^t``);
* ``weak B, ill-conditioned R`` -- one agent, ``B = 0.01 I``, ``R = diag(1e-3, 10)``: reading ``sigma_n`` as the
  smallest eigenvalue gives L-bar = 0.385 while the Hessian norm at K0 is 27.5, and C rises at eta = 1/L-bar;
* ``two decoupled agents`` -- the fixed instance of ``equ: bound on CKbf``'s counterexample
  (line(2), A = 0.5 I, B = 1.5 I, Q = R = Psi = I, K = 0);

>>> [k.name for k in KNOWN][:2]
['smoothness counterexample (docs/theory/smoothness.md)', 'ill-conditioned Q and R (cond 1e6, 1e4)']
>>> c = known_cases()[0]
>>> c.system.n, c.system.d_x, float(c.system.Q[0, 0])
(1, 2, 0.003)
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Known:
    name: str
    source: str
    why: str
    build: Callable[[], object]


def _smoothness():
    from netlqr_theory.graphs import line
    from netlqr_theory.system import NetworkedSystem

    from .instances import PAPER_ETA, Case

    A = np.array([[-0.9, -0.37], [0.16, -0.01]])
    s = NetworkedSystem(line(1), A, 0.3 * np.eye(2), np.diag([0.003, 0.08]), np.diag([1.4, 6.0]), Psi=5 * np.eye(2),
                        state_dims=(2,), input_dims=(2,), name="smoothness counterexample")
    return Case(s, s.K0, r=0, kappa=0, eta=PAPER_ETA, name=KNOWN[0].name, extra={"known": KNOWN[0].source})


def _ill_conditioned():
    from netlqr_theory.graphs import line
    from netlqr_theory.system import NetworkedSystem

    from .instances import PAPER_ETA, Case

    A = np.array([[0.5, 0.2, 0.0], [0.2, 0.5, 0.2], [0.0, 0.2, 0.5]])
    s = NetworkedSystem(line(3), A, np.eye(3), np.diag([1e-3, 1.0, 1e3]), np.diag([1e-2, 1.0, 1e2]), Psi=np.eye(3),
                        sigma0=0.1, name="ill-conditioned Q and R")
    return Case(s, np.zeros((3, 3)), r=1, kappa=1, eta=PAPER_ETA, name=KNOWN[1].name, extra={"known": KNOWN[1].source})


def _near_marginal():
    from netlqr_theory.graphs import line
    from netlqr_theory.system import NetworkedSystem

    from .instances import PAPER_ETA, Case

    A = np.array([[0.995, 0.1, 0.0], [0.0, 0.9, 0.1], [0.0, 0.0, 0.9]])
    s = NetworkedSystem(line(3), A, 0.5 * np.eye(3), np.eye(3), np.eye(3), Psi=np.eye(3), sigma0=0.1,
                        name="near-marginal closed loop")
    return Case(s, np.zeros((3, 3)), r=1, kappa=1, eta=PAPER_ETA, name=KNOWN[2].name, extra={"known": KNOWN[2].source})


def _non_normal():
    from netlqr_theory.graphs import line
    from netlqr_theory.system import NetworkedSystem

    from .instances import PAPER_ETA, Case

    A = np.array([[0.6, 3.0], [0.0, 0.6]])
    s = NetworkedSystem(line(2), A, np.eye(2), np.eye(2), np.eye(2), Psi=np.eye(2), sigma0=0.1,
                        name="non-normal closed loop")
    return Case(s, np.zeros((2, 2)), r=1, kappa=0, eta=PAPER_ETA, name=KNOWN[3].name, extra={"known": KNOWN[3].source})


def _weak_b():
    from netlqr_theory.graphs import line
    from netlqr_theory.system import NetworkedSystem

    from .instances import PAPER_ETA, Case

    A = np.array([[0.5, 0.1], [0.0, 0.4]])
    s = NetworkedSystem(line(1), A, 0.01 * np.eye(2), np.eye(2), np.diag([1e-3, 10.0]), Psi=np.eye(2),
                        state_dims=(2,), input_dims=(2,), name="weak B, ill-conditioned R")
    k = KNOWN[5]
    return Case(s, s.K0, r=0, kappa=0, eta=PAPER_ETA, name=k.name, extra={"known": k.source})


def _decoupled():
    from .checks.common import diagonal_case

    c = diagonal_case(0.5, 1.5)
    c.name = KNOWN[4].name
    c.eta = 0.001
    c.extra["known"] = KNOWN[4].source
    return c


KNOWN: tuple[Known, ...] = (
    Known("smoothness counterexample (docs/theory/smoothness.md)", "docs/theory/smoothness.md",
          "Q = diag(0.003, 0.08): the printed L-bar (divided by lambda_max(Q)) is below the Hessian norm", _smoothness),
    Known("ill-conditioned Q and R (cond 1e6, 1e4)", "issue 15: ill-conditioned cases",
          "sigma_1(Q) = 1e-3 against sigma_n(Q) = 1e3", _ill_conditioned),
    Known("near-marginal closed loop (rho(A - BK) = 0.995)", "issue 15: near-marginal cases",
          "K = 0 and rho(A) = 0.995: the Lyapunov sums converge slowly", _near_marginal),
    Known("non-normal closed loop (||A - BK|| = 3.1, rho = 0.6)", "issue 15: non-normal cases",
          "transient growth of (A - BK)^t far above rho^t", _non_normal),
    Known("two decoupled agents, A = 0.5 I, B = 1.5 I (counterexample of equ: bound on CKbf)",
          "proofs_check.checks.lqr_facts (equ: bound on CKbf)", "a one-step bound with the spectral norm fails",
          _decoupled),
    Known("weak B, ill-conditioned R (sigma_n read as the smallest eigenvalue)", "proofs_check.known",
          "B = 0.01 I, R = diag(1e-3, 10): L-bar with lambda_min(R), lambda_min(Q) is 70 times below the Hessian norm",
          _weak_b),
)


@lru_cache(maxsize=1)
def known_cases() -> tuple:
    """The known instances as cases (built once per process)."""
    return tuple(k.build() for k in KNOWN)


def adapt(case, cls, proto=None, *, cache: bool = True):
    """``case`` as an instance of the entry's case class ``cls`` (same system, controller and ranges).

    Entries built on cases with a specific step size keep their own ``eta`` (``proto.eta``) when the
    case has none.  ``cache``: reuse the adapted object (the known cases; their lazy quantities are
    then computed once per process).
    """
    if type(case) is cls:
        return case
    key = (cls, getattr(proto, "eta", None))
    memo = case.extra.setdefault("_adapted", {}) if cache else {}   # owned by the known case itself
    if key in memo:
        return memo[key]
    eta = case.eta if case.eta is not None else getattr(proto, "eta", None)
    out = cls(case.system, case.K, r=case.r, kappa=case.kappa, eta=eta, name=case.name, paper=False,
              extra={k: v for k, v in case.extra.items() if not k.startswith("_")})
    if cache:
        memo[key] = out
    return out


__all__ = ["Known", "KNOWN", "known_cases", "adapt"]
