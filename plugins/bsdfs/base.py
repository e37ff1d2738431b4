"""The machinery every empirical BSDF shares: a Lambertian term kd/π plus
one glossy lobe, mixed for sampling.

A subclass supplies the glossy lobe through four small methods,

* ``lobe_eval(si, wo)``  → ks-weighted lobe value f_s · cos θo (Spectrum),
* ``lobe_sample(si, sample2)`` → a direction wo,
* ``lobe_pdf(si, wo)`` → the solid-angle density of ``lobe_sample``,
* ``lobe_weight(si)`` → how often to pick the lobe (relative to mean kd),

and :class:`EmpiricalBSDF` turns them into Mitsuba's ``eval``, ``pdf``,
``eval_pdf`` and ``sample``: front side only, component 0 =
``DiffuseReflection`` (cosine sampled), component 1 = ``GlossyReflection``.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from pbrmodels.plugins import physics
from pbrmodels.plugins.params import check_updated, check_updated_texture, scalar, texture, warn_energy_gain


def depolarizer(value):
    """An unpolarized BSDF value as the active variant's Spectrum: in polarized variants
    the Mueller matrix of an ideal depolarizer (only M₀₀ = value), as Mitsuba's own
    unpolarized BSDFs (``diffuse``, ``roughplastic``) return; elsewhere ``value`` itself."""
    return mi.depolarizer(value) if mi.is_polarized else value


def adjoint(bsdf, ctx) -> bool:
    """Whether ``bsdf`` must be evaluated as its adjoint, f*(wi, wo) = f(wo, wi): a
    non-reciprocal model (``reciprocal = False``, Phong's 1975 W(i)) in a light tracer's
    ``TransportMode.Importance``, where ``si.wi`` points to the light and ``wo`` to the
    camera. A reciprocal one is its own adjoint."""
    return ctx.mode == mi.TransportMode.Importance and getattr(bsdf, "reciprocal", True) is False


def reflection_sample(wo, value, pdf, active, component, sampled_type):
    """``(bs, weight)`` as ``BSDF.sample`` returns them for a reflection
    ``wo`` whose ``eval_pdf`` gave ``value`` (f·cos θo) and ``pdf``: the
    sample is active only where the pdf is positive, weight = value / pdf."""
    active = active & (pdf > 0)
    bs = dr.zeros(mi.BSDFSample3f)
    bs.wo = wo
    bs.pdf = dr.select(active, pdf, 0.0)
    bs.eta = 1.0
    bs.sampled_component = component
    bs.sampled_type = sampled_type
    return bs, dr.select(active, value / dr.select(active, pdf, 1.0), 0.0)


class EmpiricalBSDF:
    """Mixin holding the shared BSDF logic; registration makes it a subclass
    of the active variant's ``mi.BSDF`` (see :mod:`pbrmodels.plugins.variant_class`).

    A hand-written plugin hangs off its model definition
    (:mod:`pbrmodels.models`): registration sets ``definition`` (the model)
    and ``name`` (its plugin name), and the plugin takes every parameter's
    default and range from the definition (:meth:`scalar_parameter`,
    :meth:`colour_parameter`)."""

    #: the model definition and its plugin name, set when the plugin is registered
    definition = None
    name = "empirical"
    uses_ks = True

    def colour_parameter(self, props, key: str):
        """The texture of the definition's colour parameter ``key``, checked against its range."""
        p = self.definition.parameters[key]
        return texture(props, self.name, key, p.default, low=p.low, high=p.high)

    def scalar_parameter(self, props, key: str):
        """The definition's scalar parameter ``key`` as an ``mi.Float``, checked against its range."""
        p = self.definition.parameters[key]
        return mi.Float(scalar(props, self.name, key, p.default, low=p.low, high=p.high))

    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        self.m_kd = self.colour_parameter(props, "kd")
        self.m_ks = self.colour_parameter(props, "ks") if self.uses_ks else None
        if self.uses_ks:
            warn_energy_gain(self.name, self.m_kd, self.m_ks)
        # The OpenGL lighting equation's extra material colours (used by the
        # ``local`` integrator only; physically based integrators ignore them).
        self.m_ka = texture(props, self.name, "ka", 0.0, high=1.0)
        self.m_emission = texture(props, self.name, "emission", 0.0, unbounded=True)
        diffuse = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
        glossy = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
        self.m_components = [diffuse, glossy]
        self.m_flags = diffuse | glossy

    # ------------------------------------------------------------ mixture weights

    def _glossy_probability(self, ctx, si):
        has_diffuse = ctx.is_enabled(mi.BSDFFlags.DiffuseReflection, 0)
        has_glossy = ctx.is_enabled(mi.BSDFFlags.GlossyReflection, 1)
        if not has_glossy:
            return mi.Float(0.0)
        if not has_diffuse:
            return mi.Float(1.0)
        w_d = dr.mean(self.m_kd.eval(si))
        w_g = dr.mean(self.lobe_weight(si))
        total = w_d + w_g
        return dr.select(total > 0, w_g / dr.select(total > 0, total, 1.0), 0.5)

    # ------------------------------------------------------------ Mitsuba interface

    def eval_pdf(self, ctx, si, wo, active=True):
        cos_i = mi.Frame3f.cos_theta(si.wi)
        cos_o = mi.Frame3f.cos_theta(wo)
        active = active & (cos_i > 0) & (cos_o > 0)
        has_diffuse = ctx.is_enabled(mi.BSDFFlags.DiffuseReflection, 0)
        has_glossy = ctx.is_enabled(mi.BSDFFlags.GlossyReflection, 1)
        value = mi.UnpolarizedSpectrum(0.0)
        if has_diffuse:
            value += self.m_kd.eval(si, active) * (physics.INV_PI * cos_o)
        if has_glossy:
            value += self.lobe_eval(si, wo) if not adjoint(self, ctx) else self._adjoint_lobe_eval(si, wo, cos_i, cos_o)
        p_g = self._glossy_probability(ctx, si)
        pdf = (1.0 - p_g) * physics.INV_PI * cos_o
        if has_glossy:
            pdf += p_g * self.lobe_pdf(si, wo)
        value = dr.select(active, depolarizer(value), 0.0)
        pdf = dr.select(active, pdf, 0.0)
        return value, pdf

    def _adjoint_lobe_eval(self, si, wo, cos_i, cos_o):
        """The lobe of the adjoint BSDF, f(wo, wi) cos θo: ``lobe_eval`` with the
        directions exchanged (it returns f cos θ of its second direction)."""
        swapped = mi.SurfaceInteraction3f(si)
        swapped.wi = wo
        return self.lobe_eval(swapped, si.wi) * (cos_o / dr.select(cos_i > 0, cos_i, 1.0))

    def eval(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[0]

    def pdf(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[1]

    def sample(self, ctx, si, sample1, sample2, active=True):
        active = active & (mi.Frame3f.cos_theta(si.wi) > 0)
        p_g = self._glossy_probability(ctx, si)
        glossy = sample1 < p_g
        wo = dr.select(glossy, self.lobe_sample(si, sample2), mi.warp.square_to_cosine_hemisphere(sample2))
        value, pdf = self.eval_pdf(ctx, si, wo, active)
        return reflection_sample(wo, value, pdf, active,
                                 component=dr.select(glossy, mi.UInt32(1), mi.UInt32(0)),
                                 sampled_type=dr.select(glossy, mi.UInt32(+mi.BSDFFlags.GlossyReflection),
                                                        mi.UInt32(+mi.BSDFFlags.DiffuseReflection)))

    def eval_diffuse_reflectance(self, si, active=True):
        return self.m_kd.eval(si, active)

    # ------------------------------------------------------------ attributes

    #: attribute name → texture attribute; ``shininess`` is the lobe exponent
    _ATTRIBUTES = {"kd": "m_kd", "ks": "m_ks", "ka": "m_ka", "emission": "m_emission"}

    def has_attribute(self, name, active=True):
        return name in self._ATTRIBUTES or (name == "shininess" and hasattr(self, "m_n"))

    def _attribute_texture(self, name):
        attr = self._ATTRIBUTES.get(name)
        return getattr(self, attr, None) if attr else None

    def eval_attribute(self, name, si, active=True):
        if name == "shininess" and hasattr(self, "m_n"):
            return mi.UnpolarizedSpectrum(self.m_n)
        tex = self._attribute_texture(name)
        return tex.eval(si, active) if tex is not None else mi.UnpolarizedSpectrum(0.0)

    def eval_attribute_1(self, name, si, active=True):
        if name == "shininess" and hasattr(self, "m_n"):
            return mi.Float(self.m_n)
        tex = self._attribute_texture(name)
        return tex.eval_1(si, active) if tex is not None else mi.Float(0.0)

    def eval_attribute_3(self, name, si, active=True):
        tex = self._attribute_texture(name)
        return tex.eval_3(si, active) if tex is not None else mi.Color3f(0.0)

    # ------------------------------------------------------------ parameters

    def traverse(self, callback):
        callback.put("kd", self.m_kd, mi.ParamFlags.Differentiable)
        if self.uses_ks:
            callback.put("ks", self.m_ks, mi.ParamFlags.Differentiable)
        callback.put("ka", self.m_ka, mi.ParamFlags.NonDifferentiable)
        callback.put("emission", self.m_emission, mi.ParamFlags.NonDifferentiable)

    #: scalar shape parameters by key → the attribute holding them, checked after
    #: ``params.update()`` against the definition's range, as the constructor checks them
    SHAPES: dict = {}

    def check_parameters(self, keys):
        """Raise :class:`~pbrmodels.plugins.params.ParameterError` from
        ``params.update()`` when an updated parameter left its range (see
        :func:`pbrmodels.plugins.params.check_updated`); subclasses call it
        first in ``parameters_changed``. ``keys`` empty (the constructor): nothing to do."""
        parameters = self.definition.parameters
        for key in keys or ():
            if key in ("kd", "ks", "ka") and self._attribute_texture(key) is not None:
                p = parameters.get(key)
                check_updated_texture(self.name, key, self._attribute_texture(key),
                                      high=p.high if p else 1.0, low=p.low if p else 0.0)
            elif key in self.SHAPES:
                p = parameters[key]
                check_updated(self.name, key, getattr(self, self.SHAPES[key]), low=p.low, high=p.high)

    def parameters_changed(self, keys):
        self.check_parameters(keys)

    def to_string(self):
        return f"{type(self).__name__}[kd={self.m_kd}, ks={self.m_ks}]"

    # ------------------------------------------------------------ glossy lobe (subclass)

    def lobe_weight(self, si):
        return self.m_ks.eval(si)

    def lobe_eval(self, si, wo):  # pragma: no cover - interface
        raise NotImplementedError

    def lobe_sample(self, si, sample2):  # pragma: no cover - interface
        raise NotImplementedError

    def lobe_pdf(self, si, wo):  # pragma: no cover - interface
        raise NotImplementedError
