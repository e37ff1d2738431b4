"""The kt_transparent plugin: the seeds' I = (1 − kt)·I_refl + kt·I_trans.

test01 create / XML, test02 eval vs the JAX reference (1 − kt)·lobe, test03
chi² on the reflection part, test04 sampling weights and the null part,
test05 energy ≤ 1, test06 null transmission and contexts, test07 shadows in
volpath, test08 bad parameters, test09 parameter updates, test10 no NaN.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from helpers import albedo_grid, bsdf_eval_pdf, bsdf_sample, random_directions, reference_f
from test_bsdfs import equatorial_domain

LOBES = ["phong", "blinnphong"]


def random_params(lobe: str, rng) -> dict:
    kd = rng.uniform(0, 0.5, 3)
    ks = rng.uniform(0, 0.5, 3)
    return {"type": "kt_transparent", "lobe": lobe, "kt": rng.uniform(0, 1, 3).tolist(),
            "kd": kd.tolist(), "ks": ks.tolist(), "n": float(np.exp(rng.uniform(0, math.log(300))))}


def lobe_params(params: dict) -> dict:
    """The lobe's own dictionary (what kt_transparent wraps)."""
    return {"type": params.get("lobe", "blinnphong"),
            **{k: v for k, v in params.items() if k not in ("type", "lobe", "kt")}}


def _si(wi: np.ndarray):
    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = mi.Vector3f(wi[:, 0], wi[:, 1], wi[:, 2])
    return si


# ---------------------------------------------------------------- test01: create

@pytest.mark.parametrize("lobe", LOBES)
def test01_create(variant, lobe):
    bsdf = mi.load_dict({"type": "kt_transparent", "lobe": lobe, "kt": 0.7})
    assert isinstance(bsdf, mi.BSDF)
    assert bsdf.component_count() == 3
    assert mi.has_flag(bsdf.flags(0), mi.BSDFFlags.DiffuseReflection)
    assert mi.has_flag(bsdf.flags(1), mi.BSDFFlags.GlossyReflection)
    null = bsdf.flags(2)
    assert mi.has_flag(null, mi.BSDFFlags.Null)
    assert mi.has_flag(null, mi.BSDFFlags.FrontSide) and mi.has_flag(null, mi.BSDFFlags.BackSide)
    assert mi.has_flag(bsdf.flags(), mi.BSDFFlags.Null)
    assert mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)  # emitter sampling stays on
    assert not mi.has_flag(bsdf.flags(), mi.BSDFFlags.DeltaTransmission)
    assert {"kt.value", "kd.value", "ks.value", "n"} <= set(mi.traverse(bsdf).keys())


def test01_create_from_xml_with_a_kt_texture(llvm):
    scene = mi.load_string("""
        <scene version="3.0.0">
            <shape type="sphere">
                <bsdf type="kt_transparent">
                    <string name="lobe" value="phong"/>
                    <texture type="checkerboard" name="kt">
                        <float name="color0" value="0.2"/>
                        <float name="color1" value="0.9"/>
                    </texture>
                    <rgb name="kd" value="0.2, 0.3, 0.4"/>
                    <float name="n" value="42"/>
                </bsdf>
            </shape>
        </scene>""")
    bsdf = scene.shapes()[0].bsdf()
    params = mi.traverse(bsdf)
    assert np.allclose(np.asarray(params["n"]).reshape(-1)[0], 42.0)
    si = dr.zeros(mi.SurfaceInteraction3f, 2)
    si.uv = mi.Point2f([0.25, 0.75], [0.25, 0.25])
    si.wi = mi.Vector3f(0, 0, 1)
    kt = np.asarray(bsdf.eval_null_transmission(si))[0]
    assert sorted(np.round(kt, 6)) == [0.2, 0.9]


# ---------------------------------------------------------------- test02: eval vs JAX

