"""Every script in examples/ runs at its defaults, prints a verdict and
exits 0 (its claim holds); each is listed in examples/README.md."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py") if not p.name.startswith(("_", "my_")))


def run_example(name: str, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(EXAMPLES)}
    return subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True,
                          cwd=cwd or EXAMPLES, env=env, timeout=600)


@pytest.mark.parametrize("name", SCRIPTS)
def test_example_passes(name):
    run = run_example(name)
    lines = run.stdout.strip().splitlines()
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert lines and lines[-1].startswith("PASS: "), run.stdout[-3000:]


def test_a_broken_plugin_fails_validation():
    """The same example with its plugin's pdf doubled exits 1, naming the failed checks."""
    run = run_example("validate_my_bsdf.py", "--broken")
    verdict = run.stdout.strip().splitlines()[-1]
    assert run.returncode == 1 and verdict.startswith("FAIL: "), run.stdout[-3000:] + run.stderr[-3000:]
    assert "chi2" in verdict and "albedo_mc" in verdict and "reciprocity" not in verdict, verdict


def test_every_example_is_listed():
    listed = (EXAMPLES / "README.md").read_text(encoding="utf-8")
    assert SCRIPTS, "no examples found"
    for name in SCRIPTS + ["my_bsdf.py"]:
        assert f"`{name}`" in listed, name


def test_examples_use_only_the_public_api():
    """Examples import ``pbrmodels`` and its public subpackages, nothing deeper."""
    import re

    import pbrmodels

    public = {"pbrmodels", *(f"pbrmodels.{n}" for n in pbrmodels._SUBPACKAGES)}
    for name in SCRIPTS:
        text = (EXAMPLES / name).read_text(encoding="utf-8")
        for module in re.findall(r"^\s*(?:from|import)\s+(pbrmodels[\w.]*)", text, re.M):
            assert module in public, f"{name} imports {module}"
