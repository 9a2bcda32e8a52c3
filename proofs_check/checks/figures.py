"""The paper's two figures, read from the library's committed data (``docs/figures/*.csv``).

* ``fig: relative performance gap with kappa and r`` -- the claim: on a log axis the relative gap
  ``(C(K(T)) - C(K*)) / C(K*)`` is a straight line in kappa (r maximal) and in r (kappa maximal), for
  kappa, r in [2, 3, 5, 10, 20], on the four paper systems at full size (T = 4000, eta = 0.001).
  The library's runs are ``docs/figures/gap_figure.csv`` (``netlqr figure gap``, 8 to 27 minutes on 2 cores; not
  rerun here): each instance is one curve, read with the file's SHA-256.
* ``fig:number of walks in 4-regular graph`` -- the claim: the printed bound lies above the true number of
  walks in the 21 x 21 grid (left panel t = 20, kappa varies; right panel kappa = 20, t varies).
  ``docs/figures/walks_grid21.csv`` (``netlqr figure walks``); the counts of the first rows are
  recomputed exactly here (``netlqr_theory.walks``) so the file is checked, not trusted.
"""
from __future__ import annotations

import csv
import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import Decision, Hypothesis, Mutant, all_of, decide_close, decide_le, scale
from ..model import stmt as param
from .common import make

ROOT = Path(__file__).resolve().parents[2]
GAP_CSV = ROOT / "docs" / "figures" / "gap_figure.csv"
WALKS_CSV = ROOT / "docs" / "figures" / "walks_grid21.csv"
SIZES = {"line": 99, "cycle": 99, "tree": 127, "grid": 121}


def _data_lines(path: Path) -> list[str]:
    """The lines of a figure's CSV without its ``# provenance: {...}`` comment line."""
    return [line for line in path.read_text().splitlines() if not line.startswith("#")]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass(eq=False)
class Curve:
    """One curve of the gap figure: a graph, a sweep ("kappa" or "r"), its points and the finite-T floor,
    the CSV it was read from (with its SHA-256) and the run's ``T``, ``eta`` and estimator."""

    graph: str
    sweep: str
    xs: list
    gaps: list
    floor: float
    path: Path
    sha: str
    T: int
    eta: float
    estimator: str = ""
    name: str = field(init=False)

    def __post_init__(self) -> None:
        self.xs, self.gaps = list(self.xs), list(self.gaps)
        self.name = (f"{self.path.name}: paper {self.graph} (full size, n = {SIZES.get(self.graph, '?')}), "
                     f"{self.sweep} sweep, T = {self.T}, eta = {self.eta:g}")

    def describe(self) -> dict:
        return {"name": self.name, "file": str(self.path.relative_to(ROOT)), "sha256": self.sha, "graph": self.graph,
                "sweep": self.sweep, self.sweep: self.xs, "rel_gap": self.gaps, "finite_T_floor": self.floor,
                "T": self.T, "eta": self.eta, "estimator": self.estimator,
                "made by": "netlqr figure gap (not rerun by the sheet)"}


def gap_curves() -> list[Curve]:
    if not GAP_CSV.exists():
        raise FileNotFoundError(f"{GAP_CSV} (made by netlqr figure gap)")
    sha = _sha256(GAP_CSV)
    rows = list(csv.DictReader(_data_lines(GAP_CSV)))
    out = []
    for graph in ("line", "cycle", "tree", "grid"):
        for sweep in ("kappa", "r"):
            pts = sorted(((int(r[sweep]), float(r["rel_gap"]), r) for r in rows
                          if r["graph"] == graph and r["sweep"] == sweep and r["status"] == "completed"),
                         key=lambda p: p[0])
            if not pts:
                continue
            out.append(Curve(graph, sweep, [p[0] for p in pts], [p[1] for p in pts], float(pts[0][2]["floor_gap"]),
                             GAP_CSV, sha, int(pts[0][2]["T"]), float(pts[0][2]["eta"]),
                             str(pts[0][2].get("estimator", ""))))
    return out


def _linear_on_log_axis(c: Curve) -> Decision:
    """The printed claim: log(gap) is linear in the swept range (least squares, r^2 >= 0.95), and decreasing."""
    x = np.asarray(c.xs, float)
    y = np.log(np.asarray(c.gaps, float))
    slope, icpt = np.polyfit(x, y, 1)
    resid = y - (slope * x + icpt)
    r2 = 1.0 - float(resid @ resid) / float(((y - y.mean()) ** 2).sum())
    at_floor = [int(xv) for xv, g in zip(c.xs, c.gaps) if g <= 1.5 * c.floor]
    return all_of([("a straight line on the log axis: r^2 >= 0.95", decide_le(0.95, r2, rtol=0, r_squared=r2,
                                                                             slope=float(slope), at_floor=at_floor)),
                   ("the line decreases: slope < 0", decide_le(float(slope), 0.0, rtol=0))])


def _same_experiment(c: Curve) -> Decision:
    """The paper's kappa panel adds Gaussian error to the exact gradient (the library's ``surrogate``
    estimator); its r panel takes kappa maximal, where the localized gradient is exact.  A kappa curve run
    with another estimator is a different experiment and says nothing about the figure."""
    if c.sweep == "kappa" and c.estimator != "surrogate":
        return Decision(False, None, {"estimator": c.estimator, "paper": "surrogate (exact gradient + Gaussian error)"},
                        reason="a different experiment")
    return Decision(True, None, {"estimator": c.estimator})


