"""pbrmodels.validation and ``pbrmodels validate``: our plugins and Mitsuba built-ins pass,
each deliberately broken BSDF fails on the check that names its fault and on no other."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pbrmodels.shell.cli import main
from pbrmodels.validation import validate

BROKEN = str(Path(__file__).with_name("broken_bsdfs.py"))

#: BSDFs that pass every check (quick settings), by test id
PASSING = {
    "phong": {"type": "phong", "kd": 0.3, "ks": 0.6, "n": 20.0},
    "phong_1975": {"type": "phong", "kd": 0.3, "n": 40.0, "eta": 1.5},
    "blinnphong-n600": {"type": "blinnphong", "kd": 0.1, "ks": 0.8, "n": 600.0},
    "torrance_sparrow": {"type": "torrance_sparrow", "kd": 0.2, "ks": 0.7, "m": 0.2, "eta": 1.5},
    "torrance_sparrow-m0.04-Cu": {"type": "torrance_sparrow", "kd": 0.0, "ks": 1.0, "m": 0.04, "material": "Cu"},
    "kt_transparent": {"type": "kt_transparent", "kt": 0.4, "lobe": "blinnphong", "kd": 0.3, "ks": 0.6, "n": 40.0},
    "diffuse": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.2, 0.5, 0.8]}},
    "roughconductor-beckmann": {"type": "roughconductor", "alpha": 0.2},
    "roughconductor-ggx-Au": {"type": "roughconductor", "distribution": "ggx", "alpha": 0.05, "material": "Au"},
    "plastic": {"type": "plastic"},  # its diffuse base: the delta coat is masked out
    "principled": {"type": "principled", "roughness": 0.4},
}

#: checks a passing BSDF may skip, and why
EXPECTED_SKIPS = {"phong_1975": {"reciprocity"}}  # Phong's W(i) is non-reciprocal by design

CHECKS = ["energy", "albedo_mc", "chi2[θi=0°]", "chi2[θi=45°]", "chi2[θi=80°]", "eval_pdf", "sample_weight",
          "reciprocity", "finite", "scalar_vs_jit", "gradients"]


@pytest.fixture(scope="module")
def merl_file(merl_tables):
    """A MERL-format table of a Beckmann copper (the session's, tests/conftest.py)."""
    import pbrmodels

    pbrmodels.set_variant("llvm_ad_rgb")
    return merl_tables["conductor"][0]


def test_passes_merl(merl_file):
    report = validate({"type": "merl", "filename": str(merl_file)}, quick=True)
    assert report.passed, report.summary()
    assert {c.name for c in report.checks if c.verdict == "skip"} == {"gradients"}  # a table: nothing to differentiate


@pytest.mark.parametrize("name", PASSING)
def test_passes(name):
    report = validate(PASSING[name], quick=True)
    assert [c.name for c in report.checks] == CHECKS
    assert report.passed, report.summary()
    assert {c.name for c in report.checks if c.verdict == "skip"} == EXPECTED_SKIPS.get(name, set())
    assert report["gradients"].data["parameters"], "no differentiable parameter was checked"


# ------------------------------------------------------------ broken BSDFs

BROKEN_CASES = [
    ("pdf", {"chi2[θi=0°]", "chi2[θi=45°]", "chi2[θi=80°]"}),
    ("energy", {"energy"}),
    ("nan_grazing", {"finite"}),
    ("nonreciprocal", {"reciprocity"}),
]


@pytest.mark.parametrize("fault,failing", BROKEN_CASES, ids=[c[0] for c in BROKEN_CASES])
def test_broken_bsdf_fails_on_its_check_only(fault, failing):
    report = validate({"type": f"broken_{fault}", "kd": 0.95 if fault == "energy" else 0.6}, quick=True,
                      plugin="broken_bsdfs")
    assert {c.name for c in report.failures} == failing, report.summary()
    assert not any(c.verdict == "skip" for c in report.checks)


# ------------------------------------------------------------ the command

def test_cli_passes_and_writes_the_report(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["validate", "diffuse", "--quick", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "all checks passed (11 passed, 0 skipped)" in printed
    data = json.loads((out / "validation.json").read_text())
    assert data["passed"] is True and data["failed"] == []
    assert [c["name"] for c in data["checks"]] == CHECKS
    assert data["checks"][0]["data"]["quadrature"][0][0] == pytest.approx(0.5, abs=1e-3)
    page = (out / "index.html").read_text()
    images = ["albedo.png", "lobes.png", "chi2_0.png", "chi2_45.png", "chi2_80.png"]
    for name in images + CHECKS:
        assert name in page
    for name in images:
        assert (out / name).stat().st_size > 10_000  # a real plot, not an empty figure
    assert sorted(p.name for p in out.iterdir()) == sorted(images + ["index.html", "validation.json"])


def test_cli_fails_naming_the_check(capsys):
    status = main(["validate", '{"type": "broken_energy", "kd": 0.95}', "--plugin", BROKEN, "--quick", "--json"])
    captured = capsys.readouterr()
    assert status == 1
    assert "check energy failed: largest albedo 1.1875" in captured.err
    printed = json.loads(captured.out)
    assert printed["failed"] == ["energy"] and "data" not in printed["checks"][0]
    assert [c["verdict"] for c in printed["checks"]].count("fail") == 1


def test_page_names_the_failures():
    from pbrmodels.validation import CheckResult, Report
    from pbrmodels.validation.html import render_html

    report = Report({"type": "x"}, "llvm_ad_rgb", True, [
        CheckResult("energy", "albedo <= 1", 1.2, 1.002, "fail", "largest albedo 1.2"),
        CheckResult("reciprocity", "f(a,b) = f(b,a)", float("nan"), float("nan"), "skip", "declared")])
    page = render_html(report, {})
    assert "FAILED: energy" in page and "<td class='fail'>fail</td>" in page and "<td class='skip'>skip</td>" in page
    assert "largest albedo 1.2" in page and "1.002" in page


@pytest.mark.parametrize("args,message", [
    (['{"type": "phong", "kd": '], r"BSDF is not valid JSON"),
    (['{"kd": 0.5}'], r'must be a JSON object with a "type"'),
    (["@missing.json"], r"cannot read BSDF file 'missing.json'"),
    (["nosuchplugin"], r"cannot load BSDF 'nosuchplugin'"),
    (['{"type": "phong", "kd": -1}'], r"cannot load BSDF 'phong'.*'kd'"),
    (["conductor"], r"only delta or null components"),
    (["diffuse", "--plugin", "no_such_module_xyz"], r"cannot import plugin module 'no_such_module_xyz'"),
    (["diffuse", "--variant", "scalar_rgb"], r"validate runs in a JIT variant"),
    (["diffuse", "--variant", "llvm_nonsense"], r"unknown Mitsuba variant 'llvm_nonsense'"),
], ids=["json", "no-type", "no-file", "unknown-plugin", "bad-parameter", "delta-only", "bad-module",
        "scalar", "unknown-variant"])
def test_cli_bad_input_exits_2_without_output(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "report"
    assert main(["validate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pbrmodels validate: error: ")
    import re

    assert re.search(message, err), err
    assert not out.exists()


def test_cli_reads_a_json_file(tmp_path, capsys):
    path = tmp_path / "bsdf.json"
    path.write_text('{"type": "phong", "kd": [0.2, 0.3], "n": 5}')  # kd with two channels
    assert main(["validate", f"@{path}"]) == 2
    assert "cannot load BSDF 'phong'" in capsys.readouterr().err


def test_library_bad_input_raises_user_error_and_leaves_no_folder(tmp_path):
    from pbrmodels.base.errors import UserError

    with pytest.raises(UserError, match=r"cannot load BSDF 'nosuchplugin'"):
        validate({"type": "nosuchplugin"}, out=tmp_path / "a" / "b")
    assert not (tmp_path / "a").exists()
    with pytest.raises(UserError, match=r"load_dict dictionary with a 'type'"):
        validate(["diffuse"])


def test_plugin_file_that_registers_at_import(tmp_path):
    """A --plugin file without register(): its top level runs again after each variant switch
    (else the scalar check could not load the BSDF in scalar_rgb)."""
    plugin = tmp_path / "my_broken.py"
    plugin.write_text(f"import sys\nsys.path.insert(0, {str(Path(BROKEN).parent)!r})\n"
                      "import broken_bsdfs\nbroken_bsdfs.register()\n")
    report = validate({"type": "broken_nonreciprocal", "kd": 0.5}, quick=True, plugin=str(plugin))
    assert {c.name for c in report.failures} == {"reciprocity"}
    assert report["scalar_vs_jit"].verdict == "pass"


def _has_cuda() -> bool:
    import drjit as dr

    return dr.has_backend(dr.JitBackend.CUDA)


@pytest.mark.skipif(_has_cuda(), reason="this machine has CUDA: cuda_ad_rgb is usable here")
def test_cli_unusable_cuda_variant_exits_2(capsys):
    assert main(["validate", "diffuse", "--variant", "cuda_ad_rgb", "--quick"]) == 2
    assert "cannot activate variant 'cuda_ad_rgb' on this machine" in capsys.readouterr().err
    validate({"type": "diffuse"}, quick=True)  # the default variant works again afterwards


def test_page_escapes_every_value():
    """The page is a Jinja2 template with autoescaping: a BSDF's type, a message or an image name
    with markup or quotes stays text."""
    from pbrmodels.validation import CheckResult, Report
    from pbrmodels.validation.html import render_html

    hostile = "<script>x</script> 'q' & \"d\""
    report = Report({"type": hostile}, "llvm_ad_rgb", False, [
        CheckResult("energy", hostile, 0.5, 1.002, "pass", hostile)])
    page = render_html(report, {"albedo": "a'b.png", "chi2": ["c<d.png"]})
    assert "<script>" not in page and page.count("&lt;script&gt;x&lt;/script&gt; &#39;q&#39; &amp; &#34;d&#34;") >= 3
    assert "src='a&#39;b.png'" in page and "src='c&lt;d.png'" in page
    assert "<div class='banner pass'>every check passed</div>" in page
