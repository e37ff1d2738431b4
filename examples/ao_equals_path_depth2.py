"""Claim: for Lambertian surfaces of albedo ρ under a uniform sky of
radiance L, ambient occlusion times ρ·L is exactly what a path tracer
computes with one bounce (``path`` at ``max_depth`` 2).

One bounce off a Lambertian surface sees the sky along every unoccluded
direction of the cosine-weighted hemisphere: L_o = ρ/π ∫ L V(ω) cos θ dω
= ρ·L·AO. The two renders are independent Monte-Carlo estimates, so they
are compared pixel by pixel in units of their combined standard error,
estimated from several seeds.

    python examples/ao_equals_path_depth2.py
    python examples/ao_equals_path_depth2.py --resolution 64 48 --spp 256 --seeds 16
"""

from __future__ import annotations

import argparse
import math
import sys

import mitsuba as mi
import numpy as np

import pbrmodels


def sky_scene(integrator: dict, albedo, radiance: float, resolution) -> dict:
    """A sphere resting on a large floor, both diffuse of ``albedo``, under a uniform sky."""
    T = mi.ScalarTransform4f
    bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(albedo)}}
    return {
        "type": "scene",
        "integrator": {**integrator, "hide_emitters": True},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": T().look_at(origin=[0, 2.6, 4.2], target=[0, 0.6, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": resolution[0], "height": resolution[1],
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent"}},
        "sphere": {"type": "sphere", "center": [0, 1, 0], "radius": 1.0, "bsdf": bsdf},
        "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(30), "bsdf": bsdf},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": radiance}},
    }


def mean_and_error(scene: dict, spp: int, seeds: int):
    """Per-pixel mean over independent seeds and the standard error of that mean."""
    images = np.stack([pbrmodels.render_scene(scene, spp=spp, seed=s)[0][..., :3].astype(np.float64)
                       for s in range(seeds)])
    return images.mean(0), images.std(0, ddof=1) / math.sqrt(seeds)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, nargs=2, default=[24, 18], metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--seeds", type=int, default=16)
    parser.add_argument("--albedo", type=float, nargs=3, default=[0.8, 0.5, 0.2])
    parser.add_argument("--sky", type=float, default=1.5, help="sky radiance L")
    args = parser.parse_args(argv)

    pbrmodels.set_variant("llvm_ad_rgb")
    rho, L = np.asarray(args.albedo), args.sky
    ao, ao_se = mean_and_error(sky_scene({"type": "ao", "shading_samples": 2}, rho, L, args.resolution),
                               args.spp, args.seeds)
    path, path_se = mean_and_error(sky_scene({"type": "path", "max_depth": 2}, rho, L, args.resolution),
                                   args.spp, args.seeds)
    expected = ao * rho * L
    z = (expected - path) / np.maximum(np.sqrt((ao_se * rho * L) ** 2 + path_se**2), 1e-7)

    occluded = path[..., 0].min() < 0.5 * rho[0] * L     # the contact shadow: the check is not trivial
    worst, bias = float(np.abs(z).max()), float(z.mean())
    bias_limit = 4.0 / math.sqrt(z.size)
    ok = worst < 5.0 and abs(bias) < bias_limit and occluded
    print(f"mean AO·ρ·L {expected.mean(axis=(0, 1)).round(4)}, mean path depth 2 {path.mean(axis=(0, 1)).round(4)}")
    print(f"largest |z| over {z.size} pixel channels: {worst:.2f} (limit 5); mean z {bias:+.3f} "
          f"(limit ±{bias_limit:.3f}); darkest path pixel / ρL = {path[..., 0].min() / (rho[0] * L):.2f}")
    print(f"{'PASS' if ok else 'FAIL'}: AO · ρ · L equals path tracing at max_depth 2 within the noise")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
