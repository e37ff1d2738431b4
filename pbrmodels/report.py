"""The report: every scene of the library, the material previews and the
default fits, rendered and compared, on one HTML page (the main job).

:func:`build_report` renders each manifest of :mod:`pbrmodels.scene_library`
at the chosen quality (every render as a float32 EXR with its metadata and an
sRGB PNG), computes each comparison the manifests ask for (RMSE, relMSE,
ΔE2000 mean and 95th percentile, a false-colour ΔE2000 map and the image
B − A), renders the material previews (:func:`pbrmodels.preview.render_previews`),
adds the default fits when :mod:`pbrmodels.fits` offers them (see
:func:`default_fit_rows`), and writes ``DIR/index.html`` and
``DIR/report.json``. Layout of ``DIR``::

    index.html  report.json
    scenes/<manifest>/<label>.exr, <label>.png
    scenes/<manifest>/<A>__vs__<B>.delta_e.png, <A>__vs__<B>.b_minus_a.png
    previews/<material>.exr, .png, contact_sheet.png, previews.json

Everything a manifest names (XML files, plugins, integrator parameters,
compared labels and their image sizes) is checked before the first render,
so a broken manifest fails in seconds with a one-line message; the page is
written last, atomically, so an interrupted run leaves the previous
``index.html`` in place.
"""

from __future__ import annotations

import datetime
import html
import json
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pbrmodels.atomic import copy_file, ensure_writable, make_dirs, transactional, write_text
from pbrmodels.compare import ImageDifference, compare_images, false_colour
from pbrmodels.errors import UserError
from pbrmodels.limits import check_render
from pbrmodels.exr import write_exr
from pbrmodels.imaging import write_png
from pbrmodels.scene_library import (DATA_SCENES, QUALITIES, Comparison, Manifest, Render, discover, resolve,
                                     scene_dirs)

#: Material preview settings per quality (keyword arguments of render_previews).
PREVIEW_SETTINGS = {
    "preview": {"spp": 128, "resolution": (320, 240)},
    "final": {"spp": 1024, "resolution": (640, 480)},
}

#: The variant of the material previews.
PREVIEW_VARIANT = "llvm_ad_rgb"


@dataclass
class RenderResult:
    manifest: Manifest
    render: Render
    image: np.ndarray
    exr: Path
    png: Path
    metadata: dict


@dataclass
class ComparisonResult:
    manifest: Manifest
    comparison: Comparison
    a: RenderResult
    b: RenderResult
    difference: ImageDifference | None
    delta_e_png: Path | None = None
    b_minus_a_png: Path | None = None
    note: str = ""


@dataclass
class Report:
    out_dir: Path
    quality: str
    renders: dict = field(default_factory=dict)          # (manifest, label) -> RenderResult
    comparisons: list = field(default_factory=list)      # ComparisonResult
    previews: dict | None = None
    preview_note: str = ""
    fits: list | None = None
    fit_note: str = ""
    halftone: dict | None = None                          # {"source", "sheet", "figures": {method: mse}}
    sweep_plots: list = field(default_factory=list)      # copies of the committed sweep's figures
    measured: list | None = None                          # --measured: pbrmodels.fits.measured_previews
    seconds: float = 0.0


# ---------------------------------------------------------------- checks before rendering

def select_manifests(manifests: dict[str, Manifest], names: list[str] | None) -> list[Manifest]:
    """The manifests to render: all, or those ``names`` (:class:`UserError` for an unknown one)."""
    if not names:
        return list(manifests.values())
    unknown = [n for n in names if n not in manifests]
    if unknown:
        raise UserError(f"unknown scene{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
                        f"the scene library has: {', '.join(manifests)}")
    return [manifests[n] for n in manifests if n in names]


