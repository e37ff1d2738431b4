"""Finite, non-negative values where plugins usually break.

Directions exactly at and just off the horizon (cos θ = 0, ±1e-7, 1e-4),
below it, at the poles, and sample variates on the edges of [0, 1]²; and
the same at extreme parameter values, fuzzed from the given dictionary:
each numeric parameter scaled by 10⁻³…10³ (log-uniform, plus the ends and
0), one at a time. A fuzzed dictionary that the plugin refuses to load is
out of its documented range and is not counted.
"""

from __future__ import annotations


import numpy as np

from pbrmodels.validation import evaluate
from pbrmodels.validation.result import CheckResult, judged

CLAIM = ("eval, pdf and sample are finite and non-negative at grazing, below-horizon and polar "
         "directions, also at fuzzed extreme parameter values")

#: scale factors every numeric parameter is tried at, besides 0 and the random ones
EXTREME_SCALES = (1e-3, 1e3)

#: parameters never fuzzed (they are not physical quantities of the lobe)
NOT_FUZZED = {"type", "id"}


def edge_directions(rng: np.random.Generator, count: int) -> np.ndarray:
    """Directions on the sphere with many exactly or nearly grazing, and both poles, ``(count, 3)``."""
    d = evaluate.random_directions(rng, count).astype(np.float64)
    q = count // 4
    d[:q, 2] = 0.0  # exactly grazing
    d[q: 2 * q, 2] = rng.choice([1e-7, -1e-7, 1e-4, -1e-4], q)
    d[2 * q: 2 * q + 8] = [0, 0, 1]
    d[2 * q + 8: 2 * q + 16] = [0, 0, -1]
    norms = np.linalg.norm(d, axis=1, keepdims=True)
    return (d / np.where(norms > 0, norms, 1)).astype(np.float32)


#: sample variates on the edges of the unit square
EDGE_VARIATES = [[0, 0], [1, 1], [0, 1], [1, 0], [1e-8, 0.5], [0.999999, 0.5], [0.5, 0], [0.5, 1]]


def non_finite_problems(bsdf, rng: np.random.Generator, count: int, strict: bool = False) -> list[str]:
    """What is wrong (empty when nothing) with ``bsdf`` at edge directions and edge variates.

    ``strict`` also requires the direction and pdf of rejected samples (zero
    weight) to be finite, which Mitsuba's integrators never read.
    """
    ctx = evaluate.validation_context(bsdf)
    wi, wo = edge_directions(rng, count), edge_directions(rng, count)
    problems = []

    def report(what, values, where):
        bad = ~np.isfinite(values) if where == "finite" else ~(values >= 0)
        bad = bad.reshape(len(values), -1).any(1)
        if bad.any():
            i = int(np.argmax(bad))
            problems.append(f"{what} {'not finite' if where == 'finite' else 'negative'} at "
                            f"wi={evaluate.vec(wi[i], 4)}, wo={evaluate.vec(wo[i], 4)} "
                            f"({int(bad.sum())} of {len(values)})")

    for method in ("eval_pdf", "separate"):
        value, pdf = evaluate.eval_pdf(bsdf, wi, wo, ctx, method=method)
        name = "eval_pdf()" if method == "eval_pdf" else "eval()/pdf()"
        for label, v in ((f"{name} value", value), (f"{name} pdf", pdf)):
            report(label, v, "finite")
            report(label, np.nan_to_num(v, nan=0.0), "non-negative")
    s1 = rng.random(count).astype(np.float32)
    s2 = rng.random((count, 2)).astype(np.float32)
    s2[: len(EDGE_VARIATES)] = EDGE_VARIATES
    wo_s, weight, pdf_s = evaluate.sample(bsdf, wi, s1, s2, ctx)
    report("sample() weight", weight, "finite")
    # a rejected sample (weight 0) is never followed: its wo and pdf may be anything, as in Mitsuba
    used = np.any(weight != 0, axis=1) | strict
    report("sample() wo", np.where(used[:, None], wo_s, 0.0), "finite")
    report("sample() pdf", np.where(used, pdf_s, 0.0), "finite")
    report("sample() weight", np.nan_to_num(weight, nan=0.0), "non-negative")
    return problems


def fuzzed_parameters(bsdf_dict: dict, rng: np.random.Generator, per_parameter: int = 2):
    """Dictionaries with one numeric parameter moved to an extreme value each.

    Floats, lists of floats (RGB) and the ``value`` of an ``rgb`` or
    ``spectrum`` dictionary are scaled by each factor in
    :data:`EXTREME_SCALES`, by ``per_parameter`` random log-uniform factors
    in [10⁻³, 10³], and set to 0. Yields ``(key, value, dictionary)``.
    """
    for key, value in bsdf_dict.items():
        if key in NOT_FUZZED or isinstance(value, bool):
            continue
        nested = isinstance(value, dict) and value.get("type") in ("rgb", "spectrum") and "value" in value
        number = value["value"] if nested else value
        array = np.asarray(number) if isinstance(number, (int, float, list, tuple)) else None
        if array is None or array.dtype.kind not in "if" or array.size == 0:
            continue
        base = np.where(array == 0, 1.0, array.astype(np.float64))
        scales = list(EXTREME_SCALES) + list(10 ** rng.uniform(-3, 3, per_parameter)) + [0.0]
        for scale in scales:
            new = base * scale
            new_value = float(new) if array.ndim == 0 else new.tolist()
            if nested:
                new_value = {**value, "value": new_value}
            yield key, new_value, {**bsdf_dict, key: new_value}


def check_finite(bsdf_dict: dict, *, count: int = 2048, seed: int = 3, fuzz: int | None = None,
                 quick: bool = False, strict: bool = False) -> CheckResult:
    """No NaN, Inf or negative values at edge directions, for the given and for fuzzed parameters.

    Parameters
    ----------
    bsdf_dict : dict
    count : int
        Direction pairs per parameter set.
    seed : int
    fuzz : int, optional
        Random scale factors per numeric parameter besides the fixed extremes
        (default 2, quick 1); 0 disables the parameter fuzzing.
    quick : bool
    strict : bool
        Also require rejected samples' direction and pdf to be finite (see
        :func:`non_finite_problems`).

    Notes
    -----
    The statistic is the number of parameter sets with a problem (passes at
    0); the message names the first problem found.
    """
    rng = np.random.default_rng(seed)
    if not evaluate.is_jit():
        count = min(count, 256)
    bsdf = evaluate.load_bsdf(bsdf_dict)
    failures = [("given parameters", p) for p in non_finite_problems(bsdf, rng, count, strict)[:1]]
    tried, refused = 1, 0
    fuzz = (1 if quick else 2) if fuzz is None else fuzz
    if fuzz > 0:
        for key, value, fuzzed in fuzzed_parameters(bsdf_dict, rng, fuzz):
            try:
                bsdf = evaluate.load_bsdf(fuzzed)
            except Exception:  # out of the plugin's documented range: refused at load time, as it should
                refused += 1
                continue
            tried += 1
            problems = non_finite_problems(bsdf, rng, count // 2, strict)
            if problems:
                failures.append((f"{key} = {value}", problems[0]))
    message = (f"{tried} parameter sets finite ({refused} fuzzed sets refused at load)" if not failures else
               f"{failures[0][0]}: {failures[0][1]}")
    return judged("finite", CLAIM, float(len(failures)), 0.0, not failures, message,
                  {"parameter_sets": tried, "refused": refused,
                   "failures": [f"{where}: {what}" for where, what in failures]})
