"""Checks of the formulas against values that do not come from the formulas.

The plugins (Dr.Jit) and the JAX reference are written from the same
equations, so ``plugin = reference`` cannot catch an error made in both.
Here each term meets something derived another way:

* the V-groove G (Torrance & Sparrow 1967): a ray-cast 2D groove profile
  (the fraction of a facet that is both visible and lit, counted), the
  mirror pair at normal incidence, the masking onset angle 90° − α (where
  the view ray first dips below the opposite facet), and the right-angle
  groove at 60°, whose visible fraction √3 − 1 is worked out by hand;
* the Blinn-Phong c(n) and Phong (n + 2)/(2π) normalizations: the plugins'
  own eval integrated over the hemisphere at normal incidence gives ks;
* the Gaussian NDF's Z(m): the closed form through the complex error
  function (Dawson's integral for small m);
* Fresnel: textbook values (normal incidence, Brewster's angle, total
  internal reflection, the conductor at normal incidence) for the JAX
  reference and for Mitsuba's ``mi.fresnel`` that the plugins call.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import mitsuba as mi
import numpy as np
import pytest
from scipy import special

import pbrmodels.reference as ref
from helpers import random_directions

# ---------------------------------------------------------------- a V-groove profile, ray-cast


def groove_profile(alpha: float, periods: int = 3) -> np.ndarray:
    """Segments ``(S, 2, 2)`` of a symmetric periodic V-groove profile in the (x, z) plane:
    valleys at z = 0, x = 2k; ridges at z = tan α, x = 2k ± 1. Segment 0 is the facet whose
    normal is (sin α, cos α): from the ridge (−1, tan α) down to the valley (0, 0)."""
    top = math.tan(alpha)
    segments = [((-1.0, top), (0.0, 0.0))]
    for k in range(-periods, periods + 1):
        if k != 0:
            segments.append(((2 * k - 1.0, top), (2 * k, 0.0)))
        segments.append(((2 * k, 0.0), (2 * k + 1.0, top)))
    return np.asarray(segments)


def blocked(points: np.ndarray, direction: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Whether the ray from each point along ``direction`` hits any segment (s > 0, u in [0, 1])."""
    q0, e = segments[:, 0], segments[:, 1] - segments[:, 0]          # (S, 2)
    rhs = q0[None, :, :] - points[:, None, :]                         # (N, S, 2)
    det = -direction[0] * e[:, 1] + direction[1] * e[:, 0]            # (S,)
    ok = np.abs(det) > 1e-15
    det = np.where(ok, det, 1.0)
    s = (-rhs[..., 0] * e[:, 1] + rhs[..., 1] * e[:, 0]) / det
    u = (direction[0] * rhs[..., 1] - direction[1] * rhs[..., 0]) / det
    return np.any(ok & (s > 1e-9) & (u >= 0.0) & (u <= 1.0), axis=1)


def visible_and_lit(alpha: float, view: np.ndarray, light: np.ndarray, samples: int = 4000) -> float:
    """The fraction of the facet (normal (sin α, cos α)) seen along ``view`` and lit along
    ``light`` (2D directions (x, z), pointing away from the surface), counted at ``samples``
    evenly spaced points. The facet itself never blocks: both directions are above its plane."""
    segments = groove_profile(alpha)
    t = (np.arange(samples) + 0.5) / samples
    start, end = segments[0]
    points = start[None, :] + t[:, None] * (end - start)[None, :]
    others = segments[1:]
    return float(np.mean(~blocked(points, view, others) & ~blocked(points, light, others)))


def in_groove_plane(wi: np.ndarray, wo: np.ndarray):
    """Rotate a pair about z so that its half vector lies in the x-z plane (x > 0); return
    α (the half vector's polar angle) and the two directions projected on that plane.

    A groove running along y is the same profile in every plane y = const, so whether a ray
    is blocked depends only on its (x, z) projection (Torrance & Sparrow's groove axis is
    perpendicular to the plane of N and H)."""
    h = (wi + wo) / np.linalg.norm(wi + wo)
    phi = math.atan2(h[1], h[0])
    c, s = math.cos(-phi), math.sin(-phi)

    def project(w):
        x = c * w[0] - s * w[1]
        v = np.array([x, w[2]])
        return v / np.linalg.norm(v)

    return math.acos(min(1.0, h[2])), project(wi), project(wo)


