"""AD gradients against finite differences, for every parameter ``mi.traverse``
marks differentiable.

The quantity differentiated is the mean of ``eval`` (f·cos θo, all
channels) over a fixed set of direction pairs, half of them uniform on the
upper hemisphere and half near the mirror direction (where shape
parameters such as an exponent or a roughness matter). Each parameter is
moved along the all-ones direction (every channel of an RGB value at
once); the AD derivative (reverse mode) is compared with the central
difference.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np

from pbrmodels.validation import evaluate
from pbrmodels.validation.result import CheckResult, judged, skipped

#: relative agreement required between AD and the central difference
RELATIVE = 2e-2

#: parameters larger than this many numbers (bitmaps) are not differentiated
MAX_SIZE = 16

CLAIM = f"AD derivative of mean eval = central finite difference within {RELATIVE:g} relative"


def differentiable_keys(params) -> list[str]:
    """Keys of a ``mi.traverse`` result that are differentiable floating-point values of at most
    :data:`MAX_SIZE` numbers."""
    keys = []
    for key in params.keys():
        if params.flags(key) & int(mi.ParamFlags.NonDifferentiable):
            continue
        value = params[key]
        if not dr.is_float_v(value) or dr.width(value) > MAX_SIZE or dr.width(value) == 0:
            continue
        keys.append(key)
    return keys


def _directions(rng, count):
    wi = evaluate.random_directions(rng, count, upper=True)
    near = np.stack([-wi[:, 0], -wi[:, 1], wi[:, 2]], 1) + rng.normal(scale=0.1, size=wi.shape)
    near /= np.linalg.norm(near, axis=1, keepdims=True)
    near[:, 2] = np.abs(near[:, 2])
    wo = np.concatenate([evaluate.random_directions(rng, count // 2, upper=True), near[count // 2:]])
    return wi, wo.astype(np.float32)


def _scalar(x) -> float:
    return float(np.asarray(x, np.float64).ravel()[0])


def _difference(f, f0: float, step: float) -> float:
    """Central difference of ``f`` at 0, one-sided where a side is out of the plugin's range
    (it raises there: kd = 0 cannot step to −h)."""
    values = {}
    for offset in (step, -step):
        try:
            values[offset] = f(offset)
        except Exception:  # a parameter range check refused the stepped value
            pass
    if len(values) == 2:
        return (values[step] - values[-step]) / (2 * step)
    if step in values:
        return (values[step] - f0) / step
    if -step in values:
        return (f0 - values[-step]) / step
    raise ValueError("the parameter cannot be moved by ±%g in either direction" % step)


def gradient_against_fd(bsdf, key: str, wi: np.ndarray, wo: np.ndarray, ctx=None) -> dict:
    """AD and central-difference derivatives of the mean ``eval`` with respect to ``key``.

    Returns
    -------
    dict
        ``value`` (the parameter), ``step``, ``ad``, ``fd``, ``mean`` (the
        mean eval) and ``allowed`` (the tolerated |ad − fd|).
    """
    ctx = ctx or evaluate.validation_context(bsdf)
    params = mi.traverse(bsdf)
    original = type(params[key])(params[key])
    x0 = np.asarray(original, np.float64).ravel()
    step = 1e-3 * max(float(np.abs(x0).max()), 0.1)
    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = mi.Vector3f(wi[:, 0], wi[:, 1], wi[:, 2])
    w = mi.Vector3f(wo[:, 0], wo[:, 1], wo[:, 2])

    def mean_eval(offset: float, grad: bool = False):
        x = type(original)(original) + offset
        if grad:
            dr.enable_grad(x)
        params[key] = x
        params.update()
        value = bsdf.eval(ctx, si, w)
        total = dr.mean(value, axis=None)
        return total, x

    try:
        total, x = mean_eval(0.0, grad=True)
        dr.backward(total)
        ad = _scalar(dr.sum(dr.grad(x), axis=None))
        mean = _scalar(dr.detach(total))
        fd = _difference(lambda offset: _scalar(mean_eval(offset)[0]), mean, step)
    finally:  # leave the BSDF as it was (validate reuses the object)
        params[key] = original
        params.update()
    # float32 round-off of the two means, amplified by 1/(2h), bounds what FD can resolve
    allowed = RELATIVE * max(abs(fd), abs(ad)) + 1e-5 * abs(mean) / step
    return {"value": x0.tolist(), "step": step, "ad": ad, "fd": fd, "mean": mean, "allowed": allowed}


def check_gradients(bsdf_dict: dict, *, count: int = 4096, seed: int = 5, quick: bool = False) -> CheckResult:
    """AD against finite differences for each differentiable parameter (an AD variant must be active).

    The statistic is the largest |AD − FD| in units of the allowed
    difference (``RELATIVE`` × |FD| plus the float32 resolution of the
    difference quotient): passes at ≤ 1. ``data["parameters"]`` lists each
    parameter's derivatives.
    """
    if not dr.is_diff_v(mi.Float):
        return skipped("gradients", CLAIM, f"{mi.variant()} is not an AD variant (use *_ad_*)")
    bsdf = evaluate.load_bsdf(bsdf_dict)
    keys = differentiable_keys(mi.traverse(bsdf))
    if not keys:
        return skipped("gradients", CLAIM, "mi.traverse exposes no differentiable parameter")
    rng = np.random.default_rng(seed)
    wi, wo = _directions(rng, max(256, count // 4) if quick else count)
    ctx = evaluate.validation_context(bsdf)
    results = {key: gradient_against_fd(bsdf, key, wi, wo, ctx) for key in keys}
    excess = {key: abs(r["ad"] - r["fd"]) / r["allowed"] if r["allowed"] > 0 else
              (0.0 if r["ad"] == r["fd"] else math.inf) for key, r in results.items()}
    worst = max(excess, key=lambda k: np.nan_to_num(excess[k], nan=math.inf))
    stat = float(excess[worst])
    r = results[worst]
    message = f"worst {worst}: AD {r['ad']:.6g}, FD {r['fd']:.6g} ({len(keys)} parameters: {', '.join(keys)})"
    ok = math.isfinite(stat) and stat <= 1.0
    return judged("gradients", CLAIM, stat if math.isfinite(stat) else math.inf, 1.0, ok, message,
                  {"parameters": results})