@pytest.mark.parametrize("lobe", LOBES)
def test02_eval_is_opacity_times_lobe(variant, lobe):
    rng = np.random.default_rng(2)
    sets, per_set = (4, 3000) if variant.startswith("llvm") else (2, 1000)
    worst = 0.0
    for _ in range(sets):
        params = random_params(lobe, rng)
        bsdf = mi.load_dict(params)
        wi, wo = random_directions(rng, per_set), random_directions(rng, per_set)
        value, pdf = bsdf_eval_pdf(bsdf, wi, wo)
        kt = np.asarray(params["kt"])
        expected = (1 - kt) * reference_f(lobe_params(params), wi, wo) * np.clip(wo[:, 2:3], 0, None)
        mask = expected > 1e-6
        assert mask.sum() > 0.15 * mask.size
        assert np.all(value[~mask] <= 1e-5 + 1e-3 * expected[~mask])
        worst = max(worst, float((np.abs(value[mask] - expected[mask]) / expected[mask]).max()))
        # pdf: the lobe's density times the probability 1 − mean(kt) of sampling it (front side)
        _, lobe_pdf = bsdf_eval_pdf(mi.load_dict(lobe_params(params)), wi, wo)
        front = wi[:, 2] > 0
        np.testing.assert_allclose(pdf[front], (1 - kt.mean()) * lobe_pdf[front], rtol=1e-5, atol=1e-7)
        assert np.all(pdf[~front] == 0)
    assert worst <= 1e-4, f"largest relative error {worst:.2e}"


# ---------------------------------------------------------------- test03: chi² on the reflection part

def reflection_adapter(params: dict, wi, p_t: float):
    """Like mitsuba.chi2.BSDFAdapter, restricted to the reflection branch of
    ``sample``: sample1 is mapped into [p_t, 1) (the lobe's share of the
    full sampler) and the pdf is the full ``pdf`` divided by 1 − p_t, so the
    mixture code of kt_transparent (rescaled sample1, the 1 − p_t factor) is
    what is tested."""
    def sample_functor(sample, *args):
        bsdf = mi.load_dict(params)
        si = _si_const(dr.width(sample), wi)
        s1 = p_t + sample[0] * (1.0 - p_t)
        bs, weight = bsdf.sample(mi.BSDFContext(), si, s1, mi.Vector2f(sample[1], sample[2]))
        w = dr.full(mi.Float, 1.0, dr.width(weight))
        w[dr.all(weight == 0)] = 0
        return bs.wo, w

    def pdf_functor(wo, *args):
        bsdf = mi.load_dict(params)
        return bsdf.pdf(mi.BSDFContext(), _si_const(dr.width(wo), wi), wo) / (1.0 - p_t)

    return sample_functor, pdf_functor


def _si_const(n, wi):
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = wi
    return si


CHI2_CASES = [(lobe, 40.0, theta) for lobe in LOBES for theta in (30.0, 75.0)] + [("phong", 600.0, 45.0)]


@pytest.mark.parametrize("lobe,n,theta_deg", CHI2_CASES)
def test03_chi2_reflection_part(llvm, lobe, n, theta_deg):
    from mitsuba.chi2 import ChiSquareTest

    params = {"type": "kt_transparent", "lobe": lobe, "kt": [0.2, 0.5, 0.8], "kd": 0.3, "ks": 0.6, "n": n}
    t = math.radians(theta_deg)
    sample_func, pdf_func = reflection_adapter(params, [math.sin(t), 0.0, math.cos(t)], p_t=0.5)
    sharp = n >= 500
    chi2 = ChiSquareTest(domain=equatorial_domain(), sample_func=sample_func, pdf_func=pdf_func,
                         sample_dim=3, res=201 if sharp else 101, ires=8 if sharp else 4,
                         sample_count=2_000_000 if sharp else 1_000_000)
    assert chi2.run(), chi2.messages


# ---------------------------------------------------------------- test04: sampling

