"""``pbrmodels explore`` in a real browser: the system Chromium driven by Playwright.

One server process (the real command, ``--port 0 --url-file``) and one
browser for the module. The tests: a dragged slider changes the plotted
data; a preview frame arrives; Fit lands the sliders on what ``pbrmodels
fit`` gives for the same inputs; a missing and a corrupt file show their
error in the page while the server keeps serving. Skipped (with the reason)
where Chromium or Playwright is missing: ``./dev setup`` installs both.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
REFERENCE = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"}
#: How long the server may take to start, and a page event to reach the plots, on a busy machine.
START_LIMIT_S, EVENT_LIMIT_S = 120.0, 60.0

playwright = pytest.importorskip("playwright.sync_api", reason="Playwright is installed by ./dev setup")
if not Path(CHROMIUM).exists():  # pragma: no cover - ./dev setup installs it
    pytest.skip(f"{CHROMIUM} is missing (./dev setup installs the Debian package chromium)", allow_module_level=True)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """The explorer's URL; the process is stopped (SIGINT) after the module."""
    folder = tmp_path_factory.mktemp("explore")
    url_file = folder / "url"
    process = subprocess.Popen(
        [sys.executable, "-m", "pbrmodels.shell.cli", "explore", "--no-browser", "--port", "0", "--url-file",
         str(url_file), "--model", "blinnphong", "--reference", json.dumps(REFERENCE)],
        cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONFAULTHANDLER": "1"})
    deadline = time.monotonic() + START_LIMIT_S
    while not url_file.exists():
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            raise AssertionError(f"the server did not start (exit {process.poll()}):\n{process.communicate()[1]}")
        time.sleep(0.1)
    yield {"url": url_file.read_text().strip(), "process": process, "folder": folder}
    process.send_signal(2)
    try:
        out, err = process.communicate(timeout=30)
    except subprocess.TimeoutExpired:  # a hung server: its threads' stacks (faulthandler) into the failure
        process.send_signal(6)
        out, err = process.communicate(timeout=30)
        raise AssertionError(f"the server did not stop within 30 s of SIGINT:\n{err}") from None
    assert process.returncode == 130, err
    assert out == "" and not url_file.exists() and "Traceback" not in err, err


@pytest.fixture(scope="module")
def page(server):
    """One Chromium, one page on the explorer, for the module."""
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        tab = browser.new_page(viewport={"width": 1500, "height": 1100})
        tab.goto(server["url"])
        tab.wait_for_function("() => window.Bokeh && Bokeh.documents.length > 0 && "
                              "Bokeh.documents[0].get_model_by_name('lobe') != null", timeout=START_LIMIT_S * 1000)
        yield tab
        browser.close()


def model_value(page, name: str, attribute: str = "value"):
    return page.evaluate(f"() => Bokeh.documents[0].get_model_by_name({name!r}).{attribute}")


def wait_for(page, condition: str, limit: float = EVENT_LIMIT_S) -> None:
    page.wait_for_function(f"() => {{ const m = n => Bokeh.documents[0].get_model_by_name(n); return {condition}; }}",
                           timeout=limit * 1000)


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
    page.evaluate(f"() => {{ Bokeh.documents[0].get_model_by_name('slider:theta_i').value = {theta} }}")
    wait_for(page, f"Math.abs(m('incident').data.x[1] - {math.sin(math.radians(theta))}) < 1e-6")
    import urllib.request

    assert urllib.request.urlopen(server["url"], timeout=30).status == 200


def _corrupt(folder: Path) -> str:
    path = folder / "corrupt.binary"
    path.write_bytes(b"\x10\x00\x00\x00" * 3 + b"garbage")
    return str(path)


def test_chromium_is_in_dev_debs():
    """The README's set-up installs the browser this test drives."""
    dev = (Path(__file__).parent.parent / "dev").read_text()
    line = next(l for l in dev.splitlines() if l.startswith("DEBS="))
    assert "chromium" in line and shutil.which("chromium")
