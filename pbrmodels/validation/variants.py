"""The scalar variant and the JIT variant compute the same values.

A plugin's Python code runs per sample in ``scalar_*`` variants and is
traced into one kernel in ``llvm_*``/``cuda_*`` ones; the two paths differ
(``dr.select`` evaluates both branches eagerly with Python floats in
scalar variants, a Python ``if`` on a mask only works there). This check
evaluates ``eval_pdf`` and ``sample`` at the same directions and variates
in both and compares them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mitsuba as mi
import numpy as np

from pbrmodels.validation import evaluate
from pbrmodels.validation.result import CheckResult, judged, skipped

#: agreement required between the variants' eval_pdf (scalar variants compute in Python floats,
#: i.e. float64, JIT ones in float32)
RELATIVE, ABSOLUTE = 1e-5, 1e-6

#: ... and between their samples: sampling a sharp lobe (cos θ = u^(1/(n+1)) near 1, then
#: sin θ = √(1 − cos²θ)) loses digits in float32, so wo, weight and pdf agree less closely
SAMPLE_RELATIVE, SAMPLE_ABSOLUTE = 1e-3, 1e-5

#: fraction of samples allowed to take another branch (a variate on a component's boundary)
SAMPLE_BRANCH_FRACTION = 0.01

CLAIM = (f"scalar and JIT variants agree: eval_pdf within {RELATIVE:g} relative + {ABSOLUTE:g}, "
         f"sample() within {SAMPLE_RELATIVE:g} + {SAMPLE_ABSOLUTE:g} but for {SAMPLE_BRANCH_FRACTION:.0%} "
         "of the variates")


def counterpart(variant: str) -> str:
    """The other variant of the pair: ``llvm_ad_rgb`` ↔ ``scalar_rgb``, ``cuda_spectral`` → ``scalar_spectral``."""
    parts = variant.split("_")
    if parts[0] == "scalar":
        return "llvm_ad_" + "_".join(parts[1:])
    rest = parts[2:] if len(parts) > 1 and parts[1] == "ad" else parts[1:]
    return "scalar_" + "_".join(rest)


def _evaluate_all(bsdf_dict, wi, wo, s1, s2):
    bsdf = evaluate.load_bsdf(bsdf_dict)
    ctx = evaluate.validation_context(bsdf)
    value, pdf = evaluate.eval_pdf(bsdf, wi, wo, ctx)
    swo, weight, spdf = evaluate.sample(bsdf, wi, s1, s2, ctx)
    return value, pdf, swo, weight, spdf


def _close(a, b, rtol=RELATIVE, atol=ABSOLUTE):
    """Per row: a and b agree (NaN equals NaN: finiteness is another check's)."""
    a, b = a.reshape(len(a), -1), b.reshape(len(b), -1)
    same = np.isclose(a, b, rtol=rtol, atol=atol, equal_nan=True)
    return same.all(1), np.nanmax(np.abs(a - b) / (rtol * np.abs(b) + atol), axis=1, initial=0.0)


def check_variants(bsdf_dict: dict, *, activate: Callable[[str], object], count: int = 256, seed: int = 4,
                   quick: bool = False) -> CheckResult:
    """``eval_pdf`` and ``sample`` in the active variant against its scalar (or JIT) counterpart.

    Parameters
    ----------
    bsdf_dict : dict
    activate : callable
        ``activate(variant)`` makes a variant active with every needed
        plugin registered (:func:`pbrmodels.validation.validate` passes one
        that also re-registers a ``--plugin`` module). The active variant is
        restored afterwards.
    count : int
        Direction pairs (scalar variants loop in Python: keep it small).
    seed : int
    quick : bool
        Use a quarter of ``count``.

    Notes
    -----
    The statistic is the largest difference in units of the allowed one
    over ``eval_pdf`` (passes at ≤ 1); sample() rows that differ count
    against :data:`SAMPLE_BRANCH_FRACTION`.
    """
    main = mi.variant()
    other = counterpart(main)
    if other not in mi.variants():
        return skipped("scalar_vs_jit", CLAIM, f"this Mitsuba build has no {other} variant")
    count = max(16, count // 4) if quick else count
    rng = np.random.default_rng(seed)
    wi = evaluate.random_directions(rng, count, upper=True)
    wi[: count // 8] = evaluate.random_directions(rng, count // 8)  # some from below
    wo = evaluate.random_directions(rng, count)
    s1, s2 = evaluate.uniform_variates(rng, count)
    results = {main: _evaluate_all(bsdf_dict, wi, wo, s1, s2)}
    try:
        activate(other)
        results[other] = _evaluate_all(bsdf_dict, wi, wo, s1, s2)
    finally:
        activate(main)
    scalar = main if main.startswith("scalar") else other
    jit = other if scalar == main else main
    (v_s, p_s, wo_s, w_s, sp_s), (v_j, p_j, wo_j, w_j, sp_j) = results[scalar], results[jit]
    ok_v, ex_v = _close(v_j, v_s)
    ok_p, ex_p = _close(p_j, p_s)
    stat = float(max(ex_v.max(), ex_p.max()))
    # a rejected sample (zero weight in both) may have any wo and pdf
    used = np.any(w_j != 0, axis=1) | np.any(w_s != 0, axis=1)
    tol = {"rtol": SAMPLE_RELATIVE, "atol": SAMPLE_ABSOLUTE}
    ok_sample = _close(wo_j, wo_s, **tol)[0] & _close(w_j, w_s, **tol)[0] & _close(sp_j, sp_s, **tol)[0]
    branch = float((used & ~ok_sample).sum() / max(1, used.sum()))
    ok = bool(ok_v.all() and ok_p.all() and branch <= SAMPLE_BRANCH_FRACTION)
    if ok:
        message = f"{count} pairs agree ({scalar} vs {jit}); {branch:.1%} of samples differ"
    elif not (ok_v.all() and ok_p.all()):
        i = int(np.argmax(np.fmax(ex_v, ex_p)))
        message = (f"eval_pdf differs at wi={evaluate.vec(wi[i], 3)}, wo={evaluate.vec(wo[i], 3)}: "
                   f"{scalar} {evaluate.vec(v_s[i], 6)} / {p_s[i]:.6g}, "
                   f"{jit} {evaluate.vec(v_j[i], 6)} / {p_j[i]:.6g}")
    else:
        message = f"sample() differs for {branch:.1%} of the variates ({scalar} vs {jit})"
    if math.isnan(stat):
        stat = math.inf
    return judged("scalar_vs_jit", CLAIM, stat, 1.0, ok, message,
                  {"count": count, "sample_rows_differing": branch, "variants": [scalar, jit]})
