"""The architecture of the repository (docs/architecture.md), enforced on the source with ``ast``.

Scanned: the packages ``netlqr_theory`` and ``proofs_check`` and the scripts of ``benchmarks/`` and
``examples/`` (:data:`SOURCES`).  Nothing is imported: the source is parsed.

* **The map**: the table of docs/architecture.md, read row by row (:func:`layer_rows`), *is* the
  list of layers (lowest first).  Every module is in exactly one row and every name a row lists
  exists.
* **Layers**: a module imports only from its own layer and the layers below; this holds for every
  import, module-level, function-local (``import`` inside a function) and ``importlib``
  (``import_module`` and ``__import__``, resolved against the module's string constants).  The one
  kind of edge left out is a package facade: a module-level ``__getattr__`` of a package's
  ``__init__`` that loads a name from inside that package on first use (a re-export).
* **No import cycle**, between modules or between packages (``netlqr_theory.walks`` as one node),
  with all those imports counted.
* **Size of a function**: at most :data:`MAX_FUNCTION_LINES` lines of code (its docstring not
  counted) and :data:`MAX_PARAMETERS` parameters (``self`` and ``cls`` not counted), except the
  functions of :data:`LONG_FUNCTIONS`, each with a written justification.
* **Private names**: no module imports (or reads as ``module._name``) a private name of another
  module; a private module (``_threads``, ``cli._common``) is imported only inside its package.

Debt: what the rules find in files being rewritten elsewhere is listed, with its size, in the
``DEBT_*`` sets.  They may only shrink: an entry that grew fails, and so does an entry that is
fixed (remove it).  Every other allow-list is empty or justified entry by entry.
"""
from __future__ import annotations

import ast
import os
import re
from collections import defaultdict

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
#: What the guard scans: packages (importable by their dotted names) and folders of scripts.
SOURCES = {"netlqr_theory": "package", "proofs_check": "package", "benchmarks": "scripts", "examples": "scripts"}
PACKAGES = tuple(k for k, v in SOURCES.items() if v == "package")
#: Modules written at build time (setuptools-scm's version file): listed in the map, maybe absent.
GENERATED = ("netlqr_theory._version",)
MAX_FUNCTION_LINES = 80
MAX_PARAMETERS = 8

#: Functions above a limit for a reason that a split would not serve: qualified name -> why.
LONG_FUNCTIONS: dict[str, str] = {
    "netlqr_theory.gap_figure.gap_rows": "the figure's public front door: 14 keyword-only options, each "
                                         "with the paper's default, passed through from `netlqr figure gap`; "
                                         "an options object would only be built and unpacked by every caller",
    "proofs_check.instances.cases": "a hypothesis strategy of generated cases: keyword-only arguments with "
                                    "defaults, one per thing drawn (ranges, sizes, noise, step, controller, "
                                    "families, stress systems), as hypothesis's API guide asks of strategies "
                                    "(STYLE.md); the registry's 20 calls each set two or three of them",
}

# ------------------------------------------------------------------ debt (shrink only)
#: Functions above :data:`MAX_FUNCTION_LINES` lines: qualified name -> lines when listed.
DEBT_LONG_FUNCTIONS: dict[str, int] = {
    "netlqr_theory.algorithm.run_algorithm": 131,
    "netlqr_theory.localized_plan.prefix_plan": 96,
    "netlqr_theory.system.NetworkedSystem.__post_init__": 120,
}
#: Functions above :data:`MAX_PARAMETERS` parameters: qualified name -> parameters when listed.
DEBT_MANY_PARAMETERS: dict[str, int] = {
    "netlqr_theory.algorithm._finish_run": 17,
    "netlqr_theory.algorithm.run_algorithm": 16,
    "netlqr_theory.localized.LocalizedGradient._finish": 11,
    "netlqr_theory.sparse.evaluation._certify": 19,
    "netlqr_theory.sparse.local._run": 10,
    "netlqr_theory.sparse.local.local_localized_gradient": 9,
    "netlqr_theory.sparse.local.run_local_algorithm": 9,
    "netlqr_theory.sparse.stein.stein_residual": 9,
}
#: Imports that go up a layer: (importer, imported).
DEBT_UPWARD_IMPORTS: set[tuple[str, str]] = set()
#: Import edges that close a cycle (of modules or of packages): (importer, imported).
DEBT_CYCLE_EDGES: set[tuple[str, str]] = set()
#: Imports of another module's private name: (importer, module, name).  The benchmarks time the
#: internals they name (kept private where they live, in modules being rewritten elsewhere).
DEBT_PRIVATE_NAMES: set[tuple[str, str, str]] = {
    ("benchmarks.bench_full_range", "netlqr_theory.localized", "_RealEigenbasis"),
    ("benchmarks.bench_system", "netlqr_theory.system", "_pbh_each_eigenvalue"),
}
#: Imports of a private module from outside its package: (importer, private module).
DEBT_PRIVATE_MODULES: set[tuple[str, str]] = set()