def check_manifests(selected: list[Manifest], manifests: dict[str, Manifest], quality: str) -> dict:
    """Load every scene and integrator the selected manifests use (plugins,
    parameters, files), resolve their comparisons and check that the
    compared images have equal sizes. Returns {(manifest, label): (width, height)}."""
    import pbrmodels
    from pbrmodels.render import load_integrator, load_scene

    sizes = {}
    for manifest in selected:
        try:
            pbrmodels.set_variant(manifest.variant)
        except ValueError as error:
            raise UserError(f"scene manifest {str(manifest.path)!r}: {error}") from None
        for render in manifest.renders:
            where = f"scene {manifest.name!r}, render {render.label!r}"
            try:
                scene = load_scene(render.scene, manifest.parameters_for(render, quality))
                load_integrator(render.integrator)
                spp = manifest.spp_for(render, quality)  # bounded with the film's size (pbrmodels.limits)
                check_render(*scene.sensors()[0].film().crop_size(), spp if spp is not None else 1)
            except UserError as error:
                raise UserError(f"{where}: {error}") from None
            sizes[(manifest.name, render.label)] = tuple(int(v) for v in scene.sensors()[0].film().crop_size())
    for manifest in selected:
        for c in manifest.compare:
            (ma, ra), (mb, rb) = resolve(c.a, manifest, manifests), resolve(c.b, manifest, manifests)
            sa, sb = sizes.get((ma.name, ra.label)), sizes.get((mb.name, rb.label))
            if sa and sb and sa != sb:
                raise UserError(f"scene manifest {str(manifest.path)!r}: compare {c.a!r} with {c.b!r}: "
                                f"images of different size ({sa[0]}×{sa[1]} and {sb[0]}×{sb[1]})")
    return sizes


# ---------------------------------------------------------------- the report

@transactional  # a failed or interrupted report leaves out_dir as it was
def build_report(out_dir, *, quality: str = "preview", scenes: list[str] | None = None, seed: int = 0,
                 previews: bool = True, fits: bool = True, manifests: dict[str, Manifest] | None = None,
                 preview_options: dict | None = None, progress=sys.stderr, target_error: float | None = None,
                 max_spp: int | None = None, max_time: float | None = None, executor=None,
                 measured=None, measured_options: dict | None = None) -> Path:
    """Render, compare and write ``out_dir/index.html``; returns its path.

    ``scenes`` restricts the report to those manifest names; ``manifests``
    replaces the scene library (tests); ``preview_options`` overrides the
    keyword arguments of :func:`~pbrmodels.preview.render_previews`
    (``spp``, ``resolution``, ``materials``); ``progress`` receives one line
    per step (``None``: silent). Each scene render runs in passes
    (:func:`pbrmodels.render.render_converged`) until the manifest's target
    error at this quality (``target_error`` replaces it for every render),
    its spp, ``max_spp`` or ``max_time`` seconds; ``executor`` (a
    :mod:`pbrmodels.distributed` executor) runs the passes, in-process by default.
    ``measured`` (a folder of MERL and RGL-EPFL files) adds the measured materials beside
    their fitted models (:func:`pbrmodels.fits.measured_previews.measured_previews`;
    ``measured_options`` overrides its ``models``, ``resolution``, ``spp``).
    """
    if quality not in QUALITIES:
        raise UserError(f"quality must be one of {', '.join(QUALITIES)}, got {quality!r}")
    out_dir = ensure_writable(out_dir, directory=True)
    start = time.perf_counter()
    if manifests is None:
        manifests = discover()
        if not manifests:
            raise UserError("the scene library is empty (no manifest in "
                            + ", ".join(map(str, scene_dirs())) + "): is pbrmodels installed with its data?")
    selected = select_manifests(manifests, scenes)
    if not (selected or previews or fits or measured is not None):
        raise UserError("nothing to report: no scenes, --no-previews and --no-fits")
    check_manifests(selected, manifests, quality)
    if measured is not None:
        from pbrmodels.fits.measured_previews import measured_files, measured_reference

        for path in measured_files(measured):  # a missing or empty folder, a bad file: one line before any render
            measured_reference(path)
    preview_settings = {**PREVIEW_SETTINGS[quality], **(preview_options or {})}
    scene_renders = sum(len(m.renders) for m in selected)
    from pbrmodels.preview import preview_materials

    preview_renders = len(preview_materials(preview_settings.get("materials"))) if previews else 0
    _say(progress, f"checked {len(selected)} scene manifests: {scene_renders} scene renders and "
                   f"{preview_renders} material previews to render")  # after: a bad one gives one line only
    report = Report(out_dir=out_dir, quality=quality)
    bar = progress_bar(progress, scene_renders + preview_renders, fits=fits, measured=measured is not None)
    log = bar or progress  # lines printed above the bar
    try:
        # ------------------------------------------------ scenes
        for manifest in selected:
            for render in manifest.renders:
                if bar:
                    bar.describe(f"{manifest.name} [{render.label}]")
                result = render_one(manifest, render, out_dir, quality, seed, log,
                                    {"target_error": target_error, "max_spp": max_spp, "max_time": max_time},
                                    executor)
                report.renders[(manifest.name, render.label)] = result
                if bar:
                    bar.step()
        for manifest in selected:
            for c in manifest.compare:
                report.comparisons.append(compare_one(manifest, c, manifests, report.renders, out_dir))

        # ------------------------------------------------ material previews
        if previews:
            from pbrmodels.preview import render_previews

            options = preview_settings
            _say(log, f"material previews: {options['spp']} spp, {options['resolution'][0]}×{options['resolution'][1]}")
            report.previews = render_previews(out_dir / "previews", variant=PREVIEW_VARIANT, seed=seed,
                                              progress=log, executor=executor, **options)
        else:
            report.preview_note = "left out (--no-previews)"

        # ------------------------------------------------ halftoning
        if report.previews:
            _say(log, "halftoning a material preview")
            if bar:
                bar.describe("halftoning")
            report.halftone = halftone_section(report.previews, out_dir / "halftone")

        # ------------------------------------------------ fits
        if fits:
            _say(log, "default fits")
            if bar:
                bar.describe("default fits")
            report.fits, report.fit_note = default_fit_rows(quality)
            report.sweep_plots = copy_sweep_plots(out_dir / "fits")
            if bar:
                bar.step()
        else:
            report.fit_note = "left out (--no-fits)"

        # ------------------------------------------------ measured materials
        if measured is not None:
            from pbrmodels.fits.measured_previews import measured_previews

            if bar:
                bar.describe("measured materials")
            options = {**PREVIEW_SETTINGS[quality], **(measured_options or {})}
            report.measured = measured_previews(measured, out_dir / "measured", seed=seed, variant=PREVIEW_VARIANT,
                                                progress=lambda text: _say(log, text), **options)
            if bar:
                bar.step()
    finally:
        if bar:
            bar.close()  # on a terminal, an error or the last line starts on a line of its own

    if not (report.renders or report.previews or report.fits or report.measured):
        raise UserError("nothing to report: no scene was rendered, no material preview, no fit")
    report.seconds = time.perf_counter() - start
    write_text(out_dir / "report.json", json.dumps(report_json(report), indent=2))
    index = write_text(out_dir / "index.html", page(report))
    _say(progress, f"report written in {report.seconds:.0f} s: {index}")
    return index


