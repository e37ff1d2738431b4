"""Claim: a Blinn-Phong lobe fitted to a Beckmann microfacet reference of
roughness α has the exponent of Walter et al. (2007), n ≈ 2/α² − 2.

Walter's mapping makes the two normalized distributions equal at the
peak: (n + 2)/(2π) for the Phong-type D, 1/(π α²) for Beckmann's, at
θh = 0. The reference is Mitsuba's ``roughdielectric`` (its reflection
lobe: a weak, nearly colourless Fresnel term, so the lobe shape decides
the fit).

    python examples/walter_n_alpha.py                      # α = 0.1, 0.2, 0.3
    python examples/walter_n_alpha.py --alpha 0.05 0.1 0.2 0.3 0.5 --tolerance 0.2
"""

from __future__ import annotations

import argparse
import sys

import pbrmodels


def walter_n(alpha: float) -> float:
    """Walter et al. (2007): the Phong-type exponent that matches Beckmann α at the peak."""
    return 2.0 / alpha**2 - 2.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alpha", type=float, nargs="+", default=[0.1, 0.2, 0.3])
    parser.add_argument("--tolerance", type=float, default=0.15, help="allowed |n / (2/α² − 2) − 1|")
    args = parser.parse_args(argv)

    pbrmodels.set_variant("llvm_ad_rgb")
    references = [{"type": "roughdielectric", "distribution": "beckmann", "alpha": a} for a in args.alpha]
    results = pbrmodels.fit_references("blinnphong", references)   # one batch, one compiled solver

    ok = True
    print(f"{'alpha':>6} {'fitted n':>10} {'2/α²−2':>10} {'ratio':>7}")
    for alpha, result in zip(args.alpha, results):
        ratio = result["params"]["n"] / walter_n(alpha)
        good = result["converged"] and abs(ratio - 1.0) <= args.tolerance
        ok &= good
        print(f"{alpha:6.3f} {result['params']['n']:10.1f} {walter_n(alpha):10.1f} {ratio:7.3f}"
              f"{'' if good else '  <- off'}")
    print(f"{'PASS' if ok else 'FAIL'}: Blinn-Phong n ≈ 2/α² − 2 within {args.tolerance:.0%} "
          f"for α = {', '.join(map(str, args.alpha))}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
