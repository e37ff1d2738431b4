"""The integrator matrix: every plugin of ours under every Mitsuba integrator
that applies, each compared with ``path`` by the real-scene corpus's noise
criterion, or refused in one line. Run by ``tests/test_integrators.py``, one
subprocess per integrator family (``python integrator_matrix.py FAMILY OUT.json``).

The plugins come from the plugin tables (``BSDFS``, ``EMITTERS``,
``INTEGRATORS``), so a new plugin joins the matrix by being registered:

* *materials*: one tile per BSDF of ours (``kd``, ``ks`` and ``kt`` textured
  with a checkerboard where the plugin has them) and one per BSDF inside each
  of Mitsuba's wrappers (``twosided`` on a back face, ``blendbsdf`` and
  ``mask`` with checkerboard weights, ``normalmap`` and ``bumpmap`` with
  in-memory bitmaps): spheres before a black backdrop, lit by Mitsuba's
  ``spot`` and a ``rectangle`` area light. Rows are BSDFs, columns wrappers;
  each tile is its own cell.
* *lights*: every emitter of ours over a checkered diffuse floor and a
  ``roughplastic`` sphere, once with the terms ``sample_ray`` applies by
  itself (a2 ≠ 1, flaps around the light) and once with terms that need the
  first hit (a0, a1 ≠ 0; flaps that leave the light outside); a cell per
  emitter and case.
* *mitsuba*: ``ao`` and ``local`` with Mitsuba's shapes, sensors, emitters and
  BSDFs.

The criterion (:mod:`real_scenes.harness`): a cell passes when
``image_difference`` of the integrator's render and ``path``'s (seed 0, same
spp) is at most ``MARGIN`` times the largest difference between two renders
with other seeds (``BASELINE_SEEDS``), of either integrator — the noise of
both images, since a light tracer's is not a path tracer's — and above
``FLOOR``. ``direct`` is compared with ``volpath`` at ``max_depth`` 2, the
same estimand (see :func:`family_camera`). ``aov`` is compared exactly with
the same scene in which each leaf BSDF of ours is replaced by Mitsuba's
``diffuse`` with the diffuse reflectance it reports (``eval_diffuse_reflectance``: kd; (1 − kt) kd for
``kt_transparent``), ``moment``'s first moment and ``stokes``' S0 with
``path`` (S1 = S2 = S3 = 0: our plugins do not polarize). Images are compared
as means of :data:`BLOCK`² pixel blocks, and each cell also records whether
the test would see its image 20 % darker (``detects``). A cell that fails is
looked at again, with 4 and then 16 times the spp and other seeds, and
differs only if it fails every look: with about a thousand cells, a few fail
the first look by chance (see :data:`CONFIRM_FACTORS`). Light tracing through
``normalmap`` and ``bumpmap`` differs for Mitsuba's BSDFs as for ours
(:data:`MITSUBA_LIMITS`).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from real_scenes.harness import BASELINE_SEEDS, FLOOR, MARGIN, image_difference  # noqa: E402

VARIANT = "llvm_ad_rgb"
POLARIZED_VARIANT = "llvm_ad_spectral_polarized"
#: pixels per side of a material tile; the light and Mitsuba scenes are 64×64
TILE, RES = 16, 64
SPP = 16
#: images are compared as means of BLOCK×BLOCK pixel blocks: noise averages out, a bias does not
BLOCK = 4
#: the error each cell should see: its image scaled by 1 − POWER_ERROR must fail the test
POWER_ERROR = 0.2
MAX_DEPTH = 3
#: Mitsuba's BSDF wrappers, the columns of the materials scene after the plain BSDF
WRAPPERS = ("twosided", "blendbsdf", "mask", "normalmap", "bumpmap")
#: the parameters of ours that take textures here (the toolkit's reflectances)
TEXTURED = ("kd", "ks", "kt")


# ---------------------------------------------------------------- textures

def checkerboard(value0, value1) -> dict:
    """A Mitsuba checkerboard of two RGB colours, 4×4 squares over the uv square."""
    import mitsuba as mi

    return {"type": "checkerboard", "color0": {"type": "rgb", "value": list(map(float, value0))},
            "color1": {"type": "rgb", "value": list(map(float, value1))},
            "to_uv": mi.ScalarTransform4f().scale([4.0, 4.0, 1.0])}


def normal_bitmap(size: int = 32) -> object:
    """Tangent-space normals tilted ±0.15 in a sine pattern, as a raw ``mi.Bitmap`` in [0, 1]."""
    import mitsuba as mi

    u = (np.arange(size) + 0.5) / size
    tx = 0.15 * np.sin(2 * np.pi * 3 * u)[None, :] * np.ones((size, 1))
    ty = 0.15 * np.cos(2 * np.pi * 2 * u)[:, None] * np.ones((1, size))
    n = np.stack([tx, ty, np.ones_like(tx)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return mi.Bitmap((0.5 * n + 0.5).astype(np.float32))


def height_bitmap(size: int = 32) -> object:
    """A bump height field (sum of two sines), a one-channel ``mi.Bitmap``."""
    import mitsuba as mi

    u = (np.arange(size) + 0.5) / size
    h = 0.5 + 0.25 * np.sin(2 * np.pi * 3 * u)[None, :] + 0.25 * np.sin(2 * np.pi * 2 * u)[:, None]
    return mi.Bitmap(h[..., None].astype(np.float32))


# ---------------------------------------------------------------- our BSDFs, from the table

def lambert_merl(folder: Path, albedo: float = 0.5) -> Path:
    """A MERL file of a Lambertian albedo ``albedo`` (f = ρ/π in every bin), written once."""
    from pbrmodels import measured

    path = Path(folder) / f"lambert-{albedo:g}.binary"
    if not path.exists():
        f = np.full((*measured.MERL_SHAPE, 3), albedo / math.pi)
        measured.write_merl(path, f)
    return path


#: Plugins that need more than their defaults, and the diffuse reflectance each reports
#: where it is not its kd: ``props(folder)`` extra parameters, ``albedo_scale`` or ``albedo``.
SPECIAL = {
    "merl": {"props": lambda folder: {"filename": str(lambert_merl(folder))}, "albedo": 0.5},
    "kt_transparent": {"props": lambda folder: {"kt": 0.5}, "albedo_scale": 0.5},  # (1 − kt) kd
}


#: (plugin, variant) → the failure a render shows: bugs reported, not ours to fix here. Their
#: tiles are left out of that variant's scenes; each family checks the failure still happens.
#: (kt_transparent in the polarized variant was one until its kt factors became Mueller matrices.)
KNOWN_BUGS: dict = {}


def bsdf_names() -> list[str]:
    from pbrmodels.plugins.bsdfs import BSDFS

    return sorted(BSDFS)


def _rgb(value) -> list[float]:
    values = np.asarray(value, np.float64).reshape(-1)
    return [float(values[0])] * 3 if values.size == 1 else [float(v) for v in values[:3]]


def bsdf_case(name: str, folder: Path) -> tuple[dict, dict]:
    """(our BSDF ``name`` with its reflectances textured, the ``diffuse`` with the
    diffuse reflectance it reports), from its defaults as ``mi.traverse`` lists them."""
    import mitsuba as mi

    from pbrmodels.models import registry

    special = SPECIAL.get(name, {})
    props = {"type": name, **(special["props"](folder) if "props" in special else {})}
    defaults = mi.traverse(mi.load_dict(props))
    model = registry.models().get(name)
    diffuse = (model.diffuse_parameter() if model is not None else None) or "kd"  # Ashikhmin–Shirley's rd
    kd = None
    for parameter in dict.fromkeys((diffuse, *TEXTURED)):
        key = f"{parameter}.value"
        if key in defaults.keys() and parameter not in props:
            value = _rgb(defaults[key])
            props[parameter] = checkerboard(value, [0.5 * v for v in value])
            if parameter == diffuse:
                kd = value
    if "albedo" in special:
        standin = {"type": "rgb", "value": [special["albedo"]] * 3}
    elif kd is not None:
        scale = special.get("albedo_scale", 1.0)
        standin = checkerboard([scale * v for v in kd], [0.5 * scale * v for v in kd])
    else:
        raise KeyError(f"{name}: no diffuse parameter; say in integrator_matrix.SPECIAL which diffuse reflectance "
                       "its eval_diffuse_reflectance reports")
    return props, {"type": "diffuse", "reflectance": standin}


def wrapped(wrapper: str | None, leaf: dict) -> dict:
    """``leaf`` inside one of Mitsuba's wrappers (``None``: the leaf), textured parameters throughout."""
    if wrapper is None:
        return leaf
    if wrapper == "twosided":
        return {"type": "twosided", "bsdf": leaf}
    if wrapper == "blendbsdf":
        return {"type": "blendbsdf", "weight": checkerboard([0.2] * 3, [0.8] * 3), "bsdf_0": leaf,
                "bsdf_1": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.2, 0.4, 0.6]}}}
    if wrapper == "mask":
        return {"type": "mask", "opacity": checkerboard([0.35] * 3, [0.9] * 3), "bsdf": leaf}
    if wrapper == "normalmap":
        return {"type": "normalmap", "normalmap": {"type": "bitmap", "bitmap": normal_bitmap(), "raw": True},
                "bsdf": leaf}
    if wrapper == "bumpmap":
        return {"type": "bumpmap", "height": {"type": "bitmap", "bitmap": height_bitmap(), "raw": True},
                "scale": 0.05, "bsdf": leaf}
    raise ValueError(wrapper)


