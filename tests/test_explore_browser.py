"""``pbrmodels explore`` in a real browser: the system Chromium driven by Playwright.

One server process (the real command, ``--port 0 --url-file``) and one
browser for the module. The tests: a dragged slider changes the plotted
data; a preview frame arrives; Fit lands the sliders on what ``pbrmodels
fit`` gives for the same inputs; a missing and a corrupt file show their
error in the page while the server keeps serving; two tabs are two
sessions, each with its own preview; and rounds of tabs opened, closed and
reloaded while their previews render, two at once (``tests/browsing.py``),
after each of which the server answers and a tab kept open still works.
The server must then stop cleanly on SIGINT, with no traceback in its log.
Skipped (with the reason) where Chromium or Playwright is missing:
``./dev setup`` installs both.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from browsing import (CHROMIUM, model_lobe, model_value, move_n_and_wait, open_tab, preview_spp, set_value,
                      wait_for)

REFERENCE = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"}
#: Rounds of tabs opened, closed, reloaded mid-preview: each kind twice (benchmarks/explore_sessions.py runs 200).
ROUNDS = 6

playwright = pytest.importorskip("playwright.sync_api", reason="Playwright is installed by ./dev test")
if not Path(CHROMIUM).exists():  # pragma: no cover - ./dev test installs it
    pytest.skip(f"{CHROMIUM} is missing (./dev test installs the Debian package chromium)", allow_module_level=True)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """The explorer's URL; the process is stopped (SIGINT) after the module."""
    from browsing import start_server

    folder = tmp_path_factory.mktemp("explore")
    log = (folder / "stderr").open("w+")  # a file, not a pipe: a long log must not block the server
    running = start_server(folder, "--model", "blinnphong", "--reference", json.dumps(REFERENCE), stderr=log)
    yield running
    process = running["process"]
    process.send_signal(2)
    try:
        out, _ = process.communicate(timeout=30)
    except subprocess.TimeoutExpired:  # a hung server: its threads' stacks (faulthandler) into the failure
        process.send_signal(6)
        process.communicate(timeout=30)
        raise AssertionError(f"the server did not stop within 30 s of SIGINT:\n{_read(log)}") from None
    err = _read(log)
    assert process.returncode == 130, err
    assert out == "" and not running["url_file"].exists() and "Traceback" not in err, err


def _read(log) -> str:
    log.flush()
    log.seek(0)
    return log.read()


@pytest.fixture(scope="module")
def browser():
    """One Chromium for the module."""
    with playwright.sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def page(server, browser):
    """One page on the explorer, for the module."""
    tab = open_tab(browser, server["url"])
    yield tab
    tab.close()


def test_dragging_a_slider_changes_the_plot(page):
    before = model_value(page, "lobe", "data.model_y")
    before = [float(v) for v in before]
    n_before = model_value(page, "slider:n")
    # the n slider's handle (sliders in page order: kd.R kd.G kd.B ks.R ks.G ks.B n ...), dragged to the right
    handle = page.locator(".noUi-handle").nth(6)
    box = handle.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + 90, box["y"] + box["height"] / 2, steps=8)
    page.mouse.up()
    wait_for(page, f"m('slider:n').value > {n_before} + 1")
    wait_for(page, f"Math.abs(Array.from(m('lobe').data.model_y).reduce((a, b) => a + b, 0) - {sum(before)}) > 1e-3")
    assert page.locator(".message").count() == 0  # no error shown


def test_preview_frame_arrives(page):
    wait_for(page, "m('preview').data.spp[0] >= 1")
    width = model_value(page, "preview", "data.model[0].shape[1]")
    assert width == 128
    pixels = page.evaluate("() => Array.from(Bokeh.documents[0].get_model_by_name('preview').data.reference[0]"
                           ".slice(0, 4000)).filter(v => v !== 0).length")
    assert pixels > 0


def test_fit_lands_on_the_cli_result(page, server, tmp_path):
    cli = subprocess.run([sys.executable, "-m", "pbrmodels.shell.cli", "fit", "blinnphong", "--reference",
                          json.dumps(REFERENCE), "--out", str(tmp_path / "fit.json")],
                         capture_output=True, text=True, timeout=600)
    assert cli.returncode == 0, cli.stderr
    expected = json.loads((tmp_path / "fit.json").read_text())["params"]
    page.get_by_role("button", name="Fit", exact=True).click()
    wait_for(page, "m('fit_result').text.includes('relative L2')", limit=300)
    assert model_value(page, "slider:n") == pytest.approx(expected["n"], rel=1e-6)
    for i, channel in enumerate("RGB"):
        assert model_value(page, f"slider:kd.{channel}") == pytest.approx(expected["kd"][i], abs=1e-9)
        assert model_value(page, f"slider:ks.{channel}") == pytest.approx(expected["ks"][i], abs=1e-9)
    wait_for(page, "m('fit_result').text.includes('mean ΔE2000') && !m('fit_result').text.includes('rendering')",
             limit=300)


