"""Image-space fits by differentiable rendering (:mod:`pbrmodels.fits.image_space`
and ``pbrmodels fit --image-space / --reference-image``).

Small images and few steps throughout: a self-consistency fit on a 64×48
preview, the comparison with BRDF-space fits at 64×48, a CLI run on a 32×24
scene file, and bad input that must fail before anything renders.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pbrmodels.cli import main
from pbrmodels.errors import UserError
from pbrmodels.fits import image_space as isp

#: The rough copper of the comparison test.
COPPER = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.3, "material": "Cu"}

#: A scene file: the preview's geometry at 32×24 with a Blinn-Phong sphere of id "mat".
SCENE_XML = """<scene version="3.0.0">
    <integrator type="prb"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="32"/>
        <transform name="to_world"><lookat origin="0, 1.2, 6" target="0, 0.55, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm">
            <integer name="width" value="32"/><integer name="height" value="24"/>
            <string name="pixel_format" value="rgb"/><rfilter type="box"/>
        </film>
    </sensor>
    <bsdf type="blinnphong" id="mat">
        <rgb name="kd" value="0.2, 0.1, 0.05"/><rgb name="ks" value="0.6, 0.6, 0.6"/>
        <float name="n" value="{n}"/>
    </bsdf>
    <shape type="sphere"><point name="center" x="0" y="0.9" z="0"/><float name="radius" value="0.9"/>
        <ref id="mat"/></shape>
    <emitter type="point"><point name="position" x="-3" y="5" z="4"/><rgb name="intensity" value="60"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.05"/></emitter>
