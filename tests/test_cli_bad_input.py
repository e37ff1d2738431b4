"""Every command fails cleanly on bad input (the README's "Bad input" promise).

A table of bad inputs over every CLI command, run in-process through
:func:`pbrmodels.shell.cli.main`: each must exit with status 2, print exactly one
line on standard error (no traceback), nothing on standard output, leave no
file or folder behind, and not hang. Then hypothesis fuzzes the numeric
options of ``render``, ``fit``, ``halftone`` and ``compare`` with the same
property, and a few real subprocesses check what only a process shows: an
``LLVMVersionError``, OpenEXR's noise on the file descriptors, an internal
error's traceback.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pbrmodels.shell import cli
from pbrmodels.images.exr import write_exr
from pbrmodels.scenes.library import DATA_SCENES

#: A bad input fails while checking its input: seconds at most, even on a busy machine.
HANG_LIMIT_S = 60.0

CORNELL = str(DATA_SCENES / "cornell_box.xml")


# ---------------------------------------------------------------- inputs

@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, str]:
    """Input files the bad inputs refer to (outside the folder each case watches)."""
    root = tmp_path_factory.mktemp("inputs")
    rng = np.random.default_rng(0)
    write_exr(root / "ok.exr", rng.random((8, 8, 3)))
    write_exr(root / "other_size.exr", rng.random((4, 8, 3)))
    write_exr(root / "noise_a.exr", rng.random((192, 256, 3)))  # what compresses badly: the full-disk rows
    write_exr(root / "noise_b.exr", rng.random((192, 256, 3)))
    data = (root / "ok.exr").read_bytes()
    (root / "truncated.exr").write_bytes(data[: len(data) // 2])
    (root / "text.exr").write_text("not an image\n")
    from PIL import Image

    Image.fromarray((rng.random((8, 8, 3)) * 255).astype(np.uint8)).save(root / "ok.png")
    film = ('<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="{w}"/>'
            '<integer name="height" value="{h}"/></film></sensor>')
    xml = {
        "unreferenced.xml": '<bsdf type="diffuse"><float name="foo" value="1"/></bsdf>',
        "plugin_error.xml": '<bsdf type="phong"><float name="n" value="-1"/></bsdf>',
        "huge_film.xml": film.format(w=100000, h=100000),
        "malformed.xml": "<shape type='sphere'>",
        # integrator counts that multiply the work (pbrmodels.base.limits.INTEGRATOR_COUNTS), in the XML
        "deep_path.xml": '<integrator type="path"><integer name="max_depth" value="1000000"/></integrator>',
        # a light Mitsuba's ptracer cannot light-trace (docs/topics/integrators.md)
        "lamp_ptracer.xml": ('<integrator type="ptracer"/>' + film.format(w=8, h=8) +
                             '<shape type="sphere"/><emitter type="attenuated_point" id="lamp">'
                             '<point name="position" x="0" y="0" z="3"/><float name="a0" value="0.5"/></emitter>'),
        "deep_nested.xml": ('<default name="n" value="4"/><integrator type="aov"><string name="aovs" '
                            'value="dd:depth"/><integrator type="direct"><integer name="emitter_samples" '
                            'value="$n"/></integrator></integrator>' + film.format(w=8, h=8)),
        # --resolution on scene files (pbrmodels.scenes.film): the film in an include, none, two
        "preview_camera.xml": film.format(w=960, h=720),
        "film_in_include.xml": ('<integrator type="path"/><bsdf type="diffuse" id="m"/>'
                                '<include filename="preview_camera.xml"/>'),
        "filmless.xml": '<integrator type="path"/><sensor type="perspective"/>',
        "two_sensors.xml": ('<integrator type="path"/><bsdf type="diffuse" id="m"/>'
                            + film.format(w=32, h=24).replace("<sensor", '<sensor id="left"')
                            + film.format(w=32, h=24).replace("<sensor", '<sensor id="right"')),
    }
    for name, body in xml.items():
        (root / name).write_text(f"<scene version='3.0.0'>{body}</scene>")
    (root / "sweep_malformed.json").write_text("{not json")
    (root / "sweep_bad_model.json").write_text(json.dumps({"models": ["gouraud"], "references": [{}]}))
    (root / "sweep_delta.json").write_text(json.dumps({"models": ["phong"], "references": [{"type": "dielectric"}]}))
    (root / "a_file").write_text("")
    (root / "a_folder").mkdir()
    (root / "json_line_2.json").write_text('{"type": "diffuse",\n "x": }\n')
    (root / "json_list.json").write_text('["diffuse"]')
    (root / "json_latin1.json").write_bytes('{"type": "caf\u00e9"}'.encode("latin-1"))
    _rgl_files(root)
    _model_files(root)
    return {p.name: str(p) for p in root.iterdir()}


#: A user's model file (pbrmodels.Model), with the parts each bad file changes.
MODEL_FILE = """
import math
import pbrmodels

class Mine(pbrmodels.Model):
    \"\"\"A user's model.\"\"\"
    name = {name!r}
    parameters = {{"kd": pbrmodels.Parameter({default}, 0.0, 1.0, color=True),
                  "alpha": pbrmodels.Parameter(0.2, 1e-3, 1.0)}}
    sampling = {sampling!r}
{body}
"""
EVAL = """
    def eval(self, xp, p, wi, wo):
        return {formula}
