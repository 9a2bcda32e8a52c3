"""Test configuration: hypothesis profiles and BLAS threads.

Profiles: ``ci`` (default; derandomized, 30 examples, no deadline) and
``thorough`` (500 examples).  Select with ``HYPOTHESIS_PROFILE=thorough``.
"""
import os

os.environ.setdefault("NETLQR_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

from hypothesis import HealthCheck, settings  # noqa: E402

from netlqr_theory import limit_threads  # noqa: E402

limit_threads()      # the suite runs with the command line's BLAS limit (importing the library sets none)

settings.register_profile("ci", max_examples=30, derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("thorough", max_examples=500, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
