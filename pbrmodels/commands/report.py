"""``pbrmodels report``: the main job, every scene, preview and fit in one HTML page."""

from __future__ import annotations

HELP = ("render every scene of the scene library (direct, GI, AO ...), the material previews and the "
        "default fits, and write DIR/index.html with the gallery, difference images and figures")


def add_arguments(parser):
    parser.add_argument("--out", default="out", metavar="DIR", help="output folder (default: out)")
    parser.add_argument("--quality", choices=("preview", "final"), default="preview",
                        help="preview: minutes on a laptop; final: the manifests' final spp and resolution "
                             "(default: preview)")
    parser.add_argument("--scene", action="append", default=None, metavar="NAME",
                        help="only this scene of the library (repeatable; default: all)")
    parser.add_argument("--seed", type=int, default=0, help="sampler seed of every render (default: 0)")
    parser.add_argument("--no-previews", dest="previews", action="store_false",
                        help="leave out the material previews")
    parser.add_argument("--no-fits", dest="fits", action="store_false", help="leave out the default fits")


def run(args) -> int:
    from pbrmodels import limits
    from pbrmodels.report import build_report

    args.seed = limits.seed(args.seed)
    index = build_report(args.out, quality=args.quality, scenes=args.scene, seed=args.seed,
                         previews=args.previews, fits=args.fits)
    print(f"wrote {index}")
    return 0
