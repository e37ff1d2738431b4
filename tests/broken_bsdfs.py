"""Deliberately broken Python BSDFs, each with one fault, for tests/test_validation.py.

Each is a Lambertian reflector (``kd``, differentiable) with cosine
sampling, broken in one way:

* ``broken_pdf``: ``pdf()`` reports twice the density ``sample`` draws from
  (``sample``'s own pdf and weight are right);
* ``broken_energy``: eval and the sample weight are 1.25× too large (albedo 1.25 kd);
* ``broken_nan_grazing``: eval is NaN when wi is within 1e-6 of the horizon;
* ``broken_nonreciprocal``: f = kd/π · (1 + ½(cos θi − cos θo)), sampled consistently.

Used as a ``--plugin`` module: :func:`register` registers all of them for
the active variant.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

INV_PI = 0.31830988618379067


def _lambert(fault: str):
    class Broken(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.kd = mi.Float(props.get("kd", 0.5))
            flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
            self.m_components = [flags]
            self.m_flags = flags

        def _f(self, cos_i, cos_o):
            f = self.kd * INV_PI
            if fault == "energy":
                f = f * 1.25
            elif fault == "nonreciprocal":
                f = f * (1.0 + 0.5 * (cos_i - cos_o))
            return f

        def eval(self, ctx, si, wo, active=True):
            cos_i, cos_o = mi.Frame3f.cos_theta(si.wi), mi.Frame3f.cos_theta(wo)
            value = dr.select((cos_i > 0) & (cos_o > 0), self._f(cos_i, cos_o) * cos_o, 0.0)
            if fault == "nan_grazing":
                value = dr.select((dr.abs(cos_i) < 1e-6) & (cos_o > 0), dr.nan, value)
            return mi.Spectrum(value)

        def pdf(self, ctx, si, wo, active=True):
            cos_i, cos_o = mi.Frame3f.cos_theta(si.wi), mi.Frame3f.cos_theta(wo)
            pdf = dr.select((cos_i > 0) & (cos_o > 0), cos_o * INV_PI, 0.0)
            return pdf * 2.0 if fault == "pdf" else pdf

        def sample(self, ctx, si, sample1, sample2, active=True):
            cos_i = mi.Frame3f.cos_theta(si.wi)
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            cos_o = mi.Frame3f.cos_theta(wo)
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = wo
            bs.pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)  # the true density, in every variant
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
            bs.sampled_component = mi.UInt32(0)
            ok = (cos_i > 0) & (cos_o > 0)
            weight = dr.select(ok, self._f(cos_i, cos_o) * dr.pi, 0.0)  # f cos θo / (cos θo / π)
            return bs, mi.Spectrum(weight)

        def traverse(self, callback):
            callback.put("kd", self.kd, mi.ParamFlags.Differentiable)

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return f"Broken[{fault}, kd={self.kd}]"

    return Broken


FAULTS = ("pdf", "energy", "nan_grazing", "nonreciprocal")


def register() -> None:
    """Register every ``broken_*`` BSDF for the active Mitsuba variant."""
    for fault in FAULTS:
        cls = _lambert(fault)
        mi.register_bsdf(f"broken_{fault}", lambda props, cls=cls: cls(props))
