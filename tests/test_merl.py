"""The MERL reader (pbrmodels.measured) and the ``merl`` BSDF plugin.

No MERL file is committed or downloaded: tables are built from analytic
BSDFs with :func:`pbrmodels.measured.tabulate_bsdf` once per session and
written to a temporary file.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pbrmodels import measured
from pbrmodels.base.errors import UserError
from pbrmodels.measured import MERL_SCALE, MERL_SHAPE

from helpers import MERL_CONDUCTOR as CONDUCTOR
from helpers import MERL_PLASTIC as PLASTIC


@pytest.fixture(scope="session")
def merl_files(merl_tables):
    """{name: (path, MerlData, analytic dict)} for a conductor and a plastic, tabulated once (tests/conftest.py)."""
    return merl_tables


def published_index(theta_in, phi_in, theta_out, phi_out):
    """The flat index exactly as MERL's BRDFRead.cpp computes it (acos, rotate_vector, int())."""
    def vec(t, p):
        return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)

    def rotate(v, axis, angle):  # Rodrigues, as rotate_vector()
        axis = np.broadcast_to(axis, v.shape)
        c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
        return v * c + np.cross(axis, v) * s + axis * np.sum(axis * v, -1, keepdims=True) * (1 - c)

    w_in, w_out = vec(theta_in, phi_in), vec(theta_out, phi_out)
    half = (w_in + w_out) / 2
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    theta_half = np.arccos(half[:, 2])
    phi_half = np.arctan2(half[:, 1], half[:, 0])
    temp = rotate(w_in, np.array([0.0, 0.0, 1.0]), -phi_half)
    diff = rotate(temp, np.array([0.0, 1.0, 0.0]), -theta_half)
    theta_diff = np.arccos(np.clip(diff[:, 2], -1, 1))
    phi_diff = np.arctan2(diff[:, 1], diff[:, 0])
    i_h = np.clip(np.sqrt(theta_half / (np.pi / 2) * 90 * 90).astype(int), 0, 89)
    i_d = np.clip((theta_diff / (np.pi / 2) * 90).astype(int), 0, 89)
    phi_diff = np.where(phi_diff < 0, phi_diff + np.pi, phi_diff)
    i_p = np.clip((phi_diff / np.pi * 180).astype(int), 0, 179)
    return i_p + 180 * (i_d + 90 * i_h)


# ---------------------------------------------------------------- test01: the file format


def test01_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    f = rng.random((*MERL_SHAPE, 3)) * 3.0
    valid = rng.random(MERL_SHAPE) > 0.2
    path = measured.write_merl(tmp_path / "x.binary", f, valid)
    raw = path.read_bytes()
    assert np.frombuffer(raw, "<i4", 3).tolist() == [90, 90, 180]
    blocks = np.frombuffer(raw, "<f8", offset=12).reshape(3, -1)
    k = 17 + 180 * (5 + 90 * 40)  # φd + 180·(θd + 90·θh)
    assert blocks[1, k] == (f[40, 5, 17, 1] / MERL_SCALE[1] if valid[40, 5, 17] else -1.0)
    data = measured.read_merl(path)
    assert np.array_equal(data.valid, valid) and data.n_valid == valid.sum()
    np.testing.assert_allclose(data.f[valid], f[valid], rtol=1e-14)
    assert np.all(data.f[~valid] < 0) and data.path == str(path)


def _write_raw(path, header=(90, 90, 180), values=None, cut=0):
    values = np.ones(3 * measured.MERL_BINS) if values is None else values
    raw = np.asarray(header, "<i4").tobytes() + np.asarray(values, "<f8").tobytes()
    path.write_bytes(raw[:len(raw) - cut])
    return path


@pytest.mark.parametrize("case,message", [
    ("missing", "no such file"),
    ("folder", "is a folder"),
    ("short_header", "shorter than the 12-byte header"),
    ("truncated", "is truncated"),
    ("too_long", "is too long"),
    ("header", "wrong header: bins 90 90 360"),
    ("nan", "every value is NaN"),
    ("no_valid", "has no valid bin"),
])
def test01_bad_files_name_the_file_and_the_problem(tmp_path, case, message):
    path = tmp_path / "bad.binary"
    n = 3 * measured.MERL_BINS
    if case == "folder":
        path.mkdir()
    elif case == "short_header":
        path.write_bytes(b"\x5a\x00\x00")
    elif case == "truncated":
        _write_raw(path, cut=8)
    elif case == "too_long":
        _write_raw(path, values=np.ones(n + 1))
    elif case == "header":
        _write_raw(path, header=(90, 90, 360))
    elif case == "nan":
        _write_raw(path, values=np.full(n, np.nan))
    elif case == "no_valid":
        values = np.ones(n)
        values[2 * measured.MERL_BINS:] = -1.0  # blue unmeasured everywhere
        _write_raw(path, values=values)
    with pytest.raises(UserError, match=message) as error:
        measured.read_merl(path)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


