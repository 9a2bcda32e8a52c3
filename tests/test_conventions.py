"""The library's conventions towards the rest of the scientific stack: plot functions take ``ax`` and
return the figure without touching matplotlib's backend or writing files; one logger, silent unless
configured; one progress wrapper; one error policy for every command line; hypothesis strategies
registered for the public types."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest


def _walks_data():
    from netlqr_theory.walks import figure_data

    return figure_data(5, 5, t_fixed=4, kappa_fixed=2, tmax=6)


def _gap_rows():
    from netlqr_theory.gap_figure import gap_rows

    return gap_rows(graphs=["line"], sweeps=["kappa", "r"], values=[1, 2], T=5, sizes={"line": 6}, progress=False)


def _decay_data():
    from netlqr_theory.decay_figure import decay_data
    from netlqr_theory.examples import paper_system

    s = paper_system("line", n=5)
    return decay_data(s, s.K0)


PLOTS = [("netlqr_theory.walks.figure", "plot_figure", _walks_data, 2),
         ("netlqr_theory.gap_figure", "plot", _gap_rows, 2),
         ("netlqr_theory.decay_figure", "plot", _decay_data, 2)]


@pytest.mark.parametrize("module, name, make, panels", PLOTS, ids=[p[0] for p in PLOTS])
def test_plot_functions_draw_into_the_given_axes_and_return_the_figure(module, name, make, panels):
    import importlib

    from matplotlib.figure import Figure

    from netlqr_theory.errors import InputError

    plot = getattr(importlib.import_module(module), name)
    data = make()
    fig = plot(data)                                   # ax=None: a new figure
    assert isinstance(fig, Figure) and len(fig.axes) >= panels
    mine = Figure()
    axes = mine.subplots(1, panels)
    before = [len(a.lines) for a in axes]
    assert plot(data, ax=axes) is mine                  # the caller's axes: drawn into, its figure returned
    assert all(len(a.lines) > b for a, b in zip(axes, before)) and len(mine.axes) == panels
    with pytest.raises(InputError, match="Axes"):
        plot(data, ax=axes[:1])


def test_plotting_selects_no_backend_and_opens_no_pyplot_figure(tmp_path):
    """In a fresh process with a backend chosen by the user, drawing every figure leaves it chosen and
    never imports pyplot; nothing is written to the working directory."""
    code = """
import json, sys, matplotlib
matplotlib.use("svg")
from netlqr_theory.walks import figure_data, plot_figure
from netlqr_theory.gap_figure import gap_rows, plot
from netlqr_theory.decay_figure import decay_data, plot as decay_plot
from netlqr_theory.examples import paper_system
plot_figure(figure_data(5, 5, t_fixed=4, kappa_fixed=2, tmax=6))
plot(gap_rows(graphs=["line"], sweeps=["r"], values=[1], T=3, sizes={"line": 6}, progress=False))
s = paper_system("line", n=5)
decay_plot(decay_data(s, s.K0))
print(json.dumps([matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules]))
"""
    env = dict(os.environ, NETLQR_NUM_THREADS="1", MPLBACKEND="")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path,
                         timeout=300, check=True).stdout
    assert json.loads(out) == ["svg", False]
    assert os.listdir(tmp_path) == []
