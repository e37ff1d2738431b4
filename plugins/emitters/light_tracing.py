"""Light tracing the seeds' lights: what ``Emitter.sample_ray`` can honour
by itself, the first-hit factor that makes it exact for the rest, and the
one-line refusal where neither holds.

A light tracer (Mitsuba's ``ptracer``) starts every path with
``sample_ray``: a ray leaving the light and the power it carries. For a
physical point light that power does not depend on where the ray lands;
light transport applies the inverse-square law along the ray by itself.
Two terms of the seeds' lights do depend on it:

* the attenuation f(d) = 1 / (a0 + a1 d + a2 d²). Relative to the
  inverse-square law, a point at distance d receives the fraction
  g(d) = d² f(d) (:func:`~pbrmodels.plugins.emitters.attenuation.relative_attenuation`).
  With a0 = a1 = 0 it is the constant 1/a2, which ``sample_ray`` applies;
  otherwise it depends on d;
* Warn's flaps, which clip the light to a box. For a light inside its box,
  ending each ray where it leaves the box is exact (``sample_ray`` does
  so); a light outside its box must not light what a ray meets before it
  enters the box.

The light tracer intersects the very ray ``sample_ray`` returns, and every
light path through it starts at that ray's first hit. Multiplying the
ray's weight by g(t) · [first hit inside the flaps], t the distance to the
first hit (0 where the ray meets nothing), therefore makes light tracing
exact for every path: the first hit receives I · falloff · f(t), and all
light scattered on from there carries the same factor. Computing it needs
the scene, and ``sample_ray`` is not given one: :func:`lend_scene` lends a
scene to its lights for the duration of a render (the ``attenuated_ptracer``
integrator does so around Mitsuba's ``ptracer``).

A light that needs the first hit and has no scene refuses: pbrmodels'
renders check the scene before they start (:func:`scene_refusal`), and
``sample_ray`` itself raises :class:`LightTracingError` (:func:`refusal`)
when a plain ``mi.render`` reaches it. One limit of the latter: in JIT
variants Dr.Jit records a call to every emitter instance alive in the
process, not only to those of the scene being rendered, so while another
scene holds such a light, a plain ``mi.render`` of this scene with Mitsuba's
``ptracer`` refuses too (naming that light). Renders that lend their scene
(``attenuated_ptracer``, and every render of pbrmodels' own render path) are
not affected: the calls recorded for other scenes' lights are never
executed, and those lights then do not refuse.
"""

from __future__ import annotations

import contextlib
import threading

import drjit as dr
import mitsuba as mi

from pbrmodels.plugins.emitters import attenuation as att
from pbrmodels.plugins.params import ParameterError

#: The integrators that render the seeds' lights exactly whatever their terms: our light
#: tracer, Mitsuba's camera-side integrators (they evaluate the light at each shading point
#: through ``sample_direction``) and ``local`` (the OpenGL equation). ``aov``, ``moment`` and
#: ``stokes`` nest one of them. ``tests/test_integrators.py`` checks every entry.
EXACT_INTEGRATORS = ("attenuated_ptracer", "path", "volpath", "volpathmis", "prb", "prbvolpath", "direct",
                     "local")


class LightTracingError(ParameterError):
    """A light's term cannot be honoured by the light tracer asked to render it."""


# ---------------------------------------------------------------- what sample_ray cannot honour

def untraceable_terms(light) -> str:
    """The terms of ``light`` that ``sample_ray`` cannot apply without the
    scene, as the message names them (``"a0 = 0.5, a1 = 0.5"``, ``"flaps
    x_min = 1 that leave the light outside them"``), or ``""`` when it
    applies every term by itself."""
    terms = []
    if not att.is_inverse_square(light.m_a0, light.m_a1):
        terms.append(f"a0 = {light.m_a0:g}, a1 = {light.m_a1:g}")
    if light.m_flaps and not att.flaps_contain(list(light.m_position_scalar), light.m_flaps):
        flaps = ", ".join(f"{name} = {bound:g}" for name, bound in light.m_flaps.items())
        terms.append(f"flaps {flaps} that leave the light outside them")
    return " and ".join(terms)


def first_hit_factor(light, scene, ray, active=True):
    """g(t) · [ray(t) inside the flaps] at the first hit of ``ray`` in
    ``scene``, t its distance (``ray.d`` is a unit vector); 0 where the ray
    meets nothing within ``ray.maxt``."""
    pi = scene.ray_intersect_preliminary(ray, coherent=False, active=active)
    hit = active & pi.is_valid()
    t = dr.select(hit, pi.t, 1.0)
    factor = att.relative_attenuation(dr.square(t), light.m_a0, light.m_a1, light.m_a2)
    if light.m_flaps and not att.flaps_contain(list(light.m_position_scalar), light.m_flaps):
        factor = dr.select(att.inside_flaps(ray(t), light.m_flaps), factor, 0.0)
    return dr.select(hit, factor, 0.0)


def emitted_fraction(light, ray, active=True):
    """The factor ``sample_ray`` applies to the power of the unattenuated
    light for ``ray``: 1/a2 when it needs no scene; the first-hit factor
    when a scene is lent to it; otherwise :class:`LightTracingError`, unless
    this thread is rendering a lent scene in a JIT variant (the call is then
    one Dr.Jit records for an emitter of another scene, never executed)."""
    if not untraceable_terms(light):
        return 1.0 / light.m_a2
    scene = getattr(light, "m_lent_scene", None)
    if scene is not None:
        return first_hit_factor(light, scene, ray, active)
    if dr.is_jit_v(mi.Float) and getattr(_RENDERING, "lent", 0) > 0:
        return 0.0
    raise LightTracingError(refusal(light, "ptracer"))


