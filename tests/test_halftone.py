"""pbrmodels.halftone: kernels, matrices, quality measure, bad input.

One test class per function. The error-diffusion kernels are checked
against the published tables through an independent pure-Python loop, so
a wrong weight, a wrong position or a wrong mirroring fails.
"""

from __future__ import annotations

import doctest
import math

import colour
import numpy as np
import pytest

import pbrmodels.halftone as ht

# The published kernels, written out again in the papers' layout: rows
# y, y+1, y+2; columns x-2 … x+2; the current pixel is row 0, column 2.
PUBLISHED = {
    "floyd-steinberg": (16, [[0, 0, 0, 7, 0],
                             [0, 3, 5, 1, 0]]),
    "three-eighths": (8, [[0, 0, 0, 3, 0],
                          [0, 0, 3, 2, 0]]),
    "jarvis-judice-ninke": (48, [[0, 0, 0, 7, 5],
                                 [3, 5, 7, 5, 3],
                                 [1, 3, 5, 3, 1]]),
    "stucki": (42, [[0, 0, 0, 8, 4],
                    [2, 4, 8, 4, 2],
                    [1, 2, 4, 2, 1]]),
    "atkinson": (8, [[0, 0, 0, 1, 1],
                     [0, 1, 1, 1, 0],
                     [0, 0, 1, 0, 0]]),
}
MEAN_PRESERVING = [name for name in PUBLISHED if name != "atkinson"]

BAYER_2 = [[0, 2],
           [3, 1]]
BAYER_4 = [[0, 8, 2, 10],
           [12, 4, 14, 6],
           [3, 11, 1, 9],
           [15, 7, 13, 5]]
BAYER_8 = [[0, 32, 8, 40, 2, 34, 10, 42],
           [48, 16, 56, 24, 50, 18, 58, 26],
           [12, 44, 4, 36, 14, 46, 6, 38],
           [60, 28, 52, 20, 62, 30, 54, 22],
           [3, 35, 11, 43, 1, 33, 9, 41],
           [51, 19, 59, 27, 49, 17, 57, 25],
           [15, 47, 7, 39, 13, 45, 5, 37],
           [63, 31, 55, 23, 61, 29, 53, 21]]


def reference_diffusion(tone, name, levels=2, serpentine=False):
    """Textbook error diffusion, one pixel at a time, in float64."""
    divisor, table = PUBLISHED[name]
    h, w = tone.shape
    s = levels - 1
    u = np.clip(np.asarray(tone, dtype=np.float64), 0.0, 1.0) * s
    out = np.zeros((h, w))
    for y in range(h):
        backwards = serpentine and y % 2 == 1
        for x in (range(w - 1, -1, -1) if backwards else range(w)):
            k = min(max(math.floor(u[y, x] + 0.5), 0), s)
            out[y, x] = k / s
            e = u[y, x] - k
            for dy, row in enumerate(table):
                for column, weight in enumerate(row):
                    xx = x - (column - 2) if backwards else x + (column - 2)
                    if weight and y + dy < h and 0 <= xx < w:
                        u[y + dy, xx] += e * weight / divisor
    return out


def low_frequency_power(image, cutoff=0.1):
    f, p = ht.radial_power_spectrum(image)
    return p[f <= cutoff].mean()


def test00_docstring_examples():
    result = doctest.testmod(ht)
    assert result.attempted > 20 and result.failed == 0


