"""Claim: under one light at incidence θi, the physically based highlight
of the energy-normalized Phong BSDF is (n + 2)/2 · cos θi times the
OpenGL highlight of the ``local`` integrator scaled by 1/π, as
``multiple_lights_1975`` renders them: 11 cos θi at the scene's n = 20.

Where the factor comes from. OpenGL adds ks · I · max(0, R·V)^n to the
colour (no cos θi: the lighting equation has none on its specular term).
The BSDF (DESIGN.md) is f = kd/π + ks · (n+2)/(2π) · max(0, R·V)^n, and a
physically based integrator returns f · I · cos θi. The ``local``
integrator is scaled by 1/π so that its diffuse term kd · I · cos θi
equals the physical (kd/π) · I · cos θi; the same 1/π divides its
highlight. Physical over OpenGL, highlight against highlight:

    (n+2)/(2π) · cos θi / (1/π) = (n+2)/2 · cos θi,

the lobe's normalization (n+2)/(2π) (3.50 at n = 20) times the π the
scale took off, times the cos θi OpenGL leaves out.

The check: a flat plane of the scene's material with kd = 0 (highlight
only), one directional light at θi, the camera at the mirror direction;
the two renders (the scene's own ``path_direct`` and ``opengl_shadows``
integrators, from ``data/scenes/multiple_lights_1975.json``) summed over
the image, their ratio against (n+2)/2 · cos θi. Then the same ratio in the
``multiple_lights`` terrain itself (kd = 0, one light at a time), where
θi varies over each highlight: the ratio over (n+2)/2 is the mean cos θi
the highlight is lit at (weighted by the OpenGL highlight), so it must not
exceed (n+2)/2.

    python examples/opengl_highlight_normalization.py
    python examples/opengl_highlight_normalization.py --theta 0 30 60 80 --size 96 --spp 16
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

import pbrmodels

SCENES = Path(__file__).resolve().parent.parent / "data" / "scenes"


def lobe_normalization(n: float) -> float:
    """The energy-normalized Phong lobe's factor (n + 2)/(2π) (Lewis 1994)."""
    return (n + 2.0) / (2.0 * math.pi)


def physical_over_opengl(n: float, theta_i_deg: float, scale: float = 1.0 / math.pi) -> float:
    """Physical highlight over OpenGL's (its colour times ``scale``) at
    incidence θi: (n+2)/(2π) · cos θi / scale, (n+2)/2 · cos θi for 1/π."""
    return lobe_normalization(n) * math.cos(math.radians(theta_i_deg)) / scale


def scene_material(path: Path) -> dict:
    """kd, ks and n of the ``phong`` BSDF of a Mitsuba XML scene."""
    bsdf = ET.parse(path).getroot().find("bsdf[@type='phong']")
    values = {e.get("name"): e.get("value") for e in bsdf}
    return {"ks": float(values["ks"]), "n": float(values["n"])}


def integrators(path: Path) -> dict:
    """The comparison's two integrators, by label, from the scene's JSON."""
    renders = {r["label"]: r["integrator"] for r in json.loads(path.read_text(encoding="utf-8"))["renders"]}
    return {"physical": renders["path_direct"], "opengl": renders["opengl_shadows"]}


def plane_scene(material: dict, theta_i_deg: float, size: int, spp: int) -> dict:
    """A 6 × 6 plane (normal +z) of ``material`` with kd = 0, lit by one
    directional light at θi, seen from the mirror direction."""
    t = math.radians(theta_i_deg)
    light = [math.sin(t), 0.0, math.cos(t)]                 # towards the light
    mirror = [-light[0], 0.0, light[2]]
    return {
        "type": "scene",
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": _look_at([4.0 * c for c in mirror], [0, 0, 0], [0, 1, 0]),
                   "sampler": {"type": "independent", "sample_count": spp},
                   "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"},
                            "pixel_format": "rgb"}},
        "plane": {"type": "rectangle", "to_world": _scale(3.0),
                  "bsdf": {"type": "phong", "kd": 0.0, "ks": material["ks"], "n": material["n"]}},
        "light": {"type": "directional", "direction": [-c for c in light], "irradiance": 1.0},
    }


def _look_at(origin, target, up):
    import mitsuba as mi

    return mi.ScalarTransform4f().look_at(origin=origin, target=target, up=up)