"""


def _model_files(root: Path) -> None:
    """Bad model files, each with one fault (the good one is the control)."""
    def write(file, name=None, default=0.2, sampling=("beckmann", "alpha"), formula="p['kd'] / xp.pi",
              body=None):
        # each file its own plugin name (a file that passes its checks stays registered in this process)
        name = name or file.removesuffix(".py")
        text = MODEL_FILE.format(name=name, default=default, sampling=sampling,
                                 body=EVAL.format(formula=formula) if body is None else body)
        (root / file).write_text(text)

    write("model_ok.py")
    write("model_no_eval.py", body="    pass")
    write("model_raises.py", formula="p['nope']")
    write("model_nan.py", formula="xp.sqrt(-1.0 - wi.z)")
    write("model_negative.py", formula="-p['kd']")
    write("model_mitsuba_name.py", name="diffuse")
    write("model_ours_name.py", name="merl")
    write("model_builtin_name.py", name="phong")
    write("model_default.py", default=2.0)
    write("model_sampling.py", sampling=("gauss", "alpha"))
    write("model_if.py", body=EVAL.format(formula="p['kd'] / xp.pi").replace(
        "        return", "        if wi.z > 0.5:\n            return p['kd']\n        return"))
    # an `if` on a scalar parameter: NumPy and Dr.Jit (a one-element mask converts) take it, JAX cannot trace it
    write("model_math.py", body=EVAL.format(formula="p['kd'] / xp.pi").replace(
        "        return", "        if p['alpha'] > 0.5:\n            return 0.5 * p['kd'] / xp.pi\n        return"))
    (root / "model_syntax.py").write_text("class Broken(:\n")
    (root / "model_none.py").write_text("x = 1\n")


def _rgl_files(root: Path) -> None:
    """Bad RGL-EPFL measurements, made from a real one (tests/data/rgl/SOURCES.md)."""
    import contextlib
    import io

    from mitsuba import tensor_io

    from pbrmodels.measured import read_rgl_header

    real = Path(__file__).parent / "data" / "rgl" / "paper_white_rgb.bsdf"
    data = real.read_bytes()
    (root / "rgl_ok_rgb.bsdf").write_bytes(data)
    (root / "rgl_text.bsdf").write_text("not a tensor file\n")
    (root / "rgl_truncated.bsdf").write_bytes(data[: len(data) // 2])
    fields = {name: np.frombuffer(data, f.dtype, int(np.prod(f.shape)), f.offset).reshape(f.shape)
              for name, f in read_rgl_header(real).fields.items() if name != "rgb"}
    with contextlib.redirect_stdout(io.StringIO()):  # Mitsuba's writer prints a line
        tensor_io.write(str(root / "rgl_no_rgb.bsdf"), **fields)
    (root / "rgl_folder").mkdir()
    (root / "rgl_folder" / "torn_rgb.bsdf").write_bytes(data[:5000])
    (root / "sweep_rgl_truncated.json").write_text(json.dumps(
        {"models": ["lambert"], "references": [{"type": "measured", "filename": str(root / "rgl_truncated.bsdf")}]}))
    (root / "sweep_rgl_nothing.json").write_text(json.dumps(
        {"models": ["lambert"], "references": [{"type": "measured", "filename": str(root / "nowhere" / "*.bsdf")}]}))


def _table():
    """(id, argv with {name} placeholders for the input files, words the error must contain)."""
    huge = str(10**12)
    return [
        # ---- the command line itself
        ("no-command", [], "required: COMMAND"),
        ("unknown-command", ["rendr"], "invalid choice"),
        # ---- render: numbers
        ("render-spp-text", ["render", "cornell_box", "--spp", "abc"], "invalid int value"),
        ("render-spp-zero", ["render", "cornell_box", "--spp", "0"], "--spp must be a positive integer"),
        ("render-spp-absurd", ["render", "cornell_box", "--spp", huge], "--spp must be an integer in [1,"),
        ("render-seed-negative", ["render", "cornell_box", "--seed", "-1"], "--seed must be an integer in [0,"),
        ("render-seed-2^32", ["render", "cornell_box", "--seed", str(2**32)], "--seed"),
        ("report-like-seed-previews", ["render", "--seed", str(2**40)], "--seed"),
        ("render-resolution-absurd", ["render", "cornell_box", "--resolution", "100000", "100000"],
         "--resolution width must be an integer in [1, 65536]"),
        ("render-resolution-memory", ["render", "cornell_box", "--resolution", "60000", "60000"], "GiB"),
        ("render-resolution-zero", ["render", "--resolution", "0", "5"], "--resolution width must be a positive"),
        ("render-define-huge", ["render", "cornell_box", "-D", "resx=100000", "-D", "resy=100000"], "-D resx"),
        ("render-define-text", ["render", "cornell_box", "-D", "resx=wide"], "-D resx must be an integer"),
        ("render-define-spp", ["render", "cornell_box", "-D", f"spp={huge}"], "-D spp"),
        # ---- render: scenes, plugins, outputs
        ("render-film-huge", ["render", "{huge_film.xml}"], "film width"),
        # ---- render --resolution on a scene file: the film wherever it is written, its aspect ratio kept
        ("render-resolution-aspect", ["render", "{film_in_include.xml}", "--resolution", "240", "200"],
         "--resolution 240 200 changes the aspect ratio of the 960×720 film of {film_in_include.xml}; "
         "keep it (e.g. 240 180)"),
        ("render-resolution-aspect-2px", ["render", "{film_in_include.xml}", "--resolution", "240", "182"],
         "keep it (e.g. 240 180)"),
        ("render-resolution-filmless", ["render", "{filmless.xml}", "--resolution", "32", "24"],
         "has no <film>"),
        ("render-resolution-two-sensors", ["render", "{two_sensors.xml}", "--resolution", "16", "12"],
         "has 2 films (sensors left, right), and --resolution scales one"),
        ("render-resolution-zero-file", ["render", "{film_in_include.xml}", "--resolution", "240", "0"],
         "--resolution height must be a positive integer"),
        ("render-resolution-above-limit-file", ["render", "{film_in_include.xml}", "--resolution", "87382", "65536"],
         "--resolution width must be an integer in [1, 65536]"),
        ("render-resolution-memory-file", ["render", "{film_in_include.xml}", "--resolution", "64000", "48000"],
         "GiB"),
        ("render-unreferenced", ["render", "{unreferenced.xml}"], 'plugin "diffuse" has no parameter "foo"'),
        ("render-plugin-error", ["render", "{plugin_error.xml}"], "phong: parameter 'n' = -1.0 is outside"),
        ("render-malformed-xml", ["render", "{malformed.xml}"], "cannot load scene"),
        # ---- render: integrator counts that multiply the work (pbrmodels.base.limits.INTEGRATOR_COUNTS)
        ("render-integrator-max-depth", ["render", "cornell_box", "--integrator", '{"type": "path", "max_depth": 1e9}'],
         "integrator 'path': max_depth must be an integer in [-1, 1024], got 1000000000"),
        ("render-integrator-max-depth-below", ["render", "cornell_box", "--integrator",
                                               '{"type": "path", "max_depth": -5}'], "max_depth must be an integer"),
        ("render-integrator-rr-depth", ["render", "cornell_box", "--integrator",
                                        '{"type": "volpath", "rr_depth": 1000000}'], "rr_depth must be an integer"),
        ("render-integrator-shading-samples", ["render", "cornell_box", "--integrator",
                                               '{"type": "ao", "shading_samples": 100000000}'],
         "integrator 'ao': shading_samples must be an integer in [1, 4096], got 100000000"),
        ("render-integrator-direct-samples", ["render", "cornell_box", "--integrator",
                                              '{"type": "direct", "bsdf_samples": 1000000}'], "bsdf_samples"),
        ("render-integrator-nested", ["render", "cornell_box", "--integrator",
                                      '{"type": "aov", "aovs": "dd:depth", "integrator": '
                                      '{"type": "direct", "emitter_samples": 1000000}}'],
         "integrator 'aov', nested 'direct': emitter_samples must be an integer in [0, 4096]"),
        ("render-integrator-ptracer-pass", ["render", "cornell_box", "--integrator",
                                            f'{{"type": "ptracer", "samples_per_pass": {huge}}}'], "samples_per_pass"),
        ("render-integrator-projective", ["render", "cornell_box", "--integrator",
                                          f'{{"type": "direct_projective", "sppi": {huge}}}'], "sppi"),
        ("render-xml-max-depth", ["render", "{deep_path.xml}"],
         "deep_path.xml, integrator 'path': max_depth must be an integer in [-1, 1024], got 1000000"),
        ("render-xml-nested-define", ["render", "{deep_nested.xml}", "-D", "n=100000"],
         "deep_nested.xml, integrator 'direct': emitter_samples must be an integer in [0, 4096], got 100000"),
        ("render-ptracer-attenuation", ["render", "{lamp_ptracer.xml}"],
         "attenuated_point 'lamp': a0 = 0.5, a1 = 0 cannot be light traced by ptracer"),
        ("render-ptracer-attenuation-option", ["render", "{lamp_ptracer.xml}", "--integrator", "ptracer"],
         "render with attenuated_ptracer (light tracing, exact), path, volpath"),
        ("render-no-scene", ["render", "no_such_scene"], "no_such_scene"),
        ("render-bad-variant", ["render", "cornell_box", "--variant", "cuda_nope"], "unknown variant"),
        ("render-integrator-json", ["render", "cornell_box", "--integrator", "{oops"], "not valid JSON"),
        ("render-unwritable-proc", ["render", "cornell_box", "--out", "/proc/x.exr"], "virtual file system"),
        ("render-out-under-file", ["render", "cornell_box", "--out", "{a_file}/x.exr"], "is a file, not a folder"),
        # ---- halftone
        ("halftone-missing", ["halftone", "nope.png", "--out", "o.png"], "nope.png"),
        ("halftone-not-image", ["halftone", "{text.exr}", "--out", "o.png"], "cannot read EXR"),
        ("halftone-truncated", ["halftone", "{truncated.exr}", "--out", "o.png"], "truncated or corrupt"),
        ("halftone-levels", ["halftone", "{ok.png}", "--levels", "1", "--out", "o.png"], "--levels"),
        ("halftone-seed", ["halftone", "{ok.png}", "--seed", str(2**32), "--out", "o.png"], "--seed"),
        ("halftone-size-absurd", ["halftone", "{ok.png}", "--method", "blue-noise", "--size", "100000",
                                  "--out", "o.png"], "--size must be an integer in [2, 256]"),
        ("halftone-ppd", ["halftone", "{ok.png}", "--pixels-per-degree", "1e300", "--out", "o.png"],
         "--pixels-per-degree"),
        ("halftone-method", ["halftone", "{ok.png}", "--method", "nope", "--out", "o.png"], "unknown method"),
        ("halftone-nothing", ["halftone", "{ok.png}"], "nothing to write"),
        ("halftone-jpg", ["halftone", "{ok.png}", "--out", "o.jpg"], "must name a .png"),
        ("halftone-proc", ["halftone", "{ok.png}", "--out", "/proc/o.png"], "cannot write"),
        # ---- compare
        ("compare-missing", ["compare", "nope.exr", "{ok.exr}"], "no such EXR file"),
        ("compare-truncated", ["compare", "{truncated.exr}", "{ok.exr}"], "truncated or corrupt"),
        ("compare-sizes", ["compare", "{ok.exr}", "{other_size.exr}"], "size"),
        ("compare-max-de-zero", ["compare", "{ok.exr}", "{ok.exr}", "--max-delta-e", "0"], "--max-delta-e"),
        ("compare-max-de-nan", ["compare", "{ok.exr}", "{ok.exr}", "--max-delta-e", "nan"], "--max-delta-e"),
        ("compare-out-jpg", ["compare", "{ok.exr}", "{ok.exr}", "--out", "d.jpg"], "PNG"),
        ("compare-out-proc", ["compare", "{ok.exr}", "{ok.exr}", "--out", "/proc/d.png"], "cannot write"),
        # ---- report
        ("report-unknown-scene", ["report", "--out", "r", "--scene", "no_such"], "unknown scene"),
        ("report-seed", ["report", "--out", "r", "--seed", "-5"], "--seed"),
        ("report-seed-2^32", ["report", "--out", "r", "--seed", str(2**32)], "--seed"),
        ("report-quality", ["report", "--out", "r", "--quality", "best"], "invalid choice"),
        ("report-proc", ["report", "--out", "/proc/r", "--scene", "cornell_box"], "cannot write"),
        # ---- fit
        ("fit-model", ["fit", "gouraud", "--reference", '{"type": "diffuse"}', "--out", "f.json"], "gouraud"),
        # ---- fit --image-space --scene FILE.xml --resolution: the same film rules as render --resolution
        ("fit-resolution-aspect", ["fit", "blinnphong", "--reference-image", "{ok.exr}", "--scene",
                                   "{film_in_include.xml}", "--material", "m", "--resolution", "240", "200",
                                   "--out", "f.json"],
         "--resolution 240 200 changes the aspect ratio of the 960×720 film of {film_in_include.xml}"),
        ("fit-resolution-two-sensors", ["fit", "blinnphong", "--reference-image", "{ok.exr}", "--scene",
                                        "{two_sensors.xml}", "--material", "m", "--resolution", "16", "12",
                                        "--out", "f.json"], "has 2 films"),
        ("fit-resolution-filmless", ["fit", "blinnphong", "--reference-image", "{ok.exr}", "--scene",
                                     "{filmless.xml}", "--material", "m", "--resolution", "16", "12",
                                     "--out", "f.json"], "has no <film>"),
        ("fit-resolution-zero", ["fit", "blinnphong", "--reference-image", "{ok.exr}", "--scene",
                                 "{film_in_include.xml}", "--material", "m", "--resolution", "0", "180",
                                 "--out", "f.json"], "--resolution width must be a positive integer"),
        ("fit-json", ["fit", "phong", "--reference", "{nope", "--out", "f.json"], "not valid JSON"),
        ("fit-dielectric", ["fit", "phong", "--reference", '{"type": "dielectric"}', "--out", "f.json"],
         "no glossy lobe to fit"),
        ("fit-conductor", ["fit", "blinnphong", "--reference", '{"type": "conductor"}', "--out", "f.json"],
         "no glossy lobe to fit"),
        ("fit-null", ["fit", "phong", "--reference", '{"type": "null"}', "--out", "f.json"], "no glossy lobe"),
        ("fit-unknown-plugin", ["fit", "phong", "--reference", '{"type": "nosuch"}', "--out", "f.json"], "nosuch"),
        ("fit-bad-alpha", ["fit", "phong", "--reference", '{"type": "roughconductor", "alpha": -1}',
                           "--out", "f.json"], "alpha"),
        ("fit-reference-plugin-error", ["fit", "phong", "--reference", '{"type": "torrance_sparrow", "m": 0}',
                                        "--out", "f.json"], "torrance_sparrow: parameter 'm' = 0.0 is outside"),
        ("fit-reference-unreferenced", ["fit", "phong", "--reference", '{"type": "roughconductor", "foo": 1}',
                                        "--out", "f.json"], 'plugin "roughconductor" has no parameter "foo"'),
        ("fit-max-theta", ["fit", "phong", "--reference", '{"type": "diffuse"}', "--out", "f.json",
                           "--max-theta", "100"], "--max-theta"),
        ("fit-verify-spp", ["fit", "phong", "--reference", '{"type": "diffuse"}', "--out", "f.json",
                            "--verify", "v", "--verify-spp", huge], "--verify-spp"),
        ("fit-verify-resolution", ["fit", "phong", "--reference", '{"type": "diffuse"}', "--out", "f.json",
                                   "--verify", "v", "--verify-resolution", "100000", "3"], "--verify-resolution"),
        ("fit-fresnel-phong", ["fit", "phong", "--reference", '{"type": "diffuse"}', "--out", "f.json",
                               "--fit-fresnel", "F0"], "applies to models with a Fresnel term; phong has none"),
        ("fit-proc", ["fit", "phong", "--reference", '{"type": "diffuse"}', "--out", "/proc/f.json"],
         "cannot write"),
        # ---- fit: RGL-EPFL measurements
        ("fit-rgl-text", ["fit", "phong", "--reference", '{"type": "measured", "filename": "{rgl_text.bsdf}"}',
                          "--out", "f.json"], "is not an RGL-EPFL tensor file"),
        ("fit-rgl-truncated", ["fit", "phong", "--reference",
                               '{"type": "measured", "filename": "{rgl_truncated.bsdf}"}', "--out", "f.json"],
         "rgl_truncated.bsdf' is truncated"),
        ("fit-rgl-missing", ["fit", "phong", "--reference", '{"type": "measured", "filename": "nowhere_rgb.bsdf"}',
                             "--out", "f.json"], "nowhere_rgb.bsdf': no such file"),
        ("fit-rgl-no-rgb", ["fit", "phong", "--reference", '{"type": "measured", "filename": "{rgl_no_rgb.bsdf}"}',
                            "--out", "f.json"], "neither 'rgb' nor 'spectra'"),
        ("fit-rgl-no-filename", ["fit", "phong", "--reference", '{"type": "measured"}', "--out", "f.json"],
         'needs "filename"'),
        ("fit-rgl-variant", ["fit", "phong", "--reference", '{"type": "measured", "filename": "{rgl_ok_rgb.bsdf}"}',
                             "--variant", "llvm_ad_spectral", "--out", "f.json"], "use --variant llvm_ad_rgb"),
        # ---- validate
        ("validate-json", ["validate", "{nope"], "not valid JSON"),
        ("validate-rgl-text", ["validate", '{"type": "measured", "filename": "{rgl_text.bsdf}"}'],
         "is not an RGL-EPFL tensor file"),
        ("validate-rgl-truncated", ["validate", '{"type": "measured", "filename": "{rgl_truncated.bsdf}"}'],
         "is truncated"),
        ("validate-rgl-missing", ["validate", '{"type": "measured", "filename": "nowhere_rgb.bsdf"}'],
         "no such file"),
        ("validate-rgl-variant", ["validate", '{"type": "measured", "filename": "{rgl_ok_rgb.bsdf}"}',
                                  "--variant", "llvm_ad_spectral"], "use --variant llvm_ad_rgb"),
        ("validate-unknown-plugin", ["validate", "nosuch"], 'unknown plugin "nosuch"'),
        ("validate-plugin-error", ["validate", '{"type": "phong", "n": -1}'], "phong: parameter 'n' = -1.0"),
        ("validate-variant", ["validate", "diffuse", "--variant", "cuda_nope"], "cuda_nope"),
        ("validate-proc", ["validate", "diffuse", "--out", "/proc/v"], "virtual file system"),
        # ---- convergence and distribution options
        ("render-max-spp-absurd", ["render", "cornell_box", "--target-error", "0.01", "--max-spp", huge],
         f"--max-spp must be an integer in [1, 16777216 (2^24)], got {huge}"),
        ("render-max-spp-2^24+1", ["render", "cornell_box", "--target-error", "0.01", "--max-spp", str(2**24 + 1)],
         "--max-spp must be an integer in [1,"),
        ("render-max-spp-fixed-spp", ["render", "cornell_box", "--spp", "4", "--max-spp", huge], "--max-spp"),
        ("render-max-spp-zero", ["render", "cornell_box", "--target-error", "0.01", "--max-spp", "0"],
         "--max-spp must be a positive integer, got 0"),
        ("render-max-spp-float", ["render", "cornell_box", "--max-spp", "4.0"], "argument --max-spp: invalid int"),
        ("report-max-spp-absurd", ["report", "--out", "r", "--target-error", "0.01", "--max-spp", huge],
         "--max-spp must be an integer in [1,"),
        ("render-target-error", ["render", "cornell_box", "--target-error", "2"], "--target-error"),
        ("render-target-error-nan", ["render", "cornell_box", "--target-error", "nan"],
         "--target-error is a relative error between 0 and 1 (exclusive), got nan"),
        ("render-max-time-inf", ["render", "cornell_box", "--max-time", "inf"],
         "--max-time must be a positive number of seconds, got inf"),
        ("report-max-time-zero", ["report", "--out", "r", "--max-time", "0"], "--max-time must be a positive"),
        ("render-workers-absurd", ["render", "cornell_box", "--workers", str(10**9)], "--workers"),
        ("sweep-workers-zero", ["fit-sweep", "--config", "quick", "--out", "s", "--workers", "0"], "--workers"),
        # ---- fit-sweep
        ("sweep-missing", ["fit-sweep", "--config", "nope.json", "--out", "s"], "nope"),
        ("sweep-malformed", ["fit-sweep", "--config", "{sweep_malformed.json}", "--out", "s"], "malformed JSON"),
        ("sweep-model", ["fit-sweep", "--config", "{sweep_bad_model.json}", "--out", "s"], "gouraud"),
        ("sweep-delta-reference", ["fit-sweep", "--config", "{sweep_delta.json}", "--out", "s"], "no glossy lobe"),
        ("sweep-rgl-truncated", ["fit-sweep", "--config", "{sweep_rgl_truncated.json}", "--out", "s"],
         "is truncated"),
        ("sweep-rgl-glob-nothing", ["fit-sweep", "--config", "{sweep_rgl_nothing.json}", "--out", "s"],
         "matches no file"),
        ("report-rgl-truncated", ["report", "--out", "r", "--no-previews", "--no-fits", "--measured", "{rgl_folder}"],
         "torn_rgb.bsdf' is truncated"),
        # ---- explore (every mistake is found before the server starts)
        ("explore-port-text", ["explore", "--port", "abc"], "argument --port: invalid int value"),
        ("explore-port-negative", ["explore", "--port", "-1"], "--port must be an integer in [0, 65535]"),
        ("explore-port-absurd", ["explore", "--port", "70000"], "--port must be an integer in [0, 65535]"),
        ("explore-host-unknown", ["explore", "--host", "no-such-host.invalid"],
         "--host 'no-such-host.invalid' is not an address or name of this machine"),
        ("explore-host-not-mine", ["explore", "--host", "192.0.2.1"], "--host '192.0.2.1': cannot listen there"),
        ("explore-model", ["explore", "--model", "gouraud"], "unknown model 'gouraud'"),
        ("explore-reference-delta", ["explore", "--reference", '{"type": "dielectric"}'], "no glossy lobe"),
        ("explore-reference-bad-alpha", ["explore", "--reference", '{"type": "roughconductor", "alpha": 0}'],
         "alpha must be a positive number"),
        ("explore-url-file-proc", ["explore", "--url-file", "/proc/url"], "virtual file system"),
        # ---- a user's model file (pbrmodels.Model), through every command that takes one
        ("fit-model-file-missing", ["fit", "nowhere.py:Mine", "--reference", '{"type": "diffuse"}', "--out", "f.json"],
         "model file 'nowhere.py': no such file"),
        ("fit-model-not-py", ["fit", "phong", "--model", "{a_file}", "--reference", '{"type": "diffuse"}',
                              "--out", "f.json"], "give FILE.py or FILE.py:CLASS"),
        ("fit-model-class-missing", ["fit", "{model_ok.py}:Nope", "--reference", '{"type": "diffuse"}',
                                     "--out", "f.json"], "has no model class 'Nope' (its models: Mine)"),
        ("fit-model-syntax", ["fit", "{model_syntax.py}", "--reference", '{"type": "diffuse"}', "--out", "f.json"],
         "failed to import: SyntaxError"),
        ("fit-model-none", ["fit", "{model_none.py}", "--reference", '{"type": "diffuse"}', "--out", "f.json"],
         "defines no pbrmodels.Model subclass"),
        ("fit-model-no-eval", ["fit", "{model_no_eval.py}:Mine", "--reference", '{"type": "diffuse"}',
                               "--out", "f.json"], "no eval(self, xp, p, wi, wo) method"),
        ("fit-model-eval-raises", ["fit", "{model_raises.py}:Mine", "--reference", '{"type": "diffuse"}',
                                   "--out", "f.json"],
         "eval raised KeyError: 'nope' at the default parameters (kd = 0.2, alpha = 0.2) and θi = 0°, θo = 0°"),
        ("fit-model-eval-nan", ["fit", "{model_nan.py}:Mine", "--reference", '{"type": "diffuse"}',
                                "--out", "f.json"], "eval is nan at the default parameters (kd = 0.2, alpha = 0.2)"),
        ("fit-model-eval-negative", ["fit", "{model_negative.py}:Mine", "--reference", '{"type": "diffuse"}',
                                     "--out", "f.json"], "eval is negative"),
        ("fit-model-mitsuba-name", ["fit", "{model_mitsuba_name.py}:Mine", "--reference", '{"type": "diffuse"}',
                                    "--out", "f.json"], "name 'diffuse' is a Mitsuba plugin; choose another name"),
        ("fit-model-our-name", ["fit", "{model_ours_name.py}:Mine", "--reference", '{"type": "diffuse"}',
                                "--out", "f.json"], "name 'merl' is a pbrmodels plugin"),
        ("fit-model-builtin-name", ["fit", "{model_builtin_name.py}:Mine", "--reference", '{"type": "diffuse"}',
                                    "--out", "f.json"], "name 'phong' is taken by the built-in model Phong"),
        ("fit-model-default", ["fit", "{model_default.py}:Mine", "--reference", '{"type": "diffuse"}',
                               "--out", "f.json"], "parameter 'kd': default 2 is outside [low, high] = [0, 1]"),
        ("fit-model-sampling", ["fit", "{model_sampling.py}:Mine", "--reference", '{"type": "diffuse"}',
                                "--out", "f.json"], "unknown sampling lobe 'gauss'; choose from cosine, phong"),
        ("fit-model-jax", ["fit", "{model_math.py}:Mine", "--reference", '{"type": "diffuse"}', "--out", "f.json"],
         "model Mine (model_math): JAX cannot trace its eval: TracerBoolConversionError"),
        ("render-model-drjit", ["render", "cornell_box", "--model", "{model_if.py}", "--spp", "1",
                                "--resolution", "8", "8", "--out", "o.exr"],
         "model Mine (model_if): Dr.Jit cannot trace its eval"),
        ("render-model-no-eval", ["render", "cornell_box", "--model", "{model_no_eval.py}", "--out", "o.exr"],
         "no eval(self, xp, p, wi, wo) method"),
        ("validate-model-missing", ["validate", "mine", "--model", "nowhere.py"], "no such file"),
        ("validate-model-nan", ["validate", "model_nan", "--model", "{model_nan.py}"], "eval is nan"),
        ("sweep-measured-missing", ["fit-sweep", "--config", "quick", "--measured", "nowhere", "--out", "s"],
         "--measured 'nowhere': no such file or folder"),
        ("sweep-measured-other-file", ["fit-sweep", "--config", "quick", "--measured", "{model_default.py}",
                                       "--out", "s"], "not a measured file (MERL *.binary or RGL-EPFL *.bsdf)"),
        ("sweep-measured-none", ["fit-sweep", "--config", "quick", "--measured", "{a_folder}", "--out", "s"],
         "no measured file (MERL *.binary or RGL-EPFL *.bsdf) in it"),
        ("sweep-model-file", ["fit-sweep", "--config", "quick", "--model", "{model_default.py}", "--out", "s"],
         "default 2 is outside"),
        ("report-model-file", ["report", "--out", "r", "--model", "{model_sampling.py}"], "unknown sampling lobe"),
        ("explore-model-file", ["explore", "--model", "{model_no_eval.py}"], "no eval(self, xp, p, wi, wo)"),
        *_json_argument_table(),
    ]


#: How each command takes a JSON object argument (pbrmodels.base.jsonarg): the argv
#: before it, the argv after it, and the name its messages use.
JSON_ARGUMENTS = {
    "fit": (["fit", "phong", "--reference"], ["--out", "f.json"], "--reference"),
    "render": (["render", "cornell_box", "--integrator"], [], "--integrator"),
    "validate": (["validate"], [], "BSDF"),
    "explore": (["explore", "--reference"], [], "--reference"),
}


def _json_argument_table():
    """The same mistakes in every JSON argument, each with the same one-line message naming the option."""
    cases = [
        ("missing", "@missing.json", "cannot read {what} file 'missing.json': no such file"),
        ("folder", "@{a_folder}", "cannot read {what} file '{a_folder}': it is a folder, not a file"),
        ("under-file", "@{a_file}/x.json", "file, not a folder"),
        ("empty-name", "@", "{what}: '@' must be followed by a file name"),
        ("file-malformed", "@{json_line_2.json}",
         "{what} file '{json_line_2.json}' is not valid JSON: Expecting value at line 2 column 7"),
        ("file-list", "@{json_list.json}",
         "{what} file '{json_list.json}' must be a JSON object (a load_dict dictionary), got a list"),
        ("file-latin1", "@{json_latin1.json}", "cannot read {what} file '{json_latin1.json}': it is not UTF-8 text"),
        ("inline-malformed", '{"type": "diffuse",}',
         "{what} is not valid JSON: Expecting property name enclosed in double quotes "
         "at line 1 column 20"),
    ]
    rows = []
    for command, (before, after, what) in JSON_ARGUMENTS.items():
        for name, value, words in cases:
            rows.append((f"{command}-json-{name}", [*before, value, *after], words.replace("{what}", what)))
    for command in ("fit", "validate", "explore"):  # render reads a text not starting with { or @ as a plugin name
        before, after, what = JSON_ARGUMENTS[command]
        rows.append((f"{command}-json-inline-number", [*before, "3", *after],
                     f"{what} must be a JSON object (a load_dict dictionary), got a number"))
    return rows


TABLE = _table()


def _fill(arg: str, files: dict[str, str]) -> str:
    for name, path in files.items():
        arg = arg.replace("{" + name + "}", path)
    return arg


def _snapshot(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def run_bad(argv: list[str], capsys, folder: Path) -> tuple[int, str, str]:
    """Run ``pbrmodels *argv`` in-process in ``folder``; check the promise; return (code, out, err)."""
    before = _snapshot(folder)
    start = time.monotonic()
    code = cli.main(argv)
    seconds = time.monotonic() - start
    out, err = capsys.readouterr()
    assert seconds < HANG_LIMIT_S, f"{argv}: took {seconds:.0f} s"
    assert code == 2, f"{argv}: exit {code}\n{err}"
    assert out == "", f"{argv}: printed on stdout: {out!r}"
    assert err.count("\n") == 1 and err.endswith("\n"), f"{argv}: stderr is not one line: {err!r}"
    assert "Traceback" not in err and err.startswith("pbrmodels"), err
    assert _snapshot(folder) == before, f"{argv}: left {_snapshot(folder) - before}"
    return code, out, err


@pytest.mark.parametrize("argv, words", [pytest.param(a, w, id=i) for i, a, w in TABLE])
def test_bad_input_one_line_exit_2_nothing_left(argv, words, files, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # relative outputs (and render's default out/) land in the watched folder
    _, _, err = run_bad([_fill(a, files) for a in argv], capsys, tmp_path)
    assert _fill(words, files) in err, err


def test_untraceable_model_leaves_later_renders_working(files, tmp_path, capsys, monkeypatch):
    """A model Dr.Jit cannot trace is refused, and nothing of it stays behind: a live
    instance of its plugin would be traced by every later render's BSDF call (CI found
    every render after the table's row failing on the user's ``if``)."""
    monkeypatch.chdir(tmp_path)
    run_bad(["render", "cornell_box", "--model", files["model_if.py"], "--spp", "1",
             "--resolution", "8", "8", "--out", "o.exr"], capsys, tmp_path)
    assert cli.main(["render", "cornell_box", "--spp", "1", "--resolution", "8", "8", "--out", "ok.exr"]) == 0, capsys.readouterr().err
    assert (tmp_path / "ok.exr").stat().st_size > 0


def test_covers_every_command():
    """The table has bad inputs for every command the CLI lists."""
    commands = {argv[0] for _, argv, _ in TABLE if argv}
    assert set(cli.COMMANDS) <= commands, set(cli.COMMANDS) - commands


def test_llvm_version_error_is_one_line(tmp_path, capsys, monkeypatch):
    """A stock LLVM 15 would abort the process: one line, exit 2, nothing written."""
    import pbrmodels.variant

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(pbrmodels.variant, "llvm_version", lambda: (15, 0, 7))
    _, _, err = run_bad(["render", "cornell_box", "--out", str(tmp_path / "o" / "x.exr")], capsys, tmp_path)
    assert "libLLVM 15.0.7" in err


def test_existing_output_left_as_it_was(files, tmp_path, capsys, monkeypatch):
    """A failing command leaves an existing output folder and its files untouched."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "index.html").write_text("the previous report")
    run_bad(["report", "--out", "r", "--scene", "no_such"], capsys, tmp_path)
    assert (tmp_path / "r" / "index.html").read_text() == "the previous report"


