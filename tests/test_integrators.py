"""The integrator matrix: every plugin of ours under every Mitsuba integrator
that applies gives ``path``'s image within noise, or is refused in one line
for a documented reason (:mod:`integrator_matrix` builds and renders it, one
subprocess per integrator family, two at a time); and ``attenuated_ptracer``,
the light tracer that honours our lights' distance attenuation.

The table of the guide (docs/topics/integrators.md) is this matrix. Set
``$PBRMODELS_MATRIX_LOG`` to a file to get every cell as a JSON line.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

import integrator_matrix as matrix

HERE = Path(__file__).resolve().parent
#: Seconds one family may take before the test calls it a hang.
FAMILY_TIMEOUT = 400
#: How many family subprocesses run at once.
PARALLEL = 2

#: The refusals the guide documents: (integrator, what is refused, the message's pattern).
DOCUMENTED_REFUSALS = [
    ("ptracer", "a light whose distance attenuation needs the first hit (a0, a1 ≠ 0; flaps leaving it outside)",
     r"^(attenuated_point|warn_spot) '[^']*': .*(a0 = [\d.]+, a1 = [\d.]+|flaps .* leave the light outside them)"
     r" cannot be light traced by ptracer \(Emitter\.sample_ray does not know how far its ray goes\); "
     r"render with attenuated_ptracer \(light tracing, exact\), path, .* or local$"),
    ("*", "Mitsuba's twosided around a BSDF with a transmission (Null) component, such as kt_transparent",
     r"twosided.*Only materials without a transmission component can be nested"),
    ("stokes", "merl in a polarized variant (its table is unpolarized)",
     r"merl: variant '\w*polarized' is not supported: the table is unpolarized"),
]


def documented(cell: dict) -> bool:
    message = cell.get("message", "")
    if "\n" in message:
        return False
    return any((integrator in ("*", cell["integrator"])) and re.search(pattern, message)
               for integrator, _, pattern in DOCUMENTED_REFUSALS)


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict:
    """{family: its result} of every family, each rendered in its own subprocess."""
    folder = tmp_path_factory.mktemp("integrator-matrix")
    pending = list(matrix.FAMILIES)
    running: dict = {}
    out: dict = {}
    start = time.perf_counter()
    while pending or running:
        while pending and len(running) < PARALLEL:
            family = pending.pop(0)
            target = folder / f"{family}.json"
            running[family] = (subprocess.Popen([sys.executable, str(HERE / "integrator_matrix.py"), family,
                                                 str(target)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                                text=True, cwd=HERE), target, time.perf_counter())
        for family, (process, target, began) in list(running.items()):
            if process.poll() is None:
                if time.perf_counter() - began > FAMILY_TIMEOUT:
                    process.kill()
                    out[family] = {"error": f"{family}: no result after {FAMILY_TIMEOUT} s"}
                    del running[family]
                continue
            log = process.stdout.read()
            out[family] = (json.loads(target.read_text()) if process.returncode == 0 and target.exists()
                           else {"error": f"{family}: exit {process.returncode}: {log[-3000:]}"})
            del running[family]
        time.sleep(0.2)
    log_path = os.environ.get("PBRMODELS_MATRIX_LOG")
    if log_path:
        with open(log_path, "a", encoding="utf-8") as f:
            for family, result in out.items():
                for cell in result.get("cells", []):
                    f.write(json.dumps({"family": family, "wall": time.perf_counter() - start, **cell},
                                       default=float) + "\n")
    return out


@pytest.mark.parametrize("family", list(matrix.FAMILIES))
def test01_every_cell_within_noise_or_refused_as_documented(results, family):
    result = results[family]
    assert "error" not in result, result.get("error")
    cells = result["cells"]
    assert cells
    bugs = {plugin for plugin, variant in matrix.KNOWN_BUGS if variant == result["variant"]}
    bad = [c for c in cells if not (c["verdict"] == "within noise" or (c["verdict"] == "refused" and documented(c))
                                    or (c["verdict"] == "known bug" and c["plugin"] in bugs)
                                    or c["verdict"] == "Mitsuba's limit")]
    assert not bad, "\n".join(f"{c['plugin']} ({c['detail']}) × {c['integrator']}: {c['verdict']} "
                              f"{c.get('difference', '')} > {c.get('allowed', '')} {c.get('message', '')}"
                              for c in bad)


@pytest.mark.parametrize("family", list(matrix.FAMILIES))
def test02_the_cells_can_fail(results, family):
    """The criterion sees a 20 % error in nearly every cell (the same cell's
    image scaled by 0.8 fails it): the matrix is not passed by noise alone."""
    cells = [c for c in results[family].get("cells", []) if "detects" in c]
    if family == "aov":  # aov is compared exactly; its moment cells use the noise test
        assert all(c["allowed"] == 1e-5 for c in results[family]["cells"]
                   if c["integrator"].startswith("aov ") and c["verdict"] != "refused")
    assert cells
    share = np.mean([c["detects"] for c in cells])
    assert share >= 0.9, f"a {matrix.POWER_ERROR:.0%} error is seen in only {share:.0%} of the cells"


def test03_every_plugin_of_ours_is_in_the_matrix(results):
    from pbrmodels.plugins.bsdfs import BSDFS
    from pbrmodels.plugins.emitters import EMITTERS
    from pbrmodels.plugins.integrators import INTEGRATORS

    from pbrmodels.models import registry

    cells = [c for r in results.values() for c in r.get("cells", [])]
    seen = {(c["plugin"], c["detail"], c["integrator"]) for c in cells}
    users = {name for name, model in registry.models().items() if not model.builtin}  # other tests' models
    for integrator in ("volpath", "volpathmis", "prb", "prbvolpath", "direct", "ptracer", "attenuated_ptracer",
                       "moment", "stokes", "aov albedo", "aov nn", "aov dd"):
        for bsdf in set(BSDFS) - users:
            for wrapper in ("plain", *matrix.WRAPPERS):
                assert (bsdf, wrapper, integrator) in seen, (bsdf, wrapper, integrator)
    for integrator in ("volpath", "volpathmis", "prb", "prbvolpath", "direct", "ptracer", "attenuated_ptracer",
                       "moment", "stokes"):
        for emitter in EMITTERS:
            for case in ("traced", "first hit"):
                assert (emitter, case, integrator) in seen, (emitter, case, integrator)
    ours = {c["plugin"] for c in cells if c["stage"] == "mitsuba"}
    assert ours | {"attenuated_ptracer"} == set(INTEGRATORS)
    # the refusals are exactly the documented ones: Mitsuba's ptracer with the first-hit lights
    refused = {(c["plugin"], c["detail"], c["integrator"]) for c in cells if c["verdict"] == "refused"
               and "light traced" in c.get("message", "")}
    assert refused == {(e, "first hit", "ptracer") for e in EMITTERS}


def test04_the_refusal_lists_the_integrators_that_work(results):
    """Every integrator the refusal recommends renders those lights within noise."""
    from pbrmodels.plugins.emitters.light_tracing import EXACT_INTEGRATORS

    cells = [c for r in results.values() for c in r.get("cells", [])]
    first_hit = {c["integrator"]: c["verdict"] for c in cells if c["detail"] == "first hit"}
    for name in EXACT_INTEGRATORS:
        if name in ("path", "local"):  # the reference itself; the OpenGL equation (tests/test_local.py)
            continue
        assert first_hit.get(name) == "within noise", (name, first_hit.get(name))


# ---------------------------------------------------------------- attenuated_ptracer itself

def small_scene(light: dict, integrator: dict) -> dict:
    return matrix.light_scene(light) | {"integrator": integrator}


def test05_attenuated_ptracer_is_ptracer_for_physical_lights(llvm):
    """With lights sample_ray renders exactly by itself it is Mitsuba's ptracer: the same
    kernel, the same pixels up to the order of the film's atomic splats (last bits)."""
    light = {"type": "attenuated_point", "position": [1.0, 3.0, 1.0], "intensity": [8.0, 8.0, 8.0], "a2": 0.5}
    scene = mi.load_dict(small_scene(light, {"type": "ptracer"}))
    plain = np.array(mi.render(scene, spp=8, seed=3))
    ours = np.array(mi.render(scene, integrator=mi.load_dict({"type": "attenuated_ptracer"}), spp=8, seed=3))
    assert plain.mean() > 0.01
    np.testing.assert_allclose(ours, plain, rtol=1e-5, atol=1e-6)


