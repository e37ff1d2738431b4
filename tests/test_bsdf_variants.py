"""Plugins in spectral variants, Torrance–Sparrow's Fresnel against Mitsuba's
own conductor, and parameter updates through ``mi.traverse``."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from conftest import use_variant

ALL_VARIANTS = ["scalar_rgb", "scalar_spectral", "llvm_ad_rgb", "llvm_ad_spectral"]
WAVELENGTHS = [420.0, 510.0, 580.0, 660.0]


def _si(cos_theta: float):
    s = math.sqrt(1 - cos_theta ** 2)
    si = mi.SurfaceInteraction3f() if mi.variant().startswith("scalar") else dr.zeros(mi.SurfaceInteraction3f, 1)
    si.wi = mi.Vector3f(s, 0.0, cos_theta)
    if mi.is_spectral:
        si.wavelengths = mi.UnpolarizedSpectrum(WAVELENGTHS)
    return si


def _values(x):
    return np.asarray(x, np.float64).reshape(-1)


@pytest.mark.parametrize("v", ALL_VARIANTS)
@pytest.mark.parametrize("kind", ["phong", "blinnphong", "torrance_sparrow"])
def test_plugins_run_in_every_variant(v, kind):
    use_variant(v)
    bsdf = mi.load_dict({"type": kind, "kd": 0.3, "ks": 0.6})
    si = _si(0.8)
    ctx = mi.BSDFContext()
    wo = mi.Vector3f(-0.6, 0.0, 0.8)
    value, pdf = bsdf.eval_pdf(ctx, si, wo)
    assert np.all(_values(value) > 0) and _values(pdf)[0] > 0
    bs, weight = bsdf.sample(ctx, si, 0.3, mi.Point2f(0.4, 0.7))
    assert np.all(np.isfinite(_values(weight))) and np.all(_values(weight) >= 0)
    assert _values(value).size == (4 if mi.is_spectral else 3)


@pytest.mark.parametrize("v", ALL_VARIANTS)
@pytest.mark.parametrize("material", ["Cu", "Au", "Al", "none"])
def test_material_fresnel_is_mitsubas_conductor(v, material):
    """F of ``material`` equals what Mitsuba's smooth ``conductor`` reflects at
    the same angle: same IOR files, same RGB / spectral conversion."""
    use_variant(v)
    from pbrmodels.plugins.fresnel import ConductorFresnel

    ours = ConductorFresnel.preset(material, "torrance_sparrow")
    conductor = mi.load_dict({"type": "conductor", "material": material})
    for cos_theta in (1.0, 0.7, 0.3, 0.05):
        si = _si(cos_theta)
        _, weight = conductor.sample(mi.BSDFContext(), si, 0.5, mi.Point2f(0.5, 0.5))
        F = ours.eval(si, mi.Float(cos_theta))
        np.testing.assert_allclose(_values(F), _values(weight), rtol=2e-5, atol=1e-7)


def test_dielectric_eta_accepts_ior_names(scalar):
    bsdf = mi.load_dict({"type": "torrance_sparrow", "eta": "water"})
    assert np.asarray(mi.traverse(bsdf)["eta"]).reshape(-1)[0] == pytest.approx(1.333 / 1.000277, rel=1e-3)


def test_rgb_lists_for_conductor_index(llvm):
    a = mi.load_dict({"type": "torrance_sparrow", "eta": [0.2, 0.9, 1.1], "k": [3.9, 2.4, 2.1]})
    si = _si(0.9)
    F = _values(a.m_fresnel.eval(si, mi.Float(0.9)))
    expected = [mi.fresnel_conductor(mi.Float(0.9), mi.Complex2f(e, k))[0]
                for e, k in zip([0.2, 0.9, 1.1], [3.9, 2.4, 2.1])]
    np.testing.assert_allclose(F, expected, rtol=1e-5)


def test_traverse_update_changes_the_result(llvm):
    bsdf = mi.load_dict({"type": "blinnphong", "kd": 0.2, "ks": 0.5, "n": 50.0})
    params = mi.traverse(bsdf)
    si = _si(0.9)
    wo = mi.Vector3f(-math.sqrt(1 - 0.81), 0.0, 0.9)
    before = _values(bsdf.eval(mi.BSDFContext(), si, wo))
    params["ks.value"] = mi.Float(0.25)
    params["n"] = mi.Float(100.0)
    params.update()
    after = _values(bsdf.eval(mi.BSDFContext(), si, wo))
    # at the mirror direction the lobe scales by ks·c(n): recompute both by hand
    from pbrmodels.reference import blinn_phong_normalization

    kd_term = 0.2 / math.pi * 0.9
    ratio = (after[0] - kd_term) / (before[0] - kd_term)
    expected = 0.25 * float(blinn_phong_normalization(100.0)) / (0.5 * float(blinn_phong_normalization(50.0)))
    assert ratio == pytest.approx(expected, rel=1e-4)


@pytest.mark.parametrize("v", ["scalar_spectral", "llvm_ad_spectral"])
def test_spectral_validation_checks_values_not_coefficients(v, caplog):
    """In spectral variants an RGB texture stores upsampling coefficients
    (some negative); validation evaluates the spectrum instead."""
    use_variant(v)
    with caplog.at_level("WARNING", logger="pbrmodels"):
        mi.load_dict({"type": "phong", "kd": [0.02, 0.6, 0.05], "ks": 0.2})
        mi.load_dict({"type": "phong", "kd": {"type": "rgb", "value": [0.3, 0.2, 0.1]}, "ks": 0.2})
    assert not caplog.records
    with caplog.at_level("WARNING", logger="pbrmodels"):
        mi.load_dict({"type": "phong", "kd": [0.02, 0.9, 0.05], "ks": 0.5})
    # about the RGB given (0.52, 1.4, 0.55), not the upsampled spectrum's peak
    assert [r.message.count("exceeds 1") for r in caplog.records] == [1]
    assert "[0.52, 1.4, 0.55]" in caplog.records[0].message
    caplog.clear()
    with caplog.at_level("WARNING", logger="pbrmodels"):  # an RGB pair summing to exactly 1: no warning
        mi.load_dict({"type": "phong", "kd": {"type": "rgb", "value": [0.5, 0.3, 0.2]},
                      "ks": {"type": "rgb", "value": [0.5, 0.7, 0.8]}})
        mi.load_dict({"type": "phong", "kd": [0.02, 0.9, 0.05], "ks": 0.5})  # warned once already
    assert not caplog.records
    with pytest.raises(Exception, match=r"'ks'.*outside the allowed range \[0, 1\]"):
        mi.load_dict({"type": "blinnphong", "ks": [0.2, 1.3, 0.2]})


@pytest.mark.parametrize("v", ["scalar_spectral", "llvm_ad_spectral"])
def test_spectral_checkerboard_parameters_load_and_are_checked(v):
    """A spatially varying texture without ``max()`` (Mitsuba's checkerboard)
    is checked at a uv grid in spectral variants, where it used to fail with
    "Texture::max(): not implemented" (found by the integrator matrix)."""
    from pbrmodels.plugins.params import grid_samples

    use_variant(v)
    checker = {"type": "checkerboard", "color0": {"type": "rgb", "value": [0.5, 0.5, 0.5]},
               "color1": {"type": "rgb", "value": [0.25, 0.25, 0.25]}}
    mi.load_dict({"type": "phong", "kd": checker, "ks": 0.2})
    values = grid_samples(mi.load_dict(checker), size=8)
    assert values.size == 64 * 48  # every grid point at every check wavelength
    # both squares appear, each a flat spectrum at its gray
    assert np.isclose(values.max(), 0.5, atol=0.02) and np.isclose(values.min(), 0.25, atol=0.02)
    bright = {**checker, "color1": {"type": "srgb", "color": [0.9, 0.9, 0.9]}}
    with pytest.raises(Exception, match=r"'ks'.*outside the allowed range \[0, 1\]"):
        mi.load_dict({"type": "phong", "kd": 0.1, "ks": {**bright, "color0": {"type": "spectrum", "value": 1.5}}})


@pytest.mark.parametrize("v", ["scalar_spectral_polarized", "llvm_ad_spectral_polarized"])
def test_polarized_variants_return_depolarizers_as_mitsubas_diffuse(v):
    """In a polarized variant each reflector of ours returns, from eval and sample, the
    Mueller matrix of an ideal depolarizer (M₀₀ = f cos θo, every other entry 0), as
    Mitsuba's unpolarized BSDFs do; f·I would carry the light's polarization on in
    whatever frame the BSDF's local coordinates happen to use."""
    from pbrmodels.plugins.bsdfs import BSDFS

    use_variant(v)
    try:
        for kind in sorted(set(BSDFS) - {"merl"}):  # merl refuses polarized variants
            bsdf = mi.load_dict({"type": kind})
            si = _si(0.8)
            wo = mi.Vector3f(-0.5, 0.1, 0.86)
            value = np.asarray(bsdf.eval(mi.BSDFContext(), si, wo), np.float64).reshape(4, 4, -1)
            _, weight = bsdf.sample(mi.BSDFContext(), si, 0.9, mi.Point2f(0.4, 0.7))
            weight = np.asarray(weight, np.float64).reshape(4, 4, -1)
            for name, m in (("eval", value), ("sample weight", weight)):
                assert np.all(m[0, 0] > 0), (kind, name, m[0, 0])
                rest = m.copy()
                rest[0, 0] = 0
                assert np.all(rest == 0), (kind, name, "not a depolarizer")
    finally:
        use_variant("llvm_ad_rgb")
