"""The material preview: every plugin beside its Mitsuba reference.

:func:`render_previews` renders :data:`pbrmodels.scenes.builtin.PREVIEW_MATERIALS`
in the :func:`~pbrmodels.scenes.builtin.material_preview` scene and writes, per
material, a float32 EXR (with its parameters, variant, spp, seed and package
versions in the header) and an sRGB PNG, plus one labelled contact sheet.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from pbrmodels.base.atomic import ensure_writable, transactional, write_text
from pbrmodels.base.errors import UserError
from pbrmodels.images.exr import write_exr
from pbrmodels.images.imaging import contact_sheet, write_png
from pbrmodels.base.progress import ProgressBar
from pbrmodels.rendering.render import SceneRecipe, render_converged
from pbrmodels.scenes.builtin import PREVIEW_MATERIALS, material_preview


@transactional  # a failed or interrupted run leaves out_dir as it was
def render_previews(out_dir: str | Path, *, spp: int = 128, resolution: tuple[int, int] = (320, 240),
                    variant: str = "llvm_ad_rgb", seed: int = 0, materials: dict | None = None,
                    progress=sys.stderr, executor=None) -> dict[str, dict]:
    """Render each material and write ``<name>.exr``, ``<name>.png`` and
    ``contact_sheet.png`` into ``out_dir``.

    Returns ``{name: {"exr": path, "png": path, "metadata": {...}}}``. The
    output folder is checked for writability before anything is rendered.
    ``executor`` (:mod:`pbrmodels.rendering.distributed`) runs the render passes, the
    scene sent as a :class:`~pbrmodels.rendering.render.SceneRecipe`; in-process by default.
    ``progress`` receives one line per material; when it is the report's
    bar (:func:`pbrmodels.report.progress_bar`), each material is one step
    of it and the passes of its render show in the bar's description.
    """
    materials = preview_materials(materials)
    if not materials:
        raise UserError("no materials to render")
    out_dir = ensure_writable(out_dir, directory=True)
    import pbrmodels

    pbrmodels.set_variant(variant)  # before building scenes: transforms need a variant
    bar = progress if isinstance(progress, ProgressBar) else None  # a plain stream gets lines only
    results: dict[str, dict] = {}
    tiles, labels = [], []
    for i, (name, bsdf) in enumerate(materials.items(), 1):
        start = time.perf_counter()
        scene = (SceneRecipe.of(material_preview, bsdf=bsdf, resolution=list(resolution))
                 if executor is not None and executor.distributed else material_preview(bsdf, resolution))
        if bar:
            bar.describe(f"preview {name}")
        result = render_converged(scene, spp=spp, seed=seed, variant=variant, executor=executor,
                                  progress=bar, label=f"preview {name}")
        image, meta = result.image, result.metadata
        meta = {"scene": "material_preview", "plugin": bsdf["type"], "parameters": bsdf, **meta}
        exr = write_exr(out_dir / f"{name}.exr", image, meta, layers=result.layers or None)  # + stderr layer
        png = write_png(out_dir / f"{name}.png", image)
        results[name] = {"exr": str(exr), "png": str(png), "metadata": meta}
        tiles.append(image)
        labels.append(f"{name}  {_short(bsdf)}")
        if progress:
            print(f"[{i}/{len(materials)}] {name}: {time.perf_counter() - start:.1f} s -> {exr}", file=progress)
        if bar:
            bar.step()
    write_png(out_dir / "contact_sheet.png", contact_sheet(tiles, labels, columns=3))
    write_text(out_dir / "previews.json", json.dumps(results, indent=2))
    return results


def preview_materials(materials: dict | None = None) -> dict:
    """The materials :func:`render_previews` renders: ``materials``, or
    :data:`~pbrmodels.scenes.builtin.PREVIEW_MATERIALS` when it is ``None``."""
    return PREVIEW_MATERIALS if materials is None else materials


def _short(bsdf: dict) -> str:
    keys = [k for k in ("n", "m", "alpha", "material") if k in bsdf]
    return " ".join(f"{k}={bsdf[k]}" for k in keys)
