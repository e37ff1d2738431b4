"""Shared fixtures: Mitsuba variants, float64 JAX, the plugin cases."""

from __future__ import annotations

import jax
import mitsuba as mi
import pytest

import pbrmodels

jax.config.update("jax_enable_x64", True)

VARIANTS = ["scalar_rgb", "llvm_ad_rgb"]


def use_variant(name: str) -> str:
    if mi.variant() != name:
        pbrmodels.set_variant(name)
    return name


@pytest.fixture(params=VARIANTS)
def variant(request):
    """Each test using it runs once per variant, plugins registered."""
    return use_variant(request.param)


@pytest.fixture
def llvm():
    return use_variant("llvm_ad_rgb")


@pytest.fixture
def scalar():
    return use_variant("scalar_rgb")


@pytest.fixture(autouse=True)
def _fresh_energy_warnings():
    """The plugins warn once per process about each kd + ks > 1; every test starts afresh."""
    from pbrmodels.plugins import params

    params._WARNED.clear()


@pytest.fixture(scope="session")
def merl_tables(tmp_path_factory):
    """{name: (path, MerlData, analytic dict)}: MERL-format files of a Beckmann
    copper and a red rough plastic (no MERL file is committed or downloaded),
    tabulated once per session (``tabulate_bsdf`` evaluates 1.46 M bins)."""
    from helpers import MERL_CONDUCTOR, MERL_PLASTIC

    from pbrmodels import measured

    folder = tmp_path_factory.mktemp("merl-tables")
    out = {}
    for name, bsdf in (("conductor", MERL_CONDUCTOR), ("plastic", MERL_PLASTIC)):
        data = measured.tabulate_bsdf(bsdf, "llvm_ad_rgb")
        out[name] = (measured.write_merl(folder / f"{name}.binary", data.f, data.valid), data, bsdf)
    return out


@pytest.fixture(scope="module")
def isolated_fit_cache(tmp_path_factory):
    """A fresh sample cache for one module, and no process-wide JAX
    compilation cache (the CLI turns one on; called in-process it would
    outlive the module's tests)."""
    from pbrmodels.fits import cache

    patch = pytest.MonkeyPatch()
    patch.setenv("PBRMODELS_CACHE", str(tmp_path_factory.mktemp("fit-cache")))
    patch.setattr(cache, "enable_jax_compilation_cache", lambda: None)
    yield
    patch.undo()


@pytest.fixture(scope="session")
def cluster():
    """The session's one Dask cluster: two worker processes, one Dask thread and two Dr.Jit
    threads each (asked for one: never fewer than two)."""
    from pbrmodels.rendering.distributed import DaskExecutor

    ex = DaskExecutor.local(2, threads=1)
    yield ex
    ex.close()


def pytest_configure(config):
    """The whole run caches fits and compiled solvers in a folder of its own,
    never in the user's ``~/.cache/pbrmodels``: results cannot depend on what
    earlier runs or other checkouts left there (subprocesses inherit it)."""
    import os
    import tempfile

    os.environ["PBRMODELS_CACHE"] = tempfile.mkdtemp(prefix="pbrmodels-test-cache-")
