"""The ``netlqr verify`` report: sections computed in order on one context.

A section is a function ``section(ctx) -> dict`` returning plain JSON data.
:data:`SECTIONS` lists them as ``(name, "module:function", default_on)``; the
context caches what several sections share (the optimum, the initial
controller's evaluation), so nothing is solved twice.

Numbers: every numeric field ``x`` that the certification layer can enclose
gets a sibling ``x_enclosure: [lo, hi]``; a field that is not certified gets
``x_enclosure: null`` and ``x_note`` saying why ("floating point,
uncertified: ...").  Verdicts are ``true``, ``false`` or ``null`` (undecided).
"""
from __future__ import annotations

import importlib
import sys
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Callable

import numpy as np

from . import __version__
from .errors import InputError, UnstableControllerError
from .system import NetworkedSystem

#: (section name, "module:function", on by default)
SECTIONS: list[tuple[str, str, bool]] = [
    ("system", "netlqr_theory.report:system_section", True),
    ("optimal", "netlqr_theory.report:optimal_section", True),
    ("initial", "netlqr_theory.report:initial_section", True),
    ("sdp", "netlqr_theory.sdp:report_section", False),
    ("algorithm", "netlqr_theory.report:algorithm_section", True),
    ("decay", "netlqr_theory.decay:report_section", True),
    ("bounds", "netlqr_theory.bounds:report_section", True),
]

UNCERTIFIED = "floating point, uncertified"
#: Largest number of Algorithm 1 steps the report's algorithm section runs (``netlqr verify --iterates``).
MAX_ITERATES = 100_000


@dataclass(eq=False)
class VerifyContext:
    """Shared state of one ``verify`` run.

    Attributes
    ----------
    system : NetworkedSystem
    certify : bool
        False with ``--no-certify``: sections skip certification and label
        their numbers uncertified.
    options : dict
        Extra options from the CLI (for example ``{"sdp": True}``).
    cache : dict
        Free-form cache shared between sections.
    progress : callable
        ``progress(message)`` reports progress (stderr by default).
    """

    system: NetworkedSystem
    certify: bool = True
    options: dict = field(default_factory=dict)
    cache: dict = field(default_factory=dict)
    progress: Callable[[str], None] = field(default=lambda msg: None)

    @cached_property
    def optimal(self):
        """The DARE optimum (:class:`~netlqr_theory.lqr.OptimalController`)."""
        from .lqr import optimal_controller

        return optimal_controller(self.system)

    @cached_property
    def initial(self):
        """:class:`~netlqr_theory.lqr.Evaluation` of ``K0``, or ``None`` if ``K0`` does not stabilize."""
        from .lqr import evaluate

        try:
            return evaluate(self.system, self.system.K0)
        except UnstableControllerError:
            return None

    def certified_evaluation(self, name: str, K: np.ndarray):
        """``certify.certified_evaluation(system, K)``, computed once per controller name and shared by
        the sections; ``None`` when certification raised (the section then reports its numbers uncertified)."""
        key = ("certified_evaluation", name)
        if key not in self.cache:
            from .certify import certified_evaluation

            ev = None                # reuse a floating evaluation the context already holds
            if "optimal" in self.__dict__ and np.array_equal(K, self.optimal.K):
                ev = self.optimal.evaluation
            elif "initial" in self.__dict__ and self.initial is not None and np.array_equal(K, self.system.K0):
                ev = self.initial
            try:
                self.cache[key] = certified_evaluation(self.system, K, evaluation=ev)
            except Exception:       # certification is optional for the sections that ask
                self.cache[key] = None
        return self.cache[key]

    def optimal_bracket(self):
        """``certify.optimal_cost_bracket`` of the optimum, computed once (from the shared certified
        evaluation of ``K_star``) for the bounds section and the certification hook."""
        key = ("optimal_bracket",)
        if key not in self.cache:
            from .certify.bracket import optimal_cost_bracket

            opt = self.optimal
            self.cache[key] = optimal_cost_bracket(self.system, opt,
                                                   certified=self.certified_evaluation("K_star", opt.K))
        return self.cache[key]

    @cached_property
    def initial_spectral_radius(self) -> float:
        from .lqr import closed_loop, spectral_radius

        if not np.any(self.system.K0):                # A - B 0 = A
            return _open_loop_rho(self.system)
        return spectral_radius(closed_loop(self.system, self.system.K0))


