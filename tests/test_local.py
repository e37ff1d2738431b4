"""The OpenGL local-illumination integrator ``local``: the lighting equation
term by term against NumPy, its relation to physically based direct
illumination, and the flat / Gouraud / Phong shading modes."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from pbrmodels.scenes.lowpoly import to_mitsuba_mesh, uv_sphere
from pbrmodels.scenes.normals import vertex_normals

EYE = np.array([0.3, 2.5, 4.0])

MATERIAL = {"kd": np.array([0.5, 0.3, 0.2]), "ks": np.array([0.3, 0.3, 0.4]), "n": 25.0,
            "ka": np.array([0.2, 0.1, 0.3]), "emission": np.array([0.01, 0.02, 0.0])}

#: the lights of the equation test: load_dict entries and their NumPy description
LIGHTS = {
    "warm": ({"type": "attenuated_point", "position": [-1.0, 2.0, 1.0], "intensity": [6.0, 5.0, 4.0],
              "a0": 0.5, "a1": 0.3, "a2": 0.2, "ambient": [0.3, 0.2, 0.1], "diffuse": [5.0, 5.0, 3.0],
              "specular": [2.0, 4.0, 6.0]},
             {"kind": "positional", "p": [-1.0, 2.0, 1.0], "a": (0.5, 0.3, 0.2), "Ia": [0.3, 0.2, 0.1],
              "Id": [5.0, 5.0, 3.0], "Is": [2.0, 4.0, 6.0]}),
    "spot": ({"type": "warn_spot", "position": [1.0, 2.5, 0.0], "target": [0.4, 0.0, 0.3], "exponent": 6.0,
              "cutoff_angle": 35.0, "intensity": [9.0, 3.0, 1.0], "a1": 0.5},
             {"kind": "spot", "p": [1.0, 2.5, 0.0], "axis": [-0.6, -2.5, 0.3], "s": 6.0, "cutoff": 35.0,
              "a": (0.0, 0.5, 1.0), "Ia": [0.0] * 3, "Id": [9.0, 3.0, 1.0], "Is": [9.0, 3.0, 1.0]}),
    "point": ({"type": "point", "position": [0.5, 1.5, 1.5], "intensity": {"type": "rgb", "value": [1.0, 2.0, 3.0]}},
              {"kind": "positional", "p": [0.5, 1.5, 1.5], "a": (0.0, 0.0, 1.0), "Ia": [0.0] * 3,
               "Id": [1.0, 2.0, 3.0], "Is": [1.0, 2.0, 3.0]}),
    "sun": ({"type": "directional", "direction": [0.3, -1.0, -0.2], "irradiance": {"type": "rgb", "value": [0.4, 0.5, 0.6]}},
            {"kind": "directional", "d": [0.3, -1.0, -0.2], "Id": [0.4, 0.5, 0.6], "Is": [0.4, 0.5, 0.6],
             "Ia": [0.0] * 3}),
}


# ---------------------------------------------------------------- the NumPy reference

def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def opengl_colour(x, n, view, lights, material=MATERIAL, ambient=0.2, specular="blinn", shadowed=None):
    """The OpenGL 2.1 lighting equation (§2.14.1) at points x (N, 3) with unit
    normals n and unit view vectors ``view``, float64."""
    c = material["emission"] + material["ka"] * ambient
    c = np.broadcast_to(c, x.shape).copy()
    for i, light in enumerate(lights):
        if light["kind"] == "directional":
            l = np.broadcast_to(-_unit(np.asarray(light["d"], float)), x.shape)
            factor = np.ones(len(x))
        else:
            to_light = np.asarray(light["p"]) - x
            dist = np.linalg.norm(to_light, axis=1)
            l = to_light / dist[:, None]
            a0, a1, a2 = light["a"]
            factor = 1.0 / (a0 + a1 * dist + a2 * dist ** 2)
            if light["kind"] == "spot":
                cos_a = np.sum(-l * _unit(np.asarray(light["axis"], float)), 1)
                inside = cos_a >= math.cos(math.radians(light["cutoff"]))
                factor = factor * np.where(inside, np.maximum(cos_a, 0.0) ** light["s"], 0.0)
        nl = np.sum(n * l, 1)
        if specular == "blinn":
            base = np.sum(n * _unit(l + view), 1)
        else:
            base = np.sum((2 * nl[:, None] * n - l) * view, 1)
        spec = np.where(nl > 0, np.maximum(base, 0.0) ** material["n"], 0.0)
        visible = np.ones(len(x)) if shadowed is None else 1.0 - shadowed[i]
        c += factor[:, None] * (material["ka"] * np.asarray(light["Ia"])
                                + visible[:, None] * (material["kd"] * np.asarray(light["Id"]) * np.maximum(nl, 0.0)[:, None]
                                                      + material["ks"] * np.asarray(light["Is"]) * spec[:, None]))
    return c


# ---------------------------------------------------------------- scenes and rays

def bsdf(**overrides):
    m = {**MATERIAL, **overrides}
    return {"type": "blinnphong", "kd": list(m["kd"]), "ks": list(m["ks"]), "n": m["n"], "ka": list(m["ka"]),
            "emission": list(m["emission"])}


def triangle_scene(vertices, normals, lights, material=None):
    """One triangle (or a mesh) with the test material and the named lights."""
    faces = np.arange(len(vertices)).reshape(-1, 3)
    mesh = to_mitsuba_mesh("tri", vertices, faces, normals, bsdf=mi.load_dict(material or bsdf()))
    return mi.load_dict({"type": "scene", "mesh": mesh, **{k: LIGHTS[k][0] for k in lights}})


TRIANGLE = np.array([[-1.5, 0.0, 1.5], [1.5, 0.2, 1.2], [0.0, -0.1, -1.5]])
TRIANGLE_NORMALS = _unit(np.array([[-0.3, 1.0, 0.2], [0.4, 1.0, 0.1], [0.0, 1.0, -0.5]]))


def points_in(vertices, count, rng):
    """Random points of the triangle and their barycentric coordinates."""
    b = rng.dirichlet([1.0, 1.0, 1.0], size=count) * 0.96 + 0.04 / 3
    return b @ vertices, b


def shade(integrator, scene, origins, targets):
    """``integrator.sample`` for rays from ``origins`` toward ``targets`` (N, 3) → (N, 3)."""
    if dr.is_jit_v(mi.Float):
        d = _unit(targets - origins)
        ray = mi.Ray3f(mi.Point3f(*origins.T.astype(np.float32)), mi.Vector3f(*d.T.astype(np.float32)))
        colour, _, _ = integrator.sample(scene, None, ray, None, True)
        return np.asarray(colour, np.float64).T
    out = []
    for o, t in zip(origins, targets):
        ray = mi.Ray3f(mi.Point3f(*map(float, o)), mi.Vector3f(*map(float, _unit(t - o))))
        out.append(np.asarray(integrator.sample(scene, None, ray, None, True)[0], np.float64))
    return np.array(out)


def local(**params):
    return mi.load_dict({"type": "local", **params})


# ---------------------------------------------------------------- creation and parameters

def test01_create(variant):
    integrator = local(shading="gouraud", specular="phong", ambient=[0.1, 0.2, 0.3], two_sided=True, scale=0.5)
    text = str(integrator)
    assert "shading=gouraud" in text and "specular=phong" in text and "scale=0.5" in text


@pytest.mark.parametrize("params, match", [
    ({"shading": "smooth"}, "'shading' = 'smooth' must be one of flat, gouraud, phong"),
    ({"specular": "cook"}, "'specular' = 'cook' must be one of blinn, phong"),
    ({"scale": 0.0}, r"'scale'.*\(0, ∞\)"),
    ({"scale": -1.0}, "'scale'"),
    ({"ambient": -0.5}, "'ambient'"),
    ({"ambient": [0.1, 0.2]}, "'ambient'"),
])
def test02_bad_parameters(variant, params, match):
    with pytest.raises(Exception, match=match):
        local(**params)


# ---------------------------------------------------------------- the lighting equation, term by term

@pytest.mark.parametrize("specular", ["blinn", "phong"])
def test03_equation_matches_the_specification(variant, specular):
    rng = np.random.default_rng(3)
    count = 4 if variant.startswith("scalar") else 2000
    scene = triangle_scene(TRIANGLE, TRIANGLE_NORMALS, LIGHTS)
    x, b = points_in(TRIANGLE, count, rng)
    n = _unit(b @ TRIANGLE_NORMALS)  # Phong shading: the interpolated, renormalized vertex normal
    got = shade(local(specular=specular, ambient=0.2), scene, np.broadcast_to(EYE, x.shape), x)
    expected = opengl_colour(x, n, _unit(EYE - x), [v[1] for v in LIGHTS.values()], specular=specular)
    assert np.ptp(expected[:, 0]) > 0.1  # the lights vary over the triangle
    np.testing.assert_allclose(got, expected, rtol=2e-4, atol=1e-5)


def test04_gouraud_interpolates_vertex_colours(variant):
    rng = np.random.default_rng(4)
    count = 4 if variant.startswith("scalar") else 1000
    lights = [v[1] for v in LIGHTS.values()]
    scene = triangle_scene(TRIANGLE, TRIANGLE_NORMALS, LIGHTS)
    x, b = points_in(TRIANGLE, count, rng)
    got = shade(local(shading="gouraud"), scene, np.broadcast_to(EYE, x.shape), x)
    at_vertices = opengl_colour(TRIANGLE, TRIANGLE_NORMALS, _unit(EYE - TRIANGLE), lights)
    np.testing.assert_allclose(got, b @ at_vertices, rtol=2e-4, atol=1e-5)


def test05_flat_is_the_equation_at_the_centroid(variant):
    rng = np.random.default_rng(5)
    count = 4 if variant.startswith("scalar") else 500
    lights = [v[1] for v in LIGHTS.values()]
    scene = triangle_scene(TRIANGLE, TRIANGLE_NORMALS, LIGHTS)
    x, _ = points_in(TRIANGLE, count, rng)
    got = shade(local(shading="flat"), scene, np.broadcast_to(EYE, x.shape), x)
    centroid = TRIANGLE.mean(0, keepdims=True)
    face = _unit(np.cross(TRIANGLE[1] - TRIANGLE[0], TRIANGLE[2] - TRIANGLE[0]))[None]
    expected = opengl_colour(centroid, face, _unit(EYE - centroid), lights)
    np.testing.assert_allclose(got, np.broadcast_to(expected, got.shape), rtol=2e-4, atol=1e-5)


def test06_two_sided_lighting(variant):
    """Seen from below and lit from below, a face is lit with its reversed
    normal with ``two_sided``; without it, with its front normal (dark here)."""
    material = {**MATERIAL, "ks": np.zeros(3), "emission": np.zeros(3)}
    matte = bsdf(ks=[0.0] * 3, emission=[0.0] * 3)
    mesh = triangle_scene(TRIANGLE, None, [], matte).shapes()[0]
    sun_below = {**LIGHTS["sun"][1], "d": [0.3, 1.0, -0.2]}
    scene = mi.load_dict({"type": "scene", "mesh": mesh, "sun": {**LIGHTS["sun"][0], "direction": sun_below["d"]}})
    below = np.array([0.0, -3.0, 0.5])
    x, _ = points_in(TRIANGLE, 4 if variant.startswith("scalar") else 50, np.random.default_rng(6))
    face = _unit(np.cross(TRIANGLE[1] - TRIANGLE[0], TRIANGLE[2] - TRIANGLE[0]))[None]
    for two_sided, normal in [(True, -face), (False, face)]:
        got = shade(local(two_sided=two_sided, ambient=0.0), scene, np.broadcast_to(below, x.shape), x)
        expected = opengl_colour(x, np.broadcast_to(normal, x.shape), _unit(below - x), [sun_below],
                                 material=material, ambient=0.0)
        np.testing.assert_allclose(got, expected, rtol=2e-4, atol=1e-6)
        assert (got.min() > 0.05) == two_sided
    # lit from above and seen from below without two_sided: the front is lit, as in OpenGL
    from_above = mi.load_dict({"type": "scene", "mesh": mesh, "sun": LIGHTS["sun"][0]})
    got = shade(local(ambient=0.0), from_above, np.broadcast_to(below, x.shape), x)
    assert got.min() > 0.05


# ---------------------------------------------------------------- against physically based direct illumination

def sphere_on_floor(light: dict, res: int, *, sphere_bsdf=None) -> dict:
    return {
        "type": "scene",
        "sensor": {"type": "perspective", "fov": 40.0,
                   "to_world": mi.ScalarTransform4f().look_at([0, 3, 6], [0, 0.5, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": res, "height": res},
                   # ldsampler: the camera rays do not depend on how many samples the
                   # integrator draws (the independent sampler's stream does in scalar variants)
                   "sampler": {"type": "ldsampler", "sample_count": 4}},
        "floor": {"type": "rectangle", "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90).scale(4),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.6, 0.5, 0.4]}}},
        "ball": {"type": "sphere", "radius": 0.7, "center": [0, 0.7, 0],
                 "bsdf": sphere_bsdf or {"type": "phong", "kd": [0.7, 0.3, 0.2], "ks": 0.0}},
        "light": light,
    }


def physical_light(name: str) -> dict:
    light = dict(PHYSICAL_LIGHTS[name])
    if name == "spot":  # Mitsuba's spot takes only to_world
        light["to_world"] = mi.ScalarTransform4f().look_at([1.0, 3.5, 1.5], [0, 0, 0], [0, 1, 0])
    return light


PHYSICAL_LIGHTS = {
    "attenuated_point": {"type": "attenuated_point", "position": [1.5, 3.0, 1.0], "intensity": [10.0, 8.0, 6.0]},
    "warn_spot": {"type": "warn_spot", "position": [1.0, 3.5, 1.5], "target": [0.0, 0.0, 0.0], "exponent": 5.0,
                  "cutoff_angle": 30.0, "intensity": [20.0, 20.0, 20.0], "z_max": 1.0},
    "point": {"type": "point", "position": [-1.5, 2.5, 1.0], "intensity": {"type": "rgb", "value": [8.0, 8.0, 8.0]}},
    "spot": {"type": "spot", "cutoff_angle": 30.0, "intensity": {"type": "rgb", "value": [20.0, 20.0, 20.0]}},
    "directional": {"type": "directional", "direction": [-0.4, -1.0, -0.3],
                    "irradiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}},
}


@pytest.mark.parametrize("light", list(PHYSICAL_LIGHTS))
def test07_local_is_pi_times_direct_for_diffuse_materials(variant, light):
    """kd·I·cos/d² (OpenGL) against (kd/π)·I·cos/d² (radiance): the ratio image is π."""
    res = 4 if variant.startswith("scalar") else 24
    scene = mi.load_dict(sphere_on_floor(physical_light(light), res))
    direct = np.array(mi.render(scene, integrator=mi.load_dict({"type": "direct"}), seed=7))
    ours = np.array(mi.render(scene, integrator=local(ambient=0.0, shadows=True), seed=7))
    lit = direct > 1e-4 * direct.max()
    assert lit.mean() > 0.1
    ratio = ours[lit] / direct[lit]
    np.testing.assert_allclose(ratio, math.pi, rtol=0.01)
    assert np.all(ours[~lit] <= 1e-3 * ours.max())
    if not variant.startswith("scalar"):
        assert np.abs(ratio / math.pi - 1.0).max() < 1e-4  # float rounding, in fact
        scaled = np.array(mi.render(scene, integrator=local(ambient=0.0, shadows=True, scale=1 / math.pi), seed=7))
        np.testing.assert_allclose(scaled, direct, rtol=1e-4, atol=1e-6)


def test08_shadows_are_optional(llvm):
    scene = mi.load_dict(sphere_on_floor(physical_light("attenuated_point"), 24))
    lit = np.array(mi.render(scene, integrator=local(ambient=0.0), seed=7))
    shadowed = np.array(mi.render(scene, integrator=local(ambient=0.0, shadows=True), seed=7))
    assert np.all(shadowed <= lit + 1e-6)
    assert (shadowed < 0.5 * lit).mean() > 0.02  # the sphere's shadow on the floor


# ---------------------------------------------------------------- shading modes

def test09_flat_quad_all_modes_agree(variant):
    """A flat quad under a directional light seen by the infinite viewer: one
    normal, one L, one V, so flat, Gouraud and Phong shading are the same."""
    quad = np.array([[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [-2, 0, -2], [2, 0, 2], [2, 0, -2]], float)  # +y faces
    normals = np.tile([0.0, 1.0, 0.0], (6, 1))
    scene = triangle_scene(quad, normals, ["sun"])
    scene = mi.load_dict({"type": "scene", "mesh": scene.shapes()[0], "sun": LIGHTS["sun"][0],
                          "sensor": {"type": "perspective", "fov": 50.0,
                                     "to_world": mi.ScalarTransform4f().look_at(list(EYE), [0, 0, 0], [0, 1, 0])}})
    x, _ = points_in(quad[:3], 4 if variant.startswith("scalar") else 300, np.random.default_rng(9))
    x2, _ = points_in(quad[3:], 4 if variant.startswith("scalar") else 300, np.random.default_rng(10))
    x = np.vstack([x, x2])
    out = {mode: shade(local(shading=mode, local_viewer=False), scene, np.broadcast_to(EYE, x.shape), x)
           for mode in ("flat", "gouraud", "phong")}
    assert out["phong"].min() > 0.05
    np.testing.assert_allclose(out["flat"], out["phong"], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(out["gouraud"], out["phong"], rtol=1e-5, atol=1e-7)
    # and the infinite viewer is the camera's backward axis
    view = np.broadcast_to(_unit(EYE), x.shape)
    expected = opengl_colour(x, np.broadcast_to([0.0, 1.0, 0.0], x.shape), view, [LIGHTS["sun"][1]])
    np.testing.assert_allclose(out["phong"], expected, rtol=2e-4, atol=1e-6)


def lowpoly_scene(rings, segments, light=None):
    v, f = uv_sphere(rings, segments)
    mesh = to_mitsuba_mesh("sphere", v, f, vertex_normals(v, f), bsdf=mi.load_dict(bsdf(n=12.0)))
    return mi.load_dict({
        "type": "scene", "sphere": mesh,
        "light": light or {"type": "attenuated_point", "position": [1.5, 1.5, 2.5], "intensity": [8.0] * 3},
        "sensor": {"type": "perspective", "fov": 30.0,
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, 5], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 48, "height": 48, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 1}},
    }), v, f


def test10_flat_is_constant_over_each_triangle(llvm):
    scene, v, f = lowpoly_scene(6, 8)
    rng = np.random.default_rng(10)
    eye = np.array([0.0, 0.0, 5.0])
    facing = np.sum(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]) * (eye - v[f].mean(1)), 1) > 0
    tris = np.repeat(np.nonzero(facing)[0], 12)
    b = rng.dirichlet([1.0, 1.0, 1.0], size=len(tris)) * 0.9 + 0.1 / 3
    x = np.einsum("nk,nkj->nj", b, v[f[tris]])
    flat = shade(local(shading="flat"), scene, np.broadcast_to(eye, x.shape), x)
    phong = shade(local(shading="phong"), scene, np.broadcast_to(eye, x.shape), x)
    spread = {name: max(np.ptp(img[tris == t], axis=0).max() for t in np.unique(tris))
              for name, img in (("flat", flat), ("phong", phong))}
    assert spread["flat"] < 1e-5 * flat.max()
    assert spread["phong"] > 0.01 * phong.max()  # per-pixel lighting does vary over a triangle
    per_triangle = np.array([flat[tris == t][0] for t in np.unique(tris)])
    assert np.ptp(per_triangle[:, 0]) > 0.1 * flat.max()  # and triangles differ from one another


def test11_gouraud_converges_to_phong_shading(llvm):
    errors = []
    for rings, segments in [(6, 8), (12, 16), (48, 64)]:
        scene, _, _ = lowpoly_scene(rings, segments)
        gouraud = np.array(mi.render(scene, integrator=local(shading="gouraud"), seed=1))
        phong = np.array(mi.render(scene, integrator=local(shading="phong"), seed=1))
        errors.append(np.abs(gouraud - phong).mean() / phong.mean())
    # the error falls as h² (×4 per halving of the triangles' size; measured 0.20, 0.061, 0.0041)
    assert errors[0] / errors[1] > 2.5 and errors[1] / errors[2] > 8.0
    assert errors[0] > 0.1 and errors[2] < 0.005


# ---------------------------------------------------------------- emitters seen directly, clamping

def test12_visible_emitters_and_clamp(llvm):
    scene = mi.load_dict({
        "type": "scene",
        "lamp": {"type": "rectangle", "to_world": mi.ScalarTransform4f().translate([0, 0, -1]),
                 "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [2.0, 3.0, 4.0]}}},
    })
    o = np.array([[0.0, 0.0, 2.0]])
    t = np.array([[0.1, 0.1, -1.0]])
    emission = [2.0, 3.0, 4.0]
    np.testing.assert_allclose(shade(local(), scene, o, t)[0], emission, rtol=1e-5)  # the lamp's radiance
    np.testing.assert_allclose(shade(local(hide_emitters=True), scene, o, t)[0], 0.0, atol=1e-7)
    bright = mi.load_dict({"type": "scene", "mesh": triangle_scene(TRIANGLE, TRIANGLE_NORMALS, []).shapes()[0],
                           "light": {"type": "attenuated_point", "position": [0, 1, 0], "intensity": [100.0] * 3}})
    x, _ = points_in(TRIANGLE, 20, np.random.default_rng(12))
    unclamped = shade(local(), bright, np.broadcast_to(EYE, x.shape), x)
    clamped = shade(local(clamp=True), bright, np.broadcast_to(EYE, x.shape), x)
    assert unclamped.max() > 1.5
    np.testing.assert_allclose(clamped, np.clip(unclamped, 0.0, 1.0), rtol=1e-6)