# ------------------------------------------------------------------ the source
def find_modules() -> dict[str, str]:
    """Dotted module name -> path, for every module of :data:`SOURCES` (scripts as ``benchmarks.NAME``)."""
    out = {}
    for top, kind in SOURCES.items():
        base = os.path.join(ROOT, top)
        for dirpath, dirnames, filenames in os.walk(base):
            dirnames[:] = sorted(d for d in dirnames if d != "__pycache__" and (
                kind == "package" and os.path.exists(os.path.join(dirpath, d, "__init__.py"))))
            for f in sorted(filenames):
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


def _memo(fn):
    """Cache ``fn`` per set of modules scanned (a planted module is a new set)."""
    cache: dict = {}

    def wrapper(*args, **kwargs):
        key = (tuple(MODULES), args, tuple(sorted(kwargs.items())))
        if key not in cache:
            cache[key] = fn(*args, **kwargs)
        return cache[key]
    wrapper.__doc__ = fn.__doc__
    return wrapper


def tree(mod: str) -> ast.Module:
    if mod not in _TREES:
        with open(MODULES[mod], encoding="utf-8") as fh:
            _TREES[mod] = ast.parse(fh.read(), MODULES[mod])
    return _TREES[mod]


def is_package(mod: str) -> bool:
    return MODULES[mod].endswith("__init__.py")


def is_script(mod: str) -> bool:
    return SOURCES.get(mod.split(".")[0]) == "scripts"


