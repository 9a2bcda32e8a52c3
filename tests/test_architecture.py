"""The architecture of netlqr_theory (docs/architecture.md), enforced on the source with ``ast``.

* **Layers**: a module imports only from its own layer and the layers below (:data:`LAYERS`,
  lowest first).  Module-level imports must obey; a function-local import going up is allowed only if
  it is in :data:`UPWARD_LOCAL_IMPORTS` (named, each one a debt).
* **No import cycle**: the graph of module-level imports is acyclic; with the function-local imports
  added it is acyclic too once the edges of :data:`CYCLE_DEBT` are removed.  An import inside a
  module-level ``def __getattr__`` serves a deprecated alias (run only when a user reads the old name,
  never by the library): such edges are listed in :data:`DEPRECATED_ALIASES`, and must be exactly those.
* **Size**: no module above :data:`MAX_LINES` lines; the modules not yet split are listed in
  :data:`OVERSIZED` with their size when listed, and may not grow.
* **Private names**: no module imports (or reads as ``module._name``) a private name of another
  module, except the imports listed in :data:`PRIVATE_IMPORTS`.  Private *modules* (``_threads``,
  ``cli._common``, ...) may be imported anywhere inside the package that holds them.

The allow-lists document the debt: shrink them, never grow them.
"""
from __future__ import annotations

import ast
import os
from collections import defaultdict

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
PKG = "netlqr_theory"
MAX_LINES = 800

#: The layers, lowest first: (name, top-level modules or packages of netlqr_theory).  Entry points
#: (``__main__`` modules, the SDP worker process) belong to the top layer.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("base", ("errors", "validate", "serialize", "display", "latex", "progress", "_threads")),
    ("model", ("graphs", "blocks", "system", "system_checks", "system_sparse", "spec", "spec_blocks", "examples",
               "provenance", "_output")),
    ("linalg", ("mateqn",)),
    ("lqr", ("lqr", "lqr_structure", "certify", "localized", "localized_plan", "strategies", "sparse")),
    ("theory", ("sed", "walks", "walk_bounds", "decay", "sdp", "structured", "stabilize", "algorithm", "bounds")),
    ("experiments", ("sweep", "sweep_db", "gap_figure", "decay_figure")),
    ("report", ("report",)),
    ("cli", ("cli",)),
]
ENTRY_POINTS = ("netlqr_theory.sdp._worker",)

#: Function-local imports that go up a layer: (importer, imported module, why).
UPWARD_LOCAL_IMPORTS = {
}

#: Function-local import edges that close a cycle of the whole import graph: (importer, imported, why).
CYCLE_DEBT = {
}

#: Imports inside a module-level ``__getattr__`` (deprecated aliases, removed in the next release):
#: (importer, imported module) -> the old name.  Not edges of the import graph.
DEPRECATED_ALIASES = {
    ("netlqr_theory.algorithm", "netlqr_theory.bounds.trajectory_records"): "algorithm.TheoremStepSizeCheck",
}

#: Modules above MAX_LINES not yet split, with their number of lines when listed: they may not grow.
OVERSIZED = {
}

#: Imports of another module's private name: (importer, module, name).
PRIVATE_IMPORTS: set[tuple[str, str, str]] = set()


