"""Converged renders: a plan of passes, their sums, the error estimate, when to stop.

A render is a *plan of passes*: pass ``k`` renders ``spp_k`` samples per
pixel with its own sampler seed (:func:`pass_seed`), independently of every
other pass. Each pass returns its per-pixel mean X_k; :class:`PassSums`
keeps, in float64 and in pass order,

.. math::

    S = \\sum_k s_k, \\qquad A = \\sum_k s_k X_k, \\qquad B = \\sum_k s_k X_k^2,

from which the image is the mean μ = A / S and the per-pixel standard error
of that mean follows from the pass-to-pass spread. With per-sample variance
σ², Var X_k = σ²/s_k, so Σ s_k (X_k − μ)² = B − A²/S has expectation
(K − 1) σ² for K passes, whatever their sizes, and

.. math::

    \\hat\\sigma^2 = \\frac{B - A^2/S}{K - 1}, \\qquad
    \\mathrm{SE} = \\sqrt{\\hat\\sigma^2 / S}.

Because a pass is a pure function of (scene, integrator, spp, seed) and the
sums are formed in pass order, the result depends only on the plan, never on
where or in which order the passes ran: a distributed render of a plan equals
the in-process one pixel for pixel.

The error of an image
---------------------
:func:`relative_error` summarizes the per-pixel standard errors in one
number, the *relative RMS error*

.. math::

    E = \\sqrt{\\frac{1}{N} \\sum_{p, c} \\frac{\\mathrm{SE}_{pc}^2}{\\mu_{pc}^2 + \\varepsilon}},
    \\qquad \\varepsilon = 10^{-2},

over the N pixel channels (R, G, B). E² is the expected relative MSE
(:func:`pbrmodels.images.compare.relative_mse`, the same ε) between this render and
the converged image, so a target error of 0.01 means "an expected relMSE of
10⁻⁴ against the truth". Why this statistic:

* fireflies cannot hide in it. A firefly pixel is a pass with a huge sample;
  its spread across passes makes its SE large, and a *mean of squares* is
  dominated by its largest terms: one pixel in 10⁴ with 100 × the typical
  relative error contributes as much as all the other pixels together. In a
  mean of |relative error|, a median or any percentile below 100, a few such
  pixels vanish; the render would stop with the fireflies still there.
* it does not explode on dark pixels: ε bounds the denominator (a pixel
  darker than 0.1 counts its absolute error against 0.1), where a plain
  per-pixel ratio SE/μ is unbounded as μ → 0.
* it is itself estimated well: it averages 10⁴–10⁶ per-pixel variance
  estimates, so its own noise is small even with few passes, unlike the
  maximum over pixels, an extreme value of noisy estimates that would stop
  far too late.

The estimate needs at least two passes, and is trusted for stopping only
after :data:`MIN_PASSES`: with K passes each per-pixel variance estimate has
K − 1 degrees of freedom. Like every sample-based estimate it cannot see a
firefly that no pass has drawn yet.

Stopping
--------
:class:`StoppingRule`: stop when E ≤ ``target_error`` (after
:data:`MIN_PASSES` passes), when the plan's ``max_spp`` samples per pixel are
done (the plan ends), or when ``max_time`` seconds have passed. The first two
are decided after each pass merged in pass order, so they stop after the same
pass wherever the passes ran; a time limit depends on the machine.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from pbrmodels.base import limits
from pbrmodels.base.errors import UserError

#: Samples (pixels × spp) per rendering pass at most: a bound on a pass's memory.
PASS_SAMPLES = 1 << 22

#: A fixed-spp render is split into at least this many passes (where spp allows),
#: so that every render carries an error estimate.
DEFAULT_PASSES = 8

#: A target-error render plans passes of max_spp / TARGET_PASSES samples per pixel (or fewer),
#: fine enough to stop soon after the target is reached.
TARGET_PASSES = 64

#: Passes before the error estimate may stop a render on its target.
MIN_PASSES = 4

#: ε of the relative error, the same as :data:`pbrmodels.images.compare.RELMSE_EPSILON`.
RELATIVE_EPSILON = 1e-2

#: The largest spp a target-error render takes when no ``max_spp`` is given.
DEFAULT_MAX_SPP = 1 << 16

#: Name of the EXR layer holding the per-pixel standard error.
STDERR_LAYER = "stderr"

#: The statistic written into headers as ``error_statistic``.
ERROR_STATISTIC = "relative RMS standard error, sqrt(mean(SE^2 / (mean^2 + 0.01))) over RGB"


# ---------------------------------------------------------------- the plan

def pass_seed(seed: int, k: int) -> int:
    """The sampler seed of pass ``k``: ``seed`` itself for k = 0, otherwise a
    32-bit seed derived from (seed, k), independent of other seeds' passes.

    Examples
    --------
    >>> pass_seed(7, 0)
    7
    >>> pass_seed(7, 1) == pass_seed(7, 1) != pass_seed(8, 1)
    True
    """
    if k == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, k]).generate_state(1)[0])


@dataclass(frozen=True)
class Pass:
    """One pass of a plan: its index, sampler seed and samples per pixel."""

    index: int
    seed: int
    spp: int


@dataclass(frozen=True)
class PassPlan:
    """Passes of ``pass_spp`` samples per pixel, seeds from ``seed``, until
    ``max_spp`` samples per pixel (the last pass trimmed to land on it).

    The plan is lazy (:meth:`passes` is a generator) and bounded by ``max_spp``.

    Examples
    --------
    >>> [p.spp for p in PassPlan(seed=0, pass_spp=3, max_spp=8).passes()]
    [3, 3, 2]
    >>> PassPlan(seed=0, pass_spp=3, max_spp=8).count
    3
    """

    seed: int
    pass_spp: int
    max_spp: int

    def __post_init__(self):
        for name in ("pass_spp", "max_spp"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
                raise UserError(f"{name} must be a positive integer, got {value!r}")

    @property
    def count(self) -> int:
        """The number of passes if none stops the render early."""
        return math.ceil(self.max_spp / self.pass_spp)

    def passes(self) -> Iterator[Pass]:
        done = 0
        for k in range(self.count):
            spp = min(self.pass_spp, self.max_spp - done)
            done += spp
            yield Pass(k, pass_seed(self.seed, k), spp)


@dataclass(frozen=True)
class SizedPlan:
    """Passes of the given ``sizes`` (samples per pixel, in order), seeds
    from ``seed``: pass k is ``Pass(k, pass_seed(seed, k), sizes[k])``.

    Examples
    --------
    >>> plan = SizedPlan(seed=0, sizes=(4, 9, 25))
    >>> [p.spp for p in plan.passes()], plan.count, plan.max_spp, plan.pass_spp
    ([4, 9, 25], 3, 38, 4)
    """

    seed: int
    sizes: tuple

    def __post_init__(self):
        if not self.sizes or any(isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0
                                 for v in self.sizes):
            raise UserError(f"sizes must be positive integers, got {self.sizes!r}")

    @property
    def count(self) -> int:
        """The number of passes if none stops the render early."""
        return len(self.sizes)

    @property
    def max_spp(self) -> int:
        """The samples per pixel of the whole plan."""
        return int(sum(self.sizes))

    @property
    def pass_spp(self) -> int:
        """The first (smallest) pass."""
        return int(self.sizes[0])

    def passes(self) -> Iterator[Pass]:
        for k, spp in enumerate(self.sizes):
            yield Pass(k, pass_seed(self.seed, k), int(spp))


def pass_spp_for(max_spp: int, pixels: int, *, passes: int = DEFAULT_PASSES,
                 pass_samples: int | None = None) -> int:
    """Samples per pixel of each pass: at most ``pass_samples`` (default
    :data:`PASS_SAMPLES`) samples per pass, and at least ``passes`` passes
    where ``max_spp`` allows.

    Examples
    --------
    >>> pass_spp_for(64, 256 * 256)
    8
    >>> pass_spp_for(4096, 512 * 512)
    16
    >>> pass_spp_for(4, 64, pass_samples=64)
    1
    """
    pass_samples = pass_samples or PASS_SAMPLES
    return max(1, min(pass_samples // max(1, pixels), math.ceil(max_spp / passes)))


# ---------------------------------------------------------------- structured samplers

#: Mitsuba's samplers whose samples of a pixel form one pattern (strata, a jittered grid, an
#: orthogonal array, a low-discrepancy sequence), by class name → plugin name. Rendering them in
#: passes of 1 spp with fresh seeds throws the pattern away: the image is then as noisy as with
#: ``independent``.
STRUCTURED_SAMPLERS = {
    "StratifiedSampler": "stratified",
    "MultijitterSampler": "multijitter",
    "OrthogonalSampler": "orthogonal",
    "LowDiscrepancySampler": "ldsampler",
}

#: What each structured sampler makes of a sample count (Mitsuba 3.9.1 rounds it up to this).
SAMPLER_COUNTS = {
    "stratified": "a square",
    "multijitter": "a product of two near-equal factors",
    "orthogonal": "the square of a prime (at least 4)",
    "ldsampler": "a power of four",
}


#: The smallest pass of a structured sampler: 2 × 2 strata (a pass of 1 sample has no strata).
STRUCTURED_MIN_SPP = 4


def structured_pass_spp(own_count, wanted: int) -> int:
    """The pass size of a structured sampler: the largest of its own sample
    counts at most ``wanted`` (its smallest if none is), where
    ``own_count(n)`` is what the sampler makes of n (non-decreasing in n).

    Each pass is then one complete pattern of the sampler with its own seed:
    independent randomized replications (for ``ldsampler``, independently
    scrambled sequences, as randomized quasi-Monte Carlo estimates its
    error), so the pass-to-pass spread still estimates the error of the mean.

    Examples
    --------
    >>> squares = lambda n: int(np.ceil(np.sqrt(n))) ** 2
    >>> structured_pass_spp(squares, 20), structured_pass_spp(squares, 16), structured_pass_spp(squares, 1)
    (16, 16, 1)
    >>> structured_pass_spp(lambda n: 4 ** max(1, int(np.ceil(np.log(n) / np.log(4)))), 40)
    16
    """
    wanted = max(1, int(wanted))
    if own_count(wanted) <= wanted:
        return int(own_count(wanted))
    low, high = 1, wanted  # own_count(low) may exceed wanted: then the smallest count is the answer
    if own_count(low) > wanted:
        return int(own_count(low))
    while high - low > 1:  # largest n with own_count(n) <= wanted
        mid = (low + high) // 2
        if own_count(mid) <= wanted:
            low = mid
        else:
            high = mid
    return int(own_count(low))


#: A structured sampler's target-error pass is at least this many times the one before: the
#: merged image is then dominated by its largest patterns (the last pass is about half of it).
STRUCTURED_GROWTH = 2


def geometric_pass_sizes(own_count, total: int, *, first: int = STRUCTURED_MIN_SPP,
                         largest: int | None = None, growth: int = STRUCTURED_GROWTH) -> tuple:
    """Pass sizes of a structured sampler's target-error render: whole
    patterns (``own_count(n)`` is what the sampler makes of n) that grow
    geometrically, each the sampler's smallest count at least ``growth``
    times the one before, from its smallest count at least ``first``, none
    above ``largest`` (a pass's memory bound; then passes of its largest
    count at most ``largest`` repeat), in all at most ``total`` samples per
    pixel: once the next pass no longer fits, the rest is filled with the
    largest patterns that do (none smaller than the first pass).

    Independent replicas of one pattern, merged, are noisier than one
    pattern of all their samples (randomized quasi-Monte Carlo): with
    sizes growing geometrically the last passes carry most of the samples,
    so the merge is closer to one large pattern than equal passes are.
    The fill passes are at least 1/``growth`` of the last grown pass: small
    replicas at the end would add their noise for few samples.

    Examples
    --------
    >>> squares = lambda n: int(np.ceil(np.sqrt(n))) ** 2
    >>> geometric_pass_sizes(squares, 256)
    (4, 9, 25, 64, 144)
    >>> geometric_pass_sizes(lambda n: 4 ** max(1, int(np.ceil(np.log(n) / np.log(4)))), 64)
    (4, 16, 16, 16)
    >>> geometric_pass_sizes(squares, 64, largest=16)
    (4, 9, 16, 16, 16)
    """
    total = max(1, int(total))
    size = int(own_count(max(1, int(first))))
    cap = structured_pass_spp(own_count, largest) if largest else None
    if cap is not None:
        size = min(size, cap)
    smallest, sizes, done = size, [], 0
    while done + size <= total:
        sizes.append(size)
        done += size
        grown = int(own_count(growth * size))
        size = grown if cap is None else min(grown, cap)
    floor = max(smallest, sizes[-1] // growth) if sizes else smallest
    while total - done >= floor:  # the rest: the largest whole patterns that fit, none small
        fill = structured_pass_spp(own_count, total - done)
        if fill > total - done or fill < floor:
            break
        sizes.append(fill)
        done += fill
    return tuple(sizes) if sizes else (smallest,)


# ---------------------------------------------------------------- the sums

class PassSums:
    """Running float64 sums S, A = Σ s_k X_k, B = Σ s_k X_k² of the passes
    added so far (in the order added); see the module docstring."""

    def __init__(self):
        self.passes = 0
        self.spp = 0
        self.sum: np.ndarray | None = None
        self.sum_sq: np.ndarray | None = None

    def add(self, image: np.ndarray, spp: int) -> None:
        """Add pass mean ``image`` (H, W, C) of ``spp`` samples per pixel."""
        x = np.asarray(image, dtype=np.float64)
        if self.sum is None:
            self.sum, self.sum_sq = spp * x, spp * x * x
        else:
            self.sum += spp * x
            self.sum_sq += spp * x * x
        self.passes += 1
        self.spp += int(spp)

    @property
    def mean(self) -> np.ndarray:
        """μ = A / S, float64."""
        return self.sum / self.spp

    @property
    def stderr(self) -> np.ndarray | None:
        """The per-pixel standard error of :attr:`mean` (``None`` before two passes)."""
        if self.passes < 2:
            return None
        spread = np.maximum(self.sum_sq - self.sum * self.sum / self.spp, 0.0)
        return np.sqrt(spread / (self.passes - 1) / self.spp)

    def error(self, channels: int = 3) -> float:
        """:func:`relative_error` of the first ``channels`` channels (NaN before two passes)."""
        se = self.stderr
        if se is None:
            return math.nan
        return relative_error(self.mean[..., :channels], se[..., :channels])


def relative_error(mean: np.ndarray, stderr: np.ndarray, epsilon: float = RELATIVE_EPSILON) -> float:
    """The relative RMS error sqrt(mean(SE² / (μ² + ε))) over every finite
    pixel channel (see the module docstring for why this statistic).

    Examples
    --------
    >>> round(relative_error(np.ones((2, 2, 3)), np.full((2, 2, 3), 0.01)), 6)
    0.00995
    >>> se = np.full((100, 100, 3), 0.001); se[0, 0] = 1.0   # one firefly in 10^4 pixels
    >>> round(relative_error(np.ones((100, 100, 3)), se), 4)
    0.01
    """
    mean, stderr = np.asarray(mean, dtype=np.float64), np.asarray(stderr, dtype=np.float64)
    ok = np.isfinite(mean) & np.isfinite(stderr)
    if not ok.any():
        return math.nan
    return float(np.sqrt(np.mean(np.square(stderr[ok]) / (np.square(mean[ok]) + epsilon))))


# ---------------------------------------------------------------- stopping

@dataclass(frozen=True)
class StoppingRule:
    """When a render in passes stops, besides the end of its plan.

    ``target_error``: E (:func:`relative_error`) at most this, after
    ``min_passes`` passes; ``max_time``: seconds since the render started.
    """

    target_error: float | None = None
    max_time: float | None = None
    min_passes: int = MIN_PASSES

    def __post_init__(self):
        limits.target_error(self.target_error, "target_error")
        limits.max_time(self.max_time, "max_time")

    def reason(self, sums: PassSums, seconds: float) -> str | None:
        """``"target_error"``, ``"max_time"`` or ``None`` (go on)."""
        if (self.target_error is not None and sums.passes >= max(2, self.min_passes)
                and sums.error() <= self.target_error):
            return "target_error"
        if self.max_time is not None and seconds >= self.max_time:
            return "max_time"
        return None


# ---------------------------------------------------------------- differences against the noise

@dataclass(frozen=True)
class NoiseTest:
    """Whether the difference of two renders is explained by their noise.

    ``ratio`` is mean((a − b)²) / mean(SE_a² + SE_b²) over the finite pixel
    channels: about 1 when both images estimate the same converged image,
    larger when they differ by more than their noise; ``noise_rmse`` is the
    RMSE the noise alone gives, sqrt(mean(SE_a² + SE_b²)); ``pixels`` the
    pixels compared.
    """

    ratio: float
    noise_rmse: float
    pixels: int
    within_noise: bool

    def summary(self) -> str:
        verdict = ("the difference is within the noise" if self.within_noise
                   else "the difference is larger than the noise")
        return (f"{verdict}: MSE / noise MSE = {self.ratio:.3g} (about 1 if only noise), "
                f"noise alone gives RMSE {self.noise_rmse:.4g}")


def noise_test(a: np.ndarray, b: np.ndarray, stderr_a: np.ndarray | None,
               stderr_b: np.ndarray | None) -> NoiseTest | None:
    """:class:`NoiseTest` of images ``a``, ``b`` (H, W, 3) given the standard
    errors of either or both (a missing one counts as exact); ``None`` when
    neither has one.

    The statistic is a ratio of means, not a mean of per-pixel ratios: each
    per-pixel variance estimate has only K − 1 degrees of freedom (K passes),
    and dividing by a noisy estimate biases a mean of ratios upwards (by
    (K − 1)/(K − 3), 1.4 for 8 passes). The difference is within the noise
    when the ratio is below 1 + 3·sqrt(2/n) for n pixels, three standard
    deviations of a χ² mean (pixels rather than channels: the channels'
    noise is correlated).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> a, b = 1 + 0.1 * rng.standard_normal((2, 50, 50, 3))
    >>> se = np.full((50, 50, 3), 0.1)
    >>> noise_test(a, b, se, se).within_noise, noise_test(a, b + 0.2, se, se).within_noise
    (True, False)
    """
    if stderr_a is None and stderr_b is None:
        return None
    a, b = np.asarray(a, dtype=np.float64)[..., :3], np.asarray(b, dtype=np.float64)[..., :3]
    var = np.zeros_like(a)
    for se in (stderr_a, stderr_b):
        if se is not None:
            var = var + np.square(np.asarray(se, dtype=np.float64)[..., :3])
    ok = (np.isfinite(a) & np.isfinite(b) & np.isfinite(var)).all(axis=-1)
    pixels = int(ok.sum())
    noise_mse = float(np.mean(var[ok])) if pixels else 0.0
    if noise_mse <= 0.0:
        return None
    ratio = float(np.mean(np.square(a[ok] - b[ok]))) / noise_mse
    return NoiseTest(ratio=ratio, noise_rmse=math.sqrt(noise_mse), pixels=pixels,
                     within_noise=ratio <= 1.0 + 3.0 * math.sqrt(2.0 / pixels))
