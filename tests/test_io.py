"""EXR, PNG and atomic-write helpers."""

from __future__ import annotations

import numpy as np
import pytest

from pbrmodels.base.atomic import atomic_path, ensure_writable
from pbrmodels.base.errors import UserError
from pbrmodels.images.exr import read_exr, write_exr
from pbrmodels.images.imaging import contact_sheet, linear_to_srgb, read_image, srgb_to_linear, write_png


def test_exr_round_trip_with_layers_and_metadata(tmp_path):
    rng = np.random.default_rng(0)
    image = rng.random((6, 7, 3)).astype(np.float32) * 10
    albedo = rng.random((6, 7, 3)).astype(np.float32)
    depth = rng.random((6, 7)).astype(np.float32)
    write_exr(tmp_path / "a.exr", image, {"spp": 64, "plugin": "phong", "params": {"n": 3.5}},
              layers={"albedo": albedo, "depth": depth})
    back, layers, meta = read_exr(tmp_path / "a.exr")
    assert np.array_equal(back, image)
    assert np.array_equal(layers["albedo"], albedo) and np.array_equal(layers["depth"][..., 0], depth)
    assert meta == {"spp": 64, "plugin": "phong", "params": {"n": 3.5}}


def test_reads_exr_written_by_mitsuba(tmp_path):
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    image = np.linspace(0, 4, 5 * 4 * 3, dtype=np.float32).reshape(5, 4, 3)
    mi.Bitmap(image).write(str(tmp_path / "m.exr"))
    back, layers, meta = read_exr(tmp_path / "m.exr")
    np.testing.assert_array_equal(back, image)
    assert layers == {} and meta == {}


def test_read_errors_are_user_errors(tmp_path):
    with pytest.raises(UserError, match="no such EXR"):
        read_exr(tmp_path / "missing.exr")
    (tmp_path / "bad.exr").write_bytes(b"not an exr")
    with pytest.raises(UserError, match="cannot read EXR"):
        read_exr(tmp_path / "bad.exr")


def test_srgb_round_trip_and_png(tmp_path):
    x = np.linspace(0, 1, 11)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=1e-12)
    assert linear_to_srgb(np.array([0.0031308]))[0] == pytest.approx(0.04045, abs=1e-5)
    write_png(tmp_path / "p.png", np.full((3, 4, 3), 0.214041))  # sRGB 0.5
    data, linear = read_image(tmp_path / "p.png")
    assert not linear and data.shape == (3, 4, 3)
    assert data[0, 0, 0] == pytest.approx(128 / 255, abs=1 / 255)


def test_contact_sheet_layout():
    tiles = [np.full((10, 12, 3), v) for v in (0.1, 0.5, 0.9)]
    sheet = contact_sheet(tiles, ["a", "b", "c"], columns=2)
    assert sheet.dtype == np.uint8 and sheet.shape[2] == 3
    assert sheet.shape[1] == 2 * (12 + 6) + 6 and sheet.shape[0] == 2 * (10 + 18 + 6) + 6


def test_atomic_path_leaves_nothing_on_error(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic_path(tmp_path / "x.txt") as tmp:
            open(tmp, "w").write("partial")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_ensure_writable(tmp_path):
    assert ensure_writable(tmp_path / "new" / "f.exr").parent.is_dir()
    (tmp_path / "d").mkdir()
    with pytest.raises(UserError, match="is a directory"):
        ensure_writable(tmp_path / "d")
