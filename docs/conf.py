"""Sphinx configuration of the biped-balance documentation site.

Build: ``sphinx-build -W --keep-going -b html docs docs/_build/html`` (warnings are errors).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import biped_balance  # noqa: E402

project = "biped-balance"
author = "the biped-balance authors"
copyright = "the biped-balance authors, MIT licence"
release = version = biped_balance.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc_once",  # numpydoc, its template compiled once (docs/_ext/numpydoc_once.py)
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "public_docstrings",
    "resolve_names",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "gallery", "**/*.ipynb", "**/*.py.md5", "**/*.zip", "**/*.json"]
templates_path = ["_templates"]
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# Dangling references are errors.  The site has no network (no intersphinx), so references to
# the standard library and third-party packages cannot resolve; references inside biped_balance must.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(?!biped_balance\.).*\..*"),  # dotted names outside the package (numpy.ndarray, ...)
    (r"py:.*", r"(int|float|str|bool|bytes|complex|object|None|type|tuple|list|dict|set|frozenset)"),
    (r"py:.*", r"(Any|Literal|Callable|Iterable|Iterator|Sequence|Mapping|Self|TypeAlias|ClassVar|Final)"),
    (r"py:.*", r"(Path|NDArray|ArrayLike|Figure|Axes|IntEnum|Enum|Exception|ValueError|TypeError|RuntimeError)"),
]

autosummary_generate = True
autosummary_ignore_module_all = True  # a re-export is documented at its home
autosummary_imported_members = False
autodoc_default_options = {"show-inheritance": True}
autodoc_typehints = "signature"
autodoc_member_order = "bysource"

numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_class_members_toctree = False

html_theme = "pydata_sphinx_theme"
html_title = f"biped-balance {version}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path: list[str] = []

# The executed gallery: every how-to and every figure of the site is a script run during the build.
sphinx_gallery_conf = {
    "examples_dirs": ["gallery"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/(plot|howto)_",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "show_memory": False,
    "min_reported_time": 1,
}
os.environ.setdefault("BIPED_BALANCE_DOCS", "1")
