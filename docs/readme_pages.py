"""The README's sections as pages of the Sphinx site (a local extension).

The README is the one user guide; this extension turns each of its ``##``
sections into a page ``guide/<slug>.rst`` (written into the source folder
when the build starts, like ``autosummary`` does, and git-ignored), so the
site never drifts from the README. It converts the Markdown the README
uses: headings, paragraphs, ``-`` and numbered lists, fenced and indented
code blocks, pipe tables, images, links, ``code`` and **bold**. Everything
else is escaped as plain text, so a README edit cannot break the build.

Image paths are README-relative (``docs/gallery/x.png``,
``data/fits/y.png``) and are rewritten relative to the generated page.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

GUIDE = "guide"

_INLINE = re.compile(r"(?P<code>`[^`]+`)|(?P<link>!?\[(?P<text>[^\]]+)\]\((?P<url>[^)\s]+)\))"
                     r"|(?P<bold>\*\*(?P<strong>.+?)\*\*)", re.DOTALL)
_SPECIAL = re.compile(r"([\\*`_|])")
_IMAGE = re.compile(r"^!\[(?P<alt>[^\]]*)\]\((?P<path>[^)\s]+)\)\s*$")
_ITEM = re.compile(r"^(?P<indent> *)(?P<marker>[-*+]|\d+[.)]) (?P<text>.*)$")
_FENCE = re.compile(r"^\s*```\s*(?P<lang>[\w+-]*)\s*$")
_HEADING = re.compile(r"^(?P<level>#{1,6})\s+(?P<title>.*?)\s*#*\s*$")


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
            out.append(rf"\ `{label} <{url}>`__\ " if re.match(r"[a-z]+://", url) else f"{label} ({escape(url)})")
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
    """One README section (Markdown, first line its heading) as reStructuredText."""
    lines = markdown.splitlines()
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


def _write(path: Path, text: str) -> None:
    if path.is_file() and path.read_text(encoding="utf-8") == text:
        return  # unchanged: Sphinx keeps the page's cached doctree
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_guide(srcdir: Path, readme: Path) -> list[str]:
    """Write ``guide/index.rst`` and one page per README section; return the slugs."""
    root = readme.parent
    folder = srcdir / GUIDE
    folder.mkdir(exist_ok=True)
    intro, parts = sections(readme.read_text(encoding="utf-8"))
    intro_md = "\n".join(line for line in intro.splitlines() if not line.startswith("# "))
    slugs = []
    for title, body in parts:
        name = slug(title)
        while name in slugs:
            name += "-2"
        slugs.append(name)
        _write(folder / f"{name}.rst", convert(body, folder, root))
    index = ["User guide", "==========", "", convert(intro_md, folder, root).rstrip(), "",
             "The pages below are the sections of the README.", "",
             ".. toctree::", "   :maxdepth: 2", ""] + [f"   {s}" for s in slugs]
    _write(folder / "index.rst", "\n".join(index) + "\n")
    for stale in folder.glob("*.rst"):
        if stale.stem not in slugs and stale.stem != "index":
            stale.unlink()
    return slugs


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
    write_guide(srcdir, readme)
    for name, path in app.config.markdown_pages.items():
        write_page(srcdir, name, readme.parent / path)


def setup(app):
    app.add_config_value("readme_path", str(Path(__file__).resolve().parent.parent / "README.md"), "env")
    app.add_config_value("markdown_pages", {}, "env")
    app.connect("builder-inited", _builder_inited)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
