"""Speed of image-space fits: one optimisation step against a plain render,
and a whole default fit against the one before converged references
(side by side in one process).

Run ``python benchmarks/image_space.py [--resolution 256 192] [--spp 16]
[--steps 10] [--repeat 3] [--whole] [--baseline REV]`` (llvm_ad_rgb).

Steps: for each model (Blinn-Phong, Torrance–Sparrow, started from
plausible copper-like parameters in the preview scene) the loop runs two
steps untimed (Dr.Jit traces and compiles its kernels), then ``--repeat``
rounds alternate a timed run of ``--steps`` steps with ``--steps`` timed
primal-only renders (``mi.render`` at the same spp, pixels copied to
NumPy), so that the load of a shared machine falls on both alike. Printed:
seconds per step (best and median of the rounds), seconds per primal
render, and their ratio.

``--whole``: the default ``fit_image_space`` of Blinn-Phong from its
BRDF-space fit to rough copper (the BRDF-space fit done once, untimed),
first with an empty cache (the converged reference and the noise floor
rendered: their cost once), then ``--repeat`` rounds alternating the
default fit from the cache with the fit of git revision ``--baseline``
(default ``15a51c6``, before converged references: a 256-spp target, three
256-spp evaluation renders), its ``fits/image_space.py`` loaded from the
repository's history. Printed: each time, the converged reference's and
the noise floor's cost (once, and from the cache), and the ratio of the
fits' medians; the table goes to ``docs/benchmarks/image_space.md``. The
1-minute load average is printed before and after.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import timing

COPPER = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.3, "material": "Cu"}
STARTS = {
    "blinnphong": {"kd": [0.35, 0.07, 0.06], "ks": [1.0, 0.96, 0.81], "n": 24.7},
    "torrance_sparrow": {"kd": [0.01, 0.005, 0.005], "ks": [1.0, 1.0, 1.0], "m": 0.31, "material": "Cu"},
}
ROOT = Path(__file__).resolve().parent.parent


def baseline_module(revision: str):
    """``fits/image_space.py`` of git ``revision`` as a module of its own."""
    source = subprocess.run(["git", "-C", str(ROOT), "show", f"{revision}:fits/image_space.py"], check=True,
                            capture_output=True, text=True).stdout
    folder = Path(tempfile.mkdtemp(prefix="image-space-baseline-"))
    (folder / "image_space_baseline.py").write_text(source)
    spec = importlib.util.spec_from_file_location("image_space_baseline", folder / "image_space_baseline.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def steps_benchmark(args) -> None:
    import mitsuba as mi
    import numpy as np

    from pbrmodels.fits import image_space as isp

    width, height = args.resolution
    print(f"{width}×{height}, {args.spp} spp, {args.steps} steps × {args.repeat} rounds; {timing.load()}")
    reference = isp.reference_setup(COPPER, "preview", isp.PREVIEW_MATERIAL, tuple(args.resolution))
    target = isp._render(reference, 64, 1)
    for model, start in STARTS.items():
        setup = isp.model_setup(model, "preview", isp.PREVIEW_MATERIAL, start, tuple(args.resolution))

        def steps(count):
            isp.optimise(setup, model, start, target, steps=count, spp=args.spp, validations=1, validation_spp=1)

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
        print(f"{model:>17}: step {best:.3f} s best, {median:.3f} s median; primal render "
              f"{min(render_times):.3f} s best, {statistics.median(render_times):.3f} s median; step / render "
              f"{best / min(render_times):.2f} (best), {median / statistics.median(render_times):.2f} (median)")
    print(timing.load())


def whole_benchmark(args) -> None:
    import warnings

    from pbrmodels.fits import fit
    from pbrmodels.fits import image_space as isp
    from pbrmodels.fits.fitting import FitWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)
        start = fit("blinnphong", COPPER)["params"]
    old = baseline_module(args.baseline)
    # defaults unless --whole-resolution / --whole-steps (a quick check of the script itself)
    settings = {k: v for k, v in (("resolution", args.whole_resolution), ("steps", args.whole_steps)) if v}
    print(f"whole default fits, Blinn-Phong from its BRDF-space fit to {COPPER}; {timing.load()}", flush=True)
    os.environ["PBRMODELS_CACHE"] = tempfile.mkdtemp(prefix="image-space-cache-")

    def new():
        begin = time.perf_counter()
        record = isp.fit_image_space("blinnphong", start, reference=COPPER, **settings).record
        return time.perf_counter() - begin, record

    def baseline():
        begin = time.perf_counter()
        record = old.fit_image_space("blinnphong", start, reference=COPPER, **settings).record
        return time.perf_counter() - begin, record

    cold, record = new()
    reference, floor = record["reference"], record["noise_floor"]
    print(f"  cold cache: {cold:.1f} s, of which the converged reference {reference['seconds_this_time']:.1f} s "
          f"({reference['spp']} spp, error {reference['error']}) and the noise floor's two renders", flush=True)
    times = {"new": [], "baseline": []}
    records = {}
    for _ in range(args.repeat):
        for name, function in (("new", new), ("baseline", baseline)):
            seconds, records[name] = function()
            times[name].append(seconds)
            print(f"  {name}: {seconds:.1f} s; {timing.load()}", flush=True)
    warm = records["new"]
    ratio = statistics.median(times["new"]) / statistics.median(times["baseline"])
    evaluation, old_evaluation = warm["evaluation"], records["baseline"]["evaluation"]
    rows = [
        [f"baseline ({args.baseline}): 256-spp target, 3 × 256-spp evaluation", f"{statistics.median(times['baseline']):.1f}",
         "1.00", f"{old_evaluation['brdf_space']['delta_e_mean']:.3f} → {old_evaluation['image_space']['delta_e_mean']:.3f}"
         " (against a 256-spp render)"],
        ["default, reference and floor from the cache", f"{statistics.median(times['new']):.1f}", f"{ratio:.2f}",
         f"{evaluation['brdf_space']['delta_e_mean']:.3f} → {evaluation['image_space']['delta_e_mean']:.3f} "
         f"(converged; floor {warm['noise_floor']['delta_e_mean']:.3f}, returned: {warm['returned']})"],
        ["default, empty cache (converged reference and noise floor rendered)", f"{cold:.1f}",
         f"{cold / statistics.median(times['baseline']):.2f}",
         f"converged reference {reference['seconds_this_time']:.1f} s ({reference['spp']} spp), "
         f"from the cache {warm['reference']['seconds_this_time']:.2f} s"],
    ]
    for row in rows:
        print("  " + " | ".join(row))
    print(f"default / baseline (medians of {args.repeat}): {ratio:.2f}; {timing.load()}")
    size, steps = warm["resolution"], warm["steps"]
    path = timing.write_table(
        "image_space", [f"whole image-space fit (Blinn-Phong, rough copper, {size[0]}×{size[1]}, {steps} steps)",
                        "seconds (median)", "× baseline", "mean ΔE2000, BRDF-space → image-space"], rows,
        command=f"python benchmarks/image_space.py --whole --repeat {args.repeat}"
                + (f" --whole-resolution {size[0]} {size[1]}" if args.whole_resolution else "")
                + (f" --whole-steps {steps}" if args.whole_steps else ""),
        note=f"Each fit from the same BRDF-space start; rounds alternate baseline and default. "
             f"Floor: {floor['delta_e_mean']:.3f} / {floor['delta_e_p95']:.2f} (mean / p95) at {floor['spp']} spp.")
    print(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, nargs=2, default=(256, 192), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=16, help="samples per pixel of a step (16)")
    parser.add_argument("--steps", type=int, default=10, help="steps per timed round (10)")
    parser.add_argument("--repeat", type=int, default=3, help="timed rounds (3)")
    parser.add_argument("--whole", action="store_true", help="time whole default fits against --baseline instead")
    parser.add_argument("--baseline", default="15a51c6", help="git revision of the fit to compare with (15a51c6)")
    parser.add_argument("--whole-resolution", type=int, nargs=2, help="--whole at this size instead of the default")
    parser.add_argument("--whole-steps", type=int, help="--whole with this many steps instead of the default")
    args = parser.parse_args()

    import pbrmodels

    pbrmodels.set_variant("llvm_ad_rgb")
    if args.whole:
        whole_benchmark(args)
    else:
        steps_benchmark(args)


if __name__ == "__main__":
    sys.exit(main())
