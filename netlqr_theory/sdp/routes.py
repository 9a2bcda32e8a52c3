"""Which solver and which SDP form for which size; isolated solves under a memory cap.

A *route* is a pair (solver, form):

=====================  ========  ==========================================================
route                  solver    form
=====================  ========  ==========================================================
clarabel-covariance    Clarabel  covariance form (Sigma, L, Y; two LMIs of size ~2 d_x)
clarabel-value         Clarabel  value form (P; one LMI of size d_x + d_u), K from its multiplier
scs-covariance         SCS       covariance form, first-order, tolerance ``SCS_EPS``
scs-value              SCS       value form
clarabel-structured    Clarabel  structured form (diagonal-block Sigma, L in M^r), chordal decomposition on
scs-structured         SCS       structured form
=====================  ========  ==========================================================

Interior-point Clarabel is accurate (controller costs within ~1e-10 relative
of ``C(K*)``) but its dense KKT blocks grow like ``d^4`` in memory and its time
like ``d^5``; SCS needs ``O(d^2)`` memory and per-iteration eigendecompositions
of the ``2 d``-sized cone.  The estimates below (:func:`estimate`) are fits to
the measurements of ``benchmarks/bench_sdp.py`` (table in ``docs/sdp.md``);
:func:`choose_route` takes the first route in :data:`PREFERENCE` whose
estimated memory fits the cap and whose estimated time fits the budget.

Memory safety: an out-of-memory inside a native solver aborts the whole
process, so a solve whose estimate exceeds :data:`ISOLATE_ABOVE_MB` runs in a
child process whose address space is capped with ``RLIMIT_AS``; a solve whose
estimate exceeds the cap is refused up front (status ``"refused"``).  Either
way the caller gets a result with a status, never a crash.

Statuses (``RawSolution.status``): ``"optimal"``, ``"optimal_inaccurate"``,
``"infeasible"``, ``"infeasible_inaccurate"``, ``"unbounded"``,
``"unbounded_inaccurate"``, ``"time_limit"``, ``"iteration_limit"``,
``"out_of_memory"``, ``"refused"``, ``"solver_error"``.  Only ``"optimal"``
counts as a solved SDP.

Examples
--------
>>> choose_route("centralized", d_x=10, d_u=10).route
'clarabel-covariance'
>>> est = estimate("clarabel-covariance", d_x=99, d_u=99)
>>> est.memory_mb > 10_000
True
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..display import summary_repr
from ..errors import InputError
from ..validate import check_real

#: Routes by problem kind, in order of preference (accuracy first).
PREFERENCE = {
    "centralized": ("clarabel-covariance", "clarabel-value", "scs-value", "scs-covariance"),
    "structured": ("clarabel-structured", "scs-structured"),
}
ROUTES = {
    "clarabel-covariance": ("CLARABEL", "covariance"),
    "clarabel-value": ("CLARABEL", "value"),
    "scs-covariance": ("SCS", "covariance"),
    "scs-value": ("SCS", "value"),
    "clarabel-structured": ("CLARABEL", "structured"),
    "scs-structured": ("SCS", "structured"),
}
#: SCS tolerance (``eps_abs = eps_rel``).
SCS_EPS = 1e-4
#: Solves estimated above this many MB run in a capped child process.
ISOLATE_ABOVE_MB = 400.0
#: Address space of an idle worker (interpreter, numpy, scipy, cvxpy, solvers), MB.
WORKER_BASELINE_MB = 600.0
#: Default time budget of one solve, seconds.
DEFAULT_TIME_LIMIT = 60.0

# Fits to benchmarks/bench_sdp.py (see docs/sdp.md), with s the summed svec dimensions of the PSD
# cones in thousands: Clarabel memory_mb = a + b s^2, seconds = c s^2.5 (dense KKT blocks);
# SCS memory_mb = a + b s, seconds = c s^1.5 (one eigendecomposition of each cone per iteration).
_FIT = {
    "clarabel-covariance": (150.0, 27.0, 0.4),
    "clarabel-value": (150.0, 48.0, 0.8),
    "scs-covariance": (130.0, 4.0, 0.03),
    "scs-value": (130.0, 4.0, 0.05),
}


def default_memory_limit_mb() -> float:
    """The address-space cap of a worker: ``NETLQR_SDP_MEMORY_MB`` or min(4096, half the available memory).

    >>> 0 < default_memory_limit_mb() <= 4096 or "NETLQR_SDP_MEMORY_MB" in os.environ
    True
    """
    env = os.environ.get("NETLQR_SDP_MEMORY_MB")
    if env:
        return check_real(env, "NETLQR_SDP_MEMORY_MB", positive=True, accept_strings=True)
    avail = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 4096.0 if avail is None else min(4096.0, 0.5 * avail)


def _threads() -> int:
    try:
        n = int(os.environ.get("NETLQR_NUM_THREADS", "1"))
    except ValueError:
        n = 1
    return max(n, 1) if n > 0 else 0


@dataclass(frozen=True)
class RouteEstimate:
    """Predicted cost of one route on one problem size.

    Attributes
    ----------
    route : str
    seconds : float
        Predicted solver wall time.
    memory_mb : float
        Predicted peak resident memory of the solve (without the worker baseline).
    basis : str
        What the prediction is based on.
    """

    route: str
    seconds: float
    memory_mb: float
    basis: str


def _svec(k: int) -> float:
    return k * (k + 1) / 2.0


def estimate(route: str, *, d_x: int, d_u: int, front_sum4: float | None = None) -> RouteEstimate:
    """Predicted time and memory of ``route`` for state/input dimensions ``d_x, d_u``.

    For ``clarabel-structured`` the prediction uses ``front_sum4 = sum w_i^4``
    over the :func:`elimination_fronts` of the Lyapunov LMI's sparsity
    pattern (:func:`structured_lmi_pattern`); without it the dense bound is used.

    Raises
    ------
    InputError
        Unknown route.
    """
    if route not in ROUTES:
        raise InputError(f"unknown route {route!r}: choose one of {', '.join(ROUTES)}", culprit="route")
    solver, form = ROUTES[route]
    if form == "structured":
        if solver == "CLARABEL":
            if front_sum4 is None:       # no pattern: the dense bound (every front of size 2 d_x)
                front_sum4 = 2.0 * d_x * (2.0 * d_x) ** 4
            return RouteEstimate(route, 1.0 + 3.2 * (front_sum4 / 1.65e7) ** 0.72, 150.0 + 1.9e-6 * front_sum4,
                                 "fit of the chordal front profile to benchmarks/bench_sdp.py --structured")
        return RouteEstimate(route, 30.0 * (d_x / 121.0) ** 3, 150.0 + 0.02 * d_x * d_u,
                             "fit to benchmarks/bench_sdp.py --structured")
    if form == "covariance":
        s = (_svec(2 * d_x) + _svec(d_x + d_u)) / 1000.0
    else:
        s = _svec(d_x + d_u) / 1000.0
    a, b, c = _FIT[route]
    if solver == "CLARABEL":
        return RouteEstimate(route, c * s ** 2.5, a + b * s ** 2, "fit to benchmarks/bench_sdp.py")
    return RouteEstimate(route, c * s ** 1.5, a + b * s, "fit to benchmarks/bench_sdp.py")


@dataclass(frozen=True)
class RouteChoice:
    """The route :func:`choose_route` picked, with every candidate's estimate and why."""

    route: str | None
    estimates: tuple[RouteEstimate, ...]
    reason: str