</scene>
"""


pytestmark = pytest.mark.usefixtures("isolated_fit_cache")


def run_cli(argv, capsys):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def write_scene(folder, n: float = 30.0):
    path = folder / "scene.xml"
    path.write_text(SCENE_XML.format(n=n))
    return path


# ---------------------------------------------------------------- the parts

class TestParts:
    def test01_domains_round_trip_and_bound(self):
        for name, domain in isp.DOMAINS.items():
            x = np.array([domain.low, 0.5 * (domain.low + domain.high), domain.high])
            np.testing.assert_allclose(domain.to_value(domain.to_y(x)), x, rtol=1e-9, err_msg=name)
            low, high = domain.y_bounds
            assert domain.to_value(np.array(low)) == pytest.approx(domain.low)
            assert domain.to_value(np.array(high)) == pytest.approx(domain.high)
        # m = 0 would be refused by the plugin: the start is moved inside
        assert isp.DOMAINS["m"].to_value(isp.DOMAINS["m"].to_y(np.array(0.0))) == pytest.approx(1e-3)

    def test02_seeds_differ_by_purpose_and_step(self):
        seeds = {isp.seed_of(0, purpose, step) for purpose in range(6) for step in range(50)}
        assert len(seeds) == 300 and 0 not in seeds
        assert isp.seed_of(7, 1, 3) == isp.seed_of(7, 1, 3) != isp.seed_of(8, 1, 3)

    def test03_fitted_parameters(self):
        assert isp.fitted_parameters("blinnphong", {"kd": 0, "ks": 0, "n": 1}) == ["kd", "ks", "n"]
        assert isp.fitted_parameters("torrance_sparrow", {"m": 0.2, "material": "Cu"}) == ["kd", "ks", "m"]
        assert isp.fitted_parameters("torrance_sparrow", {"m": 0.2, "F0": [0.9] * 3}) == ["kd", "m", "F0"]
        assert isp.fitted_parameters("torrance_sparrow", {"m": 0.2, "eta": 1.5})[-1] == "eta"
        assert isp.fitted_parameters("lambert", {"kd": [0.5] * 3}) == ["kd"]

    def test04_scene_file_material_replaced(self, llvm, tmp_path):
        path = write_scene(tmp_path)
        scene = isp.load_xml_scene(path, "mat", {"type": "torrance_sparrow", "kd": [0.1, 0.1, 0.1],
                                                 "ks": 0.8, "m": 0.25, "material": "Cu"})
        bsdf = isp.find_material(scene, "mat")
        assert type(bsdf).__name__ == "TorranceSparrow"
        assert isp.mi_params_of(bsdf, "torrance_sparrow")["m"] == pytest.approx(0.25)
        assert type(isp.find_material(isp.load_xml_scene(path, "mat"), "mat")).__name__ == "BlinnPhong"
        # a Mitsuba reference written into the file: strings, floats, nested rgb
        reference = isp.load_xml_scene(path, "mat", {"type": "roughplastic", "alpha": 0.1, "distribution": "ggx",
                                                     "diffuse_reflectance": {"type": "rgb", "value": [0.3, 0.1, 0.1]}})
        assert isp.find_material(reference, "mat").class_name() == "RoughPlastic"
        with pytest.raises(UserError, match="no material .bsdf. with id 'nope'"):
            isp.load_xml_scene(path, "nope", {"type": "diffuse"})

    def test05_loss_and_figures(self):
        target = np.full((4, 5, 3), 0.5, np.float32)
        image = target + 0.1
        assert isp.image_loss(image, target, "l2") == pytest.approx(0.01)
        assert isp.image_loss(image, target, "relmse") == pytest.approx(0.01 / 0.26)
        same = isp.figures(target, target, "l2")
        assert same["loss"] == 0.0 and same["delta_e_mean"] == 0.0
        assert isp.figures(image, target, "l2")["delta_e_mean"] > 1.0


# ---------------------------------------------------------------- the optimisation

@pytest.mark.parametrize("model,true,key,factor", [
    ("blinnphong", {"kd": [0.2, 0.1, 0.05], "ks": [0.6, 0.6, 0.6], "n": 80.0}, "n", 0.5),
    ("torrance_sparrow", {"kd": [0.1, 0.1, 0.1], "ks": [0.8, 0.8, 0.8], "m": 0.2, "material": "Cu"}, "m", 1.5),
], ids=["blinnphong-n", "torrance_sparrow-m"])
def test01_self_consistency(llvm, model, true, key, factor):
    """The model's own render as the target: from 50 % off, n and m come back within 5 %."""
    start = {**true, key: true[key] * factor}
    result = isp.fit_image_space(model, start, reference={"type": model, **true}, resolution=(64, 48),
                                 steps=40, spp=16, reference_spp=512, eval_spp=16, seed=1)
    record = result.record
    assert record["params"][key] == pytest.approx(true[key], rel=0.05), record["params"]
    assert record["fitted"] == isp.fitted_parameters(model, start)
    assert record["history"][0]["params"][key] == pytest.approx(start[key], rel=1e-6)
    assert len(record["history"]) == 40


@pytest.fixture(scope="module")
def copper_fits():
    """Blinn-Phong and Torrance–Sparrow: BRDF-space fits to rough copper,
    then image-space fits from them (64×48 preview, 30 steps)."""
    import pbrmodels
    from pbrmodels.fits import fit

    pbrmodels.set_variant("llvm_ad_rgb")
    out = {}
    for model in ("blinnphong", "torrance_sparrow"):
        brdf = fit(model, COPPER)
        out[model] = isp.fit_image_space(model, brdf["params"], reference=COPPER, resolution=(64, 48),
                                         steps=30, spp=16, reference_spp=256, eval_spp=256, seed=2)
    return out


@pytest.mark.parametrize("model", ["blinnphong", "torrance_sparrow"])
def test02_image_space_beats_brdf_space_on_copper(copper_fits, model):
    """At equal render settings (256 spp, fresh seeds for target and both
    fits), the image-space fit's mean ΔE2000 is strictly lower, and so is its loss."""
    evaluation = copper_fits[model].record["evaluation"]
    assert evaluation["image_space"]["delta_e_mean"] < evaluation["brdf_space"]["delta_e_mean"], evaluation
    assert evaluation["image_space"]["loss"] < evaluation["brdf_space"]["loss"], evaluation


