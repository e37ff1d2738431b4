"""The transparency and translucency scenes and the medium presets.

test01 manifests and XML load, test02 glass: the refraction shift inside
the silhouettes, test03 kt matched to the dielectric, test04 medium presets
(cited values, units, errors), test05 translucency scenes hold the presets,
test06 translucency: light leaves the front of a backlit slab.
"""

from __future__ import annotations

import json
import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest
from scipy import ndimage

from pbrmodels.scenes import media
from pbrmodels.scenes.library import DATA_SCENES, load_manifest

GLASS = ["glass_dielectric", "glass_thin", "glass_kt"]
TRANSLUCENCY = ["translucency_marble", "translucency_skimmilk", "translucency_ketchup", "translucency_skin1",
                "translucency_marble_diffuse", "translucency_marble_kt"]
MEDIA_SCENES = {"translucency_marble": "marble", "translucency_skimmilk": "skimmilk",
                "translucency_ketchup": "ketchup", "translucency_skin1": "skin1"}


def load(name: str, **params) -> mi.Scene:
    return mi.load_file(str(DATA_SCENES / f"{name}.xml"), **{k: str(v) for k, v in params.items()})


def object_mask(scene: mi.Scene, ids: set[str]) -> np.ndarray:
    """(H, W) True where the camera ray through the pixel centre first hits a shape in ``ids``."""
    sensor = scene.sensors()[0]
    w, h = sensor.film().crop_size()
    y, x = np.mgrid[0:h, 0:w]
    pos = mi.Point2f(((x + 0.5) / w).ravel().astype(np.float32), ((y + 0.5) / h).ravel().astype(np.float32))
    ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
    si = scene.ray_intersect(ray)
    hit = dr.zeros(mi.Bool, w * h)
    for shape in scene.shapes():
        if shape.id() in ids:
            hit |= si.shape == mi.ShapePtr(shape)
    return np.asarray(hit).reshape(h, w)


# ---------------------------------------------------------------- test01: manifests and XML

def test01_manifests_name_the_scenes():
    glass = load_manifest(DATA_SCENES / "glass.json")
    translucency = load_manifest(DATA_SCENES / "translucency.json")
    assert sorted(r.scene.stem for r in glass.renders) == sorted(GLASS)
    assert sorted(r.scene.stem for r in translucency.renders) == sorted(TRANSLUCENCY)
    for manifest in (glass, translucency):
        labels = {r.label for r in manifest.renders}
        assert all(c.a in labels and c.b in labels for c in manifest.compare)
        assert manifest.spp["preview"] <= 16  # volpath is expensive: previews stay cheap
    # the reference of every glass comparison against refraction is the dielectric
    assert ("kt", "dielectric") in {(c.a, c.b) for c in glass.compare}
    assert ("marble_diffuse", "marble") in {(c.a, c.b) for c in translucency.compare}
    assert ("marble_kt", "marble") in {(c.a, c.b) for c in translucency.compare}


@pytest.mark.parametrize("name", GLASS + TRANSLUCENCY)
def test01_scene_loads(llvm, name):
    scene = load(name, resx=8, resy=5, spp=1)
    ids = {s.id() for s in scene.shapes()}
    assert ({"ball", "slab"} if name.startswith("glass") else {"sphere", "slab"}) <= ids
    assert list(scene.sensors()[0].film().crop_size()) == [8, 5]


# ---------------------------------------------------------------- test02: glass

@pytest.fixture(scope="module")
def glass_renders():
    from conftest import use_variant

    use_variant("llvm_ad_rgb")
    images = {}
    for name in GLASS:
        scene = load(name, resx=64, resy=40, spp=16, max_depth=8)
        images[name] = np.asarray(mi.render(scene, seed=1), np.float64)
    objects = object_mask(scene, {"ball", "slab"})
    slab = object_mask(scene, {"slab"})
    return images, objects, slab


def test02_dielectric_differs_from_kt_inside_the_silhouettes_only(glass_renders):
    images, objects, _ = glass_renders
    inside = ndimage.binary_erosion(objects, iterations=2)  # away from the filter's blur at the edges
    outside = ~ndimage.binary_dilation(objects, iterations=2)
    outside[14:] = False  # the wall above the objects: no shadows, no caustics there
    assert inside.sum() > 150 and outside.sum() > 300
    diff = np.abs(images["glass_dielectric"] - images["glass_kt"])
    assert diff[inside].mean() > 5 * diff[outside].mean(), (diff[inside].mean(), diff[outside].mean())
    # outside they agree: the kt surfaces are where they should be, the rest is the same scene
    mean_out = images["glass_dielectric"][outside].mean()
    signed = (images["glass_dielectric"] - images["glass_kt"])[outside].mean()
    assert abs(signed) < 0.01 * mean_out
    assert diff[outside].mean() < 0.05 * mean_out