# ---------------------------------------------------------------- test02: angles and bins


def test02_half_diff_inverts_directions():
    rng = np.random.default_rng(1)
    n = 20_000
    theta_h = rng.uniform(0, np.pi / 2, n)
    theta_d = rng.uniform(0, np.pi / 2, n)
    phi_d, phi_h = rng.uniform(-np.pi, np.pi, (2, n))
    wi, wo = measured.directions_from_half_diff(theta_h, theta_d, phi_d, phi_h)
    np.testing.assert_allclose(np.linalg.norm(wi, axis=1), 1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(wo, axis=1), 1, atol=1e-12)
    got = measured.half_diff_from_directions(wi, wo)
    for a, b in zip(got, (theta_h, phi_h, theta_d, phi_d)):
        np.testing.assert_allclose(np.angle(np.exp(1j * (a - b))), 0, atol=1e-9)
    # swapping wi and wo (reciprocity) only turns φd by π
    swapped = measured.half_diff_from_directions(wo, wi)
    np.testing.assert_allclose(np.angle(np.exp(1j * (swapped[3] - phi_d - np.pi))), 0, atol=1e-9)


def test02_index_matches_the_published_reader():
    rng = np.random.default_rng(2)
    n = 50_000
    t_in, t_out = np.arccos(rng.random(n)), np.arccos(rng.random(n))
    p_in, p_out = rng.uniform(0, 2 * np.pi, (2, n))

    def vec(t, p):
        return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)

    theta_h, _, theta_d, phi_d = measured.half_diff_from_directions(vec(t_in, p_in), vec(t_out, p_out))
    ours = measured.merl_index(theta_h, theta_d, phi_d)
    theirs = published_index(t_in, p_in, t_out, p_out)
    # differences could only come from float rounding exactly at a bin edge
    assert np.count_nonzero(ours != theirs) <= 5


def test02_bin_centres_index_their_own_bin():
    theta_h, theta_d, phi_d = measured.bin_centres()
    assert theta_h.shape == theta_d.shape == phi_d.shape == MERL_SHAPE
    index = measured.merl_index(theta_h, theta_d, phi_d)
    assert np.array_equal(index.ravel(), np.arange(measured.MERL_BINS))
    u = measured.merl_coordinates(theta_h[:, :1, :1], theta_d[:1, :, :1], phi_d[:1, :1, :])
    for axis, n in zip(u, MERL_SHAPE):
        np.testing.assert_allclose(axis.ravel(), np.arange(n), atol=1e-9)
    # θh's non-linear spacing: edges (i/90)² π/2
    assert math.isclose(theta_h[1, 0, 0], (1.5 / 90) ** 2 * np.pi / 2)


def test02_bin_solid_angles_match_a_histogram_of_uniform_pairs():
    """dωi dωo = 4 cos θd sin θh sin θd dθh dφh dθd dφd, checked by counting."""
    measure = measured.bin_solid_angles()
    assert math.isclose(measure.sum(), 8 * np.pi ** 2, rel_tol=1e-12)
    rng = np.random.default_rng(3)
    n = 1_000_000
    wi, wo = (v / np.linalg.norm(v, axis=1, keepdims=True) for v in rng.standard_normal((2, n, 3)))
    theta_h, _, theta_d, phi_d = measured.half_diff_from_directions(wi, wo)
    keep = theta_h <= np.pi / 2
    counts = np.bincount(measured.merl_index(theta_h[keep], theta_d[keep], phi_d[keep]),
                         minlength=measured.MERL_BINS).reshape(MERL_SHAPE)
    expected = measure * n / (4 * np.pi) ** 2  # uniform on sphere × sphere: density 1/(16π²)
    # marginals over the other two axes, and a coarse 3D grid, within 5σ of Poisson noise
    for axes in ((1, 2), (0, 2), (0, 1)):
        got, want = counts.sum(axes), expected.sum(axes)
        assert np.all(np.abs(got - want) <= 5 * np.sqrt(want) + 1), axes
    coarse = lambda a: a.reshape(9, 10, 9, 10, 9, 20).sum((1, 3, 5))  # noqa: E731
    got, want = coarse(counts), coarse(expected)
    assert np.all(np.abs(got - want) <= 5 * np.sqrt(want) + 1)


