"""Per-system structure and the closed-loop solver of one controller: the machinery under :mod:`netlqr_theory.lqr`.

* :class:`Structure` (one per system, cached weakly by :func:`structure`): whether ``B, Q, R, Psi``
  are ``c I``, diagonal or dense (so that they are applied as scalings, not products), the
  supports of the local costs ``Q_i, R_i``, and the eigenbasis of an exactly symmetric ``A``, a
  warm start for every nearly symmetric closed loop ``A_K = A - B K`` (checked, never trusted);
* :func:`stabilizing_solver`: the prepared :class:`~netlqr_theory.mateqn.LyapunovSolver` of ``A_K``,
  raising :class:`~netlqr_theory.errors.UnstableControllerError` when ``rho(A_K) >= 1``;
* :func:`eig_terms`, :func:`eig_cost`: on the eigh path (``A_K = V diag(lambda) V^T``),
  ``P_K`` and ``Xi_K`` in the eigenbasis, ``tilde P_ij = tilde M_ij / (1 - lambda_i lambda_j)``,
  and the two forms of ``C(K)``.

The results depend only on ``(system, K)``: the cached data is a function of the system.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.examples import paper_system
>>> sys = paper_system("line", n=4)
>>> st = structure(sys)
>>> st is structure(sys), st.B.kind
(True, 'scalar')
>>> s = stabilizing_solver(sys, st, as_gain(sys, sys.K0))
>>> P = s.solve_left(sys.Q)
>>> bool(np.allclose(P, sys.Q + sys.A.T @ P @ sys.A))
True
"""
from __future__ import annotations

import weakref
from typing import Any

import numpy as np

from . import mateqn
from .errors import UnstableControllerError
from .system import NetworkedSystem, as_matrix


# ------------------------------------------------------------------ structure of B, Q, R, Psi
class _Mat:
    """A matrix with its detected structure: ``"scalar"`` (``c I``), ``"diag"`` or ``"dense"``."""

    __slots__ = ("X", "kind", "c", "d")

    def __init__(self, X: np.ndarray) -> None:
        self.X = X
        self.c = 0.0
        self.d = None
        square = X.shape[0] == X.shape[1]
        if square and np.count_nonzero(X) == np.count_nonzero(np.diag(X)):
            d = np.diag(X).copy()
            if np.all(d == d[0]):
                self.kind, self.c = "scalar", float(d[0])
            else:
                self.kind, self.d = "diag", d
        else:
            self.kind = "dense"

    def left(self, Y: np.ndarray) -> np.ndarray:
        """``X @ Y``."""
        if self.kind == "scalar":
            return Y if self.c == 1.0 else self.c * Y
        if self.kind == "diag":
            return self.d[:, None] * Y
        return self.X @ Y

    def tleft(self, Y: np.ndarray) -> np.ndarray:
        """``X^T @ Y``."""
        if self.kind == "dense":
            return self.X.T @ Y
        return self.left(Y)

    def congruence(self, V: np.ndarray) -> np.ndarray:
        """``V^T X V`` for an orthogonal ``V`` (``c I`` when ``X = c I``)."""
        if self.kind == "scalar":
            return self.c * np.eye(V.shape[1])
        if self.kind == "diag":
            return V.T @ (self.d[:, None] * V)
        return V.T @ (self.X @ V)