def _scale(s):
    import mitsuba as mi

    return mi.ScalarTransform4f().scale([s, s, 1.0])


def image_sum(scene, integrator: dict, spp: int) -> float:
    """The sum of a render's pixels over R, G, B."""
    image, _ = pbrmodels.render_scene(scene, spp=spp, seed=0, integrator=integrator)
    return float(np.sum(image[..., :3], dtype=np.float64))


def terrain_ratios(material: dict, chosen: dict, size: int, spp: int) -> dict:
    """Physical over OpenGL highlight in the ``multiple_lights`` terrain
    (kd = 0), each light alone: light → ratio of the image sums."""
    import mitsuba as mi

    scene = pbrmodels.load_scene(SCENES / "multiple_lights.xml",
                                 {"resx": size, "resy": (3 * size) // 4, "spp": spp})
    params = mi.traverse(scene)
    params["terrain_material.kd.value"] = mi.Color3f(0.0)
    lights = {"red_spot": "red_spot.intensity.value", "green_point": "green_point.intensity.value",
              "blue_directional": "blue_directional.irradiance.value"}
    power = {key: mi.Color3f(params[key]) for key in lights.values()}
    ratios = {}
    for name, key in lights.items():
        for other_name, other in lights.items():
            on = other == key
            params[other] = power[other] if on else mi.Color3f(0.0)
            # the path tracer picks one light per sample by these weights: a dark light
            # still picked would add noise, not light
            params[f"{other_name}.sampling_weight"] = 1.0 if on else 0.0
        params.update()
        ratios[name] = image_sum(scene, chosen["physical"], spp) / image_sum(scene, chosen["opengl"], spp)
    return ratios


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--theta", type=float, nargs="+", default=[0.0, 45.0, 70.0],
                        help="the light's incidence angles θi on the plane, degrees")
    parser.add_argument("--size", type=int, default=48, help="image width and height, pixels")
    parser.add_argument("--spp", type=int, default=4)
    parser.add_argument("--tolerance", type=float, default=0.01, help="allowed |measured / predicted − 1|")
    args = parser.parse_args(argv)

    pbrmodels.set_variant("llvm_ad_rgb")
    material = scene_material(SCENES / "multiple_lights.xml")
    chosen = integrators(SCENES / "multiple_lights_1975.json")
    n, scale = material["n"], chosen["opengl"]["scale"]
    print(f"multiple_lights: Phong ks {material['ks']:g}, n {n:g}; opengl_shadows scale {scale:.6f} (1/π)")
    print(f"lobe normalization (n+2)/(2π) = {lobe_normalization(n):.3f}; "
          f"physical / OpenGL highlight = (n+2)/2 · cos θi = {physical_over_opengl(n, 0.0, scale):.3f} cos θi")

    ok = True
    print(f"{'θi':>6} {'measured':>9} {'(n+2)/2·cos θi':>15} {'ratio':>7}")
    for theta in args.theta:
        scene = plane_scene(material, theta, args.size, args.spp)
        measured = image_sum(scene, chosen["physical"], args.spp) / image_sum(scene, chosen["opengl"], args.spp)
        predicted = physical_over_opengl(n, theta, scale)
        good = abs(measured / predicted - 1.0) <= args.tolerance
        ok &= good
        print(f"{theta:6.1f} {measured:9.3f} {predicted:15.3f} {measured / predicted:7.4f}{'' if good else '  <- off'}")

    print("the multiple_lights terrain (kd = 0, one light at a time):")
    print(f"  {'light':>16} {'physical/OpenGL':>16} {'mean cos θi':>12}")
    peak = physical_over_opengl(n, 0.0, scale)
    for name, ratio in terrain_ratios(material, chosen, args.size, args.spp).items():
        good = 0.0 < ratio <= peak * (1.0 + args.tolerance)     # a mean cos θi in (0, 1]
        ok &= good
        print(f"  {name:>16} {ratio:16.2f} {ratio / peak:12.3f}{'' if good else '  <- above (n+2)/2'}")
    print(f"{'PASS' if ok else 'FAIL'}: the physical highlight is (n+2)/2 · cos θi times the ×1/π OpenGL one "
          f"within {args.tolerance:.0%} at n = {n:g}, θi = {', '.join(f'{t:g}°' for t in args.theta)}; "
          f"in the terrain at most (n+2)/2 = {peak:g} per light")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
