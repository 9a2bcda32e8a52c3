"""The ``decay`` section of ``netlqr verify`` (:func:`report_section`)."""
from __future__ import annotations

from typing import Any

import numpy as np

from .analysis import analyze_controller, decay_controllers
from .common import max_distance, to_json
from .gradient import TRUNCATION
from .measurement import NORMALIZATION, representative_agents


# ============================================================ report section
#: Default ranges of the ``decay`` section (kept small enough for ``verify`` on the 11x11 grid).
#: Above this many coordinates (``d_x + d_u``) the decay section measures the localized gradient
#: errors of the representative agents only (the ED measurement always uses them).
LARGE_SYSTEM = 1000

SECTION_DEFAULTS = {"t_max": 20, "walk_t_max": 20, "ed_agents": 6, "powers": (1, 2, 5, 10),
                    "gradient_kappas": (0, 1, 2, 3, 5, 10, 20)}


def report_section(ctx: Any) -> dict:
    """The ``decay`` section of ``netlqr verify``: every check for ``K0``, ``K_star``, ``K_sdp`` (with
    ``--sdp``; reuses ``ctx.cache["sdp_result"]`` when a section stored one) and extra controllers from
    ``ctx.cache["controllers"]`` (name -> K, for example iterates of the algorithm).

    Keys: ``settings`` (ranges used), ``controllers.<name>.lemma1.verdict`` / ``.witness``,
    ``controllers.<name>.lemma2.walks.verdict``, ``controllers.<name>.lemma2.interaction.verdict`` /
    ``.value``, ``controllers.<name>.ed.rho``, ``controllers.<name>.sed.K.c`` / ``.gamma``, and more
    (see :meth:`ControllerDecay.to_dict`).
    """
    system = ctx.system
    opts = dict(SECTION_DEFAULTS)
    opts.update({k: v for k, v in (ctx.options or {}).get("decay", {}).items()} if isinstance(
        (ctx.options or {}).get("decay"), dict) else {})
    g = system.graph
    dmax = max_distance(g)
    agents = representative_agents(g, int(opts["ed_agents"]))
    large = system.d_x + system.d_u > LARGE_SYSTEM
    grad_agents = agents if large else None
    gk = tuple(sorted({k for k in opts["gradient_kappas"] if k <= dmax} | {dmax}))
    extra = ctx.cache.get("controllers") if isinstance(ctx.cache.get("controllers"), dict) else None
    want_sdp = bool((ctx.options or {}).get("sdp"))
    sdp_arg = (ctx.cache.get("sdp_result") or True) if want_sdp else False
    ctrls = decay_controllers(system, optimal=ctx.optimal, extra=extra, sdp=sdp_arg)
    certified = {}
    out: dict = {"settings": {
        "lemma1": {"t_range": [1, int(opts["t_max"])], "kappa_range": [0, max(dmax - 1, 0)],
                   "reading": "exact (dist(i,j) = kappa, dist(i',j) = kappa + 1)"},
        "lemma2": {"t_range": [0, int(opts["walk_t_max"])], "kappa_range": [0, min(20, dmax)],
                   "pairs": "dist==kappa"},
        "ed": {"agents": list(agents), "kappa_range": [0, max(dmax - 1, 0)], "normalization": NORMALIZATION},
        "gradient_error": {"kappas": list(gk), "r": dmax, "truncation": TRUNCATION,
                           "agents": "all" if grad_agents is None else list(grad_agents)},
        "sed_powers": list(opts["powers"]),
        "certified": bool(ctx.certify)},
        "controllers": {}}
    for name, K in ctrls.items():
        ctx.progress(f"decay: {name}")
        cert = _certified_evaluation(ctx, name, K) if ctx.certify else None
        a = analyze_controller(system, K, name, t_max=int(opts["t_max"]), ed_agents=agents, gradient_kappas=gk,
                               powers=tuple(opts["powers"]), certify=bool(ctx.certify), certified=cert,
                               walk_t_max=int(opts["walk_t_max"]), gradient_agents=grad_agents,
                               progress=lambda m: ctx.progress(f"decay: {m}"))
        out["controllers"][name] = a.to_dict()
        certified[name] = cert is not None
    out["settings"]["certified_P_Xi_grad"] = certified
    if "K0" not in ctrls:
        out["notes"] = ["K0 does not stabilize: omitted"]
    return to_json(out)


def _certified_evaluation(ctx: Any, name: str, K: np.ndarray) -> Any:
    """The certified evaluation of ``K``, shared with other sections (:meth:`VerifyContext.certified_evaluation`)."""
    return ctx.certified_evaluation(name, K)

__all__ = ["report_section", "SECTION_DEFAULTS", "LARGE_SYSTEM"]