def test03_record_and_plot(copper_fits, tmp_path):
    from pbrmodels.fits.plots import plot_image_space

    fitted = copper_fits["blinnphong"]
    record = json.loads(json.dumps(fitted.record))  # JSON-ready
    assert record["bsdf"]["type"] == "blinnphong" and "id" not in record["bsdf"]
    assert record["start_name"] == "brdf_space" and record["loss_function"] == "relmse"
    assert {"loss", "delta_e_mean", "delta_e_p95", "params"} <= set(record["history"][-1])
    assert record["seconds_per_step"] > 0 and record["resolution"] == [64, 48]
    assert fitted.images["delta_e_fit"].shape == (48, 64)
    plot_image_space(fitted, tmp_path / "fit.png")
    assert (tmp_path / "fit.png").stat().st_size > 10_000


# ---------------------------------------------------------------- the command

def test04_cli_fits_a_scene_material_to_an_image(llvm, tmp_path, capsys):
    """--reference-image --scene --material: a Blinn-Phong of n = 30 fitted to
    an image of n = 80 moves towards it; JSON and plot are written."""
    from pbrmodels.exr import write_exr

    (tmp_path / "truth").mkdir()
    truth = isp.load_xml_scene(write_scene(tmp_path / "truth", n=80.0), "mat")
    image = np.array(__import__("mitsuba").render(truth, spp=512, seed=9), np.float32)
    write_exr(tmp_path / "target.exr", image)
    out, plot = tmp_path / "fit.json", tmp_path / "fit.png"
    code, stdout, err = run_cli(["fit", "blinnphong", "--reference-image", str(tmp_path / "target.exr"),
                                 "--scene", str(write_scene(tmp_path)), "--material", "mat", "--steps", "15",
                                 "--out", str(out), "--plot", str(plot)], capsys)
    assert code == 0, err
    assert "blinnphong image space: n =" in stdout
    result = json.loads(out.read_text())
    fitted = result["image_space"]
    assert result["reference_image"].endswith("target.exr") and fitted["start_name"] == "scene"
    assert fitted["start"]["n"] == pytest.approx(30.0) and fitted["params"]["n"] > 40.0
    assert fitted["resolution"] == [32, 24] and fitted["integrator"] == "PRBIntegrator"
    assert plot.stat().st_size > 0


@pytest.mark.parametrize("case,words", [
    ("no-material", "no shape with material id 'nope'"),
    ("size", "is 10×8, the scene's film is 32×24"),
    ("nan", "1 non-finite"),
    ("not-the-model", "not a torrance_sparrow"),
    ("preview-without-start", "the preview scene needs starting parameters"),
    ("steps-without-image-space", "--steps applies to image-space fits"),
])
def test05_bad_input_one_line_nothing_written(llvm, case, words, tmp_path, capsys):
    from pbrmodels.exr import write_exr

    scene = write_scene(tmp_path)
    image = np.full((24, 32, 3), 0.1, np.float32)
    if case == "size":
        image = image[:8, :10]
    if case == "nan":
        image[3, 4, 1] = np.nan
    write_exr(tmp_path / "target.exr", image)
    model, material = ("torrance_sparrow" if case == "not-the-model" else "blinnphong"), \
        ("nope" if case == "no-material" else "mat")
    argv = ["fit", model, "--reference-image", str(tmp_path / "target.exr"), "--scene", str(scene),
            "--material", material, "--out", str(tmp_path / "out" / "fit.json"),
            "--plot", str(tmp_path / "out" / "fit.png")]
    if case == "preview-without-start":
        argv = ["fit", model, "--reference-image", str(tmp_path / "target.exr"),
                "--out", str(tmp_path / "out" / "fit.json")]
    if case == "steps-without-image-space":
        argv = ["fit", model, "--reference", json.dumps(COPPER), "--steps", "5",
                "--out", str(tmp_path / "out" / "fit.json")]
    code, stdout, err = run_cli(argv, capsys)
    assert code == 2, err
    assert stdout == "" and len(err.strip().splitlines()) == 1 and words in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
