"""Normalized Blinn-Phong BSDF."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from pbrmodels.plugins import physics
from pbrmodels.plugins.bsdfs.base import EmpiricalBSDF
from pbrmodels.plugins.params import scalar


class BlinnPhong(EmpiricalBSDF):
    r"""Blinn-Phong reflectance model, normalized (plugin ``blinnphong``).

    .. math::

        f(\omega_i, \omega_o) = \frac{k_d}{\pi} + k_s \, c(n) \, (N \cdot H)^n,
        \qquad c(n) = \frac{(n + 2)(n + 4)}{8\pi\,(2^{-n/2} + n)}

    H = normalize(L + V). c(n) makes the lobe's directional albedo at normal
    incidence equal to ``ks`` (Giesen 2009; the Disney BRDF Explorer's
    ``d_blinnphong``). Blinn-Phong's n relates to Beckmann's α by
    n ≈ 2/α² − 2 (Walter et al. 2007, exact at the peak).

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
         - specular reflectance in [0, 1] (0.2)
       * - ``n``
         - float
         - Blinn-Phong exponent ≥ 0 (30)

    Sampling: cosine-weighted for kd; for the lobe, half vectors with
    density (n+1)/(2π) cos^n θh, reflected about wi (pdf / (4 wo·h)).

    .. code-block:: python

        bsdf = mi.load_dict({"type": "blinnphong", "kd": 0.2, "ks": 0.6, "n": 200})

    References: J. F. Blinn, "Models of light reflection for computer
    synthesized pictures", SIGGRAPH 1977. F. Giesen, "The Blinn-Phong
    normalization zoo", 2009. B. Walter et al., "Microfacet models for
    refraction through rough surfaces", EGSR 2007.
    """

    name = "blinnphong"
    SHAPE_RANGES = {"n": ("m_n", {"low": 0.0})}

    def __init__(self, props):
        EmpiricalBSDF.__init__(self, props)
        self.m_n = mi.Float(scalar(props, self.name, "n", 30.0, low=0.0))
        self.parameters_changed([])

    def parameters_changed(self, keys):
        self.check_parameters(keys)  # out of range after params.update(): an error, never NaN
        # The normalization is a closed form in n, evaluated where it is used
        # so that differentiable renders see its dependence on n.
        if dr.is_jit_v(mi.Float):
            dr.make_opaque(self.m_n)

    def traverse(self, callback):
        EmpiricalBSDF.traverse(self, callback)
        callback.put("n", self.m_n, mi.ParamFlags.Differentiable)

    def lobe_eval(self, si, wo):
        h = dr.normalize(si.wi + wo)
        lobe = physics.blinn_phong_normalization(self.m_n) * physics.safe_pow(h.z, self.m_n) * mi.Frame3f.cos_theta(wo)
        return self.m_ks.eval(si) * lobe

    def lobe_sample(self, si, sample2):
        h = physics.sample_cos_power(sample2, self.m_n)
        return mi.reflect(si.wi, mi.Normal3f(h))

    def lobe_pdf(self, si, wo):
        h = dr.normalize(si.wi + wo)
        wo_dot_h = dr.dot(wo, h)
        ok = wo_dot_h > 0
        return dr.select(ok, physics.pdf_cos_power(h.z, self.m_n) / (4.0 * dr.select(ok, wo_dot_h, 1.0)), 0.0)

    def to_string(self):
        return f"BlinnPhong[kd={self.m_kd}, ks={self.m_ks}, n={self.m_n}]"