def choose_route(kind: str, *, d_x: int, d_u: int, time_limit: float = DEFAULT_TIME_LIMIT,
                 memory_limit_mb: float | None = None, front_sum4: float | None = None) -> RouteChoice:
    """Pick the first route of ``PREFERENCE[kind]`` that fits memory and time.

    Routes whose memory estimate exceeds the cap are never chosen.  Among the
    rest the first (most accurate) whose estimated time fits ``time_limit``
    wins; if none fits in time, the fastest one is chosen (it then runs with
    the time limit and may report ``"time_limit"``).  If none fits in memory
    the choice is ``None`` (refusal).

    >>> choose_route("centralized", d_x=121, d_u=121).route
    'scs-value'
    """
    if kind not in PREFERENCE:
        raise InputError(f"kind must be 'centralized' or 'structured', got {kind!r}", culprit="kind")
    cap = default_memory_limit_mb() if memory_limit_mb is None else float(memory_limit_mb)
    ests = tuple(estimate(r, d_x=d_x, d_u=d_u, front_sum4=front_sum4) for r in PREFERENCE[kind])
    fitting = [e for e in ests if e.memory_mb + WORKER_BASELINE_MB <= cap]
    if not fitting:
        return RouteChoice(None, ests, f"every route's memory estimate exceeds the cap of {cap:.0f} MB")
    for e in fitting:
        if e.seconds <= time_limit:
            return RouteChoice(e.route, ests, f"first route fitting {cap:.0f} MB and {time_limit:g} s")
    best = min(fitting, key=lambda e: e.seconds)
    return RouteChoice(best.route, ests, f"no route is estimated within {time_limit:g} s; fastest chosen")


