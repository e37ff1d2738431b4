"""Image-space fits by differentiable rendering: the model parameters whose
render of a scene matches the reference's render of the same scene.

A BRDF-space fit (:func:`pbrmodels.fits.fit`) weights every direction pair
by a fixed rule; an image-space fit weights them by how often the scene's
lighting and camera see them. It starts from the BRDF-space fit (or from
the material the scene holds) and moves the parameters down the gradient
of an image loss, the gradient coming from Mitsuba's ``prb`` integrator
(path replay backpropagation, Vicini et al. 2021) through the plugins'
differentiable parameters (``kd``, ``ks``, ``n``, ``m``, ``F0``, ``eta``).

>>> from pbrmodels.fits import fit
>>> from pbrmodels.fits.image_space import fit_image_space
>>> copper = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.3,
...           "material": "Cu"}
>>> start = fit("blinnphong", copper)["params"]                       # doctest: +SKIP
>>> result = fit_image_space("blinnphong", start, reference=copper)   # doctest: +SKIP
>>> result.record["evaluation"]["image_space"]["delta_e_mean"]        # doctest: +SKIP

**Loss.**  ``relmse`` (default): the mean over pixels and channels of
(I − R)² / (R² + ε) in linear RGB, I the model's render, R the target,
ε = :data:`pbrmodels.compare.RELMSE_EPSILON` (Rousselle et al. 2011); it
weighs a relative error in the dark diffuse falloff as much as one in the
highlight, as ΔE2000 does. ``l2``: the mean of (I − R)², dominated by the
highlight. (Blinn-Phong to rough copper, preview at 128 × 96, 80 steps:
mean ΔE2000 3.71 → 2.57 with ``relmse``, → 2.97 with ``l2``.) Neither
clips: the expectation of a clipped noisy render is not the clipped
expectation, so a clipped loss would have a biased gradient. The *reported* metric is
CIEDE2000 (:func:`pbrmodels.compare.delta_E_2000`) of both images clipped
to [0, 1], as :mod:`pbrmodels.fits.verify` reports it.

**Seeds.**  Each step renders with a primal seed and a different adjoint seed
(``mi.render(..., seed=, seed_grad=)``): with the same samples in both
passes, E[(I − R)·∂I] ≠ (E[I] − R)·E[∂I] and the gradient of the L2 loss
is biased. Both seeds are drawn per step from ``numpy.random.SeedSequence``
of (seed, purpose, step), so steps are independent of each other, of the
target's render and of the final evaluation's renders.

**Domain.**  Adam moves unconstrained values y; the plugin parameters are
functions of y that stay in the plugins' ranges (the table); after every
step y is clamped to the bounds given, so that float32 never rounds a
parameter onto a bound the plugin refuses (m = 0) or to a useless extreme.

=========  ==================  ===========================  ================
parameter  unconstrained y     value                        bounds on value
=========  ==================  ===========================  ================
kd, ks     logit               1 / (1 + exp(−y))            [6e-6, 1 − 6e-6]
F0         logit               1 / (1 + exp(−y))            [6e-6, 1 − 6e-6]
n          log                 exp(y)                       [0.01, 10⁴]
m          log                 exp(y)                       [10⁻³, 1.5] rad
eta        log(eta − 1)        1 + exp(y)                   [1.001, 10]
=========  ==================  ===========================  ================

**Optimiser.**  ``mi.ad.Adam`` (Kingma & Ba 2015), learning rate decaying
exponentially to a tenth over the run. The gradient is a Monte Carlo
estimate with fresh noise every step; Adam's moment averages are built for
that, and its per-parameter step normalisation makes one learning rate
serve log n and logit kd alike. optimistix's Levenberg–Marquardt (the
BRDF-space solver) needs deterministic residuals and a Jacobian, i.e. one
render per parameter and a line search that noise defeats; optax's Adam
would be the same algorithm with every gradient copied from Dr.Jit to JAX.
``mi.ad.Adam`` keeps the parameters as Dr.Jit variables in the AD graph.

Per step the record holds the loss and the ΔE2000 mean and 95th percentile
of that step's own render (at the optimisation's few samples per pixel,
so they include its noise) and the parameters it was rendered with. The
final *evaluation* renders the target (unless it is a given image), the
starting parameters and the fitted ones with fresh seeds at equal settings
(:data:`EVAL_SPP`) and compares each with the target.
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pbrmodels.errors import UserError

#: Defaults of ``pbrmodels fit --image-space``.
STEPS = 80
SPP = 16
RESOLUTION = (256, 192)
LEARNING_RATE = 0.1
#: Samples per pixel of the reference's target render and of the final evaluation.
REFERENCE_SPP = 256
EVAL_SPP = 256
SEED = 0
#: Depth of the ``prb`` integrator in the preview scene (direct light plus one
#: bounce, as :func:`pbrmodels.scenes.material_preview`'s ``path``).
MAX_DEPTH = 3
#: The id the fitted material has in the preview scene.
PREVIEW_MATERIAL = "material"
#: Image losses (module docstring), the default first.
IMAGE_LOSSES = ("relmse", "l2")
IMAGE_LOSS = IMAGE_LOSSES[0]

# SeedSequence purposes: each kind of render draws from its own stream.
_TARGET, _PRIMAL, _ADJOINT, _EVAL_TARGET, _EVAL_START, _EVAL_FIT = range(6)


# ---------------------------------------------------------------- parameter domains

@dataclass(frozen=True)
class Domain:
    """How one plugin parameter is reparametrized: ``kind`` is ``unit``
    (logit), ``positive`` (log) or ``above_one`` (log(x − 1)); ``low`` and
    ``high`` bound the value."""

    kind: str
    low: float
    high: float

    def to_y(self, x: np.ndarray) -> np.ndarray:
        x = np.clip(np.asarray(x, np.float64), self.low, self.high)
        if self.kind == "unit":
            return np.log(x) - np.log1p(-x)
        if self.kind == "positive":
            return np.log(x)
        return np.log(x - 1.0)

    def to_value(self, y):
        """The parameter from y (Dr.Jit or NumPy; differentiable)."""
        import drjit as dr

        exp = dr.exp if not isinstance(y, np.ndarray) else np.exp
        if self.kind == "unit":
            return 1.0 / (1.0 + exp(-y))
        if self.kind == "positive":
            return exp(y)
        return 1.0 + exp(y)

    @property
    def y_bounds(self) -> tuple[float, float]:
        return tuple(float(v) for v in self.to_y(np.array([self.low, self.high])))


UNIT = Domain("unit", 6e-6, 1.0 - 6e-6)
DOMAINS = {
    "kd": UNIT, "ks": UNIT, "F0": UNIT,
    "n": Domain("positive", 1e-2, 1e4),
    "m": Domain("positive", 1e-3, 1.5),
    "eta": Domain("above_one", 1.001, 10.0),
}


def fitted_parameters(model: str, params: dict) -> list[str]:
    """The plugin parameters an image-space fit of ``model`` moves, given its
    starting ``params``: kd, ks, the shape (n or m), and a Torrance–Sparrow
    Fresnel term that the BRDF-space fit fitted (``F0`` in place of ks, as
    :attr:`pbrmodels.fits.models.FitModel.fixed_ks` explains, or ``eta``
    without ``k``); a conductor's ``material`` or (eta, k) stay fixed."""
    names = ["kd"]
    if model != "lambert":
        names += ["ks", "m" if model == "torrance_sparrow" else "n"]
    if model == "torrance_sparrow":
        if "F0" in params:
            names.remove("ks")  # a fitted F0 is the specular colour, ks stays (as in BRDF space)
            names.append("F0")
        elif "eta" in params and "k" not in params and "material" not in params:
            names.append("eta")
    return names


