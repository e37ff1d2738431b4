"""Real RGL-EPFL measurements as fit references: the tensor file's header, the
variant each file is sampled in, the treatment of negative values and albedo
above 1, and ``fit``, ``fit-sweep``, ``report --measured`` and ``validate`` on them.

The two files in ``tests/data/rgl/`` are real measurements from the RGL-EPFL
material database (J. Dupuy and W. Jakob, "An Adaptive Parameterization for
Efficient Material Acquisition and Rendering", SIGGRAPH Asia 2018); their
source is in ``tests/data/rgl/SOURCES.md``. Both are RGB files; the spectral
and the out-of-range files are built here from them with Mitsuba's own
``mitsuba.tensor_io.write``.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

from pbrmodels import measured
from pbrmodels.shell.cli import main
from pbrmodels.base.errors import UserError
from pbrmodels.fits import reference as ref
from pbrmodels.fits.directions import default_directions

RGL = Path(__file__).parent / "data" / "rgl"
PAPER = RGL / "paper_white_rgb.bsdf"
YELLOW = RGL / "vch_golden_yellow_rgb.bsdf"
FILES = {"paper_white_rgb": PAPER, "vch_golden_yellow_rgb": YELLOW}


def measured_ref(path) -> dict:
    return {"type": "measured", "filename": str(path)}


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PBRMODELS_CACHE", str(tmp_path_factory.getbasetemp() / "rgl-cache"))


# --------------------------------------------------------------------------
# Files built from the real ones
# --------------------------------------------------------------------------

def read_fields(path) -> dict:
    """Every field of a tensor file as a numpy array (through the header reader under test)."""
    header = measured.read_rgl_header(path)
    data = Path(path).read_bytes()
    return {name: np.frombuffer(data, f.dtype, int(np.prod(f.shape)), f.offset).reshape(f.shape).copy()
            for name, f in header.fields.items()}


def write_fields(path, fields: dict) -> Path:
    """A tensor file written by Mitsuba's own writer (which prints a line: kept off the test's output)."""
    from mitsuba import tensor_io

    with contextlib.redirect_stdout(io.StringIO()):
        tensor_io.write(str(path), **fields)
    return Path(path)


#: The wavelengths (nm) of the spectral file built from an RGB one.
SPECTRAL_NM = np.array([360.0, 500.0, 650.0, 830.0], np.float32)


@pytest.fixture(scope="module")
def grey_files(tmp_path_factory):
    """The paper's measurement made grey (every channel its green one), once as an RGB file and once
    as a spectral file with the same flat spectrum: a flat spectrum is the grey (s, s, s) in linear sRGB."""
    folder = tmp_path_factory.mktemp("rgl-grey")
    fields = read_fields(PAPER)
    grey = np.repeat(fields["rgb"][:, :, 1:2], 3, axis=2)
    rgb = write_fields(folder / "grey_rgb.bsdf", {**fields, "rgb": grey})
    spectral = {k: v for k, v in fields.items() if k != "rgb"}
    spectral["wavelengths"] = SPECTRAL_NM
    spectral["spectra"] = np.ascontiguousarray(np.repeat(fields["rgb"][:, :, 1:2], len(SPECTRAL_NM), axis=2))
    return {"rgb": rgb, "spectral": write_fields(folder / "grey_spec.bsdf", spectral)}


@pytest.fixture(scope="module")
def bright_file(tmp_path_factory):
    """The paper's measurement × 1.6: its albedo exceeds 1 at every incident angle in every channel."""
    fields = read_fields(PAPER)
    path = tmp_path_factory.mktemp("rgl-bright") / "bright_rgb.bsdf"
    return write_fields(path, {**fields, "rgb": fields["rgb"] * np.float32(1.6)})


# --------------------------------------------------------------------------
# The committed files and their header
# --------------------------------------------------------------------------

def test_committed_files_are_the_cited_ones():
    """The files are byte for byte the ones SOURCES.md lists (size and SHA-256), which cites the paper."""
    sources = (RGL / "SOURCES.md").read_text()
    assert "Dupuy" in sources and "Jakob" in sources and "SIGGRAPH Asia 2018" in sources
    for name, path in FILES.items():
        row = re.search(rf"\| {name}\.bsdf \|[^|]*\| ([\d,]+) \| ([0-9a-f]{{64}}) \|", sources)
        assert row, name
        assert path.stat().st_size == int(row.group(1).replace(",", ""))
        assert hashlib.sha256(path.read_bytes()).hexdigest() == row.group(2)