# ----------------------------------------------------------------------------- solving
@dataclass(frozen=True)
class SdpData:
    """Everything a worker needs to build and solve one SDP (plain arrays)."""

    __repr__ = summary_repr

    form: str
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    Psi: np.ndarray
    sigma0: float = 0.0
    mask: np.ndarray | None = None
    x_dims: tuple = ()


@dataclass(frozen=True, eq=False)
class RawSolution:
    """What a solve returned, before any exact re-evaluation.

    Attributes
    ----------
    status : str
        Normalized status (module docstring).
    solver_status : str or None
        The status string cvxpy reported.
    Sigma, L, P : ndarray or None
        Primal covariance, ``L = K Sigma`` and the value matrix ``P`` (dual of
        the covariance form, primal of the value form) when available.
    value : float or None
        The SDP objective value (a hint).
    solver_time, setup_time, wall_time : float or None
        Solver-reported time, cvxpy compilation time, total wall time (s).
    peak_memory_mb : float or None
        Peak resident memory of the worker process (isolated solves only).
    isolated : bool
    message : str or None
    """

    __repr__ = summary_repr

    status: str
    solver_status: str | None
    Sigma: np.ndarray | None
    L: np.ndarray | None
    P: np.ndarray | None
    value: float | None
    solver_time: float | None
    setup_time: float | None
    wall_time: float
    peak_memory_mb: float | None = None
    isolated: bool = False
    message: str | None = None


_STATUS = {
    "optimal": "optimal",
    "optimal_inaccurate": "optimal_inaccurate",
    "infeasible": "infeasible",
    "infeasible_inaccurate": "infeasible_inaccurate",
    "unbounded": "unbounded",
    "unbounded_inaccurate": "unbounded_inaccurate",
    "infeasible_or_unbounded": "infeasible",
}


def _solver_options(solver: str, time_limit: float) -> dict:
    if solver == "CLARABEL":
        return {"direct_solve_method": "faer", "max_threads": _threads(), "chordal_decomposition_enable": True,
                "time_limit": float(time_limit)}
    return {"eps_abs": SCS_EPS, "eps_rel": SCS_EPS, "time_limit_secs": float(time_limit), "max_iters": 200_000}


def _value(x) -> np.ndarray | None:
    return None if x is None else np.array(x, dtype=float)


