"""The Sphinx site builds with warnings as errors, so that a broken
docstring or a Markdown construct the converter mangles fails CI; every
guide page (docs/topics/*.md) is in the site's navigation; and the
Markdown-to-page converter (docs/readme_pages.py) keeps what it converts."""

from __future__ import annotations

import re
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


def test02_every_guide_topic_is_a_page_in_the_navigation(site):
    _, html = site
    topics = sorted((DOCS / "topics").glob("*.md"))
    assert len(topics) >= 10
    index = (html / "guide" / "index.html").read_text(encoding="utf-8")
    for topic in topics:
        assert (html / "guide" / f"{topic.stem}.html").is_file(), topic.name
        assert f'href="{topic.stem}.html"' in index, topic.name  # in the guide's toctree
    assert (html / "guide" / "overview.html").is_file()  # the README


def test02b_readme_links_into_the_guide(site):
    """The README's guide links name real topics, and the site turns them into page links."""
    _, html = site
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    linked = set(re.findall(r"\]\(docs/topics/([\w-]+)\.md\)", readme))
    assert len(linked) >= 10
    assert all((DOCS / "topics" / f"{name}.md").is_file() for name in linked), linked
    overview = (html / "guide" / "overview.html").read_text(encoding="utf-8")
    for name in linked:
        assert f'href="{name}.html"' in overview, name


def test02c_benchmark_tables_are_on_the_benchmarks_page(site):
    _, html = site
    page = (html / "guide" / "benchmarks.html").read_text(encoding="utf-8")
    tables = sorted((DOCS / "benchmarks").glob("*.md"))
    assert tables
    for table in tables:
        command = re.search(r"Produced by `([^`]+)`", table.read_text(encoding="utf-8"))[1]
        assert command.split()[1] in page, table.name  # the script's path, under the table's heading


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
        rst = self.convert("the table *lights* and 2 * 3 * 4, a*b*c")
        assert r"\ *lights*\ " in rst and r"2 \* 3 \* 4" in rst and r"a\*b\*c" in rst

    def test02_blocks(self):
        rst = self.convert("## T\n\npara\n\n    $ cmd --x\n\n- one\ncontinued\n- two\n\n"
                           "| a | b |\n|---|---|\n| `1` | 2 |\n\n```python\nprint(1)\n```\n"
                           "text\n![alt](docs/gallery/x.png)\n")
        assert ".. code-block:: text\n\n   $ cmd --x" in rst
        assert "- one\n  continued\n- two" in rst
        assert ".. list-table::" in rst and "   * - \\ ``1``\n" in rst
        assert ".. code-block:: python\n\n   print(1)" in rst
        assert "text\n\n.. image:: ../gallery/x.png\n   :alt: alt" in rst

    def test04_topic_links_comments_and_headings(self, monkeypatch):
        monkeypatch.setattr(readme_pages, "TOPICS", {"fitting"})
        rst = self.convert("see [fitting](fitting.md), [the fit](docs/topics/fitting.md) and [x](other.md);"
                           " 1.08<!--figure:halftone--> ms")
        assert rst.count(r":doc:`fitting </guide/fitting>`") == 1 and ":doc:`the fit </guide/fitting>`" in rst
        assert "other (other.md)" not in rst and "x (other.md)" in rst
        assert "figure" not in rst and "1.08 ms" in rst
        demoted = readme_pages.demote("# T\n\n```\n# code\n```\n## S\n")
        assert demoted.startswith("## T\n") and "\n# code\n" in demoted and "\n### S" in demoted
        rst = self.convert(demoted)
        assert rst.startswith("=" * 4 + "\nT\n" + "=" * 4) and "S\n----" in rst

    def test05_benchmark_tables(self, tmp_path):
        (tmp_path / "b.md").write_text("Produced by `python benchmarks/b.py`.\n\n| a |\n|---|\n| 1 |\n")
        (tmp_path / "a.md").write_text("Produced by `python benchmarks/a.py`.\n")
        text = readme_pages.benchmark_tables(tmp_path)
        assert text.index("## `a`") < text.index("## `b`") and "| 1 |" in text

    def test06_topic_order(self, tmp_path):
        for name in ("zeta", "fitting", "alpha", "plugins"):
            (tmp_path / f"{name}.md").write_text(f"# {name}\n")
        assert readme_pages.topic_names(tmp_path) == ["plugins", "fitting", "alpha", "zeta"]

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
    for name in ("pbrmodels.validation.runner", "pbrmodels.rendering.convergence", "pbrmodels.fits.image_space",
                 "pbrmodels.plugins.bsdfs.merl", "pbrmodels.measured"):
        assert f'id="module-{name}"' in text, name