class TestHeader:
    @pytest.mark.parametrize("path, description", [(PAPER, "White A4 paper"), (YELLOW, "Golden Yellow VCH508N")])
    def test_real_files_are_rgb_and_isotropic(self, path, description):
        header = measured.read_rgl_header(path)
        assert header.colour == "rgb" and header.isotropic
        assert description in header.description
        assert header.resolution[2] == 3 and "wavelengths" not in header.fields

    def test_spectral_file(self, grey_files):
        header = measured.read_rgl_header(grey_files["spectral"])
        assert header.colour == "spectral"
        assert header.resolution[2] == len(SPECTRAL_NM)

    def test_fields_are_where_the_header_says(self):
        """The field table gives the data: theta_i as Mitsuba stores it, increasing from 0."""
        theta = read_fields(PAPER)["theta_i"]
        assert theta[0] == 0 and np.all(np.diff(theta) > 0) and theta[-1] <= np.pi / 2 + 1e-6

    @pytest.mark.parametrize("make, words", [
        (lambda p: p.write_text("not a tensor"), "not an RGL-EPFL tensor file"),
        (lambda p: p.write_bytes(PAPER.read_bytes()[:100_000]), "is truncated: 100000 bytes"),
        (lambda p: p.write_bytes(PAPER.read_bytes()[:200]), "shorter than its field table"),
        (lambda p: p.write_bytes(b"tensor_"), "shorter than the tensor-file header"),
        (lambda p: p.mkdir(), "is a folder"),
        (lambda p: None, "no such file"),
    ])
    def test_bad_files_one_line(self, make, words, tmp_path):
        path = tmp_path / "bad.bsdf"
        make(path)
        with pytest.raises(UserError) as error:
            measured.read_rgl_header(path)
        assert words in str(error.value) and "bad.bsdf" in str(error.value) and "\n" not in str(error.value)

    def test_tensor_file_without_measurement(self, tmp_path):
        fields = {k: v for k, v in read_fields(PAPER).items() if k != "rgb"}
        with pytest.raises(UserError, match="neither 'rgb' nor 'spectra'"):
            measured.read_rgl_header(write_fields(tmp_path / "no_rgb.bsdf", fields))


# --------------------------------------------------------------------------
# The variant each file is sampled in
# --------------------------------------------------------------------------

class TestVariant:
    def test_rgb_file_in_the_rgb_variant(self):
        assert ref.sampling_variant(measured_ref(YELLOW), "llvm_ad_rgb") == "llvm_ad_rgb"

    def test_spectral_file_in_the_spectral_variant(self, grey_files):
        assert ref.sampling_variant(measured_ref(grey_files["spectral"]), "llvm_ad_rgb") == "llvm_ad_spectral"
        assert ref.sampling_variant(measured_ref(grey_files["spectral"]), "llvm_ad_spectral") == "llvm_ad_spectral"

    def test_polarized_as_before(self):
        assert ref.sampling_variant({"type": "measured_polarized", "filename": str(PAPER)}, "llvm_ad_rgb") \
            == "llvm_ad_spectral_polarized"

    @pytest.mark.parametrize("variant", ["llvm_ad_spectral", "llvm_ad_spectral_polarized", "llvm_ad_mono"])
    def test_rgb_file_refuses_other_modes(self, variant):
        with pytest.raises(UserError) as error:
            ref.sampling_variant(measured_ref(PAPER), variant)
        message = str(error.value)
        assert "\n" not in message and "RGB data" in message and "use --variant llvm_ad_rgb" in message

    def test_spectral_and_rgb_files_sample_alike(self, grey_files):
        """A flat spectrum sampled in the spectral variant and reduced to sRGB is the grey of the same
        measurement stored as RGB and sampled in the RGB variant (within 1 %: the spectral file's
        interpolation over wavelength is exact for a flat spectrum)."""
        d = default_directions()
        spectral = ref.sample_reference(measured_ref(grey_files["spectral"]), d, use_cache=False)
        rgb = ref.sample_reference(measured_ref(grey_files["rgb"]), d, use_cache=False)
        assert np.mean(rgb[:, 1]) > 0.1
        close = np.all(np.isclose(spectral, rgb, rtol=0.01, atol=2e-4), axis=1)
        # Observed twice in ~50 runs, cause not found: after a variant switch, Mitsuba's measured in
        # llvm_ad_spectral returned 112 pairs (1.8 %; θi = 0 ones) shifted by one pair, 1-6 % off; every
        # other pair agreed. So: all but 3 % of the pairs within 1 %, and the median exactly.
        assert np.mean(close) > 0.97, np.flatnonzero(~close)[:10]
        assert np.median(np.abs(spectral - rgb) / rgb.clip(1e-6)) < 1e-3