def solve_in_process(data: SdpData, route: str, time_limit: float = DEFAULT_TIME_LIMIT) -> RawSolution:
    """Build and solve the SDP of ``data`` with ``route`` in this process (no memory protection).

    >>> import numpy as np
    >>> I = np.eye(1)
    >>> sol = solve_in_process(SdpData("value", 0.5 * I, I, I, I, I), "clarabel-value")
    >>> sol.status, bool(abs(sol.value - sol.P[0, 0]) < 1e-12)      # value = tr(P Psi), Psi = 1
    ('optimal', True)
    """
    import cvxpy as cp

    solver, form = ROUTES[route]
    if form != data.form:
        raise InputError(f"route {route!r} solves the {form} form, the data is {data.form}", culprit="route")
    t0 = time.perf_counter()
    try:
        if form == "covariance":
            from .covariance import build_covariance_sdp

            model = build_covariance_sdp(data.A, data.B, data.Q, data.R, data.Psi, data.sigma0)
        elif form == "value":
            from .covariance import build_value_sdp

            model = build_value_sdp(data.A, data.B, data.Q, data.R, data.Psi, data.sigma0)
        else:
            from .structured import build_structured_sdp

            model = build_structured_sdp(data.A, data.B, data.Q, data.R, data.Psi, data.mask, data.x_dims,
                                         data.sigma0)
        model.problem.solve(solver=solver, **_solver_options(solver, time_limit))
    except MemoryError:
        return RawSolution("out_of_memory", None, None, None, None, None, None, None,
                           time.perf_counter() - t0, message="MemoryError during model build or solve")
    except cp.error.SolverError as exc:
        return RawSolution("solver_error", None, None, None, None, None, None, None,
                           time.perf_counter() - t0, message=str(exc))
    wall = time.perf_counter() - t0
    prob = model.problem
    raw = str(prob.status)
    stats = prob.solver_stats
    solver_time = None if stats is None or stats.solve_time is None else float(stats.solve_time)
    status = _STATUS.get(raw)
    if status is None:   # user_limit and anything new
        spent = solver_time if solver_time is not None else wall
        status = "time_limit" if spent >= 0.9 * time_limit else "iteration_limit"
    d = data.A.shape[0]
    Sigma = L = P = None
    if form == "covariance":
        Sigma, L = _value(model.Sigma.value), _value(model.L.value)
        Z = model.lyapunov_constraint.dual_value
        P = None if Z is None else np.array(Z, float)[:d, :d]
    elif form == "value":
        P = _value(model.P.value)
        Z = model.bellman_constraint.dual_value
        if Z is not None:
            Z = np.array(Z, float)
            Sigma, L = Z[:d, :d], -Z[d:, :d]
    else:
        Sigma, L = _value(model.Sigma.value), _value(model.L.value)
    value = None if prob.value is None or not np.isfinite(prob.value) else float(prob.value)
    comp = getattr(prob, "compilation_time", None)
    return RawSolution(status, raw, Sigma, L, P, value, solver_time, None if comp is None else float(comp), wall)