def test02_thin_surface_keeps_the_background_in_place(glass_renders):
    """Seen through the thick slab, the thin surface (no shift) shows the
    checks where kt does; the dielectric shifts them sideways."""
    images, _, slab = glass_renders
    slab = ndimage.binary_erosion(slab, iterations=2)
    shifted = np.abs(images["glass_dielectric"] - images["glass_kt"])[slab].mean()
    in_place = np.abs(images["glass_thin"] - images["glass_kt"])[slab].mean()
    assert in_place < 0.5 * shifted, (in_place, shifted)


# ---------------------------------------------------------------- test03: kt matched to the dielectric

def test03_kt_is_the_dielectric_normal_incidence_transmittance(llvm):
    dielectric = load("glass_dielectric", resx=8, resy=5)
    kt_scene = load("glass_kt", resx=8, resy=5)
    thin = load("glass_thin", resx=8, resy=5)
    ball = lambda scene: next(s for s in scene.shapes() if s.id() == "ball").bsdf()  # noqa: E731
    eta = float(np.asarray(mi.traverse(ball(dielectric))["eta"]).reshape(-1)[0])
    assert eta == pytest.approx(1.5)
    assert float(np.asarray(mi.traverse(ball(thin))["eta"]).reshape(-1)[0]) == pytest.approx(eta)
    F0 = float(mi.fresnel(mi.Float(1.0), mi.Float(eta))[0][0])
    kt = np.asarray(mi.traverse(ball(kt_scene))["kt.value"]).reshape(-1)
    np.testing.assert_allclose(kt, 1.0 - F0, atol=1e-6)
    # through the sphere, two surfaces: kt² against the dielectric's (1 − F0)²
    si = dr.zeros(mi.SurfaceInteraction3f, 1)
    si.wi = mi.Vector3f(0, 0, 1)
    t = np.asarray(ball(kt_scene).eval_null_transmission(si)).reshape(-1)
    np.testing.assert_allclose(t**2, (1 - F0) ** 2, rtol=1e-6)


# ---------------------------------------------------------------- test04: medium presets

# Jensen, Marschner, Levoy, Hanrahan 2001, table of measured parameters (mm⁻¹, R G B)
CITED = {
    "marble": ([2.19, 2.62, 3.00], [0.0021, 0.0041, 0.0071], 1.5),
    "skimmilk": ([0.70, 1.22, 1.90], [0.0014, 0.0025, 0.0142], 1.3),
    "ketchup": ([0.18, 0.07, 0.03], [0.061, 0.97, 1.45], 1.3),
    "skin1": ([0.74, 0.88, 1.01], [0.032, 0.17, 0.48], 1.3),
}


def test04_presets_load_with_cited_values():
    assert set(CITED) <= set(media.medium_names())
    assert len(media.medium_names()) >= 3
    for name, (s, a, eta) in CITED.items():
        preset = media.load_medium(name)
        np.testing.assert_allclose(preset.sigma_s_prime, s)
        np.testing.assert_allclose(preset.sigma_a, a)
        assert preset.eta == eta
    for name in media.medium_names():
        doc = json.loads((media.MEDIA_DIR / f"{name}.json").read_text())
        assert doc["sigma_s_prime"]["unit"] == doc["sigma_a"]["unit"] == "mm^-1"
        assert "Jensen" in doc["source"] and "2001" in doc["source"] and "Subsurface" in doc["source"]


@pytest.mark.parametrize("name", media.medium_names())
def test04_dipole_reproduces_the_tables_diffuse_reflectance(name):
    """An independent check of the copied numbers: the dipole's total
    diffuse reflectance from σs′, σa and η gives the table's Rd column
    (printed to two decimals) within 0.01."""
    p = media.load_medium(name)
    Rd = media.dipole_diffuse_reflectance(p.sigma_s_prime, p.sigma_a, p.eta)
    np.testing.assert_allclose(Rd, p.diffuse_reflectance, atol=0.01)


