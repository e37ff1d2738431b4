"""Image comparison (pbrmodels.images.compare), EXR round trips and ``pbrmodels compare``.

One test class per function, as colour-science does: published values,
n-dimensional input, NaN handling; then the files and the command.
"""

from __future__ import annotations

import math

import mitsuba as mi
import numpy as np
import OpenEXR
import pytest

from pbrmodels.shell import cli
from pbrmodels.images.compare import (ImageDifference, compare_files, compare_images, delta_E_2000, false_colour,
                               linear_srgb_to_Lab, nice_ceiling, relative_mse, rmse, viridis)
from pbrmodels.base.errors import UserError
from pbrmodels.images.exr import read_exr, write_exr


class TestLinearSrgbToLab:
    def test_published_values(self):
        # sRGB primaries and white under D65 (e.g. Lindbloom's calculator, brucelindbloom.com).
        assert np.allclose(linear_srgb_to_Lab(np.array([1.0, 0.0, 0.0])), [53.2408, 80.0925, 67.2032], atol=0.02)
        assert np.allclose(linear_srgb_to_Lab(np.array([0.0, 1.0, 0.0])), [87.7347, -86.1827, 83.1793], atol=0.02)
        assert np.allclose(linear_srgb_to_Lab(np.array([1.0, 1.0, 1.0])), [100.0, 0.0, 0.0], atol=0.02)
        # 18% gray: L* = 116 * 0.18^(1/3) - 16
        assert math.isclose(linear_srgb_to_Lab(np.array([0.18] * 3))[0], 116 * 0.18 ** (1 / 3) - 16, abs_tol=1e-3)

    def test_n_dimensional(self):
        rgb = np.random.default_rng(1).uniform(0, 1, (4, 5, 3))
        lab = linear_srgb_to_Lab(rgb)
        assert lab.shape == (4, 5, 3)
        assert np.allclose(lab[2, 3], linear_srgb_to_Lab(rgb[2, 3]))


#: Sharma, Wu & Dalal (2005), "The CIEDE2000 color-difference formula: implementation
#: notes, supplementary test data, and mathematical observations", Table 1: (L*, a*, b*)
#: of each pair and ΔE00. Pair 14 is left out, as colour-science's own test does: its hue
#: angles sit on the ±90° boundary where float rounding decides the branch.
SHARMA_2005 = [
    ((50.0000, 2.6772, -79.7751), (50.0000, 0.0000, -82.7485), 2.0425),
    ((50.0000, 3.1571, -77.2803), (50.0000, 0.0000, -82.7485), 2.8615),
    ((50.0000, 2.8361, -74.0200), (50.0000, 0.0000, -82.7485), 3.4412),
    ((50.0000, -1.3802, -84.2814), (50.0000, 0.0000, -82.7485), 1.0000),
    ((50.0000, -1.1848, -84.8006), (50.0000, 0.0000, -82.7485), 1.0000),
    ((50.0000, -0.9009, -85.5211), (50.0000, 0.0000, -82.7485), 1.0000),
    ((50.0000, 0.0000, 0.0000), (50.0000, -1.0000, 2.0000), 2.3669),
    ((50.0000, -1.0000, 2.0000), (50.0000, 0.0000, 0.0000), 2.3669),
    ((50.0000, 2.4900, -0.0010), (50.0000, -2.4900, 0.0009), 7.1792),
    ((50.0000, 2.4900, -0.0010), (50.0000, -2.4900, 0.0010), 7.1792),
    ((50.0000, 2.4900, -0.0010), (50.0000, -2.4900, 0.0011), 7.2195),
    ((50.0000, 2.4900, -0.0010), (50.0000, -2.4900, 0.0012), 7.2195),
    ((50.0000, -0.0010, 2.4900), (50.0000, 0.0009, -2.4900), 4.8045),
    ((50.0000, -0.0010, 2.4900), (50.0000, 0.0011, -2.4900), 4.7461),
    ((50.0000, 2.5000, 0.0000), (50.0000, 0.0000, -2.5000), 4.3065),
    ((50.0000, 2.5000, 0.0000), (73.0000, 25.0000, -18.0000), 27.1492),
    ((50.0000, 2.5000, 0.0000), (61.0000, -5.0000, 29.0000), 22.8977),
    ((50.0000, 2.5000, 0.0000), (56.0000, -27.0000, -3.0000), 31.9030),
    ((50.0000, 2.5000, 0.0000), (58.0000, 24.0000, 15.0000), 19.4535),
    ((50.0000, 2.5000, 0.0000), (50.0000, 3.1736, 0.5854), 1.0000),
    ((50.0000, 2.5000, 0.0000), (50.0000, 3.2972, 0.0000), 1.0000),
    ((50.0000, 2.5000, 0.0000), (50.0000, 1.8634, 0.5757), 1.0000),
    ((50.0000, 2.5000, 0.0000), (50.0000, 3.2592, 0.3350), 1.0000),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    ((63.0109, -31.0961, -5.8663), (62.8187, -29.7946, -4.0864), 1.2630),
    ((61.2901, 3.7196, -5.3901), (61.4292, 2.2480, -4.9620), 1.8731),
    ((35.0831, -44.1164, 3.7933), (35.0232, -40.0716, 1.5901), 1.8645),
    ((22.7233, 20.0904, -46.6940), (23.0331, 14.9730, -42.5619), 2.0373),
    ((36.4612, 47.8580, 18.3852), (36.2715, 50.5065, 21.2231), 1.4146),
    ((90.8027, -2.0831, 1.4410), (91.1528, -1.6435, 0.0447), 1.4441),
    ((90.9257, -0.5406, -0.9208), (88.6381, -0.8985, -0.7239), 1.5381),
    ((6.7747, -0.2908, -2.4247), (5.8714, -0.0985, -2.2286), 0.6377),
    ((2.0776, 0.0795, -1.1350), (0.9033, -0.0636, -0.5514), 0.9082),
]

