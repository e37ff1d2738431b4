"""The progress bar (pbrmodels.base.progress): a message printed while a bar is
drawn on a terminal starts on a line of its own."""

from __future__ import annotations

import io
import sys

from pbrmodels.shell import cli
from pbrmodels.base.progress import ProgressBar, end_line


class Terminal(io.StringIO):
    def isatty(self):
        return True


def drawn_bar(stream, total=4):
    bar = ProgressBar(stream, "render", total, quiet_seconds=0.0)
    bar.update(1)
    assert stream.getvalue().startswith("\rrender: [") and not stream.getvalue().endswith("\n")
    return bar


def test_end_line_ends_the_open_bar_line_once():
    term = Terminal()
    bar = drawn_bar(term)
    end_line()
    end_line()
    assert term.getvalue().count("\n") == 1 and term.getvalue().endswith("\n")
    bar.close()  # the line is already ended: no blank line
    assert term.getvalue().count("\n") == 1


def test_a_closed_bar_leaves_nothing_to_end():
    term = Terminal()
    drawn_bar(term).close()
    before = term.getvalue()
    end_line()
    assert term.getvalue() == before and before.endswith("\n")


def test_an_error_line_starts_below_the_bar(monkeypatch):
    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    drawn_bar(term)
    cli._error_line("render", "something was wrong")
    last = term.getvalue().split("\n")[-2]
    assert last == "pbrmodels render: error: something was wrong"
    assert "render: [" in term.getvalue().split("\n")[0]


def test_a_log_stream_gets_no_extra_newline(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(sys, "stderr", log)
    bar = ProgressBar(log, "render", 4, quiet_seconds=0.0)
    bar.update(1)
    cli._error_line("render", "something was wrong")
    lines = log.getvalue().splitlines()
    assert lines[-1] == "pbrmodels render: error: something was wrong"
    assert all(line for line in lines), "no blank line in a log"