def vgroove_both(wi: np.ndarray, wo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G of the JAX reference (float64) and of the plugins' Dr.Jit code (llvm, float32) for pairs."""
    from pbrmodels.plugins import physics

    h = (wi + wo) / np.linalg.norm(wi + wo, axis=-1, keepdims=True)
    g_ref = np.asarray(ref.vgroove_G(jnp.asarray(wi), jnp.asarray(wo), jnp.asarray(h)))
    V = lambda a: mi.Vector3f(*(a[:, i].astype(np.float32) for i in range(3)))  # noqa: E731
    g_plugin = np.asarray(physics.vgroove_G(V(wi), V(wo), V(h)))
    return g_ref, g_plugin


def in_plane(theta_deg: float) -> np.ndarray:
    t = math.radians(theta_deg)
    return np.array([math.sin(t), 0.0, math.cos(t)])


def mirrored(view: np.ndarray, alpha_deg: float) -> np.ndarray:
    """The light direction for which the facet tilted by α toward +x is the half vector."""
    h = in_plane(alpha_deg)
    return 2.0 * np.dot(view, h) * h - view


class TestVGroove:
    def test_the_ray_caster_reproduces_the_hand_worked_right_angle_groove(self):
        # α = 45°: the facet runs from the ridge (−1, 1) to the valley (0, 0), the opposite facet
        # is z = x. The ray from (−τ, τ) along (sin 60°, cos 60°) meets z = x at height
        # τ (2 + √3), on the opposite facet iff that is ≤ 1: the lowest 2 − √3 of the facet is
        # masked, √3 − 1 visible; the light straight up reaches all of it.
        view = np.array([math.sin(math.radians(60)), math.cos(math.radians(60))])
        straight_up = np.array([0.0, 1.0])
        assert visible_and_lit(math.radians(45), view, straight_up) == pytest.approx(math.sqrt(3) - 1, abs=1e-3)

    def test_right_angle_groove_at_60_degrees(self, llvm):
        wi = in_plane(60.0)
        wo = mirrored(wi, 45.0)
        for g in vgroove_both(wi[None], wo[None]):
            assert float(g[0]) == pytest.approx(math.sqrt(3) - 1, rel=1e-5)

    def test_mirror_pair_near_normal_incidence_is_unblocked(self, llvm):
        wi = np.array([[0.0, 0.0, 1.0], [0.05, 0.02, 0.998], [0.2, -0.1, 0.97]])
        wi /= np.linalg.norm(wi, axis=-1, keepdims=True)
        wo = wi * np.array([-1.0, -1.0, 1.0])  # the mirror direction: H = N
        for g in vgroove_both(wi, wo):
            np.testing.assert_array_equal(g, 1.0)

    @pytest.mark.parametrize("alpha", [10.0, 25.0, 40.0])
    def test_masking_starts_at_90_degrees_minus_alpha(self, llvm, alpha):
        # The opposite facet rises at angle α: a view ray from the valley clears it while its
        # elevation exceeds α, i.e. θv < 90° − α. (The light, mirrored about H, stays unshadowed.)
        onset = 90.0 - alpha
        for theta, unmasked in ((onset - 0.05, True), (onset + 0.05, False)):
            wi = in_plane(theta)
            g_ref, g_plugin = vgroove_both(wi[None], mirrored(wi, alpha)[None])
            for g in (float(g_ref[0]), float(g_plugin[0])):
                assert (g == 1.0) if unmasked else (g < 1.0 - 1e-4), (alpha, theta, g)

    def test_random_pairs_against_the_ray_cast_groove(self, llvm):
        rng = np.random.default_rng(17)
        wi = random_directions(rng, 400, upper=True).astype(np.float64)
        wo = random_directions(rng, 400, upper=True).astype(np.float64)
        # grazing pairs, where masking and shadowing happen, are most of the sample
        wi[:, 2] *= 0.3
        wo[:, 2] *= 0.3
        wi /= np.linalg.norm(wi, axis=-1, keepdims=True)
        wo /= np.linalg.norm(wo, axis=-1, keepdims=True)
        g_ref, g_plugin = vgroove_both(wi, wo)
        counted = np.array([visible_and_lit(*in_groove_plane(a, b), samples=2000) for a, b in zip(wi, wo)])
        assert np.mean(counted < 0.99) > 0.3  # the sample does exercise masking and shadowing
        np.testing.assert_allclose(g_ref, counted, atol=1.5e-3)
        np.testing.assert_allclose(g_plugin, counted, atol=1.5e-3)


# ---------------------------------------------------------------- lobe normalizations, integrated


class TestLobeNormalizations:
    """The plugins' own eval, integrated over the hemisphere (not the reference formula):
    at normal incidence the specular lobe's albedo is ks, which is what c(n) (Giesen 2009)
    and (n + 2)/(2π) (Lewis 1994) are defined to give."""

    @pytest.mark.parametrize("kind, exponents", [("blinnphong", (1.0, 10.0, 100.0, 1000.0)),
                                                 ("phong", (1.0, 30.0, 300.0))])
    def test_specular_albedo_at_normal_incidence_is_ks(self, llvm, kind, exponents):
        from helpers import albedo_grid

        for n in exponents:
            bsdf = mi.load_dict({"type": kind, "kd": 0.0, "ks": 0.7, "n": n})
            albedo = albedo_grid(bsdf, np.array([0.0, 0.0, 1.0]), 2048, 256)
            np.testing.assert_allclose(albedo, 0.7, rtol=2e-3, err_msg=f"{kind} n={n}")


# ---------------------------------------------------------------- Z(m) in closed form


def gaussian_Z_closed_form(m: float) -> float:
    """Z(m) = π ∫₀^{π/2} exp(−θ²/m²) sin 2θ dθ = π Im[m (√π/2) e^{−m²} (erf(π/(2m) − i m) + erf(i m))]
    (completing the square in the exponent −θ²/m² + 2iθ)."""
    value = m * math.sqrt(math.pi) / 2 * np.exp(-m * m) * (special.erf(math.pi / (2 * m) - 1j * m)
                                                          + special.erf(1j * m))
    return float(math.pi * value.imag)


class TestGaussianNormalization:
    @pytest.mark.parametrize("m", [0.01, 0.05, 0.2])
    def test_small_slopes_are_pi_m_dawson(self, m):
        # the upper limit π/2 is many m away: Z = π m F(m), F Dawson's integral
        assert gaussian_Z_closed_form(m) == pytest.approx(math.pi * m * special.dawsn(m), rel=1e-10)

    @pytest.mark.parametrize("m", [0.01, 0.05, 0.2, 0.7, 1.5])
    def test_reference_and_plugin_match_the_closed_form(self, scalar, m):
        from pbrmodels.plugins import physics

        expected = gaussian_Z_closed_form(m)
        assert float(ref.gaussian_normalization(jnp.float64(m))) == pytest.approx(expected, rel=1e-10)
        assert physics.gaussian_normalization(float(m)) == pytest.approx(expected, rel=1e-10)


# ---------------------------------------------------------------- Fresnel, textbook values


class TestFresnel:
    def both(self, cos_theta: float, eta: float) -> tuple[float, float]:
        mi.set_variant("scalar_rgb")
        return float(ref.fresnel_dielectric(jnp.float64(cos_theta), eta)), float(mi.fresnel(cos_theta, eta)[0])

    def test_normal_incidence(self):
        for eta in (1.333, 1.5, 2.42):
            for value in self.both(1.0, eta):
                assert value == pytest.approx(((eta - 1) / (eta + 1)) ** 2, rel=1e-5)

    def test_brewster_angle(self):
        # at θB = atan η the p-polarized part vanishes and θi + θt = 90°, so
        # R = Rs / 2 = cos²(2 θB) / 2 (0.0740 for glass, Hecht's 0.148 / 2)
        for eta in (1.5, 1.333):
            theta_b = math.atan(eta)
            for value in self.both(math.cos(theta_b), eta):
                assert value == pytest.approx(math.cos(2 * theta_b) ** 2 / 2, rel=1e-4)
        assert math.cos(2 * math.atan(1.5)) ** 2 / 2 == pytest.approx(0.0740, abs=1e-4)

    def test_grazing_and_total_internal_reflection(self):
        for value in self.both(1e-7, 1.5):
            assert value == pytest.approx(1.0, abs=1e-5)
        critical = math.asin(1 / 1.5)  # inside glass: 41.8°
        for value in self.both(math.cos(critical + 0.01), 1 / 1.5):
            assert value == pytest.approx(1.0, abs=1e-6)
        for value in self.both(math.cos(critical - 0.05), 1 / 1.5):
            assert value < 0.5

    def test_conductor_at_normal_incidence(self):
        mi.set_variant("scalar_rgb")
        for eta, k in ((0.2, 3.9), (1.5, 0.1), (0.05, 6.0)):
            expected = ((eta - 1) ** 2 + k ** 2) / ((eta + 1) ** 2 + k ** 2)
            assert float(ref.fresnel_conductor(jnp.float64(1.0), eta, k)) == pytest.approx(expected, rel=1e-6)
            assert float(mi.fresnel_conductor(1.0, mi.Complex2f(eta, k))) == pytest.approx(expected, rel=1e-5)
