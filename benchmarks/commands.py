"""How long the two entry points take: ``./dev demo`` and ``./dev test``.

Run at the root of a checkout whose ``.venv`` exists (``./dev setup``)::

    python benchmarks/commands.py [--test] [--fresh-env]

Times ``./dev demo --out TMP`` (the preview-quality report) and, with
``--test``, ``./dev test -q`` (the whole suite: minutes). With
``--fresh-env`` each command first creates its own virtual environment in a
temporary folder (``PBRMODELS_VENV``), from pip's cache, as on a fresh clone;
the time of that set-up is reported apart (``./dev setup`` timed alone).
Printed, and written to ``docs/benchmarks/commands.md``: wall time and CPU
time (user + system of the children) of each, and the test count that pytest
reported.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import timing

ROOT = Path(__file__).resolve().parent.parent


def run(args: list[str], env: dict) -> tuple[float, float, str]:
    """(wall seconds, CPU seconds of the children, the last lines of the output) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        sys.exit(f"{' '.join(args)} failed ({done.returncode}):\n{done.stdout[-3000:]}{done.stderr[-3000:]}")
    return wall, cpu, (done.stdout + done.stderr)[-2000:]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--test", action="store_true", help="time ./dev test too (the whole suite)")
    parser.add_argument("--fresh-env", action="store_true", help="a new virtual environment for each command")
    args = parser.parse_args()

    env = dict(os.environ)
    rows = []
    with tempfile.TemporaryDirectory(prefix="pbrmodels-commands-") as tmp:
        if args.fresh_env:
            env["PBRMODELS_VENV"] = str(Path(tmp) / "venv")
            wall, cpu, _ = run(["./dev", "setup"], env)
            rows.append(["`./dev setup` (a fresh environment from pip's cache)", f"{wall:.0f} s", f"{cpu:.0f} s", ""])
            print(f"./dev setup: {wall:.0f} s wall, {cpu:.0f} s CPU")
        wall, cpu, _ = run(["./dev", "demo", "--out", str(Path(tmp) / "out")], env)
        rows.append(["`./dev demo` (the preview report)", f"{wall:.0f} s", f"{cpu:.0f} s", ""])
        print(f"./dev demo: {wall:.0f} s wall, {cpu:.0f} s CPU")
        if args.test:
            wall, cpu, tail = run(["./dev", "test", "-q", "-p", "no:cacheprovider"], env)
            count = re.findall(r"(\d+) passed", tail)
            rows.append(["`./dev test` (the whole suite)", f"{wall / 60:.1f} min", f"{cpu / 60:.1f} min",
                         count[-1] if count else "?"])
            print(f"./dev test: {wall / 60:.1f} min wall, {cpu / 60:.1f} min CPU, {count[-1] if count else '?'} passed")
    timing.write_table(
        "commands", ["command", "wall", "CPU", "tests passed"], rows,
        command=" ".join(["python", "benchmarks/commands.py", *sys.argv[1:]]),
        note="Each command run once at the root of the checkout" + (
            ", in a virtual environment of its own made by `./dev setup` first." if args.fresh_env
            else ", in its existing `.venv`."))


if __name__ == "__main__":
    main()
