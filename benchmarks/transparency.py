"""Transparent and translucent scenes: ``kt_transparent`` against Mitsuba's
``thindielectric``, and volpathmis without roulette against volpath on marble.

Two sections, each timed with :func:`timing.alternate` (one untimed render
each to compile, then ``--repeat`` rounds alternating the candidates):

1. **kt_transparent vs thindielectric.** ``data/scenes/glass_kt.xml``
   against ``glass_thin.xml`` (the same stage and objects; our Python
   BSDF, kt = 0.96, against Mitsuba's C++ thin dielectric), both with
   ``volpath`` (max_depth 16) as the glass manifest renders them, at
   equal spp. Printed: best and median seconds and the time ratio
   kt / thin.
2. **Roulette on marble.** ``data/scenes/translucency_marble.xml`` (a
   smooth dielectric around Jensen et al.'s marble, albedo 0.998: long
   random walks) with ``volpathmis`` with the roulette off (max_depth =
   rr_depth = 1024, as the translucency manifest renders it) against
   ``volpath`` with its default roulette (rr_depth 5), at equal spp.
   Both are unbiased; the reference is volpathmis at ``--ref-spp``.
   Printed: seconds, the relative RMSE √(mean (x − ref)² / (ref² + ε))
   (:func:`pbrmodels.images.compare.relative_mse`) of each at equal spp, and the
   efficiency ratio 1 / (error² × time) of volpathmis over volpath.

    .venv/bin/python benchmarks/transparency.py [--spp 16] [--marble-spp 16] [--ref-spp 256] [--repeat 5]

2.5–3.7 minutes on 2 cores at load 8–16.
"""

from __future__ import annotations

import argparse
import math
import sys

import timing

VOLPATH_GLASS = {"type": "volpath", "max_depth": 16}
MARBLE = {
    "volpathmis": {"type": "volpathmis", "max_depth": 1024, "rr_depth": 1024},
    "volpath": {"type": "volpath", "max_depth": 1024},
}


def render(scene, spp, integrator, seed=1):
    import mitsuba as mi
    import numpy as np

    return lambda: np.array(mi.render(scene, integrator=integrator, spp=spp, seed=seed))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, nargs=2, default=(320, 200), metavar=("W", "H"),
                        help="glass scene size (default 320 200)")
    parser.add_argument("--spp", type=int, default=16, help="glass scene spp (default 16)")
    parser.add_argument("--marble-size", type=int, nargs=2, default=(100, 62), metavar=("W", "H"),
                        help="marble scene size (default 100 62)")
    parser.add_argument("--marble-spp", type=int, default=16, help="marble spp of the timed renders (default 16)")
    parser.add_argument("--ref-spp", type=int, default=256, help="marble reference spp (default 256)")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    import mitsuba as mi

    import pbrmodels
    from pbrmodels.images.compare import relative_mse
    from pbrmodels.rendering.render import load_scene
    from pbrmodels.scenes.library import DATA_SCENES

    pbrmodels.set_variant("llvm_ad_rgb")
    print(f"llvm_ad_rgb, {args.repeat} alternating rounds, {timing.load()}")

    print(f"\n1. glass scene, volpath, {args.size[0]}x{args.size[1]}, {args.spp} spp\n"
          f"{'':<26} best: kt  thin  kt/thin   median: kt  thin  kt/thin")
    size = {"resx": args.size[0], "resy": args.size[1]}
    integrator = mi.load_dict(VOLPATH_GLASS)
    scenes = {name: load_scene(DATA_SCENES / f"glass_{name}.xml", size) for name in ("kt", "thin")}
    t = glass = timing.alternate({k: render(s, args.spp, integrator) for k, s in scenes.items()}, args.repeat)
    print(f"{'kt_transparent / thin':<26} {timing.best(t['kt']):8.3f} {timing.best(t['thin']):6.3f}"
          f" {timing.best(t['kt']) / timing.best(t['thin']):7.2f} {timing.median(t['kt']):11.3f}"
          f" {timing.median(t['thin']):6.3f} {timing.median(t['kt']) / timing.median(t['thin']):7.2f}")

    m = args.marble_size
    print(f"\n2. marble, {m[0]}x{m[1]}, {args.marble_spp} spp, reference volpathmis {args.ref_spp} spp")
    scene = load_scene(DATA_SCENES / "translucency_marble.xml", {"resx": m[0], "resy": m[1]})
    integrators = {k: mi.load_dict(v) for k, v in MARBLE.items()}
    reference = render(scene, args.ref_spp, integrators["volpathmis"], seed=10_000)()
    t = timing.alternate({k: render(scene, args.marble_spp, i) for k, i in integrators.items()}, args.repeat)
    images = timing.alternate.results
    error = {k: math.sqrt(relative_mse(images[k], reference)) for k in integrators}
    print(f"{'':<12} {'best s':>7} {'median s':>9} {'rel. RMSE':>10}")
    for k in integrators:
        print(f"{k:<12} {timing.best(t[k]):7.3f} {timing.median(t[k]):9.3f} {error[k]:10.3f}")
    efficiency = (error["volpath"] ** 2 * timing.median(t["volpath"])) / (
        error["volpathmis"] ** 2 * timing.median(t["volpathmis"]))
    print(f"relative RMSE volpathmis / volpath {error['volpathmis'] / error['volpath']:.2f}; "
          f"time ratio {timing.median(t['volpathmis']) / timing.median(t['volpath']):.2f}; "
          f"efficiency volpathmis / volpath {efficiency:.1f}x")
    kt_best, kt_median = timing.best(glass['kt']) / timing.best(glass['thin']), timing.median(glass['kt']) / timing.median(glass['thin'])
    timing.write_table(
        "transparency", ["", "figure"],
        [["`kt_transparent` / `thindielectric` time, best", f"{kt_best:.2f}"],
         ["`kt_transparent` / `thindielectric` time, median", f"{kt_median:.2f}"],
         ["marble, relative RMSE of volpathmis (no roulette)", f"{error['volpathmis']:.3f}"],
         ["marble, relative RMSE of volpath (default roulette)", f"{error['volpath']:.3f}"],
         ["marble, time volpathmis / volpath", f"{timing.median(t['volpathmis']) / timing.median(t['volpath']):.2f}"],
         ["marble, efficiency volpathmis / volpath", f"{efficiency:.1f}"]],
        command=" ".join(["python", "benchmarks/transparency.py", *sys.argv[1:]]),
        note=f"llvm_ad_rgb, {args.repeat} alternating rounds. Glass scene with `volpath` at {args.size[0]}×{args.size[1]}, "
             f"{args.spp} spp; marble at {m[0]}×{m[1]}, {args.marble_spp} spp, against volpathmis at {args.ref_spp} spp; "
             "efficiency is 1 / (error² × time), medians.")


if __name__ == "__main__":
    main()
