"""The seeds' lights and the OpenGL integrator against Mitsuba's C++: render time, side by side.

Two sections, each timed with :func:`timing.alternate` (one untimed render
each to compile, then ``--repeat`` rounds alternating the candidates):

1. **Lights.** The multiple-lights terrain (``data/scenes/terrain.ply`` and
   its ground plane, the scene's camera, a grey ``diffuse`` material so that
   the light is most of the work) lit by one light at a time, rendered with
   Mitsuba's ``direct``: our Python ``attenuated_point`` against Mitsuba's
   C++ ``point`` (the same light: the images agree to float rounding), and
   our ``warn_spot`` (exponent 0) against ``spot`` with ``beam_width`` just
   under ``cutoff_angle`` (a hard cone: the same light but for the 0.01°
   transition ring). Printed: best and median seconds and the time ratio
   ours / Mitsuba's of each, and the relative difference of the two images
   (that they are the same light).
2. **local against direct.** ``data/scenes/multiple_lights.xml`` as it is
   (red spot, green point, blue directional light, our Phong) at equal spp:
   the ``local`` integrator (OpenGL 1.x lighting, no shadows, and with
   shadow rays) against Mitsuba's ``direct``; printed: seconds and the
   speed-up direct / local.

    .venv/bin/python benchmarks/lights.py [--size 320 240] [--spp 64] [--repeat 7]

About 1–2 minutes on 2 cores at load 9–13.
"""

from __future__ import annotations

import argparse
import sys

import timing

TERRAIN_CAMERA = {"origin": [0, 5.5, 11], "target": [0, 0.3, -0.5], "up": [0, 1, 0]}
POINT = {"position": [2.6, 3.2, -0.5], "intensity": {"type": "rgb", "value": [1.0, 28.0, 1.0]}}
SPOT = {"origin": [-3.5, 6.0, 3.0], "target": [-1.8, 0.5, -0.5], "intensity": {"type": "rgb", "value": [90.0, 2.0, 2.0]},
        "cutoff_angle": 22.0}


def lights():
    """The pairs of section 1: (label, ours, Mitsuba's) emitter dictionaries."""
    import mitsuba as mi

    to_world = mi.ScalarTransform4f().look_at(origin=SPOT["origin"], target=SPOT["target"], up=[0, 1, 0])
    return [
        ("attenuated_point vs point", {"type": "attenuated_point", **POINT}, {"type": "point", **POINT}),
        ("warn_spot vs spot",
         {"type": "warn_spot", "position": SPOT["origin"], "target": SPOT["target"], "intensity": SPOT["intensity"],
          "cutoff_angle": SPOT["cutoff_angle"], "exponent": 0.0},
         {"type": "spot", "to_world": to_world, "intensity": SPOT["intensity"],
          "cutoff_angle": SPOT["cutoff_angle"], "beam_width": SPOT["cutoff_angle"] - 0.01}),
    ]


def terrain_scene(light: dict, size) -> dict:
    import mitsuba as mi

    from pbrmodels.scenes.library import DATA_SCENES

    T = mi.ScalarTransform4f
    grey = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.7, 0.7, 0.7]}}
    return {
        "type": "scene",
        "integrator": {"type": "direct"},
        "sensor": {"type": "perspective", "fov": 45.0, "to_world": T().look_at(**TERRAIN_CAMERA),
                   "film": {"type": "hdrfilm", "width": size[0], "height": size[1], "pixel_format": "rgb",
                            "rfilter": {"type": "box"}}},
        "terrain": {"type": "ply", "filename": str(DATA_SCENES / "terrain.ply"), "bsdf": grey},
        "ground": {"type": "rectangle", "bsdf": grey,
                   "to_world": T().translate([0, -0.001, 0]) @ T().rotate([1, 0, 0], -90) @ T().scale([40, 40, 1])},
        "light": light,
    }


def render(scene, spp, integrator=None):
    import mitsuba as mi
    import numpy as np

    return lambda: np.array(mi.render(scene, integrator=integrator, spp=spp, seed=1))


def relative_difference(a, b) -> float:
    import numpy as np

    return float(np.abs(a - b).sum() / max(np.abs(b).sum(), 1e-30))


def row(label, times, a="ours", b="mitsuba", extra=""):
    ta, tb = times[a], times[b]
    print(f"{label:<28} {timing.best(ta):7.3f} {timing.best(tb):7.3f} {timing.best(ta) / timing.best(tb):7.2f}"
          f" {timing.median(ta):7.3f} {timing.median(tb):7.3f} {timing.median(ta) / timing.median(tb):7.2f}  {extra}")
    return [label, f"{timing.best(ta):.3f} s", f"{timing.best(tb):.3f} s", f"{timing.best(ta) / timing.best(tb):.2f}",
            f"{timing.median(ta):.3f} s", f"{timing.median(tb):.3f} s", f"{timing.median(ta) / timing.median(tb):.2f}"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()

    import mitsuba as mi

    import pbrmodels
    from pbrmodels.rendering.render import load_scene
    from pbrmodels.scenes.library import DATA_SCENES

    pbrmodels.set_variant("llvm_ad_rgb")
    print(f"llvm_ad_rgb, {args.size[0]}x{args.size[1]}, {args.spp} spp, {args.repeat} alternating rounds, "
          f"{timing.load()}")
    head = "best: A  B  A/B   median: A  B  A/B"
    print(f"\n1. one light on the terrain, direct integrator (A ours, B Mitsuba's C++)\n{'':<28} {head}")
    rows = []
    for label, ours, theirs in lights():
        scenes = {"ours": mi.load_dict(terrain_scene(ours, args.size)),
                  "mitsuba": mi.load_dict(terrain_scene(theirs, args.size))}
        times = timing.alternate({k: render(s, args.spp) for k, s in scenes.items()}, args.repeat)
        images = timing.alternate.results
        difference = relative_difference(images['ours'], images['mitsuba'])
        rows.append(row(label, times, extra=f"image difference {difference:.1e}") + [f"{difference:.1e}"])

    print(f"\n2. multiple_lights.xml at equal spp (A direct, B local)\n{'':<28} {head}")
    scene = load_scene(DATA_SCENES / "multiple_lights.xml", {"resx": args.size[0], "resy": args.size[1]})
    integrators = {
        "direct": mi.load_dict({"type": "direct"}),
        "local": mi.load_dict({"type": "local", "shading": "phong", "specular": "phong"}),
        "local_shadows": mi.load_dict({"type": "local", "shading": "phong", "specular": "phong", "shadows": True}),
    }
    times = timing.alternate({k: render(scene, args.spp, i) for k, i in integrators.items()}, args.repeat)
    rows.append(row("direct / local", times, "direct", "local") + [""])
    rows.append(row("direct / local (shadows)", times, "direct", "local_shadows") + [""])
    timing.write_table(
        "lights", ["A / B", "best A", "best B", "best A/B", "median A", "median B", "median A/B", "image difference"],
        rows, command=" ".join(["python", "benchmarks/lights.py", *sys.argv[1:]]),
        note=f"llvm_ad_rgb, {args.size[0]}×{args.size[1]}, {args.spp} spp, {args.repeat} alternating rounds. "
             "The first two rows: one light on the terrain with `direct`, ours (A) against Mitsuba's C++ light (B), "
             "and the relative difference of the two images. The last two: `multiple_lights.xml` rendered by "
             "`direct` (A) and by `local` (B, OpenGL lighting, without and with shadow rays) at equal spp.")


if __name__ == "__main__":
    main()
