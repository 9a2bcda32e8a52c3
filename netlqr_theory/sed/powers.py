"""Powers of ``A - B K`` with rounding bounds, and the SED of a controller's matrices.

:func:`closed_loop_error` bounds the rounding error of ``fl(A - B K)``
entrywise; :func:`closed_loop_powers` yields ``(A - B K)^t`` with rigorous
error bounds; :func:`controller_sed` and :func:`power_sed` fit the SED of
``A``, ``A - BK``, ``K``, ``P_K``, ``Xi_K`` and of the powers.
"""
from __future__ import annotations

import math
from typing import Any, Iterator, Sequence

import numpy as np

from ..errors import InputError
from ..lqr import evaluate
from .norms import TINY, UNIT_ROUNDOFF, float_up, round_up
from .profile import EXACT, Accuracy, SEDFit, sed_fit


# ---------------------------------------------- powers with rounding bounds
def _matmul_error_factor(k: int) -> float:
    """Relative error bound of a float dot product of length ``k`` (``gamma_k``), inflated for safety."""
    return 4.0 * (k + 4) * UNIT_ROUNDOFF


#: Largest ``A - B K`` (entries) whose rounding error :func:`closed_loop_error` encloses in ``arb`` balls
#: by default; larger ones use the float bound (``method="fast"``), ``O(n^2)`` for ``B = I``.
ARB_ERROR_MAX_ENTRIES = 40_000


def closed_loop_error(A: np.ndarray, B: np.ndarray, K: np.ndarray, F: np.ndarray | None = None, *,
                      method: str = "auto") -> np.ndarray:
    """Entrywise rigorous bound ``E >= |fl(A - B K) - (A - B K)|`` for float inputs ``A, B, K``.

    ``method="arb"``: the exact ``A - B K`` is enclosed in python-flint ``arb``
    balls at 256 bits (exact whenever the products fit, as with ``B = I``), and
    the distance of each float entry to its ball is rounded up.  ``"fast"``:
    with ``P = fl(B K)`` (``P = K`` exactly when ``B`` is the identity),
    ``|P - B K| <= gamma_k |B| |K| + k eta`` (Higham, *Accuracy and Stability of
    Numerical Algorithms*, Sec. 3.5), and ``A - P = c + e``, ``F - c = d + f``
    exactly by error-free transformations (``two_diff``), so
    ``|F - (A - B K)| <= |d| + |f| + |e| + |P - B K|``, evaluated and rounded up.
    ``"auto"`` (default): ``"arb"`` up to :data:`ARB_ERROR_MAX_ENTRIES` entries, else ``"fast"``.

    >>> import numpy as np
    >>> A = np.array([[0.1, 0.2], [0.3, 0.4]]); K = np.array([[0.3, 0.0], [0.0, 0.7]])
    >>> bool(closed_loop_error(A, np.eye(2), K).max() <= 1e-16)      # B = I: only the subtraction rounds
    True
    >>> E = closed_loop_error(A, np.eye(2), K, method="fast")
    >>> bool((E >= closed_loop_error(A, np.eye(2), K, method="arb")).all() and E.max() <= 1e-16)
    True
    """
    if method not in ("auto", "arb", "fast"):
        raise InputError(f"method must be 'auto', 'arb' or 'fast', got {method!r}", culprit="method")
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    K = np.asarray(K, float)
    F = A - B @ K if F is None else np.asarray(F, float)
    if not K.any():
        return np.zeros_like(F)                 # A - B 0 = A exactly
    if method == "fast" or (method == "auto" and F.size > ARB_ERROR_MAX_ENTRIES):
        return _closed_loop_error_fast(A, B, K, F)
    import flint

    with flint.ctx.workprec(256):
        Dm = flint.arb_mat(A.tolist()) - flint.arb_mat(B.tolist()) * flint.arb_mat(K.tolist()) \
            - flint.arb_mat(F.tolist())
        rows, cols = F.shape
        E = np.empty_like(F)
        for i in range(rows):
            for j in range(cols):
                e = Dm[i, j]
                E[i, j] = 0.0 if (e.is_exact() and e.is_zero()) else float_up(abs(e))
    return E


