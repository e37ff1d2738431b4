"""``validate``: every check on one BSDF, in order, into a :class:`Report`."""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import time
import traceback
from pathlib import Path

from pbrmodels.base.errors import UserError, one_line
from pbrmodels.validation import (albedo, chi2, consistency, evaluate, gradients, lobes, reciprocity, robustness,
                                  variants)
from pbrmodels.validation.result import CheckResult, Report

#: the Mitsuba variant ``validate`` runs in unless told otherwise
DEFAULT_VARIANT = "llvm_ad_rgb"


class PluginLoader:
    """Makes a variant active with pbrmodels' plugins and, optionally, a user's module registered.

    Mitsuba binds a registration to the variant that was active, so after
    every variant switch the module registers again: through its
    ``register()`` function when it has one, otherwise by being re-imported
    (its top-level ``mi.register_bsdf`` call runs again).

    Parameters
    ----------
    plugin : str, optional
        A module name (``my_package.my_bsdf``, importable from ``sys.path``
        or the current folder) or a path to a ``.py`` file.
    """

    def __init__(self, plugin: str | None = None):
        self.plugin = plugin
        self.module = None

    def __call__(self, variant: str) -> None:
        from pbrmodels import LLVMVersionError, set_variant

        try:
            set_variant(variant)
        except (ValueError, LLVMVersionError) as error:
            raise UserError(str(error)) from None
        except (ImportError, RuntimeError) as error:  # e.g. a cuda_* variant on a machine without CUDA
            raise UserError(f"cannot activate variant {variant!r} on this machine: {one_line(str(error))}") from None
        if self.plugin is None:
            return
        try:
            if self.module is None:
                self.module = _import(self.plugin)  # its top-level code may register
            elif not hasattr(self.module, "register"):  # run its top level again, for this variant
                if getattr(self.module, "__file__", None) and self.plugin.endswith(".py"):
                    self.module.__spec__.loader.exec_module(self.module)
                else:
                    self.module = importlib.reload(self.module)
            if hasattr(self.module, "register"):
                self.module.register()
        except UserError:
            raise
        except Exception as error:
            raise UserError(f"plugin module {self.plugin!r} failed to register: "
                            f"{type(error).__name__}: {error}") from None


def _import(plugin: str):
    if plugin.endswith(".py") or os.sep in plugin:
        path = Path(plugin)
        if not path.is_file():
            raise UserError(f"plugin file {plugin!r} does not exist")
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[path.stem] = module
        try:
            spec.loader.exec_module(module)
        except Exception as error:
            del sys.modules[path.stem]
            raise UserError(f"cannot import plugin file {plugin!r}: {type(error).__name__}: {error}") from None
        return module
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        return importlib.import_module(plugin)
    except Exception as error:
        raise UserError(f"cannot import plugin module {plugin!r}: {type(error).__name__}: {error}") from None


def _guarded(name: str, claim: str, function, *args, **kwargs) -> CheckResult:
    """Run one check and time it; an exception raised by the BSDF fails that check instead of the run."""
    start = time.perf_counter()
    try:
        result = function(*args, **kwargs)
    except UserError:
        raise
    except Exception as error:
        last = traceback.extract_tb(error.__traceback__)[-1]
        result = CheckResult(name, claim, float("nan"), float("nan"), "fail",
                             f"raised {type(error).__name__}: {error} ({Path(last.filename).name}:{last.lineno})")
    result.seconds = time.perf_counter() - start
    return result


def measured_variant(bsdf_dict: dict, variant: str | None = None) -> str:
    """The variant a BSDF is validated in: ``variant``, or when it is None
    :data:`DEFAULT_VARIANT`, except for Mitsuba's measured files, which
    decide: a ``measured`` RGL-EPFL file holding spectra (its field table,
    :func:`pbrmodels.measured.read_rgl_header`) needs ``llvm_ad_spectral``,
    one holding RGB data an RGB variant, ``measured_polarized`` a polarized
    spectral one. A ``variant`` that cannot evaluate the file, or a file that
    is not an RGL tensor file, is a one-line :class:`UserError`.
    """
    kind = bsdf_dict.get("type")
    if kind not in ("measured", "measured_polarized"):
        return variant or DEFAULT_VARIANT
    if kind == "measured_polarized":
        need, what = "spectral_polarized", "'measured_polarized' evaluates"
    else:
        from pbrmodels.measured import read_rgl_header

        filename = bsdf_dict.get("filename")
        if not isinstance(filename, str) or not filename:
            raise UserError('a "measured" BSDF needs "filename", the path of an RGL-EPFL .bsdf file')
        need = read_rgl_header(filename).colour
        what = f"RGL file {filename!r} holds {'RGB data' if need == 'rgb' else 'spectra'}, which Mitsuba evaluates"
    parts = (variant or DEFAULT_VARIANT).split("_")
    backend = "_".join(parts[:2] if len(parts) > 1 and parts[1] == "ad" else parts[:1])
    mode = (variant or DEFAULT_VARIANT)[len(backend) + 1:]
    target = f"{backend}_{need}"
    if variant is None or mode == need:
        return target
    kind_name = "RGB" if need == "rgb" else need.replace("_", " ")
    raise UserError(f"{what} only in {kind_name} variants, not in {variant!r}: use --variant {target}")


