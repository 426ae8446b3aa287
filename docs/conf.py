"""Sphinx configuration of the jointdyn documentation.

Build (from the repository root, after ``pip install '.[docs]'``)::

    sphinx-build -W --keep-going -b html docs docs/_build/html

``-D plot_gallery=0`` skips running the gallery (a quick look at the text).
"""

from __future__ import annotations

import os
from pathlib import Path

import jointdyn

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

project = "jointdyn"
author = "the jointdyn developers"
copyright = "the jointdyn developers"
release = jointdyn.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "gallery", "**.ipynb_checkpoints"]
root_doc = "index"

# -- API reference ------------------------------------------------------------
autosummary_generate = True
autosummary_ignore_module_all = True  # each object is documented once, in the module that defines it
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # the numpydoc sections give types with units
numpydoc_show_class_members = False  # members are listed by the class template
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# -- gallery --------------------------------------------------------------------
# Every example runs at build time; a failing example fails the build.
os.environ.setdefault("OMP_NUM_THREADS", "1")  # faster eigen-solves on a small machine (README)
sphinx_gallery_conf = {
    "examples_dirs": ["gallery"],
    "gallery_dirs": ["tutorials"],
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"/_",
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": False,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "show_memory": False,
    "min_reported_time": 0,
}

# -- HTML -------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"jointdyn {release}"
html_show_sourcelink = False
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
