"""Rendering scenes to NumPy arrays, reproducibly, with their metadata.

:func:`render_scene` renders a ``load_dict`` dictionary, a Mitsuba XML file
or a loaded ``mi.Scene``, optionally with another integrator than the
scene's own, and returns the image as a float32 (H, W, C) array and the
settings that reproduce it. :func:`load_scene` and :func:`load_integrator`
turn Mitsuba's multi-line loader errors into one-line
:class:`~pbrmodels.base.errors.UserError` messages; :func:`split_layers` splits
the channels of an ``aov`` render into the image and its AOV layers.

Reproducibility: the same scene, seed, spp and variant give identical
pixels, provided the film's reconstruction filter is ``box``. Mitsuba's
JIT variants accumulate samples into the film with atomic float additions;
a wider filter (``gaussian``, the default) splats a sample into
neighbouring pixels, which other threads write too, so the order of the
additions, and the last bits of a pixel, vary from run to run. The scenes
in ``data/scenes`` therefore use ``box``. Loading is made reproducible too:
Mitsuba computes the vertex normals of a mesh stored without them with
parallel atomic additions, whose order, and so the normals' last bits,
vary from load to load on large meshes (measured: 4 different results in 4
processes for a 318 k-triangle PLY on 2 threads). Every scene loaded here
gets those normals recomputed in a fixed order
(:func:`reproducible_vertex_normals`), so every process that loads it
renders the same pixels. Dr.Jit keeps its thread pool throughout: with one
thread, reading an OpenEXR file deadlocks.

Renders in passes: :func:`render_converged` renders a plan of passes
(:mod:`pbrmodels.rendering.convergence`: independent seeds, at most
:data:`PASS_SAMPLES` samples each), merges them in pass order into the image
and its per-pixel standard error, and stops at a target error, a maximum
spp or a time limit. The passes run in-process or, through
:mod:`pbrmodels.rendering.distributed`, on Dask workers, which receive the XML scene
and the files it references as bytes (:mod:`pbrmodels.scenes.files`); the
image is the same pixel for pixel either way. Pass 0 uses ``seed`` itself
(a one-pass render equals ``mi.render(scene, spp=spp, seed=seed)``), pass
k > 0 a seed derived from (seed, k). :func:`render_scene` without progress
is one ``mi.render`` call; with progress it is :func:`render_converged` of
the fixed plan.

Structured samplers (``stratified``, ``multijitter``, ``orthogonal``,
``ldsampler``; :data:`~pbrmodels.rendering.convergence.STRUCTURED_SAMPLERS`) lose
their pattern when a render is split into small passes with fresh seeds.
Without a target error or time limit their render is therefore one pass at
the full spp, exactly ``mi.render(scene, spp=spp, seed=seed)`` (at the count
Mitsuba rounds spp to: a square for ``stratified``, a power of four for
``ldsampler`` ...); with one, every pass is a whole pattern of one of the
sampler's own counts, growing geometrically (each at least twice the one
before) so that the merge is dominated by its largest patterns, and the
metadata's ``pass_structure`` and ``pass_sizes`` say which. Such a render is
a set of independent replicas of the pattern, merged by spp: noisier than one
pattern of the same total spp (randomized quasi-Monte Carlo), less so than
equal small passes.
"""

from __future__ import annotations

import math
import os
import re
import time
from pathlib import Path

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from pbrmodels.rendering.convergence import (DEFAULT_MAX_SPP, DEFAULT_PASSES, ERROR_STATISTIC, SAMPLER_COUNTS,
                                   STRUCTURED_MIN_SPP, STRUCTURED_SAMPLERS, TARGET_PASSES, Pass, PassPlan, PassSums, SizedPlan,
                                   StoppingRule, geometric_pass_sizes, pass_seed, pass_spp_for, structured_pass_spp)
from pbrmodels.base.errors import UserError
from pbrmodels.base import limits
from pbrmodels.base.limits import check_render
from pbrmodels.base.progress import ProgressBar

#: Samples (pixels × spp) per rendering pass; larger renders are split and show progress.
PASS_SAMPLES = 1 << 22

__all__ = ["render_scene", "render_converged", "Converged", "PassRenderer", "SceneRecipe", "load_scene", "load_integrator",
           "split_layers", "channel_names", "mitsuba_message", "pass_seed", "reproducible_vertex_normals"]

_LOCATION = re.compile(r"\[[\w.]+:\d+\]\s*")


