"""The localized policy gradient of ``lem:gradient_approximation`` (estimator (a) of ``alg:main``).

Agent ``i`` of Algorithm 1 (``alg:main``) updates its row block ``K_i`` with

    h_i(K) = (1/n) sum_{j in N_i^kappa} grad_{K_i} C_j(K),     projected onto M^r,

the gradient of the costs it can hear about within ``kappa`` hops.  This is the
paper's ``hat h_i`` when the truncated Q functions ``Q^j_{K,kappa}`` are exact:
by the policy gradient theorem (``lem:policy gradient theorem``) applied to the
local cost ``C_j``, ``grad_{K_i} C_j = E[Q_K^j(x, u) grad_{K_i} log pi_{K_i}]``
(see ``docs/algorithm.md``).

Structure used (derived here).  With ``F = A - B K``, ``B`` and every ``R_j`` in
``M^0``,

    sum_{j in N_i^kappa} [grad C_j]_i = 2 ( [R_i]_ii K_i - [B]_ii^T [S_i]_{i,:} F ) Xi_K,

where ``S_i = sum_{j in N_i^kappa} P_K^j`` solves the single Lyapunov equation
``S_i = M_(i) + F^T S_i F`` with ``M_(i) = sum_{j in N_i^kappa} (Q_j + K^T R_j K)``.
Only the row block ``[S_i]_{i,:}`` is needed.

Examples
--------
>>> import numpy as np
>>> from netlqr_theory.examples import paper_system
>>> from netlqr_theory import lqr
>>> sys = paper_system("line", n=6)
>>> K = 0.1 * sys.project(np.ones((6, 6)), 1)
>>> h = localized_gradient(sys, K, kappa=5, r=5)     # kappa = r = diameter
>>> bool(np.allclose(h, lqr.gradient(sys, K), rtol=1e-10, atol=1e-12))
True
"""
from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from . import lqr, mateqn
from .errors import InputError, UnstableControllerError
from .validate import check_range
from .localized_plan import prefix_plan
from .lqr_structure import structure
from .system import NetworkedSystem, as_matrix

#: Largest accepted ``||V||_F ||V^{-1}||_F / d`` of the closed loop's eigenvector matrix;
#: beyond it (a nearly defective closed loop) the per-agent Lyapunov solves are used.
EIGENVECTOR_CONDITION_LIMIT = 1e6
#: Largest accepted relative Lyapunov residual of the spectral solution.
RESIDUAL_LIMIT = 1e-9
#: Source agents processed together in the batched neighbourhood products.
CHUNK = 6
#: Largest scratch array (in doubles, 16 MB) of one block of sources in the neighbourhood products.
BLOCK_DOUBLES = 1 << 21


_GEEV_LWORK: dict[int, int] = {}


def _lapack():
    from scipy.linalg import lapack

    return lapack


def _geev_lwork(d: int) -> int:
    """Optimal workspace of ``dgeev`` (right eigenvectors only) for order ``d`` (queried once)."""
    lw = _GEEV_LWORK.get(d)
    if lw is None:
        q = _lapack().dgeev_lwork(d, compute_vl=0, compute_vr=1)
        lw = _GEEV_LWORK[d] = max(int(q[0]), 4 * d, 1)
    return lw


def _check_stable(rho: float) -> None:
    if not rho < 1.0:
        raise UnstableControllerError(f"K does not stabilize: rho(A - B K) = {rho:.6g} >= 1", spectral_radius=rho)


def check_range_float(value: Any, name: str) -> float:
    """A range (``kappa``, ``r``) by :func:`netlqr_theory.validate.check_range` (a non-negative integer,
    or ``inf`` for "no limit"), as the float the estimators compute with."""
    return float(check_range(value, name))