def _traverse_key(params, name: str) -> str:
    """The ``mi.traverse`` key of a plugin parameter: ``kd.value`` for a
    constant texture, ``n`` for a scalar; ``reflectance`` for Lambert's kd."""
    for key in (f"{name}.value", name, "reflectance.value" if name == "kd" else None):
        if key is not None and key in params:
            return key
    raise UserError(f"the material has no differentiable parameter {name!r} "
                    f"(its parameters: {', '.join(params.keys())}); spatially varying textures are not fitted")


def _plain(value) -> float | list[float]:
    values = np.asarray(value, np.float64).reshape(-1)
    return float(values[0]) if values.size == 1 else [float(v) for v in values]


# ---------------------------------------------------------------- scenes

def model_bsdf(model: str, params: dict, material: str = PREVIEW_MATERIAL) -> dict:
    """The ``load_dict`` dictionary of ``model`` at ``params``, with an ``id``."""
    from pbrmodels.fits.models import FitModel

    fresnel = "F0" if model == "torrance_sparrow" else None  # any mode: bsdf_dict only needs the name
    return {**FitModel(model, fresnel).bsdf_dict(params), "id": material}


def preview_scene(bsdf: dict, resolution=RESOLUTION) -> dict:
    """:func:`pbrmodels.scenes.material_preview` with ``bsdf`` and the ``prb``
    integrator (depth :data:`MAX_DEPTH`)."""
    from pbrmodels.scenes import material_preview

    return material_preview(bsdf, tuple(resolution), integrator={"type": "prb", "max_depth": MAX_DEPTH})