def test06_attenuated_ptracer_parameters_are_ptracers(llvm):
    integrator = mi.load_dict({"type": "attenuated_ptracer", "max_depth": 2, "samples_per_pass": 4,
                               "hide_emitters": True})
    assert isinstance(integrator, mi.AdjointIntegrator)
    assert "max_depth=2" in str(integrator) and "samples_per_pass=4" in str(integrator)
    with pytest.raises(Exception, match="max_depth"):
        mi.load_dict({"type": "attenuated_ptracer", "max_depth": -5})


def test07_the_issue_scene_under_light_tracing(llvm):
    """The issue's scene (warn_spot, attenuated_point, torrance_sparrow,
    blinnphong): ``attenuated_ptracer`` within 3 % of ``path`` in image
    mean, Mitsuba's ``ptracer`` refused in one line by pbrmodels' render and
    by a plain ``mi.render``."""
    from pbrmodels import render_scene
    from pbrmodels.base.errors import UserError
    from pbrmodels.plugins.emitters.light_tracing import LightTracingError

    T = mi.ScalarTransform4f
    scene = matrix.light_scene({"type": "warn_spot", "position": [-1.5, 4.0, 0.5], "target": [0.0, 0.0, 0.0],
                                "intensity": [20.0, 20.0, 20.0], "exponent": 4.0, "cutoff_angle": 40.0,
                                "a0": 1.0, "a2": 0.5})
    scene["lamp"] = {"type": "attenuated_point", "position": [1.5, 2.5, 1.5], "intensity": [6.0, 6.0, 6.0],
                     "a0": 0.5, "a1": 0.5, "a2": 0.2}
    scene["floor"]["bsdf"] = {"type": "blinnphong", "kd": 0.5, "ks": 0.3, "n": 30.0}
    scene["ball"]["bsdf"] = {"type": "torrance_sparrow", "kd": 0.4, "ks": 0.5, "m": 0.2}
    scene["sensor"]["to_world"] = T().look_at([0, 3, 6], [0, 0.5, 0], [0, 1, 0])
    loaded = mi.load_dict(scene)
    path = render_scene(loaded, spp=256, integrator={"type": "path", "max_depth": 4})[0]
    traced = render_scene(loaded, spp=512, integrator={"type": "attenuated_ptracer", "max_depth": 4})[0]
    assert traced.mean() == pytest.approx(path.mean(), rel=0.03)
    with pytest.raises(UserError, match=r"^warn_spot 'light': a0 = 1, a1 = 0 cannot be light traced by ptracer "
                                        r".*render with attenuated_ptracer") as refused:
        render_scene(loaded, spp=4, integrator="ptracer")
    assert "\n" not in str(refused.value)
    with pytest.raises(Exception) as raw:
        mi.render(loaded, integrator=mi.load_dict({"type": "ptracer"}), spp=4)
    error = raw.value if isinstance(raw.value, LightTracingError) else raw.value.__cause__
    assert isinstance(error, LightTracingError) and "cannot be light traced by ptracer" in str(error)


