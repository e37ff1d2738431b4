"""Benchmark of ``pbrmodels explore`` against its speed targets (issue 25).

* **Slider → plots.** The server's whole handling of a slider event on an
  explorer page (a Bokeh document, as the server holds it): the model's
  views at every direction pair (JAX), the polar and hemisphere data, the
  albedo curve, the data sources updated. Timed for a model slider (``n``),
  the incident angle (the reference evaluated again by Mitsuba at the new
  θi) and the reference's α (the reference loaded and evaluated again). With
  ``--browser``, the round trip in the system Chromium too: a slider's value
  set in the page until the page holds the new lobe (server compute,
  WebSocket both ways and BokehJS).
* **Preview.** From a changed material to the first frame of the progressive
  preview at 128×96 (both materials loaded and rendered at 1 spp), warm.
* **Fit.** The page's Fit (:meth:`Explorer.run_fit`, i.e. :func:`pbrmodels.fit`)
  against ``pbrmodels fit`` run warm as a command, timed alternately.

Targets: 100 ms, 1 s, and Fit no slower than the warm command. Run:
``python benchmarks/explore.py [--repeats N] [--browser]``; the table goes to
``docs/benchmarks/explore.md``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
import time

import timing

REFERENCE = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"}


def page():
    from bokeh.document import Document

    from pbrmodels.explore.app import make_document

    p = make_document(Document())
    p.preview_thread.stop()
    return p


def slider_times(repeat: int) -> dict:
    p = page()
    state = {"n": 0, "theta": 0, "alpha": 0}

    def move(slider, values, key):
        def run():
            state[key] += 1
            slider.value = values[state[key] % len(values)]
            assert p.message.text == "" or "kd + ks" in p.message.text, p.message.text
        return run

    return timing.alternate({
        "model slider (n)": move(p.sliders["n"], [120.0, 80.0, 200.0, 40.0], "n"),
        # a new θi each time (the reference's views are kept per θi): Mitsuba evaluates it again
        "θi slider": move(p.theta_slider, [float(a) for a in range(1, 89)], "theta"),
        "reference α slider": move(p.alpha_slider, [0.25, 0.15, 0.3, 0.1], "alpha"),
    }, repeat)


def preview_times(repeat: int) -> list:
    from pbrmodels.explore.preview import ProgressivePreview
    from pbrmodels.explore.session import MITSUBA

    first = {}
    arrived = threading.Event()

    def on_frame(job, model, reference, spp):
        if job not in first:
            first[job] = time.perf_counter()
            arrived.set()

    preview = ProgressivePreview(on_frame, lambda job, message: print("preview error:", message), MITSUBA,
                                 pass_spp=(1,))
    seconds = []
    try:
        for i in range(repeat + 1):  # the first (kernel compile or disk-cache load) untimed
            arrived.clear()
            start = time.perf_counter()
            job = preview.show({"type": "blinnphong", "kd": 0.1, "ks": 0.6, "n": 50.0 + 10 * i},
                               dict(REFERENCE, alpha=0.2 + 0.01 * i))
            assert arrived.wait(120)
            if i:
                seconds.append(first[job] - start)
    finally:
        preview.stop()
    return seconds


def fit_times(repeat: int) -> dict:
    from pbrmodels.explore.session import Explorer
    from pbrmodels.fits.cache import enable_jax_compilation_cache

    enable_jax_compilation_cache()  # as the command does
    explorer = Explorer(model="blinnphong", reference_kind="load_dict JSON", reference_text=json.dumps(REFERENCE))
    out = tempfile.mkdtemp(prefix="explore-bench-")
    command = [sys.executable, "-m", "pbrmodels.shell.cli", "fit", "blinnphong", "--reference", json.dumps(REFERENCE),
               "--out", f"{out}/fit.json"]

    def cli():
        subprocess.run(command, check=True, capture_output=True)
        return json.load(open(f"{out}/fit.json"))["params"]

    times = timing.alternate({"explore Fit": lambda: explorer.run_fit()["params"],
                              "pbrmodels fit (warm command)": cli}, repeat)
    a, b = (timing.alternate.results[k] for k in ("explore Fit", "pbrmodels fit (warm command)"))
    assert abs(a["n"] - b["n"]) <= 1e-6 * b["n"], (a, b)  # the same fit
    return times


def browser_times(repeat: int) -> list:
    """Round trips in Chromium: the n slider's value set in the page until the lobe data changes."""
    from playwright.sync_api import sync_playwright

    folder = tempfile.mkdtemp(prefix="explore-bench-")
    server = subprocess.Popen([sys.executable, "-m", "pbrmodels.shell.cli", "explore", "--no-browser", "--port", "0",
                               "--url-file", f"{folder}/url"], stderr=subprocess.DEVNULL)
    try:
        from pathlib import Path

        url = Path(folder) / "url"
        while not url.exists():
            assert server.poll() is None
            time.sleep(0.1)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=["--no-sandbox"])
            tab = browser.new_page()
            tab.goto(url.read_text().strip())
            tab.wait_for_function("() => window.Bokeh && Bokeh.documents.length && "
                                  "Bokeh.documents[0].get_model_by_name('lobe').data.model_y.length > 0",
                                  timeout=120_000)
            seconds = []
            for i in range(repeat + 1):
                value = [120.0, 80.0, 200.0, 40.0][i % 4]
                ms = tab.evaluate("""(value) => new Promise(resolve => {
                    const doc = Bokeh.documents[0], lobe = doc.get_model_by_name('lobe');
                    const start = performance.now();
                    lobe.connect(lobe.change, () => resolve(performance.now() - start));
                    doc.get_model_by_name('slider:n').value = value;
                })""", value)
                if i:
                    seconds.append(ms / 1000.0)
            browser.close()
    finally:
        server.send_signal(2)
        server.wait(30)
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--browser", action="store_true", help="also time the round trip in Chromium")
    args = parser.parse_args()
    print(f"pbrmodels explore benchmark, {timing.load()}")
    rows = []
    for name, seconds in slider_times(args.repeats).items():
        rows.append([f"{name} → lobe, hemisphere, albedo (server)", f"{timing.median(seconds) * 1e3:.0f} ms",
                     f"{timing.best(seconds) * 1e3:.0f} ms", "100 ms",
                     f"{timing.median(seconds) / 0.1:.2f}"])
    if args.browser:
        seconds = browser_times(args.repeats)
        rows.append(["model slider (n) → new lobe in the page (Chromium round trip)",
                     f"{timing.median(seconds) * 1e3:.0f} ms", f"{timing.best(seconds) * 1e3:.0f} ms", "100 ms",
                     f"{timing.median(seconds) / 0.1:.2f}"])
    seconds = preview_times(max(3, args.repeats // 2))
    rows.append(["changed material → first preview frame, 128×96, both materials",
                 f"{timing.median(seconds) * 1e3:.0f} ms", f"{timing.best(seconds) * 1e3:.0f} ms", "1000 ms",
                 f"{timing.median(seconds) / 1.0:.2f}"])
    fits = fit_times(max(3, args.repeats // 2))
    app, cli = fits["explore Fit"], fits["pbrmodels fit (warm command)"]
    rows.append(["Fit (Blinn-Phong to rough Cu α 0.2) in the page", f"{timing.median(app):.2f} s",
                 f"{timing.best(app):.2f} s", f"≤ warm `pbrmodels fit`: {timing.median(cli):.2f} s",
                 f"{timing.median(app) / timing.median(cli):.2f}"])
    header = ["step", "median", "best", "target", "median / target"]
    for row in rows:
        print(" | ".join(row))
    path = timing.write_table(
        "explore", header, rows, command="python benchmarks/explore.py" + (" --browser" if args.browser else ""),
        note="Server-side times are the whole handling of one slider event on a page's Bokeh document (compute "
             "and data-source update, no network). The preview frame is the first 1-spp pass of the model and "
             "the reference after a change, with the kernels warm. The Fit row's ratio is the page's Fit over "
             "the warm command's wall time (process start included), timed alternately; both give the same "
             "parameters.")
    print(f"-> {path}")


if __name__ == "__main__":
    main()
