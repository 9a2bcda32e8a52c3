"""The decay figure of one controller: ``eps_i(kappa)`` and the localized gradient error against ``kappa``.

Left panel: the measured dependence ``eps_i(kappa)`` of agent ``i``'s local Q
function on the coordinates outside ``N_i^kappa``
(:func:`netlqr_theory.decay.measure_ed`; the normalization is
:data:`netlqr_theory.decay.NORMALIZATION`), one thin line per agent and the
maximum over agents in bold; the envelope fit ``max_i eps_i(kappa) <= C
rho^(kappa+1)`` (floating point, uncertified: a fit to these measurements);
and the rates the two lemmas promise when their hypotheses hold on this
controller (``lem:conditionsForLQR1``: the largest block ratio of
:func:`~netlqr_theory.decay.lemma1_check`; ``lem:conditionsForLQR2``: the rate
of ``tab:theoretical_bound`` for the graph's family, or of the tightest
walk-count constants the library finds for this graph,
:func:`~netlqr_theory.decay.lemma2_check`).  The lemmas do not state their
constant ``C_{Q_K^i}``, so each promised rate is drawn through the smallest
``C`` that puts the measurements under it (:meth:`EDMeasurement.C_at`); a lemma
whose hypotheses are violated is listed as vacuous and not drawn.

Right panel: the localized gradient error ``||h_i(K) - [P_{M^r} grad C(K)]_i||_F``
of ``lem:gradient_approximation`` (b) (:func:`netlqr_theory.decay.gradient_error_profile`),
per agent and its maximum, with its envelope fit.

Values at or below :data:`netlqr_theory.decay.NOISE_FLOOR` times the largest
(rounding noise of the Lyapunov solves; exact zeros once ``kappa`` reaches the
eccentricity of ``i``) cannot be drawn on a log scale and are left out of the
plot; the CSV keeps them.

Every file carries the provenance record (:func:`netlqr_theory.provenance.provenance`):
the CSV a leading ``# provenance: {...}`` line, the PNG a ``provenance`` text
chunk, the PDF its ``Subject``.

Examples
--------
>>> from netlqr_theory.examples import paper_system
>>> s = paper_system("line", n=7)
>>> d = decay_data(s, s.K0)
>>> bool(all(f >= m * (1 - 1e-12) for f, m in zip(d.fit_curve, d.ed.max_epsilon) if m > 0))
True
>>> [b.label.split(": ")[0] for b in d.lemma_bounds]
['lem:conditionsForLQR1', 'lem:conditionsForLQR2']
"""
from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .errors import InputError, UnstableControllerError

__all__ = ["LemmaBound", "DecayFigureData", "decay_data", "csv_rows", "write_csv", "plot", "make_decay_figure",
           "FORMATS"]

#: File formats :func:`make_decay_figure` writes.
FORMATS = ("png", "pdf", "csv")

CSV_FIELDS = ("series", "agent", "kappa", "value", "note")


@dataclass(frozen=True)
class LemmaBound:
    """The decay rate one lemma promises on this controller, and whether its hypotheses hold.

    Attributes
    ----------
    label : str
        The paper label and the source of the rate.
    verdict : str
        The hypotheses' verdict (holds / violated / inconclusive).
    rho : float or None
        The promised rate (``None`` when there is none).
    C : float or None
        The smallest ``C`` with ``max_i eps_i(kappa) <= C rho^(kappa+1)`` on the measured range
        (``None`` when not drawn).
    drawn : bool
        Drawn when ``0 < rho < 1`` and the hypotheses are not violated.
    note : str
    """

    label: str
    verdict: str
    rho: float | None
    C: float | None
    drawn: bool
    note: str

    def curve(self, kappas: Sequence[int]) -> list[float] | None:
        if not self.drawn:
            return None
        return [self.C * self.rho ** (k + 1) for k in kappas]


@dataclass(frozen=True)
class DecayFigureData:
    """Everything the decay figure draws (see the module docstring).

    Attributes
    ----------
    system_name : str
    controller : str
        Name of the controller (for example ``"K0"``).
    spectral_radius : float
        Floating ``rho(A - B K)``.
    ed : EDMeasurement
    gradient : GradientErrorProfile
    fit_curve : list of float
        ``C rho^(kappa+1)`` of the ED envelope fit at ``ed.kappas`` (zeros when no decay was fitted).
    gradient_fit_curve : list of float
    lemma_bounds : tuple of LemmaBound
    """

    system_name: str
    controller: str
    spectral_radius: float
    ed: Any
    gradient: Any
    fit_curve: list
    gradient_fit_curve: list
    lemma_bounds: tuple

    def __repr__(self) -> str:
        rho = "none" if self.ed.rho is None else f"{self.ed.rho:.4g}"
        return (f"DecayFigureData({self.system_name!r}, {self.controller}, kappas {self.ed.kappas[0]}.."
                f"{self.ed.kappas[-1]}, {len(self.ed.agents)} agents, fitted rho {rho})")