# ---------------------------------------------------------------- the materials scene

def material_tiles(folder: Path) -> list[dict]:
    """[{plugin, wrapper, shape, bsdf, standin, refused, by, bug}] row by row:
    each BSDF of ours plain, then in each wrapper. ``refused`` is the one-line
    message of a wrapper that does not take the BSDF, or of a BSDF that does
    not take the variant (``by``: ``"wrapper"`` or ``"plugin"``), else
    ``None``; ``bug`` the :data:`KNOWN_BUGS` entry. Such tiles are left empty."""
    import mitsuba as mi

    from pbrmodels.rendering.render import mitsuba_message

    tiles = []
    for name in bsdf_names():
        if (name, mi.variant()) in KNOWN_BUGS:
            tiles += [{"plugin": name, "wrapper": wrapper or "", "shape": "sphere", "bsdf": None, "standin": None,
                       "refused": None, "bug": KNOWN_BUGS[name, mi.variant()]} for wrapper in (None, *WRAPPERS)]
            continue
        try:
            leaf, standin, variant_refused = *bsdf_case(name, folder), None
        except Exception as error:  # noqa: BLE001 - the plugin refuses this variant
            leaf = standin = {"type": name}
            variant_refused = mitsuba_message(error)
        for wrapper in (None, *WRAPPERS):
            bsdf, refused, by = wrapped(wrapper, leaf), variant_refused, "plugin"
            try:
                if refused is None:
                    mi.load_dict(bsdf)
            except Exception as error:  # noqa: BLE001 - Mitsuba's verdict on the pair
                refused, by = mitsuba_message(error), "wrapper"
            tiles.append({"plugin": name, "wrapper": wrapper or "", "shape": "back face" if wrapper == "twosided"
                          else "sphere", "bsdf": bsdf, "standin": wrapped(wrapper, standin), "refused": refused,
                          "by": by, "bug": None})
    return tiles