def mitsuba_message(error: BaseException) -> str:
    """Mitsuba's loader error as one line a user can act on.

    Source locations such as ``[parser.cpp:1718]`` are dropped; the place in
    the scene is kept short (``cornell_box.xml line 12, col 4`` or ``node
    's.bsdf'``); an error raised in a Python plugin's constructor is reduced
    to the plugin's own message (Mitsuba flattens the traceback into its
    text); "Found N unreferenced properties ..." becomes the list of the
    properties the plugin does not take; remaining lines are joined with '; '.

    Examples
    --------
    >>> print(mitsuba_message(RuntimeError('[parser.cpp:444] While loading dictionary node "s.bsdf": '
    ...     'Found 1 unreferenced property in bsdf plugin of type "diffuse":\\n  - integer "foo": 1')))
    node 's.bsdf': the bsdf plugin "diffuse" has no parameter "foo" (integer 1 given)
    """
    text = _LOCATION.sub("", str(error)).strip()
    where = ""
    place = re.match(r'(?:At|While loading) (?:dictionary node "([^"]*)"|(.+?) \(line (\d+), col (\d+)\)):\s*',
                     text)
    if place:
        node, path, line, col = place.groups()
        where = f"node {node!r}: " if node is not None else f"{Path(path).name} line {line}, col {col}: "
        text = text[place.end():]
    if "Traceback (most recent call last):" in text:  # a Python plugin raised: keep its own message
        tail = text.partition("Traceback (most recent call last):")[2]
        last = [line.strip() for line in tail.strip().splitlines() if line.strip()][-1:]
        return where + re.sub(r"^\w*(?:Error|Exception): ", "", last[0] if last else text)
    unused = re.match(r'Found \d+ unreferenced propert(?:y|ies) in (\w+) plugin of type "([^"]+)":?(.*)', text, re.S)
    if unused:
        kind, plugin, listing = unused.groups()
        found = re.findall(r'-\s*(\w+)\s+"([^"]+)"(?::\s*(.*))?', listing)
        names = ", ".join(f'"{name}" ({typ} {value.strip()} given)' for typ, name, value in found)
        return (f'{where}the {kind} plugin "{plugin}" has no parameter{"s" if len(found) > 1 else ""} '
                f"{names or listing.strip()}")
    missing = re.match(r'failed to instantiate unknown plugin of type "([^"]+)": \[PluginManager\] Plugin .* not found',
                       text)
    if missing:
        return f'{where}unknown plugin "{missing.group(1)}"'
    if text.startswith("Found unused parameters:"):
        names = [line.strip(" -") for line in text.splitlines()[1:] if line.strip()]
        return (f"{where}unused parameters {', '.join(names)} (the scene declares no <default name=...> "
                "for them)")
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return where + "; ".join(lines)


def load_scene(path: str | os.PathLike, parameters: dict | None = None, resolution=None):
    """Load a Mitsuba XML scene; ``parameters`` fill its ``$name`` defaults,
    ``resolution`` (width, height) sets its film's size, wherever the film is
    written (:func:`pbrmodels.scenes.film.load_file`: the aspect ratio kept,
    a crop window scaled with it).

    Raises :class:`UserError` for a missing, unreadable or malformed file,
    an unknown plugin, a bad plugin parameter, an unused ``parameters`` key,
    an integrator count beyond :data:`pbrmodels.base.limits.INTEGRATOR_COUNTS`
    or a ``resolution`` :func:`~pbrmodels.scenes.film.load_file` refuses.
    The vertex normals Mitsuba computes are made reproducible
    (:func:`reproducible_vertex_normals`).
    """
    from pbrmodels.scenes.files import check_scene_integrators
    from pbrmodels.scenes.film import load_file

    path = Path(path)
    if not path.is_file():
        raise UserError(f"no such scene file: {str(path)!r}")
    params = {str(k): str(v) for k, v in (parameters or {}).items()}
    check_scene_integrators(path, params)
    _at_least_two_threads()  # max_depth, shading_samples ... within pbrmodels.base.limits
    try:
        scene = load_file(path, resolution, params)
    except UserError:
        raise
    except Exception as error:  # noqa: BLE001 - Mitsuba raises RuntimeError with parser details
        raise UserError(f"cannot load scene {str(path)!r}: {mitsuba_message(error)}") from None
    reproducible_vertex_normals(scene)
    return scene


def _at_least_two_threads() -> None:
    """Dr.Jit's pool raised to :data:`pbrmodels.rendering.distributed.MIN_DRJIT_THREADS` if smaller (a
    one-core machine's default): with one thread, reading an EXR file deadlocks."""
    import drjit as dr

    from pbrmodels.rendering.distributed import MIN_DRJIT_THREADS

    if dr.thread_count() < MIN_DRJIT_THREADS:
        dr.set_thread_count(MIN_DRJIT_THREADS)


#: The mesh plugins that read a file and compute the vertex normals it lacks (by class name).
MESH_FILE_LOADERS = ("PLYMesh", "OBJMesh", "SerializedMesh")

def _read_from_files(mesh) -> bool:
    """Whether Mitsuba read ``mesh`` from a file (:data:`MESH_FILE_LOADERS`), or merged it
    at load from meshes that share a material (a ``Mesh`` named ``"a.ply + b.ply + ..."``)."""
    name = mesh.class_name()
    if name in MESH_FILE_LOADERS:
        return True
    merged = re.search(r'name = "([^"]*)"', str(mesh)) if name == "Mesh" else None
    return bool(merged and " + " in merged.group(1))


