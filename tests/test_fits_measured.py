"""Fits to measured data: the MERL table's own sample set, spectral and
polarized references reduced to linear sRGB, sweeps over MERL files, the
report's measured section, and the fit CLI's answers to bad MERL files.

No MERL file is committed or downloaded: the tables are built here from
Mitsuba's ``roughconductor`` / ``roughplastic`` with
:func:`pbrmodels.measured.tabulate_bsdf`.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from pbrmodels import measured
from pbrmodels.shell.cli import main
from pbrmodels.fits.directions import measured_directions
from pbrmodels.fits.reference import (WAVELENGTHS, eval_bsdf, load_bsdf, sample_reference, sampling_variant,
                                      spectra_to_linear_srgb)
from pbrmodels.base.errors import UserError

from helpers import MERL_CONDUCTOR as CU
from helpers import MERL_PLASTIC as PLASTIC

#: A real RGL-EPFL RGB file (tests/data/rgl/SOURCES.md); the measured_polarized cases only need a file
#: that exists (pBSDF headers are Mitsuba's to read).
RGL_RGB = str(Path(__file__).parent / "data" / "rgl" / "paper_white_rgb.bsdf")


@pytest.fixture(scope="module")
def merl_files(tmp_path_factory, merl_tables):
    """Two MERL-format files: Cu (Beckmann α = 0.2) and a red rough plastic, in a folder of their own
    (the sweep test globs it); copies of the session's tables (tests/conftest.py)."""
    folder = tmp_path_factory.mktemp("merl")
    paths = {}
    for name, table in (("cu-beckmann-0.2", "conductor"), ("red-plastic-0.1", "plastic")):
        paths[name] = Path(shutil.copyfile(merl_tables[table][0], folder / f"{name}.binary"))
    return paths


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PBRMODELS_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


def random_pairs(count: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(2, count, 3))
    v[..., 2] = np.abs(v[..., 2]) + 0.05
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    return v[0], v[1]


# --------------------------------------------------------------------------
# The measured sample set
# --------------------------------------------------------------------------

class TestMeasuredDirections:
    def test_bins_cut_and_weights(self):
        d = measured_directions(80.0)
        limit = np.cos(np.radians(80.0))
        assert d.name == "measured" and len(d) == len(d.bins)
        assert np.all(d.wi[:, 2] > limit) and np.all(d.wo[:, 2] > limit)
        assert np.all(d.weight > 0)
        # every bin whose centre pair is inside the cut is in the set, once
        wi, wo = measured.directions_from_half_diff(*measured.bin_centres())
        inside = np.flatnonzero((wi[:, 2] > limit) & (wo[:, 2] > limit))
        np.testing.assert_array_equal(d.bins, inside)
        # the weights are the bins' measures in dωi dωo: together they cover
        # the pairs with θi, θo < 80°, (2π (1 − cos 80°))²
        both_inside = (2.0 * np.pi * (1.0 - limit)) ** 2
        assert d.weight.sum() == pytest.approx(both_inside, rel=0.01)

    def test_merl_samples_are_the_table(self, merl_files):
        d = measured_directions(80.0)
        reference = {"type": "merl", "filename": str(merl_files["cu-beckmann-0.2"])}
        rho = sample_reference(reference, d)
        table = measured.read_merl(merl_files["cu-beckmann-0.2"])
        np.testing.assert_array_equal(rho, table.f.reshape(-1, 3)[d.bins])


# --------------------------------------------------------------------------
# Fits on the measured set
# --------------------------------------------------------------------------