def _envelope(C: float, rho: float | None, kappas: Sequence[int]) -> list[float]:
    if rho is None:
        return [0.0 for _ in kappas]
    return [float(C) * float(rho) ** (k + 1) for k in kappas]


def _lemma_bound(label: str, verdict: str, rho: float | None, ed: Any, t_max: int | None = None) -> LemmaBound:
    where = "" if t_max is None else f" (powers t <= {t_max} checked)"
    if verdict == "violated":
        return LemmaBound(label, verdict, rho, None, False, f"hypotheses violated{where}: vacuous, no bound")
    if rho is None or not 0 < rho < 1:
        return LemmaBound(label, verdict, rho, None, False, f"no rate below 1{where}")
    C = ed.C_at(rho)
    note = (f"hypotheses hold{where}" if verdict == "holds" else f"hypotheses {verdict}{where}") + \
        "; C not stated by the lemma: the smallest C over the measurements"
    return LemmaBound(label, verdict, float(rho), float(C), True, note)


def decay_data(system: Any, K: Any, *, controller: str = "K", kappas: Sequence[int] | None = None,
               agents: Sequence[int] | None = None, r: float | None = None, t_max: int = 20) -> DecayFigureData:
    """Measure what the decay figure draws for the controller ``K``.

    Parameters
    ----------
    system : NetworkedSystem
    K : (d_u, d_x) array
        A stabilizing controller.
    controller : str
        Its name in the title and the CSV.
    kappas, agents
        Passed to :func:`netlqr_theory.decay.measure_ed` and
        :func:`netlqr_theory.decay.gradient_error_profile` (defaults: ``0..d_max-1`` resp.
        ``0..d_max``, all agents).
    r : float, optional
        Control range of the projected gradient (default: the diameter, no truncation).
    t_max : int
        Powers ``t = 1..t_max`` of ``A - B K`` (Lemma 1) and walk lengths ``0..t_max`` (Lemma 2) checked by
        the lemmas' hypotheses (1 to 200).

    Raises
    ------
    UnstableControllerError
        ``K`` does not stabilize (``Q_K^i`` and the gradient are undefined).
    """
    from . import decay
    from .lqr import closed_loop, spectral_radius

    K = np.asarray(K, float)
    rho_cl = spectral_radius(closed_loop(system, K))
    if not rho_cl < 1:
        raise UnstableControllerError(
            f"{controller} does not stabilize (floating rho(A - B K) = {rho_cl:.6g} >= 1): the local Q functions "
            "and the gradient are undefined; find a stabilizing K0 with netlqr controllers SPEC --save K0.json "
            "(netlqr_theory.stabilizing_controller(system, r) in Python)", spectral_radius=rho_cl)
    # the controller's one ED fit (decay.fitted_decay), shared with netlqr verify, unless a range is asked for
    ed = (decay.fitted_decay(system, K) if kappas is None and agents is None
          else decay.measure_ed(system, K, kappas=kappas, agents=agents))
    ge = decay.gradient_error_profile(system, K, kappas=kappas, agents=agents, r=r)
    if isinstance(t_max, bool) or not isinstance(t_max, (int, np.integer)) or not 1 <= t_max <= 200:
        raise InputError(f"t_max must be an integer from 1 to 200, got {t_max!r}", culprit="--t-max")
    t_max = int(t_max)
    l1 = decay.lemma1_check(system, K, t_max=t_max)
    l2 = decay.lemma2_check(system, K, t_max=t_max)
    bounds = [_lemma_bound("lem:conditionsForLQR1: rate max block ratio", l1.verdict, l1.rho, ed, t_max)]
    if l2.rho is not None:
        bounds.append(_lemma_bound("lem:conditionsForLQR2: rate of tab:theoretical_bound", l2.verdict, l2.rho, ed,
                                   t_max))
    else:
        bounds.append(_lemma_bound("lem:conditionsForLQR2: rate of the tightest walk constants",
                                   l2.verdict_tightest, l2.rho_tightest, ed, t_max))
    return DecayFigureData(system.name or "system", controller, float(rho_cl), ed, ge,
                           _envelope(ed.C, ed.rho, ed.kappas), _envelope(ge.C, ge.rho, ge.kappas), tuple(bounds))


