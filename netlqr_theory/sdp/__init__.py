"""SDP-derived optimal controllers, structured controllers in ``M^r`` and certified dual bounds.

* :func:`sdp_controller` -- the centralized LQR SDP (covariance or value
  form), ``K_sdp = L Sigma^{-1}`` re-evaluated with the exact Lyapunov cost.
* :func:`structured_sdp_controller` -- block-diagonal ``Sigma`` and
  ``L in M^r``: a stabilizing ``K in M^r`` for every ``r``.
* :func:`dual_lower_bound` -- a certified lower bound on ``C(K*)`` from any
  value matrix ``P`` (an SDP dual point, or the DARE solution), repaired to be
  exactly feasible.
* :mod:`~netlqr_theory.sdp.routes` -- solver/form per size, memory estimates,
  isolated solves under a memory cap.
* :func:`sdp_section` -- the ``sdp`` section of ``netlqr verify --sdp`` (plain inputs; ``report_section`` the earlier name).

Details, the route table and measurements: ``docs/sdp.md``.
"""
from __future__ import annotations

from .controllers import sdp_controller, structured_sdp_controller
from .covariance import bellman_matrix, build_covariance_sdp, build_value_sdp
from .dual import DualBound, dual_lower_bound, optimal_cost_lower_bound
from .result import SdpResult
from .routes import choose_route, estimate
from .section import report_section, sdp_section
from .structured import build_structured_sdp

__all__ = ["sdp_controller", "structured_sdp_controller", "dual_lower_bound", "optimal_cost_lower_bound",
           "DualBound", "SdpResult", "build_covariance_sdp", "build_value_sdp", "build_structured_sdp",
           "bellman_matrix", "choose_route", "estimate", "report_section", "sdp_section"]
