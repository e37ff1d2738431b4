r"""Measured scattering media: the presets of ``data/media/*.json`` as Mitsuba media.

Each preset holds, per RGB channel, the reduced scattering coefficient
σs′ = σs (1 − g) and the absorption coefficient σa in **mm⁻¹**, the total
diffuse reflectance Rd and the boundary's relative index η, as measured by
Jensen, Marschner, Levoy and Hanrahan (2001), whose table they copy (the
same values pbrt ships as its named subsurface presets). Presets:
``apple``, ``cream``, ``ketchup``, ``marble``, ``potato``, ``skimmilk``,
``skin1``, ``skin2``, ``wholemilk``.

**Units.** Scene coordinates have no unit of their own; a scene states how
many millimetres one scene unit is (``scene_unit_mm``). A coefficient per
scene unit is the coefficient per mm times that length,

.. math:: \sigma\,[\text{unit}^{-1}] = \sigma\,[\text{mm}^{-1}] \times \text{scene\_unit\_mm},

which Mitsuba's ``homogeneous`` medium gets through its ``scale``
parameter: :func:`homogeneous` gives ``sigma_t`` as σt′ / max(σt′) (an
RGB colour must lie in [0, 1] in RGB variants) and ``scale`` = max(σt′)
× ``scene_unit_mm``. A scene modelled in centimetres uses
``scene_unit_mm=10``.

**Reduced coefficients.** Jensen et al. measured σs′, not σs and g. The
medium uses σt′ = σs′ + σa, albedo α′ = σs′ / σt′ and an isotropic phase
function (g = 0): the similarity relation, exact in the diffusion limit
these measurements come from, and what pbrt does with the same table.

Reference: H. W. Jensen, S. R. Marschner, M. Levoy, P. Hanrahan, "A
Practical Model for Subsurface Light Transport", SIGGRAPH 2001.

>>> marble = load_medium("marble")
>>> marble.sigma_s_prime, marble.sigma_a
((2.19, 2.62, 3.0), (0.0021, 0.0041, 0.0071))
>>> [round(float(v), 3) for v in dipole_diffuse_reflectance(marble.sigma_s_prime, marble.sigma_a, marble.eta)]
[0.83, 0.791, 0.753]
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass

import numpy as np

from pbrmodels.datafiles import data_path
from pbrmodels.base.errors import UserError

#: where the presets live (``data/media``, installed as package data: :mod:`pbrmodels.datafiles`)
MEDIA_DIR = data_path("media")


class MediumError(UserError, ValueError):
    """An unknown preset or a bad unit: the message names the parameter and what is allowed."""


@dataclass(frozen=True)
class MediumPreset:
    """One measured material; coefficients are RGB triples in mm⁻¹."""

    name: str
    title: str
    sigma_s_prime: tuple[float, float, float]
    sigma_a: tuple[float, float, float]
    diffuse_reflectance: tuple[float, float, float]
    eta: float
    source: str

    @property
    def sigma_t(self) -> tuple[float, float, float]:
        """Reduced extinction σt′ = σs′ + σa (mm⁻¹)."""
        return tuple(s + a for s, a in zip(self.sigma_s_prime, self.sigma_a))

    @property
    def albedo(self) -> tuple[float, float, float]:
        """Reduced single-scattering albedo α′ = σs′ / σt′."""
        return tuple(s / t for s, t in zip(self.sigma_s_prime, self.sigma_t))

    @property
    def sigma_tr(self) -> tuple[float, float, float]:
        """Effective transport coefficient σtr = √(3 σa σt′) (mm⁻¹): the rate at
        which diffuse light decays with depth."""
        return tuple(math.sqrt(3.0 * a * t) for a, t in zip(self.sigma_a, self.sigma_t))


# ---------------------------------------------------------------- loading

def medium_names() -> tuple[str, ...]:
    """The preset names (the JSON files of :data:`MEDIA_DIR`)."""
    return tuple(sorted(p.stem for p in MEDIA_DIR.glob("*.json")))


@functools.lru_cache(maxsize=None)
def load_medium(name: str) -> MediumPreset:
    """The preset ``name``; :class:`MediumError` lists the known ones otherwise."""
    if name not in medium_names():
        raise MediumError(f"medium preset {name!r} is unknown; the allowed presets (data/media) are: "
                          + ", ".join(medium_names()))
    doc = json.loads((MEDIA_DIR / f"{name}.json").read_text())
    for key in ("sigma_s_prime", "sigma_a"):
        if doc[key]["unit"] != "mm^-1":
            raise MediumError(f"{name}.json: {key} must be given in mm^-1, found {doc[key]['unit']!r}")
    triple = lambda key: tuple(float(v) for v in doc[key]["value"])  # noqa: E731
    return MediumPreset(name=doc["name"], title=doc["title"], sigma_s_prime=triple("sigma_s_prime"),
                        sigma_a=triple("sigma_a"), diffuse_reflectance=triple("diffuse_reflectance"),
                        eta=float(doc["eta"]["value"]), source=doc["source"])


def _check_unit(scene_unit_mm: float) -> float:
    value = float(scene_unit_mm)
    if not (math.isfinite(value) and value > 0.0):
        raise MediumError(f"parameter 'scene_unit_mm' = {value!r} is outside the allowed range (0, ∞) "
                          "(millimetres per scene unit)")
    return value


# ---------------------------------------------------------------- Mitsuba dictionaries

def homogeneous(name: str, scene_unit_mm: float = 1.0) -> dict:
    """Mitsuba ``homogeneous`` medium (load_dict) of preset ``name`` for a
    scene whose unit is ``scene_unit_mm`` millimetres."""
    preset = load_medium(name)
    peak = max(preset.sigma_t)
    return {
        "type": "homogeneous",
        "sigma_t": {"type": "rgb", "value": [v / peak for v in preset.sigma_t]},
        "albedo": {"type": "rgb", "value": list(preset.albedo)},
        "scale": peak * _check_unit(scene_unit_mm),
        "phase": {"type": "isotropic"},
    }


def translucent(name: str, shape: dict, scene_unit_mm: float = 1.0, ext_ior: float = 1.0) -> dict:
    """``shape`` (a load_dict shape) made of preset ``name``: a smooth
    ``dielectric`` boundary of the preset's η holding its medium as
    ``interior``. Render with ``volpath``."""
    preset = load_medium(name)
    return {**shape,
            "bsdf": {"type": "dielectric", "int_ior": preset.eta * float(ext_ior), "ext_ior": float(ext_ior)},
            "interior": homogeneous(name, scene_unit_mm)}


# ---------------------------------------------------------------- diffusion-theory figures

def fresnel_diffuse_reflectance(eta: float) -> float:
    """F_dr(η) = −1.440/η² + 0.710/η + 0.668 + 0.0636 η: the hemispherically
    averaged Fresnel reflectance of the boundary seen from inside (the fit
    Jensen et al. 2001 use)."""
    return -1.440 / eta**2 + 0.710 / eta + 0.668 + 0.0636 * eta


def dipole_diffuse_reflectance(sigma_s_prime, sigma_a, eta: float) -> np.ndarray:
    r"""Total diffuse reflectance of the dipole model (Jensen et al. 2001),

    .. math:: R_d = \frac{\alpha'}{2}\left(1 + e^{-\frac43 A \sqrt{3(1-\alpha')}}\right) e^{-\sqrt{3(1-\alpha')}},
              \qquad A = \frac{1 + F_{dr}}{1 - F_{dr}} ,

    per channel: the albedo an opaque ``diffuse`` stand-in for the material
    must have to reflect as much light in total."""
    s, a = np.asarray(sigma_s_prime, np.float64), np.asarray(sigma_a, np.float64)
    albedo = s / (s + a)
    F = fresnel_diffuse_reflectance(float(eta))
    A = (1.0 + F) / (1.0 - F)
    root = np.sqrt(3.0 * (1.0 - albedo))
    return 0.5 * albedo * (1.0 + np.exp(-4.0 / 3.0 * A * root)) * np.exp(-root)


def diffusion_transmittance(name: str, thickness_mm: float) -> np.ndarray:
    """exp(−σtr d): how much of the diffuse light survives ``thickness_mm`` of
    the material, per channel — the ``kt`` we give a kt_transparent stand-in."""
    d = float(thickness_mm)
    if not (math.isfinite(d) and d >= 0.0):
        raise MediumError(f"parameter 'thickness_mm' = {d!r} is outside the allowed range [0, ∞)")
    return np.exp(-np.asarray(load_medium(name).sigma_tr) * d)