@dataclass(frozen=True, eq=False)
class LocalizedEvaluation:
    """The localized gradient of one controller together with the exact quantities it is compared to.

    Attributes
    ----------
    K : ndarray, shape (d_u, d_x)
    kappa, r : float
        Communication and control range.
    spectral_radius : float
        ``rho(A - B K)``.
    cost : float
        ``C(K) = tr(P_K Psi) + sigma0^2 tr R``.
    P, Xi : ndarray
        ``P_K`` and ``Xi_K``.
    gradient : ndarray
        ``grad C(K) = 2 E_K Xi_K``.
    projected_gradient : ndarray
        ``P_{M^r}(grad C(K))``.
    localized : ndarray
        ``h(K)``: row block ``i`` is ``h_i = P_{M^r}((1/n) sum_{j in N_i^kappa} [grad C_j(K)]_i)``.
    errors : ndarray, shape (n,)
        ``||h_i(K) - [P_{M^r} grad C(K)]_i||_F``.
    residual_P, residual_Xi : float
        Relative residuals of the two Lyapunov equations.
    method : str
        ``"eigh"`` (symmetric closed loop), ``"eig"`` (real spectrum), ``"eig-complex"``,
        ``"reference"`` (one Lyapunov solve per agent, for a nearly defective closed loop), or
        ``"exact:<method>"`` at full range (``"exact:doubling"``, ``"exact:eigh"``, ``"exact:eig"``).
    eigenvector_condition : float
        ``||V||_F ||V^{-1}||_F / d`` of the eigenvector matrix used (1 for ``"eigh"`` and
        ``"exact:eigh"``; ``nan`` for ``"reference"`` and the other exact methods, which use none).
    full_range : bool
        ``kappa`` reaches every agent each agent interacts with (the diameter; on a disconnected
        graph the largest distance within a component, for ``K`` without blocks between them):
        ``sum_{j in N_i^kappa} [grad C_j]_i = n [grad C]_i`` (an identity), so ``localized`` is
        ``P_{M^r} grad C(K)`` without any eigenbasis (:func:`netlqr_theory.lqr.evaluate`) and
        ``errors`` are exactly 0.  ``spectral_radius`` is then computed on first access.
    spectral_radius_computed : float or None
        ``rho(A - B K)`` if already known, else ``None`` (a property that never computes it).
    """

    K: np.ndarray
    kappa: float
    r: float
    _rho: Any
    cost: float
    P: np.ndarray
    Xi: np.ndarray
    gradient: np.ndarray
    projected_gradient: np.ndarray
    localized: np.ndarray
    errors: np.ndarray
    residual_P: float
    residual_Xi: float
    method: str
    eigenvector_condition: float
    full_range: bool = False

    @property
    def spectral_radius(self) -> float:
        """``rho(A - B K)`` (floating point; from an ``lqr.Evaluation`` on first access at full range)."""
        if not isinstance(self._rho, float):
            object.__setattr__(self, "_rho", float(self._rho.spectral_radius))
        return self._rho

    @property
    def spectral_radius_computed(self) -> float | None:
        """``rho(A - B K)`` if it is already known (every path but the full-range ``lqr`` shortcut, or
        ``spectral_radius`` read before), else ``None``; never computes it."""
        if isinstance(self._rho, float):
            return self._rho
        return self._rho.spectral_radius_computed

    def __repr__(self) -> str:
        return (f"LocalizedEvaluation(kappa={self.kappa:g}, r={self.r:g}, cost={self.cost:.6g}, method={self.method!r}, "
                f"full_range={self.full_range}, max error={float(self.errors.max()):.3g})")


