"""The seeds' simple transparency model I = (1 − kt)·I_refl + kt·I_trans as a BSDF."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from pbrmodels.plugins.params import ParameterError, texture

def default_lobe() -> str:
    """The opaque part when ``lobe`` is not given (``defaults.json``)."""
    from pbrmodels.datafiles import defaults

    return defaults("kt_transparent")["lobe"]


def lobes() -> dict:
    """The opaque reflection lobes kt_transparent can wrap, by ``lobe`` name:
    every registered model with a plugin of its own."""
    from pbrmodels.models import registry
    from pbrmodels.plugins.bsdfs import model_plugin

    out = {}
    for name, model in registry.models().items():
        mixin = model_plugin(model)
        if mixin is not None:
            out[name] = mixin
    return out


class KtTransparent:
    r"""Simple transparency, the seeds' kt blend (plugin ``kt_transparent``).

    .. math::

        I = (1 - k_t)\, I_\mathrm{refl} + k_t\, I_\mathrm{trans}

    The surface is an opaque reflector — one of our model plugins
    (``blinnphong``, ``phong``, ...), chosen with ``lobe`` and weighted by the opacity
    1 − kt — through which a fraction ``kt`` of the light behind it passes
    *straight through*: wo = −wi, no refraction, no shift, no Fresnel term,
    the same kt at every angle (which is what the seeds call poor at
    silhouettes, where real glass reflects more and transmits less).

    The transmission is a ``Null`` component, as in Mitsuba's ``mask`` and
    ``thindielectric``: ``eval_null_transmission`` returns kt, so the
    ``volpath`` integrator's shadow rays pass through the surface attenuated
    by kt, and every integrator's camera and BSDF-sampled rays continue
    through it. Mitsuba's ``path`` traces no shadow ray through any ``Null``
    surface (its own ``null`` and ``mask`` included): under ``path`` the
    shadows of a kt_transparent object are opaque for point and spot lights
    and biased dark for area lights; use ``volpath`` (as Mitsuba's ``mask``
    documentation advises) for scenes with kt_transparent objects.

    Sides: the reflection lobe is front-side only like ``phong``; from the
    back only the transmission acts (a closed object transmits kt² along a
    ray through two surfaces). Wrap it in ``twosided`` for a reflecting sheet.

    .. list-table::
       :header-rows: 1

       * - Parameter
         - Type
         - Description (default)
       * - ``kt``
         - float, RGB or texture
         - transparency in [0, 1]; 1 − kt is the opacity (0.5)
       * - ``lobe``
         - string
         - the opaque part: any model plugin of ours (``"blinnphong"``)
       * - ``kd``, ``ks``, ``n``, ``eta``, ``ka``, ``emission``
         - as in the lobe
         - passed to the lobe (its defaults: kd 0.5, ks 0.2, n 30)

    Energy: the albedo is (1 − kt)·ρ_lobe + kt ≤ 1 whenever the lobe's
    kd + ks ≤ 1. Sampling: the transmission with probability mean(kt) (1
    on the back side), otherwise the lobe's own sampling; ``pdf`` is the
    lobe's density times 1 − mean(kt), the null component having none (as
    in ``mask``). Components: the lobe's (0 ``DiffuseReflection`` and 1
    ``GlossyReflection`` for ``phong``), then ``Null`` (front and back).

    Matching glass: with kt = 1 − F(0) = 1 − ((η − 1)/(η + 1))², the
    dielectric's normal-incidence transmittance (0.96 for η = 1.5), and a
    ``ks = 1`` lobe, kt_transparent reflects F(0) and transmits 1 − F(0) at
    normal incidence like one glass interface — and keeps those values at
    every angle, where ``dielectric`` and ``thindielectric`` follow Fresnel.

    .. code-block:: python

        bsdf = mi.load_dict({"type": "kt_transparent", "kt": 0.96,
                             "lobe": "blinnphong", "kd": 0.0, "ks": 1.0, "n": 2000})

    References: J. D. Foley, A. van Dam, S. K. Feiner, J. F. Hughes,
    *Computer Graphics: Principles and Practice*, 2nd ed., §16.5.1
    "Nonrefractive transparency" (interpolated transparency, after Newell,
    Newell and Sancha 1972); D. S. Kay and D. P. Greenberg, "Transparency
    for computer synthesized images", SIGGRAPH 1979 (kt varying towards the
    silhouettes, which this constant-kt model leaves out).
    """

    name = "kt_transparent"

    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        self.m_kt = texture(props, self.name, "kt", 0.5, high=1.0)
        lobe = props.get("lobe") if "lobe" in props else default_lobe()
        allowed = lobes()
        if lobe not in allowed:
            raise ParameterError(f"{self.name}: parameter 'lobe' = {lobe!r} is not one of the allowed "
                                 f"lobes {', '.join(map(repr, allowed))}")
        self.m_lobe_name = lobe
        self.m_lobe = self._make_lobe(props, allowed[lobe], lobe)
        #: the straight-through part's component index, after the lobe's own
        self.m_null = self.m_lobe.component_count()

        lobe_components = [self.m_lobe.flags(i) for i in range(self.m_lobe.component_count())]
        null = mi.BSDFFlags.Null | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
        self.m_components = lobe_components + [null]
        self.m_flags = self.m_lobe.flags() | null

    def _make_lobe(self, props, mixin, lobe: str):
        """The lobe as a BSDF object of the active variant, built from our own
        properties less ``kt`` and ``lobe`` (its errors name kt_transparent)."""
        from pbrmodels.plugins.variant_class import variant_class

        lobe_props = mi.Properties(props)
        lobe_props.set_plugin_name(lobe)
        for key in ("kt", "lobe"):
            del lobe_props[key]
        try:
            instance = variant_class(mixin, "BSDF")(lobe_props)
        except ParameterError as error:
            raise ParameterError(f"{self.name} (lobe {lobe!r}): {error}") from None
        unused = [key for key in lobe_props.unqueried() if key not in ("kt", "lobe")]
        if unused:
            raise ParameterError(f"{self.name}: parameter {unused[0]!r} is not a parameter of lobe {lobe!r} "
                                 f"(kt_transparent takes 'kt', 'lobe' and the lobe's own parameters)")
        for key in props.keys():
            props.mark_queried(key)
        return instance

    # ------------------------------------------------------------ mixture weights

    def _transmission_probability(self, ctx, si, active=True):
        """How often ``sample`` picks the straight-through part: mean(kt) on
        the front, 1 on the back (where the lobe reflects nothing)."""
        has_null = ctx.is_enabled(mi.BSDFFlags.Null, self.m_null)
        has_lobe = ctx.component == 0xFFFFFFFF or ctx.component < self.m_null
        if not has_null:
            return mi.Float(0.0)
        if not has_lobe:
            return mi.Float(1.0)
        front = mi.Frame3f.cos_theta(si.wi) > 0
        return dr.select(front, dr.mean(self.m_kt.eval(si, active)), 1.0)

    # ------------------------------------------------------------ Mitsuba interface

    def eval_pdf(self, ctx, si, wo, active=True):
        has_lobe = ctx.component == 0xFFFFFFFF or ctx.component < self.m_null
        if not has_lobe:
            return mi.Spectrum(0.0), mi.Float(0.0)
        value, pdf = self.m_lobe.eval_pdf(ctx, si, wo, active)
        opacity = mi.Spectrum(1.0 - self.m_kt.eval(si, active))
        p_t = self._transmission_probability(ctx, si, active)
        return opacity * value, (1.0 - p_t) * pdf

    def eval(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[0]

    def pdf(self, ctx, si, wo, active=True):
        return self.eval_pdf(ctx, si, wo, active)[1]

    # Factors of kt are unpolarized spectra; each is made a Spectrum before it multiplies the
    # lobe's: in polarized variants that is the Mueller matrix kt·I (a neutral attenuator), and the
    # product a matrix product, where an unpolarized factor would be broadcast over its entries.

    def sample(self, ctx, si, sample1, sample2, active=True):
        p_t = self._transmission_probability(ctx, si, active)
        kt = self.m_kt.eval(si, active)
        through = sample1 < p_t
        reflect = sample1 >= p_t  # (not ~through: in scalar variants these are Python bools)

        # ---- the opaque part: the lobe's own sampling, sample1 rescaled
        p_r = 1.0 - p_t
        safe_p_r = dr.select(p_r > 0, p_r, 1.0)
        lobe_sample1 = dr.clip((sample1 - p_t) / safe_p_r, 0.0, 1.0)
        bs, weight = self.m_lobe.sample(ctx, si, lobe_sample1, sample2, active & reflect)
        weight = mi.Spectrum((1.0 - kt) / safe_p_r) * weight
        bs.pdf = bs.pdf * p_r

        # ---- the straight-through part: wo = −wi, weight kt / P(transmission)
        safe_p_t = dr.select(p_t > 0, p_t, 1.0)
        bs.wo = dr.select(through, -si.wi, bs.wo)
        bs.pdf = dr.select(through, p_t, bs.pdf)
        bs.eta = dr.select(through, 1.0, bs.eta)
        bs.sampled_component = dr.select(through, mi.UInt32(self.m_null), bs.sampled_component)
        bs.sampled_type = dr.select(through, mi.UInt32(+mi.BSDFFlags.Null), bs.sampled_type)
        weight = dr.select(through, mi.Spectrum(kt / safe_p_t), weight)
        return bs, dr.select(active, weight, 0.0)

    def eval_null_transmission(self, si, active=True):
        return mi.Spectrum(self.m_kt.eval(si, active))

    def eval_diffuse_reflectance(self, si, active=True):
        return (1.0 - self.m_kt.eval(si, active)) * self.m_lobe.eval_diffuse_reflectance(si, active)

    # ------------------------------------------------------------ attributes (the lobe's, and kt)

    def has_attribute(self, name, active=True):
        return name == "kt" or self.m_lobe.has_attribute(name, active)

    def eval_attribute(self, name, si, active=True):
        if name == "kt":
            return self.m_kt.eval(si, active)
        return self.m_lobe.eval_attribute(name, si, active)

    def eval_attribute_1(self, name, si, active=True):
        if name == "kt":
            return self.m_kt.eval_1(si, active)
        return self.m_lobe.eval_attribute_1(name, si, active)

    def eval_attribute_3(self, name, si, active=True):
        if name == "kt":
            return self.m_kt.eval_3(si, active)
        return self.m_lobe.eval_attribute_3(name, si, active)

    # ------------------------------------------------------------ parameters

    def traverse(self, callback):
        callback.put("kt", self.m_kt, mi.ParamFlags.Differentiable)
        self.m_lobe.traverse(callback)  # the lobe's keys (kd, ks, n, ...) at top level, as in phong

    def parameters_changed(self, keys):
        self.m_lobe.parameters_changed(keys)

    def to_string(self):
        return f"KtTransparent[kt={self.m_kt}, lobe={self.m_lobe.to_string()}]"