def _closed_loop_error_fast(A: np.ndarray, B: np.ndarray, K: np.ndarray, F: np.ndarray) -> np.ndarray:
    k = B.shape[1]
    if B.shape[0] == B.shape[1] and np.array_equal(B, np.eye(k)):
        P, EP, m = K, None, 0                    # B K = K exactly
    else:
        P = B @ K
        # |fl(B K) - B K| <= gamma_k |B| |K| + k eta; the float product of the nonnegative |B| |K|
        # underestimates the exact one by at most a factor (1 + gamma_k)
        g = _matmul_error_factor(k)
        EP = round_up(g * (np.abs(B) @ np.abs(K)), 2 * g) + (k + 1) * TINY
        m = 1
    from ..certify.fast import two_diff

    c, e = two_diff(A, P)
    d, f = two_diff(F, c)
    W = np.abs(d) + np.abs(f) + np.abs(e)
    if EP is not None:
        W = W + EP
    # three (four) additions of nonnegative terms, each with relative error <= u
    return round_up(W, 8 * UNIT_ROUNDOFF * (3 + m))


def closed_loop_powers(A: np.ndarray, B: np.ndarray, K: np.ndarray, t_max: int, *, error_bounds: bool = True
                       ) -> Iterator[tuple[int, np.ndarray, np.ndarray | None]]:
    """Yield ``(t, M_t, E_t)`` for ``t = 1..t_max`` with ``M_t ~ (A - B K)^t`` and ``|M_t - (A - B K)^t| <= E_t``.

    ``(A - B K)`` is the exact matrix of the float inputs.  With
    ``F^ = fl(A - B K)``, ``E_1 >= |F^ - (A - B K)|`` (:func:`closed_loop_error`) and
    ``M_t = fl(F^ M_{t-1})``, the standard bound ``|fl(F M) - F M| <= gamma_k |F| |M|``
    (Higham, *Accuracy and Stability of Numerical Algorithms*, Sec. 3.5) gives::

        E_t = (|F^| + E_1) E_{t-1} + E_1 |M_{t-1}| + gamma_k |F^| |M_{t-1}|,

    evaluated in non-negative float arithmetic and inflated by
    ``1 + 4 (k + 4) u`` to stay an upper bound, plus ``(2k + 4)`` subnormal units on the support
    of ``(A - B K)^t`` for gradual underflow (outside it the exact power is structurally zero).  ``E_t`` is ``None`` when
    ``error_bounds`` is False.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.5, 0.1], [0.1, 0.5]]); B = np.eye(2); K = 0.1 * np.eye(2)
    >>> out = list(closed_loop_powers(A, B, K, 3))
    >>> t, M, E = out[-1]
    >>> exact = np.linalg.matrix_power(A - B @ K, 3)
    >>> bool(t == 3 and (np.abs(M - exact) <= E + 1e-300).all() and E.max() < 1e-14)
    True
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    K = np.asarray(K, float)
    if isinstance(t_max, bool) or int(t_max) != t_max or t_max < 1:
        raise InputError(f"t_max must be a positive integer, got {t_max!r}", culprit="t_max")
    F = A - B @ K
    Fs = sparse_operand(F)
    sparse = Fs is not F
    if not error_bounds:
        M = F.copy()
        yield 1, M, None
        for t in range(2, int(t_max) + 1):
            M = Fs @ M
            yield t, M, None
        return
    E1 = closed_loop_error(A, B, K, F)
    aF = np.abs(F)
    k = F.shape[0]
    fk = _matmul_error_factor(k)
    M, E = F.copy(), E1
    yield 1, M, E
    has_e1 = bool(E1.any())
    # E1 <= c1 |F^| entrywise (typical: E1 is the rounding of A - B K, c1 ~ u): then
    # (|F^| + E1) E + E1 |M| + gamma |F^| |M| <= |F^| ((1 + c1) E + (gamma + c1) |M|), one product
    c1 = _relative_bound(E1, aF) if has_e1 else 0.0
    fold = has_e1 and c1 <= 1e-8
    # support of the exact powers: underflow can only occur inside it, so the absolute
    # slack for gradual underflow is added there and structural zeros stay exact
    S1 = (aF > 0) | (E1 > 0)
    S = S1.copy()
    full = bool(S.all())
    if sparse:
        aFs, S1s = _csr(aF), _csr(S1.astype(float))
        E1s = sparse_operand(E1) if has_e1 else E1
    else:
        aFs, S1s, E1s = aF, S1.astype(float), E1
    for t in range(2, int(t_max) + 1):
        aM = np.abs(M)
        # |F^| E + gamma |F^| |M| = |F^| (E + gamma |M|); the extra rounding of the inner sum is
        # covered by the inflation below (3 fk >> (k + 2) u)
        if fold:
            E_new = np.asarray(aFs @ ((1.0 + c1) * E + (fk + c1) * aM))
        else:
            E_new = np.asarray(aFs @ (E + fk * aM))
            if has_e1:
                E_new = E_new + np.asarray(E1s @ (E + aM))
        if not full:
            S = np.asarray(S1s @ S.astype(float)) > 0
            full = bool(S.all())
        slack = (2 * k + 4) * TINY
        E = round_up(E_new + (slack if full else slack * S), 3 * fk)
        M = np.asarray(Fs @ M)
        yield t, M, E


def _relative_bound(E: np.ndarray, aF: np.ndarray) -> float:
    """The smallest ``c`` (rounded up) with ``E <= c |F|`` entrywise, ``inf`` if ``E > 0`` where ``F = 0``."""
    pos = E > 0
    if not pos.any():
        return 0.0
    if np.any(pos & (aF == 0)):
        return math.inf
    return float(np.nextafter(np.max(E[pos] / aF[pos]) * (1 + 4 * UNIT_ROUNDOFF), np.inf))


def _sparse_enough(X: np.ndarray, min_n: int = 200) -> bool:
    """Whether products with ``X`` are cheaper in CSR form (fewer than 10% nonzeros, at least ``min_n`` rows)."""
    return X.ndim == 2 and X.shape[0] >= min_n and np.count_nonzero(X) < 0.1 * X.size


def _csr(X: np.ndarray):
    import scipy.sparse as sps

    return sps.csr_matrix(X)


def sparse_operand(X: Any, *, min_n: int = 200) -> Any:
    """``X`` in CSR form when products with it are cheaper that way (:func:`_sparse_enough`), else ``X``.

    >>> import numpy as np
    >>> type(sparse_operand(np.eye(300))).__name__, type(sparse_operand(np.ones((300, 300)))).__name__
    ('csr_matrix', 'ndarray')
    """
    X = np.asarray(X, float)
    return _csr(X) if _sparse_enough(X, min_n) else X


# ------------------------------------------------------ controller matrices
def controller_sed(system: Any, K: Any, *, evaluation: Any = None, certified: Any = None,
                   certify: bool = False, base_bounds: tuple[float, float] = (1e-12, 1 - 1e-12),
                   closed_loop_bound: np.ndarray | None = None) -> dict[str, SEDFit]:
    """SED fits of ``A``, ``A - B K``, ``K``, ``P_K``, ``Xi_K`` and ``grad C(K)`` of one controller.

    Parameters
    ----------
    system : NetworkedSystem
    K : (d_u, d_x) array, stabilizing
    evaluation : lqr.Evaluation, optional
        Reused if given.
    certified : certify.CertifiedEvaluation, optional
        Its matrix enclosures make the ``P_K``, ``Xi_K`` and ``grad_C`` fits certified.
    certify : bool
        Certify ``A``, ``A - B K`` and ``K`` (exact inputs; rounding of ``A - B K`` bounded a priori).
    closed_loop_bound : ndarray, optional
        A rounding bound of ``evaluation.closed_loop`` (:func:`closed_loop_error`) already computed.

    Returns
    -------
    dict with keys ``"A"``, ``"A_minus_BK"``, ``"K"``, ``"P_K"``, ``"Xi_K"``, ``"grad_C"``.

    Raises
    ------
    UnstableControllerError
        If ``K`` does not stabilize.

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import optimal_controller
    >>> s = paper_system("line", n=8)
    >>> fits = controller_sed(s, optimal_controller(s).K, certify=True)
    >>> f = fits["K"]
    >>> bool(0 < f.gamma < 1 and f.c_upper >= f.c > 0)
    True
    """
    ev = evaluation if evaluation is not None else evaluate(system, K)
    g, part = system.graph, system.partition
    x, u = part.x, part.u
    K = ev.K
    out: dict[str, SEDFit] = {}
    exact = EXACT if certify else None
    out["A"] = sed_fit(system.A, g, x, x, accuracy=exact, base_bounds=base_bounds)
    if certify:
        E1 = closed_loop_bound if closed_loop_bound is not None else closed_loop_error(system.A, system.B, K,
                                                                                       ev.closed_loop)
        out["A_minus_BK"] = sed_fit(ev.closed_loop, g, x, x, accuracy=Accuracy(abs_error=E1), base_bounds=base_bounds)
    else:
        out["A_minus_BK"] = sed_fit(ev.closed_loop, g, x, x, base_bounds=base_bounds)
    out["K"] = sed_fit(K, g, u, x, accuracy=exact, base_bounds=base_bounds)
    for key, mat, enc, rr, cc in (("P_K", ev.P, "P", x, x), ("Xi_K", ev.Xi, "Xi", x, x),
                                  ("grad_C", ev.gradient, "gradient", u, x)):
        me = getattr(certified, enc, None) if certified is not None else None
        if me is not None and getattr(me, "certified", False):
            out[key] = sed_fit(me.center, g, rr, cc, accuracy=Accuracy(radius=float(me.radius)),
                               base_bounds=base_bounds)
        else:
            out[key] = sed_fit(mat, g, rr, cc, base_bounds=base_bounds)
    return out


def power_sed(system: Any, K: Any, ts: Sequence[int], *, certify: bool = False,
              base_bounds: tuple[float, float] = (1e-12, 1 - 1e-12), powers: Any = None) -> dict[int, SEDFit]:
    """SED fits of the powers ``(A - B K)^t`` for the requested ``t`` (certified with the bounds of
    :func:`closed_loop_powers`).  ``powers``: a mapping ``t -> (M_t, E_t)`` already computed
    (as :func:`closed_loop_powers` gives them, with bounds when ``certify``); missing ones are computed.

    >>> import numpy as np
    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=6)
    >>> fits = power_sed(s, s.K0, [1, 2], certify=True)
    >>> fits[2].profile.max_norm[1]       # A^2 has no odd-distance blocks on a line
    0.0
    """
    want = sorted({int(t) for t in ts})
    if not want or want[0] < 1:
        raise InputError(f"ts must be positive integers, got {list(ts)!r}", culprit="ts")
    x = system.partition.x
    out: dict[int, SEDFit] = {}
    have = dict(powers or {})
    if any(t not in have for t in want):
        for t, M, E in closed_loop_powers(system.A, system.B, np.asarray(K, float), want[-1],
                                          error_bounds=certify):
            if t in want:
                have[t] = (M, E)
    for t in want:
        M, E = have[t]
        acc = Accuracy(abs_error=E) if (certify or E is not None) else None
        out[t] = sed_fit(M, system.graph, x, x, accuracy=acc, base_bounds=base_bounds)
    return out

__all__ = ["closed_loop_error", "closed_loop_powers", "sparse_operand", "controller_sed", "power_sed",
           "ARB_ERROR_MAX_ENTRIES"]