def test_fit_merl_recovers_alpha(merl_files, tmp_path):
    """Torrance–Sparrow fitted to a MERL table of Beckmann α = 0.2 Cu on the
    table's own bins recovers m ≈ α within 10% (as the analytic fits do)."""
    out = tmp_path / "fit.json"
    reference = json.dumps({"type": "merl", "filename": str(merl_files["cu-beckmann-0.2"])})
    assert main(["fit", "torrance_sparrow", "--reference", reference, "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["sample_set"]["name"] == "measured"
    assert result["sample_set"]["samples"] == len(measured_directions(80.0))
    assert result["params"]["m"] == pytest.approx(0.2, rel=0.10)
    assert result["converged"]


def test_unmeasured_bins_are_left_out(merl_files, tmp_path):
    """Bins marked "not measured" (negative) carry no weight: a table with
    every bin beyond θd = 45° removed fits to the same m, on fewer samples."""
    table = measured.read_merl(merl_files["cu-beckmann-0.2"])
    valid = table.valid.copy()
    valid[:, 45:, :] = False
    path = measured.write_merl(tmp_path / "half.binary", table.f, valid)
    out = tmp_path / "fit.json"
    reference = json.dumps({"type": "merl", "filename": str(path)})
    assert main(["fit", "torrance_sparrow", "--reference", reference, "--out", str(out),
                 "--sample-set", "measured"]) == 0
    result = json.loads(out.read_text())
    d = measured_directions(80.0)
    assert result["sample_set"]["samples"] == int(np.count_nonzero(valid.reshape(-1)[d.bins]))
    assert result["sample_set"]["samples"] < len(d)
    assert result["params"]["m"] == pytest.approx(0.2, rel=0.10)


# --------------------------------------------------------------------------
# Spectral and polarized references
# --------------------------------------------------------------------------

class TestSpectralReferences:
    def test_flat_spectrum_is_white(self):
        np.testing.assert_allclose(spectra_to_linear_srgb(np.full(len(WAVELENGTHS), 0.5)), [0.5] * 3, atol=2e-4)

    def test_single_wavelength_band_is_red(self):
        spectrum = np.where(np.asarray(WAVELENGTHS) >= 620, 1.0, 0.0)
        r, g, b = spectra_to_linear_srgb(spectrum)
        assert r > 5 * abs(g) and r > 5 * abs(b)

    def test_spectral_variant_matches_rgb(self):
        """An RGB reflectance upsampled by Mitsuba in a spectral variant and
        reduced to sRGB comes back as the RGB value (within 1%)."""
        wi, wo = random_pairs(500)
        reference = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8, 0.2, 0.1]}}
        rgb = eval_bsdf(load_bsdf(reference, "llvm_ad_rgb"), wi, wo)
        spectral = eval_bsdf(load_bsdf(reference, "llvm_ad_spectral"), wi, wo)
        np.testing.assert_allclose(spectral * np.pi, np.broadcast_to([0.8, 0.2, 0.1], spectral.shape), rtol=0.01)
        np.testing.assert_allclose(spectral, rgb, rtol=0.01)

    def test_polarized_m00_is_the_unpolarized_value(self):
        """The Mueller matrix's M00 of a rough conductor equals its value in
        the unpolarized spectral variant."""
        wi, wo = random_pairs(500, seed=2)
        unpolarized = eval_bsdf(load_bsdf(CU, "llvm_ad_spectral"), wi, wo)
        polarized = eval_bsdf(load_bsdf(CU, "llvm_ad_spectral_polarized"), wi, wo)
        assert np.mean(unpolarized[:, 0] > 1e-3) > 0.2
        np.testing.assert_allclose(polarized, unpolarized, rtol=1e-4, atol=1e-9)

    def test_measured_plugins_are_routed(self):
        """The file decides: an RGB RGL file stays in the RGB variant (a spectral one goes to the
        spectral variant: tests/test_rgl.py), a polarized measurement goes to the polarized one."""
        assert sampling_variant({"type": "measured", "filename": RGL_RGB}, "llvm_ad_rgb") == "llvm_ad_rgb"
        assert sampling_variant({"type": "measured_polarized", "filename": RGL_RGB}, "llvm_ad_rgb") \
            == "llvm_ad_spectral_polarized"
        assert sampling_variant(CU, "llvm_ad_rgb") == "llvm_ad_rgb"

    @pytest.mark.parametrize("reference, variant, works", [
        ({"type": "measured_polarized", "filename": RGL_RGB}, "llvm_ad_spectral", "llvm_ad_spectral_polarized"),
        ({"type": "measured", "filename": RGL_RGB}, "llvm_ad_spectral_polarized", "llvm_ad_rgb"),
        ({"type": "measured", "filename": RGL_RGB}, "llvm_ad_mono", "llvm_ad_rgb"),
        (CU, "llvm_ad_mono", "llvm_ad_rgb"),
    ])
    def test_unsupported_combination_names_the_variant(self, reference, variant, works):
        with pytest.raises(UserError) as error:
            sampling_variant(reference, variant)
        message = str(error.value)
        assert "\n" not in message and works in message

    def test_cli_unsupported_combination(self, tmp_path, capsys):
        out = tmp_path / "fit.json"
        polarized = json.dumps({"type": "measured_polarized", "filename": RGL_RGB})
        code = main(["fit", "blinnphong", "--reference", polarized, "--variant", "llvm_ad_spectral", "--out", str(out)])
        err = capsys.readouterr().err.strip()
        assert code == 2 and not out.exists()
        assert len(err.splitlines()) == 1 and "llvm_ad_spectral_polarized" in err


# --------------------------------------------------------------------------
# Bad MERL files in the fit CLI
# --------------------------------------------------------------------------

def _header(dims=(90, 90, 180)) -> bytes:
    return np.asarray(dims, "<i4").tobytes()


def _values(value: float) -> bytes:
    return np.full(3 * measured.MERL_BINS, value, "<f8").tobytes()