SAME_EXPERIMENT = Hypothesis("the curve is the paper's experiment (kappa panel: the surrogate estimator, exact gradient "
                             "plus Gaussian error; r panel: kappa maximal)", _same_experiment)


def _decreasing(c: Curve) -> Decision:
    """The weaker claim: the gap does not increase with the range, up to 1% of the finite-T floor (the rounding
    of the final costs there: a relative gap of 5e-10 is a cost difference of 3e-8)."""
    f = param("factor", 1.0)
    parts = [(f"gap({c.sweep} = {b}) <= gap({c.sweep} = {a})", decide_le(gb, ga * f, rtol=0, atol=0.01 * c.floor))
             for (a, ga), (b, gb) in zip(zip(c.xs, c.gaps), list(zip(c.xs, c.gaps))[1:])]
    return all_of(parts)


class WalkRows:
    """The walk-figure data: every row (panel, t, kappa, max count, printed bound) with the file's SHA-256."""

    name = "docs/figures/walks_grid21.csv: grid 21 x 21 (full size, n = 441)"

    def __init__(self) -> None:
        if not WALKS_CSV.exists():
            raise FileNotFoundError(f"{WALKS_CSV} (made by netlqr figure walks)")
        self.sha = _sha256(WALKS_CSV)
        self.rows = list(csv.DictReader(_data_lines(WALKS_CSV)))

    def describe(self) -> dict:
        return {"name": self.name, "file": str(WALKS_CSV.relative_to(ROOT)), "sha256": self.sha,
                "rows": len(self.rows), "made by": "netlqr figure walks"}


def _walk_bound_above(w: WalkRows) -> Decision:
    from netlqr_theory import walks
    from netlqr_theory.graphs import grid

    g = grid(21, 21)
    parts = []
    for k, row in enumerate(w.rows):
        cnt, bound = int(row["max_count"]), float(row["bound_printed"])
        parts.append((f"{row['panel']} t = {row['t']} kappa = {row['kappa']}: count <= printed bound",
                      decide_le(float(cnt), bound * scale() * float(param("D_factor", 1.0)) ** int(row["t"]),
                                rtol=1e-12, count=cnt)))
    # the file is checked, not trusted: recount the first rows of each panel exactly
    for panel in ("left", "right"):
        for row in [r for r in w.rows if r["panel"] == panel][:3]:
            t, i, j = int(row["t"]), int(row["max_i"]), int(row["max_j"])
            exact = int(walks.walk_counts_from(g, 1, t, i)[j])
            parts.append((f"recount {panel} t = {t} from {i} to {j}", decide_close(float(exact), float(row["max_count"]),
                                                                                  rtol=0, count=exact)))
    return all_of(parts)


def entries() -> list:
    stmt_gap = ("Fig. 'relative performance gap with kappa and r': on a log axis the relative gap "
                "(C(K(T)) - C(K*)) / C(K*) is linear in kappa (r maximal) and in r (kappa maximal), kappa, r in "
                "[2, 3, 5, 10, 20]: the gap decreases exponentially, as the main theorem predicts.")
    stmt_walk = ("Fig. 'number of walks in 4-regular graph': the theoretical bound lies above the true number of "
                 "walks |W_{i->j}| in the 21 x 21 grid (t = 20, kappa varies; kappa = 20, t varies).")
    return [
        make("fig: relative performance gap with kappa and r", "figure",
             "as printed: a straight line on the log axis over the whole sweep (r^2 >= 0.95)", stmt_gap, [SAME_EXPERIMENT],
             "log(rel_gap) has a least-squares line with r^2 >= 0.95 and a negative slope", _linear_on_log_axis,
             explicit=gap_curves, known=False,
             sides=("the library's runs (docs/figures/gap_figure.csv, netlqr figure gap)", "a straight line on the "
                    "log axis (least squares)"),
             finding="The library's runs (docs/figures/gap_figure.csv, full size, T = 4000, eta = 0.001) reach a "
                     "finite-T floor near 5e-10 by kappa = 5 and r = 10: the curves are flat beyond, so the straight "
                     "line the figure shows is not reproduced; the exponential decrease is seen on the 2-3 points "
                     "above the floor only (docs/algorithm.md)."),
        make("fig: relative performance gap with kappa and r", "figure",
             "weak: the gap does not increase with kappa or r (up to 1% of the finite-T floor)", stmt_gap, [SAME_EXPERIMENT],
             "rel_gap is non-increasing along each sweep", _decreasing, explicit=gap_curves, known=False,
             sides=("the library's runs (docs/figures/gap_figure.csv)", "the previous point of the sweep"),
             mutants=[Mutant("the gap halves at least at every point of the sweep", {"factor": 0.5})]),
        make("fig:number of walks in 4-regular graph", "figure", "as printed: the printed bound of tab:theoretical_bound "
             "(grid row) above the exact counts, both panels", stmt_walk, [],
             "every row's exact count <= the printed bound; the first rows recounted exactly", _walk_bound_above,
             explicit=lambda: [WalkRows()], known=False,
             sides=("exact walk counts (docs/figures/walks_grid21.csv, recounted by walks.walk_counts_from)",
                    "the grid row's printed bound"), constant="the printed bound",
             mutants=[Mutant("the grid row's D halved", {"D_factor": 0.5})]),
    ]


__all__ = ["entries", "gap_curves", "Curve", "WalkRows"]
