"""Floyd-Steinberg speed: pbrmodels.halftone against Pillow's C implementation.

Run ``python benchmarks/halftone.py [--size 2048] [--repeat 9]``. Both dither
the same 8-bit grey image (a smooth ramp with render-like noise and a few
sharp shapes): Pillow's ``Image.convert("1")`` (Floyd-Steinberg, raster
order, in C) on the "L" image, pbrmodels'
``error_diffusion(tone, "floyd-steinberg")`` on the same values as float32
/ 255, input checks and output allocation included. The first pbrmodels call
(Numba compiles the kernel, or loads it from its on-disk cache) is timed
separately and excluded from the comparison. The two are timed alternately,
and the ratios of the medians and of the minimums are printed; the target
is ≤ 1.5.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
from PIL import Image

import timing
from pbrmodels.halftone import error_diffusion


def test_image(size: int, seed: int = 0) -> np.ndarray:
    """An 8-bit grey test image: ramp, noise, a disc and a bar."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    image = 0.1 + 0.8 * x + 0.04 * rng.standard_normal((size, size))
    image[(x - 0.3) ** 2 + (y - 0.4) ** 2 < 0.04] = 0.85
    image[(y > 0.7) & (y < 0.8)] = 0.5
    return np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=2048)
    parser.add_argument("--repeat", type=int, default=9)
    args = parser.parse_args()

    grey8 = test_image(args.size)
    pil = Image.fromarray(grey8, mode="L")
    tone = grey8.astype(np.float32) / np.float32(255.0)

    start = time.perf_counter()
    ours = error_diffusion(tone, "floyd-steinberg")
    first = time.perf_counter() - start

    ours_s, pillow_s = [], []
    for _ in range(args.repeat):
        start = time.perf_counter()
        ours = error_diffusion(tone, "floyd-steinberg")
        ours_s.append(time.perf_counter() - start)
        start = time.perf_counter()
        theirs = pil.convert("1")
        pillow_s.append(time.perf_counter() - start)

    theirs = np.asarray(theirs, dtype=np.float32)
    ours_med, pillow_med = statistics.median(ours_s), statistics.median(pillow_s)
    print(f"image: {args.size}x{args.size} grey, mean {tone.mean():.4f}")
    print(f"pbrmodels first call (compile or cache load, excluded): {first * 1e3:.0f} ms")
    print(f"pbrmodels floyd-steinberg: median {ours_med * 1e3:.1f} ms, min {min(ours_s) * 1e3:.1f} ms"
          f"  ({ours_med / tone.size * 1e9:.2f} ns/pixel)")
    print(f"Pillow convert('1'):       median {pillow_med * 1e3:.1f} ms, min {min(pillow_s) * 1e3:.1f} ms")
    print(f"output means: pbrmodels {ours.mean():.4f}, Pillow {theirs.mean():.4f};"
          f" pixels that differ: {np.mean(ours != theirs):.1%}")
    print(f"ratio pbrmodels / Pillow: {ours_med / pillow_med:.2f} (medians), {min(ours_s) / min(pillow_s):.2f}"
          f" (minimums; the least disturbed runs on a busy machine)  (target <= 1.5)")
    timing.write_table(
        "halftone", ["", "median", "minimum"],
        [["pbrmodels `floyd-steinberg`", f"{ours_med * 1e3:.1f} ms", f"{min(ours_s) * 1e3:.1f} ms"],
         ["Pillow `convert(\"1\")`", f"{pillow_med * 1e3:.1f} ms", f"{min(pillow_s) * 1e3:.1f} ms"],
         ["ratio pbrmodels / Pillow (target ≤ 1.5)", f"{ours_med / pillow_med:.2f}", f"{min(ours_s) / min(pillow_s):.2f}"]],
        command=" ".join(["python", "benchmarks/halftone.py", *sys.argv[1:]]),
        note=f"Floyd–Steinberg on a {args.size}×{args.size} grey image, {args.repeat} alternating runs; "
             f"the first pbrmodels call (Numba compile or cache load, {first * 1e3:.0f} ms) excluded.")


if __name__ == "__main__":
    main()
