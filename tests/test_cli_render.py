"""``pbrmodels render``: the material previews (no SCENE), a scene file or a
built-in scene to EXR + PNG with metadata and AOV layers, reproducibility,
progress, and bad input (one-line error, exit 2, nothing written)."""

from __future__ import annotations

import numpy as np
import pytest

from pbrmodels.shell import cli
from pbrmodels.images.exr import read_exr
from pbrmodels.scenes.library import DATA_SCENES, find_manifest

CORNELL = str(DATA_SCENES / "cornell_box.xml")


def run(capsys, *args):
    code = cli.main(["render", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test01_no_scene_renders_the_material_previews(tmp_path, capsys):
    code, out, _ = run(capsys, "--out", tmp_path / "p", "--spp", 1, "--resolution", 12, 8)
    assert code == 0 and "contact_sheet.png" in out
    names = {p.name for p in (tmp_path / "p").iterdir()}
    assert {"contact_sheet.png", "previews.json", "phong.exr", "phong.png", "roughconductor.exr"} <= names
    image, _, meta = read_exr(tmp_path / "p" / "phong.exr")
    assert image.shape == (8, 12, 3) and meta["scene"] == "material_preview" and meta["spp"] == 1


def test02_scene_file(tmp_path, capsys):
    out = tmp_path / "r" / "a.exr"
    code, text, _ = run(capsys, CORNELL, "--integrator", "ao", "--spp", 4, "-D", "resx=16", "-D", "resy=12",
                        "--out", out)
    assert code == 0 and "16×12, 4 spp" in text
    image, layers, meta = read_exr(out)
    assert image.shape == (12, 16, 3) and set(layers) == {"stderr"}  # the per-pixel standard error
    assert layers["stderr"].shape == (12, 16, 3) and meta["passes"] == 4 and meta["error"] > 0
    assert meta["integrator"] == "ao" and meta["spp"] == 4 and meta["seed"] == 0
    assert meta["variant"] == "llvm_ad_rgb" and "mitsuba" in meta["versions"] and meta["scene"].endswith(".xml")
    assert np.allclose(image[..., 0], image[..., 1]) and 0 <= image.min() and image.max() <= 1
    assert out.with_suffix(".png").is_file()


def test03_builtin_scene_label_and_aovs(tmp_path, capsys):
    out = tmp_path / "gi.exr"
    code, _, _ = run(capsys, "cornell_box", "--integrator", "gi", "--resolution", 16, 16, "--spp", 2, "--aovs",
                     "--out", out)
    assert code == 0
    image, layers, meta = read_exr(out)
    assert meta["render"] == "gi" and meta["integrator"] == find_manifest("cornell_box").render("gi").integrator
    assert set(layers) == {"albedo", "normal", "depth", "stderr"}
    assert layers["albedo"].shape == (16, 16, 3) and layers["depth"].shape == (16, 16, 1)
    normal, albedo, depth = layers["normal"], layers["albedo"], layers["depth"][..., 0]
    assert np.allclose(normal[8, 1], [1, 0, 0], atol=1e-3)   # red wall, facing +x
    assert np.allclose(normal[5, 8], [0, 0, 1], atol=1e-3)   # back wall
    assert np.allclose(normal[14, 8], [0, 1, 0], atol=1e-3)  # floor
    assert np.allclose(albedo[8, 1], [0.63, 0.065, 0.05], atol=1e-3)
    assert np.allclose(albedo[5, 8], [0.725, 0.71, 0.68], atol=1e-3)
    assert 4.8 < depth[5, 8] < 5.2  # camera at z = 3.9, back wall at z = -1
    assert np.all((albedo >= 0) & (albedo <= 1)) and np.all(depth >= 0)


def test04_same_seed_same_pixels(tmp_path, capsys):
    common = ["cornell_box", "--integrator", "direct", "--resolution", 16, 16, "--spp", 2]
    for name, seed in [("a", 3), ("b", 3), ("c", 4)]:
        assert run(capsys, *common, "--seed", seed, "--out", tmp_path / f"{name}.exr")[0] == 0
    a, b, c = (read_exr(tmp_path / f"{n}.exr")[0] for n in "abc")
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test05_integrator_as_json(tmp_path, capsys):
    code, _, _ = run(capsys, CORNELL, "--integrator", '{"type": "path", "max_depth": 2}', "--spp", 1,
                     "-D", "resx=8", "-D", "resy=8", "--out", tmp_path / "j.exr")
    assert code == 0 and read_exr(tmp_path / "j.exr")[2]["integrator"] == {"type": "path", "max_depth": 2}


def test06_progress_on_long_renders(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("pbrmodels.rendering.render.PASS_SAMPLES", 64)
    monkeypatch.setattr("pbrmodels.base.progress.ProgressBar.quiet_seconds", 0.0)
    code, _, err = run(capsys, CORNELL, "--integrator", "ao", "--spp", 4, "-D", "resx=8", "-D", "resy=8",
                       "--out", tmp_path / "p.exr")
    assert code == 0 and "pass 4/4" in err and "[####" in err
    assert read_exr(tmp_path / "p.exr")[2]["passes"] == 4


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


BAD = [
    (lambda t: ["nope.xml"], "no such scene file"),
    (lambda t: [_write(t, "bad.xml", "<scene version='3.0.0'><shape type='sphere'></scene>")], "Start-end tags mismatch"),
    (lambda t: [_write(t, "plug.xml", "<scene version='3.0.0'><shape type='spherex'/></scene>")],
     'Plugin "spherex" not found'),
    (lambda t: ["no_such_scene"], "no scene file or built-in scene 'no_such_scene'"),
    (lambda t: ["cornell_box", "--integrator", "nosuch"], "cannot create integrator 'nosuch'"),
    (lambda t: ["cornell_box", "--integrator", '{"type": "ao", "shading_samples": 0}'], "shading_samples"),
    (lambda t: ["cornell_box", "--integrator", "{not json"], "not valid JSON"),
    (lambda t: ["cornell_box", "--spp", "0"], "--spp must be a positive integer, got 0"),
    (lambda t: ["cornell_box", "--spp", "-3"], "--spp must be a positive integer, got -3"),
    (lambda t: ["cornell_box", "--variant", "cuda_nope"], "unknown variant 'cuda_nope'"),
    (lambda t: ["cornell_box", "-D", "resx"], "-D expects NAME=VALUE"),
    (lambda t: ["cornell_box", "-D", "nosuch=1"], "unused parameters"),
    (lambda t: ["cornell_box", "--out", t / "out" / "x.png"], "must name an .exr file"),
    (lambda t: ["cornell_box", "--out", _write(t, "file.txt", "") / "x.exr"], "cannot write to"),
    (lambda t: ["--integrator", "ao"], "--integrator needs a SCENE"),
]


@pytest.mark.parametrize("make_args, match", BAD)
def test07_bad_input_one_line_error_nothing_written(tmp_path, capsys, monkeypatch, make_args, match):
    monkeypatch.chdir(tmp_path)
    args = make_args(tmp_path)
    if "--out" not in map(str, args):
        args = [*args, "--out", tmp_path / "out" / "x.exr"]
    before = {p for p in tmp_path.rglob("*")}
    code, out, err = run(capsys, *args)
    assert code == 2, err
    assert err.count("\n") == 1 and match in err and "Traceback" not in err
    written = {p for p in tmp_path.rglob("*") if p.is_file()} - before
    assert written == set()


def test08_interrupted_render_leaves_nothing(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("pbrmodels.rendering.render.render_converged", interrupted)
    code, _, err = run(capsys, "cornell_box", "--out", tmp_path / "x.exr")
    assert code == 130 and "interrupted" in err
    assert [p for p in tmp_path.rglob("*") if p.is_file()] == []


# ---------------------------------------------------------------- test09: Mitsuba's aov integrator in the scene

AOV_SCENE = """<scene version="3.0.0">
    {integrator}
    <sensor type="perspective">
        <transform name="to_world"><lookat origin="0,1,5" target="0,0.5,0" up="0,1,0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/>
            <rfilter type="box"/></film>
    </sensor>
    <emitter type="constant"/>
    <shape type="sphere"><point name="center" x="0" y="0.5" z="0"/><float name="radius" value="0.8"/></shape>
</scene>
"""


@pytest.mark.parametrize("nested", ['<integrator type="path" name="img"/>', "<integrator type='direct'/>", ""])
def test09_scene_with_the_aov_integrator(tmp_path, capsys, nested, llvm):
    # The image is the nested integrator's R, G, B (without one, the first AOV); the AOVs are EXR layers.
    integrator = f'<integrator type="aov"><string name="aovs" value="dd.y:depth,nn:sh_normal"/>{nested}</integrator>'
    scene = _write(tmp_path, "aov.xml", AOV_SCENE.format(integrator=integrator))
    code, text, err = run(capsys, scene, "--out", tmp_path / "aov.exr")
    assert code == 0, err
    image, layers, meta = read_exr(tmp_path / "aov.exr")
    assert {"dd.y", "nn"} <= set(layers) and layers["nn"].shape == (12, 16, 3) and layers["dd.y"].shape == (12, 16, 1)
    assert meta["channels"][-4:] == ["dd.y.T", "nn.X", "nn.Y", "nn.Z"]
    depth = layers["dd.y"][..., 0]
    assert 3.5 < depth[6, 8] < 4.5 and depth[0, 0] == 0  # the sphere's front at about 4.2; the sky has none
    if nested:
        assert image.shape == (12, 16, 3) and meta["channels"][:3] == ["R", "G", "B"]
        assert 0.2 < image[0, 0].mean() < 1.5  # the constant sky of radiance 1 behind (to noise)
    else:
        assert image.shape == (12, 16, 1) and np.array_equal(image, layers["dd.y"])
    assert (tmp_path / "aov.png").is_file()


def test10_structured_sampler_says_how_its_passes_keep_the_pattern(tmp_path, capsys, llvm):
    scene = _write(tmp_path, "ld.xml", AOV_SCENE.format(integrator='<integrator type="direct"/>').replace(
        '<sampler type="independent">', '<sampler type="ldsampler">'))
    code, text, err = run(capsys, scene, "--spp", 8, "--out", tmp_path / "one.exr")
    assert code == 0, err
    assert "16 spp" in text and "ldsampler sampler: one pass of 16 spp" in text  # Mitsuba rounds 8 up to 16
    code, text, err = run(capsys, scene, "--target-error", "0.0001", "--max-spp", 64, "--out", tmp_path / "te.exr")
    assert code == 0, err
    meta = read_exr(tmp_path / "te.exr")[2]
    assert meta["pass_sizes"] == [4, 16, 16, 16] and meta["spp"] == 52 and meta["sampler"] == "ldsampler"
    assert ("ldsampler sampler: passes growing from 4 spp (4, 16, 16, 16), each a whole ldsampler pattern "
            "(a power of four)") in text