@pytest.mark.parametrize("lobe", LOBES)
def test04_sample_weights_and_null_part(llvm, lobe):
    params = {"type": "kt_transparent", "lobe": lobe, "kt": [0.1, 0.4, 0.7], "kd": 0.35, "ks": 0.6, "n": 60.0}
    bsdf = mi.load_dict(params)
    kt = np.asarray(params["kt"])
    t = math.radians(40.0)
    wi = np.array([math.sin(t), 0.0, math.cos(t)], np.float32)
    count = 1 << 19
    rng = np.random.default_rng(4)
    s1 = rng.random(count).astype(np.float32)
    s2 = rng.random((count, 2)).astype(np.float32)
    wis = np.repeat(wi[None], count, 0)
    bs, weight = bsdf.sample(mi.BSDFContext(), _si(wis), mi.Float(s1), mi.Point2f(s2[:, 0], s2[:, 1]))
    weight = np.asarray(weight, np.float64).T
    wo = np.asarray(bs.wo, np.float64).T
    null = np.asarray(bs.sampled_type) == int(mi.BSDFFlags.Null)

    # the straight-through part: picked with probability mean(kt), wo = −wi, weight kt / mean(kt)
    assert abs(null.mean() - kt.mean()) < 5 * math.sqrt(kt.mean() * (1 - kt.mean()) / count)
    np.testing.assert_allclose(wo[null], -wis[null], atol=0)
    np.testing.assert_allclose(weight[null], np.broadcast_to(kt / kt.mean(), weight[null].shape), rtol=1e-6)
    assert np.all(np.asarray(bs.sampled_component)[null] == 2)
    assert np.all(np.asarray(bs.pdf)[null] == pytest.approx(kt.mean()))
    assert np.all(np.asarray(bs.eta)[null] == 1.0)

    # the mean weight is the albedo: kt + (1 − kt)·lobe albedo
    mc = weight.mean(0)
    mc_err = weight.std(0) / math.sqrt(count)
    lobe_albedo = albedo_grid(mi.load_dict(lobe_params(params)), wi, 1024, 2048)
    expected = kt + (1 - kt) * lobe_albedo
    assert np.all(np.abs(mc - expected) <= 5 * mc_err + 2e-3 * expected), (mc, expected, mc_err)
    # reflected samples carry eval / pdf
    value, pdf = bsdf_eval_pdf(bsdf, wis[~null][:2000], wo[~null][:2000].astype(np.float32))
    ok = pdf > 0
    np.testing.assert_allclose(weight[~null][:2000][ok], value[ok] / pdf[ok, None], rtol=1e-4)


def test04_back_side_only_transmits(llvm):
    bsdf = mi.load_dict({"type": "kt_transparent", "kt": 0.3, "kd": 0.5, "ks": 0.5})
    wi = np.tile(np.array([[0.2, 0.1, -0.97]], np.float32), (4096, 1))
    rng = np.random.default_rng(41)
    wo, weight, pdf = bsdf_sample(bsdf, wi, rng.random(4096).astype(np.float32),
                                  rng.random((4096, 2)).astype(np.float32))
    np.testing.assert_allclose(wo, -wi, atol=0)
    np.testing.assert_allclose(weight, 0.3, rtol=1e-6)
    value, pdf = bsdf_eval_pdf(bsdf, wi, random_directions(rng, 4096))
    assert np.all(value == 0) and np.all(pdf == 0)


# ---------------------------------------------------------------- test05: energy

@pytest.mark.parametrize("lobe", LOBES)
def test05_albedo_at_most_one(llvm, lobe):
    rng = np.random.default_rng(5)
    for _ in range(3):
        kd = rng.uniform(0, 1, 3)
        params = {"type": "kt_transparent", "lobe": lobe, "kt": rng.uniform(0, 1, 3).tolist(), "kd": kd.tolist(),
                  "ks": ((1 - kd) * rng.uniform(0.95, 1.0)).tolist(), "n": float(rng.uniform(1, 300))}
        bsdf = mi.load_dict(params)
        for theta_deg in (0.0, 45.0, 80.0, 89.0):
            t = math.radians(theta_deg)
            reflected = albedo_grid(bsdf, np.array([math.sin(t), 0, math.cos(t)], np.float32), 384, 768)
            total = reflected + np.asarray(params["kt"])  # + the straight-through kt
            assert np.all(total <= 1.0 + 2e-3), (params, theta_deg, total)