class TestErrorDiffusion:
    def test01_kernel_tables_are_the_published_ones(self):
        for name, (divisor, table) in PUBLISHED.items():
            expected = np.zeros((3, 5))
            expected[:len(table)] = np.array(table) / divisor
            np.testing.assert_array_equal(ht.ERROR_KERNELS[name].matrix, expected, err_msg=name)
        assert set(ht.ERROR_KERNELS) == set(PUBLISHED)

    @pytest.mark.parametrize("name", list(PUBLISHED))
    @pytest.mark.parametrize("levels", [2, 3])
    @pytest.mark.parametrize("serpentine", [False, True])
    def test02_matches_textbook_loop(self, name, levels, serpentine):
        tone = np.random.default_rng(7).random((13, 17))
        expected = reference_diffusion(tone, name, levels, serpentine)
        got = ht.error_diffusion(tone, name, levels, serpentine=serpentine)
        np.testing.assert_array_equal(got, expected)

    @pytest.mark.parametrize("name", MEAN_PRESERVING)
    def test03_mean_preserved_on_flat_fields(self, name):
        for grey in (0.02, 0.1, 0.25, 1 / 3, 0.5, 0.7, 0.9, 0.98):
            for serpentine in (False, True):
                for levels in (2, 3, 5):
                    out = ht.error_diffusion(np.full((128, 128), grey), name, levels, serpentine=serpentine)
                    assert abs(out.mean() - grey) < 0.006, (grey, serpentine, levels, out.mean())

    def test04_atkinson_keeps_midtones_and_clips_extremes(self):
        # Atkinson passes on 6/8 of the error: 50 % grey keeps its mean, other
        # greys move away from it (more contrast), and below 1/8 the error
        # never reaches the threshold.
        def mean(grey):
            return ht.error_diffusion(np.full((128, 128), grey), "atkinson").mean()
        assert abs(mean(0.5) - 0.5) < 0.005
        assert 0.3 < mean(0.4) < 0.4 and 0.6 < mean(0.6) < 0.7
        assert ht.error_diffusion(np.full((64, 64), 0.1), "atkinson").max() == 0.0
        assert ht.error_diffusion(np.full((64, 64), 0.9), "atkinson").min() == 1.0

    @pytest.mark.parametrize("serpentine", [False, True])
    def test05_floyd_steinberg_half_grey_is_a_checkerboard(self, serpentine):
        out = ht.error_diffusion(np.full((64, 64), 0.5), serpentine=serpentine)
        board = np.indices(out.shape).sum(axis=0) % 2 == 0
        agree = max(np.mean(out == board), np.mean(out != board))
        assert agree > 0.98
        assert out.mean() == 0.5

    def test06_output_levels(self):
        ramp = np.tile(np.linspace(0.0, 1.0, 64), (8, 1))
        for levels in (2, 3, 4, 17):
            out = ht.error_diffusion(ramp, "stucki", levels)
            assert out.dtype == np.float32 and out.shape == ramp.shape
            np.testing.assert_allclose(np.unique(out), np.arange(levels) / (levels - 1), atol=1e-7)
        fine = ht.error_diffusion(ramp, levels=256)
        assert np.abs(fine - ramp).max() <= 1 / 255   # within one level step

    def test07_extremes_and_out_of_range_values(self):
        assert ht.error_diffusion(np.zeros((8, 8))).max() == 0
        assert ht.error_diffusion(np.ones((8, 8))).min() == 1
        np.testing.assert_array_equal(ht.error_diffusion(np.full((8, 8), 7.0)), 1.0)
        np.testing.assert_array_equal(ht.error_diffusion(np.full((8, 8), -np.inf)), 0.0)

    def test08_channels_are_independent(self):
        rgb = np.random.default_rng(3).random((12, 10, 3))
        out = ht.error_diffusion(rgb, "jarvis-judice-ninke", serpentine=True)
        assert out.shape == rgb.shape
        for c in range(3):
            np.testing.assert_array_equal(out[..., c], ht.error_diffusion(rgb[..., c], "jarvis-judice-ninke",
                                                                          serpentine=True))

    def test09_blue_noise_character(self):
        for grey in (0.1, 0.25):
            flat = np.full((128, 128), grey)
            ratio = (low_frequency_power(ht.error_diffusion(flat))
                     / low_frequency_power(ht.random_dither(flat, seed=0)))
            assert ratio < 0.15, (grey, ratio)

    def test10_custom_kernel_and_bad_kernels(self):
        right_only = ht.ErrorKernel("right", ((0, 0, 0, 1, 0), (0, 0, 0, 0, 0), (0, 0, 0, 0, 0)), 1)
        out = ht.error_diffusion(np.full((4, 8), 0.25), right_only)
        np.testing.assert_array_equal(out.mean(axis=1), 0.25)
        with pytest.raises(ValueError, match="unknown error-diffusion kernel"):
            ht.error_diffusion(np.zeros((4, 4)), "floyd")
        with pytest.raises(ValueError, match="current pixel"):
            ht.ErrorKernel("bad", ((0, 0, 1, 0, 0), (0, 0, 0, 0, 0), (0, 0, 0, 0, 0)), 1)
        with pytest.raises(ValueError, match="3x5"):
            ht.ErrorKernel("bad", ((0, 0, 0, 1), (0, 0, 0, 0)), 1)
        with pytest.raises(TypeError):
            ht.error_diffusion(np.zeros((4, 4)), 3)

    @pytest.mark.parametrize("levels", [1, 0, -2, 2.5, True, "2"])
    def test11_bad_levels(self, levels):
        with pytest.raises(ValueError, match="levels"):
            ht.error_diffusion(np.zeros((4, 4)), levels=levels)

    @pytest.mark.parametrize("image, message", [
        (np.zeros((4, 4), dtype=np.uint8), "floats"),
        (np.zeros(4), "shape"),
        (np.zeros((2, 2, 2, 2)), "shape"),
        (np.zeros((0, 4)), "shape"),
        (np.array([[0.5, np.nan]]), "NaN"),
        (np.array([["a"]]), "floats"),
    ])
    def test12_bad_images(self, image, message):
        with pytest.raises(ValueError, match=message):
            ht.error_diffusion(image)


