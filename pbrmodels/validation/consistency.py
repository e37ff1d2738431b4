"""The BSDF's methods agree with one another.

* **eval_pdf**: ``eval`` and ``pdf`` return what ``eval_pdf`` returns (an
  integrator may call either), at random direction pairs on the sphere.
* **sample_weight**: the weight ``sample`` returns is ``eval / pdf`` at
  the sampled direction, with the density ``sample`` reports (``bs.pdf``).
  Whether that density is the one ``pdf`` gives, i.e. whether ``sample``
  really draws from ``pdf``, is the χ² test's question.
"""

from __future__ import annotations

import math

import numpy as np

from pbrmodels.validation import evaluate
from pbrmodels.validation.result import CheckResult, judged

#: relative (and absolute) agreement required between the methods, float32 arithmetic
RELATIVE, ABSOLUTE = 1e-4, 1e-6

EVAL_PDF_CLAIM = f"eval() and pdf() equal eval_pdf() within {RELATIVE:g} relative + {ABSOLUTE:g}"
WEIGHT_CLAIM = f"sample()'s weight equals eval(wo)/bs.pdf within {RELATIVE:g} relative + {ABSOLUTE:g}"


def _excess(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a − b| in units of the allowed difference (≤ 1 passes); NaN where either is not finite."""
    out = np.abs(a - b) / (RELATIVE * np.maximum(np.abs(a), np.abs(b)) + ABSOLUTE)
    return np.where(np.isfinite(a) & np.isfinite(b), out, np.nan)


def check_eval_pdf(bsdf_dict: dict, *, count: int = 20000, seed: int = 0, quick: bool = False) -> CheckResult:
    """``eval``/``pdf`` against ``eval_pdf`` at ``count`` random direction pairs.

    Both directions are uniform on the sphere (so below-horizon pairs, where
    both must give 0, are included). The statistic is the largest
    difference in units of the allowed one (passes at ≤ 1). Pairs where a
    method returns a non-finite value are left to the finiteness check.
    """
    count = min(count, 4000) if quick or not evaluate.is_jit() else count
    rng = np.random.default_rng(seed)
    bsdf = evaluate.load_bsdf(bsdf_dict)
    ctx = evaluate.validation_context(bsdf)
    wi, wo = evaluate.random_directions(rng, count), evaluate.random_directions(rng, count)
    joint = evaluate.eval_pdf(bsdf, wi, wo, ctx)
    separate = evaluate.eval_pdf(bsdf, wi, wo, ctx, method="separate")
    value_excess = _excess(joint[0], separate[0]).max(1)
    pdf_excess = _excess(joint[1], separate[1])
    worst = np.fmax(value_excess, pdf_excess)
    if np.isnan(worst).all():
        return judged("eval_pdf", EVAL_PDF_CLAIM, math.nan, 1.0, False, "no finite values to compare")
    i = int(np.nanargmax(worst))
    which = "eval" if np.nan_to_num(value_excess[i]) >= np.nan_to_num(pdf_excess[i]) else "pdf"
    message = (f"worst {which}() at wi={evaluate.vec(wi[i], 3)}, wo={evaluate.vec(wo[i], 3)}: "
               f"eval_pdf {joint[0][i].tolist() if which == 'eval' else joint[1][i]:}, "
               f"{which}() {separate[0][i].tolist() if which == 'eval' else separate[1][i]}")
    stat = float(np.nanmax(worst))
    return judged("eval_pdf", EVAL_PDF_CLAIM, stat, 1.0, stat <= 1.0,
                  message if stat > 1.0 else f"{count} pairs agree", {"count": count})


def check_sample_weight(bsdf_dict: dict, *, count: int = 20000, seed: int = 1, quick: bool = False) -> CheckResult:
    """``sample``'s weight against ``eval(wo) / bs.pdf`` at its own samples.

    ``wi`` is uniform on the upper hemisphere. Samples that ``sample``
    rejects (zero weight) must have ``eval = 0`` or a zero pdf there; a
    positive weight with ``bs.pdf = 0`` fails. The statistic is the largest
    difference in units of the allowed one (passes at ≤ 1).
    """
    count = min(count, 4000) if quick or not evaluate.is_jit() else count
    rng = np.random.default_rng(seed)
    bsdf = evaluate.load_bsdf(bsdf_dict)
    ctx = evaluate.validation_context(bsdf)
    wi = evaluate.random_directions(rng, count, upper=True)
    s1, s2 = evaluate.uniform_variates(rng, count)
    wo, weight, bs_pdf = evaluate.sample(bsdf, wi, s1, s2, ctx)
    value, _ = evaluate.eval_pdf(bsdf, wi, wo.astype(np.float32), ctx)
    sampled = np.any(weight != 0, axis=1) & np.isfinite(weight).all(1)
    positive_pdf = bs_pdf > 0
    expected = value / np.where(positive_pdf, bs_pdf, 1.0)[:, None]
    excess = np.nan_to_num(_excess(weight, expected), nan=0.0).max(1)  # non-finite: the finiteness check's
    excess = np.where(sampled, np.where(positive_pdf, excess, np.inf), 0.0)
    if not sampled.any():
        return judged("sample_weight", WEIGHT_CLAIM, math.nan, 1.0, False, "sample() returned no sample")
    stat = float(excess.max())
    i = int(np.argmax(excess))
    message = (f"{int(sampled.sum())} of {count} samples agree" if stat <= 1.0 else
               f"worst at wi={evaluate.vec(wi[i], 3)}, wo={evaluate.vec(wo[i], 3)}: weight "
               f"{evaluate.vec(weight[i], 6)}, eval/pdf {evaluate.vec(expected[i], 6)}")
    return judged("sample_weight", WEIGHT_CLAIM, stat, 1.0, stat <= 1.0, message,
                  {"count": count, "sampled": int(sampled.sum())})
