"""The physics of the plugins as small Dr.Jit functions.

Each mirrors a function of :mod:`pbrmodels.reference` (the JAX side); the
tests hold the two to each other. Works in scalar and JIT variants: every
denominator is guarded because scalar ``dr.select`` evaluates both sides.
"""

from __future__ import annotations

import functools
import math

import drjit as dr
import mitsuba as mi

from pbrmodels.reference.terms import GAUSSIAN_CUTOFF, gauss_legendre

INV_PI = 1.0 / math.pi
INV_TWO_PI = 0.5 / math.pi
HALF_PI = 0.5 * math.pi


# ---------------------------------------------------------------- frame

def reflect(w):
    """Mirror direction about the normal +z: (−x, −y, z)."""
    return mi.Vector3f(-w.x, -w.y, w.z)


def theta_of(w):
    """Polar angle as atan2(sin θ, cos θ), precise near the pole."""
    return dr.atan2(dr.safe_sqrt(dr.square(w.x) + dr.square(w.y)), w.z)


def safe_pow(x, n):
    """max(0, x)^n, finite (and with finite derivatives) for x ≤ 0 and large n."""
    pos = x > 0
    return dr.select(pos, dr.exp(n * dr.log(dr.select(pos, x, 1.0))), 0.0)


# ---------------------------------------------------------------- lobe normalizations

def phong_normalization(n):
    """(n + 2) / (2π): energy normalization of Phong's cos^n lobe (Lewis 1994)."""
    return (n + 2.0) * INV_TWO_PI


def blinn_phong_normalization(n):
    """c(n) = (n+2)(n+4) / (8π(2^(−n/2) + n)) (Giesen 2009)."""
    return (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (dr.exp2(-0.5 * n) + n))


@functools.lru_cache(maxsize=None)
def _nodes() -> tuple[list, list]:
    """The Gauss–Legendre rule as Python floats, made at first use (NumPy is not imported
    when the plugins register)."""
    x, w = gauss_legendre()
    return [float(v) for v in x], [float(v) for v in w]


def _scalar_integral(theta_max: float, integrand) -> float:
    """2π θmax Σ w·integrand(θmax x) in plain Python (scalar variants)."""
    xs, ws = _nodes()
    return 2.0 * math.pi * theta_max * math.fsum(w * integrand(theta_max * x) for x, w in zip(xs, ws))


def gaussian_normalization(m):
    """Z(m) = 2π ∫₀^{π/2} exp(−(θ/m)²) cos θ sin θ dθ with the same 64-node
    Gauss–Legendre rule on [0, min(π/2, 6.5 m)] as the JAX reference.
    Differentiable in ``m`` (JIT variants); ``m`` is a size-1 parameter."""
    theta_max = dr.minimum(HALF_PI, GAUSSIAN_CUTOFF * m)
    if isinstance(m, float):  # scalar variants: plain Python arithmetic
        return _scalar_integral(theta_max, lambda t: math.exp(-(t / m) ** 2) * math.cos(t) * math.sin(t))
    x, w = (type(m)(values) for values in _nodes())
    theta = theta_max * x
    integrand = dr.exp(-dr.square(theta / m)) * dr.cos(theta) * dr.sin(theta)
    return 2.0 * math.pi * theta_max * dr.sum(w * integrand)


def gaussian_normalization_derivative(m):
    """dZ/dm = 2π ∫ exp(−(θ/m)²) (2θ²/m³) cos θ sin θ dθ on the same nodes.

    (The moving end θmax = 6.5 m contributes exp(−42.25) ≈ 0.)"""
    theta_max = dr.minimum(HALF_PI, GAUSSIAN_CUTOFF * m)
    if isinstance(m, float):
        return _scalar_integral(theta_max, lambda t: math.exp(-(t / m) ** 2) * 2.0 * t * t / m ** 3
                                * math.cos(t) * math.sin(t))
    x, w = (type(m)(values) for values in _nodes())
    theta = theta_max * x
    integrand = dr.exp(-dr.square(theta / m)) * 2.0 * dr.square(theta) / (m * m * m) * dr.cos(theta) * dr.sin(theta)
    return 2.0 * math.pi * theta_max * dr.sum(w * integrand)


def tangent(value0, slope, x, x0):
    """value0 + slope·(x − x0): equal to value0 (x = x0) with derivative slope.

    Derived constants (such as Z(m)) are computed once per parameter update,
    detached; evaluating them through this inside a kernel lets AD see their
    exact derivative with respect to the parameter. Mitsuba's differentiable
    render ops only differentiate what the kernel computes from the scene
    parameters themselves, not values derived from them beforehand."""
    return value0 + slope * (x - x0)


# ---------------------------------------------------------------- distributions and shadowing

def gaussian_D(theta_h, m, Z):
    """exp(−(θh/m)²) / Z(m), zero beyond π/2."""
    return dr.select(theta_h < HALF_PI, dr.exp(-dr.square(theta_h / m)) / Z, 0.0)