def test07_a_broken_cached_kernel_is_compiled_again(monkeypatch, caplog):
    """A kernel from Numba's disk cache that fails as a broken cache entry does ("In
    'NRT_adapt_ndarray_to_python', 'descr' is NULL") is compiled afresh without the
    cache, with one warning, and the result is the one the kernel gives."""
    import logging

    tone = np.linspace(0, 1, 24, dtype=np.float32).reshape(4, 6)
    expected = ht.error_diffusion(tone, levels=3)

    def broken(*args):
        raise RuntimeError("In 'NRT_adapt_ndarray_to_python', 'descr' is NULL")

    def diffuser(binary):
        return broken

    diffuser.cache_clear = lambda: None  # as functools.lru_cache gives _diffuser
    monkeypatch.setattr(ht, "_diffuser", diffuser)
    with caplog.at_level(logging.WARNING, logger="pbrmodels"):
        got = ht.error_diffusion(tone, levels=3)
    np.testing.assert_array_equal(got, expected)
    assert [r.getMessage().split(" (")[0] for r in caplog.records] == \
        ["halftone: Numba's cached error-diffusion kernel failed"]

    def other(*args):
        raise RuntimeError("something else")

    monkeypatch.setattr(ht, "_diffuser", lambda binary: other)
    with pytest.raises(RuntimeError, match="something else"):
        ht.error_diffusion(tone, levels=3)


class TestBayerMatrix:
    def test01_published_matrices(self):
        np.testing.assert_array_equal(ht.bayer_matrix(2), BAYER_2)
        np.testing.assert_array_equal(ht.bayer_matrix(4), BAYER_4)
        np.testing.assert_array_equal(ht.bayer_matrix(8), BAYER_8)

    @pytest.mark.parametrize("size", [2, 4, 16, 32])
    def test02_permutation(self, size):
        m = ht.bayer_matrix(size)
        assert m.shape == (size, size)
        np.testing.assert_array_equal(np.sort(m, axis=None), np.arange(size * size))

    @pytest.mark.parametrize("size", [0, 1, 3, 6, 12, 2.0, True])
    def test03_bad_sizes(self, size):
        with pytest.raises(ValueError, match="power of two"):
            ht.bayer_matrix(size)


