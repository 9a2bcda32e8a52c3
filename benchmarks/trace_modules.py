"""Count the walk of ``netlqr verify SPEC`` through the modules of ``netlqr_theory``.

Usage::

    python benchmarks/trace_modules.py SPEC [more netlqr verify options]
    python benchmarks/trace_modules.py --example line --n 8 --json

The command runs ``netlqr verify`` in this process under :func:`sys.setprofile` and follows every
Python call whose code belongs to a module ``netlqr_theory.*`` (module bodies executed by an import
are not counted; calls into numpy, scipy and the standard library are transparent: a call from
``a`` through numpy back into ``b`` counts as ``a -> b``).  It prints

``modules entered``
    distinct ``netlqr_theory`` modules whose functions ran;
``returns to a module already left``
    calls into a module that is not on the current call stack but had been on it before (the walk
    left it and came back);
``modules returned to``
    how many distinct modules the walk came back to;
``calls up a layer``, ``distinct upward edges``
    calls from a module into a module of a higher layer of docs/architecture.md (a theory module
    calling back into ``report`` through a context object, say), and the distinct (caller, callee)
    module pairs among them, each listed: a dependency pointing the wrong way (a callback such as a
    progress function passed down counts too);
``module transitions``
    calls whose callee's module differs from the caller's.

The verification's own output is discarded.  Progress on stderr is off (``--quiet``).
"""
from __future__ import annotations

import contextlib
import io
import json
import sys
from collections import Counter

PKG = "netlqr_theory"

#: The layers of docs/architecture.md, lowest first (top-level module or package names).
LAYERS = [
    ("errors", "validate", "serialize", "display", "latex", "progress", "_threads", "verdict"),
    ("graphs", "blocks", "system", "system_checks", "spec", "examples", "provenance", "_output"),
    ("mateqn",),
    ("lqr", "lqr_structure", "certify", "localized", "localized_plan", "strategies"),
    ("sed", "walks", "walk_bounds", "decay", "sdp", "structured", "stabilize", "algorithm", "bounds"),
    ("sweep", "sweep_db", "gap_figure", "decay_figure"),
    ("report",),
    ("cli",),
]


def layer_of(module: str) -> int:
    """The layer index of a ``netlqr_theory`` module (unknown top-level names: the top layer)."""
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else ""
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    return len(LAYERS) - 1


class Walk:
    """The profile hook and its counts."""

    def __init__(self) -> None:
        self.active: list[str] = []          # netlqr_theory module of each netlqr frame on the stack
        self.frames: list[object] = []
        self.entered: Counter[str] = Counter()
        self.left: set[str] = set()
        self.returns = 0
        self.up = 0
        self.transitions = 0
        self.up_edges: Counter[tuple[str, str]] = Counter()
        self.returned: set[str] = set()

    def __call__(self, frame, event, arg) -> None:  # noqa: ANN001 - the sys.setprofile signature
        if event == "call":
            mod = frame.f_globals.get("__name__", "")
            if not (mod == PKG or mod.startswith(PKG + ".")) or frame.f_code.co_name == "<module>":
                return
            prev = self.active[-1] if self.active else None
            if mod != prev:
                if prev is not None:
                    self.transitions += 1
                    if layer_of(mod) > layer_of(prev):
                        self.up += 1
                        self.up_edges[(prev, mod)] += 1
                if mod in self.left and mod not in self.active:
                    self.returns += 1
                    self.returned.add(mod)
            self.entered[mod] += 1
            self.active.append(mod)
            self.frames.append(frame)
        elif event == "return" and self.frames and self.frames[-1] is frame:
            self.frames.pop()
            mod = self.active.pop()
            if mod not in self.active:
                self.left.add(mod)

    def to_dict(self) -> dict:
        return {"modules_entered": len(self.entered), "returns_to_a_module_left": self.returns,
                "modules_returned_to": len(self.returned), "calls_up_a_layer": self.up,
                "distinct_upward_edges": len(self.up_edges), "module_transitions": self.transitions,
                "upward_edges": [f"{a} -> {b} ({n})" for (a, b), n in sorted(self.up_edges.items())],
                "modules": sorted(self.entered)}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    as_json = "--json" in argv
    argv = [a for a in argv if a != "--json"]
    from netlqr_theory.cli import main as netlqr_main

    walk = Walk()
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink):
        sys.setprofile(walk)
        try:
            code = netlqr_main(["verify", *argv, "--quiet"])
        finally:
            sys.setprofile(None)
    out = walk.to_dict()
    out["exit_code"] = code
    out["package"] = sys.modules[PKG].__file__
    if as_json:
        print(json.dumps(out, indent=2))
    else:
        print(f"netlqr verify {' '.join(argv)}")
        for k in ("modules_entered", "returns_to_a_module_left", "modules_returned_to", "calls_up_a_layer",
                  "distinct_upward_edges", "module_transitions"):
            print(f"  {k.replace('_', ' ')}: {out[k]}")
        for e in out["upward_edges"]:
            print(f"    up: {e}")
    return 0 if code == 0 else code


if __name__ == "__main__":
    raise SystemExit(main())
