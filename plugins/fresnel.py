"""The Fresnel term F(cos θ) of the Torrance–Sparrow plugin, four ways.

Built from the plugin's properties by :meth:`FresnelTerm.from_props`:

=============  ============================================  ========================
properties     meaning                                       evaluated with
=============  ============================================  ========================
``eta``        dielectric, η_t/η_i (float or IOR name)       ``mi.fresnel``
``eta``+``k``  conductor, complex index (float/RGB/texture)  ``mi.fresnel_conductor``
``material``   conductor preset of Mitsuba's IOR tables      ``mi.fresnel_conductor``
``F0``         Schlick: F0 + (1 − F0)(1 − cos θ)^5           (closed form)
=============  ============================================  ========================
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from pbrmodels.plugins.params import ParameterError, scalar, texture


class FresnelTerm:
    kind = "none"

    @staticmethod
    def from_props(props, plugin: str, default_eta: float = 1.5) -> "FresnelTerm":
        given = [k for k in ("eta", "k", "material", "F0") if k in props]
        if "k" in given and "eta" not in given:
            raise ParameterError(f"{plugin}: parameter 'k' (conductor) needs 'eta' as well")
        if len(set(given) - {"k"}) > 1 and not (set(given) == {"eta", "k"}):
            raise ParameterError(f"{plugin}: give one Fresnel model: 'eta' (dielectric), 'eta' + 'k' "
                                 f"(conductor), 'material' (conductor preset) or 'F0' (Schlick); got {given}")
        if "material" in given:
            return ConductorFresnel.preset(props.get("material"), plugin)
        if "k" in given:
            return ConductorFresnel(texture(props, plugin, "eta", 0.0, unbounded=True),
                                    texture(props, plugin, "k", 0.0, unbounded=True))
        if "F0" in given:
            return SchlickFresnel(texture(props, plugin, "F0", 0.04, high=1.0))
        return DielectricFresnel.from_props(props, plugin, default_eta)

    def eval(self, si, cos_theta):  # pragma: no cover - interface
        raise NotImplementedError

    def traverse(self, callback):
        pass

    def parameters_changed(self):
        pass


class DielectricFresnel(FresnelTerm):
    """Exact unpolarized reflectance of a dielectric of relative index eta."""

    kind = "dielectric"

    def __init__(self, eta: float):
        self.eta = mi.Float(eta)

    @classmethod
    def from_props(cls, props, plugin, default_eta=1.5):
        raw = props.get("eta") if "eta" in props else default_eta
        if isinstance(raw, str):
            from pbrmodels.ior import dielectric_eta

            try:
                return cls(dielectric_eta(raw, "air"))
            except Exception:  # noqa: BLE001 - Mitsuba raises RuntimeError with a long message
                raise ParameterError(f"{plugin}: parameter 'eta' = {raw!r} is not an IOR name of "
                                     "Mitsuba's dielectric table (e.g. 'bk7', 'water', 'polypropylene')") from None
        return cls(scalar(props, plugin, "eta", default_eta, low=0.0, low_open=True))

    def eval(self, si, cos_theta):
        return mi.UnpolarizedSpectrum(mi.fresnel(cos_theta, self.eta)[0])

    def traverse(self, callback):
        callback.put("eta", self.eta, mi.ParamFlags.Differentiable)

    def parameters_changed(self):
        if dr.is_jit_v(mi.Float):
            dr.make_opaque(self.eta)

    def __repr__(self):
        return f"dielectric(eta={self.eta})"


class ConductorFresnel(FresnelTerm):
    """Exact unpolarized reflectance of a conductor of complex index eta + ik."""

    kind = "conductor"

    def __init__(self, eta, k, material: str | None = None):
        self.eta_tex, self.k_tex, self.material = eta, k, material

    @classmethod
    def preset(cls, material, plugin):
        from pbrmodels.ior import check_conductor_material, conductor_textures

        try:
            check_conductor_material(str(material), owner=f"{plugin}: parameter 'material'")
        except ValueError as error:
            raise ParameterError(str(error)) from None
        eta, k = conductor_textures(str(material))
        return cls(eta, k, material=str(material))

    def eval(self, si, cos_theta):
        eta, k = self.eta_tex.eval(si), self.k_tex.eval(si)
        F = mi.UnpolarizedSpectrum(0.0)
        for i in range(dr.size_v(mi.UnpolarizedSpectrum)):
            F[i] = mi.fresnel_conductor(cos_theta, mi.Complex2f(eta[i], k[i]))
        return F

    def traverse(self, callback):
        callback.put("eta", self.eta_tex, mi.ParamFlags.Differentiable)
        callback.put("k", self.k_tex, mi.ParamFlags.Differentiable)

    def __repr__(self):
        return f"conductor(material={self.material!r})" if self.material else "conductor(eta, k)"


class SchlickFresnel(FresnelTerm):
    """Schlick's approximation with normal-incidence reflectance F0."""

    kind = "schlick"

    def __init__(self, F0):
        self.F0 = F0

    def eval(self, si, cos_theta):
        F0 = self.F0.eval(si)
        c = 1.0 - dr.clip(cos_theta, 0.0, 1.0)
        c5 = dr.square(dr.square(c)) * c
        return F0 + (1.0 - F0) * c5

    def traverse(self, callback):
        callback.put("F0", self.F0, mi.ParamFlags.Differentiable)

    def __repr__(self):
        return "schlick(F0)"
