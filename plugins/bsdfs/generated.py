"""The Mitsuba plugin of a model definition, generated from its formula.

:func:`plugin_mixin` turns a :class:`pbrmodels.models.base.Model` into a
BSDF plugin (a mixin that :mod:`pbrmodels.plugins.variant_class` makes a
subclass of the active variant's ``mi.BSDF``) that behaves like a built-in:

* every numeric parameter is a plugin property, a texture for a colour
  one, checked against the definition's [low, high] when the plugin is
  built and after ``params.update()``; ``mi.traverse`` exposes them
  (differentiable); an alias sets the parameters it names (``alpha`` for
  ``alpha_u`` and ``alpha_v``, as Mitsuba's microfacet plugins take it);
  a ``Fresnel`` term takes ``eta``, ``k``, ``material`` or ``F0`` as
  Torrance–Sparrow does;
* ``eval`` is the definition's formula times cos θo, zero below the horizon
  (where the formula is evaluated at the normal instead, so that its
  derivatives stay finite), in the Dr.Jit namespace in JIT variants and in
  the NumPy one, per call, in scalar variants;
* ``sample`` draws from a mixture of the cosine lobe and the definition's
  ``sampling`` lobe (Ashikhmin and Shirley's anisotropic half vectors
  for ``blinnphong`` with two exponents), in proportion to the mean
  diffuse and specular parameters (half and half without them, and at least
  :data:`MIN_COSINE_SHARE` cosine, so that every direction where f > 0 is
  drawn), and ``pdf`` is that mixture's exact density: χ² holds by
  construction;
* ``eval_diffuse_reflectance`` is the ``diffuse`` parameter (the ``aov``
  integrator's albedo), ``eval_attribute`` gives every parameter by name.

One component, ``GlossyReflection`` (with ``DiffuseReflection`` where the
model has a diffuse parameter) on the front side: the formula is one
function, so a context that enables either flag gets all of it.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
from pbrmodels.base.lazy import numpy as np  # the scalar variants' formula path: imported at first use

from pbrmodels.models.base import LOBE_BECKMANN, LOBE_COSINE, LOBE_HALF_POWER, LOBE_MIRROR_POWER, POWER_LOBES
from pbrmodels.plugins import physics
from pbrmodels.plugins.bsdfs.base import adjoint, depolarizer, reflection_sample
from pbrmodels.plugins.params import (check_updated, check_updated_texture, scalar, texture, texture_values,
                                      warn_energy_gain)

#: The smallest share of sampled directions drawn from the cosine lobe.
MIN_COSINE_SHARE = 0.1

_MIXINS: dict = {}


def plugin_mixin(model) -> type:
    """The generated plugin mixin of ``model`` (one per model instance)."""
    key = id(model)
    cached = _MIXINS.get(key)
    if cached is None or cached.definition is not model:
        name = "".join(part.capitalize() for part in model.name.split("_")) + "Plugin"
        cached = type(name, (GeneratedBSDF,), {"definition": model, "__doc__": type(model).__doc__})
        _MIXINS[key] = cached
    return cached


class GeneratedBSDF:
    """The shared logic of generated plugins (``definition`` is set per model)."""

    definition = None

    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        model = self.definition
        self.name = model.name
        self.m_values = {}
        for key, p in model.numeric().items():
            name = self._property_name(props, key)  # the parameter's own, or the alias that sets it
            if p.color:
                self.m_values[key] = texture(props, model.name, name, p.default, low=p.low, high=p.high,
                                             unbounded=p.low < 0.0 or p.high > 1.0)
            else:
                self.m_values[key] = mi.Float(scalar(props, model.name, name, p.default, low=p.low, high=p.high))
        self.m_switches = {key: bool(props.get(key)) if key in props else bool(s.default)
                           for key, s in model.switches().items()}
        fresnel = model.fresnel()
        self.m_fresnel = None
        if fresnel is not None:
            from pbrmodels.plugins.fresnel import FresnelTerm

            self.m_fresnel = FresnelTerm.from_props(props, model.name, fresnel[1].default_eta)
        self.m_diffuse, self.m_specular = model.diffuse_parameter(), model.specular_parameter()
        if self.m_diffuse and self.m_specular and model.numeric()[self.m_diffuse].color \
                and model.numeric()[self.m_specular].color:
            warn_energy_gain(model.name, self.m_values[self.m_diffuse], self.m_values[self.m_specular],
                             (self.m_diffuse, self.m_specular))
        flags = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
        if self.m_diffuse:
            flags = flags | mi.BSDFFlags.DiffuseReflection
        self.m_components = [flags]
        self.m_flags = flags
        self.m_lobe, *widths = tuple(model.sampling) + (None,)
        width = widths[0]
        self.m_widths = () if width is None else tuple(width) if isinstance(width, (tuple, list)) else (width,)
        self.parameters_changed([])

    # ------------------------------------------------------------ parameters

    def _property_name(self, props, key: str) -> str:
        """The property that sets parameter ``key``: its alias where the
        scene gives the alias (Mitsuba's ``alpha`` for ``alpha_u`` and
        ``alpha_v``), else its own name; both given is an error."""
        from pbrmodels.plugins.params import ParameterError

        model = self.definition
        alias = model.alias_of(key)
        if alias is None or alias not in props:
            return key
        given = [t for t in model.aliases[alias] if t in props]
        if given:
            raise ParameterError(f"{model.name}: give either {alias!r} or "
                                 f"{', '.join(map(repr, model.aliases[alias]))}, not both ({alias!r} and "
                                 f"{given[0]!r} given)")
        return alias

    @property
    def reciprocal(self) -> bool:
        """The definition's ``reciprocal`` (``pbrmodels validate`` skips
        reciprocity for a model that is not)."""
        return bool(self.definition.reciprocal)

    def traverse(self, callback):
        for key, value in self.m_values.items():
            callback.put(key, value, mi.ParamFlags.Differentiable)
        if self.m_fresnel is not None:
            self.m_fresnel.traverse(callback)

    def parameters_changed(self, keys):
        numeric = self.definition.numeric()
        for key in keys or ():
            p = numeric.get(key)
            if p is None:
                continue
            if p.color:
                check_updated_texture(self.name, key, self.m_values[key], high=p.high, low=p.low)
            else:
                check_updated(self.name, key, self.m_values[key], low=p.low, high=p.high)
        if dr.is_jit_v(mi.Float):
            for key, p in numeric.items():
                if not p.color:
                    dr.make_opaque(self.m_values[key])
        if self.m_fresnel is not None:
            self.m_fresnel.parameters_changed()

    def _value(self, key, si, active=True):
        value = self.m_values[key]
        return value.eval(si, active) if isinstance(value, mi.Texture) else value

    # ------------------------------------------------------------ the formula

    def _f(self, si, wo, front, swap: bool = False):
        """The definition's f at (si.wi, wo) as an UnpolarizedSpectrum (not yet times cos θo);
        ``swap``: at (wo, si.wi), the adjoint's value (:func:`~pbrmodels.plugins.bsdfs.base.adjoint`)."""
        model = self.definition
        if not dr.is_jit_v(mi.Float):
            return self._f_scalar(si, wo, front, swap)
        from pbrmodels.models.xp import drjit_namespace

        normal = mi.Vector3f(0.0, 0.0, 1.0)
        wi = dr.select(front, si.wi, normal)
        wo = dr.select(front, wo, normal)
        if swap:
            wi, wo = wo, wi
        p = {key: self._value(key, si, front) for key in self.m_values}
        p.update(self.m_switches)
        if self.m_fresnel is not None:
            p[model.fresnel()[0]] = lambda cos_theta: self.m_fresnel.eval(si, cos_theta)
        return mi.UnpolarizedSpectrum(model.eval(drjit_namespace(), p, wi, wo))

    def _f_scalar(self, si, wo, front, swap: bool = False):
        """Scalar variants: the formula in NumPy float64 (Python floats raise on a division by zero)."""
        from pbrmodels.models.base import Vec
        from pbrmodels.models.xp import numpy_namespace, quiet

        if not front:
            return mi.UnpolarizedSpectrum(0.0)
        model = self.definition
        channels = dr.size_v(mi.UnpolarizedSpectrum)
        p = {}
        for key in self.m_values:
            value = self._value(key, si)
            p[key] = np.asarray(value, dtype=np.float64).reshape(-1) if isinstance(self.m_values[key], mi.Texture) \
                else np.float64(value)
        p.update(self.m_switches)
        if self.m_fresnel is not None:
            p[model.fresnel()[0]] = lambda cos_theta: np.asarray(
                self.m_fresnel.eval(si, float(cos_theta)), dtype=np.float64).reshape(-1)
        wi = Vec(np.float64(si.wi.x), np.float64(si.wi.y), np.float64(si.wi.z))
        wo = Vec(np.float64(wo.x), np.float64(wo.y), np.float64(wo.z))
        if swap:
            wi, wo = wo, wi
        with quiet():
            value = np.broadcast_to(np.asarray(model.eval(numpy_namespace(), p, wi, wo), dtype=np.float64),
                                    (channels,))
        return mi.UnpolarizedSpectrum(*[float(v) for v in value])

    # ------------------------------------------------------------ sampling

    def _glossy_probability(self, si, active=True):
        """How often :meth:`sample` draws from the declared lobe."""
        if self.m_lobe == LOBE_COSINE:
            return mi.Float(0.0)
        if self.m_diffuse and self.m_specular:
            w_d = dr.mean(mi.UnpolarizedSpectrum(self._value(self.m_diffuse, si, active)))
            w_s = dr.mean(mi.UnpolarizedSpectrum(self._value(self.m_specular, si, active)))
            total = w_d + w_s
            share = dr.select(total > 0, w_s / dr.select(total > 0, total, 1.0), 0.5)
        else:
            share = mi.Float(0.5)
        return dr.minimum(share, 1.0 - MIN_COSINE_SHARE)

    def _distribution(self):
        kind = mi.MicrofacetType.Beckmann if self.m_lobe == LOBE_BECKMANN else mi.MicrofacetType.GGX
        alpha_u = self.m_values[self.m_widths[0]]
        alpha_v = self.m_values[self.m_widths[-1]]
        return mi.MicrofacetDistribution(kind, alpha_u, alpha_v, False)

    def _lobe_sample(self, si, sample2):
        if self.m_lobe == LOBE_MIRROR_POWER:
            local = physics.sample_cos_power(sample2, self.m_values[self.m_widths[0]])
            return mi.Frame3f(physics.reflect(si.wi)).to_world(local)
        if self.m_lobe == LOBE_HALF_POWER and len(self.m_widths) == 2:
            h = physics.sample_anisotropic_cos_power(sample2, *(self.m_values[w] for w in self.m_widths))
        elif self.m_lobe == LOBE_HALF_POWER:
            h = physics.sample_cos_power(sample2, self.m_values[self.m_widths[0]])
        else:
            h, _ = self._distribution().sample(si.wi, sample2)
        return mi.reflect(si.wi, mi.Normal3f(h))

    def _lobe_pdf(self, si, wo):
        if self.m_lobe == LOBE_MIRROR_POWER:
            return physics.pdf_cos_power(dr.dot(physics.reflect(si.wi), wo), self.m_values[self.m_widths[0]])
        h = dr.normalize(si.wi + wo)
        wo_dot_h = dr.dot(wo, h)
        ok = wo_dot_h > 0
        if self.m_lobe == LOBE_HALF_POWER and len(self.m_widths) == 2:
            pdf_h = physics.pdf_anisotropic_cos_power(h, *(self.m_values[w] for w in self.m_widths))
        elif self.m_lobe == LOBE_HALF_POWER:
            pdf_h = physics.pdf_cos_power(h.z, self.m_values[self.m_widths[0]])
        else:
            pdf_h = self._distribution().pdf(si.wi, h)
        return dr.select(ok, pdf_h / (4.0 * dr.select(ok, wo_dot_h, 1.0)), 0.0)

    # ------------------------------------------------------------ Mitsuba interface

    def _enabled(self, ctx):
        return ctx.is_enabled(mi.BSDFFlags.GlossyReflection, 0) or ctx.is_enabled(mi.BSDFFlags.DiffuseReflection, 0)

    def eval_pdf(self, ctx, si, wo, active=True):
        cos_o = mi.Frame3f.cos_theta(wo)
        front = active & (mi.Frame3f.cos_theta(si.wi) > 0) & (cos_o > 0)
        if not self._enabled(ctx):
            return mi.Spectrum(0.0), mi.Float(0.0)
        value = depolarizer(self._f(si, wo, front, adjoint(self, ctx)) * cos_o)
        pdf = (1.0 - (p_g := self._glossy_probability(si, front))) * physics.INV_PI * cos_o
        if self.m_lobe != LOBE_COSINE:
            pdf += p_g * self._lobe_pdf(si, wo)
        return dr.select(front, value, 0.0), dr.select(front, pdf, 0.0)

    def eval(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[0]

    def pdf(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[1]

    def sample(self, ctx, si, sample1, sample2, active=True):
        active = active & (mi.Frame3f.cos_theta(si.wi) > 0)
        cosine = mi.warp.square_to_cosine_hemisphere(sample2)
        if self.m_lobe == LOBE_COSINE:
            glossy, wo = active & False, cosine
        else:
            glossy = sample1 < self._glossy_probability(si, active)
            wo = dr.select(glossy, self._lobe_sample(si, sample2), cosine)
        value, pdf = self.eval_pdf(ctx, si, wo, active)
        kind = dr.select(glossy, mi.UInt32(+mi.BSDFFlags.GlossyReflection), mi.UInt32(+mi.BSDFFlags.DiffuseReflection))
        return reflection_sample(wo, value, pdf, active, component=mi.UInt32(0), sampled_type=kind)

    def eval_diffuse_reflectance(self, si, active=True):
        if self.m_diffuse is None:
            return mi.UnpolarizedSpectrum(0.0)
        return mi.UnpolarizedSpectrum(self._value(self.m_diffuse, si, active))

    # ------------------------------------------------------------ attributes

    def _attribute(self, name):
        if name == "shininess" and self.m_lobe in POWER_LOBES:
            return self.m_widths[0]
        return name if name in self.m_values else None

    def has_attribute(self, name, active=True):
        return self._attribute(name) is not None

    def eval_attribute(self, name, si, active=True):
        key = self._attribute(name)
        return mi.UnpolarizedSpectrum(0.0 if key is None else self._value(key, si, active))

    def eval_attribute_1(self, name, si, active=True):
        key = self._attribute(name)
        if key is None:
            return mi.Float(0.0)
        value = self.m_values[key]
        return value.eval_1(si, active) if isinstance(value, mi.Texture) else mi.Float(value)

    def eval_attribute_3(self, name, si, active=True):
        key = self._attribute(name)
        if key is None:
            return mi.Color3f(0.0)
        value = self.m_values[key]
        return value.eval_3(si, active) if isinstance(value, mi.Texture) else mi.Color3f(value)

    def to_string(self):
        shown = []
        for key, value in self.m_values.items():
            if isinstance(value, mi.Texture):
                leaves = texture_values(value)
                shown.append(f"{key}={leaves[0].tolist() if leaves else value}")
            else:
                shown.append(f"{key}={value}")
        return f"{type(self).__name__}[{', '.join(shown)}]"