def test08_attenuated_ptracer_from_the_command_line(tmp_path):
    """``pbrmodels render --integrator attenuated_ptracer`` renders a scene whose
    light Mitsuba's ptracer refuses (the refusal: tests/test_cli_bad_input.py)."""
    scene = tmp_path / "lamp.xml"
    scene.write_text("""<scene version="3.0.0">
      <integrator type="ptracer"/>
      <sensor type="perspective"><transform name="to_world"><lookat origin="0,3,6" target="0,0,0" up="0,1,0"/></transform>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film></sensor>
      <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/><scale value="5"/></transform></shape>
      <emitter type="attenuated_point" id="lamp"><point name="position" x="1" y="3" z="1"/>
        <float name="a0" value="0.5"/><float name="a1" value="0.25"/></emitter>
    </scene>""")
    out = tmp_path / "out.exr"
    done = subprocess.run([sys.executable, "-m", "pbrmodels.shell.cli", "render", str(scene), "--spp", "4",
                           "--integrator", "attenuated_ptracer", "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    from pbrmodels.images.exr import read_exr

    image = read_exr(out)[0]
    assert np.isfinite(image).all() and image.mean() > 0


def test09_the_guide_shows_this_matrix(results):
    """docs/topics/integrators.md's table is the matrix this run measured."""
    page = (HERE.parent / "docs" / "topics" / "integrators.md").read_text(encoding="utf-8")
    begin, end = "<!-- matrix:begin -->", "<!-- matrix:end -->"
    assert begin in page and end in page
    shown = page.split(begin)[1].split(end)[0].strip()
    measured = matrix.table([c for r in results.values() for c in r.get("cells", [])])
    assert shown == measured, f"the guide's table is out of date; the matrix now reads:\n{measured}"


def test10_a_model_that_is_not_reciprocal_under_light_tracing(llvm):
    """Phong's 1975 W(i) weights by the light's angle, so a light tracer, which walks from
    the light, must evaluate the adjoint (si.wi is then the light's direction): ptracer and
    attenuated_ptracer within 1 % of path in image mean. Before the plugins evaluated the
    adjoint in TransportMode.Importance, ptracer rendered this scene 2.7 % too bright
    (z = 21 over 16 seeds)."""
    from pbrmodels import render_scene

    scene = matrix.light_scene({"type": "point", "position": [1.0, 2.0, 1.0],
                                "intensity": {"type": "rgb", "value": 10.0}})
    for shape in ("floor", "ball"):
        scene[shape]["bsdf"] = {"type": "phong", "kd": 0.1, "eta": 1.5, "n": 10.0}
    loaded = mi.load_dict(scene)
    means = {name: render_scene(loaded, spp=1024, seed=5, integrator={"type": name, "max_depth": 3})[0].mean()
             for name in ("path", "ptracer", "attenuated_ptracer")}
    assert means["ptracer"] == pytest.approx(means["path"], rel=0.01), means
    assert means["attenuated_ptracer"] == pytest.approx(means["path"], rel=0.01), means


def test11_light_tracing_through_normal_maps_says_so(llvm, caplog):
    """pbrmodels' renders warn in one line, once per process, when a light tracer meets
    normalmap or bumpmap (nested in twosided too), whose images differ from path's for
    Mitsuba's BSDFs as for ours (matrix.MITSUBA_LIMITS); a camera-side integrator renders
    without a word."""
    import logging

    from pbrmodels import render_scene
    from pbrmodels.rendering import render as render_module

    render_module._SAID.clear()  # said once per process: other tests may have said it
    scene = matrix.light_scene({"type": "point", "position": [1.0, 2.0, 1.0]})
    scene["ball"]["bsdf"] = {"type": "twosided", "bsdf": matrix.wrapped("normalmap", {"type": "diffuse"})}
    loaded = mi.load_dict(scene)
    for name in ("ptracer", "attenuated_ptracer", "path"):
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="pbrmodels"):
            render_scene(loaded, spp=1, integrator=name)
        said = [r.getMessage() for r in caplog.records if "normalmap" in r.getMessage()]
        if name == "path":
            assert not said
        else:
            assert len(said) == 1 and said[0].startswith(f"{name} through normalmap: ") and "\n" not in said[0]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="pbrmodels"):
        render_scene(loaded, spp=1, integrator="ptracer")
    assert not [r for r in caplog.records if "normalmap" in r.getMessage()]  # said already