def _open_loop_rho(system: NetworkedSystem) -> float:
    """``rho(A)`` in floating point, from the eigen-decomposition of a symmetric ``A`` that the
    evaluations and the DARE share (computed once per system), else ``lqr.spectral_radius``."""
    from .lqr import _structure, spectral_radius

    eig = _structure(system).a_eigh()
    if eig is not None:
        return float(np.abs(eig[0]).max()) if eig[0].size else 0.0
    return spectral_radius(system.A)


def _num(x: float) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def _dims(d: tuple[int, ...]) -> list[int] | str:
    """Block sizes, abbreviated when all equal (``"all 1"``)."""
    return f"all {d[0]}" if len(set(d)) == 1 else list(d)


def system_section(ctx: VerifyContext) -> dict:
    s = ctx.system
    from .lqr import spectral_radius

    return {
        "name": s.name,
        "n_agents": s.n,
        "d_x": s.d_x,
        "d_u": s.d_u,
        "state_dims": _dims(s.state_dims),
        "input_dims": _dims(s.input_dims),
        "graph": {
            "family": s.graph.family,
            "description": s.graph.describe(),
            "n_edges": len(s.graph.edges),
            "diameter": _num(s.graph.diameter),
            "connected": s.graph.is_connected,
        },
        "sigma0": s.sigma0,
        "open_loop_spectral_radius": _open_loop_rho(s),
        "local_costs": s.local_costs_source,
        "local_costs_psd": s.local_costs_psd,
        "paper_flags": list(s.meta.get("paper_flags", [])),
    }


def optimal_section(ctx: VerifyContext) -> dict:
    opt = ctx.optimal
    ev = opt.evaluation
    return {
        "cost": opt.cost,
        "cost_via_xi": ev.cost_via_xi,
        "spectral_radius": opt.spectral_radius,
        "riccati_residual": opt.riccati_residual,
        "lyapunov_residual": max(ev.residual_P, ev.residual_Xi),
        "stabilizing": bool(opt.stabilizing),
        "gradient_norm": float(np.linalg.norm(ev.gradient)),
        "solver": opt.method,
    }


def initial_section(ctx: VerifyContext) -> dict:
    ev = ctx.initial
    rho = ctx.initial_spectral_radius
    if ev is None:
        return {"stable": False, "stable_basis": "floating point eigenvalues", "spectral_radius": rho,
                "cost": None, "note": "K0 does not stabilize: C(K0) = +inf"}
    return {
        "stable": True,
        "stable_basis": "floating point eigenvalues",
        "spectral_radius": rho,
        "cost": ev.cost,
        "cost_via_xi": ev.cost_via_xi,
        "gradient_norm": float(np.linalg.norm(ev.gradient)),
        "lyapunov_residual": max(ev.residual_P, ev.residual_Xi),
    }


def algorithm_section(ctx: VerifyContext) -> dict:
    """A short run of Algorithm 1 whose last iterate the decay section also checks.

    Settings: ``ctx.options`` keys ``iterates_T`` (default 100 for up to 200
    agents, else 0; 0 skips),
    ``iterates_kappa`` and ``iterates_r`` (default 2, the smallest of the paper's
    lists), the paper's ``eta = 0.001``, the localized estimator, from ``K0``.
    The iterate is stored as ``ctx.cache["controllers"]["K_alg"]``.
    """
    default_T = 100 if ctx.system.n <= 200 else 0        # each step needs a decomposition of the closed loop
    T = ctx.options.get("iterates_T")
    T = default_T if T is None else int(T)
    kappa = float(ctx.options.get("iterates_kappa", 2))
    r = float(ctx.options.get("iterates_r", 2))
    eta = float(ctx.system.meta.get("paper", {}).get("eta", 1e-3))
    settings = {"T": T, "kappa": kappa, "r": r, "eta": eta, "estimator": "localized", "K0": "system.K0"}
    settings["T"] = T
    if T <= 0:
        return {"settings": settings, "status": "skipped",
                "note": "no steps requested (netlqr verify --iterates T runs T steps)"}
    if ctx.initial is None:
        return {"settings": settings, "status": "skipped", "note": "K0 does not stabilize"}
    from .algorithm import run_algorithm

    K0 = ctx.system.project(ctx.system.K0, r)
    if not np.array_equal(K0, ctx.system.K0):
        return {"settings": settings, "status": "skipped", "note": f"K0 is not in M^{r:g}"}
    run = run_algorithm(ctx.system, kappa=kappa, r=r, eta=eta, T=T, estimator="localized",
                        step_size_check=None, optimal=ctx.optimal)
    ctx.cache.setdefault("controllers", {})["K_alg"] = run.K_final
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
        "note": "the last iterate is checked by the decay section as controller K_alg",
    }


