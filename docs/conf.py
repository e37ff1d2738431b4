"""Sphinx configuration: the API reference from the numpydoc docstrings,
and the guide's Markdown pages (``docs/topics/*.md``, the README and the
benchmark tables of ``docs/benchmarks/``) as the user guide (``readme_pages``).

Build with ``./dev docs`` (into ``docs/_build``); the test suite builds it
with warnings as errors (``tests/test_docs.py``).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import pbrmodels  # noqa: E402

project = "pbrmodels"
author = "the pbrmodels authors"
copyright = "the pbrmodels authors"  # noqa: A001
release = version = pbrmodels.__version__

extensions = ["sphinx.ext.autodoc", "numpydoc", "readme_pages", "docstring_bars"]
exclude_patterns = ["_build", "gallery", "make_gallery.py", "topics", "benchmarks", "**/.*"]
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
# docs/topics/*.md become guide/*.rst and the README guide/overview.rst; these files become whole pages.
markdown_pages = {"examples": "examples/README.md"}


# -- modules no API page lists yet: api/more.rst (generated, git-ignored) -------
ROOT = HERE.parent
#: source folder → import prefix (pyproject's package-dir)
PACKAGES = {"pbrmodels": "pbrmodels", "fits": "pbrmodels.fits", "plugins": "pbrmodels.plugins"}


def library_modules() -> list[str]:
    """Every public library module (the CLI's ``commands`` are thin wrappers, left out)."""
    names = []
    for folder, prefix in PACKAGES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            if "commands" in parts or any(p.startswith("_") for p in parts) or "__pycache__" in path.parts:
                continue
            names.append(".".join((prefix, *parts)))
    return names


def write_more_page(app) -> None:
    pages = [p for p in (HERE / "api").glob("*.rst") if p.name != "more.rst"]
    listed = set(re.findall(r"automodule:: (\S+)", "".join(p.read_text(encoding="utf-8") for p in pages)))
    missing = [m for m in library_modules() if m not in listed]
    lines = ["Other modules", "=============", ""]
    if not missing:
        lines.append("Every library module is documented on one of the other pages.")
    for name in missing:
        title = f"``{name}``"
        lines += [title, "-" * len(title), "", f".. automodule:: {name}", "   :members:", ""]
    text = "\n".join(lines) + "\n"
    target = HERE / "api" / "more.rst"
    if not target.is_file() or target.read_text(encoding="utf-8") != text:
        target.write_text(text, encoding="utf-8")


def setup(app):
    app.connect("builder-inited", write_more_page)