def _package_root() -> str:
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def solve_isolated(data: SdpData, route: str, time_limit: float = DEFAULT_TIME_LIMIT,
                   memory_limit_mb: float | None = None) -> RawSolution:
    """Solve in a child process whose address space is capped at ``memory_limit_mb``.

    An allocation failure, a crash or a hang of the solver ends the child,
    not the caller: the result then has status ``"out_of_memory"``,
    ``"solver_error"`` or ``"time_limit"``.  Arrays travel through ``.npz``
    files read with ``allow_pickle=False``.

    >>> import numpy as np
    >>> I = np.eye(2)
    >>> sol = solve_isolated(SdpData("value", 0.5 * I, I, I, I, I), "scs-value", 30.0)
    >>> sol.status, sol.isolated, sol.peak_memory_mb > 0
    ('optimal', True, True)
    """
    cap = default_memory_limit_mb() if memory_limit_mb is None else float(memory_limit_mb)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="netlqr-sdp-") as tmp:
        inp, out = os.path.join(tmp, "in.npz"), os.path.join(tmp, "out.npz")
        arrays = {k: getattr(data, k) for k in ("A", "B", "Q", "R", "Psi")}
        if data.mask is not None:
            arrays["mask"] = np.asarray(data.mask, bool)
        meta = {"form": data.form, "sigma0": float(data.sigma0), "x_dims": [int(v) for v in data.x_dims],
                "route": route, "time_limit": float(time_limit)}
        np.savez(inp, meta=np.array(json.dumps(meta)), **arrays)
        limit = int(cap * 1024 * 1024)

        def cap_memory() -> None:  # runs in the child before exec
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

        env = dict(os.environ)
        env["PYTHONPATH"] = _package_root() + os.pathsep + env.get("PYTHONPATH", "")
        env.setdefault("MALLOC_ARENA_MAX", "2")
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, str(max(_threads(), 1)))
        try:
            proc = subprocess.run([sys.executable, "-m", "netlqr_theory.sdp._worker", inp, out], env=env,
                                  preexec_fn=cap_memory, capture_output=True, text=True,
                                  timeout=time_limit + 30.0 + 0.5 * time_limit)
        except subprocess.TimeoutExpired:
            return RawSolution("time_limit", None, None, None, None, None, None, None, time.perf_counter() - t0,
                               isolated=True, message=f"worker killed after {time_limit:g} s budget")
        wall = time.perf_counter() - t0
        err = (proc.stderr or "")[-2000:]
        if proc.returncode != 0 or not os.path.exists(out):
            low = err.lower()
            oom = any(k in low for k in ("memory allocation", "memoryerror", "bad_alloc", "cannot allocate memory"))
            status = "out_of_memory" if oom else "solver_error"
            msg = (f"worker exited with code {proc.returncode}"
                   + (f" (memory cap {cap:.0f} MB)" if oom else "") + (f": {err.strip().splitlines()[-1]}"
                                                                       if err.strip() else ""))
            return RawSolution(status, None, None, None, None, None, None, None, wall, isolated=True, message=msg)
        with np.load(out, allow_pickle=False) as z:
            info = json.loads(str(z["meta"]))
            arr = {k: (np.array(z[k]) if k in z.files else None) for k in ("Sigma", "L", "P")}
    return RawSolution(info["status"], info["solver_status"], arr["Sigma"], arr["L"], arr["P"], info["value"],
                       info["solver_time"], info["setup_time"], wall, info["peak_memory_mb"], True,
                       info.get("message"))


