"""The lobe in the plane of incidence, for the polar plots."""

from __future__ import annotations

import math

import numpy as np

from pbrmodels.validation import evaluate


def plane_of_incidence(bsdf, theta_deg: float, count: int = 721, ctx=None) -> dict:
    """f·cos θo and pdf along the plane of incidence (xz) at incident angle ``theta_deg``.

    θo runs over [−90°, 90°] (the sphere's upper half circle; over
    [−180°, 180°] for a transmitting BSDF), negative on the side of the
    mirror direction, so the lobe of a glossy reflector points to negative θo.

    Returns
    -------
    dict
        ``theta_o`` (degrees), ``value`` (count, channels), ``pdf`` (count,)
        and ``albedo`` (channels,): a sampler that is exactly proportional to
        the lobe has pdf · mean(albedo) = mean(f·cos θo).
    """
    ctx = ctx or evaluate.validation_context(bsdf)
    top = 180.0 if evaluate.has_transmission(bsdf) else 90.0
    theta_o = np.linspace(-top, top, count)
    t = np.radians(theta_o)
    wo = np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], 1).astype(np.float32)
    wi = np.broadcast_to(evaluate.incident(theta_deg), wo.shape)
    value, pdf = evaluate.eval_pdf(bsdf, wi, wo, ctx)
    from pbrmodels.validation.albedo import QUICK_GRID, albedo_quadrature

    albedo = albedo_quadrature(bsdf, evaluate.incident(theta_deg), QUICK_GRID, ctx)
    return {"theta_i": theta_deg, "theta_o": theta_o, "value": value, "pdf": pdf,
            "albedo": albedo, "mirror": -theta_deg if math.isfinite(theta_deg) else 0.0}
