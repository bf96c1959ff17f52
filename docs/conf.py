"""Sphinx configuration of the hddbench documentation (``make docs``).

Sphinx rather than MkDocs: hddbench's docstrings are numpydoc, which Sphinx reads natively
(numpydoc), autodoc imports the code so the API reference follows every move of a module,
the CLI reference is read off Typer's command objects by a small generator of ours
(Typer now vendors click, which sphinx-click does not recognise), and
``-W --keep-going -n`` turns every broken cross-reference (Markdown link, ``{doc}``, ``:func:``
in a docstring) into an error.  Pages are Markdown (myst-parser).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))  # this tree's hddbench, not another install's

import hddbench  # noqa: E402

project = "hddbench"
author = "hddbench developers"
copyright = "hddbench developers"  # noqa: A001 (Sphinx's name)
release = version = hddbench.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "hddbench_docs",  # docs/_ext: config and CLI references, robust py cross-references
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# ------------------------------------------------------------------ Markdown (myst-parser)
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3  # [text](page.md#a-heading) is checked like any other link

# ------------------------------------------------------------------ API reference
autosummary_generate = True
autosummary_imported_members = False
autodoc_typehints = "none"  # numpydoc sections carry the types, with units
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()
templates_path = ["_templates"]  # autosummary: one automodule page per module, no stub tables

# ------------------------------------------------------------------ links
nitpicky = True
# Names outside hddbench: there is no network at build time (no intersphinx), so a reference to
# numpy, scipy, python-control or the standard library cannot resolve and is not an error.
# Every reference to hddbench itself must resolve.
nitpick_ignore_regex = [
    (r"py:.*", r"(?!hddbench)[A-Za-z_][\w.]*"),
]
# "more than one target found" for a short name: it still links, to the closest match
suppress_warnings = ["ref.python"]
linkcheck_ignore = [r"https?://.*"]  # CI has no network: `make docs` checks internal links only

# ------------------------------------------------------------------ HTML
html_theme = "alabaster"
html_theme_options = {
    "description": "HDD servo benchmark runner",
    "fixed_sidebar": True,
    "page_width": "1240px",
    "sidebar_width": "260px",
}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}
html_static_path: list[str] = []
html_show_sourcelink = False
smartquotes = False  # "--no-report" in help texts stays two hyphens
