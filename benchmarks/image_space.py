"""Speed of image-space fits: the time of one optimisation step (primal
render, adjoint pass, Adam update, the step's ΔE2000) against a plain
render at the same settings, and the time of a whole default fit.

Run ``python benchmarks/image_space.py [--resolution 256 192] [--spp 16]
[--steps 10] [--repeat 3] [--whole]`` (llvm_ad_rgb). For each model
(Blinn-Phong, Torrance–Sparrow, started from plausible copper-like
parameters in the preview scene) the loop runs two steps untimed (Dr.Jit
traces and compiles its kernels), then ``--repeat`` rounds alternate a
timed run of ``--steps`` steps with ``--steps`` timed primal-only renders
(``mi.render`` at the same spp, pixels copied to NumPy), so that the load
of a shared machine falls on both alike. Printed: seconds per step (best
and median of the rounds; target ≤ 1 s at 256 × 192, 16 spp), seconds per
primal render, and their ratio. ``--whole`` then times ``pbrmodels fit
blinnphong --reference COPPER --image-space`` with every default (BRDF-space
fit, target render, 80 steps, evaluation) in this process. The 1-minute
load average is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

COPPER = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.3, "material": "Cu"}
STARTS = {
    "blinnphong": {"kd": [0.35, 0.07, 0.06], "ks": [1.0, 0.96, 0.81], "n": 24.7},
    "torrance_sparrow": {"kd": [0.01, 0.005, 0.005], "ks": [1.0, 1.0, 1.0], "m": 0.31, "material": "Cu"},
}


def _load() -> str:
    return "load average %.2f %.2f %.2f" % os.getloadavg() + f" on {os.cpu_count()} cores"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, nargs=2, default=(256, 192), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=16, help="samples per pixel of a step (16)")
    parser.add_argument("--steps", type=int, default=10, help="steps per timed round (10)")
    parser.add_argument("--repeat", type=int, default=3, help="timed rounds (3)")
    parser.add_argument("--whole", action="store_true", help="also time a whole default `pbrmodels fit --image-space`")
    args = parser.parse_args()

    import mitsuba as mi
    import numpy as np

    import pbrmodels
    from pbrmodels.fits import image_space as isp

    pbrmodels.set_variant("llvm_ad_rgb")
    width, height = args.resolution
    print(f"{width}×{height}, {args.spp} spp, {args.steps} steps × {args.repeat} rounds; {_load()}")
    reference = isp.reference_setup(COPPER, "preview", isp.PREVIEW_MATERIAL, tuple(args.resolution))
    target = isp._render(reference, 64, 1)
    for model, start in STARTS.items():
        setup = isp.model_setup(model, "preview", isp.PREVIEW_MATERIAL, start, tuple(args.resolution))

        def steps(count):
            isp.optimise(setup, model, start, target, steps=count, spp=args.spp)

        def renders(count):
            for k in range(count):
                np.asarray(mi.render(setup.scene, integrator=setup.integrator, spp=args.spp, seed=k + 1))

        steps(2), renders(2)  # untimed: trace and compile
        step_times, render_times = [], []
        for _ in range(args.repeat):
            begin = time.perf_counter()
            steps(args.steps)
            step_times.append((time.perf_counter() - begin) / args.steps)
            begin = time.perf_counter()
            renders(args.steps)
            render_times.append((time.perf_counter() - begin) / args.steps)
        best, median = min(step_times), statistics.median(step_times)
        print(f"{model:>17}: step {best:.3f} s best, {median:.3f} s median "
              f"({'meets' if median <= 1.0 else 'misses'} ≤ 1 s); primal render {min(render_times):.3f} s best, "
              f"{statistics.median(render_times):.3f} s median; step / render "
              f"{best / min(render_times):.2f} (best), {median / statistics.median(render_times):.2f} (median)")
    print(_load())

    if args.whole:
        from pbrmodels.cli import main as cli

        with tempfile.TemporaryDirectory() as folder:
            out = Path(folder) / "fit.json"
            begin = time.perf_counter()
            code = cli(["fit", "blinnphong", "--reference", json.dumps(COPPER), "--image-space", "--out", str(out)])
            seconds = time.perf_counter() - begin
            if code != 0:
                sys.exit(code)
            result = json.loads(out.read_text())
        record = result["image_space"]
        evaluation = record["evaluation"]
        print(f"whole default fit (blinnphong to rough copper, {record['steps']} steps at "
              f"{record['resolution'][0]}×{record['resolution'][1]}, {record['spp']} spp): {seconds:.1f} s "
              f"(BRDF-space fit {result['seconds']:.1f} s, image-space part {record['seconds']:.1f} s of which "
              f"{record['seconds_per_step']:.3f} s per step); ΔE2000 mean "
              f"{evaluation['brdf_space']['delta_e_mean']:.3f} → {evaluation['image_space']['delta_e_mean']:.3f}, "
              f"p95 {evaluation['brdf_space']['delta_e_p95']:.2f} → {evaluation['image_space']['delta_e_p95']:.2f}")
        print(_load())


if __name__ == "__main__":
    main()