def vgroove_G(wi, wo, h):
    """min(1, 2(N·H)(N·V)/(V·H), 2(N·H)(N·L)/(V·H))."""
    vh = dr.dot(wi, h)
    safe = vh > 0
    inv_vh = dr.select(safe, dr.rcp(dr.select(safe, vh, 1.0)), 0.0)
    g = dr.minimum(1.0, 2.0 * h.z * dr.minimum(wi.z, wo.z) * inv_vh)
    return dr.select(safe, dr.fmax(g, 0.0), 0.0)


# ---------------------------------------------------------------- sampling

def sample_cos_power(sample, n):
    """Direction about +z with density (n+1)/(2π) cos^n θ (cos θ = u^(1/(n+1)))."""
    cos_t = dr.exp(dr.log(dr.fmax(sample.x, 1e-30)) / (n + 1.0))
    sin_t = dr.safe_sqrt(1.0 - dr.square(cos_t))
    s, c = dr.sincos(2.0 * math.pi * sample.y)
    return mi.Vector3f(c * sin_t, s * sin_t, cos_t)


def pdf_cos_power(cos_t, n):
    """Density of :func:`sample_cos_power` (zero for cos θ ≤ 0)."""
    return (n + 1.0) * INV_TWO_PI * safe_pow(cos_t, n)


def sample_anisotropic_cos_power(sample, n_u, n_v):
    """Half vector from Ashikhmin and Shirley's (2000) anisotropic distribution:
    per quadrant of ``sample.x``, φ = atan(√((n_u+1)/(n_v+1)) tan(π ξ₁ / 2)),
    mirrored into the quadrant; cos θ = (1 − ξ₂)^(1/(n_u cos²φ + n_v sin²φ + 1)).
    Its density is :func:`pbrmodels.reference.terms.ashikhmin_shirley_pdf_h`
    (:func:`pdf_anisotropic_cos_power`); for n_u = n_v it is
    :func:`sample_cos_power`'s."""
    u = sample.x * 4.0
    quadrant = dr.minimum(dr.floor(u), 3.0)
    phi = dr.atan(dr.sqrt((n_u + 1.0) / (n_v + 1.0)) * dr.tan((u - quadrant) * HALF_PI))
    phi = dr.select(quadrant < 1.0, phi, dr.select(quadrant < 2.0, math.pi - phi,
                                                   dr.select(quadrant < 3.0, math.pi + phi, 2.0 * math.pi - phi)))
    s, c = dr.sincos(phi)
    e = n_u * c * c + n_v * s * s
    cos_t = dr.exp(dr.log(dr.fmax(1.0 - sample.y, 1e-30)) / (e + 1.0))
    sin_t = dr.safe_sqrt(1.0 - dr.square(cos_t))
    return mi.Vector3f(c * sin_t, s * sin_t, cos_t)


def pdf_anisotropic_cos_power(h, n_u, n_v):
    """Density (per solid angle of half vectors) of :func:`sample_anisotropic_cos_power`."""
    from pbrmodels.models.xp import drjit_namespace
    from pbrmodels.reference import terms

    return terms.ashikhmin_shirley_pdf_h(drjit_namespace(), h, n_u, n_v)


def rayleigh_truncation(m):
    """T(m) = 1 − exp(−(π/2m)²): mass of the Rayleigh density below π/2."""
    return 1.0 - dr.exp(-dr.square(HALF_PI / m))


def sample_gaussian_half_vector(sample, m, T):
    """Half vector with θh from the Rayleigh density (2θ/m²) e^(−θ²/m²)
    truncated to [0, π/2] (exact inverse CDF), φ uniform.

    The Rayleigh density is the Gaussian NDF's own shape times θ/(sin θ cos θ)
    (exact as m → 0), so this is Gaussian half-vector sampling with a known,
    closed-form pdf (:func:`pdf_gaussian_half_vector`)."""
    theta = m * dr.safe_sqrt(-dr.log(dr.fmax(1.0 - sample.x * T, 1e-30)))
    theta = dr.minimum(theta, HALF_PI)
    s, c = dr.sincos(2.0 * math.pi * sample.y)
    st, ct = dr.sincos(theta)
    return mi.Vector3f(c * st, s * st, ct)


def pdf_gaussian_half_vector(h, m, T):
    """Solid-angle density of :func:`sample_gaussian_half_vector` at ``h``."""
    theta = theta_of(h)
    sin_t = dr.safe_sqrt(dr.square(h.x) + dr.square(h.y))
    # θ / sin θ → 1 at the pole
    ratio = dr.select(sin_t > 1e-6, theta / dr.select(sin_t > 1e-6, sin_t, 1.0), 1.0)
    p_theta_over_sin = 2.0 / dr.square(m) * dr.exp(-dr.square(theta / m)) * ratio / T
    return dr.select((h.z > 0) & (theta < HALF_PI), p_theta_over_sin * INV_TWO_PI, 0.0)