@pytest.mark.parametrize("command", sorted(JSON_ARGUMENTS))
def test_json_argument_unreadable_file(command, files, tmp_path, capsys, monkeypatch):
    """A file the user may not read: one line naming the option (simulated, since root reads anything)."""
    import errno

    import pbrmodels.base.jsonarg

    class Forbidden(type(Path())):
        def open(self, *args, **kwargs):
            raise PermissionError(errno.EACCES, "Permission denied", str(self))

    monkeypatch.setattr(pbrmodels.base.jsonarg, "Path", Forbidden)
    monkeypatch.chdir(tmp_path)
    before, after, what = JSON_ARGUMENTS[command]
    _, _, err = run_bad([*before, "@" + files["ok.png"], *after], capsys, tmp_path)
    assert f"cannot read {what} file {files['ok.png']!r}: permission denied" in err, err


def test_json_argument_file_is_read_like_inline(tmp_path):
    """@file gives the dictionary the same text gives inline (a UTF-8 byte-order mark allowed)."""
    from pbrmodels.base.jsonarg import parse_json_argument

    text = '{"type": "roughconductor", "alpha": 0.2, "material": "Cu"}'
    (tmp_path / "ref.json").write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert parse_json_argument("@" + str(tmp_path / "ref.json"), "--reference") == json.loads(text)
    assert parse_json_argument(text, "--reference") == json.loads(text)
    # what the callers do after parsing is theirs: render's --integrator, validate's BSDF, fit's reference
    from pbrmodels.shell.commands.render import parse_integrator
    from pbrmodels.shell.commands.validate import parse_bsdf
    from pbrmodels.fits.reference import parse_reference

    (tmp_path / "path.json").write_text('{"type": "path", "max_depth": 3}')
    assert parse_integrator("@" + str(tmp_path / "path.json")) == {"type": "path", "max_depth": 3}
    assert parse_integrator(" direct ") == "direct"
    assert parse_bsdf("@" + str(tmp_path / "ref.json")) == parse_reference("@" + str(tmp_path / "ref.json"))
    assert parse_bsdf("diffuse") == {"type": "diffuse"}


