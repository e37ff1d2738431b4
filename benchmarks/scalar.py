"""What a Python plugin costs in a scalar variant: time per sample of our
``blinnphong`` and of Mitsuba's C++ ``roughplastic`` in scalar_rgb and llvm_ad_rgb.

The material-preview scene (``path``, max_depth 3) with each BSDF, rendered
in both variants in one process. A scalar variant calls the plugin's Python
code once per sample (and per call: eval, sample, pdf); llvm traces it once
into a vectorized kernel. Scalar renders are small (``--scalar-size``,
``--scalar-spp``) and llvm renders larger (``--size``, ``--spp``) so that
each takes a measurable time; the comparison is per sample (seconds / (W·H·spp)).
After one untimed render of each (kernel compilation), ``--repeat`` rounds
alternate the four renders (switching variants between them). Printed:
µs per sample (best of the rounds) and the ratios

* ours scalar / ours llvm  (what the scalar variant costs our plugin),
* ours scalar / Mitsuba's scalar (Python against C++ in the same variant),
* Mitsuba's scalar / Mitsuba's llvm.

    .venv/bin/python benchmarks/scalar.py [--scalar-size 96 72] [--scalar-spp 4] [--size 512 384] [--spp 16] [--repeat 5]

20 s to 1 minute on 2 cores at load 8–13.
"""

from __future__ import annotations

import argparse
import sys
import time

import timing

BSDFS = {
    "ours": {"type": "blinnphong", "kd": [0.3, 0.1, 0.07], "ks": 0.04, "n": 198.0},
    "mitsuba": {"type": "roughplastic", "distribution": "beckmann", "alpha": 0.1,
                "diffuse_reflectance": {"type": "rgb", "value": [0.35, 0.12, 0.08]}},
}
VARIANTS = ("scalar_rgb", "llvm_ad_rgb")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scalar-size", type=int, nargs=2, default=(96, 72), metavar=("W", "H"))
    parser.add_argument("--scalar-spp", type=int, default=4)
    parser.add_argument("--size", type=int, nargs=2, default=(512, 384), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    import mitsuba as mi

    import pbrmodels
    from pbrmodels.scenes.builtin import material_preview

    setting = {"scalar_rgb": (tuple(args.scalar_size), args.scalar_spp), "llvm_ad_rgb": (tuple(args.size), args.spp)}
    scenes, samples = {}, {}
    for variant in VARIANTS:
        pbrmodels.set_variant(variant)
        size, spp = setting[variant]
        for who, bsdf in BSDFS.items():
            scenes[(who, variant)] = mi.load_dict(material_preview(bsdf, size))
            samples[(who, variant)] = size[0] * size[1] * spp

    def render(key):
        def run():
            mi.set_variant(key[1])
            mi.render(scenes[key], spp=setting[key[1]][1], seed=1)
            # llvm evaluates lazily: time the kernels too (scalar has nothing left to run)
            if key[1].startswith("llvm"):
                import drjit as dr

                dr.eval()
                dr.sync_thread()
        return run

    print(f"material preview, path max_depth 3; scalar {args.scalar_size[0]}x{args.scalar_size[1]} "
          f"{args.scalar_spp} spp, llvm {args.size[0]}x{args.size[1]} {args.spp} spp; "
          f"{args.repeat} alternating rounds, {timing.load()}")
    start = time.perf_counter()
    times = timing.alternate({key: render(key) for key in scenes}, args.repeat)
    us = {key: 1e6 * timing.best(t) / samples[key] for key, t in times.items()}
    print(f"{'':<10} {'scalar µs/sample':>17} {'llvm µs/sample':>15} {'scalar / llvm':>14}")
    for who in BSDFS:
        s, l = us[(who, 'scalar_rgb')], us[(who, 'llvm_ad_rgb')]
        print(f"{who:<10} {s:17.2f} {l:15.4f} {s / l:14.0f}")
    print(f"ours / Mitsuba's in scalar_rgb: {us[('ours', 'scalar_rgb')] / us[('mitsuba', 'scalar_rgb')]:.0f}x; "
          f"in llvm_ad_rgb: {us[('ours', 'llvm_ad_rgb')] / us[('mitsuba', 'llvm_ad_rgb')]:.2f}x "
          f"({time.perf_counter() - start:.0f} s)")
    rows = [[f"`{BSDFS[who]['type']}` ({who})", f"{us[(who, 'scalar_rgb')]:.2f}", f"{us[(who, 'llvm_ad_rgb')]:.4f}",
             f"{us[(who, 'scalar_rgb')] / us[(who, 'llvm_ad_rgb')]:.0f}"] for who in BSDFS]
    rows.append(["ours / Mitsuba's", f"{us[('ours', 'scalar_rgb')] / us[('mitsuba', 'scalar_rgb')]:.0f}",
                 f"{us[('ours', 'llvm_ad_rgb')] / us[('mitsuba', 'llvm_ad_rgb')]:.2f}", ""])
    timing.write_table(
        "scalar", ["", "scalar_rgb µs/sample", "llvm_ad_rgb µs/sample", "scalar / llvm"], rows,
        command=" ".join(["python", "benchmarks/scalar.py", *sys.argv[1:]]),
        note=f"Material preview, `path` max_depth 3; scalar {args.scalar_size[0]}×{args.scalar_size[1]} at "
             f"{args.scalar_spp} spp, llvm {args.size[0]}×{args.size[1]} at {args.spp} spp; best of {args.repeat} "
             "alternating rounds.")


if __name__ == "__main__":
    main()
