"""On-disk cache of reference samples; safe to delete at any time.

One ``.npz`` file per (reference, variant, sample set name and version,
Mitsuba version), named by the SHA-256 of those four in canonical JSON, under
``$PBRMODELS_CACHE`` (default ``$XDG_CACHE_HOME/pbrmodels`` or
``~/.cache/pbrmodels``) in ``references/``, and beside them one small
``.json`` file per (reference, variant, Mitsuba version) with the Fresnel
term a Torrance–Sparrow fit borrows (:func:`load_record`), so that a warm
fit does not load Mitsuba at all. Files are written atomically; an
unreadable or mismatched file counts as a miss and is overwritten.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

import numpy as np


def cache_dir() -> Path:
    """The folder reference samples are cached in."""
    root = os.environ.get("PBRMODELS_CACHE")
    if not root:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(base, "pbrmodels")
    return Path(root) / "references"


def reference_key(reference: dict, variant: str, sample_set: str) -> str:
    """SHA-256 of the canonical JSON of what determines the samples."""
    blob = json.dumps({"reference": reference, "variant": variant, "sample_set": sample_set,
                       "mitsuba": _mitsuba_version()}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()


@functools.lru_cache(maxsize=None)
def _mitsuba_version() -> str:
    """Mitsuba's version without importing it (its import costs ~0.2 s)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mitsuba")
    except PackageNotFoundError:
        import mitsuba as mi

        return mi.__version__


def load(key: str, count: int) -> np.ndarray | None:
    """The cached (count, 3) samples for ``key``, or ``None``. A file read
    before in this process, unchanged since (same size and modification
    time), is not read again: a sweep asks for each reference's samples
    once per model."""
    path = cache_dir() / f"{key}.npz"
    try:
        stat = path.stat()
        if stat.st_size <= _MEMO_FILE_BYTES:
            f = _read_once(str(path), stat.st_mtime_ns, stat.st_size).copy()
        else:  # a large set's samples (the measured set: 22 MB): not kept in memory
            f = _read(str(path))
    except (OSError, KeyError, ValueError):
        return None
    return f if f.shape == (count, 3) else None


#: Sample files up to this size are kept in memory once read (at most
#: :data:`_MEMO_FILES` of them: the default set's files are 0.15 MB each).
_MEMO_FILE_BYTES = 1 << 20
_MEMO_FILES = 256


def _read(path: str) -> np.ndarray:
    with np.load(path) as data:
        return data["f"].astype(np.float64)


@functools.lru_cache(maxsize=_MEMO_FILES)
def _read_once(path: str, mtime_ns: int, size: int) -> np.ndarray:
    return _read(path)


def store(key: str, f: np.ndarray, reference: dict, variant: str, sample_set: str) -> None:
    """Write samples for ``key``; a cache that cannot be written is skipped."""
    from pbrmodels.base.atomic import atomic_path

    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(folder / f"{key}.npz") as tmp:
            np.savez(tmp, f=np.asarray(f, dtype=np.float64),
                     meta=json.dumps({"reference": reference, "variant": variant, "sample_set": sample_set}))
    except OSError:
        pass


def load_record(key: str) -> dict | None:
    """The small JSON record cached for ``key`` (see :func:`store_record`), or ``None``."""
    try:
        record = json.loads((cache_dir() / f"{key}.json").read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def store_record(key: str, record: dict) -> None:
    """Cache a small JSON-serializable ``record`` for ``key``; an unwritable cache is skipped."""
    from pbrmodels.base.atomic import atomic_path

    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(folder / f"{key}.json") as tmp:
            Path(tmp).write_text(json.dumps(record, sort_keys=True))
    except OSError:
        pass


def enable_jax_compilation_cache() -> Path:
    """Keep JAX's compiled solvers on disk beside the samples (``jax/``),
    so a second ``pbrmodels fit`` skips most of the compile time, and the
    solvers' executables (``executables/``, :mod:`pbrmodels.fits.executables`),
    so that it skips the tracing too. A process-wide JAX setting: the CLI
    turns it on, the library never does."""
    import jax

    folder = cache_dir().parent / "jax"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return folder
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0)  # every solver kernel, however quick
    from pbrmodels.fits import executables

    executables.enable()  # and the compiled solvers themselves (no tracing when warm)
    return folder
