"""What every command's failure handling rests on, used by every other module: the one user-error type (:mod:`~pbrmodels.base.errors`), atomic writes and transactions (:mod:`~pbrmodels.base.atomic`), checked numeric input (:mod:`~pbrmodels.base.limits`), JSON arguments (:mod:`~pbrmodels.base.jsonarg`) and progress bars (:mod:`~pbrmodels.base.progress`).

It imports nothing else of pbrmodels at import time.
"""
