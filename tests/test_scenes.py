"""The scene library: manifests, the built-in scenes, reproducibility and
the physical claims the scenes demonstrate.

test01 every manifest is valid and everything it names loads, test02 bad
manifests, test03 cross-manifest references, test04 every built-in scene
renders, test05 identical pixels per seed and variant (one pass and
several), test06 the multiple-lights emitters, test07 the white-out claim
(albedo-1 Lambertian under a uniform sky: radiance L everywhere, to 1%)
with Mitsuba's diffuse and our phong, test08 colour bleeding and the
caustic in the Cornell box.
"""

from __future__ import annotations

import io
import json

import mitsuba as mi
import numpy as np
import pytest

from pbrmodels.base.errors import UserError
from pbrmodels.rendering.render import load_scene, render_scene
from pbrmodels.report import check_manifests
from pbrmodels.scenes.library import DATA_SCENES, discover, find_manifest, load_manifest, resolve

OURS = ["cornell_box", "multiple_lights", "whiteout", "whiteout_lamp"]


def tiny(name, **extra):
    return load_scene(DATA_SCENES / f"{name}.xml", {"resx": 16, "resy": 12, **extra})


# ---------------------------------------------------------------- test01: the library is valid

def test01_every_manifest_is_valid_and_loads(llvm):
    manifests = discover()
    assert set(OURS) <= set(manifests)
    for name in OURS:
        m = manifests[name]
        assert m.title and len(m.description) > 80 and m.renders
        assert m.spp["preview"] <= m.spp["final"]
    orders = [m.order for m in manifests.values()]
    assert orders == sorted(orders)
    sizes = check_manifests(list(manifests.values()), manifests, "preview")
    assert sizes[("cornell_box", "gi")] == (256, 256)


# ---------------------------------------------------------------- test02: bad manifests

GOOD = {"title": "T", "description": "D", "scene": str(DATA_SCENES / "cornell_box.xml"),
        "spp": {"preview": 1, "final": 2}, "renders": [{"label": "a", "integrator": {"type": "path"}}]}