class TestOrderedDither:
    @pytest.mark.parametrize("n", [2, 4, 8])
    def test01_thresholds_are_the_bayer_matrix(self, n):
        # Tone j/n² turns on exactly the pixels of index < j: the threshold
        # of pixel (y, x) is (M[y, x] + 0.5) / n², as published.
        m = ht.bayer_matrix(n)
        for j in range(n * n + 1):
            out = ht.ordered_dither(np.full((2 * n, 3 * n), j / (n * n)), m)
            np.testing.assert_array_equal(out, np.tile(m < j, (2, 3)).astype(np.float32))

    def test02_levels(self):
        m = ht.bayer_matrix(4)
        out = ht.ordered_dither(np.full((8, 8), 0.6), m, levels=3)     # 0.6 = 0.5 + 0.2 of a step
        assert set(np.unique(out)) == {0.5, 1.0}
        assert np.isclose(out.mean(), 0.6, atol=1 / 32)
        ramp = np.tile(np.linspace(0.0, 1.0, 64), (16, 1))
        assert abs(ht.ordered_dither(ramp, m, 5).mean() - ramp.mean()) < 0.01

    def test03_channels_share_the_matrix(self):
        rgb = np.repeat(np.full((8, 8, 1), 0.3), 3, axis=2)
        out = ht.ordered_dither(rgb, ht.bayer_matrix(4))
        assert out.shape == (8, 8, 3)
        assert np.all(out == out[..., :1])

    def test04_bad_matrix(self):
        with pytest.raises(ValueError, match="permutation"):
            ht.ordered_dither(np.zeros((4, 4)), [[0, 1], [1, 3]])
        with pytest.raises(ValueError, match="permutation"):
            ht.ordered_dither(np.zeros((4, 4)), [[0.0, 1.0], [2.0, 3.0]])


class TestVoidAndCluster:
    def test01_permutation_deterministic_cached(self):
        a = ht.void_and_cluster(32)
        np.testing.assert_array_equal(np.sort(a, axis=None), np.arange(32 * 32))
        assert ht.void_and_cluster(32) is a
        assert not a.flags.writeable
        assert not np.array_equal(a, ht.void_and_cluster(32, seed=1))
        np.testing.assert_array_equal(ht._void_and_cluster.__wrapped__(32, 1.5, 0), a)   # uncached: same

    def test02_low_frequency_power_below_white_noise(self):
        m = ht.void_and_cluster(64)
        thresholds = (m + 0.5) / m.size
        white = np.random.default_rng(0).permutation(thresholds.ravel()).reshape(thresholds.shape)
        assert low_frequency_power(thresholds, 0.125) < 0.01 * low_frequency_power(white, 0.125)

    def test03_dither_patterns_are_blue(self):
        for grey in (0.1, 0.5):
            flat = np.full((128, 128), grey)
            blue = ht.halftone(flat, "blue-noise", linear=False)
            assert abs(blue.mean() - grey) < 0.005
            assert low_frequency_power(blue) < 0.1 * low_frequency_power(ht.random_dither(flat, seed=2))

    def test04_minority_pixels_are_spread_out(self):
        # The 10 % of lowest rank: no two of them are neighbours.
        m = ht.void_and_cluster(64)
        dots = m < m.size // 10
        neighbours = sum(np.roll(dots, shift, axis) for shift in (-1, 1) for axis in (0, 1))
        assert not np.any(dots & (neighbours > 0))

    @pytest.mark.parametrize("size, sigma", [(3, 1.5), (2.5, 1.5), (16, 0.0), (16, float("nan"))])
    def test05_bad_arguments(self, size, sigma):
        with pytest.raises(ValueError):
            ht.void_and_cluster(size, sigma=sigma)


class TestThresholdAndRandom:
    def test01_threshold(self):
        np.testing.assert_array_equal(ht.threshold([[0.0, 0.49, 0.5, 1.0]]), [[0, 0, 1, 1]])
        np.testing.assert_array_equal(ht.threshold([[0.3, 0.7]], threshold=0.8), [[0, 0]])
        np.testing.assert_array_equal(ht.threshold([[0.1, 0.3, 0.9]], levels=3), [[0, 0.5, 1]])
        with pytest.raises(ValueError, match="threshold"):
            ht.threshold([[0.5]], threshold=0.0)

    def test02_random_is_seeded_and_unbiased(self):
        flat = np.full((128, 128), 0.3)
        a = ht.random_dither(flat, seed=5)
        np.testing.assert_array_equal(a, ht.random_dither(flat, seed=5))
        assert not np.array_equal(a, ht.random_dither(flat, seed=6))
        assert abs(a.mean() - 0.3) < 0.01
        four = ht.random_dither(flat, levels=4, seed=5)
        assert set(np.unique(four).tolist()) == {0.0, float(np.float32(1 / 3))}   # 0.3 lies between 0 and 1/3
        assert abs(four.mean() - 0.3) < 0.01