def test_report_absurd_manifest_spp(tmp_path, capsys, monkeypatch):
    """A scene manifest asking for 10^12 spp fails while the manifests are checked, in one line."""
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "greedy.json").write_text(json.dumps({
        "title": "t", "description": "d", "scene": CORNELL, "spp": {"preview": 10**12, "final": 1},
        "parameters": {"preview": {"resx": 8, "resy": 8}, "final": {"resx": 8, "resy": 8}},
        "renders": [{"label": "ao", "title": "ao", "integrator": {"type": "ao"}}]}))
    monkeypatch.setenv("PBRMODELS_SCENE_PATH", str(scenes))
    monkeypatch.chdir(tmp_path)
    _, _, err = run_bad(["report", "--out", "r", "--scene", "greedy", "--no-previews", "--no-fits"],
                        capsys, tmp_path)
    assert "scene 'greedy', render 'ao'" in err and "spp" in err


def test_report_absurd_manifest_integrator(tmp_path, capsys, monkeypatch):
    """A scene manifest whose integrator asks for 10^6 bounces fails while the manifests are checked."""
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "deep.json").write_text(json.dumps({
        "title": "t", "description": "d", "scene": CORNELL, "spp": {"preview": 4, "final": 4},
        "parameters": {"preview": {"resx": 8, "resy": 8}, "final": {"resx": 8, "resy": 8}},
        "renders": [{"label": "gi", "title": "gi", "integrator": {"type": "path", "max_depth": 10**6}}]}))
    monkeypatch.setenv("PBRMODELS_SCENE_PATH", str(scenes))
    monkeypatch.chdir(tmp_path)
    _, _, err = run_bad(["report", "--out", "r", "--scene", "deep", "--no-previews", "--no-fits"], capsys, tmp_path)
    assert "scene 'deep', render 'gi'" in err and "max_depth must be an integer in [-1, 1024]" in err