def _xml_property(name: str, value) -> ET.Element:
    """One ``load_dict`` entry as a Mitsuba XML element."""
    if isinstance(value, dict):
        kind = value.get("type")
        if kind == "rgb":
            return ET.Element("rgb", name=name, value=", ".join(f"{float(v):.9g}" for v in
                                                                 np.atleast_1d(value["value"])))
        tag = "texture" if kind in ("bitmap", "checkerboard", "mesh_attribute") else "bsdf"
        element = ET.Element(tag, type=str(kind), name=name)
        for key, inner in value.items():
            if key not in ("type", "id"):
                element.append(_xml_property(key, inner))
        return element
    if isinstance(value, bool):
        return ET.Element("boolean", name=name, value=str(value).lower())
    if isinstance(value, str):
        return ET.Element("string", name=name, value=value)
    if isinstance(value, (list, tuple)) and len(value) == 3:
        return ET.Element("rgb", name=name, value=", ".join(f"{float(v):.9g}" for v in value))
    if isinstance(value, (int, float)):
        return ET.Element("float", name=name, value=f"{float(value):.9g}")
    raise UserError(f"cannot write parameter {name!r} = {value!r} into a scene file")


def _bsdf_element(bsdf: dict, material: str) -> ET.Element:
    element = ET.Element("bsdf", type=str(bsdf["type"]), id=material)
    for key, value in bsdf.items():
        if key not in ("type", "id"):
            element.append(_xml_property(key, value))
    return element


def load_xml_scene(path, material: str, bsdf: dict | None = None):
    """Load a Mitsuba XML scene, replacing the ``<bsdf id="material">``
    element by ``bsdf`` (a ``load_dict`` dictionary of floats, strings,
    booleans, RGB lists and nested ``rgb`` / texture / BSDF dictionaries)
    when given. Relative paths resolve against the file's folder.

    Raises :class:`UserError` for a missing or unloadable file and for a
    scene without a BSDF of that id (when ``bsdf`` is given).
    """
    import mitsuba as mi

    from pbrmodels.render import load_scene, mitsuba_message

    path = Path(path)
    if bsdf is None:
        return load_scene(path)
    if not path.is_file():
        raise UserError(f"no such scene file: {str(path)!r}")
    try:
        tree = ET.parse(path)
    except (ET.ParseError, OSError) as error:
        raise UserError(f"cannot read scene {str(path)!r}: {error}") from None
    parents = {child: parent for parent in tree.iter() for child in parent}
    matches = [e for e in tree.iter("bsdf") if e.get("id") == material]
    if not matches:
        raise UserError(f"scene {str(path)!r} has no material (bsdf) with id {material!r}")
    for old in matches:
        parent = parents[old]
        index = list(parent).index(old)
        parent.remove(old)
        parent.insert(index, _bsdf_element(bsdf, material))
    resolver = mi.file_resolver()
    saved = [resolver[i] for i in range(len(resolver))]
    resolver.prepend(str(path.resolve().parent))
    try:
        return mi.load_string(ET.tostring(tree.getroot(), encoding="unicode"))
    except Exception as error:  # noqa: BLE001 - Mitsuba raises RuntimeError with parser details
        raise UserError(f"cannot load scene {str(path)!r} with material {material!r} = {bsdf}: "
                        f"{mitsuba_message(error)}") from None
    finally:
        resolver.clear()
        for entry in saved:
            resolver.append(entry)


