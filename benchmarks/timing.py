"""Side-by-side timing shared by the benchmark scripts (not installed; ``import timing``
works because Python puts a script's folder on ``sys.path``).

:func:`alternate` runs every candidate once untimed (Dr.Jit traces and
compiles its kernels, or loads them from its cache), then times the
candidates in turn, ``repeat`` rounds, so that load on a shared machine
falls on all of them alike. It returns every time, so a script can print
the best and the median and their ratios.
"""

from __future__ import annotations

import os
import statistics
import time


def alternate(candidates: dict, repeat: int) -> dict:
    """``{name: [seconds, ...]}``: ``repeat`` timed calls of each ``candidates[name]()``,
    interleaved, after one untimed warm-up call each. The last result of each is kept
    in ``alternate.results[name]``."""
    results = {name: run() for name, run in candidates.items()}
    times = {name: [] for name in candidates}
    for _ in range(repeat):
        for name, run in candidates.items():
            start = time.perf_counter()
            results[name] = run()
            times[name].append(time.perf_counter() - start)
    alternate.results = results
    return times


def best(seconds: list) -> float:
    return min(seconds)


def median(seconds: list) -> float:
    return statistics.median(seconds)


def load() -> str:
    """The 1-minute load average and the core count, for the printed header."""
    try:
        one = os.getloadavg()[0]
    except OSError:  # pragma: no cover - not on Linux
        return "load unknown"
    return f"load {one:.1f} on {os.cpu_count()} cores"


def write_table(name: str, header: list, rows: list, *, command: str, note: str = "") -> "os.PathLike":
    """Write a benchmark's result table as Markdown to ``docs/benchmarks/NAME.md``.

    The page the docs include says which command produced the table and on
    which machine (cores, load, date), so that no figure in the guide is
    copied by hand. ``rows`` are lists of cells (already formatted strings or
    numbers); ``note`` is a paragraph printed under the table. Returns the path.
    """
    import datetime
    from pathlib import Path

    folder = Path(__file__).resolve().parent.parent / "docs" / "benchmarks"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.md"
    today = datetime.date.today().isoformat()
    lines = [f"Produced by `{command}` on {today}, {load()}.", "",
             "| " + " | ".join(str(cell) for cell in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    if note:
        lines += ["", note]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
