"""Child-process entry point of isolated SDP solves (see :func:`netlqr_theory.sdp.routes.solve_isolated`)."""
import sys

from .routes import worker_main

if __name__ == "__main__":
    raise SystemExit(worker_main(sys.argv[1:]))