def progress_bar(progress, renders: int, *, fits: bool = False, measured: bool = False):
    """The report's one progress bar on the text stream ``progress`` (``None``: no bar).

    It counts the report's renders (every scene render and every material
    preview) done of those planned, plus one step for the default fits and
    one for the measured materials when the report has them
    (``report: [####......] 7/24 renders + fits, 3 min, ...``). After the
    count it shows what runs now: a render's name and, for a render of
    several passes, its passes done of planned and its estimated error
    (``cornell_box [gi] pass 12/256, E 0.031 (target 0.025)``). The outer
    count is renders, not passes, because a render with a target error
    stops when it reaches it: the number of its passes, and so of the
    report's, is not known in advance.

    On a terminal the bar is redrawn in place with ``\\r`` and the report's
    one-line summaries are printed above it; on another stream (a file, a
    CI log) it is a plain line per tenth of the count, and at least one a
    minute during a long render. Text written to the bar (``print(...,
    file=bar)``) is such a line above it. In-process and on Dask workers
    alike: the passes are merged, and counted, in the process that draws it.

    Parameters
    ----------
    progress : text stream or None
        Where the bar is drawn, usually ``sys.stderr``.
    renders : int
        The renders planned (scene renders and material previews).
    fits, measured : bool
        Whether the report has the default fits / the measured materials
        (one step each).

    Returns
    -------
    pbrmodels.progress.ProgressBar or None
    """
    from pbrmodels.progress import ProgressBar

    if progress is None:
        return None
    unit = " + ".join(["renders"] + ["fits"] * fits + ["measured"] * measured)
    return ProgressBar(progress, "report", renders + fits + measured, unit=unit, quiet_seconds=0.0)