def csv_rows(data: DecayFigureData) -> list[dict]:
    """The figure's data as rows ``{series, agent, kappa, value, note}`` (agent empty for maxima and curves)."""
    ed, ge = data.ed, data.gradient
    rows = _measured_rows("epsilon", "max_epsilon", ed.agents, ed.kappas, ed.epsilon, ed.max_epsilon,
                          data.fit_curve, ed)
    for b in data.lemma_bounds:
        curve = b.curve(ed.kappas)
        name = b.label.split(": ")[0]
        if curve is None:
            rows.append({"series": f"{name}_bound", "agent": "", "kappa": "", "value": "",
                         "note": f"{b.verdict}: {b.note}"})
            continue
        for k, v in zip(ed.kappas, curve):
            rows.append({"series": f"{name}_bound", "agent": "", "kappa": k, "value": v,
                         "note": f"rho = {b.rho:.6g}, C = {b.C:.6g}; {b.note}"})
    g_agents = ge.agents if ge.agents is not None else tuple(range(ge.errors.shape[0]))
    rows += _measured_rows("gradient_error", "max_gradient_error", g_agents, ge.kappas, ge.errors, ge.max_error,
                           data.gradient_fit_curve, ge)
    return rows


def _measured_rows(series: str, max_series: str, agents, kappas, values, max_values, fit_curve, fit) -> list[dict]:
    """CSV rows of one measured series: per agent, its maximum over the agents, and its envelope fit
    (``fit.C``, ``fit.rho``; ``rho`` is ``None`` when nothing was fitted)."""
    rows = [{"series": series, "agent": i, "kappa": k, "value": float(values[a, c]), "note": ""}
            for a, i in enumerate(agents) for c, k in enumerate(kappas)]
    rows += [{"series": max_series, "agent": "", "kappa": k, "value": v, "note": ""}
             for k, v in zip(kappas, max_values)]
    note = "floating point, uncertified" if fit.rho is None else \
        f"C = {fit.C:.6g}, rho = {fit.rho:.6g}; floating point, uncertified"
    rows += [{"series": series + "_fit", "agent": "", "kappa": k, "value": v, "note": note}
             for k, v in zip(kappas, fit_curve)]
    return rows


def write_csv(data: DecayFigureData, path: str, *, provenance: dict | None = None) -> str:
    """Write :func:`csv_rows` after a ``# provenance: {json}`` line; returns the path."""
    try:
        with open(path, "w", newline="", encoding="utf-8") as fh:
            if provenance is not None:
                fh.write("# provenance: " + json.dumps(provenance, sort_keys=True) + "\n")
            w = csv.DictWriter(fh, fieldnames=list(CSV_FIELDS), lineterminator="\n")
            w.writeheader()
            for row in csv_rows(data):
                w.writerow(row)
    except OSError as exc:
        raise InputError(f"{path}: cannot write: {exc.strerror or exc}", culprit="--out") from None
    return path


def _positive(kappas: Sequence[int], values: Sequence[float], floor: float) -> tuple[list, list]:
    pts = [(k, v) for k, v in zip(kappas, values) if v > floor]
    return [k for k, _ in pts], [v for _, v in pts]