class TestToTone:
    def test01_display_grey_passes_through(self):
        grey = np.random.default_rng(0).random((4, 5)).astype(np.float32)
        np.testing.assert_array_equal(ht.to_tone(grey, linear=False), grey)
        np.testing.assert_array_equal(ht.to_tone(grey[..., None], linear=False), grey)

    def test02_srgb_transfer_is_colour_sciences(self):
        lin = np.linspace(0.0, 1.0, 11)[None, :]
        np.testing.assert_allclose(ht.to_tone(lin, linear=True),
                                   colour.cctf_encoding(lin, function="sRGB"), atol=1e-7)
        enc = np.linspace(0.0, 1.0, 11)[None, :]
        np.testing.assert_allclose(ht.to_tone(enc, linear=False, space="linear"),
                                   colour.cctf_decoding(enc, function="sRGB"), atol=1e-7)

    def test03_luminance_is_rec709(self):
        np.testing.assert_allclose(ht.LUMINANCE_WEIGHTS, colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ[1],
                                   atol=1e-4)
        primaries = np.eye(3)[None]
        np.testing.assert_allclose(ht.to_tone(primaries, linear=True, space="linear"),
                                   [[0.2126, 0.7152, 0.0722]], atol=1e-7)
        # display input is decoded before weighting: sRGB (0.5, 0.5, 0.5) stays 0.5
        np.testing.assert_allclose(ht.to_tone(np.full((1, 1, 3), 0.5), linear=False), [[0.5]], atol=1e-6)
        rgba = np.concatenate([np.full((2, 2, 3), 0.2), np.zeros((2, 2, 1))], axis=2)
        np.testing.assert_allclose(ht.to_tone(rgba, linear=True, space="linear"), 0.2, atol=1e-6)

    def test04_channels_and_clipping(self):
        rgb = np.array([[[2.0, 0.5, -1.0]]])
        np.testing.assert_allclose(ht.to_tone(rgb, linear=True, color="channels", space="linear"), [[[1, 0.5, 0]]])
        assert ht.to_tone(np.zeros((3, 4, 3)), linear=True, color="channels").shape == (3, 4, 3)

    @pytest.mark.parametrize("kwargs, message", [
        ({"color": "grey"}, "color"), ({"space": "log"}, "space")])
    def test05_bad_options(self, kwargs, message):
        with pytest.raises(ValueError, match=message):
            ht.to_tone(np.zeros((2, 2)), linear=True, **kwargs)

    def test06_bad_channels(self):
        with pytest.raises(ValueError, match="channels"):
            ht.to_tone(np.zeros((2, 2, 2)), linear=True)


class TestHalftone:
    @pytest.mark.parametrize("method", ht.METHODS)
    def test01_every_method_grey_and_colour(self, method):
        rgb = np.random.default_rng(1).random((16, 24, 3))
        grey = ht.halftone(rgb, method, linear=True, levels=3)
        assert grey.shape == (16, 24) and grey.dtype == np.float32
        assert set(np.unique(grey)) <= {0.0, 0.5, 1.0}
        colour_out = ht.halftone(rgb, method, linear=True, color="channels", serpentine=True)
        assert colour_out.shape == (16, 24, 3)
        assert set(np.unique(colour_out)) <= {0.0, 1.0}

    def test02_linear_space_keeps_the_light(self):
        light = np.full((96, 96), 0.18)      # linear 18 % grey
        out = ht.halftone(light, "floyd-steinberg", linear=True, space="linear")
        assert abs(out.mean() - 0.18) < 0.01
        display = ht.halftone(light, "floyd-steinberg", linear=True)
        assert abs(display.mean() - ht.to_tone(light, linear=True).mean()) < 0.01

    def test03_sizes(self):
        flat = np.full((16, 16), 0.5)
        np.testing.assert_array_equal(ht.halftone(flat, "bayer", linear=False, size=2),
                                      np.tile(ht.bayer_matrix(2) < 2, (8, 8)))
        ht.halftone(flat, "blue-noise", linear=False, size=8)

    def test04_bad_input(self):
        with pytest.raises(ValueError, match="unknown halftoning method"):
            ht.halftone(np.zeros((2, 2)), "dots", linear=False)
        with pytest.raises(ValueError, match="levels"):
            ht.halftone(np.zeros((2, 2)), "bayer", linear=False, levels=1)
        with pytest.raises(ValueError, match="size"):
            ht.halftone(np.zeros((2, 2)), "stucki", linear=False, size=4)
        with pytest.raises(ValueError, match="power of two"):
            ht.halftone(np.zeros((2, 2)), "bayer", linear=False, size=6)
        with pytest.raises(TypeError):
            ht.halftone(np.zeros((2, 2)), "bayer")          # linear or not: no guess


