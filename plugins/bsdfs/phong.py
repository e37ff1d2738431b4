"""Energy-normalized Phong BSDF (and Phong's 1975 Fresnel-weighted variant)."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from pbrmodels.plugins import physics
from pbrmodels.plugins.bsdfs.base import EmpiricalBSDF
from pbrmodels.plugins.params import ParameterError, scalar


class Phong(EmpiricalBSDF):
    r"""Phong reflectance model, energy-normalized (plugin ``phong``).

    .. math::

        f(\omega_i, \omega_o) = \frac{k_d}{\pi}
            + k_s \, \frac{n + 2}{2\pi} \, \max(0, R \cdot V)^n,
        \qquad R = \mathrm{reflect}(L, N)

    with V = ``si.wi`` (viewer) and L = ``wo`` (light), the normalization of
    Lewis (1994) as in Mitsuba 0.6's ``phong``. With ``eta`` given, the
    specular weight is Phong's (1975) W(i): the Fresnel reflectance of a
    dielectric of index ``eta`` at the light's incidence angle, in place of
    ``ks`` (that variant is not reciprocal, as in the paper).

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
         - specular reflectance in [0, 1] (0.2); not with ``eta``
       * - ``n``
         - float
         - Phong exponent ≥ 0 (30)
       * - ``eta``
         - float or IOR name
         - Phong 1975: W(i) = F_dielectric(cos θo, eta) replaces ``ks`` (off)

    Sampling: cosine-weighted for the diffuse part, (n+1)/(2π) cos^n α about
    the mirror direction of ``wi`` for the lobe, mixed in proportion to mean
    kd and mean ks. ``kd + ks > 1`` in a channel logs an energy-gain warning.

    .. code-block:: python

        bsdf = mi.load_dict({"type": "phong", "kd": [0.4, 0.1, 0.1], "ks": 0.5, "n": 60})

    References: B. T. Phong, "Illumination for computer generated pictures",
    CACM 18(6), 1975. R. R. Lewis, "Making shaders more physically
    plausible", Computer Graphics Forum 13(2), 1994.
    """

    name = "phong"
    SHAPE_RANGES = {"n": ("m_n", {"low": 0.0})}

    def __init__(self, props):
        self.fresnel_weighted = "eta" in props
        if self.fresnel_weighted and "ks" in props:
            raise ParameterError("phong: give either 'ks' or 'eta' (Phong 1975 W(i) replaces ks), not both")
        self.uses_ks = not self.fresnel_weighted
        EmpiricalBSDF.__init__(self, props)
        self.m_n = mi.Float(scalar(props, self.name, "n", 30.0, low=0.0))
        if self.fresnel_weighted:
            from pbrmodels.plugins.fresnel import DielectricFresnel

            self.m_W = DielectricFresnel.from_props(props, self.name)
        self.parameters_changed([])

    @property
    def reciprocal(self) -> bool:
        """False for Phong's 1975 W(i), which weights by the light's angle only
        (``pbrmodels validate`` then skips its reciprocity check)."""
        return not self.fresnel_weighted

    def parameters_changed(self, keys):
        self.check_parameters(keys)  # out of range after params.update(): an error, never NaN
        # The normalization is a closed form in n, evaluated where it is used
        # so that differentiable renders see its dependence on n.
        if dr.is_jit_v(mi.Float):
            dr.make_opaque(self.m_n)
        if self.fresnel_weighted:
            self.m_W.parameters_changed()

    def traverse(self, callback):
        EmpiricalBSDF.traverse(self, callback)
        callback.put("n", self.m_n, mi.ParamFlags.Differentiable)
        if self.fresnel_weighted:
            self.m_W.traverse(callback)

    def _specular_weight(self, si, cos_theta):
        if self.fresnel_weighted:
            return self.m_W.eval(si, cos_theta)
        return self.m_ks.eval(si)

    def lobe_weight(self, si):
        return self._specular_weight(si, mi.Frame3f.cos_theta(si.wi))

    def lobe_eval(self, si, wo):
        cos_alpha = dr.dot(physics.reflect(wo), si.wi)
        lobe = physics.phong_normalization(self.m_n) * physics.safe_pow(cos_alpha, self.m_n) * mi.Frame3f.cos_theta(wo)
        return self._specular_weight(si, mi.Frame3f.cos_theta(wo)) * lobe

    def lobe_sample(self, si, sample2):
        local = physics.sample_cos_power(sample2, self.m_n)
        return mi.Frame3f(physics.reflect(si.wi)).to_world(local)

    def lobe_pdf(self, si, wo):
        return physics.pdf_cos_power(dr.dot(physics.reflect(si.wi), wo), self.m_n)

    def to_string(self):
        spec = f"W(eta={self.m_W.eta})" if self.fresnel_weighted else f"ks={self.m_ks}"
        return f"Phong[kd={self.m_kd}, {spec}, n={self.m_n}]"