# ------------------------------------------------------------------ the source
def find_modules() -> dict[str, str]:
    """Dotted module name -> path, for every importable module of the package."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(os.path.join(ROOT, PKG)):
        dirnames[:] = [d for d in dirnames if d != "__pycache__" and
                       os.path.exists(os.path.join(dirpath, d, "__init__.py"))]
        for f in filenames:
            if f.endswith(".py"):
                path = os.path.join(dirpath, f)
                name = os.path.relpath(path, ROOT)[:-3].replace(os.sep, ".")
                out[name[:-len(".__init__")] if name.endswith(".__init__") else name] = path
    for name in list(out):       # a module shadowed by a package of the same name is never imported
        if not out[name].endswith("__init__.py") and os.path.exists(out[name][:-3] + os.sep + "__init__.py"):
            del out[name]
    return out


MODULES = find_modules()
_TREES: dict[str, ast.Module] = {}


def tree(mod: str) -> ast.Module:
    if mod not in _TREES:
        with open(MODULES[mod], encoding="utf-8") as fh:
            _TREES[mod] = ast.parse(fh.read(), MODULES[mod])
    return _TREES[mod]


def _module_level(body: list) -> list:
    """The statements run on import: module-level, inside ``if``/``try`` (not ``if TYPE_CHECKING``)."""
    out, stack = [], list(body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        if isinstance(node, (ast.If, ast.Try)):
            stack += node.body + node.orelse + getattr(node, "finalbody", [])
            for h in getattr(node, "handlers", []):
                stack += h.body
        else:
            out.append(node)
    return out


def _base(mod: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    parts = mod.split(".")
    if not MODULES[mod].endswith("__init__.py"):
        parts = parts[:-1]
    parts = parts[:len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _owner(name: str) -> str | None:
    """The module a dotted name lives in (the longest prefix that is a module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _alias_imports(mod: str) -> set[int]:
    """``id`` of the import nodes inside a module-level ``def __getattr__`` (deprecated aliases)."""
    out = set()
    for node in tree(mod).body:
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            out |= {id(n) for n in ast.walk(node) if isinstance(n, (ast.Import, ast.ImportFrom))}
    return out


def imports(mod: str, *, module_level: bool, aliases: bool = False):
    """``(node, module imported, name or None)`` for each import of a netlqr_theory module (``aliases``:
    only those of a module-level ``__getattr__``; otherwise those are left out)."""
    nodes = _module_level(tree(mod).body) if module_level else list(ast.walk(tree(mod)))
    shims = _alias_imports(mod)
    nodes = [n for n in nodes if (id(n) in shims) == aliases]
    for node in nodes:
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == PKG or a.name.startswith(PKG + "."):
                    yield node, a.name, None
        elif isinstance(node, ast.ImportFrom):
            base = _base(mod, node)
            if base == PKG or base.startswith(PKG + "."):
                for a in node.names:
                    yield node, base, a.name


def import_graph(*, module_level: bool) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = defaultdict(set)
    for mod in MODULES:
        for _node, base, name in imports(mod, module_level=module_level):
            target = _owner(f"{base}.{name}" if name else base)
            if target and target != mod:
                graph[mod].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    nodes = set(graph) | {w for ws in graph.values() for w in ws}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in sorted(nodes):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def layer_of(mod: str) -> int | None:
    if mod in ENTRY_POINTS or mod.endswith(".__main__"):
        return len(LAYERS) - 1
    top = mod.split(".")[1] if "." in mod else None
    for i, (_name, tops) in enumerate(LAYERS):
        if top in tops:
            return i
    return None


def private_imports() -> set[tuple[str, str, str]]:
    """``(importer, module, private name)`` for every import or ``module._name`` read of a private name."""
    found = set()
    for mod in MODULES:
        aliases = {}
        for node, base, name in imports(mod, module_level=False):
            if name is None:
                for a in node.names:
                    if a.asname and a.name == base:
                        aliases[a.asname] = base
                continue
            if f"{base}.{name}" in MODULES:                 # a module imported by name
                asname = next(a.asname for a in node.names if a.name == name)
                aliases[asname or name] = f"{base}.{name}"
                continue
            if name.startswith("_") and not name.startswith("__"):
                found.add((mod, _owner(base), name))
        for node in ast.walk(tree(mod)):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                    and node.value.id in aliases and node.attr.startswith("_") and not node.attr.startswith("__") \
                    and f"{aliases[node.value.id]}.{node.attr}" not in MODULES:
                found.add((mod, aliases[node.value.id], node.attr))
    return found


def private_module_misuse() -> list[str]:
    """Imports of a private module (``pkg._mod``) from outside the package ``pkg``."""
    bad = []
    for mod in MODULES:
        for _node, base, name in imports(mod, module_level=False):
            target = _owner(f"{base}.{name}" if name else base)
            if not target:
                continue
            parts = target.split(".")
            for k in range(1, len(parts)):
                if parts[k].startswith("_") and not parts[k].startswith("__"):
                    package = ".".join(parts[:k])
                    if not (mod == package or mod.startswith(package + ".")):
                        bad.append(f"{mod} imports {target}")
    return bad


def lines(mod: str) -> int:
    with open(MODULES[mod], encoding="utf-8") as fh:
        return sum(1 for _ in fh)


# ------------------------------------------------------------------ the tests
def test_the_analysis_sees_the_package():
    assert {"netlqr_theory.walks.counts", "netlqr_theory.decay.section", "netlqr_theory.sed.norms"} <= set(MODULES)
    g = import_graph(module_level=True)
    assert "netlqr_theory.walks.counts" in g["netlqr_theory.walks.check"]      # from .counts import ...
    assert "netlqr_theory.errors" in g["netlqr_theory.walks.counts"]          # from ..errors import ...
    # a cycle is found when there is one
    assert cycles({"a": {"b"}, "b": {"c", "d"}, "c": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": {"c"}}) == []
    # the private-name scan finds a planted import and a planted attribute read
    fake = "netlqr_theory.planted"
    MODULES[fake] = os.path.join(ROOT, PKG, "planted.py")
    _TREES[fake] = ast.parse("from netlqr_theory.lqr import _evaluate\nfrom . import lqr as L\n"
                             "def f():\n    return L._structure\n")
    try:
        found = {x for x in private_imports() if x[0] == fake}
        assert found == {(fake, "netlqr_theory.lqr", "_evaluate"), (fake, "netlqr_theory.lqr", "_structure")}
        assert "netlqr_theory.lqr" in import_graph(module_level=True)[fake]
    finally:
        del MODULES[fake], _TREES[fake]


def test_every_module_has_a_layer():
    missing = sorted(m for m in MODULES if m != PKG and layer_of(m) is None)
    assert not missing, f"add these modules to LAYERS in tests/test_architecture.py and docs/architecture.md: {missing}"


def test_module_level_imports_respect_the_layers():
    bad = []
    for mod, targets in import_graph(module_level=True).items():
        for t in targets:
            a, b = layer_of(mod), layer_of(t)
            if t != PKG and a is not None and b is not None and b > a:
                bad.append(f"{mod} ({LAYERS[a][0]}) imports {t} ({LAYERS[b][0]}) at module level")
    assert not bad, "\n".join(sorted(bad))


def test_local_imports_go_up_only_where_listed():
    bad = []
    for mod, targets in import_graph(module_level=False).items():
        for t in targets:
            a, b = layer_of(mod), layer_of(t)
            if t != PKG and a is not None and b is not None and b > a and (mod, t) not in UPWARD_LOCAL_IMPORTS:
                bad.append(f"{mod} ({LAYERS[a][0]}) imports {t} ({LAYERS[b][0]})")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_cycle_at_module_level():
    assert cycles(import_graph(module_level=True)) == []


def test_no_import_cycle_beyond_the_listed_debt():
    graph = import_graph(module_level=False)
    for a, b in CYCLE_DEBT:
        graph.get(a, set()).discard(b)
    assert cycles(graph) == []


def test_no_module_above_the_size_limit():
    too_big = {m: lines(m) for m in MODULES if lines(m) > MAX_LINES and m not in OVERSIZED}
    assert not too_big, f"modules above {MAX_LINES} lines (split them): {too_big}"


@pytest.mark.parametrize("mod", sorted(OVERSIZED))
def test_oversized_modules_do_not_grow(mod):
    if mod not in MODULES:
        pytest.skip(f"{mod} is gone (split): remove it from OVERSIZED")
    assert lines(mod) <= OVERSIZED[mod], f"{mod} grew from {OVERSIZED[mod]} to {lines(mod)} lines"


def test_no_import_of_another_modules_private_name():
    new = sorted(private_imports() - PRIVATE_IMPORTS)
    assert not new, "private names imported from another module (make them public where they are defined):\n" + \
        "\n".join(f"{a} uses {b}.{n}" for a, b, n in new)


def test_deprecated_aliases_are_exactly_the_listed_ones():
    found = set()
    for mod in MODULES:
        for _node, base, name in imports(mod, module_level=False, aliases=True):
            target = _owner(f"{base}.{name}" if name else base)
            if target and target != mod:
                found.add((mod, target))
    assert found == set(DEPRECATED_ALIASES)


def test_private_modules_stay_inside_their_package():
    assert private_module_misuse() == []


def test_the_architecture_page_names_every_layer_and_module():
    with open(os.path.join(ROOT, "docs", "architecture.md"), encoding="utf-8") as fh:
        page = fh.read()
    for name, tops in LAYERS:
        assert f"**{name}**" in page, name
        for top in tops:
            assert f"`{top}" in page, top