class _RealEigenbasis:
    """A real eigen-decomposition ``F = V D W`` (``W = V^{-1}``) with block-diagonal ``D``.

    Columns of ``V`` are ordered ``[R | A_1 B_1 A_2 B_2 ...]``: eigenvectors of the
    ``dR`` real eigenvalues, then for each of the ``c`` complex-conjugate pairs
    ``lambda_p = alpha_p + i beta_p`` (``beta_p > 0``) the real part ``A_p`` and
    the imaginary part ``B_p`` of one eigenvector, side by side.
    ``F [Re v, Im v] = [Re v, Im v] [[alpha, beta], [-beta, alpha]]``.

    In this basis the Lyapunov equations become ``X = C + D^T X D`` (:meth:`left`)
    and ``Y = C + D Y D^T`` (:meth:`right`); for real eigenvalues both are the
    entrywise division ``C_ab / (1 - lambda_a lambda_b)``, and the rows and
    columns of a complex pair are solved through the complex eigen-coordinates
    ``c_p = x_A + i x_B`` (derived here; ``docs/algorithm.md``).  Because the two
    columns of a pair are adjacent, ``x_A + i x_B`` is a complex view of the
    real array, so each strip is one complex product.
    """

    __slots__ = ("V", "W", "lamR", "lamC", "dR", "c", "method", "condition", "spectral_radius",
                 "_Gbulk", "_g", "_g1", "_g2c", "_h")

    @classmethod
    def symmetric(cls, lam: np.ndarray, V: np.ndarray) -> "_RealEigenbasis":
        """The basis of ``F_0 = V diag(lam) V^T`` (``V`` orthogonal), for example a prepared solver's."""
        self = cls()
        self.V, self.W = V, V.T
        self.lamR, self.lamC = lam, np.zeros(0, complex)
        self.method, self.condition = "eigh", 1.0
        return self._weights()

    @classmethod
    def of(cls, F: np.ndarray) -> "_RealEigenbasis":
        if np.array_equal(F, F.T):
            return cls.symmetric(*np.linalg.eigh(F))
        self = cls()
        d = F.shape[0]
        # LAPACK's real form directly: a conjugate pair is two adjacent columns [Re v, Im v] of VR,
        # the one with the positive imaginary part first -- the layout of this basis
        wr, wi, _, VR, info = _lapack().dgeev(F, compute_vl=0, compute_vr=1, lwork=_geev_lwork(d))
        cond = float("inf")
        W = None
        if info == 0:
            # a pair whose imaginary part is below the backward error of the decomposition
            # (d eps ||F||_F) is a numerically repeated real eigenvalue: LAPACK's two columns are
            # then two real eigenvectors of alpha (F [Re v, Im v] = [Re v, Im v] alpha + O(beta)),
            # and the pair costs nothing extra
            tiny = np.abs(wi) <= d * np.finfo(float).eps * float(np.sqrt(np.einsum("ij,ij->", F, F)))
            re = np.flatnonzero((wi == 0) | tiny)
            up = np.flatnonzero((wi > 0) & ~tiny)
            self.lamR = wr[re]
            self.lamC = wr[up] + 1j * wi[up]
            dR, c = re.size, up.size
            V = VR[:, np.concatenate([re, np.stack([up, up + 1], axis=1).ravel()])]
            if dR + 2 * c == d and np.all(wi[up + 1] == -wi[up]):
                try:
                    W = np.linalg.inv(V)
                    cond = float(np.linalg.norm(V) * np.linalg.norm(W) / max(d, 1))
                except np.linalg.LinAlgError:
                    W = None
        else:                                  # no convergence: eigenvalues only, reference path
            lam = np.linalg.eigvals(F)
            self.lamR, self.lamC = np.abs(lam), np.zeros(0, complex)
            V = np.full((d, d), np.nan)
        if W is None or not np.isfinite(cond):
            W, cond = np.full((d, d), np.nan), float("inf")
        self.V, self.W = V, W
        self.method = "eig" if self.lamC.size == 0 else "eig-complex"
        self.condition = cond
        return self._weights()

    def _weights(self) -> "_RealEigenbasis":
        d = self.V.shape[0]
        self.dR, self.c = self.lamR.size, self.lamC.size
        mags = np.concatenate([np.abs(self.lamR), np.abs(self.lamC)])
        self.spectral_radius = float(mags.max()) if mags.size else 0.0
        lR, lC = self.lamR, self.lamC
        GRR = 1.0 / (1.0 - np.multiply.outer(lR, lR))
        if self.c:
            self._Gbulk = np.zeros((d, d))
            self._Gbulk[:self.dR, :self.dR] = GRR
            self._g = 1.0 / (1.0 - np.multiply.outer(lR, lC))                    # real row, pair column
            self._g1 = 1.0 / (1.0 - np.multiply.outer(lC, lC))                   # pair-pair, lambda_p lambda_q
            self._g2c = np.conj(1.0 / (1.0 - np.multiply.outer(lC, np.conj(lC))))  # conj of lambda_p conj(lambda_q)
            self._h = (0.5 * (self._g1 + self._g2c), 0.5j * (self._g1 - self._g2c))
        else:
            self._Gbulk = GRR
        return self

    def left(self, C: np.ndarray, *, overwrite: bool = False) -> np.ndarray:
        """Solve ``X = C + D^T X D`` (batched over leading axes; in place with ``overwrite``)."""
        return self._solve(C, False, overwrite)

    def right(self, C: np.ndarray) -> np.ndarray:
        """Solve ``Y = C + D Y D^T`` (``D^T`` carries the conjugate eigenvalues)."""
        return self._solve(C, True, False)

    def _solve(self, C, conj, overwrite):
        """The Stein solution in the real basis; ``conj`` conjugates every pair (the right equation).

        With ``g = 1 / (1 - lambda_a lambda_p)`` and ``c = C[a, A_p] + i C[a, B_p]``,
        ``X[a, A_p] + i X[a, B_p] = c g`` (``docs/algorithm.md`` section 2.3); the
        pair rows and real columns are the same applied to ``C^T`` (``X^T`` solves the
        equation of ``C^T``).  For two pairs ``p, q`` with the complex rows
        ``c_A = C[A_p, A_q] + i C[A_p, B_q]``, ``c_B = C[B_p, A_q] + i C[B_p, B_q]``:
        ``s = (c_A + i c_B) g_1``, ``t' = (c_A - i c_B) conj(g_2)`` (``g_1``, ``g_2`` the
        weights of ``lambda_p lambda_q`` and ``lambda_p conj(lambda_q)``), and
        ``X[A_p, A_q] + i X[A_p, B_q] = (s + t') / 2``, ``X[B_p, A_q] + i X[B_p, B_q] = i (t' - s) / 2``.
        """
        dR, c = self.dR, self.c
        if c == 0:
            return np.multiply(C, self._Gbulk, out=C) if overwrite else C * self._Gbulk
        col, rowT = self.strips(np.ascontiguousarray(C[..., :, dR:]),
                                np.ascontiguousarray(np.swapaxes(C[..., dR:, :dR], -1, -2)), conj)
        T = np.multiply(C, self._Gbulk, out=C if overwrite else None)
        T[..., :, dR:] = col
        T[..., dR:, :dR] = np.swapaxes(rowT, -1, -2)
        return T

    def strips(self, col: np.ndarray, rowT: np.ndarray, conj: bool = False, *,
               out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The pair columns and pair rows of the solution from those of ``C`` (see :meth:`_solve`).

        ``col = C[..., :, dR:]`` (every row, pair columns) and ``rowT`` the transpose of
        ``C[..., dR:, :dR]`` (pair rows, real columns), both C-contiguous; returns the same
        two strips of the solution (the second one in place of ``rowT``; the first one in
        ``out`` if given).  The rest of the solution is ``C o G`` entrywise.
        """
        dR = self.dR
        g, g1, g2c = self._g, self._g1, self._g2c
        if conj:
            g, g1, g2c = np.conj(g), np.conj(g1), np.conj(g2c)
        cv = col.view(np.complex128)                                     # (..., d, c)
        if out is None:
            out = np.empty_like(col)
        ov = out.view(np.complex128)
        np.multiply(cv[..., :dR, :], g, out=ov[..., :dR, :])              # real rows, pair columns
        cA, cB = cv[..., dR::2, :], cv[..., dR + 1::2, :]                 # pair rows A_p, B_p
        icB = 1j * cB
        s = (cA + icB) * g1
        t = (cA - icB) * g2c
        ov[..., dR::2, :] = 0.5 * (s + t)
        ov[..., dR + 1::2, :] = 0.5j * (t - s)
        rv = rowT.view(np.complex128)                                     # (pair rows, real columns)^T
        rv *= g
        return out, rowT

    def solve_symmetric_batch(self, X: np.ndarray, ws: "_Workspace") -> np.ndarray:
        """:meth:`left` of a batch of symmetric ``C`` (shape ``(nb, d, d)``), in place.

        The solution of a symmetric ``C`` is symmetric (transpose the equation), so
        only the real block, the pair columns and (as a transpose) the pair rows
        are computed.  With ``h_1 = (g_1 + conj(g_2)) / 2`` and
        ``h_2 = i (g_1 - conj(g_2)) / 2`` the pair-pair formulas of :meth:`_solve`
        read ``X[A_p, :] = h_1 c_A + h_2 c_B`` and ``X[B_p, :] = h_1 c_B - h_2 c_A``
        (pair columns in complex form), four products per entry of the block.
        """
        dR = self.dR
        X[:, :dR, :dR] *= self._Gbulk[:dR, :dR]
        cv = X[:, :, dR:].view(np.complex128)                             # (nb, d, c)
        cv[:, :dR, :] *= self._g                                          # real rows, pair columns
        cA, cB = cv[:, dR::2, :], cv[:, dR + 1::2, :]                     # strided rows A_p, B_p
        h1, h2 = self._h
        shape = cA.shape

        def buf(name):
            return ws.get(name, shape + (2,)).view(np.complex128)[..., 0]
        a, b, ta, tb = buf("hA"), buf("hB"), buf("hT1"), buf("hT2")
        np.copyto(a, cA)                       # contiguous copies: each product below then costs half
        np.copyto(b, cB)
        np.multiply(a, h2, out=ta)
        np.multiply(b, h2, out=tb)
        a *= h1
        a += tb                                # h1 c_A + h2 c_B
        b *= h1
        b -= ta                                # h1 c_B - h2 c_A
        np.copyto(cA, a)
        np.copyto(cB, b)
        X[:, dR:, :dR] = np.swapaxes(X[:, :dR, dR:], 1, 2)               # pair rows: the transpose
        return X

    def times_D(self, Y: np.ndarray) -> np.ndarray:
        """``D Y``."""
        dR, c = self.dR, self.c
        out = np.empty_like(Y)
        np.multiply(self.lamR[:, None], Y[:dR], out=out[:dR])
        if c:
            al, be = self.lamC.real[:, None], self.lamC.imag[:, None]
            YA, YB = Y[dR::2], Y[dR + 1::2]
            out[dR::2] = al * YA + be * YB
            out[dR + 1::2] = al * YB - be * YA
        return out


def _sym(X: np.ndarray) -> np.ndarray:
    return 0.5 * (X + X.T)


class _Workspace:
    """Per-thread scratch arrays reused across calls.

    The large temporaries of one evaluation (hundreds of kB to MB) would otherwise
    be fresh allocations each time, which the allocator maps and unmaps: measured
    about 1500 page faults per call at ``n = 121``.
    """

    __slots__ = ("_bufs",)

    def __init__(self) -> None:
        self._bufs: dict[str, np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        size = 1
        for s in shape:
            size *= int(s)
        b = self._bufs.get(name)
        if b is None or b.size < size:
            b = self._bufs[name] = np.empty(max(size, 1))
        return b[:size].reshape(shape)


class LocalizedGradient:
    """Evaluator of the localized gradient for a fixed ``(system, kappa, r)``.

    Building it precomputes the neighbourhood structure (the source order, the
    prefix-sum plan and the padded supports of the local costs); each call then
    costs one real eigen-decomposition of the closed loop ``F = A - B K``
    (``eigh`` when ``F`` is symmetric) and dense products, instead of one
    Lyapunov solve per agent, and returns the exact cost, ``rho``, gradient and
    errors as well.  At full range (``kappa`` reaching the diameter) the localized
    gradient is the exact one: :func:`netlqr_theory.lqr.evaluate`, no eigenbasis.

    Method (derived here; ``docs/algorithm.md``).  With ``F = V D W``,
    ``W = V^{-1}`` and ``D`` block diagonal (:class:`_RealEigenbasis`), every
    value matrix is ``P^j = W^T G(V^T M_j V) W`` where ``G`` solves the Stein
    equation in that basis (for real eigenvalues the entrywise division by
    ``1 - lambda_a lambda_b``).  The row block ``x_i`` of
    ``S_i = sum_{j in N_i^kappa} P^j`` is therefore ``Z_i W`` with

        Z_i = W[:, x_i]^T sum_{j in N_i^kappa} G(X^j),   X^j = V^T (Q_j + K^T R_j K) V.

    ``X^j`` is a rank-``m_j`` product because ``Q_j`` lives on ``N_j x N_j`` and
    ``K^T R_j K`` has rank ``d_u^j``.  The sums over ``N_i^kappa`` are differences
    of prefix sums over the sources in a fixed order (for an agent whose
    neighbourhood is most of the network, the full sum minus the outside), so
    each agent costs a few products per interval end rather than one per
    neighbour.  Then ``S_i[x_i] F Xi = Z_i D (W Xi)`` and

        h = P_{M^r}( 2 R K Xi - (2/n) B^T Z D W Xi ).

    Parameters
    ----------
    system : NetworkedSystem
    kappa, r : float
        Communication and control range (``inf`` allowed).

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory import lqr
    >>> sys = paper_system("grid", n=4)
    >>> op = LocalizedGradient(sys, kappa=2, r=np.inf)
    >>> ev = op.evaluate(np.zeros((16, 16)))
    >>> ref = lqr.evaluate(sys, np.zeros((16, 16)))
    >>> bool(np.isclose(ev.cost, ref.cost)) and bool(np.allclose(ev.gradient, ref.gradient))
    True
    >>> bool(ev.errors.max() > 0)        # kappa = 2 < diameter 6: a truncation
    True
    """

    def __init__(self, system: NetworkedSystem, kappa: float, r: float) -> None:
        if not isinstance(system, NetworkedSystem):
            raise InputError(f"system must be a NetworkedSystem, got {type(system).__name__}", culprit="system")
        self.system = system
        self.kappa = check_range_float(kappa, "kappa")
        self.r = check_range_float(r, "r")
        self._mask_r = system.mask(self.r)
        near = system.graph.within(self.kappa)
        self._near = near
        # full range: all pairs, or all pairs within components (then per call: K without blocks between them)
        self.full_range = bool(near.all())
        apart, part = ~np.isfinite(system.graph.dist), system.partition          # pairs in different components
        self._cross = None if self.full_range or not np.all(near | apart) else \
            apart[np.ix_(part.u_owner, part.x_owner)]                           # (d_u, d_x) entries between them
        self._st = structure(system)
        self._plan = None if (self.full_range or self._cross is not None) else _prefix_plan(system, near, self._st)
        self._tls = threading.local()

    # ------------------------------------------------------------------ calls
    def __call__(self, K: Any) -> np.ndarray:
        """``h(K)``, shape ``(d_u, d_x)``."""
        return self.evaluate(K).localized

    def evaluate(self, K: Any, *, rho: bool = False) -> LocalizedEvaluation:
        """Evaluate ``h(K)`` and the exact quantities of ``K`` from one spectral factorization.

        Parameters
        ----------
        K : (d_u, d_x) array
        rho : bool
            The caller will read ``spectral_radius`` (a recorded step).  At full range with a
            non-symmetric closed loop the real eigenbasis (``rho``, ``P``, ``Xi`` and the gradient
            together, method ``"exact:eig*"``) is then used: measured cheaper than ``lqr``'s
            doubling plus ``eigvals`` (``benchmarks/bench_full_range.py``).

        Raises
        ------
        UnstableControllerError
            If ``rho(A - B K) >= 1``.
        """
        system = self.system
        K = as_matrix(K, "K", (system.d_u, system.d_x))
        if self.full_range or (self._cross is not None and not np.any(K[self._cross])):
            if rho:
                F = system.A - self._st.B.left(K)
                if not self._st._nearly_symmetric(F):
                    eb = _RealEigenbasis.of(F)
                    _check_stable(eb.spectral_radius)
                    if eb.condition <= EIGENVECTOR_CONDITION_LIMIT:
                        out = self._spectral(K, F, eb, exact=True)
                        if out is not None:
                            return out
            return self._exact(K)
        if self._cross is not None:
            return self._reference(K, lqr.spectral_radius(system.A - self._st.B.left(K)))
        st = self._st
        F = system.A - st.B.left(K)
        basis = None
        if st._nearly_symmetric(F):
            # the prepared solver lqr uses: the checked eigenbasis of a symmetric A when it still
            # diagonalizes F, else eigh of the symmetric part, within the same perturbation bound
            solver = st.solver(F)
            if solver.method == "eigh":
                if not solver.stable:
                    rho = solver.spectral_radius
                    raise UnstableControllerError(f"K does not stabilize: rho(A - B K) = {rho:.6g} >= 1",
                                                  spectral_radius=rho)
                basis = _RealEigenbasis.symmetric(solver.lam, solver.V)
        if basis is None:
            basis = _RealEigenbasis.of(F)
        _check_stable(basis.spectral_radius)
        if basis.condition <= EIGENVECTOR_CONDITION_LIMIT:
            out = self._spectral(K, F, basis)
            if out is not None:
                return out
        return self._reference(K, basis.spectral_radius)

    # ------------------------------------------------------------- full range
    def _exact(self, K: np.ndarray) -> LocalizedEvaluation:
        """Full range: ``h = P_{M^r} grad C(K)`` from :func:`lqr.evaluate` (its prepared solver, no eigenbasis;
        ``rho`` on first access); the errors are exactly 0 (the local gradients sum to ``n grad C``)."""
        ev = lqr.evaluate(self.system, K)               # raises UnstableControllerError
        G = np.array(ev.gradient)
        cond = 1.0 if ev.method == "eigh" else float("nan")
        rho = float(ev.spectral_radius) if ev.method == "eigh" else ev
        return self._finish(K, rho, np.array(ev.P), np.array(ev.Xi), G, G,
                            ev.residual_P, ev.residual_Xi, "exact:" + ev.method, cond, full_range=True)

    # ------------------------------------------------------------ spectral path
    def _spectral(self, K: np.ndarray, F: np.ndarray, eb: "_RealEigenbasis",
                  exact: bool = False) -> LocalizedEvaluation | None:
        system, st = self.system, self._st
        n = system.n
        V, W = eb.V, eb.W
        Wt = W.T
        M = K.T @ st.R.left(K)
        if st.Q.kind == "scalar":
            M.flat[:: M.shape[0] + 1] += st.Q.c
        else:
            M += st.Q.X
        Zfull = Wt @ eb.left((V.T @ (n * M)) @ V, overwrite=True)     # n P = Zfull W
        if st.Psi.kind == "scalar":
            if eb.method == "eigh":                                    # W W^T = V^T V = I (orthogonal V)
                WPW = np.zeros((n_x := V.shape[0], n_x))
                WPW.flat[:: n_x + 1] = st.Psi.c
            else:
                WPW = W @ Wt
                WPW *= st.Psi.c
        else:
            WPW = (W @ system.Psi) @ Wt
        Yhat = eb.right(WPW) @ V.T                                     # W Xi
        Xi = _sym(V @ Yhat)
        P = _sym(Zfull @ W) / n
        res_P = mateqn.left_residual(F, P, M)
        res_Xi = mateqn.right_residual(F, Xi, system.Psi)
        if not (res_P <= RESIDUAL_LIMIT and res_Xi <= RESIDUAL_LIMIT):
            return None
        DY = eb.times_D(Yhat)                                          # W F Xi = D W Xi
        RKXi = st.R.left(K) @ Xi
        full_term = Zfull @ DY
        grad = 2.0 * (RKXi - st.B.tleft(full_term) / n)
        if exact or self.full_range:
            return self._finish(K, eb.spectral_radius, P, Xi, grad, grad, res_P, res_Xi, "exact:" + eb.method,
                                eb.condition, full_range=True)
        loc_term = self._rows(K, eb, Wt, Zfull) @ DY
        h = 2.0 * (RKXi - st.B.tleft(loc_term) / n)
        return self._finish(K, eb.spectral_radius, P, Xi, grad, h, res_P, res_Xi, eb.method, eb.condition)

    def _rows(self, K: np.ndarray, eb: "_RealEigenbasis", Wt: np.ndarray, Zfull: np.ndarray) -> np.ndarray:
        """Stacked ``Z_i`` (state rows ``x_i`` of ``S_i``, times ``V``) from prefix sums over the sources.

        With the source agents in a fixed order and ``Pre_k = sum of the first k
        matrices T_j = G(X^j)``, every ``Z_i`` is a signed sum of
        ``W[:, x_i]^T Pre_k`` over the ends of the intervals its source set
        (``N_i^kappa``, or its complement subtracted from the full row) forms in
        that order -- two ends for a line, a few for a grid -- instead of one
        product per source.  The rank-``m`` factors of the ``X^j`` and the rows of
        ``W`` the ends need are gathered once per block of sources (one block
        unless the buffers would exceed :data:`BLOCK_DOUBLES`); sources are then
        processed in chunks of :data:`CHUNK` with per-thread buffers, so the
        ``d x d`` intermediates stay in cache, and one sparse product per block
        scatters the signed rows into ``Z``.
        """
        plan = self._plan
        V = eb.V
        d = V.shape[0]
        ns, mq = plan.Ix.shape
        m = mq + plan.Iu.shape[1]
        ws = getattr(self._tls, "ws", None)
        if ws is None:
            ws = self._tls.ws = _Workspace()
        KV = K @ V
        Wt = np.ascontiguousarray(Wt)
        Xb = ws.get("X", (CHUNK, d, d))
        carry = ws.get("carry", (d, d))
        c, G = eb.c, eb._Gbulk
        Z = plan.base[:, None] * Zfull
        carry[...] = 0.0
        for s0, s1, slots, chunks, S in plan.blocks:           # one block for small systems (bounded memory)
            nsb = s1 - s0
            # the rank-m factors Y_j = [V[supp Q_j]; (K V)[u_j]] and Om_j Y_j of the block's sources
            Y = ws.get("Y", (nsb, m, d))
            np.take(V, plan.Ix[s0:s1], axis=0, out=Y[:, :mq], mode="clip")
            np.take(KV, plan.Iu[s0:s1], axis=0, out=Y[:, mq:], mode="clip")
            OmY = ws.get("OmY", (nsb, m, d))
            if plan.om is not None:
                np.multiply(plan.om[s0:s1, :, None], Y, out=OmY)
            else:
                np.matmul(plan.Om[s0:s1], Y, out=OmY)
            YT = Y.transpose(0, 2, 1)                                      # (nsb, d, m), a view BLAS takes as is
            Wg = ws.get("Wg", (slots.stop - slots.start, d))              # the receiving rows of W^T, every end
            np.take(Wt, plan.rows[slots], axis=0, out=Wg, mode="clip")
            Ob = ws.get("Ob", Wg.shape)
            for start, stop, groups in chunks:                           # positions within the block
                nb = stop - start
                X = np.matmul(YT[start:stop], OmY[start:stop], out=Xb[:nb])
                if c:
                    eb.solve_symmetric_batch(X, ws)                           # G(X^j), in place
                else:
                    X *= G                                                    # G(X^j)
                X[0] += carry
                for k in range(1, nb):                                        # prefix sums
                    X[k] += X[k - 1]
                for sel, lo, hi, shape in groups:
                    if isinstance(sel, slice):
                        P = X[sel]
                    else:
                        P = np.take(X, sel, axis=0, out=ws.get("sel", (sel.size, d, d)), mode="clip")
                    np.matmul(Wg[lo:hi].reshape(shape), P, out=Ob[lo:hi].reshape(shape))
                carry[...] = X[nb - 1]
            if Ob.shape[0]:
                Z += S @ Ob
        return Z

    def _finish(self, K, rho, P, Xi, grad, h, res_P, res_Xi, method, cond, full_range=False) -> LocalizedEvaluation:
        system = self.system
        noise = system.sigma0 ** 2 * self._st.trR
        cost = float(np.sum(P * system.Psi)) + noise
        pg = np.where(self._mask_r, grad, 0.0)
        h = pg if h is grad else np.where(self._mask_r, h, 0.0)
        errs = _row_block_norms(system, h - pg)
        for X in (P, Xi, grad, pg, h, errs):
            X.setflags(write=False)
        rho = float(rho) if isinstance(rho, (int, np.floating)) else rho
        return LocalizedEvaluation(K, self.kappa, self.r, rho, cost, P, Xi, grad, pg, h, errs, res_P, res_Xi,
                                   method, cond, full_range)

    # ----------------------------------------------------------- reference path
    def _reference(self, K: np.ndarray, rho: float) -> LocalizedEvaluation:
        """One Lyapunov solve per agent (``S_i = M_(i) + F^T S_i F``); slow but factorization-free.

        The ``n`` solves share one prepared solver of the closed loop
        (:func:`netlqr_theory.lqr.closed_loop_solver`), and ``M_(i)`` is assembled from the
        supports of the local costs.
        """
        system = self.system
        ev = lqr.evaluate(system, K)
        solver = lqr.closed_loop_solver(system, K)
        sup = self._st.local_supports(system)
        part = system.partition
        F, Xi = ev.closed_loop, ev.Xi
        h = np.zeros((system.d_u, system.d_x))
        for i in range(system.n):
            ui, xi = part.u_slice(i), part.x_slice(i)
            M = np.zeros((system.d_x, system.d_x))
            for j in np.flatnonzero(self._near[i]):
                xs, Qs, us, Rs, _ = sup[j]
                M[np.ix_(xs, xs)] += Qs
                Ku = K[us]
                M += Ku.T @ (Rs @ Ku)
            S = solver.solve_left(M)
            h[ui] = 2.0 * (system.local_R[i][ui, ui] @ K[ui] - system.B[xi, ui].T @ S[xi] @ F) @ Xi
        h /= system.n
        return self._finish(K, rho, np.array(ev.P), np.array(ev.Xi), np.array(ev.gradient), h,
                            ev.residual_P, ev.residual_Xi, "reference", float("nan"))


def _prefix_plan(system: NetworkedSystem, near: np.ndarray, st: Any, waste: float = 1.0):
    """:func:`netlqr_theory.localized_plan.prefix_plan` with this module's :data:`CHUNK` and :data:`BLOCK_DOUBLES`."""
    return prefix_plan(system, near, st, waste, chunk=CHUNK, block_doubles=BLOCK_DOUBLES)


def _residual(X: np.ndarray, C: np.ndarray, F: np.ndarray, transpose_left: bool) -> float:
    R = (C + F.T @ X @ F - X) if transpose_left else (C + F @ X @ F.T - X)
    return float(np.linalg.norm(R) / max(np.linalg.norm(X), np.finfo(float).tiny))


@lru_cache(maxsize=16)
def _operator(system: NetworkedSystem, kappa: float, r: float) -> LocalizedGradient:
    return LocalizedGradient(system, kappa, r)


def localized_evaluation(system: NetworkedSystem, K: Any, kappa: float, r: float) -> LocalizedEvaluation:
    """:meth:`LocalizedGradient.evaluate` for one controller (the evaluator is cached per system).

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("tree", n=3)
    >>> ev = localized_evaluation(sys, sys.K0, kappa=6, r=6)     # diameter 6
    >>> bool(np.allclose(ev.localized, ev.gradient))
    True
    """
    if not isinstance(system, NetworkedSystem):
        raise InputError(f"system must be a NetworkedSystem, got {type(system).__name__}", culprit="system")
    return _operator(system, check_range_float(kappa, "kappa"), check_range_float(r, "r")).evaluate(K)


def localized_gradient(system: NetworkedSystem, K: Any, kappa: float, r: float) -> np.ndarray:
    """The stacked localized gradient ``h(K) = [h_1; ...; h_n]`` (estimator (a) of ``alg:main``).

    ``h_i = (1/n) sum_{j in N_i^kappa} grad_{K_i} C_j(K)``, then projected onto
    ``M^r`` (``lem:gradient_approximation`` with exact truncated Q functions).
    When ``kappa`` and ``r`` reach the diameter it equals ``grad C(K)``.

    Parameters
    ----------
    system : NetworkedSystem
    K : (d_u, d_x) array
        A stabilizing controller.
    kappa : float
        Communication range (``inf`` allowed).
    r : float
        Control range (``inf`` allowed).

    Returns
    -------
    ndarray, shape (d_u, d_x)

    Raises
    ------
    InputError
        Bad ``kappa``, ``r`` or ``K``.
    UnstableControllerError
        ``rho(A - B K) >= 1``.

    Examples
    --------
    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory import lqr
    >>> sys = paper_system("cycle", n=7)
    >>> K = np.zeros((7, 7))
    >>> h = localized_gradient(sys, K, kappa=1, r=2)
    >>> loc = lqr.local_evaluation(sys, K)
    >>> i = 3
    >>> ref = sum(loc.gradients[j][i] for j in sys.graph.neighbourhood(i, 1)) / sys.n
    >>> bool(np.allclose(h[i], sys.project(np.tile(ref, (7, 1)), 2)[i]))
    True
    """
    return localized_evaluation(system, K, kappa, r).localized


def localized_gradient_errors(system: NetworkedSystem, K: Any, kappa: float, r: float) -> np.ndarray:
    """Per-agent error ``||h_i(K) - [P_{M^r} grad C(K)]_i||_F`` of the localized gradient.

    Parameters and raises as :func:`localized_gradient`.

    Returns
    -------
    ndarray, shape (n,)

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> sys = paper_system("line", n=5)
    >>> e = localized_gradient_errors(sys, sys.K0, kappa=4, r=4)
    >>> bool(e.max() < 1e-10)
    True
    """
    return localized_evaluation(system, K, kappa, r).errors


def _row_block_norms(system: NetworkedSystem, X: np.ndarray) -> np.ndarray:
    uo = system.partition.u_offsets
    return np.sqrt(np.add.reduceat(np.sum(X * X, axis=1), uo[:-1]))


__all__ = ["localized_gradient", "localized_gradient_errors", "localized_evaluation", "LocalizedGradient",
           "LocalizedEvaluation", "EIGENVECTOR_CONDITION_LIMIT", "RESIDUAL_LIMIT"]
