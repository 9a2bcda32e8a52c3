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

:func:`plot` draws the figure (``ax=None``: a new figure; it returns the
``Figure`` and writes nothing).  ``netlqr figure decay`` writes the files, each
with the provenance record (:func:`netlqr_theory.provenance.provenance`): the
CSV (:func:`csv_text`) a leading ``# provenance: {...}`` line, the PNG a
``provenance`` text chunk, the PDF its ``Subject``.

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

from ._output import figure_axes
from .errors import InputError, UnstableControllerError

__all__ = ["LemmaBound", "DecayFigureData", "decay_data", "csv_rows", "csv_text", "plot", "make_decay_figure",
           "FORMATS"]

#: File formats ``netlqr figure decay`` writes.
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


def csv_text(data: DecayFigureData, *, provenance: dict | None = None) -> str:
    """:func:`csv_rows` as CSV text, after a ``# provenance: {json}`` line when ``provenance`` is given."""
    import io

    out = io.StringIO()
    if provenance is not None:
        out.write("# provenance: " + json.dumps(provenance, sort_keys=True) + "\n")
    w = csv.DictWriter(out, fieldnames=list(CSV_FIELDS), lineterminator="\n")
    w.writeheader()
    for row in csv_rows(data):
        w.writerow(row)
    return out.getvalue()


def _positive(kappas: Sequence[int], values: Sequence[float], floor: float) -> tuple[list, list]:
    pts = [(k, v) for k, v in zip(kappas, values) if v > floor]
    return [k for k, _ in pts], [v for _, v in pts]


def _ed_panel(ax: Any, data: DecayFigureData) -> None:
    """Left panel: the measured eps_i(kappa), its fit and the lemmas' rates."""
    from .decay import NOISE_FLOOR

    ed = data.ed
    floor = NOISE_FLOOR * max(max(ed.max_epsilon, default=0.0), 1e-300)
    for a in range(len(ed.agents)):
        ks, vs = _positive(ed.kappas, ed.epsilon[a], floor)
        ax.plot(ks, vs, color="0.75", lw=0.8, label=r"$\epsilon_i(\kappa)$, one line per agent" if a == 0 else None)
    ks, vs = _positive(ed.kappas, ed.max_epsilon, floor)
    ax.plot(ks, vs, "o-", color="C0", lw=2, label=r"$\max_i \epsilon_i(\kappa)$ (measured)")
    if ed.rho is not None:
        ax.plot(ed.kappas, data.fit_curve, "--", color="C1", lw=1.5,
                label=rf"fit $C\rho^{{\kappa+1}}$: C={ed.C:.3g}, $\rho$={ed.rho:.3g} (uncertified)")
    styles = iter([("C2", ":"), ("C3", "-.")])
    for b in data.lemma_bounds:
        color, ls = next(styles)
        name = b.label.split(": ")[0]
        if b.drawn:
            ax.plot(ed.kappas, b.curve(ed.kappas), ls, color=color, lw=1.5,
                    label=rf"{name}: hypotheses {b.verdict}, rate $\rho$={b.rho:.3g}, smallest C={b.C:.3g}")
        else:
            rho = "" if b.rho is None else rf" (rate $\rho$={b.rho:.3g})"
            why = "vacuous" if b.verdict == "violated" else "no rate < 1"
            ax.plot([], [], ls, color=color, label=f"{name}: hypotheses {b.verdict}{rho}; {why}, not drawn")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\kappa$ (hops)")
    ax.set_ylabel(r"$\epsilon_i(\kappa) = \|H^i[:, \mathrm{out}_i(\kappa)]\|_2$")
    ax.set_title(r"dependence of $Q_K^i$ on coordinates outside $N_i^\kappa$", fontsize=10)
    ax.set_xticks(list(ed.kappas))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13))


def _gradient_panel(ax: Any, data: DecayFigureData) -> None:
    """Right panel: the localized gradient error against kappa, with its fit."""
    from .decay import NOISE_FLOOR

    ge = data.gradient
    gfloor = NOISE_FLOOR * max(max(ge.max_error, default=0.0), 1e-300)
    for a in range(ge.errors.shape[0]):
        ks, vs = _positive(ge.kappas, ge.errors[a], gfloor)
        ax.plot(ks, vs, color="0.75", lw=0.8, label="one line per agent" if a == 0 else None)
    ks, vs = _positive(ge.kappas, ge.max_error, gfloor)
    ax.plot(ks, vs, "s-", color="C0", lw=2, label=r"$\max_i \|h_i(K) - [P_{M^r}\nabla C(K)]_i\|_F$")
    if ge.rho is not None:
        ax.plot(ge.kappas, data.gradient_fit_curve, "--", color="C1", lw=1.5,
                label=rf"fit $C\rho^{{\kappa+1}}$: C={ge.C:.3g}, $\rho$={ge.rho:.3g} (uncertified)")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\kappa$ (hops)")
    ax.set_ylabel("localized gradient error (Frobenius)")
    r_txt = "diameter" if ge.r >= max(ge.kappas, default=0) else f"{ge.r:g}"
    ax.set_title(f"localized gradient error (lem:gradient_approximation (b)), r = {r_txt}", fontsize=10)
    ax.set_xticks(list(ge.kappas))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13))


def plot(data: DecayFigureData, *, ax: Any = None, command: str | None = None, graph: str | None = None) -> Any:
    """Draw the figure (two panels) and return the :class:`matplotlib.figure.Figure`.

    ``ax``: two Axes to draw into (matplotlib's convention), or ``None`` for a new figure (made
    without pyplot: no backend is selected).  ``command`` and ``graph`` label a new figure.  Nothing
    is written: ``netlqr figure decay`` saves the figure, its CSV (:func:`csv_text`) and provenance.

    >>> from netlqr_theory.examples import paper_system
    >>> s = paper_system("line", n=5)
    >>> fig = plot(decay_data(s, s.K0))
    >>> [a.get_yscale() for a in fig.axes]
    ['log', 'log']
    """
    from .decay import NOISE_FLOOR

    fig, (ax1, ax2), own = figure_axes(ax, 2, (12, 6.5))
    _ed_panel(ax1, data)
    _gradient_panel(ax2, data)
    if own:
        g = f", {graph}" if graph else ""
        fig.suptitle(f"Exponential decay: {data.system_name}{g}, controller {data.controller} "
                     rf"($\rho(A - BK)$ = {data.spectral_radius:.4g}); values below {NOISE_FLOOR:g} x max not drawn",
                     fontsize=11)
        if command:
            fig.text(0.01, 0.005, command, fontsize=6, color="0.4", family="monospace")
        fig.tight_layout(rect=(0, 0.03, 1, 0.95))
    return fig


def make_decay_figure(system: Any, K: Any, *, controller: str = "K", provenance: dict | None = None,
                      **kwargs: Any) -> dict:
    """Measure (:func:`decay_data`, which takes the keyword arguments) and draw (:func:`plot`).

    Nothing is written: ``netlqr figure decay`` writes ``PREFIX.{png,pdf,csv}`` with the provenance.

    Returns ``{"data": DecayFigureData, "figure": Figure, "provenance": {...}}``.
    """
    from .provenance import provenance as make_provenance

    prov = provenance if provenance is not None else make_provenance(system=system)
    data = decay_data(system, K, controller=controller, **kwargs)
    fig = plot(data, command=prov.get("command"), graph=system.graph.describe())
    return {"data": data, "figure": fig, "provenance": prov}


