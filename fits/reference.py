"""Reference BSDFs: parsing, validation, sampling with ``bsdf.eval``, and
the Fresnel term a Torrance–Sparrow fit borrows from them.

A reference is any Mitsuba BSDF given as a ``load_dict`` dictionary, e.g.
``{"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2,
"material": "Cu"}``. It is sampled in an RGB llvm variant (default
``llvm_ad_rgb``) at a :class:`~pbrmodels.fits.directions.DirectionSet`:
f = ``bsdf.eval(ctx, si, wo)`` / cos θo, an (N, 3) array. The samples are
cached on disk (:mod:`pbrmodels.fits.cache`).

Measured references
-------------------
``{"type": "merl", "filename": "gold-metallic-paint.binary"}`` is a MERL
table (:mod:`pbrmodels.measured`). On the measured sample set its samples
are the table's own values, read from the file (NaN in the bins it did not
measure, which the fit leaves out); on any other set the ``merl`` plugin is
evaluated like every other reference. A relative ``filename`` is resolved
against the current folder.

Mitsuba's ``measured`` plugin reads the RGL-EPFL ``.bsdf`` files (Dupuy and
Jakob 2018), which come in two kinds: RGB files (``*_rgb.bsdf``, a field
``rgb``) evaluate in RGB variants only, spectral ones (``*_spec.bsdf``,
``spectra`` and ``wavelengths``) in spectral variants only. Which one a file
is, :func:`pbrmodels.measured.read_rgl_header` reads from its field table, and
:func:`sampling_variant` samples it accordingly: an RGB file in the RGB
variant asked for, a spectral file in that variant's spectral counterpart
(``llvm_ad_rgb`` → ``llvm_ad_spectral``). ``measured_polarized`` (pBSDF)
evaluates only in polarized spectral variants (→ ``llvm_ad_spectral_polarized``).
A variant that cannot evaluate the reference is refused in one line naming
the variant that works. Spectral samples are reduced to linear sRGB by
:func:`spectra_to_linear_srgb` (the reflectance spectrum under D65 with the
CIE 1931 2° observer, then the sRGB matrix, colour-science's tables); a
polarized sample is the Mueller matrix's M00, the response to unpolarized light.

Measurements have artefacts a fit must survive (:func:`treat_measurement`):
RGB data evaluate negative where a colour lies outside the sRGB gamut or the
interpolation undershoots, and a measured directional albedo can exceed 1.
Negative values are set to 0; an incident direction whose albedo exceeds 1
in a channel has that channel scaled to albedo 1. The fit's JSON reports how
much of the reference each treatment touched (``reference_artefacts``).
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pbrmodels.base.errors import UserError
from pbrmodels.fits import cache
from pbrmodels.fits.directions import DirectionSet

#: The variant references are sampled in unless told otherwise.
DEFAULT_VARIANT = "llvm_ad_rgb"
#: Roughness parameters that must be positive numbers where given.
_ROUGHNESS_KEYS = ("alpha", "alpha_u", "alpha_v")
#: Mitsuba's plugins for measured files (RGL-EPFL ``.bsdf``, polarized pBSDF), whose variant the file decides.
MEASURED_TYPES = ("measured", "measured_polarized")
#: Variant modes references can be sampled in (the suffix after the backend).
_MODES = ("spectral_polarized", "mono_polarized", "spectral", "mono", "rgb")
#: Wavelengths (nm) spectral samples are integrated over, 5 nm apart.
WAVELENGTHS = tuple(float(w) for w in range(360, 831, 5))


def parse_reference(text: str, option: str = "--reference") -> dict:
    """A reference from the CLI: inline JSON or ``@file.json``
    (:func:`pbrmodels.base.jsonarg.parse_json_argument`, messages naming
    ``option``), then :func:`check_reference`."""
    from pbrmodels.base.jsonarg import parse_json_argument

    return check_reference(parse_json_argument(text, option))


def check_reference(reference) -> dict:
    """Validate what Mitsuba would accept silently or report cryptically.

    Raises :class:`UserError` for a non-dictionary, a missing ``type``, a
    non-BSDF plugin, a non-positive or non-finite roughness, an unknown
    conductor ``material`` or an anisotropic reference (the sample set
    assumes isotropy). Mitsuba's own checks run when it is loaded.
    """
    if not isinstance(reference, dict):
        raise UserError(f"reference must be a JSON object (a load_dict dictionary), got {type(reference).__name__}")
    kind = reference.get("type")
    if not isinstance(kind, str):
        raise UserError('reference: missing "type" (a Mitsuba BSDF plugin name, e.g. "roughconductor")')
    for key in _ROUGHNESS_KEYS:
        value = reference.get(key)
        if isinstance(value, bool) or (value is not None and not isinstance(value, (int, float))):
            raise UserError(f"reference: {key} must be a positive number, got {value!r}")
        if value is not None and not (math.isfinite(value) and value > 0):
            raise UserError(f"reference: {key} must be a positive number, got {value!r}")
    if reference.get("alpha_u", 1) != reference.get("alpha_v", reference.get("alpha_u", 1)):
        raise UserError("reference: anisotropic roughness (alpha_u != alpha_v) is not supported: "
                        "the sample set assumes an isotropic BSDF")
    if kind == "merl":
        _check_merl_filename(reference)
    if kind in MEASURED_TYPES:
        _check_measured_filename(reference)
    material = reference.get("material")
    if material is not None:
        from pbrmodels.ior import check_conductor_material

        if not isinstance(material, str):
            raise UserError(f"reference: material must be a preset name, got {material!r}")
        try:
            check_conductor_material(material, owner="reference: material")
        except ValueError as error:
            raise UserError(str(error)) from None
    return reference


def _check_merl_filename(reference: dict) -> None:
    """A ``merl`` reference names an existing MERL file (read lazily)."""
    filename = reference.get("filename")
    if not isinstance(filename, str) or not filename:
        raise UserError('reference: a "merl" reference needs "filename", the path of a MERL .binary file')
    path = Path(filename)
    if not path.exists():
        raise UserError(f"MERL file {filename!r}: no such file")
    if path.is_dir():
        raise UserError(f"MERL file {filename!r} is a folder, not a MERL .binary file")


def _check_measured_filename(reference: dict) -> None:
    """A ``measured`` reference names an RGL-EPFL tensor file whose field table
    reads (:func:`pbrmodels.measured.read_rgl_header`); a ``measured_polarized``
    one names an existing file."""
    kind = reference["type"]
    filename = reference.get("filename")
    if not isinstance(filename, str) or not filename:
        raise UserError(f'reference: a "{kind}" reference needs "filename", the path of an RGL-EPFL '
                        f'{".pbsdf" if kind == "measured_polarized" else ".bsdf"} file')
    if kind == "measured":
        rgl_header(reference)
        return
    path = Path(filename)
    if not path.exists():
        raise UserError(f"pBSDF file {filename!r}: no such file")
    if path.is_dir():
        raise UserError(f"pBSDF file {filename!r} is a folder, not a polarized measurement")


def rgl_header(reference: dict):
    """The :class:`~pbrmodels.measured.RglHeader` of a ``measured`` reference's
    file, read once per file version (path, size, modification time)."""
    return _read_rgl_header(_file_version(reference))


@functools.lru_cache(maxsize=16)
def _read_rgl_header(key):
    from pbrmodels.measured import read_rgl_header

    return read_rgl_header(key[0])


def is_measured(reference: dict) -> bool:
    """Whether ``reference`` is a measured file evaluated by Mitsuba (``measured``,
    ``measured_polarized``): its samples get :func:`treat_measurement`."""
    return reference.get("type") in MEASURED_TYPES


def required_mode(reference: dict) -> str | None:
    """The variant mode a reference must be sampled in, or None for any:
    ``"rgb"`` or ``"spectral"`` for a ``measured`` file (as its header says),
    ``"spectral_polarized"`` for ``measured_polarized``."""
    kind = reference.get("type")
    if kind == "measured_polarized":
        return "spectral_polarized"
    if kind == "measured":
        return rgl_header(check_reference(reference)).colour
    return None


def is_merl(reference: dict) -> bool:
    """Whether ``reference`` is a MERL table (``{"type": "merl", ...}``)."""
    return reference.get("type") == "merl"


def merl_data(reference: dict):
    """The :class:`~pbrmodels.measured.MerlData` of a ``merl`` reference,
    read once per file version (path, size, modification time)."""
    return _read_merl(_file_version(reference))


@functools.lru_cache(maxsize=2)
def _read_merl(key):
    from pbrmodels.measured import read_merl

    return read_merl(key[0])


def split_variant(variant: str) -> tuple[str, str]:
    """(backend, mode) of a Mitsuba variant name: ``"llvm_ad_rgb"`` →
    ``("llvm_ad", "rgb")``."""
    for mode in _MODES:
        if variant.endswith("_" + mode):
            return variant[: -len(mode) - 1], mode
    raise UserError(f"unknown Mitsuba variant {variant!r}")


def sampling_variant(reference: dict, variant: str = DEFAULT_VARIANT) -> str:
    """The variant ``reference`` is sampled in when ``variant`` is asked for.

    Most references are sampled in ``variant`` itself (RGB, spectral or
    polarized spectral). A ``measured`` file decides (:func:`required_mode`):
    an RGB file is sampled in an RGB ``variant`` itself, a spectral file
    needs a spectral variant and ``measured_polarized`` a polarized spectral
    one, for which an RGB ``variant`` is replaced by its counterpart with the
    same backend. A variant of another mode raises a one-line
    :class:`UserError` naming the variant that works.
    """
    backend, mode = split_variant(variant)
    need = required_mode(reference)
    if need is None:
        if mode.startswith("mono"):
            raise UserError(f"references are sampled in an RGB or spectral variant, not {variant!r}; "
                            f"use --variant {backend}_rgb")
        return variant
    target = variant if mode == need else f"{backend}_{need}"
    if need == "rgb" and mode != "rgb":
        raise UserError(f"RGL file {reference['filename']!r} holds RGB data, which Mitsuba's measured plugin "
                        f"evaluates in RGB variants only, not in {variant!r}: use --variant {target}")
    if mode not in ("rgb", need):
        what = (f"RGL file {reference['filename']!r} holds spectra, which Mitsuba's measured plugin evaluates"
                if reference.get("type") == "measured" else f"reference type {reference['type']!r} evaluates")
        raise UserError(f"{what} only in {need.replace('_', ' ')} variants, not in {variant!r}: "
                        f"use --variant {target}")
    import mitsuba as mi

    if target not in mi.variants():
        raise UserError(f"reference type {reference['type']!r} needs the Mitsuba variant {target!r}, "
                        "which this Mitsuba build does not have")
    return target


def activate(variant: str) -> None:
    """Make ``variant`` active (LLVM checked, plugins registered) if it is not."""
    import mitsuba as mi

    import pbrmodels

    _, mode = split_variant(variant)
    if mode.startswith("mono"):
        raise UserError(f"references are sampled in an RGB or spectral variant, got {variant!r}")
    if mi.variant() != variant:
        try:
            pbrmodels.set_variant(variant)
        except (ValueError, pbrmodels.LLVMVersionError) as error:
            raise UserError(str(error)) from None


def load_bsdf(reference: dict, variant: str = DEFAULT_VARIANT):
    """``mi.load_dict`` of a checked reference, in ``variant``; Mitsuba's
    errors become a one-line :class:`UserError`. A reference loaded before
    in the variant that is still active (the same dictionary, and for a
    file the same size and modification time) is not loaded again: a sweep
    asks for each one to be checked, sampled and its Fresnel term read."""
    import mitsuba as mi

    check_reference(reference)
    variant = sampling_variant(reference, variant)
    if is_merl(reference):
        merl_data(reference)  # the reader's one-line errors, before Mitsuba's
    activate(variant)
    key = _loaded_key(reference, variant)
    if key in _LOADED_BSDFS:
        return _LOADED_BSDFS[key]
    try:
        bsdf = mi.load_dict(dict(reference))
    except Exception as error:  # Mitsuba raises RuntimeError with a parser trace
        raise UserError(f"reference {json.dumps(reference)}: {_mitsuba_message(error)}") from None
    if not isinstance(bsdf, mi.BSDF):
        raise UserError(f"reference: {reference['type']!r} is not a BSDF plugin")
    if key is not None:
        if len(_LOADED_BSDFS) >= _MAX_LOADED_BSDFS or any(k[0] != variant for k in _LOADED_BSDFS):
            _LOADED_BSDFS.clear()  # only the active variant's objects are kept
        _LOADED_BSDFS[key] = bsdf
    return bsdf


def _loaded_key(reference: dict, variant: str):
    """What identifies a loaded reference: the variant, the dictionary and,
    for a measured file, its size and modification time; ``None`` (never
    kept) where a file sits deeper in the dictionary (a bitmap texture)."""
    text = json.dumps(reference, sort_keys=True)
    if is_merl(reference) or is_measured(reference):
        return variant, text, _file_identity(reference)
    return None if '"filename"' in text else (variant, text, None)


#: BSDFs :func:`load_bsdf` loaded in the active variant, by reference.
_LOADED_BSDFS: dict = {}
_MAX_LOADED_BSDFS = 256


def _mitsuba_message(error: Exception) -> str:
    """Mitsuba's parser error on one line (:func:`pbrmodels.rendering.render.mitsuba_message`:
    a plugin's own message without the flattened traceback, unreferenced
    properties listed by name), without the ``node 'root'`` prefix."""
    from pbrmodels.rendering.render import mitsuba_message

    text = mitsuba_message(error)
    return text.removeprefix("node 'root': ")


@functools.lru_cache(maxsize=None)
def _srgb_weights() -> np.ndarray:
    """(3, L) weights w such that linear sRGB = Σ_λ w(λ) S(λ) for a
    reflectance spectrum S sampled at :data:`WAVELENGTHS`: XYZ = Σ S x̄ D65 /
    Σ ȳ D65 (CIE 1931 2°, so that S = 1 is the white Y = 1), then sRGB."""
    import colour

    shape = colour.SpectralShape(WAVELENGTHS[0], WAVELENGTHS[-1], 5)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape).values
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(shape).values
    weights = (cmfs * d65[:, None]) / np.sum(cmfs[:, 1] * d65)
    return colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB @ weights.T


def spectra_to_linear_srgb(spectra: np.ndarray) -> np.ndarray:
    """Reflectance-like spectra (..., L) at :data:`WAVELENGTHS` to linear
    sRGB (..., 3): CIE 1931 2° observer, illuminant D65, no chromatic
    adaptation (D65 is sRGB's white), so a flat spectrum s gives (s, s, s)."""
    return np.asarray(spectra, dtype=np.float64) @ _srgb_weights().T


#: Lanes per spectral evaluation kernel (pairs × wavelength groups).
_SPECTRAL_LANES = 1 << 21


def _eval_lanes(bsdf, wi: np.ndarray, wo: np.ndarray, wavelengths: np.ndarray | None = None) -> np.ndarray:
    """One ``bsdf.eval`` over lanes of float32 pairs, (N, C) float64: C = 3
    (RGB), 1 (mono) or 4 (the lane's ``wavelengths``, (N, 4) nm); a Mueller
    matrix reduced to its M00, the response to unpolarized light."""
    import drjit as dr
    import mitsuba as mi

    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = mi.Vector3f(wi[:, 0], wi[:, 1], wi[:, 2])
    if mi.is_polarized:
        # Stokes frames are built from the shading frame: give it the normal.
        si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
        si.n = mi.Vector3f(0.0, 0.0, 1.0)
    if wavelengths is not None:
        si.wavelengths = type(si.wavelengths)(*(mi.Float(np.ascontiguousarray(wavelengths[:, k], np.float32))
                                                for k in range(4)))
    value = bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(wo[:, 0], wo[:, 1], wo[:, 2]))
    array = np.array(value, dtype=np.float64)
    if mi.is_polarized:
        array = array[0, 0]
    return array.reshape(-1, len(wi)).T