# ---------------------------------------------------------------- fuzzing the numeric options

#: Numbers as a user might type them: small, huge, negative, non-finite, not numbers.
NUMBERS = st.one_of(
    st.integers(min_value=0, max_value=64).map(str),  # in range for most options: the command goes on
    st.floats(min_value=0.0, max_value=100.0).map(repr),
    st.integers(min_value=-(2**70), max_value=2**70).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", "abc", "1e400", "-0", "0x10", "1_000", " 3", "nan", "inf", "-inf", "2**32"]),
)

FUZZ = settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))


def _fuzz(argv, capsys, folder):
    """The property: exit 0 or 2; on 2 the promise holds (one line, nothing on stdout, nothing left)."""
    before = _snapshot(folder)
    code = cli.main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in err, f"{argv}\n{err}"
    assert code in (0, 2), f"{argv}: exit {code}\n{err}"
    if code == 2:
        assert out == "" and err.count("\n") == 1, f"{argv}: {out!r} {err!r}"
        assert _snapshot(folder) == before, f"{argv}: left {_snapshot(folder) - before}"


@FUZZ
@given(option=st.sampled_from(["--spp", "--seed", "--max-spp", "--max-time", "--target-error"]), value=NUMBERS,
       width=NUMBERS, height=NUMBERS)
