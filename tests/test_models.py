"""A model written once (pbrmodels.models): the registry, the checks of a
definition, one formula evaluated alike by JAX, Dr.Jit and NumPy, the
generated plugin beside the hand-written ones, and a user's model file,
written here at test time as a user would, through every command.

test01 the registry and the definitions, test02 no module names a model,
test03 one eval in JAX and Dr.Jit, test04 hand-written = generated,
test05 a user's file: plugin, validate, render, fit, fit-sweep, explore and
Dask, test06 the namespaces.
"""

from __future__ import annotations

import ast
import json
import math
import textwrap
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

from helpers import bsdf_eval_pdf, random_directions, reference_f

import pbrmodels
from pbrmodels.models import registry
from pbrmodels.models.base import SAMPLING_LOBES, Fresnel, Parameter

ROOT = Path(__file__).resolve().parent.parent

#: The issue's example, as a user writes it (isotropic Ward 1992, its original normalization).
WARD = '''
import pbrmodels

class WardIsotropic(pbrmodels.Model):
    """Isotropic Ward (1992)."""
    name = "ward_iso"                        # the Mitsuba plugin name
    parameters = {
        "kd": pbrmodels.Parameter(0.2, 0.0, 1.0, color=True),
        "ks": pbrmodels.Parameter(0.1, 0.0, 1.0, color=True),
        "alpha": pbrmodels.Parameter(0.2, 1e-3, 1.0),
    }
    sampling = ("beckmann", "alpha")         # optional; the default is ("cosine", None)

    def eval(self, xp, p, wi, wo):
        """f(wi, wo), without cos θo."""
        hx, hy, hz = wi.x + wo.x, wi.y + wo.y, wi.z + wo.z
        a2 = p["alpha"] * p["alpha"]
        lobe = xp.exp(-(hx * hx + hy * hy) / (hz * hz * a2)) / (4 * xp.pi * a2 * xp.sqrt(wi.z * wo.z))
        return p["kd"] / xp.pi + p["ks"] * lobe
'''

#: Blinn-Phong written by a user from Giesen's normalization, to be held to the built-in.
USER_BLINN_PHONG = '''
import pbrmodels

class MyBlinnPhong(pbrmodels.Model):
    """Blinn-Phong, normalized (Giesen 2009), written from the paper."""
    name = "my_blinnphong"
    parameters = {
        "kd": pbrmodels.Parameter(0.5, 0.0, 1.0, color=True),
        "ks": pbrmodels.Parameter(0.2, 0.0, 1.0, color=True),
        "n": pbrmodels.Parameter(30.0, 0.5, 3.0e4),
    }
    sampling = ("blinnphong", "n")

    def eval(self, xp, p, wi, wo):
        h = xp.normalize(wi + wo)
        n = p["n"]
        c = (n + 2) * (n + 4) / (8 * xp.pi * (xp.power(2.0, -n / 2) + n))
        return p["kd"] / xp.pi + p["ks"] * c * xp.power(xp.maximum(h.z, 0.0), n)
'''


@pytest.fixture(scope="module")
def model_files(tmp_path_factory):
    """The user's model files, written now (none is shipped) and registered."""
    folder = tmp_path_factory.mktemp("user-models")
    files = {"ward": folder / "ward.py", "blinn": folder / "my_blinnphong.py"}
    files["ward"].write_text(WARD)
    files["blinn"].write_text(USER_BLINN_PHONG)
    for file in files.values():
        registry.load_models(str(file))
    yield files
    for name in ("ward_iso", "my_blinnphong"):
        registry.unregister_model(name)


def random_values(model, rng) -> dict:
    """Parameters of ``model`` drawn inside its fit range (log-uniform where it is log-scaled),
    diffuse + specular ≤ 1."""
    out = {}
    for key, p in model.numeric().items():
        lo, hi = p.fit_range
        if p.color:
            out[key] = rng.uniform(lo, min(hi, 0.5), 3).tolist()
        elif p.log_scale:
            out[key] = float(np.exp(rng.uniform(math.log(lo), math.log(min(hi, 500.0)))))
        else:
            out[key] = float(rng.uniform(lo, hi))
    return out


# ---------------------------------------------------------------- test01: the registry

