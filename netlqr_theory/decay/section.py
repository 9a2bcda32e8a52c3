"""The ``decay`` section of ``netlqr verify`` (:func:`decay_section`): plain inputs, plain JSON data out."""
from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from .analysis import analyze_controller, decay_controllers
from .common import max_distance, to_json
from .gradient import TRUNCATION
from .measurement import LARGE_SYSTEM, NORMALIZATION, fit_agents


# ============================================================ report section
#: Default ranges of the ``decay`` section (kept small enough for ``verify`` on the 11x11 grid).
#: Above :data:`~netlqr_theory.decay.measurement.LARGE_SYSTEM` coordinates (``d_x + d_u``) the decay
#: section measures the ED and the localized gradient errors of representative agents only, and says which.
SECTION_DEFAULTS = {"t_max": 20, "walk_t_max": 20, "powers": (1, 2, 5, 10),
                    "gradient_kappas": (0, 1, 2, 3, 5, 10, 20)}


def decay_section(system: Any, *, optimal: Any, extra: Mapping[str, np.ndarray] | None = None, sdp: Any = False,
                  sdp_note: str | None = None, certify: bool = True,
                  controllers: Mapping[str, np.ndarray] | None = None, sdp_requested: bool | None = None,
                  certified: Mapping[str, Any] | None = None, ed_fits: Mapping[str, Any] | None = None,
                  progress: Callable[[str], None] | None = None) -> dict:
    """Every decay check for ``K0``, ``K_star``, ``K_sdp`` (``sdp``: an SDP result already solved, or
    ``False``) and the ``extra`` controllers (name -> K: the last iterate of Algorithm 1, ``K_alg``); or
    exactly the ``controllers`` given (name -> K, as :func:`~netlqr_theory.decay.decay_controllers` makes).

    Plain inputs: the system, the DARE optimum, and optionally the results other sections share, as
    data: ``certified`` (name -> certified evaluation or ``None``) and ``ed_fits`` (name -> the
    controller's one ED fit, :func:`~netlqr_theory.decay.measurement.fitted_decay`; measured here
    when absent).  Keys: ``settings`` (ranges used; ``ed.agents`` says which
    agents the fit measured), ``controllers.<name>.lemma1.verdict`` / ``.witness``,
    ``controllers.<name>.lemma2.walks.verdict``, ``controllers.<name>.lemma2.interaction.verdict`` /
    ``.value``, ``controllers.<name>.ed.rho``, ``controllers.<name>.sed.K.c`` / ``.gamma``, and more
    (see :meth:`ControllerDecay.to_dict`).
    """
    say = progress or (lambda m: None)
    opts = dict(SECTION_DEFAULTS)
    g = system.graph
    dmax = max_distance(g)
    sampled = fit_agents(system)
    gk = tuple(sorted({k for k in opts["gradient_kappas"] if k <= dmax} | {dmax}))
    ctrls = dict(controllers) if controllers is not None else \
        decay_controllers(system, optimal=optimal, extra=dict(extra or {}) or None, sdp=sdp)
    asked = (sdp is not False) if sdp_requested is None else bool(sdp_requested)
    if asked and sdp_note is None and "K_sdp" not in ctrls:
        sdp_note = "K_sdp omitted: the SDP gave no stabilizing controller (see the sdp section)"
    certified_in = dict(certified or {})
    certified = {}
    agents_json: Any = "all" if sampled is None else list(sampled)
    out: dict = {"settings": {
        "lemma1": {"t_range": [1, int(opts["t_max"])], "kappa_range": [0, max(dmax - 1, 0)],
                   "reading": "exact (dist(i,j) = kappa, dist(i',j) = kappa + 1)"},
        "lemma2": {"t_range": [0, int(opts["walk_t_max"])], "kappa_range": [0, min(20, dmax)],
                   "pairs": "dist==kappa"},
        "ed": {"agents": agents_json, "kappa_range": [0, max(dmax - 1, 0)], "normalization": NORMALIZATION,
               "fit": "one fit per controller (decay.fitted_decay), shared with --ed-constants fitted and "
                      "netlqr figure decay",
               **({} if sampled is None else {"sampled_note": f"{system.d_x + system.d_u} coordinates > "
                                              f"{LARGE_SYSTEM}: {len(sampled)} representative agents measured"})},
        "gradient_error": {"kappas": list(gk), "r": dmax, "truncation": TRUNCATION, "agents": agents_json},
        "sed_powers": list(opts["powers"]),
        "certified": bool(certify)},
        "controllers": {}}
    for name, K in ctrls.items():
        say(f"decay: {name}")
        cert = certified_in.get(name) if certify else None
        fit = (ed_fits or {}).get(name)
        a = analyze_controller(system, K, name, t_max=int(opts["t_max"]), ed_agents=sampled, gradient_kappas=gk,
                               powers=tuple(opts["powers"]), certify=bool(certify), certified=cert,
                               walk_t_max=int(opts["walk_t_max"]), gradient_agents=sampled,
                               progress=lambda m: say(f"decay: {m}"), ed=fit)
        out["controllers"][name] = a.to_dict()
        certified[name] = cert is not None
    out["settings"]["certified_P_Xi_grad"] = certified
    notes = (["K0 does not stabilize: omitted"] if "K0" not in ctrls else []) + ([sdp_note] if sdp_note else [])
    if notes:
        out["notes"] = notes
    return to_json(out)


#: The name kept for the package's public surface.
report_section = decay_section

__all__ = ["decay_section", "report_section", "SECTION_DEFAULTS", "LARGE_SYSTEM"]
