"""``pbrmodels report``: a tiny report end to end (every image and link on
the page exists), checks before rendering, the fit-table hook, the CLI."""

from __future__ import annotations

import io
import json
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from pbrmodels.shell import cli
from pbrmodels.base.errors import UserError
from pbrmodels.images.exr import read_exr
from pbrmodels.report import build_report
from pbrmodels.scenes import library as scene_library
from pbrmodels.scenes.library import DATA_SCENES, discover
from pbrmodels.scenes.builtin import PREVIEW_MATERIALS

CORNELL = str(DATA_SCENES / "cornell_box.xml")
TINY = {"preview": {"resx": 16, "resy": 16}, "final": {"resx": 24, "resy": 24}}


def manifest(title, renders, compare=(), **extra):
    return {"title": title, "description": f"What {title} shows.", "scene": CORNELL,
            "spp": {"preview": 2, "final": 4}, "parameters": TINY, "renders": renders,
            "compare": list(compare), **extra}


def library(folder: Path, **manifests) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in manifests.items():
        (folder / f"{name}.json").write_text(json.dumps(data))
    return discover([folder])


class Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for key in ("src", "href"):
            if key in attrs and tag in ("img", "a", "link", "script"):
                self.links.append((tag, attrs[key]))


class Terminal(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self):
        return True


@pytest.fixture(scope="module")
def tiny_report(tmp_path_factory):
    """The tiny report, its progress written to a file-like stream (not a terminal)."""
    root = tmp_path_factory.mktemp("report")
    manifests = library(
        root / "scenes",
        box=manifest("Tiny box", [
            {"label": "direct", "integrator": {"type": "path", "max_depth": 2}, "caption": "one bounce"},
            {"label": "gi", "integrator": {"type": "path", "max_depth": -1}, "spp": {"preview": 4}},
            {"label": "ao", "integrator": {"type": "ao"}},
        ], compare=[["direct", "gi", "indirect light"]], order=1),
        other=manifest("Other box", [{"label": "x", "integrator": {"type": "direct"}}],
                       compare=[["x", "box/gi"]], order=2),
    )
    out = root / "out"
    log = io.StringIO()
    with pytest.MonkeyPatch.context() as patch:  # a render's own bar (there should be none) would show at once
        patch.setattr("pbrmodels.base.progress.ProgressBar.quiet_seconds", 0.0)
        index = build_report(out, quality="preview", manifests=manifests, fits=False, progress=log,
                             preview_options={"spp": 1, "resolution": (16, 12),
                                              "materials": {"phong": PREVIEW_MATERIALS["phong"],
                                                            "blinnphong": PREVIEW_MATERIALS["blinnphong"]}})
    TINY_LOG[:] = [log.getvalue()]
    return out, index


TINY_LOG: list[str] = []
BAR = re.compile(r"^report: \[[#.]+\] (\d+)/(\d+) renders, ")


def test01_page_images_and_links_exist(tiny_report):
    out, index = tiny_report
    assert index == out / "index.html"
    text = index.read_text()
    parser = Links()
    parser.feed(text)
    images = [src for tag, src in parser.links if tag == "img"]
    assert len(images) >= 3 + 1 + 4 * 2 + 1  # renders, comparisons (A, B, ΔE, B − A), contact sheet
    for tag, link in parser.links:
        if link.startswith("#"):
            assert f"id='{link[1:]}'" in text
            continue
        assert "://" not in link and not link.startswith("/"), link
        assert (out / link).is_file(), link
    exrs = [link for _, link in parser.links if link.endswith(".exr")]
    assert "scenes/box/gi.exr" in exrs and "previews/phong.exr" in exrs
    assert "Tiny box" in text and "What Tiny box shows." in text and "one bounce" in text
    assert "left out (--no-fits)" in text
    assert "halftone/methods.png" in images and "floyd-steinberg" in text


def test01_halftone_section_ranks_error_diffusion_above_threshold(tiny_report):
    out, _ = tiny_report
    figures = json.loads((out / "report.json").read_text())["halftone"]["figures"]
    assert set(figures) >= {"threshold", "bayer", "blue-noise", "floyd-steinberg", "atkinson"}
    assert figures["floyd-steinberg"] < figures["threshold"]