def test01_builtins_are_definitions_in_files_of_their_own():
    models = registry.models()
    assert list(models)[:5] == ["lambert", "phong", "phong_1975", "blinnphong", "torrance_sparrow"]
    modules = {type(m).__module__ for m in models.values() if m.builtin}
    assert len(modules) == len([m for m in models.values() if m.builtin]), "one file per built-in"
    for name, model in models.items():
        for key, p in model.numeric().items():
            assert p.low <= p.default <= p.high, (name, key)
        assert model.title()


def test01_unknown_model_is_one_line():
    with pytest.raises(pbrmodels.UserError, match=r"unknown model 'nosuch'; choose from lambert, phong"):
        registry.get("nosuch")


def test01_the_public_api_has_the_model_names():
    for name in ("Model", "Parameter", "Fresnel", "Switch", "register_model", "load_models", "models"):
        assert name in pbrmodels.__all__
    assert pbrmodels.Model is pbrmodels.models.base.Model


# ---------------------------------------------------------------- test02: nobody else names a model

#: Source folders that may not name a model (data, docs, tests and each definition's own file may).
SOURCE_FOLDERS = ("pbrmodels", "plugins", "fits")

#: The same words meaning something else, in the files that use them so: the sampling lobes of the
#: model API (``sampling = ("phong", "n")``: Phong's and Blinn-Phong's cosine powers, named by their
#: lobes), and the OpenGL integrator's Phong shading (normal interpolation) and Phong specular term.
def _string_constants(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                  if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
                  and node.body and isinstance(node.body[0], ast.Expr)
                  and isinstance(node.body[0].value, ast.Constant)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            yield node.lineno, node.value


def _other_vocabularies() -> dict:
    """Words that are also model names but mean something else, each allowed only in the one
    module that defines its vocabulary: the sampling lobes a definition names ("phong": powers
    of R·V, "blinnphong": of N·H) and the OpenGL integrator's shading modes ("phong": normals
    interpolated per pixel)."""
    from pbrmodels.models.base import SAMPLING_LOBES
    from pbrmodels.plugins.integrators.local import SHADINGS, SPECULARS

    return {ROOT / "pbrmodels" / "models" / "base.py": set(SAMPLING_LOBES),
            ROOT / "plugins" / "integrators" / "local.py": set(SHADINGS) | set(SPECULARS)}


def test02_no_module_outside_a_definition_names_a_model():
    """Plugins, fits, the explorer and the CLI read the registry: none has a
    list of model names or a branch on one (the built-ins' names as string
    constants appear only in their own definition files)."""
    names = set(registry.builtin_names())
    own = {Path(__import__(type(m).__module__, fromlist=["_"]).__file__).resolve()
           for m in registry.models().values() if m.builtin}
    vocabularies = _other_vocabularies()
    found = []
    for folder in SOURCE_FOLDERS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path.resolve() in own:
                continue
            for line, value in _string_constants(path):
                if value in names and value not in vocabularies.get(path, ()):
                    found.append(f"{path.relative_to(ROOT)}:{line}: {value!r}")
    assert not found, "modules that name a model:\n" + "\n".join(found)


# ---------------------------------------------------------------- test03: one eval, JAX and Dr.Jit

def _generated(model):
    """The generated plugin of ``model`` (also for a built-in with a hand-written one), registered
    under a name of its own for the active variant."""
    from pbrmodels.plugins.bsdfs.generated import plugin_mixin
    from pbrmodels.plugins.variant_class import variant_class

    name = f"{model.name}_generated_test"
    mi.register_bsdf(name, variant_class(plugin_mixin(model), "BSDF"))
    return name


def drjit_eval(model, values: dict, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """The definition's eval traced by Dr.Jit (its namespace, llvm Float64 arrays), (N, 3):
    colours as Array3f64, a Fresnel term from the same shared terms in Dr.Jit."""
    from drjit.llvm.ad import Array3f64, Float64

    from pbrmodels.models import vectorized
    from pbrmodels.models.base import Vec
    from pbrmodels.models.xp import drjit_namespace
    from pbrmodels.reference import terms

    xp = drjit_namespace()
    p = {}
    for key, par in model.numeric().items():
        value = values.get(key, par.default)
        p[key] = Array3f64(*map(float, np.broadcast_to(np.asarray(value, float), 3))) if par.color \
            else Float64(float(value))
    p.update({key: bool(values.get(key, s.default)) for key, s in model.switches().items()})
    if model.fresnel() is not None:
        data = vectorized.fresnel_from_properties(model, values)
        arrays = {k: Array3f64(*map(float, np.asarray(v, float))) for k, v in data.leaves().items()}
        function = {"dielectric": lambda c: terms.fresnel_dielectric(xp, c, arrays["eta"]),
                    "conductor": lambda c: terms.fresnel_conductor(xp, c, arrays["eta"], arrays["k"]),
                    "schlick": lambda c: terms.fresnel_schlick(xp, c, arrays["F0"])}[data.kind]
        p[model.fresnel()[0]] = function

    def vec(a):
        return Vec(Float64(a[:, 0]), Float64(a[:, 1]), Float64(a[:, 2]))

    f = model.eval(xp, p, vec(np.asarray(wi, float)), vec(np.asarray(wo, float)))
    count = len(wi)
    if isinstance(f, Array3f64):
        return np.stack([np.broadcast_to(np.asarray(f[i]), (count,)) for i in range(3)], axis=-1)
    return np.broadcast_to(np.broadcast_to(np.asarray(Float64(f)), (count,))[:, None], (count, 3))


def _eval_agreement(model, values: dict, count: int, rng) -> float:
    """Largest relative difference of the Dr.Jit-traced eval and the JAX one (both float64),
    where f exceeds 1e-6, at ``count`` random pairs."""
    wi, wo = random_directions(rng, count, upper=True), random_directions(rng, count, upper=True)
    wi, wo = wi.astype(np.float64), wo.astype(np.float64)
    expected = reference_f(model.bsdf(values), wi, wo)
    value = drjit_eval(model, values, wi, wo)
    mask = expected > 1e-6
    assert mask.mean() > 0.1
    return float(np.max(np.abs(value[mask] - expected[mask]) / expected[mask]))


def _plugin_agreement(model, values: dict, plugin_type: str | None, count: int, rng) -> float:
    """Largest relative difference of a plugin's eval (``plugin_type``, or the model's own
    dictionary when None; float32) and the JAX formula times cos θo, where the value
    exceeds 1e-6, at ``count`` random pairs."""
    own = model.bsdf(values)
    bsdf = mi.load_dict(own if plugin_type is None else {**values, "type": plugin_type})
    wi, wo = random_directions(rng, count, upper=True), random_directions(rng, count, upper=True)
    value, _ = bsdf_eval_pdf(bsdf, wi, wo)
    expected = reference_f(own, wi, wo) * wo[:, 2:3]
    mask = expected > 1e-6
    assert mask.mean() > 0.1
    return float(np.max(np.abs(value[mask] - expected[mask]) / expected[mask]))


def _fresnel_properties(model, rng) -> dict:
    if model.fresnel() is None:
        return {}
    return [{"material": "Cu"}, {"eta": 1.6}, {"F0": [0.9, 0.5, 0.3]}, {"eta": 0.4, "k": 3.0}][rng.integers(4)]


#: The float32 plugin against the float64 formula, relative, where f > 1e-6 (DESIGN.md, validation 1):
#: a cosine power xⁿ turns x's float32 rounding (6e-8) into n times that, 3e-5 at the n = 500 the
#: random parameters reach, so 1e-5 is out of reach in float32 (phong, blinnphong and
#: torrance_sparrow measured 1.2e-5 to 1.3e-5 on this machine).
AGREEMENT = 1e-4


@pytest.mark.parametrize("name", registry.builtin_names())
def test03_eval_agrees_between_jax_and_drjit(llvm, name):
    """The same eval, traced by Dr.Jit and by JAX, agrees to 1e-5 relative on 10⁴ random
    pairs and parameters (both in double precision: the formula, not float32, is compared);
    the plugins in float32 — the generated one and the model's own (hand-written, or the one
    its dictionaries load as) — hold to it within :data:`AGREEMENT`, as every plugin does (test_bsdfs)."""
    rng = np.random.default_rng(3)
    model = registry.get(name)
    generated = _generated(model)
    worst = {"Dr.Jit": 0.0, "generated plugin": 0.0, "own plugin": 0.0}
    for _ in range(5):
        values = {**random_values(model, rng), **_fresnel_properties(model, rng)}
        worst["Dr.Jit"] = max(worst["Dr.Jit"], _eval_agreement(model, values, 2000, rng))
        worst["generated plugin"] = max(worst["generated plugin"], _plugin_agreement(model, values, generated, 400, rng))
        worst["own plugin"] = max(worst["own plugin"], _plugin_agreement(model, values, None, 400, rng))
    assert worst["Dr.Jit"] <= 1e-5, worst
    assert worst["generated plugin"] <= AGREEMENT and worst["own plugin"] <= AGREEMENT, worst


def test03_user_models_agree_between_jax_and_drjit(llvm, model_files):
    rng = np.random.default_rng(4)
    for name in ("ward_iso", "my_blinnphong"):
        model = registry.get(name)
        for _ in range(5):
            values = random_values(model, rng)
            assert _eval_agreement(model, values, 2000, rng) <= 1e-5, values
            assert _plugin_agreement(model, values, None, 400, rng) <= AGREEMENT, values


def test03_scalar_variant_uses_numpy(scalar, model_files):
    """In scalar variants the generated plugin evaluates the formula in NumPy float64, per call:
    the same values as the JAX formula, no exception at a division by zero."""
    rng = np.random.default_rng(5)
    model = registry.get("ward_iso")
    assert _plugin_agreement(model, {"alpha": 0.3, "kd": 0.1, "ks": 0.6}, None, 300, rng) <= 1e-5


# ---------------------------------------------------------------- test04: hand-written = generated

@pytest.mark.parametrize("name", [n for n in registry.builtin_names()
                                  if registry.get(n).plugin and ":" in registry.get(n).plugin])
def test04_hand_written_plugin_is_the_generated_one(llvm, name):
    """A hand-written plugin hangs off its definition: same eval as the generated plugin,
    same parameters through mi.traverse, the same refusal of a value out of range."""
    rng = np.random.default_rng(6)
    model = registry.get(name)
    generated = _generated(model)
    for _ in range(3):
        params = {**random_values(model, rng), **_fresnel_properties(model, rng)}
        a, b = mi.load_dict({"type": name, **params}), mi.load_dict({"type": generated, **params})
        wi, wo = random_directions(rng, 3000, upper=True), random_directions(rng, 3000, upper=True)
        va, _ = bsdf_eval_pdf(a, wi, wo)
        vb, _ = bsdf_eval_pdf(b, wi, wo)
        mask = va > 1e-6
        assert np.max(np.abs(va[mask] - vb[mask]) / va[mask]) <= 1e-4  # two float32 evaluations of one formula
        numeric = set(model.numeric())
        assert {k.split(".")[0] for k in mi.traverse(a).keys()} >= numeric
        assert {k.split(".")[0] for k in mi.traverse(b).keys()} >= numeric
    for key, p in model.numeric().items():
        for plugin in (name, generated):
            with pytest.raises(Exception, match=rf"'{key}' = .* outside the allowed range"):
                mi.load_dict({"type": plugin, key: p.low - 1.0})


@pytest.mark.parametrize("name", ["phong_1975", "blinnphong"])
def test04_light_tracing_evaluates_the_adjoint(variant, name):
    """In TransportMode.Importance (a light tracer: si.wi to the light, wo to the camera) a
    plugin returns its adjoint, f(wo, wi) cos θo, the hand-written and the generated alike:
    for Phong's 1975 W(i) (not reciprocal) that is its Radiance value with the directions
    exchanged, times cos θo / cos θi; a reciprocal model is its own adjoint."""
    rng = np.random.default_rng(8)
    model = registry.get(name)
    params = {**random_values(model, rng), **_fresnel_properties(model, rng)}
    hand_written = "phong" if name == "phong_1975" else name  # Phong 1975 is phong with eta
    loaded = [mi.load_dict({"type": _generated(model), **params}), mi.load_dict({"type": hand_written, **params})]
    wi, wo = random_directions(rng, 400, upper=True), random_directions(rng, 400, upper=True)
    importance = mi.BSDFContext(mi.TransportMode.Importance)
    for bsdf in loaded:
        adjoint, _ = bsdf_eval_pdf(bsdf, wi, wo, importance)
        radiance, _ = bsdf_eval_pdf(bsdf, wi, wo)
        exchanged, _ = bsdf_eval_pdf(bsdf, wo, wi)
        expected = exchanged * (wo[:, 2] / wi[:, 2])[:, None]
        np.testing.assert_allclose(adjoint, expected, rtol=2e-4, atol=1e-6)
        if model.reciprocal:
            np.testing.assert_allclose(adjoint, radiance, rtol=2e-4, atol=1e-6)
        else:
            assert np.max(np.abs(adjoint - radiance)) > 1e-2  # the case the adjoint is for


# ---------------------------------------------------------------- test05: a user's model file

def test05_a_user_model_is_a_plugin(llvm, model_files):
    bsdf = mi.load_dict({"type": "ward_iso", "kd": [0.3, 0.2, 0.1], "alpha": 0.15})
    assert mi.has_flag(bsdf.flags(), mi.BSDFFlags.GlossyReflection)
    params = mi.traverse(bsdf)
    assert {"kd.value", "ks.value", "alpha"} <= set(params.keys())
    params["alpha"] = 0.3
    params.update()
    with pytest.raises(Exception, match=r"'alpha' = 2.0 set through params.update\(\) is outside"):
        params["alpha"] = 2.0
        params.update()
    si = mi.SurfaceInteraction3f()
    assert np.allclose(np.asarray(bsdf.eval_diffuse_reflectance(si)).ravel(), [0.3, 0.2, 0.1])
    scene = mi.load_string(f"""<scene version="3.0.0"><shape type="sphere">
        <bsdf type="ward_iso"><float name="alpha" value="0.25"/></bsdf></shape></scene>""")
    assert np.isclose(np.asarray(mi.traverse(scene.shapes()[0].bsdf())["alpha"]).ravel()[0], 0.25)


def test05_a_user_model_validates(model_files, tmp_path, capsys):
    from pbrmodels.shell import cli

    code = cli.main(["validate", '{"type": "ward_iso", "alpha": 0.1}', "--model", str(model_files["ward"]),
                     "--quick"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "all checks passed (11 passed" in out.out


def test05_fit_json_loads_back_and_records_optimistix(llvm, model_files, tmp_path, capsys):
    from pbrmodels.shell import cli

    out = tmp_path / "fit.json"
    reference = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"}
    code = cli.main(["fit", f"{model_files['ward']}:WardIsotropic", "--reference", json.dumps(reference),
                     "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    result = json.loads(out.read_text())
    assert result["model"] == "ward_iso" and result["solver"] == "optimistix.LevenbergMarquardt"
    assert result["model_source"] == str(model_files["ward"].resolve())
    assert result["converged"]
    # Ward's α fits Beckmann's α (the same exp(−tan²θh/α²) lobe) within 15 %.
    assert abs(result["params"]["alpha"] / 0.2 - 1.0) < 0.15
    assert isinstance(mi.load_dict(result["bsdf"]), mi.BSDF)


def test05_user_blinn_phong_fits_as_the_built_in(llvm, model_files):
    """A user's Blinn-Phong, fitted by optimistix, lands on the built-in's normal-equations
    fit: parameters within 1e-3 relative (or a loss no higher)."""
    reference = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.15, "material": "Au"}
    mine = pbrmodels.fit("my_blinnphong", reference)
    builtin = pbrmodels.fit("blinnphong", reference)
    assert mine["solver"] != builtin["solver"]
    assert _same_fit(mine, builtin), (mine["params"], builtin["params"], mine["loss"], builtin["loss"])


def _same_fit(a: dict, b: dict, rtol: float = 1e-3) -> bool:
    """Parameters within ``rtol`` relative (absolutely for values near 0), or ``a``'s loss no higher."""
    if a["loss"] <= b["loss"] * (1.0 + 1e-6):
        return True
    for key, value in b["params"].items():
        if isinstance(value, str):
            continue
        x, y = np.asarray(a["params"][key], float), np.asarray(value, float)
        if np.any(np.abs(x - y) > rtol * np.maximum(np.abs(y), 1e-3)):
            return False
    return True


def test05_render_fit_sweep_and_dask_with_a_user_model(model_files, cluster, tmp_path, capsys):
    """``render --model`` (in-process and on the session's 2 Dask workers, which load the file
    from the bytes the task carries), ``fit-sweep --model``: a scene and a sweep name the model."""
    from pbrmodels.images.exr import read_exr
    from pbrmodels.shell import cli

    scene = tmp_path / "ward_scene.xml"
    scene.write_text(textwrap.dedent("""\
        <scene version="3.0.0">
            <integrator type="path"><integer name="max_depth" value="2"/></integrator>
            <sensor type="perspective"><float name="fov" value="30"/>
                <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/></film>
            </sensor>
            <emitter type="point"><point name="position" x="2" y="2" z="3"/><rgb name="intensity" value="20"/></emitter>
            <shape type="sphere"><bsdf type="ward_iso"><float name="alpha" value="0.2"/></bsdf></shape>
        </scene>"""))
    images = {}
    for label, extra in (("here", []), ("dask", ["--scheduler", cluster.client.scheduler.address])):
        out = tmp_path / f"{label}.exr"
        code = cli.main(["render", str(scene), "--model", str(model_files["ward"]), "--spp", "16",
                         "--out", str(out), *extra])
        assert code == 0, capsys.readouterr().err
        images[label] = read_exr(out)[0][..., :3]
    assert images["here"].mean() > 0.01
    np.testing.assert_allclose(images["dask"], images["here"], rtol=1e-4, atol=1e-5)

    config = tmp_path / "sweep.json"
    config.write_text(json.dumps({"name": "ward", "models": ["ward_iso"], "references": [
        {"type": "roughconductor", "material": "Cu", "distribution": "beckmann", "alpha": [0.1, 0.3]}]}))
    code = cli.main(["fit-sweep", "--config", str(config), "--model", str(model_files["ward"]),
                     "--out", str(tmp_path / "sweep")])
    assert code == 0, capsys.readouterr().err
    rows = (tmp_path / "sweep" / "fits.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",ward_iso," in row for row in rows[1:])


def test05_explore_offers_a_user_model(model_files):
    """``explore --model FILE.py:CLASS``: sliders from the declared parameters, the views, the
    fit command and the copied load_dict dictionary name the user's model."""
    from pbrmodels.explore import model as models
    from pbrmodels.explore.session import Explorer
    from pbrmodels.models.registry import resolve

    name = resolve(f"{model_files['ward']}:WardIsotropic").name
    e = Explorer(model=name)
    assert set(e.values) == {"kd.R", "kd.G", "kd.B", "ks.R", "ks.G", "ks.B", "alpha"}
    assert name in models.models()
    e.set_value("alpha", 0.35)
    views = e.model_views(albedo=False)
    assert np.all(np.isfinite(views.lobe)) and np.max(views.lobe) > 0
    assert f"{model_files['ward'].resolve()}:WardIsotropic" in e.command_line()
    assert json.loads(e.copy_text().splitlines()[4])["type"] == "ward_iso"


# ---------------------------------------------------------------- test06: the namespaces

def test06_every_namespace_has_every_name(llvm):
    from pbrmodels.models import xp

    for namespace in (xp.jax_namespace(), xp.drjit_namespace(), xp.numpy_namespace()):
        missing = [name for name in xp.NAMES if not hasattr(namespace, name)]
        assert not missing, (namespace, missing)


def test06_definitions_import_without_jax_or_mitsuba():
    import subprocess
    import sys

    code = ("import sys, pbrmodels.models.registry as r; r.models(); "
            "print(sorted(m for m in ('jax', 'mitsuba', 'drjit') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test06_parameter_ranges_and_fresnel_facts():
    p = Parameter(30.0, 0.0, math.inf, fit=(0.5, 3.0e4))
    assert p.log_scale and p.fit_range == (0.5, 3.0e4) and p.describe_range() == "[0, ∞]"
    assert not Parameter(0.5, 0.0, 1.0, color=True).log_scale
    fitted = Fresnel().fitted()
    assert fitted["F0"].color and fitted["eta"].low == 1.0