# ---------------------------------------------------------------- test06: null transmission, contexts

def test06_null_transmission_and_components(variant):
    bsdf = mi.load_dict({"type": "kt_transparent", "kt": [0.25, 0.5, 0.75], "kd": 0.4, "ks": 0.4})
    wi_front = np.array([[0.3, 0.0, 0.954]], np.float32)
    wi_back = -wi_front
    for wi in (wi_front, wi_back):
        si = _si(wi) if not variant.startswith("scalar") else _scalar_si(wi[0])
        np.testing.assert_allclose(np.asarray(bsdf.eval_null_transmission(si)).reshape(-1), [0.25, 0.5, 0.75])
    # eval holds no delta: the straight-through direction gets the (zero) lobe value only
    value, _ = bsdf_eval_pdf(bsdf, wi_front, -wi_front)
    assert np.all(value == 0)
    # component 2 alone: nothing to evaluate, every sample goes straight through
    ctx = mi.BSDFContext()
    ctx.component = 2
    wo = np.array([[-0.3, 0.0, 0.954]], np.float32)
    value, pdf = bsdf_eval_pdf(bsdf, wi_front, wo, ctx)
    assert np.all(value == 0) and np.all(pdf == 0)
    # the lobe's components alone: the pdf is the lobe's own
    ctx = mi.BSDFContext()
    ctx.component = 1
    _, pdf = bsdf_eval_pdf(bsdf, wi_front, wo, ctx)
    _, lobe_pdf = bsdf_eval_pdf(mi.load_dict({"type": "blinnphong", "kd": 0.4, "ks": 0.4}), wi_front, wo, ctx)
    np.testing.assert_allclose(pdf, lobe_pdf, rtol=1e-6)


def _scalar_si(wi):
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*map(float, wi))
    return si


# ---------------------------------------------------------------- test07: shadows

