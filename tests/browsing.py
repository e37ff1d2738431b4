"""The explorer browsed as people do: tabs opened, closed while the preview
renders, reloaded, two at once, against one running ``pbrmodels explore``.

Used by ``tests/test_explore_browser.py`` (6 rounds) and by
``benchmarks/explore_sessions.py`` (200 rounds, with the server's memory).
Each round is one of :data:`ROUNDS` (a tab closed as its first plot
appears, a tab reloaded while its preview renders, two tabs opened at once);
after it, :func:`check_server` proves that the server still answers and
that a tab kept open throughout still works: a moved slider changes its plot.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
#: How long the server may take to start, and a page or page event to come, on a busy machine.
START_LIMIT_S, EVENT_LIMIT_S = 120.0, 60.0
#: A page is ready when its first plot holds data.
READY = ("() => window.Bokeh && Bokeh.documents.length > 0 && Bokeh.documents[0].get_model_by_name('lobe') "
         "!= null && Bokeh.documents[0].get_model_by_name('lobe').data.model_y.length > 0")


# ---------------------------------------------------------------- the server

def serve_in_thread(port: int, wait_s: float = 60) -> dict:
    """The explorer's server in a thread of this process, with an event loop of its own, on
    ``port``: ``{"server", "url"}`` once it listens (stop it with :func:`stop_in_thread`)."""
    import asyncio
    import threading

    from pbrmodels.explore import server

    ready, result = threading.Event(), {}

    def run():
        asyncio.set_event_loop(asyncio.new_event_loop())
        s, url = server.make_server(port=port)
        result.update(server=s, url=url)
        ready.set()
        s.io_loop.start()

    threading.Thread(target=run, daemon=True).start()
    assert ready.wait(wait_s), f"the explorer's server did not start within {wait_s} s"
    return result


def stop_in_thread(result: dict) -> None:
    """Stop a server :func:`serve_in_thread` started (on its own loop)."""
    result["server"].io_loop.add_callback(result["server"].io_loop.stop)


def start_server(folder: Path, *args: str, stderr=subprocess.PIPE) -> dict:
    """``pbrmodels explore --no-browser --port 0`` in ``folder``, once it serves:
    ``{"url", "process", "folder"}``. ``stderr``: where its standard error goes."""
    url_file = folder / "url"
    process = subprocess.Popen(
        [sys.executable, "-m", "pbrmodels.shell.cli", "explore", "--no-browser", "--port", "0", "--url-file",
         str(url_file), *args],
        cwd=folder, stdout=subprocess.PIPE, stderr=stderr, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONFAULTHANDLER": "1"})
    deadline = time.monotonic() + START_LIMIT_S
    while not url_file.exists():
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            err = process.communicate()[1]
            raise AssertionError(f"the server did not start (exit {process.poll()}):\n{err}")
        time.sleep(0.1)
    return {"url": url_file.read_text().strip(), "process": process, "folder": folder, "url_file": url_file}


def rss_mib(process: subprocess.Popen) -> float:
    """The resident memory of ``process`` (MiB), from ``/proc``."""
    for line in Path(f"/proc/{process.pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError(f"no VmRSS for process {process.pid}")


# ---------------------------------------------------------------- pages

def open_tab(browser, url: str):
    """A new tab on the explorer, once its first plot holds data."""
    tab = browser.new_page(viewport={"width": 1500, "height": 1100})
    tab.goto(url)
    tab.wait_for_function(READY, timeout=START_LIMIT_S * 1000)
    return tab


def model_value(tab, name: str, attribute: str = "value"):
    return tab.evaluate(f"() => Bokeh.documents[0].get_model_by_name({name!r}).{attribute}")


def wait_for(tab, condition: str, limit: float = EVENT_LIMIT_S) -> None:
    """Wait until ``condition`` (JavaScript; ``m(name)`` is the page's Bokeh model ``name``) holds."""
    tab.wait_for_function(f"() => {{ const m = n => Bokeh.documents[0].get_model_by_name(n); return {condition}; }}",
                          timeout=limit * 1000)


def set_value(tab, name: str, value) -> None:
    """Set a widget's value in the page, as a user's drag ends (sent to the server)."""
    tab.evaluate(f"() => {{ Bokeh.documents[0].get_model_by_name({name!r}).value = {json.dumps(value)} }}")


def model_lobe(tab) -> list[float]:
    """The model's polar curve (its y values) as the page holds it."""
    return tab.evaluate("() => Array.from(Bokeh.documents[0].get_model_by_name('lobe').data.model_y)")


def lobe_sum(tab) -> float:
    return float(sum(model_lobe(tab)))


def preview_spp(tab) -> int:
    return int(model_value(tab, "preview", "data.spp[0]"))


def move_n_and_wait(tab, n: float) -> None:
    """Move the ``n`` slider to ``n`` and wait until the page's lobe has changed."""
    before = lobe_sum(tab)
    set_value(tab, "slider:n", n)
    wait_for(tab, f"Math.abs(Array.from(m('lobe').data.model_y).reduce((a, b) => a + b, 0) - {before}) > 1e-6")


def still_rendering(tab) -> bool:
    """Whether the tab's preview is still rendering: not all its frames are in (its label says
    "rendering …" from the change that started it, then "refining", and "done" at the end)."""
    return "(done)" not in model_value(tab, "preview_label", "text")


def rendering_now(tab) -> None:
    """Make sure the tab's preview is rendering. A page's first preview (256 spp) renders for
    seconds, but a fast machine may finish it before a round closes or reloads the tab: then
    its ``n`` slider is moved (a new material, a new preview) and its label waited for."""
    if still_rendering(tab):
        return
    move_n_and_wait(tab, 90.0 if model_value(tab, "slider:n") == 60.0 else 60.0)
    wait_for(tab, "!m('preview_label').text.includes('(done)')")


# ---------------------------------------------------------------- rounds

def close_mid_preview(browser, url: str, tabs: dict) -> None:
    """Open a tab and close it once its first plot has appeared, its preview rendering."""
    tab = open_tab(browser, url)
    rendering_now(tab)
    tab.close()


def reload_mid_preview(browser, url: str, tabs: dict) -> None:
    """Reload the rounds' second long-lived tab (opened the first time) while its preview renders."""
    tab = tabs.get("reloaded")
    if tab is None:
        tabs["reloaded"] = open_tab(browser, url)
        return
    rendering_now(tab)
    tab.reload()
    tab.wait_for_function(READY, timeout=START_LIMIT_S * 1000)


def two_tabs_at_once(browser, url: str, tabs: dict) -> None:
    """Open two tabs together (their sessions made side by side), close both mid-preview."""
    pair = [browser.new_page(viewport={"width": 1500, "height": 1100}) for _ in range(2)]
    for tab in pair:
        tab.goto(url, wait_until="commit")
    for tab in pair:
        tab.wait_for_function(READY, timeout=START_LIMIT_S * 1000)
    for tab in pair:
        rendering_now(tab)
    for tab in pair:
        tab.close()


#: What one round does, in turn: ``round(browser, url, tabs)``, ``tabs`` the rounds' long-lived tabs.
ROUNDS = (close_mid_preview, reload_mid_preview, two_tabs_at_once)


def check_server(server: dict, keeper, round_: int) -> None:
    """After round ``round_``: the server runs and answers HTTP, and the tab kept open
    throughout still works (its ``n`` slider changes its plot)."""
    process = server["process"]
    assert process.poll() is None, f"the server died in round {round_} (exit {process.returncode})"
    static = server["url"].rstrip("/") + "/static/js/bokeh.min.js"  # answered without making a session
    assert urllib.request.urlopen(static, timeout=EVENT_LIMIT_S).status == 200
    move_n_and_wait(keeper, 90.0 if model_value(keeper, "slider:n") == 60.0 else 60.0)


def browse(server: dict, browser, keeper, rounds: int, *, after_round=None) -> None:
    """``rounds`` rounds of :data:`ROUNDS`, each followed by :func:`check_server`
    (and ``after_round(round_)`` where given); the rounds' own tabs are closed at the end."""
    tabs: dict = {}
    try:
        for round_ in range(rounds):
            ROUNDS[round_ % len(ROUNDS)](browser, server["url"], tabs)
            check_server(server, keeper, round_)
            if after_round is not None:
                after_round(round_)
    finally:
        for tab in tabs.values():
            tab.close()
