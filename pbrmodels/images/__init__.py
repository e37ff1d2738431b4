"""Images: EXR files with their layers and header (:mod:`~pbrmodels.images.exr`), PNG and colour encoding (:mod:`~pbrmodels.images.imaging`), and image comparison (:mod:`~pbrmodels.images.compare`: ΔE2000, RMSE, relMSE, the noise test).

Imports :mod:`pbrmodels.base` and :mod:`pbrmodels.rendering`.
"""