#: IEC 61966-2-1 (sRGB): linear RGB → XYZ, and the D65 white (x, y) = (0.3127, 0.3290).
SRGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
WHITE_D65 = np.array([0.3127 / 0.3290, 1.0, (1.0 - 0.3127 - 0.3290) / 0.3290])


def lab_to_linear_srgb(lab) -> np.ndarray:
    """CIE 1976 L*a*b* → XYZ (CIE 15:2004 inverse, D65) → linear sRGB, written out here so that
    the published Lab pairs reach :func:`delta_E_2000` (which takes linear sRGB) without
    colour-science. Out-of-gamut colours give negative components; the path is linear."""
    L, a, b = np.asarray(lab, dtype=np.float64).T
    fy = (L + 16.0) / 116.0
    f = np.stack([fy + a / 500.0, fy, fy - b / 200.0], axis=-1)
    delta = 6.0 / 29.0
    t = np.where(f > delta, f ** 3, 3.0 * delta ** 2 * (f - 4.0 / 29.0))
    return (t * WHITE_D65) @ np.linalg.inv(SRGB_TO_XYZ).T


class TestDeltaE2000:
    def test_sharma_wu_dalal_2005_pairs(self):
        lab1 = np.array([p[0] for p in SHARMA_2005])
        lab2 = np.array([p[1] for p in SHARMA_2005])
        expected = np.array([p[2] for p in SHARMA_2005])
        np.testing.assert_allclose(linear_srgb_to_Lab(lab_to_linear_srgb(lab1)), lab1, atol=1e-8)
        np.testing.assert_allclose(delta_E_2000(lab_to_linear_srgb(lab1), lab_to_linear_srgb(lab2)), expected,
                                   atol=1e-4)

    def test_zero_and_symmetry(self):
        rgb = np.random.default_rng(2).uniform(0, 1, (6, 3))
        other = rgb * 0.9
        assert np.all(delta_E_2000(rgb, rgb) < 1e-9)
        assert np.allclose(delta_E_2000(rgb, other), delta_E_2000(other, rgb), atol=1e-6)


