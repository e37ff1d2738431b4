"""The public API listed in ``pbrmodels/__init__.py``: every name resolves,
``import pbrmodels`` stays cheap, and ``fit`` spells out its options."""

from __future__ import annotations

import inspect
import subprocess
import sys

import pbrmodels


def test01_every_public_name_resolves():
    for name in pbrmodels.__all__:
        assert getattr(pbrmodels, name) is not None, name
    assert set(pbrmodels.__all__) <= set(dir(pbrmodels))


def test02_public_functions_are_documented():
    for name in pbrmodels.__all__:
        value = getattr(pbrmodels, name)
        if callable(value) or inspect.ismodule(value):
            assert inspect.getdoc(value), f"pbrmodels.{name} has no docstring"


def test03_import_is_lazy():
    """``import pbrmodels`` loads neither Mitsuba, Dr.Jit nor JAX (CLI start-up)."""
    code = ("import sys, pbrmodels; heavy = [m for m in ('mitsuba', 'drjit', 'jax', 'colour', 'OpenEXR') "
            "if m in sys.modules]; print(heavy); sys.exit(1 if heavy else 0)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


def test04_unknown_name_is_an_attribute_error():
    try:
        pbrmodels.no_such_name  # noqa: B018
    except AttributeError as error:
        assert "no_such_name" in str(error)
    else:
        raise AssertionError("expected AttributeError")


def test05_submodule_and_function_names_do_not_clash():
    import pbrmodels.halftone as ht

    assert inspect.ismodule(ht) and inspect.ismodule(pbrmodels.halftone)
    assert callable(ht.halftone)


def test06_fit_spells_out_every_option_of_fit_references():
    """``fit(model, reference, ...)`` has the keyword options of
    ``fit_references``, with the same defaults, each in its docstring."""
    single = inspect.signature(pbrmodels.fit).parameters
    batch = inspect.signature(pbrmodels.fit_references).parameters
    assert not any(p.kind is p.VAR_KEYWORD for p in single.values())
    options = {k: p.default for k, p in batch.items() if p.kind is p.KEYWORD_ONLY}
    assert options == {k: p.default for k, p in single.items() if p.kind is p.KEYWORD_ONLY}
    doc = inspect.getdoc(pbrmodels.fit)
    for name in options:
        assert f"{name} :" in doc, name
