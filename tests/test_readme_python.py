"""The README's "From Python" snippet runs as printed (at a tiny image
size): fit → load back → render side by side → ΔE2000."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parent.parent / "README.md"


def from_python_snippet() -> str:
    text = README.read_text(encoding="utf-8")
    section = text.split("\n## From Python\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_from_python_snippet_runs(tmp_path, monkeypatch, capsys):
    code = from_python_snippet()
    assert len(code.strip().splitlines()) <= 16  # "in a dozen lines"
    small = code.replace("(256, 192)", "(32, 24)").replace("spp=64", "spp=8")
    assert small != code, "the snippet's resolution or spp changed: update this test"
    monkeypatch.chdir(tmp_path)
    exec(compile(small, str(README) + ":From Python", "exec"), {"__name__": "__readme__"})

    import pbrmodels

    image, _, _ = pbrmodels.read_exr(tmp_path / "side_by_side.exr")
    assert image.shape == (24, 64, 3)
    printed = capsys.readouterr().out
    m, mean, p95 = (float(v) for v in re.search(r"m = ([\d.]+), ΔE2000 mean ([\d.]+), p95 ([\d.]+)", printed).groups())
    assert abs(m - 0.2) < 0.02          # m ≈ α, as the README says
    assert 0.0 < mean < 2.0 and mean <= p95
    assert np.all(np.isfinite(image))
