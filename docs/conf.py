"""Sphinx configuration of the symdyn documentation site.

Build from the repository root, warnings as errors::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

Pages are MyST markdown (myst-nb). The API reference is autosummary + autodoc + numpydoc; its
stubs are generated at build time into docs/api/generated/ (git-ignored). The CLI reference is
sphinx-click. The notebooks/*.py jupytext sources are copied at build time into
docs/notebooks/generated/ (git-ignored) and executed by myst-nb, so their figures appear; pass
``-D nb_execution_mode=off`` for a fast build without running them. The local extension
docs/_ext/symdyn_docs.py does the copying and the checks. Nothing is fetched from the network
at build time (no intersphinx).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))  # the symdyn of this checkout, installed or not

# Notebook figures: the kernel inherits this environment; MPLBACKEND=Agg (as the test suite
# sets it) would run the notebooks without showing a single figure.
os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"

import symdyn  # noqa: E402

project = "symdyn"
author = "symdyn developers"
copyright = "symdyn developers"
release = symdyn.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax served from the site itself: pages read offline
    "numpydoc",
    "sphinx_click",
    "myst_nb",
    "symdyn_docs",
]

root_doc = "index"
# Every .py file under docs/ is read as a py:percent notebook (nb_custom_formats below): only
# the copies in notebooks/generated/ are meant to be, hence conf.py and _ext/ are excluded.
exclude_patterns = ["_build", "_ext", "_templates", "conf.py", "**/.ipynb_checkpoints"]
templates_path = ["_templates"]
html_static_path = ["_static"]

# -- HTML (furo) -------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"symdyn {release}"
html_css_files = ["symdyn.css"]
html_show_sourcelink = False
html_theme_options = {"navigation_with_keys": True}

# -- API reference: autosummary stubs, autodoc, numpydoc ---------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autosummary_ignore_module_all = False  # a stage module's page lists its __all__
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
python_maximum_signature_line_length = 88
add_module_names = False
numpydoc_show_class_members = False  # the class template lists the members itself
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()  # style is checked by tests/project, not here
numpydoc_xref_param_type = False

# -- MyST pages and notebooks ------------------------------------------------------------------
myst_enable_extensions = ["amsmath", "colon_fence", "deflist", "dollarmath", "fieldlist"]
myst_heading_anchors = 3
nb_custom_formats = {".py": "symdyn_docs.read_py_percent"}
nb_execution_mode = "auto"  # the sources carry no outputs: each is run when it is (re)read
nb_execution_timeout = 600  # seconds per cell; each notebook takes well under a minute
nb_execution_raise_on_error = True
nb_execution_in_temp = True  # files a notebook writes land in a temporary folder
nb_merge_streams = True

# "--help" and "--t-final" stay two hyphens (no en dashes); quotes and ellipses still curl.
smartquotes_action = "qe"
