"""Claim (the white-out, a furnace test): under a uniform sky of radiance L,
a world of albedo-1 Lambertian surfaces has radiance L everywhere, so its
shape is invisible — whichever BSDF plugin supplies the albedo 1.

Every bounce returns all the light it receives, so the radiance leaving any
point equals the radiance arriving, L. An energy-losing (or -gaining) BSDF
or a biased path tracer shows up as a shape. The scene is a sphere resting
on a wide floor (light bounces many times in the contact crease); the
control renders it with one bounce only (``max_depth`` 2), where the crease
is dark.

    python examples/white_out_furnace.py
    python examples/white_out_furnace.py --spp 16384 --tolerance 0.005
"""

from __future__ import annotations

import argparse
import sys

import mitsuba as mi
import numpy as np

import pbrmodels

#: albedo-1 Lambertian surfaces, three ways
WHITE = {
    "diffuse": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 1.0}},
    "phong": {"type": "phong", "kd": 1.0, "ks": 0.0},
    "blinnphong": {"type": "blinnphong", "kd": 1.0, "ks": 0.0},
}


def white_world(bsdf: dict, sky: float, max_depth: int, resolution) -> dict:
    T = mi.ScalarTransform4f
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": max_depth, "rr_depth": 1000},
        "sensor": {"type": "perspective", "fov": 30,
                   "to_world": T().look_at(origin=[0, 2.0, 6.0], target=[0, 0.7, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": resolution[0], "height": resolution[1],
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent"}},
        "sphere": {"type": "sphere", "center": [0, 1, 0], "radius": 1.0, "bsdf": bsdf},
        "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(200), "bsdf": bsdf},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": sky}},
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, nargs=2, default=[16, 12], metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=4096)
    parser.add_argument("--sky", type=float, default=0.7, help="sky radiance L")
    parser.add_argument("--tolerance", type=float, default=0.025,
                        help="allowed max |radiance / L − 1| (the noise at 4096 spp is about 0.015)")
    args = parser.parse_args(argv)

    pbrmodels.set_variant("llvm_ad_rgb")
    ok = True
    for name, bsdf in WHITE.items():
        image, _ = pbrmodels.render_scene(white_world(bsdf, args.sky, -1, args.resolution), spp=args.spp)
        worst = float(np.abs(image[..., :3] / args.sky - 1.0).max())
        ok &= worst < args.tolerance
        print(f"{name:>11}: max |radiance / L − 1| = {worst:.4f}")
    control, _ = pbrmodels.render_scene(white_world(WHITE["diffuse"], args.sky, 2, args.resolution), spp=args.spp)
    darkest = float(control[..., :3].min() / args.sky)
    ok &= darkest < 1.0 - 5 * args.tolerance       # one bounce does show the shape
    print(f"    control: one bounce only, darkest pixel / L = {darkest:.3f}")
    print(f"{'PASS' if ok else 'FAIL'}: albedo-1 world under a uniform sky has radiance L everywhere "
          f"(within {args.tolerance:.1%}; the one-bounce control shows the shape)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