def test_fuzz_render_numbers(option, value, width, height, tmp_path_factory, capsys):
    # --out names a PNG: with every number valid the command still stops (one line), before rendering
    folder = tmp_path_factory.mktemp("fuzz_render")
    _fuzz(["render", "cornell_box", option, value, "--resolution", width, height,
           "--out", str(folder / "x.png")], capsys, folder)


@FUZZ
@given(max_theta=NUMBERS, spp=NUMBERS, width=NUMBERS, height=NUMBERS)
def test_fuzz_fit_numbers(max_theta, spp, width, height, tmp_path_factory, capsys):
    # an unknown reference plugin: valid numbers end at the reference check, before any fit
    folder = tmp_path_factory.mktemp("fuzz_fit")
    _fuzz(["fit", "phong", "--reference", '{"type": "nosuch"}', "--out", str(folder / "f.json"),
           "--max-theta", max_theta, "--verify", str(folder / "v"), "--verify-spp", spp,
           "--verify-resolution", width, height], capsys, folder)


@FUZZ
@given(method=st.sampled_from(["bayer", "blue-noise", "random", "floyd-steinberg"]),
       levels=NUMBERS, size=NUMBERS, seed=NUMBERS, ppd=NUMBERS)
def test_fuzz_halftone_numbers(method, levels, size, seed, ppd, files, tmp_path_factory, capsys):
    folder = tmp_path_factory.mktemp("fuzz_halftone")
    _fuzz(["halftone", files["ok.png"], "--method", method, "--levels", levels, "--size", size,
           "--seed", seed, "--pixels-per-degree", ppd, "--out", str(folder / "h.png")], capsys, folder)


