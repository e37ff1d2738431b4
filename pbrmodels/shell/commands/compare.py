"""``pbrmodels compare A B``: RMSE, relMSE and ΔE2000 of two images, and a false-colour map."""

from __future__ import annotations

HELP = ("compare two images (EXR or PNG; B is the reference): RMSE, relMSE, mean and 95th-percentile ΔE2000; "
        "for EXRs with a stderr layer (render, report), whether the difference is within their noise")


def add_arguments(parser):
    parser.add_argument("a", metavar="A", help="image to assess (.exr linear, or .png sRGB)")
    parser.add_argument("b", metavar="B", help="reference image, same size")
    parser.add_argument("--out", metavar="DIFF.png", help="write the ΔE2000 false-colour map (viridis) here")
    parser.add_argument("--max-delta-e", type=float, metavar="X",
                        help="ΔE2000 at the top of the colour scale (default: the 99th percentile, rounded up)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")


def run(args) -> int:
    import json

    from pbrmodels.images.compare import compare_files
    from pbrmodels.base.errors import UserError

    if args.max_delta_e is not None and not args.max_delta_e > 0:
        raise UserError(f"--max-delta-e must be positive, got {args.max_delta_e}")
    diff = compare_files(args.a, args.b, args.out, vmax=args.max_delta_e)
    print(json.dumps(diff.as_dict(), indent=2) if args.json else diff.summary())
    if args.out:
        print(f"wrote {args.out}")
    return 0
