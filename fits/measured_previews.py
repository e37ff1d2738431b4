"""Measured materials beside their fits, in image space: the report's
``--measured DIR`` section.

Every MERL file of a folder is fitted by each model on its own bins
(``--sample-set measured``), then the material preview scene
(:func:`pbrmodels.scenes.material_preview`) is rendered with the ``merl``
plugin and with every fitted model at the same resolution, spp and seed.
Each fit's render is compared with the measured material's by CIEDE2000
(:func:`pbrmodels.compare.delta_E_2000`, renders clipped to [0, 1] as the
PNGs show them, as :mod:`pbrmodels.fits.verify` does).

Layout of the output folder::

    <material>/measured.exr, measured.png
    <material>/<model>.exr, <model>.png, <model>.delta_e.png
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pbrmodels.errors import UserError

#: Models fitted to every measured material.
MODELS = ("lambert", "phong", "blinnphong", "torrance_sparrow")
#: ΔE2000 mapped to the heat map's full scale (as :mod:`pbrmodels.fits.verify`).
HEAT_MAX = 10.0


def merl_files(folder) -> list[Path]:
    """The MERL files (``*.binary``) of ``folder``, sorted; a one-line
    :class:`UserError` for a missing folder or one without any."""
    folder = Path(folder)
    if not folder.is_dir():
        raise UserError(f"--measured {str(folder)!r}: no such folder")
    files = sorted(folder.glob("*.binary"))
    if not files:
        raise UserError(f"--measured {str(folder)!r}: no MERL file (*.binary) in it")
    return files


def measured_previews(folder, out_dir, *, models=MODELS, resolution=(320, 240), spp: int = 128,
                      seed: int = 0, variant: str = "llvm_ad_rgb", progress=None) -> list[dict]:
    """Fit, render and compare every MERL file of ``folder``.

    Parameters
    ----------
    folder : path
        A folder of MERL ``.binary`` files.
    out_dir : path
        Where the renders go (layout in the module docstring).
    models : sequence of str
        The models fitted to each material.
    resolution, spp, seed, variant
        The preview renders' settings, the same for every render.
    progress : callable, optional
        Called with one line of text per material.

    Returns
    -------
    list of dict
        One per material: ``material`` (the file name without
        ``.binary``), ``file``, ``measured`` (its PNG and EXR), and
        ``fits``, one per model with ``model``, ``params``, the fit's
        relative RMS error (``rms_fitted``), ``delta_e_mean``,
        ``delta_e_p95`` and the PNG, EXR and ΔE map paths.
    """
    import warnings

    from pbrmodels.compare import delta_E_2000, false_colour
    from pbrmodels.exr import write_exr
    from pbrmodels.fits.fitting import FitWarning, fit
    from pbrmodels.fits.reference import activate
    from pbrmodels.imaging import write_png
    from pbrmodels.render import render_scene
    from pbrmodels.scenes import material_preview

    files = merl_files(folder)
    out_dir = Path(out_dir)
    sections = []
    for path in files:
        name = path.name[: -len(".binary")]
        reference = {"type": "merl", "filename": str(path.resolve())}
        if progress:
            progress(f"measured material {name}: fitting {', '.join(models)}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FitWarning)
            fits = [fit(model, reference, sample_set="measured", variant=variant) for model in models]
        activate(variant)
        folder_out = out_dir / name
        renders = {}
        for label, bsdf in [("measured", reference)] + [(f["model"], f["bsdf"]) for f in fits]:
            image, metadata = render_scene(material_preview(bsdf, tuple(resolution)), spp=spp, seed=seed,
                                           variant=variant)
            image = image[..., :3]
            write_exr(folder_out / f"{label}.exr", image, {**metadata, "bsdf": bsdf})
            write_png(folder_out / f"{label}.png", image)
            renders[label] = image
        measured = np.clip(renders["measured"], 0.0, 1.0)
        rows = []
        for f in fits:
            de = delta_E_2000(measured, np.clip(renders[f["model"]], 0.0, 1.0))
            write_png(folder_out / f"{f['model']}.delta_e.png", false_colour(de, HEAT_MAX))
            rows.append({
                "model": f["model"], "params": f["params"],
                "rms_fitted": float(np.mean(f["relative_error_fitted"]["rms"])),
                "delta_e_mean": float(np.mean(de)), "delta_e_p95": float(np.percentile(de, 95)),
                "png": str(folder_out / f"{f['model']}.png"), "exr": str(folder_out / f"{f['model']}.exr"),
                "delta_e_png": str(folder_out / f"{f['model']}.delta_e.png"),
            })
        sections.append({"material": name, "file": str(path), "samples": fits[0]["sample_set"]["samples"],
                         "measured": {"png": str(folder_out / "measured.png"),
                                      "exr": str(folder_out / "measured.exr")},
                         "resolution": list(resolution), "spp": spp, "seed": seed, "fits": rows})
    return sections
