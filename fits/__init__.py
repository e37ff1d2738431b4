"""The fitting pipeline (installed as ``pbrmodels.fits``): which Phong,
Blinn-Phong or Torrance–Sparrow parameters come closest to a physically
based Mitsuba BSDF, in BRDF space and in image space.

Public API (listed once, here):

- :func:`fit`, :func:`fit_references` — fit a model to one / many references;
- :func:`run_sweep`, :func:`load_config` — grids of references × models;
- :func:`verify` — image-space check (renders, ΔE2000);
- :func:`fit_image_space`, :class:`ImageSpaceFit` — image-space fits by
  differentiable rendering (figure: :func:`~pbrmodels.fits.plots.plot_image_space`);
- :func:`default_fits` — the report's quick table of fits;
- :func:`plot_lobes`, :func:`plot_sweep`, :func:`plot_material_errors` — figures;
- :func:`default_directions`, :func:`plane_of_incidence_directions`,
  :class:`DirectionSet` — the documented sample sets;
- :func:`sample_reference`, :func:`parse_reference`, :func:`check_reference`
  — references;
- :data:`LOSSES` — ``ngan`` and ``log`` residuals.
"""

from pbrmodels.fits.defaults import default_fits
from pbrmodels.fits.directions import DirectionSet, default_directions, plane_of_incidence_directions
from pbrmodels.fits.fitting import FitWarning, fit, fit_references
from pbrmodels.fits.image_space import ImageSpaceFit, fit_image_space
from pbrmodels.fits.losses import LOSSES
from pbrmodels.fits.plots import plot_lobes, plot_material_errors, plot_sweep
from pbrmodels.fits.reference import check_reference, parse_reference, sample_reference
from pbrmodels.fits.sweep import load_config, run_sweep
from pbrmodels.fits.verify import verify

__all__ = [
    "LOSSES",
    "DirectionSet",
    "FitWarning",
    "ImageSpaceFit",
    "check_reference",
    "default_fits",
    "default_directions",
    "fit",
    "fit_image_space",
    "fit_references",
    "load_config",
    "parse_reference",
    "plane_of_incidence_directions",
    "plot_lobes",
    "plot_material_errors",
    "plot_sweep",
    "run_sweep",
    "sample_reference",
    "verify",
]