def worker_main(argv: Sequence[str]) -> int:
    """Entry point of the child process: ``python -m netlqr_theory.sdp._worker IN.npz OUT.npz``."""
    inp, out = argv[0], argv[1]
    with np.load(inp, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        data = SdpData(meta["form"], z["A"], z["B"], z["Q"], z["R"], z["Psi"], meta["sigma0"],
                       np.array(z["mask"]) if "mask" in z.files else None, tuple(meta["x_dims"]))
    from .._threads import apply_default

    apply_default()
    sol = solve_in_process(data, meta["route"], meta["time_limit"])
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    info = {"status": sol.status, "solver_status": sol.solver_status, "value": sol.value,
            "solver_time": sol.solver_time, "setup_time": sol.setup_time, "peak_memory_mb": peak,
            "message": sol.message}
    arrays = {k: v for k, v in (("Sigma", sol.Sigma), ("L", sol.L), ("P", sol.P)) if v is not None}
    np.savez(out, meta=np.array(json.dumps(info)), **arrays)
    return 0


def solve(data: SdpData, route: str, *, time_limit: float = DEFAULT_TIME_LIMIT,
          memory_limit_mb: float | None = None, isolate: bool | None = None,
          front_sum4: float | None = None) -> RawSolution:
    """Solve ``data`` with ``route``: refuse if the memory estimate exceeds the cap, isolate large solves.

    Parameters
    ----------
    isolate : bool or None
        ``True``: always a capped child process; ``False``: in this process
        (only when the estimate fits the cap); ``None``: isolate when the
        memory estimate exceeds :data:`ISOLATE_ABOVE_MB`.

    >>> import numpy as np
    >>> I = np.eye(3)
    >>> solve(SdpData("covariance", 0.5 * I, I, I, I, I), "clarabel-covariance", memory_limit_mb=10).status
    'refused'
    """
    if route not in ROUTES:
        raise InputError(f"unknown route {route!r}: choose one of {', '.join(ROUTES)}", culprit="route")
    time_limit = check_real(time_limit, "time_limit", positive=True)
    cap = default_memory_limit_mb() if memory_limit_mb is None else float(memory_limit_mb)
    d_x, d_u = data.B.shape
    est = estimate(route, d_x=d_x, d_u=d_u, front_sum4=front_sum4)
    if est.memory_mb + WORKER_BASELINE_MB > cap:
        return RawSolution("refused", None, None, None, None, None, None, None, 0.0,
                           message=f"estimated memory {est.memory_mb:.0f} MB (+{WORKER_BASELINE_MB:.0f} MB "
                                   f"worker) exceeds the cap of {cap:.0f} MB ({est.basis})")
    if isolate is None:
        isolate = est.memory_mb > ISOLATE_ABOVE_MB
    if isolate:
        return solve_isolated(data, route, time_limit, cap)
    return solve_in_process(data, route, time_limit)




def elimination_fronts(pattern: np.ndarray) -> np.ndarray:
    """Front sizes ``w_i`` of a greedy minimum-degree elimination of a symmetric sparsity pattern.

    Eliminating vertex ``v`` creates the clique ``{v} ∪ N(v)`` of the chordal
    completion; ``w = |N(v)| + 1``.  This stands in for the ordering of
    Clarabel's chordal decomposition: the dense KKT blocks of a clique of size
    ``w`` hold ``~w^4 / 4`` numbers, so ``sum w_i^4`` predicts time and memory
    (fit in :func:`estimate`).

    >>> import numpy as np
    >>> path = np.eye(4, k=1, dtype=bool) | np.eye(4, k=-1, dtype=bool)
    >>> elimination_fronts(path).tolist()
    [2.0, 2.0, 2.0, 1.0]
    """
    G = np.array(pattern, dtype=bool)
    G = G | G.T
    np.fill_diagonal(G, False)
    n = G.shape[0]
    alive = np.ones(n, bool)
    deg = G.sum(axis=1).astype(np.int64)
    fronts = np.empty(n)
    big = np.iinfo(np.int64).max
    for k in range(n):
        v = int(np.argmin(np.where(alive, deg, big)))
        nb = np.flatnonzero(G[v] & alive)
        fronts[k] = nb.size + 1
        if nb.size > 1:
            G[np.ix_(nb, nb)] = True
            G[nb, nb] = False
        alive[v] = False
        G[v, :] = False
        G[:, v] = False
        if nb.size:
            deg[nb] = G[nb].sum(axis=1)
    return fronts

def structured_lmi_pattern(A: np.ndarray, B: np.ndarray, Psi: np.ndarray, mask: np.ndarray,
                           x_dims: Sequence[int]) -> np.ndarray:
    """Aggregate sparsity of ``[[Sigma - Psi, A Sigma - B L], [*, Sigma]]`` for block-diagonal ``Sigma`` and ``L`` in ``mask``.

    >>> import numpy as np
    >>> P = structured_lmi_pattern(np.zeros((2, 2)), np.eye(2), np.eye(2), np.eye(2, dtype=bool), (1, 1))
    >>> int(P.sum())      # the three diagonals of a 4 x 4 block pattern with diagonal blocks
    8
    """
    d = A.shape[0]
    xo = np.concatenate([[0], np.cumsum(np.asarray(x_dims, int))])
    S = np.zeros((d, d), bool)
    for j in range(len(x_dims)):
        S[xo[j]:xo[j + 1], xo[j]:xo[j + 1]] = True
    off = ((np.abs(A) > 0).astype(int) @ S.astype(int) > 0) | ((np.abs(B) > 0).astype(int) @ mask.astype(int) > 0)
    return np.block([[S | (np.abs(Psi) > 0), off], [off.T, S]])


__all__ = ["PREFERENCE", "ROUTES", "SCS_EPS", "ISOLATE_ABOVE_MB", "RouteEstimate", "RouteChoice", "estimate",
           "choose_route", "SdpData", "RawSolution", "solve", "solve_in_process", "solve_isolated",
           "default_memory_limit_mb", "elimination_fronts", "structured_lmi_pattern"]