@pytest.mark.parametrize("kind, make, words", [
    ("MERL file", lambda folder: str(folder / "missing.binary"), "no such file"),
    ("MERL file", lambda folder: _corrupt(folder), "MERL"),
])
def test_bad_file_shows_the_error_and_the_server_stays_up(page, server, tmp_path, kind, make, words):
    page.get_by_label("Reference").select_option(kind)
    # The server answers the choice by retitling the text box, which re-renders it: typing before that
    # answer has arrived can be lost (seen once in a fresh-clone CI run, the old text then loaded).
    wait_for(page, "m('reference_text').title.includes('MERL')")
    box = page.locator("textarea").first
    box.fill(make(tmp_path))
    box.blur()
    page.get_by_role("button", name="Load reference").click()
    path = json.dumps(str(tmp_path))
    wait_for(page, f"m('message').text.includes({words!r}) && m('message').text.includes({path})")
    text = page.locator(".message").first.inner_text()
    assert words in text and str(tmp_path) in text, text
    assert server["process"].poll() is None
    # still serving: this page still answers its sliders, and a new page loads
    theta = 20 if model_value(page, "slider:theta_i") > 40 else 60
    set_value(page, "slider:theta_i", theta)
    wait_for(page, f"Math.abs(m('incident').data.x[1] - {math.sin(math.radians(theta))}) < 1e-6")
    import urllib.request

    assert urllib.request.urlopen(server["url"], timeout=30).status == 200


def _corrupt(folder: Path) -> str:
    path = folder / "corrupt.binary"
    path.write_bytes(b"\x10\x00\x00\x00" * 3 + b"garbage")
    return str(path)


def test_two_tabs_are_two_sessions(page, browser, server):
    """A slider moved in one tab changes nothing in the other, and each tab has its own
    preview: the moved tab's preview starts again, the other's goes on refining."""
    other = open_tab(browser, server["url"])
    try:
        other_lobe, other_n, other_theta = model_lobe(other), model_value(other, "slider:n"), \
            model_value(other, "slider:theta_i")
        move_n_and_wait(page, 150.0 if model_value(page, "slider:n") == 100.0 else 100.0)
        wait_for(page, "m('preview').data.spp[0] >= 4")
        wait_for(other, "m('preview').data.spp[0] >= 8")  # four passes: a restart would take as long to get back
        moved_spp, other_spp = preview_spp(page), preview_spp(other)
        move_n_and_wait(page, 300.0)
        # the moved tab's preview renders the new material from its first pass again
        wait_for(page, f"m('preview').data.spp[0] < {moved_spp}")
        # round trips of the other tab's own: whatever the server sent it before has arrived
        for theta in (45 if other_theta != 45 else 50, other_theta):
            set_value(other, "slider:theta_i", theta)
            wait_for(other, f"Math.abs(m('incident').data.x[1] - {math.sin(math.radians(theta))}) < 1e-9")
        assert model_value(other, "slider:n") == other_n
        # its n is its own: the same lobe (its grazing end's tiny values may differ in the last
        # bits between the page's first computation and a θi event's)
        np.testing.assert_allclose(model_lobe(other), other_lobe, rtol=1e-6, atol=1e-9)
        assert preview_spp(other) >= other_spp  # its preview went on, it did not start again
    finally:
        other.close()


def test_tabs_closed_reloaded_and_doubled_mid_preview(page, browser, server):
    """Rounds of a tab closed as its first plot appears, a tab reloaded mid-preview and two tabs
    opened at once (tests/browsing.py); after every round the server answers and the tab kept
    open throughout still changes its plot when its slider moves. (The server's clean stop and
    traceback-free log are checked when the module ends.)"""
    from browsing import browse

    browse(server, browser, page, ROUNDS)


def test_chromium_is_in_dev_debs():
    """The README's test command installs the browser this test drives (``./dev test``'s own
    Debian packages: a demo has no use for it)."""
    dev = (Path(__file__).parent.parent / "dev").read_text()
    line = next(l for l in dev.splitlines() if l.startswith("TEST_DEBS="))
    assert "chromium" in line and shutil.which("chromium")