class TestMeasures:
    def test_rmse(self):
        a = np.zeros((2, 3, 3))
        b = np.zeros((2, 3, 3))
        b[0, 0] = [3.0, 0.0, 0.0]
        assert math.isclose(rmse(a, b), math.sqrt(9.0 / 18.0))

    def test_relative_mse_uses_b_as_reference(self):
        a, b = np.full((1, 1, 3), 2.0), np.full((1, 1, 3), 1.0)
        assert math.isclose(relative_mse(a, b), 1.0 / 1.01)
        assert math.isclose(relative_mse(b, a), 1.0 / 4.01)

    def test_nan_pixels_are_left_out_and_counted(self):
        a = np.full((2, 2, 3), 0.5)
        b = a.copy()
        b[1, 1] = [0.5, 0.5, 0.7]
        a[0, 0, 1] = np.nan
        b[0, 1, 2] = np.inf
        diff, de = compare_images(a, b)
        assert diff.nonfinite == 2
        assert np.isnan(de[0, 0]) and np.isnan(de[0, 1]) and de[1, 0] == 0 and de[1, 1] > 1
        assert math.isclose(diff.rmse, math.sqrt(0.04 / 6))
        assert all(math.isfinite(v) for v in (diff.relmse, diff.delta_e_mean, diff.delta_e_p95))

    def test_gray_and_alpha_inputs(self):
        gray = np.full((3, 4, 1), 0.25)
        rgba = np.concatenate([np.full((3, 4, 3), 0.25), np.zeros((3, 4, 1))], axis=2)
        diff, _ = compare_images(gray, rgba)
        assert diff == ImageDifference(0.0, 0.0, 0.0, 0.0, 4, 3, 0)

    def test_different_sizes_refused(self):
        with pytest.raises(UserError, match=r"different size: A is 4×3, B is 5×3 pixels"):
            compare_images(np.zeros((3, 4, 3)), np.zeros((3, 5, 3)))


class TestFalseColour:
    def test_scale_legend_and_nan(self):
        de = np.linspace(0, 10, 48 * 64).reshape(48, 64)
        de[0, 0] = np.nan
        picture = false_colour(de, vmax=10.0)
        assert picture.dtype == np.uint8 and picture.shape[1] == 64 and picture.shape[0] > 48
        assert tuple(picture[0, 0]) == (255, 0, 255)
        assert np.allclose(picture[47, 63] / 255, viridis(1.0), atol=1 / 255)
        assert false_colour(de, legend=False).shape == (48, 64, 3)

    def test_viridis_ends_and_nice_ceiling(self):
        assert np.allclose(viridis(np.array([0.0, 1.0])), [[0.267004, 0.004874, 0.329415],
                                                           [0.993248, 0.906157, 0.143936]])
        assert [nice_ceiling(v) for v in (0.5, 1.5, 2.0, 4.9, 9.9, 31.0)] == [1, 2, 2, 5, 10, 50]

    def test_bad_scale(self):
        with pytest.raises(UserError, match="positive"):
            false_colour(np.zeros((2, 2)), vmax=0.0)


# ---------------------------------------------------------------- EXR files from other writers

def test_exr_written_by_mitsuba_round_trips(llvm, tmp_path):
    rng = np.random.default_rng(3)
    image = rng.uniform(0, 4, (5, 7, 3)).astype(np.float32)
    path = tmp_path / "mitsuba.exr"
    mi.Bitmap(image, mi.Bitmap.PixelFormat.RGB).write(str(path))
    back, layers, meta = read_exr(path)
    assert np.array_equal(back, image) and layers == {} and meta == {}
    # and a multichannel Mitsuba render with AOVs
    scene = mi.load_dict({"type": "scene", "integrator": {"type": "aov", "aovs": "dd:depth,nn:sh_normal"},
                          "sensor": {"type": "perspective", "film": {"type": "hdrfilm", "width": 6, "height": 4}},
                          "shape": {"type": "sphere", "center": [0, 0, 4]}})
    mi.render(scene, spp=2)
    bitmap = scene.sensors()[0].film().bitmap()
    bitmap.write(str(tmp_path / "aovs.exr"))
    _, layers, _ = read_exr(tmp_path / "aovs.exr")
    assert {"dd", "nn"} <= set(layers) and layers["nn"].shape == (4, 6, 3)


