"""What the theorem's checks along the run and the summary add to ``netlqr verify``: old and new code, one run.

Run (one BLAS thread; OLD is a checkout of the code before the change, e.g.
``git worktree add /tmp/netlqr-old c7481b6``)::

    NETLQR_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 \
        python benchmarks/bench_verify_overhead.py --old /tmp/netlqr-old [--repeats 2] [--spec examples/tutorial_rgg12.json]

For each system (the paper's 11x11 grid, and ``--spec`` files) the two versions of
``netlqr verify --format json`` run alternately in fresh processes (``--repeats``
times each), and the table gives the wall and CPU seconds of each, their ratio
new / old, and, from the new report's own timings, the seconds spent on the
checks along the run (``bounds.trajectory``) and on the summary.  The target of
issue "verify your system": the trajectory checks and the summary add at most
30% to the old verify's time on the paper grid.  The new code also runs the
algorithm at the user's settings with every iterate kept; that is included in
the new total.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from _common import thread_setting  # noqa: E402  (benchmarks/_common.py)

HERE = os.path.dirname(os.path.abspath(__file__))
NEW = os.path.abspath(os.path.join(HERE, ".."))


def run_once(code: str, args: list[str]) -> tuple[float, float, dict]:
    """(wall seconds, CPU seconds of the child, the JSON report) of ``netlqr verify ARGS`` with ``code`` first
    on the path."""
    env = dict(os.environ, PYTHONPATH=code)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "netlqr_theory.cli", "verify", *args, "--format", "json", "--quiet"],
                       capture_output=True, text=True, env=env, cwd=code)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"verify failed with {code}: {p.stderr.strip()[-400:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, json.loads(p.stdout)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--old", required=True, help="checkout of the code before the change")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--spec", action="append", default=[], help="also time this spec file (repeatable)")
    a = ap.parse_args()
    print(f"threads: {thread_setting()}; load average {os.getloadavg()[0]:.2f} at start")
    cases = [("paper grid 11x11", ["--example", "grid"]),
             ("paper grid 11x11, sigma0 = 0.1", ["--example", "grid", "--sigma0", "0.1"])]
    cases += [(os.path.basename(s), [os.path.abspath(s)]) for s in a.spec]
    for name, args in cases:
        rows = {"old": [], "new": []}
        rep_new: dict = {}
        for _ in range(a.repeats):
            for which, code in (("old", os.path.abspath(a.old)), ("new", NEW)):
                if rows[which] is None:
                    continue
                try:
                    wall, cpu, rep = run_once(code, args)
                except SystemExit as exc:
                    if which == "old":
                        print(f"  {name}: the old code cannot verify it ({exc}); new only")
                        rows["old"] = None
                        continue
                    raise
                if rows[which] is not None:
                    rows[which].append((wall, cpu))
                if which == "new":
                    rep_new = rep
        tim = rep_new.get("timings", {})
        traj = (rep_new.get("bounds") or {}).get("trajectory") or {}
        traj_s = traj.get("seconds") if isinstance(traj, dict) else None
        summ_s = tim.get("summary")
        new_w = min(w for w, _ in rows["new"])
        new_c = min(c for _, c in rows["new"])
        print(f"\n{name}: {len(rep_new.get('summary', []))} summary lines; load average {os.getloadavg()[0]:.2f}")
        print(f"  new: wall {new_w:.1f} s, CPU {new_c:.1f} s (best of {a.repeats})")
        if rows["old"]:
            old_w = min(w for w, _ in rows["old"])
            old_c = min(c for _, c in rows["old"])
            print(f"  old: wall {old_w:.1f} s, CPU {old_c:.1f} s")
            print(f"  new / old: wall {new_w / old_w:.3f}, CPU {new_c / old_c:.3f}")
            if traj_s is not None:
                print(f"  trajectory checks {traj_s:.2f} s + summary {summ_s or 0:.3f} s = "
                      f"{(traj_s + (summ_s or 0)) / old_w:.1%} of the old verify (target <= 30%)")
        print("  new per-section seconds: " + ", ".join(f"{k} {v:.1f}" for k, v in tim.items()))


if __name__ == "__main__":
    main()