def find_material(scene, material: str):
    """The BSDF with id ``material`` that a shape of ``scene`` uses."""
    found = {}
    for shape in scene.shapes():
        bsdf = shape.bsdf()
        if bsdf is not None:
            found.setdefault(bsdf.id(), bsdf)
    if material not in found:
        raise UserError(f"the scene has no shape with material id {material!r} "
                        f"(materials in use: {', '.join(sorted(found)) or 'none'})")
    return found[material]


def _is_model(bsdf, model: str) -> bool:
    if model == "lambert":
        return bsdf.class_name() == "SmoothDiffuse"
    from pbrmodels.plugins.bsdfs import BSDFS

    return type(bsdf).__name__ == BSDFS[model].__name__


def _integrator(scene, xml: bool):
    """The gradient integrator: the scene's own where it is differentiable
    (an ``mi.ad`` integrator such as ``prb``), else ``prb`` of depth :data:`MAX_DEPTH`."""
    import mitsuba as mi
    from mitsuba.ad.integrators.common import ADIntegrator

    own = scene.integrator()
    if xml and isinstance(own, ADIntegrator):
        return own
    return mi.load_dict({"type": "prb", "max_depth": MAX_DEPTH})


@dataclass
class Setup:
    """A loaded scene holding the material to fit."""

    scene: object
    bsdf: object
    integrator: object
    resolution: tuple[int, int]
    description: str


def model_setup(model: str, scene: str | Path, material: str, start: dict | None,
                resolution=RESOLUTION) -> Setup:
    """The scene with the model's material: the preview (``scene ==
    "preview"``) or an XML file whose material ``material`` is replaced by
    ``model`` at ``start`` (or, with ``start`` None, must already be a
    ``model``)."""
    import mitsuba as mi

    from pbrmodels.render import mitsuba_message

    if str(scene) == "preview":
        if start is None:
            raise UserError("the preview scene needs starting parameters (a --reference to fit first)")
        try:
            loaded = mi.load_dict(preview_scene(model_bsdf(model, start, PREVIEW_MATERIAL), resolution))
        except Exception as error:  # noqa: BLE001
            raise UserError(f"cannot load the preview scene: {mitsuba_message(error)}") from None
        material, description, xml = PREVIEW_MATERIAL, "preview", False
    else:
        loaded = load_xml_scene(scene, material, model_bsdf(model, start, material) if start else None)
        description, xml = str(scene), True
    bsdf = find_material(loaded, material)
    if not _is_model(bsdf, model):
        raise UserError(f"material {material!r} in {description} is a {bsdf.class_name()}, not a {model}; "
                        "give --reference to start from a BRDF-space fit, or put the model in the scene")
    size = tuple(int(v) for v in loaded.sensors()[0].film().crop_size())
    return Setup(loaded, bsdf, _integrator(loaded, xml), size, description)


