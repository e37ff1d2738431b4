"""Claim: a user's own BSDF plugin (``my_bsdf.py``, Oren–Nayar in Python)
passes every check of ``pbrmodels.validation`` — energy, albedo by
sampling against quadrature, χ² of ``sample`` against ``pdf``,
eval/pdf/eval_pdf consistency, sample weights, reciprocity, finite values,
scalar = llvm, and AD gradients against finite differences — and the same
plugin with a pdf off by a factor of two fails, on the checks that name it.

    python examples/validate_my_bsdf.py                    # quick settings
    python examples/validate_my_bsdf.py --full --out validation/   # Mitsuba's settings, with the HTML report
    python examples/validate_my_bsdf.py --broken           # the broken pdf: exits 1
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pbrmodels

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sigma", type=float, default=0.3, help="Oren–Nayar slope deviation (radians)")
    parser.add_argument("--reflectance", type=float, default=0.8)
    parser.add_argument("--full", action="store_true", help="full settings instead of the quick ones")
    parser.add_argument("--out", help="write validation.json and index.html here")
    parser.add_argument("--broken", action="store_true", help="validate the version whose pdf is doubled")
    args = parser.parse_args(argv)

    sys.path.insert(0, str(HERE))
    import my_bsdf

    my_bsdf.BROKEN = 2.0 if args.broken else 1.0
    bsdf = {"type": my_bsdf.NAME, "reflectance": args.reflectance, "sigma": args.sigma}
    report = pbrmodels.validate(bsdf, quick=not args.full, out=args.out, plugin="my_bsdf")
    print(report.summary())
    ok = report.passed
    print(f"{'PASS' if ok else 'FAIL'}: {my_bsdf.NAME} (σ = {args.sigma}{', pdf doubled' if args.broken else ''}) "
          f"{'passes every check' if ok else 'fails ' + ', '.join(c.name for c in report.failures)}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
