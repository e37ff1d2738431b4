"""Claim: halftoning keeps the mean intensity — error diffusion, ordered
(Bayer, blue-noise) and random dither turn a grey g into a pattern of
black and white pixels whose average is g; plain thresholding does not.

Error diffusion passes each pixel's quantization error on to its
neighbours (all of it: the kernel weights sum to 1), so the error of the
whole image stays below one pixel's worth; an ordered-dither matrix holds
every threshold once per tile; random dither is unbiased. Checked on flat
greys and on a ramp, in linear light (``space="linear"``: the average of
the halftone is then the average light of the original).

    python examples/halftone_mean.py
    python examples/halftone_mean.py --size 512 --levels 4 --tolerance 0.002
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from pbrmodels import halftone

KEEPS_THE_MEAN = ["floyd-steinberg", "three-eighths", "jarvis-judice-ninke", "stucki",
                  "bayer", "blue-noise", "random"]


def test_images(size: int) -> dict[str, np.ndarray]:
    images = {f"grey {g}": np.full((size, size), g) for g in (0.1, 0.25, 0.5, 0.75, 0.9)}
    images["ramp"] = np.tile(np.linspace(0.0, 1.0, size), (size, 1))
    return images


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=128, help="side of the test images in pixels")
    parser.add_argument("--levels", type=int, default=2)
    parser.add_argument("--tolerance", type=float, default=0.01, help="allowed |mean(halftone) − mean(image)|")
    args = parser.parse_args(argv)

    images = test_images(args.size)
    worst = {}
    for method in KEEPS_THE_MEAN + ["threshold"]:
        worst[method] = max(
            abs(float(halftone.halftone(image, method, linear=True, space="linear", levels=args.levels,
                                        serpentine=method not in ("bayer", "blue-noise", "random")).mean())
                - float(image.mean()))
            for image in images.values())
        print(f"{method:>20}: largest |mean error| over {len(images)} images = {worst[method]:.5f}")
    ok = all(worst[m] <= args.tolerance for m in KEEPS_THE_MEAN) and worst["threshold"] > args.tolerance
    print(f"{'PASS' if ok else 'FAIL'}: halftones keep the mean intensity within {args.tolerance} "
          f"({args.levels} levels); the threshold control does not")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