def render_one(manifest: Manifest, render: Render, out_dir: Path, quality: str, seed: int, progress,
               limits: dict | None = None, executor=None) -> RenderResult:
    """Render one manifest entry to ``scenes/<manifest>/<label>.exr`` (with its
    standard-error layer) and ``.png``; ``limits`` may hold ``target_error``
    (replacing the manifest's), ``max_spp`` and ``max_time``."""
    from pbrmodels.render import render_converged

    import pbrmodels

    limits = limits or {}
    pbrmodels.set_variant(manifest.variant)
    spp = manifest.spp_for(render, quality)
    target = limits.get("target_error") or manifest.target_error_for(render, quality)
    parameters = manifest.parameters_for(render, quality)
    name = f"{manifest.name} [{render.label}]"
    result = render_converged(render.scene, parameters=parameters, integrator=render.integrator, seed=seed,
                              spp=spp, target_error=target, max_spp=limits.get("max_spp"),
                              max_time=limits.get("max_time"), executor=executor, progress=progress, label=name)
    image, meta = result.image[..., :3], result.metadata
    folder = out_dir / "scenes" / manifest.name
    make_dirs(folder)  # recorded: an interrupted report removes it again
    metadata = {"scene": render.scene.name, "manifest": manifest.name, "render": render.label,
                "integrator": render.integrator, "parameters": parameters, "quality": quality, **meta}
    exr = write_exr(folder / f"{render.label}.exr", image, metadata, layers=result.layers or None)
    png = write_png(folder / f"{render.label}.png", image)
    _say(progress, f"{name}: {meta['resolution'][0]}×{meta['resolution'][1]}, {meta['spp']} spp, "
                   f"{meta['seconds']:.1f} s, {error_text(meta)}")
    return RenderResult(manifest, render, image, exr, png, metadata)


def error_text(meta: dict) -> str:
    """The achieved error of a render (:mod:`pbrmodels.convergence`) and its target, in words."""
    error = meta.get("error")
    text = "error not estimated" if error is None else f"error {error:.2g}"
    if meta.get("target_error") is not None:
        text += f" (target {meta['target_error']:g}{'' if meta.get('target_reached') else ', not reached'})"
    return text


def compare_one(manifest: Manifest, c: Comparison, manifests: dict, renders: dict, out_dir: Path) -> ComparisonResult:
    """ΔE2000 map, B − A image and figures of one comparison of ``manifest``."""
    (ma, ra), (mb, rb) = resolve(c.a, manifest, manifests), resolve(c.b, manifest, manifests)
    a, b = renders.get((ma.name, ra.label)), renders.get((mb.name, rb.label))
    if a is None or b is None:
        missing = c.a if a is None else c.b
        return ComparisonResult(manifest, c, a, b, None, note=f"{missing} was not rendered (scene not selected)")
    diff, de = compare_images(a.image, b.image, (c.a, c.b))
    stem = f"{_file_label(c.a)}__vs__{_file_label(c.b)}"
    folder = out_dir / "scenes" / manifest.name
    de_png = write_png(folder / f"{stem}.delta_e.png", false_colour(de), linear=False)
    add_png = write_png(folder / f"{stem}.b_minus_a.png", np.clip(b.image - a.image, 0.0, None))
    return ComparisonResult(manifest, c, a, b, diff, de_png, add_png)


def _file_label(ref: str) -> str:
    return ref.replace("/", "-")


# ---------------------------------------------------------------- halftoning

def halftone_section(previews: dict, out_dir: Path) -> dict:
    """Every halftoning method on the first material preview (2 levels,
    serpentine), as a sheet with each method's eye-filtered MSE."""
    from pbrmodels import halftone
    from pbrmodels.exr import read_exr
    from pbrmodels.imaging import write_png

    name, entry = next(iter(previews.items()))
    tone = halftone.to_tone(read_exr(entry["exr"])[0], linear=True)
    sheet, results = halftone.methods_sheet(tone, levels=2, serpentine=True)
    make_dirs(out_dir)
    path = write_png(out_dir / "methods.png", sheet)
    return {"source": name, "sheet": path, "figures": {method: mse for method, _, mse in results}}


# ---------------------------------------------------------------- fits (hook)

#: The committed default sweep (``pbrmodels fit-sweep --config default --out data/fits``): in a source
#: checkout only; the wheel does not ship ``data/fits`` (:mod:`pbrmodels.datafiles`), and the page then
#: leaves its figures out.
DATA_FITS = DATA_SCENES.parent / "fits"