def _shadow_scene(integrator: str, bsdf: dict) -> dict:
    T = mi.ScalarTransform4f
    return {
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 40.0,
                   "to_world": T().look_at(origin=[0, 4, 0.01], target=[0, 0, 0], up=[0, 0, 1]),
                   "film": {"type": "hdrfilm", "width": 16, "height": 16, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent"}},
        "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(3), "bsdf": {"type": "diffuse"}},
        # a sheet over part of the view, facing down, between the light and the floor
        "sheet": {"type": "rectangle", "to_world": T().translate([-1.0, 1.0, 0]).rotate([1, 0, 0], 90).scale(1.0),
                  "bsdf": bsdf},
        "light": {"type": "point", "position": [-1.0, 3.0, 0.0], "intensity": {"type": "rgb", "value": 20.0}},
    }


def test07_volpath_shadow_is_kt_and_path_is_opaque(llvm):
    """volpath's shadow rays pass through the null part attenuated by kt;
    Mitsuba's path blocks them (documented limitation of Null surfaces).

    The sheet (seen from below: its back, so only the null part acts) hangs
    between the light and the floor; in the 16×16 view, columns 6–7 see the
    floor in its shadow only (kt), columns 9–14 see it through the sheet
    as well (kt²); columns 0–4 are lit directly."""
    sheet = {"type": "kt_transparent", "kt": [0.2, 0.5, 0.8], "kd": 0.0, "ks": 0.0}
    shadowed = np.asarray(mi.render(mi.load_dict(_shadow_scene("volpath", sheet)), spp=4))
    free = np.asarray(mi.render(mi.load_dict(_shadow_scene("volpath", {"type": "null"})), spp=4))
    kt = np.array([0.2, 0.5, 0.8])
    rows = slice(2, 14)
    ratio = lambda cols: shadowed[rows, cols].mean((0, 1)) / free[rows, cols].mean((0, 1))  # noqa: E731
    np.testing.assert_allclose(ratio(slice(0, 5)), 1.0, rtol=1e-6)
    np.testing.assert_allclose(ratio(slice(6, 8)), kt, rtol=1e-3)
    np.testing.assert_allclose(ratio(slice(9, 15)), kt**2, rtol=1e-3)
    blocked = np.asarray(mi.render(mi.load_dict(_shadow_scene("path", sheet)), spp=4))
    assert blocked[rows, 6:15].max() == 0.0
    assert blocked[rows, 0:5].min() > 0.0


# ---------------------------------------------------------------- test08: bad parameters

BAD = [
    ({"kt": 1.5}, r"kt_transparent: parameter 'kt' = 1\.5 is outside the allowed range \[0, 1\]"),
    ({"kt": -0.1}, r"'kt' = -0\.1.*\[0, 1\]"),
    ({"kt": [0.2, 1.2, 0.2]}, r"'kt'.*1\.2.*\[0, 1\]"),
    ({"kt": float("nan")}, r"'kt' = nan"),
    ({"lobe": "lambert"}, r"'lobe' = 'lambert' is not one of the allowed lobes 'phong', 'blinnphong'"),
    ({"lobe": "phong", "eta": 0.0}, r"kt_transparent \(lobe 'phong'\).*'eta' = 0\.0.*\(0, ∞\)"),
    ({"lobe": "phong", "eta": -1.3}, r"'eta' = -1\.3.*\(0, ∞\)"),
    ({"lobe": "blinnphong", "eta": 1.5}, r"'eta'.*not a parameter of lobe 'blinnphong'"),
    ({"kd": 1.2}, r"kt_transparent \(lobe 'blinnphong'\).*'kd' = 1\.2"),
]


@pytest.mark.parametrize("params,message", BAD, ids=[str(i) for i in range(len(BAD))])
def test08_bad_parameters_name_the_problem(variant, params, message):
    with pytest.raises(Exception, match=message):
        mi.load_dict({"type": "kt_transparent", **params})


# ---------------------------------------------------------------- test09: parameter updates reach the lobe

def test09_traverse_updates_lobe_and_kt(llvm):
    rng = np.random.default_rng(9)
    params = {"type": "kt_transparent", "lobe": "blinnphong", "kt": 0.3, "kd": 0.1, "ks": 0.8, "n": 20.0}
    bsdf = mi.load_dict(params)
    p = mi.traverse(bsdf)
    p["n"] = 150.0
    p["kt.value"] = 0.6
    p.update()
    wi, wo = random_directions(rng, 2000, upper=True), random_directions(rng, 2000, upper=True)
    value, _ = bsdf_eval_pdf(bsdf, wi, wo)
    new = {**params, "n": 150.0}
    expected = 0.4 * reference_f(lobe_params(new), wi, wo) * wo[:, 2:3]
    np.testing.assert_allclose(value, expected, rtol=1e-4, atol=1e-7)


def test09_kt_is_differentiable(llvm):
    """d eval / d kt = −lobe (the opacity weight 1 − kt), by Dr.Jit AD."""
    rng = np.random.default_rng(91)
    params = {"type": "kt_transparent", "lobe": "phong", "kt": 0.3, "kd": 0.2, "ks": 0.6, "n": 25.0}
    bsdf = mi.load_dict(params)
    p = mi.traverse(bsdf)
    kt = mi.Float(0.3)
    dr.enable_grad(kt)
    p["kt.value"] = kt
    p.update()
    wi, wo = random_directions(rng, 1000, upper=True), random_directions(rng, 1000, upper=True)
    value = bsdf.eval(mi.BSDFContext(), _si(wi), mi.Vector3f(wo[:, 0], wo[:, 1], wo[:, 2]))
    total = dr.sum(value[0])
    dr.backward(total)
    lobe = reference_f(lobe_params(params), wi, wo)[:, 0] * wo[:, 2]
    assert float(dr.grad(kt)[0]) == pytest.approx(-lobe.sum(), rel=1e-4)


# ---------------------------------------------------------------- test10: no NaN

def test10_no_nan_at_the_edges(llvm):
    rng = np.random.default_rng(10)
    for kt in (0.0, 1.0, 0.5):
        bsdf = mi.load_dict({"type": "kt_transparent", "lobe": "phong", "kt": kt, "kd": 0.3, "ks": 0.7, "n": 1e4})
        wi = random_directions(rng, 1024)
        wi[:8] = [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0, 1, 0], [0.6, 0, 0.8], [0.6, 0, -0.8], [0, 0, 1], [1, 0, 0]]
        s1 = rng.random(1024).astype(np.float32)
        s1[:4] = [0.0, 1.0 - 1e-7, 0.5, 1e-8]
        wo, weight, pdf = bsdf_sample(bsdf, wi, s1, rng.random((1024, 2)).astype(np.float32))
        assert np.all(np.isfinite(wo)) and np.all(np.isfinite(weight)) and np.all(np.isfinite(pdf))
        assert np.all(weight >= 0)
        value, pdf = bsdf_eval_pdf(bsdf, wi, random_directions(rng, 1024))
        assert np.all(np.isfinite(value)) and np.all(np.isfinite(pdf))


