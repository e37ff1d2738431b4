"""Rendering: a render as a plan of passes and its error (:mod:`~pbrmodels.rendering.convergence`), scenes loaded and rendered (:mod:`~pbrmodels.rendering.render`), and the passes run in-process or on Dask (:mod:`~pbrmodels.rendering.distributed`, the only module that imports Dask).

Imports :mod:`pbrmodels.base` and :mod:`pbrmodels.scenes`.
"""