# ---------------------------------------------------------------- lending the scene

#: per thread, how many lent scenes it is rendering (JIT variants trace in the rendering thread)
_RENDERING = threading.local()


def lights(scene) -> list:
    """The seeds' lights among ``scene``'s emitters (those with attenuation)."""
    return [e for e in scene.emitters() if hasattr(e, "m_a0") and hasattr(e, "m_flaps")]


@contextlib.contextmanager
def lend_scene(scene):
    """Within the block, ``scene``'s seeds' lights know their scene: their
    ``sample_ray`` applies the first-hit factor, and the lights of other
    scenes, which Dr.Jit records calls to as well, do not refuse. The lights
    let go of the scene at the end (a scene that holds lights that hold it
    would never be freed)."""
    held = lights(scene)
    before = [getattr(e, "m_lent_scene", None) for e in held]
    _RENDERING.lent = getattr(_RENDERING, "lent", 0) + 1
    try:
        for e in held:
            e.m_lent_scene = scene
        yield scene
    finally:
        for e, previous in zip(held, before):
            e.m_lent_scene = previous
        _RENDERING.lent -= 1


# ---------------------------------------------------------------- the refusal

def light_name(light) -> str:
    """``warn_spot 'lamp'`` (the plugin name and the scene's id of the light, when it has one)."""
    ident = light.id() if hasattr(light, "id") else ""
    return f"{light.name} {ident!r}" if ident else light.name


def refusal(light, integrator: str) -> str:
    """The one-line message: the light, its terms, the integrator, the integrators that work.

    Examples
    --------
    >>> class Lamp:
    ...     name, m_a0, m_a1, m_a2, m_flaps = "attenuated_point", 0.5, 0.5, 0.2, {}
    ...     def id(self): return "lamp"
    >>> print(refusal(Lamp(), "ptracer"))  # doctest: +NORMALIZE_WHITESPACE
    attenuated_point 'lamp': a0 = 0.5, a1 = 0.5 cannot be light traced by ptracer (Emitter.sample_ray does
    not know how far its ray goes); render with attenuated_ptracer (light tracing, exact), path, volpath,
    volpathmis, prb, prbvolpath, direct or local
    """
    exact = list(EXACT_INTEGRATORS)
    return (f"{light_name(light)}: {untraceable_terms(light)} cannot be light traced by {integrator} "
            f"(Emitter.sample_ray does not know how far its ray goes); render with {exact[0]} (light tracing, "
            f"exact), {', '.join(exact[1:-1])} or {exact[-1]}")


def is_light_tracer(integrator) -> bool:
    """Whether ``integrator`` starts its paths at the lights (a Mitsuba
    ``AdjointIntegrator``, such as ``ptracer``) without lending the scene."""
    return isinstance(integrator, mi.AdjointIntegrator) and not getattr(integrator, "lends_scene", False)


def integrator_name(integrator) -> str:
    """The plugin name of a light tracer for messages (``ptracer``), else its class name."""
    if getattr(integrator, "lends_scene", False):
        return "attenuated_ptracer"
    name = integrator.class_name()
    return {"ParticleTracerIntegrator": "ptracer"}.get(name, name)


def scene_refusal(scene, integrator) -> str | None:
    """The refusal for rendering ``scene`` with ``integrator`` (``None``:
    the scene's own), or ``None`` when every light can be rendered by it."""
    integrator = scene.integrator() if integrator is None else integrator
    if integrator is None or not is_light_tracer(integrator):
        return None
    for light in lights(scene):
        if untraceable_terms(light):
            return refusal(light, integrator_name(integrator))
    return None


#: Mitsuba's BSDF wrappers that evaluate their BSDF in a shading frame of their own.
SHADING_FRAME_WRAPPERS = {"NormalMap": "normalmap", "BumpMap": "bumpmap"}


def shading_frame_warning(scene, integrator) -> str | None:
    """One line when a light tracer (``ptracer``, ``attenuated_ptracer``) renders a scene
    with ``normalmap`` or ``bumpmap``: it applies the shading-normal adjoint with the
    frame of the surface it hit, not the wrapper's, so the image differs from ``path``
    (0.5–1.5 % in tile means with mild maps, for Mitsuba's own BSDFs as for ours; far
    more with strong ones; docs/topics/integrators.md). ``None`` otherwise."""
    integrator = scene.integrator() if integrator is None else integrator
    if integrator is None or not isinstance(integrator, mi.AdjointIntegrator):
        return None
    found = []
    for shape in scene.shapes():
        bsdf = shape.bsdf()
        text = str(bsdf) if bsdf is not None else ""
        found += [name for cls, name in SHADING_FRAME_WRAPPERS.items() if f"{cls}[" in text and name not in found]
    if not found:
        return None
    return (f"{integrator_name(integrator)} through {' and '.join(found)}: light tracing applies the shading-normal "
            f"adjoint in the surface's frame, not the wrapper's, so the image differs from path's (about 1 % with "
            f"mild maps, more with strong ones); render with path or volpath for the reference")