#: Largest difference between a vertex normal Mitsuba loaded and :func:`angle_weighted_normals`'
#: for it to count as computed by Mitsuba (its own results differ by ~2e-7 from load to load, and
#: from ours by at most 1.8e-7 on a 318 k-triangle mesh).
NORMALS_TOLERANCE = 1e-6


def reproducible_vertex_normals(scene) -> int:
    """Replace the vertex normals Mitsuba computed for ``scene``'s meshes
    with the same normals summed in a fixed order; returns how many meshes
    changed.

    Mitsuba computes the normals of a mesh stored without them (a PLY or OBJ
    without normals, a ``serialized`` shape without them) by the angle
    weighting of Thürmer & Wüthrich (1998), summed over the triangles with
    atomic additions from several threads: their last bits differ from load
    to load. :func:`angle_weighted_normals` (the same steps, summed in a
    fixed order) gives the same normals to about 2e-7, always bit for bit
    the same. Each vertex whose loaded normal agrees with it within
    :data:`NORMALS_TOLERANCE` gets it; normals stored in the file differ
    from it by more and are kept (and a stored normal that happens to agree
    becomes the reproducible one, a change below 1e-6: 11 % of the vertices of
    Mitsuba's lego tutorial scene, whose stored normals are this weighting's). Only meshes read
    from files (:data:`MESH_FILE_LOADERS`) are looked at, and those Mitsuba
    merged from them at load (one mesh per material, possibly mixing both
    kinds of normals), those inside shape groups too (every one
    :func:`mitsuba.traverse` reaches); an in-memory ``mi.Mesh`` keeps the
    normals it was given.
    """
    import mitsuba as mi

    if not mi.variant() or mi.variant().startswith("scalar"):
        return 0  # a scalar variant computes them in one sequential loop
    params = mi.traverse(scene)
    suffix = "vertex_normals"
    changed = []
    for key in [k for k in params.keys() if k.endswith(suffix)]:
        if not _read_from_files(params.properties[key][2]):
            continue  # an in-memory mesh or a shape's own (rectangle, cube): normals as given
        prefix = key[: -len(suffix)]
        loaded = np.array(params[key], dtype=np.float32).reshape(-1, 3)
        if loaded.size == 0 or prefix + "vertex_positions" not in params or prefix + "faces" not in params:
            continue  # face normals: nothing stored per vertex
        positions = np.array(params[prefix + "vertex_positions"], dtype=np.float32).reshape(-1, 3)
        faces = np.array(params[prefix + "faces"], dtype=np.int64).reshape(-1, 3)
        if len(faces) == 0 or loaded.shape != positions.shape:
            continue
        fixed = angle_weighted_normals(positions, faces).astype(np.float32)
        # per vertex: computed by Mitsuba (agrees to ~1e-7) -> ours; stored in the file -> kept
        computed = np.all(np.abs(fixed - loaded) <= NORMALS_TOLERANCE, axis=1)  # NaN (Mitsuba's too): kept
        fixed = np.where(computed[:, None], fixed, loaded)
        if not np.array_equal(fixed, loaded, equal_nan=True):
            params[key] = mi.Float(fixed.ravel())
            changed.append(key)
    if changed:
        params.update()
    return len(changed)


