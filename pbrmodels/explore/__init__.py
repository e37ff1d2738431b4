"""``pbrmodels explore``: lobes, albedo and previews of the empirical models
against a physically based reference, live in the browser (Bokeh).

:func:`explore` shows the app inside Jupyter; the command ``pbrmodels
explore`` serves it on this machine (:mod:`pbrmodels.explore.server`).
The parts, each its own module:

- :mod:`~pbrmodels.explore.model`: the models' sliders and their BRDF (the
  reference formulas of :mod:`pbrmodels.reference`);
- :mod:`~pbrmodels.explore.references`: presets, JSON, MERL and RGL references;
- :mod:`~pbrmodels.explore.views`: the direction sets and what each plot shows;
- :mod:`~pbrmodels.explore.session`: one page's state and its library calls
  (views, :func:`pbrmodels.fit`, ΔE2000);
- :mod:`~pbrmodels.explore.preview`: the progressive Mitsuba preview;
- :mod:`~pbrmodels.explore.app`: the Bokeh page, layout only.
"""

from pbrmodels.explore.server import explore

__all__ = ["explore"]


def _callable_package():
    """``pbrmodels.explore(...)`` works whichever way the name was reached:
    importing a submodule (``pbrmodels.explore.app``) makes the attribute
    ``pbrmodels.explore`` this package, not the function, so the package
    itself is made callable as :func:`explore`."""
    import sys
    import types

    class _Explore(types.ModuleType):
        def __call__(self, *args, **kwargs):
            return explore(*args, **kwargs)

    sys.modules[__name__].__class__ = _Explore


_callable_package()