def validate(bsdf_dict: dict, *, variant: str | None = None, quick: bool = False, out=None,
             plugin: str | None = None) -> Report:
    """Run every check on a BSDF and return the report (written to ``out`` when given).

    Parameters
    ----------
    bsdf_dict : dict
        A ``mi.load_dict`` dictionary: one of pbrmodels' plugins, a Mitsuba
        built-in, or a plugin registered by ``plugin``.
    variant : str, optional
        A JIT Mitsuba variant (``llvm_*`` or ``cuda_*``; default
        ``llvm_ad_rgb``, or for a measured file the variant it needs:
        :func:`measured_variant`); the scalar check compares it with its
        ``scalar_*`` counterpart, the gradient check needs an ``_ad_``
        variant. It is left active afterwards.
    quick : bool
        Reduced settings (4-16x fewer samples, fewer angles, coarser grids): a smoke
        test, with less power to detect small errors.
    out : str or os.PathLike, optional
        Folder for ``validation.json``, ``index.html`` and its plots.
    plugin : str, optional
        A module (name or ``.py`` path) that registers the BSDF's plugin;
        see :class:`PluginLoader`.

    Returns
    -------
    Report
        ``report.passed``, ``report.failures``, ``report.summary()``.

    Raises
    ------
    UserError
        Bad input: not a dictionary, a plugin that does not import or load,
        an unknown or scalar variant, an unwritable ``out``.

    Notes
    -----
    The checks, in order: ``energy`` and ``albedo_mc`` (directional albedo
    by quadrature and by sampling), ``chi2[θi=…]`` at 0°, 45° and 80°,
    ``eval_pdf``, ``sample_weight``, ``reciprocity``, ``finite``,
    ``scalar_vs_jit`` and ``gradients``. Only the smooth components are
    validated (delta and null ones are masked out through the
    ``BSDFContext``). A check that raises fails, with the exception as its
    message.

    Examples
    --------
    >>> from pbrmodels.validation import validate
    >>> report = validate({"type": "diffuse"}, quick=True)  # doctest: +SKIP
    >>> report.passed  # doctest: +SKIP
    True
    """
    if not isinstance(bsdf_dict, dict) or "type" not in bsdf_dict:
        raise UserError(f"a BSDF is a load_dict dictionary with a 'type' key, got {bsdf_dict!r}")
    if variant is not None and variant.startswith("scalar"):
        raise UserError(f"validate runs in a JIT variant (llvm_* or cuda_*), not {variant!r}; "
                        f"{variants.counterpart(variant)} checks the scalar path against it")
    variant = measured_variant(bsdf_dict, variant)  # an RGL file's one-line errors, before Mitsuba's
    from pbrmodels.base.atomic import ensure_writable, transaction

    with transaction():  # a run that fails (bad input, an interruption) leaves no folder or file behind
        if out is not None:
            ensure_writable(out, directory=True)  # before the checks: fail early
        activate = PluginLoader(plugin)
        activate(variant)
        with evaluate.reusing_loads():
            report = _run_checks(bsdf_dict, variant, quick, activate)
        if out is not None:
            from pbrmodels.validation.html import write_report

            write_report(report, out)
    return report


def _run_checks(bsdf_dict: dict, variant: str, quick: bool, activate: PluginLoader) -> Report:
    bsdf = evaluate.load_bsdf(bsdf_dict)  # bad parameters: UserError before any check runs
    if not evaluate.validated_flags(bsdf):
        raise UserError(f"{bsdf_dict['type']!r} has only delta or null components (a mirror, a smooth "
                        "interface, a pass-through): there is no density for these checks to test")
    report = Report(bsdf=dict(bsdf_dict), variant=variant, quick=quick)
    add = report.checks.append

    start = time.perf_counter()
    try:
        curves = albedo.albedo_curves(bsdf_dict, quick=quick)
    except UserError:
        raise
    except Exception:  # the two albedo checks report it
        curves = None
    seconds = (time.perf_counter() - start) / 2
    for name, claim, check in (("energy", albedo.ENERGY_CLAIM, albedo.check_energy),
                               ("albedo_mc", albedo.MC_CLAIM, albedo.check_albedo_consistency)):
        if curves is None:  # run it alone to report the exception
            add(_guarded(name, claim, check, bsdf_dict, quick=quick))
        else:
            add(_guarded(name, claim, check, bsdf_dict, curves=curves))
            report.checks[-1].seconds += seconds
    for theta in chi2.ANGLES:
        add(_guarded(f"chi2[θi={theta:g}°]", chi2.CLAIM, chi2.check_chi2, bsdf_dict, theta, quick=quick))
    add(_guarded("eval_pdf", consistency.EVAL_PDF_CLAIM, consistency.check_eval_pdf, bsdf_dict, quick=quick))
    add(_guarded("sample_weight", consistency.WEIGHT_CLAIM, consistency.check_sample_weight, bsdf_dict,
                 quick=quick))
    add(_guarded("reciprocity", reciprocity.CLAIM, reciprocity.check_reciprocity, bsdf_dict, quick=quick))
    add(_guarded("finite", robustness.CLAIM, robustness.check_finite, bsdf_dict, quick=quick))
    add(_guarded("scalar_vs_jit", variants.CLAIM, variants.check_variants, bsdf_dict, activate=activate,
                 quick=quick))
    add(_guarded("gradients", gradients.CLAIM, gradients.check_gradients, bsdf_dict, quick=quick))

    bsdf = evaluate.load_bsdf(bsdf_dict)  # the scalar check switched variants and back
    report.lobes = [lobes.plane_of_incidence(bsdf, theta) for theta in chi2.ANGLES]
    return report
