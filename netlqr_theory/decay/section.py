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
    ``sdp``: the SDP solved once for the whole verification, :meth:`VerifyContext.sdp_result
    <netlqr_theory.report.VerifyContext.sdp_result>`) and the extra controllers of ``ctx.controllers``
    (name -> K: the last iterate of the algorithm section, ``K_alg``).

    Keys: ``settings`` (ranges used), ``controllers.<name>.lemma1.verdict`` / ``.witness``,
    ``controllers.<name>.lemma2.walks.verdict``, ``controllers.<name>.lemma2.interaction.verdict`` /
    ``.value``, ``controllers.<name>.ed.rho``, ``controllers.<name>.sed.K.c`` / ``.gamma``, and more
    (see :meth:`ControllerDecay.to_dict`).  Summary lines (``ctx.summarize``): Lemma 1, Lemma 2 with the
    table's constants and with the tightest constants found, over the controllers checked.
    """
    system = ctx.system
    opts = dict(SECTION_DEFAULTS)
    g = system.graph
    dmax = max_distance(g)
    agents = representative_agents(g, int(opts["ed_agents"]))
    large = system.d_x + system.d_u > LARGE_SYSTEM
    grad_agents = agents if large else None
    gk = tuple(sorted({k for k in opts["gradient_kappas"] if k <= dmax} | {dmax}))
    sdp_arg: Any = False
    sdp_note = None
    if ctx.settings.sdp:
        from ..errors import NetlqrError

        try:
            sdp_arg = ctx.sdp_result()
        except (NetlqrError, ImportError) as exc:
            sdp_note = f"K_sdp omitted: the SDP solve failed ({ctx.record_error('SDP solve', exc)})"
    ctrls = decay_controllers(system, optimal=ctx.optimal, extra=dict(ctx.controllers) or None, sdp=sdp_arg)
    if ctx.settings.sdp and sdp_note is None and "K_sdp" not in ctrls:
        sdp_note = "K_sdp omitted: the SDP gave no stabilizing controller (see the sdp section)"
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
    notes = (["K0 does not stabilize: omitted"] if "K0" not in ctrls else []) + ([sdp_note] if sdp_note else [])
    if notes:
        out["notes"] = notes
    out = to_json(out)
    summarize(ctx, out)
    return out


#: Verdicts over several controllers: the strongest finding decides (one violation violates).
_ORDER = ("violated", "inconclusive", "holds", "vacuous")


def _combine(verdicts: dict[str, str]) -> str:
    present = set(verdicts.values())
    return next((v for v in _ORDER if v in present), "inconclusive")


def _by_verdict(verdicts: dict[str, str]) -> str:
    groups: dict[str, list[str]] = {}
    for name, v in verdicts.items():
        groups.setdefault(v, []).append(name)
    return "; ".join(f"{v} for {', '.join(names)}" for v, names in sorted(groups.items(),
                                                                         key=lambda kv: _ORDER.index(kv[0])))


def summarize(ctx: Any, out: dict) -> None:
    """Summary lines of the section: each lemma's statement over the controllers checked."""
    ctrls = out.get("controllers") or {}
    if not ctrls or not hasattr(ctx, "summarize"):
        return
    names = ", ".join(ctrls)

    def statement_verdicts(path: tuple[str, ...]) -> dict[str, str]:
        got = {}
        for name, c in ctrls.items():
            x: Any = c
            for p in path:
                x = x.get(p) if isinstance(x, dict) else None
            if isinstance(x, dict) and x.get("verdict") in _ORDER:
                got[name] = x["verdict"]
        return got

    v1 = statement_verdicts(("lemma1", "statement"))
    if v1:
        hyp = {n: (c.get("lemma1") or {}).get("verdict") for n, c in ctrls.items()}
        failed = [n for n, h in hyp.items() if h == "violated"]
        w = ((ctrls[failed[0]].get("lemma1") or {}).get("witness") or {}) if failed else {}
        where = f" (first: {failed[0]} at t = {w.get('t')}, kappa = {w.get('kappa')})" if w else ""
        rest = {n: v for n, v in v1.items() if n not in failed}
        reason = (f"the hypothesis ||[(A-BK)^t]_i'j|| <= rho ||[(A-BK)^t]_ij|| fails for {', '.join(failed)}{where}"
                  if failed else "")
        if rest:
            reason = "; ".join(x for x in (reason, _by_verdict(rest)) if x)
        ctx.summarize("lem:conditionsForLQR1", f"ratio hypothesis => ED ({names})", _combine(v1), reason)
    for key, what in (("statement", "the table's constants"), ("statement_tightest", "the tightest constants")):
        v2 = statement_verdicts(("lemma2", key))
        no_row = all("has no row" in str(((c.get("lemma2") or {}).get("walks") or {}).get("note", ""))
                     for c in ctrls.values())
        if not v2 or (key == "statement" and no_row):      # no table row: that reading does not apply
            continue
        sub = "interaction" if key == "statement" else "interaction_tightest"
        vals = {n: ((c.get("lemma2") or {}).get(sub) or {}).get("value") for n, c in ctrls.items()}
        worst = max(((v, n) for n, v in vals.items() if isinstance(v, (int, float))), default=None)
        reason = _by_verdict(v2)
        if worst is not None:
            reason += f"; largest overline[A - BK] D = {worst[0]:.4g} ({worst[1]}; the lemma needs <= 1)"
        ctx.summarize("lem:conditionsForLQR2", f"walks and interaction => ED, {what}", _combine(v2), reason)


def _certified_evaluation(ctx: Any, name: str, K: np.ndarray) -> Any:
    """The certified evaluation of ``K``, shared with other sections (:meth:`VerifyContext.certified_evaluation`)."""
    return ctx.certified_evaluation(name, K)

__all__ = ["report_section", "SECTION_DEFAULTS", "LARGE_SYSTEM"]
