"""The ``decay`` section of ``netlqr verify`` (:func:`decay_section`): plain inputs, plain JSON data out."""
from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .analysis import DecaySettings, SharedResults, analyze_controller, decay_controllers
from .common import max_distance, to_json
from .gradient import TRUNCATION
from .measurement import LARGE_SYSTEM, NORMALIZATION, fit_agents


# ============================================================ report section
#: Default ranges of the ``decay`` section (kept small enough for ``verify`` on the 11x11 grid).
#: Above :data:`~netlqr_theory.decay.measurement.LARGE_SYSTEM` coordinates (``d_x + d_u``) the decay
#: section measures the ED and the localized gradient errors of representative agents only, and says which.
SECTION_DEFAULTS = {"t_max": 20, "walk_t_max": 20, "powers": (1, 2, 5, 10),
                    "gradient_kappas": (0, 1, 2, 3, 5, 10, 20)}


def section_settings(system: Any, *, certify: bool = True) -> DecaySettings:
    """The :class:`~netlqr_theory.decay.analysis.DecaySettings` of the section on ``system``: the ranges of
    :data:`SECTION_DEFAULTS`, the gradient's ``kappa`` up to the largest distance, and the agents of
    :func:`~netlqr_theory.decay.measurement.fit_agents` (all, or the sample of a large system).

    >>> from netlqr_theory.examples import paper_system
    >>> section_settings(paper_system("line", n=6)).gradient_kappas
    (0, 1, 2, 3, 5)
    """
    opts = SECTION_DEFAULTS
    dmax = max_distance(system.graph)
    sampled = fit_agents(system)
    gk = tuple(sorted({k for k in opts["gradient_kappas"] if k <= dmax} | {dmax}))
    return DecaySettings(t_max=int(opts["t_max"]), walk_t_max=int(opts["walk_t_max"]), powers=tuple(opts["powers"]),
                         certify=bool(certify), ed_agents=sampled, gradient_kappas=gk, gradient_agents=sampled)


def _settings_json(system: Any, st: DecaySettings) -> dict:
    dmax = max_distance(system.graph)
    sampled = st.ed_agents
    agents_json: Any = "all" if sampled is None else list(sampled)
    return {
        "lemma1": {"t_range": [1, st.t_max], "kappa_range": [0, max(dmax - 1, 0)],
                   "reading": "exact (dist(i,j) = kappa, dist(i',j) = kappa + 1)"},
        "lemma2": {"t_range": [0, st.walk_t_max], "kappa_range": [0, min(20, dmax)], "pairs": "dist==kappa"},
        "ed": {"agents": agents_json, "kappa_range": [0, max(dmax - 1, 0)], "normalization": NORMALIZATION,
               "fit": "one fit per controller (decay.fitted_decay), shared with --ed-constants fitted and "
                      "netlqr figure decay",
               **({} if sampled is None else {"sampled_note": f"{system.d_x + system.d_u} coordinates > "
                                              f"{LARGE_SYSTEM}: {len(sampled)} representative agents measured"})},
        "gradient_error": {"kappas": list(st.gradient_kappas or ()), "r": dmax, "truncation": TRUNCATION,
                           "agents": agents_json},
        "sed_powers": list(st.powers),
        "certified": bool(st.certify)}


def decay_section(system: Any, controllers: Mapping[str, np.ndarray] | None = None, *, optimal: Any = None,
                  shared: Mapping[str, SharedResults] | None = None, certify: bool = True,
                  notes: Sequence[str] = (), progress: Callable[[str], None] | None = None) -> dict:
    """Every decay check for the ``controllers`` (name -> K; default ``K0`` if it stabilizes and
    ``K_star``, :func:`~netlqr_theory.decay.decay_controllers`, with ``optimal`` the DARE optimum when
    the caller has it).

    Plain inputs: the system, the controllers and, per controller name, what other sections already
    computed (``shared``: :class:`~netlqr_theory.decay.analysis.SharedResults` with the floating and the
    certified evaluation and the controller's one ED fit,
    :func:`~netlqr_theory.decay.measurement.fitted_decay`; measured here when absent).  ``notes`` are
    added to the section's notes (the report says there why a controller is missing).  Keys:
    ``settings`` (ranges used; ``ed.agents`` says which agents the fit measured),
    ``controllers.<name>.lemma1.verdict`` / ``.witness``, ``controllers.<name>.lemma2.walks.verdict``,
    ``controllers.<name>.lemma2.interaction.verdict`` / ``.value``, ``controllers.<name>.ed.rho``,
    ``controllers.<name>.sed.K.c`` / ``.gamma``, and more (see :meth:`ControllerDecay.to_dict`).

    >>> from netlqr_theory.examples import paper_system
    >>> out = decay_section(paper_system("line", n=5), certify=False)
    >>> sorted(out["controllers"]), out["settings"]["ed"]["agents"]
    (['K0', 'K_star'], 'all')
    """
    say = progress or (lambda m: None)
    st = section_settings(system, certify=certify)
    ctrls = dict(controllers) if controllers is not None else decay_controllers(system, optimal=optimal)
    out: dict = {"settings": _settings_json(system, st), "controllers": {}}
    certified = {}
    for name, K in ctrls.items():
        say(f"decay: {name}")
        sh = (shared or {}).get(name) or SharedResults()
        if not certify:
            sh = SharedResults(sh.evaluation, None, sh.ed, sh.solver)
        a = analyze_controller(system, K, name, st, shared=sh, progress=lambda m: say(f"decay: {m}"))
        out["controllers"][name] = a.to_dict()
        certified[name] = sh.certified is not None
    out["settings"]["certified_P_Xi_grad"] = certified
    notes = (["K0 does not stabilize: omitted"] if "K0" not in ctrls else []) + list(notes)
    if notes:
        out["notes"] = notes
    return to_json(out)


#: The name kept for the package's public surface.
report_section = decay_section

__all__ = ["decay_section", "report_section", "section_settings", "SECTION_DEFAULTS", "LARGE_SYSTEM"]