def test_exr_written_by_openexr_round_trips(tmp_path):
    rng = np.random.default_rng(4)
    y = rng.uniform(0, 1, (3, 5)).astype(np.float32)
    rgb = rng.uniform(0, 1, (3, 5, 3)).astype(np.float32)
    header = {"compression": OpenEXR.PIZ_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": rgb, "diffuse.Y": y}) as exr:
        exr.write(str(tmp_path / "tool.exr"))
    back, layers, _ = read_exr(tmp_path / "tool.exr")
    assert np.array_equal(back, rgb) and np.array_equal(layers["diffuse"][..., 0], y)
    # ours, read back by OpenEXR itself
    write_exr(tmp_path / "ours.exr", rgb, {"spp": 4, "scene": "x"}, layers={"depth": y})
    with OpenEXR.File(str(tmp_path / "ours.exr"), separate_channels=True) as exr:
        channels = exr.channels()
        assert np.array_equal(channels["G"].pixels, rgb[..., 1]) and "depth.Y" in channels
        assert exr.header()["pbrmodels:spp"] == "4"
    assert read_exr(tmp_path / "ours.exr")[2] == {"spp": 4, "scene": "x"}


# ---------------------------------------------------------------- files and the command

def test_compare_files_png_and_exr(tmp_path):
    from pbrmodels.images.imaging import write_png

    image = np.random.default_rng(5).uniform(0, 1, (8, 8, 3)).astype(np.float32)
    write_exr(tmp_path / "a.exr", image)
    write_png(tmp_path / "a.png", image)
    diff = compare_files(tmp_path / "a.png", tmp_path / "a.exr", tmp_path / "d.png")
    assert diff.delta_e_p95 < 0.5  # 8-bit quantization only
    assert (tmp_path / "d.png").is_file()


def test_cli_compare(tmp_path, capsys):
    a, b = np.full((6, 8, 3), 0.2, np.float32), np.full((6, 8, 3), 0.25, np.float32)
    write_exr(tmp_path / "a.exr", a)
    write_exr(tmp_path / "b.exr", b)
    assert cli.main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "b.exr"), "--out", str(tmp_path / "d.png")]) == 0
    out = capsys.readouterr().out
    assert "RMSE 0.05" in out and "ΔE2000 mean" in out and (tmp_path / "d.png").is_file()
    assert cli.main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "b.exr"), "--json"]) == 0
    assert '"delta_e_p95"' in capsys.readouterr().out


def test_cli_compare_refuses_different_sizes(tmp_path, capsys):
    write_exr(tmp_path / "a.exr", np.zeros((6, 8, 3), np.float32))
    write_exr(tmp_path / "b.exr", np.zeros((6, 9, 3), np.float32))
    code = cli.main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "b.exr"), "--out", str(tmp_path / "d.png")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "different size" in err and "8×6" in err and "9×6" in err
    assert not (tmp_path / "d.png").exists()


@pytest.mark.parametrize("args, match", [
    (["missing.exr", "b.exr"], "no such EXR file"),
    (["a.exr", "b.exr", "--out", "d.jpg"], "should end in .png"),
    (["a.exr", "b.exr", "--max-delta-e", "-1"], "must be positive"),
    (["a.exr", "garbage.exr"], "cannot read EXR"),
])
def test_cli_compare_bad_input(tmp_path, capsys, monkeypatch, args, match):
    monkeypatch.chdir(tmp_path)
    write_exr(tmp_path / "a.exr", np.zeros((2, 2, 3), np.float32))
    write_exr(tmp_path / "b.exr", np.zeros((2, 2, 3), np.float32))
    (tmp_path / "garbage.exr").write_bytes(b"not an exr")
    assert cli.main(["compare", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err