@FUZZ
@given(max_de=NUMBERS)
def test_fuzz_compare_numbers(max_de, files, tmp_path_factory, capsys):
    folder = tmp_path_factory.mktemp("fuzz_compare")
    _fuzz(["compare", files["ok.exr"], files["ok.png"], "--max-delta-e", max_de,
           "--out", str(folder / "d.png")], capsys, folder)


# ---------------------------------------------------------------- what only a real process shows

def _pbrmodels(*args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pbrmodels.shell.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})


def test_process_truncated_exr_keeps_openexr_quiet(files, tmp_path):
    """OpenEXR prints chunk errors on fd 2 and a warning on fd 1: neither reaches the user."""
    done = _pbrmodels("compare", files["truncated.exr"], files["ok.exr"], cwd=tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "truncated or corrupt" in done.stderr, done.stderr


def test_process_internal_error_shows_its_traceback(tmp_path):
    """A bug (not a user's mistake) is not hidden: traceback and exit 1."""
    script = ("import sys, pbrmodels.shell.cli as c, pbrmodels.shell.commands.compare as m\n"
              "def boom(args): raise ZeroDivisionError('a bug')\n"
              "m.run = boom\nsys.exit(c.main(sys.argv[1:]))\n")
    done = subprocess.run([sys.executable, "-c", script, "compare", "a", "b"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and "Traceback" in done.stderr and "ZeroDivisionError" in done.stderr
    assert "internal error" in done.stderr.splitlines()[-1]


# ---------------------------------------------------------------- a full disk

#: The small file system the full-disk rows write to (root mounts it: CI runs as root).
FULL_DISK_BYTES = 1 << 20
#: A tiny report: one scene, two cheap renders (the interruption tests' box without its slow one).
TINY_REPORT_SCENE = {
    "title": "A tiny Cornell box", "description": "for the full-disk rows", "scene": CORNELL,
    "spp": {"preview": 1, "final": 1},
    "parameters": {"preview": {"resx": 32, "resy": 32}, "final": {"resx": 32, "resy": 32}},
    "renders": [{"label": "direct", "title": "direct", "integrator": {"type": "path", "max_depth": 2}},
                {"label": "ao", "title": "ao", "integrator": {"type": "ao"}}],
}


@pytest.fixture(scope="module")
def full_disk(tmp_path_factory):
    """A 1 MiB tmpfs, mounted for the module: :func:`fill` leaves it as full as a row asks."""
    folder = tmp_path_factory.mktemp("full-disk")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={FULL_DISK_BYTES},mode=0777", "tmpfs", str(folder)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.fail(f"the full-disk rows need a small tmpfs, which only root can mount (CI runs as root): "
                    f"mount -t tmpfs at {folder} failed: {done.stderr.strip() or done.returncode}", pytrace=False)
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def fill(folder: Path, leave: int) -> None:
    """Fill the file system of ``folder`` with one file (``.filler``) until ``leave`` bytes are free."""
    filler = folder / ".filler"
    filler.unlink(missing_ok=True)
    free = os.statvfs(folder).f_bavail * os.statvfs(folder).f_frsize
    with open(filler, "wb") as out:
        out.truncate(0)
        out.write(b"\0" * max(0, free - leave))
    assert abs(os.statvfs(folder).f_bavail * os.statvfs(folder).f_frsize - leave) <= 4096


def _contents(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"<folder>"
            for p in sorted(folder.rglob("*")) if p.name != ".filler"}


def _full_disk_table():
    """(id, argv with {full} and the input files' placeholders, bytes left free, earlier outputs
    (relative to {full}: they must be as they were), words of the one line)."""
    no_space = "no space left on the device"
    return [
        ("render-exr", ["render", "cornell_box", "--spp", "1", "--resolution", "128", "128",
                        "--out", "{full}/r/a.exr"], 16384, {"r/a.exr": "an earlier render"},
         f"cannot write '{{full}}/r/a.exr': {no_space}"),
        ("compare-png", ["compare", "{noise_a.exr}", "{noise_b.exr}", "--out", "{full}/d.png"], 8192,
         {"d.png": "an earlier difference"}, f"cannot write '{{full}}/d.png': {no_space}"),
        ("halftone-png", ["halftone", "{noise_a.exr}", "--method", "random", "--out", "{full}/h.png"], 4096, {},
         f"cannot write '{{full}}/h.png': {no_space}"),
        ("fit-json-disk-full", ["fit", "phong", "--reference", '{"type": "diffuse"}', "--out", "{full}/f/fit.json"],
         0, {}, f"cannot write to '{{full}}/f': {no_space}"),
        ("fit-sweep-tables", ["fit-sweep", "--config", "quick", "--out", "{full}/s", "--no-progress"], 16384,
         {"s/notes.txt": "the user's"}, no_space),
        ("validate-html", ["validate", "diffuse", "--quick", "--out", "{full}/v"], 16384, {}, no_space),
        ("report-folder", ["report", "--out", "{full}/rep", "--scene", "tiny_report", "--no-previews",
                           "--no-fits"], 16384, {"rep/index.html": "the previous page", "rep/report.json": "{}"},
         no_space),
    ]


FULL_DISK_TABLE = _full_disk_table()


@pytest.mark.parametrize("argv, leave, earlier, words",
                         [pytest.param(a, l, e, w, id=i) for i, a, l, e, w in FULL_DISK_TABLE])
def test_full_disk_one_line_exit_2_earlier_outputs_intact(argv, leave, earlier, words, files, full_disk, tmp_path,
                                                          capsys, monkeypatch, isolated_fit_cache):
    """Every kind of output on a real full file system: one line naming the file, exit 2,
    nothing partial left there, and what was there before untouched. (A command that
    failed in the middle of its work has printed its progress lines before that line.)"""
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "tiny_report.json").write_text(json.dumps(TINY_REPORT_SCENE))
    monkeypatch.setenv("PBRMODELS_SCENE_PATH", str(scenes))
    monkeypatch.chdir(tmp_path)
    for leftover in full_disk.iterdir():  # an empty disk: the rows before left their earlier outputs
        shutil.rmtree(leftover) if leftover.is_dir() else leftover.unlink()
    for name, text in earlier.items():
        (full_disk / name).parent.mkdir(parents=True, exist_ok=True)
        (full_disk / name).write_text(text)
    fill(full_disk, leave)
    before = _contents(full_disk)
    places = {**files, "full": str(full_disk)}
    code = cli.main([_fill(a, places) for a in argv])
    out, err = capsys.readouterr()
    errors = [line for line in err.splitlines() if ": error: " in line]
    assert code == 2 and out == "" and "Traceback" not in err, err
    assert len(errors) == 1 and err.endswith(errors[0] + "\n"), err
    assert _fill(words, places) in errors[0], err
    assert _contents(full_disk) == before, "the full disk is not as it was"


def test_full_cache_disk_is_one_warning_and_the_command_succeeds(full_disk, tmp_path, capsys, monkeypatch,
                                                                 isolated_fit_cache):
    """The cache is not an output: on a full disk the fit still succeeds, says once that the
    cache is not written, and leaves nothing partial there."""
    from pbrmodels.fits import cache

    for leftover in full_disk.iterdir():
        shutil.rmtree(leftover) if leftover.is_dir() else leftover.unlink()
    monkeypatch.setenv("PBRMODELS_CACHE", str(full_disk / "cache"))
    monkeypatch.setattr(cache, "_unwritable_reported", [])
    fill(full_disk, 4096)
    code = cli.main(["fit", "blinnphong", "--reference", COPPER, "--out", str(tmp_path / "fit.json")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert err.count("\n") == 1 and err.startswith("pbrmodels fit: warning: the cache in ") and \
        "is not written" in err and "no space left on the device" in err, err
    assert json.loads((tmp_path / "fit.json").read_text())["model"] == "blinnphong" and "blinnphong: n =" in out
    assert [p for p in (full_disk / "cache").rglob("*") if p.is_file()] == []


# ---------------------------------------------------------------- a corrupt cache

COPPER = json.dumps({"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2, "material": "Cu"})
#: (id, the entry under $PBRMODELS_CACHE, how it is broken): what a crash of another tool or a full
#: disk leaves. tests/test_caches.py breaks every cache in every way, in-process.
CACHE_TABLE = [
    ("samples-cut-to-5kB", "references/*.npz", lambda data: data[:5000]),
    ("samples-garbage", "references/*.npz", lambda data: bytes(b ^ 0x5A for b in data)),
    ("compiled-solver-truncated", "executables/*.bin", lambda data: data[: len(data) // 2]),
]


def _fit(cache_folder: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pbrmodels.shell.cli", "fit", "blinnphong", "--reference", COPPER,
                           "--out", str(out)], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONUNBUFFERED": "1", "PBRMODELS_CACHE": str(cache_folder)})


def _without_timing(result: dict) -> dict:
    return {k: v for k, v in result.items() if k != "seconds"}


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory) -> tuple[Path, dict]:
    """A cache filled by one ``pbrmodels fit``, and the fit it gave."""
    folder = tmp_path_factory.mktemp("warm-cache")
    done = _fit(folder / "cache", folder / "fit.json")
    assert done.returncode == 0, done.stderr
    return folder / "cache", json.loads((folder / "fit.json").read_text())


@pytest.mark.parametrize("entry, damage", [pytest.param(e, d, id=i) for i, e, d in CACHE_TABLE])
def test_corrupt_cache_is_one_warning_and_the_same_result(entry, damage, warm_cache, tmp_path):
    """A cache entry that cannot be read: one warning line, the entry removed and computed again
    (written whole), and the result the one a clean cache gives (exit 0)."""
    source, expected = warm_cache
    folder = tmp_path / "cache"
    shutil.copytree(source, folder)
    (path,) = folder.glob(entry)
    path.write_bytes(damage(path.read_bytes()))
    done = _fit(folder, tmp_path / "fit.json")
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("\n") == 1, done.stderr
    assert done.stderr.startswith(f"pbrmodels fit: warning: removed an unreadable cache entry, computed again: {path}")
    assert _without_timing(json.loads((tmp_path / "fit.json").read_text())) == _without_timing(expected)
    if path.suffix == ".npz":  # written again, whole
        with np.load(path) as data:
            assert data["f"].ndim == 2
    else:
        import pickle

        assert len(pickle.loads(path.read_bytes())) == 3  # payload, output skeleton, needs LAPACK


def test_an_unlimited_tmpfs_is_not_a_full_disk(tmp_path, full_disk):
    """A file system that counts no blocks at all (tmpfs with size=0: no limit) is written to,
    not refused as full."""
    from pbrmodels.base.atomic import ensure_writable, write_text

    folder = tmp_path / "unlimited"
    folder.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=0", "tmpfs", str(folder)], check=True)
    try:
        assert os.statvfs(folder).f_blocks == 0
        write_text(ensure_writable(folder / "x.txt"), "written")
        assert (folder / "x.txt").read_text() == "written"
    finally:
        subprocess.run(["umount", str(folder)], check=True)