def copy_sweep_plots(out_dir: Path) -> list[Path]:
    """Copy the committed sweep's figures next to the page (links stay relative)."""
    plots = sorted(DATA_FITS.glob("*.png"))
    if plots:
        make_dirs(out_dir)
    return [copy_file(p, out_dir / p.name) for p in plots]


def default_fit_rows(quality: str) -> tuple[list[dict] | None, str]:
    """The default fits for the report's table: the hook to :mod:`pbrmodels.fits`.

    Calls ``pbrmodels.fits.default_fits(quality=...)`` when that function
    exists; it returns a list of flat dictionaries (one row each: model,
    reference, fitted parameters, losses, ΔE ...), shown as a table with one
    column per key. Returns ``(rows, note)``; ``rows`` is ``None`` and
    ``note`` says why when there is no such entry point yet.
    """
    try:
        from pbrmodels import fits
    except ImportError as error:  # pragma: no cover - fits is part of the package
        return None, f"pbrmodels.fits cannot be imported: {error}"
    entry = getattr(fits, "default_fits", None)
    if entry is None:
        return None, "pbrmodels.fits has no default_fits() entry point yet: no fit table"
    rows = entry(quality=quality)
    return [dict(r) for r in rows], ""


# ---------------------------------------------------------------- JSON and HTML

def report_json(report: Report) -> dict:
    """Everything the page shows, as data."""
    return {
        "quality": report.quality,
        "seconds": round(report.seconds, 1),
        "renders": [{"manifest": m, "label": label, "exr": _rel(r.exr, report), "png": _rel(r.png, report),
                     "metadata": r.metadata} for (m, label), r in report.renders.items()],
        "comparisons": [{"manifest": c.manifest.name, "a": c.comparison.a, "b": c.comparison.b,
                         "caption": c.comparison.caption,
                         "figures": c.difference.as_dict() if c.difference else None,
                         "delta_e_png": _rel(c.delta_e_png, report) if c.delta_e_png else None,
                         "b_minus_a_png": _rel(c.b_minus_a_png, report) if c.b_minus_a_png else None,
                         "note": c.note} for c in report.comparisons],
        "previews": {k: {**v, "exr": _rel(Path(v["exr"]), report), "png": _rel(Path(v["png"]), report)}
                     for k, v in (report.previews or {}).items()},
        "halftone": ({**report.halftone, "sheet": _rel(Path(report.halftone["sheet"]), report)}
                     if report.halftone else None),
        "fits": report.fits,
        "fit_note": report.fit_note,
        "measured": report.measured,
    }


def _rel(path: Path, report: Report) -> str:
    return Path(path).resolve().relative_to(report.out_dir.resolve()).as_posix()


_CSS = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1240px; padding: 0 20px 40px;
       color: #1d1d1f; background: #f4f4f2; }