def test02_renders_carry_their_settings(tiny_report):
    out, _ = tiny_report
    image, _, meta = read_exr(out / "scenes" / "box" / "gi.exr")
    assert image.shape == (16, 16, 3)
    assert meta["manifest"] == "box" and meta["render"] == "gi" and meta["quality"] == "preview"
    assert meta["spp"] == 4 and meta["integrator"] == {"type": "path", "max_depth": -1}
    assert meta["parameters"] == {"resx": 16, "resy": 16}


def test03_comparison_figures(tiny_report):
    out, _ = tiny_report
    data = json.loads((out / "report.json").read_text())
    comparisons = {(c["manifest"], c["a"], c["b"]): c for c in data["comparisons"]}
    assert set(comparisons) == {("box", "direct", "gi"), ("other", "x", "box/gi")}
    figures = comparisons[("box", "direct", "gi")]["figures"]
    assert all(math.isfinite(figures[k]) for k in ("rmse", "relmse", "delta_e_mean", "delta_e_p95"))
    assert figures["delta_e_mean"] > 1.0  # indirect light is visible
    assert (out / comparisons[("other", "x", "box/gi")]["delta_e_png"]).is_file()


def test03_one_progress_bar_for_the_report_in_a_log(tiny_report):
    """Not on a terminal: plain lines of one bar counting k/N renders, N the renders made; no bar per render."""
    out, _ = tiny_report
    text = TINY_LOG[0]
    data = json.loads((out / "report.json").read_text())
    made = len(data["renders"]) + len(data["previews"])
    assert made == 4 + 2 and "\r" not in text
    lines = text.splitlines()
    bars = [BAR.match(line) for line in lines if BAR.match(line)]
    assert [int(b[1]) for b in bars] == list(range(1, made + 1))  # one line per tenth: each k of 6
    assert {int(b[2]) for b in bars} == {made}
    assert "4 scene renders and 2 material previews" in lines[0]
    # what ran shows in the bar: the render's name, its passes and its error (gi: 4 passes of 1 spp)
    assert any(re.search(r"\] 2/6 renders, .*box \[gi\] pass 4/4, E \d", line) for line in lines)
    assert any(line.endswith(", preview blinnphong") for line in lines if BAR.match(line))  # 1 pass: no count
    # every pass count belongs to the one bar: no render draws a bar of its own
    assert all(BAR.match(line) for line in lines if re.search(r"pass \d+/\d+", line))
    # the one-line summaries per render stay, as whole lines
    assert sum(bool(re.match(r"report: \w+ \[\w+\]: 16×16, \d spp, ", line)) for line in lines) == 4
    assert lines[-1].startswith("report: report written in ")


def test03_one_progress_bar_redrawn_on_a_terminal(tmp_path):
    """On a terminal: one bar redrawn with \\r, the summary lines printed above it, a newline at the end."""
    manifests = library(tmp_path / "scenes", box=manifest("box", [
        {"label": "direct", "integrator": {"type": "path", "max_depth": 2}},
        {"label": "gi", "integrator": {"type": "path", "max_depth": -1}, "spp": {"preview": 4}}]))
    terminal = Terminal()
    build_report(tmp_path / "out", manifests=manifests, previews=False, fits=False, progress=terminal)
    text = terminal.getvalue()
    assert text.count("\r") > 4 and text.endswith("\n")
    drawn = [part.rstrip() for line in text.split("\n") for part in line.split("\r")[1:]]
    bars = [part for part in drawn if part.startswith("report: [")]
    assert bars and all(BAR.match(part)[2] == "2" for part in bars)  # one bar: 2 renders, no other count
    assert [int(BAR.match(part)[1]) for part in bars] == sorted(int(BAR.match(part)[1]) for part in bars)
    assert BAR.match(bars[-1])[1] == "2" and any("box [gi] pass 3/4, E " in part for part in bars)
    assert all(part.startswith("report: [") for part in drawn if re.search(r"pass \d+/\d+", part))
    # a summary line overwrites the bar (\r, padded) and ends with a newline; the bar is redrawn below it
    summary = re.search(r"\r(report: box \[gi\]: 16×16, 4 spp, [^\r\n]*)\n\rreport: \[", text)
    assert summary and len(summary[1]) >= len(bars[0])


