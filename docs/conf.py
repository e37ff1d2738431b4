"""Sphinx configuration: the API reference from the numpydoc docstrings,
and the README's sections as the user guide (``readme_pages``).

Build with ``./dev docs`` (into ``docs/_build``); the test suite builds it
with warnings as errors (``tests/test_docs.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import pbrmodels  # noqa: E402

project = "pbrmodels"
author = "the pbrmodels authors"
copyright = "the pbrmodels authors"  # noqa: A001
release = version = pbrmodels.__version__

extensions = ["sphinx.ext.autodoc", "numpydoc", "readme_pages"]
exclude_patterns = ["_build", "gallery", "make_gallery.py", "**/.*"]
root_doc = "index"
html_theme = "alabaster"
html_title = f"pbrmodels {release}"
html_static_path: list[str] = []

# -- autodoc / numpydoc --------------------------------------------------------
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the numpydoc Parameters sections say it in words
autodoc_default_options: dict = {}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# Plugin modules import Mitsuba; a variant makes its types resolvable.
import mitsuba as mi  # noqa: E402

if mi.variant() is None:
    mi.set_variant("scalar_rgb")

# -- pages from Markdown files (docs/readme_pages.py) ---------------------------
# The README's sections become guide/*.rst; these files become whole pages.
markdown_pages = {"examples": "examples/README.md"}
