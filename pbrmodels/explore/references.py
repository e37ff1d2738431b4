"""The explorer's references: presets, ``load_dict`` JSON, MERL and RGL files.

A reference is what ``pbrmodels fit --reference`` takes: a Mitsuba BSDF as
a ``load_dict`` dictionary. The explorer builds it from the page's choice
(:func:`reference_from`) and evaluates it with Mitsuba
(:func:`reference_brdf`, through :func:`pbrmodels.fits.reference.eval_bsdf`).
Files are read only where the user names them: a MERL or RGL path typed in
the page, or an ``@file.json`` in the JSON box.
"""

from __future__ import annotations

import copy
import functools
import json

import numpy as np

from pbrmodels.base.errors import UserError

#: Preset references (roughness set by the α slider).
PRESETS = {
    "rough copper": {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"},
    "rough gold": {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Au"},
    "rough glass": {"type": "roughdielectric", "distribution": "beckmann", "alpha": 0.15, "int_ior": "bk7"},
    "rough plastic": {"type": "roughplastic", "distribution": "beckmann", "alpha": 0.1,
                      "diffuse_reflectance": {"type": "rgb", "value": [0.35, 0.12, 0.08]}},
}
#: The other kinds of reference the page offers.
JSON, MERL, RGL = "load_dict JSON", "MERL file", "RGL file"
KINDS = (*PRESETS, JSON, MERL, RGL)
#: The α slider's range.
ALPHA_RANGE = (0.01, 1.0)


def reference_from(kind: str, text: str = "", alpha: float | None = None) -> dict:
    """The reference the page describes.

    Parameters
    ----------
    kind : str
        A preset name (:data:`PRESETS`), ``"load_dict JSON"``, ``"MERL file"``
        or ``"RGL file"``.
    text : str
        The JSON (inline or ``@file.json``) or the file path.
    alpha : float, optional
        The roughness slider: replaces the reference's ``alpha`` where it has one.

    Raises
    ------
    UserError
        One line: an unknown kind, bad JSON, a missing file, a bad α.
    """
    from pbrmodels.fits.reference import check_reference

    if kind in PRESETS:
        reference = copy.deepcopy(PRESETS[kind])
    elif kind == JSON:
        from pbrmodels.base.jsonarg import parse_json_argument

        if not text.strip():
            raise UserError("reference JSON: give a load_dict dictionary, e.g. "
                            '{"type": "roughconductor", "alpha": 0.2, "material": "Au"}')
        reference = parse_json_argument(text.strip(), "reference JSON")
    elif kind in (MERL, RGL):
        path = text.strip()
        if not path:
            raise UserError(f"{kind}: type the path of the file")
        _check_file(path, kind)
        reference = {"type": "merl" if kind == MERL else "measured", "filename": path}
    else:
        raise UserError(f"unknown reference kind {kind!r}; choose from {', '.join(KINDS)}")
    if alpha is not None and "alpha" in reference:
        lo, hi = ALPHA_RANGE
        if not lo <= alpha <= hi:
            raise UserError(f"reference α must be in [{lo:g}, {hi:g}], got {alpha:g}")
        reference["alpha"] = float(alpha)
    return check_reference(reference)


def _check_file(path: str, kind: str) -> None:
    from pathlib import Path

    p = Path(path)
    if not p.exists():
        raise UserError(f"{kind} {path!r}: no such file")
    if p.is_dir():
        raise UserError(f"{kind} {path!r} is a folder, not a file")


def has_roughness(reference: dict) -> bool:
    """Whether the α slider applies to ``reference``."""
    return "alpha" in reference


def load(reference: dict, variant: str = "llvm_ad_rgb"):
    """The reference loaded in Mitsuba (:func:`pbrmodels.fits.reference.load_bsdf`,
    which checks it and reads a MERL file's header first), and refuses a
    reference without a lobe to look at, as ``pbrmodels fit`` does."""
    from pbrmodels.fits.fitting import check_has_lobe
    from pbrmodels.fits.reference import load_bsdf

    bsdf = load_bsdf(reference, variant)
    check_has_lobe(bsdf, reference)
    return bsdf


def reference_brdf(bsdf, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """f(wi, wo) of a loaded reference, (N, 3) float64; a one-line
    :class:`UserError` where Mitsuba returns NaN or Inf."""
    from pbrmodels.fits.reference import eval_bsdf

    f = eval_bsdf(bsdf, wi, wo)
    if not np.all(np.isfinite(f)):
        raise UserError("the reference evaluates to NaN or Inf at some directions")
    return f


@functools.lru_cache(maxsize=16)
def _fresnel(key: str, variant: str):
    from pbrmodels.fits.reference import reference_fresnel

    return reference_fresnel(json.loads(key), variant)


def fresnel_of(reference: dict, variant: str = "llvm_ad_rgb"):
    """The reference's own Fresnel term (:func:`pbrmodels.fits.reference.reference_fresnel`),
    memoised per reference up to its roughness (a rough BSDF's Fresnel term
    does not depend on α: moving the α slider does not look it up again)."""
    smooth = {k: v for k, v in reference.items() if k not in ("alpha", "alpha_u", "alpha_v")}
    return _fresnel(json.dumps(smooth, sort_keys=True), variant)
