r"""Refraction by Snell's law in Dr.Jit, and how the seeds' three models of
transparency map onto Mitsuba.

:func:`refract` is the twin of :func:`pbrmodels.reference.refract` (JAX),
which carries the full derivation of T = (η_r cos θi − cos θt) N − η_r L.
It works on any unit normal (world or local frame) in scalar and JIT
variants; in the local frame (N = +z) it equals Mitsuba's ``mi.refract``.

The seeds' models and their Mitsuba counterparts:

======================  ============================  ============================================
seeds                   plugin                        what it does
======================  ============================  ============================================
refraction (Snell)      ``dielectric`` (Mitsuba)      T from Snell's law, exact Fresnel split
thin surface            ``thindielectric`` (Mitsuba)  two parallel interfaces, shift discarded
I = (1−kt)I_r + kt I_t  ``kt_transparent`` (ours)     opaque lobe · (1 − kt) + straight-through kt
======================  ============================  ============================================

The seeds' *thin surface* — light refracted into a thin sheet and straight
back out, so that the two refractions cancel and the small lateral shift
is dropped — is exactly Mitsuba's ``thindielectric``: it transmits along
wo = −wi (as a ``Null`` component, so ``volpath`` shadow rays pass through
it too), reflects about the normal, and sums the sheet's internal
reflections in closed form, R' = R + T²R/(1 − R²) = 2R/(1 + R) and
T' = 1 − R' with R the Fresnel reflectance of one interface at
η = ``int_ior / ext_ior``. We reuse it as is (``{"type": "thindielectric",
"int_ior": 1.5}``); there is no ``thin_surface`` plugin of our own.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi


def check_eta(eta, owner: str = "refract") -> float:
    """``eta`` as a float, or ``ValueError`` naming it and the range (0, ∞)."""
    value = float(eta)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{owner}: parameter 'eta' = {value!r} is outside the allowed range (0, ∞)")
    return value


def refract(wi, n, eta):
    """``(t, tir)``: the unit transmitted direction of ``wi`` through an
    interface of outward unit normal ``n`` and index ratio ``eta`` =
    η_inside / η_outside, and the total-internal-reflection mask (where
    ``t`` is the mirror direction 2(N·wi)N − wi).

    ``wi`` points away from the surface (Mitsuba's ``si.wi``, the seeds'
    L); a ``wi`` below the surface comes from inside (normal flipped, 1/eta).
    ``eta`` is a Python float (checked > 0) or a Dr.Jit Float.
    """
    if isinstance(eta, (int, float)):
        eta = check_eta(eta)

    # ---- which side wi is on: incident index over transmitted index
    cos_i = dr.dot(wi, n)
    outside = cos_i >= 0
    eta_r = dr.select(outside, dr.rcp(eta), eta)
    n_i = dr.select(outside, n, -n)  # normal on the incident side
    cos_i = dr.abs(cos_i)

    # ---- Snell: sin² θt = η_r² sin² θi
    sin2_t = dr.square(eta_r) * dr.fmax(0.0, 1.0 - dr.square(cos_i))
    tir = sin2_t > 1.0
    cos_t = dr.safe_sqrt(1.0 - sin2_t)

    # ---- T = (η_r cos θi − cos θt) N − η_r L; the mirror direction on TIR
    t = (eta_r * cos_i - cos_t) * n_i - eta_r * wi
    mirror = 2.0 * cos_i * n_i - wi
    return dr.select(tir, mirror, t), tir


def refract_local(wi, eta):
    """:func:`refract` in the local shading frame (N = +z)."""
    return refract(wi, mi.Vector3f(0.0, 0.0, 1.0), eta)