def _resolve(target: str) -> Callable[[VerifyContext], dict]:
    mod, fn = target.split(":")
    return getattr(importlib.import_module(mod), fn)


def build_report(system: NetworkedSystem, *, certify: bool = True, sections: list[str] | None = None,
                 options: dict | None = None, progress: Callable[[str], None] | None = None) -> dict:
    """Run the report sections and return the JSON-ready report.

    Parameters
    ----------
    sections : list of str, optional
        Names to run (default: every section that is on by default, plus
        those switched on by ``options``, for example ``{"sdp": True}``).
    """
    options = dict(options or {})
    if sections is not None:
        known = [name for name, _, _ in SECTIONS]
        unknown = [x for x in sections if x not in known]
        if unknown or not sections:
            raise InputError(f"unknown section(s) {unknown} -- choose from {', '.join(known)}" if unknown
                             else f"no section named; choose from {', '.join(known)}", culprit="sections")
    T = options.get("iterates_T")
    if T is not None and (isinstance(T, bool) or not isinstance(T, (int, np.integer))
                          or not 0 <= T <= MAX_ITERATES):
        raise InputError(f"iterates must be an integer from 0 to {MAX_ITERATES}, got {T!r}", culprit="iterates")
    ctx = VerifyContext(system, certify=certify, options=options, progress=progress or (lambda m: None))
    report: dict[str, Any] = {"netlqr_version": __version__, "certified": certify}
    timings: dict[str, float] = {}
    for name, target, default_on in SECTIONS:
        wanted = name in sections if sections is not None else (default_on or bool(options.get(name)))
        if not wanted:
            continue
        ctx.progress(f"section {name} ...")
        t0 = time.perf_counter()
        report[name] = _resolve(target)(ctx)
        timings[name] = time.perf_counter() - t0
    for hook in POST_HOOKS:
        if certify or not hook[1]:
            t0 = time.perf_counter()
            _resolve(hook[0])(ctx, report)
            timings[hook[0].split(":")[-1]] = time.perf_counter() - t0
    report["timings"] = timings
    return report


#: Hooks ``hook(ctx, report) -> None`` run after the sections, as
#: ``("module:function", needs_certify)``; the certification layer uses one to
#: add the ``*_enclosure`` siblings.
POST_HOOKS: list[tuple[str, bool]] = [
    ("netlqr_theory.certify.report:enclose_report", True),
    ("netlqr_theory.report:label_uncertified", False),
]


def label_uncertified(ctx: VerifyContext, report: dict) -> None:
    """Give every numeric field that has no enclosure the sibling ``x_enclosure: null``.

    Each section that gained such labels also gets ``enclosure_note`` saying
    what ``null`` means.  Exact integers and settings (:data:`INTEGER_FIELDS`),
    timings and booleans are not measurements and get no sibling.
    """
    reason = "--no-certify" if not ctx.certify else "no certified method for this quantity"

    def walk(d: dict) -> bool:
        added = False
        for key in list(d.keys()):
            v = d[key]
            if key in SETTINGS_KEYS:
                continue
            if isinstance(v, dict):
                added |= walk(v)
            elif isinstance(v, list):
                for item in v:
                    if isinstance(item, dict):
                        added |= walk(item)
            elif (isinstance(v, (int, float)) and not isinstance(v, bool) and not key.endswith(SKIP_SUFFIXES)
                  and f"{key}_enclosure" not in d and key not in INTEGER_FIELDS):
                d[f"{key}_enclosure"] = None
                added = True
        return added

    for name, value in report.items():
        if name in ("timings", "certification") or not isinstance(value, dict):
            continue
        if walk(value):
            value.setdefault("enclosure_note", f"x_enclosure null: {UNCERTIFIED} ({reason})")


