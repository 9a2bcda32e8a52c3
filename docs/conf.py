"""Sphinx configuration of the netlqr-theory documentation: the markdown pages of docs/ (MyST) and
an API reference built from the docstrings (autodoc, autosummary, numpydoc).

Build (warnings are errors, as in CI)::

    pip install ".[docs]"
    python -m sphinx -W --keep-going -b html docs docs/_build/html
"""
from __future__ import annotations

import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, ROOT)          # the checkout's packages, also when not installed

import netlqr_theory  # noqa: E402

project = "netlqr-theory"
author = "the netlqr-theory contributors"
copyright = "the netlqr-theory contributors"
release = netlqr_theory.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_notation", "Thumbs.db", ".DS_Store"]

# --- MyST: the existing markdown pages as they are
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3

# --- the API reference: one page per module, generated at build time (api_pages below)
#: The packages documented, and the modules left out: entry points (importing them runs a command).
API_PACKAGES = ("netlqr_theory", "proofs_check")
API_SKIP = ("__main__",)
# a module's page documents what the module defines; names it re-exports are documented where defined
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False,
                           "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"           # numpydoc's Parameters sections carry the types
autodoc_mock_imports: list[str] = []
numpydoc_show_class_members = False  # autodoc lists the members; numpydoc's tables would repeat them
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# generated reports quote truncated JSON evidence ("... (truncated; ...)"), not valid JSON by design
suppress_warnings = ["misc.highlighting_failure"]

html_theme = "alabaster"
html_title = f"netlqr-theory {release}"
html_static_path: list[str] = []


def api_pages(app) -> None:
    """Write ``api/_generated/<module>.rst`` for every module of :data:`API_PACKAGES`: the module's
    docstring and members (autodoc) and a table of contents of its submodules."""
    import pkgutil

    out = os.path.join(app.srcdir, "api", "_generated")
    os.makedirs(out, exist_ok=True)
    tree: dict[str, list[str]] = {}
    for name in API_PACKAGES:
        pkg = __import__(name)
        tree[name] = []
        for info in pkgutil.walk_packages(pkg.__path__, name + "."):
            if info.name.rpartition(".")[2] in API_SKIP:
                continue
            tree.setdefault(info.name, [])
            tree[info.name.rpartition(".")[0]].append(info.name)
    for mod, children in tree.items():
        lines = [mod.replace("_", "\\_"), "=" * (len(mod) + mod.count("_")), "", f".. automodule:: {mod}", ""]
        if children:
            lines += [".. toctree::", "   :maxdepth: 1", "", *(f"   {c}" for c in sorted(children)), ""]
        text = "\n".join(lines)
        path = os.path.join(out, mod + ".rst")
        if not os.path.exists(path) or open(path, encoding="utf-8").read() != text:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)


def setup(app) -> dict:
    app.connect("builder-inited", api_pages)
    return {"parallel_read_safe": True}