def check_inputs(model: str, scene: str | Path = "preview", material: str = PREVIEW_MATERIAL, *,
                 has_start: bool, resolution=RESOLUTION, reference_image: np.ndarray | None = None,
                 reference_image_name: str = "image", variant: str = "llvm_ad_rgb") -> np.ndarray | None:
    """What a user can get wrong in an image-space fit, checked before any
    fitting starts: the scene loads, a shape uses the material ``material``
    (a ``model`` already, unless ``has_start``: a start to replace it with),
    and the reference image is an RGB image of the film's size without NaN
    or Inf. Returns the checked target image (or None). Raises
    :class:`UserError` otherwise.
    """
    from pbrmodels.fits.fitting import check_model
    from pbrmodels.fits.reference import activate

    check_model(model)
    activate(variant)
    if str(scene) == "preview":
        if not has_start:
            raise UserError("the preview scene needs starting parameters: give --reference to fit first "
                            "(or a scene file whose material is the model)")
        size = tuple(int(v) for v in resolution)
    else:
        loaded = load_xml_scene(scene, material)
        bsdf = find_material(loaded, material)
        if not has_start and not _is_model(bsdf, model):
            raise UserError(f"material {material!r} in {scene} is a {bsdf.class_name()}, not a {model}; "
                            "give --reference to start from a BRDF-space fit, or put the model in the scene")
        size = tuple(int(v) for v in loaded.sensors()[0].film().crop_size())
    if reference_image is None:
        return None
    return check_target_image(reference_image, size, reference_image_name)


def reference_setup(reference: dict, scene: str | Path, material: str, resolution=RESOLUTION) -> Setup:
    """The same scene with the reference BSDF as the material."""
    import mitsuba as mi

    from pbrmodels.render import mitsuba_message

    if str(scene) == "preview":
        try:
            loaded = mi.load_dict(preview_scene({**reference, "id": PREVIEW_MATERIAL}, resolution))
        except Exception as error:  # noqa: BLE001
            raise UserError(f"cannot load the preview scene with the reference: {mitsuba_message(error)}") from None
        description, xml, material = "preview", False, PREVIEW_MATERIAL
    else:
        loaded = load_xml_scene(scene, material, reference)
        description, xml = str(scene), True
    size = tuple(int(v) for v in loaded.sensors()[0].film().crop_size())
    return Setup(loaded, find_material(loaded, material), _integrator(loaded, xml), size, description)


# ---------------------------------------------------------------- targets and measures

def seed_of(seed: int, purpose: int, step: int = 0) -> int:
    """A nonzero 32-bit sampler seed for one render (``mi.render`` reads a
    zero ``seed_grad`` as "derive one")."""
    value = int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, purpose, step]).generate_state(1)[0])
    return value or 1


def _render(setup: Setup, spp: int, seed: int) -> np.ndarray:
    import mitsuba as mi

    image = mi.render(setup.scene, integrator=setup.integrator, spp=spp, seed=seed)
    return np.array(image, dtype=np.float32)[..., :3]


def check_target_image(image: np.ndarray, size: tuple[int, int], name: str) -> np.ndarray:
    """A reference image as the RGB target: same size as the film, finite."""
    image = np.asarray(image, np.float32)
    if image.ndim != 3 or image.shape[2] < 3:
        raise UserError(f"reference image {name} is not an RGB image (shape {image.shape})")
    width, height = size
    if image.shape[:2] != (height, width):
        raise UserError(f"reference image {name} is {image.shape[1]}×{image.shape[0]}, "
                        f"the scene's film is {width}×{height}")
    image = image[..., :3]
    bad = int(np.count_nonzero(~np.isfinite(image).all(axis=2)))
    if bad:
        raise UserError(f"reference image {name} has {bad} non-finite (NaN or Inf) pixels")
    return np.ascontiguousarray(image)


def image_loss(image, target, loss: str):
    """The loss of ``image`` against ``target`` (Dr.Jit tensors or NumPy arrays)."""
    import drjit as dr

    from pbrmodels.compare import RELMSE_EPSILON

    square = dr.square(image - target) if not isinstance(image, np.ndarray) else np.square(image - target)
    if loss == "relmse":
        square = square / (target * target + RELMSE_EPSILON)
    if isinstance(square, np.ndarray):
        return float(np.mean(square, dtype=np.float64))
    return dr.mean(square, axis=None)


