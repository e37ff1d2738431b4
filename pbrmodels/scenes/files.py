"""A Mitsuba XML scene and every file it references, as bytes, for workers without a shared file system.

:func:`scene_files` reads the XML file, follows its ``<include
filename=...>`` elements (recursively) and every parameter named
``filename`` (``ply``/``obj``/``serialized`` meshes, ``bitmap`` textures,
environment maps, spectra), substituting ``$name`` parameters from the
given values and the files' ``<default>`` elements, and returns a
:class:`SceneFiles`: the files' bytes under their paths relative to their
common folder, the search folders the scene declares with ``<path
value=...>`` (relative to that common folder too), and a SHA-256 digest of
it all. Files are found as Mitsuba's file resolver finds them: beside the
referencing file, in the declared ``<path>`` folders (the last declared
first), beside the top scene. A distributed render ships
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

from pbrmodels.base.errors import UserError

_PARAMETER = re.compile(r"\$(\w+)")


@dataclass(frozen=True)
class SceneFiles:
    """The bytes of a scene's XML file (``scene``, a relative path) and of
    every file it references (``files``: relative path → bytes)."""

    scene: str
    files: dict = field(hash=False, compare=False)
    digest: str = ""
    folders: tuple = ()

    def materialize(self, root: str | os.PathLike | None = None) -> Path:
        """Write the files under ``root/<digest>/`` (default: the temporary
        directory) unless already there; return the XML file's path there."""
        folder = Path(root or Path(tempfile.gettempdir()) / "pbrmodels-scenes") / self.digest
        done = folder / ".complete"
        if not done.exists():
            for name in self.folders:  # a <path> folder must exist, even one the scene takes nothing from
                (folder / name).mkdir(parents=True, exist_ok=True)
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
    top = _absolute(path)
    if not top.is_file():
        raise UserError(f"no such scene file: {str(path)!r}")
    found: dict[Path, bytes] = {}
    folders: list[Path] = []
    _collect(top, top.parent, {str(k): str(v) for k, v in (parameters or {}).items()}, found, folders)
    root = Path(os.path.commonpath([str(p.parent) for p in found] + [str(f) for f in folders]))
    files = {p.relative_to(root).as_posix(): data for p, data in sorted(found.items())}
    declared = tuple(sorted({f.relative_to(root).as_posix() for f in folders}))
    digest = hashlib.sha256()
    for name, data in files.items():
        digest.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    for name in declared:
        digest.update(b"path\0" + name.encode() + b"\0")
    return SceneFiles(scene=top.relative_to(root).as_posix(), files=files, digest=digest.hexdigest()[:32],
                      folders=declared)


def _collect(xml: Path, top_dir: Path, parameters: dict, found: dict, folders: list) -> None:
    """Add ``xml`` and what it references to ``found``, its ``<path>`` folders to ``folders``
    (in document order: Mitsuba's parser prepends each to the resolver as it reads it)."""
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

    def substituted(text: str) -> str:
        return _PARAMETER.sub(lambda m: values.get(m.group(1), m.group(0)), text)

    for element in tree.iter():
        if element.tag == "path" and element.get("value"):
            folder = Path(substituted(element.get("value")))
            folder = _absolute(folder if folder.is_absolute() else xml.parent / folder)
            if folder.is_dir() and folder not in folders:
                folders.append(folder)  # a missing one: the worker reports it as Mitsuba would here
            continue
        if element.tag == "include":
            name = element.get("filename")
        elif element.get("name") == "filename":
            name = element.get("value")
        else:
            continue
        if not name:
            continue
        target = _resolve(substituted(name), xml.parent, top_dir, folders)
        if target is None:
            continue
        if element.tag == "include" or target.suffix.lower() == ".xml":
            _collect(target, top_dir, parameters, found, folders)
        elif target not in found:
            found[target] = target.read_bytes()


def _absolute(path: str | os.PathLike) -> Path:
    """``path`` made absolute and normalized as written (``a/./b``, ``a/x/../b`` → ``a/b``),
    symbolic links kept: a file reached through a linked folder ships at the place the scene
    names it, relative to the scene, not where the link points.

    Examples
    --------
    >>> _absolute("/data/scene/./meshes/../meshes/a.ply").as_posix()
    '/data/scene/meshes/a.ply'
    """
    return Path(os.path.normpath(os.path.abspath(path)))


def _resolve(name: str, here: Path, top_dir: Path, folders: list | tuple = ()) -> Path | None:
    """Where Mitsuba's file resolver would find ``name``: as given if
    absolute, else beside the referencing file, in the ``<path>`` folders
    declared so far (the last one first), beside the top scene."""
    candidate = Path(name)
    places = [candidate] if candidate.is_absolute() else \
        [here / candidate, *(f / candidate for f in reversed(folders)), top_dir / candidate]
    for path in places:
        if path.is_file():
            return _absolute(path)
    return None


def check_scene_integrators(path: str | os.PathLike, parameters: dict | None = None) -> None:
    """Refuse, in one line, an XML scene whose ``<integrator>`` elements (in
    the file or its ``<include>`` files, nested integrators too) set a count
    that multiplies the work beyond :data:`pbrmodels.base.limits.INTEGRATOR_COUNTS`
    (``max_depth``, ``shading_samples`` ...), after ``$name`` substitution.

    Raises :class:`UserError` naming the file, the integrator, the
    parameter, the allowed range and the value. A file that cannot be read
    or parsed is left to Mitsuba's loader to report.
    """
    from pbrmodels.base import limits

    top = _absolute(path)
    given = {str(k): str(v) for k, v in (parameters or {}).items()}
    seen: set[Path] = set()
    folders: list[Path] = []

    def walk(xml: Path) -> None:
        if xml in seen or not xml.is_file():
            return
        seen.add(xml)
        try:
            tree = ET.fromstring(xml.read_bytes())
        except (ET.ParseError, OSError):
            return
        values = {d.get("name"): d.get("value", "") for d in tree.iter("default")}
        values.update(given)
        for element in tree.iter():
            if element.tag == "path" and element.get("value"):
                folder = Path(_PARAMETER.sub(lambda m: values.get(m.group(1), m.group(0)), element.get("value")))
                folders.append(_absolute(folder if folder.is_absolute() else xml.parent / folder))
            elif element.tag == "include" and element.get("filename"):
                name = _PARAMETER.sub(lambda m: values.get(m.group(1), m.group(0)), element.get("filename"))
                target = _resolve(name, xml.parent, top.parent, folders)
                if target is not None:
                    walk(target)
            elif element.tag == "integrator":
                for child in element:
                    name = child.get("name")
                    if name in limits.INTEGRATOR_COUNTS and child.tag in ("integer", "float", "string"):
                        value = _PARAMETER.sub(lambda m: values.get(m.group(1), m.group(0)), child.get("value", ""))
                        if "$" not in value:  # an undefined parameter: Mitsuba's loader says so
                            limits.integrator_count(name, value, f"{xml.name}, integrator {element.get('type')!r}")

    walk(top)
