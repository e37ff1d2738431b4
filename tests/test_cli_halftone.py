"""``pbrmodels halftone``: outputs, contact sheet, one-line errors without output."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from pbrmodels.shell.cli import main
from pbrmodels.images.exr import write_exr
from pbrmodels.images.imaging import write_png


@pytest.fixture
def images(tmp_path):
    """A small linear-light EXR render stand-in and its sRGB PNG."""
    y, x = np.mgrid[0:48, 0:64] / 64.0
    linear = np.stack([0.1 + 0.8 * x, 0.5 * y + 0.2, np.full_like(x, 0.3)], axis=-1)
    write_exr(tmp_path / "in.exr", linear.astype(np.float32))
    write_png(tmp_path / "in.png", linear)
    return tmp_path


def read(path):
    with Image.open(path) as im:
        return np.asarray(im)


def run_error(argv, capsys):
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("pbrmodels halftone: error: "), err
    return err


class TestHalftoneCommand:
    def test01_exr_and_png_to_png(self, images, capsys):
        for source in ("in.exr", "in.png"):
            out = images / f"{source}.fs.png"
            assert main(["halftone", str(images / source), "--method", "floyd-steinberg", "--out", str(out)]) == 0
            data = read(out)
            assert data.shape == (48, 64) and set(np.unique(data)) == {0, 255}
            assert "eye-filtered MSE" in capsys.readouterr().out
        # the EXR is linear light, the PNG its 8-bit sRGB encoding: the same tone
        # (to 8 bits), so the same grey on average
        means = [read(images / f"in.{kind}.fs.png").mean() / 255 for kind in ("exr", "png")]
        assert means[0] == pytest.approx(means[1], abs=0.01)

    def test02_levels_serpentine_channels_linear(self, images):
        out = images / "four.png"
        assert main(["halftone", str(images / "in.exr"), "--method", "stucki", "--levels", "4", "--serpentine",
                     "--color", "channels", "--out", str(out)]) == 0
        data = read(out)
        assert data.shape == (48, 64, 3) and set(np.unique(data)) <= {0, 85, 170, 255}
        assert main(["halftone", str(images / "in.exr"), "--method", "bayer", "--size", "4", "--levels", "3",
                     "--space", "linear", "--out", str(out)]) == 0
        # levels 0, 1/2, 1 of linear light, sRGB-encoded into the PNG
        assert set(np.unique(read(out))) <= {0, 188, 255}

    def test03_contact_sheet(self, images, capsys):
        sheet = images / "sheet.png"
        assert main(["halftone", str(images / "in.png"), "--contact-sheet", str(sheet)]) == 0
        data = read(sheet)
        assert data.ndim == 3 and data.shape[1] > 5 * 64 and data.shape[0] > 2 * 48
        out = capsys.readouterr().out
        for name in ("threshold", "bayer", "blue-noise", "floyd-steinberg", "atkinson"):
            assert name in out

    @pytest.mark.parametrize("extra, message", [
        (["--method", "dots"], "unknown method"),
        (["--levels", "1"], "--levels must be >= 2"),
        (["--levels", "two"], "--levels must be an integer"),
        (["--method", "bayer", "--size", "6"], "power of two"),
        (["--color", "grey"], "color"),
        (["--pixels-per-degree", "-3"], "pixels-per-degree"),
    ])
    def test04_bad_options(self, images, capsys, extra, message):
        out = images / "out.png"
        err = run_error(["halftone", str(images / "in.png"), "--out", str(out), *extra], capsys)
        assert message in err
        assert not out.exists()

    def test05_bad_files(self, images, capsys):
        out = images / "out.png"
        assert "no such" in run_error(["halftone", str(images / "missing.png"), "--out", str(out)], capsys)
        (images / "junk.png").write_bytes(b"not a png")
        assert "cannot read" in run_error(["halftone", str(images / "junk.png"), "--out", str(out)], capsys)
        (images / "junk.exr").write_bytes(b"not an exr")
        assert "cannot read" in run_error(["halftone", str(images / "junk.exr"), "--out", str(out)], capsys)
        assert not out.exists()

    def test06_bad_outputs_fail_before_work(self, images, capsys):
        source = str(images / "in.png")
        (images / "file").write_text("")
        run_error(["halftone", source, "--out", str(images / "file" / "out.png")], capsys)
        run_error(["halftone", source, "--out", str(images / "out.jpg")], capsys)
        run_error(["halftone", source], capsys)
        (images / "dir.png").mkdir()
        run_error(["halftone", source, "--out", str(images / "ok.png"), "--contact-sheet", str(images / "dir.png")],
                  capsys)
        assert not (images / "ok.png").exists() and not (images / "out.jpg").exists()