def angle_weighted_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Vertex normals as Mitsuba's ``Mesh::recompute_vertex_normals`` computes
    them (JIT variants), in a fixed order: each triangle's unit normal
    weighted by its angle at the vertex, ``acos(d0 · d1)`` of the unit edge
    vectors (Thürmer & Wüthrich 1998), in float32 as Mitsuba computes them,
    summed per vertex in face order in float64 (:func:`numpy.bincount`)
    and normalized. A degenerate triangle
    makes its vertices' normals NaN, as in Mitsuba. The same weighting as
    :func:`pbrmodels.scenes.normals.vertex_normals` (``"angle"``, which skips
    degenerate triangles), in a form 2.5 × faster on large meshes.
    """
    p = np.asarray(positions, np.float32)  # Mitsuba's steps in its float32, only the sums in float64
    faces = np.asarray(faces, np.int64)
    corners = [p[faces[:, k]] for k in range(3)]
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.cross(corners[1] - corners[0], corners[2] - corners[0])
        unit /= np.linalg.norm(unit, axis=1, keepdims=True)
        total = np.zeros(p.shape, np.float64)
        for k in range(3):
            d0, d1 = corners[(k + 1) % 3] - corners[k], corners[(k + 2) % 3] - corners[k]
            d0 /= np.linalg.norm(d0, axis=1, keepdims=True)
            d1 /= np.linalg.norm(d1, axis=1, keepdims=True)
            weighted = unit * np.arccos(np.clip(np.einsum("ij,ij->i", d0, d1), -1.0, 1.0))[:, None]
            for c in range(3):
                total[:, c] += np.bincount(faces[:, k], weighted[:, c], minlength=len(p))
        return total / np.linalg.norm(total, axis=1, keepdims=True)


def load_integrator(spec):
    """An integrator from a plugin name (``"path"``), a ``load_dict``
    dictionary or an ``mi.Integrator``. Raises :class:`UserError` for an
    unknown plugin, a bad parameter or a count beyond
    :data:`pbrmodels.base.limits.INTEGRATOR_COUNTS` (``max_depth`` ...)."""
    import mitsuba as mi

    if isinstance(spec, mi.Integrator):
        return spec
    if isinstance(spec, str):
        spec = {"type": spec}
    if not isinstance(spec, dict) or not isinstance(spec.get("type"), str):
        raise UserError(f"an integrator is a plugin name or a dictionary with a 'type', got {spec!r}")
    limits.check_integrator(spec, f"integrator {spec['type']!r}")  # max_depth, shading_samples ... bounded
    try:
        integrator = mi.load_dict(spec)
    except Exception as error:  # noqa: BLE001
        raise UserError(f"cannot create integrator {spec['type']!r}: {mitsuba_message(error)}") from None
    if not isinstance(integrator, mi.Integrator):
        raise UserError(f"plugin {spec['type']!r} is a {type(integrator).__name__}, not an integrator")
    return integrator


def channel_names(integrator, channels: int) -> list[str]:
    """Names of the ``channels`` channels ``mi.render`` returns for ``integrator``.

    A plain integrator gives R, G, B (then its AOVs, if it has any). Mitsuba's
    ``aov`` integrator lists a nested integrator's image as four AOVs
    ``<id>.R, <id>.G, <id>.B, <id>.A`` (``integrator.*`` when the nested
    integrator has no id); in the render they are the R, G, B channels and
    the alpha is dropped. Without a nested integrator an ``aov`` render has
    no colour channels at all, only its AOVs (``dd.y.T``, ``nn.X`` ...).
    Where the channel count does not match these rules (an ``aov`` integrator
    nested in another), the first three are R, G, B and the others
    ``aov.C3``, ``aov.C4`` ....

    Examples
    --------
    >>> class Aov:
    ...     def aov_names(self): return ["img.R", "img.G", "img.B", "img.A", "dd.y.T"]
    >>> channel_names(Aov(), 4)
    ['R', 'G', 'B', 'dd.y.T']
    """
    aovs = list(integrator.aov_names()) if integrator is not None else []
    images = {n[:-2] for n in aovs if n.endswith(".A") and all(f"{n[:-2]}.{c}" in aovs for c in "RGB")}
    names = [n for n in aovs if n.rpartition(".")[0] not in images]
    aov_integrator = getattr(integrator, "class_name", lambda: "")() == "AOVIntegrator"
    if images or not aov_integrator:
        names = ["R", "G", "B"] + names
    if len(names) == channels:
        return names
    return ["R", "G", "B"][:channels] + [f"aov.C{i}" for i in range(3, channels)]


def split_layers(image: np.ndarray, names: list[str]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(image, {layer: (H, W, C)}) from a render's channels named
    ``R, G, B, layer.channel, ...`` (:func:`channel_names`).

    The image is the R, G, B channels; a render without them (an ``aov``
    integrator with no nested integrator) shows its first layer instead
    (which stays a layer too)."""
    rgb = [i for i, n in enumerate(names) if n in ("R", "G", "B")]
    layers: dict[str, list[int]] = {}
    for i, n in enumerate(names):
        if "." in n:
            layers.setdefault(n.rpartition(".")[0], []).append(i)
    layers_out = {name: image[..., idx] for name, idx in layers.items()}
    if rgb:
        return image[..., rgb], layers_out
    first = next(iter(layers_out.values()), image[..., :1])
    return (first if first.shape[-1] in (1, 3) else first[..., :1]), layers_out


