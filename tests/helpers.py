"""Evaluating plugins on NumPy direction arrays, in scalar and JIT variants alike,
and the same cases through the JAX reference."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

import pbrmodels.reference as ref
from pbrmodels.ior import conductor_rgb
# One implementation each, re-exported for the tests: directions, and eval_pdf / sample on NumPy arrays.
from pbrmodels.validation.evaluate import eval_pdf as bsdf_eval_pdf
from pbrmodels.validation.evaluate import random_directions  # noqa: F401
from pbrmodels.validation.evaluate import sample as bsdf_sample  # noqa: F401


#: The analytic BSDFs the MERL tests tabulate (the ``merl_tables`` fixture, tests/conftest.py).
MERL_CONDUCTOR = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"}
MERL_PLASTIC = {"type": "roughplastic", "distribution": "beckmann", "alpha": 0.1,
                "diffuse_reflectance": {"type": "rgb", "value": [0.35, 0.12, 0.08]}}


def reference_f(params: dict, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """The JAX reference BRDF value (N, 3), float64, for a plugin dictionary."""
    wi = jnp.asarray(np.asarray(wi, np.float64))
    wo = jnp.asarray(np.asarray(wo, np.float64))
    kind = params["type"]
    kd = np.broadcast_to(np.asarray(params.get("kd", 0.5), np.float64), (3,))
    if kind == "phong":
        if "eta" in params:
            f = ref.phong_1975(wi, wo, kd, params.get("n", 30.0), params["eta"])
        else:
            f = ref.phong(wi, wo, kd, np.broadcast_to(params.get("ks", 0.2), (3,)), params.get("n", 30.0))
    elif kind == "blinnphong":
        f = ref.blinn_phong(wi, wo, kd, np.broadcast_to(params.get("ks", 0.2), (3,)), params.get("n", 30.0))
    elif kind == "torrance_sparrow":
        ks = np.broadcast_to(np.asarray(params.get("ks", 0.5), np.float64), (3,))
        if "material" in params:
            eta, k = conductor_rgb(params["material"])
            fresnel = lambda c: ref.fresnel_conductor(c[..., None], eta, k)  # noqa: E731
        elif "k" in params:
            fresnel = lambda c: ref.fresnel_conductor(c[..., None], params["eta"], params["k"])  # noqa: E731
        elif "F0" in params:
            fresnel = lambda c: ref.fresnel_schlick(c[..., None], params["F0"])  # noqa: E731
        else:
            eta = params.get("eta", 1.5)
            fresnel = lambda c: ref.fresnel_dielectric(c[..., None], eta)  # noqa: E731
        f = ref.torrance_sparrow(wi, wo, kd, ks, params.get("m", 0.2), fresnel)
    else:
        raise ValueError(kind)
    return np.broadcast_to(np.asarray(f), (len(wi), 3))


def albedo_grid(bsdf, wi: np.ndarray, n_theta: int = 512, n_phi: int = 1024) -> np.ndarray:
    """Directional albedo ∫ f cos θo dωo at one ``wi`` (3,) by the midpoint rule
    on a (cos θ, φ) grid (uniform in solid angle), JIT variants. Returns (3,)."""
    cos_t = (np.arange(n_theta) + 0.5) / n_theta
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * np.pi
    c, p = np.meshgrid(cos_t, phi, indexing="ij")
    s = np.sqrt(1 - c * c)
    wo = np.stack([s * np.cos(p), s * np.sin(p), c], -1).reshape(-1, 3)
    value, _ = bsdf_eval_pdf(bsdf, np.repeat(wi[None].astype(np.float32), len(wo), 0), wo)
    return value.sum(0) * (2 * np.pi / (n_theta * n_phi))
