"""Absolute values in docstrings, for Sphinx (a local extension).

Docstrings write absolute values and norms as ``|x − y|``, which
reStructuredText reads as a substitution reference (an error under
``-W``). :func:`escape_bars` escapes such bars in prose before numpydoc and
autodoc see the docstring; inline literals, literal blocks, doctests, line
blocks and grid tables are left as they are. ``help()`` shows the
docstring unchanged.
"""

from __future__ import annotations

import re

_BARS = re.compile(r"(?<![\\\w`|])\|(?=[^\s|])([^|`\n]*?[^\s|\\])\|(?![\w`|])")


def escape_bars(lines: list[str]) -> list[str]:
    """The docstring ``lines`` with each prose ``|…|`` written ``\\|…\\|``."""
    out, literal_base, after_colons, doctest = [], None, None, False
    for line in lines:
        indent = len(line) - len(line.lstrip())
        stripped = line.strip()
        if literal_base is not None and stripped and indent <= literal_base:
            literal_base = None
        if after_colons is not None and stripped:
            literal_base, after_colons = (after_colons if indent > after_colons else None), None
        doctest = stripped.startswith(">>>") or (doctest and bool(stripped))
        if literal_base is None and not doctest and not re.match(r"\|(\s|$)|\+[-=]", stripped):
            parts = line.split("``")
            parts[::2] = [_BARS.sub(r"\\|\1\\|", p) for p in parts[::2]]
            line = "``".join(parts)
        if stripped.endswith("::"):
            after_colons = indent
        out.append(line)
    return out


def _escape_bars(app, what, name, obj, options, lines) -> None:  # noqa: ARG001
    lines[:] = escape_bars(lines)


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars, priority=400)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