def test04_unit_conversion(llvm):
    marble = media.load_medium("marble")
    for unit_mm in (1.0, 10.0, 0.25):
        d = media.homogeneous("marble", scene_unit_mm=unit_mm)
        per_unit = np.asarray(d["sigma_t"]["value"]) * d["scale"]
        np.testing.assert_allclose(per_unit, np.asarray(marble.sigma_t) * unit_mm, rtol=1e-12)
        assert max(d["sigma_t"]["value"]) == 1.0  # a valid RGB reflectance in RGB variants
        medium = mi.load_dict(d)  # Mitsuba accepts it
        assert isinstance(medium, mi.Medium)
    # the mean free path in scene units: 1/σt′ mm = 0.33 mm for marble's blue, 0.033 cm
    assert 1 / (np.asarray(media.homogeneous("marble", 10.0)["sigma_t"]["value"])
                * media.homogeneous("marble", 10.0)["scale"])[2] == pytest.approx(1 / 30.071)


@pytest.mark.parametrize("call,message", [
    (lambda: media.load_medium("mayonnaise"), r"medium preset 'mayonnaise' is unknown; the allowed presets.*marble"),
    (lambda: media.homogeneous("marble", 0.0), r"'scene_unit_mm' = 0\.0 is outside the allowed range \(0, ∞\)"),
    (lambda: media.homogeneous("marble", -2.0), r"'scene_unit_mm' = -2\.0"),
    (lambda: media.homogeneous("marble", math.nan), r"'scene_unit_mm' = nan"),
    (lambda: media.diffusion_transmittance("marble", -1.0), r"'thickness_mm' = -1\.0.*\[0, ∞\)"),
])
def test04_bad_input_names_the_parameter(call, message):
    with pytest.raises(media.MediumError, match=message):
        call()


# ---------------------------------------------------------------- test05: the translucency scenes hold the presets

def _shape(scene, shape_id):
    return next(s for s in scene.shapes() if s.id() == shape_id)


@pytest.mark.parametrize("name", sorted(MEDIA_SCENES))
def test05_translucency_scene_uses_the_preset(llvm, name):
    preset = media.load_medium(MEDIA_SCENES[name])
    expected = media.homogeneous(MEDIA_SCENES[name], scene_unit_mm=1.0)  # one scene unit = 1 mm
    scene = load(name, resx=8, resy=5)
    for shape_id in ("sphere", "slab"):
        shape = _shape(scene, shape_id)
        params = mi.traverse(shape.interior_medium())
        scale = float(np.asarray(params["scale"]).reshape(-1)[0])
        sigma_t = np.asarray(params["sigma_t.value.value"]).reshape(-1) * scale
        albedo = np.asarray(params["albedo.value.value"]).reshape(-1)
        np.testing.assert_allclose(sigma_t, np.asarray(expected["sigma_t"]["value"]) * expected["scale"], rtol=1e-5)
        np.testing.assert_allclose(albedo, expected["albedo"]["value"], rtol=1e-5)
        eta = float(np.asarray(mi.traverse(shape.bsdf())["eta"]).reshape(-1)[0])
        assert eta == pytest.approx(preset.eta, rel=1e-6)


def test05_opaque_and_kt_stand_ins_use_marbles_figures(llvm):
    marble = media.load_medium("marble")
    diffuse = mi.traverse(_shape(load("translucency_marble_diffuse", resx=8, resy=5), "slab").bsdf())
    np.testing.assert_allclose(np.asarray(diffuse["reflectance.value"]).reshape(-1), marble.diffuse_reflectance,
                               rtol=1e-6)
    kt = mi.traverse(_shape(load("translucency_marble_kt", resx=8, resy=5), "slab").bsdf())
    np.testing.assert_allclose(np.asarray(kt["kt.value"]).reshape(-1), media.diffusion_transmittance("marble", 2.0),
                               rtol=1e-5)
    np.testing.assert_allclose(np.asarray(kt["kd.value"]).reshape(-1), marble.diffuse_reflectance, rtol=1e-6)


# ---------------------------------------------------------------- test06: translucency renders

def test06_backlit_slab_glows_only_when_translucent(llvm):
    """Light from the light box behind enters the back of the slab and leaves
    through its front in the medium, not on the opaque Lambertian surface of
    the same total reflectance; ketchup's front is red."""
    images = {}
    for name in ("translucency_marble", "translucency_marble_diffuse", "translucency_ketchup"):
        scene = load(name, resx=48, resy=30, spp=8)
        images[name] = np.asarray(mi.render(scene, seed=1), np.float64)
        assert np.all(np.isfinite(images[name]))
    slab = ndimage.binary_erosion(object_mask(scene, {"slab"}), iterations=1)
    assert slab.sum() > 40
    front = {name: image[slab].mean(0) for name, image in images.items()}
    assert np.all(front["translucency_marble"] > 2.0 * front["translucency_marble_diffuse"]), front
    red, green, blue = front["translucency_ketchup"]
    assert red > 4 * green and red > 4 * blue, front["translucency_ketchup"]