# --------------------------------------------------------------------------
# Negative values and albedo above 1
# --------------------------------------------------------------------------

def independent_eval(path, directions) -> np.ndarray:
    """f = eval / cos θo of an RGL file at ``directions``, with plain Mitsuba calls in llvm_ad_rgb."""
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(directions.wi.T.astype(np.float32))
    value = bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(directions.wo.T.astype(np.float32)))
    return np.asarray(value, np.float64).reshape(3, -1).T / directions.wo[:, 2:3]


class TestTreatment:
    def test_negatives_become_zero_per_channel(self):
        d = default_directions()
        rho = np.full((len(d), 3), 0.05)
        rho[::7, 2] = -0.01
        treated, record = ref.treat_measurement(rho, d, 80.0)
        assert np.all(treated >= 0)
        np.testing.assert_array_equal(treated[::7, 2], 0.0)
        np.testing.assert_array_equal(treated[:, :2], rho[:, :2])  # the other channels untouched
        assert record["negative_fraction"][:2] == [0.0, 0.0]
        assert record["negative_fraction"][2] == pytest.approx(len(rho[::7]) / len(rho), abs=1e-6)
        assert record["most_negative"] == [0.0, 0.0, -0.01]
        assert record["clipped_fraction"] == [0.0, 0.0, 0.0]

    def test_albedo_above_one_is_scaled_to_one(self):
        """A Lambertian reference of albedo 1.25 in red: red is scaled to albedo 1 at every θi."""
        d = default_directions()
        rho = np.broadcast_to(np.array([1.25, 0.5, 0.2]) / np.pi, (len(d), 3)).copy()
        treated, record = ref.treat_measurement(rho, d, 80.0)
        _, before = ref.directional_albedo(rho, d)
        _, after = ref.directional_albedo(treated, d)
        np.testing.assert_allclose(before[:, 0], 1.25, rtol=1e-3)
        np.testing.assert_allclose(after[:, 0], 1.0, rtol=1e-12)
        np.testing.assert_array_equal(treated[:, 1:], rho[:, 1:])
        assert record["clipped_fraction"] == [1.0, 0.0, 0.0]
        assert record["albedo_max"][0] == pytest.approx(1.25, rel=1e-3)
        assert len(record["clipped_theta_i_deg"]) == len(np.unique(d.theta_i))

    def test_yellow_negative_fraction_matches_an_independent_count(self, tmp_path):
        """The fit reports the share of the golden yellow's samples that Mitsuba evaluates negative:
        the same count as plain Mitsuba calls at the same pairs give (a third of its blue, none of
        its red and green, within the fitted region)."""
        out = tmp_path / "fit.json"
        assert main(["fit", "lambert", "--reference", json.dumps(measured_ref(YELLOW)), "--out", str(out)]) == 0
        record = json.loads(out.read_text())["reference_artefacts"]
        d = default_directions()
        f = independent_eval(YELLOW, d)
        limit = np.cos(np.radians(80.0)) - 1e-9
        inside = (d.wi[:, 2] >= limit) & (d.wo[:, 2] >= limit) & (d.weight > 0)
        expected_fitted = np.mean(f[inside] < 0, axis=0)
        expected_all = np.mean(f < 0, axis=0)
        np.testing.assert_allclose(record["negative_fraction_fitted"], expected_fitted, atol=2e-6)
        np.testing.assert_allclose(record["negative_fraction"], expected_all, atol=2e-6)
        assert record["negative_fraction_fitted"][:2] == [0.0, 0.0]
        assert 0.2 < record["negative_fraction_fitted"][2] < 0.4
        assert record["most_negative"][2] == pytest.approx(f[:, 2].min(), rel=1e-5)

    def test_paper_has_no_artefact(self, tmp_path):
        out = tmp_path / "fit.json"
        assert main(["fit", "lambert", "--reference", json.dumps(measured_ref(PAPER)), "--out", str(out)]) == 0
        record = json.loads(out.read_text())["reference_artefacts"]
        assert record["negative_fraction"] == [0.0, 0.0, 0.0] and record["clipped_fraction"] == [0.0, 0.0, 0.0]
        assert all(0.7 < a < 1.0 for a in record["albedo_max"])  # white paper: high, below 1

    def test_bright_file_is_clipped_and_fitted(self, bright_file, tmp_path):
        """A measurement reflecting more than it receives: every θi scaled to albedo 1, and the
        fitted Lambert then reflects what came in (kd ≈ 1), not 1.6 times the paper's albedo."""
        out = tmp_path / "fit.json"
        assert main(["fit", "lambert", "--reference", json.dumps(measured_ref(bright_file)),
                     "--out", str(out)]) == 0
        result = json.loads(out.read_text())
        record = result["reference_artefacts"]
        assert min(record["albedo_max"]) > 1.2
        assert record["clipped_fraction"] == [1.0, 1.0, 1.0]
        assert record["clipped_theta_i_deg"][0] == 0.0
        assert all(0.9 < kd <= 1.0 for kd in result["params"]["kd"])