def _module_level(body: list) -> list:
    """The statements run on import: module-level, inside ``if``/``try``/``with`` (not ``if TYPE_CHECKING``)."""
    out, stack = [], list(body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        if isinstance(node, (ast.If, ast.Try, ast.With)):
            stack += node.body + getattr(node, "orelse", []) + getattr(node, "finalbody", [])
            for h in getattr(node, "handlers", []):
                stack += h.body
        else:
            out.append(node)
    return out


def _base(mod: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        name = node.module or ""
        if is_script(mod) and f"{mod.split('.')[0]}.{name.split('.')[0]}" in MODULES:
            return f"{mod.split('.')[0]}.{name}"       # a script's sibling (benchmarks/_common.py)
        return name
    parts = mod.split(".")
    if not is_package(mod):
        parts = parts[:-1]
    parts = parts[:len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def owner(name: str) -> str | None:
    """The module a dotted name lives in (the longest prefix that is a module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _facade_nodes(mod: str) -> set[int]:
    """``id`` of the import nodes inside a package ``__init__``'s module-level ``def __getattr__``."""
    if not is_package(mod):
        return set()
    out = set()
    for node in tree(mod).body:
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            out |= {id(n) for n in ast.walk(node)}
    return out


def _strings(mod: str) -> set[str]:
    return {n.value for n in ast.walk(tree(mod)) if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def _dynamic_targets(mod: str, call: ast.Call) -> set[str]:
    """Modules a call of ``importlib.import_module`` or ``__import__`` may load: a constant name, an
    f-string whose holes are filled by ``__name__``/``__package__`` or by a string constant of the
    module, or a variable holding one of the module's string constants that names a module."""
    if not call.args:
        return set()
    arg = call.args[0]
    package = mod if is_package(mod) else mod.rpartition(".")[0]
    consts = _strings(mod)
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        return {arg.value} & set(MODULES)
    if isinstance(arg, ast.JoinedStr):
        pattern = ""
        for part in arg.values:
            if isinstance(part, ast.Constant):
                pattern += re.escape(str(part.value))
            elif isinstance(part.value, ast.Name) and part.value.id in ("__name__", "__package__"):
                pattern += re.escape(mod if part.value.id == "__name__" else package)
            else:
                pattern += "(?P<hole%d>[A-Za-z0-9_.]+)" % len(pattern)
        rx = re.compile(pattern + "$")
        found = set()
        for m in MODULES:
            hit = rx.match(m)
            if hit and all(v in consts for v in hit.groupdict().values()):
                found.add(m)
        return found
    return {c for c in consts if c in MODULES and c.split(".")[0] in SOURCES}


def dynamic_targets(mod: str, call: ast.Call) -> set[str]:
    """:func:`_dynamic_targets` less ``__main__`` modules (never loaded by name)."""
    return {t for t in _dynamic_targets(mod, call) if not t.endswith(".__main__")}


def _is_dynamic_import(node: ast.AST) -> bool:
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    return (isinstance(f, ast.Attribute) and f.attr == "import_module") or (isinstance(f, ast.Name) and f.id in (
        "import_module", "__import__"))


def imports(mod: str, *, module_level: bool):
    """``(node, module imported, name or None, kind)`` for each import of a scanned module; ``kind`` is
    ``"static"``, ``"dynamic"`` (importlib) or ``"facade"`` (a package's lazy ``__getattr__``)."""
    nodes = _module_level(tree(mod).body) if module_level else list(ast.walk(tree(mod)))
    facade = _facade_nodes(mod)
    tops = tuple(SOURCES)
    for node in nodes:
        kind = "facade" if id(node) in facade else "static"
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] in tops:
                    yield node, a.name, None, kind
        elif isinstance(node, ast.ImportFrom):
            base = _base(mod, node)
            if base.split(".")[0] in tops:
                for a in node.names:
                    yield node, base, a.name, kind
        elif not module_level and _is_dynamic_import(node):
            for target in sorted(dynamic_targets(mod, node)):
                yield node, target, None, "facade" if id(node) in facade else "dynamic"


def _is_facade_edge(mod: str, target: str, kind: str) -> bool:
    return kind == "facade" and (target == mod or target.startswith(mod + "."))


@_memo
def import_graph(*, module_level: bool) -> dict[str, set[str]]:
    """Module -> modules it imports (a package facade's re-exports left out, and so is the parent
    package of an importer: Python imports it first in any case)."""
    graph: dict[str, set[str]] = defaultdict(set)
    for mod in MODULES:
        for _node, base, name, kind in imports(mod, module_level=module_level):
            target = owner(f"{base}.{name}" if name else base)
            if not target or target == mod or _is_facade_edge(mod, target, kind):
                continue
            if mod.startswith(target + ".") and target in PACKAGES:    # `from netlqr_theory import __version__`
                continue
            graph[mod].add(target)
    return graph


def package_of(mod: str) -> str:
    """The unit of the package-level graph: ``netlqr_theory.walks`` for ``netlqr_theory.walks.counts``,
    ``netlqr_theory.algorithm`` for itself, ``proofs_check.checks`` for its checks; an entry point
    (``netlqr_theory.decay.__main__``) is a unit of its own, in the cli layer."""
    if mod.endswith(".__main__"):
        return mod
    parts = mod.split(".")
    return ".".join(parts[:2])


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = defaultdict(set)
    for a, targets in graph.items():
        for b in targets:
            pa, pb = package_of(a), package_of(b)
            if pa != pb and pb not in PACKAGES:
                out[pa].add(pb)
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan, iterative)."""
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


# ------------------------------------------------------------------ the map (docs/architecture.md)
def layer_rows(page: str | None = None) -> list[tuple[str, tuple[str, ...]]]:
    """``(layer, names)`` per row of the table under ``## Layers``, lowest first.  A name is what
    the modules cell writes in backticks: a module or package of ``netlqr_theory`` relative to it
    (``walks/`` or ``sdp._worker``), a dotted name of another source (``proofs_check``,
    ``benchmarks/``), or ``__main__`` (every ``__main__`` module)."""
    if page is None:
        with open(os.path.join(ROOT, "docs", "architecture.md"), encoding="utf-8") as fh:
            page = fh.read()
    section = page.split("## Layers", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 3 or not cells[0].startswith("**"):
            continue
        names = tuple(re.findall(r"`([^`]+)`", cells[1]))
        rows.append((cells[0].strip("*"), names))
    return rows


def _full(name: str) -> str:
    """The dotted name a map entry stands for: ``walks/`` and ``examples`` are ``netlqr_theory.walks``
    and ``netlqr_theory.examples``; ``examples/`` (a folder of scripts) and ``proofs_check`` (a
    package) are themselves."""
    if name == "__main__":
        return name
    bare = name.rstrip("/")
    kind = SOURCES.get(bare.split(".")[0])
    if kind == "package" or (kind == "scripts" and name.endswith("/")):
        return bare.replace("/", ".")
    return "netlqr_theory." + bare.replace("/", ".")


LAYERS = layer_rows()


def rows_of(mod: str, layers=None) -> list[int]:
    """The rows whose names hold ``mod``, by the longest matching name (``__main__`` is every
    ``__main__`` module and wins over its package)."""
    layers = LAYERS if layers is None else layers
    best, hits = -1, []
    for i, (_layer, names) in enumerate(layers):
        for n in names:
            full = _full(n)
            if full == "__main__":
                size = 10 ** 6 if mod.endswith(".__main__") else -1
            elif mod == full or mod.startswith(full + "."):
                size = full.count(".")
            else:
                size = -1
            if size > best:
                best, hits = size, [i]
            elif size == best and size >= 0 and i not in hits:
                hits.append(i)
    return hits if best >= 0 else []


def layer_of(mod: str) -> int | None:
    hits = rows_of(mod)
    return hits[0] if len(hits) == 1 else None


# ------------------------------------------------------------------ private names, function sizes
@_memo
def private_imports() -> set[tuple[str, str, str]]:
    """``(importer, module, private name)`` for every import or ``module._name`` read of a private name."""
    found = set()
    for mod in MODULES:
        aliases = {}
        for node, base, name, _kind in imports(mod, module_level=False):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            if name is None:
                for a in node.names:
                    if a.asname and a.name == base:
                        aliases[a.asname] = base
                    elif a.name == base and "." not in base:
                        aliases[base] = base
                continue
            if f"{base}.{name}" in MODULES:                 # a module imported by name
                asname = next(a.asname for a in node.names if a.name == name)
                aliases[asname or name] = f"{base}.{name}"
                continue
            if name.startswith("_") and not name.startswith("__"):
                found.add((mod, owner(base), name))
        for node in ast.walk(tree(mod)):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                    and node.value.id in aliases and node.attr.startswith("_") and not node.attr.startswith("__") \
                    and f"{aliases[node.value.id]}.{node.attr}" not in MODULES:
                found.add((mod, aliases[node.value.id], node.attr))
    return found


@_memo
def private_module_misuse() -> set[tuple[str, str]]:
    """``(importer, private module)`` for imports of ``pkg._mod`` from outside the package ``pkg``."""
    bad = set()
    for mod in MODULES:
        for _node, base, name, _kind in imports(mod, module_level=False):
            target = owner(f"{base}.{name}" if name else base)
            if not target:
                continue
            parts = target.split(".")
            for k in range(1, len(parts)):
                if parts[k].startswith("_") and not parts[k].startswith("__"):
                    package = ".".join(parts[:k])
                    if not (mod == package or mod.startswith(package + ".")):
                        bad.add((mod, target))
    return bad


def functions(mod: str):
    """``(qualified name, lines of code, parameters)`` of every function and method of ``mod``
    (nested ones too, each counted in full; lines from ``def`` to the end, less the docstring's)."""
    def walk(body, prefix, in_class):
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}.{node.name}"
                n = node.end_lineno - node.lineno + 1
                doc = node.body[0] if node.body else None
                if isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant) and isinstance(doc.value.value, str):
                    n -= doc.end_lineno - doc.lineno + 1
                a = node.args
                params = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
                params += [p.arg for p in (a.vararg, a.kwarg) if p is not None]
                if in_class and params and params[0] in ("self", "cls"):
                    params = params[1:]
                yield name, n, len(params)
                yield from walk(node.body, name, False)
            elif isinstance(node, ast.ClassDef):
                yield from walk(node.body, f"{prefix}.{node.name}", True)
            elif isinstance(node, (ast.If, ast.Try, ast.With)):
                yield from walk(node.body + getattr(node, "orelse", []) + getattr(node, "finalbody", []),
                                prefix, in_class)
    yield from walk(tree(mod).body, mod, False)


@_memo
def all_functions() -> dict[str, tuple[int, int]]:
    return {name: (n, p) for mod in MODULES for name, n, p in functions(mod)}


# ------------------------------------------------------------------ the tests
def _planted(sources: dict[str, str]):
    """Plant modules (name -> source) for the duration of a ``with`` block."""
    class Planted:
        def __enter__(self):
            for name, src in sources.items():
                MODULES[name] = os.path.join(ROOT, *name.split(".")) + (
                    os.sep + "__init__.py" if name.endswith("_pkg") else ".py")
                _TREES[name] = ast.parse(src)

        def __exit__(self, *exc):
            for name in sources:
                del MODULES[name], _TREES[name]
    return Planted()


def test_the_analysis_sees_the_repository():
    assert {"netlqr_theory.walks.counts", "netlqr_theory.decay.section", "proofs_check.runner",
            "proofs_check.checks.walk_checks", "benchmarks.bench_verify", "examples.make_tutorial_system"} <= set(MODULES)
    g = import_graph(module_level=True)
    assert "netlqr_theory.walks.counts" in g["netlqr_theory.walks.check"]      # from .counts import ...
    assert "netlqr_theory.errors" in g["netlqr_theory.walks.counts"]          # from ..errors import ...
    assert "benchmarks._common" in g["benchmarks.bench_algorithm"]            # from _common import ...
    # the registry loads its checks with importlib: an f-string filled from its string constants
    assert "proofs_check.checks.walk_checks" in import_graph(module_level=False)["proofs_check.registry"]
    assert cycles({"a": {"b"}, "b": {"c", "d"}, "c": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": {"c"}}) == []


def test_the_analysis_finds_planted_faults():
    """A function-local cycle, an importlib cycle between packages, a private import, a long function."""
    long_body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES + 1))
    with _planted({
        "netlqr_theory.planted_a": "def f():\n    from netlqr_theory import planted_b\n",
        "netlqr_theory.planted_b": "import importlib\ndef g():\n    importlib.import_module('netlqr_theory.planted_a')\n"
                                   "from netlqr_theory.lqr import _evaluate\nfrom netlqr_theory import lqr as L\n"
                                   "def h(a, b, c, d, e, f, g, h, i):\n    return L._structure\n"
                                   f"def long():\n    '''doc'''\n{long_body}\n",
    }):
        graph = import_graph(module_level=False)
        assert ["netlqr_theory.planted_a", "netlqr_theory.planted_b"] in cycles(graph)
        assert ["netlqr_theory.planted_a", "netlqr_theory.planted_b"] in cycles(package_graph(graph))
        assert cycles(import_graph(module_level=True)) == []
        found = {x for x in private_imports() if x[0] == "netlqr_theory.planted_b"}
        assert found == {("netlqr_theory.planted_b", "netlqr_theory.lqr", "_evaluate"),
                         ("netlqr_theory.planted_b", "netlqr_theory.lqr", "_structure")}
        sizes = {n: (ln, p) for n, ln, p in functions("netlqr_theory.planted_b")}
        assert sizes["netlqr_theory.planted_b.h"][1] == 9
        assert sizes["netlqr_theory.planted_b.long"][0] == MAX_FUNCTION_LINES + 2    # def line + body
        assert rows_of("netlqr_theory.planted_a") == []                               # in no row


def test_the_map_is_read_row_by_row():
    page = ("## Layers\n\n| layer | modules | what |\n|---|---|---|\n| **base** | `errors`, `a/` | x |\n"
            "| **top** | `a.b`, `__main__`, `benchmarks/` | y |\n\n## Rules\n")
    rows = layer_rows(page)
    assert rows == [("base", ("errors", "a/")), ("top", ("a.b", "__main__", "benchmarks/"))]
    assert rows_of("netlqr_theory.a.c", rows) == [0] and rows_of("netlqr_theory.a.b.d", rows) == [1]
    assert rows_of("netlqr_theory.a.__main__", rows) == [1] and rows_of("benchmarks.bench_x", rows) == [1]
    assert rows_of("netlqr_theory.nowhere", rows) == []


def test_every_module_is_in_exactly_one_row_of_the_map():
    assert [name for name, _ in LAYERS][:3] == ["base", "model", "linalg"]
    missing = sorted(m for m in MODULES if m not in PACKAGES and not rows_of(m))
    assert not missing, f"add these modules to the table of docs/architecture.md: {missing}"
    twice = sorted(m for m in MODULES if len(rows_of(m)) > 1)
    assert not twice, f"modules in more than one row of docs/architecture.md: {twice}"


def test_every_name_in_the_map_exists():
    names = [(layer, n) for layer, ns in LAYERS for n in ns]
    assert len({n for _, n in names}) == len(names), "a name listed in two rows"
    gone = [(layer, n) for layer, n in names if n != "__main__" and _full(n) not in GENERATED
            and not any(m == _full(n) or m.startswith(_full(n) + ".") for m in MODULES)]
    assert not gone, f"rows of docs/architecture.md naming no module: {gone}"


@_memo
def _upward(module_level: bool) -> set[tuple[str, str]]:
    bad = set()
    for mod, targets in import_graph(module_level=module_level).items():
        for t in targets:
            a, b = layer_of(mod), layer_of(t)
            if a is not None and b is not None and b > a:
                bad.add((mod, t))
    return bad


def test_module_level_imports_respect_the_layers():
    bad = _upward(True) - DEBT_UPWARD_IMPORTS
    assert not bad, "\n".join(f"{a} ({LAYERS[layer_of(a)][0]}) imports {b} ({LAYERS[layer_of(b)][0]})"
                              for a, b in sorted(bad))


def test_every_import_respects_the_layers():
    """Function-local and importlib imports included."""
    bad = _upward(False) - DEBT_UPWARD_IMPORTS
    assert not bad, "\n".join(f"{a} ({LAYERS[layer_of(a)][0]}) imports {b} ({LAYERS[layer_of(b)][0]})"
                              for a, b in sorted(bad))


def test_no_import_cycle_at_module_level():
    assert cycles(import_graph(module_level=True)) == []


def test_no_import_cycle_of_modules_or_packages():
    """Every import counted (function-local and importlib too), between modules and between packages."""
    graph = {a: set(ts) - {b for x, b in DEBT_CYCLE_EDGES if x == a}
             for a, ts in import_graph(module_level=False).items()}
    assert cycles(graph) == []
    packages = package_graph(graph)
    assert cycles(packages) == [], "package-level cycle; the module edges between them:\n" + "\n".join(
        f"{a} -> {b}" for a, ts in sorted(graph.items()) for b in sorted(ts)
        if any(package_of(a) in c and package_of(b) in c for c in cycles(packages)) and package_of(a) != package_of(b))


def test_no_import_of_another_modules_private_name():
    new = sorted(private_imports() - DEBT_PRIVATE_NAMES)
    assert not new, "private names imported from another module (make them public where they are defined):\n" + \
        "\n".join(f"{a} uses {b}.{n}" for a, b, n in new)


def test_private_modules_stay_inside_their_package():
    new = sorted(private_module_misuse() - DEBT_PRIVATE_MODULES)
    assert not new, "\n".join(f"{a} imports {b}" for a, b in new)


def test_functions_are_short_and_take_few_parameters():
    sizes = all_functions()
    long = {n: ln for n, (ln, _p) in sizes.items() if ln > MAX_FUNCTION_LINES
            and n not in LONG_FUNCTIONS and n not in DEBT_LONG_FUNCTIONS}
    many = {n: p for n, (_ln, p) in sizes.items() if p > MAX_PARAMETERS
            and n not in LONG_FUNCTIONS and n not in DEBT_MANY_PARAMETERS}
    assert not long, f"functions above {MAX_FUNCTION_LINES} lines (split them): {long}"
    assert not many, f"functions above {MAX_PARAMETERS} parameters (group them in a settings object): {many}"


def test_the_justified_exceptions_are_needed_and_justified():
    sizes = all_functions()
    for name, why in LONG_FUNCTIONS.items():
        assert len(why) > 40, f"{name}: write why it may exceed the limits"
        assert name in sizes, f"{name} is gone: remove it from LONG_FUNCTIONS"
        ln, p = sizes[name]
        assert ln > MAX_FUNCTION_LINES or p > MAX_PARAMETERS, f"{name} is within the limits: remove it"


@pytest.mark.parametrize("debt, index, limit", [(DEBT_LONG_FUNCTIONS, 0, MAX_FUNCTION_LINES),
                                                (DEBT_MANY_PARAMETERS, 1, MAX_PARAMETERS)],
                         ids=["lines", "parameters"])
def test_the_function_debt_only_shrinks(debt, index, limit):
    sizes = all_functions()
    grew = {n: (sizes[n][index], was) for n, was in debt.items() if n in sizes and sizes[n][index] > was}
    paid = sorted(n for n in debt if n not in sizes or sizes[n][index] <= limit)
    assert not grew, f"functions of the debt list grew (now, when listed): {grew}"
    assert not paid, f"within the limit now (or gone): remove them from the debt list: {paid}"


def test_the_other_debt_only_shrinks():
    graph = import_graph(module_level=False)
    paid = [e for e in DEBT_UPWARD_IMPORTS if e not in _upward(False)]
    paid += [e for e in DEBT_CYCLE_EDGES if e[1] not in graph.get(e[0], ())]
    paid += [e for e in DEBT_PRIVATE_NAMES if e not in private_imports()]
    paid += [e for e in DEBT_PRIVATE_MODULES if e not in private_module_misuse()]
    assert not paid, f"no longer found: remove them from the debt lists: {paid}"
