"""The ``sdp`` section of ``netlqr verify --sdp``: :func:`sdp_section` of plain inputs.

The report solves the SDP once per verification (with the route and time limit
of the settings: ``sdp_route``, default ``"auto"``; ``sdp_time_limit``, default
60 s) and hands the result here; the decay section checks the same controller.
"""
from __future__ import annotations

import math

from ..serialize import json_number


def sdp_section(system, result, optimal, *, certify: bool = True) -> dict:
    """Report ``K_sdp`` of a solved centralized SDP (``result``: :func:`netlqr_theory.sdp.sdp_controller`)
    against the DARE optimum ``optimal``.

    Keys: ``cost`` (exact ``C(K_sdp)``), ``rel_diff`` (``(C(K_sdp) - C(K*)) /
    C(K*)``), ``solver``, ``route``, ``status``, ``solve_time``,
    ``dual_lower_bound`` (certified lower bound on ``C(K*)`` from the solver's
    dual point, repaired), ``dual_lower_bound_certified``,
    ``dual_raw_value`` (the unrepaired dual value), ``sdp_value`` (the
    objective, a hint), ``stable``, ``spectral_radius``, ``peak_memory_mb``,
    ``isolated``, ``message``.  A failed or inaccurate solve keeps its status;
    ``cost`` and ``rel_diff`` are then those of whatever controller came out
    (``None`` if none).

    Examples
    --------
    >>> from netlqr_theory.examples import paper_system
    >>> from netlqr_theory.lqr import optimal_controller
    >>> from netlqr_theory.sdp import sdp_controller
    >>> s = paper_system("line", n=5)
    >>> sec = sdp_section(s, sdp_controller(s), optimal_controller(s))
    >>> sec["status"], abs(sec["rel_diff"]) < 1e-8, sec["dual_lower_bound_certified"]
    ('optimal', True, True)
    """
    from .dual import dual_lower_bound

    res = result
    opt = optimal
    out: dict = {
        "route": res.route,
        "solver": res.solver,
        "form": res.form,
        "status": res.status,
        "solver_status": res.solver_status,
        "solved": res.solved,
        "cost": json_number(res.cost),
        "rel_diff": json_number((res.cost - opt.cost) / opt.cost) if math.isfinite(res.cost) else None,
        "stable": res.stable,
        "spectral_radius": json_number(res.spectral_radius),
        "sdp_value": json_number(res.sdp_value),
        "solve_time": json_number(res.solve_time),
        "solver_time": json_number(res.solver_time),
        "peak_memory_mb": json_number(res.peak_memory_mb),
        "isolated": res.isolated,
        "message": res.message,
    }
    if res.K is not None and certify and res.stable:
        enc = _certified_cost(system, res.K)
        if enc is not None:
            out["cost_enclosure"] = enc
    if res.choice is not None:
        out["route_reason"] = res.choice.reason
    if res.P is not None:
        b = dual_lower_bound(system, res.P, source=f"sdp:{res.route}", certify=certify)
        out["dual_lower_bound"] = json_number(b.lower)
        out["dual_lower_bound_certified"] = b.certified
        out["dual_raw_value"] = json_number(b.estimate)
        out["dual_repair_factor"] = json_number(b.alpha)
        out["dual_lower_bound_enclosure"] = None
        out["dual_lower_bound_note"] = ("proven lower bound on C(K*) (repaired dual point, M(alpha P) >= 0 "
                                        "certified)" if b.certified else f"not certified: {b.reason}")
        for key in ("dual_raw_value", "dual_repair_factor"):
            out[f"{key}_enclosure"] = None
            out[f"{key}_note"] = "floating point, uncertified: diagnostic of the repair"
    else:
        out["dual_lower_bound"] = None
        out["dual_lower_bound_certified"] = False
        out["dual_lower_bound_note"] = "the solver returned no dual point"
    return out


def _certified_cost(system, K):
    """``[lo, hi]`` enclosing ``C(K_sdp)`` from the certification layer (None when not certified)."""
    from ..certify import certified_evaluation

    ce = certified_evaluation(system, K)
    return ce.cost.as_list()


def report_section(ctx) -> dict:
    """The section from an object with ``system``, ``optimal``, ``certify`` and ``sdp_result()`` (the name of
    earlier versions; ``netlqr verify`` calls :func:`sdp_section`)."""
    return sdp_section(ctx.system, ctx.sdp_result(), ctx.optimal, certify=ctx.certify)


__all__ = ["sdp_section", "report_section"]