def plot(data: DecayFigureData, prefix: str, formats: Sequence[str] = ("png", "pdf"), *,
         provenance: dict | None = None, command: str | None = None, graph: str | None = None) -> list[str]:
    """Draw the figure and write ``PREFIX.png`` / ``PREFIX.pdf`` (those in ``formats``); returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .decay import NOISE_FLOOR

    ed, ge = data.ed, data.gradient
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 6.5))
    floor = NOISE_FLOOR * max(max(ed.max_epsilon, default=0.0), 1e-300)
    for a in range(len(ed.agents)):
        ks, vs = _positive(ed.kappas, ed.epsilon[a], floor)
        ax1.plot(ks, vs, color="0.75", lw=0.8, label=r"$\epsilon_i(\kappa)$, one line per agent" if a == 0 else None)
    ks, vs = _positive(ed.kappas, ed.max_epsilon, floor)
    ax1.plot(ks, vs, "o-", color="C0", lw=2, label=r"$\max_i \epsilon_i(\kappa)$ (measured)")
    if ed.rho is not None:
        ax1.plot(ed.kappas, data.fit_curve, "--", color="C1", lw=1.5,
                 label=rf"fit $C\rho^{{\kappa+1}}$: C={ed.C:.3g}, $\rho$={ed.rho:.3g} (uncertified)")
    styles = iter([("C2", ":"), ("C3", "-.")])
    for b in data.lemma_bounds:
        color, ls = next(styles)
        name = b.label.split(": ")[0]
        if b.drawn:
            ax1.plot(ed.kappas, b.curve(ed.kappas), ls, color=color, lw=1.5,
                     label=rf"{name}: hypotheses {b.verdict}, rate $\rho$={b.rho:.3g}, smallest C={b.C:.3g}")
        else:
            rho = "" if b.rho is None else rf" (rate $\rho$={b.rho:.3g})"
            why = "vacuous" if b.verdict == "violated" else "no rate < 1"
            ax1.plot([], [], ls, color=color, label=f"{name}: hypotheses {b.verdict}{rho}; {why}, not drawn")
    ax1.set_yscale("log")
    ax1.set_xlabel(r"$\kappa$ (hops)")
    ax1.set_ylabel(r"$\epsilon_i(\kappa) = \|H^i[:, \mathrm{out}_i(\kappa)]\|_2$")
    ax1.set_title(r"dependence of $Q_K^i$ on coordinates outside $N_i^\kappa$", fontsize=10)
    ax1.set_xticks(list(ed.kappas))
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13))

    gfloor = NOISE_FLOOR * max(max(ge.max_error, default=0.0), 1e-300)
    for a in range(ge.errors.shape[0]):
        ks, vs = _positive(ge.kappas, ge.errors[a], gfloor)
        ax2.plot(ks, vs, color="0.75", lw=0.8, label="one line per agent" if a == 0 else None)
    ks, vs = _positive(ge.kappas, ge.max_error, gfloor)
    ax2.plot(ks, vs, "s-", color="C0", lw=2, label=r"$\max_i \|h_i(K) - [P_{M^r}\nabla C(K)]_i\|_F$")
    if ge.rho is not None:
        ax2.plot(ge.kappas, data.gradient_fit_curve, "--", color="C1", lw=1.5,
                 label=rf"fit $C\rho^{{\kappa+1}}$: C={ge.C:.3g}, $\rho$={ge.rho:.3g} (uncertified)")
    ax2.set_yscale("log")
    ax2.set_xlabel(r"$\kappa$ (hops)")
    ax2.set_ylabel("localized gradient error (Frobenius)")
    r_txt = "diameter" if ge.r >= max(ge.kappas, default=0) else f"{ge.r:g}"
    ax2.set_title(f"localized gradient error (lem:gradient_approximation (b)), r = {r_txt}", fontsize=10)
    ax2.set_xticks(list(ge.kappas))
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13))
    g = f", {graph}" if graph else ""
    fig.suptitle(f"Exponential decay: {data.system_name}{g}, controller {data.controller} "
                 rf"($\rho(A - BK)$ = {data.spectral_radius:.4g}); values below {NOISE_FLOOR:g} x max not drawn",
                 fontsize=11)
    if command:
        fig.text(0.01, 0.005, command, fontsize=6, color="0.4", family="monospace")
    fig.tight_layout(rect=(0, 0.03, 1, 0.95))
    text = json.dumps(provenance, sort_keys=True) if provenance is not None else None
    paths = []
    for ext in ("png", "pdf"):
        if ext not in formats:
            continue
        p = f"{prefix}.{ext}"
        meta = None if text is None else ({"provenance": text} if ext == "png" else {"Subject": text})
        try:
            fig.savefig(p, dpi=150, metadata=meta)
        except OSError as exc:
            plt.close(fig)
            raise InputError(f"{p}: cannot write: {exc.strerror or exc}", culprit="--out") from None
        paths.append(p)
    plt.close(fig)
    return paths


def make_decay_figure(system: Any, K: Any, prefix: str, *, formats: Sequence[str] = FORMATS,
                      controller: str = "K", provenance: dict | None = None, force: bool = False,
                      **kwargs: Any) -> dict:
    """Measure (:func:`decay_data`) and write ``PREFIX.{png,pdf,csv}`` (those in ``formats``).

    Refuses a prefix without a file name or in a missing directory, and an
    existing file that git tracks unless ``force``
    (:func:`netlqr_theory._output.check_overwrite`), before any work.

    Returns ``{"data": DecayFigureData, "files": [...], "provenance": {...}}``.
    """
    from ._output import check_figure_prefix, check_overwrite
    from .provenance import provenance as make_provenance

    formats = tuple(formats)
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise InputError(f"formats must be among {', '.join(FORMATS)}, got {list(formats)}", culprit="--format")
    check_figure_prefix(prefix, "--out")
    check_overwrite([f"{prefix}.{f}" for f in formats], force=force)
    prov = provenance if provenance is not None else make_provenance(system=system)
    data = decay_data(system, K, controller=controller, **kwargs)
    files = plot(data, prefix, formats, provenance=prov, command=prov.get("command"),
                 graph=system.graph.describe())
    if "csv" in formats:
        files.append(write_csv(data, f"{prefix}.csv", provenance=prov))
    return {"data": data, "files": files, "provenance": prov}