def render_scene(scene, *, spp: int | None, seed: int = 0, variant: str | None = None,
                 integrator=None, parameters: dict | None = None, resolution=None, progress=None,
                 label: str = "") -> tuple[np.ndarray, dict]:
    """Render ``scene`` (a load_dict dictionary, an XML path, or an ``mi.Scene``).

    ``integrator`` (a plugin name, load_dict dictionary or ``mi.Integrator``)
    replaces the scene's own; ``parameters`` fill an XML file's ``$name``
    defaults, ``resolution`` (width, height) sets its film's size
    (:func:`load_scene`); ``spp`` ``None`` takes the scene sampler's sample count.
    ``progress`` (a text stream such as ``sys.stderr``) renders in passes
    (:func:`render_converged`, fixed plan) and shows a progress bar;
    ``label`` names it there. Without it the render is one ``mi.render`` call.

    Sets ``variant`` first when given (through :func:`pbrmodels.set_variant`,
    which checks the LLVM and registers the plugins). Returns ``(image,
    metadata)`` with ``image`` (H, W, C) float32 linear RGB (then the AOV
    channels, if the integrator has any) and ``metadata`` the settings that
    reproduce it (variant, spp, seed, passes, seconds, channels, versions).
    The same seed, spp and variant give identical pixels (with a ``box``
    reconstruction filter, see the module docstring).
    """
    if progress is not None:
        result = render_converged(scene, spp=spp, seed=seed, variant=variant, integrator=integrator,
                                  parameters=parameters, resolution=resolution, progress=progress, label=label)
        return result.image, result.metadata
    spp = limits.max_spp(spp, "spp")
    scene, integrator = _prepare(scene, variant, integrator, parameters, resolution)
    sampler = scene.sensors()[0].sampler()
    spp = _sampler_counts(sampler)(spp) if spp is not None else int(sampler.sample_count())  # what mi.render draws
    check_render(*scene.sensors()[0].film().crop_size(), spp, channels=5 + _aov_count(integrator),
                 passes=False)  # sizes known only now (an XML film after -D resx=...)
    start = time.perf_counter()
    array = render_array(scene, integrator, spp=spp, seed=seed)
    return array, _metadata(scene, integrator, array, spp=spp, seed=seed, passes=1,
                            seconds=time.perf_counter() - start)


def _aov_count(integrator) -> int:
    """Extra channels ``integrator`` adds to a render (0 without an integrator)."""
    return len(integrator.aov_names()) if integrator is not None else 0


def _use_variant(variant: str | None) -> None:
    """Set ``variant`` (plugins registered) unless active; :class:`UserError` if none is active at all."""
    import mitsuba as mi

    import pbrmodels

    if variant is not None and mi.variant() != variant:
        try:
            pbrmodels.set_variant(variant)
        except ValueError as error:
            raise UserError(str(error)) from None
    elif mi.variant() is None:
        raise UserError("no Mitsuba variant is active; pass variant=")


def _prepare(scene, variant, integrator, parameters, resolution=None):
    """(mi.Scene, mi.Integrator): the variant set, the scene loaded (an XML
    file's film at ``resolution``), the integrator built."""
    import mitsuba as mi

    _use_variant(variant)
    if resolution is not None and not isinstance(scene, (str, os.PathLike)):
        raise UserError("a resolution sets the film of an XML scene file; a load_dict dictionary or a loaded "
                        "scene sets its own film's width and height")
    if isinstance(scene, SceneRecipe):
        scene = scene.build()
    if isinstance(scene, dict):
        _at_least_two_threads()
        try:
            scene = mi.load_dict(scene)
        except Exception as error:  # noqa: BLE001
            raise UserError(f"cannot load scene: {mitsuba_message(error)}") from None
        reproducible_vertex_normals(scene)
    elif isinstance(scene, (str, os.PathLike)):
        scene = load_scene(scene, parameters, resolution)
    integrator = load_integrator(integrator) if integrator is not None else scene.integrator()
    check_lights(scene, integrator)
    return scene, integrator


def render_array(scene, integrator, *, spp: int, seed: int) -> np.ndarray:
    """``mi.render`` as a float32 array, with the scene lent to its lights
    (:func:`pbrmodels.plugins.emitters.light_tracing.lend_scene`): a light
    tracer's calls Dr.Jit records for the lights of other scenes alive in the
    process then do not refuse (this scene's own lights were checked by
    :func:`check_lights`)."""
    import mitsuba as mi

    from pbrmodels.plugins.emitters.light_tracing import lend_scene

    with lend_scene(scene):
        return np.array(mi.render(scene, integrator=integrator, spp=spp, seed=seed), dtype=np.float32)


def check_lights(scene, integrator) -> None:
    """Refuse, before a render starts, a light tracer (Mitsuba's ``ptracer``)
    with a light whose distance attenuation or flaps it cannot honour:
    :class:`UserError` with one line naming the light, its terms, the
    integrator and the integrators that render it
    (:func:`pbrmodels.plugins.emitters.light_tracing.scene_refusal`)."""
    from pbrmodels.plugins.emitters.light_tracing import scene_refusal, shading_frame_warning

    message = scene_refusal(scene, integrator)
    if message is not None:
        raise UserError(message)
    warning = shading_frame_warning(scene, integrator)
    if warning is not None and warning not in _SAID:  # once per process, as the energy warnings
        import logging

        _SAID.add(warning)
        logging.getLogger("pbrmodels").warning(warning)


#: The warnings :func:`check_lights` has given in this process.
_SAID: set = set()


def _metadata(scene, integrator, array, **fields) -> dict:
    import mitsuba as mi

    import pbrmodels

    width, height = (int(v) for v in scene.sensors()[0].film().crop_size())
    return {"variant": mi.variant(), **{k: (round(v, 3) if k == "seconds" else v) for k, v in fields.items()},
            "resolution": [width, height], "channels": channel_names(integrator, array.shape[2]),
            "versions": pbrmodels.versions()}


