"""A Mitsuba XML scene and every file it references, as bytes, for workers without a shared file system.

:func:`scene_files` reads the XML file, follows its ``<include
filename=...>`` elements (recursively) and every parameter named
``filename`` (``ply``/``obj``/``serialized`` meshes, ``bitmap`` textures,
environment maps, spectra), substituting ``$name`` parameters from the
given values and the files' ``<default>`` elements, and returns a
:class:`SceneFiles`: the files' bytes under their paths relative to their
common folder, and a SHA-256 digest of it all. A distributed render ships
that object inside each task; the worker writes it once into a folder named
by the digest under its temporary directory (:meth:`SceneFiles.materialize`)
and loads the XML from there. The folder structure is kept, so relative
references resolve as they did on the client.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from pbrmodels.errors import UserError

_PARAMETER = re.compile(r"\$(\w+)")


@dataclass(frozen=True)
class SceneFiles:
    """The bytes of a scene's XML file (``scene``, a relative path) and of
    every file it references (``files``: relative path → bytes)."""

    scene: str
    files: dict = field(hash=False, compare=False)
    digest: str = ""

    def materialize(self, root: str | os.PathLike | None = None) -> Path:
        """Write the files under ``root/<digest>/`` (default: the temporary
        directory) unless already there; return the XML file's path there."""
        folder = Path(root or Path(tempfile.gettempdir()) / "pbrmodels-scenes") / self.digest
        done = folder / ".complete"
        if not done.exists():
            for name, data in self.files.items():
                path = folder / name
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
                tmp.write_bytes(data)
                os.replace(tmp, path)
            done.touch()
        return folder / self.scene


def scene_files(path: str | os.PathLike, parameters: dict | None = None) -> SceneFiles:
    """The :class:`SceneFiles` of the XML scene at ``path`` (see the module
    docstring). Missing referenced files are left out: loading the scene
    reports them as Mitsuba would."""
    top = Path(path).resolve()
    if not top.is_file():
        raise UserError(f"no such scene file: {str(path)!r}")
    found: dict[Path, bytes] = {}
    _collect(top, top.parent, {str(k): str(v) for k, v in (parameters or {}).items()}, found)
    root = Path(os.path.commonpath([str(p.parent) for p in found]))
    files = {p.relative_to(root).as_posix(): data for p, data in sorted(found.items())}
    digest = hashlib.sha256()
    for name, data in files.items():
        digest.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return SceneFiles(scene=top.relative_to(root).as_posix(), files=files, digest=digest.hexdigest()[:32])


def _collect(xml: Path, top_dir: Path, parameters: dict, found: dict) -> None:
    if xml in found:
        return
    data = xml.read_bytes()
    found[xml] = data
    try:
        tree = ET.fromstring(data)
    except ET.ParseError:
        return  # Mitsuba reports the syntax error when the scene is loaded
    values = {d.get("name"): d.get("value", "") for d in tree.iter("default")}
    values.update(parameters)
    for element in tree.iter():
        if element.tag == "include":
            name = element.get("filename")
        elif element.get("name") == "filename":
            name = element.get("value")
        else:
            continue
        if not name:
            continue
        name = _PARAMETER.sub(lambda m: values.get(m.group(1), m.group(0)), name)
        target = _resolve(name, xml.parent, top_dir)
        if target is None:
            continue
        if element.tag == "include" or target.suffix.lower() == ".xml":
            _collect(target, top_dir, parameters, found)
        elif target not in found:
            found[target] = target.read_bytes()


def _resolve(name: str, here: Path, top_dir: Path) -> Path | None:
    """Where Mitsuba's file resolver would find ``name``: as given if
    absolute, else beside the referencing file, else beside the top scene."""
    candidate = Path(name)
    for path in ([candidate] if candidate.is_absolute() else [here / candidate, top_dir / candidate]):
        if path.is_file():
            return path.resolve()
    return None
