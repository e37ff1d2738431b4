"""Torrance–Sparrow BSDF: Gaussian D, V-groove G, Fresnel F."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from pbrmodels.plugins import physics
from pbrmodels.plugins.bsdfs.base import EmpiricalBSDF
from pbrmodels.plugins.fresnel import FresnelTerm
from pbrmodels.plugins.params import scalar


class TorranceSparrow(EmpiricalBSDF):
    r"""Torrance–Sparrow (1967) as brought to graphics by Blinn (1977)
    (plugin ``torrance_sparrow``).

    .. math::

        f(\omega_i, \omega_o) = \frac{k_d}{\pi}
            + k_s \, \frac{F(V \cdot H)\, D(\theta_h)\, G}{4 (N \cdot L)(N \cdot V)},
        \qquad D = \frac{e^{-(\theta_h/m)^2}}{Z(m)}

    with Z(m) = 2π ∫₀^{π/2} exp(−(θ/m)²) cos θ sin θ dθ so that
    ∫ D cos θh dω = 1 (computed by 64-node Gauss–Legendre quadrature;
    Z ≈ π m² for small m), m the RMS slope angle of the facets in radians,
    and the V-groove term G = min(1, 2(N·H)(N·V)/(V·H), 2(N·H)(N·L)/(V·H)).
    For small slopes the Gaussian matches Beckmann's distribution with α ≈ m.
    The seeds' radiance form ks'·D'·G·F/(N·V), with the unnormalized
    D' = exp(−(θh/m)²), is this lobe's f·(N·L) with ks' = ks / (4 Z(m)).

    .. list-table::
       :header-rows: 1

       * - Parameter
         - Type
         - Description (default)
       * - ``kd``
         - float, RGB or texture
         - diffuse reflectance in [0, 1] (0.5)
       * - ``ks``
         - float, RGB or texture
         - specular weight in [0, 1] (0.5)
       * - ``m``
         - float
         - RMS slope angle in radians, > 0 (0.2)
       * - ``eta``
         - float or IOR name
         - dielectric Fresnel, η_t/η_i (1.5 when no other Fresnel is given)
       * - ``eta`` + ``k``
         - float, RGB or texture
         - conductor Fresnel with complex index η + ik
       * - ``material``
         - string
         - conductor preset from Mitsuba's IOR tables, as ``roughconductor``
           (``"Cu"``, ``"Au"``, ``"Al"``, ..., ``"none"`` for F = 1)
       * - ``F0``
         - float, RGB or texture
         - Schlick's approximation with normal-incidence reflectance F0

    Sampling: cosine-weighted for kd; for the lobe, half vectors with θh
    drawn from the Rayleigh density (2θ/m²) e^(−θ²/m²) truncated to π/2
    (the Gaussian's shape near the pole, exact inverse CDF), reflected
    about wi.

    .. code-block:: python

        bsdf = mi.load_dict({"type": "torrance_sparrow", "kd": 0.0, "ks": 1.0,
                             "m": 0.2, "material": "Cu"})

    References: K. E. Torrance, E. M. Sparrow, "Theory for off-specular
    reflection from roughened surfaces", JOSA 57(9), 1967. J. F. Blinn,
    "Models of light reflection for computer synthesized pictures",
    SIGGRAPH 1977.
    """

    name = "torrance_sparrow"
    default_ks = 0.5

    def __init__(self, props):
        EmpiricalBSDF.__init__(self, props)
        self.m_m = mi.Float(scalar(props, self.name, "m", 0.2, low=0.0, low_open=True))
        self.m_fresnel = FresnelTerm.from_props(props, self.name)
        self.parameters_changed([])

    SHAPE_RANGES = {"m": ("m_m", {"low": 0.0, "low_open": True})}

    def parameters_changed(self, keys):
        self.check_parameters(keys)  # out of range after params.update(): an error, never NaN
        if dr.is_jit_v(mi.Float):
            dr.make_opaque(self.m_m)
        self.m_fresnel.parameters_changed()
        # Derived constants, once per update (detached; see physics.tangent):
        # the NDF normalization Z(m), its slope, and the sampling truncation.
        m0 = dr.detach(self.m_m)
        self.m_m0 = mi.Float(m0)
        self.m_Z0 = physics.gaussian_normalization(m0)
        self.m_dZ = physics.gaussian_normalization_derivative(m0)
        self.m_T = physics.rayleigh_truncation(m0)
        if dr.is_jit_v(mi.Float):
            dr.make_opaque(self.m_m0, self.m_Z0, self.m_dZ, self.m_T)

    def traverse(self, callback):
        EmpiricalBSDF.traverse(self, callback)
        callback.put("m", self.m_m, mi.ParamFlags.Differentiable)
        self.m_fresnel.traverse(callback)

    def lobe_eval(self, si, wo):
        wi = si.wi
        h = dr.normalize(wi + wo)
        cos_i = mi.Frame3f.cos_theta(wi)
        Z = physics.tangent(self.m_Z0, self.m_dZ, self.m_m, self.m_m0)
        D = physics.gaussian_D(physics.theta_of(h), self.m_m, Z)
        G = physics.vgroove_G(wi, wo, h)
        F = self.m_fresnel.eval(si, dr.dot(wi, h))
        ok = cos_i > 0
        # f·cos θo = ks F D G / (4 cos θi)
        return self.m_ks.eval(si) * F * dr.select(ok, D * G / (4.0 * dr.select(ok, cos_i, 1.0)), 0.0)

    def lobe_sample(self, si, sample2):
        h = physics.sample_gaussian_half_vector(sample2, self.m_m, self.m_T)
        return mi.reflect(si.wi, mi.Normal3f(h))

    def lobe_pdf(self, si, wo):
        h = dr.normalize(si.wi + wo)
        wo_dot_h = dr.dot(wo, h)
        ok = wo_dot_h > 0
        pdf_h = physics.pdf_gaussian_half_vector(h, self.m_m, self.m_T)
        return dr.select(ok, pdf_h / (4.0 * dr.select(ok, wo_dot_h, 1.0)), 0.0)

    def to_string(self):
        return f"TorranceSparrow[kd={self.m_kd}, ks={self.m_ks}, m={self.m_m}, F={self.m_fresnel!r}]"