# ---------------------------------------------------------------- renders in passes

@dataclass
class Converged:
    """A render in passes: ``image`` (H, W, C) float32, the mean of the
    passes; ``stderr`` (H, W, C) float32, its per-pixel standard error
    (``None`` after a single pass); ``metadata`` as :func:`render_scene`'s,
    plus ``pass_spp``, ``error`` (:func:`pbrmodels.rendering.convergence.relative_error`),
    ``error_statistic``, ``target_error``, ``target_reached``, ``max_spp``,
    ``max_time``, ``stopped`` (``"spp"``, ``"target_error"``, ``"max_spp"`` or
    ``"max_time"``), ``executor``, ``sampler`` (the scene sampler's plugin
    name) and ``pass_structure`` (how the passes relate to the sampler's
    pattern, see the module docstring)."""

    image: np.ndarray
    stderr: np.ndarray | None
    metadata: dict

    @property
    def layers(self) -> dict[str, np.ndarray]:
        """The standard error as the EXR layer :data:`~pbrmodels.rendering.convergence.STDERR_LAYER` (RGB part)."""
        from pbrmodels.rendering.convergence import STDERR_LAYER

        return {} if self.stderr is None else {STDERR_LAYER: self.stderr[..., :3]}


@dataclass(frozen=True)
class SceneRecipe:
    """A ``load_dict`` scene built where it is rendered: ``function``
    (``"module:name"``) called with the JSON ``arguments``. Scenes holding
    Mitsuba objects (transforms) cannot be pickled; their recipe can, so a
    built-in scene such as :func:`pbrmodels.scenes.builtin.material_preview` reaches
    Dask workers this way."""

    function: str
    arguments: str = "{}"

    @classmethod
    def of(cls, function, **arguments) -> "SceneRecipe":
        import json

        return cls(f"{function.__module__}:{function.__qualname__}", json.dumps(arguments, sort_keys=True))

    def build(self) -> dict:
        import importlib
        import json

        module, _, name = self.function.partition(":")
        return getattr(importlib.import_module(module), name)(**json.loads(self.arguments))


#: Loaded (scene, integrator) pairs of this process, by what they were loaded from (a worker's cache).
_LOADED: OrderedDict = OrderedDict()
_LOADED_MAX = 4


@dataclass(frozen=True)
class PassRenderer:
    """The pure task of one pass: ``renderer(Pass) -> (H, W, C) float32``.

    Holds what a worker needs, by value: the scene (:class:`~pbrmodels.scenes.files.SceneFiles`,
    or a picklable ``load_dict`` dictionary), its XML ``parameters`` (sorted
    pairs), the ``integrator`` spec (``None``: the scene's own), ``aovs`` (an
    ``aov`` integrator's ``aovs`` string wrapped around it, or ``None``), the
    ``variant`` and the film's ``resolution`` (``None``: the scene's own;
    :func:`load_scene`). A process loads each scene once (a small cache).
    """

    scene: object
    parameters: tuple = ()
    integrator: object = None
    aovs: str | None = None
    variant: str = "llvm_ad_rgb"
    resolution: tuple | None = None

    def __call__(self, p: Pass) -> np.ndarray:
        scene, integrator = self.loaded()
        return render_array(scene, integrator, spp=p.spp, seed=p.seed)

    def loaded(self):
        import json

        import mitsuba as mi

        import pbrmodels
        from pbrmodels.scenes.files import SceneFiles

        if mi.variant() != self.variant:
            pbrmodels.set_variant(self.variant)
        source = (self.scene.digest if isinstance(self.scene, SceneFiles) else
                  self.scene if isinstance(self.scene, SceneRecipe) else json.dumps(self.scene, default=repr))
        key = (source, self.parameters, json.dumps(self.integrator), self.aovs, self.variant, self.resolution)
        if key not in _LOADED:
            scene = self.scene.materialize() if isinstance(self.scene, SceneFiles) else self.scene
            scene, integrator = _prepare(scene, None, self.integrator, dict(self.parameters), self.resolution)
            if self.aovs:
                integrator = load_integrator({"type": "aov", "aovs": self.aovs, "integrator": integrator})
            _LOADED[key] = (scene, integrator)
            while len(_LOADED) > _LOADED_MAX:
                _LOADED.popitem(last=False)
        _LOADED.move_to_end(key)
        return _LOADED[key]


def _sampler_counts(sampler):
    """``own(n)``: the sample count ``sampler`` renders when asked for n
    (Mitsuba rounds a structured sampler's count up to one of its own; see
    :data:`~pbrmodels.rendering.convergence.SAMPLER_COUNTS`), asked of a clone with
    Mitsuba's rounding warnings silenced."""
    import mitsuba as mi

    probe, known = sampler.clone(), {}

    def own(n: int) -> int:
        if n not in known:
            logger = mi.logger()
            level = logger.log_level()
            logger.set_log_level(mi.LogLevel.Error)
            try:
                probe.set_sample_count(int(n))
                known[n] = int(probe.sample_count())
            finally:
                logger.set_log_level(level)
        return known[n]

    return own


