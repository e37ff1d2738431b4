"""Take the README gallery's screenshot of ``pbrmodels explore`` from the real page.

Starts the command (``--no-browser --port 0``), opens the page in the
system Chromium (Playwright), pins the starting Blinn-Phong lobe, presses
Fit, waits for the fit's ΔE2000 and the finished preview, switches the lobe
to log scale and saves the page as ``docs/gallery/explore.png``. Run:
``python docs/make_explore_screenshot.py [--out PATH]`` (a minute or two).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
OUT = Path(__file__).resolve().parent / "gallery" / "explore.png"


def wait(page, condition: str, seconds: float = 300.0) -> None:
    page.wait_for_function(f"() => {{ const m = n => Bokeh.documents[0].get_model_by_name(n); return {condition}; }}",
                           timeout=seconds * 1000)


def main() -> None:
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="explore-shot-"))
    server = subprocess.Popen([sys.executable, "-m", "pbrmodels.shell.cli", "explore", "--no-browser", "--port", "0",
                               "--url-file", str(folder / "url")])
    try:
        while not (folder / "url").exists():
            if server.poll() is not None:
                raise SystemExit("the explorer did not start")
            time.sleep(0.1)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1340, "height": 1000}, device_scale_factor=1)
            page.goto((folder / "url").read_text().strip())
            wait(page, "window.Bokeh && Bokeh.documents.length > 0 && m('lobe') && m('lobe').data.model_y.length > 0")
            page.get_by_role("button", name="Pin lobe").click()
            wait(page, "m('pin_lobes').data.xs.length == 1")
            page.get_by_role("button", name="Fit", exact=True).click()
            wait(page, "m('fit_result').text.includes('mean ΔE2000') && !m('fit_result').text.includes('rendering')")
            page.get_by_role("button", name="log").click()
            wait(page, "m('scale').active == 1")
            wait(page, "m('preview').data.spp[0] >= 256")
            time.sleep(1.0)  # the last frame drawn
            args.out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(args.out), full_page=True)
            browser.close()
    finally:
        server.send_signal(2)
        server.wait(30)
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()