#: Sub-objects holding settings of a computation (ranges, budgets), not measured quantities.
SETTINGS_KEYS = {"settings", "budget", "readings", "purpose"}

SKIP_SUFFIXES = ("_enclosure", "_note", "_time", "_seconds", "time")

#: Fields that are exact integers or settings, never enclosed.
INTEGER_FIELDS = {"n_agents", "d_x", "d_u", "n_edges", "diameter", "sigma0", "t", "kappa", "r", "i", "j",
                  "i_prime", "iterations", "count", "n", "agent", "step"}


# ----------------------------------------------------------------- rendering
def render_text(report: dict) -> str:
    """Human-readable rendering (one line per field, sections as headings)."""
    lines = [f"netlqr verify (netlqr-theory {report.get('netlqr_version')})"]

    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.10g}"
        if isinstance(v, list) and v and all(isinstance(x, (int, float)) for x in v) and len(v) <= 4:
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return str(v)

    def walk(d: dict, indent: int) -> None:
        for k, v in d.items():
            if k.endswith(("_enclosure", "_note")) or k == "enclosure_note":
                continue
            pad = " " * indent
            if isinstance(v, dict):
                lines.append(pad + f"{k}:")
                walk(v, indent + 2)
            elif isinstance(v, list) and v and isinstance(v[0], (dict, str)):
                lines.append(pad + f"{k}:")
                for item in v:
                    if isinstance(item, dict):
                        lines.append(pad + "  - " + ", ".join(f"{a}={fmt(b)}" for a, b in item.items()
                                                              if not a.endswith(("_enclosure", "_note"))))
                    else:
                        lines.append(pad + f"  - {item}")
            else:
                line_ = pad + f"{k}: {fmt(v)}"
                if f"{k}_enclosure" in d:
                    enc = d[f"{k}_enclosure"]
                    if isinstance(enc, list) and len(enc) == 2:
                        line_ += f"   in [{enc[0]:.12g}, {enc[1]:.12g}]"
                    else:
                        line_ += "   (" + str(d.get(f"{k}_note", UNCERTIFIED)) + ")"
                lines.append(line_)

    for key, value in report.items():
        if key in ("netlqr_version",):
            continue
        if isinstance(value, dict):
            lines.append("")
            lines.append(f"[{key}]")
            walk(value, 2)
        else:
            lines.append(f"{key}: {fmt(value)}")
    return "\n".join(lines) + "\n"


def render_markdown(report: dict) -> str:
    """Markdown rendering: one table of (field, value) per section."""
    out = [f"# netlqr verify report", "", f"netlqr-theory {report.get('netlqr_version')}, "
           f"certified: {report.get('certified')}", ""]

    def flat(d: dict, prefix: str = "") -> list[tuple[str, Any]]:
        rows = []
        for k, v in d.items():
            key = f"{prefix}{k}"
            if isinstance(v, dict):
                rows += flat(v, key + ".")
            else:
                rows.append((key, v))
        return rows

    for key, value in report.items():
        if not isinstance(value, dict):
            continue
        out += [f"## {key}", "", "| field | value |", "|---|---|"]
        for k, v in flat(value):
            sv = f"{v:.10g}" if isinstance(v, float) else str(v)
            out.append(f"| `{k}` | {sv.replace('|', '/')} |")
        out.append("")
    return "\n".join(out)


_PROGRESS_START: list[float] = []


def stderr_progress(msg: str) -> None:
    """Write ``[netlqr <seconds since the first message>s] msg`` to stderr."""
    if not _PROGRESS_START:
        _PROGRESS_START.append(time.perf_counter())
    sys.stderr.write(f"[netlqr {time.perf_counter() - _PROGRESS_START[0]:7.1f}s] {msg}\n")
    sys.stderr.flush()
