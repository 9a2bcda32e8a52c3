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


def test_the_library_logger_is_silent_unless_configured_and_reports_the_sweep(tmp_path, caplog):
    import logging

    import netlqr_theory
    from netlqr_theory import sweep

    log = logging.getLogger("netlqr_theory")
    assert netlqr_theory.logger is log and any(isinstance(h, logging.NullHandler) for h in log.handlers)
    assert not any(isinstance(h, logging.StreamHandler) and not isinstance(h, logging.NullHandler)
                   for h in log.handlers)
    configs = sweep.expand({"systems": ["example:line:4"], "kappa": [1, 2], "r": [1], "T": 2})
    with caplog.at_level(logging.DEBUG, logger="netlqr_theory"):
        sweep.run_sweep(configs, database=tmp_path / "s.sqlite", progress=False)
        sweep.run_sweep(configs, database=tmp_path / "s.sqlite", progress=False)
    infos = [r.getMessage() for r in caplog.records if r.name == "netlqr_theory.sweep" and r.levelno == logging.INFO]
    assert infos[0].startswith("sweep: 2 runs, 0 already recorded") and infos[1].startswith("sweep: 2 runs, 2 already")
    assert sum("recorded run" in r.getMessage() for r in caplog.records) == 2


def test_one_progress_wrapper_writes_plain_lines_off_a_terminal(capsys, monkeypatch):
    from netlqr_theory import progress

    monkeypatch.setattr(progress, "stderr_is_terminal", lambda: False)
    with progress.progress_bar(4, desc="work", unit="item", header="work: 4 items") as bar:
        for _ in range(4):
            bar.update(1)
    progress.stderr_progress("a message")
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "\r" not in err and "\x1b" not in err
    assert lines[0] == "work: 4 items" and lines[1].startswith("work: 1/4 items") and lines[2].startswith("work: 4/4")
    assert lines[3].startswith("[netlqr") and lines[3].endswith("] a message") and len(lines) == 4
    quiet = progress.progress_bar(2, desc="x", enabled=False)
    quiet.update(2)
    assert quiet.n == 2 and capsys.readouterr().err == ""


@pytest.mark.parametrize("exc, code, line", [
    ("InputError('bad --kappa', culprit='--kappa')", 2, "error: bad --kappa"),
    ("AssumptionError('not stabilizable')", 2, "error: not stabilizable"),
    ("NetlqrError('solver broke')", 1, "error: internal failure: solver broke"),
    ("OSError(28, 'No space left on device', 'out.csv')", 1, "error: No space left on device: out.csv"),
    ("KeyboardInterrupt()", 130, "error: interrupted"),
])
def test_one_error_policy_for_every_command_line(exc, code, line, capsys):
    from netlqr_theory import errors
    from netlqr_theory.cli._common import run_main

    def body():
        raise eval(exc, vars(errors))      # the table's own expressions, not user input

    assert run_main(body, limit_threads=False) == code
    assert capsys.readouterr().err == line + "\n"
    assert run_main(lambda: None, limit_threads=False) == 0 and run_main(lambda: 3, limit_threads=False) == 3


def test_the_public_types_are_registered_with_hypothesis():
    from hypothesis import find
    from hypothesis import strategies as st

    from netlqr_theory import strategies  # noqa: F401  (registers on import)
    from netlqr_theory.blocks import BlockPartition
    from netlqr_theory.graphs import NetworkGraph
    from netlqr_theory.system import NetworkedSystem

    g = find(st.from_type(NetworkGraph), lambda g: g.n >= 4)
    assert g.n == 4 and np.isfinite(float(g.diameter))          # connected by construction
    p = find(st.from_type(BlockPartition), lambda p: len(p.x) >= 2 and p.d_x > len(p.x))
    assert p.d_x == sum(p.x) and len(p.x) == 2
    s = find(st.from_type(NetworkedSystem), lambda s: s.n >= 3)
    assert s.n == 3 and np.allclose(s.Q, s.Q.T)


ENTRY_POINTS = [
    # (command, arguments whose run raises an InputError, a fragment of the one line)
    (["-m", "netlqr_theory.cli"], ["verify", "--example", "grid", "--kappa", "-1", "--quiet"], "kappa"),
    (["-m", "proofs_check"], ["--budget", "-1"], "--budget"),
    (["-m", "proofs_check.changes"], ["{tmp}/none.json", "{tmp}/none.json"], "none.json"),
    (["-m", "netlqr_theory.decay"], ["--docs", "{tmp}", "--kinds", "nosuch"], "nosuch"),
    (["-m", "netlqr_theory.cli.docs_bounds"], ["--docs", "{tmp}/no/such/dir/bounds.md"], "--docs"),
]


@pytest.mark.parametrize("command, args, fragment", ENTRY_POINTS, ids=[" ".join(c) for c, _, _ in ENTRY_POINTS])
def test_every_entry_point_turns_an_input_error_into_one_line(command, args, fragment, tmp_path):
    """The one error policy (:func:`netlqr_theory.cli.run_main`) at every entry point: an InputError
    raised while the command runs is one line ``error: ...`` on stderr, exit code 2, no traceback."""
    env = dict(os.environ, NETLQR_NUM_THREADS="1")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    out = subprocess.run([sys.executable, *command, *argv], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_every_main_runs_under_the_one_error_policy():
    """Every ``main`` of the two packages hands its body to ``run_main`` (``netlqr``'s own parser
    errors and the entry points' argument errors go through :class:`netlqr_theory.cli.Parser`)."""
    import ast

    root = os.path.join(os.path.dirname(__file__), "..")
    found = []
    for top in ("netlqr_theory", "proofs_check"):
        for dirpath, _dirs, files in os.walk(os.path.join(root, top)):
            for f in files:
                if not f.endswith(".py"):
                    continue
                path = os.path.join(dirpath, f)
                tree = ast.parse(open(path, encoding="utf-8").read())
                for node in tree.body:
                    if isinstance(node, ast.FunctionDef) and node.name == "main":
                        calls = {n.func.id for n in ast.walk(node) if isinstance(n, ast.Call)
                                 and isinstance(n.func, ast.Name)}
                        found.append((os.path.relpath(path, root), "run_main" in calls))
    assert len(found) >= 5, found
    assert all(ok for _, ok in found), [p for p, ok in found if not ok]