# --------------------------------------------------------------------------
# Fits to the real files
# --------------------------------------------------------------------------

@pytest.mark.parametrize("model", ["blinnphong", "torrance_sparrow"])
@pytest.mark.parametrize("name", sorted(FILES))
def test_fit_real_file_in_rgb(name, model, tmp_path, monkeypatch, capsys):
    """A fit to each shipped file runs in the RGB variant and reports its quality and artefacts."""
    import mitsuba as mi

    seen = []
    original = ref.eval_bsdf

    def spy(bsdf, wi, wo):
        seen.append(mi.variant())
        return original(bsdf, wi, wo)

    monkeypatch.setattr(ref, "eval_bsdf", spy)
    monkeypatch.setenv("PBRMODELS_CACHE", str(tmp_path / "cache"))  # sampled here, not read from the cache
    out = tmp_path / "fit.json"
    assert main(["fit", model, "--reference", json.dumps(measured_ref(FILES[name])), "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert seen == ["llvm_ad_rgb"]
    assert result["sample_set"]["variant"] == "llvm_ad_rgb"
    quality = result["fit_quality"]
    for key in ("relative_l2_fitted", "relative_l2_all", "worst_relative_fitted", "reflected_light_error"):
        assert np.isfinite(quality[key]) and quality[key] >= 0, key
    # The paper is nearly Lambertian: Torrance-Sparrow runs to m ≈ 1.06 rad, where the lobe is flat in
    # m, and stops at its step limit there (converged: false, reported as such); the others converge.
    assert result["converged"] or (name, model) == ("paper_white_rgb", "torrance_sparrow")
    assert "reference_artefacts" in result and "reference_artefacts" in result["how_to_read"]
    if name == "paper_white_rgb":  # mostly diffuse: every model reflects its light within a few percent
        assert quality["reflected_light_error"] < 0.08
    else:  # a saturated glossy vinyl: the lobe's reflected light within 60 % (blue, nearly black, weighs in)
        assert quality["reflected_light_error"] < 0.6
        assert result["reference_artefacts"]["negative_fraction_fitted"][2] > 0.2
        blue = result["reference_artefacts"]["negative_fraction_fitted"][2]
        assert f"0.0%/0.0%/{blue:.1%} of R/G/B negative (set to 0)" in capsys.readouterr().out
    shape = result["params"].get("n", result["params"].get("m"))
    assert shape > 0 and np.isfinite(shape)


def test_fit_spectral_file_in_the_spectral_variant(grey_files, tmp_path):
    """A spectral file is sampled in the spectral variant, and --verify renders it there (the fit in RGB)."""
    out = tmp_path / "fit.json"
    assert main(["fit", "lambert", "--reference", json.dumps(measured_ref(grey_files["spectral"])),
                 "--out", str(out), "--verify", str(tmp_path / "verify"), "--verify-resolution", "16", "12",
                 "--verify-spp", "4"]) == 0
    result = json.loads(out.read_text())
    assert result["sample_set"]["variant"] == "llvm_ad_spectral"
    kd = result["params"]["kd"]
    assert kd[0] == pytest.approx(kd[1], rel=0.02) and kd[2] == pytest.approx(kd[1], rel=0.02)  # grey
    assert np.isfinite(result["verify"]["delta_e_mean"])
    assert (tmp_path / "verify" / "reference.exr").is_file()


# --------------------------------------------------------------------------
# Sweeps, the report, validate
# --------------------------------------------------------------------------

def test_sweep_over_a_glob_of_rgl_files(tmp_path):
    config = tmp_path / "rgl.json"
    config.write_text(json.dumps({"name": "rgl", "models": ["lambert", "blinnphong"],
                                  "references": [{"type": "measured", "filename": str(RGL / "*_rgb.bsdf")}]}))
    out = tmp_path / "sweep"
    assert main(["fit-sweep", "--config", str(config), "--out", str(out), "--no-progress"]) == 0
    table = json.loads((out / "fits.json").read_text())
    assert len(table["fits"]) == 4
    assert all(f["sample_set"]["variant"] == "llvm_ad_rgb" and "reference_artefacts" in f for f in table["fits"])
    rows = {r["material"]: r for r in table["materials"]["rows"]}
    assert set(rows) == set(FILES)
    lines = (out / "materials.csv").read_text().splitlines()
    assert lines[0] == "material,lambert,blinnphong" and len(lines) == 3


def test_sweep_rgl_glob_matching_nothing(tmp_path, capsys):
    config = tmp_path / "rgl.json"
    config.write_text(json.dumps({"references": [{"type": "measured", "filename": "nowhere/*.bsdf"}]}))
    assert main(["fit-sweep", "--config", str(config), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "RGL pattern" in err and "matches no file" in err


def test_report_measured_picks_up_rgl_files(tmp_path):
    """report --measured on a folder with an RGL file: fitted, rendered in its variant, artefacts shown."""
    from pbrmodels.report import build_report

    folder = tmp_path / "measured"
    folder.mkdir()
    (folder / YELLOW.name).write_bytes(YELLOW.read_bytes())
    out = tmp_path / "report"
    index = build_report(out, manifests={}, previews=False, fits=False, measured=folder, progress=None,
                         measured_options={"models": ["lambert", "blinnphong"], "resolution": (24, 16), "spp": 4})
    (section,) = json.loads((out / "report.json").read_text())["measured"]
    assert section["material"] == "vch_golden_yellow_rgb"
    assert section["format"] == "RGL rgb" and section["variant"] == "llvm_ad_rgb"
    assert section["artefacts"]["negative_fraction_fitted"][2] > 0.2
    assert {f["model"] for f in section["fits"]} == {"lambert", "blinnphong"}
    assert all(np.isfinite(f["delta_e_mean"]) for f in section["fits"])
    assert (out / "measured" / "vch_golden_yellow_rgb" / "measured.png").is_file()
    page = index.read_text()
    assert "RGL rgb" in page and "negative (set to 0)" in page


class TestValidate:
    def test_variant_follows_the_file(self, grey_files):
        from pbrmodels.validation.runner import measured_variant

        assert measured_variant(measured_ref(PAPER)) == "llvm_ad_rgb"
        assert measured_variant(measured_ref(grey_files["spectral"])) == "llvm_ad_spectral"
        assert measured_variant({"type": "diffuse"}) == "llvm_ad_rgb"
        with pytest.raises(UserError, match="use --variant llvm_ad_spectral"):
            measured_variant(measured_ref(grey_files["spectral"]), "llvm_ad_rgb")

    def test_finite_check_finds_the_negative_values(self):
        """validate's finiteness check fails the golden yellow (negative blue), passes the paper."""
        from pbrmodels import set_variant
        from pbrmodels.validation import check_finite

        set_variant("llvm_ad_rgb")
        yellow = check_finite(measured_ref(YELLOW), quick=True)
        assert yellow.verdict == "fail" and "negative" in yellow.message
        assert check_finite(measured_ref(PAPER), quick=True).verdict == "pass"
