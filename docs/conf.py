"""Sphinx configuration of the hydrocomp documentation.

Built by ``sphinx-build -W --keep-going -b html docs docs/_build/html`` (in `.ci/run`). The
tutorial in ``docs/tutorial`` is a sphinx-gallery: its scripts run at every build, so every
figure and every printed number on those pages comes from the code as it is. Pages are MyST
Markdown; the API reference comes from the docstrings (Google style, read by napoleon, with
the Markdown they are written in turned into reStructuredText by ``_ext/hydrocomp_docs.py``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))
# Figures drawn in the build are never shown on a screen.
os.environ.setdefault("MPLBACKEND", "Agg")

import hydrocomp  # noqa: E402

project = "hydrocomp"
author = "the hydrocomp developers"
copyright = "the hydrocomp developers, MIT licence"  # noqa: A001 - Sphinx's name
release = hydrocomp.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
    "myst_parser",
    "hydrocomp_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# `name` in reStructuredText (the tutorial's text) is code, as in the Markdown pages.
default_role = "literal"
exclude_patterns = [
    "_build", "Thumbs.db", ".DS_Store",
    # The gallery's sources; their executed pages are under generated/.
    "tutorial/*.py", "tutorial/GALLERY_HEADER.rst",
    # benchmarks/engine.py writes this table; develop/performance.md includes it.
    "performance.md",
    # Reports of whole-cycle optimal-cycle runs (optimal_cycle_report); the optimal-control
    # guide includes them.
    "records/*.md",
]



myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# -- API reference
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# Types beside the arguments a docstring describes, not a second list of every argument.
autodoc_typehints_description_target = "documented"
autodoc_typehints_format = "short"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_mock_imports: list[str] = []
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True
# Attributes as fields of their class: dataclass fields are also members, and two
# descriptions of one attribute would be a duplicate.
napoleon_use_ivar = True
# Type hints name CasADi, NumPy and pandas types that have no pages here (no intersphinx:
# the build reaches no network).
nitpicky = False
# A field name in a docstring ("x", "states") is looked up as a Python object and may match
# attributes of several classes; the text is right either way.
suppress_warnings = ["ref.python"]

# -- the executed tutorial
sphinx_gallery_conf = {
    "examples_dirs": ["tutorial"],
    "gallery_dirs": ["generated/tutorial"],
    "filename_pattern": r".*\.py",  # every script runs
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "download_all_examples": False,
    "show_signature": False,
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "remove_config_comments": True,
    "write_computation_times": False,
    "capture_repr": ("_repr_html_", "__repr__"),
    "min_reported_time": 0,
}

# -- HTML
html_theme = "furo"
html_title = f"hydrocomp {release}"
html_static_path: list[str] = []
html_show_sourcelink = False
