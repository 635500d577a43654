"""Sphinx configuration of the mbcdr-pin documentation (``make docs``).

The pages are MyST Markdown, the tutorials MyST Markdown notebooks executed at every
build, the API reference comes from the docstrings (autodoc + napoleon, Google style),
and the command-line and cable-file references and the controller and scenario tables
are generated from the code at build time (``docs/_ext/mbcdr_docs.py``). Equations are
rendered by a MathJax copied into the built site (sphinx-mathjax-offline), so the pages
need no network.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))           # the package of this checkout, not an installed one
sys.path.insert(0, str(DOCS / "_ext"))

import mbcdr_pin  # noqa: E402

project = "mbcdr-pin"
author = "the mbcdr-pin authors"
copyright = "the mbcdr-pin authors"
release = version = mbcdr_pin.__version__

extensions = [
    "myst_nb",                      # MyST Markdown pages and notebooks (includes myst_parser)
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",       # MathJax served from _static/, no CDN
    "sphinx_rtd_theme",
    "mbcdr_docs",                   # generated references and tables (docs/_ext)
]

source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}
# _generated/ and tables/ are included into pages, not pages of their own
exclude_patterns = ["_build", "_generated", "tables", "Thumbs.db", ".DS_Store",
                    "**/.ipynb_checkpoints"]
root_doc = "index"

myst_enable_extensions = ["colon_fence", "deflist", "dollarmath", "amsmath"]
myst_heading_anchors = 3

# The tutorials run at every build; an error in a cell fails the build.
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 600
nb_execution_in_temp = False    # cells run in the notebook's folder; paths are relative to it
nb_merge_streams = True

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_preserve_defaults = True
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_use_ivar = True          # "Attributes:" as fields, not a second attribute entry

html_theme = "sphinx_rtd_theme"
html_title = f"mbcdr-pin {release}"
html_static_path: list[str] = []
html_show_sourcelink = False

nitpicky = False
smartquotes = False               # "--out" stays two hyphens, as typed on the command line
suppress_warnings = ["myst.header"]