# ---------------------------------------------------------------- test11: polarized variants

def test11_polarized_variant_scales_the_lobes_mueller_matrix():
    """In a polarized variant every value is a Mueller matrix: kt_transparent's is
    (1 − kt) times its lobe's, entry for entry, its transmission kt·I, and a render under
    ``stokes`` gives finite S0 (the kt factors were broadcast over the entries, which failed)."""
    from conftest import use_variant

    use_variant("scalar_spectral_polarized")
    try:
        bsdf = mi.load_dict({"type": "kt_transparent", "kt": 0.3})
        lobe = mi.load_dict({"type": "blinnphong"})
        si = mi.SurfaceInteraction3f()
        si.wi, si.sh_frame = mi.Vector3f(0.3, 0.0, 0.954), mi.Frame3f(mi.Vector3f(0, 0, 1))
        ctx, wo = mi.BSDFContext(), mi.Vector3f(-0.2, 0.1, 0.97)
        value, pdf = bsdf.eval_pdf(ctx, si, wo)
        assert isinstance(value, mi.Spectrum) and pdf > 0
        np.testing.assert_allclose(np.array(value), 0.7 * np.array(lobe.eval(ctx, si, wo)), rtol=1e-6)
        through, weight = bsdf.sample(ctx, si, 0.1, mi.Point2f(0.3, 0.4))
        assert through.sampled_type == int(mi.BSDFFlags.Null) and isinstance(weight, mi.Spectrum)
        np.testing.assert_allclose(np.array(weight), np.array(mi.Spectrum(1.0)), atol=1e-6)  # kt / P(through)
        reflected, weight = bsdf.sample(ctx, si, 0.9, mi.Point2f(0.3, 0.4))
        assert reflected.sampled_type != int(mi.BSDFFlags.Null) and isinstance(weight, mi.Spectrum)

        use_variant("llvm_ad_spectral_polarized")
        scene = mi.load_dict({**_shadow_scene("path", {"type": "kt_transparent", "kt": 0.5}),
                              "integrator": {"type": "stokes", "integrator": {"type": "path", "max_depth": 3}}})
        image = np.array(mi.render(scene, spp=4))
        assert np.isfinite(image).all() and image[..., 0].mean() > 0
    finally:
        use_variant("llvm_ad_rgb")
