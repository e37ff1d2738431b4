"""Every measured figure the README and the guide quote traces to the script that measured it.

A timing, a speed-up or a ratio in README.md or docs/topics/*.md — a
number with a unit of time (µs, ms, s, min, h), a number followed by ×, or a
number after "ratio" — must carry a marker after it on the same line,
``<!--figure:NAME-->`` (invisible on GitHub and dropped from the site), where
NAME is

- a benchmark table, ``docs/benchmarks/NAME.md``, written by its script with
  ``benchmarks/timing.write_table``; the figure must appear in that table; or
- a script, ``path/to/script.py``, that prints the figure (an example).

Code (fenced and indented blocks, inline code spans) shows commands and what
they print, not claims, and is not checked; limits a page states rather than
measures ("stops within two seconds") are written in words. The test never
times anything: it checks the text against the tables, so that a figure
copied by hand, or left behind when a table is measured again, fails.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TABLES = ROOT / "docs" / "benchmarks"
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs" / "topics").glob("*.md"))]

_NUMBER = r"\d+(?:\.\d+)?(?:\s?[–-]\s?\d+(?:\.\d+)?)?"
#: a figure: a number with a unit of time, a number directly followed by ×, or a number after "ratio"
FIGURE = re.compile(rf"(?<![\w.⁻^/])(?P<a>{_NUMBER})\s?(?:µs|ms|s|min|h)(?![\w-])"
                    rf"|(?<![\w.⁻^/])(?P<b>{_NUMBER})×(?![\d\w])"
                    rf"|\bratios?\s+(?:of\s+)?(?:\*\*)?(?P<c>{_NUMBER})")
MARKER = re.compile(r"<!--figure:(?P<name>[^>\s]+?)-->")


def prose(text: str) -> list[tuple[int, str]]:
    """(line number, line) of the text outside code: fenced and indented blocks dropped,
    inline code spans blanked."""
    out, fenced = [], False
    for number, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced or line.startswith("    ") and not line.lstrip().startswith(("-", "|")):
            continue
        out.append((number, re.sub(r"`[^`]*`", "``", line)))
    return out


def tokens(text: str) -> set[str]:
    """The numbers in a table's text (``1.08``, ``25.8``, ``+5.8``: signs dropped)."""
    return set(re.findall(r"\d+(?:\.\d+)?", text))


def untraced(text: str, tables: Path = TABLES, root: Path = ROOT) -> list[str]:
    """What is wrong with the figures of one page: figures without a marker, markers naming
    nothing, figures their table does not contain."""
    problems = []
    for number, line in prose(text):
        markers = list(MARKER.finditer(line))
        for marker in markers:
            name = marker["name"]
            if not (name.endswith(".py") and (root / name).is_file()) and not (tables / f"{name}.md").is_file():
                problems.append(f"line {number}: marker names no table or script: {name}")
        for figure in FIGURE.finditer(line):
            value = next(v for v in figure.groups() if v)
            marker = next((m for m in markers if m.start() >= figure.end()), None)
            if marker is None:
                problems.append(f"line {number}: {figure[0]!r} has no <!--figure:...--> marker")
                continue
            name = marker["name"]
            table = tables / f"{name}.md"
            if table.is_file():
                missing = [n for n in re.findall(r"\d+(?:\.\d+)?", value) if n not in tokens(table.read_text("utf-8"))]
                if missing:
                    problems.append(f"line {number}: {figure[0]!r} is not in docs/benchmarks/{name}.md")
    return problems


@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(ROOT).as_posix() for p in PAGES])
def test01_every_figure_traces_to_a_table_or_script(page):
    problems = untraced(page.read_text(encoding="utf-8"))
    assert not problems, "\n".join(problems)


def test02_tables_say_how_they_were_made():
    tables = sorted(TABLES.glob("*.md"))
    assert tables
    for table in tables:
        text = table.read_text(encoding="utf-8")
        made = re.match(r"Produced by `python (benchmarks/\w+\.py)[^`]*` on \d{4}-\d\d-\d\d, load [\d.]+ on \d+ cores\.",
                        text)
        assert made, table.name
        assert (ROOT / made[1]).is_file(), made[1]
        assert "| --- |" in text.replace("|---|", "| --- |"), table.name


def test03_the_check_can_fail(tmp_path):
    (tmp_path / "t.md").write_text("Produced by `python benchmarks/t.py`.\n\n| a | b |\n|---|---|\n| x | 1.08 |\n")
    (tmp_path / "s.py").write_text("print(2.5)\n")
    ok = ("Ours is 1.08×<!--figure:t--> Pillow's, in ratio 1.08<!--figure:t-->;"
          " 2.5 s<!--figure:s.py--> and `--max-time 600` s; 512×512 at 16 spp.")
    assert untraced(ok, tmp_path, tmp_path) == []
    problems = untraced("25.8 ms vs 23.8 ms<!--figure:t-->, ratio 0.97<!--figure:t--> and 3 min<!--figure:nothing-->",
                        tmp_path, tmp_path)
    assert any("'25.8 ms' is not in" in p for p in problems)
    assert any("'23.8 ms' is not in" in p for p in problems)
    assert any("'ratio 0.97' is not in" in p for p in problems)
    assert any("names no table or script: nothing" in p for p in problems)
    assert untraced("it took 92 s.", tmp_path, tmp_path) == ["line 1: '92 s' has no <!--figure:...--> marker"]
    assert untraced("    $ cmd\n    wrote x: 3.4 s\n```\n7 s\n```\n", tmp_path, tmp_path) == []  # code, not claims
