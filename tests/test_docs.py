"""The Sphinx site builds with warnings as errors, so that a broken
docstring or a README construct the converter mangles fails CI; and the
README-to-page converter (docs/readme_pages.py) keeps what it converts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS))

import docstring_bars  # noqa: E402
import readme_pages  # noqa: E402


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("docs")
    run = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q",
                          "-d", str(out / "doctrees"), str(DOCS), str(out / "html")],
                         capture_output=True, text=True, cwd=ROOT)
    return run, out / "html"


def test01_builds_without_warnings(site):
    run, _ = site
    assert run.returncode == 0, run.stderr[-4000:]
    assert "WARNING" not in run.stderr and "ERROR" not in run.stderr, run.stderr[-4000:]


def test02_every_readme_section_is_a_page(site):
    _, html = site
    _, parts = readme_pages.sections((ROOT / "README.md").read_text(encoding="utf-8"))
    assert len(parts) >= 10
    for title, _ in parts:
        page = html / "guide" / f"{readme_pages.slug(title)}.html"
        assert page.is_file(), title


def test03_api_pages_document_the_public_api(site):
    import pbrmodels

    _, html = site
    text = "".join(p.read_text(encoding="utf-8") for p in (html / "api").glob("*.html"))
    for name in ("register", "fit", "fit_references", "material_preview", "render_scene", "delta_E_2000",
                 "read_exr", "write_exr", "sample_reference", "DirectionSet"):
        value = getattr(pbrmodels, name)
        assert f'id="{value.__module__}.{value.__qualname__}"' in text, name
    assert 'id="pbrmodels.halftone.halftone"' in text


def test04_readme_images_are_copied(site):
    _, html = site
    images = {p.name for p in (html / "_images").iterdir()}
    assert {"previews.png", "n_vs_alpha.png"} <= images


class TestConverter:
    def convert(self, markdown):
        return readme_pages.convert(markdown, DOCS / "guide", ROOT)

    def test01_inline_markup(self):
        rst = self.convert("a `code`'s **bold\nacross lines** and x_y * z | w [site](https://x.org)")
        assert r"\ ``code``\ 's" in rst and r"\ **bold" in rst and "across lines**" in rst
        assert r"x\_y \* z \| w" in rst and r"`site <https://x.org>`__" in rst
        # no escaped space before a line break: it would join the two lines' words
        assert "\\ \n" not in self.convert("see `a`\nand `b`")

    def test02_blocks(self):
        rst = self.convert("## T\n\npara\n\n    $ cmd --x\n\n- one\ncontinued\n- two\n\n"
                           "| a | b |\n|---|---|\n| `1` | 2 |\n\n```python\nprint(1)\n```\n"
                           "text\n![alt](docs/gallery/x.png)\n")
        assert ".. code-block:: text\n\n   $ cmd --x" in rst
        assert "- one\n  continued\n- two" in rst
        assert ".. list-table::" in rst and "   * - \\ ``1``\n" in rst
        assert ".. code-block:: python\n\n   print(1)" in rst
        assert "text\n\n.. image:: ../gallery/x.png\n   :alt: alt" in rst

    def test03_sections_skip_fenced_headings(self):
        intro, parts = readme_pages.sections("# P\nintro\n## A\n```\n## not\n```\n## B\n")
        assert intro.strip().endswith("intro") and [t for t, _ in parts] == ["A", "B"]


def test05_bars_are_escaped_in_prose_only():
    lines = ["max |Δ| and |a − b| ≤ 3 |FD|", "code ``|x|``", "Example::", "", "    |x| literal", "back |y|",
             ">>> abs(|z|)", "| line block", "x | y | z"]
    assert docstring_bars.escape_bars(lines) == [
        r"max \|Δ\| and \|a − b\| ≤ 3 \|FD\|", "code ``|x|``", "Example::", "", "    |x| literal",
        r"back \|y\|", ">>> abs(|z|)", "| line block", "x | y | z"]


def test06_every_library_module_has_a_page(site):
    """Modules no hand-written page lists land on api/more.html, so none is left out."""
    _, html = site
    text = "".join(p.read_text(encoding="utf-8") for p in (html / "api").glob("*.html"))
    for name in ("pbrmodels.validation.runner", "pbrmodels.convergence", "pbrmodels.fits.image_space",
                 "pbrmodels.plugins.bsdfs.merl", "pbrmodels.measured"):
        assert f'id="module-{name}"' in text, name
