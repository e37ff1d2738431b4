"""Helmholtz reciprocity of the reflection part: f(ωi, ωo) = f(ωo, ωi)."""

from __future__ import annotations

import math

import mitsuba as mi
import numpy as np

from pbrmodels.validation import evaluate
from pbrmodels.validation.result import CheckResult, judged, skipped

#: relative difference allowed between f(a, b) and f(b, a) (float32 arithmetic)
RELATIVE = 2e-4

#: values below this are not compared (the relative difference of two round-offs means nothing)
FLOOR = 1e-6

CLAIM = f"f(wi, wo) = f(wo, wi) for reflection within {RELATIVE:g} relative (where f > {FLOOR:g})"


def declares_nonreciprocal(bsdf) -> bool:
    """True when the BSDF object says it is not reciprocal (attribute ``reciprocal = False``).

    A Python plugin whose model is non-reciprocal by design (Phong's 1975
    Fresnel weight W(i), which depends on the light's angle only) sets that
    attribute; the reciprocity check is then skipped with that reason.
    """
    return getattr(bsdf, "reciprocal", True) is False


def check_reciprocity(bsdf_dict: dict, *, count: int = 20000, seed: int = 2, quick: bool = False,
                      honour_declaration: bool = True) -> CheckResult:
    """f(a, b) against f(b, a) at ``count`` random pairs on the upper hemisphere.

    f is ``eval / cos θo``. The statistic is the largest relative difference
    over the pairs and channels where either value exceeds :data:`FLOOR`.
    Transmission is not tested: its reciprocity carries a factor η² that
    depends on the convention of the BSDF. A BSDF that declares itself
    non-reciprocal (:func:`declares_nonreciprocal`) is skipped unless
    ``honour_declaration`` is False (then it is measured like any other).
    """
    bsdf = evaluate.load_bsdf(bsdf_dict)
    if honour_declaration and declares_nonreciprocal(bsdf):
        return skipped("reciprocity", CLAIM, "the BSDF declares itself non-reciprocal (reciprocal = False)")
    if not evaluate.validated_flags(bsdf) & int(mi.BSDFFlags.Reflection):
        return skipped("reciprocity", CLAIM, "the BSDF has no smooth reflection component")
    count = min(count, 1000 if not evaluate.is_jit() else 4000) if quick or not evaluate.is_jit() else count
    rng = np.random.default_rng(seed)
    ctx = evaluate.validation_context(bsdf)
    a, b = evaluate.random_directions(rng, count, upper=True), evaluate.random_directions(rng, count, upper=True)
    f_ab = evaluate.eval_pdf(bsdf, a, b, ctx)[0] / b[:, 2:3]
    f_ba = evaluate.eval_pdf(bsdf, b, a, ctx)[0] / a[:, 2:3]
    larger = np.fmax(np.abs(f_ab), np.abs(f_ba))
    compared = (larger > FLOOR) & np.isfinite(f_ab) & np.isfinite(f_ba)
    if not compared.any():
        return judged("reciprocity", CLAIM, math.nan, RELATIVE, False, f"f ≤ {FLOOR:g} at every pair")
    rel = np.where(compared, np.abs(f_ab - f_ba) / np.where(compared, larger, 1.0), 0.0)
    i, c = np.unravel_index(np.argmax(rel), rel.shape)
    stat = float(rel[i, c])
    message = (f"{int(compared.any(1).sum())} pairs agree" if stat <= RELATIVE else
               f"worst at a={evaluate.vec(a[i], 3)}, b={evaluate.vec(b[i], 3)}: "
               f"f(a,b) = {f_ab[i, c]:.6g}, f(b,a) = {f_ba[i, c]:.6g}")
    return judged("reciprocity", CLAIM, stat, RELATIVE, stat <= RELATIVE, message, {"count": count})