def delta_e_map(image: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Per-pixel ΔE2000 of both images clipped to [0, 1]."""
    from pbrmodels.compare import delta_E_2000

    return delta_E_2000(np.clip(image, 0.0, 1.0), np.clip(target, 0.0, 1.0))


def figures(image: np.ndarray, target: np.ndarray, loss: str) -> dict:
    """Loss and ΔE2000 mean / p95 of ``image`` against ``target``."""
    de = delta_e_map(image, target)
    return {"loss": image_loss(image.astype(np.float64), target.astype(np.float64), loss),
            "delta_e_mean": float(np.mean(de)), "delta_e_p95": float(np.percentile(de, 95))}


# ---------------------------------------------------------------- the optimisation

def _values(names, keys, params, domains) -> dict:
    return {name: _plain(params[key]) for name, key in zip(names, keys)}


def optimise(setup: Setup, model: str, start: dict, target: np.ndarray, *, steps: int = STEPS,
             spp: int = SPP, learning_rate: float = LEARNING_RATE, loss: str = IMAGE_LOSS, seed: int = SEED,
             progress=None) -> tuple[dict, list[dict]]:
    """Adam on the reparametrized parameters of ``setup.bsdf``.

    Returns ``(params, history)``: the fitted values of the parameters
    :func:`fitted_parameters` names (plain floats and lists), and per step
    ``{"step", "loss", "delta_e_mean", "delta_e_p95", "params"}`` of the
    render made at that step's parameters.
    """
    import drjit as dr
    import mitsuba as mi

    params = mi.traverse(setup.bsdf)
    names = fitted_parameters(model, start)
    keys = [_traverse_key(params, name) for name in names]
    domains = [DOMAINS[name] for name in names]
    types = [type(params[key]) for key in keys]
    optimizer = mi.ad.Adam(lr=learning_rate)
    for name, key, domain, kind in zip(names, keys, domains, types):
        optimizer[name] = _dr_value(kind, domain.to_y(np.asarray(params[key])))
    reference = mi.TensorXf(np.ascontiguousarray(target, np.float32))
    history = []
    start_time = time.perf_counter()
    for step in range(steps):
        # -- parameters from the unconstrained values --------------------------
        for name, key, domain in zip(names, keys, domains):
            params[key] = domain.to_value(optimizer[name])
        params.update()
        used = _values(names, keys, params, domains)
        # -- primal and adjoint passes with their own seeds ----------------------
        image = mi.render(setup.scene, params, integrator=setup.integrator, spp=spp,
                          seed=seed_of(seed, _PRIMAL, step), seed_grad=seed_of(seed, _ADJOINT, step))
        rgb = image[..., :3] if image.shape[2] > 3 else image
        value = image_loss(rgb, reference, loss)
        dr.backward(value)
        finite = all(bool(dr.all(dr.isfinite(dr.grad(optimizer[name])), axis=None)) for name in names)
        if finite:
            optimizer.step()
        # -- stay in the domain, decay the learning rate ---------------------------
        for name, domain in zip(names, domains):
            low, high = domain.y_bounds
            optimizer[name] = dr.clip(dr.detach(optimizer[name]), low, high)
        optimizer.set_learning_rate(learning_rate * 0.1 ** ((step + 1) / steps))
        record = {"step": step, **figures(np.array(rgb, np.float32), target, loss), "params": used}
        if not finite:
            record["skipped"] = "non-finite gradient"
        history.append(record)
        if progress is not None and (step + 1) % max(1, steps // 10) == 0:
            print(f"image-space step {step + 1}/{steps}: loss {record['loss']:.4g}, "
                  f"ΔE2000 mean {record['delta_e_mean']:.3f} "
                  f"({time.perf_counter() - start_time:.0f} s)", file=progress, flush=True)
    for name, key, domain in zip(names, keys, domains):
        params[key] = domain.to_value(dr.detach(optimizer[name]))
    params.update()
    return _values(names, keys, params, domains), history


# ---------------------------------------------------------------- the whole fit

@dataclass
class ImageSpaceFit:
    """An image-space fit: the JSON record and the images behind its figures
    (``target``, ``start``, ``fit`` renders of the evaluation and the
    ΔE2000 maps ``delta_e_start``, ``delta_e_fit``)."""

    record: dict
    images: dict = field(default_factory=dict)


def fit_image_space(model: str, start: dict | None, *, reference: dict | None = None,
                    reference_image: np.ndarray | None = None, reference_image_name: str = "image",
                    scene: str | Path = "preview", material: str = PREVIEW_MATERIAL,
                    resolution=RESOLUTION, steps: int = STEPS, spp: int = SPP,
                    learning_rate: float = LEARNING_RATE, loss: str = IMAGE_LOSS, seed: int = SEED,
                    reference_spp: int = REFERENCE_SPP, eval_spp: int = EVAL_SPP,
                    start_name: str = "brdf_space", variant: str = "llvm_ad_rgb",
                    progress=None) -> ImageSpaceFit:
    """Fit ``model``'s parameters so that its render matches the target.

    Parameters
    ----------
    model : ``"lambert"``, ``"phong"``, ``"blinnphong"`` or ``"torrance_sparrow"``.
    start : starting plugin parameters (a BRDF-space fit's ``params``), or
        None to start from the scene's own material (which must then be a
        ``model``).
    reference : the reference BSDF (``load_dict``) whose render is the target.
    reference_image : the target itself, (H, W, ≥3) linear RGB, instead of
        ``reference`` (``reference_image_name`` names it in messages).
    scene : ``"preview"`` (:func:`pbrmodels.scenes.material_preview`) or a
        Mitsuba XML file.
    material : the id of the fitted material in a scene file.
    resolution : (width, height) of the preview; a file's film sets its own.
    steps, spp, learning_rate, loss, seed : the optimisation (module docstring).
    reference_spp : samples per pixel of the reference's target render.
    eval_spp : samples per pixel of the final evaluation's renders.
    start_name : the key of the start's figures in ``evaluation``
        (``"brdf_space"`` for a BRDF-space fit, ``"scene"`` for the scene's material).
    variant : an ``*_ad_rgb`` variant.
    progress : a text stream for a progress line per tenth of the steps.

    Returns
    -------
    ImageSpaceFit
        ``record`` holds ``params``, ``bsdf``, ``fitted``, ``history`` (per
        step), ``evaluation`` (the figures of the start, under
        ``start_name``, and of the fit, under ``image_space``: loss, ΔE2000
        mean and p95), the settings and timings; ``images`` the evaluation's
        renders and ΔE2000 maps.
    """
    from pbrmodels.fits.fitting import check_model
    from pbrmodels.fits.reference import activate

    check_model(model)
    if loss not in IMAGE_LOSSES:
        raise UserError(f"unknown image loss {loss!r}; choose from {', '.join(IMAGE_LOSSES)}")
    if (reference is None) == (reference_image is None):
        raise UserError("give a reference BSDF or a reference image (exactly one) as the target")
    for label, value in (("steps", steps), ("spp", spp), ("reference spp", reference_spp),
                         ("evaluation spp", eval_spp)):
        if not isinstance(value, (int, np.integer)) or value <= 0:
            raise UserError(f"image-space {label} must be a positive integer, got {value!r}")
    if not (math.isfinite(learning_rate) and learning_rate > 0):
        raise UserError(f"the learning rate must be positive, got {learning_rate}")
    if "ad" not in variant.split("_"):
        raise UserError(f"image-space fits need an autodiff variant (*_ad_rgb), got {variant!r}")
    activate(variant)
    started = time.perf_counter()
    from pbrmodels import limits

    # -- scenes and the target ------------------------------------------------------
    setup = model_setup(model, scene, material, start, resolution)
    limits.check_render(*setup.resolution, max(spp, reference_spp, eval_spp), passes=False)
    if start is None:
        current = mi_params_of(setup.bsdf, model)
    else:
        current = dict(start)
    if reference_image is not None:
        target = check_target_image(reference_image, setup.resolution, reference_image_name)
        reference_render = None
    else:
        reference_render = reference_setup(reference, scene, material, resolution)
        target = _render(reference_render, reference_spp, seed_of(seed, _TARGET))
    setup_seconds = time.perf_counter() - started

    # -- optimise -------------------------------------------------------------------------
    start_values = {k: current[k] for k in fitted_parameters(model, current)}
    begin = time.perf_counter()
    fitted, history = optimise(setup, model, current, target, steps=steps, spp=spp,
                               learning_rate=learning_rate, loss=loss, seed=seed, progress=progress)
    loop_seconds = time.perf_counter() - begin
    final = {**current, **fitted}

    # -- evaluate start and fit at equal settings, fresh seeds -------------------------
    images = {}
    evaluation_target = target if reference_render is None else \
        _render(reference_render, eval_spp, seed_of(seed, _EVAL_TARGET))
    images["target"] = evaluation_target
    evaluation = {"spp": eval_spp, "against": "reference image" if reference_render is None else
                  f"reference rendered at {eval_spp} spp"}
    _set_values(setup.bsdf, model, start_values)
    images["start"] = _render(setup, eval_spp, seed_of(seed, _EVAL_START))
    _set_values(setup.bsdf, model, fitted)
    images["fit"] = _render(setup, eval_spp, seed_of(seed, _EVAL_FIT))
    evaluation[start_name] = figures(images["start"], evaluation_target, loss)
    evaluation["image_space"] = figures(images["fit"], evaluation_target, loss)
    images["delta_e_start"] = delta_e_map(images["start"], evaluation_target)
    images["delta_e_fit"] = delta_e_map(images["fit"], evaluation_target)

    record = {
        "params": final,
        "bsdf": {k: v for k, v in model_bsdf(model, final).items() if k != "id"},
        "fitted": list(fitted),
        "start": start_values,
        "start_name": start_name,
        "model": model,
        "scene": setup.description,
        "material": PREVIEW_MATERIAL if str(scene) == "preview" else material,
        "target": reference_image_name if reference_render is None else "reference render",
        "resolution": list(setup.resolution),
        "steps": steps,
        "spp": spp,
        "reference_spp": None if reference_render is None else reference_spp,
        "learning_rate": learning_rate,
        "learning_rate_final": learning_rate * 0.1,
        "optimizer": "mi.ad.Adam",
        "loss_function": loss,
        "integrator": type(setup.integrator).__name__,
        "seed": seed,
        "variant": variant,
        "history": history,
        "evaluation": evaluation,
        "seconds": round(time.perf_counter() - started, 3),
        "seconds_setup": round(setup_seconds, 3),
        "seconds_per_step": round(loop_seconds / steps, 4),
    }
    return ImageSpaceFit(record, images)


def mi_params_of(bsdf, model: str) -> dict:
    """The plugin parameters a scene's ``model`` material holds (its fitted ones)."""
    import mitsuba as mi

    params = mi.traverse(bsdf)
    names = ["kd", "ks", "m" if model == "torrance_sparrow" else "n"] if model != "lambert" else ["kd"]
    out = {name: _plain(params[_traverse_key(params, name)]) for name in names}
    if model == "torrance_sparrow" and "F0.value" in params:
        out["F0"] = _plain(params["F0.value"])
    elif model == "torrance_sparrow" and "eta" in params and "k" not in params:
        out["eta"] = _plain(params["eta"])
    return out


def _set_values(bsdf, model: str, values: dict) -> None:
    import drjit as dr
    import mitsuba as mi

    params = mi.traverse(bsdf)
    for name, value in values.items():
        key = _traverse_key(params, name)
        params[key] = _dr_value(type(params[key]), value)
        dr.disable_grad(params[key])
    params.update()


def _dr_value(kind, values):
    """A Dr.Jit value of type ``kind`` (``mi.Float``, ``mi.Color3f``) from numbers."""
    values = np.atleast_1d(np.asarray(values, np.float64)).ravel()
    if values.size == 1 and kind.__name__ != "Float":
        values = np.repeat(values, 3)
    return kind(*[float(v) for v in values]) if kind.__name__ != "Float" else kind(values.astype(np.float32))

