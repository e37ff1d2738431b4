"""The material preview job: outputs, metadata, early failure, atomic writes."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

import pbrmodels.preview as preview
from pbrmodels.base.errors import UserError
from pbrmodels.images.exr import read_exr
from pbrmodels.scenes.builtin import PREVIEW_MATERIALS

SMALL = {k: PREVIEW_MATERIALS[k] for k in ("torrance_sparrow", "roughconductor")}


def test_previews_write_exr_png_and_sheet(tmp_path):
    results = preview.render_previews(tmp_path, spp=4, resolution=(32, 24), materials=SMALL, progress=None)
    assert set(results) == set(SMALL)
    for name, bsdf in SMALL.items():
        image, layers, meta = read_exr(tmp_path / f"{name}.exr")
        assert image.shape == (24, 32, 3) and image.dtype == np.float32
        assert np.isfinite(image).all() and image.mean() > 0.01
        assert meta["plugin"] == bsdf["type"] and meta["parameters"] == bsdf
        assert meta["variant"] == "llvm_ad_rgb" and meta["spp"] == 4 and meta["seed"] == 0
        assert {"mitsuba", "drjit", "pbrmodels", "jax"} <= set(meta["versions"])
        assert (tmp_path / f"{name}.png").stat().st_size > 100
    assert (tmp_path / "contact_sheet.png").exists()
    mode = stat.S_IMODE(os.stat(tmp_path / "contact_sheet.png").st_mode)
    assert mode & stat.S_IRGRP, "outputs get the usual permissions, not mkstemp's 0600"


def test_same_seed_same_pixels(tmp_path):
    a = preview.render_previews(tmp_path / "a", spp=2, resolution=(16, 12), materials=SMALL, progress=None)
    b = preview.render_previews(tmp_path / "b", spp=2, resolution=(16, 12), materials=SMALL, progress=None)
    for name in SMALL:
        assert np.array_equal(read_exr(a[name]["exr"])[0], read_exr(b[name]["exr"])[0])


def test_unwritable_output_fails_before_rendering(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(preview, "render_converged", lambda *a, **k: calls.append(1))
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(UserError, match="cannot write"):
        preview.render_previews(blocker / "out", spp=1, materials=SMALL, progress=None)
    if os.geteuid() != 0:  # root ignores permission bits
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        with pytest.raises(UserError):
            preview.render_previews(ro, spp=1, materials=SMALL, progress=None)
    assert not calls


def test_interrupted_write_leaves_no_partial_exr(tmp_path, monkeypatch):
    import OpenEXR

    real_write = OpenEXR.File.write

    def write_then_die(self, path):
        real_write(self, path)  # the temporary file exists, complete or not...
        raise KeyboardInterrupt  # ...when the user presses Ctrl-C

    monkeypatch.setattr(OpenEXR.File, "write", write_then_die)
    with pytest.raises(KeyboardInterrupt):
        preview.render_previews(tmp_path, spp=1, resolution=(8, 8), materials=SMALL, progress=None)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_cli_render_main_job_options(tmp_path, capsys):
    from pbrmodels.shell.cli import main

    assert main(["render", "--out", str(tmp_path), "--spp", "0"]) == 2
    assert "--spp must be a positive integer" in capsys.readouterr().err
    assert main(["render", "--out", str(tmp_path), "--variant", "nope_rgb"]) == 2
    assert "unknown variant 'nope_rgb'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