@pytest.mark.parametrize("kind, needle", [
    ("truncated", "truncated"),
    ("header", "wrong header"),
    ("nan", "NaN"),
    ("folder", "folder"),
    ("missing", "no such file"),
    ("no-valid", "no valid bin"),
])
def test_cli_bad_merl_file(kind, needle, tmp_path, capsys):
    path = tmp_path / f"{kind}.binary"
    if kind == "truncated":
        path.write_bytes(_header() + _values(1.0)[:1000])
    elif kind == "header":
        path.write_bytes(_header((90, 90, 90)) + _values(1.0))
    elif kind == "nan":
        path.write_bytes(_header() + _values(np.nan))
    elif kind == "folder":
        path.mkdir()
    elif kind == "no-valid":
        path.write_bytes(_header() + _values(-1.0))
    out = tmp_path / "fit.json"
    code = main(["fit", "blinnphong", "--reference", json.dumps({"type": "merl", "filename": str(path)}),
                 "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and needle in err and path.name in err
    assert not out.exists()


# --------------------------------------------------------------------------
# Sweeps over MERL files, and the report's measured section
# --------------------------------------------------------------------------

def test_sweep_over_a_glob_of_merl_files(merl_files, tmp_path):
    """A config whose merl filename is a glob: every model against every
    material, as a table and a plot sorted by error."""
    folder = merl_files["cu-beckmann-0.2"].parent
    config = tmp_path / "merl.json"
    config.write_text(json.dumps({"name": "merl", "models": ["lambert", "blinnphong"],
                                  "references": [{"type": "merl", "filename": str(folder / "*.binary")}]}))
    out = tmp_path / "sweep"
    assert main(["fit-sweep", "--config", str(config), "--out", str(out), "--no-progress"]) == 0
    table = json.loads((out / "fits.json").read_text())
    assert len(table["fits"]) == 4
    assert all(f["sample_set"]["name"] == "measured" for f in table["fits"])
    rows = {r["material"]: r for r in table["materials"]["rows"]}
    assert set(rows) == {"cu-beckmann-0.2", "red-plastic-0.1"}
    # a glossy lobe fits a glossy material better than a diffuse one does
    assert all(row["blinnphong"] < row["lambert"] for row in rows.values())
    # sorted by mean error over the models
    means = [np.mean([r[m] for m in table["materials"]["models"]]) for r in table["materials"]["rows"]]
    assert means == sorted(means)
    lines = (out / "materials.csv").read_text().splitlines()
    assert lines[0] == "material,lambert,blinnphong" and len(lines) == 3
    from PIL import Image

    assert Image.open(out / "error_by_material.png").size[0] > 100
    assert "error_by_material.png" in table["plots"]


def test_sweep_glob_matching_nothing(tmp_path, capsys):
    config = tmp_path / "merl.json"
    config.write_text(json.dumps({"references": [{"type": "merl", "filename": "nowhere/*.binary"}]}))
    assert main(["fit-sweep", "--config", str(config), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "matches no file" in err


def test_report_measured_section(merl_files, tmp_path):
    """report --measured at a tiny size: each material beside its fits, ΔE2000 on the page."""
    from pbrmodels.report import build_report

    folder = tmp_path / "merl"
    folder.mkdir()
    source = merl_files["cu-beckmann-0.2"]
    (folder / source.name).write_bytes(source.read_bytes())
    out = tmp_path / "report"
    index = build_report(out, manifests={}, previews=False, fits=False, measured=folder, progress=None,
                         measured_options={"models": ["lambert", "blinnphong"], "resolution": (24, 16), "spp": 4})
    report = json.loads((out / "report.json").read_text())
    (section,) = report["measured"]
    assert section["material"] == "cu-beckmann-0.2"
    by_model = {f["model"]: f for f in section["fits"]}
    assert set(by_model) == {"lambert", "blinnphong"}
    # the glossy fit looks more like the measured copper than a diffuse one
    assert by_model["blinnphong"]["delta_e_mean"] < by_model["lambert"]["delta_e_mean"]
    page = index.read_text()
    assert "Measured materials beside their fits" in page and "ΔE2000 mean" in page
    for f in section["fits"]:
        assert (out / "measured" / "cu-beckmann-0.2" / f"{f['model']}.png").is_file()


def test_report_measured_missing_folder(tmp_path, capsys):
    code = main(["report", "--out", str(tmp_path / "r"), "--no-previews", "--no-fits",
                 "--measured", str(tmp_path / "nothing")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "--measured" in err


def test_measured_files_takes_one_file(tmp_path):
    """``--measured FILE`` adds that file alone (a folder adds each of its files)."""
    from pbrmodels.fits.measured_previews import measured_files

    one = tmp_path / "a.binary"
    one.write_bytes(b"")
    (tmp_path / "b.bsdf").write_bytes(b"")
    (tmp_path / "notes.txt").write_text("")
    assert measured_files(one) == [one]
    assert [p.name for p in measured_files(tmp_path)] == ["a.binary", "b.bsdf"]
