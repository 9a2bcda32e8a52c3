"""The report's own sections: the system, the optimum, ``K0`` and a run of Algorithm 1.

Each section is ``section(ctx) -> dict`` of plain JSON data; with certification
the optimum's and ``K0``'s enclosures are attached where the values are computed
(:mod:`netlqr_theory.certify.section`).  The sections of other packages take
plain inputs; :mod:`.build` hands them over.
"""
from __future__ import annotations

import numpy as np

from .certification import Given
from .context import VerifyContext, stabilize_hint, open_loop_rho


def _dims(d: tuple[int, ...]) -> list[int] | str:
    """Block sizes, abbreviated when all equal (``"all 1"``)."""
    return f"all {d[0]}" if len(set(d)) == 1 else list(d)


def system_section(ctx: VerifyContext) -> dict:
    s = ctx.system
    g = s.graph
    out = {
        "name": s.name,
        "n_agents": s.n,
        "d_x": s.d_x,
        "d_u": s.d_u,
        "state_dims": _dims(s.state_dims),
        "input_dims": _dims(s.input_dims),
        "graph": {
            "family": g.family,
            "description": g.describe(),
            "n_edges": len(g.edges),
            "diameter": int(g.diameter) if g.is_connected else None,
            "connected": g.is_connected,
        },
        "sigma0": Given(s.sigma0),
        "open_loop_spectral_radius": open_loop_rho(s),
        "local_costs": s.local_costs_source,
        "local_costs_psd": s.local_costs_psd,
        "paper_flags": list(s.meta.get("paper_flags", [])),
    }
    if not g.is_connected:
        out["graph"]["note"] = ("the graph is disconnected: its diameter is infinite (null); agents in different "
                                "components never interact, and a range of n hops acts as no limit")
    return out


def optimal_section(ctx: VerifyContext) -> dict:
    """The DARE optimum; with certification, its enclosures attached here (:func:`certify.section.enclose_optimal`)."""
    opt = ctx.optimal
    ev = opt.evaluation
    out = {
        "cost": opt.cost,
        "cost_via_xi": ev.cost_via_xi,
        "spectral_radius": opt.spectral_radius,
        "riccati_residual": opt.riccati_residual,
        "lyapunov_residual": max(ev.residual_P, ev.residual_Xi),
        "stabilizing": bool(opt.stabilizing),
        "gradient_norm": float(np.linalg.norm(ev.gradient)),
        "solver": opt.method,
    }
    if ctx.certify:
        from ..bounds.primitives import CERTIFICATE_FAILURES
        from ..certify.section import enclose_optimal

        try:
            bracket = ctx.optimal_bracket()
        except CERTIFICATE_FAILURES as exc:
            ctx.record_error("certified bracket of C(K*)", exc)
            bracket = None
        enclose_optimal(ctx.system, opt, out, bracket=bracket, log=ctx.certification)
    return out


def initial_section(ctx: VerifyContext) -> dict:
    """``K0``: stable or not, its cost; with certification, the certified verdict and enclosures attached
    here (:func:`certify.section.enclose_initial`)."""
    out = _initial_values(ctx)
    if ctx.certify:
        from ..certify.section import enclose_initial

        enclose_initial(ctx.system, ctx.initial, out, log=ctx.certification)
    return out


def _initial_values(ctx: VerifyContext) -> dict:
    ev = ctx.initial
    rho = ctx.initial_spectral_radius
    if ev is None:
        return {"stable": False, "stable_basis": "floating point eigenvalues", "spectral_radius": rho,
                "cost": None, "note": f"K0 does not stabilize: C(K0) = +inf; {stabilize_hint(ctx.settings.r)}"}
    return {
        "stable": True,
        "stable_basis": "floating point eigenvalues",
        "spectral_radius": rho,
        "cost": ev.cost,
        "cost_via_xi": ev.cost_via_xi,
        "gradient_norm": float(np.linalg.norm(ev.gradient)),
        "lyapunov_residual": max(ev.residual_P, ev.residual_Xi),
    }


def default_iterates(n_agents: int) -> int:
    """Steps of the report's Algorithm 1 run when none are asked for: 100 up to 200 agents, else 0
    (each step needs a decomposition of the closed loop)."""
    return 100 if n_agents <= 200 else 0


def algorithm_section(ctx: VerifyContext) -> dict:
    """A run of Algorithm 1 at the settings' ``kappa``, ``r`` and ``eta`` from ``K0``, every iterate kept.

    The bounds section checks the theorem's hypotheses at each iterate (``ctx.run``); the decay
    section checks the last one as controller ``K_alg``.  Length: ``settings.iterates`` (default
    :func:`default_iterates`; 0 skips), at most ``T``.
    """
    s = ctx.settings
    T = default_iterates(ctx.system.n) if s.iterates is None else s.iterates
    T = min(T, s.T)
    settings = {"T": T, "kappa": s.kappa, "r": s.r, "eta": Given(s.eta), "estimator": "localized", "K0": "system.K0"}
    if T <= 0:
        return {"settings": settings, "status": "skipped",
                "note": "no steps requested (netlqr verify --iterates T runs T steps)"}
    if ctx.initial is None:
        return {"settings": settings, "status": "skipped", "note": f"K0 does not stabilize; {stabilize_hint(ctx.settings.r)}"}
    from ..algorithm import run_algorithm

    K0 = ctx.system.project(ctx.system.K0, s.r)
    if not np.array_equal(K0, ctx.system.K0):
        return {"settings": settings, "status": "skipped",
                "note": f"K0 is not in M^{s.r} (it acts on states more than r = {s.r} hops away); "
                        f"{stabilize_hint(ctx.settings.r)}"}
    # where the run's modal fast path does not apply, a recorder keeps each iterate's K-dependent scalars
    # from the run's own evaluations, so the bounds section checks the iterates without solving again
    from ..algorithm import modal_structure
    from ..bounds.trajectory import TrajectoryRecorder

    recorder = None if modal_structure(ctx.system, K0, s.kappa, s.r) is not None else \
        TrajectoryRecorder(ctx.system, r=s.r)
    run = run_algorithm(ctx.system, kappa=s.kappa, r=s.r, eta=s.eta, T=T, estimator="localized",
                        step_size_check=recorder, optimal=ctx.optimal, keep_every=1)
    ctx.run = run
    ctx.run_records = recorder
    ctx.controllers["K_alg"] = run.K_final
    c_star = ctx.optimal.cost
    return {
        "settings": settings,
        "status": run.status,
        "message": run.message,
        "iterations": int(run.iterations),
        "initial_cost": float(run.cost[0]),
        "final_cost": float(run.cost[-1]),
        "final_rel_gap": float((run.cost[-1] - c_star) / c_star),
        "final_spectral_radius": float(run.spectral_radius[-1]),
        "max_estimator_error": float(np.max(run.estimator_error)) if len(run.estimator_error) else 0.0,
        "monotone_decrease": bool(np.all(np.diff(run.cost) <= 0)),
        "note": "every iterate is checked by the bounds section; the last one by the decay section as K_alg",
    }