def grid(count: int, columns: int) -> tuple[int, int]:
    return columns, math.ceil(count / columns)


def materials_scene(tiles: list[dict], *, standin: bool = False) -> dict:
    """The tiles as spheres (or back faces) 1 apart in the plane z = 0 before a
    black backdrop, seen by a distant perspective camera whose film gives each
    tile :data:`TILE`² pixels (``standin``: each tile's stand-in BSDF)."""
    import mitsuba as mi

    T = mi.ScalarTransform4f
    columns, rows = grid(len(tiles), 1 + len(WRAPPERS))
    distance = 20.0
    fov = 2.0 * math.degrees(math.atan(0.5 * columns / distance))
    scene = {"type": "scene",
             "sensor": {"type": "perspective", "fov": fov, "fov_axis": "x",
                        "to_world": T().look_at([0, 0, distance], [0, 0, 0], [0, 1, 0]),
                        "film": {"type": "hdrfilm", "width": columns * TILE, "height": rows * TILE,
                                 "rfilter": {"type": "box"}, "pixel_format": "rgb"},
                        "sampler": {"type": "independent", "sample_count": SPP}},
             "spot": {"type": "spot", "to_world": T().look_at([-3.0, 4.0, 7.0], [0, 0, 0], [0, 1, 0]),
                      "cutoff_angle": 26.0, "beam_width": 24.0, "intensity": {"type": "rgb", "value": 150.0}},
             "area": {"type": "rectangle", "to_world": T().look_at([4.0, 2.0, 6.0], [0, 0, 0], [0, 1, 0]).scale(0.8),
                      "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 15.0}}},
             # black: it reflects nothing, but a camera path through a Null surface (kt_transparent,
             # mask) ends on it instead of escaping, which Mitsuba's path would not count. It covers
             # every tile's rays, however many rows (12 rows with a half-size of 5.6 left the top and
             # bottom row's edges open: their mask tiles read 6-9 % brighter under volpath than path)
             "backdrop": {"type": "rectangle", "to_world": T().translate([0, 0, -1.5])
                          .scale(0.6 * max(columns, rows) + 2.0),
                          "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}}}}
    for k, tile in enumerate(tiles):
        if tile["refused"] or tile["bug"]:
            continue
        column, row = k % columns, k // columns
        x, y = column - 0.5 * (columns - 1), 0.5 * (rows - 1) - row
        bsdf = tile["standin"] if standin else tile["bsdf"]
        if tile["shape"] == "back face":  # a square facing away from the camera, tilted towards the lights
            shape = {"type": "rectangle", "to_world": T().translate([x, y, 0]).rotate([0, 1, 0], 160)
                     .rotate([1, 0, 0], 20).scale(0.4)}
        else:
            shape = {"type": "sphere", "center": [x, y, 0.0], "radius": 0.42}
        scene[f"tile{k:02d}"] = {**shape, "bsdf": bsdf}
    return scene


def tile_blocks(tiles: list[dict]) -> list[tuple[slice, slice]]:
    """The pixel block (rows, columns) of each tile in the materials film."""
    columns, _ = grid(len(tiles), 1 + len(WRAPPERS))
    return [(slice((k // columns) * TILE, (k // columns + 1) * TILE),
             slice((k % columns) * TILE, (k % columns + 1) * TILE)) for k in range(len(tiles))]


# ---------------------------------------------------------------- the light scenes

def _loads(props: dict) -> bool:
    import mitsuba as mi

    try:
        mi.load_dict(props)
        return True
    except Exception:  # noqa: BLE001 - a parameter the plugin does not take
        return False


def light_cases() -> list[dict]:
    """[{plugin, case, light}]: each emitter of ours with the terms ``sample_ray``
    applies by itself (``traced``) and with those that need the first hit (``first hit``).
    Flaps are added where the plugin takes them: around the light, then leaving it outside."""
    import mitsuba as mi

    from pbrmodels.plugins.emitters import EMITTERS

    to_world = mi.ScalarTransform4f().look_at([1.0, 3.5, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    cases = []
    for name in sorted(EMITTERS):
        base = {"type": name, "to_world": to_world, "intensity": {"type": "rgb", "value": [12.0, 10.0, 8.0]}}
        flaps = _loads({**base, "x_min": 0.0})
        around = {"x_min": -1.0, "z_max": 2.0} if flaps else {}
        outside = {"x_max": 0.6} if flaps else {}  # the light, at x = 1, lights x ≤ 0.6 only
        if _loads({**base, "cutoff_angle": 50.0}):
            base.update({"cutoff_angle": 50.0, "exponent": 3.0})
        cases.append({"plugin": name, "case": "traced", "light": {**base, "a2": 0.5, **around}})
        cases.append({"plugin": name, "case": "first hit",
                      "light": {**base, "a0": 0.5, "a1": 0.5, "a2": 0.2, **outside}})
    return cases


def light_scene(light: dict) -> dict:
    """``light`` alone over a checkered diffuse floor and a roughplastic sphere, 64×64."""
    import mitsuba as mi

    T = mi.ScalarTransform4f
    return {"type": "scene",
            "sensor": {"type": "perspective", "fov": 45.0,
                       "to_world": T().look_at([0, 3.5, 5.5], [0, 0.3, 0], [0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": RES, "height": RES, "rfilter": {"type": "box"},
                                "pixel_format": "rgb"},
                       "sampler": {"type": "independent", "sample_count": SPP}},
            "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(4.0),
                      "bsdf": {"type": "diffuse", "reflectance": checkerboard([0.7, 0.7, 0.7], [0.35, 0.3, 0.25])}},
            "ball": {"type": "sphere", "center": [-0.3, 0.7, 0.0], "radius": 0.7,
                     "bsdf": {"type": "roughplastic", "alpha": 0.2,
                              "diffuse_reflectance": {"type": "rgb", "value": [0.6, 0.3, 0.2]}}},
            "light": light}


# ---------------------------------------------------------------- the comparison

def baseline(renders: list[np.ndarray]) -> float:
    """The largest difference between two of ``renders`` (other seeds)."""
    return max(image_difference(a, b) for i, a in enumerate(renders) for b in renders[i + 1:])


def blocks(image: np.ndarray, size: int = BLOCK) -> np.ndarray:
    """The means of ``size``×``size`` pixel blocks (the image's sides are multiples of ``size``)."""
    h, w = image.shape[:2]
    return image.reshape(h // size, size, w // size, size, -1).mean(axis=(1, 3))


def verdict(mine: list[np.ndarray], reference: list[np.ndarray]) -> dict:
    """``mine`` and ``reference``: [seed 0, *BASELINE_SEEDS] renders of one region.
    Within noise when the seed-0 difference of their :func:`blocks` is at
    most MARGIN × the largest other-seed difference of either integrator (and
    FLOOR). ``detects``: whether the same test finds ``mine`` scaled by
    1 − :data:`POWER_ERROR` different (how large an error the cell would see)."""
    mine, reference = [blocks(x) for x in mine], [blocks(x) for x in reference]
    difference = image_difference(mine[0], reference[0])
    allowed = max(MARGIN * max(baseline(mine[1:]), baseline(reference[1:])), FLOOR)
    mean_mine, mean_ref = float(np.mean(mine[0])), float(np.mean(reference[0]))
    return {"verdict": "within noise" if difference <= allowed else "differs", "difference": difference,
            "allowed": allowed, "mean_ratio": mean_mine / mean_ref if mean_ref > 0 else float("nan"),
            "detects": image_difference((1.0 - POWER_ERROR) * mine[0], reference[0]) > allowed}


# ---------------------------------------------------------------- rendering a cell

def render(scene, integrator, seed: int, spp: int | None = None) -> np.ndarray:
    """One render through pbrmodels' render path (which refuses what it cannot render), at ``spp``
    (default :data:`SPP`)."""
    from pbrmodels.rendering.render import render_scene

    return render_scene(scene, spp=spp or SPP, seed=seed, integrator=integrator)[0]


#: spp of a family where it is not :data:`SPP`: light tracing is noisier per sample
FAMILY_SPP = {"light": 64}


#: A cell outside noise at first is looked at again, at most twice: both integrators rendered
#: anew at each factor × the spp with other seeds (:func:`seeds`), the same test; it differs
#: only if it fails every look. Over the matrix's ~1000 cells the first look alone failed
#: eleven by chance, and one of those (phong in mask under ptracer) the second too: with
#: other seeds it passed three times in three, and rendered with 32 seeds at 128 spp
#: (benchmarks/integrator_bias.py) no tile mean of theirs is off by more than noise, except
#: light tracing through normalmap and bumpmap (:data:`MITSUBA_LIMITS`). An error the first
#: look sees fails the next ones, whose noise is half and a quarter.
CONFIRM_FACTORS = (4, 16)

#: (integrators, wrappers) → why: cells where Mitsuba's own BSDFs differ from path as ours do,
#: shown as such (not within noise, not refused). Light tracers apply Veach's shading-normal
#: adjoint with the frame of the surface they hit, not the one normalmap and bumpmap evaluate
#: their BSDF in: tile means differ by 0.5–1.5 % and blocks beyond noise at 256 spp for
#: Mitsuba's diffuse and roughplastic as for ours (docs/topics/integrators.md).
MITSUBA_LIMITS = {
    (("ptracer", "attenuated_ptracer"), ("normalmap", "bumpmap")):
        "light tracing through normalmap and bumpmap: Mitsuba's shading-normal adjoint uses the surface's frame",
}


def mitsuba_limit(integrator: str, detail: str) -> str | None:
    """The :data:`MITSUBA_LIMITS` entry of a cell, if it has one."""
    for (integrators, wrappers), why in MITSUBA_LIMITS.items():
        if integrator in integrators and detail in wrappers:
            return why
    return None


def seeds(look: int = 0) -> tuple[int, ...]:
    """The seeds of a cell's renders: seed 0 and the baseline's, each + ``look`` (0: the first look)."""
    return tuple(s + look for s in (0, *BASELINE_SEEDS))


class Stage:
    """A scene of the matrix, loaded once, and its regions: (plugin, detail, (rows, columns)) each."""

    def __init__(self, name: str, scene: dict, regions: list, refused: list | None = None):
        import mitsuba as mi

        self.name, self.regions, self.refused = name, regions, refused or []
        self.scene = mi.load_dict(scene)
        self._renders: dict = {}

    def renders(self, key: str, integrator, look: int = 0) -> list[np.ndarray] | str:
        """[seed 0, *BASELINE_SEEDS] renders under ``integrator`` (cached by ``key``), or the
        refusal; ``look`` k > 0: the k-th look again (:data:`CONFIRM_FACTORS`, other seeds)."""
        from pbrmodels.base.errors import UserError

        if (key, look) not in self._renders:
            spp = SPP * (CONFIRM_FACTORS[look - 1] if look else 1)
            try:
                self._renders[key, look] = [render(self.scene, integrator, s, spp) for s in seeds(look)]
            except UserError as error:
                self._renders[key, look] = str(error)
        return self._renders[key, look]


def materials_stage(folder: Path) -> Stage:
    tiles = material_tiles(folder)
    regions = [(t["plugin"], t["wrapper"] or "plain", block) for t, block in zip(tiles, tile_blocks(tiles))]
    refused = [(t["plugin"], t["wrapper"], t["refused"], t["by"]) for t in tiles if t["refused"]]
    stage = Stage("materials", materials_scene(tiles),
                  [r for r, t in zip(regions, tiles) if not (t["refused"] or t["bug"])], refused)
    stage.tiles = tiles
    return stage


def known_bug_cells(stage: Stage, integrator: str, folder: Path) -> list[dict]:
    """The cells of :data:`KNOWN_BUGS` in this variant, each checked to fail still:
    its BSDF alone renders (verdict ``fixed?``: remove the entry) or fails (``known bug``)."""
    import mitsuba as mi

    cells = []
    for name in sorted({t["plugin"] for t in stage.tiles if t["bug"]}):
        leaf, _ = bsdf_case(name, folder)
        try:
            render(mi.load_dict(materials_scene([{"shape": "sphere", "bsdf": leaf, "refused": None, "bug": None}])),
                   mi.load_dict(spec(integrator)), 0)
            outcome, message = "fixed?", f"{name} renders in {mi.variant()}: remove it from KNOWN_BUGS"
        except Exception as error:  # noqa: BLE001 - the failure the entry describes
            outcome, message = "known bug", f"{KNOWN_BUGS[name, mi.variant()]} ({type(error).__name__})"
        cells += [{"stage": stage.name, "plugin": t["plugin"], "detail": t["wrapper"] or "plain",
                   "integrator": integrator, "verdict": outcome, "message": message}
                  for t in stage.tiles if t["plugin"] == name]
    return cells


def light_stages() -> list[Stage]:
    """One stage per case, every emitter of ours in it (each lights the floor and the sphere)."""
    stages = []
    for case in ("traced", "first hit"):
        lights = [c for c in light_cases() if c["case"] == case]
        scene = light_scene(lights[0]["light"])
        for k, c in enumerate(lights):
            scene[f"light{k}"] = c["light"]
        del scene["light"]
        everything = (slice(None), slice(None))
        stages.append(Stage(f"lights, {case}", scene, [(c["plugin"], case, everything) for c in lights]))
    return stages


def spec(name: str) -> dict:
    """The integrator ``name`` as the matrix renders it (``volpath2``: ``volpath`` at max_depth 2)."""
    if name == "volpath2":
        return {"type": "volpath", "max_depth": 2}
    if name == "direct":
        return {"type": "direct"}
    if name in ("aov",):
        return {"type": "aov", "aovs": "albedo:albedo,nn:sh_normal,dd:depth"}
    if name in ("moment", "stokes"):
        return {"type": name, "integrator": {"type": "path", "max_depth": MAX_DEPTH}}
    return {"type": name, "max_depth": MAX_DEPTH}


def light_refusal(scene, plugin: str, integrator: str) -> str | None:
    """The refusal of ``scene``'s light of plugin ``plugin`` under ``integrator``, if it is refused."""
    from pbrmodels.plugins.emitters import light_tracing

    for light in light_tracing.lights(scene):
        if light.name == plugin and light_tracing.untraceable_terms(light):
            return light_tracing.refusal(light, integrator)
    return None


def compare_stage(stage: Stage, name: str, reference: str, layers=lambda image: image[..., :3],
                  reference_layers=lambda image: image[..., :3]) -> list[dict]:
    """The cells of ``stage`` under integrator ``name`` against ``reference``; a cell that
    differs is looked at again (:data:`CONFIRM_FACTORS`) until it passes or the looks run out,
    and one of :data:`MITSUBA_LIMITS` that still differs says so."""
    import mitsuba as mi

    cells = [{"stage": stage.name, "plugin": p, "detail": d or "plain", "integrator": name, "verdict": "refused",
              "message": m, "by": by} for p, d, m, by in stage.refused]
    integrators = {key: mi.load_dict(spec(key)) for key in (name, reference)}

    def look_at(look: int, rows, columns) -> dict:
        """The verdict on one region at look ``look`` (0: the first)."""
        mine = stage.renders(name, integrators[name], look)
        ref = stage.renders(reference, integrators[reference], look)
        return verdict([layers(x)[rows, columns] for x in mine], [reference_layers(x)[rows, columns] for x in ref])

    first = stage.renders(name, integrators[name])
    for plugin, detail, (rows, columns) in stage.regions:
        cell = {"stage": stage.name, "plugin": plugin, "detail": detail, "integrator": name, "reference": reference}
        if isinstance(first, str):
            cell.update(verdict="refused", message=light_refusal(stage.scene, plugin, name) or first, by="render")
            cells.append(cell)
            continue
        limit = mitsuba_limit(name, detail)
        cell.update(look_at(0, rows, columns))
        looks = [{k: cell[k] for k in ("difference", "allowed", "mean_ratio")}]
        for look in range(1, len(CONFIRM_FACTORS) + 1):
            if cell["verdict"] != "differs" or limit:  # a Mitsuba limit differs by design: no other look
                break
            again = look_at(look, rows, columns)
            cell.update(again, detects=cell["detects"] and again["detects"])
            looks.append({k: again[k] for k in ("difference", "allowed", "mean_ratio")})
        cell["looks"] = looks
        if cell["verdict"] == "differs" and limit:
            cell.update(verdict="Mitsuba's limit", message=limit)
        cells.append(cell)
    return cells


# ---------------------------------------------------------------- the families

def family_camera(folder: Path) -> list[dict]:
    """Mitsuba's C++ camera-side integrators: volpath and volpathmis against
    path; direct against volpath at max_depth 2 (the same estimand; ``path``
    at max_depth 2 drops the light of a camera sample whose first BSDF sample
    passes a Null surface, see docs/topics/integrators.md)."""
    cells = []
    for stage in [materials_stage(folder), *light_stages()]:
        for name in ("volpath", "volpathmis"):
            cells += compare_stage(stage, name, "path")
        cells += compare_stage(stage, "direct", "volpath2")
    return cells


def _against_path(folder: Path, integrators: tuple[str, ...]) -> list[dict]:
    """Every stage (the materials, the lights) under each of ``integrators``, against path."""
    return [cell for stage in [materials_stage(folder), *light_stages()] for name in integrators
            for cell in compare_stage(stage, name, "path")]


def family_prb(folder: Path) -> list[dict]:
    """Mitsuba's Python (differentiable) integrators, prb and prbvolpath, against path."""
    return _against_path(folder, ("prb", "prbvolpath"))


def family_light(folder: Path) -> list[dict]:
    """Light tracing: Mitsuba's ptracer and our attenuated_ptracer against path. The
    materials are lit by Mitsuba's lights alone, where attenuated_ptracer is ptracer (the
    same kernel: the same pixels up to the order of the film's atomic splats, as
    test_integrators.py::test05 checks): its seed-0 render is checked to be ptracer's, and
    ptracer's verdicts are its own; the light scenes are rendered by both."""
    import mitsuba as mi

    materials = materials_stage(folder)
    cells = compare_stage(materials, "ptracer", "path")
    ours = render(materials.scene, mi.load_dict(spec("attenuated_ptracer")), seeds()[0])
    theirs = materials.renders("ptracer", mi.load_dict(spec("ptracer")))[0]
    if np.allclose(ours, theirs, rtol=1e-4, atol=1e-5):
        cells += [{**c, "integrator": "attenuated_ptracer", "same_as": "ptracer"} for c in cells]
    else:  # a difference of its own: every cell rendered and compared
        cells += compare_stage(materials, "attenuated_ptracer", "path")
    for stage in light_stages():
        cells += [cell for name in ("ptracer", "attenuated_ptracer") for cell in compare_stage(stage, name, "path")]
    return cells


def family_aov(folder: Path) -> list[dict]:
    """aov (albedo, shading normal, depth) against the stand-in scene, exactly;
    moment's first moment against path, and its second moment ≥ the first squared."""
    import mitsuba as mi

    from pbrmodels.rendering.render import channel_names, split_layers

    cells = []
    stage = materials_stage(folder)
    standin = mi.load_dict(materials_scene(stage.tiles, standin=True))
    aov = mi.load_dict(spec("aov"))
    mine, theirs = render(stage.scene, aov, 0), render(standin, aov, 0)
    names = channel_names(aov, mine.shape[2])
    _, layers_mine = split_layers(mine, names)
    _, layers_theirs = split_layers(theirs, names)
    cells += [{"stage": stage.name, "plugin": p, "detail": d or "plain", "integrator": f"aov {layer}",
               "verdict": "refused", "message": m, "by": by} for p, d, m, by in stage.refused for layer in layers_mine]
    for plugin, detail, (rows, columns) in stage.regions:
        for layer in layers_mine:
            a, b = layers_mine[layer][rows, columns], layers_theirs[layer][rows, columns]
            largest = float(np.max(np.abs(a - b)))
            cells.append({"stage": stage.name, "plugin": plugin, "detail": detail, "integrator": f"aov {layer}",
                          "reference": "diffuse stand-in", "difference": largest, "allowed": 1e-5,
                          "verdict": "within noise" if largest <= 1e-5 and np.isfinite(a).all() else "differs"})
    moment = mi.load_dict(spec("moment"))
    for stage in [stage, *light_stages()]:
        first = stage.renders("moment", moment)
        names = channel_names(moment, first[0].shape[2])
        m1 = [n for n in names if n.startswith("integrator.")]
        m2 = [n for n in names if n.startswith("m2_integrator.")]
        for cell in compare_stage(stage, "moment", "path"):
            if cell["verdict"] == "refused":
                cells.append(cell)
                continue
            rows, columns = next(r[2] for r in stage.regions if (r[0], r[1]) == (cell["plugin"], cell["detail"]))
            image = first[0][rows, columns]
            mean = image[..., [names.index(n) for n in m1]]
            square = image[..., [names.index(n) for n in m2]]
            if cell["verdict"] == "within noise" and not np.all(square >= mean * mean * (1 - 1e-4) - 1e-7):
                cell.update(verdict="differs", message="second moment below the first moment squared")
            cells.append(cell)
    return cells


def family_stokes(folder: Path) -> list[dict]:
    """stokes(path) in a polarized variant: S0 and the image against path; S1 = S2 = S3 = 0
    where only our plugins and unpolarizing ones act (the materials)."""
    import mitsuba as mi

    from pbrmodels.rendering.render import channel_names

    stokes = mi.load_dict(spec("stokes"))
    materials = materials_stage(folder)
    cells = known_bug_cells(materials, "stokes", folder)
    for stage in [materials, *light_stages()]:
        images = stage.renders("stokes", stokes)
        names = channel_names(stokes, images[0].shape[2])
        s0 = [names.index(f"S0.{c}") for c in "RGB"]
        polarized = [names.index(f"S{k}.{c}") for k in (1, 2, 3) for c in "RGB"]
        for cell in compare_stage(stage, "stokes", "path", layers=lambda image: image[..., s0]):
            if cell["verdict"] == "refused":
                cells.append(cell)
                continue
            rows, columns = next(r[2] for r in stage.regions if (r[0], r[1]) == (cell["plugin"], cell["detail"]))
            if stage.name == "materials":
                largest = float(np.max(np.abs(images[0][rows, columns][..., polarized])))
                cell["polarization"] = largest
                if largest > 1e-6:
                    cell.update(verdict="differs", message=f"|S1..S3| up to {largest:g}")
            cells.append(cell)
    return cells


# ---------------------------------------------------------------- ao and local with Mitsuba's plugins

def octahedron_obj(folder: Path) -> Path:
    """A Wavefront OBJ octahedron (no normals: Mitsuba computes them), written once."""
    path = Path(folder) / "octahedron.obj"
    if not path.exists():
        v = ["1 0 0", "-1 0 0", "0 1 0", "0 -1 0", "0 0 1", "0 0 -1"]
        f = ["1 3 5", "3 2 5", "2 4 5", "4 1 5", "3 1 6", "2 3 6", "4 2 6", "1 4 6"]
        path.write_text("".join(f"v {x}\n" for x in v) + "".join(f"f {x}\n" for x in f))
    return path


SENSORS = ("perspective", "thinlens", "orthographic")


def _panel():
    import mitsuba as mi

    return mi.ScalarTransform4f().look_at([-1.5, 1.8, -2.0], [0, 0, 0], [0, 1, 0]).scale(0.6)


def mitsuba_scene(folder: Path, sensor: str, lights: str, *, standin: str | None = None) -> dict:
    """Mitsuba's shapes (rectangle, sphere, cube, cylinder, disk, an OBJ mesh) with
    Mitsuba's BSDFs (diffuse with a textured reflectance, plastic, dielectric,
    twosided, mask) under Mitsuba's ``sensor``, lit by ``lights``: ``"delta"``
    (point, spot, directional), ``"visible"`` (an area light and a constant sky, seen
    directly) or ``"all"``. ``standin``: ``"ao"`` (every BSDF a white twosided
    diffuse, no emitter, a unit sky: what ``path`` at max_depth 2 turns into AO) or
    ``"local"`` (every BSDF the diffuse of its diffuse reflectance, as ``local`` reads it)."""
    import mitsuba as mi

    T = mi.ScalarTransform4f
    PANEL = _panel()
    camera = T().look_at([0.5, 3.5, 6.0], [0.0, 0.4, 0.0], [0, 1, 0])
    film = {"type": "hdrfilm", "width": RES, "height": RES, "rfilter": {"type": "box"}, "pixel_format": "rgb"}
    sensors = {"perspective": {"type": "perspective", "fov": 45.0},
               "thinlens": {"type": "thinlens", "fov": 45.0, "aperture_radius": 0.05, "focus_distance": 6.5},
               "orthographic": {"type": "orthographic", "to_world": camera @ T().scale([3.2, 3.2, 1.0])}}
    checker = checkerboard([0.7, 0.7, 0.7], [0.3, 0.35, 0.4])
    bsdfs = {"floor": {"type": "diffuse", "reflectance": checker},
             "sphere": {"type": "plastic", "diffuse_reflectance": {"type": "rgb", "value": [0.6, 0.3, 0.2]}},
             "cube": {"type": "dielectric"},
             "cylinder": {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb",
                                                                                           "value": [0.2, 0.5, 0.3]}}},
             "disk": {"type": "mask", "opacity": checkerboard([0.2] * 3, [1.0] * 3), "bsdf": {"type": "diffuse"}},
             "mesh": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.3, 0.3, 0.7]}}}
    if standin == "ao":
        white = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 1.0}}}
        bsdfs = {k: white for k in bsdfs}
    elif standin == "local":  # eval_diffuse_reflectance: plastic's diffuse part; 0 for a dielectric; mask's nested
        bsdfs.update(sphere={"type": "diffuse", "reflectance": bsdfs["sphere"]["diffuse_reflectance"]},
                     cube={"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}},
                     disk={"type": "diffuse"})
    scene = {"type": "scene", "sensor": {**sensors[sensor], "film": film,
                                         "sampler": {"type": "independent", "sample_count": SPP}},
             "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(3.0), "bsdf": bsdfs["floor"]},
             "sphere": {"type": "sphere", "center": [-1.2, 0.6, 0.3], "radius": 0.6, "bsdf": bsdfs["sphere"]},
             "cube": {"type": "cube", "to_world": T().translate([0.3, 0.45, -0.9]).rotate([0, 1, 0], 30).scale(0.45),
                      "bsdf": bsdfs["cube"]},
             "cylinder": {"type": "cylinder", "p0": [0.6, 0.3, 1.0], "p1": [1.8, 0.3, 1.0], "radius": 0.3,
                          "bsdf": bsdfs["cylinder"]},
             "disk": {"type": "disk", "to_world": T().translate([1.4, 0.01, -0.4]).rotate([1, 0, 0], -90).scale(0.6),
                      "bsdf": bsdfs["disk"]},
             "mesh": {"type": "obj", "filename": str(octahedron_obj(folder)),
                      "to_world": T().translate([-0.2, 0.5, 1.2]).scale(0.5), "bsdf": bsdfs["mesh"]}}
    if sensor != "orthographic":
        scene["sensor"]["to_world"] = camera
    if standin == "ao":  # the area light's shape stays, an occluder like any other
        scene["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}}
        if lights in ("visible", "all"):
            scene["panel"] = {"type": "rectangle", "to_world": PANEL, "bsdf": bsdfs["floor"]}
        return scene
    if lights in ("delta", "all"):
        scene["point"] = {"type": "point", "position": [2.0, 3.0, 2.0], "intensity": {"type": "rgb", "value": 8.0}}
        scene["spot"] = {"type": "spot", "to_world": T().look_at([-2.0, 3.5, 1.0], [-0.5, 0.0, 0.0], [0, 1, 0]),
                         "cutoff_angle": 35.0, "intensity": {"type": "rgb", "value": [10.0, 8.0, 6.0]}}
        scene["sun"] = {"type": "directional", "direction": [0.3, -1.0, -0.4],
                        "irradiance": {"type": "rgb", "value": [0.4, 0.5, 0.6]}}
    if lights in ("visible", "all"):
        scene["panel"] = {"type": "rectangle", "to_world": PANEL,
                          "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 3.0}}}
        scene["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": [0.2, 0.3, 0.5]}}
    return scene


def family_ours(folder: Path) -> list[dict]:
    """ao and local with Mitsuba's plugins, under each of Mitsuba's sensors:
    ao against path at max_depth 2 of the white, sky-lit stand-in; local
    (shadows, scale 1/π, no ambient) against direct of the diffuse stand-in
    with the delta lights, and against path at max_depth 1 (what is seen
    directly) with an area light and a sky, which local does not light with."""
    import mitsuba as mi

    cells = []

    def cell(name, detail, mine, reference, reference_name):
        out = {"stage": "mitsuba", "plugin": name, "detail": detail, "integrator": name, "reference": reference_name}
        out.update(verdict(mine, reference))
        return out

    def renders(scene, integrator):
        loaded = mi.load_dict(scene)
        integrator = mi.load_dict(integrator)
        return [render(loaded, integrator, s)[..., :3] for s in seeds()]

    local = {"type": "local", "shadows": True, "scale": 1.0 / math.pi, "ambient": 0.0, "two_sided": True}
    for sensor in SENSORS:
        mine = renders(mitsuba_scene(folder, sensor, "all"), {"type": "ao"})
        reference = renders(mitsuba_scene(folder, sensor, "all", standin="ao"), {"type": "path", "max_depth": 2})
        cells.append(cell("ao", f"{sensor}, every Mitsuba emitter", mine, reference, "path (2), white stand-in"))
        mine = renders(mitsuba_scene(folder, sensor, "delta"), local)
        reference = renders(mitsuba_scene(folder, sensor, "delta", standin="local"), {"type": "direct"})
        cells.append(cell("local", f"{sensor}, point/spot/directional", mine, reference, "direct, diffuse stand-in"))
    mine = renders(mitsuba_scene(folder, "perspective", "visible"), local)
    reference = renders(mitsuba_scene(folder, "perspective", "visible"), {"type": "path", "max_depth": 1})
    cells.append(cell("local", "perspective, area light and sky (seen only)", mine, reference, "path (1)"))
    return cells


#: family → (variant, function), the longest first (the test runs two at a time)
FAMILIES = {"light": (VARIANT, family_light), "camera": (VARIANT, family_camera), "prb": (VARIANT, family_prb),
            "stokes": (POLARIZED_VARIANT, family_stokes), "aov": (VARIANT, family_aov), "ours": (VARIANT, family_ours)}


# ---------------------------------------------------------------- the table of the guide

#: the columns of the guide's table, in order (``aov`` stands for its three layers)
COLUMNS = ("volpath", "volpathmis", "prb", "prbvolpath", "direct", "ptracer", "attenuated_ptracer", "aov",
           "moment", "stokes")
#: what a row's cell says for each verdict of its cells
SYMBOLS = {"within noise": "✓", "refused": "refused", "known bug": "bug", "Mitsuba's limit": "≈ (Mitsuba)"}


def table(cells: list[dict]) -> str:
    """The guide's table (Markdown): a row per plugin of ours and case, a column
    per integrator; ✓ where every cell is within noise of the reference, else
    what the cells are (a wrapper that refuses a BSDF is named in its row);
    then the table of ``ao`` and ``local`` with Mitsuba's plugins."""
    cases = {"traced": "a2 only, flaps around the light", "first hit": "a0, a1 ≠ 0, flaps outside"}

    def row_of(cell):
        return cell["plugin"] if cell["stage"] == "materials" else f"{cell['plugin']} ({cases[cell['detail']]})"

    rows: dict = {}
    wrapper_refusals: dict = {}
    for cell in cells:
        if cell["stage"] == "mitsuba":
            continue
        column = "aov" if cell["integrator"].startswith("aov ") else cell["integrator"]
        if cell.get("by") == "wrapper" and cell["verdict"] == "refused" and cell["detail"] != "plain":
            wrapper_refusals.setdefault(row_of(cell), set()).add(cell["detail"])
            continue
        rows.setdefault(row_of(cell), {}).setdefault(column, set()).add(SYMBOLS.get(cell["verdict"], cell["verdict"]))
    lines = ["| plugin | " + " | ".join(COLUMNS) + " |", "|---|" + "---|" * len(COLUMNS)]
    for name in sorted(rows, key=lambda r: (" (" in r, r)):
        refusing = sorted(wrapper_refusals.get(name, ()))
        label = f"{name} ({', '.join(refusing)}: refused)" if refusing else name
        cells_text = [" / ".join(sorted(rows[name].get(c, {"—"}))) for c in COLUMNS]
        lines.append(f"| {label} | " + " | ".join(cells_text) + " |")
    ours = [c for c in cells if c["stage"] == "mitsuba"]
    if ours:
        lines += ["", "| our integrator | with Mitsuba's plugins | against | |", "|---|---|---|---|"]
        lines += [f"| {c['integrator']} | {c['detail']} | {c['reference']} | "
                  f"{SYMBOLS.get(c['verdict'], c['verdict'])} |" for c in ours]
    return "\n".join(lines)


def run_family(name: str, folder: Path) -> dict:
    import pbrmodels

    global SPP
    variant, function = FAMILIES[name]
    SPP = FAMILY_SPP.get(name, SPP)
    start = time.perf_counter()
    pbrmodels.set_variant(variant)
    cells = function(Path(folder))
    return {"family": name, "variant": variant, "spp": SPP, "seconds": time.perf_counter() - start, "cells": cells}


def main(argv: list[str]) -> int:
    family, out = argv[1], Path(argv[2])
    result = run_family(family, out.parent)
    out.write_text(json.dumps(result, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