def test03_progress_bar_counts_the_fits_step_and_logs_long_renders(monkeypatch):
    from pbrmodels.report import progress_bar

    assert progress_bar(None, 3, fits=True) is None
    log = io.StringIO()
    bar = progress_bar(log, 3, fits=True)
    bar.describe("box [gi] pass 1/64")  # not a terminal: no line before a minute has passed ...
    assert log.getvalue() == ""
    monkeypatch.setattr(bar, "log_seconds", 0.0)
    bar.describe("box [gi] pass 2/64")  # ... then one line while the description changes
    print("a summary", file=bar)
    bar.close()
    assert log.getvalue().splitlines() == ["report: [..............................] 0/4 renders + fits, 0 s, "
                                           "box [gi] pass 2/64", "a summary"]


def test04_bad_manifest_fails_before_rendering(tmp_path):
    manifests = library(tmp_path / "scenes",
                        ok=manifest("ok", [{"label": "a", "integrator": {"type": "path"}}]),
                        bad=manifest("bad", [{"label": "b", "integrator": {"type": "nosuch"}}]))
    with pytest.raises(UserError, match=r"scene 'bad', render 'b': cannot create integrator 'nosuch'"):
        build_report(tmp_path / "out", manifests=manifests, previews=False, fits=False, progress=None)
    assert not (tmp_path / "out" / "scenes").exists() and not (tmp_path / "out" / "index.html").exists()


def test04_compared_sizes_must_match(tmp_path):
    small = manifest("small", [{"label": "a", "integrator": {"type": "path"}}], compare=[["a", "big/b"]])
    big = manifest("big", [{"label": "b", "integrator": {"type": "path"}}],
                   parameters={"preview": {"resx": 20, "resy": 16}})
    manifests = library(tmp_path / "scenes", small=small, big=big)
    with pytest.raises(UserError, match=r"different size \(16×16 and 20×16\)"):
        build_report(tmp_path / "out", manifests=manifests, previews=False, fits=False, progress=None)


def test04_nothing_to_report_is_an_error(tmp_path, monkeypatch):
    with pytest.raises(UserError, match="nothing to report"):
        build_report(tmp_path / "out", manifests={}, previews=False, fits=False, progress=None)
    assert not (tmp_path / "out" / "index.html").exists()
    # an installation without its scene library (the bug of a wheel without package data)
    monkeypatch.setattr(scene_library, "DATA_SCENES", tmp_path / "empty")
    monkeypatch.delenv("PBRMODELS_SCENE_PATH", raising=False)
    with pytest.raises(UserError, match="the scene library is empty"):
        build_report(tmp_path / "out2", progress=None)
    assert not (tmp_path / "out2" / "index.html").exists()


def test05_fit_table_shows_real_fits():
    """A Lambert fit to Mitsuba's ``diffuse`` recovers its albedo; the page's table shows those values."""
    from pbrmodels.fits.defaults import default_fits
    from pbrmodels.report import Report, page

    rows = default_fits(references=[{"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.2, 0.4, 0.6]}}],
                        models=("lambert",))
    assert [r["model"] for r in rows] == ["lambert"] and rows[0]["converged"]
    assert rows[0]["kd"] == pytest.approx([0.2, 0.4, 0.6], abs=1e-3)
    html = page(Report(out_dir=Path("."), quality="preview", fits=rows))
    table = html[html.index("<h2 id='fits'>"):]
    assert "<td>lambert</td>" in table and "<code>[0.2, 0.4, 0.6]</code>" in table


def test06_cli_errors(tmp_path, capsys):
    assert cli.main(["report", "--out", str(tmp_path / "o"), "--scene", "no_such_scene"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown scene 'no_such_scene'" in err and "cornell_box" in err
    (tmp_path / "file").write_text("")
    assert cli.main(["report", "--out", str(tmp_path / "file" / "o")]) == 2
    assert "cannot write to" in capsys.readouterr().err


def test07_page_escapes_every_value():
    """The page is a Jinja2 template with autoescaping: markup and quotes in any value stay text,
    in element content and in attributes alike."""
    from pbrmodels.report import Report, page

    hostile = "<img src=x onerror=alert(1)> 'quoted' & \"double\""
    html = page(Report(out_dir=Path("."), quality="preview", fits=[{"model": hostile, "kd": [0.1, hostile]}],
                       fit_note=hostile, preview_note=hostile))
    assert "<img src=x" not in html and "onerror=alert(1)> 'quoted'" not in html
    assert "&lt;img src=x onerror=alert(1)&gt; &#39;quoted&#39; &amp; &#34;double&#34;" in html
    assert "<td><code>[0.1, &#34;&lt;img" in html  # a list is JSON in code, escaped once
