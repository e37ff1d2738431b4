"""Mitsuba-grade checks for any BSDF: ``pbrmodels validate`` as a library.

Each check is a function that takes a ``mi.load_dict`` dictionary (and
options) and returns a :class:`CheckResult` (name, statistic, threshold,
verdict, data for the plot); :func:`validate` runs them all into a
:class:`Report` and, with ``out``, writes ``validation.json`` and an
``index.html`` with its plots. pbrmodels' own plugin tests call the same
functions.

=========================== ============================================== ===========================
check                       claim                                          module
=========================== ============================================== ===========================
``energy``                  quadrature albedo ≤ 1 at every incident angle  :mod:`.albedo`
``albedo_mc``               mean sample weight = quadrature albedo         :mod:`.albedo`
``chi2[θi=…]``              ``sample`` draws from ``pdf`` (Pearson χ²)     :mod:`.chi2`
``eval_pdf``                ``eval``, ``pdf`` = ``eval_pdf``               :mod:`.consistency`
``sample_weight``           weight = eval / pdf at the sampled direction   :mod:`.consistency`
``reciprocity``             f(ωi, ωo) = f(ωo, ωi) for reflection           :mod:`.reciprocity`
``finite``                  finite, ≥ 0 at edge directions and parameters  :mod:`.robustness`
``scalar_vs_jit``           scalar variant = JIT variant                   :mod:`.variants`
``gradients``               AD derivative = finite difference              :mod:`.gradients`
=========================== ============================================== ===========================

Examples
--------
>>> import pbrmodels.validation as validation
>>> report = validation.validate({"type": "roughconductor", "alpha": 0.2}, quick=True)  # doctest: +SKIP
>>> print(report.summary())  # doctest: +SKIP
"""

from pbrmodels.validation.albedo import albedo_curves, check_albedo_consistency, check_energy
from pbrmodels.validation.chi2 import check_chi2, chi2_test
from pbrmodels.validation.consistency import check_eval_pdf, check_sample_weight
from pbrmodels.validation.gradients import check_gradients
from pbrmodels.validation.reciprocity import check_reciprocity
from pbrmodels.validation.result import CheckResult, Report
from pbrmodels.validation.robustness import check_finite
from pbrmodels.validation.runner import DEFAULT_VARIANT, PluginLoader, validate
from pbrmodels.validation.variants import check_variants

__all__ = [
    "CheckResult",
    "DEFAULT_VARIANT",
    "PluginLoader",
    "Report",
    "albedo_curves",
    "check_albedo_consistency",
    "check_chi2",
    "check_energy",
    "check_eval_pdf",
    "check_finite",
    "check_gradients",
    "check_reciprocity",
    "check_sample_weight",
    "check_variants",
    "chi2_test",
    "validate",
]
