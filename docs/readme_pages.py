"""The guide's Markdown pages as pages of the Sphinx site (a local extension).

The guide is written in Markdown, one page per topic, in ``docs/topics/``
(readable on GitHub as they are). When the build starts this extension
writes each as ``guide/<topic>.rst`` (into the source folder, like
``autosummary`` does, and git-ignored), the guide's index with a toctree of
every topic (so a new ``docs/topics/*.md`` is in the navigation without an
edit), and the README as ``guide/overview.rst``. It converts the Markdown
the pages use: headings, paragraphs, ``-`` and numbered lists, fenced and
indented code blocks, pipe tables, images, links, ``code``, *emphasis* and
**bold**. Everything else is escaped as plain text, so a page edit cannot break the
build.

- Image paths are relative to the Markdown file (``docs/gallery/x.png`` in
  the README, ``../../data/fits/y.png`` in a topic) and are rewritten
  relative to the generated page.
- A link to a topic (``[fitting](fitting.md)``,
  ``[fitting](docs/topics/fitting.md)``) becomes a link to its page.
- HTML comments are dropped: ``<!--figure:NAME-->`` after a figure names the
  benchmark table it comes from (``tests/test_figures.py`` checks it), and a
  line ``<!-- benchmark-tables -->`` is replaced by every table of
  ``docs/benchmarks/*.md``, each under its name.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

GUIDE = "guide"
#: The topics first in the guide's table of contents, in this order; every other
#: ``docs/topics/*.md`` follows in alphabetical order.
ORDER = ["plugins", "rendering", "distributed", "fitting", "validate", "lights", "transparency",
         "halftoning", "bad-input", "benchmarks", "architecture"]
BENCHMARK_TABLES = "<!-- benchmark-tables -->"
#: Topic page names, set by :func:`write_guide`: links to ``NAME.md`` become links to their page.
TOPICS: set[str] = set()

_INLINE = re.compile(r"(?P<code>`[^`]+`)|(?P<link>!?\[(?P<text>[^\]]+)\]\((?P<url>[^)\s]+)\))"
                     r"|(?P<bold>\*\*(?P<strong>.+?)\*\*)"
                     r"|(?<![\w*\\])\*(?P<em>[^*\s](?:[^*]*[^*\s])?)\*(?![\w*])", re.DOTALL)
_SPECIAL = re.compile(r"([\\*`_|])")
_IMAGE = re.compile(r"^!\[(?P<alt>[^\]]*)\]\((?P<path>[^)\s]+)\)\s*$")
_ITEM = re.compile(r"^(?P<indent> *)(?P<marker>[-*+]|\d+[.)]) (?P<text>.*)$")
_FENCE = re.compile(r"^\s*```\s*(?P<lang>[\w+-]*)\s*$")
_HEADING = re.compile(r"^(?P<level>#{1,6})\s+(?P<title>.*?)\s*#*\s*$")
_COMMENT = re.compile(r"<!--.*?-->", re.DOTALL)
_TOPIC_LINK = re.compile(r"^(?:\./)?(?:docs/topics/)?(?P<name>[\w-]+)\.md$")


# ---------------------------------------------------------------- inline markup

def escape(text: str) -> str:
    """Plain text with every reStructuredText inline-markup character escaped."""
    return _SPECIAL.sub(r"\\\1", text)


def inline(text: str) -> str:
    """Markdown inline markup → reStructuredText. Code spans, links and bold
    are wrapped in escaped spaces (``\\ ``) so they may touch any character."""
    out, pos = [], 0
    for match in _INLINE.finditer(text):
        out.append(escape(text[pos:match.start()]))
        if match["code"]:
            code = match["code"][1:-1].strip()
            out.append(rf"\ ``{code}``\ " if code and "``" not in code else escape(match["code"]))
        elif match["link"]:
            label = escape(match["text"].replace("`", ""))
            url = match["url"]
            if match["link"].startswith("!"):  # an image inside a paragraph: its alt text
                out.append(label)
                pos = match.end()
                continue
            topic = _TOPIC_LINK.match(url)
            if topic and topic["name"] in TOPICS:
                out.append(rf"\ :doc:`{label.replace(chr(92), '')} </{GUIDE}/{topic['name']}>`\ ")
            elif re.match(r"[a-z]+://", url):
                out.append(rf"\ `{label} <{url}>`__\ ")
            else:
                out.append(f"{label} ({escape(url)})")
        elif match["em"]:
            out.append(rf"\ *{escape(match['em'].replace('`', ''))}*\ ")
        else:
            strong = escape(match["strong"].replace("`", "")).strip()
            out.append(rf"\ **{strong}**\ " if strong else "")
        pos = match.end()
    out.append(escape(text[pos:]))
    # An escaped space at a line's end would escape the line break (docutils
    # strips the trailing space): the break separates the words already.
    return re.sub(r"(?<!\\)\\ (?=\n|$)", "", "".join(out))


# ---------------------------------------------------------------- blocks

def _table(rows: list[str]) -> list[str]:
    def cells(line: str) -> list[str]:
        line = line.strip().strip("|")
        parts, current, in_code = [], "", False
        for ch in line:
            if ch == "`":
                in_code = not in_code
            if ch == "|" and not in_code:
                parts.append(current)
                current = ""
            else:
                current += ch
        return [p.strip() for p in parts + [current]]

    body = [cells(r) for r in rows if not re.match(r"^\s*\|?\s*:?-{2,}", r)]
    width = max(len(r) for r in body)
    out = [".. list-table::", "   :header-rows: 1", ""]
    for row in body:
        row = row + [""] * (width - len(row))
        for i, cell in enumerate(row):
            text = inline(cell)
            out.append(("   * - " if i == 0 else "     - ") + text if text else ("   * -" if i == 0 else "     -"))
    return out + [""]


def _image(alt: str, path: str, page_dir: Path, root: Path) -> list[str]:
    target = os.path.relpath(root / path, page_dir) if not re.match(r"[a-z]+://", path) else path
    out = [f".. image:: {Path(target).as_posix()}"]
    if alt:
        out.append(f"   :alt: {alt}")
    return out + [""]


def convert(markdown: str, page_dir: Path, root: Path) -> str:
    """Markdown (image paths relative to ``root``) as reStructuredText for a page in ``page_dir``."""
    lines = _COMMENT.sub("", markdown).splitlines()
    out: list[str] = []
    i = 0
    paragraph: list[str] = []
    underline = {1: "=", 2: "=", 3: "-", 4: "~", 5: "^", 6: '"'}

    def flush():
        if paragraph:
            out.extend(inline("\n".join(paragraph)).splitlines())
            out.append("")
            paragraph.clear()

    while i < len(lines):
        line = lines[i]
        fence = _FENCE.match(line)
        heading = _HEADING.match(line)
        if fence:                                          # ``` fenced code
            flush()
            lang = {"python": "python", "py": "python", "bash": "bash", "sh": "bash",
                    "console": "bash"}.get(fence["lang"].lower(), "text")
            out += [f".. code-block:: {lang}", ""]
            i += 1
            while i < len(lines) and not _FENCE.match(lines[i]):
                out.append("   " + lines[i] if lines[i].strip() else "")
                i += 1
            out.append("")
            i += 1
            continue
        if heading:                                        # # headings
            flush()
            title = inline(heading["title"]).strip()
            level = len(heading["level"])
            bar = underline[level] * (2 * len(title) + 2)
            out += ([bar, title, bar] if level <= 2 else [title, bar]) + [""]
            i += 1
            continue
        if not line.strip():
            flush()
            i += 1
            continue
        if line.lstrip().startswith("<!--"):                # HTML comments
            while i < len(lines) and "-->" not in lines[i]:
                i += 1
            i += 1
            continue
        if line.startswith("    ") and not paragraph:      # indented code
            block = []
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                block.append(lines[i][4:])
                i += 1
            while block and not block[-1].strip():
                block.pop()
            out += [".. code-block:: text", ""] + ["   " + b if b.strip() else "" for b in block] + [""]
            continue
        image = _IMAGE.match(line.strip())
        if image:                                          # ![alt](path) on its own line
            flush()
            out += _image(image["alt"], image["path"], page_dir, root)
            i += 1
            continue
        if line.lstrip().startswith("|") and not paragraph:  # pipe table
            rows = []
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                rows.append(lines[i])
                i += 1
            out += _table(rows)
            continue
        item = _ITEM.match(line)
        if item and not paragraph:                         # lists
            while i < len(lines) and lines[i].strip():
                item = _ITEM.match(lines[i])
                if not item:
                    break
                marker = "-" if item["marker"] in "-*+" else "#."
                text = [item["text"]]
                i += 1
                while i < len(lines) and lines[i].strip() and not _ITEM.match(lines[i]) \
                        and not _FENCE.match(lines[i]):
                    text.append(lines[i].strip())
                    i += 1
                pad = " " * (len(marker) + 1)
                converted = inline("\n".join(text)).splitlines()
                out.append(f"{marker} {converted[0]}")
                out += [pad + c for c in converted[1:]]
            out.append("")
            continue
        paragraph.append(line.strip())
        i += 1
    flush()
    return "\n".join(out).rstrip() + "\n"


# ---------------------------------------------------------------- pages

def slug(title: str) -> str:
    """A file name for a section title: ``Fitting: `pbrmodels fit`…`` → ``fitting-pbrmodels-fit…``."""
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")[:60] or "section"


def sections(readme: str) -> tuple[str, list[tuple[str, str]]]:
    """(the text before the first ``##``, [(title, section Markdown), ...]),
    skipping ``##`` lines inside fenced code."""
    intro, found, current, fenced = [], [], None, False
    for line in readme.splitlines():
        if _FENCE.match(line):
            fenced = not fenced
        if not fenced and line.startswith("## "):
            current = [line]
            found.append((line[3:].strip(), current))
        elif current is None:
            intro.append(line)
        else:
            current.append(line)
    return "\n".join(intro), [(title, "\n".join(body)) for title, body in found]


def demote(markdown: str) -> str:
    """Every heading one level down, outside fenced code (``#`` → ``##``): the page title is
    then the only ``##`` heading, which :func:`convert` over- and underlines, and the
    sections are ``###``, underlined only."""
    out, fenced = [], False
    for line in markdown.splitlines():
        if _FENCE.match(line):
            fenced = not fenced
        out.append("#" + line if not fenced and _HEADING.match(line) else line)
    return "\n".join(out) + "\n"


def title(markdown: str) -> str:
    """The page's ``#`` heading (its first heading)."""
    for line in markdown.splitlines():
        heading = _HEADING.match(line)
        if heading:
            return heading["title"]
    return ""


def benchmark_tables(folder: Path) -> str:
    """Every ``folder/*.md`` table, each under a ``##`` heading of its name, as Markdown."""
    parts = []
    for table in sorted(folder.glob("*.md")):
        parts += [f"## `{table.stem}`", "", table.read_text(encoding="utf-8").strip(), ""]
    return "\n".join(parts) if parts else "No benchmark has written its table yet."


def topic_names(topics: Path) -> list[str]:
    """The topics in guide order: :data:`ORDER` first, then the others alphabetically."""
    names = [p.stem for p in sorted(topics.glob("*.md"))]
    return [n for n in ORDER if n in names] + [n for n in names if n not in ORDER]


def _write(path: Path, text: str) -> None:
    if path.is_file() and path.read_text(encoding="utf-8") == text:
        return  # unchanged: Sphinx keeps the page's cached doctree
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_guide(srcdir: Path, topics: Path, readme: Path | None = None,
                benchmarks: Path | None = None) -> list[str]:
    """Write ``guide/index.rst``, one page per ``topics/*.md`` and, given ``readme``,
    ``guide/overview.rst``; return the topic names in guide order."""
    folder = srcdir / GUIDE
    folder.mkdir(exist_ok=True)
    names = topic_names(topics)
    TOPICS.clear()
    TOPICS.update(names)
    for name in names:
        markdown = (topics / f"{name}.md").read_text(encoding="utf-8")
        if benchmarks is not None and BENCHMARK_TABLES in markdown:
            markdown = markdown.replace(BENCHMARK_TABLES, benchmark_tables(benchmarks))
        _write(folder / f"{name}.rst", convert(demote(markdown), folder, topics))
    keep = set(names)
    if readme is not None:
        _write(folder / "overview.rst", convert(demote(readme.read_text(encoding="utf-8")), folder, readme.parent))
        keep.add("overview")
    index = ["User guide", "==========", "",
             "One page per topic; the source of each is ``docs/topics/<topic>.md``.", "",
             ".. toctree::", "   :maxdepth: 2", ""] + [f"   {n}" for n in names]
    _write(folder / "index.rst", "\n".join(index) + "\n")
    for stale in folder.glob("*.rst"):
        if stale.stem not in keep and stale.stem != "index":
            stale.unlink()
    return names


def write_page(srcdir: Path, name: str, markdown: Path) -> None:
    """Write the whole Markdown file ``markdown`` as the page ``<name>.rst``
    (its ``#`` heading the page title)."""
    text = markdown.read_text(encoding="utf-8").replace("\n# ", "\n## ")
    if text.startswith("# "):
        text = "#" + text
    _write(srcdir / f"{name}.rst", convert(text, srcdir, markdown.parent))


def _builder_inited(app) -> None:
    srcdir = Path(app.srcdir)
    readme = Path(app.config.readme_path)
    write_guide(srcdir, Path(app.config.guide_topics), readme, Path(app.config.benchmark_tables))
    for name, path in app.config.markdown_pages.items():
        write_page(srcdir, name, readme.parent / path)


def setup(app):
    here = Path(__file__).resolve().parent
    app.add_config_value("readme_path", str(here.parent / "README.md"), "env")
    app.add_config_value("guide_topics", str(here / "topics"), "env")
    app.add_config_value("benchmark_tables", str(here / "benchmarks"), "env")
    app.add_config_value("markdown_pages", {}, "env")
    app.connect("builder-inited", _builder_inited)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
