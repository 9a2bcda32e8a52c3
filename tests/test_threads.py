"""BLAS thread pools: untouched by importing the library, limited by the command line and by
``netlqr_theory.limit_threads`` (each run in a fresh interpreter whose pools start at 2 threads)."""
import os
import subprocess
import sys

import pytest

pytest.importorskip("threadpoolctl")

PRELUDE = """
import threadpoolctl
def blas():
    return sorted({p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"})
import numpy, scipy.linalg
"""


def _run(code: str) -> str:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="2", OMP_NUM_THREADS="2", MKL_NUM_THREADS="2",
               NETLQR_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", PRELUDE + code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip().splitlines()[-1]


def test_import_leaves_pools_opt_in_and_command_line_limit_them():
    out = _run("""
start = blas()
import netlqr_theory as nt
from netlqr_theory import lqr, mateqn, sed, walks, decay
s = nt.paper_system("line", n=5)
nt.optimal_controller(s)
a = blas()
lim = nt.limit_threads(1)
b = blas()
lim.restore()
c = blas()
with nt.limit_threads():
    d = blas()
with nt.limit_threads(0):
    e = blas()
from netlqr_theory.cli import main
main(["walks", "count", "--graph", "line:5", "--t", "2", "--source", "0", "--target", "0"])
print(start, a, b, c, d, e, blas())
""")
    if not out.startswith("[2] "):
        pytest.skip(f"the BLAS pools do not honour OPENBLAS_NUM_THREADS=2 here: {out}")
    # import: unchanged; limit_threads(1): 1; restore: 2; default (NETLQR_NUM_THREADS=1): 1; 0: unchanged;
    # the command line: 1
    assert out == "[2] [2] [1] [2] [1] [2] [1]"


def test_limit_threads_refuses_a_non_integer():
    from netlqr_theory import limit_threads
    from netlqr_theory.errors import InputError

    with pytest.raises(InputError, match="n must be an integer"):
        limit_threads(1.5)
