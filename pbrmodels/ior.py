"""Indices of refraction from Mitsuba's own tables.

Conductor presets (``material``) come from the same spectral IOR files
(``data/ior/<name>.{eta,k}.spd``) that Mitsuba's ``conductor`` and
``roughconductor`` read, converted by Mitsuba exactly as they convert them
(to RGB in RGB variants, kept spectral in spectral variants): we let a
``conductor`` plugin load the preset and take its ``eta`` and ``k``
textures. Dielectric names (``"bk7"``, ``"water"``, ...) are looked up in
Mitsuba's dielectric table through a ``dielectric`` plugin likewise.
"""

from __future__ import annotations

import functools
import os

import numpy as np


@functools.lru_cache(maxsize=None)
def conductor_materials() -> tuple[str, ...]:
    """Names Mitsuba accepts as conductor ``material`` (plus ``"none"``):
    the IOR files of the installed Mitsuba, found without importing it (a
    warm ``pbrmodels fit`` need not load Mitsuba at all)."""
    folder = os.path.join(_mitsuba_folder(), "data", "ior")
    names = sorted(f[: -len(".eta.spd")] for f in os.listdir(folder) if f.endswith(".eta.spd")
                   and os.path.exists(os.path.join(folder, f.replace(".eta.", ".k."))))
    return tuple(names) + ("none",)


def _mitsuba_folder() -> str:
    import importlib.util

    spec = importlib.util.find_spec("mitsuba")
    if spec is not None and spec.submodule_search_locations:
        return list(spec.submodule_search_locations)[0]
    import mitsuba as mi

    return os.path.dirname(mi.__file__)


def check_conductor_material(material: str, owner: str = "material") -> str:
    """Raise ``ValueError`` listing the known presets if ``material`` is unknown."""
    if material not in conductor_materials():
        raise ValueError(
            f"{owner}: unknown conductor material {material!r}; Mitsuba's presets are: "
            + ", ".join(conductor_materials())
        )
    return material


def conductor_textures(material: str):
    """(eta, k) as Mitsuba textures of the active variant for a preset.

    ``"none"`` is Mitsuba's ideal mirror (eta = 0, k = 1, reflectance 1).
    """
    import mitsuba as mi

    check_conductor_material(material)
    params = mi.traverse(mi.load_dict({"type": "conductor", "material": material}))
    textures = {}
    for key in params.keys():
        name = key.split(".")[0]
        if name in ("eta", "k"):
            textures[name] = params.properties[key][2]
    return textures["eta"], textures["k"]


def conductor_rgb(material: str) -> tuple[np.ndarray, np.ndarray]:
    """(eta, k) of a preset as RGB NumPy arrays, as Mitsuba's RGB variants
    use them. Temporarily needs an RGB variant; the active one is restored."""
    import mitsuba as mi

    previous = mi.variant()
    rgb = previous if previous and previous.endswith("_rgb") else "scalar_rgb"
    try:
        mi.set_variant(rgb)
        eta, k = conductor_textures(material)
        si = mi.SurfaceInteraction3f() if rgb.startswith("scalar") else _zero_si()
        out = tuple(np.asarray(tex.eval(si), dtype=np.float64).reshape(-1)[:3] for tex in (eta, k))
    finally:
        if previous and previous != rgb:
            mi.set_variant(previous)
    return out


def _zero_si():
    import drjit as dr
    import mitsuba as mi

    return dr.zeros(mi.SurfaceInteraction3f, 1)


def dielectric_eta(int_ior="bk7", ext_ior="air") -> float:
    """Relative index int/ext for names or numbers, from Mitsuba's table."""
    import mitsuba as mi

    if mi.variant() is None:
        mi.set_variant("scalar_rgb")
    params = mi.traverse(mi.load_dict({"type": "dielectric", "int_ior": int_ior, "ext_ior": ext_ior}))
    return float(np.asarray(params["eta"]).reshape(-1)[0])
