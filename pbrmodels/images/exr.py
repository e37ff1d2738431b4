"""Float32 OpenEXR files with metadata, written atomically.

Images are NumPy arrays of shape (H, W, C) in linear light. Layers other
than the main RGB image (AOVs) are stored as ``<layer>.<channel>`` channels,
the multi-layer convention every EXR tool understands. Metadata goes into
the header as strings under ``pbrmodels:<key>``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import OpenEXR

from pbrmodels.base.atomic import atomic_path
from pbrmodels.base.errors import UserError, one_line

_CHANNELS = {1: "Y", 3: "RGB", 4: "RGBA"}


def _channel_names(count: int) -> str | list[str]:
    if count in _CHANNELS:
        return _CHANNELS[count]
    return [f"C{i}" for i in range(count)]


def write_exr(path: str | os.PathLike, image: np.ndarray, metadata: dict | None = None,
              layers: dict[str, np.ndarray] | None = None) -> Path:
    """Write ``image`` (H, W, C) and optional AOV ``layers`` as float32 EXR.

    ``metadata`` values that are not strings are stored as JSON. The file
    appears only when complete (temporary file, then rename).
    """
    path = Path(path)
    image = np.ascontiguousarray(np.asarray(image, dtype=np.float32))
    if image.ndim == 2:
        image = image[..., None]
    channels = {}
    names = _channel_names(image.shape[2])
    if isinstance(names, str):
        channels[names] = image if len(names) > 1 else image[..., 0]
    else:
        channels.update({n: np.ascontiguousarray(image[..., i]) for i, n in enumerate(names)})
    for layer, data in (layers or {}).items():
        data = np.asarray(data, dtype=np.float32)
        if data.ndim == 2:
            data = data[..., None]
        if data.shape[:2] != image.shape[:2]:
            raise ValueError(f"layer {layer!r} has shape {data.shape}, image {image.shape}")
        sub = _channel_names(data.shape[2])
        sub = list(sub) if isinstance(sub, str) else sub
        for i, n in enumerate(sub):
            channels[f"{layer}.{n}"] = np.ascontiguousarray(data[..., i])
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for key, value in (metadata or {}).items():
        header[f"pbrmodels:{key}"] = value if isinstance(value, str) else json.dumps(value)
    with atomic_path(path) as tmp:
        with OpenEXR.File(header, channels) as exr:
            exr.write(tmp)
    return path


def read_exr(path: str | os.PathLike) -> tuple[np.ndarray, dict[str, np.ndarray], dict]:
    """Read an EXR written by us, Mitsuba or any other tool.

    Returns ``(image, layers, metadata)``: ``image`` is (H, W, C) float32
    from the unprefixed R, G, B(, A) or Y channels (or the first layer when
    there are none), ``layers`` maps each prefixed layer to its (H, W, C)
    array, and ``metadata`` holds the ``pbrmodels:`` header entries (JSON
    decoded where possible).
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"no such EXR file: {str(path)!r}")
    with _library_output() as noise:
        try:
            with OpenEXR.File(str(path), separate_channels=True) as exr:
                header = dict(exr.header())
                raw = {name: np.asarray(ch.pixels, dtype=np.float32) for name, ch in exr.channels().items()}
            failure = None
        except Exception as error:  # OpenEXR raises plain exceptions for corrupt files
            failure = error
    damaged = any(word in noise.text for word in ("EXR_ERR", "Exception", "corrupt"))
    if failure is not None or damaged:
        said = one_line(noise.text or str(failure))
        why = ("the file is truncated or corrupt" if damaged or "part" in str(failure)
               else "not an OpenEXR file")
        raise UserError(f"cannot read EXR {str(path)!r}: {why} (OpenEXR: {said[:300]})")
    groups: dict[str, dict[str, np.ndarray]] = {}
    for name, data in raw.items():
        layer, _, channel = name.rpartition(".")
        groups.setdefault(layer, {})[channel] = data
    layers = {layer: _stack(chs) for layer, chs in groups.items()}
    image = layers.pop("") if "" in layers else layers.pop(sorted(layers)[0])
    metadata = {}
    for key, value in header.items():
        if key.startswith("pbrmodels:"):
            try:
                metadata[key[10:]] = json.loads(value)
            except (TypeError, ValueError):
                metadata[key[10:]] = value
    return image, layers, metadata


class _Captured:
    text = ""


@contextlib.contextmanager
def _library_output():
    """Capture what C++ libraries (OpenEXR) print on file descriptors 1 and 2
    while the block runs, so that their chunk errors and warnings reach
    neither stream; the text is in the yielded object's ``text`` afterwards.
    Process-wide for its (short) duration: another thread's output in that
    window is captured too."""
    captured = _Captured()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    python_level = io.StringIO()  # the binding also warns through sys.stdout
    with tempfile.TemporaryFile() as sink:
        saved = [os.dup(1), os.dup(2)]
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            with contextlib.redirect_stdout(python_level), contextlib.redirect_stderr(python_level):
                yield captured
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace").strip() + "\n" + python_level.getvalue()
            captured.text = text.strip()


def _stack(channels: dict[str, np.ndarray]) -> np.ndarray:
    order = [c for c in ("R", "G", "B", "A", "Y", "X", "Z") if c in channels]
    order += sorted(c for c in channels if c not in order)
    return np.stack([channels[c] for c in order], axis=-1)
