"""Claim: a Torrance–Sparrow lobe (Gaussian slope distribution of RMS slope
m, V-groove shadowing) fitted to a Beckmann reference of roughness α has
m ≈ α and ks ≈ 1.

For small slopes tan θh ≈ θh, so Torrance and Sparrow's exp(−(θh/m)²) and
Beckmann's exp(−tan²θh/α²) are the same distribution when m = α; the fit
borrows the reference's own Fresnel term, so ks carries no colour. The
reference is Mitsuba's ``roughconductor`` (copper by default).

    python examples/torrance_sparrow_m_alpha.py
    python examples/torrance_sparrow_m_alpha.py --material Au --alpha 0.05 0.1 0.2 0.3
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import pbrmodels


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alpha", type=float, nargs="+", default=[0.1, 0.2, 0.3])
    parser.add_argument("--material", default="Cu", help="a conductor preset of Mitsuba's IOR tables")
    parser.add_argument("--tolerance", type=float, default=0.10, help="allowed |m/α − 1| and |ks − 1|")
    args = parser.parse_args(argv)

    pbrmodels.set_variant("llvm_ad_rgb")
    references = [{"type": "roughconductor", "distribution": "beckmann", "alpha": a, "material": args.material}
                  for a in args.alpha]
    results = pbrmodels.fit_references("torrance_sparrow", references)

    ok = True
    print(f"{'alpha':>6} {'m':>8} {'m/α':>7} {'ks (R, G, B)':>20}  Fresnel")
    for alpha, result in zip(args.alpha, results):
        m, ks = result["params"]["m"], np.asarray(result["params"]["ks"])
        good = (result["converged"] and abs(m / alpha - 1.0) <= args.tolerance
                and np.all(np.abs(ks - 1.0) <= args.tolerance))
        ok &= bool(good)
        print(f"{alpha:6.3f} {m:8.4f} {m / alpha:7.3f} {np.array2string(ks, precision=3):>20}  "
              f"{result['fresnel']}{'' if good else '  <- off'}")
    print(f"{'PASS' if ok else 'FAIL'}: Torrance–Sparrow m ≈ Beckmann α and ks ≈ 1 within "
          f"{args.tolerance:.0%} ({args.material}, α = {', '.join(map(str, args.alpha))})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
