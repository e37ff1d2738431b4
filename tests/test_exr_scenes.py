"""Scenes that read OpenEXR files (a ``bitmap`` texture and an ``envmap``)
through every path that loads a scene: ``pbrmodels render`` in-process and
on two Dask workers, the report's render of a scene manifest, ``fit
--verify`` and the image-space fit on a user's XML scene.

With a one-thread Dr.Jit pool, reading an EXR file deadlocks (Mitsuba
3.9.1); ``pbrmodels render`` used to load scenes on one thread and hung on
every such scene. Each path runs in a subprocess under a timeout, so that a
hang fails the test instead of blocking the suite. The EXR files are
written at test time with :func:`pbrmodels.write_exr`.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from pbrmodels.images.exr import read_exr, write_exr

#: Seconds a path may take on a loaded 2-core machine (each takes 5-20 s); a hang ends there.
TIMEOUT = 300

SCENE = """<scene version="3.0.0">
    <default name="spp" value="4"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0,2,6" target="0,0.5,0" up="0,1,0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="16"/>
            <rfilter type="box"/></film>
    </sensor>
    <emitter type="envmap"><string name="filename" value="textures/sky.exr"/></emitter>
    <shape type="sphere"><point name="center" x="0" y="0.8" z="0"/><float name="radius" value="0.8"/>
        <bsdf type="roughplastic" id="mat"><float name="alpha" value="0.2"/></bsdf></shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance"><string name="filename" value="textures/ramp.exr"/></texture>
        </bsdf>
    </shape>
</scene>
"""


@pytest.fixture(scope="module")
def exr_scene(tmp_path_factory):
    """An XML scene with an EXR envmap (sky.exr) and an EXR bitmap texture (ramp.exr)."""
    folder = tmp_path_factory.mktemp("exr_scene")
    (folder / "textures").mkdir()
    u = np.linspace(0.0, 1.0, 16)
    ramp = 0.8 * np.stack([*np.meshgrid(u, u[::-1]), np.full((16, 16), 0.3)], axis=-1)
    write_exr(folder / "textures" / "ramp.exr", ramp.astype(np.float32))
    sky = np.ones((8, 16, 3), np.float32)
    sky[:4] *= 2.0
    write_exr(folder / "textures" / "sky.exr", sky)
    (folder / "scene.xml").write_text(SCENE)
    return folder / "scene.xml"


def run(argv: list[str], cwd) -> subprocess.CompletedProcess:
    """``argv`` in a fresh Python process; a hang fails the test after :data:`TIMEOUT` seconds."""
    try:
        done = subprocess.run([sys.executable, *argv], cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{' '.join(map(str, argv))} did not finish within {TIMEOUT} s (the EXR deadlock?)")
    assert done.returncode == 0, done.stderr[-2000:]
    return done


def cli(*args) -> list[str]:
    return ["-m", "pbrmodels.shell.cli", *map(str, args)]


def lit(image: np.ndarray) -> bool:
    """The EXR-lit image is finite and not black (the sky and the texture were read)."""
    return bool(np.isfinite(image).all() and image[..., :3].mean() > 0.05)


# ---------------------------------------------------------------- test01: pbrmodels render

def test01_render_in_process(exr_scene, tmp_path):
    run(cli("render", exr_scene, "--out", tmp_path / "here.exr"), tmp_path)
    image, _, metadata = read_exr(tmp_path / "here.exr")
    assert lit(image) and metadata["spp"] == 4


def test02_render_on_two_dask_workers(exr_scene, tmp_path):
    # Two workers on two cores used to get one Dr.Jit thread each: a worker reading an EXR hung.
    run(cli("render", exr_scene, "--out", tmp_path / "there.exr", "--workers", 2), tmp_path)
    run(cli("render", exr_scene, "--out", tmp_path / "here.exr"), tmp_path)
    (there, _, mt), (here, _, mh) = read_exr(tmp_path / "there.exr"), read_exr(tmp_path / "here.exr")
    assert lit(there) and "dask" in mt["executor"]
    assert np.array_equal(there, here)  # the workers rendered the same scene pixel for pixel


# ---------------------------------------------------------------- test03: the report's scene path

def test03_report_renders_a_manifest_of_the_scene(exr_scene, tmp_path):
    # `pbrmodels report` renders the scene library's manifests: the same two steps on a manifest
    # of this scene (check_manifests loads it, render_one renders it).
    manifest = exr_scene.with_name("scene.json")
    manifest.write_text(json.dumps({
        "title": "EXR scene", "description": "an envmap and a bitmap texture read from EXR files",
        "spp": {"preview": 4, "final": 4}, "renders": [{"label": "path", "integrator": {"type": "path"}}]}))
    script = textwrap.dedent(f"""
        from pathlib import Path
        from pbrmodels.report import check_manifests, render_one
        from pbrmodels.scenes.library import load_manifest
        m = load_manifest({str(manifest)!r})
        check_manifests([m], {{m.name: m}}, "preview")
        render_one(m, m.renders[0], Path({str(tmp_path)!r}), "preview", 0, None)
    """)
    run(["-c", script], tmp_path)
    image, _, metadata = read_exr(tmp_path / "scenes" / "scene" / "path.exr")
    assert lit(image) and metadata["manifest"] == "scene"


# ---------------------------------------------------------------- test04: fits

def test04_fit_verify_with_an_exr_textured_reference(exr_scene, tmp_path):
    ramp = exr_scene.parent / "textures" / "ramp.exr"
    reference = json.dumps({"type": "diffuse", "reflectance": {"type": "bitmap", "filename": str(ramp)}})
    run(cli("fit", "lambert", "--reference", reference, "--out", tmp_path / "fit.json", "--verify", tmp_path / "v",
            "--verify-spp", 4, "--verify-resolution", 24, 16), tmp_path)
    assert lit(read_exr(tmp_path / "v" / "reference.exr")[0])
    verify = json.loads((tmp_path / "fit.json").read_text())["verify"]
    assert np.isfinite(verify["delta_e_mean"]) and (tmp_path / "v" / "delta_e.png").is_file()


def test05_image_space_fit_on_the_exr_scene(exr_scene, tmp_path):
    run(cli("fit", "phong", "--reference", '{"type": "roughplastic", "alpha": 0.2}', "--out", tmp_path / "fit.json",
            "--image-space", "--scene", exr_scene, "--material", "mat", "--steps", 2, "--spp", 2), tmp_path)
    fit = json.loads((tmp_path / "fit.json").read_text())
    assert fit["model"] == "phong" and np.isfinite(fit["params"]["n"])


# ---------------------------------------------------------------- test06: a one-core machine

def test06_library_load_on_a_one_thread_pool(exr_scene, tmp_path):
    # Dr.Jit's default pool on a one-core machine (or a caller's set_thread_count(1)) has one
    # thread: load_scene raises it to two before Mitsuba reads the EXR files.
    script = textwrap.dedent(f"""
        import drjit as dr
        import pbrmodels
        from pbrmodels.rendering.render import load_scene
        pbrmodels.set_variant("llvm_ad_rgb")
        dr.set_thread_count(1)
        load_scene({str(exr_scene)!r})
        print(dr.thread_count())
    """)
    assert run(["-c", script], tmp_path).stdout.split()[-1] == "2"
