"""An example of a user's own BSDF plugin: Oren & Nayar's (1994) rough
diffuse reflectance, "qualitative" model, written in Python for Mitsuba 3.

    f(wi, wo) = ρ/π · (A + B · max(0, cos(φi − φo)) · sin α · tan β),
    A = 1 − σ²/(2(σ² + 0.33)),  B = 0.45 σ²/(σ² + 0.09),
    α = max(θi, θo), β = min(θi, θo),

σ the standard deviation of the facet slope angle (radians); σ = 0 is
Lambert. Sampled cosine-weighted; front side only.

Registration follows what ``pbrmodels validate --plugin`` expects of a
module: a ``register()`` function that registers the plugin for the
active variant (called again after every variant switch)::

    pbrmodels validate '{"type": "oren_nayar", "sigma": 0.3}' --plugin examples/my_bsdf.py

``BROKEN`` (set by ``validate_my_bsdf.py --broken``) makes ``pdf`` report
twice the density ``sample`` draws from, the kind of slip the validator
exists to catch.

Reference: M. Oren and S. K. Nayar, "Generalization of Lambert's
reflectance model", SIGGRAPH 1994, 239–246.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

#: Mitsuba plugin name.
NAME = "oren_nayar"
#: pdf scale of the deliberately broken version (1 = correct).
BROKEN = 1.0


def oren_nayar_A_B(sigma):
    """Oren–Nayar's A and B of the qualitative model for slope deviation σ."""
    s2 = sigma * sigma
    return 1.0 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09)


def _bsdf_class():
    """The plugin class for the active variant (``mi.BSDF`` differs per variant)."""

    class OrenNayar(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.m_reflectance = mi.Float(props.get("reflectance", 0.5))
            self.m_sigma = mi.Float(props.get("sigma", 0.3))
            flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
            self.m_components = [flags]
            self.m_flags = flags

        def eval(self, ctx, si, wo, active=True):
            cos_i, cos_o = mi.Frame3f.cos_theta(si.wi), mi.Frame3f.cos_theta(wo)
            active = active & (cos_i > 0) & (cos_o > 0) & ctx.is_enabled(mi.BSDFFlags.DiffuseReflection)
            sin_i, sin_o = dr.safe_sqrt(1.0 - cos_i * cos_i), dr.safe_sqrt(1.0 - cos_o * cos_o)
            # cos(φi − φo) from the tangential parts; 0 where either direction is the normal
            tangential = si.wi.x * wo.x + si.wi.y * wo.y
            sin_product = sin_i * sin_o
            cos_phi = dr.select(sin_product > 1e-7, tangential / dr.maximum(sin_product, 1e-7), 0.0)
            # α = max(θi, θo), β = min(θi, θo): sin α and tan β
            sin_alpha = dr.maximum(sin_i, sin_o)
            tan_beta = dr.select(cos_i > cos_o, sin_i / dr.maximum(cos_i, 1e-7), sin_o / dr.maximum(cos_o, 1e-7))
            A, B = oren_nayar_A_B(self.m_sigma)
            f = self.m_reflectance * dr.inv_pi * (A + B * dr.maximum(cos_phi, 0.0) * sin_alpha * tan_beta)
            return mi.Spectrum(dr.select(active, f * cos_o, 0.0))

        def pdf(self, ctx, si, wo, active=True):
            cos_i, cos_o = mi.Frame3f.cos_theta(si.wi), mi.Frame3f.cos_theta(wo)
            active = active & (cos_i > 0) & (cos_o > 0) & ctx.is_enabled(mi.BSDFFlags.DiffuseReflection)
            return dr.select(active, BROKEN * mi.warp.square_to_cosine_hemisphere_pdf(wo), 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            value, pdf = self.eval_pdf(ctx, si, wo, active)
            active = active & (pdf > 0)
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = wo
            bs.pdf = dr.select(active, pdf, 0.0)
            bs.eta = 1.0
            bs.sampled_component = mi.UInt32(0)
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
            return bs, dr.select(active, value / dr.select(active, pdf, 1.0), 0.0)

        def traverse(self, callback):
            callback.put("reflectance", self.m_reflectance, mi.ParamFlags.Differentiable)
            callback.put("sigma", self.m_sigma, mi.ParamFlags.Differentiable)

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return f"OrenNayar[reflectance={self.m_reflectance}, sigma={self.m_sigma}]"

    return OrenNayar


def register() -> None:
    """Register ``oren_nayar`` for the active Mitsuba variant."""
    cls = _bsdf_class()
    mi.register_bsdf(NAME, lambda props: cls(props))
