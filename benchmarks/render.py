"""Rendering speed on the Cornell box: our Python ``ao`` against Mitsuba's
C++ ``direct``, and the cost of ``path`` against ``direct``.

Run ``python benchmarks/render.py [--size 256] [--spp 64] [--repeat 5]``
(llvm_ad_rgb). Equal rays per pixel: ``direct`` (one emitter and one BSDF
sample) traces 3 rays per camera sample (the camera ray, a shadow ray, a
BSDF ray), ``ao`` with ``shading_samples`` = 2 also 3 (the camera ray and
two occlusion rays). Each integrator renders once first (Dr.Jit traces and
compiles, or loads its kernel cache), untimed; then the integrators are
timed alternately ``--repeat`` times, each time a full ``mi.render`` with
the pixels copied to NumPy. Printed: samples per second of each, the ratio
ao / direct of samples per second (target ≥ 0.8) from the medians and from
the minimums, and the time ratio path / direct at the same spp.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import timing

INTEGRATORS = {
    "direct": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 1},
    "ao": {"type": "ao", "shading_samples": 2},
    "path": {"type": "path", "max_depth": -1},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=256, help="image width and height (default 256)")
    parser.add_argument("--spp", type=int, default=64, help="samples per pixel (default 64)")
    parser.add_argument("--repeat", type=int, default=5, help="timed renders per integrator (default 5)")
    args = parser.parse_args()

    import drjit as dr
    import mitsuba as mi
    import numpy as np

    import pbrmodels
    from pbrmodels.rendering.render import load_scene
    from pbrmodels.scenes.library import DATA_SCENES

    pbrmodels.set_variant("llvm_ad_rgb")
    scene = load_scene(DATA_SCENES / "cornell_box.xml", {"resx": args.size, "resy": args.size})
    integrators = {name: mi.load_dict(spec) for name, spec in INTEGRATORS.items()}

    def render(name: str) -> float:
        start = time.perf_counter()
        np.asarray(mi.render(scene, integrator=integrators[name], spp=args.spp))
        dr.sync_thread()
        return time.perf_counter() - start

    first = {name: render(name) for name in integrators}  # trace + compile (or kernel cache)
    times = {name: [] for name in integrators}
    for _ in range(args.repeat):
        for name in integrators:
            times[name].append(render(name))

    samples = args.size * args.size * args.spp
    print(f"Cornell box {args.size}×{args.size}, {args.spp} spp, llvm_ad_rgb, {dr.thread_count()} threads, "
          f"{args.repeat} timed renders each (first render, untimed: "
          + ", ".join(f"{n} {t:.2f} s" for n, t in first.items()) + ")")
    for name, ts in times.items():
        print(f"  {name:7s} median {statistics.median(ts):.3f} s  min {min(ts):.3f} s  "
              f"→ {samples / statistics.median(ts) / 1e6:.2f} M samples/s")
    med = {n: statistics.median(ts) for n, ts in times.items()}
    low = {n: min(ts) for n, ts in times.items()}
    print(f"ao / direct samples per second, 3 rays per sample each: median {med['direct'] / med['ao']:.2f}, "
          f"min {low['direct'] / low['ao']:.2f} (target ≥ 0.8)")
    print(f"path / direct time at equal spp: median {med['path'] / med['direct']:.2f}, "
          f"min {low['path'] / low['direct']:.2f}")
    timing.write_table(
        "render", ["", "median", "minimum"],
        [*([f"`{n}` seconds", f"{med[n]:.3f} s", f"{low[n]:.3f} s"] for n in times),
         ["`ao` / `direct` samples per second (target ≥ 0.8)", f"{med['direct'] / med['ao']:.2f}",
          f"{low['direct'] / low['ao']:.2f}"],
         ["`path` / `direct` time at equal spp", f"{med['path'] / med['direct']:.2f}", f"{low['path'] / low['direct']:.2f}"]],
        command=" ".join(["python", "benchmarks/render.py", *sys.argv[1:]]),
        note=f"Cornell box {args.size}×{args.size}, {args.spp} spp, llvm_ad_rgb, {args.repeat} alternating renders each; "
             "`direct` (one emitter and one BSDF sample) and `ao` (2 shading samples) trace 3 rays per sample.")


if __name__ == "__main__":
    main()
