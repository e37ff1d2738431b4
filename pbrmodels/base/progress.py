"""Progress bars of long work (renders, reports): one line, redrawn on a
terminal, a few plain lines in a log.

:class:`ProgressBar` is what ``pbrmodels render`` (passes done of planned)
and ``pbrmodels report`` (renders done of planned, each render's passes as
its description) draw; :func:`end_line` lets a message that is printed
while a bar is on the terminal (an error, an interrupt) start on a line of
its own.
"""

from __future__ import annotations

import time


def end_line() -> None:
    """End the open bar's line on the terminal, if a bar is drawn there, so
    that the next message starts on a line of its own."""
    bar, ProgressBar.open_bar = ProgressBar.open_bar, None
    if bar is not None and bar.drawn:
        try:
            bar.stream.write("\n")
            bar.stream.flush()
        except (OSError, ValueError):  # a closed stream: nothing to end
            pass
        bar.drawn = 0


class ProgressBar:
    """A one-line text progress bar: redrawn with ``\\r`` on a terminal, one
    line per tenth otherwise (and one at least every :attr:`log_seconds`
    while there is news), so that logs stay short; shown once the work has
    taken :attr:`quiet_seconds`.

    ``unit="pass"`` (a render's bar) reads ``pass 12/256, 40 s, ~15 s left``;
    another unit (``"renders"``, the report's bar) reads ``7/23 renders,
    3 min`` and has no time estimate (its items take unequal times).

    The bar is also a text stream: a line written to it (``print(...,
    file=bar)``) is printed above the bar, which is then redrawn, and
    :meth:`describe` sets the text shown after the count (what runs now).
    A bar made on another bar (``ProgressBar(outer, label, passes)``, as
    :func:`render_converged` does when its ``progress`` is a bar) draws
    nothing itself: its ``label pass i/n ...`` becomes the outer bar's
    description, so a job of many renders shows one bar.
    """

    def __init__(self, stream, label: str, total: int, width: int = 30, *, unit: str = "pass",
                 quiet_seconds: float | None = None):
        self.stream, self.label, self.total, self.width, self.unit = stream, label, total, width, unit
        self.parent = stream if isinstance(stream, ProgressBar) else None
        self.tty = self.parent is None and hasattr(stream, "isatty") and stream.isatty()
        if quiet_seconds is not None:
            self.quiet_seconds = quiet_seconds
        self.last_tenth = -1
        self.shown = False
        self.done, self.seconds, self.note, self.postfix = 0, 0.0, "", ""
        self.start = time.perf_counter()
        self.logged = self.start  # when the last plain line was written (not on a terminal)
        self.drawn = 0  # length of the line on the terminal
        self.pending = ""  # text written to the bar, not yet a whole line

    #: the terminal bar whose line is open (drawn with ``\r``, no newline yet), for :func:`end_line`
    open_bar = None
    #: renders that finish their passes sooner show no bar
    quiet_seconds = 3.0
    #: not on a terminal: a line at least this often (seconds) while the description changes
    log_seconds = 60.0

    def update(self, done: int, seconds: float | None = None, *, total: int | None = None, note: str = "") -> None:
        """``done`` of ``total`` (default: as planned; a render that
        stops early ends its bar at ``done``), ``note`` appended to the
        count; ``seconds`` since the start (default: measured)."""
        self.total = total or self.total
        self.done, self.note = done, note
        self.seconds = time.perf_counter() - self.start if seconds is None else seconds
        if self.parent is not None:
            self.parent.describe(f"{self.label} pass {done}/{self.total}{note}")
            return
        if self.seconds < self.quiet_seconds and not self.shown:
            return  # a short render: no bar at all
        self.shown = True
        tenth = done * 10 // max(self.total, 1)
        self._draw(log=tenth > self.last_tenth)
        self.last_tenth = max(self.last_tenth, tenth)

    def step(self, note: str | None = None) -> None:
        """One more item done (:meth:`update` with ``done + 1``)."""
        self.update(self.done + 1, note=self.note if note is None else note)

    def describe(self, text: str) -> None:
        """Show ``text`` after the count (what runs now) and redraw."""
        self.postfix = text
        if self.parent is not None:
            self.parent.describe(f"{self.label} {text}")
            return
        self.seconds = time.perf_counter() - self.start
        if self.shown or self.seconds >= self.quiet_seconds:
            self.shown = True
            self._draw(log=False)

    def line(self, width: int | None = None) -> str:
        """The bar's text as it is drawn now (``width``: of the bar itself, default :attr:`width`)."""
        width = self.width if width is None else width
        filled = round(width * self.done / max(self.total, 1))
        if self.unit == "pass":
            left = self.seconds / self.done * (self.total - self.done) if self.done else 0.0
            count = f"pass {self.done}/{self.total}, {self.seconds:.0f} s, ~{left:.0f} s left"
        else:
            count = f"{self.done}/{self.total} {self.unit}, {_duration(self.seconds)}"
        postfix = f", {self.postfix}" if self.postfix else ""
        return (f"{self.label + ': ' if self.label else ''}[{'#' * filled}{'.' * (width - filled)}] "
                f"{count}{self.note}{postfix}")

    def _draw(self, log: bool) -> None:
        line = self.line()
        if self.tty:
            import shutil

            columns = max(shutil.get_terminal_size().columns - 1, 20)  # a wrapped line cannot be redrawn
            if len(line) > columns:  # a narrower bar (for good: it does not jump back), then cut
                self.width = max(self.width - (len(line) - columns), 10)
                line = self.line()[:columns]
            self.stream.write("\r" + line.ljust(self.drawn))
            self.drawn = len(line)
            ProgressBar.open_bar = self
        elif log or time.perf_counter() - self.logged >= self.log_seconds:
            self.logged = time.perf_counter()
            self.stream.write(line + "\n")
        else:
            return
        self.stream.flush()

    # ---------------------------------------------------- the bar as a text stream
    def write(self, text: str) -> int:
        """Print whole lines of ``text`` above the bar (the rest when its line ends)."""
        if self.parent is not None:
            return self.parent.write(text)
        self.pending += text
        *lines, self.pending = self.pending.split("\n")
        for line in lines:
            if self.tty and self.drawn:
                self.stream.write("\r" + line.ljust(self.drawn) + "\n")
                self.drawn = 0
                self._draw(log=False)
            else:
                self.stream.write(line + "\n")
        if lines:
            self.stream.flush()
        return len(text)

    def flush(self) -> None:
        self.stream.flush()

    def isatty(self) -> bool:
        return self.tty

    def close(self) -> None:
        """End the bar: on a terminal, the next output starts on a line of its own."""
        if self.pending:
            self.write("\n")
        if self.tty and self.drawn:  # (a line ended by end_line() is not ended twice)
            self.stream.write("\n")
            self.stream.flush()
        self.drawn = 0
        if ProgressBar.open_bar is self:
            ProgressBar.open_bar = None


def _duration(seconds: float) -> str:
    """``42 s``, ``3 min``, ``2.5 h``."""
    if seconds < 100:
        return f"{seconds:.0f} s"
    if seconds < 6000:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
