"""Claim: in the plane of incidence, a Phong lobe fitted to a microfacet
reference has a quarter of the exponent a Blinn-Phong lobe fitted to the
same reference has, Phong n ≈ Blinn-Phong n / 4.

Where the correspondence comes from: in the plane of incidence R·V =
cos 2θh, and near the peak cos^n 2θh ≈ exp(−2nθh²) while
cos^n' θh ≈ exp(−n'θh²/2), so the lobes match for n' = 4n. Out of that
plane they do not: a half-vector lobe (Blinn-Phong's, and the microfacet
reference's) is narrower across the plane than in it, by about cos θi
(θh ≈ δ / (2 cos θi) for V turned by δ across the plane, δ / 2 within
it), while Phong's lobe is round about R. Fitted over the whole
hemisphere, Phong takes a larger n than n'/4 and the ratio
Phong n / (BP n / 4) comes out above 1. The script prints the ratio for
both sample sets, the plane of incidence (``plane_of_incidence_directions``,
where the claim is checked) and the default hemisphere set
(``default_directions``, what ``pbrmodels fit`` uses).

The references are Beckmann copper (``roughconductor``; ``--materials``
adds Au, Al, Ag, Cr, W), glass (the reflection lobe of
``roughdielectric``) and plastic (``roughplastic``); one batched fit per
model and sample set.

    python examples/phong_blinnphong_n.py                      # Cu, glass, plastic; α = 0.1, 0.2, 0.3
    python examples/phong_blinnphong_n.py --materials Cu Au Al Ag Cr W glass plastic
    python examples/phong_blinnphong_n.py --alpha 0.05 0.1 0.2 0.3 0.5 --tolerance 0.15
"""

from __future__ import annotations

import argparse
import sys

import pbrmodels

#: The references, by label: (Mitsuba plugin, extra parameters).
MATERIALS = {
    **{metal: ("roughconductor", {"material": metal}) for metal in ("Cu", "Au", "Al", "Ag", "Cr", "W")},
    "glass": ("roughdielectric", {}),
    "plastic": ("roughplastic", {}),
}


def beckmann(label: str, alpha: float) -> dict:
    """The Beckmann reference ``label`` at roughness ``alpha``."""
    plugin, extra = MATERIALS[label]
    return {"type": plugin, "distribution": "beckmann", "alpha": alpha, **extra}


def quarter_ratio(phong_n: float, blinnphong_n: float) -> float:
    """Phong n / (Blinn-Phong n / 4): 1 where the correspondence holds."""
    return phong_n / (blinnphong_n / 4.0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alpha", type=float, nargs="+", default=[0.1, 0.2, 0.3])
    parser.add_argument("--materials", nargs="+", choices=list(MATERIALS), default=["Cu", "glass", "plastic"])
    parser.add_argument("--tolerance", type=float, default=0.1,
                        help="allowed |Phong n / (BP n / 4) − 1| in the plane of incidence")
    args = parser.parse_args(argv)

    pbrmodels.set_variant("llvm_ad_rgb")
    cases = [(label, alpha) for label in args.materials for alpha in args.alpha]
    references = [beckmann(label, alpha) for label, alpha in cases]
    sets = {"plane": pbrmodels.plane_of_incidence_directions(), "hemisphere": pbrmodels.default_directions()}
    # One batch per model and set: four compiled solvers in all.
    ratios, converged = {}, True
    for name, directions in sets.items():
        fits = {model: pbrmodels.fit_references(model, references, directions=directions)
                for model in ("phong", "blinnphong")}
        converged &= all(r["converged"] for results in fits.values() for r in results)
        ratios[name] = [quarter_ratio(ph["params"]["n"], bp["params"]["n"])
                        for ph, bp in zip(fits["phong"], fits["blinnphong"])]
        print(f"{name} set ({len(directions.wi)} pairs)")
        print(f"  {'reference':>10} {'alpha':>6} {'Phong n':>9} {'BP n':>9} {'Phong n/(BP n/4)':>17}")
        for (label, alpha), ph, bp, ratio in zip(cases, fits["phong"], fits["blinnphong"], ratios[name]):
            print(f"  {label:>10} {alpha:6.3f} {ph['params']['n']:9.1f} {bp['params']['n']:9.1f} {ratio:17.3f}")

    for name, values in ratios.items():
        for label in args.materials:
            mine = [r for (what, _), r in zip(cases, values) if what == label]
            print(f"{name:>10} {label:>8}: Phong n/(BP n/4) {min(mine):.2f}–{max(mine):.2f}")
    plane = ratios["plane"]
    off = [f"{label} α={alpha}" for (label, alpha), r in zip(cases, plane) if abs(r - 1.0) > args.tolerance]
    ok = converged and not off
    why = "" if ok else f" (off: {', '.join(off) or 'none'}; all converged: {converged})"
    print(f"{'PASS' if ok else 'FAIL'}: in the plane of incidence Phong n / (BP n / 4) is "
          f"{min(plane):.2f}–{max(plane):.2f}, within [{1 - args.tolerance:.2f}, {1 + args.tolerance:.2f}], "
          f"for {', '.join(args.materials)} at α = {', '.join(map(str, args.alpha))}{why}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