def eval_bsdf(bsdf, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """BRDF values f(wi, wo) = eval / cos θo, (N, 3) float64 linear RGB, for
    local directions (N, 3); zero where either is below the surface.

    In spectral variants every pair is evaluated at :data:`WAVELENGTHS`
    (four per lane, Mitsuba's wavelength sample size; the pairs are repeated
    once per group of four, so that one kernel evaluates them all) and
    reduced by :func:`spectra_to_linear_srgb`; in polarized variants the
    value is the Mueller matrix's M00.
    """
    import mitsuba as mi

    wi = np.asarray(wi, dtype=np.float32)
    wo = np.asarray(wo, dtype=np.float32)
    if not mi.is_spectral:
        value = _eval_lanes(bsdf, wi, wo)
    else:
        lambdas = np.asarray(WAVELENGTHS)
        groups = -(-len(lambdas) // 4)
        padded = np.concatenate([lambdas, np.full(4 * groups - len(lambdas), lambdas[-1])]).reshape(groups, 4)
        step = max(1, _SPECTRAL_LANES // groups)
        spectra = np.empty((len(wi), 4 * groups))
        for lo in range(0, len(wi), step):
            n = min(step, len(wi) - lo)
            lanes = np.repeat(padded, n, axis=0)  # group-major: (groups·n, 4)
            value = _eval_lanes(bsdf, np.tile(wi[lo:lo + n], (groups, 1)), np.tile(wo[lo:lo + n], (groups, 1)),
                                lanes)
            spectra[lo:lo + n] = value.reshape(groups, n, 4).transpose(1, 0, 2).reshape(n, 4 * groups)
        value = spectra_to_linear_srgb(spectra[:, : len(lambdas)])
    if value.shape[1] == 1:
        value = np.repeat(value, 3, axis=1)
    cos_o = wo[:, 2].astype(np.float64)
    front = (cos_o > 0) & (wi[:, 2] > 0)
    return np.where(front[:, None], value / np.where(front, cos_o, 1.0)[:, None], 0.0)


def sample_reference(reference: dict, directions: DirectionSet, variant: str = DEFAULT_VARIANT,
                     *, use_cache: bool = True, bsdf=None) -> np.ndarray:
    """f of ``reference`` at ``directions``, (N, 3) float64 linear RGB.

    A ``merl`` reference on the measured set (``directions.bins``) gives its
    table's values, NaN in the bins it did not measure. Anything else is
    evaluated with Mitsuba in :func:`sampling_variant` and cached on disk
    (keyed by the reference, a MERL file's size and modification time, the
    variant and the sample-set version); Mitsuba returning NaN or Inf is a
    :class:`UserError`. ``bsdf``: the reference already loaded in that
    variant (:func:`load_bsdf`), not loaded again.
    """
    check_reference(reference)
    if is_merl(reference) and directions.bins is not None:
        data = merl_data(reference)
        f = data.f.reshape(-1, 3)[directions.bins]
        return np.where(data.valid.reshape(-1)[directions.bins][:, None], f, np.nan)
    variant = sampling_variant(reference, variant)
    key = _cache_key(reference, directions, variant)
    if use_cache:
        hit = cache.load(key, len(directions))
        if hit is not None:
            return hit
    f = eval_bsdf(bsdf if bsdf is not None else load_bsdf(reference, variant), directions.wi, directions.wo)
    if not np.all(np.isfinite(f)):
        raise UserError(f"reference {json.dumps(reference)}: Mitsuba returned NaN or Inf values")
    if use_cache:
        cache.store(key, f, reference, variant, f"{directions.name}-{directions.version}")
    return f


def _cache_key(reference: dict, directions: DirectionSet, variant: str) -> str:
    has_file = is_merl(reference) or is_measured(reference)
    identity = dict(reference, _file=list(_file_identity(reference))) if has_file else reference
    return cache.reference_key(identity, variant, f"{directions.name}-{directions.version}")


def samples_cached(reference: dict, directions: DirectionSet, variant: str = DEFAULT_VARIANT) -> bool:
    """Whether :func:`sample_reference` would answer from the disk cache
    (then the reference loaded and evaluated cleanly before: a warm CLI run
    skips loading it into Mitsuba to check it)."""
    if is_merl(reference) and directions.bins is not None:
        return False
    key = _cache_key(check_reference(reference), directions, sampling_variant(reference, variant))
    hit = cache.load(key, len(directions))
    return hit is not None and bool(np.any(hit > 0))  # all zeros: a delta BSDF, let the CLI say so


def _file_version(reference: dict) -> tuple:
    """:func:`_file_identity`, or size and time -1 where the file cannot be
    read (its reader then says why, in one line)."""
    try:
        return _file_identity(reference)
    except OSError:
        return str(Path(reference["filename"]).resolve()), -1, -1


def _file_identity(reference: dict) -> tuple:
    path = Path(reference["filename"]).resolve()
    stat = path.stat()
    return str(path), stat.st_size, stat.st_mtime_ns


# --------------------------------------------------------------------------
# Artefacts of measured references
# --------------------------------------------------------------------------

#: What :func:`treat_measurement` does, as the fit's JSON states it.
TREATMENT = ("negative values set to 0, per channel; where the directional albedo at an incident direction "
             "exceeds 1 in a channel, that channel's samples there scaled down to albedo 1")


def directional_albedo(rho: np.ndarray, directions: DirectionSet) -> tuple[np.ndarray, np.ndarray] | None:
    """The directional albedo ∫ f cos θo dωo of samples ``rho`` (N, 3) at each
    incident angle of the default set: (θi (A,) radians, albedo (A, 3)).

    The default set's weights integrate cos θo to π per incident direction
    (:mod:`pbrmodels.fits.directions`), so albedo(θi) = π Σ w f cos θo / Σ w cos θo
    over the pairs at θi. None for a set without such per-θi quadrature
    (``plane``, ``measured``).
    """
    if directions.name != "default":
        return None
    w = directions.weight * directions.cos_theta_o
    values, band = np.unique(directions.theta_i, return_inverse=True)
    norm = np.bincount(band, w, len(values))
    albedo = np.stack([np.bincount(band, w * rho[:, c], len(values)) for c in range(3)], axis=1)
    return values, math.pi * albedo / norm[:, None]


def treat_measurement(rho: np.ndarray, directions: DirectionSet,
                      max_theta_deg: float = 80.0) -> tuple[np.ndarray, dict]:
    """The samples of a measured reference made fit to fit, and what that changed.

    1. Negative values are set to 0, channel by channel (a BRDF is not
       negative; Mitsuba's ``measured`` evaluates RGB files negative where a
       colour lies outside the sRGB gamut, e.g. the blue of a saturated
       yellow, or where its interpolation undershoots). The pair stays in the
       fit with its other channels untouched.
    2. On the default set (:func:`directional_albedo`), an incident direction
       whose albedo exceeds 1 in a channel has that channel's samples scaled
       by 1 / albedo: the lobe keeps its shape, the reflected light is
       clipped to what came in. Empirical models with kd + ks ≤ 1 cannot
       reflect more, and a measurement that does is in error (typically at
       grazing incidence).

    Parameters
    ----------
    rho : numpy.ndarray
        (N, 3) BRDF samples at ``directions`` (NaN where not measured).
    directions : DirectionSet
    max_theta_deg : float
        The fit's cut-off: the ``*_fitted`` fractions count the pairs the loss sees.

    Returns
    -------
    rho : numpy.ndarray
        The treated samples.
    record : dict
        ``treatment`` (:data:`TREATMENT`); per channel R, G, B:
        ``negative_fraction`` (share of the pairs with a negative value) and
        ``negative_fraction_fitted`` (of the pairs within the cut-off),
        ``negative_light_fraction`` (Σ w cos θo |ρ⁻| / Σ w cos θo |ρ| over
        the fitted pairs: the part of the measurement's magnitude that was
        negative), ``most_negative`` (sr⁻¹); ``albedo`` (θi in degrees and the
        albedo per θi after step 1, or None), ``albedo_max``,
        ``clipped_fraction`` / ``clipped_fraction_fitted`` (share of the
        pairs scaled in step 2) and ``clipped_theta_i_deg``.
    """
    from pbrmodels.fits.solve import shared_inside

    rho = np.asarray(rho, dtype=np.float64)
    finite = np.all(np.isfinite(rho), axis=1)
    inside = shared_inside(directions, max_theta_deg) & finite
    negative = (rho < 0) & finite[:, None]
    treated = np.where(negative, 0.0, rho)

    def share(mask, rows):
        return [round(float(np.count_nonzero(mask[rows, c]) / max(1, np.count_nonzero(rows))), 6)
                for c in range(3)]

    w = (directions.weight * directions.cos_theta_o)[inside][:, None]
    magnitude = np.sum(w * np.abs(rho[inside]), axis=0)
    below = np.sum(w * np.fmax(-rho[inside], 0.0), axis=0)
    record = {
        "treatment": TREATMENT,
        "negative_fraction": share(negative, finite),
        "negative_fraction_fitted": share(negative, inside),
        "negative_light_fraction": [round(float(b / m), 6) if m > 0 else 0.0 for b, m in zip(below, magnitude)],
        "most_negative": [round(float(min(0.0, np.min(rho[finite, c], initial=0.0))), 6) for c in range(3)],
    }
    albedo = directional_albedo(np.where(finite[:, None], treated, 0.0), directions)
    clipped = np.zeros_like(negative)
    if albedo is None:
        record.update(albedo=None, albedo_max=None, clipped_theta_i_deg=[])
    else:
        theta, value = albedo
        scale = np.where(value > 1.0, 1.0 / np.where(value > 1.0, value, 1.0), 1.0)  # (A, 3)
        _, band = np.unique(directions.theta_i, return_inverse=True)
        treated = treated * scale[band]
        clipped = (scale[band] < 1.0) & finite[:, None]
        record.update(
            albedo={"theta_i_deg": [round(float(np.degrees(t)), 3) for t in theta],
                    "rgb": [[round(float(v), 5) for v in row] for row in value]},
            albedo_max=[round(float(v), 5) for v in value.max(axis=0)],
            clipped_theta_i_deg=[round(float(np.degrees(t)), 3) for t in theta[np.any(value > 1.0, axis=1)]])
    record["clipped_fraction"] = share(clipped, finite)
    record["clipped_fraction_fitted"] = share(clipped, inside)
    return treated, record


def reference_samples(reference: dict, directions: DirectionSet, variant: str = DEFAULT_VARIANT,
                      max_theta_deg: float = 80.0) -> tuple[np.ndarray, dict | None]:
    """:func:`sample_reference`, then for a measured file (``measured``,
    ``measured_polarized``) :func:`treat_measurement`: (samples, its record or None)."""
    rho = sample_reference(reference, directions, variant)
    if not is_measured(reference):
        return rho, None
    return treat_measurement(rho, directions, max_theta_deg)


# --------------------------------------------------------------------------
# The reference's own Fresnel term
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Fresnel:
    """A Fresnel term as the JAX model and the plugin both take it.

    ``kind`` is ``"conductor"`` (``eta``, ``k`` RGB), ``"dielectric"``
    (``eta`` relative index) or ``"none"`` (the reference has none a
    Torrance–Sparrow fit could borrow). ``plugin`` holds the parameters
    that give the ``torrance_sparrow`` plugin the same term.
    """

    kind: str
    eta: tuple = ()
    k: tuple = ()
    plugin: dict | None = None


def _texture_rgb(texture) -> tuple[float, float, float]:
    import drjit as dr
    import mitsuba as mi

    value = np.array(texture.eval(dr.zeros(mi.SurfaceInteraction3f, 1)), dtype=np.float64).reshape(-1)
    return tuple(float(v) for v in np.broadcast_to(value[:3] if value.size >= 3 else value[:1], (3,)))


def _plain(values: tuple) -> float | list[float]:
    return values[0] if len(set(values)) == 1 else list(values)


def reference_fresnel(reference: dict, variant: str = DEFAULT_VARIANT) -> Fresnel:
    """The Fresnel term of ``reference`` as Mitsuba evaluates it.

    Conductors (``roughconductor``, ``conductor``): a ``material`` preset
    (Mitsuba's default ``"none"`` too) through
    :func:`pbrmodels.ior.conductor_rgb`, explicit ``eta``/``k`` textures
    through their RGB values. Dielectric interfaces (``roughdielectric``,
    ``dielectric``, ``roughplastic``, ``plastic``): the relative index
    ``eta`` the plugin computed from ``int_ior``/``ext_ior``.
    """
    if is_merl(reference) or is_measured(reference):
        return Fresnel("none")  # a table has no Fresnel term to borrow
    key = cache.reference_key(reference, variant, "fresnel")
    record = cache.load_record(key)
    if record is not None and record.get("kind") in ("conductor", "dielectric", "none"):
        return Fresnel(record["kind"], tuple(record.get("eta", ())), tuple(record.get("k", ())),
                       record.get("plugin"))
    fresnel = _mitsuba_fresnel(reference, variant)
    cache.store_record(key, {"kind": fresnel.kind, "eta": list(fresnel.eta), "k": list(fresnel.k),
                             "plugin": fresnel.plugin})
    return fresnel


def _mitsuba_fresnel(reference: dict, variant: str) -> Fresnel:
    """:func:`reference_fresnel` from the BSDF Mitsuba loads (no cache)."""
    import mitsuba as mi

    from pbrmodels.ior import conductor_rgb

    bsdf = load_bsdf(reference, variant)
    params = mi.traverse(bsdf)
    keys = set(params.keys())
    if "eta.value" in keys and "k.value" in keys:
        if "eta" not in reference and "k" not in reference:
            material = reference.get("material", "none")
            eta, k = (tuple(float(v) for v in a) for a in conductor_rgb(material))
            return Fresnel("conductor", eta, k, {"material": material})
        eta = _texture_rgb(params.properties["eta.value"][2])
        k = _texture_rgb(params.properties["k.value"][2])
        return Fresnel("conductor", eta, k, {"eta": _plain(eta), "k": _plain(k)})
    if "eta" in keys:
        eta = float(np.asarray(params["eta"]).reshape(-1)[0])
        return Fresnel("dielectric", (eta,), (), {"eta": eta})
    return Fresnel("none")