class TestQuality:
    def test01_viewing_geometry(self):
        assert ht.pixels_per_degree(500.0, 25.4 / 96) == pytest.approx(32.98, abs=0.01)
        assert ht.eye_sigma(2 * 33.0) == pytest.approx(2 * ht.eye_sigma(33.0))
        # Näsänen's f0 = 0.525 ln 11 + 3.91 = 5.169 cycles/degree; the Gaussian halves at f0 ln 2
        sigma_deg = ht.eye_sigma(1.0)
        assert math.exp(-2 * math.pi ** 2 * sigma_deg ** 2 * (5.1689 * math.log(2)) ** 2) == pytest.approx(0.5, 1e-3)
        assert ht.eye_sigma(33.0, luminance=100.0) < ht.eye_sigma(33.0)
        with pytest.raises(ValueError):
            ht.pixels_per_degree(0.0, 1.0)
        with pytest.raises(ValueError):
            ht.eye_sigma(-1.0)

    def test02_eye_filter(self):
        np.testing.assert_allclose(ht.eye_filter(np.full((9, 7), 0.3), 2.0), 0.3)
        board = (np.indices((32, 32)).sum(axis=0) % 2).astype(float)
        assert np.ptp(ht.eye_filter(board, 1.7)[4:-4, 4:-4]) < 1e-3
        impulse = np.zeros((41, 41))
        impulse[20, 20] = 1.0
        blurred = ht.eye_filter(impulse, 3.0)
        assert blurred.sum() == pytest.approx(1.0)
        y, x = np.indices(impulse.shape) - 20
        assert np.sum(blurred * x ** 2) == pytest.approx(9.0, rel=0.01)
        ht.eye_filter(np.ones((2, 3, 3)), 5.0)    # kernel wider than the image
        with pytest.raises(ValueError):
            ht.eye_filter(impulse, 0.0)

    def test03_ranks_error_diffusion_above_thresholding_on_a_ramp(self):
        ramp = np.tile(np.linspace(0.0, 1.0, 128), (32, 1))
        scores = {name: mse for name, _, mse in ht.compare_methods(ramp)}
        for name in ht.ERROR_KERNELS:
            assert scores[name] < 0.1 * scores["threshold"], name
        assert scores["floyd-steinberg"] < scores["random"] < scores["threshold"]
        assert scores["blue-noise"] < scores["random"]

    def test04_eye_mse_bad_shapes(self):
        with pytest.raises(ValueError, match="shape"):
            ht.eye_mse(np.zeros((4, 4)), np.zeros((4, 5)))
        assert ht.eye_mse(np.full((8, 8), 0.5), np.full((8, 8), 0.5)) == 0.0

    def test05_radial_power_spectrum(self):
        noise = np.random.default_rng(4).random((128, 128))
        f, p = ht.radial_power_spectrum(noise)
        assert f[0] == 1 / 128 and f[-1] == 0.5 and len(f) == 64
        assert np.mean(p) == pytest.approx(1 / 12, rel=0.05)          # flat at the variance
        assert np.all((p[4:] > 0.5 / 12) & (p[4:] < 1.6 / 12))
        wave = np.cos(2 * np.pi * 0.25 * np.arange(64))[None, :].repeat(64, axis=0)
        f, p = ht.radial_power_spectrum(wave)
        assert f[np.argmax(p)] == 0.25
        with pytest.raises(ValueError, match="one channel"):
            ht.radial_power_spectrum(np.zeros((4, 4, 3)))
