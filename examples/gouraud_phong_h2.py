"""Claim: on a triangulated sphere, Gouraud shading (the lighting equation
at the vertices, colours interpolated) converges to Phong shading (normals
interpolated, the equation per pixel) as h², h the size of the triangles.

Linear interpolation of a smooth function over a triangle of size h is off
by O(h²); halving h divides the difference by about 4. The spheres are UV
spheres with per-vertex normals, rendered by the OpenGL lighting equation
(the ``local`` integrator) with a Blinn-Phong highlight, noise-free.

    python examples/gouraud_phong_h2.py
    python examples/gouraud_phong_h2.py --spheres 6x8 12x16 24x32 48x64 --resolution 128
"""

from __future__ import annotations

import argparse
import math
import sys

import mitsuba as mi
import numpy as np

import pbrmodels

MATERIAL = {"type": "blinnphong", "kd": [0.5, 0.3, 0.2], "ks": [0.3, 0.3, 0.4], "n": 12.0,
            "ka": [0.2, 0.1, 0.3]}


def sphere_scene(rings: int, segments: int, resolution: int):
    vertices, faces = pbrmodels.uv_sphere(rings, segments)
    mesh = pbrmodels.to_mitsuba_mesh("sphere", vertices, faces, pbrmodels.vertex_normals(vertices, faces),
                                     bsdf=mi.load_dict(MATERIAL))
    return mi.load_dict({
        "type": "scene", "sphere": mesh,
        "light": {"type": "attenuated_point", "position": [1.5, 1.5, 2.5], "intensity": [8.0] * 3},
        "sensor": {"type": "perspective", "fov": 30.0,
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, 5], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": resolution, "height": resolution, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 1}},
    })


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spheres", nargs="+", default=["6x8", "12x16", "24x32"],
                        help="RINGSxSEGMENTS, each finer than the one before")
    parser.add_argument("--resolution", type=int, default=48)
    args = parser.parse_args(argv)

    pbrmodels.set_variant("llvm_ad_rgb")
    sizes, errors = [], []
    for spec in args.spheres:
        rings, segments = (int(v) for v in spec.split("x"))
        scene = sphere_scene(rings, segments, args.resolution)
        gouraud, _ = pbrmodels.render_scene(scene, spp=1, integrator={"type": "local", "shading": "gouraud"})
        phong, _ = pbrmodels.render_scene(scene, spp=1, integrator={"type": "local", "shading": "phong"})
        sizes.append(math.pi / rings)                    # the triangles' angular height
        errors.append(float(np.abs(gouraud - phong).mean() / phong.mean()))

    print(f"{'sphere':>8} {'h (rad)':>8} {'|G − P| / P':>12} {'order':>6}")
    orders = []
    for i, (spec, h, e) in enumerate(zip(args.spheres, sizes, errors)):
        order = math.log(errors[i - 1] / e) / math.log(sizes[i - 1] / h) if i else float("nan")
        orders.append(order)
        print(f"{spec:>8} {h:8.3f} {e:12.5f} {order:6.2f}" if i else f"{spec:>8} {h:8.3f} {e:12.5f}")
    # second order: the observed order of convergence is about 2 (1.5 allows for pixel sampling)
    ok = all(o >= 1.5 for o in orders[1:]) and errors[-1] < errors[0] / 10
    print(f"{'PASS' if ok else 'FAIL'}: Gouraud → Phong shading with order ≈ 2 in the triangle size "
          f"(observed {', '.join(f'{o:.2f}' for o in orders[1:])})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
