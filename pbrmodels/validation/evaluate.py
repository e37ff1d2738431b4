"""Evaluating and sampling a BSDF on NumPy direction arrays.

The checks speak NumPy: directions are ``(N, 3)`` float32 arrays in the
local shading frame (normal +z), ``wi`` towards the viewer and ``wo`` the
evaluated or sampled direction, as Mitsuba's ``BSDF`` methods take them.
JIT variants evaluate a whole array in one kernel; scalar variants loop in
Python (roughly 80x slower for Python plugins), which only the scalar-vs-JIT
check and a few small exact checks use.
"""

from __future__ import annotations

import contextlib
import json
import math

import drjit as dr
import mitsuba as mi
import numpy as np

from pbrmodels.base.errors import UserError


#: BSDFs loaded inside :func:`reusing_loads`, by (variant, dictionary as JSON)
_loaded: dict | None = None


@contextlib.contextmanager
def reusing_loads():
    """Inside this block :func:`load_bsdf` loads each dictionary once per variant.

    :func:`pbrmodels.validation.validate` runs its checks in one, so that a
    BSDF that is slow to build (a measured table) is built once, not once
    per check. The checks leave the objects as they found them.
    """
    global _loaded
    outer = _loaded
    if outer is None:
        _loaded = {}
    try:
        yield
    finally:
        if outer is None:
            _loaded = None


def load_bsdf(bsdf_dict: dict):
    """``mi.load_dict(bsdf_dict)`` in the active variant, checked to be a BSDF.

    Raises
    ------
    UserError
        When Mitsuba cannot build it (unknown plugin, bad parameter): the
        message is Mitsuba's first line.
    """
    if not isinstance(bsdf_dict, dict) or "type" not in bsdf_dict:
        raise UserError(f"a BSDF is a load_dict dictionary with a 'type', got {bsdf_dict!r}")
    if _loaded is None:
        return _load(bsdf_dict)
    key = (mi.variant(), json.dumps(bsdf_dict, sort_keys=True, default=str))
    if key not in _loaded:
        _loaded[key] = _load(bsdf_dict)
    return _loaded[key]


def _load(bsdf_dict: dict):
    try:
        bsdf = mi.load_dict(dict(bsdf_dict))
    except Exception as error:  # Mitsuba raises RuntimeError; Python plugins may raise anything
        from pbrmodels.rendering.render import mitsuba_message

        message = mitsuba_message(error).removeprefix("node 'root': ")
        raise UserError(f"cannot load BSDF {bsdf_dict.get('type')!r}: {message}") from None
    if not isinstance(bsdf, mi.BSDF):
        raise UserError(f"{bsdf_dict['type']!r} is not a BSDF plugin (load_dict gave {type(bsdf).__name__})")
    return bsdf


def is_jit() -> bool:
    """True in a JIT (llvm/cuda) variant, where whole arrays are evaluated at once."""
    return dr.is_jit_v(mi.Float)


#: component kinds no density-based check can see
UNSEEN = mi.BSDFFlags.Delta | mi.BSDFFlags.Delta1D | mi.BSDFFlags.Null


def validated_flags(bsdf) -> int:
    """The union of the flags of the BSDF's smooth components (those without
    ``Delta``, ``Delta1D`` or ``Null``)."""
    flags = [int(bsdf.flags(i)) for i in range(bsdf.component_count())]
    return int(np.bitwise_or.reduce([f for f in flags if not f & int(UNSEEN)] or [0]))


def validation_context(bsdf) -> mi.BSDFContext:
    """A ``BSDFContext`` that enables only the smooth components.

    That is ``kt_transparent``'s reflection without its straight-through
    part, ``plastic``'s diffuse base without its mirror coat; a BSDF without
    delta or null components gets the default context.
    """
    ctx = mi.BSDFContext()
    if any(int(bsdf.flags(i)) & int(UNSEEN) for i in range(bsdf.component_count())):
        ctx.type_mask = validated_flags(bsdf)
    return ctx


def has_transmission(bsdf) -> bool:
    """True when a validated component transmits (the albedo then spans the sphere)."""
    return bool(validated_flags(bsdf) & int(mi.BSDFFlags.Transmission))


def incident(theta_deg: float) -> np.ndarray:
    """The incident direction ``wi`` at polar angle ``theta_deg`` in the xz plane, (3,) float32."""
    t = math.radians(theta_deg)
    return np.array([math.sin(t), 0.0, math.cos(t)], np.float32)