h1 { margin: 28px 0 4px; } h2 { margin: 40px 0 6px; border-bottom: 1px solid #ccc; padding-bottom: 4px; }
h3 { margin: 22px 0 8px; font-size: 16px; }
.meta { color: #555; font-size: 13px; }
.grid { display: flex; flex-wrap: wrap; gap: 14px; align-items: flex-start; }
figure { margin: 0; background: #fff; border: 1px solid #ddd; border-radius: 4px; padding: 8px;
         width: min-content; }
figure img { display: block; background: #222; outline: 1px solid #bbb; }
figcaption { font-size: 13px; margin-top: 6px; min-width: 180px; }
figcaption b { display: block; }
code { font-size: 12px; background: #ecece8; padding: 1px 4px; border-radius: 3px; word-break: break-all; }
table { border-collapse: collapse; background: #fff; font-size: 13px; margin: 8px 0; }
td, th { border: 1px solid #ddd; padding: 4px 8px; text-align: left; vertical-align: top; }
th { background: #ecece8; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.note { color: #8a5a00; }
nav a { margin-right: 12px; }
"""


def page(report: Report) -> str:
    """The HTML of ``index.html`` (relative links only)."""
    import pbrmodels

    e = html.escape
    manifests = []
    for (name, _), r in report.renders.items():
        if r.manifest not in manifests:
            manifests.append(r.manifest)
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    out = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
           f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
           f"<title>pbrmodels report ({e(report.quality)})</title><style>{_CSS}</style></head><body>",
           "<h1>pbrmodels: empirical illumination models next to physically based references</h1>",
           f"<p class='meta'>Quality <b>{e(report.quality)}</b> · generated {e(now)} in "
           f"{report.seconds:.0f} s · every image links to its PNG, every EXR (float32, linear, with its "
           f"settings in the header) is beside it · differences: ΔE2000 (CIELAB, D65) with B the reference.</p>",
           "<nav>" + "".join(f"<a href='#{e(m.name)}'>{e(m.name)}</a>" for m in manifests)
           + "<a href='#previews'>material previews</a>"
           + ("<a href='#halftone'>halftoning</a>" if report.halftone else "") + "<a href='#fits'>fits</a>"
           + ("<a href='#summary'>differences at a glance</a>" if report.comparisons else "") + "</nav>"]

    out.append(_summary_html(report))

    # ---------------------------------------------------- scenes
    for m in manifests:
        out.append(f"<h2 id='{e(m.name)}'>{e(m.title)}</h2><p>{e(m.description)}</p>")
        out.append(f"<p class='meta'>Scene <code>{e(str(_short_path(m.renders[0].scene)))}</code>, "
                   f"manifest <code>{e(str(_short_path(m.path)))}</code>, variant {e(m.variant)}.</p>")
        out.append("<div class='grid'>")
        for render in m.renders:
            r = report.renders[(m.name, render.label)]
            md = r.metadata
            out.append(
                f"<figure><a href='{e(_rel(r.png, report))}'><img src='{e(_rel(r.png, report))}' "
                f"width='{md['resolution'][0]}' height='{md['resolution'][1]}' alt='{e(render.title)}'></a>"
                f"<figcaption><b>{e(render.title)}</b>{e(render.caption)}<br>"
                f"<code>{e(json.dumps(render.integrator))}</code><br>"
                f"{md['spp']} spp, seed {md['seed']}, {md['seconds']:.1f} s, {e(error_text(md))} · "
                f"<a href='{e(_rel(r.exr, report))}'>EXR</a></figcaption></figure>")
        out.append("</div>")
        comps = [c for c in report.comparisons if c.manifest is m]
        for c in comps:
            out.append(_comparison_html(c, report))

    # ---------------------------------------------------- previews
    out.append("<h2 id='previews'>Material previews: every plugin beside its Mitsuba reference</h2>")
    if report.previews:
        out.append("<p>Each material on a sphere over a gray Lambertian floor, lit by a point light and a dim "
                   "uniform sky (<code>pbrmodels.scenes.material_preview</code>, <code>path</code> with "
                   "max_depth 3).</p>")
        sheet = report.out_dir / "previews" / "contact_sheet.png"
        if sheet.exists():
            out.append(f"<p><a href='{e(_rel(sheet, report))}'><img src='{e(_rel(sheet, report))}' "
                       f"alt='contact sheet' style='max-width:100%'></a></p>")
        out.append("<table><tr><th>material</th><th>plugin</th><th>parameters</th><th>spp</th><th>files</th></tr>")
        for name, p in report.previews.items():
            md = p["metadata"]
            params = {k: v for k, v in md.get("parameters", {}).items() if k != "type"}
            out.append(f"<tr><td>{e(name)}</td><td>{e(str(md.get('plugin', '')))}</td>"
                       f"<td><code>{e(json.dumps(params))}</code></td><td class='num'>{md.get('spp', '')}</td>"
                       f"<td><a href='{e(_rel(Path(p['png']), report))}'>PNG</a> "
                       f"<a href='{e(_rel(Path(p['exr']), report))}'>EXR</a></td></tr>")
        out.append("</table>")
    else:
        out.append(f"<p class='note'>Material previews {e(report.preview_note)}.</p>")

    # ---------------------------------------------------- halftoning
    if report.halftone:
        h = report.halftone
        out.append("<h2 id='halftone'>Halftoning</h2>"
                   f"<p>The <code>{e(h['source'])}</code> preview at two levels by every method of "
                   "<code>pbrmodels.halftone</code> (error diffusion in serpentine order), each with its MSE "
                   "after a Gaussian model of the eye (lower is better).</p>"
                   f"<p><a href='{e(_rel(Path(h['sheet']), report))}'><img src='{e(_rel(Path(h['sheet']), report))}' "
                   "alt='halftoning methods' style='max-width:100%'></a></p><table><tr><th>method</th>"
                   "<th>eye-filtered MSE</th></tr>"
                   + "".join(f"<tr><td>{e(k)}</td><td class='num'>{v:.3e}</td></tr>" for k, v in h["figures"].items())
                   + "</table>")

    # ---------------------------------------------------- fits
    out.append("<h2 id='fits'>Default fits</h2>")
    if report.fits:
        keys = list(dict.fromkeys(k for row in report.fits for k in row))
        out.append("<table><tr>" + "".join(f"<th>{e(k)}</th>" for k in keys) + "</tr>")
        for row in report.fits:
            out.append("<tr>" + "".join(_cell(row.get(k)) for k in keys) + "</tr>")
        out.append("</table>")
    else:
        out.append(f"<p class='note'>{e(report.fit_note or 'no fits')}.</p>")
    if report.sweep_plots:
        out.append("<p>The committed default sweep (<code>data/fits/</code>: 6 metals, glass and plastic, "
                   "Beckmann and GGX, 8 α, every model): fitted Blinn-Phong n against Walter's 2/α² − 2, "
                   "Torrance–Sparrow m against the identity, and fit error against α.</p><div class='grid'>"
                   + "".join(f"<figure><a href='{e(_rel(p, report))}'><img src='{e(_rel(p, report))}' "
                             f"width='420' alt='{e(p.stem)}'></a><figcaption>{e(p.stem)}</figcaption></figure>"
                             for p in report.sweep_plots) + "</div>")

    # ---------------------------------------------------- measured materials
    if report.measured:
        out.append(_measured_html(report))

    # ---------------------------------------------------- reproduce
    versions = pbrmodels.versions()
    out.append("<h2>Reproduce</h2><p><code>pbrmodels report --out DIR --quality "
               f"{e(report.quality)}</code>; one render: <code>pbrmodels render cornell_box --integrator gi "
               "--out gi.exr</code>; a comparison: <code>pbrmodels compare A.exr B.exr --out diff.png</code>.</p>"
               "<table><tr>" + "".join(f"<th>{e(k)}</th>" for k in versions) + "</tr><tr>"
               + "".join(f"<td>{e(v)}</td>" for v in versions.values()) + "</tr></table>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _measured_html(report: Report) -> str:
    """Each measured material's render beside its fitted models' renders, with ΔE2000."""
    e = html.escape
    out = ["<h2 id='measured'>Measured materials beside their fits</h2>",
           "<p>Each measured material in the material preview scene (a MERL table with the <code>merl</code> "
           "plugin, an RGL-EPFL file with Mitsuba's <code>measured</code> in the variant it needs), then every "
           "model fitted to it (a MERL table on its own bins, <code>--sample-set measured</code>; an RGL file on "
           "the default set, negative values set to 0; θ &lt; 80°), rendered at "
           "the same settings; ΔE2000 (mean and 95th percentile) of each fit's render against the measured "
           "one, and the fit's relative RMS error of f cos θo in BRDF space.</p>"]
    for m in report.measured:
        unit = "bins" if m.get("format", "MERL") == "MERL" else "direction pairs"
        out.append(f"<h3>{e(m['material'])}</h3><p class='meta'><code>{e(m['file'])}</code>, "
                   f"{m['samples']} {unit} fitted, {m['spp']} spp.</p><div class='grid'>")
        width, height = m["resolution"]
        png = _rel(Path(m["measured"]["png"]), report)
        out.append(f"<figure><a href='{e(png)}'><img src='{e(png)}' width='{width}' height='{height}' "
                   f"alt='{e(m['material'])}'></a><figcaption><b>measured</b>{e(m.get('format', 'MERL'))}"
                   f"{_artefacts_caption(m.get('artefacts'))}</figcaption></figure>")
        for f in m["fits"]:
            png = _rel(Path(f["png"]), report)
            heat = _rel(Path(f["delta_e_png"]), report)
            out.append(f"<figure><a href='{e(png)}'><img src='{e(png)}' width='{width}' height='{height}' "
                       f"alt='{e(f['model'])}'></a><figcaption><b>{e(f['model'])}</b>"
                       f"ΔE2000 mean {f['delta_e_mean']:.2f}, p95 {f['delta_e_p95']:.2f}<br>"
                       f"BRDF rel. RMS {f['rms_fitted']:.3f} · <a href='{e(heat)}'>ΔE map</a></figcaption></figure>")
        out.append("</div>")
    return "\n".join(out)


def _artefacts_caption(artefacts: dict | None) -> str:
    """An RGL file's treated artefacts, for its caption: the negative share per channel, the albedo clipped."""
    if not artefacts:
        return ""
    negative = "/".join(f"{v:.1%}" for v in artefacts["negative_fraction_fitted"])
    clipped = "/".join(f"{v:.1%}" for v in artefacts["clipped_fraction_fitted"])
    return f"<br>negative (set to 0), R/G/B: {negative}; albedo &gt; 1 (scaled): {clipped}"


def _comparison_html(c: ComparisonResult, report: Report) -> str:
    e = html.escape
    title = f"{c.comparison.a} vs {c.comparison.b}"
    if c.difference is None:
        return f"<h3>{e(title)}</h3><p class='note'>Not compared: {e(c.note)}.</p>"
    d = c.difference

    def fig(path: Path, caption: str, width: int) -> str:
        return (f"<figure><a href='{e(_rel(path, report))}'><img src='{e(_rel(path, report))}' width='{width}' "
                f"alt='{e(_text(caption))}'></a><figcaption>{caption}</figcaption></figure>")

    w = d.width
    parts = [f"<h3 id='{e(_anchor(c))}'>{e(title)}</h3><p>{e(c.comparison.caption)}</p><div class='grid'>",
             fig(c.a.png, f"<b>A: {e(c.comparison.a)}</b>", w),
             fig(c.b.png, f"<b>B (reference): {e(c.comparison.b)}</b>", w),
             fig(c.delta_e_png, "<b>ΔE2000 of A against B</b>viridis false colour; scale in the bar", w),
             fig(c.b_minus_a_png, "<b>B − A</b>linear, clipped at 0: what B has that A lacks", w),
             "</div>",
             "<table><tr><th>RMSE</th><th>relMSE</th><th>mean ΔE2000</th><th>95th pct ΔE2000</th></tr>"
             f"<tr><td class='num'>{d.rmse:.4g}</td><td class='num'>{d.relmse:.4g}</td>"
             f"<td class='num'>{d.delta_e_mean:.2f}</td><td class='num'>{d.delta_e_p95:.2f}</td></tr></table>"]
    return "".join(parts)


def _text(markup: str) -> str:
    """The plain text of a caption's HTML (for ``alt``): tags dropped, entities decoded."""
    return " ".join(html.unescape(re.sub(r"<[^>]*>", " ", markup)).split())


def _anchor(c: ComparisonResult) -> str:
    return f"{c.manifest.name}--{_file_label(c.comparison.a)}--{_file_label(c.comparison.b)}"


def _summary_html(report: Report) -> str:
    """One table with the figures of every comparison, linking to each."""
    e = html.escape
    rows = [c for c in report.comparisons if c.difference is not None]
    if not rows:
        return ""
    out = ["<h2 id='summary'>Differences at a glance</h2><table><tr><th>scene</th><th>A</th>"
           "<th>B (reference)</th><th>mean ΔE2000</th><th>95th pct ΔE2000</th><th>RMSE</th><th>relMSE</th></tr>"]
    for c in rows:
        d = c.difference
        out.append(f"<tr><td>{e(c.manifest.name)}</td><td><a href='#{e(_anchor(c))}'>{e(c.comparison.a)}</a></td>"
                   f"<td>{e(c.comparison.b)}</td><td class='num'>{d.delta_e_mean:.2f}</td>"
                   f"<td class='num'>{d.delta_e_p95:.2f}</td><td class='num'>{d.rmse:.4g}</td>"
                   f"<td class='num'>{d.relmse:.4g}</td></tr>")
    out.append("</table>")
    return "".join(out)


def _cell(value) -> str:
    if isinstance(value, float):
        return f"<td class='num'>{value:.4g}</td>"
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return f"<td class='num'>{value}</td>"
    if isinstance(value, (list, dict, tuple)):
        return f"<td><code>{html.escape(json.dumps(value, default=str))}</code></td>"
    return f"<td>{html.escape('' if value is None else str(value))}</td>"


def _short_path(path: Path) -> Path:
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve())
    except ValueError:
        return Path(path)


def _say(progress, text: str) -> None:
    if progress is not None:
        print(f"report: {text}", file=progress, flush=True)
