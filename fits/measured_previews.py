"""Measured materials beside their fits, in image space: the report's
``--measured DIR`` section.

Every MERL file (``*.binary``) of a folder is fitted by each model on its
own bins (``--sample-set measured``), every RGL-EPFL file (``*.bsdf``) on
the default set in the variant its file needs (RGB or spectral, its
negative values and albedo > 1 treated as
:func:`pbrmodels.fits.reference.treat_measurement` says). Then the material
preview scene (:func:`pbrmodels.scenes.builtin.material_preview`) is rendered with
the measurement (the ``merl`` plugin, or Mitsuba's ``measured`` in the
file's variant) and with every fitted model at the same resolution, spp and seed.
Each fit's render is compared with the measured material's by CIEDE2000
(:func:`pbrmodels.images.compare.delta_E_2000`, renders clipped to [0, 1] as the
PNGs show them, as :mod:`pbrmodels.fits.verify` does).

Layout of the output folder::

    <material>/measured.exr, measured.png
    <material>/<model>.exr, <model>.png, <model>.delta_e.png
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pbrmodels.base.errors import UserError

#: ΔE2000 mapped to the heat map's full scale (as :mod:`pbrmodels.fits.verify`).
HEAT_MAX = 10.0


#: Measured files a ``--measured`` folder may hold: suffix → reference type.
SUFFIXES = {".binary": "merl", ".bsdf": "measured"}


def measured_files(folder) -> list[Path]:
    """The measured files of ``folder``, MERL (``*.binary``) and RGL-EPFL
    (``*.bsdf``), sorted by name, or ``[folder]`` where it is one such file; a
    one-line :class:`UserError` for a missing path, another kind of file, or a
    folder without any."""
    folder = Path(folder)
    if folder.is_file():
        if folder.suffix in SUFFIXES:
            return [folder]
        raise UserError(f"--measured {str(folder)!r}: not a measured file (MERL *.binary or RGL-EPFL *.bsdf) "
                        "nor a folder of them")
    if not folder.is_dir():
        raise UserError(f"--measured {str(folder)!r}: no such file or folder")
    files = sorted((p for p in folder.iterdir() if p.suffix in SUFFIXES and p.is_file()), key=lambda p: p.name)
    if not files:
        raise UserError(f"--measured {str(folder)!r}: no measured file (MERL *.binary or RGL-EPFL *.bsdf) in it")
    return files


def measured_reference(path) -> dict:
    """The reference dictionary of a measured file: ``merl`` for ``.binary``,
    ``measured`` for ``.bsdf``; its file checked (one-line errors)."""
    from pbrmodels.fits.reference import check_reference

    path = Path(path)
    return check_reference({"type": SUFFIXES[path.suffix], "filename": str(path.resolve())})


def measured_previews(folder, out_dir, *, models=None, resolution=(320, 240), spp: int = 128,
                      seed: int = 0, variant: str = "llvm_ad_rgb", progress=None) -> list[dict]:
    """Fit, render and compare every MERL file of ``folder``.

    Parameters
    ----------
    folder : path
        A folder of MERL ``.binary`` and RGL-EPFL ``.bsdf`` files.
    out_dir : path
        Where the renders go (layout in the module docstring).
    models : sequence of str, optional
        The models fitted to each material (default: the report's,
        :func:`pbrmodels.fits.defaults.report_models`).
    resolution, spp, seed, variant
        The preview renders' settings, the same for every render.
    progress : callable, optional
        Called with one line of text per material.

    Returns
    -------
    list of dict
        One per material: ``material`` (the file name without
        ``.binary`` / ``.bsdf``), ``file``, ``format`` (``"MERL"``,
        ``"RGL rgb"`` or ``"RGL spectral"``), ``variant`` (of the
        measurement's render), ``artefacts`` (an RGL file's
        ``reference_artefacts``, else None), ``measured`` (its PNG and EXR), and
        ``fits``, one per model with ``model``, ``params``, the fit's
        relative RMS error (``rms_fitted``), ``delta_e_mean``,
        ``delta_e_p95`` and the PNG, EXR and ΔE map paths.
    """
    import warnings

    from pbrmodels.fits.defaults import report_models
    from pbrmodels.fits.fitting import FitWarning, fit
    from pbrmodels.fits.reference import is_merl, rgl_header, sampling_variant

    models = report_models() if models is None else models
    files = measured_files(folder)
    out_dir = Path(out_dir)
    sections = []
    references = [measured_reference(path) for path in files]  # every file's one-line error before any fit
    for path, reference in zip(files, references):
        name = path.name.removesuffix(path.suffix)
        if progress:
            progress(f"measured material {name}: fitting {', '.join(models)}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FitWarning)
            fits = [fit(model, reference, sample_set="measured" if is_merl(reference) else "default",
                        variant=variant) for model in models]
        measured_variant = sampling_variant(reference, variant)  # an RGL file's own RGB or spectral variant
        folder_out = out_dir / name
        compared = compare_previews(reference, [(f["model"], f["bsdf"]) for f in fits], folder_out,
                                    resolution=resolution, spp=spp, seed=seed, variant=variant,
                                    reference_label="measured")
        rows = [{"model": f["model"], "params": f["params"],
                 "rms_fitted": float(np.mean(f["relative_error_fitted"]["rms"])), **row}
                for f, row in zip(fits, compared)]
        fmt = "MERL" if is_merl(reference) else f"RGL {rgl_header(reference).colour}"
        sections.append({"material": name, "file": str(path), "format": fmt, "variant": measured_variant,
                         "artefacts": fits[0].get("reference_artefacts"),
                         "samples": fits[0]["sample_set"]["samples"],
                         "measured": {"png": str(folder_out / "measured.png"),
                                      "exr": str(folder_out / "measured.exr")},
                         "resolution": list(resolution), "spp": spp, "seed": seed, "fits": rows})
    return sections


def compare_previews(reference: dict, fitted: list, folder=None, *, resolution=(320, 240), spp: int = 128,
                     seed: int = 0, variant: str = "llvm_ad_rgb", reference_label: str = "reference") -> list[dict]:
    """The material preview of ``reference`` and of each fitted BSDF,
    rendered at the same settings, and each fit's CIEDE2000 against the
    reference's (renders clipped to [0, 1] as the PNGs show them).

    Parameters
    ----------
    reference : dict
        The reference's ``load_dict`` dictionary, rendered in the variant it
        needs (:func:`~pbrmodels.fits.reference.sampling_variant`: an RGL
        file's RGB or spectral one).
    fitted : list of (label, dict)
        Each fit's label (its model) and ``bsdf``, rendered in ``variant``.
    folder : path, optional
        Where ``<reference_label>.exr/.png`` and ``<label>.exr/.png/.delta_e.png``
        are written; None writes nothing (the figures alone).
    resolution, spp, seed, variant
        The renders' settings, the same for every render.

    Returns
    -------
    list of dict
        One per fit, in order: ``delta_e_mean``, ``delta_e_p95`` and, with
        a ``folder``, ``png``, ``exr`` and ``delta_e_png``.
    """
    from pbrmodels.fits.reference import activate, sampling_variant
    from pbrmodels.images.compare import delta_E_2000, false_colour
    from pbrmodels.images.exr import write_exr
    from pbrmodels.images.imaging import write_png
    from pbrmodels.rendering.render import render_scene
    from pbrmodels.scenes.builtin import material_preview

    folder = Path(folder) if folder is not None else None
    renders = {}
    for label, bsdf in [(reference_label, reference)] + list(fitted):
        render_variant = sampling_variant(reference, variant) if label == reference_label else variant
        activate(render_variant)
        image, metadata = render_scene(material_preview(bsdf, tuple(resolution)), spp=spp, seed=seed,
                                       variant=render_variant)
        image = image[..., :3]
        if folder is not None:
            write_exr(folder / f"{label}.exr", image, {**metadata, "bsdf": bsdf})
            write_png(folder / f"{label}.png", image)
        renders[label] = image
    measured = np.clip(renders[reference_label], 0.0, 1.0)
    rows = []
    for label, _ in fitted:
        de = delta_E_2000(measured, np.clip(renders[label], 0.0, 1.0))
        row = {"delta_e_mean": float(np.mean(de)), "delta_e_p95": float(np.percentile(de, 95))}
        if folder is not None:
            write_png(folder / f"{label}.delta_e.png", false_colour(de, HEAT_MAX))
            row.update(png=str(folder / f"{label}.png"), exr=str(folder / f"{label}.exr"),
                       delta_e_png=str(folder / f"{label}.delta_e.png"))
        rows.append(row)
    return rows
