"""The public names of the modules split into packages (walks, decay, sed, sdp) keep their import paths,
the deprecated aliases are gone, and the decay docs generator still runs as
``python -m netlqr_theory.decay``."""
import importlib
import os
import subprocess
import sys

import pytest

#: The ``__all__`` of each module before it became a package.
WALKS = ["walk_count", "walk_counts_from", "walk_count_matrix", "iter_walk_counts", "WalkCounts", "check_walk_length",
         "MAX_WALK_LENGTH", "MAX_COUNT_WORK"]
WALK_BOUNDS = ["PaperRow", "paper_row", "paper_constants", "paper_constants_exact", "paper_constants_arb",
               "check_bound", "WalkBoundCheck", "walk_profile", "WalkProfile", "analytic_bound", "AnalyticBound",
               "smallest_D", "implied_for_all_t", "tightest_constants", "TightestConstants", "paper_graphs",
               "table_rows", "format_table", "figure_data", "plot_figure", "check_figure_prefix", "check_range",
               "PAIR_READINGS", "FAMILIES", "t_sym", "kappa_sym", "n_sym", "f_sym", "MAX_TMAX", "MAX_KAPPAMAX",
               "MAX_CELLS", "MAX_ANALYTIC_RANGE"]
DECAY = ["VERDICTS", "LEMMA1_READINGS", "Lemma1Check", "lemma1_check", "ConditionCheck", "Lemma2Check", "lemma2_check",
         "EDMeasurement", "q_dependence", "measure_ed", "GradientErrorProfile", "gradient_error_profile",
         "ControllerDecay", "analyze_controller", "decay_controllers", "representative_agents", "report_section",
         "control_range", "NOISE_FLOOR"]
SED = ["DecayProfile", "SEDFit", "AlgebraConstant", "AlgebraResult", "OMEGA", "block_norm_bounds", "decay_profile",
       "local_decay_profile", "sed_constant", "is_sed", "envelope_fit", "sed_fit", "local_sed_fit", "controller_sed",
       "closed_loop_error", "closed_loop_powers", "power_sed", "sed_sum", "sed_product", "sed_plus_connected",
       "sed_times_connected", "connected_product", "connected_sum", "algebra_counterexample", "sparse_operand"]
SDP = ["sdp_controller", "structured_sdp_controller", "dual_lower_bound", "optimal_cost_lower_bound", "DualBound",
       "SdpResult", "build_covariance_sdp", "build_value_sdp", "build_structured_sdp", "bellman_matrix",
       "choose_route", "estimate", "report_section"]


@pytest.mark.parametrize("package, names", [("netlqr_theory.walks", WALKS + WALK_BOUNDS), ("netlqr_theory.decay", DECAY),
                                            ("netlqr_theory.sed", SED), ("netlqr_theory.sdp", SDP)])
def test_public_names_keep_their_path(package, names):
    mod = importlib.import_module(package)
    missing = [n for n in names if not hasattr(mod, n)]
    assert not missing
    assert set(names) <= set(mod.__all__)
    for n in names:          # each is defined in a submodule of the package, not in a private place
        owner = getattr(getattr(mod, n), "__module__", package)
        assert owner is None or not owner.startswith("netlqr_theory") or owner.startswith(package) \
            or n == "check_figure_prefix", (n, owner)


def test_the_deprecated_aliases_are_gone():
    """No release was ever made, so the aliases kept "for one release" are removed: the old paths
    fail, the names live only where they moved."""
    from netlqr_theory import algorithm, bounds, walks
    from netlqr_theory.certify import section

    for old in ("netlqr_theory.walk_bounds", "netlqr_theory.certify.report"):
        sys.modules.pop(old, None)
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module(old)
    assert not hasattr(algorithm, "TheoremStepSizeCheck") and "__getattr__" not in vars(algorithm)
    assert bounds.TheoremStepSizeCheck.__module__ == "netlqr_theory.bounds.trajectory_records"
    assert walks.check_bound.__module__ == "netlqr_theory.walks.check" and callable(section.enclose_report)


def test_decay_docs_command_line(tmp_path):
    env = dict(os.environ, NETLQR_NUM_THREADS="1")
    ok = subprocess.run([sys.executable, "-m", "netlqr_theory.decay", "--help"], capture_output=True, text=True,
                        env=env, timeout=120)
    assert ok.returncode == 0 and "--docs" in ok.stdout and "regenerate docs/decay" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "netlqr_theory.decay", "--docs", str(tmp_path), "--kinds", "nosuch"],
                         capture_output=True, text=True, env=env, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("error: ") and "nosuch" in bad.stderr
    assert "Traceback" not in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