def random_directions(rng: np.random.Generator, count: int, *, upper: bool = False) -> np.ndarray:
    """Uniform directions on the sphere (or the upper hemisphere), ``(count, 3)`` float32."""
    v = rng.normal(size=(count, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    if upper:
        v[:, 2] = np.abs(v[:, 2])
    return v.astype(np.float32)


def _interaction(wi: np.ndarray):
    if not is_jit():
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*map(float, wi))
        return si
    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = mi.Vector3f(wi[:, 0], wi[:, 1], wi[:, 2])
    return si


def _vector(w: np.ndarray):
    return mi.Vector3f(w[:, 0], w[:, 1], w[:, 2])


def _spectrum(value, count: int) -> np.ndarray:
    return np.asarray(value, np.float64).T.reshape(count, -1)


def eval_pdf(bsdf, wi: np.ndarray, wo: np.ndarray, ctx=None, *, method: str = "eval_pdf"):
    """BSDF values at direction pairs ``(N, 3)``.

    Parameters
    ----------
    bsdf : mitsuba.BSDF
    wi, wo : numpy.ndarray
        ``(N, 3)`` directions.
    ctx : mitsuba.BSDFContext, optional
    method : {"eval_pdf", "separate"}
        ``"eval_pdf"`` calls ``bsdf.eval_pdf``; ``"separate"`` calls
        ``bsdf.eval`` and ``bsdf.pdf``.

    Returns
    -------
    value : numpy.ndarray
        ``(N, channels)`` f·cos θo, float64.
    pdf : numpy.ndarray
        ``(N,)`` solid-angle density, float64.
    """
    ctx = ctx or mi.BSDFContext()
    wi = np.asarray(wi, np.float32)
    wo = np.asarray(wo, np.float32)
    if not is_jit():
        values, pdfs = [], []
        for a, b in zip(wi, wo):
            si, w = _interaction(a), mi.Vector3f(*map(float, b))
            if method == "eval_pdf":
                v, p = bsdf.eval_pdf(ctx, si, w)
            else:
                v, p = bsdf.eval(ctx, si, w), bsdf.pdf(ctx, si, w)
            values.append(list(v))
            pdfs.append(float(p))
        return np.asarray(values, np.float64).reshape(len(wi), -1), np.asarray(pdfs, np.float64)
    si, w = _interaction(wi), _vector(wo)
    if method == "eval_pdf":
        v, p = bsdf.eval_pdf(ctx, si, w)
    else:
        v, p = bsdf.eval(ctx, si, w), bsdf.pdf(ctx, si, w)
    return _spectrum(v, len(wi)), np.broadcast_to(np.asarray(p, np.float64), (len(wi),)).copy()


def sample(bsdf, wi: np.ndarray, s1: np.ndarray, s2: np.ndarray, ctx=None):
    """``bsdf.sample`` at ``(N, 3)`` incident directions and uniform variates.

    Returns
    -------
    wo : numpy.ndarray
        ``(N, 3)`` sampled directions.
    weight : numpy.ndarray
        ``(N, channels)`` f·cos θo / pdf as ``sample`` returns it.
    pdf : numpy.ndarray
        ``(N,)`` the density ``sample`` reports (``bs.pdf``).
    """
    ctx = ctx or mi.BSDFContext()
    wi = np.asarray(wi, np.float32)
    if not is_jit():
        wos, weights, pdfs = [], [], []
        for a, u, uv in zip(wi, s1, s2):
            bs, w = bsdf.sample(ctx, _interaction(a), float(u), mi.Point2f(float(uv[0]), float(uv[1])))
            wos.append(list(bs.wo))
            weights.append(list(w))
            pdfs.append(float(bs.pdf))
        return (np.asarray(wos, np.float64).reshape(-1, 3), np.asarray(weights, np.float64).reshape(len(wi), -1),
                np.asarray(pdfs, np.float64))
    bs, w = bsdf.sample(ctx, _interaction(wi), mi.Float(s1), mi.Point2f(s2[:, 0], s2[:, 1]))
    wo = np.asarray(bs.wo, np.float64).T.reshape(len(wi), 3)
    return wo, _spectrum(w, len(wi)), np.broadcast_to(np.asarray(bs.pdf, np.float64), (len(wi),)).copy()


def uniform_variates(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
    """``(s1 (N,), s2 (N, 2))`` float32 variates in [0, 1) for :func:`sample`."""
    return rng.random(count).astype(np.float32), rng.random((count, 2)).astype(np.float32)


def vec(v, digits: int = 3) -> str:
    """A short rendering of a direction or an RGB value for messages: ``[0.624, -0.781, 0]``."""
    return "[" + ", ".join(f"{x:.{digits}g}" if abs(x) < 1e-3 and x != 0 else f"{round(float(x), digits):g}"
                           for x in np.asarray(v, np.float64).ravel()) + "]"
