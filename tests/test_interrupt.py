"""SIGINT and SIGTERM stop every long command at once and leave nothing partial.

Each case starts a real ``pbrmodels`` process, waits for a moment of its
run that the file system shows (the output folder made: the checks passed
and the work began; a first output file written: the run is half way), sends
the signal and asserts: exit status 130 (SIGINT) or 143 (SIGTERM), stopped
within :data:`STOP_LIMIT_S` of the signal even inside a long ``mi.render``
or JAX call, one "interrupted" line and no traceback on stderr, and the
folder exactly as it was before the run (a report folder that existed
keeps its previous page and files; nothing new, no temporary file).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pbrmodels.scenes.library import DATA_SCENES

CORNELL = DATA_SCENES / "cornell_box.xml"

#: The issue's limit: from the signal to the end of the process.
STOP_LIMIT_S = 2.0
#: Pause between the moment and the signal. The CLI re-installs its SIGINT handler every 20 ms
#: because each ``mi.render`` call installs Mitsuba's own (which logs "Received interrupt signal,
#: winding down.." on stdout before passing the signal on); a moment that is a file written just
#: before the next ``mi.render`` starts would otherwise hit that window on purpose.
SETTLE_S = 0.15
#: How long a run may take to reach its moment on a busy machine.
REACH_LIMIT_S = 120.0

REFERENCE = json.dumps({"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"})
LONG_RENDER = ["render", "cornell_box", "--integrator", "gi", "--spp", "100000", "--resolution", "96", "96",
               "--out", "o/gi.exr"]
REPORT = ["report", "--out", "r", "--scene", "tiny_box", "--no-previews", "--no-fits"]
#: A scene manifest whose first render takes a moment and whose second takes hours.
TINY_BOX = {
    "title": "A tiny Cornell box", "description": "for interruption tests", "scene": str(CORNELL),
    "spp": {"preview": 1, "final": 1},
    "parameters": {"preview": {"resx": 32, "resy": 32}, "final": {"resx": 32, "resy": 32}},
    "renders": [{"label": "direct", "title": "direct", "integrator": {"type": "path", "max_depth": 2}},
                {"label": "gi", "title": "gi", "integrator": {"type": "path"},
                 "spp": {"preview": 10**6, "final": 10**6}}],
}
FIT_VERIFY = ["fit", "blinnphong", "--reference", REFERENCE, "--out", "f/fit.json", "--verify", "v",
              "--verify-spp", "128", "--verify-resolution", "128", "96"]
SWEEP = ["fit-sweep", "--config", "quick", "--out", "s", "--no-progress"]

CASES = [
    # id, argv, the path whose appearance is the moment, signal, files made before the run
    ("render-while-rendering", LONG_RENDER, "o", signal.SIGINT, {}),
    ("render-into-existing-folder", [*LONG_RENDER[:-1], "o/new/gi.exr"], "o/new", signal.SIGTERM,
     {"o/gi.exr": "a previous render", "o/notes.txt": "the user's"}),
    ("render-previews-after-first", ["render", "--out", "p", "--spp", "64", "--resolution", "96", "72"],
     "p/phong.png", signal.SIGINT, {}),
    ("report-first-render", REPORT, "r", signal.SIGTERM, {}),
    ("report-after-first-images", REPORT, "r/scenes/tiny_box/direct.png", signal.SIGINT,
     {"r/index.html": "the previous page", "r/report.json": "{}",
      "r/scenes/tiny_box/direct.exr": "the previous image: replaced, then restored"}),
    ("fit-verify-while-fitting", FIT_VERIFY, "v", signal.SIGINT, {}),
    # 2048 spp: the fit's own render must still be running 0.15 s after the reference's EXR appears
    # (at 128 spp an idle machine finished the command first, and the signal met Python's default)
    ("fit-verify-while-rendering", ["fit", "lambert", *FIT_VERIFY[2:-5], "--verify-spp", "2048",
                                    *FIT_VERIFY[-3:]], "v/reference.exr", signal.SIGTERM, {}),
    ("fit-sweep-while-fitting", SWEEP, "s", signal.SIGTERM, {}),
    ("fit-sweep-on-dask-workers", [*SWEEP, "--workers", "2"], "s", signal.SIGINT, {}),
    # the explorer's server, listening: the URL file it wrote goes again
    ("explore-serving", ["explore", "--no-browser", "--port", "0", "--url-file", "url"], "url", signal.SIGINT, {}),
    ("explore-serving-sigterm", ["explore", "--no-browser", "--port", "0", "--url-file", "url"], "url",
     signal.SIGTERM, {}),
]


def _snapshot(folder: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in folder.rglob("*")}


def _wait_for(process: subprocess.Popen, path: Path) -> None:
    deadline = time.monotonic() + REACH_LIMIT_S
    while not path.exists():
        if process.poll() is not None:
            raise AssertionError(f"the run ended (exit {process.returncode}) before {path} appeared:\n"
                                 + process.stderr.read())
        if time.monotonic() > deadline:
            process.kill()
            raise AssertionError(f"{path} did not appear within {REACH_LIMIT_S:.0f} s")
        time.sleep(0.02)


@pytest.fixture(scope="module")
def environment(tmp_path_factory) -> dict:
    """The runs' environment: the tiny scene manifest on the scene path, a cache of their own."""
    folder = tmp_path_factory.mktemp("scenes")
    (folder / "tiny_box.json").write_text(json.dumps(TINY_BOX))
    return {**os.environ, "PYTHONUNBUFFERED": "1", "PBRMODELS_SCENE_PATH": str(folder),
            "PBRMODELS_CACHE": str(tmp_path_factory.mktemp("cache"))}


@pytest.mark.parametrize("argv, moment, signum, before",
                         [pytest.param(a, m, s, b, id=i) for i, a, m, s, b in CASES])
def test_signal_stops_at_once_and_leaves_nothing(argv, moment, signum, before, tmp_path, environment):
    for name, text in before.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    state = _snapshot(tmp_path)
    process = subprocess.Popen([sys.executable, "-m", "pbrmodels.shell.cli", *argv], cwd=tmp_path, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               env=environment)
    try:
        _wait_for(process, tmp_path / moment)
        time.sleep(SETTLE_S)
        children = _children(process.pid)
        sent = time.monotonic()
        process.send_signal(signum)
        out, err = process.communicate(timeout=30)
        stopped = time.monotonic() - sent
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 128 + signum, err
    assert stopped < STOP_LIMIT_S, f"{stopped:.2f} s from {signal.Signals(signum).name} to exit"
    assert "Traceback" not in err and err.strip().splitlines()[-1].endswith("no partial output left"), err
    assert out == ""
    assert _snapshot(tmp_path) == state, set(_snapshot(tmp_path)) ^ set(state)
    assert err.count("interrupted") == 1, err  # and nothing after it (no warning of a Dask worker)
    deadline = time.monotonic() + STOP_LIMIT_S
    while any(_running(pid) for pid in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in children if _running(pid)], "child processes outlived the command"


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (Dask workers, multiprocessing's resource tracker)."""
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            found += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return found


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False