@pytest.mark.parametrize("change, match", [
    ({"titel": "x"}, r"unknown key titel"),
    ({"title": ""}, r"'title' must be a non-empty string"),
    ({"spp": {"preview": 0, "final": 2}}, r"spp.preview must be a positive integer"),
    ({"spp": {"preview": 4}}, r"needs a 'final' sample count"),
    ({"renders": []}, r"'renders' must be a non-empty list"),
    ({"renders": [{"label": "a b", "integrator": {"type": "path"}}]}, r"label must be letters"),
    ({"renders": [{"label": "a", "integrator": {"type": "path"}}] * 2}, r"'a' is used twice"),
    ({"renders": [{"label": "a", "integrator": "path"}]}, r"integrator must be a load_dict dictionary"),
    ({"compare": [["a", "zz"]]}, r"names 'zz', which is not a render label"),
    ({"scene": "missing.xml"}, r"does not exist"),
    ({"parameters": {"preview": {"resx": [1]}}}, r"parameters.preview must map"),
])
def test02_bad_manifest(tmp_path, change, match):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({**GOOD, **change}))
    with pytest.raises(UserError, match=match) as info:
        load_manifest(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test02_not_json_and_missing(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{ not json")
    with pytest.raises(UserError, match="is not valid JSON"):
        load_manifest(path)
    with pytest.raises(UserError, match="no such scene manifest"):
        load_manifest(tmp_path / "nothing.json")
    with pytest.raises(UserError, match="built-in scenes: .*cornell_box"):
        find_manifest("no_such_scene")


def test02_comments_are_allowed(tmp_path):
    path = tmp_path / "ok.json"
    path.write_text(json.dumps({**GOOD, "_comment": "ignored"}))
    m = load_manifest(path)
    assert m.name == "ok" and m.render("a").integrator == {"type": "path"}
    with pytest.raises(UserError, match="has no render 'b'; it has: a"):
        m.render("b")


# ---------------------------------------------------------------- test03: references

def test03_cross_manifest_reference(tmp_path):
    manifests = discover()
    m, r = resolve("whiteout/overcast", manifests["whiteout_lamp"], manifests)
    assert (m.name, r.label) == ("whiteout", "overcast")
    with pytest.raises(UserError, match="no manifest 'nope'"):
        resolve("nope/x", manifests["whiteout_lamp"], manifests)


# ---------------------------------------------------------------- test04: every built-in scene renders

@pytest.mark.parametrize("name", OURS)
def test04_scene_renders(llvm, name):
    image, meta = render_scene(tiny(name), spp=2, integrator={"type": "path", "max_depth": 3})
    assert image.shape == (12, 16, 3) and meta["resolution"] == [16, 12]
    assert np.all(np.isfinite(image)) and np.all(image >= 0) and image.mean() > 0.01


# ---------------------------------------------------------------- test05: identical pixels

def test05_same_seed_same_pixels(variant, monkeypatch):
    scalar = mi.variant().startswith("scalar")
    scene = tiny("cornell_box") if not scalar else load_scene(DATA_SCENES / "cornell_box.xml", {"resx": 6, "resy": 6})
    spp = 2 if scalar else 8
    a, _ = render_scene(scene, spp=spp, seed=5)
    b, _ = render_scene(scene, spp=spp, seed=5)
    c, _ = render_scene(scene, spp=spp, seed=6)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    # Split into passes (progress shown): still reproducible, and a different estimate than one pass.
    monkeypatch.setattr("pbrmodels.rendering.render.PASS_SAMPLES", 64)
    d, meta_d = render_scene(scene, spp=spp, seed=5, progress=io.StringIO())
    e, _ = render_scene(scene, spp=spp, seed=5, progress=io.StringIO())
    assert meta_d["passes"] > 1 and np.array_equal(d, e) and not np.array_equal(a, d)


# ---------------------------------------------------------------- test06: the multiple lights

def test06_multiple_lights_red_spot_green_point_blue_directional(llvm):
    scene = tiny("multiple_lights")
    emitters = {e.id(): e for e in scene.emitters()}
    assert set(emitters) == {"red_spot", "green_point", "blue_directional"}
    kinds = {k: e.class_name() for k, e in emitters.items()}
    assert kinds == {"red_spot": "SpotLight", "green_point": "PointLight", "blue_directional": "DirectionalEmitter"}
    params = mi.traverse(scene)
    colours = {"red_spot": params["red_spot.intensity.value"], "green_point": params["green_point.intensity.value"],
               "blue_directional": params["blue_directional.irradiance.value"]}
    for name, channel in [("red_spot", 0), ("green_point", 1), ("blue_directional", 2)]:
        rgb = np.array(colours[name]).reshape(-1)
        assert np.argmax(rgb) == channel and rgb[channel] > 10 * np.delete(rgb, channel).max() / 2
    # no sky: only the three lights
    assert scene.environment() is None


# ---------------------------------------------------------------- test07: white-out

SKY = 0.7
WHITE_BSDFS = {
    "diffuse": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 1.0}},
    "phong": {"type": "phong", "kd": 1.0, "ks": 0.0},
}


def sky_world(shape: str, bsdf: dict, max_depth: int = -1) -> dict:
    """An albedo-1 sphere, or the white-out terrain continued by a ground
    plane (a closed world under the sky), under a uniform sky of radiance SKY."""
    T = mi.ScalarTransform4f
    scene = {"type": "scene", "integrator": {"type": "path", "max_depth": max_depth},
             "sky": {"type": "constant", "radiance": {"type": "rgb", "value": SKY}}}
    if shape == "sphere":
        origin, target, fov, res = [0, 0, 8], [0, 0, 0], 20, (12, 12)
        scene["sphere"] = {"type": "sphere", "radius": 1.0, "bsdf": bsdf}
    else:
        origin, target, fov, res = [0, 3.2, 10], [0, 0.6, 0], 45, (16, 12)
        scene["terrain"] = {"type": "ply", "filename": str(DATA_SCENES / "terrain.ply"), "bsdf": bsdf}
        scene["ground"] = {"type": "rectangle", "bsdf": bsdf,
                           "to_world": T().translate([0, -0.001, 0]).rotate([1, 0, 0], -90).scale(200)}
    scene["sensor"] = {"type": "perspective", "fov": fov, "to_world": T().look_at(origin=origin, target=target, up=[0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": res[0], "height": res[1], "rfilter": {"type": "box"}},
                       "sampler": {"type": "independent"}}
    return scene


@pytest.mark.parametrize("shape", ["sphere", "terrain"])
@pytest.mark.parametrize("material", sorted(WHITE_BSDFS))
def test07_white_out_radiance_is_the_sky_everywhere(llvm, shape, material):
    image, _ = render_scene(sky_world(shape, WHITE_BSDFS[material]), spp=16384)
    assert np.abs(image / SKY - 1.0).max() < 0.01


def test07_white_out_scene_file(llvm):
    image, _ = render_scene(tiny("whiteout"), spp=16384)
    assert np.abs(image - 1.0).max() < 0.01  # whiteout.xml: sky radiance 1, albedo 1


def test07_one_bounce_shows_the_shape(llvm):
    """The control: without interreflection the terrain's valleys are darker."""
    image, _ = render_scene(sky_world("terrain", WHITE_BSDFS["phong"], max_depth=2), spp=1024)
    assert image.min() / SKY < 0.9


# ---------------------------------------------------------------- test08: Cornell box

def test08_cornell_box_colour_bleeding_and_caustic(llvm):
    scene = load_scene(DATA_SCENES / "cornell_box.xml", {"resx": 32, "resy": 32})
    direct, _ = render_scene(scene, spp=64, integrator={"type": "path", "max_depth": 2})
    gi, _ = render_scene(scene, spp=256, integrator={"type": "path", "max_depth": -1})
    # The ceiling (rows 1-3, left and right of the lamp) gets almost no direct light.
    left, right = (slice(1, 4), slice(4, 10)), (slice(1, 4), slice(22, 28))
    assert direct[left].mean() < 0.2 * gi[left].mean()
    # Colour bleeding: the ceiling is redder near the red wall, greener near the green one.
    ratio = lambda px: px[..., 0].mean() / px[..., 1].mean()  # noqa: E731
    assert ratio(gi[left]) > 1.2 * ratio(gi[right])
    # Below the glass sphere (its shadow in direct light) the caustic is bright.
    caustic = (slice(28, 30), slice(20, 24))
    assert gi[caustic].mean() > 0.2 and gi[caustic].mean() > 5.0 * direct[caustic].mean()


# ---------------------------------------------------------------- test09: loads are reproducible across processes

NORMALS_PROBE = """
import hashlib, sys
import mitsuba as mi, numpy as np
import pbrmodels
pbrmodels.set_variant("llvm_ad_rgb")
from pbrmodels.rendering.render import load_scene
scene = load_scene(sys.argv[1])
normals = np.array(mi.traverse(scene)["grid.vertex_normals"])
image = np.array(mi.render(scene, spp=2, seed=1))
print(hashlib.sha256(normals.tobytes()).hexdigest(), hashlib.sha256(image.tobytes()).hexdigest())
"""


def test09_computed_vertex_normals_are_the_same_in_every_process(llvm, tmp_path):
    # Mitsuba sums a PLY's missing vertex normals with atomic additions on every thread: on this
    # 318 k-triangle mesh, 4 processes gave 4 different sets (measured). No one-thread pool (it
    # deadlocks on EXR files): load_scene re-sums them in a fixed order instead.
    import subprocess
    import sys

    from pbrmodels.scenes.normals import vertex_normals

    n = 400
    x, z = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    positions = np.stack([x, 0.2 * np.sin(5 * x) * np.cos(4 * z), z], axis=-1).reshape(-1, 3).astype(np.float32)
    i = np.arange(n * n).reshape(n, n)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    faces = faces[np.random.default_rng(0).permutation(len(faces))].astype(np.uint32)  # scattered writes
    mesh = mi.Mesh("grid", len(positions), len(faces), has_vertex_normals=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(positions.ravel())
    params["faces"] = mi.UInt32(faces.ravel())
    params.update()
    mesh.write_ply(str(tmp_path / "grid.ply"))
    (tmp_path / "grid.xml").write_text("""<scene version="3.0.0"><integrator type="direct"/>
        <sensor type="perspective"><transform name="to_world"><lookat origin="0,3,2" target="0,0,0" up="0,1,0"/>
        </transform><film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/>
        <rfilter type="box"/></film></sensor>
        <shape type="ply" id="grid"><string name="filename" value="grid.ply"/></shape>
        <emitter type="directional"><vector name="direction" x="1" y="-1" z="0.3"/></emitter></scene>""")
    runs = {subprocess.run([sys.executable, "-c", NORMALS_PROBE, str(tmp_path / "grid.xml")], capture_output=True,
                           text=True, timeout=300, check=True).stdout.split()[-2:][0] for _ in range(3)}
    assert len(runs) == 1  # one set of normals in three processes
    loaded = np.array(mi.traverse(load_scene(tmp_path / "grid.xml"))["grid.vertex_normals"])
    assert np.abs(loaded - vertex_normals(positions, faces.astype(np.int64), "angle").ravel()).max() < 1e-6
