"""Claim: fitting a MERL-format measured material works end to end — a
Torrance–Sparrow fit to a MERL ``.binary`` file recovers the material it
holds. The file is built here (no database needed): Mitsuba's Beckmann
``roughconductor`` copper tabulated at the 90 × 90 × 180 MERL bins with
``pbrmodels.measured.tabulate_bsdf`` and written with ``write_merl``; the
fit reads it back through the ``merl`` plugin and must find m ≈ α and
copper's colour in Schlick's F0 (red > green > blue: a MERL file carries no
Fresnel term to borrow, so F0 is fitted).

    python examples/fit_merl.py
    python examples/fit_merl.py --alpha 0.1 --material Au --keep cu.binary
    python examples/fit_merl.py --file my-measured.binary --alpha 0.15   # your own MERL file
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

import pbrmodels
from pbrmodels import measured


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alpha", type=float, default=0.2, help="Beckmann roughness of the tabulated conductor")
    parser.add_argument("--material", default="Cu")
    parser.add_argument("--file", help="fit this MERL file instead of building one (--alpha: the expected m)")
    parser.add_argument("--keep", help="also write the built MERL file here")
    parser.add_argument("--tolerance", type=float, default=0.10, help="allowed |m/α − 1|")
    parser.add_argument("--sample-set", default="default", choices=["default", "measured"],
                        help="direction pairs of the fit: 6102 pairs through the merl plugin (fast), or "
                             "every bin of the table (the CLI's default for merl files; minutes)")
    args = parser.parse_args(argv)

    pbrmodels.set_variant("llvm_ad_rgb")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(args.file) if args.file else Path(args.keep or Path(folder) / "tabulated.binary")
        if not args.file:
            reference = {"type": "roughconductor", "distribution": "beckmann", "alpha": args.alpha,
                         "material": args.material}
            table = measured.tabulate_bsdf(reference)
            measured.write_merl(path, table.f, table.valid)
            print(f"wrote {path} ({table.n_valid} of {measured.MERL_BINS} bins measured) from {reference}")
        result = pbrmodels.fit("torrance_sparrow", {"type": "merl", "filename": str(path)},
                               sample_set=args.sample_set)

    m, F0 = result["params"]["m"], np.asarray(result["params"]["F0"])
    print(f"fitted m = {m:.4f} (m/α = {m / args.alpha:.3f}), F0 = {np.array2string(F0, precision=3)}, "
          f"ks = {np.array2string(np.asarray(result['params']['ks']), precision=3)}, "
          f"{result['sample_set']['pairs']} direction pairs ({result['fresnel']})")
    ok = result["converged"] and abs(m / args.alpha - 1.0) <= args.tolerance
    if args.material == "Cu" and not args.file:
        ok = ok and bool(F0[0] > F0[1] > F0[2])
    print(f"{'PASS' if ok else 'FAIL'}: Torrance–Sparrow fitted to a MERL file recovers m ≈ α within "
          f"{args.tolerance:.0%}{' and copper F0 (R > G > B)' if args.material == 'Cu' and not args.file else ''}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
