"""Image-space verification of a fit: the material preview scene rendered
with the reference and with the fitted plugin at equal settings, compared
by CIEDE2000.

Colour difference: both renders (linear sRGB, as Mitsuba's RGB variants
produce them) are clipped to [0, 1] — the range the PNGs show at exposure
0 — and compared per pixel with :func:`pbrmodels.images.compare.delta_E_2000`
(linear sRGB → CIE XYZ → CIELAB under D65 with colour-science, then
CIEDE2000, Sharma, Wu, Dalal 2005); the heat map is
:func:`pbrmodels.images.compare.false_colour` on a fixed 0 … 10 scale.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Defaults of ``--verify``: the preview's size, samples per pixel, seed.
RESOLUTION = (256, 192)
SPP = 64
SEED = 0
#: ΔE2000 mapped to the heat map's full scale.
HEAT_MAX = 10.0


def verify(reference: dict, fitted: dict, folder, *, resolution=RESOLUTION, spp: int = SPP,
           seed: int = SEED, variant: str = "llvm_ad_rgb") -> dict:
    """Render ``reference`` and ``fitted`` (both ``load_dict`` dictionaries,
    e.g. a fit result's ``bsdf``), write ``reference.exr``, ``fit.exr`` and
    ``delta_e.png`` into ``folder``; return the statistics and file names.

    Both renders use :func:`pbrmodels.scenes.builtin.material_preview` at the same
    resolution, spp and seed; a measured file that needs a spectral variant
    (:func:`~pbrmodels.fits.reference.sampling_variant`) is rendered in it,
    the fit in ``variant``.
    """
    from pbrmodels.images.compare import delta_E_2000, false_colour
    from pbrmodels.images.exr import write_exr
    from pbrmodels.fits.reference import activate, sampling_variant
    from pbrmodels.images.imaging import write_png
    from pbrmodels.rendering.render import render_scene
    from pbrmodels.scenes.builtin import material_preview

    folder = Path(folder)
    images = {}
    for name, bsdf in (("reference", reference), ("fit", fitted)):
        render_variant = sampling_variant(reference, variant) if name == "reference" else variant
        activate(render_variant)  # the scene dictionary needs the variant's types
        image, metadata = render_scene(material_preview(bsdf, tuple(resolution)), spp=spp, seed=seed,
                                       variant=render_variant)
        write_exr(folder / f"{name}.exr", image[..., :3], {**metadata, "bsdf": bsdf})
        images[name] = image[..., :3]
    de = delta_E_2000(*(np.clip(images[k], 0.0, 1.0) for k in ("reference", "fit")))
    write_png(folder / "delta_e.png", false_colour(de, HEAT_MAX))
    return {
        "delta_e_mean": float(np.mean(de)),
        "delta_e_p95": float(np.percentile(de, 95)),
        "delta_e_max": float(np.max(de)),
        "resolution": list(resolution),
        "spp": spp,
        "seed": seed,
        "variant": variant,
        "files": {"reference": str(folder / "reference.exr"), "fit": str(folder / "fit.exr"),
                  "delta_e": str(folder / "delta_e.png")},
        "heat_map_scale": [0.0, HEAT_MAX],
    }
