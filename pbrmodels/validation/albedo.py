r"""Directional albedo, two ways: quadrature of ``eval`` and the mean sample weight.

The directional albedo at an incident direction ωi is

.. math::

    \rho(\omega_i) = \int f(\omega_i, \omega_o) \cos\theta_o \, d\omega_o ,

computed here by the midpoint rule on a (θ′, φ′) grid about the mirror
direction, uniform in angle (see :func:`albedo_quadrature`), and by Monte Carlo as the mean of ``sample``'s weights
f cos θo / pdf. Two checks read the same curves: **energy** (ρ ≤ 1, no
energy gain) and **albedo_mc** (the two estimates agree, which they do only
when ``sample``'s weights and directions are consistent with ``eval``; the
same test Mitsuba's hair BSDF test runs).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from pbrmodels.validation import evaluate
from pbrmodels.validation.result import CheckResult, judged, skipped

#: incident polar angles (degrees) of the albedo curves
ANGLES = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0)
QUICK_ANGLES = (0.0, 30.0, 60.0, 85.0)

#: (θ cells, φ cells) of the quadrature grid; samples of the Monte-Carlo estimate
#: (on this grid the quadrature agrees with a 4x finer one to ~1e-5 relative, from Lambert to a
#: Phong lobe of n = 10⁴ and a Gaussian one of m = 0.04 at θi = 85°)
GRID, SAMPLES = (512, 512), 1 << 20
QUICK_GRID, QUICK_SAMPLES = (256, 256), 1 << 16

#: albedo allowed above 1 (the quadrature's own error on sharp lobes)
ENERGY_TOLERANCE = 2e-3

#: |MC − quadrature| allowed: this many MC standard errors, plus a relative and an absolute slack
MC_SIGMAS, MC_RELATIVE, MC_ABSOLUTE = 5.0, 5e-3, 1e-5

ENERGY_CLAIM = f"directional albedo (quadrature of eval) <= 1 + {ENERGY_TOLERANCE:g} at every incident angle"
MC_CLAIM = (f"mean sample weight = quadrature albedo within {MC_SIGMAS:g} standard errors "
            f"+ {MC_RELATIVE:g} relative + {MC_ABSOLUTE:g}")


def mirror_frame(wi: np.ndarray) -> np.ndarray:
    """Rows (t, b, m): an orthonormal frame whose third axis m is the mirror direction of ``wi``."""
    m = np.array([-wi[0], -wi[1], wi[2]], np.float64)
    m /= np.linalg.norm(m)
    helper = np.array([1.0, 0.0, 0.0]) if abs(m[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t = np.cross(helper, m)
    t /= np.linalg.norm(t)
    return np.stack([t, np.cross(m, t), m])


def albedo_quadrature(bsdf, wi: np.ndarray, grid: tuple[int, int] = GRID, ctx=None) -> np.ndarray:
    """Directional albedo at one ``wi`` (3,) by the midpoint rule. Returns ``(channels,)``.

    The (θ′, φ′) grid covers the sphere with its pole at the mirror direction
    of ``wi``, uniform in φ′ and in s = √(θ′/π) (weights sin θ′ · 2πs ds dφ′),
    so that the cells are smallest where a reflection lobe peaks, alike at
    every incident angle; a Phong lobe of n = 10⁴ (width 0.01 rad) gets
    about 14 cells across its width on a 512-row grid. Directions below the
    horizon are left out (they add 0 for a reflector). A transmitting BSDF
    is integrated on the same kind of grid about the normal instead.
    """
    ctx = ctx or evaluate.validation_context(bsdf)
    local, weight = _polar_grid(*grid)
    frame = np.eye(3) if evaluate.has_transmission(bsdf) else mirror_frame(wi)
    # local @ frame, spelled out (a BLAS call oversubscribes a busy machine's cores)
    wo = local[:, 0:1] * frame[0] + local[:, 1:2] * frame[1] + local[:, 2:3] * frame[2]
    if not evaluate.has_transmission(bsdf):
        keep = wo[:, 2] > 0
        wo, weight = wo[keep], weight[keep]
    value, _ = evaluate.eval_pdf(bsdf, np.broadcast_to(wi.astype(np.float32), wo.shape), wo, ctx)
    return (value * weight[:, None]).sum(0)


@functools.lru_cache(maxsize=4)
def _polar_grid(n_theta: int, n_phi: int) -> tuple[np.ndarray, np.ndarray]:
    """Directions (N, 3) float32 about +z with θ = π s², s and φ uniform, and their solid angles (N,)."""
    s = (np.arange(n_theta) + 0.5) / n_theta  # cells shrink towards the pole, where a lobe peaks
    theta = math.pi * s * s
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * math.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    local = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    d_theta = 2 * math.pi * s / n_theta  # dθ = 2π s ds
    weight = np.repeat(np.sin(theta) * d_theta, n_phi) * (2 * math.pi / n_phi)
    local.setflags(write=False)
    weight.setflags(write=False)
    return local.astype(np.float32), weight


def albedo_monte_carlo(bsdf, wi: np.ndarray, samples: int = SAMPLES, seed: int = 0, ctx=None):
    """Mean and standard error of ``sample``'s weights at one ``wi`` (3,).

    Returns
    -------
    mean, standard_error : numpy.ndarray
        ``(channels,)`` each.
    finite : bool
        Whether every weight was finite (non-finite weights are counted as 0
        in the mean; the finiteness check reports them).
    """
    ctx = ctx or evaluate.validation_context(bsdf)
    rng = np.random.default_rng(seed)
    s1, s2 = evaluate.uniform_variates(rng, samples)
    _, weight, _ = evaluate.sample(bsdf, np.broadcast_to(wi.astype(np.float32), (samples, 3)), s1, s2, ctx)
    finite = bool(np.isfinite(weight).all())
    weight = np.where(np.isfinite(weight), weight, 0.0)
    return weight.mean(0), weight.std(0) / math.sqrt(samples), finite


def albedo_curves(bsdf_dict: dict, *, angles=None, quick: bool = False, grid=None, samples=None,
                  seed: int = 0) -> dict:
    """Both albedo estimates at each incident angle (a JIT variant must be active).

    Parameters
    ----------
    bsdf_dict : dict
        A ``mi.load_dict`` dictionary.
    angles : sequence of float, optional
        Incident polar angles in degrees (default :data:`ANGLES`, or
        :data:`QUICK_ANGLES` when ``quick``).
    quick : bool
        Fewer angles, samples and cells (:data:`QUICK_ANGLES`, :data:`QUICK_SAMPLES`,
        :data:`QUICK_GRID`).
    grid : (int, int), optional
        (θ, φ) cells of the quadrature; overrides ``quick``.
    samples : int, optional
        Monte-Carlo samples per angle; overrides ``quick``; 0 computes the
        quadrature only (``mc`` and ``mc_error`` are then NaN).
    seed : int
        Seed of the Monte-Carlo variates.

    Returns
    -------
    dict
        ``angles`` (A,), ``quadrature``, ``mc``, ``mc_error`` (A, channels)
        and ``finite`` (whether every sample weight was finite).
    """
    angles = tuple(angles if angles is not None else QUICK_ANGLES if quick else ANGLES)
    grid = tuple(grid or (QUICK_GRID if quick else GRID))
    samples = int(samples if samples is not None else QUICK_SAMPLES if quick else SAMPLES)
    bsdf = evaluate.load_bsdf(bsdf_dict)
    ctx = evaluate.validation_context(bsdf)
    quadrature, mc, err, finite = [], [], [], True
    for i, theta in enumerate(angles):
        wi = evaluate.incident(theta)
        quadrature.append(albedo_quadrature(bsdf, wi, grid, ctx))
        if samples == 0:  # quadrature only (the energy check needs no sampling)
            m, e, ok = np.full_like(quadrature[-1], np.nan), np.full_like(quadrature[-1], np.nan), True
        else:
            m, e, ok = albedo_monte_carlo(bsdf, wi, samples, seed + i, ctx)
        mc.append(m)
        err.append(e)
        finite &= ok
    return {"angles": np.asarray(angles), "quadrature": np.asarray(quadrature), "mc": np.asarray(mc),
            "mc_error": np.asarray(err), "grid": list(grid), "samples": samples, "finite": finite}


def check_energy(bsdf_dict: dict, *, curves: dict | None = None, **options) -> CheckResult:
    """No energy gain: the quadrature albedo is at most 1 (plus
    :data:`ENERGY_TOLERANCE`) at every incident angle.

    ``curves`` from :func:`albedo_curves` is reused when given; otherwise the
    keyword ``options`` are passed to it. The statistic is the largest
    albedo over angles and channels.
    """
    if not evaluate.is_jit():
        return skipped("energy", ENERGY_CLAIM, "needs a JIT variant (llvm_* or cuda_*)")
    curves = curves or albedo_curves(bsdf_dict, **options)
    q = curves["quadrature"]
    worst = float(np.nanmax(q)) if np.isfinite(q).any() else math.nan
    a, c = np.unravel_index(np.nanargmax(q), q.shape) if np.isfinite(q).any() else (0, 0)
    threshold = 1.0 + ENERGY_TOLERANCE
    ok = np.isfinite(q).all() and worst <= threshold
    message = f"largest albedo {worst:.4f} at θi = {curves['angles'][a]:g}° (channel {c})"
    return judged("energy", ENERGY_CLAIM, worst, threshold, ok, message, _curve_data(curves))


def check_albedo_consistency(bsdf_dict: dict, *, curves: dict | None = None, **options) -> CheckResult:
    """Importance-sampling consistency: the mean of ``sample``'s weights
    equals the quadrature albedo of ``eval`` at every incident angle.

    The statistic is the largest |MC − quadrature| over angles and channels,
    in units of the allowed deviation (``MC_SIGMAS`` standard errors +
    ``MC_RELATIVE`` × albedo + ``MC_ABSOLUTE``): it passes at ≤ 1.
    """
    if not evaluate.is_jit():
        return skipped("albedo_mc", MC_CLAIM, "needs a JIT variant (llvm_* or cuda_*)")
    curves = curves or albedo_curves(bsdf_dict, **options)
    q, mc, err = curves["quadrature"], curves["mc"], curves["mc_error"]
    allowed = MC_SIGMAS * err + MC_RELATIVE * np.abs(q) + MC_ABSOLUTE
    ratio = np.abs(mc - q) / allowed
    if not np.isfinite(ratio).all():
        return judged("albedo_mc", MC_CLAIM, math.nan, 1.0, False,
                      "non-finite albedo estimate", _curve_data(curves))
    a, c = np.unravel_index(np.argmax(ratio), ratio.shape)
    message = (f"worst at θi = {curves['angles'][a]:g}° channel {c}: MC {mc[a, c]:.5f} ± {err[a, c]:.1e}, "
               f"quadrature {q[a, c]:.5f}")
    return judged("albedo_mc", MC_CLAIM, float(ratio.max()), 1.0, ratio.max() <= 1.0, message,
                  _curve_data(curves))


def _curve_data(curves: dict) -> dict:
    return {key: curves[key] for key in ("angles", "quadrature", "mc", "mc_error", "grid", "samples")}