def test02_tabulate_marks_the_horizon_and_keeps_eval(merl_files, llvm):
    import drjit as dr
    import mitsuba as mi

    _, data, bsdf = merl_files["conductor"]
    wi, wo = measured.directions_from_half_diff(*measured.bin_centres())
    above = ((wi[:, 2] > 0) & (wo[:, 2] > 0)).reshape(MERL_SHAPE)
    assert np.array_equal(data.valid, above)
    assert data.valid[:, 0, :].all() and not data.valid[89, 89, :].any()
    pick = np.random.default_rng(5).choice(np.flatnonzero(above), 1000)
    si = dr.zeros(mi.SurfaceInteraction3f, len(pick))
    si.wi = mi.Vector3f(wi[pick].T.astype(np.float32))
    value = np.asarray(mi.load_dict(bsdf).eval(mi.BSDFContext(), si, mi.Vector3f(wo[pick].T.astype(np.float32))))
    np.testing.assert_allclose(data.f.reshape(-1, 3)[pick], value.T / wo[pick, 2:], rtol=1e-5)


# ---------------------------------------------------------------- the plugin


def merl(path, **extra) -> dict:
    return {"type": "merl", "filename": str(path), **extra}


def upper_pairs(count, seed, max_theta_deg=90.0):
    """Direction pairs uniform on the upper hemisphere, both within ``max_theta_deg`` of the normal."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2):
        v = rng.standard_normal((count * 3, 3))
        v[:, 2] = np.abs(v[:, 2])
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        out.append(v)
    wi, wo = out
    keep = np.minimum(wi[:, 2], wo[:, 2]) > math.cos(math.radians(max_theta_deg))
    return wi[keep][:count].astype(np.float32), wo[keep][:count].astype(np.float32)


def test03_create(variant, merl_files):
    import mitsuba as mi

    path = merl_files["conductor"][0]
    bsdf = mi.load_dict(merl(path))
    assert isinstance(bsdf, mi.BSDF)
    assert bsdf.flags() == int(mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide)
    assert "interpolation='nearest'" in str(bsdf) and str(path) in str(bsdf)
    assert "interpolation='linear'" in str(mi.load_dict(merl(path, interpolation="linear")))


def test03_xml_filename_resolves_beside_the_scene(llvm, merl_files, tmp_path, monkeypatch):
    import shutil

    import mitsuba as mi
    from helpers import bsdf_eval_pdf

    shutil.copy(merl_files["plastic"][0], tmp_path / "paint.binary")
    scene_file = tmp_path / "scene.xml"
    scene_file.write_text('<scene version="3.0.0"><shape type="sphere">'
                          '<bsdf type="merl"><string name="filename" value="paint.binary"/>'
                          '<string name="interpolation" value="linear"/></bsdf></shape></scene>')
    monkeypatch.chdir(tmp_path.parent)  # not the scene's folder
    bsdf = mi.load_file(str(scene_file)).shapes()[0].bsdf()
    wi, wo = upper_pairs(500, 7)
    expected = bsdf_eval_pdf(mi.load_dict(merl(merl_files["plastic"][0], interpolation="linear")), wi, wo)
    got = bsdf_eval_pdf(bsdf, wi, wo)
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])


@pytest.mark.parametrize("case,message", [
    ("missing", "no such file"), ("folder", "is a folder"), ("truncated", "is truncated"),
    ("header", "wrong header"), ("nan", "every value is NaN"), ("no_valid", "has no valid bin"),
])
def test03_bad_files_fail_at_load_dict(llvm, tmp_path, case, message):
    import mitsuba as mi

    path = tmp_path / "bad.binary"
    n = 3 * measured.MERL_BINS
    if case == "folder":
        path.mkdir()
    elif case == "truncated":
        _write_raw(path, cut=1000)
    elif case == "header":
        _write_raw(path, header=(90, 90, 90))
    elif case == "nan":
        _write_raw(path, values=np.full(n, np.nan))
    elif case == "no_valid":
        _write_raw(path, values=-np.ones(n))
    with pytest.raises(RuntimeError, match=message) as error:
        mi.load_dict(merl(path))
    assert f"MERL file '{path}'" in str(error.value)


@pytest.mark.parametrize("params,message", [
    ({}, "parameter 'filename'"),
    ({"filename": "x.binary", "interpolation": "cubic"}, "'interpolation' = 'cubic' must be one of"),
])
def test03_bad_parameters(llvm, params, message):
    import mitsuba as mi

    with pytest.raises(RuntimeError, match=message):
        mi.load_dict({"type": "merl", **params})


def test03_polarized_variants_are_refused(merl_files):
    import mitsuba as mi

    import pbrmodels

    previous = mi.variant()
    pbrmodels.set_variant("scalar_spectral_polarized")
    try:
        with pytest.raises(RuntimeError, match="use the unpolarized variant"):
            mi.load_dict(merl(merl_files["conductor"][0]))
    finally:
        pbrmodels.set_variant(previous or "llvm_ad_rgb")


# ---------------------------------------------------------------- test04: eval


def test04_nearest_eval_is_the_published_lookup(variant, merl_files):
    """eval / cos θo is the table value at measured.merl_index, in scalar and JIT variants."""
    import mitsuba as mi
    from helpers import bsdf_eval_pdf

    _, data, _ = merl_files["conductor"]
    count = 300 if variant.startswith("scalar") else 20_000
    wi, wo = upper_pairs(count, 8)
    value, _ = bsdf_eval_pdf(mi.load_dict(merl(merl_files["conductor"][0])), wi, wo)
    theta_h, _, theta_d, phi_d = measured.half_diff_from_directions(wi, wo)
    index = measured.merl_index(theta_h, theta_d, phi_d)
    expected = data.table().reshape(-1, 3)[index] * wo[:, 2:]
    valid = data.valid.reshape(-1)[index]
    same = np.all(np.abs(value - expected) <= 1e-5 * np.abs(expected) + 1e-7, axis=1)
    # float32 direction arithmetic may land a pair in the neighbouring bin right at an edge
    assert np.mean(same[valid]) > 0.999
    assert np.all(value[~valid] >= 0) and np.all(np.isfinite(value))


def test04_linear_eval_at_bin_centres_is_the_table(llvm, merl_files):
    import mitsuba as mi
    from helpers import bsdf_eval_pdf

    _, data, _ = merl_files["conductor"]
    theta_h, theta_d, phi_d = (a.reshape(-1) for a in measured.bin_centres())
    pick = np.random.default_rng(9).choice(np.flatnonzero(data.valid.reshape(-1)), 5000)
    wi, wo = measured.directions_from_half_diff(theta_h[pick], theta_d[pick], phi_d[pick], 0.3)
    value, _ = bsdf_eval_pdf(mi.load_dict(merl(merl_files["conductor"][0], interpolation="linear")), wi, wo)
    np.testing.assert_allclose(value / wo[:, 2:], data.f.reshape(-1, 3)[pick], rtol=2e-3, atol=1e-6)


#: Quantization error of a MERL table: Σ|f_merl − f| cos θi cos θo / Σ f cos θi cos θo over
#: random pairs with θi, θo < 80°. Measured (benchmarks/merl.py): nearest 0.029 (conductor)
#: and 0.017 (plastic); linear 0.0011 for both.
QUANTIZATION = {"nearest": 0.04, "linear": 0.003}


@pytest.mark.parametrize("interpolation", ["nearest", "linear"])
@pytest.mark.parametrize("name", ["conductor", "plastic"])
def test04_eval_matches_the_analytic_bsdf(llvm, merl_files, name, interpolation):
    import mitsuba as mi
    from helpers import bsdf_eval_pdf

    path, _, analytic = merl_files[name]
    wi, wo = upper_pairs(10_000, 10, max_theta_deg=80.0)
    got, _ = bsdf_eval_pdf(mi.load_dict(merl(path, interpolation=interpolation)), wi, wo)
    want, _ = bsdf_eval_pdf(mi.load_dict(analytic), wi, wo)
    error = measured_error(got, want, wi)
    assert error < QUANTIZATION[interpolation], error
    # and the error is a quantization error: linear is far better than nearest
    if interpolation == "linear":
        nearest, _ = bsdf_eval_pdf(mi.load_dict(merl(path)), wi, wo)
        assert error < 0.2 * measured_error(nearest, want, wi)


def measured_error(got, want, wi):
    """Σ|Δ(f cos θo)| cos θi / Σ f cos θo cos θi."""
    return float(np.sum(np.abs(got - want) * wi[:, 2:]) / np.sum(want * wi[:, 2:]))


# ---------------------------------------------------------------- test05: sampling


@pytest.mark.parametrize("name,theta_deg", [("conductor", 0.0), ("conductor", 80.0), ("plastic", 45.0)])
def test05_chi2(llvm, merl_files, name, theta_deg):
    from pbrmodels.validation import check_chi2

    result = check_chi2(merl(merl_files[name][0]), theta_deg)
    assert result.passed, result.message


@pytest.mark.parametrize("name", ["conductor", "plastic"])
def test05_sample_weight_is_eval_over_pdf(llvm, merl_files, name):
    from pbrmodels.validation import check_eval_pdf, check_sample_weight

    for check in (check_sample_weight, check_eval_pdf):
        result = check(merl(merl_files[name][0], interpolation="linear"), count=20_000)
        assert result.passed, result.message


def test05_sample_in_scalar_matches_llvm(merl_files):
    """The same variates give the same direction, weight and pdf in scalar_rgb and llvm_ad_rgb."""
    import mitsuba as mi
    from conftest import use_variant
    from helpers import bsdf_sample

    rng = np.random.default_rng(11)
    wi, _ = upper_pairs(40, 12)
    s1, s2 = rng.random(40).astype(np.float32), rng.random((40, 2)).astype(np.float32)
    use_variant("llvm_ad_rgb")
    wo, weight, pdf = bsdf_sample(mi.load_dict(merl(merl_files["plastic"][0])), wi, s1, s2)
    jit = np.column_stack([wo, weight, pdf])
    use_variant("scalar_rgb")
    try:
        bsdf = mi.load_dict(merl(merl_files["plastic"][0]))
        rows = []
        for a, u, uv in zip(wi, s1, s2):
            si = mi.SurfaceInteraction3f()
            si.wi = mi.Vector3f(*map(float, a))
            bs, w = bsdf.sample(mi.BSDFContext(), si, float(u), mi.Point2f(*map(float, uv)))
            rows.append([*bs.wo, *w, bs.pdf])
    finally:
        use_variant("llvm_ad_rgb")
    np.testing.assert_allclose(np.asarray(rows, np.float64), jit, rtol=2e-4, atol=1e-5)


# ---------------------------------------------------------------- test06: a render


@pytest.mark.parametrize("name", ["conductor", "plastic"])
def test06_preview_render_matches_the_analytic_one(llvm, merl_files, name):
    """Mean ΔE2000 < 1 between the material preview of the MERL table and of the BSDF it came from
    (64×48, 64 spp, the same seed; two analytic renders with different seeds differ by ~1.6)."""
    import mitsuba as mi

    from pbrmodels.images import compare
    from pbrmodels.scenes import builtin as scenes

    path, _, analytic = merl_files[name]
    images = [np.asarray(mi.render(mi.load_dict(scenes.material_preview(b, (64, 48))), spp=64, seed=0))
              for b in (analytic, merl(path))]
    delta_e = compare.delta_E_2000(*images)
    assert np.isfinite(images[1]).all() and delta_e.mean() < 1.0, delta_e.mean()


# ---------------------------------------------------------------- test07: spectral and monochrome variants


def test07_srgb_coefficients_are_mitsubas(llvm):
    import mitsuba as mi

    from pbrmodels.plugins.bsdfs.merl import srgb_coefficients

    rgb = np.concatenate([np.random.default_rng(13).random((300, 3)), np.eye(3), [[0, 0, 0], [1, 1, 1]],
                          [[0.5, 0.5, 0.5], [0.2, 0.2, 0.9]]])
    want = np.array([list(mi.srgb_model_fetch(mi.ScalarColor3f(*map(float, c)))) for c in rgb])
    np.testing.assert_allclose(srgb_coefficients(rgb), want, rtol=1e-3, atol=5e-4)


def test07_a_gray_table_is_flat_in_spectral_and_mono_variants(merl_files, tmp_path):
    """A gray table's upsampled spectrum (llvm_ad_spectral, ``linear``: the blend of the 8
    neighbours' spectra) and its luminance (llvm_ad_mono) equal the RGB variant's value."""
    import mitsuba as mi
    from conftest import use_variant
    from helpers import bsdf_eval_pdf

    _, data, _ = merl_files["conductor"]
    gray = np.repeat((data.f @ np.array([0.2126, 0.7152, 0.0722]))[..., None], 3, axis=-1)
    path = measured.write_merl(tmp_path / "gray.binary", gray, data.valid)
    wi, wo = upper_pairs(4000, 14)
    for variant_name, interpolation, channels in (("llvm_ad_spectral", "linear", 4), ("llvm_ad_mono", "nearest", 1)):
        use_variant("llvm_ad_rgb")
        rgb, _ = bsdf_eval_pdf(mi.load_dict(merl(path, interpolation=interpolation)), wi, wo)
        use_variant(variant_name)
        try:
            value, pdf = bsdf_eval_pdf(mi.load_dict(merl(path, interpolation=interpolation)), wi, wo)
        finally:
            use_variant("llvm_ad_rgb")
        assert value.shape[1] == channels  # Mitsuba's 4 wavelengths per sample, or one luminance
        np.testing.assert_allclose(value, np.repeat(rgb[:, :1], channels, 1), rtol=1e-5, atol=1e-9)
        assert np.all(pdf >= 0)


def test07_spectral_nearest_is_mitsubas_upsampling_of_the_bin(merl_files):
    """In llvm_ad_spectral, eval / cos θo = s · srgb_model_eval(srgb_model_fetch(rgb / s), λ),
    s = max(rgb), rgb the bin's value (Cu: a coloured table)."""
    import drjit as dr
    import mitsuba as mi
    from conftest import use_variant

    from pbrmodels.plugins.bsdfs.merl import filled_table

    path, data, _ = merl_files["conductor"]
    wi, wo = upper_pairs(400, 15, max_theta_deg=80.0)
    theta_h, _, theta_d, phi_d = measured.half_diff_from_directions(wi, wo)
    rgb = filled_table(data).reshape(-1, 3)[measured.merl_index(theta_h, theta_d, phi_d)].astype(np.float64)
    keep = rgb.max(axis=1) > 0
    wi, wo, rgb = wi[keep], wo[keep], rgb[keep]
    scale = rgb.max(axis=1)
    use_variant("llvm_ad_spectral")
    try:
        coefficients = np.array([list(mi.srgb_model_fetch(mi.ScalarColor3f(*map(float, c))))
                                 for c in rgb / scale[:, None]])
        wavelengths = mi.Spectrum(450.0, 520.0, 600.0, 680.0)
        want = np.asarray(mi.srgb_model_eval(mi.Vector3f(coefficients.T.astype(np.float32)), wavelengths)).T
        want = want * scale[:, None]
        si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
        si.wi = mi.Vector3f(wi.T)
        si.wavelengths = wavelengths
        got = np.asarray(mi.load_dict(merl(path)).eval(mi.BSDFContext(), si, mi.Vector3f(wo.T))).T / wo[:, 2:]
    finally:
        use_variant("llvm_ad_rgb")
    close = np.all(np.abs(got - want) <= 2e-3 * want + 1e-6, axis=1)
    assert np.mean(close) > 0.99, np.abs(got - want).max()
    assert np.ptp(got, axis=1).max() > 0.1 * got.max()  # a coloured table: the spectra are not flat


# ---------------------------------------------------------------- test08: the CLI


SCENE_XML = """<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/>
      <rfilter type="box"/></film>
  </sensor>
  <emitter type="constant"/>
  <shape type="sphere"><bsdf type="merl"><string name="filename" value="{name}"/></bsdf></shape>
</scene>
"""


def test08_cli_render_names_a_bad_merl_file(tmp_path, capsys):
    """``pbrmodels render`` of a scene whose merl file is truncated: one line, exit 2, no output."""
    from pbrmodels.shell import cli

    _write_raw(tmp_path / "m.binary", cut=8)
    scene = tmp_path / "scene.xml"
    scene.write_text(SCENE_XML.format(name="m.binary"))
    out = tmp_path / "out" / "m.exr"
    code = cli.main(["render", str(scene), "--spp", "4", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and not out.exists() and not out.parent.exists()
    assert "\n" not in err and str(tmp_path / "m.binary") in err and "is truncated" in err, err