def _sampler_name(sampler) -> str:
    """The plugin name of a sampler (``IndependentSampler`` → ``independent``)."""
    name = sampler.class_name()
    return name[: -len("Sampler")].lower() if name.endswith("Sampler") else name


def _structured_plan(sampler, name: str, seed: int, total: int, pixels: int, *, single: bool,
                     pass_spp: int | None) -> tuple[PassPlan | SizedPlan, str]:
    """The plan of a structured sampler (:data:`~pbrmodels.rendering.convergence.STRUCTURED_SAMPLERS`)
    and the sentence that says how it keeps the sampler's structure.

    Without a target error or time limit (``single``) it is one pass of the
    count ``mi.render(spp=total)`` draws, as Mitsuba renders it (unless that
    is more than 2^32 samples in one call). With ``pass_spp``, every pass is
    the sampler's own count at most ``pass_spp``
    (:func:`~pbrmodels.rendering.convergence.structured_pass_spp`), the total a whole
    number of passes. Otherwise the passes grow geometrically
    (:func:`~pbrmodels.rendering.convergence.geometric_pass_sizes`): whole patterns,
    each at least twice the one before, none above :data:`PASS_SAMPLES`
    samples, at most ``total`` spp in all."""
    own = _sampler_counts(sampler)
    count = SAMPLER_COUNTS[name]
    if single:
        total = own(total)
        if pixels * total <= limits.MAX_WAVEFRONT:
            return (PassPlan(seed=seed, pass_spp=total, max_spp=total),
                    f"one pass of {total} spp: the {name} sampler's whole pattern, as mi.render draws it")
    if pass_spp is not None:
        size = structured_pass_spp(own, pass_spp)
        total = max(size, total // size * size)
        return (PassPlan(seed=seed, pass_spp=size, max_spp=total),
                f"passes of {size} spp, each a whole {name} pattern ({count}) with its own seed: "
                "independent randomized replications, whose spread is the error estimate")
    sizes = geometric_pass_sizes(own, total, first=STRUCTURED_MIN_SPP,
                                 largest=max(STRUCTURED_MIN_SPP, PASS_SAMPLES // max(1, pixels)))
    shown = ", ".join(map(str, sizes[:6])) + (", ..." if len(sizes) > 6 else "")
    return (SizedPlan(seed=seed, sizes=sizes),
            f"passes growing from {sizes[0]} spp ({shown}), each a whole {name} pattern ({count}) with its "
            "own seed, at least twice the one before: independent randomized replications, merged by spp")


def render_converged(scene, *, spp: int | None = None, seed: int = 0, variant: str | None = None,
                     integrator=None, aovs: str | None = None, parameters: dict | None = None,
                     resolution=None, target_error: float | None = None, max_spp: int | None = None,
                     max_time: float | None = None, pass_spp: int | None = None, executor=None,
                     progress=None, label: str = "") -> Converged:
    """Render ``scene`` in passes until its error, spp or time limit; see the module docstring.

    Parameters
    ----------
    scene : str, os.PathLike, dict, SceneRecipe or mitsuba.Scene
        An XML file (``parameters`` fill its ``$name`` defaults), a
        ``load_dict`` dictionary, a :class:`SceneRecipe` or a loaded scene
        (in-process only).
    resolution : (int, int), optional
        An XML file's film size (width, height), wherever the film is
        written, on every worker too (:func:`load_scene`; default: the
        file's own).
    spp : int, optional
        Without ``target_error``: the samples per pixel (default: the
        scene's), at most ``max_spp``. With it: the spp limit when
        ``max_spp`` is not given (default :data:`~pbrmodels.rendering.convergence.DEFAULT_MAX_SPP`).
    integrator : str, dict or mitsuba.Integrator, optional
        Replaces the scene's own (a plugin name or dictionary on workers).
    aovs : str, optional
        Wrap the integrator in Mitsuba's ``aov`` integrator with these AOVs.
    target_error : float, optional
        Stop once :func:`~pbrmodels.rendering.convergence.relative_error` is at most this.
    max_spp, max_time : optional
        Stop at this many samples per pixel / seconds.
    pass_spp : int, optional
        Samples per pixel of each pass (default :func:`~pbrmodels.rendering.convergence.pass_spp_for`);
        for a structured sampler, the nearest of its own counts at most this
        (:func:`~pbrmodels.rendering.convergence.structured_pass_spp`).
    executor : optional
        A :mod:`pbrmodels.rendering.distributed` executor (default: in-process).
    progress : text stream, optional
        Shows one progress bar (passes done of planned), named ``label``.

    Returns
    -------
    Converged
    """
    from pbrmodels.rendering.distributed import InProcess
    from pbrmodels.scenes.files import scene_files

    spp = limits.max_spp(spp, "spp")
    max_spp = limits.max_spp(max_spp, "max_spp")
    target_error = limits.target_error(target_error, "target_error")
    max_time = limits.max_time(max_time, "max_time")
    executor = executor or InProcess()
    parameters = dict(parameters or {})
    resolution = tuple(resolution) if resolution is not None else None
    loaded, loaded_integrator = _prepare(scene, variant, integrator, parameters, resolution)
    import mitsuba as mi

    variant = mi.variant()
    if aovs:
        loaded_integrator = load_integrator({"type": "aov", "aovs": aovs, "integrator": loaded_integrator})
    width, height = (int(v) for v in loaded.sensors()[0].film().crop_size())

    # ---------------------------------------------------- the plan
    sampler = loaded.sensors()[0].sampler()
    if target_error is None:
        total = spp if spp is not None else int(sampler.sample_count())
        total = min(total, max_spp) if max_spp is not None else total
    else:
        total = max_spp or spp or DEFAULT_MAX_SPP
    passes = DEFAULT_PASSES if target_error is None else TARGET_PASSES
    structured = STRUCTURED_SAMPLERS.get(sampler.class_name())
    if structured is None:
        plan = PassPlan(seed=int(seed), max_spp=total, pass_spp=pass_spp or pass_spp_for(
            total, width * height, passes=passes, pass_samples=PASS_SAMPLES))
        structure = "independent passes, each with its own seed"
    else:
        plan, structure = _structured_plan(sampler, structured, int(seed), total, width * height,
                                           single=target_error is None and max_time is None and pass_spp is None,
                                           pass_spp=pass_spp)
        total = plan.max_spp
    check_render(width, height, total, channels=5 + _aov_count(loaded_integrator))
    rule = StoppingRule(target_error=target_error, max_time=max_time)

    # ---------------------------------------------------- the task
    if executor.distributed:
        if isinstance(scene, (str, os.PathLike)):
            source = scene_files(scene, parameters)
        elif isinstance(scene, (dict, SceneRecipe)):
            source = scene
        else:
            raise UserError("a distributed render needs the scene as an XML file, a load_dict dictionary "
                            "or a SceneRecipe")
        if integrator is not None and not isinstance(integrator, (str, dict)):
            raise UserError("a distributed render needs the integrator as a plugin name or a dictionary")
        task = PassRenderer(source, tuple(sorted((str(k), str(v)) for k, v in parameters.items())),
                            integrator, aovs, variant, resolution)
    else:
        def task(p: Pass) -> np.ndarray:
            return render_array(loaded, loaded_integrator, spp=p.spp, seed=p.seed)

    # ---------------------------------------------------- the passes, merged in pass order
    sums = PassSums()
    bar = ProgressBar(progress, label, plan.count) if progress is not None and plan.count > 1 else None
    start = time.perf_counter()
    stopped = "spp" if target_error is None else "max_spp"
    results = executor.map(task, plan.passes())
    try:
        for p, image in zip(plan.passes(), results):
            sums.add(image, p.spp)
            seconds = time.perf_counter() - start
            reason = rule.reason(sums, seconds)
            if bar:
                note = ""
                if sums.passes > 1:
                    note = f", E {sums.error():.3g}" + (f" (target {target_error:g})" if target_error else "")
                bar.update(sums.passes, seconds, total=plan.count if reason is None else sums.passes, note=note)
            if reason:
                stopped = reason
                break
    finally:
        results.close()
    if bar:
        bar.close()
    if stopped == "spp" and max_spp is not None and total == max_spp:
        stopped = "max_spp"  # a fixed spp cut short by max_spp
    image = sums.mean.astype(np.float32)
    stderr = sums.stderr
    error = sums.error()
    metadata = _metadata(loaded, loaded_integrator, image, spp=sums.spp, seed=int(seed), passes=sums.passes,
                         seconds=time.perf_counter() - start)
    metadata.update({
        "pass_spp": plan.pass_spp,
        "error": None if math.isnan(error) else round(error, 6),
        "error_statistic": ERROR_STATISTIC,
        "target_error": target_error,
        "target_reached": None if target_error is None else bool(error <= target_error),
        "max_spp": total,
        "max_time": max_time,
        "stopped": stopped,
        "executor": "in-process" if not executor.distributed else f"dask, {executor.slots} worker threads",
        "sampler": structured or _sampler_name(sampler),
        "pass_structure": structure,
    })
    if structured is not None:  # pass k drew pass_sizes[k] spp with seed pass_seed(seed, k)
        metadata["pass_sizes"] = [p.spp for p, _ in zip(plan.passes(), range(sums.passes))]
    return Converged(image, None if stderr is None else stderr.astype(np.float32), metadata)

