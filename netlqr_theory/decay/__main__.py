"""``python -m netlqr_theory.decay --docs DIR``: the command line of :mod:`netlqr_theory.cli.docs_decay`."""
from netlqr_theory.cli.docs_decay import main

raise SystemExit(main())