class Structure:
    """Per-system data computed once: structure of B, Q, R, Psi and the supports of Q_i, R_i."""

    __slots__ = ("B", "Q", "R", "Psi", "trR", "local", "basis", "basis_done", "A", "a_eig", "__weakref__")

    def __init__(self, system: NetworkedSystem) -> None:
        self.B, self.Q, self.R, self.Psi = (_Mat(system.B), _Mat(system.Q), _Mat(system.R), _Mat(system.Psi))
        self.trR = float(np.trace(system.R))
        self.local = None
        # eigenbasis of a symmetric A: a warm start for every nearly symmetric closed loop (it is
        # checked, never trusted).  It depends on the system only, so results depend only on (system, K).
        self.basis = None
        self.basis_done = False
        self.a_eig = None
        self.A = system.A

    def a_eigh(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``numpy.linalg.eigh(A)`` for an exactly symmetric ``A`` (computed once), else ``None``."""
        if not self.basis_done:
            if np.array_equal(self.A, self.A.T):
                self.a_eig = np.linalg.eigh(self.A)
                self.basis = self.a_eig[1]
            self.basis_done = True
        return self.a_eig

    def solver(self, F: np.ndarray) -> mateqn.LyapunovSolver:
        hint = None
        if self._nearly_symmetric(F):
            self.a_eigh()
            hint = self.basis
        return mateqn.LyapunovSolver(F, basis=hint)

    @staticmethod
    def _nearly_symmetric(F: np.ndarray) -> bool:
        D = F - F.T
        return float(np.einsum("ij,ij->", D, D)) <= 1e-20 * float(np.einsum("ij,ij->", F, F))

    def local_supports(self, system: NetworkedSystem) -> list[tuple]:
        """For each agent: (x index of Q_i's support, Q_i on it, u index of R_i's support, R_i on it, tr R_i)."""
        if self.local is None:
            LQ, LR = system.local_Q, system.local_R
            if hasattr(LQ, "compact") and hasattr(LR, "compact"):     # stored by supports: no dense matrices
                parts = [(LQ.support(i), LQ.compact(i), LR.support(i), LR.compact(i)) for i in range(len(LQ))]
            else:
                parts = []
                for Qi, Ri in zip(LQ, LR):
                    xi = np.flatnonzero(np.any(Qi != 0, axis=0) | np.any(Qi != 0, axis=1))
                    ui = np.flatnonzero(np.any(Ri != 0, axis=0) | np.any(Ri != 0, axis=1))
                    parts.append((xi, Qi[np.ix_(xi, xi)], ui, Ri[np.ix_(ui, ui)]))
            self.local = [(xi, Qs, ui, Rs, float(np.trace(Rs))) for xi, Qs, ui, Rs in parts]
        return self.local


_STRUCTURES: "weakref.WeakKeyDictionary[NetworkedSystem, Structure]" = weakref.WeakKeyDictionary()


def structure(system: NetworkedSystem) -> Structure:
    """The :class:`Structure` of ``system``, computed once and kept while the system lives."""
    st = _STRUCTURES.get(system)
    if st is None:
        st = _STRUCTURES[system] = Structure(system)
    return st


def as_gain(system: NetworkedSystem, K: Any) -> np.ndarray:
    """``K`` validated as a finite ``d_u x d_x`` matrix (:func:`~netlqr_theory.system.as_matrix`)."""
    return as_matrix(K, "K", (system.d_u, system.d_x))


def closed_loop_of(system: NetworkedSystem, st: Structure, K: np.ndarray) -> np.ndarray:
    """``A_K = A - B K`` (``B K`` applied as a scaling when ``B`` is ``c I`` or diagonal)."""
    return system.A - st.B.left(K)


def stabilizing_solver(system: NetworkedSystem, st: Structure, K: np.ndarray) -> mateqn.LyapunovSolver:
    """The prepared solver of ``A_K``; raises :class:`~netlqr_theory.errors.UnstableControllerError` if ``rho(A_K) >= 1``."""
    solver = st.solver(closed_loop_of(system, st, K))
    if not solver.stable:
        rho = solver.spectral_radius
        raise UnstableControllerError(f"K does not stabilize: rho(A - B K) = {rho:.6g} >= 1",
                                      spectral_radius=rho)
    return solver


# ------------------------------------------------------------------ the core computation
class EigTerms:
    """Eigenbasis quantities of one stabilizing K on the eigh path (``~`` = in the eigenbasis)."""

    __slots__ = ("KV", "RKV", "Mt", "Pt", "Psit", "Xt", "xd", "BV", "Y")


def eig_terms(system: NetworkedSystem, st: Structure, K: np.ndarray, s: mateqn.LyapunovSolver,
              *, gradient: bool) -> EigTerms:
    """``P_K``, ``Xi_K`` (and with ``gradient``, ``E_K V``) in the eigenbasis ``V`` of a symmetric ``A_K``."""
    V, lam = s.V, s.lam
    t = EigTerms()
    t.KV = K @ V
    t.RKV = st.R.left(t.KV)
    Mt = t.KV.T @ t.RKV
    if st.Q.kind == "scalar":
        Mt.flat[:: Mt.shape[0] + 1] += st.Q.c
    else:
        Mt += st.Q.congruence(V)
    t.Mt = Mt
    t.Pt = s.divide(Mt)
    if st.Psi.kind == "scalar":
        # V^T Psi V = c I, so Xi is diagonal in the eigenbasis
        t.Psit = None
        t.xd = st.Psi.c / (1.0 - lam * lam)
        t.Xt = None
    else:
        t.Psit = st.Psi.congruence(V)
        t.Xt = s.divide(t.Psit)
        t.xd = None
    if gradient:
        t.BV = st.B.tleft(V)                       # B^T V
        t.Y = t.RKV - (t.BV @ t.Pt) * lam           # E_K V = (R K - B^T P_K A_K) V
    return t


def eig_cost(t: EigTerms, st: Structure, sigma0: float) -> tuple[float, float]:
    """``(tr(P_K Psi) + sigma0^2 tr R, tr((Q + K^T R K) Xi_K) + sigma0^2 tr R)`` from :func:`eig_terms`."""
    noise = sigma0 ** 2 * st.trR
    if t.xd is not None:
        c1 = st.Psi.c * float(np.trace(t.Pt))
        c2 = float(np.dot(np.diag(t.Mt), t.xd))
    else:
        c1 = float(np.sum(t.Pt * t.Psit))
        c2 = float(np.sum(t.Mt * t.Xt))
    return c1 + noise, c2 + noise


def times_Xt(Y: np.ndarray, t: EigTerms) -> np.ndarray:
    """``Y tilde Xi`` (``Xi_K`` in the eigenbasis; a scaling when ``Psi = c I``)."""
    return Y * t.xd if t.xd is not None else Y @ t.Xt


__all__ = ["Structure", "structure", "as_gain", "closed_loop_of", "stabilizing_solver", "EigTerms", "eig_terms",
           "eig_cost", "times_Xt"]
